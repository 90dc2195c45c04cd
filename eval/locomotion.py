"""Evaluation of a locomotion policy: many episodes batched in MJX, then a report.

``lovon eval locomotion RUN`` runs ``episodes`` episodes of ``seconds`` each of
the locomotion env (``envs/locomotion.py``, jax.vmap over episodes, the steps in
one ``lax.scan``), driven by the policy's deterministic action
(``policy_action(xp=jnp)``), with one random command per episode drawn from the
robot's ranges (standing included, as in training), the run's domain
randomisation, observation noise and pushes. Measured, after the first
``settle_s`` of each episode and until a fall:

    lin_vel_error_m_s      mean |v_xy - cmd_xy| (base frame), m/s
    yaw_rate_error_rad_s   mean |w_z - cmd_wz|, rad/s
    fall_rate              share of episodes that fell (tilt, height, body contact)
    energy_per_m_J         sum over joints and steps of |tau . qdot| dt, divided by
                           the distance walked (J/m); tau and qdot are those at the
                           end of each control step (its last physics substep)

Then a sweep on plain MuJoCo (the runtime's CPU robot: no noise, no randomisation, no
pushes): each of :data:`SWEEP_COMMANDS` for ``sweep_seconds`` from the home pose, the mean
velocity after :data:`SWEEP_SETTLE_S`. It shows what the randomised episodes hide: one Go2
policy stood still at a 0.2 rad/s turn on the spot there, with the same yaw error in the
episodes as the policy before it, and its navigator's searches ran out of time.

Written to DIR (default: the stage's ``report/``): ``locomotion_eval.json``,
``report.md``, ``tracking.png`` (commanded vs achieved velocity) and
``locomotion.mp4`` (episode 0 replayed on plain MuJoCo with a tracking camera).
"""

from __future__ import annotations

from lovon_jax.runtime.headless import default_headless_gl

default_headless_gl()  # before the env imports mujoco: the video renders offscreen

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from lovon_jax.envs.locomotion import EnvConfig, LocomotionEnv, make_env
from lovon_jax.eval.locomotion_report import (
    PLOT_FILE,
    TARGETS,
    VIDEO_FILE,
    markdown_report,
    write_plot,
    write_video,
)
from lovon_jax.train.locomotion import find_locomotion_dir, load_locomotion_config

from lovon_jax import config as config_lib
from lovon_jax import robots
from lovon_jax.runtime.locomotion_policy import (
    META_FILE,
    LocomotionPolicy,
    PolicyFileError,
    load_policy,
    policy_action,
)

EVAL_FILE = "locomotion_eval.json"
REPORT_FILE = "report.md"


SWEEP_COMMANDS = (
    (0.5, 0.0, 0.0), (0.8, 0.0, 0.0), (-0.5, 0.0, 0.0), (0.0, 0.3, 0.0),
    (0.0, 0.0, 0.2), (0.0, 0.0, -0.2), (0.0, 0.0, 0.3), (0.0, 0.0, -0.3),
    (0.0, 0.0, 0.6), (0.0, 0.0, -0.8),
)  # fmt: skip
"""Walks, a side step and turns on the spot, slow ones both ways (LOVON's search turns
at 0.3 rad/s); each is clamped to the robot's command ranges."""
SWEEP_SETTLE_S = 2.0


