"""Closed-loop object navigation: the L2MM (or the rule teacher) acts at 10 Hz.

One env, pure functions of one scene (vmap them over thousands)::

    env = make_nav_env("go2", NavConfig(kinematic=True))
    state = jax.vmap(env.reset)(scenes, keys)        # scenes: envs.scenes.Scene, batched
    action = rules_policy(state.obs)                 # or make_l2mm_policy(models, params)
    state = jax.vmap(env.step)(state, action)

Every step: the executor (``lovon_jax.executor``) turns the policy's motion and
states into a clamped command and the task's progress; the base follows the
command, through a first-order lag (kinematic mode: no legs) or through the frozen
locomotion policy at 50 Hz on MJX (physics mode, :mod:`envs.navigation_physics`);
the simulated camera (:mod:`envs.camera`) sees the scene from the pose of the
step before (one frame of latency), through the blur gate and the smoother; the
next observation holds the L2MM's inputs, and ``state.teacher`` the teacher's labels
for it for imitation (:func:`lovon_jax.rules.apply_rules`; or, with
``NavConfig.teacher="follow"``, :func:`follow_teacher_labels` for the followed classes;
the fine-tune imitates the teacher of its L2MM's dataset).

Walls and furniture are solid for the base's footprint circle in both modes: a
step that would enter one keeps only its part along the surface it meets (the base
slides past a corner it grazes, and stops when it walks in head-on) and is counted as
a collision. In physics mode they are not MJX geoms (the robot walks on the
locomotion model's flat floor); the free joint is moved to where the base slid.

Success is what the executor declares (``success`` held while stopped); the env
also checks it against the noise-free box of the true target
(``success_tolerance`` x thresholds) and counts a declaration that fails the check
as a false success. Bad input: a non-finite motion stops the robot and is counted;
states outside the enums are counted (``stats["invalid"]``) and the evaluation
raises on them.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from lovon_jax import executor as ex
from lovon_jax import robots, rules
from lovon_jax.config import ConfigError
from lovon_jax.vocab import class_indices, load_vocabulary

from . import camera as cam
from .navigation_rollout import make_rollout
from .scenes import ROBOT_RADIUS, Scene
from .scenes_geometry import box_normals, circle_box_distance

__all__ = ["NavAction", "NavConfig", "NavEnv", "NavRewardConfig", "NavState", "episode_success",
           "follow_teacher_labels", "make_l2mm_policy", "make_nav_env", "make_rollout", "rules_policy", "teacher_labels"]  # fmt: skip

PERSON_CLEARANCE = 0.45  # m: a walking target keeps this far from the robot's footprint
STAT_NAMES = (
    "path_length", "collisions", "falls", "nonfinite", "invalid", "searches", "search_steps",
    "successes", "false_successes", "rearms", "reach_step", "done_step", "tracking_lost",
    "tracking_length", "tracking_failed", "colliding", "running_steps", "speed_error_sum",
)  # fmt: skip


@dataclasses.dataclass(frozen=True)
class NavRewardConfig:
    """Reward terms for fine-tuning (summed per step).

    Attributes:
        progress: per metre the camera came closer to the current target.
        success: per verified sub-goal success.
        time: per second (negative: be quick).
        collision: per collision (a step into a wall, furniture or an object).
        fall: per fall (physics mode).
        false_success: per declared success the true box does not support.
        speed: per second, per m/s the forward command differs from the instruction's
            speed in a running step (input state running, as the rules label motion).
            The instructed speed is the user's; without this term the time reward and
            the discount taught fine-tuned L2MMs to walk 8-14 % faster than told.
        tracking: per second a followed target (a moving person) is out of the
            Gym-Unreal tracking sector, which the protocol's SR measures and progress
            and success (reached once) do not pay for. Off: at −1 the gpu preset's
            20-call fine-tune kept the SR where it was without it (0.61; docs/results.md).
    """

    progress: float = 1.0
    success: float = 10.0
    time: float = -0.1
    collision: float = -1.0
    fall: float = -10.0
    false_success: float = -2.0
    speed: float = -5.0
    tracking: float = 0.0


@dataclasses.dataclass(frozen=True)
class NavConfig:
    """The navigation env.

    Attributes:
        kinematic: the base follows the command through a first-order lag (no
            legs); False: the frozen locomotion policy on MJX physics.
        control_dt: the policy's period, s (10 Hz).
        episode_length_s: time limit of an episode, s (then ``truncated``).
        lag_tau: time constant of the kinematic base's velocity lag, s.
        gait_bob: kinematic mode: vertical camera bob amplitude per m/s, m.
        gait_vibration: kinematic mode: roll/pitch rate per m/s of speed, rad/s
            (feeds the camera's sharpness as a physics gait would).
        success_tolerance: a declared success counts when the true box reaches this
            share of both thresholds.
        tracking_sector_deg: the Gym-Unreal protocol's view sector (full angle).
        tracking_range: its range, m.
        tracking_lost_steps: consecutive steps out of the sector that end tracking.
        executor: the executor's success, timeout and re-arm settings.
        camera: the simulated detector.
        rewards: reward scales.
        teacher: the labels ``state.teacher`` holds, which the fine-tune imitates:
            ``pretrained`` (the teacher that labelled the L2MM's pretraining data,
            ``generator.teacher``: the fine-tune resolves it; an env made on its own
            uses the rules), ``rules`` (LOVON's) or ``follow`` (the rules with the four
            departures that keep a walking person in view, ``follow_teacher_labels``,
            where the instruction names one of ``followed_classes``).
        followed_classes: the classes the follow teacher keeps in view.
    """

    kinematic: bool = True
    control_dt: float = 0.1
    episode_length_s: float = 60.0
    lag_tau: float = 0.2
    gait_bob: float = 0.01
    gait_vibration: float = 0.4
    success_tolerance: float = 0.9
    tracking_sector_deg: float = 90.0
    tracking_range: float = 7.5
    tracking_lost_steps: int = 50
    executor: ex.ExecutorConfig = dataclasses.field(default_factory=ex.ExecutorConfig)
    camera: cam.CameraConfig = dataclasses.field(default_factory=cam.CameraConfig)
    rewards: NavRewardConfig = dataclasses.field(default_factory=NavRewardConfig)
    teacher: str = "pretrained"
    followed_classes: tuple[str, ...] = ("person",)

    def __post_init__(self):
        if self.teacher not in TEACHERS:
            raise ConfigError(f"unknown teacher {self.teacher!r}: choose one of {', '.join(TEACHERS)}")

    @property
    def episode_steps(self) -> int:
        return max(1, round(self.episode_length_s / self.control_dt))


class NavAction(NamedTuple):
    """What a policy returns per env ([B, ...] batched).

    Attributes:
        motion: [..., 3] (vx m/s, vy m/s, wz rad/s).
        mission_state, search_state: [...] int32 next states.
    """

    motion: Any
    mission_state: Any
    search_state: Any


@struct.dataclass
class NavState:
    """One env's state.

    Attributes:
        scene: the scene (object positions change in ``moving`` and ``displaced``).
        pose: [3] base (x, y, yaw) in the world, m and rad.
        velocity: [3] base-frame (vx, vy, wz): the kinematic base's, or measured.
        tilt_rate: [] |roll, pitch rate| of the base, rad/s (sharpness).
        loco: the locomotion env's state (physics mode; None when kinematic).
        executor: the executor's memory.
        perception: blur gate and smoother.
        obs: the L2MM's inputs for the next step (``OBS_FIELDS``).
        teacher: the rules' labels for ``obs`` (motion, mission_state,
            search_state, rule).
        stats: per-episode counters (``STAT_NAMES``).
        reward, terminated (a fall), truncated (the time limit), done.
        step: control steps taken.
        walked: how far a moving target has walked along its path, m.
        key: the env's PRNG key.
    """

    scene: Scene
    pose: jax.Array
    velocity: jax.Array
    tilt_rate: jax.Array
    loco: Any
    executor: ex.ExecutorState
    perception: cam.PerceptionState
    obs: dict[str, jax.Array]
    teacher: rules.RuleLabels
    stats: dict[str, jax.Array]
    reward: jax.Array
    terminated: jax.Array
    truncated: jax.Array
    done: jax.Array
    step: jax.Array
    walked: jax.Array
    key: jax.Array


def rules_policy(obs: dict[str, jax.Array]) -> NavAction:
    """The rule teacher as a policy (batched or not): LOVON's rules on the observation."""
    labels = teacher_labels(obs)
    return NavAction(labels.motion, labels.mission_state, labels.search_state)


