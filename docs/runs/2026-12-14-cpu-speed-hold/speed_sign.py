"""Forward-speed offset of L2MMs from the instruction's speed on running steps:
40 held-out static scenes, Go2, kinematic base, 400 steps, seed 0.
Usage: python speed_sign.py RUN [RUN ...]"""
import sys

import jax, jax.numpy as jnp, numpy as np
from lovon_jax.envs import navigation as nav, scenes as scene_lib
from lovon_jax.envs.navigation_rollout import make_rollout
from lovon_jax.train.pretrain import load_language_run

for run in sys.argv[1:]:
    lang = load_language_run(run)
    env = nav.make_nav_env("go2", nav.NavConfig(kinematic=True), None, len(lang.vocab.classes))
    scenes, _ = scene_lib.generate_scenes("go2", "heldout", "static", 40, 0, lang.vocab, lang.tokenizer)
    scenes = jax.tree.map(jnp.asarray, scenes)
    policy = nav.make_l2mm_policy(lang.models, lang.params)
    _, tr = make_rollout(env, policy, 400, record=True)(scenes, jax.random.split(jax.random.PRNGKey(0), 40))
    tr = jax.device_get(tr)
    running = (tr["mission"] == 3) & ~tr["done"]
    d = (tr["motion"][..., 0] - tr["teacher_motion"][..., 0])[running]
    rel = d / np.maximum(tr["teacher_motion"][..., 0][running], 1e-3)
    wz = np.abs((tr["motion"][..., 2] - tr["teacher_motion"][..., 2])[running]).mean()
    print(f"{run}: running steps {running.sum()}, vx - instructed: mean {d.mean():+.4f}, mean abs {np.abs(d).mean():.4f},"
          f" median rel {np.median(rel):+.3f}; wz - teacher: mean abs {wz:.4f}", flush=True)
