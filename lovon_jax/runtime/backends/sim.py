"""The ``sim`` back-end: the robot on plain MuJoCo (CPU), no MJX, no JAX.

The bundle's locomotion policy (NumPy) walks the robot at its control rate
(:class:`lovon_jax.runtime.mujoco_robot.MujocoRobot`); the scene's objects are
boxes of their class's size, each in its class's colour
(:func:`lovon_jax.perception.detectors.class_color`), so the colour detector
finds them in the front camera's rendered pixels and the blur gate measures real
frames. A generated scene's walls and furniture are static boxes in grey and
brown (saturation below the colour detector's cut) that hide what is behind them.
The robot's feet and trunk collide with them, and so does a small sphere around the
front camera (:data:`CAMERA_GUARD_RADIUS`). Objects standing on the floor block the
robot, as in the navigation env, but through the camera guard alone: it keeps the
lens from entering a box the robot walks up to (a camera inside a box sees none of
it, and the target vanishes just as it should fill the view), and the legs pass
through, since a dog-sized box would trip the feet where the navigation env, whose
collisions stop the base, never does. Table-top objects collide with nothing.

A scene is a :class:`SimScene` (objects, walls and furniture, the robot's start
pose and, for a generated scene, its own task). :func:`generated_scene` reads one
scene of the project's generator (``envs/scenes.py``, ``lovon run --scene
heldout:SEED``) by its arrays' field names (the runtime never imports envs/);
:func:`task_scene` lays a plan's targets out on an empty floor when no scene is
given.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np

from lovon_jax.envs.scenes_layout import CLASS_SIZES
from lovon_jax.perception.detectors import ProjectedObject, class_color
from lovon_jax.runtime.locomotion_policy import LocomotionPolicy

# Classes without a size in the scene generator's table (x, y, z extents, m).
DEFAULT_SIZE = (0.4, 0.4, 0.6)
OBJECT_PREFIX = "lovon_object_"
CAMERA_GUARD = "lovon_camera_guard"
# The camera's collision sphere, m: a real camera sits in a housing a few cm deep.
CAMERA_GUARD_RADIUS = 0.06
# Contact bits: the floor (contype 1) touches the robot's feet and trunk (conaffinity 1);
# walls and furniture touch those and the camera guard (conaffinity 2), the floor does
# not; floor-standing objects touch the camera guard alone.
GUARD_CONAFFINITY = 2
SOLID_CONTYPE = 1 | GUARD_CONAFFINITY
OBJECT_CONTYPE = GUARD_CONAFFINITY
# The cameras' near clipping plane, m. MuJoCo puts it at vis.map.znear x the model's
# extent: 0.18 m in a generated 18 m scene, which cut away the faces of a target the
# robot had walked up to.
NEAR_PLANE_M = 0.01
OBSTACLE_PREFIX = "lovon_obstacle_"
WALL_RGBA = (0.72, 0.72, 0.75, 1.0)  # saturation 0.04
FURNITURE_RGBA = (0.55, 0.42, 0.3, 1.0)  # saturation 0.45 (the colour detector's cut is 0.7)


@dataclasses.dataclass(frozen=True)
class SceneObject:
    """A box standing on the floor (or on a support, ``base_height`` up).

    Attributes:
        name: Its class name.
        cls: Its class index in the bundle's class list.
        position: (x, y) of its centre, m.
        size: (x, y, z) extents, m.
        yaw: Its heading, rad.
        base_height: Height of its bottom face, m.
        blocks: The robot cannot walk into it (it stands on the floor), as in the
            navigation env: it stops the camera guard; a table-top object collides
            with nothing.
    """

    name: str
    cls: int
    position: tuple[float, float]
    size: tuple[float, float, float]
    yaw: float = 0.0
    base_height: float = 0.0
    blocks: bool = True

    def corners(self) -> np.ndarray:
        """The box's 8 corners in the world.  # [8, 3]"""
        half = np.asarray(self.size) / 2.0
        signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        centre = np.array([*self.position, self.base_height + half[2]])
        return centre + (signs * half) @ rot.T


@dataclasses.dataclass(frozen=True)
class Obstacle:
    """A static box the robot cannot walk through: a wall or a piece of furniture.

    Attributes:
        kind: ``"wall"`` or ``"furniture"``.
        centre: (x, y, z) of its centre, m.
        size: (x, y, z) extents, m.
        yaw: Its heading, rad.
    """

    kind: str
    centre: tuple[float, float, float]
    size: tuple[float, float, float]
    yaw: float = 0.0


@dataclasses.dataclass(frozen=True)
class SimScene:
    """Objects, walls and furniture, and the robot's start pose (x m, y m, yaw rad).

    Attributes:
        objects: The detectable objects (visual boxes in their class colours).
        start: The robot's start pose.
        obstacles: Walls and furniture (collidable).
        task: A generated scene's own task (its sub-goal instructions joined by
            ", then "), None otherwise.
        info: What the summary reports about a generated scene (split, family,
            seed, objects), empty otherwise.
    """

    objects: tuple[SceneObject, ...]
    start: tuple[float, float, float] = (0.0, 0.0, 0.0)
    obstacles: tuple[Obstacle, ...] = ()
    task: str | None = None
    info: dict = dataclasses.field(default_factory=dict)


