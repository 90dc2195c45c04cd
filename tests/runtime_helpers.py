"""Helpers of the runtime tests: a locomotion policy file and a bundle to load."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lovon_jax import robots
from lovon_jax.runtime.locomotion_policy import save_policy


def write_policy(directory: Path, robot: str = "go2", seed: int = 0, stand: bool = True) -> Path:
    """A small policy in the real file format. ``stand``: its last layer is zero, so
    the action is 0 (the PD targets are the default pose: the robot stands)."""
    spec = robots.load_spec(robot)
    nu = spec.num_joints
    obs = 9 + 3 * nu
    rng = np.random.default_rng(seed)
    last = np.zeros((16, 2 * nu)) if stand else rng.normal(0, 0.3, (16, 2 * nu))
    kernels = [rng.normal(0, 0.3, (obs, 16)).astype(np.float32), last.astype(np.float32)]
    biases = [rng.normal(0, 0.1, 16).astype(np.float32), np.zeros(2 * nu, np.float32)]
    meta = {"robot": robot, "control_dt": spec.control_dt, "action_scale": list(spec.action_scale),
            "default_pose": list(spec.default_pose), "command_low": list(spec.command_low),
            "command_high": list(spec.command_high)}  # fmt: skip
    mean = rng.normal(0, 0.1, obs).astype(np.float32)
    std = rng.uniform(0.5, 2.0, obs).astype(np.float32)
    return save_policy(directory, kernels, biases, mean, std, meta)
