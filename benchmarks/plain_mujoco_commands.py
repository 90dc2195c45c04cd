"""A walking policy on plain MuJoCo (the runtime's CPU robot), one command at a time.

Each command of ``lovon_jax.eval.locomotion.SWEEP_COMMANDS`` runs 10 s from the home
keyframe; the figure is the mean achieved forward, sideways and yaw velocity over the last
8 s (base frame), and whether the robot fell. This is the check docs/locomotion.md's table
of shipped policies reports, and the sweep `lovon eval locomotion` writes into its report.

Usage: python benchmarks/plain_mujoco_commands.py POLICY_DIR [POLICY_DIR ...]
"""

from __future__ import annotations

import sys

from lovon_jax.eval.locomotion import command_sweep


def main(policy_dirs: list[str]) -> None:
    for policy_dir in policy_dirs:
        print(policy_dir)
        for row in command_sweep(policy_dir):
            (vx, vy, wz), fell = row["achieved"], row["fell"]
            print(f"  command {tuple(row['command'])} -> vx {vx:+.2f} vy {vy:+.2f} wz {wz:+.2f}"
                  f"{'  FELL' if fell else ''}")  # fmt: skip


if __name__ == "__main__":
    main(sys.argv[1:])
