"""Which of the study's departures from the rules help following and which cost the other
tasks: each on its own over side memory, and combinations, on multigoal, displaced and
moving (the all-scenarios run showed the whole variant losing on the first two).

Usage: python components.py [EPISODES] [SEED]   (held-out scenes, Go2, kinematic)
"""

from __future__ import annotations

import json
import sys

from side_memory import measure, variant

VARIANTS = {
    "side memory": {},
    "side memory, search 0.6 rad/s": {"search_yaw_rate": 0.6},
    "side memory, facing in success": {"face_in_success": True},
    "side memory, search towards a seen box": {"search_towards_box": True},
    "side memory, facing, towards": {"face_in_success": True, "search_towards_box": True},
    "side memory, search 0.6 rad/s, facing, towards": {"search_yaw_rate": 0.6, "face_in_success": True,
                                                       "search_towards_box": True},
}


def run_variants(variants: dict, scenarios: tuple[str, ...], episodes: int, seed: int, out: str) -> None:
    """Each variant (``variant`` keyword arguments) on each scenario; prints and writes ``out``."""
    rows = {}
    for scenario in scenarios:
        for name, kwargs in variants.items():
            rows[f"{scenario} / {name}"] = measure(variant(**kwargs), scenario, episodes, seed)
            print(scenario, "/", name, json.dumps(rows[f"{scenario} / {name}"]), flush=True)
    json.dump(rows, open(out, "w"), indent=1)


def main(episodes: int, seed: int) -> None:
    run_variants(VARIANTS, ("multigoal", "displaced", "moving"), episodes, seed, f"components_seed{seed}.json")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 100, int(sys.argv[2]) if len(sys.argv) > 2 else 0)
