"""The locomotion eval's outputs: the tracking plot, the video and report.md."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

PLOT_FILE = "tracking.png"
VIDEO_FILE = "locomotion.mp4"

# Issue 3's targets (benchmarks, not test assertions): linear-velocity error m/s,
# yaw-rate error rad/s, fall rate (with pushes).
TARGETS = {
    "go2": {"lin_vel_error_m_s": 0.10, "yaw_rate_error_rad_s": 0.15, "fall_rate": 0.01},
    "b2": {"lin_vel_error_m_s": 0.10, "yaw_rate_error_rad_s": 0.15, "fall_rate": 0.01},
    "h1_2": {"lin_vel_error_m_s": 0.15, "fall_rate": 0.02},
}


def write_plot(
    path: Path, metrics: dict, trajectory: dict, dt: float, robot: str
) -> None:
    """Commanded vs achieved (vx, vy, wz) per episode, and episode 0 over time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    episode = metrics["per_episode"]
    fig, axes = plt.subplots(1, 4, figsize=(17, 4.2))
    labels = ("vx (m/s)", "vy (m/s)", "wz (rad/s)")
    fell = episode["fell"]
    for i, (ax, label) in enumerate(zip(axes[:3], labels)):
        commanded, achieved = episode["command"][:, i], episode["achieved"][:, i]
        ax.scatter(commanded[~fell], achieved[~fell], s=12, label="walked")
        ax.scatter(commanded[fell], achieved[fell], s=18, marker="x", label="fell")
        low = float(np.nanmin([commanded.min(), np.nanmin(achieved, initial=0.0)]))
        high = float(np.nanmax([commanded.max(), np.nanmax(achieved, initial=0.0)]))
        ax.plot([low, high], [low, high], "k--", lw=0.8)
        ax.set(xlabel=f"commanded {label}", ylabel=f"achieved {label}")
    axes[0].legend()
    time = dt * np.arange(1, trajectory["command"].shape[0] + 1)
    ax = axes[3]
    ax.plot(time, trajectory["command"][:, 0, 0], "C0--", label="vx cmd")
    ax.plot(time, trajectory["lin_vel_xy"][:, 0, 0], "C0", label="vx")
    ax.plot(time, trajectory["command"][:, 0, 2], "C1--", label="wz cmd")
    ax.plot(time, trajectory["yaw_rate"][:, 0], "C1", label="wz")
    ended = np.flatnonzero(trajectory["terminated"][:, 0])
    if ended.size:
        ax.axvline(time[ended[0]], color="k", lw=0.8, label="fall")
    ax.set(xlabel="time (s)", title="episode 0")
    ax.legend(fontsize=8)
    fig.suptitle(f"{robot}: commanded vs achieved velocity (means after settling)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def write_video(
    path: Path,
    robot: str,
    qpos: np.ndarray,
    dt: float,
    fps: int,
    size: tuple[int, int],
) -> int:
    """Replays qpos [T, nq] on plain MuJoCo with a tracking camera, as mp4.

    Args:
        path: the .mp4 file.
        robot: the robot's name.
        qpos: [T, nq] one pose per control step of ``dt`` s.
        fps: frames per second (every round(1 / (fps dt))-th pose is drawn).
        size: (width, height) in pixels.

    Returns:
        The number of frames written.

    Raises:
        lovon_jax.runtime.mujoco_robot.RenderError: no OpenGL context.
        RuntimeError: OpenCV cannot write the file.
    """
    import cv2

    from lovon_jax.runtime.mujoco_robot import TRACKING_CAMERA, MujocoRobot

    stride = max(1, round(1.0 / (fps * dt)))
    with MujocoRobot(robot) as sim:
        frames = []
        for q in qpos[::stride]:
            sim.reset(qpos=q)
            frames.append(sim.render(TRACKING_CAMERA, *size)[..., ::-1])  # BGR
    writer = cv2.VideoWriter(
        str(path), cv2.VideoWriter_fourcc(*"mp4v"), 1.0 / (stride * dt), size
    )
    if not writer.isOpened():
        raise RuntimeError(f"OpenCV cannot write {path} (mp4v)")
    try:
        for frame in frames:
            writer.write(np.ascontiguousarray(frame))
    finally:
        writer.release()
    return len(frames)


def _cell(value: Any, digits: int = 3) -> str:
    return "n/a" if value is None else f"{value:.{digits}f}"


