"""The plain-MuJoCo robot of the runtime: observation, control, safety, rendering,
and parity with the MJX env.

Until trained policies ship, a policy of random weights in the real file format
drives the robot. The parity test compiles the Go2 env's reset and step once.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

# Import the runtime robot first: on a display-less machine it selects MuJoCo's EGL
# back-end before anything else imports mujoco.
from lovon_jax.runtime import mujoco_robot as mr  # isort: skip

import mujoco
import numpy as np
import pytest
from locomotion_helpers import save_random_policy

from lovon_jax import robots
from lovon_jax.eval.locomotion import command_sweep
from lovon_jax.runtime.locomotion_policy import (
    POLICY_FIELDS,
    PolicyFileError,
    load_policy,
    policy_action,
)

SHIPPED_GO2 = Path(robots.robot_dir("go2")) / "policy"

# MJX (float32, impl="jax") and MuJoCo's C engine (float64) agree to rounding at
# first and drift apart slowly, fastest at foot impacts. Measured worst case over
# the first 25 control steps (0.5 s), 3 robots x 6 random policies and starts:
# base_ang_vel 2.1e-3 rad/s, gravity 1.2e-5, joint_pos 1.1e-4 rad, joint_vel
# 1.5e-2 rad/s; command and last_action exact. The tolerances are about 4x those.
PARITY_STEPS = 25
PARITY_ATOL = {
    "base_ang_vel": 1e-2,
    "gravity": 1e-4,
    "command": 1e-6,
    "joint_pos": 5e-4,
    "joint_vel": 6e-2,
    "last_action": 1e-6,
}


@pytest.fixture(scope="module")
def policy_dir(tmp_path_factory) -> Path:
    return save_random_policy(
        tmp_path_factory.mktemp("policy") / "go2", "go2", gain=0.5
    )


@pytest.fixture(scope="module")
def robot(policy_dir):
    with mr.MujocoRobot.from_policy_dir(policy_dir) as sim:
        yield sim


def test_the_robot_runtime_leaves_jax_out(policy_dir) -> None:
    code = (
        "import sys\n"
        "from lovon_jax.runtime.mujoco_robot import MujocoRobot\n"
        f"robot = MujocoRobot.from_policy_dir({str(policy_dir)!r})\n"
        "robot.set_command(0.5, 0.0, 0.0)\n"
        "for _ in range(5):\n"
        "    robot.step()\n"
        "roots = {m.split('.')[0] for m in sys.modules}\n"
        "bad = sorted(roots & {'jax', 'jaxlib', 'flax', 'brax'})\n"
        "assert not bad, bad\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)


def test_observation_layout_and_fall_limits_are_the_envs() -> None:
    from lovon_jax.envs import locomotion_config as env_layout
    from lovon_jax.envs.locomotion_config import EnvConfig, obs_layout
    from lovon_jax.runtime import locomotion_policy as runtime_layout

    assert runtime_layout.POLICY_FIELDS == env_layout.POLICY_FIELDS
    assert runtime_layout.LIN_VEL_FIELD == env_layout.LIN_VEL_FIELD
    assert tuple(obs_layout(12, 4, policy_lin_vel=True).policy) == (
        runtime_layout.LIN_VEL_FIELD, *runtime_layout.POLICY_FIELDS)  # fmt: skip
    for lin_vel in (False, True):
        assert runtime_layout.layout_fields(lin_vel) == env_layout.policy_fields(lin_vel)
    default = EnvConfig()
    config = mr.MujocoRobotConfig()
    assert config.max_tilt_deg == default.max_tilt_deg
    assert config.min_height_fraction == default.min_height_fraction
    env_dict = {"max_tilt_deg": 30.0, "min_height_fraction": 0.7, "rewards": {}}
    assert mr.MujocoRobotConfig.from_env(env_dict).max_tilt_deg == 30.0
    assert obs_layout(12, 4).policy_size == 45


def test_observation_at_home(robot) -> None:
    robot.reset()
    robot.set_command(0.3, -0.2, 0.5)
    obs = robot.observation()
    assert obs.shape == (45,) and obs.dtype == np.float32
    np.testing.assert_allclose(obs[0:3], 0.0, atol=1e-9)  # at rest
    assert obs[5] < -0.99 and abs(np.linalg.norm(obs[3:6]) - 1.0) < 1e-6
    np.testing.assert_allclose(obs[6:9], [0.3, -0.2, 0.5], rtol=1e-6)
    np.testing.assert_allclose(obs[9:21], 0.0, atol=1e-6)  # the default pose
    np.testing.assert_allclose(obs[21:], 0.0)
    state = robot.state()
    assert not state.fallen and state.time == 0.0
    assert state.position[2] == pytest.approx(robot.spec.standing_height, abs=1e-3)


def test_commands_are_clamped_and_non_finite_stops(robot) -> None:
    spec = robot.spec
    clamped = robot.set_command(5.0, -5.0, 0.2)
    np.testing.assert_allclose(
        clamped, [spec.command_high[0], spec.command_low[1], 0.2]
    )
    assert robot.set_command(math.nan, 0.1, 0.1).tolist() == [0.0, 0.0, 0.0]
    assert robot.set_command(0.5, math.inf, 0.0).tolist() == [0.0, 0.0, 0.0]
    with pytest.raises(ValueError, match="command"):
        mr.safe_command((1.0, 2.0), np.zeros(3), np.ones(3))


def test_non_finite_actions_hold_the_default_pose(robot) -> None:
    robot.reset()
    action = np.full(12, 0.1)
    action[[2, 7]] = [math.nan, -math.inf]
    state = robot.step(action)
    assert state.nonfinite_actions == 2
    assert state.action[2] == 0.0 and state.action[7] == 0.0 and state.action[0] == 0.1
    np.testing.assert_allclose(robot.data.ctrl[2], robot.spec.default_pose[2])
    with pytest.raises(ValueError, match="12 entries"):
        robot.step(np.zeros(11))
    assert robot.reset().nonfinite_actions == 0


def test_step_rate_and_policy_control(robot) -> None:
    robot.reset()
    robot.set_command(0.5, 0.0, 0.0)
    assert robot.n_substeps == 5 and robot.control_dt == pytest.approx(0.02)
    for _ in range(50):
        state = robot.step()
    assert state.time == pytest.approx(1.0)
    for field in ("position", "quat", "lin_vel", "lin_vel_world", "ang_vel", "action"):
        assert np.isfinite(getattr(state, field)).all(), field
    assert np.abs(state.action).max() <= 1.0  # tanh
    world = np.zeros(3)
    mujoco.mju_rotVecQuat(world, state.lin_vel, state.quat)
    np.testing.assert_allclose(state.lin_vel_world, world, atol=1e-9)
    assert -math.pi <= state.yaw <= math.pi


def test_falls_and_divergence_are_reported(robot, tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)  # MuJoCo writes MUJOCO_LOG.TXT on a divergence
    rolled = robot.model.key("home").qpos.copy()
    rolled[3:7] = [
        math.cos(math.pi / 4),
        math.sin(math.pi / 4),
        0.0,
        0.0,
    ]  # 90 deg roll
    assert robot.reset(qpos=rolled).fallen
    robot.reset()
    robot.data.qvel[0] = math.nan
    state = robot.step(np.zeros(12))
    assert state.diverged and state.fallen
    assert not robot.reset().diverged


def test_bad_policies_are_refused(tmp_path, policy_dir) -> None:
    with pytest.raises(robots.UnknownRobotError):
        mr.MujocoRobot("go3")
    with pytest.raises(PolicyFileError, match="is missing"):
        mr.MujocoRobot.from_policy_dir(tmp_path / "nothing")
    b2 = save_random_policy(tmp_path / "b2", "b2")
    with pytest.raises(PolicyFileError, match="cannot drive robot 'go2'"):
        mr.MujocoRobot("go2", load_policy(b2))
    with pytest.raises(PolicyFileError, match="cannot drive"):
        mr.MujocoRobot.from_policy_dir(b2, robot="go2")
    edited = save_random_policy(tmp_path / "edited", "go2")
    meta = json.loads((edited / "policy.json").read_text())
    meta["default_pose"][0] += 0.2
    (edited / "policy.json").write_text(json.dumps(meta))
    with pytest.raises(PolicyFileError, match="default_pose"):
        mr.MujocoRobot.from_policy_dir(edited)
    corrupt = save_random_policy(tmp_path / "corrupt", "go2")
    with open(corrupt / "policy.safetensors", "r+b") as f:
        f.seek(-4, 2)
        f.write(b"\x00\x01\x02\x03")
    with pytest.raises(PolicyFileError, match="checksum"):
        mr.MujocoRobot.from_policy_dir(corrupt)
    no_policy = mr.MujocoRobot("go2")
    with pytest.raises(ValueError, match="no locomotion policy"):
        no_policy.step()
    for fields, match in (
        (["base_lin_vel", "gravity"], "not a layout"),  # unknown order
        (["base_lin_vel", *POLICY_FIELDS], "make 48 numbers"),  # a blind policy's tensors
    ):
        relabelled = save_random_policy(tmp_path / f"fields{len(fields)}", "go2")
        meta = json.loads((relabelled / "policy.json").read_text())
        (relabelled / "policy.json").write_text(json.dumps({**meta, "observation_fields": fields}))
        with pytest.raises(PolicyFileError, match=match):
            load_policy(relabelled)


def test_a_policy_that_sees_its_velocity_observes_it_first(tmp_path) -> None:
    """A policy trained with ``EnvConfig.policy_lin_vel`` gets 48 numbers: the base-frame
    linear velocity, then the 45 of a blind one, from the same state."""
    seeing = mr.MujocoRobot.from_policy_dir(save_random_policy(tmp_path / "sees", "go2", lin_vel=True))
    blind = mr.MujocoRobot("go2")
    qvel = np.zeros(seeing.model.nv)
    qvel[0:3] = [0.4, -0.2, 0.1]  # world frame
    qpos = seeing.model.key("home").qpos.copy()
    qpos[3:7] = [math.cos(0.4), 0.0, 0.0, math.sin(0.4)]  # yawed 0.8 rad
    for robot in (seeing, blind):
        robot.reset(qpos, qvel)
        robot.set_command(0.3, 0.0, 0.2)
    obs = seeing.observation()
    assert obs.shape == (48,) and seeing.policy.sees_lin_vel
    np.testing.assert_allclose(obs[0:3], seeing.state().lin_vel, atol=1e-6)
    np.testing.assert_allclose(obs[0:3], mr.rotate_inverse(qvel[0:3], qpos[3:7]), atol=1e-6)
    assert abs(obs[1]) > 0.1  # the yaw turns the world's x, y into the base's
    np.testing.assert_array_equal(obs[3:], blind.observation())
    assert seeing.step().time > 0.0
    seeing.close()
    blind.close()


def test_render_front_and_tracking_cameras(robot) -> None:
    robot.reset()
    spec = robot.spec.camera
    front = robot.render()
    assert front.shape == (spec["height"], spec["width"], 3) and front.dtype == np.uint8
    assert front.std() > 5.0  # the checkered floor, not a blank image
    track = robot.render(mr.TRACKING_CAMERA, 160, 120)
    assert track.shape == (120, 160, 3) and track.std() > 5.0
    with pytest.raises(ValueError, match="no camera"):
        robot.render("rear")
    with pytest.raises(ValueError, match="offscreen buffer"):
        robot.render(width=4000, height=100)


def test_mujoco_matches_the_mjx_env(policy_dir) -> None:
    """Same start, same actions: the same observations to the measured tolerance."""
    import jax
    import jax.numpy as jnp
    from lovon_jax.envs.locomotion import EnvConfig, make_env

    nominal = EnvConfig(
        noise_level=0.0,
        push_max_speed=0.0,
        friction_scale_range=(1.0, 1.0),
        mass_scale_range=(1.0, 1.0),
        added_base_mass_range=(0.0, 0.0),
        kp_scale_range=(1.0, 1.0),
        kd_scale_range=(1.0, 1.0),
    )
    env = make_env("go2", nominal)
    fast = {"xla_backend_optimization_level": 0}
    reset = jax.jit(env.reset, compiler_options=fast)
    step = jax.jit(env.step, compiler_options=fast)
    policy = load_policy(policy_dir)
    worst = dict.fromkeys(PARITY_ATOL, 0.0)
    for seed in range(3):
        state = reset(jax.random.key(seed))
        sim = mr.MujocoRobot("go2", policy)
        sim.reset(
            np.asarray(state.data.qpos, float), np.asarray(state.data.qvel, float)
        )
        sim.set_command(*np.asarray(state.command))
        np.testing.assert_allclose(sim.observation(), state.obs["policy"], atol=1e-6)
        for _ in range(PARITY_STEPS):
            action = np.asarray(policy_action(policy, np.asarray(state.obs["policy"])))
            state = step(state, jnp.asarray(action))
            sim_state = sim.step(action)
            gap = np.abs(sim.observation() - np.asarray(state.obs["policy"]))
            for name, where in env.layout.policy.items():
                worst[name] = max(worst[name], float(gap[where].max()))
            assert sim_state.fallen == bool(state.terminated)
    for name, atol in PARITY_ATOL.items():
        assert worst[name] <= atol, (name, worst[name], atol)


def test_shipped_go2_policy_walks() -> None:
    """The shipped Go2 policy walks 10 s at 0.5 m/s forward on plain MuJoCo (CPU)."""
    seconds, speed, settle_s = 10.0, 0.5, 1.0
    with mr.MujocoRobot.from_policy_dir(SHIPPED_GO2) as sim:
        start = sim.reset().position
        sim.set_command(speed, 0.0, 0.0)
        steps = round(seconds / sim.control_dt)
        forward = []
        for i in range(steps):
            state = sim.step()
            assert not state.fallen, f"fell at t = {state.time:.2f} s"
            if (i + 1) * sim.control_dt > settle_s:
                forward.append(state.lin_vel[0])
    distance = float(np.linalg.norm(state.position[:2] - start[:2]))
    error = float(np.mean(np.abs(np.asarray(forward) - speed)))
    assert distance >= 4.0, distance
    assert error <= 0.1, error


# (robot, command, tolerance on the commanded axis' mean, m/s or rad/s): LOVON's search
# turns on the spot, its approach walks forward; the quadrupeds also step back and aside.
# Slow turns both ways: a policy that stands still at 0.2 rad/s (one Go2 refinement did,
# and lost 11 points of multigoal success to searches that did not turn) fails here.
SHIPPED_MOVES = [
    ("go2", (0.0, 0.0, 0.3), 0.075),
    ("go2", (0.0, 0.0, 0.2), 0.075),
    ("go2", (0.0, 0.0, -0.2), 0.075),
    ("b2", (0.0, 0.0, 0.2), 0.1),
    ("b2", (0.0, 0.0, -0.2), 0.1),
    ("h1_2", (0.0, 0.0, 0.2), 0.05),
    ("h1_2", (0.0, 0.0, -0.2), 0.05),
    ("go2", (-0.5, 0.0, 0.0), 0.075),
    ("go2", (0.0, 0.3, 0.0), 0.075),
    ("b2", (0.5, 0.0, 0.0), 0.1),
    ("b2", (0.0, 0.0, 0.3), 0.1),
    ("b2", (-0.5, 0.0, 0.0), 0.1),
    ("h1_2", (0.0, 0.0, 0.3), 0.05),
    ("h1_2", (0.5, 0.0, 0.0), 0.15),
]


@pytest.mark.parametrize("robot_name, command, tolerance", SHIPPED_MOVES)
def test_shipped_policies_follow_turns_and_steps(robot_name, command, tolerance) -> None:
    """Each shipped policy follows the command for 10 s on plain MuJoCo without falling:
    the commanded axis' mean after 1 s is within ``tolerance``, the others stay small."""
    axis = int(np.flatnonzero(command)[0])
    policy_dir = Path(robots.robot_dir(robot_name)) / "policy"
    (row,) = command_sweep(policy_dir, [command], seconds=10.0, settle_s=1.0)
    assert not row["fell"], f"{command}: fell"
    mean = np.asarray(row["achieved"])
    assert abs(mean[axis] - command[axis]) <= tolerance, mean
    assert np.all(np.abs(np.delete(mean, axis)) <= 0.15), mean
