"""Detectors: one frame and the target class in, one detection of that class out.

A detection is ``(class, conf, cx, cy, w, h)``: the class index (-1 for NULL), the
confidence, and the box centre and size normalised to the image (x right, y down,
[0, 1]), the fields the L2MM reads. Every detector here returns the target's
best box or NULL, and :func:`sanitize` turns anything non-finite or out of range
into NULL, so a broken detector can never steer the robot.

- :class:`ColorDetector` finds objects rendered in class-specific colours
  (:func:`class_color`, the hue of class i is ``i * golden ratio`` around the
  colour wheel) by hue segmentation of the real rendered pixels: the sim's
  frame → blur gate → detector path runs on images, not on ground truth.
  Hue is kept by shading under white light (a pixel is a scaled colour plus
  white), so a hue window finds an object lit from any side.
- :class:`ProjectionDetector` projects the objects' 3D boxes through the camera
  (ground truth; the sim's option for a detector without pixel noise).
- :class:`YoloDetector` adapts an ultralytics YOLO model with weights the user
  supplies (optional extra; nothing is downloaded).

This module imports NumPy only at import time (OpenCV and ultralytics lazily).
"""

from __future__ import annotations

import colorsys
import math
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple, Protocol

import numpy as np

GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0


class Detection(NamedTuple):
    """One detection; class -1 is NULL (then every number is 0)."""

    cls: int
    conf: float
    cx: float
    cy: float
    w: float
    h: float

    @property
    def is_null(self) -> bool:
        return self.cls < 0

    def as_array(self) -> np.ndarray:
        """[6] float32 (class, conf, cx, cy, w, h)."""
        return np.array(self, np.float32)


NULL = Detection(-1, 0.0, 0.0, 0.0, 0.0, 0.0)


def sanitize(detection: Any, num_classes: int) -> tuple[Detection, bool]:
    """A detection made safe: NULL unless every field is finite and in range.

    Args:
        detection: A Detection or any 6 numbers (class, conf, cx, cy, w, h).
        num_classes: The number of classes.

    Returns:
        (the detection or NULL, whether the input was invalid: NaN, inf, a class
        out of range, numbers outside [0, 1]).
    """
    try:
        values = np.asarray(detection, np.float64).reshape(6)
    except (TypeError, ValueError):
        return NULL, True
    if not np.all(np.isfinite(values)):
        return NULL, True
    cls = int(values[0])
    if cls < 0:
        return NULL, cls != -1 or bool(np.any(values[1:] != 0))
    if cls != values[0] or cls >= num_classes or np.any(values[1:] < 0) or np.any(values[1:] > 1):
        return NULL, True
    return Detection(cls, *(float(v) for v in values[1:])), False


class Detector(Protocol):
    """Finds the target class in a frame."""

    def detect(self, frame: np.ndarray, target: int) -> Detection:
        """The target's box in ``frame`` ([H, W, 3] uint8 RGB), or NULL."""
        ...


# --- colour segmentation ------------------------------------------------------------


def class_hue(index: int) -> float:
    """The hue of class ``index`` in degrees [0, 360)."""
    return (index * GOLDEN % 1.0) * 360.0


def class_color(index: int, value: float = 0.8) -> tuple[float, float, float]:
    """RGB in [0, 1] of class ``index``: its hue at full saturation and ``value``."""
    return colorsys.hsv_to_rgb(class_hue(index) / 360.0, 1.0, value)


def min_hue_gap(num_classes: int) -> float:
    """The smallest hue difference (degrees) between two of the first N classes."""
    hues = np.sort([class_hue(i) for i in range(num_classes)])
    return float(np.min(np.diff(np.r_[hues, hues[0] + 360.0]))) if num_classes > 1 else 360.0