def teacher_labels(obs: dict[str, jax.Array]) -> rules.RuleLabels:
    """The rules' labels of an observation: the dataset's labels for these inputs."""
    return rules.apply_rules(
        same=obs["same"], target_detected=obs["detected_class"] == obs["target_class"],
        conf_c=obs["conf"], cx_c=obs["cx"], w_c=obs["w"], h_c=obs["h"],
        w_threshold_c=obs["w_threshold_c"], h_threshold_c=obs["h_threshold_c"],
        speed_c=obs["speed_c"], mission_in=obs["mission_in"], search_in=obs["search_in"], xp=jnp,
    )  # fmt: skip


def target_seen(obs: dict[str, jax.Array]) -> jax.Array:
    """The detector reports the target with a confidence the rules count (rule 7's)."""
    return (obs["detected_class"] == obs["target_class"]) & (obs["conf"] >= rules.MIN_CONFIDENCE_C)


FOLLOW_SEARCH_YAW_RATE = rules.FOLLOW_SEARCH_YAW_RATE
TEACHERS = ("pretrained",) + rules.TEACHERS


def follow_teacher_labels(obs: dict[str, jax.Array], followed: Any = True) -> rules.RuleLabels:
    """The follow teacher's labels: the rules with the four departures of
    :func:`lovon_jax.rules.follow_departures` that keep a walking person in view
    (docs/navigation.md, "What an SR of 0.95 takes"), where ``followed`` ([...] bool:
    the instruction names a class that walks; default everywhere)."""
    return rules.follow_departures(
        teacher_labels(obs), followed=jnp.asarray(followed, bool), seen=target_seen(obs), same=obs["same"],
        cx_c=obs["cx"], mission_in=obs["mission_in"], xp=jnp)  # fmt: skip


