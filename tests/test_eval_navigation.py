"""lovon eval navigation: results.json with DESIGN.md's keys, report, plots, video;
the L2MM in the loop; bad input; the metrics against hand-worked values."""

from __future__ import annotations

import json

import jax.numpy as jnp
import numpy as np
import pytest
from lovon_jax.envs import navigation as nav
from lovon_jax.eval import metrics
from lovon_jax.eval.navigation import (
    NavEvalConfig,
    PolicyChoice,
    evaluate_navigation,
    run_episodes,
)

from lovon_jax import cli

DESIGN_KEYS = {"policy", "robot", "split", "scenario", "episodes", "success_rate", "success_ci95", "spl",
               "time_to_reach_s", "n_searches", "search_time_s", "collisions_per_episode", "falls_per_episode"}  # fmt: skip
SHORT_VIDEO = NavEvalConfig(video_seconds=1.5)


def test_wilson_interval_and_spl_match_hand_worked_values() -> None:
    lo, hi = metrics.wilson_interval(95, 100)
    assert lo == pytest.approx(0.8883, abs=1e-3) and hi == pytest.approx(0.9785, abs=1e-3)
    assert metrics.wilson_interval(0, 10)[0] == 0.0 and metrics.wilson_interval(10, 10)[1] == pytest.approx(1.0)
    # success 1 with a path twice the shortest: 0.5; a failure counts 0; a shorter path caps at 1
    assert metrics.spl(np.array([1, 0, 1]), np.array([2.0, 3.0, 4.0]), np.array([4.0, 1.0, 3.0])) == pytest.approx(0.5)
    tracking = metrics.tracking_protocol(np.array([500, 250, 600]), 500)
    assert tracking["episode_length"] == pytest.approx(1250 / 3) and tracking["success_rate"] == pytest.approx(2 / 3)
    with pytest.raises(ValueError):
        metrics.wilson_interval(0, 0)


def test_rules_on_static_heldout_scenes_write_every_output(tmp_path) -> None:
    out = tmp_path / "static"
    results = evaluate_navigation("rules", "go2", "heldout", "static", 6, True, 0, out, config=SHORT_VIDEO)
    stored = json.loads((out / "results.json").read_text())
    assert DESIGN_KEYS <= set(stored) and stored["episodes"] == 6
    assert stored["policy"] == "rules" and stored["scenario"] == "static"
    lo, hi = stored["success_ci95"]
    assert 0.0 <= lo <= stored["success_rate"] <= hi <= 1.0
    assert stored["success_rate"] >= 0.5  # the rule teacher finds most targets
    assert 0.0 < stored["spl"] <= stored["success_rate"]
    assert stored["n_searches"] >= 1.0 and stored["time_to_reach_s"] > 0
    assert "tracking" not in stored
    report = (out / "report.md").read_text()
    assert "success rate" in report and "SPL" in report
    assert (out / "trajectories.png").stat().st_size > 0 and (out / "success_vs_distance.png").stat().st_size > 0
    if stored["video"]:
        assert (out / "video_static.mp4").stat().st_size > 0 and stored["video_frames"] > 0
    else:  # no OpenGL on this machine: the reason is recorded
        assert stored["video_error"]
    assert results["success_rate"] == stored["success_rate"]


def test_moving_reports_the_tracking_protocol(tmp_path) -> None:
    results = evaluate_navigation("rules", "go2", "heldout", "moving", 2, True, 1, tmp_path,
                                  config=NavEvalConfig(video=False))  # fmt: skip
    tracking = results["tracking"]
    assert tracking["episode_steps"] == 500 and 0 <= tracking["episode_length"] <= 500
    assert 0.0 <= tracking["success_rate"] <= 1.0


def test_the_pretrained_l2mm_runs_in_the_loop(tmp_path, language_run) -> None:
    results = evaluate_navigation(str(language_run), "go2", "heldout", "static", 2, True, 0, tmp_path,
                                  config=NavEvalConfig(video=False))  # fmt: skip
    assert results["policy"] == str(language_run) and 0.0 <= results["ioe_accuracy"] <= 1.0
    assert DESIGN_KEYS <= set(json.loads((tmp_path / "results.json").read_text()))


def test_a_bundle_evaluates_as_the_run_it_was_exported_from(tmp_path, language_run) -> None:
    """--policy BUNDLE: the bundle's L2MM, IOE and vocabulary give the run's own results,
    and its locomotion policy is the physics default when it drives the robot."""
    from lovon_jax.eval.navigation import _bundle_policy_for
    from lovon_jax.export import export_run
    from runtime_helpers import write_policy

    policy = write_policy(tmp_path / "policy", "go2", stand=False)
    bundle = tmp_path / "bundle"
    export_run(language_run, bundle, robot="go2", policy=policy)
    runs = [evaluate_navigation(str(p), "go2", "heldout", "moving", 2, True, 0, tmp_path / p.name,
                                config=NavEvalConfig(video=False)) for p in (language_run, bundle)]  # fmt: skip
    drop = ("policy", "nav_steps_per_s")
    assert [{k: v for k, v in r.items() if k not in drop} for r in runs][0] == \
        {k: v for k, v in runs[1].items() if k not in drop}  # fmt: skip
    choice = PolicyChoice(str(bundle))
    assert choice.bundle_locomotion == bundle / "locomotion"
    assert _bundle_policy_for(choice.bundle_locomotion, "go2") == bundle / "locomotion"
    assert _bundle_policy_for(choice.bundle_locomotion, "h1_2") is None  # then the robot's shipped one
    assert PolicyChoice(str(language_run)).bundle_locomotion is None


class _BadPolicy(PolicyChoice):
    def policy(self):
        def policy(obs):
            out = nav.rules_policy(obs)
            return out._replace(mission_state=jnp.full_like(out.mission_state, 7))

        return policy


def test_states_outside_the_enums_are_an_error() -> None:
    with pytest.raises(ValueError, match="outside the state enums"):
        run_episodes(_BadPolicy("rules"), "go2", "heldout", "static", 1, True, 0, config=NavEvalConfig(video=False))


@pytest.mark.parametrize(("flag", "value", "message"), [
    ("--scenario", "dancing", "unknown scenario"), ("--robot", "spot", "unknown robot"),
    ("--split", "test", "unknown split"), ("--policy", "/nonexistent/run", "language RUN"),
])  # fmt: skip
def test_the_cli_rejects_bad_input_with_exit_2(tmp_path, capsys, flag, value, message) -> None:
    argv = {"--policy": "rules", "--scenario": "static", "--robot": "go2", "--split": "heldout"}
    argv[flag] = value
    args = ["eval", "navigation", "--episodes", "1", "--kinematic", "--out", str(tmp_path)]
    for key, item in argv.items():
        args += [key, item]
    assert cli.main(args) == 2
    assert message in capsys.readouterr().err


def test_the_cli_runs_an_evaluation(tmp_path, capsys) -> None:
    code = cli.main(["eval", "navigation", "--policy", "rules", "--robot", "go2", "--split", "train",
                     "--episodes", "2", "--scenario", "pushed", "--kinematic", "--seed", "3", "--out", str(tmp_path)])  # fmt: skip
    assert code == 0
    stored = json.loads((tmp_path / "results.json").read_text())
    assert stored["split"] == "train" and stored["scenario"] == "pushed" and stored["seed"] == 3
    assert "success rate" in capsys.readouterr().out
