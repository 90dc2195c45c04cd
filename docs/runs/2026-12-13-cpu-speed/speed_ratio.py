"""Does a policy walk at the instructed speed? Mean and median forward command / instructed speed in running steps (input state running), and the rule teacher's on the same states. python speed_ratio.py POLICY SCENARIO (held-out, Go2, kinematic, 100 episodes, seed 0)"""
import sys, numpy as np
from lovon_jax.eval import navigation as ev
from lovon_jax import rules
policy, scenario = sys.argv[1], sys.argv[2]
choice = ev.PolicyChoice(policy)
out = ev.run_episodes(choice, "go2", "heldout", scenario, 100, True, 0)
tr, sc = out["trace"], out["scenes"]
k = np.clip(tr["subgoal"], 0, sc.speed_c.shape[1] - 1)  # [T, B]
speed = np.take_along_axis(np.asarray(sc.speed_c).T, k, 0) / 100.0  # [T, B]
running = (tr["mission"] == rules.RUNNING) & ~tr["done"]  # input state: the motion label follows it
vx = tr["motion"][..., 0]
print(policy, scenario, "ratio vx/instructed while running: mean %.3f, median %.3f" % (
    (vx[running] / speed[running]).mean(), np.median(vx[running] / speed[running])),
    "teacher %.3f" % (tr["teacher_motion"][..., 0][running] / speed[running]).mean())