def running_speed_offset(vx, obs: dict[str, jax.Array]):
    """(running, offset): whether each step is a running one (input state running: the
    rules label its motion [speed, 0, wz]) and its forward speed ``vx`` minus the
    instruction's there (0 elsewhere). The env's speed reward and the fine-tune's speed
    hold both measure this."""
    running = obs["mission_in"] == rules.RUNNING
    return running, jnp.where(running, vx - obs["speed_c"] / 100.0, 0.0)


def make_l2mm_policy(models, params) -> Callable[[dict], NavAction]:
    """The pretrained L2MM as a batched policy (argmax states, predicted motion).

    Args:
        models: ``lovon_jax.models.language.LanguageModels``; params: its parameters.
    """
    from lovon_jax.models.language import forward

    def policy(obs: dict[str, jax.Array]) -> NavAction:
        out = forward(models, params, obs)
        return NavAction(out["motion"], jnp.argmax(out["mission_logits"], -1).astype(jnp.int32),
                         jnp.argmax(out["search_logits"], -1).astype(jnp.int32))  # fmt: skip

    return policy


class GoalView(NamedTuple):
    """The true target from the camera of one frame (noise-free).

    Attributes:
        reached: its box reaches ``success_tolerance`` x both thresholds.
        in_sector: inside the tracking sector and range, in line of sight.
        distance: base to target, planar, m.
    """

    reached: jax.Array
    in_sector: jax.Array
    distance: jax.Array


def _tree_where(condition, a, b):
    return jax.tree.map(lambda x, y: jnp.where(condition, x, y), a, b)


