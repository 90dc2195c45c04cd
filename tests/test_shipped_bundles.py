"""The bundles shipped in bundles/ load (checksums, versions, shapes) and drive their robot."""

from __future__ import annotations

from pathlib import Path

import pytest

from lovon_jax.runtime.bundle import load_bundle

BUNDLES = Path(__file__).resolve().parent.parent / "bundles"


@pytest.mark.parametrize(("name", "robot"), [("go2-cpu", "go2"), ("h1_2-cpu", "h1_2")])
def test_shipped_bundle_loads(name: str, robot: str) -> None:
    bundle = load_bundle(BUNDLES / name)
    assert bundle.robot == robot
    assert bundle.robot_spec is not None and bundle.robot_spec["name"] == robot
