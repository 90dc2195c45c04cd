"""Why the follow teacher's tracks leave the Gym-Unreal sector with legs: for each held-out
moving scene whose track failed (Go2, full physics, the shipped policy), the fatal 50-step
run out of the sector split by cause (the person hidden behind an obstacle, beyond the
7.5 m range, or outside the 90-degree sector), with the mission states the robot was in and
its speed against the person's. Usage: python follow_losses.py [EPISODES] [SEED] [kinematic]
"""

from __future__ import annotations

import json
import sys
from collections import Counter
from pathlib import Path

import numpy as np

from lovon_jax import rules
from lovon_jax.envs import camera as cam
from lovon_jax.eval.navigation import per_episode, run_episodes

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "2026-12-14-cpu-side-memory"))
from follow_teacher_check import follow_policy  # noqa: E402
from side_memory import Choice  # noqa: E402


def hidden_share(scenes, i, goal, goal_xyz, cam_xyz):
    """[T] share of the goal's ray points hidden behind scene i's obstacles."""
    t = len(cam_xyz)
    obstacles = tuple(np.broadcast_to(o[i], (t,) + o[i].shape) for o in
                      (scenes.obstacle_pos, scenes.obstacle_half, scenes.obstacle_yaw, scenes.obstacle_valid))  # fmt: skip
    half = np.broadcast_to(scenes.object_half[i, goal], (t, 3))
    yaw = np.broadcast_to(scenes.object_yaw[i, goal], (t,))
    return cam.occlusion(cam_xyz, goal_xyz, half, yaw, obstacles, np)


def losses(episodes: int, seed: int, kinematic: bool) -> dict:
    out = run_episodes(Choice(follow_policy), "go2", "heldout", "moving", episodes, kinematic, seed)
    arr, trace, c, scenes = per_episode(out), out["trace"], out["env"].config, out["scenes"]
    mount = cam.camera_mount("go2")
    pose = trace["pose"]  # [T, B, 3] x, y, yaw
    cos, sin = np.cos(pose[..., 2]), np.sin(pose[..., 2])
    off = mount.heading_offset
    cam_xyz = np.stack([pose[..., 0] + cos * off[0] - sin * off[1], pose[..., 1] + sin * off[0] + cos * off[1],
                        np.full(pose.shape[:2], off[2])], -1)  # fmt: skip
    to = trace["goal_pos"][..., :2] - pose[..., :2]
    dist = np.linalg.norm(to, axis=-1)
    bearing = np.degrees(np.arctan2(np.sin(np.arctan2(to[..., 1], to[..., 0]) - pose[..., 2]),
                                    np.cos(np.arctan2(to[..., 1], to[..., 0]) - pose[..., 2])))  # fmt: skip
    speed = np.linalg.norm(trace["velocity"][..., :2], axis=-1)
    rows, causes = [], Counter()
    for i in np.where(arr["tracking_failed"] > 0)[0]:
        start = min(max(int(arr["tracking_length"][i]) - c.tracking_lost_steps + 1, 0), len(dist) - 1)
        window = slice(start, start + c.tracking_lost_steps)
        goal = int(scenes.goal_object[i, 0])
        hidden = hidden_share(scenes, i, goal, trace["goal_pos"][window, i], cam_xyz[window, i]) >= 1.0
        far = dist[window, i] > c.tracking_range
        wide = np.abs(bearing[window, i]) > c.tracking_sector_deg / 2
        cause = "hidden" if hidden.mean() >= 0.5 else "range" if far.mean() >= 0.5 else "sector" if wide.mean() >= 0.5 else "mixed"
        causes[cause] += 1
        missions = Counter(rules.MISSION_STATES[int(m)] for m in trace["mission"][window, i])
        rows.append({"episode": int(i), "start_step": start, "cause": cause,
                     "hidden_steps": int(hidden.sum()), "beyond_range_steps": int(far.sum()),
                     "outside_angle_steps": int(wide.sum()),
                     "distance_m": [round(float(dist[start, i]), 2), round(float(dist[window, i][-1]), 2)],
                     "bearing_deg": [round(float(bearing[start, i])), round(float(bearing[window, i][-1]))],
                     "missions": dict(missions), "fell": bool(arr["falls"][i] > 0),
                     "robot_speed": round(float(speed[window, i].mean()), 2),
                     "person_speed": round(float(scenes.move_speed[i]), 2),
                     "instructed": round(float(scenes.speed_c[i, 0]) / 100, 2)})  # fmt: skip
    full = min(500, out["steps"])
    return {"sr": float(np.mean(arr["tracking_length"] >= full)), "causes": dict(causes), "rows": rows,
            "fell": [int(i) for i in np.where(arr["falls"] > 0)[0]]}


def main(episodes: int, seed: int, kinematic: bool) -> None:
    result = losses(episodes, seed, kinematic)
    mode = "kinematic" if kinematic else "physics"
    print(mode, "seed", seed, "SR", result["sr"], "| causes", result["causes"], "| fell", len(result["fell"]))
    for row in result["rows"]:
        print(json.dumps(row))
    Path(f"follow_losses_{mode}_seed{seed}.json").write_text(json.dumps(result, indent=1) + "\n")


if __name__ == "__main__":
    args = sys.argv[1:]
    main(int(args[0]) if args else 100, int(args[1]) if len(args) > 1 else 0, "kinematic" in args)
