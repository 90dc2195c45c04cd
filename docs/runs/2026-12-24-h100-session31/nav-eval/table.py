"""The held-out table of README.md from the evals' results: python table.py"""
import json, os
from pathlib import Path
E = Path(__file__).parent  # the evals' results.json, kept here as NAME-results.json
def row(name):
    p = E / f"{name}-results.json"
    if not os.path.exists(p):
        return "—"
    r = json.load(open(p))
    lo, hi = r["success_ci95"]
    sr = f", SR {r['tracking']['success_rate']:.2f}" if r.get("tracking") else ""
    return (f"{r['success_rate']:.2f} [{lo:.2f}, {hi:.2f}] / {r['spl']:.3f} / {r['time_to_reach_s']:.1f} s"
            f"{sr}; falls {r['falls_per_episode']:.2f}, false {r['false_successes']}, speed err {r['speed_error_mps']:.3f}")
for sc, seeds in (("static", [0]), ("multigoal", [0]), ("moving", [0, 1]), ("displaced", [0]), ("pushed", [0])):
    for s in seeds:
        print(f"| {sc} (seed {s}) | {row(f'base-{sc}-s{s}')} | {row(f'ft-{sc}-s{s}')} |")
