"""`lovon train locomotion`: the test preset on MJX, cut and resumed, and its policy files."""

from __future__ import annotations

import json
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from lovon_jax.envs.locomotion import make_env
from lovon_jax.envs.locomotion_config import POLICY_FIELDS, TERMS
from lovon_jax.train.locomotion import (
    find_locomotion_dir,
    load_locomotion_config,
    refine_schedule,
    refine_start,
    train_locomotion,
)
from lovon_jax.train.presets import LOCOMOTION_PRESETS, locomotion_preset

from lovon_jax import cli, robots
from lovon_jax.config import ConfigError, apply_overrides
from lovon_jax.runtime.locomotion_policy import (
    PolicyFileError,
    load_policy,
    policy_action,
    save_random_policy,
)


# The test preset with its second half refined: the resume below starts at the refining.
REFINED = ["refine.share=0.5", "refine.termination=-100", "refine.entropy_cost=0.003",
           "refine.learning_rate=1e-4", "refine.turn_in_place_prob=1.0"]  # fmt: skip


def refined_test_config():
    return apply_overrides(locomotion_preset("test", "go2"), REFINED)


@pytest.fixture(scope="module")
def cut_and_resumed(tmp_path_factory) -> tuple[Path, dict, dict]:
    """The test preset (2 calls, the second refined) stopped after its first call, then resumed."""
    out = tmp_path_factory.mktemp("locomotion") / "run"
    config = refined_test_config()
    first = train_locomotion(config, "go2", out, progress=False, max_seconds=0.0)
    second = train_locomotion(config, "go2", out, progress=False)
    return out, first, second


def test_cut_run_resumes_to_the_full_schedule(cut_and_resumed) -> None:
    out, first, second = cut_and_resumed
    config = locomotion_preset("test", "go2").ppo
    assert not first["finished"] and first["env_steps"] == config.steps_per_call
    assert second["finished"] and second["env_steps"] == config.num_calls * config.steps_per_call
    records = [json.loads(line) for line in (out / "metrics.jsonl").read_text().splitlines()]
    assert [r["call"] for r in records] == list(range(config.num_calls))
    assert all(np.isfinite(r["loss/total_loss"]) for r in records)
    for name in ("config.json", "summary.json", "checkpoints", "tb", "policy"):
        assert (out / name).exists(), name
    # the resumed call is the refining one: its entropy cost (and the rest) switched
    assert [r["loss/entropy_cost"] for r in records] == pytest.approx([config.entropy_cost, 0.003])


def test_refining_switches_the_envs_at_its_first_iteration() -> None:
    """The schedule leaves the envs as reset made them before the refining and gives them
    the refined reward scales and command mix from its first iteration on."""
    config = refined_test_config()
    env = make_env("go2", config.env)
    assert refine_start(config) == 1 and config.ppo.num_iterations == 2
    state = jax.vmap(env.reset)(jax.random.split(jax.random.key(0), 3))
    schedule = jax.jit(refine_schedule(env, config))
    before, after = schedule(state, jnp.int32(0)).scheduled, schedule(state, jnp.int32(1)).scheduled
    termination = TERMS.index("termination")
    np.testing.assert_allclose(before.reward_scales, state.scheduled.reward_scales)
    np.testing.assert_allclose(before.reward_scales[:, termination], config.env.rewards.termination * env.dt)
    np.testing.assert_allclose(after.reward_scales[:, termination], -100.0 * env.dt, rtol=1e-6)
    others = [i for i in range(len(TERMS)) if i != termination]
    np.testing.assert_array_equal(after.reward_scales[:, others], before.reward_scales[:, others])
    assert after.turn_in_place_prob.tolist() == [1.0] * 3
    assert after.fast_command_prob.tolist() == before.fast_command_prob.tolist()
    off = apply_overrides(config, ["env.rewards.termination=0"])
    with pytest.raises(ConfigError, match="'termination'.* are off in this run"):
        refine_schedule(make_env("go2", off.env), off)
    with pytest.raises(ConfigError, match="refine.share"):
        apply_overrides(config, ["refine.share=1.0"])


def test_saved_policy_acts_like_the_trained_network(cut_and_resumed) -> None:
    out = cut_and_resumed[0]
    policy = load_policy(out / "policy")
    assert policy.robot == "go2" and policy.action_size == 12 and policy.observation_size == 45
    assert policy.meta["observation_fields"] == list(POLICY_FIELDS) and not policy.sees_lin_vel
    obs = np.random.default_rng(0).normal(size=(4, 45)).astype(np.float32)
    numpy_action = policy_action(policy, obs)
    jax_action = policy_action(policy.as_arrays(jnp.asarray), jnp.asarray(obs), xp=jnp)
    np.testing.assert_allclose(numpy_action, np.asarray(jax_action), atol=1e-5)
    assert np.all(np.abs(numpy_action) <= 1.0)
    robot, config = load_locomotion_config(out)
    assert robot == "go2" and config == refined_test_config()
    assert find_locomotion_dir(out) == out


def test_corrupt_policy_file_is_detected(cut_and_resumed, tmp_path: Path) -> None:
    import shutil

    copy = tmp_path / "policy"
    shutil.copytree(cut_and_resumed[0] / "policy", copy)
    blob = bytearray((copy / "policy.safetensors").read_bytes())
    blob[-3] ^= 0xFF
    (copy / "policy.safetensors").write_bytes(bytes(blob))
    with pytest.raises(PolicyFileError, match="checksum"):
        load_policy(copy)
    (copy / "policy.json").write_text("{not json")
    with pytest.raises(PolicyFileError, match="JSON"):
        load_policy(copy)