@dataclasses.dataclass(frozen=True)
class LocomotionEvalConfig:
    """How a locomotion policy is evaluated.

    Attributes:
        episodes: number of episodes (one random command each).
        seconds: length of an episode, s (a whole number of control steps).
        seed: seeds commands, physics factors, pushes and noise.
        settle_s: the first seconds of an episode (accelerating from rest) are
            left out of the tracking errors.
        pushes: kick the base as the run's env config does (False: no pushes).
        batch_size: episodes simulated at once (more are run in equal chunks).
        video_seconds: length of the video, s (0: no video).
        video_width, video_height: video size, pixels.
        video_fps: frames per second of the video (a divisor of the control rate).
        fast_compile: compile the rollout without XLA's backend optimisations
            (a quarter less compile time on the CPU, slower steps: for tests and
            short CPU evals).
        sweep_seconds: length of each plain-MuJoCo sweep command, s (0: no sweep).
    """

    episodes: int = 128
    seconds: float = 10.0
    seed: int = 0
    settle_s: float = 1.0
    pushes: bool = True
    batch_size: int = 1024
    video_seconds: float = 5.0
    video_width: int = 480
    video_height: int = 270
    video_fps: int = 25
    fast_compile: bool = False
    sweep_seconds: float = 10.0

    def check(self) -> None:
        """Raises ValueError naming a field that is out of range."""
        if self.episodes < 1 or self.batch_size < 1:
            raise ValueError(
                f"episodes ({self.episodes}) and batch_size ({self.batch_size}) must be >= 1"
            )
        if not self.seconds > self.settle_s >= 0.0:
            raise ValueError(
                f"seconds ({self.seconds}) must exceed settle_s ({self.settle_s}) >= 0"
            )
        if self.video_seconds < 0.0 or self.video_fps < 1:
            raise ValueError("video_seconds must be >= 0 and video_fps >= 1")
        if self.sweep_seconds != 0.0 and not self.sweep_seconds > SWEEP_SETTLE_S:
            raise ValueError(
                f"sweep_seconds ({self.sweep_seconds}) must be 0 (no sweep) or exceed "
                f"{SWEEP_SETTLE_S} s"
            )


@dataclasses.dataclass(frozen=True)
class PolicySource:
    """Where a policy came from, and the env it was trained in.

    Attributes:
        policy_dir: the directory holding policy.json and policy.safetensors.
        robot: the robot the policy drives.
        env: the training run's EnvConfig (for a bare policy, the default one with the
            policy's observations: ``bare_policy_env``).
        default_out: where the report goes unless --out is given.
    """

    policy_dir: Path
    robot: str
    env: EnvConfig
    default_out: Path


def _source_from_run(run: Path) -> PolicySource:
    """A locomotion stage (or a pipeline holding one): its policy and training env.

    Raises:
        FileNotFoundError: not a locomotion run, or one without a policy yet.
        PolicyFileError: a policy for another robot than the run trained.
    """
    stage = find_locomotion_dir(run)
    robot, config = load_locomotion_config(stage)
    policy_robot = load_policy(stage / "policy").robot
    if policy_robot != robot:
        raise PolicyFileError(
            f"{stage}: config.json trains {robot!r} but policy/ drives {policy_robot!r}"
        )
    return PolicySource(stage / "policy", robot, config.env, stage / "report")


def find_policy(run: str | Path | None, robot: str | None = None) -> PolicySource:
    """Resolves RUN (or --robot alone) to a policy and its training env.

    Args:
        run: a locomotion run directory (``policy/`` + ``config.json``), a
            pipeline directory with a ``locomotion/`` stage, or a policy
            directory; None: the policy shipped at ``robots/<robot>/policy``.
        robot: the robot to evaluate; with ``run`` it must match the policy's.

    Raises:
        FileNotFoundError: nothing there, or a run that has not finished.
        PolicyFileError: a corrupt policy, or one for another robot.
        lovon_jax.robots.UnknownRobotError: an unknown robot name.
        ValueError: neither run nor robot given.
    """
    if run is None:
        if robot is None:
            raise ValueError("give a locomotion RUN directory or --robot NAME")
        policy_dir = robots.robot_dir(robot) / "policy"
        if not (policy_dir / META_FILE).is_file():
            raise FileNotFoundError(
                f"no shipped policy for {robot} at {policy_dir}; train one with "
                f"`lovon train locomotion --robot {robot}` and pass its RUN directory"
            )
        source = PolicySource(
            policy_dir, robot, bare_policy_env(policy_dir), Path(f"locomotion-eval-{robot}")
        )
    else:
        source = _resolve_path(Path(run))
    if robot is not None:
        robots.load_spec(robot)  # an unknown name is its own error
    if robot is not None and source.robot != robot:
        raise PolicyFileError(
            f"{source.policy_dir} holds a policy for {source.robot!r}, not {robot!r}"
        )
    return source


