"""Why held-out scenes fail: per failed episode, how close the robot came, how often it saw the target, its mission states, collisions and false successes. python static_failures.py POLICY SCENARIO SEED N"""
import sys, numpy as np
from lovon_jax.eval import navigation as ev
from lovon_jax import rules
policy, scenario, seed, n = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
choice = ev.PolicyChoice(policy)
out = ev.run_episodes(choice, "go2", "heldout", scenario, n, True, seed)
arr = ev.per_episode(out)
tr = out["trace"]
succ = arr["success"]
print(policy, scenario, "seed", seed, "success", succ.mean())
goal = tr["goal_pos"]; pose = tr["pose"]
for i in np.where(~succ.astype(bool))[0]:
    dist = np.linalg.norm(goal[:, i, :2] - pose[:, i, :2], axis=-1)
    det = tr["box"][:, i, 0] > 0.1
    m = tr["mission"][:, i]
    hist = np.bincount(m, minlength=4) / len(m)
    info = out["infos"][i] if isinstance(out["infos"], list) else None
    print(f"ep {i}: start {arr['start_distance'][i]:.1f} m, min dist {dist.min():.2f}, end {dist[-1]:.2f}, "
          f"seen {det.mean():.2f} first {np.argmax(det) if det.any() else -1}, "
          f"mission succ/s1/s0/run {np.round(hist,2)}, coll {arr['collisions'][i]:.0f}, false {arr['false_successes'][i]:.0f}, "
          f"searches {arr['searches'][i]:.0f}, last box {np.round(tr['box'][-1, i],2)}")
    if info is not None: print("   ", info.family, info.instructions)
