"""Reports of the navigation evaluation: the markdown table, top-down trajectory and
success-by-distance plots, and a video of the robot's camera with the detection box.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from lovon_jax import rules

TRAJECTORY_PLOT, DISTANCE_PLOT = "trajectories.png", "success_vs_distance.png"


def _cell(value: Any, digits: int = 3) -> str:
    if value is None:
        return "n/a"
    return f"{value:.{digits}f}" if isinstance(value, float) else str(value)


def navigation_markdown(results: dict) -> str:
    """report.md: what was run, the paper's Table 3 figures and more."""
    lo, hi = results["success_ci95"]
    mode = "kinematic base" if results["kinematic"] else "full physics (frozen locomotion policy, MJX)"
    lines = [
        f"# Navigation: {results['scenario']} on {results['robot']} ({results['split']} scenes)", "",
        (f"Policy `{results['policy']}`, {results['episodes']} episodes, seed {results['seed']}, {mode}, "
        f"{results['steps_per_episode']} steps of {results['control_dt']} s at most."), "",
        "| metric | value |", "| --- | --- |",
        f"| success rate | {results['success_rate']:.3f} (95 % CI {lo:.3f}-{hi:.3f}) |",
        f"| SPL | {_cell(results['spl'])} |",
        f"| time to reach (s, successful episodes) | {_cell(results['time_to_reach_s'], 2)} |",
        f"| searches per sub-goal N_s | {_cell(results['n_searches'], 2)} |",
        f"| search time per sub-goal T_s (s) | {_cell(results['search_time_s'], 2)} |",
        f"| collisions per episode | {_cell(results['collisions_per_episode'], 2)} |",
        f"| falls per episode | {_cell(results['falls_per_episode'], 2)} |",
        f"| false successes (declared, not true) | {results['false_successes']} |",
        f"| non-finite commands | {results['nonfinite_commands']} |",
        f"| path length per episode (m) | {_cell(results['path_length_m'], 2)} |",
        f"| forward speed off the instruction's, while running (m/s) | {_cell(results.get('speed_error_mps'), 3)} |",
    ]  # fmt: skip
    if results.get("ioe_accuracy") is not None:
        lines.append(f"| IOE accuracy on the instructions | {results['ioe_accuracy']:.3f} |")
    if "tracking" in results:
        t = results["tracking"]
        lines += [f"| tracking EL (of {t['episode_steps']} steps) | {t['episode_length']:.1f} |",
                  f"| tracking SR | {t['success_rate']:.3f} |"]  # fmt: skip
    lines += ["", "Success: every sub-goal declared reached (the `success` state held while stopped) and",
              "confirmed by the noise-free box of the true target. Time to reach: until the task was",
              "complete (following: the first time the person was reached). N_s counts searches begun.", ""]  # fmt: skip
    for key in ("trajectories", "success_vs_distance", "video"):
        if results.get(key):
            lines.append(f"![{key}]({results[key]})" if key != "video" else f"Video: [{results[key]}]({results[key]})")
    if results.get("video_error"):
        lines.append(f"No video: {results['video_error']}")
    return "\n".join(lines) + "\n"


def _rectangle(ax, centre, half, yaw, **style):
    from matplotlib import patches

    c, s = np.cos(yaw), np.sin(yaw)
    corner = np.asarray(centre[:2]) - np.array([c * half[0] - s * half[1], s * half[0] + c * half[1]])
    ax.add_patch(patches.Rectangle(corner, 2 * half[0], 2 * half[1], angle=np.degrees(yaw), **style))


