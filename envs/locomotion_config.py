"""Configs and observation layout of the locomotion env (no jax, no mujoco).

The export and the runtime can read the observation layout from here without
importing the env.
"""

from __future__ import annotations

import dataclasses

# qpos / qvel of a floating-base robot: the free joint first, then the actuated
# joints in actuator order (checked at build time).
QPOS_BASE_POS = slice(0, 3)  # m, world
QPOS_BASE_QUAT = slice(3, 7)  # (w, x, y, z)
QPOS_JOINTS = slice(7, None)  # rad
QVEL_BASE_LIN = slice(0, 3)  # m/s, world frame
QVEL_BASE_ANG = slice(3, 6)  # rad/s, base frame
QVEL_JOINTS = slice(6, None)  # rad/s

POLICY_FIELDS = (
    "base_ang_vel",
    "gravity",
    "command",
    "joint_pos",
    "joint_vel",
    "last_action",
)
LIN_VEL_FIELD = "base_lin_vel"
"""Observed by the policy only with ``EnvConfig.policy_lin_vel`` (first, as legged_gym's
actor has it); the critic always has it."""
CRITIC_EXTRA_FIELDS = (LIN_VEL_FIELD, "domain", "feet_contact")
DOMAIN_FIELDS = (
    "friction_scale",
    "mass_scale",
    "added_base_mass",
    "kp_scale",
    "kd_scale",
)
TERMS: tuple[str, ...] = (
    "tracking_lin_vel",
    "tracking_ang_vel",
    "lin_vel_z",
    "ang_vel_xy",
    "orientation",
    "base_height",
    "action_rate",
    "torques",
    "feet_air_time",
    "feet_slip",
    "termination",
)
"""Term names, in logging order; each is a RewardConfig field and a function suffix."""


@dataclasses.dataclass(frozen=True)
class RewardConfig:
    """Scales (per second) of the reward terms and their shape parameters.

    A scale of 0 switches a term off: it is not computed and logs 0.

    Attributes:
        tracking_lin_vel: exp(-|v_xy - cmd_xy|² / tracking_sigma), v in the base frame.
        tracking_ang_vel: exp(-(ω_z - cmd_wz)² / tracking_sigma), ω in the base frame.
        lin_vel_z: base vertical velocity squared, (m/s)².
        ang_vel_xy: base roll and pitch rates squared, (rad/s)².
        orientation: squared x, y components of gravity in the base frame
            (sin² of the tilt).
        base_height: (base height - target)², m²; the target is
            ``base_height_target_fraction`` of the robot's standing height.
        action_rate: |a_t - a_{t-1}|² of the raw (unscaled) actions.
        torques: Σ (τ / τ_limit)²: actuator torques as a share of their limits, so
            one scale fits robots of any size.
        feet_air_time: Σ (air time - feet_air_time_threshold) over feet touching
            down this step, only while the command's norm exceeds
            ``feet_air_time_min_command`` (rewards steps longer than the threshold).
        feet_slip: Σ |v_foot,xy|² over feet in contact, (m/s)².
        termination: 1 on a fall or a diverged state (not on a time-out).
        tracking_sigma: width σ of the tracking kernels, (m/s)² and (rad/s)².
        base_height_target_fraction: base height target as a share of the spec's
            standing height.
        feet_air_time_threshold: air time (s) that a step must exceed to be rewarded.
        feet_air_time_min_command: command norm below which the air-time reward is 0.
        only_positive: clip the sum of all terms but termination at 0 before adding
            termination (legged_gym's ``only_positive_rewards``), so early policies
            are not taught to end episodes early.
    """

    tracking_lin_vel: float = 1.0
    tracking_ang_vel: float = 0.75
    lin_vel_z: float = -2.0
    ang_vel_xy: float = -0.05
    orientation: float = -1.0
    base_height: float = -10.0
    action_rate: float = -0.01
    torques: float = -0.1
    feet_air_time: float = 1.0
    feet_slip: float = -0.1
    termination: float = -1.0
    tracking_sigma: float = 0.25
    base_height_target_fraction: float = 1.0
    feet_air_time_threshold: float = 0.5
    feet_air_time_min_command: float = 0.1
    only_positive: bool = True

    def scales(self) -> dict[str, float]:
        """Term name -> scale, in TERMS order."""
        return {name: float(getattr(self, name)) for name in TERMS}


