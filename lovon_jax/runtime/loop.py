"""The perception-to-command loop behind ``lovon run``: task text and frames in,
velocity commands out (NumPy; no JAX).

Each control step (``control_dt``, 10 Hz by default)::

    frame ─► Laplacian variance ─► detector(target) ─► sanitize ─► blur gate ─► smoother
    (previous, current instruction, detection, states) ─► L2MM ─► motion, next states
    executor (success / next sub-goal / timeout / re-arm) ─► clamp + rate limit ─► back-end

The planner gives the sub-goals (one at a time); the IOE names each one's target
class; the blur gate and the smoother are :mod:`lovon_jax.perception`'s, the
execution logic is :mod:`lovon_jax.executor`'s, all with ``xp=numpy``. The
watchdog holds the robot still while frames or valid detections stall, and ends
the run when a stall lasts; a back-end that reports a fall (``fallen``: the sim's
and the unitree back-end's) ends the run at once (``stop_reason`` "fallen"); on
any exception and on Ctrl-C the robot is stopped before the loop returns or raises.

The summary (``DIR/summary.json``) has DESIGN.md's keys ``task, robot, backend,
success, steps, subgoals: [{instruction, object, success, steps, time_s}]`` and
also ``planner``, ``stop_reason``, ``hold_steps``, ``invalid_detections``,
``fallen`` and ``step_ms`` (the loop's own compute per step, median and p99:
perception, IOE, L2MM, executor and limiter; not the camera's read or render,
not the back-end's physics) and ``frame_ms`` (the camera's read: the sim's render).
"""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from lovon_jax import executor, rules
from lovon_jax.perception import blur, smoothing
from lovon_jax.perception.detectors import Detection, Detector, sanitize
from lovon_jax.planner.base import Planner, SubGoal
from lovon_jax.runtime.backends.base import Backend, Camera
from lovon_jax.runtime.bundle import Bundle
from lovon_jax.runtime.watchdog import CommandLimiter, Watchdog, WatchdogConfig

# What the L2MM reads as the instruction before the first sub-goal: any template
# instruction other than the first (DESIGN.md rule 1: a new mission starts).
PRECEDING = ("go to the person at 0.50 m/s", "go to the chair at 0.50 m/s")


@dataclasses.dataclass(frozen=True)
class LoopConfig:
    """How the loop runs.

    Attributes:
        control_dt: Seconds per step (the L2MM's rate).
        max_steps: Steps before the run ends (a failure).
        blur_threshold: T_blur on the Laplacian variance of grey frames.
        blur_max_hold: Blurred frames in a row replaced by the last clear one.
        smoothing_window: Frames in the smoother's window.
        subgoal_timeout_s: A sub-goal not reached in this time fails.
        watchdog: Stall limits.
        max_accel: Rate limit per axis (m/s^2, m/s^2, rad/s^2).
    """

    control_dt: float = 0.1
    max_steps: int = 3000
    blur_threshold: float = blur.DEFAULT_THRESHOLD
    blur_max_hold: int = blur.DEFAULT_MAX_HOLD
    smoothing_window: int = 3
    subgoal_timeout_s: float = 60.0
    watchdog: WatchdogConfig = WatchdogConfig()
    max_accel: tuple[float, float, float] = (1.0, 1.0, 2.0)

    def __post_init__(self) -> None:
        if not self.control_dt > 0 or self.max_steps < 1 or self.smoothing_window < 1:
            raise ValueError("LoopConfig: control_dt > 0, max_steps >= 1, smoothing_window >= 1")
        if not self.blur_threshold >= 0:
            raise ValueError(f"the blur threshold must be >= 0, got {self.blur_threshold}")
        if self.blur_max_hold < 0:
            raise ValueError(f"blur_max_hold must be >= 0 frames, got {self.blur_max_hold}")