def write_navigation_figures(out: Path, outcome: dict, arrays: dict, config) -> dict:
    """trajectories.png and success_vs_distance.png; returns their names for the JSON."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scenes, trace, infos = outcome["scenes"], outcome["trace"], outcome["infos"]
    count = min(config.plot_episodes, len(infos))
    cols = min(3, count)
    rows = -(-count // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 4.0 * rows), squeeze=False)
    for i, ax in enumerate(axes.ravel()):
        if i >= count:
            ax.axis("off")
            continue
        for j in np.flatnonzero(scenes.obstacle_valid[i]):
            _rectangle(ax, scenes.obstacle_pos[i, j], scenes.obstacle_half[i, j], scenes.obstacle_yaw[i, j],
                       color="0.45" if scenes.obstacle_kind[i, j] == 0 else "tan")  # fmt: skip
        goals = set(scenes.goal_object[i, : scenes.num_subgoals[i]].tolist())
        for j, name in enumerate(infos[i].object_names):
            _rectangle(ax, scenes.object_pos[i, j], scenes.object_half[i, j], scenes.object_yaw[i, j],
                       color="crimson" if j in goals else "steelblue", alpha=0.8)  # fmt: skip
            ax.annotate(name, scenes.object_pos[i, j, :2], fontsize=6)
        done = trace["done"][:, i]
        last = int(np.argmax(done)) if done.any() else len(done)
        path = trace["pose"][: max(last, 1), i]
        ax.plot(path[:, 0], path[:, 1], "-", color="green" if arrays["success"][i] else "black", lw=1.2)
        ax.plot(*scenes.start[i, :2], "o", color="green")
        if np.ptp(trace["goal_pos"][:, i, 0]) + np.ptp(trace["goal_pos"][:, i, 1]) > 1e-3:
            ax.plot(trace["goal_pos"][: max(last, 1), i, 0], trace["goal_pos"][: max(last, 1), i, 1], ":", color="crimson")
        x0, y0, x1, y1 = scenes.bounds[i]
        ax.set_xlim(x0 - 0.3, x1 + 0.3)
        ax.set_ylim(y0 - 0.3, y1 + 0.3)
        ax.set_aspect("equal")
        ax.set_title(f"{infos[i].family} #{i}: {'success' if arrays['success'][i] else 'fail'}", fontsize=8)
    fig.tight_layout()
    fig.savefig(out / TRAJECTORY_PLOT, dpi=90)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(5, 3.5))
    distance, success = arrays["start_distance"], arrays["success"].astype(float)
    edges = np.linspace(distance.min(), distance.max() + 1e-6, 6)
    which = np.clip(np.digitize(distance, edges) - 1, 0, len(edges) - 2)
    centres = (edges[:-1] + edges[1:]) / 2
    rate = [success[which == b].mean() if (which == b).any() else np.nan for b in range(len(centres))]
    ax.plot(centres, rate, "o-")
    ax.scatter(distance, success, s=6, alpha=0.3, color="gray")
    ax.set_xlabel("start distance to the first target (m)")
    ax.set_ylabel("success rate")
    ax.set_ylim(-0.05, 1.05)
    fig.tight_layout()
    fig.savefig(out / DISTANCE_PLOT, dpi=90)
    plt.close(fig)
    return {"trajectories": TRAJECTORY_PLOT, "success_vs_distance": DISTANCE_PLOT}


def scene_model(robot: str, scene, episode: int, names):
    """A MuJoCo model of one scene for rendering: the robot, walls, furniture and
    objects as boxes; the first target on a mocap body so it can move."""
    from lovon_jax.runtime.headless import default_headless_gl

    default_headless_gl()
    import mujoco

    from lovon_jax import robots

    spec = mujoco.MjSpec.from_file(str(robots.model_path(robot)))
    world = spec.worldbody
    spec.visual.global_.offwidth, spec.visual.global_.offheight = 1280, 720
    for j in np.flatnonzero(scene.obstacle_valid[episode]):
        rgba = [0.55, 0.55, 0.6, 1] if scene.obstacle_kind[episode, j] == 0 else [0.6, 0.45, 0.3, 1]
        world.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=scene.obstacle_half[episode, j], pos=scene.obstacle_pos[episode, j],
                       euler=[0, 0, scene.obstacle_yaw[episode, j]], rgba=rgba, contype=0, conaffinity=0)  # fmt: skip
    goal = int(scene.goal_object[episode, 0])
    palette = np.array([[0.85, 0.2, 0.2, 1], [0.2, 0.5, 0.85, 1], [0.2, 0.7, 0.3, 1], [0.9, 0.7, 0.1, 1],
                        [0.6, 0.3, 0.7, 1], [0.1, 0.7, 0.7, 1]])  # fmt: skip
    for j in range(len(names)):
        body = world.add_body(name=f"object_{j}", mocap=(j == goal), pos=scene.object_pos[episode, j],
                              euler=[0, 0, scene.object_yaw[episode, j]])  # fmt: skip
        body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=scene.object_half[episode, j], rgba=palette[j % 6],
                      contype=0, conaffinity=0)  # fmt: skip
    return spec.compile()


def write_navigation_video(path: Path, robot: str, outcome: dict, episode: int, vocab, config) -> int:
    """The robot's camera over one episode with the detection box and the states."""
    import cv2
    import mujoco

    from lovon_jax import robots

    scenes, trace, info = outcome["scenes"], outcome["trace"], outcome["infos"][episode]
    model = scene_model(robot, scenes, episode, info.object_names)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    home = data.qpos.copy()
    goal_mocap = model.body(f"object_{int(scenes.goal_object[episode, 0])}").mocapid[0]
    camera = robots.load_spec(robot).camera["name"]
    done = trace["done"][:, episode]
    steps = int(np.argmax(done)) if done.any() else len(done)
    steps = max(1, min(steps, round(config.video_seconds / outcome["env"].config.control_dt)))
    size = (config.video_width, config.video_height)
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 10.0, size)
    if not writer.isOpened():
        raise RuntimeError(f"OpenCV cannot write {path} (mp4v)")
    renderer = mujoco.Renderer(model, size[1], size[0])
    try:
        for t in range(steps):
            data.qpos[:] = _qpos(trace, t, episode, home)
            data.mocap_pos[goal_mocap] = trace["goal_pos"][t, episode]
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera=camera)
            frame = np.ascontiguousarray(renderer.render()[..., ::-1])
            writer.write(_annotate(frame, trace, t, episode, info, vocab))
    finally:
        renderer.close()
        writer.release()
    return steps


