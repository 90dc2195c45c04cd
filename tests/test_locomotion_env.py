"""The MJX velocity-tracking env: sizes, physics sanity, rewards, termination, DR.

CPU MJX compiles are slow, so the file compiles four physics functions in all: Go2's
vmapped ``reset`` and ``autoreset_step`` (shared by every Go2 test through a
module fixture) and one fused reset+step for each of B2 and H1-2.
"""

from __future__ import annotations

import dataclasses
import math
import types

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from lovon_jax.envs import locomotion as loco
from lovon_jax.envs import locomotion_physics as physics
from lovon_jax.envs import locomotion_rewards as rw
from lovon_jax.envs.locomotion import EnvConfig, make_env

from lovon_jax import robots

BATCH = 3
# Compiling MJX takes half as long on the CPU without XLA's backend optimisations,
# and these tests only run a handful of steps.
FAST_COMPILE = {"xla_backend_optimization_level": 0}
SIZES = {"go2": (45, 57), "b2": (45, 57), "h1_2": (45, 55)}  # (policy, critic)


def _finite(tree) -> bool:
    return all(bool(jnp.isfinite(x).all()) for x in jax.tree.leaves(tree))


def _at(tree, i: int):
    return jax.tree.map(lambda x: x[i], tree)


@pytest.fixture(scope="module")
def go2():
    """Go2 without pushes, its jitted batched reset and autoreset step."""
    env = make_env("go2", EnvConfig(push_max_speed=0.0))
    reset = jax.jit(jax.vmap(env.reset), compiler_options=FAST_COMPILE)
    step = jax.jit(jax.vmap(env.autoreset_step), compiler_options=FAST_COMPILE)
    zeros = jnp.zeros((BATCH, env.action_size))
    state = reset(jax.random.split(jax.random.key(0), BATCH))
    return types.SimpleNamespace(
        env=env, reset=reset, step=step, zeros=zeros, state=state
    )


def test_a_policy_that_sees_its_velocity_gets_it_first():
    """``policy_lin_vel``: the policy's observation begins with the base-frame linear
    velocity (noise-free here), then the blind policy's fields; the critic keeps its size."""
    from lovon_jax.runtime.mujoco_robot import rotate_inverse

    env = make_env("go2", EnvConfig(policy_lin_vel=True, noise_level=0.0))
    assert env.observation_size == {"policy": (48,), "critic": (57,)}
    assert tuple(env.layout.policy) == ("base_lin_vel", *loco.POLICY_FIELDS)
    state = jax.jit(jax.vmap(env.reset), compiler_options=FAST_COMPILE)(
        jax.random.split(jax.random.key(1), BATCH)
    )
    policy = np.asarray(state.obs["policy"])
    qpos, qvel = np.asarray(state.data.qpos), np.asarray(state.data.qvel)
    for i in range(BATCH):
        np.testing.assert_allclose(policy[i, 0:3], rotate_inverse(qvel[i, 0:3], qpos[i, 3:7]), atol=1e-5)
    np.testing.assert_allclose(policy[:, 3:6], qvel[:, 3:6], atol=1e-6)  # base_ang_vel
    np.testing.assert_allclose(policy[:, 9:12], np.asarray(state.command), atol=1e-6)
    assert np.abs(policy[:, 0:2]).max() > 0.01  # reset's velocity noise: the check can fail


def _standing(go2, state):
    """``state`` at the exact home pose, at rest, nominal physics, zero command."""
    home_qpos = robots.load_model("go2").key("home").qpos
    home = jnp.tile(jnp.asarray(home_qpos, jnp.float32), (BATCH, 1))
    one, zero = jnp.ones(BATCH), jnp.zeros(BATCH)
    domain = loco.DomainParams(
        friction_scale=one,
        mass_scale=one,
        added_base_mass=zero,
        kp_scale=one,
        kd_scale=one,
    )
    data = state.data.replace(qpos=home, qvel=jnp.zeros_like(state.data.qvel))
    return state.replace(data=data, domain=domain, command=jnp.zeros((BATCH, 3)))


def test_go2_reset_and_step_sizes(go2):
    policy, critic = SIZES["go2"]
    assert go2.env.observation_size == {"policy": (policy,), "critic": (critic,)}
    assert go2.state.obs["policy"].shape == (BATCH, policy)
    assert go2.state.obs["critic"].shape == (BATCH, critic)
    nxt = go2.step(go2.state, go2.zeros)
    assert nxt.obs["policy"].shape == (BATCH, policy)
    assert _finite(nxt.obs) and _finite(nxt.reward) and _finite(nxt.metrics)
    assert set(nxt.metrics) == set(go2.state.metrics) == set(loco.METRIC_NAMES)
    assert nxt.step_count.tolist() == [1] * BATCH


