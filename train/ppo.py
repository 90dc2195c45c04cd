"""The project's PPO trainer loop, built from Brax's PPO parts.

Brax's ``ppo.train`` no longer starts on current JAX (it calls
``jax.device_put_replicated``, which JAX removed), so the loop is ours; the parts
are Brax's: the PPO loss with GAE (``brax.training.agents.ppo.losses``), the
networks and tanh-normal distribution (``ppo.networks``) and the running
observation statistics (``acme.running_statistics``).

One *iteration* = an unroll of ``unroll_length`` steps in every env, then
``num_updates_per_batch`` passes of SGD over it in ``num_minibatches`` minibatches.
``iterations_per_call`` iterations run inside one jitted ``lax.scan``. Data
parallelism comes from ``jax.sharding``: the env batch is split over a one-axis
mesh ("data") and the parameters are replicated; XLA inserts the reductions. The
mesh may span several processes (``train/distributed.py``): each then resets and
steps the envs of its own devices.

The env and the networks are arguments (:class:`EnvFunctions`,
``ppo_networks.PPONetworks``), so the same loop trains the locomotion policy and
fine-tunes the L2MM. An env state must carry ``obs`` and ``final_obs``
(observation dicts), ``reward``, ``terminated``, ``truncated`` and ``metrics``
(a dict of per-env scalars, every key present from reset on).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax
from brax.training import types as brax_types
from brax.training.acme import running_statistics, specs
from brax.training.agents.ppo import losses as ppo_losses
from brax.training.agents.ppo import networks as ppo_networks
from flax import struct
from jax.sharding import Mesh, NamedSharding
from jax.sharding import PartitionSpec as P

from lovon_jax.config import ConfigError

from . import distributed

EPISODE_END = "episode_end/"
"""Env metrics under this prefix are read where an episode ended and reported as
``episode/<name>``: their mean over the episodes that ended (e.g. success)."""
MASKED_MEAN = "masked_mean/"
"""Env metrics ``masked_mean/<name>/value`` (a value where a 0/1 mask is 1, else 0) and
``masked_mean/<name>/mask`` are reported as ``<name>``: the value's mean over the steps
where the mask is 1 (e.g. the tracking error of the steps commanded backwards)."""


@dataclasses.dataclass(frozen=True)
class PPOConfig:
    """PPO's hyper-parameters (defaults: MuJoCo Playground's joystick settings).

    Attributes:
        num_envs: envs stepped in parallel (split over all devices).
        unroll_length: steps per env per iteration.
        num_minibatches: minibatches per SGD pass (num_envs must divide by it).
        num_updates_per_batch: SGD passes over each iteration's data.
        learning_rate: Adam's learning rate.
        learning_rate_warmup: share of the run's SGD steps over which the rate
            rises linearly from 0 to ``learning_rate``. Fine-tuning a converged
            model needs it: Adam's first steps move every parameter by about the
            rate whatever the size of its gradient, which knocks the model off its
            optimum before the moment estimates settle.
        entropy_cost: weight of the entropy bonus.
        discounting: the discount γ.
        gae_lambda: GAE's λ.
        clipping_epsilon: PPO's ratio clip.
        reward_scaling: rewards are multiplied by this in the loss.
        max_grad_norm: global gradient-norm clip.
        normalize_observations: keep running mean/std of the observations.
        num_timesteps: env steps to train for (rounded up to whole calls).
        iterations_per_call: iterations fused into one jitted call (a log line
            and a checkpoint after each call).
        policy_hidden: the policy MLP's hidden sizes.
        value_hidden: the value MLP's hidden sizes.
        seed: initialisation and sampling seed.
    """

    num_envs: int = 8192
    unroll_length: int = 20
    num_minibatches: int = 32
    num_updates_per_batch: int = 4
    learning_rate: float = 3e-4
    learning_rate_warmup: float = 0.0
    entropy_cost: float = 1e-2
    discounting: float = 0.97
    gae_lambda: float = 0.95
    clipping_epsilon: float = 0.2
    reward_scaling: float = 1.0
    max_grad_norm: float = 1.0
    normalize_observations: bool = True
    num_timesteps: int = 200_000_000
    iterations_per_call: int = 10
    policy_hidden: tuple[int, ...] = (512, 256, 128)
    value_hidden: tuple[int, ...] = (512, 256, 128)
    seed: int = 0

    @property
    def steps_per_iteration(self) -> int:
        return self.num_envs * self.unroll_length

    @property
    def steps_per_call(self) -> int:
        return self.steps_per_iteration * self.iterations_per_call

    @property
    def sgd_steps(self) -> int:
        """SGD steps of the whole run."""
        return self.num_iterations * self.num_minibatches * self.num_updates_per_batch

    @property
    def num_calls(self) -> int:
        return max(1, -(-self.num_timesteps // self.steps_per_call))

    @property
    def num_iterations(self) -> int:
        return self.num_calls * self.iterations_per_call

    def iterations_in(self, share: float) -> int:
        """The run's first ``share`` of its iterations, as a count (e.g. a critic warm-up)."""
        return round(share * self.num_iterations)

    def check(self, num_devices: int) -> None:
        """Raises ConfigError for sizes that do not divide (naming the numbers)."""
        if self.num_envs % self.num_minibatches:
            raise ConfigError(
                f"ppo.num_envs {self.num_envs} is not divisible by "
                f"ppo.num_minibatches {self.num_minibatches}"
            )
        if self.num_envs % num_devices:
            raise ConfigError(
                f"ppo.num_envs {self.num_envs} is not divisible by the {num_devices} devices"
            )
        for name in ("unroll_length", "num_updates_per_batch", "iterations_per_call"):
            if getattr(self, name) < 1:
                raise ConfigError(f"ppo.{name} must be at least 1")
        if not 0.0 <= self.learning_rate_warmup <= 1.0:
            raise ConfigError(f"ppo.learning_rate_warmup is a share of the run, in [0, 1]; got {self.learning_rate_warmup}")