@dataclasses.dataclass
class SubgoalRecord:
    """One sub-goal's outcome (a row of the summary's ``subgoals``)."""

    instruction: str
    object: str
    success: bool = False
    steps: int = 0
    time_s: float = 0.0
    planner_object: str = ""
    ioe_confidence: float = 0.0

    def summary(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


@dataclasses.dataclass
class Perceived:
    """The detection the L2MM reads this step (after gate and smoother)."""

    cls: int  # -1 NULL
    box: np.ndarray  # [5] conf, cx, cy, w, h
    raw: Detection
    sharpness: float


def grey(frame: np.ndarray) -> np.ndarray:
    """ITU-R 601 luma of an RGB frame (what OpenCV's RGB2GRAY computes)."""
    rgb = np.asarray(frame, np.float32)
    return rgb[..., 0] * 0.299 + rgb[..., 1] * 0.587 + rgb[..., 2] * 0.114


class TaskLoop:
    """Runs one task on a back-end (see the module notes).

    Attributes:
        records: One per sub-goal issued so far.
        commands: Every command sent, [steps, 3].
    """

    def __init__(
        self,
        bundle: Bundle,
        backend: Backend,
        camera: Camera,
        detector: Detector,
        planner: Planner,
        command_low,
        command_high,
        config: LoopConfig = LoopConfig(),
        video: Any = None,
        robot: str | None = None,
    ):
        self.bundle, self.robot = bundle, robot
        self.language = bundle.language_runtime()
        self.backend, self.camera, self.detector, self.planner = backend, camera, detector, planner
        self.config = config
        self.video = video
        self.limiter = CommandLimiter(command_low, command_high, config.max_accel)
        self.exec_config = executor.ExecutorConfig(
            control_dt=config.control_dt, subgoal_timeout_s=config.subgoal_timeout_s
        )
        self.thresholds_c = [
            (rules.to_centi(c.w_threshold), rules.to_centi(c.h_threshold)) for c in bundle.classes
        ]
        self.records: list[SubgoalRecord] = []
        self.commands: list[np.ndarray] = []
        self.invalid_detections = 0
        self.step_times: list[float] = []
        self.frame_times: list[float] = []

    # -- sub-goals ------------------------------------------------------------------

    def _issue(self, goal: SubGoal) -> None:
        """Makes ``goal`` current: its target by the IOE, fresh gate and smoother."""
        index, conf = self.language.extract_object(goal.instruction)
        self.goal, self.target = goal, index
        self.records.append(SubgoalRecord(goal.instruction, self.bundle.class_names[index],
                                          planner_object=goal.class_name,
                                          ioe_confidence=round(conf, 4)))  # fmt: skip
        self.gate = blur.initial_gate(np.zeros(6, np.float32))
        self.smoother = smoothing.initial_smoother((), self.config.smoothing_window)
        self.last_perceived: Perceived | None = None

    def _previous_text(self) -> str:
        if self.state.same:
            return self.goal.instruction
        if len(self.records) > 1:
            return self.records[-2].instruction
        first = self.records[0].instruction
        return PRECEDING[1] if first == PRECEDING[0] else PRECEDING[0]

    # -- perception -----------------------------------------------------------------

    def _perceive(self, frame: np.ndarray) -> tuple[Perceived, bool]:
        """Detector, sanitize, blur gate, smoother on one frame; (result, valid)."""
        sharpness = float(blur.laplacian_variance(grey(frame)))
        raw = self.detector.detect(frame, self.target)
        detection, invalid = sanitize(raw, self.language.num_classes)
        if detection.cls not in (-1, self.target):  # another class is not the target
            detection = sanitize(None, 1)[0]
        self.invalid_detections += int(invalid)
        self.gate, gated = blur.blur_gate(self.gate, detection.as_array(), sharpness,
                                          self.config.blur_threshold, self.config.blur_max_hold)  # fmt: skip
        self.smoother, cls, box = smoothing.smooth(
            self.smoother, int(gated[0]), gated[1:], self.language.num_classes
        )
        return Perceived(int(cls), box, detection, sharpness), not invalid

    # -- one step --------------------------------------------------------------------

    def _decide(self, seen: Perceived) -> tuple[np.ndarray, executor.StepEvents]:
        """L2MM and executor on the perceived detection: (command, events)."""
        conf, cx, cy, w, h = (int(v) for v in rules.to_centi(seen.box))
        if seen.cls < 0:
            conf = cx = cy = w = h = 0
        prev_ids, prev_len = self.language.instruction_ids(self._previous_text())
        cur_ids, cur_len = self.language.instruction_ids(self.goal.instruction)
        out = self.language.step(prev_ids, prev_len, cur_ids, cur_len, seen.cls, conf, cx, cy,
                                 w, h, int(self.state.mission), int(self.state.search))  # fmt: skip
        w_thr, h_thr = self.thresholds_c[self.target]
        self.state, command, events = executor.executor_step(
            self.state, self.exec_config, motion=out.motion,
            mission_out=int(np.argmax(out.mission_probs)),
            search_out=int(np.argmax(out.search_probs)),
            target_seen=seen.cls == self.target and conf >= rules.MIN_CONFIDENCE_C,
            w_c=w, h_c=h, w_threshold_c=int(w_thr), h_threshold_c=int(h_thr),
            follow=self.goal.follow, num_subgoals=int(self.state.subgoal) + 2,
            command_low=self.limiter.low, command_high=self.limiter.high,
        )  # fmt: skip
        return command, events

    def _after(self, events: executor.StepEvents, advanced: bool) -> str | None:
        """Planner feedback after a step; returns why the task ended, or None."""
        record = self.records[-1]
        record.steps += 1
        record.time_s = round(record.steps * self.config.control_dt, 3)
        if bool(events.succeeded):
            record.success = True  # a following sub-goal: reached (it goes on)
        if advanced:
            goal = self.planner.report(True)
            if goal is None:
                return "done"
            self._issue(goal)
        elif bool(events.timed_out):
            goal = self.planner.report(False)
            if goal is None:
                return "subgoal failed"
            self.state = executor.initial_state()  # a retry or the next sub-goal
            self._issue(goal)
        return None

    def _step(self, now: float, watchdog: Watchdog) -> str | None:
        read_started = time.perf_counter()
        frame = self.camera.read()
        started = time.perf_counter()  # the loop's own compute, not the camera's
        self.frame_times.append(started - read_started)
        watchdog.frame(now, frame is not None)
        if frame is not None:
            self.last_perceived, valid = self._perceive(frame)
            watchdog.detection(now, valid)
        if watchdog.expired(now):
            return f"stalled {watchdog.stalled(now)}"
        if watchdog.stalled(now) or frame is None or self.last_perceived is None:
            command, stop, events = self.limiter.stop(), True, None
            watchdog.holds += 1
        else:
            subgoal = int(self.state.subgoal)
            command, events = self._decide(self.last_perceived)
            command, stop = self.limiter(command, self.config.control_dt), False
        self.backend.stop() if stop else self.backend.send(command)
        self.commands.append(np.asarray(command, np.float32))
        self.step_times.append(time.perf_counter() - started)
        if self.video is not None and frame is not None:
            self.video.write(frame, self, command)
        if events is None:
            self.records[-1].steps += 1
            return None
        return self._after(events, int(self.state.subgoal) > subgoal)

    def run(self, task: str) -> dict[str, Any]:
        """Runs the task to its end; the robot is stopped however it ends.

        Raises:
            PlanError: An empty or nonsense task (before anything moves).
        """
        self._issue(self.planner.start(task))
        self.state = executor.initial_state()
        watchdog = Watchdog(self.config.watchdog, self.backend.now())
        reason, steps = "step limit", 0
        try:
            while steps < self.config.max_steps:
                ended = self._step(self.backend.now(), watchdog)
                steps += 1
                if ended is not None:
                    reason = ended
                    break
                self.backend.wait(self.config.control_dt)
                if getattr(self.backend, "fallen", False):
                    reason = "fallen"  # no walking on from the ground: stop, report it
                    break
        except KeyboardInterrupt:
            reason = "interrupted"
        finally:
            self.limiter.stop()
            self.backend.stop()
        return self._summary(task, steps, reason, watchdog.holds)

    def _succeeded(self, reason: str) -> bool:
        """Every sub-goal succeeded (a following one, the last, ends with the run)."""
        following = reason == "step limit" and self.goal.follow and bool(self.state.reached)
        return (reason == "done" or following) and all(r.success for r in self.records)

    def _summary(self, task: str, steps: int, reason: str, holds: int) -> dict[str, Any]:
        times = np.array(self.step_times or [0.0]) * 1e3
        frame_times = np.array(self.frame_times or [0.0]) * 1e3
        return {
            "task": task,
            "robot": self.robot,
            "backend": self.backend.name,
            "success": self._succeeded(reason),
            "steps": steps,
            "subgoals": [r.summary() for r in self.records],
            "planner": self.planner.name,
            "stop_reason": reason,
            "hold_steps": holds,
            "invalid_detections": self.invalid_detections,
            "fallen": bool(getattr(self.backend, "fallen", False)),
            "step_ms": {"median": round(float(np.median(times)), 3),
                        "p99": round(float(np.percentile(times, 99)), 3)},  # fmt: skip
            "frame_ms": {"median": round(float(np.median(frame_times)), 3),
                         "p99": round(float(np.percentile(frame_times, 99)), 3)},  # fmt: skip
        }


def write_summary(summary: dict[str, Any], out: str | Path) -> Path:
    """Writes ``out/summary.json``; returns its path."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "summary.json"
    path.write_text(json.dumps(summary, indent=1) + "\n")
    return path


class VideoRecorder:
    """An MP4 of the camera frames with the detection box and the loop's state drawn."""

    def __init__(self, path: str | Path, fps: float):
        self.path, self.fps = Path(path), fps
        self._writer = None
        self.frames = 0

    def write(self, frame: np.ndarray, loop: TaskLoop, command: np.ndarray) -> None:
        import cv2

        image = np.ascontiguousarray(frame[..., ::-1])  # BGR for OpenCV
        height, width = image.shape[:2]
        if self._writer is None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            fourcc = cv2.VideoWriter_fourcc(*"mp4v")
            self._writer = cv2.VideoWriter(str(self.path), fourcc, self.fps, (width, height))
        seen = loop.last_perceived
        if seen is not None and seen.cls >= 0:
            _, cx, cy, w, h = seen.box
            top_left = (int((cx - w / 2) * width), int((cy - h / 2) * height))
            bottom_right = (int((cx + w / 2) * width), int((cy + h / 2) * height))
            cv2.rectangle(image, top_left, bottom_right, (255, 255, 255), 1)
        mission = rules.MISSION_STATES[int(loop.state.mission)]
        lines = (f"{len(loop.records)}: {loop.records[-1].object}  {mission}",
                 "v %+.2f %+.2f w %+.2f" % tuple(float(c) for c in command))  # fmt: skip
        for i, line in enumerate(lines):
            cv2.putText(image, line, (4, 12 + 12 * i), cv2.FONT_HERSHEY_SIMPLEX, 0.35,
                        (255, 255, 255), 1, cv2.LINE_AA)  # fmt: skip
        self._writer.write(image)
        self.frames += 1

    def close(self) -> None:
        if self._writer is not None:
            self._writer.release()
            self._writer = None
