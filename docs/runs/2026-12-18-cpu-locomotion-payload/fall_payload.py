"""Fall rates by payload for the 2026-12-13/14 locomotion evals: each episode's randomised
payload is re-drawn from its reset key (as `lovon eval locomotion` does), so the recorded
falls can be split by it (the evals here ran their 256 episodes in one batch, so one key per
episode from the seed, as `run_episodes` splits them). Usage: python fall_payload.py"""
import json
import jax, numpy as np
from lovon_jax.envs.locomotion import make_env
from lovon_jax.envs.locomotion_config import EnvConfig
from lovon_jax.config import from_dict
R = __file__.rsplit('/docs/runs/', 1)[0] + '/docs/runs/'  # the records this script reads
sets={'go2 shipped':[R+f'2026-12-13-cpu-locomotion-falls/eval-seed{s}.json' for s in range(3)],
 'go2 s15':[R+f'2026-12-14-h100-locomotion-8/eval/go2s15-p0.5-seed{s}.json' for s in range(3)],
 'b2 shipped':[R+f'2026-12-14-h100-locomotion-8/eval/b2cont-p0.5-seed{s}.json' for s in range(3)]}
for name, paths in sets.items():
    heavy_eps=light_eps=heavy_f=light_f=slip_eps=slip_f=0
    for path in paths:
        d=json.load(open(path)); env=make_env(d['robot'], from_dict(EnvConfig, d['env']))
        keys=jax.random.split(jax.random.key(d['seed']), d['episodes'])
        domain=jax.vmap(env.reset)(keys).domain
        m=np.asarray(domain.added_base_mass)
        heavy=m>=5/3
        slippery=np.asarray(domain.friction_scale)<0.75  # the lowest third of 0.5-1.25
        fell=np.zeros(len(m),bool); fell[[f['episode'] for f in d['falls']]]=True
        heavy_eps+=heavy.sum(); light_eps+=(~heavy).sum(); heavy_f+=(fell&heavy).sum(); light_f+=(fell&~heavy).sum()
        slip_eps+=slippery.sum(); slip_f+=(fell&slippery).sum()
    print(name, f"payload >= 1.67 kg: {heavy_f}/{heavy_eps} = {heavy_f/heavy_eps:.1%}; lighter: {light_f}/{light_eps} = {light_f/light_eps:.1%}; "
          f"friction scale < 0.75: {slip_f}/{slip_eps} = {slip_f/slip_eps:.1%}")
