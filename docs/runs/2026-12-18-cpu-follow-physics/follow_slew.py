"""Four of the follow teacher's six falls with legs (follow_failures.py) came within 2 s of a
1.6 rad/s jump in the yaw-rate command while walking at 0.6-0.9 m/s. This limits how far the
command the locomotion policy follows may move per 0.1 s navigation step (a slew limit on
wz, vx and vy, applied where the navigation env hands the command to the legs), and
measures falls and the Gym-Unreal SR on the same held-out moving scenes. A study: the env has
no such limit. Usage: python follow_slew.py WZ_STEP[,V_STEP] ... [--episodes N] [--seed S]
(0 = no limit).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import jax.numpy as jnp

from lovon_jax.envs import navigation_physics

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "2026-12-14-cpu-side-memory"))
from side_memory import measure  # noqa: E402
from follow_teacher_check import follow_policy  # noqa: E402

_advance = navigation_physics.PhysicsBase.advance


def limit_slew(wz_step: float, v_step: float) -> None:
    """From now on the legs' command moves at most (v_step, v_step, wz_step) per nav step."""
    def advance(self, state, command, push):
        if wz_step > 0:
            step = jnp.asarray([v_step or 1e9, v_step or 1e9, wz_step], jnp.float32)
            command = state.command + jnp.clip(command - state.command, -step, step)
        return _advance(self, state, command, push)
    navigation_physics.PhysicsBase.advance = advance


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("limits", nargs="+")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rows = {}
    for limit in args.limits:
        wz_step, v_step = (float(x) for x in (limit.split(",") + ["0"])[:2])
        limit_slew(wz_step, v_step)
        rows[limit] = measure(follow_policy, "moving", args.episodes, args.seed, kinematic=False)
        print(f"slew {limit}", json.dumps(rows[limit]), flush=True)
    Path(f"follow_slew_seed{args.seed}.json").write_text(json.dumps(rows, indent=1) + "\n")


if __name__ == "__main__":
    main()
