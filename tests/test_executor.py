"""The executor: hand-worked sequences, bad input, and NumPy against jax.jit."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from lovon_jax import executor as ex
from lovon_jax import rules

LOW, HIGH = np.array([-1.0, -0.4, -1.0]), np.array([1.0, 0.4, 1.0])
CONFIG = ex.ExecutorConfig(control_dt=0.1, subgoal_timeout_s=1.0, success_frames=3, rearm_frames=2)


def _step(state, mission_out, *, motion=(0.0, 0.0, 0.0), seen=True, w=50, h=90, follow=False,
          num_subgoals=1, search_out=rules.HAD_SEARCHING_1, xp=np):  # fmt: skip
    return ex.executor_step(
        state, CONFIG, motion=xp.asarray(motion, xp.float32), mission_out=xp.asarray(mission_out),
        search_out=xp.asarray(search_out), target_seen=xp.asarray(seen), w_c=xp.asarray(w),
        h_c=xp.asarray(h), w_threshold_c=xp.asarray(40), h_threshold_c=xp.asarray(80),
        follow=xp.asarray(follow), num_subgoals=xp.asarray(num_subgoals),
        command_low=LOW, command_high=HIGH, xp=xp,
    )  # fmt: skip


def test_a_new_task_starts_with_a_new_instruction_and_success_needs_a_stop() -> None:
    state = ex.initial_state()
    assert not state.same and int(state.mission) == rules.SEARCHING_1
    state, command, events = _step(state, rules.SEARCHING_1, motion=(0, 0, 0.3))
    assert state.same and events.new_search and events.searching
    np.testing.assert_allclose(command, [0, 0, 0.3])
    state, _, events = _step(state, rules.SEARCHING_1)
    assert not events.new_search  # the same search goes on
    for i in range(3):
        state, _, events = _step(state, rules.SUCCESS)
        assert bool(events.succeeded) == (i == 2)
    assert state.done and not state.failed and int(state.subgoal) == 1


def test_the_next_subgoal_is_issued_after_a_success() -> None:
    state = ex.initial_state()
    for _ in range(3):
        state, _, events = _step(state, rules.SUCCESS, num_subgoals=2)
    assert events.succeeded and not state.done
    assert int(state.subgoal) == 1 and not state.same and int(state.subgoal_steps) == 0
    state, _, events = _step(state, rules.SEARCHING_1, num_subgoals=2)
    assert state.same and events.new_search


def test_python_bools_as_the_runtime_passes_them_keep_the_states_boolean() -> None:
    """The runtime loop passes ``follow`` and ``target_seen`` as Python bools; ``~False``
    is -1 there, which once made ``same`` truthy after an advance (no rule 1 for the
    next sub-goal, which then 'succeeded' on the last one's success)."""

    def step(state, mission_out, follow=False, seen=True):
        return ex.executor_step(
            state, CONFIG, motion=np.zeros(3, np.float32), mission_out=mission_out,
            search_out=rules.HAD_SEARCHING_1, target_seen=seen, w_c=50, h_c=90, w_threshold_c=40,
            h_threshold_c=80, follow=follow, num_subgoals=int(state.subgoal) + 2,
            command_low=LOW, command_high=HIGH,
        )  # fmt: skip

    state = ex.initial_state()
    for _ in range(3):
        state, _, events = step(state, rules.SUCCESS)
    assert events.succeeded and int(state.subgoal) == 1
    for field in ("same", "reached", "done", "failed"):
        assert np.asarray(getattr(state, field)).dtype == bool, field
    assert not state.same and int(state.subgoal_steps) == 0
    state, _, _ = step(state, rules.SEARCHING_1)
    assert state.same and int(state.subgoal_steps) == 1
    state = ex.initial_state()
    for _ in range(4):  # following a target that stays in view and big: no re-arm
        state, _, events = step(state, rules.SUCCESS, follow=True, seen=True)
        assert not events.rearmed


def test_a_subgoal_times_out_and_the_task_fails() -> None:
    state = ex.initial_state()
    for _ in range(CONFIG.timeout_steps):
        state, _, events = _step(state, rules.RUNNING, motion=(0.5, 0, 0), num_subgoals=3)
    assert events.timed_out and state.done and state.failed
    state, command, events = _step(state, rules.RUNNING, motion=(0.5, 0, 0))
    np.testing.assert_allclose(command, 0.0)  # the task is over: stop
    assert not events.timed_out


def test_following_rearms_after_the_target_shrinks_for_rearm_frames() -> None:
    state = ex.initial_state()
    for _ in range(3):
        state, _, events = _step(state, rules.SUCCESS, follow=True)
    assert events.succeeded and not state.done and state.reached
    # 0.40 threshold, 15 % margin: a width of 0.35 is still fine, 0.33 has shrunk
    state, _, events = _step(state, rules.SUCCESS, follow=True, w=35)
    assert not events.rearmed and int(state.rearm_streak) == 0
    state, _, events = _step(state, rules.SUCCESS, follow=True, w=33)
    assert not events.rearmed
    state, _, events = _step(state, rules.SUCCESS, follow=True, seen=False)  # lost counts too
    assert events.rearmed and not state.same and not state.done
    state, _, _ = _step(state, rules.SEARCHING_1, follow=True)
    # reached once: a following sub-goal never times out and is not counted twice
    for _ in range(CONFIG.timeout_steps + 3):
        state, _, events = _step(state, rules.SUCCESS, follow=True)
        assert not events.succeeded and not events.timed_out


def test_nonfinite_motion_stops_the_robot_and_commands_are_clamped() -> None:
    state = ex.initial_state((3,))
    motion = np.array([[np.nan, 0, 0], [3.0, -2.0, 0.2], [0.1, np.inf, 0]], np.float32)
    _, command, events = ex.executor_step(
        state, CONFIG, motion=motion, mission_out=np.full(3, rules.RUNNING),
        search_out=np.zeros(3, int), target_seen=np.ones(3, bool), w_c=np.zeros(3, int),
        h_c=np.zeros(3, int), w_threshold_c=40, h_threshold_c=80, follow=np.zeros(3, bool),
        num_subgoals=1, command_low=LOW, command_high=HIGH,
    )  # fmt: skip
    np.testing.assert_array_equal(events.nonfinite, [True, False, True])
    np.testing.assert_allclose(command, [[0, 0, 0], [1.0, -0.4, 0.2], [0, 0, 0]])
    assert np.isfinite(command).all()


def test_states_outside_the_enums_are_an_error() -> None:
    with pytest.raises(ValueError, match="mission state \\[4\\]"):
        ex.check_states(np.array([0, 4]), np.array([0, 1]))
    with pytest.raises(ValueError, match="search state \\[-1\\]"):
        ex.check_states(np.array([0]), np.array([-1]))
    ex.check_states(np.arange(4), np.array([0, 1, 0, 1]))
    state = ex.initial_state()
    next_state, command, events = _step(state, 7, motion=(0.5, 0, 0))
    assert events.invalid_state
    np.testing.assert_allclose(command, 0.0)
    assert int(next_state.mission) == int(state.mission)


def test_config_is_validated() -> None:
    with pytest.raises(ValueError, match="rearm_margin"):
        ex.ExecutorConfig(rearm_margin=1.5)
    with pytest.raises(ValueError, match="positive"):
        ex.ExecutorConfig(control_dt=0.0)


def test_numpy_and_jit_agree_on_random_sequences() -> None:
    rng = np.random.default_rng(0)
    n, steps = 64, 40
    inputs = {
        "mission_out": rng.integers(0, 4, (steps, n)), "search_out": rng.integers(0, 2, (steps, n)),
        "motion": rng.normal(0, 1, (steps, n, 3)).astype(np.float32),
        "seen": rng.random((steps, n)) < 0.7, "w": rng.integers(0, 100, (steps, n)),
        "h": rng.integers(0, 100, (steps, n)),
    }  # fmt: skip
    follow = rng.random(n) < 0.5
    inputs["mission_out"][:, ::3] = rules.SUCCESS  # some envs reach and follow

    @jax.jit
    def jax_step(state, m, s, motion, seen, w, h):
        return _step(state, m, search_out=s, motion=motion, seen=seen, w=w, h=h,
                     follow=jnp.asarray(follow), num_subgoals=2, xp=jnp)  # fmt: skip

    state_np, state_jx = ex.initial_state((n,)), ex.initial_state((n,), jnp)
    for t in range(steps):
        args = [inputs[k][t] for k in ("mission_out", "search_out", "motion", "seen", "w", "h")]
        state_np, cmd_np, ev_np = _step(state_np, args[0], search_out=args[1], motion=args[2],
                                        seen=args[3], w=args[4], h=args[5], follow=follow,
                                        num_subgoals=2)  # fmt: skip
        state_jx, cmd_jx, ev_jx = jax_step(state_jx, *args)
        for a, b in zip(state_np + ev_np, state_jx + ev_jx):
            np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
        np.testing.assert_allclose(cmd_np, cmd_jx)
    assert state_np.done.any() and (~state_np.done).any()  # both branches were exercised
