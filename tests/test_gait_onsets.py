"""benchmarks/gait_onsets.py: when each gait came, from a run's metrics.jsonl."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

_PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "gait_onsets.py"
_SPEC = importlib.util.spec_from_file_location("gait_onsets", _PATH)
gait_onsets = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(gait_onsets)


def _call(step, time_s, forward, backwards):
    row = {"call": step, "step": step, "time_s": time_s}
    row.update({f"track/{k}": 0.6 for k in gait_onsets.TRACKED_COMMANDS})
    row.update({"track/forward": forward, "track/backwards": backwards})
    return row


def test_onsets_are_the_first_call_under_the_threshold_in_steps_and_run_seconds(tmp_path):
    m = 1_000_000
    rows = [_call(100 * m, 80.0, 0.6, 0.6), _call(200 * m, 3.0, 0.25, 0.6), _call(300 * m, 3.0, 0.35, 0.2)]
    found = gait_onsets.onsets(rows, 0.3)
    assert found["forward"] == (200 * m, 83.0)  # the first call's time (the compile) counts
    assert found["backwards"] == (300 * m, 86.0)
    assert found["fast"] is None
    (tmp_path / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    table = gait_onsets.table([tmp_path], 0.3)
    assert "200M steps, 83 s / 0.350" in table and "never / 0.600" in table


def test_a_run_without_the_tracking_metrics_is_refused(tmp_path):
    (tmp_path / "metrics.jsonl").write_text(json.dumps({"call": 0, "step": 1, "time_s": 1.0}) + "\n")
    with pytest.raises(SystemExit, match="no track/"):
        gait_onsets.read_calls(tmp_path)
    with pytest.raises(SystemExit, match="no metrics.jsonl"):
        gait_onsets.read_calls(tmp_path / "missing")