class NavEnv:
    """Closed-loop navigation for one robot; ``reset`` and ``step`` are pure."""

    def __init__(self, robot: str, config: NavConfig, locomotion_policy_dir=None,
                 class_names: Sequence[str] | None = None):  # fmt: skip
        self.robot = robot
        self.config = config
        self.spec = robots.load_spec(robot)
        self.mount = cam.camera_mount(robot)
        self.radius = ROBOT_RADIUS[robot]
        self.command_low = np.asarray(self.spec.command_low, np.float32)
        self.command_high = np.asarray(self.spec.command_high, np.float32)
        class_names = tuple(class_names or load_vocabulary().class_names)
        self.num_classes = len(class_names)  # the detector's classes (the vocabulary's), for the smoother's vote
        self._teacher = teacher_labels
        if config.teacher == "follow":
            ids = class_indices(class_names, config.followed_classes, "nav.followed_classes", ConfigError)
            followed = jnp.asarray(np.isin(np.arange(len(class_names)), ids))
            self._teacher = lambda obs: follow_teacher_labels(obs, followed[obs["target_class"]])
        self.physics = None
        if not config.kinematic:
            from .navigation_physics import PhysicsBase

            self.physics = PhysicsBase(robot, config.control_dt, locomotion_policy_dir)

    # -- reset -----------------------------------------------------------------

    def reset(self, scene: Scene, key: jax.Array) -> NavState:
        """A new episode in ``scene`` (one scene, unbatched arrays)."""
        scene = jax.tree.map(jnp.asarray, scene)
        key, key_loco = jax.random.split(key)
        loco = None if self.physics is None else self.physics.reset(key_loco, scene.start)
        executor = ex.initial_state((), jnp)
        perception = cam.initial_perception((), self.config.camera, jnp)
        null = jnp.zeros(5, jnp.float32)
        obs = self._observe(scene, executor, jnp.int32(-1), null)
        zero = jnp.zeros((), jnp.float32)
        stats = {name: zero for name in STAT_NAMES}
        stats["reach_step"] = stats["done_step"] = jnp.float32(-1)
        return NavState(
            scene=scene, pose=jnp.asarray(scene.start, jnp.float32), velocity=jnp.zeros(3, jnp.float32),
            tilt_rate=zero, loco=loco, executor=executor, perception=perception, obs=obs,
            teacher=self._teacher(obs), stats=stats, reward=zero, terminated=jnp.zeros((), bool),
            truncated=jnp.zeros((), bool), done=jnp.zeros((), bool), step=jnp.zeros((), jnp.int32),
            walked=jnp.zeros((), jnp.float32), key=key,
        )  # fmt: skip

    # -- step ------------------------------------------------------------------

    def step(self, state: NavState, action: NavAction) -> NavState:
        """One control step (see the module docstring). A finished env stays as it is."""
        new = self._step(state, action)
        return _tree_where(state.done, state, new)

    def _step(self, state: NavState, action: NavAction) -> NavState:
        c = self.config
        key, key_det, key_sharp = jax.random.split(state.key, 3)
        scene, obs = state.scene, state.obs
        k = jnp.minimum(state.executor.subgoal, scene.num_subgoals - 1)
        executor, command, events = ex.executor_step(
            state.executor, c.executor, motion=action.motion, mission_out=action.mission_state,
            search_out=action.search_state,
            target_seen=target_seen(obs),
            w_c=obs["w"], h_c=obs["h"], w_threshold_c=obs["w_threshold_c"], h_threshold_c=obs["h_threshold_c"],
            follow=scene.follow[k], num_subgoals=scene.num_subgoals, command_low=self.command_low,
            command_high=self.command_high, xp=jnp,
        )  # fmt: skip
        # The camera frame of this step was taken at the pose before the motion (one
        # frame of latency). A new sub-goal's instruction goes to the IOE first, so the
        # detector is already asked for its class and the perception starts afresh.
        k_next = jnp.minimum(executor.subgoal, scene.num_subgoals - 1)
        cam_pos, cam_rot = self._camera(state, state.pose)
        raw = self._detect(key_det, scene, cam_pos, cam_rot, k_next, state.velocity[2])
        sharp = cam.sharpness(key_sharp, c.camera, state.velocity[2],
                              jnp.linalg.norm(state.velocity[:2]), state.tilt_rate)  # fmt: skip
        fresh = cam.initial_perception((), c.camera, jnp)
        memory = _tree_where(k_next != k, fresh, state.perception)
        perception, cls, box = cam.perceive(memory, raw, sharp, c.camera, self.num_classes, jnp)
        goal_view = self._goal_view(scene, state.pose, cam_pos, cam_rot, k)
        pose, velocity, tilt, loco, collided, fell = self._move(state, command)
        scene, walked = self._move_objects(scene, state.step + 1, state.walked, pose)
        next_obs = self._observe(scene, executor, cls, box)
        running, offset = running_speed_offset(command[0], obs)
        speed_error = jnp.abs(offset)
        stats, reward = self._account(state, events, executor, goal_view, pose, collided, fell, k,
                                      running, speed_error)  # fmt: skip
        terminated = fell
        truncated = (state.step + 1 >= c.episode_steps) & ~terminated
        return state.replace(
            scene=scene, pose=pose, velocity=velocity, tilt_rate=tilt, loco=loco, executor=executor,
            perception=perception, obs=next_obs, teacher=self._teacher(next_obs), stats=stats, reward=reward,
            terminated=terminated, truncated=truncated, done=executor.done | terminated | truncated,
            step=state.step + 1, walked=walked, key=key,
        )  # fmt: skip

    # -- pieces ----------------------------------------------------------------

    def _camera(self, state: NavState, pose):
        """The camera's pose: from the MJX base (physics) or the heading plus a gait bob."""
        if self.physics is not None:
            qpos = state.loco.data.qpos
            return cam.camera_pose(self.mount, qpos[:3], base_rot=cam.quat_to_matrix(qpos[3:7], jnp), xp=jnp)
        speed = jnp.linalg.norm(state.velocity[:2])
        bob = self.config.gait_bob * speed * jnp.sin(2 * jnp.pi * 2.5 * state.step * self.config.control_dt)
        return cam.camera_pose(self.mount, jnp.stack([pose[0], pose[1], bob]), yaw=pose[2], xp=jnp)

    def _view(self, scene: Scene, cam_pos, cam_rot, obj):
        box = (scene.object_pos[obj], scene.object_half[obj], scene.object_yaw[obj])
        obstacles = (scene.obstacle_pos, scene.obstacle_half, scene.obstacle_yaw, scene.obstacle_valid)
        return cam.ideal_box(cam_pos, cam_rot, self.mount, box, obstacles, self.config.camera.max_range, jnp)

    def _detect(self, key, scene: Scene, cam_pos, cam_rot, k, yaw_rate):
        """The detector asked for the sub-goal's query class (one object of it, if any)."""
        is_query = (scene.object_class == scene.query_class[k]) & scene.object_valid
        proj, hidden, seen = self._view(scene, cam_pos, cam_rot, jnp.argmax(is_query))
        seen = seen & jnp.any(is_query)
        return cam.detect(key, self.config.camera, proj, hidden, seen, scene.query_class[k], yaw_rate)

    def _goal_view(self, scene: Scene, pose, cam_pos, cam_rot, k) -> GoalView:
        """The true target seen without noise: success check, tracking protocol, progress."""
        goal = scene.goal_object[k]
        proj, hidden, seen = self._view(scene, cam_pos, cam_rot, goal)
        _, _, w, h = cam.box_fields(proj.box, jnp)
        tol = self.config.success_tolerance
        reached = seen & (w * 100 >= tol * scene.w_threshold_c[k]) & (h * 100 >= tol * scene.h_threshold_c[k])
        to_goal = scene.object_pos[goal, :2] - pose[:2]
        bearing = jnp.arctan2(to_goal[1], to_goal[0]) - pose[2]
        bearing = jnp.arctan2(jnp.sin(bearing), jnp.cos(bearing))
        sector = np.radians(self.config.tracking_sector_deg) / 2
        in_sector = (hidden < 1.0) & (jnp.abs(bearing) <= sector)
        in_sector &= jnp.linalg.norm(to_goal) <= self.config.tracking_range
        return GoalView(reached, in_sector, jnp.linalg.norm(to_goal))

    def _move(self, state: NavState, command):
        """The base follows the command for one control step; walls stop it."""
        scene = state.scene
        push = (state.step == scene.push_step).astype(jnp.float32) * scene.push_velocity  # [2] world m/s
        if self.physics is not None:
            loco, pose, velocity, tilt, fell = self.physics.advance(state.loco, command, push)
        else:
            alpha = 1.0 - np.exp(-self.config.control_dt / self.config.lag_tau)
            c, s = jnp.cos(state.pose[2]), jnp.sin(state.pose[2])
            kick = jnp.stack([c * push[0] + s * push[1], -s * push[0] + c * push[1], 0.0])
            velocity = state.velocity + kick
            velocity = velocity + alpha * (command - velocity)
            world = jnp.stack([c * velocity[0] - s * velocity[1], s * velocity[0] + c * velocity[1]])
            dt = self.config.control_dt
            pose = jnp.concatenate([state.pose[:2] + dt * world, state.pose[2:] + dt * velocity[2:]])
            tilt = self.config.gait_vibration * jnp.linalg.norm(velocity[:2])
            loco, fell = None, jnp.zeros((), bool)
        pose = pose.at[2].set(jnp.arctan2(jnp.sin(pose[2]), jnp.cos(pose[2])))
        # a step into a wall, furniture or an object keeps only its part along the
        # surface it meets (the base slides past a corner it grazes; head-on, it stops);
        # a base already inside (an object moved onto it) may move, to get out
        collided = self._collides(scene, pose[:2]) & ~self._collides(scene, state.pose[:2])
        pose = jnp.where(collided, pose.at[:2].set(self._slide(scene, state.pose[:2], pose[:2])), pose)
        if self.physics is not None:
            loco = self.physics.place(loco, pose, collided)
        else:
            velocity = jnp.where(collided, velocity * jnp.asarray([0.0, 0.0, 1.0]), velocity)
        return pose, velocity, tilt, loco, collided, fell

    @staticmethod
    def _blockers(scene: Scene):
        """(centre, half, yaw, valid) of every wall, piece of furniture and solid object."""
        keep = scene.object_valid & scene.object_blocks
        centre = jnp.concatenate([scene.obstacle_pos[:, :2], scene.object_pos[:, :2]])
        half = jnp.concatenate([scene.obstacle_half[:, :2], scene.object_half[:, :2]])
        yaw = jnp.concatenate([scene.obstacle_yaw, scene.object_yaw])
        return centre, half, yaw, jnp.concatenate([scene.obstacle_valid, keep])

    def _collides(self, scene: Scene, xy):
        centre, half, yaw, valid = self._blockers(scene)
        dist = circle_box_distance(xy, centre, half, yaw, jnp)
        return jnp.any(valid & (dist < self.radius))

    def _slide(self, scene: Scene, start, end):
        """Where a blocked step from ``start`` to ``end`` ends: its component into the
        blockers the base would enter is removed; if that still collides, ``start``."""
        centre, half, yaw, valid = self._blockers(scene)
        hit = valid & (circle_box_distance(end, centre, half, yaw, jnp) < self.radius)
        normals = box_normals(start, centre, half, yaw, jnp)  # [N, 2], outward at start
        step = end - start
        for _ in range(2):  # a corner between two blockers: remove both inward parts
            inward = jnp.minimum(normals @ step, 0.0) * hit  # [N]
            worst = jnp.argmin(inward)
            step = step - inward[worst] * normals[worst]
        slid = start + step
        return jnp.where(self._collides(scene, slid), start, slid)

    def _move_objects(self, scene: Scene, step, walked, pose):
        """The moving target walks its path there and back, and waits rather than walk
        into the robot; the displaced one jumps once."""
        goal = scene.goal_object[0]
        ahead = walked + scene.move_speed * self.config.control_dt
        walking = self._on_path(scene, ahead)
        blocked = jnp.linalg.norm(walking - pose[:2]) < self.radius + PERSON_CLEARANCE
        walked = jnp.where(blocked, walked, ahead)
        xy = jnp.where(blocked, self._on_path(scene, walked), walking)
        pos = jnp.where(scene.move_speed > 0, jnp.concatenate([xy, scene.object_pos[goal, 2:]]), scene.object_pos[goal])
        pos = jnp.where((scene.displace_step >= 0) & (step >= scene.displace_step), scene.displace_pos, pos)
        return scene.replace(object_pos=scene.object_pos.at[goal].set(pos)), walked

    def _on_path(self, scene: Scene, walked):
        total = jnp.maximum(scene.path_length[-1], 1e-6)
        s = total - jnp.abs(total - jnp.mod(walked, 2 * total))  # there and back
        last = scene.waypoints.shape[0] - 2
        segment = jnp.clip(jnp.searchsorted(scene.path_length, s, side="right") - 1, 0, last)
        a, b = scene.waypoints[segment], scene.waypoints[segment + 1]
        span = jnp.maximum(scene.path_length[segment + 1] - scene.path_length[segment], 1e-6)
        return a + jnp.clip((s - scene.path_length[segment]) / span, 0.0, 1.0) * (b - a)

    def _observe(self, scene: Scene, executor: ex.ExecutorState, cls, box) -> dict[str, jax.Array]:
        """The L2MM's inputs (token ids of both instructions, detection in hundredths, states)."""
        k = jnp.minimum(executor.subgoal, scene.num_subgoals - 1)
        prev_row = jnp.where(executor.same, k + 1, k)
        box_c = rules.to_centi(box, jnp)
        null = cls < 0
        box_c = jnp.where(null, 0, box_c)
        return {
            "prev_ids": scene.instruction_ids[prev_row], "prev_len": scene.instruction_len[prev_row],
            "cur_ids": scene.instruction_ids[k + 1], "cur_len": scene.instruction_len[k + 1],
            "detected_class": cls.astype(jnp.int32), "conf": box_c[0], "cx": box_c[1], "cy": box_c[2],
            "w": box_c[3], "h": box_c[4], "mission_in": executor.mission, "search_in": executor.search,
            "same": executor.same, "target_class": scene.object_class[scene.goal_object[k]],
            "speed_c": scene.speed_c[k], "w_threshold_c": scene.w_threshold_c[k],
            "h_threshold_c": scene.h_threshold_c[k],
        }  # fmt: skip

    def _account(self, state: NavState, events: ex.StepEvents, executor: ex.ExecutorState, view: GoalView,
                 pose, collided, fell, k, running, speed_error):  # fmt: skip
        """This step's counters and reward."""
        c, r = self.config, self.config.rewards
        stats = dict(state.stats)

        def f(x):
            return x.astype(jnp.float32)

        step = f(state.step + 1)
        good, bad = events.succeeded & view.reached, events.succeeded & ~view.reached
        stats["path_length"] += jnp.linalg.norm(pose[:2] - state.pose[:2])
        new_collision = collided & (state.stats["colliding"] == 0)  # pushing on counts once
        for name, event in (("collisions", new_collision), ("falls", fell), ("nonfinite", events.nonfinite),
                            ("invalid", events.invalid_state), ("searches", events.new_search),
                            ("search_steps", events.searching), ("successes", good),
                            ("false_successes", bad), ("rearms", events.rearmed)):  # fmt: skip
            stats[name] = stats[name] + f(event)
        stats["reach_step"] = jnp.where((stats["reach_step"] < 0) & good, step, stats["reach_step"])
        finished = (executor.done | fell) & ~state.executor.done
        stats["done_step"] = jnp.where(finished & (stats["done_step"] < 0), step, stats["done_step"])
        lost = jnp.where(view.in_sector, 0.0, stats["tracking_lost"] + 1)
        failed = (stats["tracking_failed"] > 0) | (lost >= c.tracking_lost_steps)
        stats["tracking_lost"], stats["tracking_failed"] = lost, f(failed)
        stats["tracking_length"] += f(~failed)
        stats["colliding"] = f(collided)
        stats["running_steps"] += f(running)
        stats["speed_error_sum"] += speed_error
        goal = state.scene.goal_object[k]
        progress = view.distance - jnp.linalg.norm(state.scene.object_pos[goal, :2] - pose[:2])
        out_of_view = state.scene.follow[k] & ~view.in_sector
        reward = (r.progress * progress + r.success * f(good) + r.time * c.control_dt
                  + r.collision * f(collided) + r.fall * f(fell) + r.false_success * f(bad)
                  + (r.speed * speed_error + r.tracking * f(out_of_view)) * c.control_dt)  # fmt: skip
        return stats, reward


