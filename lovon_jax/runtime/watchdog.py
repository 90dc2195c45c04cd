"""Safety between the L2MM and the robot: the watchdog and the command limiter.

- :class:`Watchdog`: the robot holds still (zero velocity) while frames or valid
  detections have stalled for longer than their timeouts, and the run ends once a
  stall lasts ``abort_after_s``. (Exceptions and Ctrl-C stop the robot in the
  loop's ``finally``.)
- :class:`CommandLimiter`: a command is clamped to the robot's command ranges
  (non-finite → zero, by :func:`lovon_jax.executor.clamp_command`), then
  rate-limited: each axis changes by at most ``max_accel x dt`` per step, except
  towards zero velocity, which is always allowed at once (stopping is never
  delayed).

Times are on the back-end's clock (simulated seconds on the sim).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from lovon_jax import executor


@dataclasses.dataclass(frozen=True)
class WatchdogConfig:
    """Stall limits, seconds.

    Attributes:
        frame_timeout_s: No new frame for this long: hold still.
        detection_timeout_s: No valid detection result (the detector raised NaNs
            or garbage) for this long: hold still.
        abort_after_s: A stall this long ends the run (failure).
    """

    frame_timeout_s: float = 0.5
    detection_timeout_s: float = 0.5
    abort_after_s: float = 5.0

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            if not getattr(self, field.name) > 0:
                raise ValueError(f"WatchdogConfig.{field.name} must be positive")


class Watchdog:
    """Tracks when the last frame and the last valid detection came."""

    def __init__(self, config: WatchdogConfig, now: float):
        self.config = config
        self.last_frame = now
        self.last_detection = now
        self.holds = 0  # steps held still

    def frame(self, now: float, arrived: bool) -> None:
        if arrived:
            self.last_frame = now

    def detection(self, now: float, valid: bool) -> None:
        if valid:
            self.last_detection = now

    def stalled(self, now: float) -> str | None:
        """Why the robot must hold still now (``"frames"``/``"detections"``, the
        longer stall first), or None."""
        stalls = [(now - self.last_frame, "frames", self.config.frame_timeout_s),
                  (now - self.last_detection, "detections", self.config.detection_timeout_s)]  # fmt: skip
        over = [(age, name) for age, name, limit in stalls if age > limit]
        return max(over)[1] if over else None

    def expired(self, now: float) -> bool:
        """A stall has lasted ``abort_after_s``: the run ends."""
        return now - min(self.last_frame, self.last_detection) > self.config.abort_after_s


class CommandLimiter:
    """Clamps and rate-limits commands (see the module notes).

    Attributes:
        low, high: [3] the robot's command ranges.
        max_accel: [3] m/s^2, m/s^2, rad/s^2.
        last: [3] the last command let through.
    """

    def __init__(self, low, high, max_accel=(1.0, 1.0, 2.0)):
        self.low = np.asarray(low, np.float32)
        self.high = np.asarray(high, np.float32)
        self.max_accel = np.asarray(max_accel, np.float32)
        if self.low.shape != (3,) or self.high.shape != (3,) or np.any(self.low > self.high):
            raise ValueError(f"command ranges must be 3 (low <= high) pairs, got {low}, {high}")
        if self.max_accel.shape != (3,) or np.any(self.max_accel <= 0):
            raise ValueError(f"max_accel must be 3 positive numbers, got {max_accel}")
        self.last = np.zeros(3, np.float32)

    def __call__(self, command, dt: float) -> np.ndarray:
        """The command to send now ([3] float32, in range, finite)."""
        clamped, _ = executor.clamp_command(np.asarray(command, np.float32), self.low, self.high)
        step = self.max_accel * np.float32(dt)
        limited = np.clip(clamped, self.last - step, self.last + step)
        # Towards zero (slowing down, stopping) is never limited.
        slowing = (np.abs(clamped) <= np.abs(self.last)) & (np.sign(clamped) * np.sign(self.last) >= 0)
        out = np.where(slowing, clamped, limited).astype(np.float32)
        self.last = out
        return out

    def stop(self) -> np.ndarray:
        self.last = np.zeros(3, np.float32)
        return self.last.copy()
