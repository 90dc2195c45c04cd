"""The outer loop of a PPO stage: resume, jitted calls, metrics, checkpoints, time limit.

Shared by the locomotion stage and the L2MM fine-tuning; each call of the jitted
``ppo.make_train_call`` is one line of ``metrics.jsonl`` and one Orbax checkpoint,
so a run killed at any point resumes from its last call. With several processes
(``train/distributed.py``) process 0 alone writes them, and a resume starts every
process from process 0's checkpoint.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import jax
import numpy as np

from . import checkpoint, distributed, ppo
from .pretrain import MetricsLog


def run_calls(
    out: Path,
    state: ppo.TrainingState,
    env_fns: ppo.EnvFunctions,
    networks,
    optimizer,
    config: ppo.PPOConfig,
    mesh,
    *,
    log: Callable[[str], None],
    loss=None,
    max_seconds: float | None = None,
    after_call: Callable[[ppo.TrainingState], dict] | None = None,
) -> tuple[ppo.TrainingState, dict]:
    """Runs (or resumes) the calls of a PPO schedule.

    Args:
        out: the run directory (``checkpoints/``, ``metrics.jsonl``, ``tb/``).
        state: a freshly initialised state (its structure is the restore target).
        env_fns, networks, optimizer, config, mesh, loss: as ``ppo.make_train_call``.
        log: where progress lines go.
        max_seconds: stop after the first call that ends past this many seconds.
        after_call: ``f(state) -> metrics`` merged into each call's record (e.g. a
            held-out evaluation); not timed as training.

    Returns:
        (the final state, a summary: finished, env_steps, wall-clock, JIT time,
        env steps/s, the last record).
    """
    primary = distributed.is_primary()  # writes the run directory; the others compute

    def open_run():
        manager, restored, calls_done = checkpoint.manager(out / "checkpoints"), state, 0
        if manager.latest_step() is not None:
            restored = checkpoint.restore(manager, state)
            calls_done = int(manager.latest_step()) + 1
            log(f"resuming {out} after call {calls_done} ({float(restored.env_steps):,.0f} env steps)")
        return manager, MetricsLog(out, calls_done - 1, index_key="call"), restored, calls_done

    manager, metrics_log, restored, calls_done = distributed.run_on_primary(open_run) or (None, None, state, 0)
    # every process continues from process 0's state (its checkpoint, or its init_from)
    calls_done, state = distributed.from_primary((np.int32(calls_done), restored))
    calls_done = int(calls_done)
    state = ppo.replicate(state, mesh)
    env_key = jax.random.fold_in(jax.random.PRNGKey(config.seed + 1), calls_done)
    env_state, tracker = ppo.start_envs(env_fns, env_key, config.num_envs, mesh)
    train_call = ppo.make_train_call(env_fns, networks, optimizer, config, mesh, loss)
    started = time.perf_counter()
    jit_s, record, trained_s, steps_this_run = None, {}, 0.0, 0
    for call in range(calls_done, config.num_calls):
        t0 = time.perf_counter()
        state, env_state, tracker, metrics = train_call(state, env_state, tracker)
        metrics = ppo.summarize(metrics)
        elapsed = time.perf_counter() - t0
        if jit_s is None:
            jit_s = elapsed  # compile + the first call
        else:
            trained_s += elapsed
            steps_this_run += config.steps_per_call
        record = {"call": call, "step": int(state.env_steps), "time_s": round(elapsed, 3),
                  "env_steps_per_s": round(config.steps_per_call / elapsed, 1), **metrics}  # fmt: skip
        if after_call is not None:
            record.update(after_call(state))
        if primary:
            metrics_log.write(record)
            checkpoint.save(manager, call, state)
        log(f"call {call + 1}/{config.num_calls}: {int(state.env_steps):,} steps, "
            f"{_episode_figures(metrics)}, {record['env_steps_per_s']:,.0f} steps/s")  # fmt: skip
        if max_seconds is not None and distributed.from_primary(  # process 0's clock decides
            np.int32(time.perf_counter() - started > max_seconds)
        ):
            break
    if primary:
        manager.wait_until_finished()
    summary = {
        "finished": int(state.env_steps) >= config.num_calls * config.steps_per_call,
        "env_steps": int(state.env_steps),
        "wall_clock_s": round(time.perf_counter() - started, 2),
        "jit_and_first_call_s": None if jit_s is None else round(jit_s, 2),
        "env_steps_per_s": round(steps_this_run / trained_s, 1) if trained_s else None,
        "num_devices": int(mesh.devices.size),
        "num_processes": jax.process_count(),
        "local_envs": sum(int(s.data.shape[0]) for s in tracker.ret.addressable_shards),
        "backend": jax.default_backend(),
        "device": str(jax.devices()[0].device_kind),
        "last": record,
    }
    return state, summary


def _episode_figures(metrics: dict) -> str:
    """The progress line's episode part; a call in which no episode ended (long episodes
    that all started together) has no return to show, rather than a NaN."""
    value = metrics.get("episode/return", float("nan"))
    if not np.isfinite(value):
        return "no episode ended in this call"
    return f"return {value:.2f}, length {metrics.get('episode/length', float('nan')):.0f}"
