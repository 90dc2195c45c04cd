"""Layout families and object placement of the navigation scenes (NumPy).

A layout is walls and furniture (yawed boxes); objects get their class's size
(:data:`CLASS_SIZES`) and stand on the floor or on a support's top. Used by
:mod:`envs.scenes`, which checks and assembles them.
"""

from __future__ import annotations

import numpy as np

WALL_HEIGHT = 2.5
WALL_THICKNESS = 0.1
WALL, FURNITURE = 0, 1
CLASS_SIZES: dict[str, tuple[float, float, float, str]] = {
    "person": (0.5, 0.3, 1.7, "floor"), "chair": (0.45, 0.45, 0.9, "floor"),
    "backpack": (0.32, 0.2, 0.45, "floor"), "suitcase": (0.45, 0.25, 0.65, "floor"),
    "potted plant": (0.4, 0.4, 0.8, "floor"), "dog": (0.25, 0.7, 0.6, "floor"),
    "couch": (1.8, 0.9, 0.85, "floor"), "teddy bear": (0.3, 0.2, 0.35, "floor"),
    "toilet": (0.4, 0.65, 0.8, "floor"), "refrigerator": (0.7, 0.7, 1.8, "floor"),
    "bench": (1.5, 0.5, 0.8, "floor"), "bicycle": (1.7, 0.6, 1.0, "floor"),
    "fire hydrant": (0.3, 0.3, 0.75, "floor"), "sports ball": (0.22, 0.22, 0.22, "floor"),
    "car": (4.5, 1.8, 1.5, "floor"), "umbrella": (0.9, 0.9, 1.0, "floor"),
    "bottle": (0.08, 0.08, 0.25, "support"), "cup": (0.08, 0.08, 0.1, "support"),
    "laptop": (0.33, 0.23, 0.23, "support"), "microwave": (0.5, 0.35, 0.3, "support"),
    "vase": (0.15, 0.15, 0.3, "support"), "book": (0.15, 0.04, 0.22, "support"),
    "clock": (0.3, 0.06, 0.3, "support"), "tv": (1.0, 0.1, 0.6, "support"),
    "bowl": (0.18, 0.18, 0.08, "support"), "handbag": (0.3, 0.15, 0.25, "support"),
}  # fmt: skip
INDOOR_CLASSES = ("person", "chair", "backpack", "suitcase", "potted plant", "dog", "couch",
                  "teddy bear", "toilet", "refrigerator", "bottle", "cup", "laptop",
                  "microwave", "vase", "book", "clock", "tv", "bowl", "handbag")  # fmt: skip
OUTDOOR_CLASSES = ("person", "dog", "bench", "bicycle", "fire hydrant", "sports ball", "car",
                   "umbrella", "backpack", "chair", "suitcase", "potted plant")  # fmt: skip
FURNITURE_SIZES = {"table": (1.2, 0.7, 0.75), "counter": (1.8, 0.6, 0.9), "shelf": (0.9, 0.4, 1.2),
                   "desk": (1.4, 0.7, 0.72), "planter": (1.0, 1.0, 0.6), "pillar": (0.5, 0.5, 2.5),
                   "low wall": (3.0, 0.3, 1.0)}  # fmt: skip
SUPPORTS = ("table", "counter", "shelf", "desk")


class Layout:
    """A scene under construction (plain lists; turned into arrays at the end)."""

    def __init__(self, bounds, outdoor: bool):
        self.bounds = np.asarray(bounds, np.float64)
        self.outdoor = outdoor
        self.boxes: list[tuple[np.ndarray, np.ndarray, float, int, str]] = []  # pos, half, yaw, kind, name

    def wall(self, x0, y0, x1, y1):
        centre = [(x0 + x1) / 2, (y0 + y1) / 2, WALL_HEIGHT / 2]
        half = [max(abs(x1 - x0) / 2, WALL_THICKNESS / 2), max(abs(y1 - y0) / 2, WALL_THICKNESS / 2),
                WALL_HEIGHT / 2]  # fmt: skip
        self.boxes.append((np.array(centre), np.array(half), 0.0, WALL, "wall"))

    def furniture(self, name, x, y, yaw):
        w, d, h = FURNITURE_SIZES[name]
        self.boxes.append((np.array([x, y, h / 2]), np.array([w / 2, d / 2, h / 2]), yaw, FURNITURE, name))