TRACKED_COMMANDS = ("forward", "backwards", "sideways", "fast", "turn_in_place")
"""The kinds of command whose tracking error the env reports: ``track/<kind>``, a mean
over the steps of that kind (train.ppo's "masked_mean/" metrics)."""
METRIC_NAMES = (
    tuple(f"reward/{t}" for t in TERMS)
    + ("env/fall", "env/nonfinite")
    + tuple(f"masked_mean/track/{k}/{part}" for k in TRACKED_COMMANDS for part in ("value", "mask"))
)


@dataclasses.dataclass(frozen=True)
class ObsLayout:
    """Ordered observation fields and their slices.

    Attributes:
        policy: field -> slice of the policy observation (``policy_fields``' order).
        critic: field -> slice of the critic observation (the policy fields, then
            those of CRITIC_EXTRA_FIELDS the policy lacks).
    """

    policy: dict[str, slice]
    critic: dict[str, slice]

    @property
    def policy_size(self) -> int:
        return max(s.stop for s in self.policy.values())

    @property
    def critic_size(self) -> int:
        return max(s.stop for s in self.critic.values())


def _slices(sizes: list[tuple[str, int]]) -> dict[str, slice]:
    out, start = {}, 0
    for name, size in sizes:
        out[name] = slice(start, start + size)
        start += size
    return out


def policy_fields(lin_vel: bool = False) -> tuple[str, ...]:
    """The policy observation's fields, in order: POLICY_FIELDS, after the base's linear
    velocity when the policy sees it (``EnvConfig.policy_lin_vel``)."""
    return ((LIN_VEL_FIELD,) if lin_vel else ()) + POLICY_FIELDS


def obs_layout(num_joints: int, num_feet: int, policy_lin_vel: bool = False) -> ObsLayout:
    """The observation layout of a robot with ``num_joints`` actuators and ``num_feet`` feet."""
    widths = {"domain": len(DOMAIN_FIELDS), "feet_contact": num_feet}
    widths.update({n: num_joints for n in ("joint_pos", "joint_vel", "last_action")})
    policy = [(n, widths.get(n, 3)) for n in policy_fields(policy_lin_vel)]
    extra = [(n, widths.get(n, 3)) for n in CRITIC_EXTRA_FIELDS if n not in dict(policy)]
    return ObsLayout(policy=_slices(policy), critic=_slices(policy + extra))


