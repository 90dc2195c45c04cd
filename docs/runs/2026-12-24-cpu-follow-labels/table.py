import json, os
rows = []
for S in ["moving", "moving-physics", "moving-physics-s1", "static", "multigoal", "displaced", "pushed"]:
    for R in ["rules", "follow"]:
        p = f"runs/s28/fl/eval-{R}-{S}/results.json"
        if not os.path.exists(p): continue
        d = json.load(open(p)); t = d.get("tracking") or {}
        print(f"| {S} | {R} | {d['success_rate']:.2f} | {d['spl']:.3f} | {d['time_to_reach_s']:.1f} | {d['collisions_per_episode']:.2f} | {d.get('falls_per_episode', 0):.2f} | "
              + (f"{t['episode_length']:.1f} / {t['success_rate']:.2f} |" if t else "— |"))
