"""Robot back-ends: where the loop's velocity commands go, and where frames come from.

Every back-end has the same small interface (:class:`Backend`): ``send`` a
clamped (vx, vy, wz), ``stop`` (zero velocity, at once), ``wait`` one control
period (the sim steps its physics; a real robot's back-end sleeps), ``now`` (the
clock the watchdog reads: simulated or monotonic seconds), ``camera`` (its own
camera, or None) and ``close``. Back-ends:

- ``log``: prints the commands (dry runs, recorded videos);
- ``ros2``: ``geometry_msgs/Twist`` on a ``cmd_vel`` topic through rclpy;
- ``unitree``: unitree_sdk2py, ``SportClient.Move`` (Go2, B2) or
  ``LocoClient.Move`` (H1-2), frames from the SDK's video client;
- ``sim``: the robot on plain MuJoCo (CPU) walked by the bundle's locomotion
  policy, its front camera rendered offscreen.

Neither rclpy nor unitree_sdk2py installs on the development machines; their
adapters import them lazily and raise :class:`BackendUnavailable` (a
ValueError: bad input, exit 2) with what to install.
"""

from lovon_jax.runtime.backends.base import (
    Backend,
    BackendUnavailable,
    Camera,
    make_backend,
)
from lovon_jax.runtime.backends.cameras import FrameSource, open_camera
from lovon_jax.runtime.backends.log import LogBackend

__all__ = [
    "Backend",
    "BackendUnavailable",
    "Camera",
    "FrameSource",
    "LogBackend",
    "make_backend",
    "open_camera",
]
