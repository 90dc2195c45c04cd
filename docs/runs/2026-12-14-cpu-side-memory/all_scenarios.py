"""The rules against the study's last variant (side memory, search at 0.6 rad/s, centring
gain 4, facing the person in success, a search turning towards a seen box) on every
scenario: does what helps following hurt the other tasks?

Usage: python all_scenarios.py [EPISODES] [SEED]   (held-out scenes, Go2, kinematic)
"""

from __future__ import annotations

import json
import sys

from lovon_jax.envs import navigation as nav
from side_memory import measure, variant

SCENARIOS = ("static", "multigoal", "moving", "displaced", "pushed")


def main(episodes: int, seed: int) -> None:
    variants = {"rules": nav.rules_policy,
                "follow variant": variant(search_yaw_rate=0.6, centring_gain=4.0, face_in_success=True,
                                          search_towards_box=True)}
    rows = {}
    for scenario in SCENARIOS:
        for name, fn in variants.items():
            row = measure(fn, scenario, episodes, seed)
            rows[f"{scenario} / {name}"] = row
            print(scenario, name, json.dumps(row), flush=True)
    json.dump(rows, open(f"all_scenarios_seed{seed}.json", "w"), indent=1)


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 100, int(sys.argv[2]) if len(sys.argv) > 2 else 0)
