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


# The slowest modules, slowest first (their set-ups compile MJX and the L2MM). pyproject runs
# the suite on two workers, one module per worker at a time (`-n 2 --dist loadfile`); starting
# these first keeps one long module from running alone at the end.
SLOW_MODULES = (
    "test_pipeline.py", "test_pretrain.py", "test_finetune.py", "test_locomotion_train.py",
    "test_eval_navigation.py", "test_navigation_env.py", "test_locomotion_env.py", "test_cli.py",
    "test_ppo.py", "test_distributed.py", "test_onnx.py", "test_export.py",
    "test_eval_locomotion.py", "test_mujoco_robot.py",
)  # fmt: skip


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    rank = {name: i for i, name in enumerate(SLOW_MODULES)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))  # stable: file order kept within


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
