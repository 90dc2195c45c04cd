"""``lovon run``: a bundle, a back-end, a camera, a detector and a planner, put together.

:func:`run_session` checks every input before anything moves (a bad bundle, robot,
camera, back-end, detector or task raises ValueError: exit code 2), runs the
:class:`~lovon_jax.runtime.loop.TaskLoop`, writes ``DIR/summary.json`` (and, on
the sim, ``DIR/video.mp4``) and returns the summary with the exit code: 0 when
every sub-goal succeeded, 1 otherwise (a failed sub-goal, the step limit, a
stall, a fall, Ctrl-C).

``--scene heldout:SEED`` (or ``train:SEED``) runs the sim in a scene of the
project's generator (``envs/scenes.py``, scenario ``multigoal``, index 0, for the
robot run): the runtime does not import envs/, so the caller passes the generator
in (``run_session(options, generate=...)``; the CLI passes
``envs.scenes.generate_scene``). Without ``--task`` the scene's own task runs;
a ``--task`` whose targets the scene lacks is bad input.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path
from typing import Any

from lovon_jax.perception import detectors
from lovon_jax.planner import ChatPlanner, ChatPlannerConfig, RulePlanner
from lovon_jax.runtime import loop
from lovon_jax.runtime.backends import make_backend, open_camera
from lovon_jax.runtime.bundle import Bundle, load_bundle

DETECTORS = ("color", "projection", "yolo")
PLANNERS = ("rule", "chat")
SCENE_SPLITS = ("heldout", "train")
SCENE_SCENARIO = "multigoal"  # 2 to 3 sub-goals, each feasible from where the last was reached
# T_blur on the sim's own camera: MuJoCo renders have no motion blur, and its flat-shaded
# boxes have a low Laplacian variance (60-400 on a generated scene's frames, under 50 with
# a target's face filling the view), so the paper's 150 would hold stale detections.
SIM_BLUR_THRESHOLD = 0.0

# (robot, split, scenario, seed, index, vocab, tokenizer) -> (Scene arrays, SceneInfo),
# i.e. envs.scenes.generate_scene.
SceneGenerator = Callable[..., tuple[Any, Any]]


@dataclasses.dataclass(frozen=True)
class RunOptions:
    """The flags of ``lovon run`` (DESIGN.md's, then the optional ones).

    Attributes:
        bundle: The bundle directory.
        backend: sim, unitree, ros2 or log.
        task: The task sentence (None: a generated scene's own task).
        robot: The robot (default: the bundle's).
        camera: sim, video:PATH or device:N (default: the back-end's own camera).
        scene: heldout:SEED or train:SEED (sim only; default: the task's targets
            laid out on an empty floor).
        max_steps: Step limit.
        out: Where summary.json (and the sim's video.mp4) go; None: nowhere.
        detector: color, projection (sim only) or yolo (default: color on the
            sim, yolo elsewhere).
        yolo_weights: The YOLO weights file (yolo detector).
        planner: rule (default) or chat.
        planner_url, planner_model, planner_key: The chat server (else from the
            environment, see ChatPlannerConfig.from_env).
        blur_threshold: T_blur (default: 150, the paper's, for a real camera; 0 on
            the sim, see :data:`SIM_BLUR_THRESHOLD`).
        control_dt: Seconds per loop step.
        ros_topic: The ros2 back-end's Twist topic.
        network_interface: The unitree back-end's network interface.
    """

    bundle: str
    backend: str
    task: str | None = None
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
    blur_threshold: float | None = None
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


def parse_scene(spec: str) -> tuple[str, int]:
    """``heldout:SEED`` or ``train:SEED`` as (split, seed).

    Raises:
        ValueError: Any other form (``heldout:abc``, ``foo:1``, ``heldout:-1``).
    """
    split, colon, value = spec.partition(":")
    if split not in SCENE_SPLITS or not colon or not (value.isascii() and value.isdigit()):
        raise ValueError(f"--scene {spec!r}: use heldout:SEED or train:SEED (SEED a whole number >= 0)")
    return split, int(value)


def make_scene(options: RunOptions, bundle: Bundle, robot: str, generate: SceneGenerator | None = None):
    """The sim's scene: a generated one for ``--scene``, else the task's targets
    laid out on an empty floor (:func:`~lovon_jax.runtime.backends.sim.task_scene`).

    Raises:
        ValueError: A bad ``--scene``, no generator for it, or a task naming an
            object the scene lacks.
    """
    from lovon_jax.runtime.backends import sim

    if options.scene is None:
        targets = [g.class_name for g in RulePlanner(bundle.vocab).make_plan(options.task)]
        return sim.task_scene(targets, bundle.class_names)
    split, seed = parse_scene(options.scene)
    if generate is None:
        raise ValueError("--scene needs the scene generator (envs.scenes.generate_scene): run it through `lovon run`")
    arrays, info = generate(robot, split, SCENE_SCENARIO, seed, 0, bundle.vocab, bundle.tokenizer)
    scene = sim.generated_scene(arrays, info, bundle.class_names)
    if options.task is not None:
        present = {o.name for o in scene.objects}
        missing = [g.class_name for g in RulePlanner(bundle.vocab).make_plan(options.task)
                   if g.class_name not in present]  # fmt: skip
        if missing:
            raise ValueError(f"the {options.scene} scene for {robot} has no {', '.join(missing)} (it has "
                             f"{', '.join(sorted(present))}); leave --task out for its own task: {scene.task!r}")  # fmt: skip
    return scene


def blur_threshold(options: RunOptions) -> float:
    """T_blur: the flag's, else 0 on the sim (:data:`SIM_BLUR_THRESHOLD`), else the paper's."""
    if options.blur_threshold is not None:
        return options.blur_threshold
    return SIM_BLUR_THRESHOLD if options.backend == "sim" else loop.LoopConfig.blur_threshold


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


def _open_backend(options: RunOptions, bundle: Bundle, robot: str, scene):
    if options.backend == "sim":
        return make_backend("sim", robot, policy=bundle.policy, scene=scene)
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


def run_session(options: RunOptions, generate: SceneGenerator | None = None) -> tuple[dict[str, Any], int]:
    """Runs ``lovon run`` (module notes); returns (summary, exit code 0 or 1).

    Args:
        options: The flags.
        generate: The scene generator for ``--scene`` (``envs.scenes.generate_scene``).

    Raises:
        ValueError: Bad input (bundle, flags, task, scene), before the robot moves.
    """
    if options.max_steps < 1:
        raise ValueError(f"--max-steps must be >= 1, got {options.max_steps}")
    bundle = load_bundle(options.bundle)
    spec = resolve_robot(bundle, options.robot)
    planner = make_planner(options, bundle)
    if options.task is None and (options.backend != "sim" or options.scene is None):
        raise ValueError("give --task TEXT (or, on the sim back-end, --scene heldout:SEED: its scene has a task)")
    scene = None
    if options.backend == "sim":
        if options.camera not in (None, "sim"):
            raise ValueError("the sim back-end renders its own camera: leave --camera out or say sim")
        scene = make_scene(options, bundle, spec.name, generate)
    elif options.scene is not None:
        raise ValueError("--scene is for the sim back-end")
    task = options.task if options.task is not None else scene.task
    if options.planner == "rule":
        RulePlanner(bundle.vocab).make_plan(task)  # PlanError (exit 2) before moving
    config = loop.LoopConfig(control_dt=options.control_dt, max_steps=options.max_steps,
                             blur_threshold=blur_threshold(options))  # fmt: skip
    backend = _open_backend(options, bundle, spec.name, scene)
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
        summary = task_loop.run(task)
    finally:
        if video is not None:
            video.close()
        if camera is not None and camera is not backend:
            camera.close()
        backend.close()
    if video is not None:
        summary["video"] = str(video.path)
    if scene is not None and scene.info:
        summary["scene"] = {"spec": options.scene, **scene.info}
    if options.out is not None:
        loop.write_summary(summary, options.out)
    return summary, 0 if summary["success"] else 1
