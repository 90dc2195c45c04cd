"""A walking policy on plain MuJoCo (the runtime's CPU robot), one command at a time.

Each command runs 10 s from the home keyframe; the figure is the mean achieved forward,
sideways and yaw velocity over the last 8 s (base frame), and whether the robot fell.
This is the check docs/locomotion.md's table of shipped policies reports.

Usage: python benchmarks/plain_mujoco_commands.py POLICY_DIR [POLICY_DIR ...]
"""

from __future__ import annotations

import sys

import numpy as np

from lovon_jax.runtime.mujoco_robot import MujocoRobot

COMMANDS = [(0.5, 0.0, 0.0), (0.8, 0.0, 0.0), (-0.5, 0.0, 0.0), (0.0, 0.3, 0.0),
            (0.0, 0.0, 0.3), (0.0, 0.0, 0.6), (0.0, 0.0, -0.8)]  # fmt: skip
SECONDS, SETTLE_S = 10.0, 2.0


def run_command(robot: MujocoRobot, command: tuple[float, float, float]) -> tuple[np.ndarray, bool]:
    robot.reset()
    robot.set_command(*command)
    steps = round(SECONDS / robot.control_dt)
    achieved, fell = [], False
    for i in range(steps):
        state = robot.step()
        fell |= state.fallen
        if i * robot.control_dt >= SETTLE_S:
            achieved.append([state.lin_vel[0], state.lin_vel[1], state.ang_vel[2]])
    return np.mean(achieved, axis=0), fell


def main(policy_dirs: list[str]) -> None:
    for policy_dir in policy_dirs:
        with MujocoRobot.from_policy_dir(policy_dir) as robot:
            print(policy_dir)
            for command in COMMANDS:
                mean, fell = run_command(robot, command)
                print(f"  command {command} -> vx {mean[0]:+.2f} vy {mean[1]:+.2f} wz {mean[2]:+.2f}"
                      f"{'  FELL' if fell else ''}")


if __name__ == "__main__":
    main(sys.argv[1:])
