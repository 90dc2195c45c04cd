"""The bundles shipped in bundles/ load (checksums, versions, shapes) and drive their robot."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from lovon_jax.runtime.bundle import load_bundle

BUNDLES = Path(__file__).resolve().parent.parent / "bundles"


@pytest.mark.parametrize(("name", "robot", "d_model", "weights"),
                         [("go2-cpu", "go2", 64, "float32"), ("h1_2-cpu", "h1_2", 64, "float32"),
                          ("b2-cpu", "b2", 64, "float32"), ("go2-gpu", "go2", 256, "float16")])  # fmt: skip
def test_shipped_bundle_loads(name: str, robot: str, d_model: int, weights: str) -> None:
    bundle = load_bundle(BUNDLES / name)
    assert bundle.robot == robot
    assert bundle.robot_spec is not None and bundle.robot_spec["name"] == robot
    manifest = json.loads((BUNDLES / name / "manifest.json").read_text())
    assert manifest["models"]["l2mm"]["d_model"] == d_model  # the preset bundles/README.md names
    assert manifest.get("weights", "float32") == weights  # older exports name none
