"""The perception-to-command loop (``lovon run``): the log back-end on a real video
file, the sim back-end (MuJoCo on the CPU) through the CLI in a fresh process, and
the bad inputs.

The claims: frames from a video file go through the real blur gate, colour
detector, smoother, IOE, L2MM and executor, and every command sent is within the
robot's limits (also when the L2MM's motion is scaled far beyond them); a stalled
camera and NaN detections make the robot hold still and then end the run (exit 1);
an exception and Ctrl-C stop the robot; an empty or nonsense task, a corrupted
bundle and bad flags exit 2 before anything moves; the sim run writes DESIGN.md's
summary.json and a video.
"""

from __future__ import annotations

import io
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from lovon_jax import robots
from lovon_jax.cli import main
from lovon_jax.perception import detectors
from lovon_jax.planner import RulePlanner
from lovon_jax.runtime import bundle as bundle_lib
from lovon_jax.runtime.backends import FrameSource, LogBackend
from lovon_jax.runtime.loop import LoopConfig, TaskLoop
from lovon_jax.runtime.watchdog import CommandLimiter, Watchdog, WatchdogConfig

SPEC = robots.load_spec("go2")
TASK = "go to the chair at 0.5 m/s, then find the person"
SUMMARY_KEYS = {"task", "robot", "backend", "success", "steps", "subgoals"}
SUBGOAL_KEYS = {"instruction", "object", "success", "steps", "time_s"}


SHIPPED_GO2 = Path(__file__).resolve().parent.parent / "bundles" / "go2-cpu"


@pytest.fixture(scope="module")
def bundle(tmp_path_factory) -> Path:
    """A copy of the shipped Go2 bundle: a trained L2MM, whose run through the video is
    LOVON's (a few seconds of the test preset's training would act at random)."""
    root = tmp_path_factory.mktemp("loop")
    shutil.copytree(SHIPPED_GO2, root / "bundle")
    return root / "bundle"


@pytest.fixture(scope="module")
def video(bundle) -> Path:
    """40 frames: a textured wall (sharp) and a chair-coloured box that grows."""
    path = bundle.parent / "approach.mp4"
    chair = bundle_lib.load_bundle(bundle).class_names.index("chair")
    colour = np.array(detectors.class_color(chair))[::-1] * 255  # BGR
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 10, (160, 96))
    rng = np.random.default_rng(0)
    wall = rng.integers(40, 120, (96, 160, 1)).repeat(3, -1).astype(np.uint8)
    for i in range(40):
        frame = wall.copy()
        half_w, half_h = 6 + i, 10 + i
        frame[48 - half_h : 48 + half_h, 80 - half_w : 80 + half_w] = colour
        writer.write(frame)
    writer.release()
    return path


def _loop(bundle, camera, detector=None, config=None, stream=None):
    loaded = bundle_lib.load_bundle(bundle)
    backend = LogBackend(stream or io.StringIO())
    detector = detector or detectors.ColorDetector(len(loaded.classes))
    config = config or LoopConfig(max_steps=200)
    return TaskLoop(loaded, backend, camera, detector, RulePlanner(loaded.vocab), SPEC.command_low,
                    SPEC.command_high, config, robot="go2"), backend  # fmt: skip


def _within_limits(commands) -> bool:
    commands = np.asarray(commands, np.float64)
    return bool(np.all(np.isfinite(commands)) and np.all(commands >= np.array(SPEC.command_low) - 1e-6)
                and np.all(commands <= np.array(SPEC.command_high) + 1e-6))  # fmt: skip


def test_video_through_the_log_backend_then_the_camera_stalls(bundle, video) -> None:
    loop, backend = _loop(bundle, FrameSource(str(video)))
    summary = loop.run(TASK)
    assert SUMMARY_KEYS <= set(summary) and summary["backend"] == "log" and summary["robot"] == "go2"
    assert all(SUBGOAL_KEYS <= set(s) for s in summary["subgoals"])
    assert summary["subgoals"][0]["object"] == "chair"
    assert loop.camera.frames_read == 40
    # The video ends after 40 frames: the robot holds still, then the run ends.
    assert summary["stop_reason"] == "stalled frames" and not summary["success"]
    held = np.array([c[1:] for c in backend.commands[40:]])
    assert held.size and np.all(held == 0)
    assert summary["hold_steps"] >= 5
    assert _within_limits([c[1:] for c in backend.commands])
    # The chair was reached in the pixels: its box meets the chair's thresholds (w 0.40,
    # h 0.80) from frame 29 on, and the person of the second sub-goal is never in view.
    chair, person = summary["subgoals"]
    assert chair["success"] and chair["steps"] >= 29 and not person["success"]
    assert backend.commands[-1][1:] == (0.0, 0.0, 0.0)