@dataclasses.dataclass(frozen=True)
class EnvConfig:
    """The locomotion env. Ranges are (low, high), drawn uniformly once per episode.

    Attributes:
        control_dt: policy period, s (50 Hz); a whole number of physics steps.
        episode_length_s: time limit of an episode, s (then ``truncated``).
        command_resample_s: a new command is drawn every this many seconds.
        zero_command_prob: probability that a drawn command is (0, 0, 0) (standing).
        turn_in_place_prob: probability that a drawn (non-zero) command turns on the
            spot (vx = vy = 0), as LOVON's search does: uniform commands almost never
            have vx = vy = 0, and a policy trained on them turns only while walking.
        fast_command_prob: probability that a drawn walking command is rescaled to the
            fastest fifth of the range (``sample_command``), where the policies fall
            most; 0 keeps commands uniform. Evaluation always draws the default mix
            (``eval_env_config``).
        policy_lin_vel: the policy also observes the base's linear velocity (base
            frame, with ``noise_lin_vel``), as legged_gym's and MuJoCo Playground's
            actors do; off, it is blind to it, as the shipped policies are. The policy
            file records its fields (``observation_fields``), so the navigation env,
            the eval and ``MujocoRobot`` build what it was trained on.
        noise_level: multiplies every observation-noise amplitude (0 = no noise).
        noise_lin_vel: base linear velocity noise amplitude, m/s (policy_lin_vel).
        noise_ang_vel: base angular velocity noise amplitude, rad/s.
        noise_gravity: projected gravity noise amplitude (unit vector).
        noise_joint_pos: joint position noise amplitude, rad.
        noise_joint_vel: joint velocity noise amplitude, rad/s.
        init_joint_noise: joint positions at reset: default ± this, rad.
        init_base_vel_noise: base linear (m/s) and angular (rad/s) velocity at
            reset: ± this on each of the 6 components.
        friction_scale_range: multiplies the sliding friction of every geom (the
            floor's and the feet's: MuJoCo takes the larger of a pair), unitless.
        mass_scale_range: multiplies every link's mass and inertia, unitless.
        added_base_mass_range: payload added to the base (trunk / pelvis), kg.
        kp_scale_range: multiplies the actuators' stiffness kp, unitless.
        kd_scale_range: multiplies the actuators' damping kd, unitless.
        push_interval_s: the base is kicked every this many seconds of an episode.
        push_max_speed: a kick adds a horizontal velocity of uniform direction and
            magnitude in [0, push_max_speed] to the base, m/s (0 = no pushes).
        max_tilt_deg: a base tilt beyond this ends the episode (a fall), degrees.
        min_height_fraction: a base height below this share of the spec's
            standing height ends the episode (a fall).
        contact_distance: a foot touches the floor when a foot geom's contact
            distance is below this, m.
        rewards: scales and shapes of the reward terms.
    """

    control_dt: float = 0.02
    episode_length_s: float = 20.0
    command_resample_s: float = 10.0
    zero_command_prob: float = 0.1
    turn_in_place_prob: float = 0.2
    fast_command_prob: float = 0.0
    policy_lin_vel: bool = False
    noise_level: float = 1.0
    noise_lin_vel: float = 0.1
    noise_ang_vel: float = 0.2
    noise_gravity: float = 0.05
    noise_joint_pos: float = 0.01
    noise_joint_vel: float = 1.5
    init_joint_noise: float = 0.05
    init_base_vel_noise: float = 0.2
    friction_scale_range: tuple[float, float] = (0.5, 1.25)
    mass_scale_range: tuple[float, float] = (0.9, 1.1)
    added_base_mass_range: tuple[float, float] = (-1.0, 3.0)
    kp_scale_range: tuple[float, float] = (0.9, 1.1)
    kd_scale_range: tuple[float, float] = (0.9, 1.1)
    push_interval_s: float = 5.0
    push_max_speed: float = 0.5
    max_tilt_deg: float = 60.0
    min_height_fraction: float = 0.5
    contact_distance: float = 1e-3
    rewards: RewardConfig = dataclasses.field(default_factory=RewardConfig)


def control_steps(seconds: float, dt: float, name: str) -> int:
    """``seconds`` as a whole number of steps of ``dt``; else a ValueError naming both."""
    steps = round(seconds / dt)
    if steps < 1 or abs(steps * dt - seconds) > 1e-6 * max(1.0, seconds):
        raise ValueError(
            f"EnvConfig.{name} = {seconds} s must be a positive whole number of "
            f"steps of {dt} s"
        )
    return steps


def check_config(config: EnvConfig, base_mass: float) -> None:
    """Raises ValueError for ranges that are empty or would make the base massless."""
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        if f.name.endswith("_range") and not value[0] <= value[1]:
            raise ValueError(f"EnvConfig.{f.name} = {value}: low must not exceed high")
    lightest = base_mass * config.mass_scale_range[0] + config.added_base_mass_range[0]
    if lightest <= 0.0:
        raise ValueError(
            f"EnvConfig: base mass {base_mass:.3f} kg x {config.mass_scale_range[0]} "
            f"+ {config.added_base_mass_range[0]} kg = {lightest:.3f} kg must be positive"
        )
    for name in ("zero_command_prob", "turn_in_place_prob", "fast_command_prob"):
        if not 0.0 <= getattr(config, name) <= 1.0:
            raise ValueError(f"EnvConfig.{name} = {getattr(config, name)} must be in [0, 1]")