def test_reset_observation_layout(go2):
    layout, state = go2.env.layout, go2.state
    assert layout.critic["feet_contact"] == slice(53, 57)
    critic = np.asarray(state.obs["critic"])
    np.testing.assert_allclose(
        critic[:, layout.critic["domain"]],
        np.asarray(jax.vmap(lambda d: d.as_array())(state.domain)),
    )
    np.testing.assert_array_equal(critic[:, layout.critic["feet_contact"]], 1.0)
    np.testing.assert_allclose(critic[:, layout.critic["command"]], state.command)
    gravity = critic[:, layout.critic["gravity"]]
    np.testing.assert_allclose(np.linalg.norm(gravity, axis=-1), 1.0, atol=1e-5)
    assert (gravity[:, 2] < -0.99).all()  # the home pose is nearly level
    # the noiseless policy fields lead the critic observation
    noise = np.asarray(state.obs["policy"]) - critic[:, : layout.policy_size]
    assert np.abs(noise[:, layout.policy["command"]]).max() == 0.0
    assert 0.0 < np.abs(noise[:, layout.policy["joint_vel"]]).max() <= 1.5


@pytest.mark.parametrize("robot", ["b2", "h1_2"])
def test_other_robots_reset_and_step(robot):
    env = make_env(robot, EnvConfig())
    n_feet = len(robots.load_spec(robot).foot_names)

    def reset_and_step(keys):
        state = jax.vmap(env.reset)(keys)
        return jax.vmap(env.step)(state, jnp.zeros((BATCH, env.action_size)))

    reset_and_step = jax.jit(reset_and_step, compiler_options=FAST_COMPILE)
    state = reset_and_step(jax.random.split(jax.random.key(1), BATCH))
    policy, critic = SIZES[robot]
    assert state.obs["policy"].shape == (BATCH, policy)
    assert state.obs["critic"].shape == (BATCH, critic)
    assert state.feet_air_time.shape == (BATCH, n_feet)
    assert _finite(state.obs) and _finite(state.reward) and _finite(state.data.qpos)
    assert not state.terminated.any()


def test_go2_stands_for_one_second_at_the_default_pose(go2):
    state = _standing(go2, go2.state)
    for _ in range(50):
        state = go2.step(state, go2.zeros)
        assert not state.done.any()
    gravity = state.obs["critic"][:, go2.env.layout.critic["gravity"]]
    tilt = np.degrees(np.arccos(np.clip(-np.asarray(gravity[:, 2]), -1, 1)))
    assert (tilt < 20.0).all(), tilt
    assert (state.data.qpos[:, 2] > 0.2).all(), state.data.qpos[:, 2]
    assert state.metrics["reward/feet_air_time"].tolist() == [0.0] * BATCH  # standing


def test_tracking_and_cost_terms_by_hand():
    command = jnp.array([0.5, 0.2, -0.4])
    lin_vel = jnp.array([0.3, -0.1, 0.7])
    ang_vel = jnp.array([0.1, -0.2, 0.1])
    sigma = 0.25
    got = rw._reward_tracking_lin_vel(command, lin_vel, sigma)
    assert float(got) == pytest.approx(math.exp(-(0.2**2 + 0.3**2) / sigma), rel=1e-6)
    got = rw._reward_tracking_ang_vel(command, ang_vel, sigma)
    assert float(got) == pytest.approx(math.exp(-(0.5**2) / sigma), rel=1e-6)
    assert float(rw._cost_lin_vel_z(lin_vel)) == pytest.approx(0.49)
    assert float(rw._cost_ang_vel_xy(ang_vel)) == pytest.approx(0.05)
    tilt = math.radians(30.0)
    gravity = jnp.array([math.sin(tilt), 0.0, -math.cos(tilt)])
    assert float(rw._cost_orientation(gravity)) == pytest.approx(0.25, rel=1e-6)
    torque = rw._cost_torques(jnp.array([10.0, -5.0]), jnp.array([20.0, 10.0]))
    assert float(torque) == pytest.approx(0.5)
    air = rw._reward_feet_air_time(
        jnp.array([0.8, 0.3, 0.2]), jnp.array([True, True, False]), command, 0.5, 0.1
    )
    assert float(air) == pytest.approx(0.3 - 0.2)
    still = rw._reward_feet_air_time(
        jnp.array([0.7]), jnp.array([True]), jnp.zeros(3), 0.5, 0.1
    )
    assert float(still) == 0.0
    slip = rw._cost_feet_slip(
        jnp.array([[0.1, 0.2], [3.0, 0.0]]), jnp.array([True, False])
    )
    assert float(slip) == pytest.approx(0.05)