class NaNDetector:
    """A broken detector: after ``good`` frames, every detection is NaN."""

    def __init__(self, inner, good: int):
        self.inner, self.good, self.calls = inner, good, 0

    def detect(self, frame, target):
        self.calls += 1
        if self.calls > self.good:
            return detectors.Detection(target, float("nan"), 0.5, 0.5, float("nan"), 0.3)
        return self.inner.detect(frame, target)


def test_nan_detections_hold_the_robot_then_end_the_run(bundle, video) -> None:
    colour = detectors.ColorDetector(80)
    config = LoopConfig(max_steps=200, watchdog=WatchdogConfig(abort_after_s=2.0))
    loop, backend = _loop(bundle, FrameSource(str(video)), NaNDetector(colour, good=10), config)
    summary = loop.run(TASK)
    assert summary["invalid_detections"] >= 5
    assert summary["stop_reason"] == "stalled detections"
    timeout_steps = round(WatchdogConfig().detection_timeout_s / 0.1)
    held = np.array([c[1:] for c in backend.commands[10 + timeout_steps + 1 :]])
    assert held.size and np.all(held == 0)


def test_motion_far_beyond_the_limits_is_clamped(bundle, video, tmp_path) -> None:
    """An L2MM whose motion head is scaled x1000 still only sends in-range commands."""
    loaded = bundle_lib.load_bundle(bundle)
    params = {k: dict(v) if isinstance(v, dict) else v for k, v in loaded.l2mm_params.items()}
    head = params["motion_head"]
    params["motion_head"] = {k: v * 1000.0 for k, v in head.items()}
    bundle_lib.write_bundle(
        tmp_path / "wild", l2mm_params=params, ioe_params=loaded.ioe_params,
        l2mm_shape=loaded.l2mm_shape, ioe_shape=loaded.ioe_shape, tokenizer=loaded.tokenizer,
        vocab=loaded.vocab, config={}, robot_spec=loaded.robot_spec,
    )  # fmt: skip
    loop, backend = _loop(tmp_path / "wild", FrameSource(str(video)))
    loop.run(TASK)
    raw = loop.language.step(*loop.language.instruction_ids(TASK), *loop.language.instruction_ids(TASK),
                             -1, 0, 0, 0, 0, 0, 3, 0).motion  # fmt: skip
    assert np.abs(raw).max() > 5.0  # the model really asks for too much
    sent = np.array([c[1:] for c in backend.commands])
    assert _within_limits(sent)
    steps = np.abs(np.diff(sent, axis=0))
    rising = np.diff(np.abs(sent), axis=0) > 0
    assert np.all(steps[rising] <= np.repeat([[0.1, 0.1, 0.2]], len(steps), 0)[rising] + 1e-6)


def test_command_limiter() -> None:
    limiter = CommandLimiter(SPEC.command_low, SPEC.command_high, (1.0, 1.0, 2.0))
    assert np.allclose(limiter([5.0, -5.0, 9.0], 0.1), [0.1, -0.1, 0.2])  # rate limited
    for _ in range(30):
        out = limiter([5.0, -5.0, 9.0], 0.1)
    assert np.allclose(out, [1.0, -0.4, 1.0])  # clamped to the Go2's ranges
    assert np.allclose(limiter([0.5, -0.2, 0.3], 0.1), [0.5, -0.2, 0.3])  # slowing: at once
    assert np.allclose(limiter([np.nan, 0.0, 0.0], 0.1), 0.0)  # non-finite: stop, at once
    with pytest.raises(ValueError):
        CommandLimiter([0, 0], [1, 1])


def test_watchdog() -> None:
    dog = Watchdog(WatchdogConfig(frame_timeout_s=0.5, detection_timeout_s=1.0, abort_after_s=3.0), 0.0)
    dog.frame(0.4, True)
    dog.detection(0.4, True)
    assert dog.stalled(0.8) is None
    assert dog.stalled(1.0) == "frames" and not dog.expired(1.0)
    dog.frame(1.0, True)
    assert dog.stalled(1.5) == "detections"
    assert dog.expired(3.5)


class ExplodingCamera:
    """Frames from a video, then an error (``error`` raised at frame ``at``)."""

    def __init__(self, video, at: int, error: BaseException):
        self.inner, self.at, self.error, self.count = FrameSource(str(video)), at, error, 0

    def read(self):
        self.count += 1
        if self.count >= self.at:
            raise self.error
        return self.inner.read()

    def close(self):
        self.inner.close()


def test_an_exception_stops_the_robot(bundle, video) -> None:
    loop, backend = _loop(bundle, ExplodingCamera(video, 8, RuntimeError("camera cable")))
    with pytest.raises(RuntimeError, match="camera cable"):
        loop.run(TASK)
    assert backend.commands[-1][1:] == (0.0, 0.0, 0.0)


def test_ctrl_c_stops_the_robot(bundle, video) -> None:
    loop, backend = _loop(bundle, ExplodingCamera(video, 8, KeyboardInterrupt()))
    summary = loop.run(TASK)
    assert summary["stop_reason"] == "interrupted" and not summary["success"]
    assert backend.commands[-1][1:] == (0.0, 0.0, 0.0)


