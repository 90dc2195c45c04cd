"""The navigation env: a short kinematic rollout with the rule teacher, bad policy
outputs, collisions, the teacher's labels, and a 2-scene full-physics rollout."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from locomotion_helpers import save_random_policy
from lovon_jax.envs import navigation as nav
from lovon_jax.envs import scenes

from lovon_jax import rules, text
from lovon_jax.config import ConfigError
from lovon_jax.vocab import load_vocabulary

VOCAB = load_vocabulary()
TOKENIZER = text.Tokenizer.from_vocabulary(VOCAB)
STEPS = 300


@pytest.fixture(scope="module")
def kinematic():
    batch, _ = scenes.generate_scenes("go2", "heldout", "static", 4, 0, VOCAB, TOKENIZER)
    env = nav.make_nav_env("go2")
    keys = jax.random.split(jax.random.PRNGKey(0), 4)
    final, trace = nav.make_rollout(env, nav.rules_policy, STEPS, record=True)(jax.tree.map(jnp.asarray, batch), keys)
    return env, batch, final, trace


def test_the_rule_teacher_finds_targets_in_a_short_kinematic_rollout(kinematic) -> None:
    env, _batch, final, trace = kinematic
    success = np.asarray(nav.episode_success(final))
    assert success.sum() >= 2, final.stats
    assert np.all(np.asarray(final.stats["invalid"]) == 0) and np.all(np.asarray(final.stats["nonfinite"]) == 0)
    done = np.asarray(final.stats["done_step"])
    assert np.all(done[success] > 0) and np.all(np.asarray(final.stats["reach_step"])[success] == done[success])
    for leaf in jax.tree.leaves(final.obs):
        assert np.isfinite(np.asarray(leaf, np.float64)).all()
    # the teacher reports exactly the rules' labels of what the policy saw (here: the same rules)
    np.testing.assert_array_equal(trace["teacher_mission"], trace["action_mission"])
    np.testing.assert_allclose(trace["teacher_motion"], trace["motion"])
    velocity = trace["velocity"]
    # the command is clamped to the spec: the lagged velocity never leaves the ranges
    assert np.all(np.asarray(velocity) <= env.command_high + 1e-5)
    assert np.all(np.asarray(velocity) >= env.command_low - 1e-5)
    assert np.asarray(final.stats["searches"])[success].min() >= 1  # every task starts with a search


def test_running_off_the_instructed_speed_costs_reward(kinematic) -> None:
    env, batch, final, _ = kinematic
    # the rule teacher walks at the instruction's speed: no error while running
    assert float(np.sum(final.stats["running_steps"])) > 0
    np.testing.assert_allclose(np.asarray(final.stats["speed_error_sum"]), 0.0, atol=1e-5)
    scene = _single(batch)
    free = nav.make_nav_env("go2", nav.NavConfig(rewards=nav.NavRewardConfig(speed=0.0)))
    state = env.reset(scene, jax.random.PRNGKey(0))
    state = state.replace(obs={**state.obs, "mission_in": jnp.int32(rules.RUNNING)})  # a running step
    fast = float(scene.speed_c[0]) / 100 + 0.2
    action = nav.NavAction(jnp.asarray([fast, 0.0, 0.0]), jnp.int32(rules.RUNNING), jnp.int32(0))
    charged, uncharged = jax.jit(env.step)(state, action), jax.jit(free.step)(state, action)
    assert float(charged.stats["speed_error_sum"]) == pytest.approx(0.2, abs=1e-5)
    expected = env.config.rewards.speed * 0.2 * env.config.control_dt
    assert float(charged.reward - uncharged.reward) == pytest.approx(expected, abs=1e-5)


def test_a_followed_person_out_of_the_tracking_sector_costs_reward() -> None:
    batch, _ = scenes.generate_scenes("go2", "heldout", "moving", 1, 0, VOCAB, TOKENIZER)
    scene = _single(batch)
    assert bool(scene.follow[0])
    person = np.asarray(scene.object_pos[int(scene.goal_object[0]), :2])
    start = np.asarray(scene.start)
    toward = float(np.arctan2(*(person - start[:2])[::-1]))
    still = nav.NavAction(jnp.zeros(3), jnp.int32(rules.SEARCHING_1), jnp.int32(0))
    reward, cost = {}, -1.0
    for charged in (True, False):
        env = nav.make_nav_env("go2", nav.NavConfig(rewards=nav.NavRewardConfig(tracking=cost if charged else 0.0)))
        for facing, yaw in ((True, toward), (False, toward + np.pi)):
            state = env.reset(scene.replace(start=jnp.asarray([start[0], start[1], yaw])), jax.random.PRNGKey(0))
            reward[charged, facing] = float(jax.jit(env.step)(state, still).reward)
    # facing the person costs nothing; turned away costs `tracking` per second
    assert reward[True, True] == pytest.approx(reward[False, True], abs=1e-6)
    assert reward[True, False] - reward[False, False] == pytest.approx(cost * nav.NavConfig().control_dt, abs=1e-5)


def test_the_first_observation_is_a_new_mission(kinematic) -> None:
    env, batch, _, _ = kinematic
    state = env.reset(jax.tree.map(lambda x: jnp.asarray(x[0]), batch), jax.random.PRNGKey(1))
    assert not bool(state.obs["same"]) and int(state.obs["detected_class"]) == -1
    assert not np.array_equal(np.asarray(state.obs["prev_ids"]), np.asarray(state.obs["cur_ids"]))
    assert int(state.teacher.mission_state) == rules.SEARCHING_1  # rule 1
    assert set(state.obs) >= {"prev_ids", "cur_ids", "conf", "cx", "cy", "w", "h", "mission_in", "search_in"}


def _single(batch, i=0):
    return jax.tree.map(lambda x: jnp.asarray(x[i]), batch)


def test_bad_policy_outputs_stop_the_robot_and_are_counted(kinematic) -> None:
    env, batch, _, _ = kinematic
    step = jax.jit(env.step)
    state = env.reset(_single(batch), jax.random.PRNGKey(0))
    bad = nav.NavAction(jnp.asarray([jnp.nan, 0.0, 0.0]), jnp.int32(rules.RUNNING), jnp.int32(0))
    after = step(state, bad)
    assert float(after.stats["nonfinite"]) == 1 and np.allclose(after.pose, state.pose)
    invalid = nav.NavAction(jnp.asarray([0.5, 0.0, 0.0]), jnp.int32(9), jnp.int32(0))
    after = step(state, invalid)
    assert float(after.stats["invalid"]) == 1 and int(after.executor.mission) == int(state.executor.mission)


def test_walls_stop_the_base_and_a_collision_counts_once(kinematic) -> None:
    env, batch, _, _ = kinematic
    scene = _single(batch)
    x1 = float(scene.bounds[2])
    start = jnp.asarray([x1 - env.radius - 0.05, float(scene.bounds[3]) / 2, 0.0])  # facing the east wall
    state = env.reset(scene.replace(start=start), jax.random.PRNGKey(0))
    forward = nav.NavAction(jnp.asarray([1.0, 0.0, 0.0]), jnp.int32(rules.RUNNING), jnp.int32(0))
    step = jax.jit(env.step)
    for _ in range(10):
        state = step(state, forward)
    assert float(state.pose[0]) <= x1 - env.radius + 1e-3
    assert float(state.stats["collisions"]) == 1.0 and np.isfinite(float(state.reward))


def test_a_step_that_grazes_a_wall_slides_along_it(kinematic) -> None:
    env, batch, _, _ = kinematic
    scene = _single(batch)
    x1, y_mid = float(scene.bounds[2]), float(scene.bounds[3]) / 2
    start = jnp.asarray([x1 - env.radius - 0.05, y_mid, np.pi / 4])  # walking north-east into the east wall
    state = env.reset(scene.replace(start=start), jax.random.PRNGKey(0))
    forward = nav.NavAction(jnp.asarray([1.0, 0.0, 0.0]), jnp.int32(rules.RUNNING), jnp.int32(0))
    step = jax.jit(env.step)
    for _ in range(10):
        state = step(state, forward)
    assert float(state.pose[0]) <= x1 - env.radius + 1e-3  # never into the wall
    assert float(state.pose[1]) > y_mid + 0.2  # but along it, northwards
    assert float(state.stats["collisions"]) == 1.0


def test_full_physics_rollout_on_two_scenes(tmp_path, kinematic) -> None:
    _, batch, _, _ = kinematic
    policy_dir = save_random_policy(tmp_path / "policy", "go2", gain=0.5)
    env = nav.make_nav_env("go2", nav.NavConfig(kinematic=False), policy_dir)
    two = jax.tree.map(lambda x: jnp.asarray(x[:2]), batch)
    rollout = nav.make_rollout(env, nav.rules_policy, 4, record=True)
    final, trace = rollout(two, jax.random.split(jax.random.PRNGKey(0), 2))
    pose, velocity = trace["pose"], trace["velocity"]
    assert np.isfinite(trace["qpos"]).all()
    # the locomotion state follows the executor's clamped command, not its own resampling
    running = ~np.asarray(final.done)
    expected = np.clip(trace["motion"][-1], env.command_low, env.command_high)
    np.testing.assert_allclose(np.asarray(final.loco.command)[running], expected[running], atol=1e-6)
    command_slice = env.physics.command_slice
    np.testing.assert_allclose(np.asarray(final.loco.obs["policy"])[running, command_slice],
                               expected[running], atol=1e-6)  # fmt: skip
    assert env.physics.substeps == 5
    assert np.isfinite(np.asarray(pose)).all() and np.isfinite(np.asarray(velocity)).all()
    assert set(final.obs) == set(env.reset(_single(batch), jax.random.PRNGKey(0)).obs)
    assert np.all(np.asarray(final.stats["falls"]) <= 1)  # a fall ends the episode
    assert np.all(np.asarray(final.done)[np.asarray(final.stats["falls"]) > 0])
    # the base starts where the scene says
    np.testing.assert_allclose(np.asarray(pose)[0, :, :2], np.asarray(two.start)[:, :2], atol=0.2)


def test_physics_mode_needs_a_policy(tmp_path) -> None:
    with pytest.raises(FileNotFoundError, match="locomotion policy"):
        nav.make_nav_env("go2", nav.NavConfig(kinematic=False), tmp_path / "nothing")


def _teacher_obs(mission_in, search_in, cx, detected=True, same=True):
    """Batched L2MM inputs: a target (class 0) far away (a small box), or no detection."""
    n = len(mission_in)
    full = lambda v, dtype=jnp.int32: jnp.full((n,), v, dtype)  # noqa: E731
    return {"same": jnp.full((n,), same), "detected_class": full(0 if detected else -1), "target_class": full(0),
            "conf": full(80 if detected else 0), "cx": jnp.asarray(cx, jnp.int32), "w": full(5), "h": full(10),
            "w_threshold_c": full(30), "h_threshold_c": full(60), "speed_c": full(40),
            "mission_in": jnp.asarray(mission_in, jnp.int32), "search_in": jnp.asarray(search_in, jnp.int32)}  # fmt: skip


def test_the_follow_teacher_departs_from_the_rules_only_where_documented() -> None:
    h1, h0 = rules.HAD_SEARCHING_1, rules.HAD_SEARCHING_0
    # running with the box right / left of centre; searching left with the box far right; success off-centre
    obs = _teacher_obs([rules.RUNNING, rules.RUNNING, rules.SEARCHING_1, rules.SUCCESS], [h0, h1, h1, h1],
                       [70, 30, 90, 70])  # fmt: skip
    plain, follow = nav.teacher_labels(obs), nav.follow_teacher_labels(obs)
    # side memory: the search state names the box's side (rules: kept)
    assert list(np.asarray(plain.search_state[:2])) == [h0, h1]
    assert list(np.asarray(follow.search_state[:2])) == [h1, h0]
    np.testing.assert_array_equal(follow.mission_state[:2], plain.mission_state[:2])  # still running
    # a search that sees the box far right turns right (rules: keeps turning left)
    assert int(plain.mission_state[2]) == rules.SEARCHING_1
    assert (int(follow.mission_state[2]), int(follow.search_state[2])) == (rules.SEARCHING_0, h0)
    # searching turns at 0.6 rad/s; in success the robot turns to face the target (rules: stands)
    assert float(plain.motion[2, 2]) == pytest.approx(rules.SEARCH_YAW_RATE)
    assert float(follow.motion[2, 2]) == pytest.approx(nav.FOLLOW_SEARCH_YAW_RATE)
    assert float(plain.motion[3, 2]) == 0.0
    assert float(follow.motion[3, 2]) == pytest.approx(-rules.CENTRING_GAIN * 0.2)
    np.testing.assert_allclose(follow.motion[:2], plain.motion[:2])  # running motion unchanged
    # without a detection the rules hold everywhere but the search turn's rate
    lost = _teacher_obs([rules.RUNNING, rules.RUNNING, rules.SUCCESS], [h1, h0, h1], [0, 0, 0], detected=False)
    plain, follow = nav.teacher_labels(lost), nav.follow_teacher_labels(lost)
    np.testing.assert_array_equal(follow.mission_state, plain.mission_state)
    np.testing.assert_array_equal(follow.search_state, plain.search_state)
    np.testing.assert_allclose(follow.motion, plain.motion)


def test_the_env_labels_with_the_configured_teacher(kinematic) -> None:
    _env, batch, _, _ = kinematic
    scene = _single(batch)
    target = VOCAB.class_names[int(scene.query_class[0])]
    other = next(c for c in VOCAB.class_names if c != target)
    searching = nav.NavAction(jnp.zeros(3), jnp.int32(rules.SEARCHING_1), jnp.int32(rules.HAD_SEARCHING_1))
    teachers = {}
    for followed in (target, other):  # the departures apply where the instruction names a followed class
        env = nav.make_nav_env("go2", nav.NavConfig(teacher="follow", followed_classes=(followed,)))
        stepped = jax.jit(env.step)(env.reset(scene, jax.random.PRNGKey(0)), searching)
        teachers[followed] = stepped.teacher
    np.testing.assert_allclose(teachers[target].motion, nav.follow_teacher_labels(stepped.obs).motion)
    assert float(teachers[target].motion[2]) == pytest.approx(nav.FOLLOW_SEARCH_YAW_RATE)  # still searching, unseen
    np.testing.assert_allclose(teachers[other].motion, nav.teacher_labels(stepped.obs).motion)
    assert float(teachers[other].motion[2]) == pytest.approx(rules.SEARCH_YAW_RATE)
    with pytest.raises(ConfigError, match="unknown teacher 'oracle'"):
        nav.NavConfig(teacher="oracle")
    with pytest.raises(ConfigError, match="'unicorn' not among the vocabulary's classes"):
        nav.make_nav_env("go2", nav.NavConfig(teacher="follow", followed_classes=("unicorn",)))


def test_the_physics_base_gives_a_walking_policy_the_observations_it_was_trained_on(tmp_path) -> None:
    from lovon_jax.envs.navigation_physics import PhysicsBase
    from lovon_jax.runtime.locomotion_policy import save_random_policy

    seeing = save_random_policy(tmp_path / "sees", "go2", lin_vel=True)
    assert PhysicsBase("go2", 0.1, seeing).env.layout.policy_size == 48
    assert PhysicsBase("go2", 0.1, save_random_policy(tmp_path / "blind", "go2")).env.layout.policy_size == 45