def add_walls(layout: Layout):
    x0, y0, x1, y1 = layout.bounds
    t = WALL_THICKNESS / 2
    for a, b, c, d in ((x0, y0 - t, x1, y0 - t), (x0, y1 + t, x1, y1 + t),
                       (x0 - t, y0, x0 - t, y1), (x1 + t, y0, x1 + t, y1)):  # fmt: skip
        layout.wall(a, b, c, d)


def _against_walls(rng, layout: Layout, names):
    x0, y0, x1, y1 = layout.bounds
    for name in names:
        w, d, _ = FURNITURE_SIZES[name]
        side = rng.integers(4)
        along = rng.uniform(0.15, 0.85)
        if side < 2:  # south / north wall, furniture faces into the room
            x, y = x0 + w / 2 + along * (x1 - x0 - w), (y0 + d / 2 + 0.02) if side == 0 else (y1 - d / 2 - 0.02)
            yaw = 0.0
        else:
            x, y = (x0 + d / 2 + 0.02) if side == 2 else (x1 - d / 2 - 0.02), y0 + w / 2 + along * (y1 - y0 - w)
            yaw = np.pi / 2
        layout.furniture(name, x, y, yaw)


def _room(rng) -> Layout:
    layout = Layout([0, 0, rng.uniform(5, 9), rng.uniform(4, 8)], outdoor=False)
    add_walls(layout)
    _against_walls(rng, layout, rng.choice(SUPPORTS, rng.integers(2, 5)))
    return layout


def _corridor(rng) -> Layout:
    layout = Layout([0, 0, rng.uniform(10, 14), rng.uniform(2.6, 3.6)], outdoor=False)
    add_walls(layout)
    _against_walls(rng, layout, rng.choice(("shelf", "table", "counter"), rng.integers(1, 4)))
    return layout


def _yard(rng) -> Layout:
    size = rng.uniform(12, 18)
    layout = Layout([0, 0, size, size * rng.uniform(0.7, 1.0)], outdoor=True)
    for _ in range(rng.integers(1, 5)):
        name = rng.choice(("planter", "low wall"))
        layout.furniture(name, rng.uniform(1, layout.bounds[2] - 1), rng.uniform(1, layout.bounds[3] - 1),
                         rng.uniform(0, np.pi))  # fmt: skip
    return layout


def _studio(rng) -> Layout:
    width, depth = rng.uniform(6, 10), rng.uniform(5, 8)
    layout = Layout([0, 0, width, depth], outdoor=False)
    add_walls(layout)
    split = rng.uniform(0.35, 0.65) * width  # a partition wall with a 1.6 m+ opening
    opening = rng.uniform(1.6, 2.4)
    if rng.random() < 0.5:
        layout.wall(split, 0.0, split, depth - opening)
    else:
        layout.wall(split, opening, split, depth)
    for _ in range(rng.integers(1, 3)):  # islands
        layout.furniture(rng.choice(("table", "desk")), rng.uniform(1.2, width - 1.2),
                         rng.uniform(1.2, depth - 1.2), rng.choice((0.0, np.pi / 2)))  # fmt: skip
    _against_walls(rng, layout, rng.choice(SUPPORTS, rng.integers(1, 3)))
    return layout


def _plaza(rng) -> Layout:
    size = rng.uniform(14, 20)
    layout = Layout([0, 0, size, size], outdoor=True)
    step = rng.uniform(3.5, 5.0)
    offset = rng.uniform(1.0, step)
    for x in np.arange(offset, size - 1, step):
        for y in np.arange(offset, size - 1, step):
            if rng.random() < 0.4:
                layout.furniture("pillar", x, y, 0.0)
    return layout


FAMILIES = {"room": _room, "corridor": _corridor, "yard": _yard, "studio": _studio, "plaza": _plaza}


