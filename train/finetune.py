"""Fine-tuning the L2MM in closed loop: reinforcement plus imitation of its teacher (the one
that labelled its pretraining data, ``generator.teacher``, unless ``nav.teacher`` says otherwise).

``train_navigation(config, from_run, robot, out)`` starts from a pretrained L2MM
(a language run, or a pipeline RUN_DIR holding one), rolls it out in vectorised
navigation scenes (``envs/navigation.py``: the frozen locomotion policy under it on
MJX, or the kinematic base) and minimises, per minibatch,

    w_rl * PPO(reward)                            Brax's clipped loss with GAE (its
                                                  value term always counts)
    + w_imitation(t) * (β·MSE + CE + CE)          on the teacher's labels of the
                                                  states the policy visited (DAgger)
    + w_grounding * (β·MSE + CE + CE)             on a batch of synthetic samples,
                                                  so the language grounding stays
    + w_speed * |mean vx − instructed speed|      on the visited running steps: the
                                                  user's speed holds (speed_hold_weight)

where w_imitation is annealed linearly from ``imitation_start`` to
``imitation_end`` over the run. The IOE is not trained here (it reads the
instruction only); it is carried into the stage's parameters unchanged. After
every call the synthetic held-out accuracy of the L2MM is measured and logged next
to the pretrained model's, and after every ``validation_every``-th its success on
validation scenes (train split, seeds the training pool does not use): the stage's
result is the best of the pretrained L2MM and every validated call's, by validation
success (then SPL, by more than ``best_spl_margin``) among those whose grounding stayed within
``max_grounding_drop_points``, so a fine-tuning that goes wrong falls back to what it
started from instead of handing on its last parameters.

The run directory: ``config.json`` (stage "navigation", robot, the language run it
started from), ``metrics.jsonl``, ``tb/``, ``checkpoints/``, ``best/`` (the
chosen parameters {"l2mm", "ioe"} in the language stage's format, so eval, predict
and export read it like a language run), ``best.json`` (which call, its figures),
``vocab.json`` and ``summary.json``. With several processes (``train/distributed.py``)
process 0 alone writes it; each process reads the language run (and the locomotion
policy) from its own disk.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax
from brax.training import networks as brax_networks
from brax.training.agents.ppo import networks as ppo_networks
from flax import struct
from lovon_jax.envs import scenes as scenes_lib
from lovon_jax.envs.navigation import (
    NavAction,
    NavConfig,
    NavEnv,
    NavState,
    episode_success,
    make_l2mm_policy,
    make_nav_env,
    running_speed_offset,
)
from lovon_jax.envs.navigation_rollout import make_rollout
from lovon_jax.eval.metrics import spl

from lovon_jax import config as config_lib
from lovon_jax.models.language import LanguageModels, l2mm_forward

from . import checkpoint, distributed, ppo, ppo_loop
from .l2mm_policy import make_l2mm_networks, split_params
from .presets import NavigationConfig
from .pretrain import (
    TRAIN_FIELDS,
    LanguageRun,
    _printer,
    compute_dtype,
    evaluate,
    load_language_run,
    make_eval_batch,
    make_mesh,
)

CRITIC_SIZE = 16


@struct.dataclass
class FinetuneEnvState:
    """The navigation state plus what the PPO loop reads."""

    nav: NavState
    obs: dict
    final_obs: dict
    reward: jax.Array
    terminated: jax.Array
    truncated: jax.Array
    metrics: dict


def critic_features(nav: NavState) -> jax.Array:
    """[CRITIC_SIZE] privileged inputs of the value function (batched over the leading
    axis): where the true target is, how far the task has come, the states, the box."""
    scene, k = nav.scene, jnp.minimum(nav.executor.subgoal, nav.scene.num_subgoals - 1)
    goal = jnp.take_along_axis(scene.goal_object, k[..., None], -1)[..., 0]
    goal_xy = jnp.take_along_axis(scene.object_pos[..., :2], goal[..., None, None], -2)[..., 0, :]
    to_goal = goal_xy - nav.pose[..., :2]
    bearing = jnp.arctan2(to_goal[..., 1], to_goal[..., 0]) - nav.pose[..., 2]
    f = lambda x: jnp.asarray(x, jnp.float32)
    obs = nav.obs
    return jnp.stack([
        jnp.linalg.norm(to_goal, axis=-1) / 5.0, jnp.cos(bearing), jnp.sin(bearing),
        f(k) / 3.0, f(scene.num_subgoals - k) / 3.0, f(nav.step) / 600.0,
        f(obs["mission_in"]) / 3.0, f(obs["search_in"]),
        f(obs["detected_class"] == obs["target_class"]), f(obs["conf"]) / 100.0,
        f(obs["cx"]) / 100.0 - 0.5, f(obs["w"]) / 100.0, f(obs["h"]) / 100.0,
        nav.velocity[..., 0], nav.velocity[..., 2], f(scene.follow[..., 0]),
    ], -1)  # fmt: skip


def policy_observation(nav: NavState) -> dict:
    """The L2MM's inputs, the teacher's labels for them, and the critic's features."""
    return {
        **nav.obs,
        "teacher_motion": nav.teacher.motion.astype(jnp.float32),
        "teacher_mission": nav.teacher.mission_state.astype(jnp.int32),
        "teacher_search": nav.teacher.search_state.astype(jnp.int32),
        "critic": critic_features(nav),
    }


