"""Training the low-level locomotion policy of a robot with PPO on MJX.

``train_locomotion(config, robot, out)`` writes a run directory:

    config.json      {"stage": "locomotion", "robot", "config": every field}
    metrics.jsonl    one line per jitted call (``iterations_per_call`` PPO iterations)
    tb/              TensorBoard
    checkpoints/     Orbax: parameters, optimiser, normaliser, counters (the resume point)
    policy/          the policy MLP and its normaliser for the navigation env and export
                     (lovon_jax.runtime.locomotion_policy's format)
    summary.json     wall-clock, JIT time, env steps/s, last metrics

With several processes (``train/distributed.py``) process 0 alone writes this
directory. A run that is cut (killed, or stopped by ``max_seconds``) resumes from its last
checkpoint when the same command runs again; the envs start fresh episodes then
(their physics state is not checkpointed: PPO's data is on-policy anyway).
"""

from __future__ import annotations

import json
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
from brax.training.types import UInt64
from lovon_jax.envs.locomotion import LocomotionEnv, make_env
from lovon_jax.envs.locomotion_config import TERMS

from lovon_jax import config as config_lib
from lovon_jax import robots
from lovon_jax.config import ConfigError
from lovon_jax.runtime.locomotion_policy import META_FILE as POLICY_META_FILE
from lovon_jax.runtime.locomotion_policy import load_policy, save_policy

from . import checkpoint, distributed, ppo, ppo_loop
from .presets import LocomotionConfig
from .pretrain import _printer, make_mesh


def env_functions(env: LocomotionEnv, config: LocomotionConfig | None = None) -> ppo.EnvFunctions:
    """The batched env; with ``config.refine`` on, its schedule switches the envs to the
    refined settings at the refining's first iteration."""
    schedule = None
    if config is not None and config.refine.on:
        schedule = refine_schedule(env, config)
    return ppo.EnvFunctions(reset=jax.vmap(env.reset), step=jax.vmap(env.autoreset_step),
                            schedule=schedule)  # fmt: skip


def refine_start(config: LocomotionConfig) -> int:
    """The first refined iteration of the run."""
    return config.ppo.num_iterations - config.ppo.iterations_in(config.refine.share)


def refine_schedule(env: LocomotionEnv, config: LocomotionConfig):
    """``schedule(env_state [B], iteration)``: the envs' scheduled settings, the run's
    before ``refine_start`` and the refined ones from it on (a run resumed past it starts
    fresh envs, and its first iteration switches them)."""
    before = env.scheduled_values(config.env)
    after = env.scheduled_values(config.refine.env_config(config.env))
    switched_on = [name for name, b, a in zip(TERMS, before.reward_scales, after.reward_scales) if b == 0 and a]
    if switched_on:
        raise ConfigError(f"refine: the reward terms {switched_on} are off in this run (scale 0) and "
                          "are not computed; give them a scale in env.rewards to refine them")  # fmt: skip
    start = refine_start(config)

    def schedule(env_state, iteration):
        # Before the start the envs keep what reset gave them (the run's settings); a
        # where on the current arrays keeps their sharding.
        refined = jax.tree.map(lambda old, new: jnp.where(iteration >= start, new, old),
                               env_state.scheduled, after)  # fmt: skip
        return env_state.replace(scheduled=refined)

    return schedule


def late_ppo_values(config: LocomotionConfig) -> tuple[ppo.Late | None, ppo.Late | None]:
    """(learning rate, entropy cost) of the refining, as ``ppo.Late`` (None: unchanged)."""
    refine = config.refine
    if not refine.on:
        return None, None
    start = refine_start(config)
    return tuple(None if v is None else ppo.Late(start, v) for v in (refine.learning_rate, refine.entropy_cost))


