"""The blur gate: a frame whose Laplacian variance is below a threshold is blurred
(the robot turned or shook), so the last clear frame's detection is used instead,
for at most ``max_hold`` frames in a row. Past that the blurred frame's own
detection passes: a robot that keeps turning fast would otherwise steer for good
on one stale box (it did, in closed loop: circling at full speed around a person
it had lost, the frozen box telling it to go on).

The paper's threshold is 150 for its camera; it depends on the camera, the
resolution and the scene, so `lovon calibrate-blur` suggests one from a clip.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

DEFAULT_THRESHOLD = 150.0
DEFAULT_MAX_HOLD = 5  # frames: half a second at the L2MM's 10 Hz


def laplacian_variance(gray, xp=np):
    """Variance of the 4-neighbour Laplacian of grey frames (OpenCV's ksize=1).

    Args:
        gray: [..., H, W] grey levels (0-255), any float or integer dtype.
        xp: ``numpy`` or ``jax.numpy``.

    Returns:
        [...] float32 sharpness; larger is sharper.
    """
    g = xp.asarray(gray).astype(xp.float32)
    centre = g[..., 1:-1, 1:-1]
    laplacian = (g[..., :-2, 1:-1] + g[..., 2:, 1:-1] + g[..., 1:-1, :-2]
                 + g[..., 1:-1, 2:] - 4 * centre)  # fmt: skip
    return xp.var(laplacian, axis=(-2, -1))


class GateState(NamedTuple):
    """The last clear frame's detection (what a blurred frame is replaced by).

    Attributes:
        detection: [..., F] the last clear detection's fields.
        has_clear: [...] bool, a clear frame has been seen.
        held: [...] int32, blurred frames in a row since the last clear one.
    """

    detection: object
    has_clear: object
    held: object


def initial_gate(detection_like, xp=np) -> GateState:
    """A gate that has seen no clear frame yet (it passes the first frames through)."""
    detection_like = xp.asarray(detection_like)
    batch = detection_like.shape[:-1]
    return GateState(xp.zeros_like(detection_like), xp.zeros(batch, bool), xp.zeros(batch, xp.int32))


def blur_gate(state: GateState, detection, sharpness, threshold, max_hold=DEFAULT_MAX_HOLD, xp=np):
    """Replaces the detection of a blurred frame by the last clear one, for at most
    ``max_hold`` blurred frames in a row.

    Args:
        state: the gate's memory.
        detection: [..., F] this frame's detection fields.
        sharpness: [...] this frame's Laplacian variance (or its simulated value).
        threshold: the blur threshold T_blur (scalar or [...]).
        max_hold: blurred frames in a row that may be replaced (>= 0); later ones
            pass as they are.
        xp: ``numpy`` or ``jax.numpy``.

    Returns:
        (new state, [..., F] the detection to use). Until a first clear frame is
        seen, blurred frames pass through: there is nothing better to use.
    """
    detection = xp.asarray(detection)
    clear = xp.asarray(sharpness) >= threshold
    held = xp.where(clear, 0, state.held + 1).astype(xp.int32)
    use_memory = ~clear & state.has_clear & (held <= max_hold)
    gated = xp.where(use_memory[..., None], state.detection, detection)
    memory = xp.where(clear[..., None], detection, state.detection)
    return GateState(memory, state.has_clear | clear, held), gated


def suggest_threshold(sharpness, blurred_share: float = 0.2) -> float:
    """A threshold that flags the blurriest ``blurred_share`` of a clip's frames.

    Args:
        sharpness: [N] the Laplacian variances of a clip's frames.
        blurred_share: the expected share of blurred frames (turns, shakes).
    """
    values = np.asarray(sharpness, np.float64)
    if values.size == 0 or not np.all(np.isfinite(values)):
        raise ValueError("need at least one finite sharpness value")
    return float(np.quantile(values, blurred_share))
