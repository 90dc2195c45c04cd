"""Session-13 before/after only (not committed): finetune_speed with HEAD fb334c8's loss,
which ran the L2MM twice per minibatch (Brax's PPO loss on [T, B], imitation on [B, T])."""
import sys
from pathlib import Path

import jax
import jax.numpy as jnp

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import finetune_speed  # noqa: E402
from lovon_jax.models.language import l2mm_forward  # noqa: E402
from lovon_jax.train import finetune, ppo  # noqa: E402
from lovon_jax.train.l2mm_policy import split_params  # noqa: E402


def make_loss_before(networks, config, models, synthetic):
    base = ppo.ppo_loss(networks, config.ppo)
    total_iterations = config.ppo.num_calls * config.ppo.iterations_per_call
    num_synthetic = int(synthetic["cur_len"].shape[0])
    warmup_iterations = round(config.critic_warmup * total_iterations)

    def loss(params, minibatch, key, iteration):
        key_ppo, key_syn = jax.random.split(key)
        ppo_total, metrics = base(params, minibatch, key_ppo, iteration)
        obs = minibatch.observation
        logits = networks.policy_network.apply(None, params.policy, obs)
        loc, _, mission_logits, search_logits = split_params(logits)
        imitation = finetune.supervised_terms(
            {"motion": loc, "mission_logits": mission_logits, "search_logits": search_logits},
            obs["teacher_motion"], obs["teacher_mission"], obs["teacher_search"], config.beta)
        progress = jnp.minimum(1.0, iteration / max(1, total_iterations - 1))
        w_imitation = config.imitation_start + (config.imitation_end - config.imitation_start) * progress
        index = jax.random.randint(key_syn, (config.grounding_batch,), 0, num_synthetic)
        batch = {k: v[index] for k, v in synthetic.items()}
        grounding = finetune.supervised_terms(l2mm_forward(models, params.policy["l2mm"], batch),
                                              batch["motion"], batch["mission_out"], batch["search_out"],
                                              config.beta)
        policy_terms = ppo_total - metrics["v_loss"]
        w_reinforcement = config.reinforcement_weight * (iteration >= warmup_iterations)
        total = (w_reinforcement * policy_terms + metrics["v_loss"]
                 + w_imitation * imitation["loss"] + config.grounding_weight * grounding["loss"])
        metrics = {**metrics, "total_loss": total}
        return total, metrics

    return loss


if __name__ == "__main__":
    finetune.make_loss = make_loss_before
    sys.argv[0] = "finetune_speed.py"
    finetune_speed.main()
