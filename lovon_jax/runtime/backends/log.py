"""The ``log`` back-end: prints each command; no robot moves."""

from __future__ import annotations

import sys
import time
from typing import IO

import numpy as np


class LogBackend:
    """Prints ``t=... vx=... vy=... wz=...`` lines and keeps every command sent.

    Its clock is virtual (each ``wait`` adds ``dt``, no sleeping: a recorded video
    runs as fast as it decodes) unless ``realtime`` (a live camera).

    Attributes:
        commands: (time, vx, vy, wz) of every command and stop, in order.
    """

    name = "log"

    def __init__(self, stream: IO[str] | None = None, realtime: bool = False):
        self.stream = stream if stream is not None else sys.stdout
        self.realtime = realtime
        self.commands: list[tuple[float, float, float, float]] = []
        self._start = time.monotonic()
        self._time = 0.0

    def _record(self, command: np.ndarray, what: str) -> None:
        vx, vy, wz = (float(v) for v in command)
        self.commands.append((self.now(), vx, vy, wz))
        print(f"t={self.now():8.2f} {what} vx={vx:+.3f} vy={vy:+.3f} wz={wz:+.3f}",
              file=self.stream)  # fmt: skip

    def send(self, command: np.ndarray) -> None:
        self._record(np.asarray(command), "cmd ")

    def stop(self) -> None:
        self._record(np.zeros(3), "stop")

    def wait(self, dt: float) -> None:
        if self.realtime:
            time.sleep(dt)
        else:
            self._time += dt

    def now(self) -> float:
        return time.monotonic() - self._start if self.realtime else self._time

    def camera(self) -> None:
        return None

    def close(self) -> None:
        self.stop()
