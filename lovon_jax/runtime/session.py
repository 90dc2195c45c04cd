"""``lovon run``: a bundle, a back-end, a camera, a detector and a planner, put together.

:func:`run_session` checks every input before anything moves (a bad bundle, robot,
camera, back-end, detector or task raises ValueError: exit code 2), runs the
:class:`~lovon_jax.runtime.loop.TaskLoop`, writes ``DIR/summary.json`` (and, on
the sim, ``DIR/video.mp4``) and returns the summary with the exit code: 0 when
every sub-goal succeeded, 1 otherwise (a failed sub-goal, the step limit, a
stall, a fall, Ctrl-C).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from lovon_jax.perception import detectors
from lovon_jax.planner import ChatPlanner, ChatPlannerConfig, RulePlanner
from lovon_jax.runtime import loop
from lovon_jax.runtime.backends import make_backend, open_camera
from lovon_jax.runtime.bundle import Bundle, load_bundle

DETECTORS = ("color", "projection", "yolo")
PLANNERS = ("rule", "chat")


@dataclasses.dataclass(frozen=True)
class RunOptions:
    """The flags of ``lovon run`` (DESIGN.md's, then the optional ones).

    Attributes:
        bundle: The bundle directory.
        backend: sim, unitree, ros2 or log.
        task: The task sentence.
        robot: The robot (default: the bundle's).
        camera: sim, video:PATH or device:N (default: the back-end's own camera).
        scene: heldout:SEED (sim only; default: a layout of the task's targets).
        max_steps: Step limit.
        out: Where summary.json (and the sim's video.mp4) go; None: nowhere.
        detector: color, projection (sim only) or yolo (default: color on the
            sim, yolo elsewhere).
        yolo_weights: The YOLO weights file (yolo detector).
        planner: rule (default) or chat.
        planner_url, planner_model, planner_key: The chat server (else from the
            environment, see ChatPlannerConfig.from_env).
        blur_threshold: T_blur (default: 150, the paper's).
        control_dt: Seconds per loop step.
        ros_topic: The ros2 back-end's Twist topic.
        network_interface: The unitree back-end's network interface.
    """

    bundle: str
    backend: str
    task: str
    robot: str | None = None
    camera: str | None = None
    scene: str | None = None
    max_steps: int = 3000
    out: str | None = None
    detector: str | None = None
    yolo_weights: str | None = None
    planner: str = "rule"
    planner_url: str | None = None
    planner_model: str | None = None
    planner_key: str | None = None
    blur_threshold: float = loop.LoopConfig.blur_threshold
    control_dt: float = loop.LoopConfig.control_dt
    ros_topic: str = "cmd_vel"
    network_interface: str | None = None


def resolve_robot(bundle: Bundle, robot: str | None):
    """The robot's spec: ``--robot``'s, else the bundle's.

    Raises:
        ValueError: No robot anywhere, an unknown one, or a bundle policy for another.
    """
    from lovon_jax import robots

    name = robot or bundle.robot
    if name is None:
        raise ValueError(f"{bundle.path} names no robot: pass --robot ({', '.join(robots.ROBOT_NAMES)})")
    if bundle.policy is not None and bundle.policy.robot != name:
        raise ValueError(f"the bundle's locomotion policy is for {bundle.policy.robot!r}, not {name!r}")
    if bundle.robot_spec is not None and bundle.robot_spec.get("name") == name:
        return robots.RobotSpec.from_dict(bundle.robot_spec, where=f"{bundle.path}/robot.json")
    return robots.load_spec(name)


def make_planner(options: RunOptions, bundle: Bundle):
    if options.planner == "rule":
        return RulePlanner(bundle.vocab)
    if options.planner == "chat":
        config = ChatPlannerConfig.from_env(options.planner_url, options.planner_model, options.planner_key)
        return ChatPlanner(bundle.vocab, config)
    raise ValueError(f"--planner {options.planner!r}: use {' or '.join(PLANNERS)}")


def make_scene(options: RunOptions, bundle: Bundle):
    """The sim's scene: ``heldout:SEED`` or a layout of the task's targets.

    ``heldout:SEED`` lays the task's targets out from that seed (the held-out
    scene generator of envs/scenes.py is not yet readable without JAX here).
    """
    from lovon_jax.runtime.backends.sim import task_scene

    targets = [g.class_name for g in RulePlanner(bundle.vocab).make_plan(options.task)]
    seed = 0
    if options.scene is not None:
        kind, _, value = options.scene.partition(":")
        if kind != "heldout" or not value.isdigit():
            raise ValueError(f"--scene {options.scene!r}: use heldout:SEED")
        seed = int(value)
    return task_scene(targets, bundle.class_names, seed=seed)


def make_detector(options: RunOptions, bundle: Bundle, backend):
    kind = options.detector or ("color" if options.backend == "sim" else "yolo")
    if kind == "color":
        return detectors.ColorDetector(len(bundle.classes))
    if kind == "projection":
        if options.backend != "sim":
            raise ValueError("--detector projection needs the sim back-end (it reads the scene)")
        return detectors.ProjectionDetector(backend.projection)
    if kind == "yolo":
        if not options.yolo_weights:
            raise ValueError("the yolo detector needs --yolo-weights PATH (or --detector color)")
        return detectors.YoloDetector(options.yolo_weights, bundle.class_names)
    raise ValueError(f"--detector {kind!r}: use one of {', '.join(DETECTORS)}")


def _open_backend(options: RunOptions, bundle: Bundle, robot: str):
    if options.backend == "sim":
        if options.camera not in (None, "sim"):
            raise ValueError("the sim back-end renders its own camera: leave --camera out or say sim")
        return make_backend("sim", robot, policy=bundle.policy, scene=make_scene(options, bundle))
    if options.scene is not None:
        raise ValueError("--scene is for the sim back-end")
    if options.camera == "sim":
        raise ValueError(f"--camera sim needs --backend sim (got {options.backend})")
    if options.backend == "log":
        live = options.camera is not None and options.camera.startswith("device:")
        return make_backend("log", robot, realtime=live)
    if options.backend == "ros2":
        return make_backend("ros2", robot, topic=options.ros_topic)
    if options.backend == "unitree":
        return make_backend("unitree", robot, network_interface=options.network_interface)
    return make_backend(options.backend, robot)


def run_session(options: RunOptions) -> tuple[dict[str, Any], int]:
    """Runs ``lovon run`` (module notes); returns (summary, exit code 0 or 1).

    Raises:
        ValueError: Bad input (bundle, flags, task), before the robot moves.
    """
    if options.max_steps < 1:
        raise ValueError(f"--max-steps must be >= 1, got {options.max_steps}")
    bundle = load_bundle(options.bundle)
    spec = resolve_robot(bundle, options.robot)
    planner = make_planner(options, bundle)
    planner_check = RulePlanner(bundle.vocab) if options.planner == "rule" else None
    if planner_check is not None:
        planner_check.make_plan(options.task)  # PlanError (exit 2) before moving
    config = loop.LoopConfig(control_dt=options.control_dt, max_steps=options.max_steps,
                             blur_threshold=options.blur_threshold)  # fmt: skip
    backend = _open_backend(options, bundle, spec.name)
    camera = video = None
    try:
        camera = open_camera(options.camera) if options.camera not in (None, "sim") else backend.camera()
        if camera is None:
            raise ValueError(f"the {options.backend} back-end has no camera: give --camera video:PATH or device:N")
        detector = make_detector(options, bundle, backend)
        if options.out is not None and options.backend == "sim":
            video = loop.VideoRecorder(Path(options.out) / "video.mp4", 1.0 / options.control_dt)
        task_loop = loop.TaskLoop(bundle, backend, camera, detector, planner, spec.command_low,
                                  spec.command_high, config, video, robot=spec.name)  # fmt: skip
        summary = task_loop.run(options.task)
    finally:
        if video is not None:
            video.close()
        if camera is not None and camera is not backend:
            camera.close()
        backend.close()
    if video is not None:
        summary["video"] = str(video.path)
    if options.out is not None:
        loop.write_summary(summary, options.out)
    return summary, 0 if summary["success"] else 1
