"""Geometry of the navigation scenes (NumPy): the occupancy grid, geodesic paths,
overlap tests and the camera-pose feasibility search of a target.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from . import camera as cam
from .scenes_layout import stacked_overlap

if TYPE_CHECKING:
    from .scenes import Scene, SceneConfig


def _in_box_frames(points, centre, yaw, xp):
    """Points [..., 2] in each yawed rectangle's own frame: (lx, ly) [..., N], cos, sin."""
    c, s = xp.cos(yaw), xp.sin(yaw)
    dx = points[..., None, 0] - centre[..., 0]
    dy = points[..., None, 1] - centre[..., 1]
    return c * dx + s * dy, -s * dx + c * dy, c, s


def circle_box_distance(points, centre, half, yaw, xp=np):
    """Planar distance from points [..., 2] to yawed rectangles [..., N] (0 inside)."""
    lx, ly, _, _ = _in_box_frames(points, centre, yaw, xp)
    ex = xp.maximum(xp.abs(lx) - half[..., 0], 0.0)
    ey = xp.maximum(xp.abs(ly) - half[..., 1], 0.0)
    return xp.sqrt(ex * ex + ey * ey)


def box_normals(points, centre, half, yaw, xp=np):
    """Unit vectors [..., N, 2] from each yawed rectangle's nearest point to points [..., 2]
    (the outward normal of the surface a point faces; zero inside a rectangle)."""
    lx, ly, c, s = _in_box_frames(points, centre, yaw, xp)
    ex = lx - xp.clip(lx, -half[..., 0], half[..., 0])
    ey = ly - xp.clip(ly, -half[..., 1], half[..., 1])
    norm = xp.maximum(xp.sqrt(ex * ex + ey * ey), 1e-9)
    ex, ey = ex / norm, ey / norm
    return xp.stack([c * ex - s * ey, s * ex + c * ey], -1)


class Grid(NamedTuple):
    origin: np.ndarray  # [2]
    shape: tuple[int, int]
    free: np.ndarray  # [nx, ny] bool, the robot's centre may be there
    centres: np.ndarray  # [nx, ny, 2]


def occupancy_grid(scene: Scene, radius: float, resolution: float, skip_object: int = -1) -> Grid:
    x0, y0, x1, y1 = scene.bounds
    xs = np.arange(x0 + resolution / 2, x1, resolution)
    ys = np.arange(y0 + resolution / 2, y1, resolution)
    centres = np.stack(np.meshgrid(xs, ys, indexing="ij"), -1)
    blockers = _blockers(scene, skip_object)
    dist = circle_box_distance(centres.reshape(-1, 2), *blockers).min(-1, initial=np.inf)
    inside = ((centres[..., 0] > x0 + radius) & (centres[..., 0] < x1 - radius)
              & (centres[..., 1] > y0 + radius) & (centres[..., 1] < y1 - radius))  # fmt: skip
    return Grid(np.array([x0, y0]), centres.shape[:2], (dist.reshape(centres.shape[:2]) > radius) & inside,
                 centres)  # fmt: skip


def _blockers(scene: Scene, skip_object: int = -1):
    """Planar rectangles the robot cannot enter: obstacles and floor objects."""
    keep = scene.object_valid & scene.object_blocks
    if skip_object >= 0:
        keep = keep.copy()
        keep[skip_object] = False
    valid = scene.obstacle_valid
    centre = np.concatenate([scene.obstacle_pos[valid, :2], scene.object_pos[keep, :2]])
    half = np.concatenate([scene.obstacle_half[valid, :2], scene.object_half[keep, :2]])
    yaw = np.concatenate([scene.obstacle_yaw[valid], scene.object_yaw[keep]])
    return centre, half, yaw


def geodesic(grid: Grid, start_xy) -> np.ndarray:
    """[nx, ny] shortest path length from the start over free cells (inf elsewhere), m."""
    nx, ny = grid.shape
    index = np.arange(nx * ny).reshape(nx, ny)
    res = _resolution(grid)
    rows, cols, weights = [], [], []
    for dx, dy in ((1, 0), (0, 1), (1, 1), (1, -1)):
        j0, j1 = max(0, -dy), ny - max(0, dy)
        a, b = (slice(0, nx - dx), slice(j0, j1)), (slice(dx, nx), slice(j0 + dy, j1 + dy))
        both = grid.free[a] & grid.free[b]
        rows.append(index[a][both])
        cols.append(index[b][both])
        weights.append(np.full(int(both.sum()), res * np.hypot(dx, dy)))
    graph = coo_matrix((np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))),
                       shape=(nx * ny, nx * ny)).tocsr()  # fmt: skip
    cell = _cell(grid, start_xy)
    if cell is None or not grid.free[cell]:
        return np.full(grid.shape, np.inf)
    return dijkstra(graph, directed=False, indices=index[cell]).reshape(nx, ny)


def _resolution(grid: Grid) -> float:
    return float(grid.centres[1, 0, 0] - grid.centres[0, 0, 0])


def _cell(grid: Grid, xy):
    res = _resolution(grid)
    i, j = np.floor((np.asarray(xy[:2]) - grid.origin) / res).astype(int)
    if 0 <= i < grid.shape[0] and 0 <= j < grid.shape[1]:
        return int(i), int(j)
    return None


def obstacle_arrays(scene: Scene):
    return scene.obstacle_pos, scene.obstacle_half, scene.obstacle_yaw, scene.obstacle_valid


