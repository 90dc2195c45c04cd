"""The rules against the study's last variant (side memory, search at 0.6 rad/s, centring
gain 4, facing the person in success, a search turning towards a seen box) on every
scenario: does what helps following hurt the other tasks?

Usage: python all_scenarios.py [EPISODES] [SEED]   (held-out scenes, Go2, kinematic)
"""

from __future__ import annotations

import json
import sys

from lovon_jax.envs import navigation as nav
from lovon_jax.eval import metrics
from lovon_jax.eval.navigation import TRACKING_STEPS, per_episode, run_episodes
from side_memory import Choice, variant

SCENARIOS = ("static", "multigoal", "moving", "displaced", "pushed")


def main(episodes: int, seed: int) -> None:
    variants = {"rules": nav.rules_policy,
                "follow variant": variant(search_yaw_rate=0.6, centring_gain=4.0, face_in_success=True,
                                          search_towards_box=True)}
    rows = {}
    for scenario in SCENARIOS:
        for name, fn in variants.items():
            outcome = run_episodes(Choice(fn), "go2", "heldout", scenario, episodes, True, seed)
            arrays = per_episode(outcome)
            figures = metrics.navigation_metrics(arrays, outcome["env"].config.control_dt)
            row = {"success": figures["success_rate"], "spl": figures["spl"],
                   "time_to_reach_s": figures["time_to_reach_s"], "n_searches": figures["n_searches"],
                   "collisions": figures["collisions_per_episode"], "false_successes": figures["false_successes"]}
            if scenario == "moving":
                row["tracking_sr"] = metrics.tracking_protocol(
                    arrays["tracking_length"], min(TRACKING_STEPS, outcome["steps"]))["success_rate"]
            rows[f"{scenario} / {name}"] = row
            print(scenario, name, json.dumps(row), flush=True)
    json.dump(rows, open(f"all_scenarios_seed{seed}.json", "w"), indent=1)


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 100, int(sys.argv[2]) if len(sys.argv) > 2 else 0)
