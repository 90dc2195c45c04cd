"""Fine-tuning the L2MM in closed loop: the hybrid action distribution, and the stage
on the kinematic base (cut, resumed, loadable as a language run)."""

from __future__ import annotations

import json
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from lovon_jax import rules
from lovon_jax.config import ConfigError, apply_overrides, from_dict
from lovon_jax.train.l2mm_policy import ACTION_SIZE, PARAM_SIZE, HybridDistribution
from lovon_jax.train.presets import navigation_preset


def _params(key, batch=4):
    p = jax.random.normal(key, (batch, PARAM_SIZE))
    return p.at[:, 3:6].set(jnp.log(0.3))  # log std


def test_hybrid_log_prob_matches_sampling_frequencies() -> None:
    dist = HybridDistribution()
    p = _params(jax.random.PRNGKey(0), batch=1)
    samples = jax.vmap(lambda k: dist.sample_no_postprocessing(p, k))(jax.random.split(jax.random.PRNGKey(1), 20000))
    samples = samples[:, 0]
    assert samples.shape == (20000, ACTION_SIZE)
    mission = np.asarray(samples[:, 3]).astype(int)
    freq = np.bincount(mission, minlength=4) / len(mission)
    expected = np.asarray(jax.nn.softmax(p[0, 6:10]))
    np.testing.assert_allclose(freq, expected, atol=0.02)
    motion = np.asarray(samples[:, :3])
    np.testing.assert_allclose(motion.mean(0), np.asarray(p[0, :3]), atol=0.02)
    np.testing.assert_allclose(motion.std(0), 0.3, atol=0.02)
    # log_prob is a normalised density: E[-log p] is the entropy
    neg_log_prob = -np.asarray(dist.log_prob(p, samples)).mean()
    assert neg_log_prob == pytest.approx(float(dist.entropy(p, None)[0]), abs=0.05)


def test_hybrid_kl_is_zero_for_itself_and_positive_otherwise() -> None:
    dist = HybridDistribution()
    p, q = _params(jax.random.PRNGKey(2)), _params(jax.random.PRNGKey(3))
    np.testing.assert_allclose(dist.create_dist(p).kl_divergence(dist.create_dist(p)), 0.0, atol=1e-6)
    assert np.all(np.asarray(dist.create_dist(p).kl_divergence(dist.create_dist(q))) > 0)
    mode = dist.mode(p)
    assert np.all(mode[:, 3] == np.argmax(p[:, 6:10], -1))


@pytest.fixture(scope="module")
def navigation_run(language_run: Path, tmp_path_factory) -> tuple[Path, dict, dict]:
    from lovon_jax.train.finetune import train_navigation

    out = tmp_path_factory.mktemp("navigation") / "run"
    # two iterations: the first with the critic warming up (no PPO policy term)
    config = apply_overrides(navigation_preset("test"), ["nav.kinematic=true", "critic_warmup=0.5"])
    first = train_navigation(config, language_run, "go2", out, progress=False, max_seconds=0.0)
    second = train_navigation(config, language_run, "go2", out, progress=False)
    return out, first, second


def test_cut_fine_tuning_resumes_and_tracks_heldout_accuracy(navigation_run) -> None:
    out, first, second = navigation_run
    config = navigation_preset("test").ppo
    assert not first["finished"] and second["finished"]
    assert second["env_steps"] == config.num_calls * config.steps_per_call
    records = [json.loads(line) for line in (out / "metrics.jsonl").read_text().splitlines()]
    assert [r["call"] for r in records] == list(range(config.num_calls))
    for record in records:
        for key in ("heldout/mission", "loss/imitation_loss", "loss/grounding_loss", "loss/policy_loss"):
            assert np.isfinite(record[key]), key
    assert 0.0 <= second["heldout_finetuned"]["heldout/mission"] <= 1.0
    assert "heldout_drop_points" in second
    assert [r["loss/reinforcement_weight"] for r in records] == [0.0, 1.0]  # the critic warmed up first