def export_policy(out: Path, env: LocomotionEnv, params: ppo.PolicyParams) -> Path:
    """Writes ``out/policy`` from the trained parameters (NumPy, float32)."""
    kernels, biases = ppo.policy_mlp_arrays(jax.device_get(params.policy))
    normalizer = jax.device_get(params.normalizer)
    spec = env.spec
    meta = {
        "robot": spec.name,
        "control_dt": env.config.control_dt,
        "action_scale": np.asarray(spec.action_scale, np.float64).tolist(),
        "default_pose": np.asarray(spec.default_pose, np.float64).tolist(),
        "command_low": np.asarray(spec.command_low, np.float64).tolist(),
        "command_high": np.asarray(spec.command_high, np.float64).tolist(),
        "observation_fields": list(env.layout.policy),
    }
    return save_policy(
        out / "policy",
        kernels,
        biases,
        np.asarray(normalizer.mean["policy"], np.float32),
        np.asarray(normalizer.std["policy"], np.float32),
        meta,
    )


def start_from(state: ppo.TrainingState, source: Path, robot: str, log) -> ppo.TrainingState:
    """``state`` with trained parameters (fresh optimiser and counters), from a locomotion
    run's last checkpoint or from a policy directory (see ``LocomotionConfig.init_from``)."""
    if (source / POLICY_META_FILE).is_file():
        return _start_from_policy(state, source, robot, log)
    manager = checkpoint.manager(source / "checkpoints")
    if manager.latest_step() is None:
        raise FileNotFoundError(
            f"init_from {source}: neither a run with checkpoints/ nor a policy directory "
            f"({POLICY_META_FILE}); give a `lovon train locomotion` run or e.g. robots/{robot}/policy"
        )
    restored = checkpoint.restore(manager, state)
    log(f"starting from {source} ({float(restored.env_steps):,.0f} env steps)")
    return state.replace(params=restored.params)


# What the statistics of a policy directory count as in the normaliser: a long run's (as a
# checkpoint's count would be), so they hold. Counted as a few batches, the first ones, all
# fresh from reset, pulled them halfway and changed the trained policy's actions (a KL of
# 0.53 between consecutive iterations of the critic warm-up; it is now Brax's floor, 1.2e-4).
POLICY_NORMALIZER_COUNT = 100_000_000


def _start_from_policy(state: ppo.TrainingState, source: Path, robot: str, log) -> ppo.TrainingState:
    """The policy MLP and its normaliser from ``source``; the value function stays as
    initialised. The critic's observations begin with the policy's fields (noise-free), so
    those take the file's statistics too; its privileged fields keep mean 0, std 1."""
    policy = load_policy(source)
    if policy.robot != robot:
        raise ConfigError(f"init_from {source}: a {policy.robot} policy, and this run trains {robot}")
    observed = state.params.normalizer.mean["policy"].shape[0]
    if policy.observation_size != observed:
        raise ConfigError(
            f"init_from {source}: it observes {list(policy.observation_fields)} "
            f"({policy.observation_size} numbers), this run's policy {observed}; "
            f"set env.policy_lin_vel={str(policy.sees_lin_vel).lower()}"
        )
    kernels, biases = ppo.policy_mlp_arrays(state.params.policy)
    ours, theirs = [k.shape for k in kernels], [k.shape for k in policy.kernels]
    if ours != theirs:
        raise ConfigError(
            f"init_from {source}: its layers are {theirs}, this run's policy network's {ours}; "
            f"set ppo.policy_hidden={policy.meta['hidden_sizes']} (and the same env observations)"
        )
    norm = state.params.normalizer
    n = policy.observation_size
    mean = {"policy": jnp.asarray(policy.obs_mean), "critic": norm.mean["critic"].at[:n].set(policy.obs_mean)}
    std = {"policy": jnp.asarray(policy.obs_std), "critic": norm.std["critic"].at[:n].set(policy.obs_std)}
    normalizer = norm.replace(
        count=UInt64(hi=0, lo=POLICY_NORMALIZER_COUNT), mean=mean, std=std,
        summed_variance={k: jnp.square(v) * POLICY_NORMALIZER_COUNT for k, v in std.items()},
    )  # fmt: skip
    log(f"starting from the policy in {source} (the value function starts fresh)")
    policy_params = ppo.with_policy_mlp_arrays(state.params.policy, policy.kernels, policy.biases)
    params = state.params.replace(policy=policy_params, normalizer=normalizer)
    return state.replace(params=params)


