"""``lovon eval locomotion``: finding the policy, the batched MJX episodes, the metrics,
the files written and the errors for bad input.

A randomly initialised Go2 policy stands in for a trained one (the figures are
computed for real; the tests check structure, finiteness and ranges). The eval's
rollout is compiled once for the module (4 episodes of 1 s); the CLI test runs the
same shapes, so it loads that compile from the JAX cache.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

# Import the eval first: on a display-less machine it selects MuJoCo's EGL back-end
# (for the video) before anything else imports mujoco.
from lovon_jax.eval import locomotion as ev  # isort: skip

import cv2
import numpy as np
import pytest
from locomotion_helpers import save_random_policy
from lovon_jax.envs.locomotion import EnvConfig
from lovon_jax.train.presets import LocomotionConfig

from lovon_jax import config as config_lib
from lovon_jax import robots
from lovon_jax.cli import main
from lovon_jax.runtime.locomotion_policy import PolicyFileError

TINY = ev.LocomotionEvalConfig(
    episodes=4,
    seconds=1.0,
    settle_s=0.2,
    video_seconds=0.4,
    video_width=160,
    video_height=96,
    fast_compile=True,
    sweep_seconds=2.5,
)
TINY_FLAGS = ["--episodes", "4", "--seconds", "1", "--set", "settle_s=0.2",
              "--set", "fast_compile=true", "--set", "sweep_seconds=2.5"]  # fmt: skip


def make_run(
    directory: Path, robot: str = "go2", policy_robot: str | None = None
) -> Path:
    """A locomotion run directory as ``lovon train locomotion`` leaves it."""
    directory.mkdir(parents=True)
    record = {
        "stage": "locomotion",
        "robot": robot,
        "config": config_lib.to_dict(LocomotionConfig()),
    }
    (directory / "config.json").write_text(json.dumps(record))
    save_random_policy(directory / "policy", policy_robot or robot, gain=0.5)
    return directory


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    return make_run(tmp_path_factory.mktemp("locomotion") / "run")


@pytest.fixture(scope="module")
def results(run_dir) -> dict:
    return ev.evaluate_locomotion(run_dir, config=TINY)


def test_the_report_files_are_written(results, run_dir) -> None:
    out = run_dir / "report"
    assert results["out"] == str(out)
    stored = json.loads((out / ev.EVAL_FILE).read_text())
    assert stored["robot"] == "go2" and stored["episodes"] == 4
    assert stored["metrics"] == results["metrics"]
    report = (out / ev.REPORT_FILE).read_text()
    assert "linear-velocity error" in report and ev.PLOT_FILE in report
    assert len(stored["sweep"]) == len(ev.SWEEP_COMMANDS) and "Plain MuJoCo" in report
    assert report.count("| +0.00, +0.00, +0.20 |") == 1  # the slow turn's row
    assert (out / ev.PLOT_FILE).stat().st_size > 10_000
    assert results["video"] == ev.VIDEO_FILE, results.get("video_error")
    capture = cv2.VideoCapture(str(out / ev.VIDEO_FILE))
    frames = 0
    while True:
        ok, frame = capture.read()
        if not ok:
            break
        assert frame.shape == (96, 160, 3)
        frames += 1
    capture.release()
    assert frames == results["video_frames"] == 10  # 0.4 s at 25 fps


def test_the_metrics_are_finite_and_in_range(results) -> None:
    m = results["metrics"]
    for key in (
        "lin_vel_error_m_s",
        "vx_error_m_s",
        "vy_error_m_s",
        "yaw_rate_error_rad_s",
    ):
        assert m[key] is not None and 0.0 <= m[key] < 5.0, (key, m[key])
    assert m["lin_vel_error_m_s"] <= m["vx_error_m_s"] + m["vy_error_m_s"] + 1e-9
    assert 0.0 <= m["fall_rate"] <= 1.0 and m["nonfinite_rate"] == 0.0
    assert m["energy_per_m_J"] > 0.0 and math.isfinite(m["energy_per_m_J"])
    assert m["cost_of_transport"] > 0.0
    assert 0 < m["tracked_steps"] <= 4 * 40  # steps after the 0.2 s settle
    assert results["pushes"] and results["push_max_speed"] > 0.0
    assert results["env"]["episode_length_s"] == 1.0
    assert results["targets"]["lin_vel_error_m_s"] == 0.10
    assert len(results["falls"]) == round(m["fall_rate"] * results["episodes"])


def _trajectory() -> dict:
    """2 episodes x 4 steps of dt 0.5 s: episode 1 falls at its third step."""
    t, n = 4, 2
    command = np.tile(np.array([[1.0, 0.0, 0.5], [0.0, 0.0, 0.0]]), (t, 1, 1))
    lin_vel = np.zeros((t, n, 2))
    lin_vel[:, 0] = [0.8, 0.0]  # 0.2 m/s short of the command
    lin_vel[:, 1] = [0.0, 0.3]
    yaw = np.array([[0.4, 0.1]] * t)
    xy = np.zeros((t, n, 2))
    xy[:, 0, 0] = 0.4 * np.arange(1, t + 1)  # 0.4 m per step
    xy[:, 1, 1] = 0.1 * np.arange(1, t + 1)
    terminated = np.zeros((t, n), bool)
    terminated[2:, 1] = True  # stays terminated without a reset
    return {
        "command": command,
        "lin_vel_xy": lin_vel,
        "yaw_rate": yaw,
        "power": np.full((t, n), 10.0),  # W
        "xy": xy,
        "xy0": np.zeros((n, 2)),
        "friction_scale": np.array([1.0, 0.6]),
        "added_base_mass_kg": np.array([0.0, 2.5]),
        "terminated": terminated,
        "fall": terminated.copy(),
    }


def test_tracking_metrics_by_hand() -> None:
    m = ev.tracking_metrics(_trajectory(), dt=0.5, settle_steps=1, mass=10.0)
    # tracked: episode 0 steps 1-3 (error 0.2), episode 1 step 1 (error 0.3)
    assert m["tracked_steps"] == 4
    assert m["lin_vel_error_m_s"] == pytest.approx((3 * 0.2 + 0.3) / 4)
    assert m["yaw_rate_error_rad_s"] == pytest.approx((3 * 0.1 + 0.1) / 4)
    assert m["fall_rate"] == 0.5 and m["nonfinite_rate"] == 0.0
    # alive steps: 4 (episode 0, 1.6 m) + 2 (episode 1, 0.2 m); 10 W x 0.5 s each
    assert m["per_episode"]["distance_m"].tolist() == pytest.approx([1.6, 0.2])
    assert m["energy_per_m_J"] == pytest.approx(6 * 5.0 / 1.8)
    assert m["cost_of_transport"] == pytest.approx(m["energy_per_m_J"] / (9.81 * 10.0))
    assert m["per_episode"]["achieved"][0].tolist() == pytest.approx([0.8, 0.0, 0.4])
    assert m["per_episode"]["lin_error"].tolist() == pytest.approx([0.2, 0.3])
    assert m["per_episode"]["fell"].tolist() == [False, True]
    assert np.isnan(m["per_episode"]["fall_s"][0]) and m["per_episode"]["fall_s"][1] == 1.5
    assert ev.fall_records(m["per_episode"]) == [{"episode": 1, "command": [0.0, 0.0, 0.0], "at_s": 1.5,
                                                  "friction_scale": 0.6, "added_base_mass_kg": 2.5}]  # fmt: skip
    assert m["standing_episodes"] == 1


def test_falls_by_condition_splits_the_episodes_in_thirds() -> None:
    per_episode = {"fell": np.array([False, False, True, False, True, True]),
                   "added_base_mass_kg": np.array([5.0, 4.0, 3.0, 2.0, 1.0, 0.0]),
                   "friction_scale": np.full(6, 1.0)}  # fmt: skip
    split = ev.falls_by_condition(per_episode)
    assert [t["fall_rate"] for t in split["added_base_mass_kg"]] == [1.0, 0.5, 0.0]
    assert split["added_base_mass_kg"][0] == {"from": 0.0, "to": 1.0, "episodes": 2, "fall_rate": 1.0}
    assert sum(t["episodes"] for t in split["friction_scale"]) == 6


def test_find_policy_accepts_runs_pipelines_and_policy_dirs(run_dir, tmp_path) -> None:
    source = ev.find_policy(run_dir)
    assert source.robot == "go2" and source.policy_dir == run_dir / "policy"
    assert source.default_out == run_dir / "report"
    assert source.env == LocomotionConfig().env
    assert ev.find_policy(run_dir / "policy").policy_dir == run_dir / "policy"
    pipeline = tmp_path / "pipeline"
    make_run(pipeline / "locomotion")
    assert ev.find_policy(pipeline).default_out == pipeline / "locomotion" / "report"
    bare = save_random_policy(tmp_path / "bare", "b2")
    source = ev.find_policy(bare, robot="b2")
    assert (source.robot, source.default_out) == ("b2", bare / "report")


def test_find_policy_errors(run_dir, tmp_path) -> None:
    with pytest.raises(FileNotFoundError, match="no such directory"):
        ev.find_policy(tmp_path / "missing")
    with pytest.raises(FileNotFoundError, match="neither a locomotion run"):
        ev.find_policy(tmp_path)
    unfinished = tmp_path / "unfinished"
    unfinished.mkdir()
    (unfinished / "config.json").write_text(json.dumps({"stage": "locomotion"}))
    with pytest.raises(FileNotFoundError, match="has not finished"):
        ev.find_policy(unfinished)
    with pytest.raises(PolicyFileError, match="not 'b2'"):
        ev.find_policy(run_dir, robot="b2")
    with pytest.raises(PolicyFileError, match="trains 'go2'"):
        ev.find_policy(make_run(tmp_path / "mixed", "go2", policy_robot="h1_2"))
    with pytest.raises(robots.UnknownRobotError):
        ev.find_policy(None, robot="go3")
    with pytest.raises(ValueError, match="--robot"):
        ev.find_policy(None)
    if not (robots.robot_dir("go2") / "policy" / "policy.json").is_file():
        with pytest.raises(FileNotFoundError, match="no shipped policy"):
            ev.find_policy(None, robot="go2")
    else:
        assert ev.find_policy(None, robot="go2").robot == "go2"


def test_eval_config_checks() -> None:
    with pytest.raises(ValueError, match="episodes"):
        ev.LocomotionEvalConfig(episodes=0).check()
    with pytest.raises(ValueError, match="settle_s"):
        ev.LocomotionEvalConfig(seconds=0.5).check()
    with pytest.raises(ValueError, match="video"):
        ev.LocomotionEvalConfig(video_fps=0).check()
    with pytest.raises(ValueError, match="sweep_seconds"):
        ev.LocomotionEvalConfig(sweep_seconds=1.0).check()


def test_the_sweep_tells_a_policy_that_turns_from_one_that_stands(tmp_path) -> None:
    """On plain MuJoCo the shipped Go2 turns on the spot at the search's rate and below;
    a policy whose actions are all zero holds its joints at the home pose and does not
    turn (for 2.5 s: without balance it sinks after about 3). Commands are clamped to the
    robot's ranges (the Go2's wz to 1 rad/s)."""
    commands = [(0.0, 0.0, 0.3), (0.0, 0.0, -0.2), (0.0, 0.0, 5.0)]
    shipped = ev.command_sweep(Path(robots.robot_dir("go2")) / "policy", commands, seconds=4.0)
    assert [row["command"] for row in shipped] == [[0.0, 0.0, 0.3], [0.0, 0.0, -0.2], [0.0, 0.0, 1.0]]
    for row in shipped[:2]:
        assert abs(row["achieved"][2] - row["command"][2]) <= 0.075 and not row["fell"], row
    standing = save_random_policy(tmp_path / "standing", "go2", gain=0.0)
    for row in ev.command_sweep(standing, commands[:2], seconds=2.5, settle_s=0.5):
        assert abs(row["achieved"][2]) <= 0.05 and not row["fell"], row


def test_the_eval_draws_the_default_command_mix_whatever_the_training_drew() -> None:
    trained = EnvConfig(zero_command_prob=0.3, turn_in_place_prob=0.4, fast_command_prob=0.5,
                        push_max_speed=0.75)  # fmt: skip
    env = ev.eval_env_config(trained, ev.LocomotionEvalConfig(seconds=8.0))
    assert (env.zero_command_prob, env.turn_in_place_prob, env.fast_command_prob) == (0.1, 0.2, 0.0)
    assert (env.episode_length_s, env.command_resample_s, env.push_max_speed) == (8.0, 8.0, 0.75)


def test_cli_eval_locomotion(run_dir, tmp_path, capsys) -> None:
    out = tmp_path / "report"
    argv = ["eval", "locomotion", str(run_dir), *TINY_FLAGS, "--out", str(out)]
    assert main([*argv, "--seed", "1", "--set", "video_seconds=0"]) == 0
    assert "# Locomotion eval: go2" in capsys.readouterr().out
    stored = json.loads((out / ev.EVAL_FILE).read_text())
    assert stored["seed"] == 1 and stored["video"] is None
    assert not (out / ev.VIDEO_FILE).exists()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        ([], "give a locomotion RUN"),
        (["--robot", "go3"], "unknown robot"),
        (["{run}", "--robot", "b2"], "not 'b2'"),
        (["{run}", "--episodes", "0"], "episodes"),
        (["{run}", "--seconds", "1.01", "--set", "settle_s=0"], "whole number"),
        (["{run}", "--set", "nope=1"], "no field 'nope'"),
        (["{missing}"], "no such directory"),
        (["{corrupt}"], "checksum"),
    ],
)
def test_cli_bad_input_exits_2(args, message, run_dir, tmp_path, capsys) -> None:
    corrupt = save_random_policy(tmp_path / "corrupt", "go2")
    (corrupt / "policy.safetensors").write_bytes(b"not a safetensors file")
    paths = {"run": run_dir, "missing": tmp_path / "missing", "corrupt": corrupt}
    argv = ["eval", "locomotion", *(a.format(**paths) for a in args)]
    assert main(argv) == 2
    assert message in capsys.readouterr().err


def test_the_report_lists_the_falls_with_their_commands_and_conditions(results) -> None:
    from lovon_jax.eval.locomotion_report import markdown_report

    fall = {"episode": 3, "command": [0.5, -0.2, 1.0], "at_s": 5.02, "friction_scale": 0.55,
            "added_base_mass_kg": 2.7}  # fmt: skip
    text = markdown_report({**results, "falls": [fall]})
    assert "Falls (1):" in text and "| 3 | 0.50 | -0.20 | 1.00 | 5.02 | 0.55 | 2.7 |" in text
    assert "| payload (kg) | " in text and "| friction scale | " in text  # the rates by thirds
    assert "Falls" not in markdown_report({**results, "falls": []})


def test_a_bare_policy_is_evaluated_with_the_observations_it_was_trained_on(tmp_path: Path) -> None:
    from lovon_jax.envs.locomotion import make_env
    from lovon_jax.runtime.locomotion_policy import load_policy

    seeing = save_random_policy(tmp_path / "sees", "go2", lin_vel=True)
    blind = save_random_policy(tmp_path / "blind", "go2")
    assert ev.find_policy(seeing).env.policy_lin_vel
    assert not ev.find_policy(blind).env.policy_lin_vel
    assert ev.find_policy(None, robot="go2").env.policy_lin_vel  # the shipped Go2 (2026-12-24)
    with pytest.raises(PolicyFileError, match="evaluate it with its run's config"):
        ev._check_policy_env(load_policy(seeing), make_env("go2", EnvConfig()))