def test_logged_rewards_match_the_terms(go2):
    env, state = go2.env, go2.state
    nxt = go2.step(state, go2.zeros)
    scales, dt = env.config.rewards.scales(), env.dt
    critic = np.asarray(nxt.obs["critic"])
    lin_vel = critic[:, env.layout.critic["base_lin_vel"]]
    error = np.sum((np.asarray(state.command)[:, :2] - lin_vel[:, :2]) ** 2, axis=-1)
    expected = (
        scales["tracking_lin_vel"]
        * dt
        * np.exp(-error / env.config.rewards.tracking_sigma)
    )
    np.testing.assert_allclose(
        nxt.metrics["reward/tracking_lin_vel"], expected, rtol=1e-4
    )
    gravity = critic[:, env.layout.critic["gravity"]]
    expected = scales["orientation"] * dt * np.sum(gravity[:, :2] ** 2, axis=-1)
    np.testing.assert_allclose(nxt.metrics["reward/orientation"], expected, rtol=1e-4)
    shaping = sum(nxt.metrics[f"reward/{t}"] for t in rw.TERMS if t != "termination")
    total = np.maximum(shaping, 0.0) + nxt.metrics["reward/termination"]
    np.testing.assert_allclose(nxt.reward, total, rtol=1e-5, atol=1e-7)


def test_tracking_by_command_sorts_the_errors_by_kind_of_command(go2):
    spec = robots.load_spec("go2")  # vx, wz in [-1, 1], vy in [-0.4, 0.4]
    low, high = jnp.asarray(spec.command_low), jnp.asarray(spec.command_high)
    lin_vel, ang_vel = jnp.asarray([0.3, 0.0, 0.05]), jnp.asarray([0.0, 0.0, 0.1])

    def kinds(command):
        by_kind = loco.tracking_by_command(jnp.asarray(command), lin_vel, ang_vel, low, high)
        return {k: float(e) for k, (e, applies) in by_kind.items() if applies}

    assert kinds([-0.9, 0.0, 0.0]) == pytest.approx({"backwards": 1.2, "fast": 1.2})
    diagonal = 0.2 * 2**0.5
    assert kinds([0.5, 0.2, 0.0]) == pytest.approx({"forward": diagonal, "sideways": diagonal})
    assert kinds([0.0, 0.0, -0.5]) == pytest.approx({"turn_in_place": 0.6})
    assert kinds([0.0, 0.0, 0.0]) == {}
    # The step logs them as masked means: value where the command's kind applies, else 0.
    command = np.asarray([[-0.5, 0.0, 0.0], [0.5, 0.3, 0.0], [0.0, 0.0, 0.5]], np.float32)
    nxt = go2.step(go2.state.replace(command=jnp.asarray(command)), go2.zeros)
    mask = {k: np.asarray(nxt.metrics[f"masked_mean/track/{k}/mask"]) for k in loco.TRACKED_COMMANDS}
    assert {k: m.tolist() for k, m in mask.items()} == {
        "forward": [0, 1, 0], "backwards": [1, 0, 0], "sideways": [0, 1, 0],
        "fast": [0, 0, 0], "turn_in_place": [0, 0, 1],
    }  # fmt: skip
    lin_vel = np.asarray(nxt.obs["critic"])[:, go2.env.layout.critic["base_lin_vel"]]
    lin_error = np.linalg.norm(lin_vel[:, :2] - command[:, :2], axis=-1)
    np.testing.assert_allclose(
        nxt.metrics["masked_mean/track/backwards/value"], mask["backwards"] * lin_error, rtol=1e-4, atol=1e-6
    )


