"""Where the follow teacher loses a walking person with legs: for each held-out moving scene
(Go2, full physics, the shipped policy) whose Gym-Unreal track failed, the step its fatal
out-of-sector run began, and what held there (distance, bearing, the mission state, a fall),
against the same scenes on the kinematic base. Usage: python follow_failures.py [EPISODES] [SEED]
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from lovon_jax import rules
from lovon_jax.eval.navigation import TRACKING_STEPS, per_episode, run_episodes

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "2026-12-14-cpu-side-memory"))
from follow_teacher_check import follow_policy  # noqa: E402
from side_memory import Choice  # noqa: E402


def losses(kinematic: bool, episodes: int, seed: int) -> dict:
    out = run_episodes(Choice(follow_policy), "go2", "heldout", "moving", episodes, kinematic, seed)
    arr, trace, c = per_episode(out), out["trace"], out["env"].config
    to = trace["goal_pos"][..., :2] - trace["pose"][..., :2]
    dist = np.linalg.norm(to, axis=-1)
    bearing = np.arctan2(to[..., 1], to[..., 0]) - trace["pose"][..., 2]
    bearing = np.degrees(np.arctan2(np.sin(bearing), np.cos(bearing)))
    robot_speed = np.linalg.norm(trace["velocity"][..., :2], axis=-1)
    failed = np.where(arr["tracking_failed"] > 0)[0]
    rows = []
    for i in failed:
        start = min(max(int(arr["tracking_length"][i]) - c.tracking_lost_steps + 1, 0), len(dist) - 1)
        rows.append({"episode": int(i), "tracked_steps": int(arr["tracking_length"][i]),
                     "distance_m": round(float(dist[start, i]), 2), "bearing_deg": round(float(bearing[start, i])),
                     "mission": rules.MISSION_STATES[int(trace["mission"][start, i])],
                     "detected": bool(trace["box"][start, i, 0] > 0),
                     "robot_speed": round(float(robot_speed[max(start - 20, 0):start + 1, i].mean()), 2),
                     "fell": bool(arr["falls"][i] > 0)})  # fmt: skip
    falls = []
    for i in np.where(arr["falls"] > 0)[0]:  # the commands of the 2 s before each fall
        step = int(np.argmax(trace["done"][:, i])) if trace["done"][:, i].any() else len(dist) - 1
        before = trace["motion"][max(step - 20, 0):step + 1, i]
        falls.append({"episode": int(i), "step": step, "distance_m": round(float(dist[step, i]), 2),
                      "mission": rules.MISSION_STATES[int(trace["mission"][step, i])],
                      "mean_vx": round(float(before[:, 0].mean()), 2),
                      "max_abs_wz": round(float(np.abs(before[:, 2]).max()), 2),
                      "max_wz_change": round(float(np.abs(np.diff(before[:, 2])).max()), 2)})  # fmt: skip
    full = min(TRACKING_STEPS, out["steps"])  # the protocol's length: a track must last all of it
    short = (arr["tracking_length"] < full) & (arr["tracking_failed"] == 0)
    return {"failed": [int(i) for i in failed], "rows": rows,
            "ended_early_without_a_loss": [int(i) for i in np.where(short)[0]],
            "fell": [int(i) for i in np.where(arr["falls"] > 0)[0]], "falls": falls,
            "sr": float(np.mean(arr["tracking_length"] >= full))}


def main(episodes: int, seed: int) -> None:
    result = {mode: losses(mode == "kinematic", episodes, seed) for mode in ("kinematic", "physics")}
    only_physics = sorted(set(result["physics"]["failed"]) - set(result["kinematic"]["failed"]))
    result["lost_only_with_legs"] = only_physics
    for mode in ("kinematic", "physics"):
        r = result[mode]
        print(mode, "SR", r["sr"], "| lost out of the sector", len(r["failed"]), "| ended early without a loss",
              len(r["ended_early_without_a_loss"]), "| fell", len(r["fell"]), "of", episodes)
    print("lost only with legs:", len(only_physics))
    for row in result["physics"]["rows"] + result["physics"]["falls"]:
        print(json.dumps(row))
    Path(f"follow_failures_seed{seed}.json").write_text(json.dumps(result, indent=1) + "\n")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 100, int(sys.argv[2]) if len(sys.argv) > 2 else 0)