def test_resuming_with_another_config_is_refused(cut_and_resumed) -> None:
    out = cut_and_resumed[0]
    other = apply_overrides(locomotion_preset("test", "go2"), ["ppo.learning_rate=0.1"])
    with pytest.raises(ConfigError, match="another robot or config"):
        train_locomotion(other, "go2", out, progress=False)


def test_cli_rejects_bad_input(tmp_path: Path, capsys) -> None:
    assert cli.main(["train", "locomotion", "--preset", "test", "--robot", "go3",
                     "--out", str(tmp_path / "a")]) == 2  # fmt: skip
    assert "unknown robot 'go3'" in capsys.readouterr().err
    assert cli.main(["train", "locomotion", "--preset", "huge", "--robot", "go2",
                     "--out", str(tmp_path / "b")]) == 2  # fmt: skip
    assert "unknown preset" in capsys.readouterr().err
    assert cli.main(["train", "locomotion", "--preset", "test", "--robot", "go2",
                     "--out", str(tmp_path / "c"), "--set", "ppo.num_minibatches=3"]) == 2  # fmt: skip
    assert "not divisible" in capsys.readouterr().err
    with pytest.raises(FileNotFoundError, match="neither a locomotion run"):
        find_locomotion_dir(tmp_path)


def test_presets_fit_the_devices() -> None:
    for name in ("test", "cpu", "gpu", "paper"):
        for robot in ("go2", "b2", "h1_2"):
            locomotion_preset(name, robot).ppo.check(jax.device_count())
    h1_2 = locomotion_preset("gpu", "h1_2")  # a biped needs longer
    assert h1_2.ppo.num_timesteps > LOCOMOTION_PRESETS["gpu"].ppo.num_timesteps
    go2, b2 = locomotion_preset("gpu", "go2"), locomotion_preset("gpu", "b2")  # one command each
    assert refine_start(go2) * go2.ppo.steps_per_iteration == pytest.approx(374e6, rel=0.01)
    assert refine_start(b2) * b2.ppo.steps_per_iteration == pytest.approx(256e6, rel=0.01)
    for quadruped in (go2, b2):  # the recipes of the 2026-12-24 runs: seeing their velocity
        assert quadruped.env.policy_lin_vel
        assert quadruped.refine.env_config(quadruped.env).rewards.termination == -100.0
    assert not h1_2.env.policy_lin_vel
    assert not locomotion_preset("cpu", "go2").env.policy_lin_vel


def test_init_from_a_policy_directory_warms_the_critic_first(cut_and_resumed, tmp_path: Path) -> None:
    """A policy directory starts a run: its first call (the critic warm-up) leaves the
    policy bit-identical while the value function trains; the next call moves the policy."""
    source = cut_and_resumed[0] / "policy"
    config = apply_overrides(locomotion_preset("test", "go2"),
                             [f"init_from={source}", "critic_warmup=0.5"])  # fmt: skip
    assert config.ppo.iterations_in(config.critic_warmup) == 1
    out = tmp_path / "run"
    train_locomotion(config, "go2", out, progress=False, max_seconds=0.0)
    start, warmed = load_policy(source), load_policy(out / "policy")
    for a, b in zip(start.kernels + start.biases, warmed.kernels + warmed.biases):
        np.testing.assert_array_equal(a, b)
    record = json.loads((out / "metrics.jsonl").read_text().splitlines()[0])
    assert record["loss/policy_terms_on"] == 0.0 and record["loss/v_loss"] > 0.0
    # the normaliser holds the file's statistics, so the policy acts as it did
    np.testing.assert_allclose(warmed.obs_mean, start.obs_mean, rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(warmed.obs_std, start.obs_std, rtol=1e-4)
    # Brax's KL adds log(1 + 1e-5) per action: its floor, for a policy that acts as before
    # (from the fixture's checkpoint, whose normaliser has counted 64 samples, it is 2e-2)
    assert record["loss/kl_mean"] == pytest.approx(12 * np.log1p(1e-5), abs=1e-6)
    train_locomotion(config, "go2", out, progress=False)
    trained = load_policy(out / "policy")
    assert not np.array_equal(trained.kernels[0], start.kernels[0])


def test_init_from_refuses_a_policy_that_does_not_fit(tmp_path: Path) -> None:
    cases = ((robots.robot_dir("b2") / "policy", "a b2 policy, and this run trains go2"),
             (save_random_policy(tmp_path / "wide", "go2", hidden_sizes=(32, 32)),
              "set ppo.policy_hidden=\\[32, 32\\]"),
             (tmp_path, "neither a run with checkpoints/ nor a policy directory"),
             (robots.robot_dir("go2") / "policy",  # the shipped Go2 sees its velocity
              "48 numbers\\), this run's policy 45; set env.policy_lin_vel=true"))  # fmt: skip
    for i, (source, match) in enumerate(cases):
        config = apply_overrides(locomotion_preset("test", "go2"), [f"init_from={source}"])
        with pytest.raises((ConfigError, FileNotFoundError), match=match):
            train_locomotion(config, "go2", tmp_path / f"run{i}", progress=False)
    with pytest.raises(ConfigError, match="critic_warmup is a share"):
        apply_overrides(locomotion_preset("test", "go2"), ["critic_warmup=1.0"])
