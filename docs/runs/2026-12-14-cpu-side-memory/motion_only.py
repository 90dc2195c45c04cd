"""The study's departures that change only the motion (the states stay the rules', so the
synthetic held-out state accuracy, which the rules label, cannot move): a 0.6 rad/s search
and facing the target in success, on moving scenes.

Usage: python motion_only.py [EPISODES] [SEED]   (held-out moving scenes, Go2, kinematic)
"""

from __future__ import annotations

import sys

from components import run_variants

VARIANTS = {
    "facing in success": {"side": False, "face_in_success": True},
    "search 0.6 rad/s, facing in success": {"side": False, "search_yaw_rate": 0.6, "face_in_success": True},
    "search 1.0 rad/s, facing in success": {"side": False, "search_yaw_rate": 1.0, "face_in_success": True},
}


def main(episodes: int, seed: int) -> None:
    run_variants(VARIANTS, ("moving", "multigoal", "displaced"), episodes, seed, f"motion_only_seed{seed}.json")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 100, int(sys.argv[2]) if len(sys.argv) > 2 else 0)