def _where(condition, a, b):
    def pick(x, y):
        c = condition.reshape(condition.shape + (1,) * (x.ndim - condition.ndim))
        return jnp.where(c, x, y)

    return jax.tree.map(pick, a, b)


def make_env_functions(env: NavEnv, pool: scenes_lib.Scene) -> ppo.EnvFunctions:
    """The navigation env over a pool of scenes, auto-resetting into a random one."""
    pool = jax.tree.map(jnp.asarray, pool)
    num_scenes = int(pool.num_subgoals.shape[0])

    def fresh(keys: jax.Array) -> NavState:
        key_pick, key_reset = jax.vmap(jax.random.split, out_axes=1)(keys)
        index = jax.vmap(lambda k: jax.random.randint(k, (), 0, num_scenes))(key_pick)
        scene = jax.tree.map(lambda x: x[index], pool)
        return jax.vmap(env.reset)(scene, key_reset)

    def wrap(nav: NavState, stepped: NavState | None = None) -> FinetuneEnvState:
        obs = policy_observation(nav)
        ended = stepped if stepped is not None else nav
        zero = jnp.zeros(nav.reward.shape, jnp.float32)
        metrics = {  # "episode_end/": read where an episode ended (ppo._rollout)
            "episode_end/success": episode_success(ended).astype(jnp.float32),
            "episode_end/collisions": ended.stats["collisions"],
            "episode_end/falls": ended.stats["falls"],
            "nav/teacher_agrees": zero,
        }
        return FinetuneEnvState(nav, obs, obs, zero, jnp.zeros(zero.shape, bool),
                                jnp.zeros(zero.shape, bool), metrics)  # fmt: skip

    def reset(keys: jax.Array) -> FinetuneEnvState:
        return wrap(fresh(keys))

    def step(state: FinetuneEnvState, action: jax.Array) -> FinetuneEnvState:
        act = NavAction(action[..., :3], action[..., 3].astype(jnp.int32), action[..., 4].astype(jnp.int32))
        teacher = state.nav.teacher
        agrees = ((act.mission_state == teacher.mission_state)
                  & (act.search_state == teacher.search_state)).astype(jnp.float32)  # fmt: skip
        stepped = jax.vmap(env.step)(state.nav, act)
        done = stepped.done
        keys = jax.vmap(lambda k: jax.random.fold_in(k, 1))(stepped.key)
        nav = _where(done, fresh(keys), stepped)
        out = wrap(nav, stepped)
        metrics = {**out.metrics, "nav/teacher_agrees": agrees}
        return out.replace(
            final_obs=policy_observation(stepped),
            reward=stepped.reward,
            terminated=done & ~stepped.truncated,
            truncated=stepped.truncated,
            metrics=metrics,
        )

    return ppo.EnvFunctions(reset=reset, step=step)


def supervised_terms(out: dict, motion, mission, search, beta: float) -> dict:
    """β·MSE + CE + CE of L2MM outputs against labels, and the state accuracies."""
    ce = optax.softmax_cross_entropy_with_integer_labels
    mse = jnp.mean((out["motion"] - motion) ** 2)
    mission_ce = jnp.mean(ce(out["mission_logits"], mission))
    search_ce = jnp.mean(ce(out["search_logits"], search))
    return {
        "loss": beta * mse + mission_ce + search_ce,
        "mse": mse,
        "acc_mission": jnp.mean(jnp.argmax(out["mission_logits"], -1) == mission),
        "acc_search": jnp.mean(jnp.argmax(out["search_logits"], -1) == search),
    }


