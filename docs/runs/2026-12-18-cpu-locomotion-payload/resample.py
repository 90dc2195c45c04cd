"""Fall rate of a shipped locomotion policy when the command changes every few seconds
(the navigation env's L2MM changes it every step), against one command per episode.
Usage: python resample.py ROBOT [EPISODES] [SEED]"""
import dataclasses, json, sys
from lovon_jax.eval import locomotion as ev
from lovon_jax.envs.locomotion import make_env
from lovon_jax.runtime.locomotion_policy import load_policy
from lovon_jax import robots

robot = sys.argv[1]; episodes = int(sys.argv[2]) if len(sys.argv) > 2 else 256
seed = int(sys.argv[3]) if len(sys.argv) > 3 else 0
source = ev.find_policy(None, robot)
policy = load_policy(source.policy_dir)
mass = float(robots.load_model(robot).body_mass.sum())
rows = {}
for every_s in (10.0, 2.0, 0.5):
    for pushes in (False, True):
        config = ev.LocomotionEvalConfig(episodes=episodes, seed=seed, pushes=pushes, video_seconds=0)
        env_cfg = dataclasses.replace(ev.eval_env_config(source.env, config), command_resample_s=every_s)
        env = make_env(robot, env_cfg)
        m = ev.tracking_metrics(ev.run_episodes(env, policy, config), env.dt, round(config.settle_s / env.dt), mass)
        key = f"command every {every_s} s, pushes {'<= %.2f m/s' % env_cfg.push_max_speed if pushes else 'none'}"
        rows[key] = {k: m[k] for k in ("fall_rate", "lin_vel_error_m_s", "yaw_rate_error_rad_s")}
        print(robot, key, json.dumps(rows[key]), flush=True)
json.dump(rows, open(f"resample_{robot}_seed{seed}.json", "w"), indent=1)
