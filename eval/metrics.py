"""Navigation metrics (NumPy): success with a 95 % interval, SPL, time to reach,
searches N_s and search time T_s (the paper's Table 3), collisions, falls, and the
Gym-Unreal tracking protocol for moving targets.
"""

from __future__ import annotations

import math

import numpy as np

Z_95 = 1.959963984540054


def wilson_interval(successes: int, trials: int, z: float = Z_95) -> tuple[float, float]:
    """The Wilson score interval of a success fraction (95 % by default).

    Unlike the normal approximation it stays inside [0, 1] and is not empty at
    0 or n successes.
    """
    if trials <= 0:
        raise ValueError("the interval needs at least one trial")
    p = successes / trials
    denominator = 1 + z * z / trials
    centre = (p + z * z / (2 * trials)) / denominator
    half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / denominator
    return max(0.0, centre - half), min(1.0, centre + half)


def spl(success: np.ndarray, shortest: np.ndarray, taken: np.ndarray) -> float:
    """Success weighted by Path Length (Anderson et al. 2018): mean S·l / max(p, l)."""
    success, shortest, taken = (np.asarray(a, np.float64) for a in (success, shortest, taken))
    return float(np.mean(success * shortest / np.maximum(np.maximum(taken, shortest), 1e-9)))


def _mean_or_none(values: np.ndarray) -> float | None:
    values = np.asarray(values, np.float64)
    return float(values.mean()) if values.size else None


def tracking_protocol(tracking_length: np.ndarray, episode_steps: int) -> dict:
    """Gym-Unreal: Episode Length (EL, mean steps until the target was lost for the
    run of steps that ends an episode) and Success Rate (SR, share lasting all steps)."""
    length = np.minimum(np.asarray(tracking_length, np.float64), episode_steps)
    return {"episode_length": float(length.mean()), "success_rate": float(np.mean(length >= episode_steps)),
            "episode_steps": int(episode_steps)}  # fmt: skip


def navigation_metrics(episodes: dict[str, np.ndarray], control_dt: float) -> dict:
    """The results.json figures from per-episode arrays.

    Args:
        episodes: ``success`` [N] bool and the env's stats (``reach_step``,
            ``done_step``, ``path_length``, ``shortest_path`` (the sum of the legs'
            geodesics), ``searches``, ``search_steps``, ``collisions``, ``falls``,
            ``num_subgoals``, ``nonfinite``, ``false_successes``).
        control_dt: seconds per step.

    Returns:
        ``success_rate``, ``success_ci95``, ``spl``, ``time_to_reach_s`` (mean over
        successful episodes of the time the task was complete; None without one),
        ``n_searches`` and ``search_time_s`` (per sub-goal, means over episodes),
        ``collisions_per_episode``, ``falls_per_episode``, ``speed_error_mps`` (mean
        |forward command - the instruction's speed| while running), and a few more.
    """
    success = np.asarray(episodes["success"], bool)
    n = int(success.size)
    lo, hi = wilson_interval(int(success.sum()), n)
    subgoals = np.maximum(np.asarray(episodes["num_subgoals"], np.float64), 1)
    finish = np.where(np.asarray(episodes["done_step"]) > 0, episodes["done_step"], episodes["reach_step"])
    return {
        "episodes": n,
        "success_rate": float(success.mean()),
        "success_ci95": [lo, hi],
        "spl": spl(success, episodes["shortest_path"], episodes["path_length"]),
        "time_to_reach_s": _mean_or_none(np.asarray(finish)[success] * control_dt),
        "n_searches": float(np.mean(np.asarray(episodes["searches"]) / subgoals)),
        "search_time_s": float(np.mean(np.asarray(episodes["search_steps"]) * control_dt / subgoals)),
        "collisions_per_episode": float(np.mean(episodes["collisions"])),
        "falls_per_episode": float(np.mean(episodes["falls"])),
        "nonfinite_commands": int(np.sum(episodes["nonfinite"])),
        "false_successes": int(np.sum(episodes["false_successes"])),
        "path_length_m": float(np.mean(episodes["path_length"])),
        "speed_error_mps": float(np.sum(episodes["speed_error_sum"])
                                 / max(float(np.sum(episodes["running_steps"])), 1.0)),  # per running step
    }
