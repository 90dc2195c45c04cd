"""Pretraining of the L2MM and the IOE on the synthetic instruction dataset.

Loss: β·MSE(motion) + CE(mission state) + CE(search state) for the L2MM, plus
CE(class) for the IOE, both trained in the same step. AdamW with warm-up and
cosine decay. The whole dataset lives on the device; each jitted call runs
``steps_per_call`` optimiser steps in a ``lax.scan``, gathering its batches and
building the token ids on the device.

Data-parallel over every visible device: the batch axis is split over a one-axis
``jax.sharding`` mesh, parameters are replicated.

A run directory holds ``config.json``, ``vocab.json``, ``metrics.jsonl``,
``tb/`` (TensorBoard), ``checkpoints/`` (Orbax, one per epoch: resume point),
``best/`` (the parameters that scored best on validation) and ``summary.json``.
A killed run resumes from its last epoch and ends with the same parameters as an
uninterrupted one.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from pathlib import Path
from typing import Any, Iterator

import flax
import jax
import jax.numpy as jnp
import numpy as np
import optax
from jax.sharding import Mesh, NamedSharding, PartitionSpec as P

from lovon_jax import config as config_lib
from lovon_jax import dataset, text
from lovon_jax.models import count_params, init_params
from lovon_jax.models.language import (
    INPUT_FIELDS,
    LanguageModels,
    build_models,
    forward,
    word_dropout,
)
from lovon_jax.samples import TokenizedSamples, load_samples
from lovon_jax.vocab import Vocabulary, load_vocabulary
from lovon_jax.train import checkpoint
from lovon_jax.train.presets import LanguageConfig

LABEL_FIELDS = ("motion", "mission_out", "search_out", "target_class")
TRAIN_FIELDS = INPUT_FIELDS + LABEL_FIELDS


@flax.struct.dataclass
class TrainState:
    """Everything that changes during training (and is checkpointed)."""

    step: jax.Array  # [] int32
    params: dict  # {"l2mm": ..., "ioe": ...}
    opt_state: optax.OptState
    key: jax.Array  # the run's base key; step keys are fold_in(key, step)


def compute_dtype(name: str):
    if name == "auto":
        return jnp.bfloat16 if jax.default_backend() in ("gpu", "tpu") else jnp.float32
    return {"float32": jnp.float32, "bfloat16": jnp.bfloat16}[name]


def make_optimizer(optim, total_steps: int) -> optax.GradientTransformation:
    warmup = int(optim.warmup_fraction * total_steps)
    schedule = optax.warmup_cosine_decay_schedule(
        init_value=0.0 if warmup else optim.learning_rate,
        peak_value=optim.learning_rate,
        warmup_steps=warmup,
        decay_steps=max(total_steps, warmup + 1),
        end_value=optim.learning_rate * optim.final_lr_fraction,
    )
    clip = [optax.clip_by_global_norm(optim.grad_clip)] if optim.grad_clip > 0 else []
    return optax.chain(*clip, optax.adamw(schedule, weight_decay=optim.weight_decay))


def loss_terms(outputs: dict, batch: dict) -> dict[str, jax.Array]:
    """Per-term losses and accuracies of one batch (means over the batch)."""
    ce = optax.softmax_cross_entropy_with_integer_labels
    return {
        "loss/motion_mse": jnp.mean((outputs["motion"] - batch["motion"]) ** 2),
        "loss/mission_ce": jnp.mean(ce(outputs["mission_logits"], batch["mission_out"])),
        "loss/search_ce": jnp.mean(ce(outputs["search_logits"], batch["search_out"])),
        "loss/ioe_ce": jnp.mean(ce(outputs["class_logits"], batch["target_class"])),
        "acc/mission": jnp.mean(jnp.argmax(outputs["mission_logits"], -1) == batch["mission_out"]),
        "acc/search": jnp.mean(jnp.argmax(outputs["search_logits"], -1) == batch["search_out"]),
        "acc/ioe": jnp.mean(jnp.argmax(outputs["class_logits"], -1) == batch["target_class"]),
    }


def total_loss(terms: dict, beta: float) -> jax.Array:
    return (beta * terms["loss/motion_mse"] + terms["loss/mission_ce"]
            + terms["loss/search_ce"] + terms["loss/ioe_ce"])  # fmt: skip


def make_mesh(devices=None) -> Mesh:
    """A one-axis ("data") mesh over ``devices`` (default: every visible device)."""
    return Mesh(np.array(devices if devices is not None else jax.devices()), ("data",))


def batch_sharding(mesh: Mesh) -> NamedSharding:
    """Index arrays [steps, B]: the batch axis split over the devices."""
    return NamedSharding(mesh, P(None, "data"))


def make_train_chunk(models: LanguageModels, optimizer, beta: float, mesh: Mesh,
                     droppable: np.ndarray, word_dropout_rate: float):  # fmt: skip
    """``train_chunk(state, data, index [S, B]) -> (state, mean metrics)``, jitted."""
    replicated = NamedSharding(mesh, P())
    split = NamedSharding(mesh, P("data"))
    droppable = jnp.asarray(droppable)

    def train_chunk(state: TrainState, data: dict, index: jax.Array):
        def step(state: TrainState, batch_index: jax.Array):
            batch = {k: v[batch_index] for k, v in data.items()}
            batch = jax.lax.with_sharding_constraint(batch, split)
            key_words, key = jax.random.split(jax.random.fold_in(state.key, state.step))
            batch = word_dropout(batch, droppable, word_dropout_rate, key_words)

            def loss_fn(params):
                outputs = forward(models, params, batch, deterministic=False, key=key)
                terms = loss_terms(outputs, batch)
                return total_loss(terms, beta), terms

            grads, terms = jax.grad(loss_fn, has_aux=True)(state.params)
            updates, opt_state = optimizer.update(grads, state.opt_state, state.params)
            params = optax.apply_updates(state.params, updates)
            return state.replace(step=state.step + 1, params=params, opt_state=opt_state), terms

        state, terms = jax.lax.scan(step, state, index)
        return state, jax.tree.map(jnp.mean, terms)

    return jax.jit(
        train_chunk,
        in_shardings=(replicated, replicated, batch_sharding(mesh)),
        out_shardings=(replicated, replicated),
        donate_argnums=(0,),
    )


def make_eval_batch(models: LanguageModels, mesh: Mesh):
    """``eval_batch(params, batch) -> summed metrics`` over a sharded batch."""
    split = NamedSharding(mesh, P("data"))

    @jax.jit
    def eval_batch(params, batch, valid):
        batch = jax.lax.with_sharding_constraint(batch, split)
        out = forward(models, params, batch)
        sq = (out["motion"] - batch["motion"]) ** 2
        hits = {
            "mission": jnp.argmax(out["mission_logits"], -1) == batch["mission_out"],
            "search": jnp.argmax(out["search_logits"], -1) == batch["search_out"],
            "ioe": jnp.argmax(out["class_logits"], -1) == batch["target_class"],
        }
        sums = {f"acc/{k}": jnp.sum(v * valid) for k, v in hits.items()}
        sums["mse/motion"] = jnp.sum(sq.mean(-1) * valid)
        for i, name in enumerate(("vx", "vy", "wz")):
            sums[f"mse/{name}"] = jnp.sum(sq[:, i] * valid)
        return sums

    return eval_batch


def evaluate(eval_batch, params, arrays: dict, batch_size: int, num_devices: int) -> dict:
    """Accuracies and motion MSE over all samples (fixed batch shape, last padded)."""
    n = len(arrays["cur_len"])
    batch_size = max(num_devices, min(batch_size, n) // num_devices * num_devices)
    totals: dict[str, float] = {}
    for start in range(0, n, batch_size):
        batch = {k: np.asarray(arrays[k][start : start + batch_size]) for k in TRAIN_FIELDS}
        count = len(batch["cur_len"])
        valid = np.arange(batch_size) < count
        if count < batch_size:
            batch = {k: np.concatenate([v, np.repeat(v[-1:], batch_size - count, 0)])
                     for k, v in batch.items()}  # fmt: skip
        for k, v in jax.device_get(eval_batch(params, batch, valid)).items():
            totals[k] = totals.get(k, 0.0) + float(v)
    return {k: v / n for k, v in totals.items()}


def selection_score(metrics: dict) -> float:
    """Best-on-validation: both state accuracies and the IOE, then the motion error."""
    return (metrics["acc/mission"] + metrics["acc/search"] + metrics["acc/ioe"]
            - metrics["mse/motion"])  # fmt: skip


def split_train_val(samples: TokenizedSamples, val_fraction: float, seed: int):
    order = np.random.default_rng([seed, 7]).permutation(len(samples))
    n_val = max(1, int(round(val_fraction * len(samples))))
    return samples.select(np.sort(order[n_val:])), samples.select(np.sort(order[:n_val]))


def epoch_batches(n_train: int, batch_size: int, steps_per_call: int, seed: int,
                  epoch: int) -> Iterator[np.ndarray]:  # fmt: skip
    """The epoch's shuffled batch indices, ``steps_per_call`` batches at a time."""
    order = np.random.default_rng([seed, epoch]).permutation(n_train).astype(np.int32)
    steps = n_train // batch_size
    for first in range(0, steps, steps_per_call):
        last = min(first + steps_per_call, steps)
        yield order[first * batch_size : last * batch_size].reshape(-1, batch_size)