def test_best_follows_the_validation_rule_call_by_call(navigation_run, language_run: Path) -> None:
    """best/ holds the pretrained L2MM or the call the rule (replaces_best, tested below)
    picks as the calls come, and those params score that again."""
    from lovon_jax.envs.navigation import make_nav_env
    from lovon_jax.train import finetune
    from lovon_jax.train.pretrain import load_language_run

    out, _, second = navigation_run
    records = [json.loads(line) for line in (out / "metrics.jsonl").read_text().splitlines()]
    best = json.loads((out / "best.json").read_text())
    assert second["best"] == best
    config = apply_overrides(navigation_preset("test"), ["nav.kinematic=true"])
    language = load_language_run(language_run)
    validate = finetune.make_validation(make_nav_env("go2", config.nav), config, "go2", language)
    pretrained_mission = second["heldout_pretrained"]["heldout/mission"]
    expected = {"call": -1, **validate(language.params["l2mm"])}
    for r in records:
        candidate = {**r, "heldout_drop_points": 100 * (pretrained_mission - r["heldout/mission"])}
        if finetune.replaces_best(expected, candidate, config.max_grounding_drop_points, config.best_spl_margin):
            expected = candidate

    def score(figures: dict) -> tuple[float, float]:
        return figures["validation/success"], figures["validation/spl"]

    assert best["call"] == expected["call"]
    assert score(validate(load_language_run(out).params["l2mm"])) == score(best) == score(expected)


def test_a_resume_keeps_the_best_record_only_while_it_describes_best(navigation_run, language_run: Path,
                                                                     tmp_path: Path) -> None:  # fmt: skip
    """best.json carries the digest of best/: a resume reuses its validation figures,
    and validates best/ again when the record is not (or no longer) its own."""
    import shutil

    from lovon_jax.train import checkpoint, finetune
    from lovon_jax.train.pretrain import load_language_run

    out = tmp_path / "run"
    shutil.copytree(navigation_run[0], out, ignore=shutil.ignore_patterns("checkpoints", "tb"))
    language, saved = load_language_run(language_run), json.loads((out / "best.json").read_text())
    best_l2mm = checkpoint.load_params(out / "best")["l2mm"]
    assert saved["params_sha256"] == finetune.params_digest(best_l2mm)

    def refuse(_params):
        raise AssertionError("validated again although best.json describes best/")

    record, _ = finetune.start_best(out, language, refuse)
    assert record == saved
    validated = []

    def validate(params):
        validated.append(finetune.params_digest(params))
        return {"validation/success": 0.25, "validation/spl": 0.125}

    stale = {**saved, "params_sha256": "0" * 64}  # best/ written, then killed before its record
    (out / "best.json").write_text(json.dumps(stale))
    record, _ = finetune.start_best(out, language, validate)
    assert validated == [saved["params_sha256"]] and record["validation/success"] == 0.25
    assert record["call"] == saved["call"] and json.loads((out / "best.json").read_text()) == record


def test_a_call_replaces_the_best_only_if_better_and_grounded() -> None:
    from lovon_jax.train.finetune import replaces_best

    best = {"validation/success": 0.5, "validation/spl": 0.4}

    def candidate(success, spl, drop):
        return {"validation/success": success, "validation/spl": spl, "heldout_drop_points": drop}

    assert replaces_best(best, candidate(0.6, 0.1, 0.2), 0.5, 0.005)  # success first
    assert replaces_best(best, candidate(0.5, 0.45, 0.0), 0.5, 0.005)  # same success: the better paths
    assert not replaces_best(best, candidate(0.5, 0.404, 0.0), 0.5, 0.005)  # by less than the margin
    assert replaces_best(best, candidate(0.5, 0.404, 0.0), 0.5, 0.0)
    assert not replaces_best(best, candidate(0.5, 0.4, 0.0), 0.5, 0.0)  # a tie keeps the earlier one
    assert not replaces_best(best, candidate(0.4, 0.9, 0.0), 0.5, 0.005)
    assert not replaces_best(best, candidate(0.9, 0.9, 0.7), 0.5, 0.005)  # grounding lost
    with pytest.raises(ConfigError, match="best_spl_margin"):
        apply_overrides(navigation_preset("gpu"), ["best_spl_margin=-0.01"])


def test_fine_tuned_run_loads_as_a_language_run(navigation_run, language_run: Path) -> None:
    from lovon_jax.train.pretrain import load_language_run

    out = navigation_run[0]
    tuned, pretrained = load_language_run(out), load_language_run(language_run)
    assert tuned.config == pretrained.config
    leaves = zip(jax.tree.leaves(tuned.params["ioe"]), jax.tree.leaves(pretrained.params["ioe"]))
    assert all(np.array_equal(a, b) for a, b in leaves)  # the IOE is not fine-tuned
    moved = [not np.array_equal(a, b) for a, b in
             zip(jax.tree.leaves(tuned.params["l2mm"]), jax.tree.leaves(pretrained.params["l2mm"]))]  # fmt: skip
    # a call's parameters (the L2MM was trained), or the pretrained ones kept as the best
    assert any(moved) == (navigation_run[2]["best"]["call"] >= 0)


