"""The blur gate and the smoother: hand-worked cases, OpenCV, NumPy against jax.jit."""

from __future__ import annotations

import json

import cv2
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from lovon_jax.perception import blur, smoothing


def _textured_frame(seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    frame = np.zeros((120, 160), np.uint8)
    for _ in range(40):  # sharp-edged rectangles
        x, y = rng.integers(0, 150), rng.integers(0, 110)
        frame[y : y + rng.integers(3, 30), x : x + rng.integers(3, 30)] = rng.integers(0, 256)
    return frame


def test_laplacian_variance_matches_opencv_on_the_interior() -> None:
    frame = _textured_frame()
    expected = cv2.Laplacian(frame, cv2.CV_64F, ksize=1)[1:-1, 1:-1].var()
    np.testing.assert_allclose(blur.laplacian_variance(frame), expected, rtol=1e-5)
    np.testing.assert_allclose(jax.jit(lambda f: blur.laplacian_variance(f, jnp))(frame),
                               expected, rtol=1e-4)  # fmt: skip


def test_blurring_a_frame_lowers_its_sharpness_below_a_suggested_threshold() -> None:
    sharp = [_textured_frame(s) for s in range(8)]
    blurred = [cv2.GaussianBlur(f, (9, 9), 3) for f in sharp[:2]]
    values = blur.laplacian_variance(np.stack(sharp + blurred))  # [10]
    threshold = blur.suggest_threshold(values, blurred_share=0.2)
    assert (values[8:] <= threshold).all() and (values[:8] > threshold).all()


def test_blur_gate_keeps_the_last_clear_detection() -> None:
    state = blur.initial_gate(np.zeros((1, 5)))
    frames = [([0.9, 0.5, 0.5, 0.2, 0.3], 400.0),  # clear
              ([0.0, 0.0, 0.0, 0.0, 0.0], 20.0),   # blurred: the clear one is used
              ([0.7, 0.6, 0.5, 0.3, 0.4], 300.0)]  # clear again  # fmt: skip
    used = []
    for detection, sharpness in frames:
        state, gated = blur.blur_gate(state, np.array([detection]), np.array([sharpness]), 150.0)
        used.append(gated[0].tolist())
    assert used == [frames[0][0], frames[0][0], frames[2][0]]


def test_blur_gate_holds_the_clear_detection_for_max_hold_frames_only() -> None:
    state = blur.initial_gate(np.zeros((1, 5)))
    clear, blurred = np.array([[0.9, 0.5, 0.5, 0.2, 0.3]]), np.array([[0.4, 0.8, 0.5, 0.1, 0.2]])
    state, _ = blur.blur_gate(state, clear, np.array([400.0]), 150.0, max_hold=2)
    used = []
    for _ in range(4):
        state, gated = blur.blur_gate(state, blurred, np.array([20.0]), 150.0, max_hold=2)
        used.append(gated[0].tolist())
    assert used == [clear[0].tolist()] * 2 + [blurred[0].tolist()] * 2
    state, gated = blur.blur_gate(state, clear * 0.5, np.array([400.0]), 150.0, max_hold=2)
    state, gated = blur.blur_gate(state, blurred, np.array([20.0]), 150.0, max_hold=2)
    np.testing.assert_allclose(gated, clear * 0.5)  # a clear frame starts the count again


def test_blur_gate_passes_blurred_frames_before_any_clear_one() -> None:
    state = blur.initial_gate(np.zeros((2, 5)))
    detection = np.arange(10.0).reshape(2, 5)
    state, gated = blur.blur_gate(state, detection, np.array([10.0, 500.0]), 150.0)
    np.testing.assert_array_equal(gated, detection)
    np.testing.assert_array_equal(state.has_clear, [False, True])


def test_suggest_threshold_rejects_empty_or_nonfinite_input() -> None:
    with pytest.raises(ValueError, match="finite"):
        blur.suggest_threshold([1.0, float("nan")])


def _box(conf, cx=0.5):
    return np.array([[conf, cx, 0.5, 0.2, 0.3]], np.float32)


def test_smoother_majority_vote_and_mean_box() -> None:
    state = smoothing.initial_smoother((1,), window=3)
    outputs = []
    for cls, conf, cx in [(4, 0.9, 0.4), (-1, 0.0, 0.0), (4, 0.7, 0.6), (7, 0.8, 0.1), (7, 0.6, 0.3)]:
        state, winner, box = smoothing.smooth(state, np.array([cls]), _box(conf, cx), 80)
        outputs.append((int(winner[0]), round(float(box[0, 0]), 4), round(float(box[0, 1]), 4)))
    assert outputs == [
        (4, 0.9, 0.4),  # one frame: it wins
        (-1, 0.0, 0.0),  # one each: NULL wins the tie
        (4, 0.8, 0.5),  # two of three: the mean of class 4's frames only
        (-1, 0.0, 0.0),  # window (7, NULL, 4): a three-way tie, NULL wins
        (7, 0.7, 0.2),  # window (7, 7, 4): the mean of the two class-7 frames
    ]


def test_smoother_numpy_equals_jax_jit() -> None:
    rng = np.random.default_rng(1)
    classes = rng.integers(-1, 3, (20, 4))
    boxes = rng.random((20, 4, 5)).astype(np.float32)

    def run(xp, step):
        state = smoothing.initial_smoother((4,), window=5, xp=xp)
        out = []
        for t in range(20):
            state, winner, box = step(state, classes[t], boxes[t])
            out.append((np.asarray(winner), np.asarray(box)))
        return out

    np_out = run(np, lambda s, c, b: smoothing.smooth(s, c, b, 3))
    jax_step = jax.jit(lambda s, c, b: smoothing.smooth(s, c, b, 3, jnp))
    jax_out = run(jnp, jax_step)
    for (wa, ba), (wb, bb) in zip(np_out, jax_out):
        np.testing.assert_array_equal(wa, wb)
        np.testing.assert_allclose(ba, bb, atol=1e-6)


def test_smoother_rejects_an_empty_window() -> None:
    with pytest.raises(ValueError, match="at least 1"):
        smoothing.initial_smoother((1,), window=0)


def test_calibrate_blur_on_a_video(tmp_path, capsys) -> None:
    from lovon_jax import cli

    path = tmp_path / "clip.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10, (160, 120))
    for i in range(10):
        frame = _textured_frame(i)
        if i in (3, 7):  # two frames shaken
            frame = cv2.GaussianBlur(frame, (15, 15), 5)
        writer.write(cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR))
    writer.release()
    assert cli.main(["calibrate-blur", str(path)]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["frames"] == 10
    assert 0 < result["suggested_threshold"] < result["sharpness_median"]
    assert cli.main(["calibrate-blur", str(tmp_path / "missing.avi")]) == 2