def init_state(models: LanguageModels, optimizer, seed: int) -> TrainState:
    key_l2mm, key_ioe, key_run = jax.random.split(jax.random.PRNGKey(seed), 3)
    params = {"l2mm": init_params(models.l2mm, key_l2mm), "ioe": init_params(models.ioe, key_ioe)}
    return TrainState(step=jnp.zeros((), jnp.int32), params=params,
                      opt_state=optimizer.init(params), key=key_run)  # fmt: skip


# ---------------------------------------------------------------------------
# The run directory.
# ---------------------------------------------------------------------------


def prepare_data(config: LanguageConfig, out: Path, data_path: str | None, progress: bool):
    """The run's dataset: ``--data`` if given, else generated into ``out/data``."""
    if data_path is None:
        data_path = out / "data"
        if not (data_path / "meta.json").exists():
            vocab = load_vocabulary(config.classes)
            columns = dataset.generate(vocab, config.data.num_samples, config.data.seed,
                                       "train", config.data.generator, progress)  # fmt: skip
            dataset.write_columns(columns, data_path, vocab, {"seed": config.data.seed, "split": "train",
                                                               "options": vars(config.data.generator)})  # fmt: skip
    vocab = load_vocabulary(config.classes) if Path(data_path).suffix == ".jsonl" else None
    return load_samples(data_path, vocab)