def test_falls_terminate_and_autoreset_keeps_the_final_obs(go2):
    env, state = go2.env, _standing(go2, go2.state)
    qpos = state.data.qpos
    qpos = qpos.at[1, 3:7].set(jnp.array([0.0, 1.0, 0.0, 0.0]))  # upside down
    qpos = qpos.at[2, 2].set(0.4 * env.spec.standing_height)  # below the height limit
    state = state.replace(data=state.data.replace(qpos=qpos))
    nxt = go2.step(state, go2.zeros)
    assert nxt.terminated.tolist() == [False, True, True]
    assert not nxt.truncated.any()
    assert nxt.metrics["env/fall"].tolist() == [0.0, 1.0, 1.0]
    assert nxt.metrics["env/nonfinite"].tolist() == [0.0] * BATCH
    termination = env.config.rewards.termination * env.dt
    np.testing.assert_allclose(
        nxt.metrics["reward/termination"], [0.0, termination, termination]
    )
    gravity = env.layout.critic["gravity"]
    assert float(nxt.final_obs["critic"][1, gravity][2]) > 0.9  # the fall, upside down
    assert float(nxt.obs["critic"][1, gravity][2]) < -0.99  # the new episode, upright
    assert nxt.step_count.tolist() == [1, 0, 0]
    np.testing.assert_array_equal(nxt.final_obs["policy"][0], nxt.obs["policy"][0])


def test_scheduled_settings_drive_the_step_and_outlive_the_autoreset(go2):
    """A trainer's schedule changes the state's settings, not the program: a dearer fall
    costs what the state says, and the episodes that start after it keep its settings
    (here turns on the spot only)."""
    env, state = go2.env, _standing(go2, go2.state)
    dt, scales = env.dt, env.config.rewards.scales()
    np.testing.assert_allclose(state.scheduled.reward_scales[0], [v * dt for v in scales.values()], rtol=1e-6)
    qpos = state.data.qpos.at[:, 2].set(0.4 * env.spec.standing_height)  # every env falls
    termination = rw.TERMS.index("termination")
    scheduled = state.scheduled.replace(
        reward_scales=state.scheduled.reward_scales.at[:, termination].set(-100.0 * dt),
        turn_in_place_prob=jnp.ones(BATCH),
    )
    nxt = go2.step(state.replace(data=state.data.replace(qpos=qpos), scheduled=scheduled), go2.zeros)
    assert nxt.terminated.all()
    np.testing.assert_allclose(nxt.metrics["reward/termination"], -100.0 * dt, rtol=1e-6)
    np.testing.assert_array_equal(nxt.scheduled.reward_scales, scheduled.reward_scales)
    assert not np.asarray(nxt.command[:, :2]).any()  # the new episodes' commands: turns


def test_nonfinite_state_ends_the_episode_with_finite_outputs(go2):
    state = go2.state
    qvel = state.data.qvel.at[0, 0].set(jnp.nan)
    state = state.replace(data=state.data.replace(qvel=qvel))
    nxt = go2.step(state, go2.zeros)
    assert nxt.terminated.tolist() == [True, False, False]
    assert nxt.metrics["env/nonfinite"].tolist() == [1.0, 0.0, 0.0]
    assert nxt.metrics["env/fall"].tolist() == [0.0, 0.0, 0.0]
    assert _finite(nxt.obs) and _finite(nxt.final_obs) and _finite(nxt.reward)
    assert _finite(nxt.metrics) and _finite(nxt.data.qpos) and _finite(nxt.data.qvel)
    assert float(nxt.reward[0]) == 0.0
    assert not np.asarray(nxt.final_obs["critic"][0]).any()


def test_time_limit_truncates_and_commands_resample(go2):
    env, state = go2.env, go2.state
    counts = jnp.array([env.resample_steps - 1, env.episode_steps - 1, 3], jnp.int32)
    nxt = go2.step(_standing(go2, state).replace(step_count=counts), go2.zeros)
    assert nxt.truncated.tolist() == [False, True, False]
    assert not nxt.terminated.any()
    assert nxt.step_count.tolist() == [env.resample_steps, 0, 4]
    assert bool(jnp.any(nxt.command[0] != 0.0))  # resampled from the zero command
    assert nxt.command[2].tolist() == [0.0, 0.0, 0.0]  # kept


def test_command_sampling_includes_standing():
    spec = robots.load_spec("go2")
    low, high = jnp.asarray(spec.command_low), jnp.asarray(spec.command_high)
    keys = jax.random.split(jax.random.key(3), 4000)
    commands = np.asarray(
        jax.vmap(lambda k: loco.sample_command(k, low, high, 0.1))(keys)
    )
    zero = (commands == 0.0).all(axis=-1)
    assert 0.07 < zero.mean() < 0.13
    moving = commands[~zero]
    assert (moving >= np.asarray(low)).all() and (moving <= np.asarray(high)).all()
    assert moving.std(axis=0).min() > 0.2