def _qpos(trace: dict, t: int, episode: int, home: np.ndarray) -> np.ndarray:
    if "qpos" in trace:
        return trace["qpos"][t, episode]
    x, y, yaw = trace["pose"][t, episode]
    w, qx, qy, qz = home[3:7]
    c, s = np.cos(yaw / 2), np.sin(yaw / 2)  # yaw (w=c, z=s) times the home orientation
    quat = [c * w - s * qz, c * qx - s * qy, c * qy + s * qx, c * qz + s * w]
    qpos = home.copy()
    qpos[:2], qpos[3:7] = (x, y), quat
    return qpos


def _annotate(frame, trace, t, episode, info, vocab):
    import cv2

    height, width = frame.shape[:2]
    cls = int(trace["detected_class"][t, episode])
    conf, cx, cy, w, h = trace["box"][t, episode] / 100.0
    if cls >= 0:
        x0, y0 = int((cx - w / 2) * width), int((cy - h / 2) * height)
        x1, y1 = int((cx + w / 2) * width), int((cy + h / 2) * height)
        cv2.rectangle(frame, (x0, y0), (x1, y1), (0, 255, 0), 2)
        cv2.putText(frame, f"{vocab.class_names[cls]} {conf:.2f}", (x0, max(12, y0 - 4)),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 255, 0), 1)  # fmt: skip
    subgoal = min(int(trace["subgoal"][t, episode]), len(info.instructions) - 2)
    state = rules.MISSION_STATES[int(trace["mission"][t, episode])]
    cv2.putText(frame, info.instructions[subgoal + 1][:48], (4, height - 20), cv2.FONT_HERSHEY_SIMPLEX, 0.33,
                (255, 255, 255), 1)  # fmt: skip
    cv2.putText(frame, f"t {t / 10:.1f} s  {state}", (4, height - 6), cv2.FONT_HERSHEY_SIMPLEX, 0.35, (255, 255, 0), 1)
    return frame


def try_navigation_video(out: Path, robot: str, scenario: str, outcome: dict, vocab, config) -> dict:
    """The video of the first episode, or why there is none (no OpenGL here)."""
    name = f"video_{scenario}.mp4"
    try:
        frames = write_navigation_video(out / name, robot, outcome, 0, vocab, config)
    except Exception as err:  # noqa: BLE001 - any GL or codec failure leaves the results intact
        return {"video": None, "video_error": f"{type(err).__name__}: {err}"}
    return {"video": name, "video_frames": frames}