def object_size(name: str) -> tuple[float, float, float]:
    """The class's true size, as the navigation scenes use it."""
    return CLASS_SIZES[name][:3] if name in CLASS_SIZES else DEFAULT_SIZE


def task_scene(
    targets: Sequence[str],
    class_names: Sequence[str],
    distance: float = 2.5,
    seed: int = 0,
) -> SimScene:
    """One object per target, each ``distance`` from the last, in a new direction.

    Every next target lies off to a side (60-150 degrees from the robot's heading
    at the last target), so each sub-goal starts with a real search.
    """
    rng = np.random.default_rng(seed)
    objects, x, y, heading = [], 0.0, 0.0, 0.0
    for i, name in enumerate(targets):
        turn = 0.0 if i == 0 else float(rng.uniform(1.0, 2.6)) * (1 if i % 2 else -1)
        heading += turn
        x, y = x + distance * math.cos(heading), y + distance * math.sin(heading)
        objects.append(SceneObject(name, class_names.index(name), (x, y), object_size(name), heading))
    return SimScene(tuple(objects))


def generated_scene(arrays, info, class_names: Sequence[str]) -> SimScene:
    """One scene of the project's generator as a :class:`SimScene`.

    Args:
        arrays: One (unbatched) ``envs.scenes.Scene``, read by field name.
        info: Its ``envs.scenes.SceneInfo`` (object names, instructions, family).
        class_names: The bundle's class list (the colours' indices).

    Raises:
        ValueError: An object of a class the bundle does not know.
    """
    names = [str(n) for n in info.object_names]
    objects = []
    for j, name in enumerate(names):
        if name not in class_names:
            raise ValueError(f"the scene's {name!r} is not one of the bundle's classes")
        pos, half = np.asarray(arrays.object_pos[j], float), np.asarray(arrays.object_half[j], float)
        objects.append(SceneObject(name, list(class_names).index(name), (float(pos[0]), float(pos[1])),
                                   tuple(float(2.0 * h) for h in half), float(arrays.object_yaw[j]),
                                   float(pos[2] - half[2]), bool(arrays.object_blocks[j])))  # fmt: skip
    obstacles = tuple(
        Obstacle("wall" if int(arrays.obstacle_kind[i]) == 0 else "furniture",
                 tuple(float(v) for v in arrays.obstacle_pos[i]),
                 tuple(float(2.0 * v) for v in arrays.obstacle_half[i]), float(arrays.obstacle_yaw[i]))
        for i in np.flatnonzero(arrays.obstacle_valid)
    )  # fmt: skip
    n = int(arrays.num_subgoals)
    instructions = [str(i) for i in info.instructions[1 : n + 1]]  # row 0 comes before the task
    start = tuple(float(v) for v in arrays.start)
    report = {
        "split": info.split, "family": info.family, "seed": int(info.seed), "index": int(info.index),
        "start": [round(v, 3) for v in start], "obstacles": len(obstacles),
        "objects": [{"name": o.name, "xyz": [round(v, 3) for v in (*o.position, o.base_height)]} for o in objects],
        "goals": [names[int(g)] for g in arrays.goal_object[:n]], "instructions": instructions,
    }  # fmt: skip
    return SimScene(tuple(objects), start, obstacles, ", then ".join(instructions), report)


def scene_model(robot: str, scene: SimScene):
    """The robot's MuJoCo model with the scene added (``mujoco.MjModel``).

    Objects and obstacles are bodies appended to the world body, so the robot's
    body, joint and geom ids and its keyframes stay those of
    ``robots.load_model(robot)``; so is the camera guard, a last child of the
    robot's root body (its geom comes after the robot's). Obstacles collide with the
    robot's feet, trunk and camera guard, the objects that block (those standing on
    the floor) with the camera guard, table-top objects with nothing.
    """
    from lovon_jax.runtime import mujoco_robot  # noqa: F401  (MUJOCO_GL before mujoco)
    import mujoco

    from lovon_jax import robots

    spec = mujoco.MjSpec.from_file(str(robots.model_path(robot)))
    _add_camera_guard(spec, robot)
    for i, obj in enumerate(scene.objects):
        name = f"{OBJECT_PREFIX}{i}"
        spec.add_material(name=name, rgba=[*class_color(obj.cls), 1.0], specular=0.0, shininess=0.0)
        half = [s / 2.0 for s in obj.size]
        body = spec.worldbody.add_body(
            name=name,
            pos=[*obj.position, obj.base_height + half[2]],
            quat=list(_yaw_quat(obj.yaw)),
        )
        body.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_BOX, size=half, material=name,
                      contype=OBJECT_CONTYPE if obj.blocks else 0, conaffinity=0, condim=3)  # fmt: skip
    for i, box in enumerate(scene.obstacles):
        name = f"{OBSTACLE_PREFIX}{i}"
        body = spec.worldbody.add_body(name=name, pos=list(box.centre), quat=list(_yaw_quat(box.yaw)))
        body.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_BOX, size=[s / 2.0 for s in box.size],
                      rgba=list(WALL_RGBA if box.kind == "wall" else FURNITURE_RGBA), contype=SOLID_CONTYPE, conaffinity=0,
                      condim=3)  # fmt: skip
    model = spec.compile()
    model.vis.map.znear = NEAR_PLANE_M / model.stat.extent
    return model


