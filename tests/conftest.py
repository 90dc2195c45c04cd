"""Shared fixtures. JAX's persistent compilation cache is on for the whole suite (and
for the subprocesses tests start), so each jitted function compiles once per machine."""

from __future__ import annotations

import csv
import os
from pathlib import Path

CACHE_DIR = Path(__file__).resolve().parents[1] / ".jax_cache"
os.environ.setdefault("JAX_COMPILATION_CACHE_DIR", str(CACHE_DIR))
os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "0")
os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES", "0")
# Offscreen rendering without a display (before mujoco is first imported): see docs/locomotion.md.
if not os.environ.get("DISPLAY"):
    os.environ.setdefault("MUJOCO_GL", "egl")

import pytest  # noqa: E402


@pytest.fixture(scope="session")
def language_run(tmp_path_factory) -> Path:
    """A language stage trained with the ``test`` preset (shared by the suite)."""
    from lovon_jax.train.presets import language_preset
    from lovon_jax.train.pretrain import train_language

    out = tmp_path_factory.mktemp("language") / "run"
    train_language(language_preset("test"), out, progress=False)
    return out


@pytest.fixture(scope="session")
def reference_class_rows() -> list[dict[str, str]]:
    """The paper's per-class success thresholds (its code's table, copied from the design's
    public reference into ``tests/data``): rows of ``class, w_threshold, h_threshold``."""
    with open(Path(__file__).parent / "data" / "coco_success_thresholds.csv", newline="") as f:
        return list(csv.DictReader(f))