def train_locomotion(
    config: LocomotionConfig,
    robot: str,
    out: str | Path,
    progress: bool = True,
    devices=None,
    max_seconds: float | None = None,
) -> dict:
    """Trains (or resumes) the locomotion policy of ``robot`` into ``out``.

    Args:
        config: the stage's config.
        robot: go2, b2 or h1_2.
        out: the run directory.
        progress: print a line per call to stderr.
        devices: devices to split the envs over (default: all visible).
        max_seconds: stop (checkpointed, resumable) after the first call that ends
            past this many seconds of training; None = run to ``num_timesteps``.

    Returns:
        The summary also written to ``out/summary.json``.
    """
    robots.load_spec(robot)  # an unknown robot fails here, before any compile
    out = Path(out)
    log = _printer(progress)
    record = {"stage": "locomotion", "robot": robot, "config": config_lib.to_dict(config)}
    distributed.run_on_primary(lambda: checkpoint.claim_run_dir(out, record, "robot or config"))
    mesh = make_mesh(devices)
    config.ppo.check(mesh.devices.size)
    env = make_env(robot, config.env)
    env_fns = env_functions(env, config)
    late_rate, late_entropy = late_ppo_values(config)
    networks = ppo.make_networks(config.ppo, env.observation_size, env.action_size)
    optimizer = ppo.make_optimizer(config.ppo, late_rate)
    state = ppo.init_training_state(config.ppo, networks, env.observation_size, optimizer)
    if config.init_from:  # read by process 0; run_calls starts every process from its state
        def init_from():
            if checkpoint.manager(out / "checkpoints").latest_step() is None:
                return start_from(state, Path(config.init_from), robot, log)
            return None

        state = distributed.run_on_primary(init_from) or state
    log(f"{robot}: {config.ppo.num_envs} envs on {mesh.devices.size} {jax.default_backend()} "
        f"device(s), {config.ppo.num_calls} calls of {config.ppo.steps_per_call:,} env steps")  # fmt: skip
    if config.refine.on:
        log(f"refining from iteration {refine_start(config)} of {config.ppo.num_iterations}")
    warmup = config.ppo.iterations_in(config.critic_warmup)
    loss = ppo.ppo_loss(networks, config.ppo, warmup, late_entropy)
    state, run = ppo_loop.run_calls(out, state, env_fns, networks, optimizer, config.ppo, mesh,
                                    log=log, loss=loss, max_seconds=max_seconds)  # fmt: skip
    summary = {"stage": "locomotion", "robot": robot, **run}

    def write():
        export_policy(out, env, state.params)
        (out / "summary.json").write_text(json.dumps(summary, indent=2))

    distributed.run_on_primary(write)
    return summary


def find_locomotion_dir(run: str | Path) -> Path:
    """Accepts a locomotion stage directory or a pipeline RUN_DIR."""
    run = Path(run)
    for candidate in (run, run / "locomotion"):
        path = candidate / "config.json"
        if path.exists() and json.loads(path.read_text()).get("stage") == "locomotion":
            if not (candidate / "policy").exists():
                raise FileNotFoundError(
                    f"{candidate}: training has not finished (no policy/); run `lovon "
                    "train locomotion` with the same flags again to resume it"
                )
            return candidate
    raise FileNotFoundError(f"{run}: neither a locomotion run nor a pipeline RUN_DIR with one")


def load_locomotion_config(run: str | Path) -> tuple[str, LocomotionConfig]:
    """(robot, config) of a locomotion run."""
    stored = json.loads((find_locomotion_dir(run) / "config.json").read_text())
    return stored["robot"], config_lib.from_dict(LocomotionConfig, stored["config"])