def view_check(scene: Scene, mount: cam.CameraMount, obj: int, base_xy, yaw, w_thr, h_thr, margin, max_range):
    """Whether camera poses at bases [N, 2] with headings [N] see object ``obj`` at its thresholds.

    The box test runs first; rays are cast only from the poses that pass it.
    """
    base = np.concatenate([base_xy, np.zeros((len(base_xy), 1))], -1)
    cam_pos, cam_rot = cam.camera_pose(mount, base, yaw=yaw)
    centre, half, obj_yaw = scene.object_pos[obj], scene.object_half[obj], scene.object_yaw[obj]
    proj = cam.project_box(cam_pos, cam_rot, mount.fx, mount.fy, centre, half, obj_yaw)
    _, _, w, h = cam.box_fields(proj.box).T
    ok = proj.in_view & (proj.distance <= max_range) & (w >= w_thr + margin) & (h >= h_thr + margin)
    if ok.any():
        hidden = cam.occlusion(cam_pos[ok], centre, half, obj_yaw, obstacle_arrays(scene))
        ok[ok] = hidden < 0.5
    return ok


def best_view(scene: Scene, mount: cam.CameraMount, obj: int, grid: Grid, w_thr: float, h_thr: float,
              config: SceneConfig, max_range: float = 7.5) -> np.ndarray:  # fmt: skip
    """[nx, ny] bool: free cells from which the robot, facing the object, meets the thresholds."""
    target = scene.object_pos[obj, :2]
    near = grid.free & (np.linalg.norm(grid.centres - target, axis=-1) <= config.view_range)
    cells = grid.centres[near]
    ok = np.zeros(grid.shape, bool)
    if len(cells):
        # face the target with the camera: aim the camera's lateral offset at it
        yaw = np.arctan2(target[1] - cells[:, 1], target[0] - cells[:, 0])
        ok[near] = view_check(scene, mount, obj, cells, yaw, w_thr, h_thr, config.threshold_margin, max_range)
    return ok


def check_target(scene: Scene, mount: cam.CameraMount, obj: int, w_thr: float, h_thr: float,
                 radius: float, config: SceneConfig, start_xy=None, grid: Grid | None = None,
                 ) -> tuple[str | None, float, np.ndarray]:  # fmt: skip
    """Why object ``obj`` cannot be a target (None if it can), the path length to the
    nearest pose that meets the thresholds, and that pose's position.

    Reasons: ``"overlap"`` (it overlaps furniture or another object),
    ``"infeasible"`` (no free camera pose meets the thresholds), ``"unreachable"``
    (no such pose is connected to the start).
    """
    nowhere = np.full(2, np.nan)
    if _overlaps(scene, obj):
        return "overlap", np.inf, nowhere
    grid = occupancy_grid(scene, radius, config.grid) if grid is None else grid
    views = best_view(scene, mount, obj, grid, w_thr, h_thr, config)
    if not views.any():
        return "infeasible", np.inf, nowhere
    start_xy = scene.start[:2] if start_xy is None else start_xy
    dist = np.where(views, geodesic(grid, start_xy), np.inf)
    best = np.unravel_index(np.argmin(dist), dist.shape)
    if not np.isfinite(dist[best]):
        return "unreachable", np.inf, nowhere
    return None, float(dist[best]), grid.centres[best]


def _overlaps(scene: Scene, obj: int) -> bool:
    pos, half, yaw = scene.object_pos[obj], scene.object_half[obj], scene.object_yaw[obj]
    for j in np.flatnonzero(scene.object_valid):
        if j != obj and stacked_overlap(pos, half, yaw, scene.object_pos[j], scene.object_half[j],
                                         scene.object_yaw[j]):  # fmt: skip
            return True
    for j in np.flatnonzero(scene.obstacle_valid):
        o_pos, o_half = scene.obstacle_pos[j], scene.obstacle_half[j]
        on_top = abs((pos[2] - half[2]) - (o_pos[2] + o_half[2])) < 1e-6
        if not on_top and stacked_overlap(pos, half, yaw, o_pos, o_half, scene.obstacle_yaw[j]):
            return True
    return False


def walking_path(rng, scene: Scene, person: int, config: SceneConfig):
    """A person's walk: free straight legs of 1.5-4 m turning at most 70 degrees at
    each waypoint (it is walked there and back, see the env)."""
    grid = occupancy_grid(scene, 0.35, config.grid, skip_object=person)
    points = [scene.object_pos[person, :2].astype(np.float64)]
    heading = rng.uniform(-np.pi, np.pi)
    for _ in range(300):
        if len(points) == config.waypoints:
            return np.array(points)
        turn = heading + rng.uniform(-1.2, 1.2)
        candidate = points[-1] + rng.uniform(1.5, 4.0) * np.array([np.cos(turn), np.sin(turn)])
        if segment_free(grid, points[-1], candidate):
            points.append(candidate)
            heading = turn
        elif rng.random() < 0.05:  # boxed in: start again
            points, heading = points[:1], rng.uniform(-np.pi, np.pi)
    return None


def segment_free(grid: Grid, a, b) -> bool:
    for t in np.linspace(0.0, 1.0, max(2, int(np.linalg.norm(b - a) / 0.05))):
        cell = _cell(grid, a + t * (b - a))
        if cell is None or not grid.free[cell]:
            return False
    return True