def _resolve_path(run: Path) -> PolicySource:
    if not run.is_dir():
        raise FileNotFoundError(f"{run}: no such directory")
    if not (run / META_FILE).is_file():
        return _source_from_run(run)
    if run.name == "policy" and (run.parent / "config.json").is_file():
        return _source_from_run(run.parent)  # a run's policy/
    robot = load_policy(run).robot
    return PolicySource(run, robot, bare_policy_env(run), run / "report")


def bare_policy_env(policy_dir: Path) -> EnvConfig:
    """The default env with the observations the policy in ``policy_dir`` was trained on."""
    return EnvConfig(policy_lin_vel=load_policy(policy_dir).sees_lin_vel)


# -- the batched rollout (MJX) --------------------------------------------------


def eval_env_config(env: EnvConfig, config: LocomotionEvalConfig) -> EnvConfig:
    """The training env, one command per episode of ``config.seconds``, drawn with the
    default mix (uniform over the robot's ranges, EnvConfig's shares of standing and of
    turns on the spot), so that a run trained on another mix of commands is measured on
    the same commands as any other."""
    default = EnvConfig()
    return dataclasses.replace(
        env,
        episode_length_s=config.seconds,
        command_resample_s=config.seconds,
        zero_command_prob=default.zero_command_prob,
        turn_in_place_prob=default.turn_in_place_prob,
        fast_command_prob=default.fast_command_prob,
        push_max_speed=env.push_max_speed if config.pushes else 0.0,
    )


PER_EPISODE_KEYS = ("xy0", "friction_scale", "added_base_mass_kg")
"""Trajectory arrays [B, ...] fixed at an episode's reset (the others are [T, B, ...])."""


def make_rollout(env: LocomotionEnv, steps: int, fast_compile: bool = False):
    """``rollout(arrays, keys) -> trajectory``: a jitted batch of episodes.

    ``arrays`` are the policy's (kernels, biases, obs_mean, obs_std) as jnp
    arrays; ``keys`` [B] one PRNG key per episode. The trajectory is a dict of
    per-step arrays [T, B, ...]: command, lin_vel_xy, yaw_rate, power (W),
    xy (base position after the step, m), terminated, fall; plus, per episode
    (:data:`PER_EPISODE_KEYS`), xy0 [B, 2] at the reset and its randomised friction
    and payload [B]; and qpos0 [T, nq] (episode 0, for the video).
    """
    lin, ang = env.layout.critic["base_lin_vel"], env.layout.critic["base_ang_vel"]

    def rollout(arrays, keys):
        kernels, biases, mean, std = arrays
        policy = LocomotionPolicy(
            kernels, biases, mean, std, {"action_size": env.action_size}
        )
        state = jax.vmap(env.reset)(keys)

        def body(state, _):
            action = policy_action(policy, state.obs["policy"], xp=jnp)
            command = state.command
            state = jax.vmap(env.step)(state, action)
            critic, data = state.obs["critic"], state.data
            power = jnp.abs(data.actuator_force * data.qvel[:, 6:]).sum(axis=-1)
            record = {
                "command": command,
                "lin_vel_xy": critic[:, lin][:, :2],
                "yaw_rate": critic[:, ang][:, 2],
                "power": power,
                "xy": data.qpos[:, :2],
                "terminated": state.terminated,
                "fall": state.metrics["env/fall"] > 0.0,
                "qpos0": data.qpos[0],
            }
            return state, record

        per_episode = {
            "xy0": state.data.qpos[:, :2],
            "friction_scale": state.domain.friction_scale,
            "added_base_mass_kg": state.domain.added_base_mass,
        }
        _, trajectory = jax.lax.scan(body, state, None, length=steps)
        return {**trajectory, **per_episode}

    options = {"xla_backend_optimization_level": 0} if fast_compile else None
    return jax.jit(rollout, compiler_options=options)