class EnvFunctions(NamedTuple):
    """A batched env: ``reset(keys [B]) -> state``, ``step(state, action [B, A]) -> state``
    (auto-resetting, with ``final_obs``). Both act on the whole batch. ``schedule(state,
    iteration) -> state``, if given, sets the envs' scheduled settings before each PPO
    iteration's rollout (e.g. ``train.locomotion``'s refining)."""

    reset: Callable[[jax.Array], Any]
    step: Callable[[Any, jax.Array], Any]
    schedule: Callable[[Any, jax.Array], Any] | None = None


class Late(NamedTuple):
    """A value that changes once, inside the compiled program: ``value`` from PPO
    iteration ``iteration`` on (the run's refining end)."""

    iteration: int
    value: float

    def at(self, iteration: jax.Array, before) -> jax.Array:
        return jnp.where(iteration >= self.iteration, self.value, before)


@struct.dataclass
class PolicyParams:
    """What acting and the loss need: the normaliser, the policy and the value net."""

    normalizer: running_statistics.RunningStatisticsState
    policy: Any
    value: Any


@struct.dataclass
class TrainingState:
    """Everything a checkpoint holds (envs are re-created on resume)."""

    params: PolicyParams
    opt_state: optax.OptState
    iteration: jax.Array
    env_steps: jax.Array
    key: jax.Array


@struct.dataclass
class EpisodeTracker:
    """Per-env running return and length, to report finished episodes."""

    ret: jax.Array
    length: jax.Array


class Transition(NamedTuple):
    observation: Any
    action: jax.Array
    reward: jax.Array
    discount: jax.Array
    next_observation: Any
    extras: dict


