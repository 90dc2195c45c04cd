"""The study's departures that change only the motion (the states stay the rules', so the
synthetic held-out state accuracy, which the rules label, cannot move): a 0.6 rad/s search
and facing the target in success, on moving scenes.

Usage: python motion_only.py [EPISODES] [SEED]   (held-out moving scenes, Go2, kinematic)
"""

from __future__ import annotations

import json
import sys

from lovon_jax.eval import metrics
from lovon_jax.eval.navigation import TRACKING_STEPS, per_episode, run_episodes
from side_memory import Choice, variant

VARIANTS = {
    "facing in success": {"side": False, "face_in_success": True},
    "search 0.6 rad/s, facing in success": {"side": False, "search_yaw_rate": 0.6, "face_in_success": True},
    "search 1.0 rad/s, facing in success": {"side": False, "search_yaw_rate": 1.0, "face_in_success": True},
}


def main(episodes: int, seed: int) -> None:
    rows = {}
    for scenario in ("moving", "multigoal", "displaced"):
        for name, kwargs in VARIANTS.items():
            outcome = run_episodes(Choice(variant(**kwargs)), "go2", "heldout", scenario, episodes, True, seed)
            arrays = per_episode(outcome)
            figures = metrics.navigation_metrics(arrays, outcome["env"].config.control_dt)
            row = {"success": figures["success_rate"], "spl": figures["spl"],
                   "time_to_reach_s": figures["time_to_reach_s"], "false_successes": figures["false_successes"]}
            if scenario == "moving":
                row["tracking_sr"] = metrics.tracking_protocol(
                    arrays["tracking_length"], min(TRACKING_STEPS, outcome["steps"]))["success_rate"]
            rows[f"{scenario} / {name}"] = row
            print(scenario, "/", name, json.dumps(row), flush=True)
    json.dump(rows, open(f"motion_only_seed{seed}.json", "w"), indent=1)


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 100, int(sys.argv[2]) if len(sys.argv) > 2 else 0)