def hue_saturation_value(frame: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-pixel hue (degrees), saturation and value [0, 1] of an RGB frame (float32)."""
    rgb = np.asarray(frame, np.float32) / 255.0
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    high, low = rgb.max(-1), rgb.min(-1)
    span = high - low
    safe = np.where(span > 0, span, 1.0)
    hue = np.where(high == r, (g - b) / safe % 6.0,
                   np.where(high == g, (b - r) / safe + 2.0, (r - g) / safe + 4.0))  # fmt: skip
    saturation = np.where(high > 0, span / np.where(high > 0, high, 1.0), 0.0)
    return hue * 60.0, saturation, high


class ColorDetector:
    """Hue segmentation of class-coloured objects (see the module notes).

    Attributes:
        num_classes: Classes in the palette.
        hue_tolerance: Half-width of a class's hue window, degrees (default: 0.4 of
            the smallest gap between two classes' hues).
        min_saturation, min_value: Pixels greyer or darker than this are background
            (the sim's floor has saturation 0.5 at most).
        min_pixels: Smaller blobs are noise.
    """

    def __init__(
        self,
        num_classes: int,
        hue_tolerance: float | None = None,
        min_saturation: float = 0.7,
        min_value: float = 0.12,
        min_pixels: int = 4,
    ):
        if num_classes < 1:
            raise ValueError(f"num_classes must be >= 1, got {num_classes}")
        self.num_classes = num_classes
        self.hue_tolerance = hue_tolerance or 0.4 * min_hue_gap(num_classes)
        self.min_saturation = min_saturation
        self.min_value = min_value
        self.min_pixels = min_pixels

    def mask(self, frame: np.ndarray, target: int) -> np.ndarray:
        """[H, W] bool: the pixels of the target's colour."""
        hue, saturation, value = hue_saturation_value(frame)
        distance = np.abs((hue - class_hue(target) + 180.0) % 360.0 - 180.0)
        return (distance <= self.hue_tolerance) & (saturation >= self.min_saturation) & (
            value >= self.min_value
        )

    def detect(self, frame: np.ndarray, target: int) -> Detection:
        """The largest blob of the target's colour; confidence 0.5 + 0.5 x its fill
        of the bounding box (a solid silhouette scores near 1)."""
        import cv2

        if not 0 <= target < self.num_classes:
            return NULL
        mask = self.mask(frame, target).astype(np.uint8)
        count, _, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
        if count < 2:
            return NULL
        best = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
        x, y, w, h, area = (int(v) for v in stats[best])
        if area < self.min_pixels:
            return NULL
        height, width = mask.shape
        conf = 0.5 + 0.5 * area / float(w * h)
        return Detection(target, conf, (x + w / 2) / width, (y + h / 2) / height,
                         w / width, h / height)  # fmt: skip


# --- projection (ground truth) ------------------------------------------------------


class ProjectedObject(NamedTuple):
    """An object's class and its box's 8 corners in the world (m)."""

    cls: int
    corners: np.ndarray  # [8, 3]


def project_corners(
    corners: np.ndarray,
    cam_pos: np.ndarray,
    cam_xmat: np.ndarray,
    fovy_deg: float,
    width: int,
    height: int,
    near: float = 0.05,
) -> tuple[float, float, float, float] | None:
    """The normalised image box (x0, y0, x1, y1) of world points, or None if unseen.

    The camera follows MuJoCo's convention: it looks along its -z axis, x right,
    y up (``cam_xmat`` is the camera frame's rotation, columns = axes).
    """
    local = (np.asarray(corners, np.float64) - cam_pos) @ np.asarray(cam_xmat).reshape(3, 3)
    depth = -local[:, 2]
    if np.all(depth <= near):
        return None
    depth = np.maximum(depth, near)
    f = 0.5 * height / math.tan(math.radians(fovy_deg) / 2.0)
    u = (0.5 * width + f * local[:, 0] / depth) / width
    v = (0.5 * height - f * local[:, 1] / depth) / height
    x0, x1 = np.clip([u.min(), u.max()], 0.0, 1.0)
    y0, y1 = np.clip([v.min(), v.max()], 0.0, 1.0)
    if x1 <= x0 or y1 <= y0:
        return None
    return float(x0), float(y0), float(x1), float(y1)


class ProjectionDetector:
    """Ground-truth boxes: each object's 3D box projected through the camera.

    No occlusion test; confidence 0.9, or less by the share of the box cut off
    by the image edge. ``scene`` is called per frame and returns (objects,
    camera position [3], camera rotation [9], fovy in degrees, width, height).
    """

    def __init__(self, scene: Callable[[], tuple], max_range: float = 7.5):
        self.scene = scene
        self.max_range = max_range

    def detect(self, frame: np.ndarray, target: int) -> Detection:
        objects, cam_pos, cam_xmat, fovy, width, height = self.scene()
        best: tuple[float, Detection] | None = None
        for obj in objects:
            if obj.cls != target:
                continue
            distance = float(np.linalg.norm(obj.corners.mean(0) - cam_pos))
            box = project_corners(obj.corners, cam_pos, cam_xmat, fovy, width, height)
            if box is None or distance > self.max_range:
                continue
            x0, y0, x1, y1 = box
            detection = Detection(target, 0.9, (x0 + x1) / 2, (y0 + y1) / 2, x1 - x0, y1 - y0)
            if best is None or distance < best[0]:
                best = (distance, detection)
        return NULL if best is None else best[1]


# --- YOLO (ultralytics, optional) ------------------------------------------------------


def best_box(
    xywhn: np.ndarray,
    conf: np.ndarray,
    cls: np.ndarray,
    model_names: dict[int, str] | Sequence[str],
    target_name: str,
    target: int,
) -> Detection:
    """The most confident box of ``target_name`` among a detector's outputs.

    Args:
        xywhn: [N, 4] normalised (cx, cy, w, h).
        conf: [N] confidences.
        cls: [N] the model's class ids.
        model_names: The model's id → name table.
        target_name: The target's class name (matched case-insensitively).
        target: The target's index in the bundle's class list.
    """
    names = dict(enumerate(model_names)) if not isinstance(model_names, dict) else model_names
    wanted = [i for i, name in names.items() if str(name).lower() == target_name.lower()]
    rows = np.flatnonzero(np.isin(np.asarray(cls).astype(int), wanted)) if wanted else []
    if len(rows) == 0:
        return NULL
    row = rows[int(np.argmax(np.asarray(conf)[rows]))]
    cx, cy, w, h = (float(v) for v in np.asarray(xywhn)[row])
    return Detection(target, float(np.asarray(conf)[row]), cx, cy, w, h)


class YoloDetector:
    """An ultralytics YOLO model (``pip install ultralytics``; weights are yours)."""

    def __init__(self, weights: str, class_names: Sequence[str], min_conf: float = 0.1):
        """Loads the weights.

        Raises:
            ValueError: ultralytics is not installed, or the weights file is missing.
        """
        import os

        try:
            from ultralytics import YOLO
        except ImportError as err:
            raise ValueError(
                "the yolo detector needs ultralytics: pip install ultralytics "
                "(and give --yolo-weights PATH to your .pt weights)"
            ) from err
        if not os.path.isfile(weights):
            raise ValueError(f"{weights}: no such YOLO weights file")
        self.model = YOLO(weights)
        self.class_names = tuple(class_names)
        self.min_conf = min_conf

    def detect(self, frame: np.ndarray, target: int) -> Detection:
        # ultralytics takes BGR arrays (OpenCV order); frames here are RGB.
        result = self.model.predict(
            np.ascontiguousarray(frame[..., ::-1]), conf=self.min_conf, verbose=False
        )[0]
        boxes = result.boxes
        return best_box(
            np.asarray(boxes.xywhn), np.asarray(boxes.conf), np.asarray(boxes.cls),
            result.names, self.class_names[target], target,
        )  # fmt: skip
