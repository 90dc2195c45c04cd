"""Which of the study's departures from the rules help following and which cost the other
tasks: each on its own over side memory, and combinations, on multigoal, displaced and
moving (the all-scenarios run showed the whole variant losing on the first two).

Usage: python components.py [EPISODES] [SEED]   (held-out scenes, Go2, kinematic)
"""

from __future__ import annotations

import json
import sys

from lovon_jax.eval import metrics
from lovon_jax.eval.navigation import TRACKING_STEPS, per_episode, run_episodes
from side_memory import Choice, variant

VARIANTS = {
    "side memory": {},
    "side memory, search 0.6 rad/s": {"search_yaw_rate": 0.6},
    "side memory, facing in success": {"face_in_success": True},
    "side memory, search towards a seen box": {"search_towards_box": True},
    "side memory, facing, towards": {"face_in_success": True, "search_towards_box": True},
    "side memory, search 0.6 rad/s, facing, towards": {"search_yaw_rate": 0.6, "face_in_success": True,
                                                       "search_towards_box": True},
}


def main(episodes: int, seed: int) -> None:
    rows = {}
    for scenario in ("multigoal", "displaced", "moving"):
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
    json.dump(rows, open(f"components_seed{seed}.json", "w"), indent=1)


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 100, int(sys.argv[2]) if len(sys.argv) > 2 else 0)