def make_optimizer(config: PPOConfig, late_rate: Late | None = None) -> optax.GradientTransformation:
    """Adam with gradient clipping; ``late_rate``: its learning rate from that iteration on."""
    rate = config.learning_rate
    warmup = round(config.learning_rate_warmup * config.sgd_steps)
    if warmup > 0:  # the step count lives in the optimiser state: a resumed run goes on where it was
        rate = optax.linear_schedule(0.0, config.learning_rate, warmup)
    if late_rate is not None:
        sgd_steps = config.num_minibatches * config.num_updates_per_batch  # per iteration
        before = rate if callable(rate) else (lambda count, r=rate: r)
        rate = lambda count: late_rate.at(count // sgd_steps, before(count))  # noqa: E731
    return optax.chain(optax.clip_by_global_norm(config.max_grad_norm), optax.adam(rate))


def make_networks(
    config: PPOConfig, observation_size: dict[str, tuple[int, ...]], action_size: int
) -> ppo_networks.PPONetworks:
    """Brax's MLP actor (tanh-normal) on ``policy`` and critic on ``critic``."""
    normalize = (
        running_statistics.normalize
        if config.normalize_observations
        else brax_types.identity_observation_preprocessor
    )
    return ppo_networks.make_ppo_networks(
        observation_size,
        action_size,
        preprocess_observations_fn=normalize,
        policy_hidden_layer_sizes=config.policy_hidden,
        value_hidden_layer_sizes=config.value_hidden,
        policy_obs_key="policy",
        value_obs_key="critic",
    )


def init_training_state(
    config: PPOConfig,
    networks: ppo_networks.PPONetworks,
    observation_size: dict[str, tuple[int, ...]],
    optimizer: optax.GradientTransformation,
) -> TrainingState:
    key = jax.random.PRNGKey(config.seed)
    key, key_policy, key_value = jax.random.split(key, 3)
    obs_spec = {k: specs.Array(shape, jnp.float32) for k, shape in observation_size.items()}
    params = PolicyParams(
        normalizer=running_statistics.init_state(obs_spec),
        policy=networks.policy_network.init(key_policy),
        value=networks.value_network.init(key_value),
    )
    return TrainingState(
        params=params,
        opt_state=optimizer.init((params.policy, params.value)),
        iteration=jnp.zeros((), jnp.int32),
        env_steps=jnp.zeros((), jnp.float32),
        key=key,
    )


def _rollout(env: EnvFunctions, networks, params: PolicyParams, env_state, tracker,
             key: jax.Array, unroll_length: int):  # fmt: skip
    """``unroll_length`` steps of the stochastic policy: transitions [T, B, ...], but
    next_observation [1, B, ...] (the last step's)."""
    dist = networks.parametric_action_distribution

    def one_step(carry, key_step):
        env_state, tracker = carry
        obs = env_state.obs
        logits = networks.policy_network.apply(params.normalizer, params.policy, obs)
        raw = dist.sample_no_postprocessing(logits, key_step)
        log_prob = dist.log_prob(logits, raw)
        next_state = env.step(env_state, dist.postprocess(raw))
        done = next_state.terminated | next_state.truncated
        ret = tracker.ret + next_state.reward
        length = tracker.length + 1
        finished = {
            "episode/return_sum": jnp.sum(jnp.where(done, ret, 0.0)),
            "episode/length_sum": jnp.sum(jnp.where(done, length, 0)).astype(jnp.float32),
            "episode/count": jnp.sum(done).astype(jnp.float32),
        }
        for name, value in next_state.metrics.items():
            if name.startswith(EPISODE_END):
                finished[name] = jnp.sum(jnp.where(done, value, 0.0))
        tracker = EpisodeTracker(ret=jnp.where(done, 0.0, ret), length=jnp.where(done, 0, length))
        transition = Transition(
            observation=obs,
            action=raw,
            reward=next_state.reward,
            discount=1.0 - next_state.terminated.astype(jnp.float32),
            next_observation=(),  # the unroll's last one is added after the scan
            extras={
                "policy_extras": {"raw_action": raw, "log_prob": log_prob,
                                  "distribution_params": logits},  # fmt: skip
                "state_extras": {"truncation": next_state.truncated.astype(jnp.float32)},
            },
        )
        step_metrics = {k: jnp.mean(v) for k, v in next_state.metrics.items()
                        if not k.startswith(EPISODE_END)}  # fmt: skip
        step_metrics["reward/total"] = jnp.mean(next_state.reward)
        return (next_state, tracker), (transition, step_metrics, finished)

    keys = jax.random.split(key, unroll_length)
    (env_state, tracker), (data, step_metrics, finished) = jax.lax.scan(
        one_step, (env_state, tracker), keys
    )
    # Brax's loss reads next_observation at the unroll's last step only (GAE's bootstrap; a
    # truncated step's TD error is masked), so the unroll keeps that one step, [1, B, ...],
    # instead of shuffling a copy of every observation through SGD.
    data = data._replace(next_observation=jax.tree.map(lambda x: x[None], env_state.final_obs))
    metrics = {k: jnp.mean(v) for k, v in step_metrics.items()}
    metrics.update({k: jnp.sum(v) for k, v in finished.items()})
    return env_state, tracker, data, metrics


def policy_terms_on(iteration: jax.Array, warmup_iterations: int) -> jax.Array:
    """1 once the critic has warmed up for ``warmup_iterations``, else 0: while it is 0 the
    loss's policy terms are off and only the value loss trains (a fresh critic's advantages
    would push a trained policy at random)."""
    return jnp.where(iteration >= warmup_iterations, 1.0, 0.0)


def ppo_loss(networks, config: PPOConfig, warmup_iterations: int = 0, late_entropy: Late | None = None):
    """Brax's clipped PPO loss with GAE, as ``loss(params, minibatch, key, iteration)``;
    the policy and entropy terms are off for the first ``warmup_iterations``;
    ``late_entropy``: the entropy cost from that iteration on (logged as ``entropy_cost``)."""

    def loss(params: PolicyParams, minibatch: Transition, key: jax.Array, iteration: jax.Array):
        entropy_cost = config.entropy_cost
        if late_entropy is not None:
            entropy_cost = late_entropy.at(iteration, entropy_cost)
        total, metrics = ppo_losses.compute_ppo_loss(
            params=params,
            normalizer_params=params.normalizer,
            data=minibatch,
            rng=key,
            ppo_network=networks,
            entropy_cost=entropy_cost,
            discounting=config.discounting,
            reward_scaling=config.reward_scaling,
            gae_lambda=config.gae_lambda,
            clipping_epsilon=config.clipping_epsilon,
        )
        if warmup_iterations:
            on = policy_terms_on(iteration, warmup_iterations)
            total = on * (total - metrics["v_loss"]) + metrics["v_loss"]
            metrics = {**metrics, "total_loss": total, "policy_terms_on": on}
        if late_entropy is not None:
            metrics = {**metrics, "entropy_cost": entropy_cost}
        return total, metrics

    return loss


def make_train_call(env: EnvFunctions, networks, optimizer, config: PPOConfig, mesh: Mesh,
                    loss=None):  # fmt: skip
    """``call(state, env_state, tracker) -> (state, env_state, tracker, metrics)``: jitted,
    ``config.iterations_per_call`` iterations; metrics are means over them.

    ``loss(params, minibatch [B, T], key, iteration) -> (scalar, metrics)`` is what SGD
    minimises over the policy and value parameters (default: :func:`ppo_loss`); the
    L2MM fine-tuning adds its imitation and grounding terms here.
    """
    loss = loss or ppo_loss(networks, config)

    def loss_fn(policy_value, normalizer, minibatch, key, iteration):
        return loss(PolicyParams(normalizer, policy_value[0], policy_value[1]), minibatch, key, iteration)

    grad_fn = jax.value_and_grad(loss_fn, has_aux=True)

    def sgd_pass(carry, key, iteration):
        policy_value, opt_state, normalizer, data = carry
        key_perm, key_loss = jax.random.split(key)
        order = jax.random.permutation(key_perm, config.num_envs)
        minibatches = jax.tree.map(
            lambda x: x[order].reshape((config.num_minibatches, -1) + x.shape[1:]), data
        )

        def minibatch_step(carry, inputs):
            policy_value, opt_state = carry
            minibatch, key_mb = inputs
            (_, loss_metrics), grads = grad_fn(policy_value, normalizer, minibatch, key_mb, iteration)
            updates, opt_state = optimizer.update(grads, opt_state)
            return (optax.apply_updates(policy_value, updates), opt_state), loss_metrics

        keys = jax.random.split(key_loss, config.num_minibatches)
        (policy_value, opt_state), loss_metrics = jax.lax.scan(
            minibatch_step, (policy_value, opt_state), (minibatches, keys)
        )
        return (policy_value, opt_state, normalizer, data), loss_metrics

    def iteration(carry, _):
        state, env_state, tracker = carry
        key, key_rollout, key_sgd = jax.random.split(state.key, 3)
        if env.schedule is not None:
            env_state = env.schedule(env_state, state.iteration)
        env_state, tracker, data, rollout_metrics = _rollout(
            env, networks, state.params, env_state, tracker, key_rollout, config.unroll_length
        )
        data = jax.tree.map(lambda x: jnp.swapaxes(x, 0, 1), data)  # [B, T, ...]
        normalizer = state.params.normalizer
        if config.normalize_observations:
            normalizer = running_statistics.update(normalizer, data.observation)
        policy_value = (state.params.policy, state.params.value)
        (policy_value, opt_state, _, _), loss_metrics = jax.lax.scan(
            lambda carry, key: sgd_pass(carry, key, state.iteration),
            (policy_value, state.opt_state, normalizer, data),
            jax.random.split(key_sgd, config.num_updates_per_batch),
        )
        state = TrainingState(
            params=PolicyParams(normalizer, policy_value[0], policy_value[1]),
            opt_state=opt_state,
            iteration=state.iteration + 1,
            env_steps=state.env_steps + config.steps_per_iteration,
            key=key,
        )
        metrics = {**rollout_metrics, **{f"loss/{k}": jnp.mean(v) for k, v in loss_metrics.items()}}
        return (state, env_state, tracker), metrics

    def call(state, env_state, tracker):
        (state, env_state, tracker), metrics = jax.lax.scan(
            iteration, (state, env_state, tracker), None, length=config.iterations_per_call
        )
        summed = {k for k in metrics if k.startswith(("episode/", EPISODE_END))}
        return state, env_state, tracker, {
            k: jnp.sum(v) if k in summed else jnp.mean(v) for k, v in metrics.items()
        }

    replicated = NamedSharding(mesh, P())
    return jax.jit(call, donate_argnums=(0, 1, 2), out_shardings=(replicated, None, None, replicated))


def replicate(state: TrainingState, mesh: Mesh) -> TrainingState:
    """The training state on every device of the mesh, committed as the jitted call's
    outputs are (an uncommitted first input would make the second call compile again).
    With several processes each places its own devices' copies (the same values)."""
    return distributed.to_global(state, NamedSharding(mesh, P()))


def env_sharding(mesh: Mesh) -> NamedSharding:
    """Batched env arrays [B, ...]: the env axis split over the devices."""
    return NamedSharding(mesh, P("data"))


def start_envs(env: EnvFunctions, key: jax.Array, num_envs: int, mesh: Mesh):
    """Resets ``num_envs`` envs, sharded over the mesh; a fresh episode tracker."""
    split = env_sharding(mesh)
    keys = distributed.to_global(jax.random.split(key, num_envs), split)  # each process: its envs
    env_state = jax.jit(env.reset, out_shardings=split)(keys)
    tracker = EpisodeTracker(
        ret=distributed.to_global(np.zeros(num_envs, np.float32), split),
        length=distributed.to_global(np.zeros(num_envs, np.int32), split),
    )
    return env_state, tracker


def summarize(metrics: dict) -> dict[str, float]:
    """Host metrics: episode sums turned into means."""
    host = {k: float(v) for k, v in jax.device_get(metrics).items()}
    count = host.pop("episode/count")
    returns, lengths = host.pop("episode/return_sum"), host.pop("episode/length_sum")
    host["episode/finished"] = count
    for name in [k for k in host if k.startswith(EPISODE_END)]:
        total = host.pop(name)
        if count > 0:
            host["episode/" + name[len(EPISODE_END):]] = total / count
    for name in [k for k in host if k.startswith(MASKED_MEAN) and k.endswith("/value")]:
        value, mask = host.pop(name), host.pop(name[: -len("value")] + "mask")
        if mask > 0:
            host[name[len(MASKED_MEAN) : -len("/value")]] = value / mask
    if count > 0:
        host["episode/return"] = returns / count
        host["episode/length"] = lengths / count
    return host


def _layer_names(policy_params) -> list[str]:
    """The Brax policy MLP's ``hidden_<i>`` layers, in layer order."""
    return sorted(policy_params["params"], key=lambda n: int(n.split("_")[-1]))


def policy_mlp_arrays(policy_params) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """The Brax policy MLP's ``hidden_<i>`` kernels and biases, in layer order."""
    layers, names = policy_params["params"], _layer_names(policy_params)
    kernels = [np.asarray(layers[n]["kernel"], np.float32) for n in names]
    biases = [np.asarray(layers[n]["bias"], np.float32) for n in names]
    return kernels, biases


def with_policy_mlp_arrays(policy_params, kernels, biases):
    """``policy_params`` with its layers' kernels and biases replaced, in layer order (the
    inverse of :func:`policy_mlp_arrays`; the shapes must match)."""
    layers = dict(policy_params["params"])
    for name, kernel, bias in zip(_layer_names(policy_params), kernels, biases):
        layers[name] = {**layers[name], "kernel": jnp.asarray(kernel), "bias": jnp.asarray(bias)}
    return {**policy_params, "params": layers}
