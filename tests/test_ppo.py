"""The PPO trainer loop on a small pure-JAX env (no physics): it must learn, and split
its envs over two devices."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from flax import struct
from lovon_jax.train import ppo
from lovon_jax.train.pretrain import make_mesh

from lovon_jax.config import ConfigError

EPISODE_STEPS = 16


@struct.dataclass
class ReachState:
    """A point that should move to a target: obs = target - position."""

    position: jax.Array
    target: jax.Array
    steps: jax.Array
    key: jax.Array
    obs: dict
    final_obs: dict
    reward: jax.Array
    terminated: jax.Array
    truncated: jax.Array
    metrics: dict


def _obs(position, target):
    offset = target - position
    return {"policy": offset, "critic": offset}


def reach_reset(key):
    key, key_pos, key_target = jax.random.split(key, 3)
    position = jax.random.uniform(key_pos, (2,), minval=-1, maxval=1)
    target = jax.random.uniform(key_target, (2,), minval=-1, maxval=1)
    obs = _obs(position, target)
    zero = jnp.zeros(())
    return ReachState(position, target, jnp.zeros((), jnp.int32), key, obs, obs, zero,
                      jnp.zeros((), bool), jnp.zeros((), bool), {"env/distance": zero})  # fmt: skip


def reach_step(state, action):
    position = state.position + 0.2 * action
    distance = jnp.linalg.norm(state.target - position)
    steps = state.steps + 1
    obs = _obs(position, state.target)
    truncated = steps >= EPISODE_STEPS
    stepped = state.replace(position=position, steps=steps, obs=obs, final_obs=obs,
                            reward=-distance, truncated=truncated,
                            metrics={"env/distance": distance})  # fmt: skip
    key, key_reset = jax.random.split(state.key)
    fresh = reach_reset(key_reset)
    merged = jax.tree.map(lambda a, b: jnp.where(truncated, a, b), fresh, stepped.replace(key=key))
    return merged.replace(final_obs=obs, reward=-distance, truncated=truncated,
                          metrics=stepped.metrics)  # fmt: skip


REACH = ppo.EnvFunctions(reset=jax.vmap(reach_reset), step=jax.vmap(reach_step))
REACH_OBS = {"policy": (2,), "critic": (2,)}
CONFIG = ppo.PPOConfig(num_envs=64, unroll_length=16, num_minibatches=4, num_updates_per_batch=4,
                       learning_rate=3e-3, entropy_cost=1e-3, discounting=0.9,
                       iterations_per_call=10, policy_hidden=(32, 32), value_hidden=(32, 32))  # fmt: skip


def train_reach(config: ppo.PPOConfig, calls: int, devices=None):
    mesh = make_mesh(devices)
    networks = ppo.make_networks(config, REACH_OBS, 2)
    optimizer = ppo.make_optimizer(config)
    state = ppo.init_training_state(config, networks, REACH_OBS, optimizer)
    state = ppo.replicate(state, mesh)
    env_state, tracker = ppo.start_envs(REACH, jax.random.PRNGKey(1), config.num_envs, mesh)
    call = ppo.make_train_call(REACH, networks, optimizer, config, mesh)
    history = []
    for _ in range(calls):
        state, env_state, tracker, metrics = call(state, env_state, tracker)
        history.append(ppo.summarize(metrics))
    return state, env_state, history


@pytest.fixture(scope="module")
def reach_training():
    return train_reach(CONFIG, calls=4)


def test_ppo_learns_to_reach(reach_training) -> None:
    state, _, history = reach_training
    first, last = history[0]["env/distance"], history[-1]["env/distance"]
    # A random policy keeps the point about as far as it started (~0.8); PPO halves it.
    assert last < 0.5 * first, (first, last)
    assert int(state.iteration) == 4 * CONFIG.iterations_per_call
    assert float(state.env_steps) == 4 * CONFIG.steps_per_call
    assert history[-1]["episode/finished"] > 0
    assert history[-1]["episode/length"] == EPISODE_STEPS


def test_exported_mlp_is_the_brax_policy_mode(reach_training) -> None:
    from brax.training.agents.ppo import networks as ppo_networks

    from lovon_jax.runtime.locomotion_policy import LocomotionPolicy, policy_action

    state = reach_training[0]
    networks = ppo.make_networks(CONFIG, REACH_OBS, 2)
    params = (state.params.normalizer, state.params.policy, state.params.value)
    brax_policy = ppo_networks.make_inference_fn(networks)(params, deterministic=True)
    obs = np.random.default_rng(0).normal(size=(32, 2)).astype(np.float32)
    expected, _ = brax_policy({"policy": obs, "critic": obs}, jax.random.PRNGKey(0))
    kernels, biases = ppo.policy_mlp_arrays(jax.device_get(state.params.policy))
    normalizer = jax.device_get(state.params.normalizer)
    exported = LocomotionPolicy(tuple(kernels), tuple(biases), np.asarray(normalizer.mean["policy"]),
                                np.asarray(normalizer.std["policy"]), {"action_size": 2})  # fmt: skip
    np.testing.assert_allclose(policy_action(exported, obs), np.asarray(expected), atol=1e-5)


def test_the_loss_needs_only_the_unrolls_last_next_observation(reach_training) -> None:
    """The unroll keeps next_observation at its last step only; Brax's loss must give the
    same value as with every step's (a truncated step's TD error is masked)."""
    state, env_state, _ = reach_training
    networks = ppo.make_networks(CONFIG, REACH_OBS, 2)
    data = ppo._rollout(REACH, networks, state.params, env_state, ppo.EpisodeTracker(
        ret=jnp.zeros(CONFIG.num_envs), length=jnp.zeros(CONFIG.num_envs, jnp.int32)),
        jax.random.PRNGKey(3), CONFIG.unroll_length)[2]  # fmt: skip
    data = jax.tree.map(lambda x: jnp.swapaxes(x, 0, 1), data)  # [B, T, ...] as SGD sees it
    assert data.next_observation["critic"].shape == (CONFIG.num_envs, 1, 2)
    rng = np.random.default_rng(0)  # other steps' next observations: any values
    every_step = {k: jnp.concatenate([jnp.asarray(rng.normal(size=v.shape[:1] + (CONFIG.unroll_length - 1,)
                                                             + v.shape[2:]), jnp.float32), v], axis=1)
                  for k, v in data.next_observation.items()}  # fmt: skip
    loss = ppo.ppo_loss(networks, CONFIG)
    key = jax.random.PRNGKey(4)
    kept, _ = loss(state.params, data, key, 0)
    full, _ = loss(state.params, data._replace(next_observation=every_step), key, 0)
    np.testing.assert_allclose(float(kept), float(full), rtol=1e-6)


def test_config_sizes_are_checked() -> None:
    with pytest.raises(ConfigError, match="num_minibatches"):
        ppo.PPOConfig(num_envs=10, num_minibatches=4).check(1)
    with pytest.raises(ConfigError, match="2 devices"):
        ppo.PPOConfig(num_envs=9, num_minibatches=3).check(2)
    with pytest.raises(ConfigError, match="learning_rate_warmup"):
        ppo.PPOConfig(learning_rate_warmup=1.5).check(1)


def _adam_moves(optimizer, steps: int) -> list[float]:
    """How far ``optimizer`` moves a scalar parameter in each of ``steps`` updates with
    gradient 1 (Adam's step is its learning rate then)."""
    state = optimizer.init({"w": jnp.zeros(())})
    moves = []
    for _ in range(steps):
        updates, state = optimizer.update({"w": jnp.ones(())}, state)
        moves.append(float(-updates["w"]))
    return moves


def test_learning_rate_warmup_starts_the_steps_at_zero() -> None:
    """With warm-up the first Adam step is 0 and the rate reaches its value after the
    given share of the run's SGD steps (here 2 calls x 1 x 2 x 2 = 8 steps, half: 4)."""
    config = ppo.PPOConfig(num_envs=4, unroll_length=1, num_minibatches=2, num_updates_per_batch=2,
                           iterations_per_call=1, num_timesteps=8, learning_rate=0.1,
                           learning_rate_warmup=0.5, max_grad_norm=1e9)  # fmt: skip
    assert config.sgd_steps == 8
    optimizer = ppo.make_optimizer(config)
    moves = _adam_moves(optimizer, 6)
    np.testing.assert_allclose(moves, [0.0, 0.025, 0.05, 0.075, 0.1, 0.1], rtol=1e-4)
    plain = ppo.make_optimizer(ppo.PPOConfig(learning_rate=0.1, max_grad_norm=1e9))
    assert _adam_moves(plain, 1)[0] == pytest.approx(0.1, rel=1e-4)


def test_a_late_learning_rate_takes_over_at_its_iteration() -> None:
    """Late(1, 0.02): iteration 0's 2 x 2 Adam steps at the rate 0.1, then 0.02."""
    config = ppo.PPOConfig(num_envs=4, num_minibatches=2, num_updates_per_batch=2, learning_rate=0.1,
                           max_grad_norm=1e9)  # fmt: skip
    optimizer = ppo.make_optimizer(config, ppo.Late(1, 0.02))
    moves = _adam_moves(optimizer, 6)
    np.testing.assert_allclose(moves, [0.1] * 4 + [0.02] * 2, rtol=1e-4)


TWO_DEVICE_SCRIPT = """
import json, sys, jax, numpy as np
sys.path.insert(0, sys.argv[1])
import test_ppo as t
config = t.CONFIG.__class__(**{**t.CONFIG.__dict__, "iterations_per_call": 2})
one = t.train_reach(config, calls=1, devices=jax.devices()[:1])
two = t.train_reach(config, calls=1, devices=jax.devices())
shards = [s.data.shape for s in two[1].position.addressable_shards]
diff = max(float(np.max(np.abs(a - b)) / (np.max(np.abs(a)) + 1e-6)) for a, b in zip(
    jax.tree.leaves(jax.device_get(one[0].params)), jax.tree.leaves(jax.device_get(two[0].params))))
print(json.dumps({"devices": jax.device_count(), "shards": shards, "diff": diff}))
"""


def test_envs_split_over_two_cpu_devices() -> None:
    env = dict(os.environ, XLA_FLAGS="--xla_force_host_platform_device_count=2")
    tests_dir = os.path.dirname(__file__)
    result = subprocess.run([sys.executable, "-c", TWO_DEVICE_SCRIPT, tests_dir], env=env,
                            capture_output=True, text=True, timeout=300)  # fmt: skip
    assert result.returncode == 0, result.stderr[-3000:]
    report = json.loads(result.stdout.strip().splitlines()[-1])
    assert report["devices"] == 2
    assert report["shards"] == [[CONFIG.num_envs // 2, 2]] * 2  # each device steps half the envs
    assert report["diff"] < 1e-5  # the same training as on one device, up to reduction order


def test_the_progress_line_says_when_no_episode_ended() -> None:
    from lovon_jax.train import ppo_loop

    assert ppo_loop._episode_figures({"episode/return": float("nan")}) == "no episode ended in this call"
    assert ppo_loop._episode_figures({}) == "no episode ended in this call"
    assert ppo_loop._episode_figures({"episode/return": 3.14159, "episode/length": 99.6}) == "return 3.14, length 100"


def test_masked_means_are_the_mean_over_the_masked_steps() -> None:
    # Call means of value * mask and of mask; their ratio is the mean where the mask is 1.
    host = ppo.summarize({"episode/count": 0.0, "episode/return_sum": 0.0, "episode/length_sum": 0.0,
                          "masked_mean/track/backwards/value": 0.05, "masked_mean/track/backwards/mask": 0.25,
                          "masked_mean/track/fast/value": 0.0, "masked_mean/track/fast/mask": 0.0})  # fmt: skip
    assert host["track/backwards"] == pytest.approx(0.2)
    assert "track/fast" not in host  # no fast step in the call: nothing to average
    assert not any(k.startswith("masked_mean/") for k in host)
