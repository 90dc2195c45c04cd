"""The packaged follow teacher (``envs.navigation.follow_teacher_labels``) as a policy against
the rules, on held-out moving scenes: kinematic (it should reproduce the study's last
combination) and with full physics (the shipped Go2 policy under it).

Usage: python follow_teacher_check.py kinematic|physics [EPISODES] [SEED]
"""

from __future__ import annotations

import json
import sys

from lovon_jax.envs import navigation as nav
from side_memory import measure


def follow_policy(obs):
    labels = nav.follow_teacher_labels(obs)
    return nav.NavAction(labels.motion, labels.mission_state, labels.search_state)


def main(mode: str, episodes: int, seed: int) -> None:
    rows = {}
    for name, fn in {"rules": nav.rules_policy, "follow teacher": follow_policy}.items():
        rows[name] = measure(fn, "moving", episodes, seed, kinematic=mode == "kinematic")
        print(mode, name, json.dumps(rows[name]), flush=True)
    json.dump(rows, open(f"follow_teacher_{mode}_seed{seed}.json", "w"), indent=1)


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 100, int(sys.argv[3]) if len(sys.argv) > 3 else 0)
