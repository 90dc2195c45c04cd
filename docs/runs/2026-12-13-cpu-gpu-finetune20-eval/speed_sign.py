import jax, jax.numpy as jnp, numpy as np
from lovon_jax.envs import navigation as nav, scenes as scene_lib
from lovon_jax.envs.navigation_rollout import make_rollout
from lovon_jax.train.pretrain import load_language_run
for run in ["runs/gpu_lang/language", "runs/gpu_ft_bf16/navigation"]:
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
    print(run, "running steps", running.sum(), "vx - teacher: mean %+.4f, mean abs %.4f, median rel %+.3f" % (d.mean(), np.abs(d).mean(), np.median(rel)),
          "wz - teacher: mean abs %.4f" % np.abs((tr["motion"][..., 2] - tr["teacher_motion"][..., 2])[running]).mean())