def test_another_config_is_refused(navigation_run, language_run: Path) -> None:
    from lovon_jax.train.finetune import train_navigation

    other = apply_overrides(navigation_preset("test"), ["nav.kinematic=true", "beta=3.0"])
    with pytest.raises(ConfigError, match="another robot"):
        train_navigation(other, language_run, "go2", navigation_run[0], progress=False)


@pytest.fixture(scope="module")
def minibatch_and_parts(language_run: Path):
    """A test-preset config, its language run, synthetic samples and one rollout's
    transitions [B, T] on the kinematic base, as the loss sees a minibatch."""
    from lovon_jax.envs.navigation import make_nav_env
    from lovon_jax.train import finetune, ppo
    from lovon_jax.train.pretrain import TRAIN_FIELDS, load_language_run, make_mesh

    config = apply_overrides(navigation_preset("test"), ["nav.kinematic=true"])
    language = load_language_run(language_run)
    trainer = finetune.make_trainer(config, "go2", language, make_nav_env("go2", config.nav))
    env_state, tracker = ppo.start_envs(trainer.env_fns, jax.random.PRNGKey(0), config.ppo.num_envs, make_mesh())
    _, _, data, _ = ppo._rollout(trainer.env_fns, trainer.networks, trainer.state.params, env_state, tracker,
                                 jax.random.PRNGKey(1), config.ppo.unroll_length)  # fmt: skip
    minibatch = jax.tree.map(lambda x: jnp.swapaxes(x, 0, 1), data)
    train = finetune.synthetic_samples(language, config.grounding_samples, "train")
    return config, language, trainer, minibatch, {k: jnp.asarray(train[k]) for k in TRAIN_FIELDS}


def test_the_loss_runs_the_l2mm_once_and_keeps_brax_ppo_terms(minibatch_and_parts) -> None:
    """One pass of the L2MM over the minibatch feeds both Brax's PPO loss and the
    imitation term; the PPO figures are those of Brax's loss running the L2MM itself."""
    from brax.training.networks import FeedForwardNetwork
    from lovon_jax.train import finetune, ppo

    config, language, trainer, minibatch, synthetic = minibatch_and_parts
    networks, passes = trainer.networks, []

    def counted(*args):
        passes.append(args[2]["cur_len"].shape)
        return networks.policy_network.apply(*args)

    counting = networks.replace(policy_network=FeedForwardNetwork(networks.policy_network.init, counted))
    loss = finetune.make_loss(counting, config, language.models, synthetic)
    key = jax.random.PRNGKey(2)
    total, metrics = loss(trainer.state.params, minibatch, key, 0)
    assert passes == [minibatch.observation["cur_len"].shape]
    _, brax_metrics = ppo.ppo_loss(networks, config.ppo)(trainer.state.params, minibatch, jax.random.split(key)[0], 0)
    for name in ("policy_loss", "v_loss", "entropy_loss", "kl_mean"):
        np.testing.assert_allclose(metrics[name], brax_metrics[name], rtol=1e-5, atol=1e-7)
    assert np.isfinite(float(total))


def test_bfloat16_compute_gives_the_float32_loss_closely(minibatch_and_parts) -> None:
    """compute_dtype=bfloat16 (the GPU default) runs the L2MM's matmuls in bfloat16 on
    float32 params; its loss is within bfloat16's precision of float32's."""
    from lovon_jax.train import finetune
    from lovon_jax.train.l2mm_policy import make_l2mm_networks

    config, language, trainer, minibatch, synthetic = minibatch_and_parts
    key = jax.random.PRNGKey(3)
    totals = {}
    for dtype in (jnp.float32, jnp.bfloat16):
        models = language.models.with_dtype(dtype)
        networks = make_l2mm_networks(models, finetune.CRITIC_SIZE, config.ppo.value_hidden,
                                      language.params["l2mm"], config.init_log_std)  # fmt: skip
        totals[dtype], metrics = finetune.make_loss(networks, config, models, synthetic)(
            trainer.state.params, minibatch, key, 0)  # fmt: skip
        assert all(np.isfinite(np.asarray(v)).all() for v in metrics.values())
    assert float(totals[jnp.bfloat16]) != float(totals[jnp.float32])  # bfloat16 really computed
    np.testing.assert_allclose(totals[jnp.bfloat16], totals[jnp.float32], rtol=0.05)
    with pytest.raises(ConfigError, match="compute_dtype"):
        apply_overrides(navigation_preset("test"), ["compute_dtype=float16"])