def _write_config(out: Path, config: LanguageConfig, vocab: Vocabulary) -> None:
    record = {"stage": "language", "config": config_lib.to_dict(config)}
    if checkpoint.claim_run_dir(out, record, "config"):
        (out / "vocab.json").write_text(json.dumps(vocab.to_json(), indent=1))


class MetricsLog:
    """``metrics.jsonl`` plus TensorBoard; on resume, drops lines past the checkpoint."""

    def __init__(self, out: Path, resume_epoch: int, index_key: str = "epoch"):
        self.path = out / "metrics.jsonl"
        lines = self.path.read_text().splitlines() if self.path.exists() else []
        kept = [l for l in lines if l.strip() and json.loads(l).get(index_key, 0) <= resume_epoch]
        self.path.write_text("".join(l + "\n" for l in kept))
        from tensorboardX import SummaryWriter

        self.writer = SummaryWriter(str(out / "tb"))

    def write(self, record: dict) -> None:
        with open(self.path, "a") as f:
            f.write(json.dumps(record) + "\n")
        for key, value in record.items():
            if isinstance(value, (int, float)) and "/" in key:
                self.writer.add_scalar(key, value, record["step"])
        self.writer.flush()


def train_language(
    config: LanguageConfig,
    out: str | Path,
    data_path: str | None = None,
    progress: bool = True,
    devices=None,
) -> dict:
    """Pretrains the L2MM and the IOE; resumes if ``out`` holds a cut run.

    Args:
        config: the stage's config.
        out: the run directory.
        data_path: a dataset to train on (default: generate one into ``out/data``).
        progress: print progress to stderr.
        devices: the devices to split batches over (default: all visible).

    Returns:
        The summary also written to ``out/summary.json``.
    """
    out = Path(out)
    log = _printer(progress)
    samples, vocab = prepare_data(config, out, data_path, progress)
    _write_config(out, config, vocab)
    tokenizer = text.Tokenizer.from_vocabulary(vocab)
    models = build_models(tokenizer.vocab_size, text.class_tokens(tokenizer, vocab.class_names),
                          config.l2mm, config.ioe, compute_dtype(config.compute_dtype))  # fmt: skip
    train, val = split_train_val(samples, config.data.val_fraction, config.data.seed)
    batch = config.optim.batch_size
    mesh = make_mesh(devices)
    num_devices = mesh.devices.size
    if batch % num_devices:
        raise config_lib.ConfigError(
            f"optim.batch_size {batch} is not divisible by the {num_devices} devices"
        )
    if len(train) < batch:
        raise config_lib.ConfigError(f"{len(train)} training samples < batch {batch}")
    steps_per_epoch = len(train) // batch
    optimizer = make_optimizer(config.optim, steps_per_epoch * config.optim.epochs)
    state = init_state(models, optimizer, config.seed)
    best = {"params": _snapshot(state.params), "score": np.asarray(-np.inf),
            "epoch": np.asarray(-1)}  # fmt: skip
    manager = checkpoint.manager(out / "checkpoints")
    start_epoch = 0
    if manager.latest_step() is not None:
        restored = checkpoint.restore(manager, {"state": state, "best": best})
        state, best = restored["state"], restored["best"]
        start_epoch = int(manager.latest_step()) + 1
        log(f"resuming {out} after epoch {start_epoch - 1}")
    metrics_log = MetricsLog(out, start_epoch - 1)
    l2mm_count, ioe_count = count_params(state.params["l2mm"]), count_params(state.params["ioe"])
    log(f"L2MM {l2mm_count:,} parameters, IOE {ioe_count:,}; {len(train):,} train / "
        f"{len(val):,} val samples; {num_devices} device(s) [{jax.default_backend()}]")  # fmt: skip
    replicated = NamedSharding(mesh, P())
    state = jax.device_put(state, replicated)  # committed like the jitted outputs
    train_data = jax.device_put({k: train.arrays()[k] for k in TRAIN_FIELDS}, replicated)
    val_arrays = {k: val.arrays()[k] for k in TRAIN_FIELDS}
    train_chunk = make_train_chunk(models, optimizer, config.optim.beta, mesh,
                                   tokenizer.droppable(vocab), config.word_dropout)  # fmt: skip
    eval_batch = make_eval_batch(models, mesh)
    for epoch in range(start_epoch, config.optim.epochs):
        started, seen, train_metrics = time.perf_counter(), 0, []
        bar = _bar(steps_per_epoch, f"epoch {epoch + 1}/{config.optim.epochs}", progress)
        for index in epoch_batches(len(train), batch, config.steps_per_call, config.seed, epoch):
            index = jax.device_put(index, batch_sharding(mesh))
            state, terms = train_chunk(state, train_data, index)
            train_metrics.append(jax.device_get(terms))
            seen += index.size
            bar.update(index.shape[0])
        jax.block_until_ready(state.step)
        elapsed = time.perf_counter() - started
        bar.close()
        val_metrics = evaluate(eval_batch, state.params, val_arrays, config.eval_batch_size,
                               num_devices)  # fmt: skip
        score = selection_score(val_metrics)
        if score > best["score"]:
            best = {"params": _snapshot(state.params), "score": np.asarray(score),
                    "epoch": np.asarray(epoch)}  # fmt: skip
        record = {
            "epoch": epoch, "step": int(state.step), "time_s": round(elapsed, 3),
            "train/samples_per_s": round(seen / elapsed, 1),
            **{f"train/{k}": float(np.mean([m[k] for m in train_metrics])) for k in train_metrics[0]},
            **{f"val/{k}": v for k, v in val_metrics.items()},
        }  # fmt: skip
        metrics_log.write(record)
        log(f"epoch {epoch + 1}: val mission {val_metrics['acc/mission']:.4f} search "
            f"{val_metrics['acc/search']:.4f} ioe {val_metrics['acc/ioe']:.4f} motion mse "
            f"{val_metrics['mse/motion']:.2e} ({seen / elapsed:,.0f} samples/s)")  # fmt: skip
        checkpoint.save(manager, epoch, {"state": state, "best": best})
    manager.wait_until_finished()
    checkpoint.save_params(out / "best", best["params"])
    summary = {
        "stage": "language", "best_epoch": int(best["epoch"]),
        "l2mm_params": l2mm_count, "ioe_params": ioe_count,
        "num_devices": num_devices, "backend": jax.default_backend(),
        "final_val": {k: v for k, v in record.items() if k.startswith("val/")}
        if config.optim.epochs > start_epoch else _last_record(out),
    }  # fmt: skip
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary


