"""One held-out eval, with the blur gate's hold limit (after) or without it (before)."""
import sys
from lovon_jax.perception import blur
side, policy, scenario, out = sys.argv[1:]
if side == "before":
    _gate = blur.blur_gate
    blur.blur_gate = lambda s, d, sh, th, mh, xp: _gate(s, d, sh, th, 10**9, xp)
from lovon_jax.eval import navigation as ev
r = ev.evaluate_navigation(policy, "go2", "heldout", scenario, 100, True, 0, out, config=ev.NavEvalConfig(video=False))
print(side, policy.split("/")[-2] if "/" in policy else policy, scenario, r["success_rate"], round(r["spl"], 3), round(r["time_to_reach_s"], 1), r.get("tracking", {}).get("success_rate", ""), flush=True)