def speed_hold(loc: jax.Array, obs: dict) -> dict:
    """The policy mean's forward speed against the instruction's on running steps:
    ``loss`` (|offset| averaged over all samples, zero on the others), and the mean
    ``offset`` and ``error`` over the running steps, to watch.

    The env charges the sampled command's speed error, but PPO optimises the return of
    the Gaussian policy: under its exploration noise (σ ≈ 0.09 m/s) the expected |error|
    grows only quadratically with the mean's offset, while arriving sooner (the time
    reward, the discount) pays linearly, so PPO walks faster than told (+0.039 m/s in
    the 20-call gpu fine-tune). An L1 on the mean has a full-size gradient at any offset."""
    running, offset = running_speed_offset(loc[..., 0], obs)
    count = jnp.maximum(jnp.sum(running), 1)
    return {"loss": jnp.mean(jnp.abs(offset)), "offset": jnp.sum(offset) / count,
            "error": jnp.sum(jnp.abs(offset)) / count}


def make_loss(networks, config: NavigationConfig, models: LanguageModels, synthetic: dict):
    """PPO + annealed imitation of the teacher + grounding on synthetic samples.

    The L2MM runs once per minibatch: its outputs feed both Brax's PPO loss and the
    imitation term (a second pass would double the update's cost, nine tenths of
    a call on a GPU)."""
    total_iterations = config.ppo.num_iterations
    num_synthetic = int(synthetic["cur_len"].shape[0])
    warmup_iterations = config.ppo.iterations_in(config.critic_warmup)

    def loss(params: ppo.PolicyParams, minibatch, key, iteration):
        key_ppo, key_syn = jax.random.split(key)
        obs = minibatch.observation
        logits = networks.policy_network.apply(None, params.policy, obs)  # [B, T, P]
        # Brax's loss swaps the minibatch to [T, B] and applies the policy to it: hand it
        # these logits, swapped alike, in place of a second pass
        computed = brax_networks.FeedForwardNetwork(
            init=networks.policy_network.init, apply=lambda *_: jnp.swapaxes(logits, 0, 1))
        ppo_total, metrics = ppo.ppo_loss(networks.replace(policy_network=computed), config.ppo)(
            params, minibatch, key_ppo, iteration)  # fmt: skip
        loc, _, mission_logits, search_logits = split_params(logits)
        imitation = supervised_terms(
            {"motion": loc, "mission_logits": mission_logits, "search_logits": search_logits},
            obs["teacher_motion"], obs["teacher_mission"], obs["teacher_search"], config.beta)  # fmt: skip
        progress = jnp.minimum(1.0, iteration / max(1, total_iterations - 1))
        w_imitation = config.imitation_start + (config.imitation_end - config.imitation_start) * progress
        index = jax.random.randint(key_syn, (config.grounding_batch,), 0, num_synthetic)
        batch = {k: v[index] for k, v in synthetic.items()}
        grounding = supervised_terms(l2mm_forward(models, params.policy["l2mm"], batch),
                                     batch["motion"], batch["mission_out"], batch["search_out"],
                                     config.beta)  # fmt: skip
        speed = speed_hold(loc, obs)
        # the value loss always trains the critic; the policy terms are weighted, and
        # off while the critic warms up
        policy_terms = ppo_total - metrics["v_loss"]
        w_reinforcement = config.reinforcement_weight * ppo.policy_terms_on(iteration, warmup_iterations)
        total = (w_reinforcement * policy_terms + metrics["v_loss"]
                 + w_imitation * imitation["loss"] + config.grounding_weight * grounding["loss"]
                 + config.speed_hold_weight * speed["loss"])  # fmt: skip
        metrics = {**metrics, "total_loss": total, "imitation_weight": w_imitation,
                   "reinforcement_weight": w_reinforcement,
                   **{f"imitation_{k}": v for k, v in imitation.items()},
                   **{f"grounding_{k}": v for k, v in grounding.items()},
                   **{f"speed_hold_{k}": v for k, v in speed.items()}}  # fmt: skip
        return total, metrics

    return loss


VALIDATION_SEED_OFFSET = 500  # validation scenes: train split, seeds the pool never uses


