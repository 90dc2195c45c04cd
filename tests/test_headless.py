"""The headless GL choice: a back-end only where its library is installed."""

from __future__ import annotations

import sys

import pytest

from lovon_jax.runtime import headless


@pytest.fixture
def display_less(monkeypatch: pytest.MonkeyPatch) -> pytest.MonkeyPatch:
    for name in ("DISPLAY", "WAYLAND_DISPLAY", "MUJOCO_GL"):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.delitem(sys.modules, "mujoco", raising=False)
    monkeypatch.setattr(sys, "platform", "linux")
    return monkeypatch


@pytest.mark.parametrize(
    ("installed", "expected"),
    [({"EGL", "OSMesa"}, "egl"), ({"OSMesa"}, "osmesa"), (set(), None)],
)
def test_first_installed_backend_is_chosen(display_less, installed, expected) -> None:
    display_less.setattr(
        headless.ctypes.util, "find_library", lambda name: name if name in installed else None
    )
    assert headless.default_headless_gl() == expected


def test_a_set_value_is_kept(display_less) -> None:
    display_less.setenv("MUJOCO_GL", "osmesa")
    display_less.setattr(headless.ctypes.util, "find_library", lambda name: name)
    assert headless.default_headless_gl() == "osmesa"
