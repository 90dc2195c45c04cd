"""The L2MM and the IOE in PyTorch, timed side by side with the NumPy runtime.

Issue 6 sets the runtime's batch-1 targets against "the reference's own PyTorch
API". This script builds a PyTorch model of the project's architecture (the
same token features, pre-LayerNorm blocks, tanh GELU, ``[CLS]`` readout and
heads; ``lovon_jax/models/encoder.py``), loads the *same* random parameters as
the NumPy runtime (``lovon_jax.models.init_params``, as ``lovon bench runtime``
does), checks that both give the same outputs, and times one step at batch 1 on
one thread, the variants interleaved in rounds so that the machine's load falls
on all of them alike::

    python benchmarks/torch_reference.py --out torch_reference.json

What a step is (every variant, the NumPy runtime included): the step's arrays
(instructions tokenized once, a new detection every step, drawn as in
``lovon_jax.runtime.measure_latency``) -> token ids (``text.encode_l2mm``, the
same NumPy code for all) -> the model -> motion and the state probabilities.

The variants:

- ``numpy_runtime``: ``LanguageRuntime.step`` (its caches, trimming and folds;
  docs/runtime.md).
- ``torch_full_pad``: the full forward every call over the ids padded to
  ``max_len`` (64), the features computed from the ids inside the model. This is
  what the reference's own PyTorch API does (a full forward of the padded input
  on every call), so it is the like-for-like "reference" figure.
- ``torch_full_trim``: the same, the PAD columns cut first (exact).
- ``torch_builtin_pad``: ``torch.nn.TransformerEncoder`` (norm_first, its fused
  inference fast path) over the padded ids; exact GELU, so its outputs differ a
  little (reported, not asserted).
- ``torch_cached``: the runtime's shortcuts in PyTorch: trimmed; the instruction
  prefix's input vectors, exact-match bits and first-block projections computed
  once per instruction pair (the instruction changes once per sub-goal); the last
  block for the ``[CLS]`` row only.

The IOE runs once per sub-goal on a new instruction (tokenizing it included);
there is nothing to cache, so only the full forward is timed.
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import json
import os
import platform
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from lovon_jax import runtime, text

L2MM_HEAD_WIDTHS = (3, 4, 2)  # motion, mission logits, search logits
EPS = 1e-6  # every LayerNorm (lovon_jax.models.encoder.LAYER_NORM_EPS)


# ---------------------------------------------------------------------------
# The model in PyTorch.
# ---------------------------------------------------------------------------


def _t(array) -> torch.Tensor:
    return torch.tensor(np.asarray(array, np.float32))


def _linear(params: dict, d_in: int, d_out: int) -> nn.Linear:
    """An nn.Linear holding a Flax Dense's kernel [d_in, d_out] and bias."""
    layer = nn.Linear(d_in, d_out)
    layer.weight.data = _t(params["kernel"]).T.contiguous()
    layer.bias.data = _t(params["bias"])
    return layer


def _layer_norm(params: dict, d: int) -> nn.LayerNorm:
    layer = nn.LayerNorm(d, eps=EPS)
    layer.weight.data = _t(params["scale"])
    layer.bias.data = _t(params["bias"])
    return layer