def _add_camera_guard(spec, robot: str) -> None:
    """Adds the camera's collision sphere to ``spec``: a body at the front camera's
    position (at the home keyframe) in the frame of the camera's root body, as that
    body's last child, so no robot body or geom id moves."""
    import mujoco

    from lovon_jax import robots

    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)  # (mj_kinematics leaves the cameras' poses unset)
    camera = model.camera(str(robots.load_spec(robot).camera["name"]))
    root = int(model.body_rootid[camera.bodyid[0]])
    offset = data.xmat[root].reshape(3, 3).T @ (data.cam_xpos[camera.id] - data.xpos[root])
    body = spec.body(model.body(root).name).add_body(name=CAMERA_GUARD, pos=[float(v) for v in offset])
    body.add_geom(name=CAMERA_GUARD, type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[CAMERA_GUARD_RADIUS, 0, 0],
                  contype=0, conaffinity=GUARD_CONAFFINITY, condim=3, group=4, density=0.0)  # fmt: skip


def _yaw_quat(yaw: float) -> np.ndarray:
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
    ])  # fmt: skip


class SimBackend:
    """A MuJoCo robot in a scene, walked by the NumPy locomotion policy.

    Attributes:
        robot: The :class:`~lovon_jax.runtime.mujoco_robot.MujocoRobot`.
        scene: The scene.
        fallen: The robot has fallen since the reset.
        state: The robot's last reported state.
    """

    name = "sim"

    def __init__(
        self,
        robot: str,
        policy: LocomotionPolicy | None = None,
        scene: SimScene | None = None,
        camera_size: tuple[int, int] = (320, 180),
    ):
        """Builds the scene and puts the robot at its start pose.

        Raises:
            BackendUnavailable: No locomotion policy (the bundle has none).
        """
        from lovon_jax.runtime.mujoco_robot import MujocoRobot, MujocoRobotConfig  # first:
        import mujoco  # it picks MUJOCO_GL (headless EGL) before mujoco loads

        from lovon_jax.runtime.backends.base import BackendUnavailable

        if policy is None:
            raise BackendUnavailable(
                "the sim back-end needs a locomotion policy: export the bundle from a run "
                "with one, or with --robot ROBOT when robots/ROBOT/policy/ is shipped"
            )
        self.scene = scene or SimScene(())
        config = MujocoRobotConfig(camera_width=camera_size[0], camera_height=camera_size[1])
        self.robot = MujocoRobot(robot, policy, config)
        # The same robot in the scene's model (ids unchanged, see scene_model).
        self.robot.model = scene_model(robot, self.scene)
        self.robot.data = mujoco.MjData(self.robot.model)
        self._camera_id = self.robot.model.camera(str(self.robot.spec.camera["name"])).id
        self.camera_size = camera_size
        home = self.robot.model.key("home").qpos.copy()
        x, y, yaw = self.scene.start
        home[0:2] = (x, y)
        home[3:7] = _quat_mul(_yaw_quat(yaw), home[3:7])
        self.state = self.robot.reset(qpos=home)
        self.fallen = False

    def send(self, command: np.ndarray) -> None:
        self.robot.set_command(*(float(v) for v in command))

    def stop(self) -> None:
        self.robot.set_command(0.0, 0.0, 0.0)

    def wait(self, dt: float) -> None:
        for _ in range(max(1, round(dt / self.robot.control_dt))):
            self.state = self.robot.step()
            self.fallen = self.fallen or self.state.fallen

    def now(self) -> float:
        return float(self.robot.data.time)

    def camera(self) -> SimBackend:
        return self

    def read(self) -> np.ndarray:
        """The front camera's frame ([H, W, 3] uint8 RGB)."""
        return self.robot.render()

    def projection(self) -> tuple:
        """What :class:`~lovon_jax.perception.detectors.ProjectionDetector` reads."""
        data, model = self.robot.data, self.robot.model
        objects = [ProjectedObject(o.cls, o.corners()) for o in self.scene.objects]
        return (objects, data.cam_xpos[self._camera_id].copy(), data.cam_xmat[self._camera_id].copy(),
                float(model.cam_fovy[self._camera_id]), *self.camera_size)  # fmt: skip

    def close(self) -> None:
        self.stop()
        self.robot.close()
