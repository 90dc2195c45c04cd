"""Physics mode of the navigation env: the frozen locomotion policy follows the
command at 50 Hz on MJX (:mod:`envs.locomotion`).

The navigation env sets the locomotion state's command itself and overwrites the
command slice of the policy observation before every 50 Hz action; the locomotion
env's own command resampling, pushes and time limit are switched off (its
``EnvConfig`` here). One navigation step is ``control_dt / 0.02`` locomotion
steps (5 at 10 Hz).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import jax
import jax.numpy as jnp

from lovon_jax import robots
from lovon_jax.runtime.locomotion_policy import (
    PolicyFileError,
    load_policy,
    policy_action,
)

from .locomotion import EnvState, make_env
from .locomotion_config import (
    QPOS_BASE_QUAT,
    QVEL_BASE_ANG,
    QVEL_BASE_LIN,
    EnvConfig,
    control_steps,
)

NEVER_S = 1.0e5  # s: longer than any navigation episode


def default_policy_dir(robot: str) -> Path:
    """Where a trained locomotion policy ships: ``robots/<robot>/policy``."""
    return robots.robot_dir(robot) / "policy"


def navigation_env_config(policy_lin_vel: bool = False) -> EnvConfig:
    """The locomotion env as the navigation env drives it: no resampling, pushes or limit,
    and the observations of the walking policy (``policy_lin_vel``: it sees its velocity)."""
    return dataclasses.replace(EnvConfig(), command_resample_s=NEVER_S, episode_length_s=NEVER_S,
                               push_max_speed=0.0, zero_command_prob=0.0,
                               policy_lin_vel=policy_lin_vel)  # fmt: skip


def yaw_quat(yaw):
    return jnp.stack([jnp.cos(yaw / 2), 0.0 * yaw, 0.0 * yaw, jnp.sin(yaw / 2)])


def quat_mul(a, b):
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return jnp.stack([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                      w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])  # fmt: skip


def quat_yaw(q):
    w, x, y, z = q[0], q[1], q[2], q[3]
    return jnp.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


class PhysicsBase:
    """The legged base under the navigation env (pure methods on EnvState)."""

    def __init__(self, robot: str, control_dt: float, policy_dir=None):
        policy_dir = Path(policy_dir) if policy_dir is not None else default_policy_dir(robot)
        if not (policy_dir / "policy.json").is_file():
            raise FileNotFoundError(
                f"physics mode needs a locomotion policy: none at {policy_dir}; train one with "
                f"`lovon train locomotion --robot {robot}` and pass its policy/ directory, or use --kinematic"
            )
        policy = load_policy(policy_dir)
        if policy.robot != robot:
            raise PolicyFileError(f"{policy_dir} drives {policy.robot!r}, not {robot!r}")
        self.env = make_env(robot, navigation_env_config(policy.sees_lin_vel))
        if policy.observation_size != self.env.layout.policy_size:
            raise PolicyFileError(f"{policy_dir}: observation size {policy.observation_size}, "
                                  f"the {robot} env gives {self.env.layout.policy_size}")  # fmt: skip
        self.policy = policy.as_arrays(jnp.asarray)
        self.command_slice = self.env.layout.policy["command"]
        self.substeps = control_steps(control_dt, self.env.dt, "control_dt (navigation)")

    def reset(self, key: jax.Array, start) -> EnvState:
        """The home pose with noise, placed at the scene's start (x, y, yaw)."""
        state = self.env.reset(key)
        qpos = state.data.qpos
        quat = quat_mul(yaw_quat(start[2]), qpos[QPOS_BASE_QUAT])
        qpos = qpos.at[0:2].set(start[:2]).at[QPOS_BASE_QUAT].set(quat)
        zero = jnp.zeros(3, jnp.float32)
        return state.replace(data=state.data.replace(qpos=qpos), command=zero)

    def advance(self, state: EnvState, command, push):
        """``substeps`` locomotion steps following ``command``; ``push`` [2] m/s (world) first.

        Returns:
            (state, pose [3], base-frame velocity [3], tilt rate [], fell []).
        """
        qvel = state.data.qvel.at[0:2].add(push)
        state = state.replace(data=state.data.replace(qvel=qvel), command=command)

        def body(loco: EnvState, _):
            obs = loco.obs["policy"].at[self.command_slice].set(command)
            action = policy_action(self.policy, obs, jnp)
            loco = self.env.step(loco.replace(command=command), action)
            return loco.replace(terminated=loco.terminated | state.terminated), loco.terminated

        state, fell = jax.lax.scan(body, state, None, length=self.substeps)
        qpos, qvel = state.data.qpos, state.data.qvel
        yaw = quat_yaw(qpos[QPOS_BASE_QUAT])
        c, s = jnp.cos(yaw), jnp.sin(yaw)
        lin = qvel[QVEL_BASE_LIN]
        velocity = jnp.stack([c * lin[0] + s * lin[1], -s * lin[0] + c * lin[1], qvel[QVEL_BASE_ANG][2]])
        pose = jnp.stack([qpos[0], qpos[1], yaw])
        tilt = jnp.linalg.norm(qvel[QVEL_BASE_ANG][:2])
        return state, pose, velocity, tilt, jnp.any(fell)

    def place(self, state: EnvState, pose, blocked) -> EnvState:
        """A step into an obstacle: the base moved to ``pose``'s x, y (where it slid to, or back), at rest in x, y."""
        qpos = jnp.where(blocked, state.data.qpos.at[0:2].set(pose[:2]), state.data.qpos)
        qvel = jnp.where(blocked, state.data.qvel.at[0:2].set(0.0), state.data.qvel)
        return state.replace(data=state.data.replace(qpos=qpos, qvel=qvel))


def has_default_policy(robot: str) -> bool:
    return (default_policy_dir(robot) / "policy.json").is_file()


__all__ = ["PhysicsBase", "default_policy_dir", "has_default_policy", "navigation_env_config"]