def _snapshot(params):
    """A copy that survives the next call donating the training state's buffers."""
    return jax.tree.map(lambda x: jnp.array(x, copy=True), params)


def _last_record(out: Path) -> dict:
    lines = (out / "metrics.jsonl").read_text().splitlines()
    return {k: v for k, v in json.loads(lines[-1]).items() if k.startswith("val/")} if lines else {}


def _printer(enabled: bool):
    def log(message: str) -> None:  # the time of day: how long each phase took, in any log
        if enabled:
            print(f"{time.strftime('%H:%M:%S')} {message}", file=sys.stderr, flush=True)

    return log


def _bar(total: int, desc: str, enabled: bool):
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="step", disable=None if enabled else True, leave=False)


# ---------------------------------------------------------------------------
# Loading a trained run (for eval, predict, the next stages and export).
# ---------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class LanguageRun:
    """A finished language stage, loaded."""

    path: Path
    config: LanguageConfig
    vocab: Vocabulary
    tokenizer: text.Tokenizer
    models: LanguageModels
    params: Any


def _language_run(path: Path, stored_config: dict, vocab: Vocabulary, tokenizer: text.Tokenizer,
                  params: Any, dtype: Any) -> LanguageRun:  # fmt: skip
    """The models of a stored language config, with ``params`` as device arrays (never NumPy)."""
    config = config_lib.from_dict(LanguageConfig, stored_config)
    models = build_models(tokenizer.vocab_size, text.class_tokens(tokenizer, vocab.class_names),
                          config.l2mm, config.ioe, dtype)  # fmt: skip
    return LanguageRun(path, config, vocab, tokenizer, models, jax.tree.map(jnp.asarray, params))


