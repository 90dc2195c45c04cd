"""``lovon bench navigation``: closed-loop nav steps per second on this machine.

One nav step is one 0.1 s control step of every env: the policy, the executor, the
simulated camera, and the base (a first-order lag, or 5 locomotion steps of the
frozen policy on MJX). Scenes are a few generated ones tiled over the batch (the
step's cost does not depend on which scene it is).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from lovon_jax.runtime.locomotion_policy import save_random_policy

OPTIONS = {"envs": 4096, "physics_envs": 1024, "steps": 100, "robot": "go2", "language": None,
           "locomotion_policy": None}  # fmt: skip


def _options(overrides: list[str]) -> dict:
    options = dict(OPTIONS)
    for item in overrides:
        key, sep, value = item.partition("=")
        if not sep or key not in options:
            raise ValueError(f"bench navigation takes --set {'|'.join(options)}=VALUE, got {item!r}")
        options[key] = int(value) if isinstance(OPTIONS[key], int) else value
    return options


def _l2mm(language: str | None):
    """(policy, label): a trained run's L2MM, or a random base-size one (same cost)."""
    from lovon_jax.envs import navigation as nav
    from lovon_jax.train.bench import random_language_run
    from lovon_jax.train.pretrain import load_language_run

    if language is not None:
        run = load_language_run(language)
        return nav.make_l2mm_policy(run.models, run.params), str(language)
    run = random_language_run("gpu")  # the gpu preset's: base size, the 80 COCO classes
    return nav.make_l2mm_policy(run.models, run.params), "random base-size L2MM"


def _time(env, policy, scenes, envs: int, steps: int) -> float:
    import jax
    import jax.numpy as jnp
    import numpy as np
    from lovon_jax.envs import navigation as nav

    reps = -(-envs // len(scenes.num_subgoals))
    tiled = jax.tree.map(lambda x: jnp.asarray(np.concatenate([x] * reps)[:envs]), scenes)
    rollout = nav.make_rollout(env, policy, steps)
    keys = jax.random.split(jax.random.PRNGKey(0), envs)
    jax.block_until_ready(rollout(tiled, keys))  # compile
    started = time.perf_counter()
    jax.block_until_ready(rollout(tiled, keys))
    return envs * steps / (time.perf_counter() - started)


def run(overrides: list[str]) -> dict:
    from lovon_jax.envs import navigation as nav
    from lovon_jax.envs import scenes as scene_lib
    from lovon_jax.envs.navigation_physics import default_policy_dir, has_default_policy
    from lovon_jax.train.bench import _device

    from lovon_jax import text
    from lovon_jax.vocab import load_vocabulary

    options = _options(overrides)
    robot = options["robot"]
    vocab = load_vocabulary()
    scenes, _ = scene_lib.generate_scenes(robot, "heldout", "static", 16, 0, vocab, text.Tokenizer.from_vocabulary(vocab))
    l2mm, l2mm_label = _l2mm(options["language"])
    results = {"benchmark": "navigation", "device": _device(), "robot": robot, "steps_per_call": options["steps"],
               "kinematic_envs": options["envs"], "physics_envs": options["physics_envs"], "l2mm": l2mm_label}  # fmt: skip
    kinematic = nav.make_nav_env(robot, nav.NavConfig(kinematic=True))
    results["kinematic_rules_steps_per_s"] = round(_time(kinematic, nav.rules_policy, scenes, options["envs"], options["steps"]))
    results["kinematic_l2mm_steps_per_s"] = round(_time(kinematic, l2mm, scenes, options["envs"], options["steps"]))
    with tempfile.TemporaryDirectory() as tmp:
        policy_dir = options["locomotion_policy"]
        if policy_dir is None and has_default_policy(robot):
            policy_dir = default_policy_dir(robot)
        if policy_dir is None:  # the cost of a step does not depend on the weights
            policy_dir = save_random_policy(Path(tmp) / "policy", robot, hidden_sizes=(256, 256), gain=0.5)
            results["locomotion_policy"] = "random (untrained, 2 x 256 hidden)"
        else:
            results["locomotion_policy"] = str(policy_dir)
        physics = nav.make_nav_env(robot, nav.NavConfig(kinematic=False), policy_dir)
        results["physics_rules_steps_per_s"] = round(_time(physics, nav.rules_policy, scenes, options["physics_envs"], options["steps"]), 1)
        results["physics_l2mm_steps_per_s"] = round(_time(physics, l2mm, scenes, options["physics_envs"], options["steps"]), 1)
    results["physics_locomotion_steps_per_s"] = round(5 * results["physics_rules_steps_per_s"], 1)
    return results
