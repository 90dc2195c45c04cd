"""The L2MM as a PPO policy: a Gaussian motion head and two categorical state heads.

The L2MM's outputs feed back as its next inputs (mission and search states), so
in closed loop they are actions too: the policy samples the motion from
N(motion, exp(log_std)) and each state from its softmax. The flat parameter
vector a Brax loss passes around is ``[loc 3, log_std 3, mission 4, search 2]``;
an action is ``[vx, vy, wz, mission, search]`` (states as float indices).

:class:`HybridDistribution` implements what ``brax.training.agents.ppo.losses``
calls on a ``parametric_action_distribution`` (log_prob, entropy, create_dist
with loc/scale/kl_divergence, sampling, postprocess), so Brax's PPO loss trains
the L2MM unchanged.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
from brax.training import networks as brax_networks
from brax.training.agents.ppo import networks as ppo_networks

from lovon_jax.models.language import LanguageModels, l2mm_forward

MOTION, MISSION, SEARCH = 3, 4, 2
PARAM_SIZE = 2 * MOTION + MISSION + SEARCH
ACTION_SIZE = MOTION + 2
_HALF_LOG_2PI = 0.5 * math.log(2 * math.pi)


def split_params(p: jax.Array):
    """(loc, log_std, mission_logits, search_logits) of a flat parameter vector."""
    loc, log_std, rest = p[..., :MOTION], p[..., MOTION : 2 * MOTION], p[..., 2 * MOTION :]
    return loc, log_std, rest[..., :MISSION], rest[..., MISSION:]


def _categorical_kl(new_logits, old_logits):
    new, old = jax.nn.log_softmax(new_logits), jax.nn.log_softmax(old_logits)
    return jnp.sum(jnp.exp(new) * (new - old), -1)


def _categorical_entropy(logits):
    logp = jax.nn.log_softmax(logits)
    return -jnp.sum(jnp.exp(logp) * logp, -1)


class _Hybrid:
    """One batch of hybrid distributions (what ``create_dist`` returns)."""

    def __init__(self, p: jax.Array):
        self.loc, log_std, self.mission_logits, self.search_logits = split_params(p)
        self.scale = jnp.exp(log_std)

    def kl_divergence(self, old: _Hybrid) -> jax.Array:
        gauss = (jnp.log(old.scale / self.scale)
                 + (self.scale**2 + (self.loc - old.loc) ** 2) / (2 * old.scale**2) - 0.5)  # fmt: skip
        return (jnp.sum(gauss, -1) + _categorical_kl(self.mission_logits, old.mission_logits)
                + _categorical_kl(self.search_logits, old.search_logits))  # fmt: skip


class HybridDistribution:
    """Gaussian motion x categorical mission x categorical search (independent)."""

    param_size = PARAM_SIZE

    def create_dist(self, p: jax.Array) -> _Hybrid:
        return _Hybrid(p)

    def sample_no_postprocessing(self, p: jax.Array, seed: jax.Array) -> jax.Array:
        d = _Hybrid(p)
        key_motion, key_mission, key_search = jax.random.split(seed, 3)
        motion = d.loc + d.scale * jax.random.normal(key_motion, d.loc.shape)
        mission = jax.random.categorical(key_mission, d.mission_logits)
        search = jax.random.categorical(key_search, d.search_logits)
        return jnp.concatenate([motion, mission[..., None], search[..., None]], -1).astype(jnp.float32)

    def postprocess(self, action: jax.Array) -> jax.Array:
        return action

    def mode(self, p: jax.Array) -> jax.Array:
        d = _Hybrid(p)
        mission = jnp.argmax(d.mission_logits, -1)[..., None]
        search = jnp.argmax(d.search_logits, -1)[..., None]
        return jnp.concatenate([d.loc, mission, search], -1).astype(jnp.float32)

    def log_prob(self, p: jax.Array, action: jax.Array) -> jax.Array:
        d = _Hybrid(p)
        z = (action[..., :MOTION] - d.loc) / d.scale
        gauss = jnp.sum(-0.5 * z**2 - jnp.log(d.scale) - _HALF_LOG_2PI, -1)
        mission = action[..., MOTION].astype(jnp.int32)
        search = action[..., MOTION + 1].astype(jnp.int32)
        pick = lambda logits, i: jnp.take_along_axis(jax.nn.log_softmax(logits), i[..., None], -1)[..., 0]
        return gauss + pick(d.mission_logits, mission) + pick(d.search_logits, search)

    def entropy(self, p: jax.Array, seed: jax.Array) -> jax.Array:
        del seed  # closed form
        d = _Hybrid(p)
        gauss = jnp.sum(0.5 + _HALF_LOG_2PI + jnp.log(d.scale), -1)
        return gauss + _categorical_entropy(d.mission_logits) + _categorical_entropy(d.search_logits)


def _flat_apply(fn, obs: dict, lead_ndim: int):
    """Runs ``fn`` on observations with any leading dims, flattened to one."""
    lead = obs["cur_len"].shape[:lead_ndim]
    flat = {k: v.reshape((-1,) + v.shape[lead_ndim:]) for k, v in obs.items()}
    out = fn(flat)
    return out.reshape(lead + out.shape[1:])


def make_l2mm_networks(models: LanguageModels, critic_size: int, value_hidden: tuple[int, ...],
                       pretrained_l2mm: dict, init_log_std: float) -> ppo_networks.PPONetworks:  # fmt: skip
    """The L2MM policy (initialised from ``pretrained_l2mm``) and an MLP critic on
    ``obs["critic"]``, as Brax's PPONetworks (the normaliser argument is unused)."""

    def policy_apply(normalizer, params, obs):
        del normalizer  # token ids and hundredths: nothing to normalise

        def logits(flat):
            out = l2mm_forward(models, params["l2mm"], flat)
            log_std = jnp.broadcast_to(params["log_std"], out["motion"].shape)
            return jnp.concatenate([out["motion"], log_std, out["mission_logits"],
                                    out["search_logits"]], -1).astype(jnp.float32)  # fmt: skip

        return _flat_apply(logits, obs, obs["cur_len"].ndim)

    def policy_init(key):
        del key  # fine-tuning starts from the pretrained L2MM
        return {"l2mm": pretrained_l2mm, "log_std": jnp.full(MOTION, init_log_std, jnp.float32)}

    value = brax_networks.MLP(layer_sizes=list(value_hidden) + [1], activation=jax.nn.swish)

    def value_apply(normalizer, params, obs):
        del normalizer
        return jnp.squeeze(value.apply(params, obs["critic"]), -1)

    return ppo_networks.PPONetworks(
        policy_network=brax_networks.FeedForwardNetwork(init=policy_init, apply=policy_apply),
        value_network=brax_networks.FeedForwardNetwork(
            init=lambda key: value.init(key, jnp.zeros((1, critic_size))), apply=value_apply),
        parametric_action_distribution=HybridDistribution(),
    )  # fmt: skip
