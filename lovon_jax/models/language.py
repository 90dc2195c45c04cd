"""The L2MM and the IOE together: their inputs built from sample arrays, in jit.

Training, validation, evaluation and prediction all go through
:func:`forward`, so the token ids a model sees are built one way only
(:func:`lovon_jax.text.encode_l2mm`), never from formatted strings.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from lovon_jax import text
from lovon_jax.models.encoder import TransformerConfig
from lovon_jax.models.ioe import IOE
from lovon_jax.models.l2mm import L2MM

INPUT_FIELDS = (
    "prev_ids", "prev_len", "cur_ids", "cur_len", "detected_class", "conf", "cx", "cy",
    "w", "h", "mission_in", "search_in",
)  # fmt: skip


@dataclasses.dataclass(frozen=True)
class LanguageModels:
    """The two networks and the token table of the detection field."""

    l2mm: L2MM
    ioe: IOE
    class_table: text.ClassTokens

    @property
    def l2mm_max_len(self) -> int:
        return self.l2mm.config.max_len

    @property
    def ioe_max_len(self) -> int:
        return self.ioe.config.max_len

    def with_dtype(self, dtype: Any) -> LanguageModels:
        """The same networks computing their matmuls in ``dtype`` (same params)."""
        return dataclasses.replace(self, l2mm=self.l2mm.clone(dtype=dtype), ioe=self.ioe.clone(dtype=dtype))


def build_models(
    vocab_size: int,
    class_table: text.ClassTokens,
    l2mm_config: TransformerConfig,
    ioe_config: TransformerConfig,
    dtype: Any = jnp.float32,
) -> LanguageModels:
    num_classes = int(class_table.lengths.shape[0]) - 1
    return LanguageModels(
        l2mm=L2MM(vocab_size=vocab_size, config=l2mm_config, dtype=dtype),
        ioe=IOE(vocab_size=vocab_size, num_classes=num_classes, config=ioe_config, dtype=dtype),
        class_table=class_table,
    )


def encode_l2mm_inputs(models: LanguageModels, batch: dict) -> jax.Array:
    """The L2MM's token ids [B, 64] int32 from a batch of sample arrays (jit-able)."""
    table = text.ClassTokens(jnp.asarray(models.class_table.ids),
                             jnp.asarray(models.class_table.lengths))  # fmt: skip
    return text.encode_l2mm(
        table, batch["prev_ids"], batch["prev_len"], batch["cur_ids"], batch["cur_len"],
        batch["detected_class"], batch["conf"], batch["cx"], batch["cy"], batch["w"],
        batch["h"], batch["mission_in"], batch["search_in"],
        max_len=models.l2mm_max_len, xp=jnp,
    )  # fmt: skip


def encode_inputs(models: LanguageModels, batch: dict) -> tuple[jax.Array, jax.Array]:
    """Token ids of both models from a batch of sample arrays (jit-able).

    Returns:
        (l2mm_ids [B, 64] int32, ioe_ids [B, L_ioe] int32).
    """
    ioe_ids = text.encode_ioe(batch["cur_ids"], batch["cur_len"], models.ioe_max_len, jnp)
    return encode_l2mm_inputs(models, batch), ioe_ids


def l2mm_forward(models: LanguageModels, l2mm_params: dict, batch: dict) -> dict[str, jax.Array]:
    """The L2MM alone (no dropout): ``motion`` [B, 3], ``mission_logits`` [B, 4],
    ``search_logits`` [B, 2] (what acting in closed loop needs)."""
    out = models.l2mm.apply({"params": l2mm_params}, encode_l2mm_inputs(models, batch),
                            deterministic=True)  # fmt: skip
    return {"motion": out.motion, "mission_logits": out.mission_logits,
            "search_logits": out.search_logits}  # fmt: skip


def forward(
    models: LanguageModels,
    params: dict,
    batch: dict,
    *,
    deterministic: bool = True,
    key: jax.Array | None = None,
) -> dict[str, jax.Array]:
    """Runs both models on a batch of sample arrays.

    Args:
        models: the networks.
        params: ``{"l2mm": ..., "ioe": ...}``.
        batch: arrays named as in :data:`INPUT_FIELDS`.
        deterministic: no dropout when True.
        key: the dropout key when ``deterministic`` is False.

    Returns:
        ``motion`` [B, 3], ``mission_logits`` [B, 4], ``search_logits`` [B, 2],
        ``class_logits`` [B, C], all float32.
    """
    l2mm_ids, ioe_ids = encode_inputs(models, batch)
    rngs = {}
    if not deterministic:
        key_l2mm, key_ioe = jax.random.split(key)
        rngs = {"l2mm": {"dropout": key_l2mm}, "ioe": {"dropout": key_ioe}}
    out = models.l2mm.apply({"params": params["l2mm"]}, l2mm_ids,
                            deterministic=deterministic, rngs=rngs.get("l2mm"))  # fmt: skip
    class_logits = models.ioe.apply({"params": params["ioe"]}, ioe_ids,
                                    deterministic=deterministic, rngs=rngs.get("ioe"))  # fmt: skip
    return {
        "motion": out.motion,
        "mission_logits": out.mission_logits,
        "search_logits": out.search_logits,
        "class_logits": class_logits,
    }


def word_dropout(batch: dict, droppable: jax.Array, rate: float, key: jax.Array) -> dict:
    """Hides filler words of both instructions behind [UNK] (training only).

    The same positions are hidden in the previous and the current instruction, so
    two equal instructions stay equal. Object words and numbers are never hidden.

    Args:
        batch: sample arrays with ``prev_ids`` and ``cur_ids`` [B, W].
        droppable: [V] bool, :meth:`lovon_jax.text.Tokenizer.droppable`.
        rate: the probability of hiding a droppable word.
        key: PRNG key.
    """
    hide = jax.random.bernoulli(key, rate, batch["cur_ids"].shape)  # [B, W]
    masked = {}
    for name in ("prev_ids", "cur_ids"):
        ids = batch[name]
        masked[name] = jnp.where(hide & droppable[ids], text.UNK_ID, ids)
    return {**batch, **masked}


def make_predict(models: LanguageModels):
    """A jitted ``predict(params, batch) -> outputs`` (probabilities, not logits)."""

    @jax.jit
    def predict(params, batch):
        out = forward(models, params, batch)
        return {
            "motion": out["motion"],
            "mission_probs": jax.nn.softmax(out["mission_logits"]),
            "search_probs": jax.nn.softmax(out["search_logits"]),
            "class_probs": jax.nn.softmax(out["class_logits"]),
        }

    return predict


def predict_arrays(predict, params, arrays: dict[str, np.ndarray], batch_size: int) -> dict:
    """Runs ``predict`` over arrays in fixed-size batches (the last one padded).

    Returns:
        NumPy outputs with N rows each.
    """
    n = len(arrays["cur_len"])
    inputs = {k: np.asarray(arrays[k]) for k in INPUT_FIELDS}
    batch_size = min(batch_size, max(n, 1))
    chunks = []
    for start in range(0, n, batch_size):
        batch = {k: v[start : start + batch_size] for k, v in inputs.items()}
        missing = batch_size - len(batch["cur_len"])
        if missing:
            batch = {k: np.concatenate([v, np.repeat(v[-1:], missing, 0)]) for k, v in batch.items()}
        out = jax.device_get(predict(params, batch))
        chunks.append({k: v[: batch_size - missing] for k, v in out.items()})
    return {k: np.concatenate([c[k] for c in chunks]) for k in chunks[0]}
