"""The simulated camera and detector, inside jit: what the L2MM's detector would report.

Geometry (xp-generic, NumPy or ``jax.numpy``: the scene generator checks
feasibility with the same functions the env runs):

- :func:`camera_mount` reads the robot's camera (pose relative to the base at the
  home keyframe, intrinsics from the spec) once, with MuJoCo;
- :func:`camera_pose` places it from the base pose (a full quaternion in physics
  mode, a heading in kinematic mode);
- :func:`project_box` projects an object's 3D box (8 corners) through the pinhole
  camera: the normalised box (x0, y0, x1, y1) clipped to the image, the truncated
  share, the distance;
- :func:`occlusion` casts rays from the camera to points of the object and
  tests them against walls and furniture (slab test on yawed boxes).

The detector (:func:`detect`, jax only: it draws noise from a key) turns that into
one detection of the queried class per frame: visible when in the image, within
``max_range`` and not hidden; a confidence that falls with distance, truncation,
occlusion and motion; misses, false detections, box jitter; and a sharpness value
standing in for the Laplacian variance of a real frame, driven by the base's
angular and linear velocity and gait vibration. :func:`perceive` then applies the
runtime's blur gate and smoother (``lovon_jax.perception``); the env feeds it the
pose of the previous step, which is the one frame of latency.

Image coordinates are normalised to [0, 1] (x right, y down), as the L2MM reads them.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any, NamedTuple

import numpy as np

from lovon_jax import robots
from lovon_jax.perception import blur, smoothing

NEAR = 0.05  # m: corners closer than this to the image plane are clamped to it
# the object points that occlusion rays aim at: centre, and ±70 % along width and height
_RAY_POINTS = np.array([[0, 0, 0], [0.7, 0, 0], [-0.7, 0, 0], [0, 0, 0.7], [0, 0, -0.7]], np.float32)
_CORNERS = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], np.float32)
DETECTION_FIELDS = ("class", "conf", "cx", "cy", "w", "h")


@dataclasses.dataclass(frozen=True)
class CameraConfig:
    """The simulated detector and camera blur.

    Attributes:
        max_range: objects farther than this (camera to box centre) are not seen, m.
        conf_near: confidence of a clear, whole, close object.
        conf_far: confidence at max_range (linear in between).
        truncation_drop: confidence lost when the whole box is outside the image
            (linear in the truncated share).
        motion_drop: confidence lost per rad/s of yaw rate (motion blur).
        conf_noise: standard deviation of the confidence noise.
        miss_near: probability of missing a visible object up close.
        miss_far: probability of missing it at max_range (linear in between).
        false_prob: probability per frame of a false detection of the queried class
            at a random place.
        false_conf: (low, high) confidence of a false detection.
        box_noise: standard deviation of the box corners' jitter, image fractions.
        min_box: boxes thinner than this (image fraction) are not detected.
        sharp: sharpness (Laplacian variance) of a still frame.
        sharp_ang: sharpness decay per rad/s of yaw rate.
        sharp_lin: sharpness decay per m/s of forward speed.
        sharp_vib: sharpness decay per rad/s of roll and pitch rate (gait vibration).
        sharp_noise: log-normal noise of the sharpness.
        blur_threshold: T_blur of the blur gate (the paper's 150).
        blur_max_hold: blurred frames in a row the gate replaces by the last clear one.
        smooth_window: frames of the moving-average smoother.
    """

    max_range: float = 7.5
    conf_near: float = 0.92
    conf_far: float = 0.45
    truncation_drop: float = 0.5
    motion_drop: float = 0.25
    conf_noise: float = 0.04
    miss_near: float = 0.02
    miss_far: float = 0.3
    false_prob: float = 0.01
    false_conf: tuple[float, float] = (0.15, 0.6)
    box_noise: float = 0.008
    min_box: float = 0.01
    sharp: float = 420.0
    sharp_ang: float = 1.4
    sharp_lin: float = 0.25
    sharp_vib: float = 0.6
    sharp_noise: float = 0.15
    blur_threshold: float = blur.DEFAULT_THRESHOLD
    blur_max_hold: int = blur.DEFAULT_MAX_HOLD
    smooth_window: int = 3


class CameraMount(NamedTuple):
    """A robot's camera: pose relative to the base, and normalised intrinsics.

    Attributes:
        offset: [3] camera position in the base frame, m.
        rotation: [3, 3] camera axes (x right, y up, z backwards: MuJoCo's) as
            columns, in the base frame.
        heading_offset: [3] camera position in the heading frame of the home pose
            (origin on the floor under the base, x forward), m: kinematic mode.
        heading_rotation: [3, 3] camera axes in that frame.
        fx, fy: focal lengths as fractions of the image width and height.
        base_height: the base's standing height, m.
    """

    offset: np.ndarray
    rotation: np.ndarray
    heading_offset: np.ndarray
    heading_rotation: np.ndarray
    fx: float
    fy: float
    base_height: float


class Projection(NamedTuple):
    """An object's box in the image ([...] each, box [..., 4]).

    Attributes:
        box: (x0, y0, x1, y1) normalised, clipped to the image.
        truncation: share of the unclipped box outside the image (0..1).
        in_view: some of the box is in front of the camera and inside the image.
        distance: camera to the box centre, m.
    """

    box: Any
    truncation: Any
    in_view: Any
    distance: Any


@functools.cache
def camera_mount(robot: str) -> CameraMount:
    """The robot's camera at the home keyframe (MuJoCo forward kinematics).

    Raises:
        lovon_jax.robots.UnknownRobotError: an unknown robot.
    """
    import mujoco

    spec = robots.load_spec(robot)
    model = robots.load_model(robot)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    base = model.body(spec.base_body).id
    cam = model.camera(spec.camera["name"]).id
    base_rot = data.xmat[base].reshape(3, 3)
    cam_rot = data.cam_xmat[cam].reshape(3, 3)
    offset = base_rot.T @ (data.cam_xpos[cam] - data.xpos[base])
    heading = float(np.arctan2(base_rot[1, 0], base_rot[0, 0]))
    yaw_rot = rotation_z(np.float64(heading))
    ground = np.array([data.xpos[base][0], data.xpos[base][1], 0.0])
    k = spec.camera_intrinsics()
    return CameraMount(
        offset=offset.astype(np.float32),
        rotation=(base_rot.T @ cam_rot).astype(np.float32),
        heading_offset=(yaw_rot.T @ (data.cam_xpos[cam] - ground)).astype(np.float32),
        heading_rotation=(yaw_rot.T @ cam_rot).astype(np.float32),
        fx=float(k.fx / float(spec.camera["width"])),
        fy=float(k.fy / float(spec.camera["height"])),
        base_height=float(spec.standing_height),
    )


def rotation_z(yaw, xp=np):
    """[..., 3, 3] rotations about the vertical axis."""
    c, s = xp.cos(yaw), xp.sin(yaw)
    zero, one = xp.zeros_like(c), xp.ones_like(c)
    return xp.stack([xp.stack([c, -s, zero], -1), xp.stack([s, c, zero], -1),
                     xp.stack([zero, zero, one], -1)], -2)  # fmt: skip


def quat_to_matrix(quat, xp=np):
    """[..., 3, 3] from (w, x, y, z) unit quaternions [..., 4]."""
    w, x, y, z = (quat[..., i] for i in range(4))
    return xp.stack([
        xp.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        xp.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        xp.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], -2)  # fmt: skip


def camera_pose(mount: CameraMount, base_pos, base_rot=None, yaw=None, xp=np):
    """The camera's world position [..., 3] and axes [..., 3, 3] (columns).

    Give either ``base_rot`` [..., 3, 3] (physics: the base's orientation, with
    ``base_pos`` [..., 3] the base position) or ``yaw`` [...] (kinematic: the heading,
    with ``base_pos`` [..., 3] the point on the floor under the base plus any
    vertical bob in z).
    """
    if base_rot is not None:
        offset, rotation = mount.offset, mount.rotation
    else:
        base_rot = rotation_z(yaw, xp)
        offset, rotation = mount.heading_offset, mount.heading_rotation
    position = xp.asarray(base_pos) + xp.einsum("...ij,j->...i", base_rot, xp.asarray(offset))
    return position, xp.einsum("...ij,jk->...ik", base_rot, xp.asarray(rotation))


def box_points(centre, half, yaw, points, xp=np):
    """World points [..., P, 3] of a yawed box given in box units ``points`` [P, 3]."""
    local = xp.asarray(points) * xp.asarray(half)[..., None, :]
    return xp.asarray(centre)[..., None, :] + xp.einsum("...ij,...pj->...pi", rotation_z(yaw, xp), local)


def project_box(cam_pos, cam_rot, fx, fy, centre, half, yaw, xp=np) -> Projection:
    """Projects yawed 3D boxes through a pinhole camera.

    Args:
        cam_pos: [..., 3] camera position; cam_rot: [..., 3, 3] its axes (columns).
        fx, fy: focal lengths as fractions of the image width and height.
        centre, half: [..., 3] box centre and half sizes, m; yaw: [...] rad.
        xp: ``numpy`` or ``jax.numpy``.
    """
    corners = box_points(centre, half, yaw, _CORNERS, xp)  # [..., 8, 3]
    local = xp.einsum("...pi,...ij->...pj", corners - xp.asarray(cam_pos)[..., None, :], cam_rot)
    depth = -local[..., 2]  # MuJoCo cameras look along -z
    safe = xp.maximum(depth, NEAR)
    u = 0.5 + fx * local[..., 0] / safe
    v = 0.5 - fy * local[..., 1] / safe
    raw = xp.stack([u.min(-1), v.min(-1), u.max(-1), v.max(-1)], -1)
    box = xp.clip(raw, 0.0, 1.0)
    raw_area = (raw[..., 2] - raw[..., 0]) * (raw[..., 3] - raw[..., 1])
    area = (box[..., 2] - box[..., 0]) * (box[..., 3] - box[..., 1])
    in_view = (depth.max(-1) > NEAR) & (area > 0)
    truncation = 1.0 - area / xp.maximum(raw_area, 1e-9)
    distance = xp.linalg.norm(xp.asarray(centre) - xp.asarray(cam_pos), axis=-1)
    return Projection(box, xp.clip(truncation, 0.0, 1.0), in_view, distance)


def segment_hits(start, end, centre, half, yaw, valid, xp=np):
    """Whether segments start→end cross yawed boxes (slab test).

    Args:
        start, end: [..., 3] segment ends; centre, half: [..., N, 3]; yaw, valid: [..., N].

    Returns:
        [..., N] bool.
    """
    rot_t = xp.swapaxes(rotation_z(yaw, xp), -1, -2)  # world -> box
    origin = xp.einsum("...nij,...nj->...ni", rot_t, xp.asarray(start)[..., None, :] - centre)
    direction = xp.einsum("...nij,...j->...ni", rot_t, xp.asarray(end) - xp.asarray(start))
    tiny = xp.where(direction >= 0, 1e-9, -1e-9)
    inverse = 1.0 / xp.where(xp.abs(direction) < 1e-9, tiny, direction)
    t1, t2 = (-half - origin) * inverse, (half - origin) * inverse
    t_in = xp.minimum(t1, t2).max(-1)
    t_out = xp.maximum(t1, t2).min(-1)
    return valid & (t_out >= xp.maximum(t_in, 0.0)) & (t_in < 1.0 - 1e-4)


def occlusion(cam_pos, centre, half, yaw, obstacles, xp=np):
    """Share of an object's ray points hidden behind obstacles (walls, furniture).

    Args:
        cam_pos: [..., 3]; centre, half: [..., 3]; yaw: [...] the object.
        obstacles: (centre [..., N, 3], half [..., N, 3], yaw [..., N], valid [..., N]).

    Returns:
        [...] float, 0 fully visible .. 1 hidden.
    """
    points = box_points(centre, half, yaw, _RAY_POINTS, xp)  # [..., P, 3]
    o_centre, o_half, o_yaw, o_valid = (xp.asarray(a) for a in obstacles)
    hits = segment_hits(xp.asarray(cam_pos)[..., None, :], points, o_centre[..., None, :, :],
                        o_half[..., None, :, :], o_yaw[..., None, :], o_valid[..., None, :], xp)  # [..., P, N]
    return xp.mean(hits.any(-1).astype(xp.float32), -1)


def ideal_box(cam_pos, cam_rot, mount: CameraMount, obj, obstacles, max_range, xp=np):
    """The noise-free detection of one object: (box [..., 4], seen [...] bool).

    ``obj`` is (centre, half, yaw). Seen: in view, within range and not wholly
    hidden. This is the ground truth the success check and the feasibility test use.
    """
    centre, half, yaw = obj
    proj = project_box(cam_pos, cam_rot, mount.fx, mount.fy, centre, half, yaw, xp)
    hidden = occlusion(cam_pos, centre, half, yaw, obstacles, xp)
    seen = proj.in_view & (proj.distance <= max_range) & (hidden < 1.0)
    return proj, hidden, seen


def box_fields(box, xp=np):
    """(cx, cy, w, h) [..., 4] of (x0, y0, x1, y1) boxes."""
    return xp.stack([(box[..., 0] + box[..., 2]) / 2, (box[..., 1] + box[..., 3]) / 2,
                     box[..., 2] - box[..., 0], box[..., 3] - box[..., 1]], -1)  # fmt: skip


def sharpness(key, config: CameraConfig, yaw_rate, speed, tilt_rate):
    """The simulated Laplacian variance of a frame (jax): falls with motion.

    Args:
        yaw_rate: [...] |wz|, rad/s; speed: [...] planar speed, m/s; tilt_rate:
            [...] |(roll, pitch) rate|, rad/s (gait vibration).
    """
    import jax
    import jax.numpy as jnp

    decay = config.sharp_ang * jnp.abs(yaw_rate) + config.sharp_lin * speed + config.sharp_vib * tilt_rate
    noise = config.sharp_noise * jax.random.normal(key, jnp.shape(decay))
    return config.sharp * jnp.exp(-decay + noise)


def detect(key, config: CameraConfig, projection: Projection, hidden, seen, query_class, yaw_rate):
    """One frame's raw detection of the queried class (jax).

    Args:
        key: PRNG key.
        projection, hidden, seen: :func:`ideal_box` of the object of the queried
            class (its ``seen`` False when the scene has none).
        query_class: [...] int, the class the detector is asked for.
        yaw_rate: [...] rad/s, for motion blur of the confidence.

    Returns:
        [..., 6] float32 (class or -1, conf, cx, cy, w, h), zeros on NULL.
    """
    import jax
    import jax.numpy as jnp

    k_miss, k_conf, k_box, k_false, k_fbox, k_fconf = jax.random.split(key, 6)
    shape = jnp.shape(query_class)
    reach = jnp.clip(projection.distance / config.max_range, 0.0, 1.0)
    miss = config.miss_near + (config.miss_far - config.miss_near) * reach
    found = seen & (jax.random.uniform(k_miss, shape) >= miss)
    conf = (config.conf_near + (config.conf_far - config.conf_near) * reach
            - config.truncation_drop * projection.truncation - 0.5 * hidden
            - config.motion_drop * jnp.abs(yaw_rate)
            + config.conf_noise * jax.random.normal(k_conf, shape))  # fmt: skip
    box = projection.box + config.box_noise * jax.random.normal(k_box, shape + (4,))
    box = jnp.clip(box, 0.0, 1.0)
    fields = box_fields(jnp.stack([jnp.minimum(box[..., 0], box[..., 2]), jnp.minimum(box[..., 1], box[..., 3]),
                                   jnp.maximum(box[..., 0], box[..., 2]), jnp.maximum(box[..., 1], box[..., 3])], -1), jnp)  # fmt: skip
    found &= (fields[..., 2] >= config.min_box) & (fields[..., 3] >= config.min_box)
    false = ~found & (jax.random.uniform(k_false, shape) < config.false_prob)
    false_size = jax.random.uniform(k_fbox, shape + (4,), minval=0.02, maxval=0.3)
    false_fields = jnp.concatenate([0.15 + 0.7 * false_size[..., :2], false_size[..., 2:]], -1)
    false_conf = jax.random.uniform(k_fconf, shape, minval=config.false_conf[0], maxval=config.false_conf[1])
    fields = jnp.where(false[..., None], false_fields, fields)
    conf = jnp.where(false, false_conf, jnp.clip(conf, 0.0, 1.0))
    hit = found | false
    out = jnp.concatenate([query_class.astype(jnp.float32)[..., None], conf[..., None], fields], -1)
    null = jnp.asarray([-1, 0, 0, 0, 0, 0], jnp.float32)
    return jnp.where(hit[..., None], out, null)


class PerceptionState(NamedTuple):
    """The blur gate's last clear frame and the smoother's window."""

    gate: blur.GateState
    smoother: smoothing.SmootherState


def initial_perception(batch_shape: tuple[int, ...], config: CameraConfig, xp=np) -> PerceptionState:
    like = xp.zeros(batch_shape + (len(DETECTION_FIELDS),), xp.float32)
    return PerceptionState(blur.initial_gate(like, xp),
                           smoothing.initial_smoother(batch_shape, config.smooth_window, xp))  # fmt: skip


def perceive(state: PerceptionState, raw, frame_sharpness, config: CameraConfig, num_classes: int, xp=np):
    """The runtime's blur gate, then its smoother, on a raw detection [..., 6].

    Returns:
        (new state, class [...] int32, box [..., 5] float32 (conf, cx, cy, w, h)).
    """
    gate, gated = blur.blur_gate(state.gate, raw, frame_sharpness, config.blur_threshold,
                                 config.blur_max_hold, xp)  # fmt: skip
    cls = xp.round(gated[..., 0]).astype(xp.int32)
    smoother, cls, box = smoothing.smooth(state.smoother, cls, gated[..., 1:], num_classes, xp)
    return PerceptionState(gate, smoother), cls, box
