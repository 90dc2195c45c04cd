"""Why moving-target tracks are lost (Gym-Unreal protocol): for every episode whose track failed,
the step the fatal out-of-sector run began and what held then: distance, bearing, occlusion
(no detection while inside sector/range), the policy's mission state, the person's and robot's speeds.
python moving_failures.py POLICY SEED N"""
import sys, numpy as np
from lovon_jax.eval import navigation as ev
from lovon_jax import rules
policy, seed, n = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
import dataclasses
from lovon_jax.envs import navigation as nav
from lovon_jax import executor as ex
if len(sys.argv) > 4:  # rearm_off_centre_c
    _make = nav.make_nav_env
    nav.make_nav_env = lambda robot, cfg, *a, **k: _make(robot, dataclasses.replace(
        cfg, executor=dataclasses.replace(cfg.executor, rearm_off_centre_c=int(sys.argv[4]))), *a, **k)
choice = ev.PolicyChoice(policy)
out = ev.run_episodes(choice, "go2", "heldout", "moving", n, True, seed)
arr = ev.per_episode(out)
tr = out["trace"]
env = out["env"]; c = env.config
failed = arr["tracking_failed"] > 0
print(policy, "seed", seed, "success", arr["success"].mean(), "SR", 1 - failed.mean(),
      "tracking_length mean", arr["tracking_length"].mean())
pose, goal = tr["pose"], tr["goal_pos"]
to = goal[..., :2] - pose[..., :2]
dist = np.linalg.norm(to, axis=-1)
bearing = np.arctan2(to[..., 1], to[..., 0]) - pose[..., 2]
bearing = np.arctan2(np.sin(bearing), np.cos(bearing))
sector = np.radians(c.tracking_sector_deg) / 2
geo_in = (np.abs(bearing) <= sector) & (dist <= c.tracking_range)
det = tr["box"][..., 0] > 0
gspeed = np.linalg.norm(np.diff(goal[..., :2], axis=0), axis=-1) / c.control_dt
rspeed = np.linalg.norm(tr["velocity"][..., :2], axis=-1)
causes = {}
for i in np.where(failed)[0]:
    L = int(arr["tracking_length"][i])  # steps until the failure was declared (the lost run included)
    start = max(L - c.tracking_lost_steps + 1, 0)  # the fatal run's first step
    s = min(start, len(dist) - 1)
    m = tr["mission"][s, i]
    if dist[s, i] > c.tracking_range: cause = "range"
    elif np.abs(bearing[s, i]) > sector: cause = "bearing"
    else: cause = "occluded"
    causes[cause] = causes.get(cause, 0) + 1
    window = slice(max(s - 20, 0), s + 1)
    print(f"ep {i}: tracked {L} steps; at loss: dist {dist[s,i]:.2f} bearing {np.degrees(bearing[s,i]):.0f} deg "
          f"det {det[s,i]} mission {rules.MISSION_STATES[m]} | before (20 steps): missions "
          f"{np.bincount(tr['mission'][window, i], minlength=4)} person {gspeed[max(s-20,0):s, i].mean():.2f} m/s "
          f"robot {rspeed[window, i].mean():.2f} m/s min dist {dist[window, i].min():.2f} | "
          f"after: missions {np.bincount(tr['mission'][s:s+50, i], minlength=4)} det {det[s:s+50, i].mean():.2f} "
          f"geo_in {geo_in[s:s+50, i].mean():.2f} cause {cause}")
print("causes", causes)
