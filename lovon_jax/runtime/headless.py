"""The OpenGL back-end of MuJoCo's offscreen renderer on a machine without a display.

MuJoCo picks its GL back-end from ``MUJOCO_GL`` once, when ``mujoco`` is first
imported (GLFW by default, which needs a display). Call ``default_headless_gl``
before anything imports mujoco; see docs/locomotion.md for the back-ends that work.
This module imports neither mujoco nor jax.
"""

from __future__ import annotations

import ctypes.util
import os
import sys

# Back-end -> the system library it loads; the first one installed is chosen.
HEADLESS_BACKENDS = (("egl", "EGL"), ("osmesa", "OSMesa"))


def default_headless_gl() -> str | None:
    """Sets MUJOCO_GL on a display-less Linux to the first headless back-end whose
    library is installed (EGL, then OSMesa), unless set or mujoco is imported.

    With neither library MUJOCO_GL stays unset: importing mujoco then still works
    (simulation and training need no GL), only rendering fails. MuJoCo with
    MUJOCO_GL=egl but no libEGL fails at import, which would stop even training.

    Returns:
        The MUJOCO_GL value in force (None: MuJoCo's default, GLFW).
    """
    headless = not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    if sys.platform.startswith("linux") and headless and "mujoco" not in sys.modules:
        for backend, library in HEADLESS_BACKENDS:
            if "MUJOCO_GL" not in os.environ and ctypes.util.find_library(library):
                os.environ["MUJOCO_GL"] = backend
    return os.environ.get("MUJOCO_GL")