def scene_pool(config: NavigationConfig, robot: str, language: LanguageRun, num: int | None = None,
               seed_offset: int = 0) -> scenes_lib.Scene:  # fmt: skip
    """Train-split scenes of every scenario of the config, stacked: the training pool
    (``num`` = scenes_per_scenario), or with a seed offset the validation scenes."""
    pools = []
    for i, scenario in enumerate(config.scenarios):
        pool, _ = scenes_lib.generate_scenes(robot, "train", scenario, num or config.scenes_per_scenario,
                                             config.scene_seed + 1000 * i + seed_offset, language.vocab,
                                             language.tokenizer, config.scenes,
                                             config.nav.control_dt)  # fmt: skip
        pools.append(pool)
    return jax.tree.map(lambda *xs: np.concatenate(xs), *pools)


def make_validation(env: NavEnv, config: NavigationConfig, robot: str, language: LanguageRun):
    """``validate(l2mm_params) -> {"validation/success", "validation/spl"}`` on the
    validation scenes (train split, ``validation_scenes_per_scenario`` of each scenario,
    seeds the training pool never uses), each played once to its time limit with the
    deterministic action (predicted motion, argmax states) and a fixed key, so equal
    params score equally."""
    scenes = scene_pool(config, robot, language, config.validation_scenes_per_scenario, VALIDATION_SEED_OFFSET)
    shortest = scenes_lib.task_shortest_path(scenes)
    scenes = jax.tree.map(jnp.asarray, scenes)
    keys = jax.random.split(jax.random.PRNGKey(config.scene_seed), int(scenes.num_subgoals.shape[0]))

    @jax.jit
    def outcome(l2mm_params):
        policy = make_l2mm_policy(language.models, {"l2mm": l2mm_params, "ioe": language.params["ioe"]})
        final, _ = make_rollout(env, policy, env.config.episode_steps)(scenes, keys)
        return episode_success(final), final.stats["path_length"]

    def validate(l2mm_params) -> dict:
        success, taken = jax.device_get(outcome(jax.device_get(l2mm_params)))
        return {"validation/success": float(np.mean(success)),
                "validation/spl": spl(success, shortest, taken)}

    return validate


def validation_due(call: int, config: NavigationConfig) -> bool:
    """Whether call ``call`` (from 0) is validated: every ``validation_every``-th, and the last."""
    return (call + 1) % config.validation_every == 0 or call + 1 == config.ppo.num_calls


def replaces_best(best: dict, candidate: dict, max_drop_points: float, spl_margin: float) -> bool:
    """Whether a call's figures (``validation/success``, ``validation/spl``,
    ``heldout_drop_points``) make it the new best: grounding within budget, and higher
    validation success, or the same success with an SPL more than ``spl_margin`` higher
    (once the pretrained L2MM completes every validation scene, only its paths can get
    better; a gain below the margin is not worth replacing a model already validated)."""
    if candidate["heldout_drop_points"] > max_drop_points:
        return False
    if candidate["validation/success"] != best["validation/success"]:
        return candidate["validation/success"] > best["validation/success"]
    return candidate["validation/spl"] > best["validation/spl"] + spl_margin


def start_best(out: Path, language: LanguageRun, validate) -> tuple[dict, dict]:
    """(record, L2MM params) of the best so far, the same on every process: a resumed
    run's ``best/``, else the pretrained L2MM (call -1, saved as ``best/``). A resumed
    record is kept when its digest matches ``best/`` (a GPU re-measure costs about a
    minute per resumed command); without a match (a run killed between writing
    ``best/`` and ``best.json``, or an older record) the params are validated again."""
    record, params = {"call": -1, "heldout_drop_points": 0.0}, language.params["l2mm"]
    if distributed.is_primary() and (out / "best.json").exists():
        record = json.loads((out / "best.json").read_text())
        params = checkpoint.load_params(out / "best")["l2mm"]
        if record.get("params_sha256") != params_digest(params):
            record = {"call": record["call"], "heldout_drop_points": record["heldout_drop_points"]}
    record = distributed.share_from_primary(record)
    params = distributed.from_primary(params)
    if "validation/success" in record:  # resumed, and the record describes best/
        return record, params
    record = {**record, **validate(params), "params_sha256": params_digest(params)}
    if record["call"] < 0:  # a fresh run: the pretrained L2MM is the best so far
        distributed.run_on_primary(lambda: save_best(out, {"l2mm": params, "ioe": language.params["ioe"]}, record))
    else:  # best/ is already there; only its record is brought up to date
        distributed.run_on_primary(lambda: _write_best_record(out, record))
    return record, params


