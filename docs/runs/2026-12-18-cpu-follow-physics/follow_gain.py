"""The follow teacher (``envs.navigation.follow_teacher_labels``) with full physics under the
shipped Go2 policy, on held-out moving scenes: as packaged (centring gain 2, search 0.6 rad/s),
and with a stronger centring turn while running and while facing in ``success`` (capped at the
Go2's 1 rad/s). Physics cost the packaged teacher 8 points of SR against the kinematic base
(0.96 -> 0.88, docs/navigation.md): legs lag the command, so a turn that keeps up on the
kinematic base falls behind a person crossing close by.

Usage: python follow_gain.py GAIN [GAIN ...] [--episodes N] [--seed S]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import jax.numpy as jnp

from lovon_jax import rules
from lovon_jax.envs import navigation as nav

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "2026-12-14-cpu-side-memory"))
from side_memory import measure  # noqa: E402


def follow_with_gain(gain: float):
    """The follow teacher whose running and success-facing turns are −gain·(cx − 0.5)."""
    def policy(obs):
        labels = nav.follow_teacher_labels(obs)
        m_in = obs["mission_in"]
        seen = nav.target_seen(obs)
        centring = jnp.clip(-gain * (obs["cx"] - rules.CENTRE_C) / 100.0, -1.0, 1.0)
        turning = (m_in == rules.RUNNING) | ((m_in == rules.SUCCESS) & seen)
        wz = jnp.where(turning, centring, labels.motion[..., 2])
        return nav.NavAction(labels.motion.at[..., 2].set(wz), labels.mission_state, labels.search_state)
    return policy


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("gains", type=float, nargs="+")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rows = {}
    for gain in args.gains:
        started = time.time()
        rows[gain] = measure(follow_with_gain(gain), "moving", args.episodes, args.seed, kinematic=False)
        rows[gain]["wall_s"] = round(time.time() - started, 1)
        print(f"gain {gain}", json.dumps(rows[gain]), flush=True)
    Path(f"follow_gain_seed{args.seed}.json").write_text(json.dumps(rows, indent=1) + "\n")


if __name__ == "__main__":
    main()
