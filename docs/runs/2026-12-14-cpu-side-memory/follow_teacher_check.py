"""The packaged follow teacher (``envs.navigation.follow_teacher_labels``) as a policy against
the rules, on held-out moving scenes: kinematic (it should reproduce the study's last
combination) and with full physics (the shipped Go2 policy under it).

Usage: python follow_teacher_check.py kinematic|physics [EPISODES] [SEED]
"""

from __future__ import annotations

import json
import sys

from lovon_jax.envs import navigation as nav
from lovon_jax.eval import metrics
from lovon_jax.eval.navigation import TRACKING_STEPS, per_episode, run_episodes
from side_memory import Choice


def follow_policy(obs):
    labels = nav.follow_teacher_labels(obs)
    return nav.NavAction(labels.motion, labels.mission_state, labels.search_state)


def main(mode: str, episodes: int, seed: int) -> None:
    rows = {}
    for name, fn in {"rules": nav.rules_policy, "follow teacher": follow_policy}.items():
        outcome = run_episodes(Choice(fn), "go2", "heldout", "moving", episodes, mode == "kinematic", seed)
        arrays = per_episode(outcome)
        figures = metrics.navigation_metrics(arrays, outcome["env"].config.control_dt)
        tracking = metrics.tracking_protocol(arrays["tracking_length"], min(TRACKING_STEPS, outcome["steps"]))
        rows[name] = {"success": figures["success_rate"], "spl": figures["spl"],
                      "time_to_reach_s": figures["time_to_reach_s"], "falls": figures["falls_per_episode"],
                      "tracking_el": tracking["episode_length"], "tracking_sr": tracking["success_rate"]}
        print(mode, name, json.dumps(rows[name]), flush=True)
    json.dump(rows, open(f"follow_teacher_{mode}_seed{seed}.json", "w"), indent=1)


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 100, int(sys.argv[3]) if len(sys.argv) > 3 else 0)
