"""Velocity tracking on MJX: the low-level locomotion env of Go2, B2 and H1-2.

One env, pure functions; the trainer vmaps them::

    env = make_env("go2", EnvConfig())
    state = jax.jit(jax.vmap(env.reset))(jax.random.split(key, 8192))
    state = jax.jit(jax.vmap(env.step))(state, actions)            # [8192, nu]
    state = jax.jit(jax.vmap(env.autoreset_step))(state, actions)  # same, with resets

The policy acts at 50 Hz (``control_dt``) over ``n_substeps`` physics steps. An
action a (about [-1, 1]) sets the position actuators' targets
``ctrl = default_pose + action_scale * a``; MuJoCo clips ctrl to the joint range.

Observations are ``{"policy": [policy_size], "critic": [critic_size]}`` (float32):

    policy  base_ang_vel 3 (rad/s, base frame: what the IMU gyro reads), gravity 3
            (unit vector, base frame), command 3 (vx, vy m/s, wz rad/s), joint_pos nu
            (rad, minus the default pose), joint_vel nu (rad/s), last_action nu;
            with uniform noise on all but command and last_action. With
            ``EnvConfig.policy_lin_vel``, base_lin_vel 3 (m/s, base frame) first.
    critic  the policy fields without noise, then base_lin_vel 3 (m/s, base frame;
            unless the policy has it), domain 5 (DOMAIN_FIELDS), feet_contact n_feet (0/1).

All three robots have 12 actuated joints: policy 45 (48 with the linear velocity);
critic 57 (Go2, B2: 4 feet) and 55 (H1-2: 2 feet). ``obs_layout`` names the slices.

Physics quantities come from qpos/qvel (the free joint's qvel is the world-frame
linear and the base-frame angular velocity), so the env turns MuJoCo sensors off:
they are not needed and the accelerometer would cost an extra pass per substep.
Contacts are read from the JAX implementation's contact list (``impl="jax"``).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from flax import struct
from mujoco import mjx

from lovon_jax import robots

from . import locomotion_rewards as rw
from .locomotion_config import (
    CRITIC_EXTRA_FIELDS,
    DOMAIN_FIELDS,
    METRIC_NAMES,
    POLICY_FIELDS,
    QPOS_BASE_QUAT,
    QPOS_JOINTS,
    QVEL_BASE_ANG,
    QVEL_BASE_LIN,
    QVEL_JOINTS,
    TRACKED_COMMANDS,
    EnvConfig,
    ObsLayout,
    RewardConfig,
    check_config,
    control_steps,
    obs_layout,
)
from .locomotion_physics import (
    DomainParams,
    FeetIds,
    floor_contacts,
    foot_velocity_xy,
    home_data,
    prepare_model,
    push_base,
    randomize_model,
    rotate_inverse,
    sample_domain,
)

__all__ = [
    "CRITIC_EXTRA_FIELDS",
    "DOMAIN_FIELDS",
    "METRIC_NAMES",
    "POLICY_FIELDS",
    "DomainParams",
    "EnvConfig",
    "EnvState",
    "LocomotionEnv",
    "ObsLayout",
    "RewardConfig",
    "Scheduled",
    "TRACKED_COMMANDS",
    "make_env",
    "obs_layout",
    "sample_command",
]

GRAVITY_DIRECTION = np.array([0.0, 0.0, -1.0], np.float32)


@struct.dataclass
class Scheduled:
    """The env's settings that a trainer may change during a run without compiling again
    (``train.locomotion``'s refining): data in the state, not constants of the program.
    ``reset`` takes the config's unless given others.

    Attributes:
        reward_scales: [len(TERMS)] each term's scale x control_dt, in TERMS order. A term
            whose config scale is 0 is not computed, whatever its value here.
        turn_in_place_prob, fast_command_prob: the command mix (EnvConfig's fields).
    """

    reward_scales: jax.Array
    turn_in_place_prob: jax.Array
    fast_command_prob: jax.Array


@struct.dataclass
class EnvState:
    """The state of one env (the trainer vmaps it).

    Attributes:
        data: the MJX physics state. After ``reset`` only qpos, qvel and ctrl are
            the episode's; the derived fields are the home keyframe's until the
            first step computes them.
        obs: {"policy": [policy_size], "critic": [critic_size]}.
        final_obs: the observation at the end of this step, before any
            auto-reset (equal to ``obs`` unless ``autoreset_step`` reset the env).
        reward: scalar reward of the last step.
        terminated: the last step ended the episode by a fall or divergence.
        truncated: the last step hit the time limit (and did not terminate).
        key: the env's PRNG key, split in every step.
        command: [3] (vx m/s, vy m/s, wz rad/s) in the base frame.
        last_action: [nu] the previous action.
        feet_air_time: [n_feet] seconds since each foot last touched the floor.
        last_contact: [n_feet] each foot's contact flag of the previous step.
        step_count: control steps taken in this episode (int32).
        domain: this episode's randomised physics.
        metrics: ``reward/<term>`` (scaled, this step), ``env/fall``,
            ``env/nonfinite`` (0/1); every key exists from ``reset`` on.
        scheduled: what a training schedule may change during a run (see
            :class:`Scheduled`); an auto-reset keeps it.
    """

    data: mjx.Data
    obs: dict[str, jax.Array]
    final_obs: dict[str, jax.Array]
    reward: jax.Array
    terminated: jax.Array
    truncated: jax.Array
    key: jax.Array
    command: jax.Array
    last_action: jax.Array
    feet_air_time: jax.Array
    last_contact: jax.Array
    step_count: jax.Array
    domain: DomainParams
    metrics: dict[str, jax.Array]
    scheduled: Scheduled

    @property
    def done(self) -> jax.Array:
        return self.terminated | self.truncated


class _Base(NamedTuple):
    """Base and joint quantities of one state, computed once per step."""

    height: jax.Array  # m
    lin_vel: jax.Array  # [3] m/s, base frame
    ang_vel: jax.Array  # [3] rad/s, base frame
    gravity: jax.Array  # [3] unit, base frame
    joint_pos: jax.Array  # [nu] rad, minus the default pose
    joint_vel: jax.Array  # [nu] rad/s


class _Feet(NamedTuple):
    """Feet quantities of one step."""

    contact: jax.Array  # [n_feet] bool
    first_contact: jax.Array  # [n_feet] bool: touching down now
    air_time: jax.Array  # [n_feet] s, including this step
    next_air_time: jax.Array  # [n_feet] s, reset where the foot is down


FAST_STREAM = 0x66617374
"""``fold_in`` data of the fast-walk draws' key."""
FAST_SHARE = 0.8
"""A fast walk's planar command is at least this share of the robot's range (where the
shipped Go2 and B2 fall most: 30 of the Go2's 39 falls in 3,328 pushed episodes came at
|vx| >= 0.8 m/s, docs/locomotion.md)."""


def sample_command(
    key: jax.Array,
    low: jax.Array,
    high: jax.Array,
    zero_prob: float,
    turn_prob: float = 0.0,
    fast_prob: float = 0.0,
) -> jax.Array:
    """A (vx, vy, wz) command [3], uniform in [low, high]; zeros with zero_prob; else
    with turn_prob a turn on the spot (vx = vy = 0); else with fast_prob a fast walk: the
    planar part rescaled, direction kept, so that its largest share of its limit (high
    for a positive component, -low for a negative one) is uniform in [FAST_SHARE, 1]."""
    key_value, key_zero, key_turn = jax.random.split(key, 3)
    # Its own stream: with fast_prob = 0 the commands are those drawn before it existed.
    key_fast, key_share = jax.random.split(jax.random.fold_in(key, FAST_STREAM))
    value = jax.random.uniform(key_value, (3,), minval=low, maxval=high)
    share = planar_share(value, low, high)
    target = jax.random.uniform(key_share, (), minval=FAST_SHARE, maxval=1.0)
    fast = jax.random.bernoulli(key_fast, fast_prob) & (share > 1e-3)
    value = jnp.where(fast, value.at[:2].multiply(target / jnp.maximum(share, 1e-3)), value)
    turn = jax.random.bernoulli(key_turn, turn_prob)
    value = jnp.where(turn, value * jnp.asarray([0.0, 0.0, 1.0]), value)
    return jnp.where(jax.random.bernoulli(key_zero, zero_prob), 0.0, value)


def planar_share(command: jax.Array, low: jax.Array, high: jax.Array) -> jax.Array:
    """The largest share of its limit of the command's (vx, vy): high for a positive
    component, -low for a negative one."""
    limit = jnp.where(command[:2] >= 0.0, high[:2], -low[:2])
    return jnp.max(jnp.abs(command[:2]) / jnp.maximum(limit, 1e-6))


def tracking_by_command(
    command: jax.Array, lin_vel: jax.Array, ang_vel: jax.Array, low: jax.Array, high: jax.Array
) -> dict[str, tuple[jax.Array, jax.Array]]:
    """Each kind of command's tracking error on this step, as (error, applies): the
    linear error (m/s) of walks forward, backwards, sideways (|vy| at least half its
    limit) and fast (FAST_SHARE of the range), the yaw-rate error (rad/s) of turns on the
    spot. Logged while training, they show which gaits a run has learnt (a Go2 learnt to
    walk backwards last, docs/locomotion.md); every step counts, pushes and command
    changes too, so they read higher than the eval's."""
    lin_error = jnp.linalg.norm(lin_vel[:2] - command[:2])
    yaw_error = jnp.abs(ang_vel[2] - command[2])
    planar = jnp.abs(command[:2]).max() > 1e-3
    return {
        "forward": (lin_error, command[0] > 0.1),
        "backwards": (lin_error, command[0] < -0.1),
        "sideways": (lin_error, jnp.abs(command[1]) >= 0.5 * jnp.maximum(high[1], -low[1])),
        "fast": (lin_error, planar_share(command, low, high) >= FAST_SHARE),
        "turn_in_place": (yaw_error, ~planar & (jnp.abs(command[2]) > 0.1)),
    }


def _uniform(key: jax.Array, half_width: float, shape: tuple[int, ...]) -> jax.Array:
    return jax.random.uniform(key, shape, minval=-half_width, maxval=half_width)


class LocomotionEnv:
    """Velocity tracking for one robot; ``reset`` and ``step`` are pure and jit-able.

    Built by ``make_env``. Holds only constants (the MJX model, ids looked up by
    name, the home-pose template); everything that changes lives in EnvState.
    """

    def __init__(
        self, spec: robots.RobotSpec, model: mujoco.MjModel, config: EnvConfig
    ):
        self.spec = spec
        self.config = config
        model = prepare_model(model, spec)
        self.dt = config.control_dt
        self.n_substeps = control_steps(self.dt, model.opt.timestep, "control_dt")
        self.episode_steps = control_steps(
            config.episode_length_s, self.dt, "episode_length_s"
        )
        self.resample_steps = control_steps(
            config.command_resample_s, self.dt, "command_resample_s"
        )
        self.push_steps = control_steps(
            config.push_interval_s, self.dt, "push_interval_s"
        )
        self._base_body = model.body(spec.base_body).id
        check_config(config, float(model.body_mass[self._base_body]))
        self.layout = obs_layout(spec.num_joints, len(spec.foot_names), config.policy_lin_vel)
        # MJX's default device is jax.devices()[0], another process's with several
        device = jax.local_devices()[0]
        self._mx = mjx.put_model(model, impl="jax", device=device)
        self._feet = FeetIds.from_model(model, spec)
        home = home_data(model)
        self._data0 = mjx.put_data(model, home, impl="jax", device=device)
        self._home_qpos = np.asarray(home.qpos, np.float32)
        self._home_ctrl = np.asarray(home.ctrl, np.float32)
        self._home_contact = self._feet.home_contact(
            model, home, config.contact_distance
        )
        self._init_constants()

    def _init_constants(self) -> None:
        spec, config, f32 = self.spec, self.config, np.float32
        self._default_pose = np.asarray(spec.default_pose, f32)
        self._action_scale = np.asarray(spec.action_scale, f32)
        self._torque_limits = np.asarray(spec.torque_limits, f32)
        self._joint_low, self._joint_high = np.asarray(spec.joint_ranges, f32).T
        self._command_low = np.asarray(spec.command_low, f32)
        self._command_high = np.asarray(spec.command_high, f32)
        self._min_height = config.min_height_fraction * spec.standing_height
        self._min_cos_tilt = math.cos(math.radians(config.max_tilt_deg))
        self._height_target = (
            config.rewards.base_height_target_fraction * spec.standing_height
        )
        self._domain_ranges = {
            name: getattr(config, f"{name}_range") for name in DOMAIN_FIELDS
        }
        noise = {
            "base_lin_vel": config.noise_lin_vel,
            "base_ang_vel": config.noise_ang_vel,
            "gravity": config.noise_gravity,
            "joint_pos": config.noise_joint_pos,
            "joint_vel": config.noise_joint_vel,
        }
        self._noise_scale = np.zeros(self.layout.policy_size, f32)
        for name, where in self.layout.policy.items():
            self._noise_scale[where] = config.noise_level * noise.get(name, 0.0)

    @property
    def observation_size(self) -> dict[str, tuple[int, ...]]:
        """Brax's convention for dict observations: key -> shape."""
        return {
            "policy": (self.layout.policy_size,),
            "critic": (self.layout.critic_size,),
        }

    @property
    def action_size(self) -> int:
        return self.spec.num_joints

    @property
    def mjx_model(self) -> mjx.Model:
        """The nominal MJX model (sensors off); see ``randomized_model``."""
        return self._mx

    def sample_domain(self, key: jax.Array) -> DomainParams:
        """One episode's physics factors, uniform in the EnvConfig ranges."""
        return sample_domain(key, self._domain_ranges)

    def randomized_model(self, domain: DomainParams) -> mjx.Model:
        """The MJX model with one env's friction, masses and gains."""
        return randomize_model(self._mx, domain, self._base_body)

    # -- reset and step ------------------------------------------------------

    def scheduled_values(self, config: EnvConfig) -> Scheduled:
        """``config``'s values of the scheduled settings (NumPy; the reward scales x dt)."""
        scales = [np.float32(s * self.dt) for s in config.rewards.scales().values()]
        return Scheduled(
            reward_scales=np.asarray(scales, np.float32),
            turn_in_place_prob=np.float32(config.turn_in_place_prob),
            fast_command_prob=np.float32(config.fast_command_prob),
        )

    def reset(self, key: jax.Array, scheduled: Scheduled | None = None) -> EnvState:
        """A new episode: home pose with noise, fresh physics factors and command.
        ``scheduled`` (default: the config's) is kept in the state for its steps."""
        c = self.config
        if scheduled is None:
            scheduled = jax.tree.map(jnp.asarray, self.scheduled_values(c))
        key, key_domain, key_joints, key_vel, key_command, key_noise = jax.random.split(
            key, 6
        )
        joints = self._default_pose + _uniform(
            key_joints, c.init_joint_noise, (self.action_size,)
        )
        joints = jnp.clip(joints, self._joint_low, self._joint_high)
        qpos = jnp.asarray(self._home_qpos).at[QPOS_JOINTS].set(joints)
        qvel = jnp.zeros(self._mx.nv, jnp.float32)
        qvel = qvel.at[:6].set(_uniform(key_vel, c.init_base_vel_noise, (6,)))
        ctrl = jnp.asarray(self._home_ctrl)
        data = self._data0.replace(qpos=qpos, qvel=qvel, ctrl=ctrl)
        domain = self.sample_domain(key_domain)
        command = self._sample_command(key_command, scheduled)
        last_action = jnp.zeros(self.action_size, jnp.float32)
        contact = jnp.asarray(self._home_contact)
        base = self._base_quantities(qpos, qvel)
        obs = self._observe(base, command, last_action, domain, contact, key_noise)
        zero = jnp.zeros((), jnp.float32)
        return EnvState(
            data=data,
            obs=obs,
            final_obs=obs,
            reward=zero,
            terminated=jnp.zeros((), bool),
            truncated=jnp.zeros((), bool),
            key=key,
            command=command,
            last_action=last_action,
            feet_air_time=jnp.zeros(contact.shape, jnp.float32),
            last_contact=contact,
            step_count=jnp.zeros((), jnp.int32),
            domain=domain,
            metrics={name: zero for name in METRIC_NAMES},
            scheduled=scheduled,
        )

    def step(self, state: EnvState, action: jax.Array) -> EnvState:
        """One control step (n_substeps of physics). No auto-reset.

        Args:
            state: the env's state.
            action: [nu] PD-target offsets, about [-1, 1].

        Returns:
            The next state. A diverged env (NaN/inf in qpos or qvel) keeps its
            previous physics state and reports zero obs and reward, ``terminated``
            and ``metrics["env/nonfinite"] = 1``.
        """
        key, key_command, key_push, key_noise = jax.random.split(state.key, 4)
        step_count = state.step_count + 1
        data = self._simulate(state, action, step_count, key_push)
        finite = jnp.isfinite(data.qpos).all() & jnp.isfinite(data.qvel).all()
        base = self._base_quantities(data.qpos, data.qvel)
        feet, other_contact = self._feet_step(data, state)
        tilted = -base.gravity[2] < self._min_cos_tilt
        fall = other_contact | (base.height < self._min_height) | tilted
        terminated = fall | ~finite
        terms = self._reward_terms(data, base, feet, state, action, terminated)
        reward = self._total_reward(terms)

        resample = step_count % self.resample_steps == 0
        command = jnp.where(
            resample, self._sample_command(key_command, state.scheduled), state.command
        )
        obs = self._observe(
            base, command, action, state.domain, feet.contact, key_noise
        )

        def finite_or_zero(x: jax.Array) -> jax.Array:
            return jnp.where(finite, x, jnp.zeros_like(x))

        metrics = {f"reward/{k}": finite_or_zero(v) for k, v in terms.items()}
        metrics["env/fall"] = (fall & finite).astype(jnp.float32)
        metrics["env/nonfinite"] = (~finite).astype(jnp.float32)
        by_command = tracking_by_command(
            state.command, base.lin_vel, base.ang_vel, self._command_low, self._command_high
        )
        for kind, (error, applies) in by_command.items():
            applies = (applies & finite).astype(jnp.float32)
            metrics[f"masked_mean/track/{kind}/value"] = applies * finite_or_zero(error)
            metrics[f"masked_mean/track/{kind}/mask"] = applies
        obs = jax.tree.map(finite_or_zero, obs)
        return state.replace(
            data=jax.tree.map(partial_where(finite), data, state.data),
            obs=obs,
            final_obs=obs,
            reward=finite_or_zero(reward),
            terminated=terminated,
            truncated=(step_count >= self.episode_steps) & ~terminated,
            key=key,
            command=command,
            last_action=finite_or_zero(action),
            feet_air_time=finite_or_zero(feet.next_air_time),
            last_contact=feet.contact,
            step_count=step_count,
            metrics=metrics,
        )

    def autoreset_step(self, state: EnvState, action: jax.Array) -> EnvState:
        """``step``, then a fresh episode where it ended.

        The returned state's reward, terminated, truncated and metrics are those
        of the step; ``final_obs`` is the step's last observation (to bootstrap
        on a time-out) and ``obs`` the new episode's first where one began.
        """
        stepped = self.step(state, action)
        key, key_reset = jax.random.split(stepped.key)
        fresh = self.reset(key_reset, state.scheduled)
        merged = jax.tree.map(
            partial_where(stepped.done), fresh, stepped.replace(key=key)
        )
        return merged.replace(
            final_obs=stepped.obs,
            reward=stepped.reward,
            terminated=stepped.terminated,
            truncated=stepped.truncated,
            metrics=stepped.metrics,
        )

    # -- pieces of a step ----------------------------------------------------

    def _sample_command(self, key: jax.Array, scheduled: Scheduled) -> jax.Array:
        return sample_command(
            key, self._command_low, self._command_high, self.config.zero_command_prob,
            scheduled.turn_in_place_prob, scheduled.fast_command_prob,
        )  # fmt: skip

    def _simulate(
        self,
        state: EnvState,
        action: jax.Array,
        step_count: jax.Array,
        key_push: jax.Array,
    ) -> mjx.Data:
        """PD targets, a push when one is due, then n_substeps of physics."""
        model = self.randomized_model(state.domain)
        ctrl = self._default_pose + self._action_scale * action
        qvel = state.data.qvel
        if self.config.push_max_speed > 0.0:
            due = step_count % self.push_steps == 0
            qvel = push_base(qvel, key_push, self.config.push_max_speed, due)
        data = state.data.replace(ctrl=ctrl, qvel=qvel)
        return jax.lax.fori_loop(
            0, self.n_substeps, lambda _, d: mjx.step(model, d), data, unroll=unroll_physics()
        )

    def _base_quantities(self, qpos: jax.Array, qvel: jax.Array) -> _Base:
        quat = qpos[QPOS_BASE_QUAT]
        return _Base(
            height=qpos[2],
            lin_vel=rotate_inverse(qvel[QVEL_BASE_LIN], quat),
            ang_vel=qvel[QVEL_BASE_ANG],
            gravity=rotate_inverse(jnp.asarray(GRAVITY_DIRECTION), quat),
            joint_pos=qpos[QPOS_JOINTS] - self._default_pose,
            joint_vel=qvel[QVEL_JOINTS],
        )

    def _feet_step(self, data: mjx.Data, state: EnvState) -> tuple[_Feet, jax.Array]:
        """Contacts and air times (legged_gym's filtered first-contact rule)."""
        contact, other_contact = floor_contacts(
            data, self._feet, self.config.contact_distance
        )
        contact_filt = contact | state.last_contact
        air_time = state.feet_air_time + self.dt
        feet = _Feet(
            contact=contact,
            first_contact=(state.feet_air_time > 0.0) & contact_filt,
            air_time=air_time,
            next_air_time=air_time * ~contact_filt,
        )
        return feet, other_contact

    def _observe(
        self,
        base: _Base,
        command: jax.Array,
        last_action: jax.Array,
        domain: DomainParams,
        contact: jax.Array,
        key_noise: jax.Array,
    ) -> dict[str, jax.Array]:
        fields = {
            "base_lin_vel": base.lin_vel,
            "base_ang_vel": base.ang_vel,
            "gravity": base.gravity,
            "command": command,
            "joint_pos": base.joint_pos,
            "joint_vel": base.joint_vel,
            "last_action": last_action,
            "domain": domain.as_array(),
            "feet_contact": contact.astype(jnp.float32),
        }
        clean = jnp.concatenate([fields[name] for name in self.layout.policy])
        policy = clean
        if self.config.noise_level > 0.0:
            noise = jax.random.uniform(key_noise, clean.shape, minval=-1.0)
            policy = clean + self._noise_scale * noise
        extra = [fields[name] for name in self.layout.critic if name not in self.layout.policy]
        critic = jnp.concatenate([clean, *extra])
        return {"policy": policy, "critic": critic}

    def _reward_terms(
        self,
        data: mjx.Data,
        base: _Base,
        feet: _Feet,
        state: EnvState,
        action: jax.Array,
        terminated: jax.Array,
    ) -> dict[str, jax.Array]:
        """Each term x its scale x dt, in TERMS order (scale 0: not computed)."""
        r, command = self.config.rewards, state.command
        terms = {
            "tracking_lin_vel": lambda: rw._reward_tracking_lin_vel(
                command, base.lin_vel, r.tracking_sigma
            ),
            "tracking_ang_vel": lambda: rw._reward_tracking_ang_vel(
                command, base.ang_vel, r.tracking_sigma
            ),
            "lin_vel_z": lambda: rw._cost_lin_vel_z(base.lin_vel),
            "ang_vel_xy": lambda: rw._cost_ang_vel_xy(base.ang_vel),
            "orientation": lambda: rw._cost_orientation(base.gravity),
            "base_height": lambda: rw._cost_base_height(
                base.height, self._height_target
            ),
            "action_rate": lambda: rw._cost_action_rate(action, state.last_action),
            "torques": lambda: rw._cost_torques(
                data.actuator_force, self._torque_limits
            ),
            "feet_air_time": lambda: rw._reward_feet_air_time(
                feet.air_time,
                feet.first_contact,
                command,
                r.feet_air_time_threshold,
                r.feet_air_time_min_command,
            ),
            "feet_slip": lambda: rw._cost_feet_slip(
                foot_velocity_xy(data, self._feet), feet.contact
            ),
            "termination": lambda: rw._cost_termination(terminated),
        }
        scales, scheduled = r.scales(), state.scheduled.reward_scales
        zero = jnp.zeros((), jnp.float32)
        return {
            name: terms[name]() * scheduled[i] if scales[name] else zero
            for i, name in enumerate(rw.TERMS)
        }

    def _total_reward(self, terms: dict[str, jax.Array]) -> jax.Array:
        """Σ terms; with only_positive, the shaping sum is clipped at 0 first."""
        shaping = sum(v for k, v in terms.items() if k != "termination")
        if self.config.rewards.only_positive:
            shaping = jnp.maximum(shaping, 0.0)
        return shaping + terms["termination"]


def partial_where(condition: jax.Array):
    """``lambda a, b: where(condition, a, b)`` for jax.tree.map."""
    return lambda a, b: jnp.where(condition, a, b)


def unroll_physics() -> bool:
    """Whether a control step's physics substeps are unrolled in the compiled step. On a GPU
    that runs 12 % more physics steps/s (Go2, 8192 envs, H100: 1.34M against 1.20M; PPO end
    to end 1.05M against 0.97M; docs/benchmarks.md) for 1.7-2.3x the compile time; on a
    CPU, where compiling is what the tests wait for, the loop stays."""
    return jax.default_backend() == "gpu"


def make_env(robot: str, config: EnvConfig | None = None) -> LocomotionEnv:
    """The locomotion env of a robot (``go2``, ``b2``, ``h1_2``).

    Args:
        robot: a name in ``lovon_jax.robots.ROBOT_NAMES``.
        config: the env's config (default: ``EnvConfig()``).

    Raises:
        lovon_jax.robots.UnknownRobotError (a ValueError): an unknown robot name.
        ValueError: a config that does not fit the robot (e.g. a control_dt that
            is not a whole number of physics steps).
    """
    spec = robots.load_spec(robot)
    return LocomotionEnv(spec, robots.load_model(robot), config or EnvConfig())
