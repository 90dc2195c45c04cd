"""Slow turns on the spot on plain MuJoCo, both ways: the search's 0.3 rad/s and 0.2 below
it, 10 s from the home keyframe, the mean over the last 8 s (benchmarks/plain_mujoco_commands.py's
protocol). Usage: python slow_turns.py POLICY_DIR [POLICY_DIR ...] (from the repository root)
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "benchmarks"))
from plain_mujoco_commands import run_command  # noqa: E402

from lovon_jax.runtime.mujoco_robot import MujocoRobot  # noqa: E402

COMMANDS = [(0, 0, -0.3), (0, 0, 0.3), (0, 0, -0.2), (0, 0, 0.2), (0, 0, -0.5), (0.02, 0, -0.3), (0.05, 0, 0.3)]

for policy_dir in sys.argv[1:]:
    with MujocoRobot.from_policy_dir(policy_dir) as robot:
        print(policy_dir)
        for command in COMMANDS:
            mean, fell = run_command(robot, command)
            print(f"  {command} -> vx {mean[0]:+.3f} vy {mean[1]:+.3f} wz {mean[2]:+.3f}{' FELL' if fell else ''}")