def params_digest(params) -> str:
    """sha256 of a parameter tree (each array's path, dtype, shape and bytes): whether
    ``best/`` holds the params ``best.json`` describes."""
    digest = hashlib.sha256()
    for path, leaf in jax.tree_util.tree_flatten_with_path(params)[0]:
        array = np.asarray(leaf)
        digest.update(f"{jax.tree_util.keystr(path)} {array.dtype} {array.shape}".encode())
        digest.update(np.ascontiguousarray(array).tobytes())
    return digest.hexdigest()


def save_best(out: Path, params: dict, record: dict) -> None:
    """``best/`` (Orbax, written atomically) and then ``best.json`` describing it
    (``record``, with the L2MM's ``params_sha256``)."""
    checkpoint.save_params(out / "best", params)
    _write_best_record(out, record)


def _write_best_record(out: Path, record: dict) -> None:
    tmp = out / "best.json.tmp"
    tmp.write_text(json.dumps(record, indent=2))
    tmp.replace(out / "best.json")


def imitated_teacher(nav_config: NavConfig, language: LanguageRun) -> NavConfig:
    """The env's config with ``teacher="pretrained"`` resolved to the teacher that labelled
    the L2MM's pretraining data (``generator.teacher``), so the fine-tune imitates on the
    states it visits what it learnt on the synthetic ones."""
    if nav_config.teacher != "pretrained":
        return nav_config
    generator = language.config.data.generator
    return dataclasses.replace(nav_config, teacher=generator.teacher, followed_classes=generator.followed_classes)


def _claim(out: Path, robot: str, config: NavigationConfig, language: LanguageRun) -> None:
    record = {"stage": "navigation", "robot": robot, "language_run": str(language.path.absolute()),
              "config": config_lib.to_dict(config)}  # fmt: skip
    if checkpoint.claim_run_dir(out, record, "robot, language run or config"):
        shutil.copy(language.path / "vocab.json", out / "vocab.json")
        # written from the loaded config: a bundle's config.json is not a language run's
        language_record = {"stage": "language", "config": config_lib.to_dict(language.config)}
        (out / "language_config.json").write_text(json.dumps(language_record, indent=2, sort_keys=True))


class Trainer(NamedTuple):
    """What the PPO loop takes to fine-tune an L2MM (``ppo_loop.run_calls``)."""

    env_fns: ppo.EnvFunctions
    networks: ppo_networks.PPONetworks
    optimizer: optax.GradientTransformation
    state: ppo.TrainingState
    loss: Callable


def make_trainer(config: NavigationConfig, robot: str, language: LanguageRun, env: NavEnv) -> Trainer:
    """The env over the training scenes, the networks (the L2MM from ``language``,
    computing in ``config.compute_dtype``), the optimiser, a fresh state and the loss."""
    env_fns = make_env_functions(env, scene_pool(config, robot, language))
    train = synthetic_samples(language, config.grounding_samples, "train")
    synthetic = jax.device_put({k: train[k] for k in TRAIN_FIELDS})
    models = language.models.with_dtype(compute_dtype(config.compute_dtype))
    networks = make_l2mm_networks(models, CRITIC_SIZE, config.ppo.value_hidden,
                                  language.params["l2mm"], config.init_log_std)  # fmt: skip
    optimizer = ppo.make_optimizer(config.ppo)
    state = ppo.init_training_state(config.ppo, networks, {"critic": (CRITIC_SIZE,)}, optimizer)
    return Trainer(env_fns, networks, optimizer, state, make_loss(networks, config, models, synthetic))


