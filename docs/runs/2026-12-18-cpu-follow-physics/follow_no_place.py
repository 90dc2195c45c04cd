"""Are the follow teacher's falls with legs caused by the env's handling of a step into an
obstacle (``PhysicsBase.place`` moves the MJX base to where it slid and stops it in x, y)?
Here that handling is switched off, so the base walks through obstacles (MJX has none: they
live in the navigation env), on the same held-out moving scenes. A diagnosis, not a mode of
the env. Usage: python follow_no_place.py [EPISODES] [SEED]
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from lovon_jax.envs import navigation_physics

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "2026-12-14-cpu-side-memory"))
from side_memory import measure  # noqa: E402
from follow_teacher_check import follow_policy  # noqa: E402


def main(episodes: int, seed: int) -> None:
    navigation_physics.PhysicsBase.place = lambda self, state, pose, blocked: state
    row = measure(follow_policy, "moving", episodes, seed, kinematic=False)
    print("no place", json.dumps(row), flush=True)
    Path(f"follow_no_place_seed{seed}.json").write_text(json.dumps(row, indent=1) + "\n")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 100, int(sys.argv[2]) if len(sys.argv) > 2 else 0)
