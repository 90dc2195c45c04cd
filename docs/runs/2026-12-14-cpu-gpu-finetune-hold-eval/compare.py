"""Held-out table: pretrained / 20-call (no hold) / 20-call with speed hold and tracking reward."""
import json, os
rows = {"pretrained": "docs/runs/2026-12-13-cpu-gpu-language-eval/go2-gpu-language-{s}.json",
        "ft20": "docs/runs/2026-12-13-cpu-gpu-finetune20-eval/go2-gpu-finetune20-{s}.json",
        "hold": "runs/gpu_ft_hold_eval/{s}/results.json"}
for s in ["static", "multigoal", "moving", "displaced", "pushed"]:
    out = []
    for name, pat in rows.items():
        p = pat.format(s=s)
        if not os.path.exists(p):
            out.append(f"{name}: -"); continue
        r = json.load(open(p))
        sr = r.get("tracking", {}) or {}
        srs = f" SR {sr.get('success_rate', sr.get('sr', float('nan'))):.2f}" if s == "moving" else ""
        ci = r["success_ci95"]
        out.append(f"{name}: {r['success_rate']:.2f} [{ci[0]:.2f},{ci[1]:.2f}] / {r['spl']:.3f} / {r['time_to_reach_s']:.1f}s"
                   f" coll {r['collisions_per_episode']:.2f} falls {r['falls_per_episode']:.2f} fs {r['false_successes']} v_err {r['speed_error_mps']:.3f}{srs}")
    print(s, " | ".join(out))
