"""Where a navigator fails under two Go2 walking policies: the same L2MM (a language run),
the same held-out scenes and noise, full physics; for each policy every failed episode with
how far it got (sub-goals succeeded), the mission state it ended in, its distance to the
target then, and how fast it walked when running against the command.
Usage: python nav_failures.py RUN SCENARIO EPISODES SEED POLICY_DIR [POLICY_DIR ...]
"""

from __future__ import annotations

import json
import sys
from collections import Counter
from pathlib import Path

import numpy as np

from lovon_jax import rules
from lovon_jax.eval.navigation import PolicyChoice, per_episode, run_episodes


def failures(run: str, scenario: str, episodes: int, seed: int, policy_dir: str) -> dict:
    out = run_episodes(PolicyChoice(run), "go2", "heldout", scenario, episodes, False, seed, policy_dir)
    arr, trace = per_episode(out), out["trace"]
    pose, motion, mission = trace["pose"], trace["motion"], trace["mission"]
    speed = np.linalg.norm(trace["velocity"][..., :2], axis=-1)
    yaw_rate = np.abs(np.diff(np.unwrap(pose[..., 2], axis=0), axis=0)) / out["env"].config.control_dt
    running = mission == rules.RUNNING
    searching = (mission == rules.SEARCHING_0) | (mission == rules.SEARCHING_1)
    rows = []
    for i in np.where(~arr["success"])[0]:
        last = int(np.argmax(trace["done"][:, i])) if trace["done"][:, i].any() else len(pose) - 1
        run_i = running[:last, i]
        rows.append({
            "episode": int(i), "subgoals": int(arr["num_subgoals"][i]), "succeeded": int(arr["successes"][i]),
            "false_successes": int(arr["false_successes"][i]), "falls": int(arr["falls"][i]),
            "collisions": int(arr["collisions"][i]), "end_step": last,
            "end_mission": rules.MISSION_STATES[int(mission[last, i])],
            "end_distance_m": round(float(np.linalg.norm(trace["goal_pos"][last, i, :2] - pose[last, i, :2])), 2),
            "running_share": round(float(run_i.mean()), 2),
            "searching_share": round(float(searching[:last, i].mean()), 2),
            "running_speed": round(float(speed[:last, i][run_i].mean()) if run_i.any() else 0.0, 3),
            "running_command": round(float(motion[:last, i, 0][run_i].mean()) if run_i.any() else 0.0, 3),
            "searching_yaw_rate": round(float(yaw_rate[:last, i][searching[:last, i]].mean())
                                        if searching[:last, i].any() else 0.0, 3),
        })  # fmt: skip
    all_running = running & (trace["done"] == 0)
    all_search = searching[:-1] & (trace["done"][:-1] == 0)
    return {"policy_dir": policy_dir, "success": float(arr["success"].mean()), "failed": rows,
            "end_missions": dict(Counter(r["end_mission"] for r in rows)),
            "running_speed_over_command": round(float(speed[all_running].mean() / motion[..., 0][all_running].mean()), 3),
            "searching_yaw_rate": round(float(yaw_rate[all_search].mean()), 3),
            "searching_command": round(float(np.abs(motion[:-1, :, 2][all_search]).mean()), 3),
            "wall_s": round(out["wall_s"], 1)}  # fmt: skip


def main(run: str, scenario: str, episodes: int, seed: int, policy_dirs: list[str]) -> None:
    results = {}
    for policy_dir in policy_dirs:
        r = failures(run, scenario, episodes, seed, policy_dir)
        results[policy_dir] = r
        print(policy_dir, "success", r["success"], "| ended in", r["end_missions"], "| running speed / command",
              r["running_speed_over_command"], "| search yaw rate", r["searching_yaw_rate"], "of",
              r["searching_command"], "| wall", r["wall_s"], "s", flush=True)  # fmt: skip
        for row in r["failed"]:
            print(" ", json.dumps(row), flush=True)
    Path(f"nav_failures_{scenario}_seed{seed}.json").write_text(json.dumps(results, indent=1) + "\n")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), sys.argv[5:])