class Block(nn.Module):
    """Pre-LayerNorm block: multi-head self-attention, then a tanh-GELU MLP."""

    def __init__(self, params: dict, d: int, heads: int, ff: int):
        super().__init__()
        self.heads = heads
        self.ln_attn = _layer_norm(params["ln_attn"], d)
        attn = params["attn"]
        self.qkv = nn.Linear(d, 3 * d)  # the query, key and value Dense side by side
        self.qkv.weight.data = torch.cat(
            [_t(attn[n]["kernel"]).T for n in ("query", "key", "value")]
        ).contiguous()
        self.qkv.bias.data = torch.cat(
            [_t(attn[n]["bias"]) for n in ("query", "key", "value")]
        )
        self.out = _linear(attn["out"], d, d)
        self.ln_mlp = _layer_norm(params["ln_mlp"], d)
        self.mlp_in = _linear(params["mlp_in"], d, ff)
        self.mlp_out = _linear(params["mlp_out"], ff, d)

    def split(self, y: torch.Tensor) -> torch.Tensor:
        b, n, d = y.shape  # [B, n, D] -> [B, H, n, Dh]
        return y.view(b, n, self.heads, d // self.heads).transpose(1, 2)

    def attend(self, q, k, v, mask) -> torch.Tensor:
        """q [B, Lq, D], k and v [B, L, D], mask [B, 1, 1, L] (True: attended) or None."""
        mixed = F.scaled_dot_product_attention(
            self.split(q), self.split(k), self.split(v), attn_mask=mask
        )  # [B, H, Lq, Dh]
        b, _, lq, _ = mixed.shape
        return mixed.transpose(1, 2).reshape(b, lq, -1)

    def finish(self, x: torch.Tensor, mixed: torch.Tensor) -> torch.Tensor:
        """The output projection and the MLP, with their residuals, on rows x."""
        x = x + self.out(mixed)
        h = F.gelu(self.mlp_in(self.ln_mlp(x)), approximate="tanh")
        return x + self.mlp_out(h)

    def forward(
        self, x: torch.Tensor, mask, qkv: torch.Tensor | None = None
    ) -> torch.Tensor:
        if qkv is None:
            qkv = self.qkv(self.ln_attn(x))
        q, k, v = qkv.chunk(3, dim=-1)
        return self.finish(x, self.attend(q, k, v, mask))

    def forward_cls(self, x: torch.Tensor, mask) -> torch.Tensor:
        """The block's output for the [CLS] row only (keys and values from every row)."""
        d = x.shape[-1]
        n = self.ln_attn(x)
        q = F.linear(n[:, :1], self.qkv.weight[:d], self.qkv.bias[:d])
        kv = F.linear(n, self.qkv.weight[d:], self.qkv.bias[d:])
        k, v = kv.chunk(2, dim=-1)
        return self.finish(x[:, :1], self.attend(q, k, v, mask))


class TorchEncoder(nn.Module):
    """The project's encoder and its heads (lovon_jax/models/encoder.py), in PyTorch.

    Input features, as in the Flax model: token embedding + number values (a
    [V, 2] table, ``text.number_values``) @ number directions + in-field position
    embedding + field embedding + exact-match vector; PAD keys masked.
    """

    def __init__(self, params: dict, shape: runtime.EncoderShape, heads: list[str]):
        super().__init__()
        enc = params["encoder"]
        d = shape.d_model
        self.shape = shape
        self.token_embed = nn.Embedding.from_pretrained(
            _t(enc["token_embed"]["embedding"])
        )
        vocab = self.token_embed.num_embeddings
        self.register_buffer(
            "number_table", torch.from_numpy(text.number_values(np.arange(vocab)))
        )
        self.number_embed = nn.Parameter(_t(enc["number_embed"]))
        self.pos_embed = nn.Parameter(_t(enc["pos_embed"]))
        self.segment_embed = nn.Parameter(_t(enc["segment_embed"]))
        self.match_embed = nn.Parameter(_t(enc["match_embed"]))
        self.blocks = nn.ModuleList(
            Block(enc[f"block_{i}"], d, shape.num_heads, shape.d_ff)
            for i in range(shape.num_layers)
        )
        self.ln_final = _layer_norm(enc["ln_final"], d)
        self.head = nn.Linear(d, 1)  # all heads side by side
        self.head.weight.data = torch.cat(
            [_t(params[h]["kernel"]).T for h in heads]
        ).contiguous()
        self.head.bias.data = torch.cat([_t(params[h]["bias"]) for h in heads])
        self._prefix_cache: dict[bytes, tuple[torch.Tensor, torch.Tensor]] = {}

    @staticmethod
    def fields(ids: torch.Tensor, first: int = 0) -> tuple[torch.Tensor, torch.Tensor]:
        """(field, position in field), ``text.segment_positions`` in torch.

        ``first`` is the field the row starts in (a row cut after some fields).
        """
        segment = first + torch.cumsum(ids == text.SEP_ID, -1)  # [B, L]
        start = (segment[:, None, :] < segment[:, :, None]).sum(-1)
        position = torch.arange(ids.shape[-1]) - start
        position = torch.where(segment < text.NUM_INSTRUCTION_SEGMENTS, 0, position)
        return segment.clamp(max=text.NUM_SEGMENTS - 1), position

    @staticmethod
    def overlap(ids: torch.Tensor, segment: torch.Tensor) -> torch.Tensor:
        """``text.instruction_overlap`` in torch.  # [B, L] bool"""
        words = (segment < text.NUM_INSTRUCTION_SEGMENTS) & (ids > text.SEP_ID)
        equal = ids[:, :, None] == ids[:, None, :]
        other = words[:, None, :] & (segment[:, None, :] != segment[:, :, None])
        return words & (equal & other).any(-1)

    def embed(self, ids, segment, position, overlap) -> torch.Tensor:
        x = self.token_embed(ids) + self.number_table[ids] @ self.number_embed
        x = x + self.pos_embed[position] + self.segment_embed[segment]
        return x + overlap[..., None].float() * self.match_embed

    def readout(self, x: torch.Tensor) -> torch.Tensor:
        return self.head(self.ln_final(x[:, 0]))

    def forward(self, ids: torch.Tensor) -> torch.Tensor:
        """The full forward.  ids [B, L] int64 -> all heads [B, K]."""
        segment, position = self.fields(ids)
        x = self.embed(ids, segment, position, self.overlap(ids, segment))
        pad = ids == text.PAD_ID
        mask = ~pad[:, None, None, :] if bool(pad.any()) else None
        for block in self.blocks:
            x = block(x, mask)
        return self.readout(x)

    def _prefix(self, prefix: np.ndarray) -> tuple[torch.Tensor, torch.Tensor]:
        """Input vectors and first-block projections of an instruction prefix, memoised."""
        key = prefix.tobytes()
        hit = self._prefix_cache.get(key)
        if hit is None:
            ids = torch.from_numpy(prefix.astype(np.int64))
            segment, position = self.fields(ids)
            x = self.embed(ids, segment, position, self.overlap(ids, segment))
            hit = (x, self.blocks[0].qkv(self.blocks[0].ln_attn(x)))
            self._prefix_cache[key] = hit
        return hit

    def forward_cached(self, ids_np: np.ndarray) -> torch.Tensor:
        """The forward with the runtime's shortcuts, batch 1.  ids [1, L] -> [1, K].

        The prefix ([CLS], the previous instruction, [SEP], the current one) ends
        at the second [SEP]; its rows depend on the instructions alone. The tail's
        fields and positions are those of the whole row shifted by one field; its
        exact-match bits are False (they are set on instruction words only).
        """
        assert ids_np.shape[0] == 1, "the cached forward is batch 1"
        used = np.flatnonzero(ids_np[0] != text.PAD_ID)
        row = ids_np[:, : used[-1] + 1]  # trimmed: no PAD left inside
        cut = int(np.flatnonzero(row[0] == text.SEP_ID)[1])
        x_pre, qkv_pre = self._prefix(row[:, :cut])
        tail = torch.from_numpy(row[:, cut:].astype(np.int64))
        segment, position = self.fields(tail, first=1)  # its first [SEP] opens field 2
        x_tail = self.embed(
            tail, segment, position, torch.zeros_like(tail, dtype=torch.bool)
        )
        first = self.blocks[0]
        x = torch.cat([x_pre, x_tail], 1)
        qkv = torch.cat([qkv_pre, first.qkv(first.ln_attn(x_tail))], 1)
        last = len(self.blocks) - 1
        x = first(x, None, qkv) if last > 0 else first.forward_cls(x, None)
        for i in range(1, last + 1):
            x = (
                self.blocks[i].forward_cls(x, None)
                if i == last
                else self.blocks[i](x, None)
            )
        return self.readout(x)


class BuiltinEncoder(TorchEncoder):
    """The same model on ``torch.nn.TransformerEncoder`` (norm_first, exact GELU).

    In eval mode under inference_mode its layers take PyTorch's fused fast path
    (``torch._transformer_encoder_layer_fwd``).
    """

    def __init__(self, params: dict, shape: runtime.EncoderShape, heads: list[str]):
        super().__init__(params, shape, heads)
        d = shape.d_model
        layer = nn.TransformerEncoderLayer(
            d,
            shape.num_heads,
            shape.d_ff,
            dropout=0.1,
            activation="gelu",
            layer_norm_eps=EPS,
            batch_first=True,
            norm_first=True,
        )
        self.stack = nn.TransformerEncoder(
            layer, shape.num_layers, enable_nested_tensor=False
        )
        for mine, theirs in zip(self.blocks, self.stack.layers, strict=True):
            theirs.self_attn.in_proj_weight.data = mine.qkv.weight.data.clone()
            theirs.self_attn.in_proj_bias.data = mine.qkv.bias.data.clone()
            theirs.self_attn.out_proj.weight.data = mine.out.weight.data.clone()
            theirs.self_attn.out_proj.bias.data = mine.out.bias.data.clone()
            for a, b in (
                (theirs.linear1, mine.mlp_in),
                (theirs.linear2, mine.mlp_out),
                (theirs.norm1, mine.ln_attn),
                (theirs.norm2, mine.ln_mlp),
            ):
                a.weight.data, a.bias.data = b.weight.data.clone(), b.bias.data.clone()
        del self.blocks

    def forward(self, ids: torch.Tensor) -> torch.Tensor:
        segment, position = self.fields(ids)
        x = self.embed(ids, segment, position, self.overlap(ids, segment))
        pad = ids == text.PAD_ID
        x = self.stack(x, src_key_padding_mask=pad if bool(pad.any()) else None)
        return self.readout(x)


# ---------------------------------------------------------------------------
# Inputs, steps, timing.
# ---------------------------------------------------------------------------


def _heads(out: torch.Tensor) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Motion, mission and search probabilities from the L2MM's heads [1, 9]."""
    motion, mission, search = out.split(L2MM_HEAD_WIDTHS, dim=-1)
    return (
        motion.numpy(),
        torch.softmax(mission, -1).numpy(),
        torch.softmax(search, -1).numpy(),
    )


def l2mm_steps(
    language, model: TorchEncoder, builtin: BuiltinEncoder
) -> dict[str, Callable]:
    """One callable per variant: step arguments -> (motion, mission probs, search probs)."""

    def trimmed(ids: np.ndarray) -> torch.Tensor:
        used = np.flatnonzero(np.any(ids != text.PAD_ID, axis=0))
        return torch.from_numpy(ids[:, : used[-1] + 1].astype(np.int64))

    def numpy_runtime(args):
        return tuple(language.step(*args))

    def full_pad(args):
        return _heads(
            model(torch.from_numpy(language.l2mm_ids(*args).astype(np.int64)))
        )

    def full_trim(args):
        return _heads(model(trimmed(language.l2mm_ids(*args))))

    def builtin_pad(args):
        return _heads(
            builtin(torch.from_numpy(language.l2mm_ids(*args).astype(np.int64)))
        )

    def cached(args):
        return _heads(model.forward_cached(language.l2mm_ids(*args)))

    return {
        "numpy_runtime": numpy_runtime,
        "torch_full_pad": full_pad,
        "torch_full_trim": full_trim,
        "torch_builtin_pad": builtin_pad,
        "torch_cached": cached,
    }


def ioe_steps(
    language, model: TorchEncoder, builtin: BuiltinEncoder
) -> dict[str, Callable]:
    """One callable per variant: instruction text -> (class index, probability)."""
    max_len = language.ioe_shape.max_len

    def ids_of(instruction: str) -> np.ndarray:
        ids, length = language.instruction_ids(instruction)
        return text.encode_ioe(ids[None], np.array([length], np.int32), max_len, np)

    def pick(logits: torch.Tensor) -> tuple[int, float]:
        probs = torch.softmax(logits[0], -1)
        index = int(torch.argmax(probs))
        return index, float(probs[index])

    def trimmed(ids: np.ndarray) -> torch.Tensor:
        used = np.flatnonzero(np.any(ids != text.PAD_ID, axis=0))
        return torch.from_numpy(ids[:, : used[-1] + 1].astype(np.int64))

    return {
        "numpy_runtime": language.extract_object,
        "torch_full_pad": lambda s: pick(
            model(torch.from_numpy(ids_of(s).astype(np.int64)))
        ),
        "torch_full_trim": lambda s: pick(model(trimmed(ids_of(s)))),
        "torch_builtin_pad": lambda s: pick(
            builtin(torch.from_numpy(ids_of(s).astype(np.int64)))
        ),
    }


def interleaved(
    steps: dict[str, Callable],
    inputs: list,
    warmup: int,
    rounds: int,
    before: Callable[[], None] | None = None,
) -> dict[str, np.ndarray]:
    """Per-call milliseconds of every variant, in rounds (round r: every variant on
    the same slice of inputs, one after the other), after ``warmup`` untimed calls.

    Returns:
        ``{name: [2, calls]}``: wall-clock time, then this thread's CPU time
        (``time.thread_time``; every variant computes on the calling thread). On
        a loaded machine a call is preempted for other processes' slices, which
        the wall clock counts and the CPU time does not.
    """
    for fn in steps.values():
        for item in inputs[:warmup]:
            fn(item)
    timed = inputs[warmup:]
    chunk = len(timed) // rounds
    times = {name: [] for name in steps}
    wall, cpu = time.perf_counter, time.thread_time
    for r in range(rounds):
        for name, fn in steps.items():
            out = times[name]
            for item in timed[r * chunk : (r + 1) * chunk]:
                if before is not None:
                    before()
                start, start_cpu = wall(), cpu()
                fn(item)
                out.append((wall() - start, cpu() - start_cpu))
    return {name: np.asarray(t).T * 1e3 for name, t in times.items()}


def summary(ms: np.ndarray) -> dict:
    """Wall-clock and CPU-time statistics of ``[2, calls]`` milliseconds."""
    out = {"calls": int(ms.shape[1])}
    for prefix, row in (("", ms[0]), ("cpu_", ms[1])):
        out[f"{prefix}median_ms"] = round(float(np.median(row)), 3)
        out[f"{prefix}p99_ms"] = round(float(np.percentile(row, 99)), 3)
        out[f"{prefix}mean_ms"] = round(float(np.mean(row)), 3)
    return out


def _max_diff(a, b) -> float:
    return float(
        max(
            np.max(np.abs(np.asarray(x) - np.asarray(y)))
            for x, y in zip(a, b, strict=True)
        )
    )


def _cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return f"{line.split(':', 1)[1].strip()} x{os.cpu_count()}"
    except OSError:
        pass
    return f"{platform.machine()} x{os.cpu_count()}"


# ---------------------------------------------------------------------------
# The benchmark.
# ---------------------------------------------------------------------------


def build(size: str, tokenizer, vocab):
    """Random params (as ``lovon bench runtime``) -> the NumPy runtime and both torch models."""
    import jax  # only to draw the parameters the project's way

    from lovon_jax.models import SIZES, init_params
    from lovon_jax.models.language import build_models

    l2mm_config = dataclasses.replace(SIZES[size], max_len=64)
    models = build_models(
        tokenizer.vocab_size,
        text.class_tokens(tokenizer, vocab.class_names),
        l2mm_config,
        SIZES["ioe"],
    )
    params = [
        jax.device_get(init_params(m, jax.random.PRNGKey(0)))
        for m in (models.l2mm, models.ioe)
    ]
    shapes = [
        runtime.EncoderShape.from_config(dataclasses.asdict(c))
        for c in (l2mm_config, SIZES["ioe"])
    ]
    language = runtime.LanguageRuntime(
        tokenizer, vocab.class_names, params[0], shapes[0], params[1], shapes[1]
    )
    heads = ["motion_head", "mission_head", "search_head"]
    torch_l2mm = (
        TorchEncoder(params[0], shapes[0], heads).eval(),
        BuiltinEncoder(params[0], shapes[0], heads).eval(),
    )
    torch_ioe = (
        TorchEncoder(params[1], shapes[1], ["class_head"]).eval(),
        BuiltinEncoder(params[1], shapes[1], ["class_head"]).eval(),
    )
    n_params = sum(int(np.size(a)) for a in jax.tree_util.tree_leaves(params[0]))
    n_ioe = sum(int(np.size(a)) for a in jax.tree_util.tree_leaves(params[1]))
    return language, torch_l2mm, torch_ioe, n_params, n_ioe


def check(steps: dict[str, Callable], inputs: list) -> dict[str, float]:
    """Largest difference of each torch variant's outputs from the NumPy runtime's."""
    worst = {name: 0.0 for name in steps if name != "numpy_runtime"}
    for item in inputs:
        ref = steps["numpy_runtime"](item)
        for name, value in worst.items():
            worst[name] = max(value, _max_diff(ref, steps[name](item)))
    return {name: float(f"{v:.3g}") for name, v in worst.items()}


def run(repeats: int, rounds: int, ioe_repeats: int, warmup: int = 50) -> dict:
    from lovon_jax.vocab import load_vocabulary

    torch.set_num_threads(1)
    torch.set_num_interop_threads(1)
    blas_pinned = runtime.limit_blas_threads(1)
    vocab = load_vocabulary()
    tokenizer = text.Tokenizer.from_vocabulary(vocab)
    result = {
        "benchmark": "torch_reference",
        "date_utc": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "cpu": _cpu(),
        "load_average_start": list(os.getloadavg()),
        "python": platform.python_version(),
        "torch": torch.__version__,
        "numpy": np.__version__,
        "batch": 1,
        "threads": {
            "torch_intra_op": torch.get_num_threads(),
            "torch_inter_op": torch.get_num_interop_threads(),
            "numpy_openblas": 1 if blas_pinned else "not pinned (no OpenBLAS found)",
        },
        "repeats": repeats,
        "rounds": rounds,
        "warmup": warmup,
    }
    with torch.inference_mode():
        for size in ("reference", "base"):
            language, (model, builtin), ioe_models, n_params, n_ioe = build(
                size, tokenizer, vocab
            )
            steps = l2mm_steps(language, model, builtin)
            inputs = runtime.latency_step_inputs(language, warmup + repeats)
            ids = language.l2mm_ids(*inputs[0])
            encode_ms = []
            for item in inputs[:500]:
                start = time.perf_counter()
                language.l2mm_ids(*item)
                encode_ms.append((time.perf_counter() - start) * 1e3)
            entry = {
                "shape": dataclasses.asdict(language.l2mm_shape),
                "params": n_params,
                "tokens": int(np.count_nonzero(ids)),
                "padded_len": int(ids.shape[1]),
                "encode_ids_median_ms": round(float(np.median(encode_ms)), 3),
                "max_abs_diff_vs_numpy": check(steps, inputs[:200]),
            }
            times = interleaved(steps, inputs, warmup, rounds)
            entry["variants"] = {name: summary(ms) for name, ms in times.items()}
            entry["rounds_median_ms"] = {  # wall, CPU per round
                name: [
                    [
                        round(float(np.median(part)), 3)
                        for part in np.array_split(row, rounds)
                    ]
                    for row in ms
                ]
                for name, ms in times.items()
            }
            own = runtime.measure_latency(
                language, repeats
            )  # the project's own bench function
            entry["numpy_measure_latency"] = {k: round(v, 3) for k, v in own.items()}
            result[f"l2mm_{size}"] = entry
            if size == "reference":  # the IOE is the same size in both
                ioe = ioe_steps(language, *ioe_models)
                texts = [
                    f"go to the {vocab.class_names[i % len(vocab.class_names)]} at {i % 100 / 100:.2f} m/s"
                    for i in range(warmup + ioe_repeats)
                ]
                clear = (
                    language._tokenize.cache_clear
                )  # every call tokenizes a new instruction
                diffs = {n: 0 for n in ioe if n != "numpy_runtime"}
                for s in texts[:100]:
                    ref = ioe["numpy_runtime"](s)
                    for n, value in diffs.items():
                        got = ioe[n](s)
                        diffs[n] = max(value, abs(got[1] - ref[1]) + (got[0] != ref[0]))
                ioe_times = interleaved(ioe, texts, warmup, rounds, before=clear)
                result["ioe"] = {
                    "shape": dataclasses.asdict(language.ioe_shape),
                    "params": n_ioe,
                    "classes": language.num_classes,
                    "max_prob_diff_vs_numpy": {
                        n: float(f"{v:.3g}") for n, v in diffs.items()
                    },
                    "variants": {name: summary(ms) for name, ms in ioe_times.items()},
                }
    result["load_average_end"] = list(os.getloadavg())
    return result


def table(result: dict) -> str:
    """The figures as a text table: wall clock and CPU time per call."""
    head = (
        f"{result['cpu']}, torch {result['torch']}, numpy {result['numpy']}, batch 1, "
        f"threads {result['threads']}, load average {result['load_average_start']} -> "
        f"{result['load_average_end']}"
    )
    lines = [
        head,
        "",
        (
            f"{'model':<30}{'variant':<19}{'wall median':>12}{'wall p99':>10}"
            f"{'CPU median':>12}{'CPU p99':>9}{'CPU vs full_pad':>17}"
        ),
    ]
    for key, label in (
        ("l2mm_reference", "L2MM reference (128/4/8/512)"),
        ("l2mm_base", "L2MM base (256/4/8/1024)"),
        ("ioe", "IOE (64/2/4/256)"),
    ):
        variants = result[key]["variants"]
        ref = variants["torch_full_pad"]["cpu_median_ms"]
        for name, v in variants.items():
            lines.append(
                f"{label:<30}{name:<19}{v['median_ms']:>12.3f}{v['p99_ms']:>10.3f}"
                f"{v['cpu_median_ms']:>12.3f}{v['cpu_p99_ms']:>9.3f}"
                f"{ref / v['cpu_median_ms']:>16.2f}x"
            )
            label = ""
        if key.startswith("l2mm"):
            own = result[key]["numpy_measure_latency"]
            lines.append(
                f"{'':<30}{'(measure_latency)':<19}{own['median_ms']:>12.3f}{own['p99_ms']:>10.3f}"
            )
            lines.append(
                f"{'':<30}token ids {result[key]['encode_ids_median_ms']:.3f} ms of every step; "
                f"max |diff| vs NumPy {result[key]['max_abs_diff_vs_numpy']}"
            )
    lines.append(
        f"IOE max probability diff vs NumPy {result['ioe']['max_prob_diff_vs_numpy']}"
    )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, help="write the figures here as JSON")
    parser.add_argument(
        "--repeats", type=int, default=2000, help="timed L2MM steps per variant"
    )
    parser.add_argument(
        "--ioe-repeats", type=int, default=1000, help="timed IOE calls per variant"
    )
    parser.add_argument("--rounds", type=int, default=5, help="interleaved rounds")
    args = parser.parse_args(argv)
    result = run(args.repeats, args.rounds, args.ioe_repeats)
    print(table(result))
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
