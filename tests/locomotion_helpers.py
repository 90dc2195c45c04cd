"""Test helpers for the locomotion runtime and eval: a randomly initialised policy.

Until trained policies ship, the tests drive the robots with a policy of random
weights saved in the real file format (the metrics are still computed for real).
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np

from lovon_jax import robots
from lovon_jax.runtime.locomotion_policy import save_policy


def policy_meta(robot: str) -> dict:
    """The ``policy.json`` robot facts a trainer writes, from the robot's spec."""
    spec = robots.load_spec(robot)
    return {
        "robot": robot,
        "control_dt": spec.control_dt,
        "action_scale": list(spec.action_scale),
        "default_pose": list(spec.default_pose),
        "command_low": list(spec.command_low),
        "command_high": list(spec.command_high),
    }


def save_random_policy(
    directory: Path,
    robot: str = "go2",
    seed: int = 0,
    hidden_sizes: tuple[int, ...] = (32, 32),
    gain: float = 1.0,
) -> Path:
    """Writes a policy with LeCun-normal random kernels (x ``gain``) and zero biases."""
    spec = robots.load_spec(robot)
    rng = np.random.default_rng(seed)
    obs_size, nu = 9 + 3 * spec.num_joints, spec.num_joints
    sizes = [obs_size, *hidden_sizes, 2 * nu]
    kernels = [
        gain * rng.normal(size=(a, b)) / np.sqrt(a)
        for a, b in itertools.pairwise(sizes)
    ]
    biases = [np.zeros(b) for b in sizes[1:]]
    mean, std = np.zeros(obs_size), np.ones(obs_size)
    return save_policy(directory, kernels, biases, mean, std, policy_meta(robot))
