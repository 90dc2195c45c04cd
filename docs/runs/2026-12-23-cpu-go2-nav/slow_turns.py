"""Slow turns on the spot on plain MuJoCo, both ways: the search's 0.3 rad/s and 0.2 below
it, 10 s from the home keyframe, the mean over the last 8 s (the protocol of
`lovon_jax.eval.locomotion.command_sweep`). Usage: python slow_turns.py POLICY_DIR [POLICY_DIR ...]
"""

import sys

from lovon_jax.eval.locomotion import command_sweep

COMMANDS = [(0, 0, -0.3), (0, 0, 0.3), (0, 0, -0.2), (0, 0, 0.2), (0, 0, -0.5), (0.02, 0, -0.3), (0.05, 0, 0.3)]

for policy_dir in sys.argv[1:]:
    print(policy_dir)
    for command, row in zip(COMMANDS, command_sweep(policy_dir, COMMANDS)):
        (vx, vy, wz), fell = row["achieved"], row["fell"]
        print(f"  {command} -> vx {vx:+.3f} vy {vy:+.3f} wz {wz:+.3f}{' FELL' if fell else ''}")
