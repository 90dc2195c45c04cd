"""A robot on plain MuJoCo (CPU), walked by the NumPy locomotion policy.

The stand-in for a real Unitree robot, and the physics under the navigation sim's
CPU back-end::

    robot = MujocoRobot.from_policy_dir("robots/go2/policy")
    robot.reset()
    robot.set_command(0.5, 0.0, 0.0)           # clamped to the spec's ranges
    for _ in range(500):                        # 10 s at 50 Hz
        state = robot.step()                    # policy -> PD targets -> substeps
    frame = robot.render()                      # [H, W, 3] uint8, front camera
    robot.close()

It runs the MJX env's control loop (``envs/locomotion.py``) on MuJoCo's C engine:
``control_dt / model.opt.timestep`` physics steps per control step, PD targets
``ctrl = default_pose + action_scale * action``, and the env's 45-dim "policy"
observation (without noise) built from qpos/qvel: base angular velocity (the free
joint's, base frame), gravity in the base frame, the command, joint positions
minus the default pose, joint velocities and the last action. A test checks it
against the MJX env. Nothing here imports jax.

Safe handling of bad input (documented, tested):
  * a command is clamped to the spec's ``command_ranges``; a command with any
    non-finite entry stops the robot (0, 0, 0);
  * an action's non-finite entries are replaced by 0 (hold the default pose for
    that joint) and counted in ``RobotState.nonfinite_actions``;
  * a diverging simulation (MuJoCo warns of a bad qpos, qvel or qacc and resets the
    data itself) is reported as ``diverged`` and ``fallen``.

Headless rendering: MuJoCo picks its OpenGL back-end from ``MUJOCO_GL`` when it
is first imported. On Linux without a display this module sets ``MUJOCO_GL=egl``
(unless it is set, or mujoco was already imported); EGL then renders on the CPU
through Mesa's llvmpipe where there is no GPU. See docs/locomotion.md.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Self

import numpy as np

from lovon_jax.runtime.headless import default_headless_gl

default_headless_gl()  # before mujoco is imported

import mujoco

from lovon_jax import robots
from lovon_jax.runtime.locomotion_policy import (
    LocomotionPolicy,
    PolicyFileError,
    load_policy,
    observation_width,
    policy_action,
)

GRAVITY_DIRECTION = np.array([0.0, 0.0, -1.0])
TRACKING_CAMERA = "track"


class RenderError(RuntimeError):
    """MuJoCo could not make an OpenGL context for offscreen rendering."""


@dataclasses.dataclass(frozen=True)
class MujocoRobotConfig:
    """Fall detection and camera size of a plain-MuJoCo robot.

    The fall limits default to the env's (``EnvConfig``); ``from_env`` reads them
    from a locomotion run's ``config.json`` "env" entry.

    Attributes:
        max_tilt_deg: a base tilt beyond this is a fall, degrees.
        min_height_fraction: a base height below this share of the spec's
            standing height is a fall.
        camera_width, camera_height: front-camera image size, pixels (None: the
            spec's).
    """

    max_tilt_deg: float = 60.0
    min_height_fraction: float = 0.5
    camera_width: int | None = None
    camera_height: int | None = None

    @classmethod
    def from_env(cls, env: Mapping[str, Any], **overrides: Any) -> MujocoRobotConfig:
        """The fall limits of an EnvConfig given as a dict (other keys ignored)."""
        fields = {
            name: env[name]
            for name in ("max_tilt_deg", "min_height_fraction")
            if name in env
        }
        return cls(**{**fields, **overrides})


@dataclasses.dataclass(frozen=True)
class RobotState:
    """What the robot reports after a reset or a control step.

    Attributes:
        time: simulated seconds since the reset.
        position: [3] base position, m, world frame.
        quat: [4] base orientation (w, x, y, z).
        yaw: heading, rad (0 = world +x).
        lin_vel: [3] base linear velocity, m/s, base frame.
        lin_vel_world: [3] the same in the world frame.
        ang_vel: [3] base angular velocity, rad/s, base frame (what a gyro reads).
        command: [3] the (clamped) command in force, (vx, vy m/s, wz rad/s).
        action: [nu] the last action applied (after non-finite handling).
        fallen: the base tilted or dropped beyond the limits, a non-foot geom
            touches the floor, or the simulation diverged.
        diverged: MuJoCo reported a bad acceleration (and reset its data).
        nonfinite_actions: action entries replaced by 0 since the reset.
    """

    time: float
    position: np.ndarray
    quat: np.ndarray
    yaw: float
    lin_vel: np.ndarray
    lin_vel_world: np.ndarray
    ang_vel: np.ndarray
    command: np.ndarray
    action: np.ndarray
    fallen: bool
    diverged: bool
    nonfinite_actions: int


# -- pure functions (NumPy) ----------------------------------------------------


def rotate_inverse(vec: np.ndarray, quat: np.ndarray) -> np.ndarray:
    """A world vector [3] in the frame of the unit quaternion ``quat`` (w, x, y, z)."""
    w, u = quat[0], quat[1:]
    return vec * (2.0 * w * w - 1.0) - 2.0 * w * np.cross(u, vec) + 2.0 * u * (u @ vec)


def yaw_of(quat: np.ndarray) -> float:
    """Heading (rad) of a (w, x, y, z) quaternion: the base x axis in the world xy."""
    w, x, y, z = (float(q) for q in quat)
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def policy_observation(
    qpos: np.ndarray,
    qvel: np.ndarray,
    default_pose: np.ndarray,
    command: np.ndarray,
    last_action: np.ndarray,
    lin_vel: bool = False,
) -> np.ndarray:
    """The env's noiseless policy observation [6 + 3 + 3 nu], 3 more with ``lin_vel`` (float32).

    Args:
        qpos: [7 + nu] free joint (position, quaternion), then joints (rad).
        qvel: [6 + nu] free joint (world linear, base angular), then joints.
        default_pose: [nu] rad.
        command: [3] (vx, vy, wz).
        last_action: [nu] the action of the previous control step.
        lin_vel: begin with the base's linear velocity (base frame), for a policy
            trained with ``EnvConfig.policy_lin_vel`` (3 numbers more).
    """
    quat = qpos[3:7]
    first = [rotate_inverse(qvel[0:3], quat)] if lin_vel else []
    return np.concatenate(
        first
        + [
            qvel[3:6],
            rotate_inverse(GRAVITY_DIRECTION, quat),
            command,
            qpos[7:] - default_pose,
            qvel[6:],
            last_action,
        ]
    ).astype(np.float32)


def safe_command(command: Any, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """(vx, vy, wz) clamped to [low, high]; any non-finite entry gives (0, 0, 0).

    Raises:
        ValueError: not three numbers.
    """
    try:
        values = np.asarray(command, np.float64).reshape(3)
    except (TypeError, ValueError) as err:
        raise ValueError(f"a command is (vx, vy, wz), got {command!r}") from err
    if not np.isfinite(values).all():
        return np.zeros(3)
    return np.clip(values, low, high)


def safe_action(action: Any, size: int) -> tuple[np.ndarray, int]:
    """The action as float64 [size] with non-finite entries set to 0, and their count.

    Raises:
        ValueError: an action of another size.
    """
    values = np.asarray(action, np.float64).reshape(-1)
    if values.shape != (size,):
        raise ValueError(f"an action has {size} entries, got shape {np.shape(action)}")
    bad = ~np.isfinite(values)
    return np.where(bad, 0.0, values), int(bad.sum())


DIVERGENCE_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADQACC,
)


def divergence_warnings(data: mujoco.MjData) -> int:
    """How often MuJoCo found a NaN or huge qpos/qvel/qacc (and reset the data)."""
    return sum(int(data.warning[w].number) for w in DIVERGENCE_WARNINGS)


def check_policy_fits(policy: LocomotionPolicy, spec: robots.RobotSpec) -> None:
    """Raises PolicyFileError if the policy was trained for another robot or layout."""
    where = f"locomotion policy for {policy.robot!r}"
    if policy.robot != spec.name:
        raise PolicyFileError(f"{where} cannot drive robot {spec.name!r}")
    expected = observation_width(policy.observation_fields, spec.num_joints)
    if policy.observation_size != expected or policy.action_size != spec.num_joints:
        raise PolicyFileError(
            f"{where}: observation/action sizes {policy.observation_size}/"
            f"{policy.action_size}, the robot needs {expected}/{spec.num_joints}"
        )
    meta = policy.meta
    for key, value in (
        ("default_pose", spec.default_pose),
        ("action_scale", spec.action_scale),
        ("command_low", spec.command_low),
        ("command_high", spec.command_high),
    ):
        if key in meta and not np.allclose(meta[key], value, atol=1e-6):
            raise PolicyFileError(
                f"{where}: its {key} {meta[key]} differs from the robot spec's {list(value)}"
            )


# -- the robot -------------------------------------------------------------------


class MujocoRobot:
    """One robot on MuJoCo's C engine, stepped at the spec's control rate.

    Attributes:
        spec, model, data: the robot's spec, ``mujoco.MjModel`` and ``MjData``.
        policy: the NumPy locomotion policy (None: actions must be given).
        control_dt: s per control step; n_substeps physics steps each.
    """

    def __init__(
        self,
        robot: str,
        policy: LocomotionPolicy | None = None,
        config: MujocoRobotConfig | None = None,
    ):
        """Loads the robot's model and spec.

        Raises:
            lovon_jax.robots.UnknownRobotError: an unknown robot name.
            PolicyFileError: a policy for another robot or observation layout.
            ValueError: a policy control_dt that is not a whole number of
                physics steps.
        """
        self.spec = robots.load_spec(robot)
        self.model = robots.load_model(robot)
        self.data = mujoco.MjData(self.model)
        self.config = config or MujocoRobotConfig()
        if policy is not None:
            check_policy_fits(policy, self.spec)
        self.policy = policy
        meta = policy.meta if policy is not None else {}
        self.control_dt = float(meta.get("control_dt", self.spec.control_dt))
        self.n_substeps = round(self.control_dt / self.model.opt.timestep)
        if (
            self.n_substeps < 1
            or abs(self.n_substeps * self.model.opt.timestep - self.control_dt) > 1e-9
        ):
            raise ValueError(
                f"control_dt {self.control_dt} s is not a whole number of physics "
                f"steps of {self.model.opt.timestep} s"
            )
        f64 = np.float64
        self._default_pose = np.asarray(self.spec.default_pose, f64)
        self._action_scale = np.asarray(self.spec.action_scale, f64)
        self._command_low = np.asarray(self.spec.command_low, f64)
        self._command_high = np.asarray(self.spec.command_high, f64)
        self._base = self.model.body(self.spec.base_body).id
        self._floor = self.model.geom("floor").id
        self._feet = {self.model.geom(g).id for g in self.spec.all_foot_geoms}
        self._min_height = self.config.min_height_fraction * self.spec.standing_height
        self._min_cos_tilt = math.cos(math.radians(self.config.max_tilt_deg))
        self._renderers: dict[tuple[int, int], mujoco.Renderer] = {}
        self.reset()

    @classmethod
    def from_policy_dir(
        cls,
        directory: str | Path,
        robot: str | None = None,
        config: MujocoRobotConfig | None = None,
    ) -> MujocoRobot:
        """The robot that ``directory``'s policy was trained for, with that policy.

        Raises:
            PolicyFileError: a missing or corrupt policy, or one for another
                ``robot`` than asked for.
        """
        policy = load_policy(directory)
        return cls(robot or policy.robot, policy, config)

    # -- control -------------------------------------------------------------

    def reset(
        self, qpos: np.ndarray | None = None, qvel: np.ndarray | None = None
    ) -> RobotState:
        """The home keyframe (or the given qpos/qvel), at rest, command zero."""
        mujoco.mj_resetDataKeyframe(self.model, self.data, self.model.key("home").id)
        if qpos is not None:
            self.data.qpos[:] = qpos
        if qvel is not None:
            self.data.qvel[:] = qvel
        mujoco.mj_forward(self.model, self.data)
        self._command = np.zeros(3)
        self._last_action = np.zeros(self.spec.num_joints)
        self._nonfinite_actions = 0
        self._diverged = False
        return self.state()

    def set_command(self, vx: float, vy: float, wz: float) -> np.ndarray:
        """Sets the body-velocity command (m/s, m/s, rad/s); returns it clamped.

        Out-of-range values are clamped to the spec's command ranges; a command
        with a NaN or infinite entry stops the robot (0, 0, 0).
        """
        self._command = safe_command(
            (vx, vy, wz), self._command_low, self._command_high
        )
        return self._command.copy()

    def observation(self) -> np.ndarray:
        """The policy observation [45] (float32; [48] for a policy that sees its linear
        velocity) of the current state."""
        return policy_observation(
            self.data.qpos,
            self.data.qvel,
            self._default_pose,
            self._command,
            self._last_action,
            self.policy is not None and self.policy.sees_lin_vel,
        )

    def act(self) -> np.ndarray:
        """The policy's action [nu] for the current observation."""
        if self.policy is None:
            raise ValueError(
                "this robot has no locomotion policy: pass actions to step()"
            )
        return policy_action(self.policy, self.observation()[None])[0]

    def step(self, action: np.ndarray | None = None) -> RobotState:
        """One control step: PD targets from ``action`` (default: the policy's).

        Args:
            action: [nu] offsets of the PD targets from the default pose, in
                units of the spec's action scale (about [-1, 1]).
        """
        action, bad = safe_action(
            self.act() if action is None else action, self.spec.num_joints
        )
        self._nonfinite_actions += bad
        self.data.ctrl[:] = self._default_pose + self._action_scale * action
        time, warned = self.data.time, divergence_warnings(self.data)
        mujoco.mj_step(self.model, self.data, nstep=self.n_substeps)
        # On a bad qpos/qvel/qacc MuJoCo resets the data itself: time goes back.
        if self.data.time <= time or divergence_warnings(self.data) != warned:
            self._diverged = True
        self._last_action = action
        return self.state()

    def push(self, vx: float, vy: float) -> None:
        """Adds a horizontal velocity (m/s, world frame) to the base: a kick."""
        self.data.qvel[0:2] += (float(vx), float(vy))

    # -- reporting -------------------------------------------------------------

    def fallen(self) -> bool:
        """Tilt, height or a non-foot floor contact beyond the env's limits."""
        quat = self.data.qpos[3:7]
        tilted = -rotate_inverse(GRAVITY_DIRECTION, quat)[2] < self._min_cos_tilt
        low = self.data.qpos[2] < self._min_height
        return bool(tilted or low or self._diverged or self._body_on_floor())

    def _body_on_floor(self) -> bool:
        for contact in self.data.contact[: self.data.ncon]:
            pair = (int(contact.geom1), int(contact.geom2))
            if self._floor in pair and contact.dist < 0.0:
                other = pair[1] if pair[0] == self._floor else pair[0]
                if other not in self._feet:
                    return True
        return False

    def state(self) -> RobotState:
        """The base pose and velocities, the fall flag and the inputs in force."""
        qpos, qvel = self.data.qpos, self.data.qvel
        quat = qpos[3:7].copy()
        return RobotState(
            time=float(self.data.time),
            position=qpos[0:3].copy(),
            quat=quat,
            yaw=yaw_of(quat),
            lin_vel=rotate_inverse(qvel[0:3], quat),
            lin_vel_world=qvel[0:3].copy(),
            ang_vel=qvel[3:6].copy(),
            command=self._command.copy(),
            action=self._last_action.copy(),
            fallen=self.fallen(),
            diverged=self._diverged,
            nonfinite_actions=self._nonfinite_actions,
        )

    # -- rendering ---------------------------------------------------------------

    def render(
        self,
        camera: str | None = None,
        width: int | None = None,
        height: int | None = None,
    ) -> np.ndarray:
        """An RGB image [height, width, 3] (uint8) from the offscreen renderer.

        Args:
            camera: a camera of the model (default: the spec's front camera), or
                "track": a camera that follows the base from behind and above.
            width, height: pixels (default: the config's, else the spec's camera).

        Raises:
            RenderError: no OpenGL context (see docs/locomotion.md: MUJOCO_GL).
            ValueError: an unknown camera, or a size beyond the model's offscreen
                buffer.
        """
        camera = camera or str(self.spec.camera["name"])
        width = int(width or self.config.camera_width or self.spec.camera["width"])
        height = int(height or self.config.camera_height or self.spec.camera["height"])
        renderer = self._renderer(width, height)
        renderer.update_scene(self.data, camera=self._camera(camera))
        return renderer.render()

    def _camera(self, name: str) -> int | mujoco.MjvCamera:
        if name == TRACKING_CAMERA:
            return tracking_camera(self.model, self._base, self.spec.standing_height)
        if mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_CAMERA, name) < 0:
            raise ValueError(f"{self.spec.name} has no camera {name!r}")
        return self.model.camera(name).id

    def _renderer(self, width: int, height: int) -> mujoco.Renderer:
        limit = self.model.vis.global_
        if not (0 < width <= limit.offwidth and 0 < height <= limit.offheight):
            raise ValueError(
                f"image size {width}x{height} must be positive and within the "
                f"model's offscreen buffer {limit.offwidth}x{limit.offheight}"
            )
        if (width, height) not in self._renderers:
            try:
                self._renderers[width, height] = mujoco.Renderer(
                    self.model, height, width
                )
            except Exception as err:  # GL errors come as several types
                raise RenderError(
                    f"MuJoCo cannot render offscreen (MUJOCO_GL="
                    f"{os.environ.get('MUJOCO_GL')!r}: {err}); on a machine without a "
                    "display set MUJOCO_GL=egl (or osmesa) before mujoco is imported"
                ) from err
        return self._renderers[width, height]

    def close(self) -> None:
        """Frees the OpenGL contexts (call before exit to avoid EGL teardown noise)."""
        for renderer in self._renderers.values():
            renderer.close()
        self._renderers.clear()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def tracking_camera(
    model: mujoco.MjModel, body: int, standing_height: float
) -> mujoco.MjvCamera:
    """A camera that follows ``body`` from behind-left and above, sized to the robot."""
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
    camera.trackbodyid = body
    camera.distance = 5.0 * standing_height
    camera.azimuth = 135.0
    camera.elevation = -20.0
    return camera