def run_episodes(
    env: LocomotionEnv, policy: LocomotionPolicy, config: LocomotionEvalConfig
) -> dict[str, np.ndarray]:
    """All episodes, in equal chunks of at most batch_size; NumPy [T, N, ...]."""
    steps = round(config.seconds / env.dt)
    chunks = math.ceil(config.episodes / config.batch_size)
    per_chunk = math.ceil(config.episodes / chunks)
    keys = jax.random.split(jax.random.key(config.seed), chunks * per_chunk)
    rollout = make_rollout(env, steps, config.fast_compile)
    arrays = (
        tuple(jnp.asarray(k) for k in policy.kernels),
        tuple(jnp.asarray(b) for b in policy.biases),
        jnp.asarray(policy.obs_mean),
        jnp.asarray(policy.obs_std),
    )
    parts = [
        jax.device_get(rollout(arrays, keys[i * per_chunk : (i + 1) * per_chunk]))
        for i in range(chunks)
    ]
    out = {}
    for name in parts[0]:
        axis = 0 if name in PER_EPISODE_KEYS else 1
        if name == "qpos0":
            out[name] = np.asarray(parts[0][name])
        else:
            out[name] = np.concatenate([p[name] for p in parts], axis=axis)
    n = config.episodes
    return {
        k: v if k == "qpos0" else (v[:n] if k in PER_EPISODE_KEYS else v[:, :n])
        for k, v in out.items()
    }


def command_sweep(
    policy_dir: str | Path,
    commands=SWEEP_COMMANDS,
    seconds: float = 10.0,
    settle_s: float = SWEEP_SETTLE_S,
) -> list[dict[str, Any]]:
    """Each command for ``seconds`` on plain MuJoCo from the home pose: the command as
    clamped, the mean (vx, vy, wz) in the base frame after ``settle_s``, and whether
    the robot fell."""
    from lovon_jax.runtime.mujoco_robot import MujocoRobot

    rows = []
    with MujocoRobot.from_policy_dir(policy_dir) as robot:
        for command in commands:
            robot.reset()
            clamped = robot.set_command(*command)
            achieved, fell = [], False
            for i in range(round(seconds / robot.control_dt)):
                state = robot.step()
                fell |= bool(state.fallen)
                if i * robot.control_dt >= settle_s:
                    achieved.append([*state.lin_vel[:2], state.ang_vel[2]])
            rows.append({
                "command": [float(c) for c in clamped],
                "achieved": [float(a) for a in np.mean(achieved, axis=0)],
                "fell": fell,
            })  # fmt: skip
    return rows


# -- metrics (NumPy) --------------------------------------------------------------


def _masked_mean(values: np.ndarray, mask: np.ndarray, axis=None) -> np.ndarray:
    count = mask.sum(axis=axis)
    total = np.where(mask, values, 0.0).sum(axis=axis)
    return np.where(count > 0, total / np.maximum(count, 1), np.nan)