def make_nav_env(robot: str, config: NavConfig | None = None, locomotion_policy_dir=None,
                 class_names: Sequence[str] | None = None) -> NavEnv:  # fmt: skip
    """The navigation env of a robot.

    Args:
        robot: ``go2``, ``b2`` or ``h1_2``.
        config: the env's config (default ``NavConfig()``: kinematic).
        locomotion_policy_dir: physics mode: the frozen locomotion policy
            (``policy.json`` + ``policy.safetensors``); None: the one shipped at
            ``robots/<robot>/policy``.
        class_names: the detector's classes (the vocabulary's; default the shipped 80 COCO).

    Raises:
        lovon_jax.robots.UnknownRobotError: an unknown robot.
        FileNotFoundError / PolicyFileError: physics mode without a usable policy.
    """
    return NavEnv(robot, config or NavConfig(), locomotion_policy_dir, class_names)


def episode_success(state: NavState) -> Any:
    """[...] bool: every sub-goal succeeded (a following one: reached once), each
    success confirmed by the true box, and no fall."""
    stats, executor, scene = state.stats, state.executor, state.scene
    complete = (executor.done & ~executor.failed) | (scene.follow[..., 0] & ~executor.failed)
    return (complete & (stats["false_successes"] == 0) & (stats["successes"] >= scene.num_subgoals)
            & (stats["falls"] == 0))  # fmt: skip