def markdown_report(results: dict) -> str:
    """The report.md text: the figures, the issue's targets, the plot and video."""
    m, targets = results["metrics"], TARGETS.get(results["robot"], {})
    rows = [
        ("linear-velocity error (m/s)", "lin_vel_error_m_s"),
        ("  vx error (m/s)", "vx_error_m_s"),
        ("  vy error (m/s)", "vy_error_m_s"),
        ("yaw-rate error (rad/s)", "yaw_rate_error_rad_s"),
        ("fall rate", "fall_rate"),
        ("non-finite rate", "nonfinite_rate"),
        ("energy per metre (J/m)", "energy_per_m_J"),
        ("cost of transport", "cost_of_transport"),
        ("mean distance (m)", "distance_m_mean"),
    ]
    lines = [
        f"# Locomotion eval: {results['robot']}",
        "",
        (
            f"Policy `{results['policy']}`; {results['episodes']} episodes of "
            f"{results['seconds']:g} s (seed {results['seed']}), one random command each "
            f"({m['standing_episodes']} standing), pushes "
            f"{'on' if results['pushes'] else 'off'}; errors after the first "
            f"{results['settle_s']:g} s, until a fall."
        ),
        "",
        "| figure | value | target (issue 3) |",
        "| --- | --- | --- |",
    ]
    for label, key in rows:
        target = targets.get(key)
        lines.append(
            f"| {label} | {_cell(m[key])} | {'' if target is None else f'<= {target:g}'} |"
        )
    lines += _sweep_lines(results)
    lines += _fall_lines(results.get("falls", []))
    if results.get("falls"):
        lines += _condition_lines(results["falls_by_condition"])
    lines += ["", f"![commanded vs achieved]({PLOT_FILE})", ""]
    if results.get("video"):
        lines.append(
            f"Video (episode 0, tracking camera): [{VIDEO_FILE}]({VIDEO_FILE})"
        )
    else:
        lines.append(f"No video: {results.get('video_error', 'disabled')}")
    return "\n".join(lines) + "\n"


def _sweep_lines(results: dict) -> list[str]:
    if not results.get("sweep"):
        return []
    lines = [
        "",
        (
            f"Plain MuJoCo (no noise, no randomisation, no pushes), one command for "
            f"{results['sweep_seconds']:g} s from the home pose, the mean after "
            f"{results['sweep_settle_s']:g} s:"
        ),
        "",
        "| command (vx, vy, wz) | achieved (vx, vy, wz) | largest error | fell |",
        "| --- | --- | --- | --- |",
    ]
    for row in results["sweep"]:
        error = max(abs(a - c) for a, c in zip(row["achieved"], row["command"]))
        command = ", ".join(f"{c:+.2f}" for c in row["command"])
        achieved = ", ".join(f"{a:+.2f}" for a in row["achieved"])
        lines.append(
            f"| {command} | {achieved} | {error:.2f} | {'yes' if row['fell'] else ''} |"
        )
    return lines


_CONDITION_LABELS = {"added_base_mass_kg": "payload (kg)", "friction_scale": "friction scale"}


def _condition_lines(split: dict[str, list[dict]]) -> list[str]:
    """Fall rate by thirds of each randomised condition (the episodes sorted by it)."""
    lines = ["", "Fall rate by thirds of the episodes, sorted by each randomised condition:", "",
             "| condition | low third | middle third | high third |", "| --- | ---: | ---: | ---: |"]  # fmt: skip
    for name, thirds in split.items():
        cells = [f"{t['fall_rate']:.1%} ({t['from']:.2f} to {t['to']:.2f})" for t in thirds]
        lines.append(f"| {_CONDITION_LABELS.get(name, name)} | " + " | ".join(cells) + " |")
    return lines


def _fall_lines(falls: list[dict], shown: int = 20) -> list[str]:
    """The episodes that fell, with their commands and conditions (the first ``shown``)."""
    if not falls:
        return []
    lines = ["", f"Falls ({len(falls)}):", "",
             "| episode | vx (m/s) | vy (m/s) | wz (rad/s) | at (s) | friction scale | payload (kg) |",
             "| ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]  # fmt: skip
    for fall in falls[:shown]:
        vx, vy, wz = fall["command"]
        lines.append(f"| {fall['episode']} | {vx:.2f} | {vy:.2f} | {wz:.2f} | {fall['at_s']:.2f} "
                     f"| {fall['friction_scale']:.2f} | {fall['added_base_mass_kg']:.1f} |")  # fmt: skip
    if len(falls) > shown:
        lines.append(f"| ... {len(falls) - shown} more in locomotion_eval.json | | | | | | |")
    return lines