def episode_masks(terminated: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """From ``terminated`` [T, N]: (alive, first_end), both [T, N] bool.

    alive: steps before the episode's first termination (that step excluded);
    first_end: the step of the first termination.
    """
    ended = np.cumsum(terminated, axis=0) > 0
    ended_before = np.concatenate([np.zeros_like(ended[:1]), ended[:-1]])
    return ~ended, terminated & ~ended_before


def tracking_metrics(
    trajectory: dict[str, np.ndarray], dt: float, settle_steps: int, mass: float
) -> dict[str, Any]:
    """The eval's figures from a trajectory of ``make_rollout`` (NumPy arrays).

    Args:
        trajectory: per-step arrays [T, N, ...] (see make_rollout).
        dt: control period, s.
        settle_steps: leading steps of each episode left out of the errors.
        mass: the robot's nominal mass, kg (for the cost of transport).

    Returns:
        Aggregates (errors NaN where no step was tracked) and per-episode arrays
        under "per_episode".
    """
    command = trajectory["command"]
    alive, first_end = episode_masks(trajectory["terminated"])
    tracked = alive.copy()
    tracked[:settle_steps] = False
    velocity_error = trajectory["lin_vel_xy"] - command[..., :2]
    lin_error = np.linalg.norm(velocity_error, axis=-1)
    yaw_error = np.abs(trajectory["yaw_rate"] - command[..., 2])
    xy = np.concatenate([trajectory["xy0"][None], trajectory["xy"]])
    distance = (np.linalg.norm(np.diff(xy, axis=0), axis=-1) * alive).sum(0)  # [N] m
    energy = (trajectory["power"] * alive).sum(0) * dt  # [N] J
    fall_step = first_end & trajectory["fall"]
    fell = fall_step.any(0)
    diverged = (first_end & ~trajectory["fall"]).any(0)
    total_distance = float(distance.sum())
    per_episode = {
        "command": command[0],
        "achieved": np.stack(
            [
                _masked_mean(trajectory["lin_vel_xy"][..., 0], tracked, 0),
                _masked_mean(trajectory["lin_vel_xy"][..., 1], tracked, 0),
                _masked_mean(trajectory["yaw_rate"], tracked, 0),
            ],
            axis=-1,
        ),
        "lin_error": _masked_mean(lin_error, tracked, 0),  # [N] m/s, NaN if none tracked
        "fell": fell,
        "fall_s": np.where(fell, (np.argmax(fall_step, axis=0) + 1) * dt, np.nan),
        "distance_m": distance,
        **{name: trajectory[name] for name in CONDITIONS},
    }
    energy_per_m = (
        float(energy.sum()) / total_distance if total_distance > 0 else math.nan
    )
    return {
        "lin_vel_error_m_s": float(_masked_mean(lin_error, tracked)),
        "vx_error_m_s": float(_masked_mean(np.abs(velocity_error[..., 0]), tracked)),
        "vy_error_m_s": float(_masked_mean(np.abs(velocity_error[..., 1]), tracked)),
        "yaw_rate_error_rad_s": float(_masked_mean(yaw_error, tracked)),
        "fall_rate": float(fell.mean()),
        "nonfinite_rate": float(diverged.mean()),
        "energy_per_m_J": energy_per_m,
        "cost_of_transport": energy_per_m / (9.81 * mass),
        "distance_m_mean": float(distance.mean()),
        "tracked_steps": int(tracked.sum()),
        "standing_episodes": int((np.abs(command[0]).sum(-1) == 0.0).sum()),
        "per_episode": per_episode,
    }


def fall_records(per_episode: dict[str, np.ndarray]) -> list[dict[str, Any]]:
    """The episodes that fell: index, command (vx, vy, wz), the time of the fall, s, and the
    episode's randomised friction scale and payload, kg, so that a user can see which
    commands and conditions (and whether the pushes, every ``push_interval_s``) bring the
    robot down."""
    return [
        {
            "episode": int(i),
            "command": [round(float(c), 3) for c in per_episode["command"][i]],
            "at_s": round(float(per_episode["fall_s"][i]), 2),
            "friction_scale": round(float(per_episode["friction_scale"][i]), 3),
            "added_base_mass_kg": round(float(per_episode["added_base_mass_kg"][i]), 2),
        }
        for i in np.flatnonzero(per_episode["fell"])
    ]


CONDITIONS = ("added_base_mass_kg", "friction_scale")
"""The randomised conditions the fall rate is split by (per-episode arrays)."""


def falls_by_condition(per_episode: dict[str, np.ndarray]) -> dict[str, list[dict[str, Any]]]:
    """For each of :data:`CONDITIONS`, the fall rate in each third of the episodes sorted by
    it (low to high): its range, episode count and fall rate. Shows whether a payload or a
    slippery floor, which the policy does not observe, is what brings the robot down."""
    fell = per_episode["fell"]
    split = {}
    for name in CONDITIONS:
        values = per_episode[name]
        thirds = [part for part in np.array_split(np.argsort(values, kind="stable"), 3) if part.size]
        split[name] = [
            {
                "from": round(float(values[part].min()), 3),
                "to": round(float(values[part].max()), 3),
                "episodes": int(part.size),
                "fall_rate": float(fell[part].mean()),
            }
            for part in thirds
        ]
    return split


def _json_number(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def evaluate_locomotion(
    run: str | Path | None,
    out: str | Path | None = None,
    config: LocomotionEvalConfig | None = None,
    robot: str | None = None,
) -> dict[str, Any]:
    """Evaluates a locomotion policy and writes the report (see the module doc).

    Args:
        run: a locomotion run, a pipeline directory, a policy directory, or None
            with ``robot`` for the shipped policy.
        out: the report directory (default: the stage's report/).
        config: episodes, length, seed and video settings.
        robot: the robot (required without ``run``; checked against the policy).

    Returns:
        The results written to ``locomotion_eval.json``.
    """
    config = config or LocomotionEvalConfig()
    config.check()
    source = find_policy(run, robot)
    policy = load_policy(source.policy_dir)
    env = make_env(source.robot, eval_env_config(source.env, config))
    _check_policy_env(policy, env)
    out = Path(out) if out is not None else source.default_out
    out.mkdir(parents=True, exist_ok=True)

    trajectory = run_episodes(env, policy, config)
    mass = float(robots.load_model(source.robot).body_mass.sum())  # kg
    metrics = tracking_metrics(
        trajectory, env.dt, round(config.settle_s / env.dt), mass
    )
    write_plot(out / PLOT_FILE, metrics, trajectory, env.dt, source.robot)
    results = {
        "robot": source.robot,
        "policy": str(source.policy_dir),
        "episodes": config.episodes,
        "seconds": config.seconds,
        "seed": config.seed,
        "settle_s": config.settle_s,
        "sweep": (
            command_sweep(source.policy_dir, seconds=config.sweep_seconds)
            if config.sweep_seconds
            else []
        ),
        "sweep_seconds": config.sweep_seconds,
        "sweep_settle_s": SWEEP_SETTLE_S,
        "pushes": bool(env.config.push_max_speed > 0.0),
        "push_interval_s": env.config.push_interval_s,
        "push_max_speed": env.config.push_max_speed,
        "control_dt": env.dt,
        "metrics": {
            k: _json_number(v) for k, v in metrics.items() if k != "per_episode"
        },
        "targets": TARGETS.get(source.robot, {}),
        "falls": fall_records(metrics["per_episode"]),
        "falls_by_condition": falls_by_condition(metrics["per_episode"]),
        "plot": PLOT_FILE,
        "video": None,
        "env": config_lib.to_dict(env.config),
    }
    if config.video_seconds > 0.0:
        results.update(
            _try_video(out, source.robot, trajectory["qpos0"], env.dt, config)
        )
    (out / EVAL_FILE).write_text(json.dumps(results, indent=1) + "\n")
    (out / REPORT_FILE).write_text(markdown_report(results))
    return {**results, "out": str(out)}


def _try_video(
    out: Path, robot: str, qpos: np.ndarray, dt: float, config: LocomotionEvalConfig
) -> dict[str, Any]:
    """The video, or the reason there is none (a machine without OpenGL)."""
    try:
        steps = round(config.video_seconds / dt)
        size = (config.video_width, config.video_height)
        frames = write_video(
            out / VIDEO_FILE, robot, qpos[:steps], dt, config.video_fps, size
        )
    except RuntimeError as err:  # RenderError: no OpenGL here
        return {"video": None, "video_error": str(err)}
    return {"video": VIDEO_FILE, "video_frames": frames}


def _check_policy_env(policy: LocomotionPolicy, env: LocomotionEnv) -> None:
    from lovon_jax.runtime.mujoco_robot import check_policy_fits

    check_policy_fits(policy, env.spec)
    if policy.observation_fields != tuple(env.layout.policy):
        raise PolicyFileError(
            f"the policy observes {list(policy.observation_fields)} but the env gives "
            f"{list(env.layout.policy)}: evaluate it with its run's config (env.policy_lin_vel)"
        )
    if abs(float(policy.meta.get("control_dt", env.dt)) - env.dt) > 1e-9:
        raise PolicyFileError(
            f"the policy acts every {policy.meta['control_dt']} s but the env every {env.dt} s"
        )