def test_fast_commands_fill_the_top_of_the_range():
    spec = robots.load_spec("go2")
    low, high = jnp.asarray(spec.command_low), jnp.asarray(spec.command_high)
    keys = jax.random.split(jax.random.key(4), 2000)

    def draw(fast_prob):
        sample = lambda k: loco.sample_command(k, low, high, 0.1, 0.2, fast_prob)
        return np.asarray(jax.vmap(sample)(keys))

    uniform, fast = draw(0.0), draw(1.0)
    # The fast draws have their own key stream: without them the commands are unchanged.
    np.testing.assert_array_equal(
        uniform, np.asarray(jax.vmap(lambda k: loco.sample_command(k, low, high, 0.1, 0.2))(keys))
    )
    walking = (fast[:, :2] != 0.0).any(axis=-1)
    assert 0.6 < walking.mean() < 0.8  # zero and turn-on-the-spot commands stay as they were
    limit = np.where(fast[:, :2] >= 0.0, np.asarray(high[:2]), -np.asarray(low[:2]))
    share = np.abs(fast[:, :2] / limit).max(axis=-1)[walking]
    assert share.min() >= loco.FAST_SHARE - 1e-6 and share.max() <= 1.0 + 1e-6
    assert (fast >= np.asarray(low) - 1e-6).all() and (fast <= np.asarray(high) + 1e-6).all()
    np.testing.assert_array_equal(fast[:, 2], uniform[:, 2])  # the turn rate is not rescaled
    # Direction kept: each fast walk is its uniform draw rescaled.
    cos = (fast[walking, :2] * uniform[walking, :2]).sum(-1) / (
        np.linalg.norm(fast[walking, :2], axis=-1) * np.linalg.norm(uniform[walking, :2], axis=-1)
    )
    assert cos.min() > 1.0 - 1e-5
    with pytest.raises(ValueError, match="fast_command_prob"):
        loco.make_env("go2", dataclasses.replace(loco.EnvConfig(), fast_command_prob=1.5))


def test_domain_randomization_is_keyed(go2):
    env = go2.env
    key_a, key_b = jax.random.split(jax.random.key(7))
    state = go2.reset(jnp.stack([key_a, key_b, key_a]))
    domain = np.asarray(jax.vmap(lambda d: d.as_array())(state.domain))  # [3, 5]
    np.testing.assert_array_equal(domain[0], domain[2])
    assert (domain[0] != domain[1]).all()
    c = env.config
    for i, name in enumerate(loco.DOMAIN_FIELDS):
        lo, hi = getattr(c, f"{name}_range")
        assert (lo <= domain[:, i]).all() and (domain[:, i] <= hi).all()
    models = [env.randomized_model(_at(state.domain, i)) for i in range(BATCH)]
    for field in ("geom_friction", "body_mass", "actuator_gainprm", "actuator_biasprm"):
        a, b, a2 = (np.asarray(getattr(m, field)) for m in models)
        np.testing.assert_array_equal(a, a2)
        assert not np.array_equal(a, b), field
    trunk = robots.load_model("go2").body(env.spec.base_body).id
    expected = float(env.mjx_model.body_mass[trunk]) * domain[0, 1] + domain[0, 2]
    assert float(models[0].body_mass[trunk]) == pytest.approx(expected, rel=1e-5)
    kp = float(env.mjx_model.actuator_gainprm[0, 0])
    assert float(models[0].actuator_gainprm[0, 0]) == pytest.approx(kp * domain[0, 3])
    assert float(models[0].actuator_biasprm[0, 1]) == pytest.approx(-kp * domain[0, 3])


def test_bad_names_and_configs_are_errors():
    with pytest.raises(ValueError, match="unknown robot"):
        make_env("spot", EnvConfig())
    with pytest.raises(ValueError, match="control_dt"):
        make_env("go2", EnvConfig(control_dt=0.021))
    with pytest.raises(ValueError, match="kp_scale_range"):
        make_env("go2", EnvConfig(kp_scale_range=(1.2, 0.8)))


def test_push_kicks_the_base_only_when_due():
    qvel = jnp.arange(18.0)
    keys = jax.random.split(jax.random.key(5), 64)
    pushed = jax.vmap(lambda k: physics.push_base(qvel, k, 0.5, jnp.array(True)))(keys)
    kick = np.asarray(pushed - qvel)
    speed = np.linalg.norm(kick[:, :2], axis=-1)
    assert (speed <= 0.5 + 1e-6).all() and speed.max() > 0.3
    assert not kick[:, 2:].any()
    kept = physics.push_base(qvel, keys[0], 0.5, jnp.array(False))
    np.testing.assert_array_equal(kept, qvel)
