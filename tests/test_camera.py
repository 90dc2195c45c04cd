"""The simulated camera: hand-worked projections, occlusion, the detector's noise
model, the blur gate and smoother downstream, NumPy against jax.jit."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from lovon_jax.envs import camera as cam

MOUNT = cam.camera_mount("go2")


def _pose(yaw=0.0):
    return cam.camera_pose(MOUNT, np.zeros(3), yaw=np.float64(yaw))


def test_the_mount_comes_from_the_model_and_the_spec() -> None:
    from lovon_jax import robots

    spec = robots.load_spec("go2")
    assert MOUNT.heading_offset[0] == pytest.approx(0.326, abs=0.01)  # in front of the trunk
    assert MOUNT.heading_offset[2] == pytest.approx(0.37, abs=0.01)  # above the floor
    k = spec.camera_intrinsics()
    assert MOUNT.fx == pytest.approx(k.fx / 640) and MOUNT.fy == pytest.approx(k.fy / 360)
    h12 = cam.camera_mount("h1_2")
    _, rot = cam.camera_pose(h12, np.zeros(3), yaw=np.float64(0.0))
    view = -rot[:, 2]  # looks forward and about 51 degrees down
    assert np.degrees(np.arctan2(-view[2], view[0])) == pytest.approx(50.8, abs=0.5)


def test_a_box_straight_ahead_projects_to_the_centre_with_pinhole_size() -> None:
    pos, rot = _pose()
    # the camera is pitched 1.2 degrees down at home; put the box on its optical axis
    axis = -rot[:, 2]
    centre = pos + 2.0 * axis / np.linalg.norm(axis)
    proj = cam.project_box(pos, rot, MOUNT.fx, MOUNT.fy, centre, np.array([0.05, 0.2, 0.1]), 0.0)
    cx, cy, w, h = cam.box_fields(proj.box)
    assert cx == pytest.approx(0.5, abs=1e-3) and cy == pytest.approx(0.5, abs=0.01)
    # width 0.4 m seen at 1.95 .. 2.05 m: the near face sets the size
    assert w == pytest.approx(MOUNT.fx * 0.4 / (2.0 - 0.05), rel=0.02)
    assert h == pytest.approx(MOUNT.fy * 0.2 / (2.0 - 0.05), rel=0.03)
    assert proj.in_view and proj.truncation == pytest.approx(0.0, abs=1e-6)
    behind = cam.project_box(pos, rot, MOUNT.fx, MOUNT.fy, pos - 2 * axis, np.full(3, 0.1), 0.0)
    assert not behind.in_view
    left = cam.project_box(pos, rot, MOUNT.fx, MOUNT.fy, pos + np.array([1.0, 0.9, 0.0]), np.full(3, 0.1), 0.0)
    assert cam.box_fields(left.box)[0] < 0.5  # an object on the left is left in the image


def test_a_box_filling_the_view_is_clipped_and_truncated() -> None:
    pos, rot = _pose()
    proj = cam.project_box(pos, rot, MOUNT.fx, MOUNT.fy, pos + np.array([0.4, 0, 0]), np.array([0.1, 1.0, 1.0]), 0.0)
    np.testing.assert_allclose(proj.box, [0, 0, 1, 1])
    assert proj.truncation > 0.5


def test_walls_hide_objects_and_numpy_agrees_with_jit() -> None:
    pos, rot = _pose()
    wall = (np.array([[1.0, 0, 1.0]]), np.array([[0.05, 2.0, 1.0]]), np.zeros(1), np.ones(1, bool))
    obj = (np.array([3.0, 0, 0.4]), np.array([0.2, 0.2, 0.4]), np.float64(0.3))
    assert cam.occlusion(pos, *obj, wall) == 1.0
    open_wall = (wall[0], wall[1], wall[2], np.zeros(1, bool))  # an empty slot hides nothing
    assert cam.occlusion(pos, *obj, open_wall) == 0.0
    low = (np.array([[1.0, 0, 0.2]]), np.array([[0.05, 2.0, 0.2]]), np.zeros(1), np.ones(1, bool))
    assert 0.0 < cam.occlusion(pos, *obj, low) < 1.0  # a low wall hides the bottom only
    fn = jax.jit(lambda p, r: cam.ideal_box(p, r, MOUNT, obj, low, 7.5, jnp))
    proj_j, hidden_j, seen_j = fn(jnp.asarray(pos, jnp.float32), jnp.asarray(rot, jnp.float32))
    proj_n, hidden_n, seen_n = cam.ideal_box(pos, rot, MOUNT, obj, low, 7.5)
    np.testing.assert_allclose(proj_j.box, proj_n.box, atol=1e-5)
    assert float(hidden_j) == pytest.approx(float(hidden_n)) and bool(seen_j) == bool(seen_n)


def _detect_many(config, distance, yaw_rate=0.0, n=2000, key=0):
    pos, rot = _pose()
    obj = (pos + np.array([distance, 0, -0.1]), np.array([0.25, 0.25, 0.45]), np.float64(0.0))
    none = (np.zeros((1, 3)), np.full((1, 3), 1e-3), np.zeros(1), np.zeros(1, bool))
    proj, hidden, seen = cam.ideal_box(pos, rot, MOUNT, obj, none, config.max_range)
    proj, hidden, seen = jax.tree.map(jnp.asarray, (proj, hidden, seen))
    keys = jax.random.split(jax.random.PRNGKey(key), n)
    fn = jax.jit(jax.vmap(lambda k: cam.detect(k, config, proj, hidden, seen, jnp.int32(56), jnp.float32(yaw_rate))))
    return np.asarray(fn(keys))


def test_confidence_falls_with_distance_and_motion_and_range_is_a_hard_limit() -> None:
    config = dataclasses.replace(cam.CameraConfig(), false_prob=0.0)
    near, far = _detect_many(config, 1.5), _detect_many(config, 6.0)
    turning = _detect_many(config, 1.5, yaw_rate=1.0)
    hit = lambda d: d[:, 0] == 56
    assert hit(near).mean() > hit(far).mean() > 0.5
    assert near[hit(near), 1].mean() > far[hit(far), 1].mean()
    assert near[hit(near), 1].mean() > turning[hit(turning), 1].mean() + 0.15
    assert not hit(_detect_many(config, 8.0)).any()  # beyond 7.5 m
    np.testing.assert_array_equal(near[~hit(near)], np.tile([-1, 0, 0, 0, 0, 0], ((~hit(near)).sum(), 1)))


def test_false_detections_appear_without_a_target_and_keys_make_it_reproducible() -> None:
    config = dataclasses.replace(cam.CameraConfig(), false_prob=0.2)
    far = _detect_many(config, 9.0)  # out of range: every hit is a false one
    assert 0.15 < (far[:, 0] == 56).mean() < 0.25
    np.testing.assert_array_equal(far, _detect_many(config, 9.0))
    assert not np.array_equal(far, _detect_many(config, 9.0, key=1))


def test_sharpness_falls_with_motion_and_the_gate_keeps_the_last_clear_frame() -> None:
    config = cam.CameraConfig()
    keys = jax.random.split(jax.random.PRNGKey(0), 500)
    still = jax.vmap(lambda k: cam.sharpness(k, config, 0.0, 0.0, 0.0))(keys)
    turning = jax.vmap(lambda k: cam.sharpness(k, config, 1.0, 0.5, 0.5))(keys)
    assert float(jnp.mean(still > config.blur_threshold)) > 0.95
    assert float(jnp.mean(turning > config.blur_threshold)) < 0.3
    state = cam.initial_perception((), config, jnp)
    clear = jnp.asarray([56, 0.9, 0.4, 0.5, 0.2, 0.3], jnp.float32)
    null = jnp.asarray([-1, 0, 0, 0, 0, 0], jnp.float32)
    perceive = jax.jit(lambda s, raw, sharp: cam.perceive(s, raw, sharp, config, 80, jnp))
    for _ in range(3):
        state, cls, box = perceive(state, clear, jnp.float32(400.0))
    assert int(cls) == 56
    for _ in range(3):  # blurred NULL frames: the gate substitutes the clear detection
        state, cls, box = perceive(state, null, jnp.float32(50.0))
    assert int(cls) == 56
    np.testing.assert_allclose(box, clear[1:], atol=1e-6)
    for _ in range(2):  # sharp NULL frames win the vote
        state, cls, box = perceive(state, null, jnp.float32(400.0))
    assert int(cls) == -1