def footprint_overlap(p_a, half_a, yaw_a, p_b, half_b, yaw_b, margin: float = 0.0) -> bool:
    """Whether two yawed rectangles (x, y only) overlap (separating axis test)."""
    axes = [np.array([np.cos(y), np.sin(y)]) for y in (yaw_a, yaw_a + np.pi / 2, yaw_b, yaw_b + np.pi / 2)]
    delta = np.asarray(p_b[:2]) - np.asarray(p_a[:2])

    def radius(half, yaw, axis):
        u, v = np.array([np.cos(yaw), np.sin(yaw)]), np.array([-np.sin(yaw), np.cos(yaw)])
        return half[0] * abs(u @ axis) + half[1] * abs(v @ axis)

    return all(abs(delta @ a) < radius(half_a, yaw_a, a) + radius(half_b, yaw_b, a) + margin for a in axes)


def stacked_overlap(p_a, h_a, y_a, p_b, h_b, y_b) -> bool:
    vertical = abs(p_a[2] - p_b[2]) < h_a[2] + h_b[2] - 1e-6
    return vertical and footprint_overlap(p_a, h_a, y_a, p_b, h_b, y_b, margin=0.05)


class Objects:
    def __init__(self):
        self.names: list[str] = []
        self.pos: list[np.ndarray] = []
        self.half: list[np.ndarray] = []
        self.yaw: list[float] = []
        self.blocks: list[bool] = []


def _spot(rng, name: str, layout: Layout):
    """A random pose for an object of class ``name``: on the floor or on a support."""
    w, d, h, where = CLASS_SIZES[name]
    half = np.array([w / 2, d / 2, h / 2])
    if where == "support":
        supports = [b for b in layout.boxes if b[4] in SUPPORTS]
        if not supports:
            return None
        pos_f, half_f, yaw_f, _, _ = supports[rng.integers(len(supports))]
        room = np.maximum(half_f[:2] - half[:2] - 0.02, 0.0)
        local = rng.uniform(-room, room)
        c, s = np.cos(yaw_f), np.sin(yaw_f)
        xy = pos_f[:2] + np.array([c * local[0] - s * local[1], s * local[0] + c * local[1]])
        yaw = yaw_f + rng.choice((0.0, np.pi)) + rng.uniform(-0.3, 0.3)
        return np.array([xy[0], xy[1], pos_f[2] + half_f[2] + half[2]]), half, yaw, False
    x0, y0, x1, y1 = layout.bounds
    margin = max(w, d) / 2 + 0.1
    if x1 - x0 <= 2 * margin or y1 - y0 <= 2 * margin:
        return None
    xy = rng.uniform([x0 + margin, y0 + margin], [x1 - margin, y1 - margin])
    return np.array([xy[0], xy[1], h / 2]), half, rng.uniform(-np.pi, np.pi), True


def free_spot(rng, name, layout: Layout, objects: Objects, tries: int = 30):
    for _ in range(tries):
        spot = _spot(rng, name, layout)
        if spot is None:
            return None
        pos, half, yaw, _ = spot
        clash = any(stacked_overlap(pos, half, yaw, p, h, y) for p, h, y in zip(objects.pos, objects.half, objects.yaw))
        clash |= any(stacked_overlap(pos, half, yaw, p, h, y) and not abs(pos[2] - half[2] - p[2] - h[2]) < 1e-6
                     for p, h, y, _, _ in layout.boxes)  # fmt: skip
        if not clash:
            return spot
    return None


def place_objects(rng, layout: Layout, max_objects: int, must: tuple[str, ...] = ()) -> Objects:
    pool = OUTDOOR_CLASSES if layout.outdoor else INDOOR_CLASSES
    count = int(rng.integers(3, max_objects + 1))
    others = [n for n in pool if n not in must]
    names = list(must) + list(rng.choice(others, count - len(must), replace=False))
    objects = Objects()
    for name in names:
        spot = free_spot(rng, name, layout, objects)
        if spot is None:
            continue
        objects.names.append(name)
        for field, value in zip(("pos", "half", "yaw", "blocks"), spot):
            getattr(objects, field).append(value)
    return objects


def furniture_name(half) -> str:
    for name, (w, d, h) in FURNITURE_SIZES.items():
        if np.allclose(2 * np.asarray(half), (w, d, h), atol=1e-4):
            return name
    return "wall"
