"""One held-out eval (Go2, kinematic, 100 episodes, seed 0, no video): python slide_eval.py POLICY SCENARIO OUT"""
import sys
from lovon_jax.eval import navigation as ev
policy, scenario, out = sys.argv[1:]
r = ev.evaluate_navigation(policy, "go2", "heldout", scenario, 100, True, 0, out, config=ev.NavEvalConfig(video=False))
print(policy, scenario, r["success_rate"], round(r["spl"], 3), round(r["time_to_reach_s"], 1),
      round(r["collisions_per_episode"], 2), r.get("tracking", {}).get("success_rate", ""), flush=True)