def test_the_speed_hold_is_an_l1_on_the_mean_speed_of_running_steps(minibatch_and_parts) -> None:
    """Only running steps count; the term's gradient keeps its size at a small offset
    (an L1), and make_loss adds it with its weight."""
    from lovon_jax.train import finetune

    obs = {"mission_in": jnp.asarray([rules.RUNNING, rules.RUNNING, rules.SEARCHING_1, rules.SUCCESS]),
           "speed_c": jnp.asarray([50, 30, 50, 50])}  # fmt: skip
    loc = jnp.asarray([[0.55, 0.0, 0.3], [0.29, 0.1, 0.0], [0.0, 0.0, 0.5], [0.0, 0.0, 0.0]])
    held = finetune.speed_hold(loc, obs)
    assert float(held["offset"]) == pytest.approx((0.05 - 0.01) / 2, abs=1e-6)
    assert float(held["error"]) == pytest.approx((0.05 + 0.01) / 2, abs=1e-6)
    assert float(held["loss"]) == pytest.approx((0.05 + 0.01) / 4, abs=1e-6)
    grad = jax.grad(lambda x: finetune.speed_hold(x, obs)["loss"])(loc)
    np.testing.assert_allclose(grad[:, 0], [0.25, -0.25, 0.0, 0.0], atol=1e-6)
    assert not np.any(np.asarray(grad[:, 1:]))

    config, language, trainer, minibatch, synthetic = minibatch_and_parts
    key, totals = jax.random.PRNGKey(4), {}
    for weight in (0.0, 2.0):
        weighted = apply_overrides(config, [f"speed_hold_weight={weight}"])
        totals[weight], metrics = finetune.make_loss(trainer.networks, weighted, language.models, synthetic)(
            trainer.state.params, minibatch, key, 0)  # fmt: skip
    assert float(metrics["speed_hold_loss"]) > 0
    np.testing.assert_allclose(totals[2.0] - totals[0.0], 2.0 * metrics["speed_hold_loss"], rtol=1e-4)


def test_validation_runs_every_k_calls_and_after_the_last() -> None:
    from lovon_jax.train.finetune import validation_due

    config = apply_overrides(navigation_preset("gpu"), ["validation_every=4"])
    calls = config.ppo.num_calls
    due = [c for c in range(calls) if validation_due(c, config)]
    assert due[:3] == [3, 7, 11] and due[-1] == calls - 1
    assert len(due) == calls // 4 + (calls % 4 > 0)
    every = apply_overrides(navigation_preset("gpu"), ["validation_every=1"])
    assert all(validation_due(c, every) for c in range(calls))
    assert navigation_preset("gpu").validation_every == 2 and navigation_preset("test").validation_every == 1
    with pytest.raises(ConfigError, match="validation_every"):
        apply_overrides(navigation_preset("gpu"), ["validation_every=0"])


def test_a_run_fine_tuned_from_a_bundle_records_its_language_config(tmp_path: Path) -> None:
    """``--from BUNDLE``: the navigation run's language_config.json is a language run's
    record (a bundle's own config.json is not), so the run reads back as one."""
    from lovon_jax.train import finetune
    from lovon_jax.train.presets import LanguageConfig
    from lovon_jax.train.pretrain import load_language_run

    bundle = Path(__file__).resolve().parent.parent / "bundles" / "go2-cpu"
    language = load_language_run(bundle)
    finetune._claim(tmp_path, "go2", navigation_preset("test"), language)
    record = json.loads((tmp_path / "language_config.json").read_text())
    assert record["stage"] == "language"
    assert from_dict(LanguageConfig, record["config"]) == language.config
    assert json.loads((tmp_path / "vocab.json").read_text()) == json.loads((bundle / "vocab.json").read_text())


def test_the_fine_tune_imitates_the_teacher_its_l2mm_was_pretrained_on() -> None:
    from types import SimpleNamespace

    from lovon_jax.envs.navigation import NavConfig
    from lovon_jax.train.finetune import imitated_teacher
    from lovon_jax.train.presets import language_preset

    def pretrained_on(preset: str) -> SimpleNamespace:
        return SimpleNamespace(config=language_preset(preset))

    follow = imitated_teacher(NavConfig(), pretrained_on("cpu"))  # the cpu preset: the follow teacher for a person
    assert (follow.teacher, follow.followed_classes) == ("follow", ("person",))
    assert imitated_teacher(NavConfig(), pretrained_on("paper")).teacher == "rules"
    assert imitated_teacher(NavConfig(teacher="rules"), pretrained_on("cpu")).teacher == "rules"  # set: kept
