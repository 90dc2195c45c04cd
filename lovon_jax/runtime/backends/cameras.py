"""Frames from OpenCV: a video file (``video:PATH``) or a camera (``device:N``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np


class FrameSource:
    """An OpenCV capture giving RGB frames; None once the stream gives no frame.

    A video file that has ended, a camera unplugged or frozen: ``read`` returns
    None, which the loop's watchdog counts as a stalled camera.
    """

    def __init__(self, source: str | int):
        """Opens a file path or a device index.

        Raises:
            ValueError: No such file, or OpenCV cannot open it.
        """
        import cv2

        self._cv2 = cv2
        if isinstance(source, str) and not Path(source).is_file():
            raise ValueError(f"{source}: no such video file")
        self.capture = cv2.VideoCapture(source)
        if not self.capture.isOpened():
            raise ValueError(f"OpenCV cannot open {source!r}")
        self.source = source
        self.frames_read = 0

    def read(self) -> np.ndarray | None:
        ok, frame = self.capture.read()
        if not ok or frame is None:
            return None
        self.frames_read += 1
        return self._cv2.cvtColor(frame, self._cv2.COLOR_BGR2RGB)

    def close(self) -> None:
        self.capture.release()


def open_camera(spec: str) -> FrameSource:
    """``video:PATH`` or ``device:N`` as a frame source (``sim`` is the back-end's).

    Raises:
        ValueError: Another form, or the source cannot be opened.
    """
    kind, _, rest = spec.partition(":")
    if kind == "video" and rest:
        return FrameSource(rest)
    if kind == "device" and rest.isdigit():
        return FrameSource(int(rest))
    raise ValueError(f"--camera {spec!r}: use sim, video:PATH or device:N")
