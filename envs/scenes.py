"""Procedural navigation scenes: rooms and outdoor areas, objects true to their class,
a start pose and a task of 1 to K sub-goals. NumPy, seeded; the env reads the arrays.

Two splits that never overlap: ``train`` scenes come from the layout families
``room``, ``corridor`` and ``yard``, seeds salted with the split, and the training
instruction templates; ``heldout`` scenes from ``studio`` (a room with a partition
and island furniture) and ``plaza`` (pillars and benches in the open), other seeds
and the held-out templates.

Objects have their class's size (:data:`CLASS_SIZES`, metres); small ones stand on
tables, counters or shelves at those pieces' heights. The generator rejects a scene
(and draws again) when objects overlap each other or the furniture, when a target
cannot be reached from the start (occupancy grid inflated by the robot's radius),
or when no reachable pose of the robot's camera sees the target's box at its
class thresholds (width AND height, :func:`best_view`, with the camera of
:mod:`envs.camera`): a bottle on a table is a distractor for a Go2, whose camera
sits 0.37 m above the floor, never its target.

Scenarios (DESIGN.md): ``static`` (one sub-goal), ``multigoal`` (2 to K),
``moving`` (follow a person walking a path there and back at 0.3-1.0 m/s), ``displaced``
(the target is moved to another feasible place mid-episode), ``pushed`` (the robot
is kicked).
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import hashlib
import itertools
import multiprocessing
import os
from typing import NamedTuple

import numpy as np

from lovon_jax import rules, text
from lovon_jax.vocab import Vocabulary

from . import camera as cam
from .scenes_geometry import (
    check_target,
    occupancy_grid,
    segment_free,
    view_check,
    walking_path,
)
from .scenes_layout import (  # noqa: F401
    CLASS_SIZES,
    FAMILIES,
    FURNITURE_SIZES,
    SUPPORTS,
    Layout,
    Objects,
    free_spot,
    furniture_name,
    place_objects,
)  # fmt: skip

SCENARIOS = ("static", "multigoal", "moving", "displaced", "pushed")
SPLITS = ("train", "heldout")
SPLIT_FAMILIES = {"train": ("room", "corridor", "yard"), "heldout": ("studio", "plaza")}
_SPLIT_SALT = {"train": 0x7A11, "heldout": 0x4E1D}
ROBOT_RADIUS = {"go2": 0.36, "b2": 0.6, "h1_2": 0.32}  # m, collision footprint

# Class sizes (width, depth, height in m) and where the class stands.
# Furniture: (width, depth, height of the top), kinds that hold objects.


@dataclasses.dataclass(frozen=True)
class SceneConfig:
    """Sizes and ranges of the generator (lengths in m, speeds in m/s, times in s).

    Attributes:
        max_obstacles: walls + furniture slots per scene (fixed array size).
        max_objects: object slots per scene.
        max_subgoals: sub-goal slots (K); ``multigoal`` draws 2..K sub-goals.
        speed_range: instruction speeds, clipped to the robot's forward range.
        start_distance: (min, max) straight-line start-to-target distance.
        grid: occupancy grid resolution.
        view_range: the feasibility search looks for camera poses this close.
        threshold_margin: the ideal box must beat the thresholds by this (image
            fraction), so a feasible target is not a borderline one.
        waypoints: points of a moving target's path.
        move_speed: (min, max) walking speed of a moving target.
        displace_time: (min, max) when a ``displaced`` target is moved.
        push_time: (min, max) when the ``pushed`` robot is kicked.
        push_speed: (min, max) horizontal speed the kick adds.
        max_tries: draws before the generator gives up on a seed.
    """

    max_obstacles: int = 12
    max_objects: int = 6
    max_subgoals: int = 3
    speed_range: tuple[float, float] = (0.3, 0.8)
    start_distance: tuple[float, float] = (2.0, 6.0)
    grid: float = 0.1
    view_range: float = 2.5
    threshold_margin: float = 0.02
    waypoints: int = 6
    move_speed: tuple[float, float] = (0.3, 1.0)
    displace_time: tuple[float, float] = (4.0, 10.0)
    push_time: tuple[float, float] = (3.0, 8.0)
    push_speed: tuple[float, float] = (0.8, 1.5)
    max_tries: int = 200


class Scene(NamedTuple):
    """One scene's arrays (a batch stacks them on a leading axis).

    A NamedTuple, so that it is a JAX pytree (the env vmaps and jits it) without
    this module importing jax or flax: the runtime's sim back-end generates scenes
    with NumPy alone (``lovon run --scene heldout:SEED``).

    Boxes are (centre [3], half sizes [3], yaw) in the world frame, m and rad.
    Instruction row 0 is the instruction before the first sub-goal (a different
    one, as the dataset's previous instruction), row k + 1 is sub-goal k's.
    """

    obstacle_pos: np.ndarray  # [NB, 3]
    obstacle_half: np.ndarray  # [NB, 3]
    obstacle_yaw: np.ndarray  # [NB]
    obstacle_valid: np.ndarray  # [NB] bool
    obstacle_kind: np.ndarray  # [NB] int32 WALL / FURNITURE
    object_class: np.ndarray  # [NO] int32 class index (-1 empty slot)
    object_pos: np.ndarray  # [NO, 3]
    object_half: np.ndarray  # [NO, 3]
    object_yaw: np.ndarray  # [NO]
    object_valid: np.ndarray  # [NO] bool
    object_blocks: np.ndarray  # [NO] bool, stands on the floor (the robot can hit it)
    start: np.ndarray  # [3] x, y, yaw
    bounds: np.ndarray  # [4] x_min, y_min, x_max, y_max
    num_subgoals: np.ndarray  # [] int32
    goal_object: np.ndarray  # [K] int32 index into the objects
    follow: np.ndarray  # [K] bool
    speed_c: np.ndarray  # [K] int32 instruction speed, hundredths of m/s
    query_class: np.ndarray  # [K] int32 the class the detector is asked for
    w_threshold_c: np.ndarray  # [K] int32
    h_threshold_c: np.ndarray  # [K] int32
    instruction_ids: np.ndarray  # [K + 1, W] int32
    instruction_len: np.ndarray  # [K + 1] int32
    shortest_path: np.ndarray  # [K] geodesic length of each leg, m
    waypoints: np.ndarray  # [P, 2] a moving target's path (walked there and back)
    path_length: np.ndarray  # [P] cumulative length along it
    move_speed: np.ndarray  # [] m/s, 0 when the target stands still
    displace_step: np.ndarray  # [] int32 control step of the move, -1 none
    displace_pos: np.ndarray  # [3]
    push_step: np.ndarray  # [] int32, -1 none
    push_velocity: np.ndarray  # [2] m/s

    def replace(self, **changes) -> Scene:
        """A copy with some fields changed (as flax.struct's ``replace``)."""
        return self._replace(**changes)


class SceneInfo(NamedTuple):
    """What a report needs about a scene beyond its arrays."""

    split: str
    family: str
    seed: int
    index: int
    instructions: tuple[str, ...]
    templates: tuple[int, ...]
    object_names: tuple[str, ...]


class SceneError(ValueError):
    """Bad generator input, or a seed for which no valid scene could be drawn."""


# ---------------------------------------------------------------------------
# Layout families
# ---------------------------------------------------------------------------


# ---------------------------------------------------------------------------
# Geometry helpers: footprints, the occupancy grid, feasibility
# ---------------------------------------------------------------------------


# ---------------------------------------------------------------------------
# Objects, tasks, scenario events
# ---------------------------------------------------------------------------


def _assemble(layout: Layout, objects: Objects, class_index: dict[str, int], config: SceneConfig) -> Scene:
    nb, no, k = config.max_obstacles, config.max_objects, config.max_subgoals
    if len(layout.boxes) > nb:
        layout.boxes = layout.boxes[:nb]
    f32 = np.float32
    obstacle = np.zeros((nb, 7), f32)
    valid = np.zeros(nb, bool)
    kind = np.zeros(nb, np.int32)
    for i, (pos, half, yaw, box_kind, _) in enumerate(layout.boxes):
        obstacle[i] = [*pos, *half, yaw]
        valid[i], kind[i] = True, box_kind
    obstacle[~valid, 3:6] = 1e-3  # empty slots: a speck far below the floor
    obstacle[~valid, 2] = -100.0
    n = len(objects.names)
    obj_pos = np.zeros((no, 3), f32)
    obj_pos[:, 2] = -100.0
    obj_half = np.full((no, 3), 1e-3, f32)
    obj_yaw = np.zeros(no, f32)
    cls = np.full(no, -1, np.int32)
    if n:
        obj_pos[:n], obj_half[:n], obj_yaw[:n] = objects.pos, objects.half, objects.yaw
        cls[:n] = [class_index[name] for name in objects.names]
    blocks = np.zeros(no, bool)
    blocks[:n] = objects.blocks
    zeros_k = np.zeros(k, np.int32)
    return Scene(
        obstacle_pos=obstacle[:, :3], obstacle_half=obstacle[:, 3:6], obstacle_yaw=obstacle[:, 6],
        obstacle_valid=valid, obstacle_kind=kind, object_class=cls, object_pos=obj_pos,
        object_half=obj_half, object_yaw=obj_yaw, object_valid=np.arange(no) < n, object_blocks=blocks,
        start=np.zeros(3, f32), bounds=layout.bounds.astype(f32), num_subgoals=np.int32(0),
        goal_object=zeros_k, follow=np.zeros(k, bool), speed_c=zeros_k, query_class=zeros_k,
        w_threshold_c=zeros_k, h_threshold_c=zeros_k,
        instruction_ids=np.zeros((k + 1, text.INSTRUCTION_WIDTH), np.int32),
        instruction_len=np.zeros(k + 1, np.int32), shortest_path=np.zeros(k, f32),
        waypoints=np.zeros((config.waypoints, 2), f32), path_length=np.zeros(config.waypoints, f32),
        move_speed=np.float32(0), displace_step=np.int32(-1), displace_pos=np.zeros(3, f32),
        push_step=np.int32(-1), push_velocity=np.zeros(2, f32),
    )  # fmt: skip


class _Draw(NamedTuple):
    """Everything one draw decides besides the arrays (for the task and the report)."""

    scene: Scene
    names: tuple[str, ...]
    family: str
    targets: tuple[int, ...]
    reach: tuple[np.ndarray, ...]  # where the straight walk reaches each target


def _draw(rng, robot: str, split: str, scenario: str, vocab: Vocabulary, config: SceneConfig,
          control_dt: float) -> _Draw | None:  # fmt: skip
    family = SPLIT_FAMILIES[split][rng.integers(len(SPLIT_FAMILIES[split]))]
    layout = FAMILIES[family](rng)
    must = ("person",) if scenario == "moving" else ()
    objects = place_objects(rng, layout, config.max_objects, must)
    class_index = {name: i for i, name in enumerate(vocab.class_names)}
    missing = [n for n in objects.names if n not in class_index]
    if missing:
        raise SceneError(f"the class list lacks {missing}: scenes need the COCO classes of CLASS_SIZES")
    scene = _assemble(layout, objects, class_index, config)
    mount, radius = cam.camera_mount(robot), ROBOT_RADIUS[robot]
    thresholds = {c.name: (c.w_threshold, c.h_threshold) for c in vocab.classes}
    grid = occupancy_grid(scene, radius, config.grid)
    free = np.argwhere(grid.free)
    if not len(free):
        return None
    want = rng.integers(2, config.max_subgoals + 1) if scenario == "multigoal" else 1
    order = [0] if scenario == "moving" else list(rng.permutation(len(objects.names)))
    first = objects.names.index("person") if scenario == "moving" else None
    for _ in range(8):  # start poses
        start_xy = grid.centres[tuple(free[rng.integers(len(free))])]
        targets, legs, reach, from_xy = [], [], [], start_xy
        for obj in ([first] if first is not None else order):
            if len(targets) == want:
                break
            reason, length, _ = check_target(scene, mount, obj, *thresholds[objects.names[obj]], radius,
                                                   config, from_xy, grid)  # fmt: skip
            straight = np.linalg.norm(scene.object_pos[obj, :2] - start_xy)
            far_enough = config.start_distance[0] <= straight <= config.start_distance[1] and length >= 1.0
            if reason is not None:
                continue
            reach_xy = _direct(scene, mount, obj, grid, from_xy, thresholds[objects.names[obj]], config)
            if reach_xy is not None and (targets or far_enough):
                targets.append(obj)
                legs.append(length)
                reach.append(reach_xy)
                from_xy = reach_xy  # the next leg starts where this target was reached
        if len(targets) == want:
            yaw = rng.uniform(-np.pi, np.pi)
            if scenario == "moving":  # the tracking protocol starts with the target in view
                to = scene.object_pos[targets[0], :2] - start_xy
                yaw = np.arctan2(to[1], to[0]) + rng.uniform(-0.3, 0.3)
            scene = scene.replace(start=np.array([*start_xy, yaw], np.float32),
                                  shortest_path=np.pad(np.float32(legs), (0, config.max_subgoals - want)))  # fmt: skip
            drawn = _Draw(scene, tuple(objects.names), family, tuple(targets), tuple(reach))
            return _scenario_events(rng, drawn, robot, scenario, vocab, config, control_dt)
    return None


def _direct(scene: Scene, mount: cam.CameraMount, obj: int, grid, from_xy, thresholds,
            config: SceneConfig) -> np.ndarray | None:  # fmt: skip
    """LOVON's setting: the target is seen from ``from_xy`` by turning on the spot (in
    range, in line of sight), and walking straight at it reaches its thresholds before
    anything is in the way (the rules steer at the box centre; they do not plan).

    Returns:
        Where the straight walk reaches the thresholds, or None.
    """
    target = scene.object_pos[obj, :2]
    offset = target - np.asarray(from_xy)
    distance = float(np.linalg.norm(offset))
    along = np.arange(0.0, distance, config.grid / 2)
    points = np.asarray(from_xy) + along[:, None] * offset / max(distance, 1e-9)
    yaw = np.full(len(points), np.arctan2(offset[1], offset[0]))
    seen = view_check(scene, mount, obj, points[:1], yaw[:1], 0.0, 0.0, 0.0, 7.0)[0]
    reached = view_check(scene, mount, obj, points, yaw, *thresholds, config.threshold_margin, 7.0)
    if not seen or not reached.any():
        return None
    first = int(np.argmax(reached))
    if not segment_free(grid, points[0], points[first]):
        return None
    return points[first]


def _scenario_events(rng, drawn: _Draw, robot: str, scenario: str, vocab: Vocabulary,
                     config: SceneConfig, control_dt: float) -> _Draw | None:  # fmt: skip
    scene, target = drawn.scene, drawn.targets[0]
    if scenario == "pushed":
        angle = rng.uniform(-np.pi, np.pi)
        speed = rng.uniform(*config.push_speed)
        scene = scene.replace(push_step=np.int32(round(rng.uniform(*config.push_time) / control_dt)),
                              push_velocity=np.float32([np.cos(angle), np.sin(angle)]) * np.float32(speed))  # fmt: skip
    elif scenario == "displaced":
        layout = _layout_of(scene, drawn)
        others = Objects()
        for j, name in enumerate(drawn.names):
            if j != target:
                others.names.append(name)
                others.pos.append(scene.object_pos[j])
                others.half.append(scene.object_half[j])
                others.yaw.append(scene.object_yaw[j])
                others.blocks.append(bool(scene.object_blocks[j]))
        for _ in range(20):
            spot = free_spot(rng, drawn.names[target], layout, others)
            if spot is None:
                return None
            moved = _with_object(scene, target, spot)
            if np.linalg.norm(spot[0][:2] - scene.object_pos[target, :2]) < 1.5:
                continue
            thr = next((c.w_threshold, c.h_threshold) for c in vocab.classes if c.name == drawn.names[target])
            mount = cam.camera_mount(robot)
            grid = occupancy_grid(moved, ROBOT_RADIUS[robot], config.grid)
            reason, length, _ = check_target(moved, mount, target, *thr, ROBOT_RADIUS[robot], config, grid=grid)
            # found again by turning and walking straight, from the start or where it was
            refound = reason is None and all(
                _direct(moved, mount, target, grid, xy, thr, config) is not None
                for xy in (scene.start[:2], drawn.reach[0]))  # fmt: skip
            if refound:
                scene = scene.replace(
                    displace_step=np.int32(round(rng.uniform(*config.displace_time) / control_dt)),
                    displace_pos=spot[0].astype(np.float32),
                    shortest_path=np.concatenate([[length], scene.shortest_path[1:]]).astype(np.float32),
                )  # fmt: skip
                break
        else:
            return None
    elif scenario == "moving":
        path = walking_path(rng, scene, target, config)
        if path is None:
            return None
        lengths = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
        scene = scene.replace(waypoints=path.astype(np.float32), path_length=lengths.astype(np.float32),
                              move_speed=np.float32(rng.uniform(*config.move_speed)))  # fmt: skip
    return drawn._replace(scene=scene)


def _layout_of(scene: Scene, drawn: _Draw) -> Layout:
    layout = Layout(scene.bounds, outdoor=drawn.family in ("yard", "plaza"))
    for i in np.flatnonzero(scene.obstacle_valid):
        layout.boxes.append((scene.obstacle_pos[i], scene.obstacle_half[i], float(scene.obstacle_yaw[i]),
                             int(scene.obstacle_kind[i]), furniture_name(scene.obstacle_half[i])))  # fmt: skip
    return layout


def _with_object(scene: Scene, obj: int, spot) -> Scene:
    pos, _, yaw, blocks = spot
    object_pos, object_yaw, object_blocks = scene.object_pos.copy(), scene.object_yaw.copy(), scene.object_blocks.copy()
    object_pos[obj], object_yaw[obj], object_blocks[obj] = pos, yaw, blocks
    return scene.replace(object_pos=object_pos, object_yaw=object_yaw, object_blocks=object_blocks)


# ---------------------------------------------------------------------------
# Instructions and the public generator
# ---------------------------------------------------------------------------


def _instructions(rng, drawn: _Draw, split: str, scenario: str, robot: str, vocab: Vocabulary,
                  tokenizer: text.Tokenizer, config: SceneConfig):  # fmt: skip
    from lovon_jax import robots

    vx_high = robots.load_spec(robot).command_ranges["vx"][1]
    templates = np.array(vocab.template_ids(split))
    names = vocab.class_names
    phrase_ids = {c: [i for i, (cls, _) in enumerate(vocab.phrases) if cls == c] for c in range(len(names))}
    classes = [int(drawn.scene.object_class[t]) for t in drawn.targets]
    other = [c for c in range(len(names)) if c != classes[0]]
    preceding = int(rng.choice(other))  # row 0: a different instruction, as the dataset's previous one
    rows = [preceding] + classes
    low, high = config.speed_range[0], min(config.speed_range[1], 0.9 * vx_high)
    speeds = rng.uniform(low, high, len(rows))
    if scenario == "moving":  # keep up with the person
        speeds[1] = min(0.95 * vx_high, float(drawn.scene.move_speed) + rng.uniform(0.15, 0.3))
    template = templates[rng.integers(len(templates), size=len(rows))]
    phrase = np.array([rng.choice(phrase_ids[c]) for c in rows])
    speed_c = rules.to_centi(speeds)
    tables = _tables(tokenizer, vocab)
    ids, lengths = text.instruction_tokens(tables, template, phrase, speed_c)
    strings = tuple(text.fill_template(vocab.templates[t].text, vocab.phrases[p][1], int(s))
                    for t, p, s in zip(template, phrase, speed_c))  # fmt: skip
    return ids, lengths, speed_c[1:], strings, tuple(int(t) for t in template)


_TABLES: dict = {}


def _tables(tokenizer: text.Tokenizer, vocab: Vocabulary) -> text.InstructionTables:
    key = (tokenizer.tokens, vocab.fingerprint)
    if key not in _TABLES:
        _TABLES[key] = text.instruction_tables(tokenizer, vocab)
    return _TABLES[key]


def generate_scene(robot: str, split: str, scenario: str, seed: int, index: int, vocab: Vocabulary,
                   tokenizer: text.Tokenizer, config: SceneConfig = SceneConfig(),
                   control_dt: float = 0.1) -> tuple[Scene, SceneInfo]:  # fmt: skip
    """One scene, a pure function of (robot, split, scenario, seed, index).

    Raises:
        SceneError: an unknown split or scenario, or no valid scene in max_tries.
        lovon_jax.robots.UnknownRobotError: an unknown robot.
    """
    check_inputs(robot, split, scenario)
    sequence = np.random.SeedSequence([_SPLIT_SALT[split], SCENARIOS.index(scenario), seed, index])
    rng = np.random.default_rng(sequence)
    for _ in range(config.max_tries):
        drawn = _draw(rng, robot, split, scenario, vocab, config, control_dt)
        if drawn is None:
            continue
        ids, lengths, speed_c, strings, template_ids = _instructions(rng, drawn, split, scenario, robot, vocab, tokenizer, config)
        k, n = config.max_subgoals, len(drawn.targets)
        classes = drawn.scene.object_class[list(drawn.targets)]
        thr_w = rules.to_centi([vocab.classes[c].w_threshold for c in classes])
        thr_h = rules.to_centi([vocab.classes[c].h_threshold for c in classes])

        def pad(values, dtype, k=k, n=n):
            out = np.zeros((k,) + np.shape(values)[1:], dtype)
            out[:n] = values
            return out

        scene = drawn.scene.replace(
            num_subgoals=np.int32(n), goal_object=pad(drawn.targets, np.int32),
            follow=pad([scenario == "moving"] * n, bool), speed_c=pad(speed_c, np.int32),
            query_class=pad(classes, np.int32), w_threshold_c=pad(thr_w, np.int32),
            h_threshold_c=pad(thr_h, np.int32),
            instruction_ids=np.concatenate([ids, np.zeros((k - n, ids.shape[1]), np.int32)]),
            instruction_len=np.concatenate([lengths, np.zeros(k - n, np.int32)]),
        )  # fmt: skip
        return scene, SceneInfo(split, drawn.family, seed, index, strings, template_ids, drawn.names)
    raise SceneError(f"no valid {scenario} scene for {robot} in {config.max_tries} draws (seed {seed}, index {index})")


def check_inputs(robot: str, split: str, scenario: str) -> None:
    """Raises a ValueError naming the valid choices for an unknown robot, split or scenario."""
    from lovon_jax import robots

    robots.load_spec(robot)  # UnknownRobotError names the robots
    if robot not in ROBOT_RADIUS:
        raise SceneError(f"no collision radius for robot {robot!r}")
    if split not in SPLITS:
        raise SceneError(f"unknown split {split!r}; use one of {', '.join(SPLITS)}")
    if scenario not in SCENARIOS:
        raise SceneError(f"unknown scenario {scenario!r}; use one of {', '.join(SCENARIOS)}")


def generate_scenes(robot: str, split: str, scenario: str, num: int, seed: int, vocab: Vocabulary,
                    tokenizer: text.Tokenizer, config: SceneConfig = SceneConfig(),
                    control_dt: float = 0.1, workers: int | None = None) -> tuple[Scene, list[SceneInfo]]:  # fmt: skip
    """``num`` scenes stacked on a leading axis (NumPy), and their infos.

    Each scene is a pure function of its index, so ``workers`` processes may draw
    them (default: one per CPU, at most 16, when there are at least 128 scenes; a
    scene takes 90 ms of NumPy on average, a multigoal one 0.3 s) with the same
    result as one.
    """
    check_inputs(robot, split, scenario)
    if num < 1:
        raise SceneError(f"need at least one scene, got {num}")
    args = (robot, split, scenario, seed, vocab, tokenizer, config, control_dt)
    workers = default_scene_workers(num) if workers is None else workers
    if workers > 1:
        # spawn, not fork: the caller has usually started JAX's threads
        context = multiprocessing.get_context("spawn")
        with concurrent.futures.ProcessPoolExecutor(workers, mp_context=context) as pool:
            pairs = list(pool.map(_scene_at, itertools.repeat(args, num), range(num),
                                  chunksize=max(1, num // (4 * workers))))  # fmt: skip
    else:
        pairs = [_scene_at(args, i) for i in range(num)]
    return stack([p[0] for p in pairs]), [p[1] for p in pairs]


def default_scene_workers(num: int) -> int:
    if num < 128:  # a pool's start (a few seconds) would cost more than it saves
        return 1
    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1  # macOS
    return max(1, min(cpus, 16, num // 32))


def _scene_at(args: tuple, index: int) -> tuple[Scene, SceneInfo]:
    robot, split, scenario, seed, vocab, tokenizer, config, control_dt = args
    return generate_scene(robot, split, scenario, seed, index, vocab, tokenizer, config, control_dt)


def task_shortest_path(scene: Scene) -> np.ndarray:
    """[...] the shortest path of a scene's whole task: its sub-goals' legs summed (m)."""
    legs = np.arange(scene.shortest_path.shape[-1]) < np.asarray(scene.num_subgoals)[..., None]
    return np.where(legs, scene.shortest_path, 0.0).sum(-1)


def stack(scenes: list[Scene]) -> Scene:
    return Scene(*(np.stack([np.asarray(x) for x in xs]) for xs in zip(*scenes)))


def scene_digest(scene: Scene) -> str:
    """A hash of one scene's arrays (to prove that splits never share a scene)."""
    digest = hashlib.sha256()
    for leaf in scene:
        digest.update(np.ascontiguousarray(leaf).tobytes())
    return digest.hexdigest()
