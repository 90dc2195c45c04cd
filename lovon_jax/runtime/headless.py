"""The OpenGL back-end of MuJoCo's offscreen renderer on a machine without a display.

MuJoCo picks its GL back-end from ``MUJOCO_GL`` once, when ``mujoco`` is first
imported (GLFW by default, which needs a display). Call ``default_headless_gl``
before anything imports mujoco; see docs/locomotion.md for the back-ends that work.
This module imports neither mujoco nor jax.
"""

from __future__ import annotations

import os
import sys


def default_headless_gl() -> str | None:
    """Sets MUJOCO_GL=egl on a display-less Linux, unless set or mujoco is imported.

    Returns:
        The MUJOCO_GL value in force (None: MuJoCo's default, GLFW).
    """
    headless = not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    if sys.platform.startswith("linux") and headless and "mujoco" not in sys.modules:
        os.environ.setdefault("MUJOCO_GL", "egl")
    return os.environ.get("MUJOCO_GL")
