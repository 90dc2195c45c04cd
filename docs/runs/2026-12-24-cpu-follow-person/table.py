"""The held-out table of this record: session 28's rules- and follow-labelled runs beside this
session's person-only run (relabel.py) and the cpu preset as it now is. Run from the repository root."""
import json
import os

RUNS = {"rules": "runs/s28/fl/eval-rules", "follow": "runs/s28/fl/eval-follow",
        "person only": "runs/s29/fp/eval-person", "cpu preset now": "runs/s29/fp2/eval-cpu"}
for scenario in ["moving-physics", "moving-physics-s1", "moving", "static", "multigoal", "displaced", "pushed"]:
    for name, prefix in RUNS.items():
        path = f"{prefix}-{scenario}/results.json"
        if not os.path.exists(path):
            continue
        d = json.load(open(path))
        t = d.get("tracking") or {}
        print(f"| {scenario} | {name} | {d['success_rate']:.2f} | {d['spl']:.3f} | {d['time_to_reach_s']:.1f} | "
              f"{d['false_successes']} | {d['collisions_per_episode']:.2f} | {d.get('falls_per_episode', 0):.2f} | "
              + (f"{t['episode_length']:.1f} / {t['success_rate']:.2f} |" if t else "— |"))
