"""`lovon train --preset test`: every stage end to end, tiny but real (PPO iterations run,
the navigation stage steps full physics, the held-out eval runs, the export loads back)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from lovon_jax import cli


@pytest.fixture(scope="module")
def pipeline_dir(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("pipeline") / "run"
    assert cli.main(["train", "--preset", "test", "--robot", "go2", "--out", str(out)]) == 0
    return out


def test_every_stage_ran(pipeline_dir: Path) -> None:
    for stage in ("data", "language", "locomotion", "navigation", "eval", "bundle"):
        assert (pipeline_dir / stage).is_dir(), stage
    locomotion = json.loads((pipeline_dir / "locomotion" / "summary.json").read_text())
    assert locomotion["finished"] and locomotion["env_steps"] > 0  # PPO really ran
    navigation = json.loads((pipeline_dir / "navigation" / "summary.json").read_text())
    nav_config = json.loads((pipeline_dir / "navigation" / "config.json").read_text())
    assert navigation["finished"] and nav_config["config"]["nav"]["kinematic"] is False
    for scenario in ("static", "moving"):
        results = json.loads((pipeline_dir / "eval" / scenario / "results.json").read_text())
        assert results["split"] == "heldout" and results["episodes"] == 2
        assert results["steps_per_episode"] == 50  # the test preset cuts episodes at 5 s
        assert 0.0 <= results["success_rate"] <= 1.0
    summary = json.loads((pipeline_dir / "summary.json").read_text())
    assert set(summary["stages"]) == {"data", "language", "locomotion", "navigation", "eval", "export"}
    assert "| static | 2 | 5 |" in (pipeline_dir / "summary.md").read_text()


def test_bundle_loads_back_with_the_fine_tuned_l2mm(pipeline_dir: Path) -> None:
    from lovon_jax.runtime.bundle import load_bundle

    bundle = load_bundle(pipeline_dir / "bundle")
    manifest = json.loads((pipeline_dir / "bundle" / "manifest.json").read_text())
    assert "navigation" in json.dumps(manifest)
    assert bundle is not None


def test_second_run_skips_every_stage(pipeline_dir: Path, capsys) -> None:
    assert cli.main(["train", "--preset", "test", "--robot", "go2", "--out", str(pipeline_dir)]) == 0
    err = capsys.readouterr().err
    for stage in ("data", "language", "locomotion", "navigation", "eval", "export"):
        assert f"[{stage}] done before, skipped" in err


def test_bad_pipeline_input(tmp_path: Path, capsys) -> None:
    assert cli.main(["train", "--preset", "test", "--robot", "go3", "--out", str(tmp_path)]) == 2
    assert "unknown robot" in capsys.readouterr().err
    assert cli.main(["train", "--preset", "test", "--robot", "go2"]) == 2
    assert "--out" in capsys.readouterr().err
    assert cli.main(["train", "--preset", "test", "--robot", "go2", "--out", str(tmp_path / "x"),
                     "--set", "eval.scenarios=static,flying"]) == 2  # fmt: skip
    assert "flying" in capsys.readouterr().err
    assert cli.main(["train", "--preset", "test", "--robot", "go2", "--out", str(tmp_path / "y"),
                     "--set", "bundle_weights=int8"]) == 2  # fmt: skip
    assert "bundle_weights" in capsys.readouterr().err
    assert cli.main(["train", "--preset", "test", "--robot", "go2", "--out", str(tmp_path / "z"),
                     "--set", "eval.max_episode_s=0"]) == 2  # fmt: skip
    assert "max_episode_s must be positive" in capsys.readouterr().err


def test_a_stage_cut_by_the_time_limit_is_not_done(tmp_path: Path) -> None:
    from lovon_jax.train.pipeline import _done

    (tmp_path / "summary.json").write_text(json.dumps({"finished": False, "env_steps": 16}))
    assert not _done(tmp_path)
    (tmp_path / "summary.json").write_text(json.dumps({"finished": True}))
    assert _done(tmp_path)


def test_max_minutes_cuts_the_eval_and_the_next_run_goes_on(pipeline_dir: Path, tmp_path: Path, capsys) -> None:
    import shutil

    run = tmp_path / "run"
    shutil.copytree(pipeline_dir, run)
    shutil.rmtree(run / "eval" / "moving")
    (run / "eval" / "summary.json").unlink()
    (run / "summary.json").unlink()
    command = ["train", "--preset", "test", "--robot", "go2", "--out", str(run)]
    assert cli.main(command + ["--max-minutes", "0"]) == 0
    assert "[eval] cut by the time limit" in capsys.readouterr().err
    assert not (run / "eval" / "moving").exists() and not (run / "summary.json").exists()
    assert cli.main(command) == 0  # no limit: the missing scenario runs, the rest is skipped
    assert (run / "eval" / "moving" / "results.json").exists()
    assert json.loads((run / "summary.json").read_text())["finished"] is True