def _bundle_language_run(path: Path, dtype: Any) -> LanguageRun:
    from lovon_jax.runtime.bundle import BundleError, load_bundle

    bundle = load_bundle(path)  # checks the checksums, the version and the shapes
    if not isinstance(bundle.config.get("language"), dict):
        raise BundleError(f"{path}/config.json keeps no language config; export the bundle again")
    params = {"l2mm": bundle.l2mm_params, "ioe": bundle.ioe_params}
    return _language_run(path, bundle.config["language"], bundle.vocab, bundle.tokenizer, params, dtype)


def _stage(directory: Path) -> str | None:
    path = directory / "config.json"
    return json.loads(path.read_text()).get("stage") if path.exists() else None


def find_language_dir(run: str | Path, finetuned: bool = False) -> Path:
    """The directory of a trained L2MM and IOE.

    Accepts a language stage, a navigation (fine-tuning) stage, or a pipeline
    RUN_DIR; for a RUN_DIR, ``finetuned`` picks its navigation stage when that has
    finished (else its language stage).
    """
    run = Path(run)
    candidates = [run, run / "navigation", run / "language"] if finetuned else [run, run / "language"]
    for candidate in candidates:
        if _stage(candidate) in ("language", "navigation"):
            if (candidate / "best").exists():
                return candidate
            if candidate == run or _stage(candidate) == "language":
                raise FileNotFoundError(f"{candidate}: training has not finished (no best/); "
                                        f"run `lovon train {_stage(candidate)}` again to resume it")  # fmt: skip
    raise FileNotFoundError(f"{run}: neither a language run nor a pipeline RUN_DIR with one")


def load_language_run(run: str | Path, dtype: Any = jnp.float32, finetuned: bool = False) -> LanguageRun:
    """A trained L2MM and IOE (see :func:`find_language_dir`); a navigation stage keeps
    its language stage's config in ``language_config.json``. A bundle (``lovon export``)
    is read as the run it was exported from: its models, vocabulary and language config."""
    from lovon_jax.runtime.bundle import is_bundle

    if is_bundle(run):
        return _bundle_language_run(Path(run), dtype)
    path = find_language_dir(run, finetuned)
    config_file = "language_config.json" if _stage(path) == "navigation" else "config.json"
    stored = json.loads((path / config_file).read_text())
    vocab = Vocabulary.from_json(json.loads((path / "vocab.json").read_text()), str(path / "vocab.json"))
    tokenizer = text.Tokenizer.from_vocabulary(vocab)
    return _language_run(path, stored["config"], vocab, tokenizer, checkpoint.load_params(path / "best"), dtype)