def _run(*args) -> int:
    return main(["run", *args])


def test_bad_input_exits_2(bundle, video, tmp_path, capsys) -> None:
    common = ["--bundle", str(bundle), "--backend", "log", "--camera", f"video:{video}"]
    assert _run(*common, "--task", "") == 2
    assert _run(*common, "--task", "do a barrel roll") == 2
    assert "names none" in capsys.readouterr().err
    assert _run("--bundle", str(tmp_path), "--backend", "log", "--task", TASK) == 2  # no bundle
    broken = Path(shutil.copytree(bundle, tmp_path / "broken"))
    (broken / "ioe.safetensors").write_bytes(b"\0" * 64)
    assert _run("--bundle", str(broken), "--backend", "log", "--camera", f"video:{video}", "--task", TASK) == 2
    assert "SHA-256" in capsys.readouterr().err
    manifest = json.loads((bundle / "manifest.json").read_text())
    versioned = Path(shutil.copytree(bundle, tmp_path / "v9"))
    (versioned / "manifest.json").write_text(json.dumps({**manifest, "version": 9}))
    assert _run("--bundle", str(versioned), "--backend", "log", "--camera", f"video:{video}", "--task", TASK) == 2
    assert _run(*common[:4], "--camera", "video:/nope.mp4", "--task", TASK) == 2
    assert _run(*common[:4], "--camera", "sim", "--task", TASK) == 2
    assert _run(*common, "--task", TASK, "--scene", "heldout:1") == 2
    assert _run(*common, "--task", TASK, "--max-steps", "0") == 2
    assert _run(*common, "--task", TASK, "--robot", "b2") == 2  # the bundle's policy is go2's
    assert _run(*common[:4], "--task", TASK) == 2  # log has no camera of its own
    assert _run(*common, "--task", TASK, "--detector", "yolo") == 2  # no weights
    assert _run(*common, "--task", TASK, "--planner", "chat") == 2 or os.environ.get("LOVON_PLANNER_URL")


def test_log_run_through_the_cli_writes_the_summary(bundle, video, tmp_path, capsys) -> None:
    code = _run("--bundle", str(bundle), "--backend", "log", "--camera", f"video:{video}",
                "--detector", "color", "--task", TASK, "--out", str(tmp_path / "out"),
                "--planner", "chat", "--planner-url", "http://127.0.0.1:9/v1")  # fmt: skip
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert code == (0 if summary["success"] else 1) == 1
    assert summary["planner"] == "chat->rule"  # nothing listens on port 9: the rule plan
    assert SUMMARY_KEYS <= set(summary) and "video" not in summary


def test_sim_run_in_a_fresh_process(bundle, tmp_path) -> None:
    """The user's path: `lovon run --backend sim` on MuJoCo (CPU), headless EGL."""
    out = tmp_path / "sim"
    command = [sys.executable, "-m", "lovon_jax.cli", "run", "--bundle", str(bundle), "--backend", "sim",
               "--task", TASK, "--max-steps", "12", "--out", str(out)]  # fmt: skip
    result = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert result.returncode in (0, 1), result.stderr[-2000:]
    summary = json.loads((out / "summary.json").read_text())
    assert result.returncode == (0 if summary["success"] else 1)
    assert SUMMARY_KEYS <= set(summary) and summary["backend"] == "sim" and summary["robot"] == "go2"
    assert summary["steps"] == 12 and not summary["fallen"]
    capture = cv2.VideoCapture(str(out / "video.mp4"))
    frames = 0
    while capture.read()[0]:
        frames += 1
    assert frames == 12
    projection = [sys.executable, "-m", "lovon_jax.cli", "run", "--bundle", str(bundle), "--backend", "sim",
                  "--task", "go to the chair at 0.5 m/s", "--detector", "projection", "--max-steps", "3"]  # fmt: skip
    assert subprocess.run(projection, capture_output=True, timeout=300).returncode in (0, 1)


class FallingBackend(LogBackend):
    """A log back-end whose robot falls during its ``at``-th wait."""

    def __init__(self, at: int):
        super().__init__(io.StringIO())
        self.at, self.waits, self.fallen = at, 0, False

    def wait(self, dt: float) -> None:
        super().wait(dt)
        self.waits += 1
        self.fallen = self.fallen or self.waits >= self.at


def test_a_fall_ends_the_run_at_once(bundle, video) -> None:
    loop, _ = _loop(bundle, FrameSource(str(video)))
    backend = loop.backend = FallingBackend(at=7)
    summary = loop.run(TASK)
    assert summary["stop_reason"] == "fallen" and summary["fallen"] and not summary["success"]
    assert summary["steps"] == 7 and summary["subgoals"][0]["steps"] == 7
    assert backend.commands[-1][1:] == (0.0, 0.0, 0.0)
