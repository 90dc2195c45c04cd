"""Where the one-command Go2 (v1) loses its linear tracking, against the shipped Go2: the
push-0.5 eval's episodes (seed 0, 256, payloads -1 to 3 kg) with each episode's mean linear
error (m/s, after the first 1 s, until a fall), grouped by its command.
Usage (from the repository root, after eval.sh made /tmp/go2-onerun-p0.5):
    python docs/runs/2026-12-23-gpu-refine-one-run/error_by_command.py"""
import shutil
import sys
from pathlib import Path

import numpy as np
from lovon_jax.eval import locomotion as ev
from lovon_jax.envs.locomotion import make_env
from lovon_jax.runtime.locomotion_policy import load_policy

from lovon_jax import robots

RUN = Path("/tmp/go2-onerun-p0.5")  # v1's policy and its eval config (pushes <= 0.5 m/s)
SHIPPED = Path("/tmp/go2-shipped-p0.5")  # the shipped policy under the same config
if not SHIPPED.exists():
    shutil.copytree(RUN, SHIPPED)
    shutil.rmtree(SHIPPED / "policy")
    shutil.copytree("robots/go2/policy", SHIPPED / "policy")

GROUPS = {
    "standing": lambda c: np.abs(c).sum(-1) == 0,
    "turn on the spot": lambda c: (np.abs(c[:, :2]).sum(-1) == 0) & (c[:, 2] != 0),
    "forward vx > 0.1": lambda c: c[:, 0] > 0.1,
    "backwards vx < -0.1": lambda c: c[:, 0] < -0.1,
    "fast |vx| >= 0.6": lambda c: np.abs(c[:, 0]) >= 0.6,
    "side |vy| >= 0.2": lambda c: np.abs(c[:, 1]) >= 0.2,
    "turning |wz| >= 0.5": lambda c: np.abs(c[:, 2]) >= 0.5,
    "all": lambda c: np.ones(len(c), bool),
}

config = ev.LocomotionEvalConfig(episodes=256, seed=int(sys.argv[1]) if len(sys.argv) > 1 else 0)
rows = {}
for name, run in (("v1", RUN), ("shipped", SHIPPED)):
    source = ev.find_policy(run)
    env = make_env(source.robot, ev.eval_env_config(source.env, config))
    trajectory = ev.run_episodes(env, load_policy(source.policy_dir), config)
    mass = float(robots.load_model(source.robot).body_mass.sum())
    episodes = ev.tracking_metrics(trajectory, env.dt, round(config.settle_s / env.dt), mass)["per_episode"]
    error, command = episodes["lin_error"], episodes["command"]
    rows[name] = {g: error[f(command) & np.isfinite(error)] for g, f in GROUPS.items()}

print(f"seed {config.seed}: mean linear error (m/s) per episode group, v1 / shipped")
print("| commands | episodes | v1 | shipped |")
print("| --- | ---: | ---: | ---: |")
for g in GROUPS:
    a, b = rows["v1"][g], rows["shipped"][g]
    print(f"| {g} | {len(a)} | {a.mean():.3f} | {b.mean():.3f} |")
