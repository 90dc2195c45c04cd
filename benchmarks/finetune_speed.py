"""How fast the L2MM fine-tuning trains on this machine: env steps/s of its jitted calls
(rollout + update), and how a call's time splits between the rollout and the update.

    python benchmarks/finetune_speed.py [--calls N] [--split] [--out FILE.json] [--set KEY=VALUE ...]

``--split`` also times a call's rollouts alone (one more compile), so the rest is the update.

``--set`` keys: ``preset`` (default gpu), ``robot`` (go2), ``language`` (a language RUN
or bundle; default a randomly initialised L2MM of the preset's language size: the same
cost), ``locomotion_policy`` (default the robot's shipped one); any other key overrides
the navigation preset (e.g. ``compute_dtype=float32``, ``ppo.num_updates_per_batch=2``,
``scenes_per_scenario=16``: the pool's size does not change a step's cost).
"""

from __future__ import annotations

import argparse
import json
import time

import jax
import numpy as np
from lovon_jax.envs.navigation import make_nav_env
from lovon_jax.train import finetune, ppo
from lovon_jax.train.bench import _device, format_table, random_language_run, split_options, time_train_call
from lovon_jax.train.presets import navigation_preset
from lovon_jax.train.pretrain import compute_dtype, load_language_run, make_mesh

from lovon_jax.config import apply_overrides
from lovon_jax.models import count_params

OPTIONS = {"preset": "gpu", "robot": "go2", "language": None, "locomotion_policy": None}


def time_rollouts(trainer, state, env_state, tracker, cfg) -> float:
    """Seconds of one call's rollouts without its updates (compiled first)."""
    def rollouts(key):
        def one(carry, key_i):
            env_state, tracker = carry
            env_state, tracker, _, metrics = ppo._rollout(trainer.env_fns, trainer.networks, state.params,
                                                          env_state, tracker, key_i, cfg.unroll_length)  # fmt: skip
            return (env_state, tracker), metrics["reward/total"]

        return jax.lax.scan(one, (env_state, tracker), jax.random.split(key, cfg.iterations_per_call))

    rollouts = jax.jit(rollouts)
    jax.block_until_ready(rollouts(jax.random.PRNGKey(2)))
    started = time.perf_counter()
    jax.block_until_ready(rollouts(jax.random.PRNGKey(3)))
    return time.perf_counter() - started


def measure(overrides: list[str], calls: int, split: bool) -> dict:
    options, fields = split_options(overrides, OPTIONS)
    config = apply_overrides(navigation_preset(options["preset"]), fields)
    if options["language"]:
        language = load_language_run(options["language"])
    else:
        language = random_language_run(options["preset"])
    env = make_nav_env(options["robot"], config.nav, options["locomotion_policy"], len(language.vocab.classes))
    mesh = make_mesh()
    cfg = config.ppo
    cfg.check(mesh.devices.size)
    trainer = finetune.make_trainer(config, options["robot"], language, env)
    results = {
        "benchmark": "finetune", "device": _device(), "robot": options["robot"],
        "l2mm": options["language"] or f"random, {options['preset']} language preset's size",
        "l2mm_params": count_params(language.params["l2mm"]),
        "compute_dtype": str(np.dtype(compute_dtype(config.compute_dtype))),
        "kinematic": config.nav.kinematic, "num_envs": cfg.num_envs, "unroll_length": cfg.unroll_length,
        "num_minibatches": cfg.num_minibatches, "num_updates_per_batch": cfg.num_updates_per_batch,
        "iterations_per_call": cfg.iterations_per_call, "steps_per_call": cfg.steps_per_call,
    }  # fmt: skip
    state = ppo.replicate(trainer.state, mesh)
    env_state, tracker = ppo.start_envs(trainer.env_fns, jax.random.PRNGKey(1), cfg.num_envs, mesh)
    rollout_s = time_rollouts(trainer, state, env_state, tracker, cfg) if split else None
    train_call = ppo.make_train_call(trainer.env_fns, trainer.networks, trainer.optimizer, cfg, mesh, trainer.loss)
    jit_s, call_s, metrics = time_train_call(train_call, state, env_state, tracker, calls)
    results.update({
        "jit_and_first_call_s": round(jit_s, 2), "call_s": round(call_s, 2), "env_steps_per_s": round(cfg.steps_per_call / call_s),
        **({} if rollout_s is None else {"rollout_s_per_call": round(rollout_s, 2),
                                         "update_s_per_call": round(call_s - rollout_s, 2)}),
        "loss_finite": bool(np.isfinite(float(metrics["loss/total_loss"]))),
    })  # fmt: skip
    return results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=2, help="timed calls after the first (default 2)")
    parser.add_argument("--split", action="store_true", help="also time the rollouts alone")
    parser.add_argument("--out", metavar="FILE.json")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = parser.parse_args()
    results = measure(args.set, args.calls, args.split)
    print(format_table(results))
    if args.out:
        with open(args.out, "w") as f:
            json.dump(results, f, indent=2)


if __name__ == "__main__":
    main()
