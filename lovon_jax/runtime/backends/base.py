"""The back-end and camera interfaces, and the factory behind ``--backend``."""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

BACKENDS = ("sim", "unitree", "ros2", "log")


class BackendUnavailable(ValueError):
    """A back-end's library is not installed or its robot cannot be reached."""


class Camera(Protocol):
    """A source of RGB frames."""

    def read(self) -> np.ndarray | None:
        """The next frame ([H, W, 3] uint8 RGB), or None when none is available."""
        ...

    def close(self) -> None: ...


class Backend(Protocol):
    """Where velocity commands go (see the package notes)."""

    name: str

    def send(self, command: np.ndarray) -> None:
        """Commands (vx m/s, vy m/s, wz rad/s): already clamped and finite."""
        ...

    def stop(self) -> None:
        """Zero velocity, now."""
        ...

    def wait(self, dt: float) -> None:
        """Lets one control period of ``dt`` seconds pass."""
        ...

    def now(self) -> float:
        """Seconds on the back-end's clock."""
        ...

    def camera(self) -> Camera | None:
        """The robot's own camera, or None."""
        ...

    def close(self) -> None:
        """Stops the robot and frees the back-end."""
        ...


def make_backend(name: str, robot: str, **options: Any) -> Backend:
    """The back-end called ``name`` for ``robot``.

    Args:
        name: One of BACKENDS.
        robot: The robot's name.
        **options: The back-end's own keyword arguments (e.g. ``topic`` for ros2,
            ``network_interface`` for unitree, ``policy`` and ``scene`` for sim,
            ``realtime`` for log).

    Raises:
        ValueError: An unknown back-end; BackendUnavailable: its library is missing.
    """
    if name == "log":
        from lovon_jax.runtime.backends.log import LogBackend

        return LogBackend(**options)
    if name == "ros2":
        from lovon_jax.runtime.backends.ros2 import Ros2Backend

        return Ros2Backend(**options)
    if name == "unitree":
        from lovon_jax.runtime.backends.unitree import UnitreeBackend

        return UnitreeBackend(robot, **options)
    if name == "sim":
        from lovon_jax.runtime.backends.sim import SimBackend

        return SimBackend(robot, **options)
    raise ValueError(f"unknown back-end {name!r}; choose one of {', '.join(BACKENDS)}")