def train_navigation(
    config: NavigationConfig,
    from_run: str | Path,
    robot: str,
    out: str | Path,
    progress: bool = True,
    devices=None,
    max_seconds: float | None = None,
    locomotion_policy_dir: str | Path | None = None,
) -> dict:
    """Fine-tunes the L2MM of ``from_run`` in closed loop on ``robot`` into ``out``.

    Returns:
        The summary also written to ``out/summary.json``: the run's figures and the
        synthetic held-out accuracies before and after.
    """
    out = Path(out)
    log = _printer(progress)
    language = load_language_run(from_run)
    env = make_nav_env(robot, imitated_teacher(config.nav, language), locomotion_policy_dir,  # an unknown robot fails here
                       language.vocab.class_names)  # fmt: skip
    distributed.run_on_primary(lambda: _claim(out, robot, config, language))
    mesh = make_mesh(devices)
    config.ppo.check(mesh.devices.size)
    log(f"generating {len(config.scenarios)} x {config.scenes_per_scenario} training scenes")
    trainer = make_trainer(config, robot, language, env)
    heldout = synthetic_samples(language, config.heldout_samples, "heldout")
    # with several processes each measures the same accuracy on its own devices
    eval_mesh = make_mesh(jax.local_devices()) if distributed.process_count() > 1 else mesh
    eval_batch = make_eval_batch(language.models, eval_mesh)

    def heldout_accuracy(l2mm_params) -> dict:
        if eval_mesh is not mesh:
            l2mm_params = jax.device_get(l2mm_params)  # this process's copy
        metrics = evaluate(eval_batch, {"l2mm": l2mm_params, "ioe": language.params["ioe"]},
                           heldout, 1024, eval_mesh.devices.size)  # fmt: skip
        return {"heldout/mission": metrics["acc/mission"], "heldout/search": metrics["acc/search"],
                "heldout/motion_mse": metrics["mse/motion"]}  # fmt: skip

    pretrained = heldout_accuracy(language.params["l2mm"])
    log(f"pretrained L2MM: held-out mission {pretrained['heldout/mission']:.4f}, "
        f"search {pretrained['heldout/search']:.4f}")  # fmt: skip

    def drop_points(accuracy: dict) -> float:
        return round(100 * (pretrained["heldout/mission"] - accuracy["heldout/mission"]), 3)

    validate, best, best_l2mm = None, None, None
    if config.validation_scenes_per_scenario > 0:
        validate = make_validation(env, config, robot, language)
        best, best_l2mm = start_best(out, language, validate)
        which = "the pretrained L2MM" if best["call"] < 0 else f"call {best['call'] + 1}"
        log(f"validation success of the best so far ({which}): {best['validation/success']:.3f}, "
            f"SPL {best['validation/spl']:.3f}")

    def after_call(s: ppo.TrainingState) -> dict:
        nonlocal best, best_l2mm
        record = heldout_accuracy(s.params.policy["l2mm"])
        call = int(jax.device_get(s.env_steps)) // config.ppo.steps_per_call - 1
        if validate is None or not validation_due(call, config):
            return record
        l2mm = jax.device_get(s.params.policy["l2mm"])
        record.update(validate(l2mm))
        candidate = {"call": call,
                     "validation/success": record["validation/success"],
                     "validation/spl": record["validation/spl"],
                     "heldout_drop_points": drop_points(record)}  # fmt: skip
        if replaces_best(best, candidate, config.max_grounding_drop_points, config.best_spl_margin):
            best, best_l2mm = {**candidate, "params_sha256": params_digest(l2mm)}, l2mm
            distributed.run_on_primary(
                lambda: save_best(out, {"l2mm": l2mm, "ioe": language.params["ioe"]}, best))
            log(f"call {candidate['call'] + 1}: the best so far (validation success "
                f"{candidate['validation/success']:.3f}, SPL {candidate['validation/spl']:.3f})")  # fmt: skip
        return record

    state, run = ppo_loop.run_calls(
        out, trainer.state, trainer.env_fns, trainer.networks, trainer.optimizer, config.ppo, mesh,
        log=log, loss=trainer.loss, max_seconds=max_seconds, after_call=after_call,
    )  # fmt: skip
    if validate is None:  # keep the last call's parameters
        best_l2mm = jax.device_get(state.params.policy["l2mm"])
        params = {"l2mm": best_l2mm, "ioe": language.params["ioe"]}
        distributed.run_on_primary(lambda: checkpoint.save_params(out / "best", params))
    final = heldout_accuracy(best_l2mm)
    summary = {
        "stage": "navigation", "robot": robot, **run,
        "best": best, "heldout_pretrained": pretrained, "heldout_finetuned": final,
        "heldout_drop_points": drop_points(final),
    }  # fmt: skip
    distributed.run_on_primary(lambda: (out / "summary.json").write_text(json.dumps(summary, indent=2)))
    return summary


def synthetic_samples(language: LanguageRun, num: int, split: str) -> dict[str, np.ndarray]:
    """Synthetic samples of the language stage's generator: ``train`` templates with
    the run's seed (grounding), or ``heldout`` templates with its held-out seed (the
    language eval's set, whose accuracy must stay)."""
    from lovon_jax import dataset
    from lovon_jax.samples import from_columns

    data = language.config.data
    seed = data.seed if split == "train" else data.heldout_seed
    columns = dataset.generate(language.vocab, num, seed, split, data.generator)
    return from_columns(columns, language.vocab, language.tokenizer).arrays()
