"""The NumPy runtime's forward passes against the Flax models (lovon_jax.runtime).

The claims: the NumPy L2MM and IOE give the Flax outputs (float32, within 1e-5
max abs, random non-trivial params, real tokenizer inputs); trimming trailing
[PAD] columns changes nothing; the memoised runner equals the stateless path;
LanguageRuntime.step equals lovon_jax.models.language.forward; and importing the
runtime never imports jax or flax.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import math
import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from lovon_jax import rules, text
from lovon_jax.models import SIZES, Encoder, TransformerConfig, init_params
from lovon_jax.models import encoder as flax_encoder
from lovon_jax.models import l2mm as flax_l2mm
from lovon_jax.models.language import INPUT_FIELDS, build_models, forward
from lovon_jax.runtime import (
    L2MM_HEADS,
    LAYER_NORM_EPS,
    EncoderRunner,
    EncoderShape,
    LanguageRuntime,
    encoder_forward,
    fuse_encoder,
    ioe_forward,
    l2mm_forward,
    limit_blas_threads,
    measure_latency,
    numpy_models,
)
from lovon_jax.vocab import load_vocabulary

VOCAB = load_vocabulary()
TOK = text.Tokenizer.from_vocabulary(VOCAB)
CLASS_TABLE = text.class_tokens(TOK, VOCAB.class_names)
TABLES = text.instruction_tables(TOK, VOCAB)
NUM_CLASSES = len(VOCAB.class_names)
ATOL = 1e-5
BATCH = 24


def _shape(config: TransformerConfig) -> EncoderShape:
    """The runtime's shape of a Flax config."""
    shape = EncoderShape.from_config(dataclasses.asdict(config))
    assert shape == EncoderShape(
        config.d_model, config.num_layers, config.num_heads, config.d_ff, config.max_len
    )
    return shape


def _perturbed(params: dict, seed: int) -> dict:
    """Params with noise on every leaf, as NumPy float32 arrays.

    Matrices get noise of half their init spread; vectors (LayerNorm scales and
    biases, dense biases, the exact-match vector) 0.1, so none is trivially 1 or 0.
    """
    leaves, treedef = jax.tree_util.tree_flatten(jax.device_get(params))
    rng = np.random.default_rng(seed)
    noisy = []
    for leaf in leaves:
        spread = 0.1 if leaf.ndim == 1 else 0.5 * float(np.std(leaf))
        noisy.append(
            (leaf + spread * rng.standard_normal(leaf.shape)).astype(np.float32)
        )
    return jax.tree_util.tree_unflatten(treedef, noisy)


def _instructions(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Real instructions from every template, phrase and a speed: ([n, W], [n])."""
    return text.instruction_tokens(
        TABLES,
        rng.integers(0, len(VOCAB.templates), n),
        rng.integers(0, len(VOCAB.phrases), n),
        rng.integers(-300, 301, n),
    )


def _sample_batch(seed: int, n: int = BATCH) -> dict[str, np.ndarray]:
    """Sample arrays named as lovon_jax.models.language.INPUT_FIELDS."""
    rng = np.random.default_rng(seed)
    cur_ids, cur_len = _instructions(rng, n)
    other_ids, other_len = _instructions(rng, n)
    same = rng.random(n) < 0.5
    detected = rng.integers(-1, NUM_CLASSES, n)
    numbers = rng.integers(0, 101, (5, n))
    numbers[:, detected < 0] = 0
    batch = {
        "prev_ids": np.where(same[:, None], cur_ids, other_ids),
        "prev_len": np.where(same, cur_len, other_len),
        "cur_ids": cur_ids,
        "cur_len": cur_len,
        "detected_class": detected,
        "conf": numbers[0],
        "cx": numbers[1],
        "cy": numbers[2],
        "w": numbers[3],
        "h": numbers[4],
        "mission_in": rng.integers(0, len(rules.MISSION_STATES), n),
        "search_in": rng.integers(0, len(rules.SEARCH_STATES), n),
    }
    assert set(batch) == set(INPUT_FIELDS)
    return {k: np.asarray(v, np.int32) for k, v in batch.items()}


def _l2mm_ids(batch: dict, max_len: int) -> np.ndarray:
    """The L2MM's ids of a sample batch, by text.encode_l2mm (NumPy)."""
    args = [batch[k] for k in INPUT_FIELDS]
    return text.encode_l2mm(CLASS_TABLE, *args, max_len=max_len, xp=np)


def _ioe_ids(batch: dict, max_len: int) -> np.ndarray:
    return text.encode_ioe(batch["cur_ids"], batch["cur_len"], max_len, np)


def _max_err(a, b) -> float:
    return float(np.max(np.abs(np.asarray(a, np.float64) - np.asarray(b, np.float64))))


@functools.cache
def _models(l2mm_size: str, ioe_size: str):
    """Flax models, perturbed params and jitted applies, per size pair."""
    models = build_models(
        TOK.vocab_size, CLASS_TABLE, SIZES[l2mm_size], SIZES[ioe_size]
    )
    params = {
        "l2mm": _perturbed(init_params(models.l2mm, jax.random.key(0)), seed=1),
        "ioe": _perturbed(init_params(models.ioe, jax.random.key(2)), seed=3),
    }
    apply_l2mm = jax.jit(functools.partial(models.l2mm.apply, deterministic=True))
    apply_ioe = jax.jit(functools.partial(models.ioe.apply, deterministic=True))
    return models, params, apply_l2mm, apply_ioe


def _runtime(models, params) -> LanguageRuntime:
    return LanguageRuntime(
        TOK,
        VOCAB.class_names,
        params["l2mm"],
        _shape(models.l2mm.config),
        params["ioe"],
        _shape(models.ioe.config),
    )


PAIRS = [("tiny", "tiny"), ("reference", "ioe")]
"""(L2MM size, IOE size): one block (the last is the first) and four."""


def test_constants_match_the_flax_models() -> None:
    assert LAYER_NORM_EPS == flax_encoder.LAYER_NORM_EPS
    assert numpy_models.NUM_MISSION_STATES == flax_l2mm.NUM_MISSION_STATES
    assert numpy_models.NUM_SEARCH_STATES == flax_l2mm.NUM_SEARCH_STATES
    assert numpy_models.MOTION_DIM == flax_l2mm.MOTION_DIM
    assert text.PAD_ID == flax_encoder.PAD_ID


@pytest.mark.parametrize("l2mm_size, ioe_size", PAIRS)
def test_l2mm_matches_flax(l2mm_size: str, ioe_size: str) -> None:
    """All three heads within 1e-5 of the Flax L2MM."""
    models, params, apply_l2mm, _ = _models(l2mm_size, ioe_size)
    ids = _l2mm_ids(_sample_batch(seed=10), models.l2mm_max_len)
    ref = jax.device_get(apply_l2mm({"params": params["l2mm"]}, ids))
    out = l2mm_forward(params["l2mm"], _shape(models.l2mm.config), ids)
    for got, want in zip(
        out, (ref.motion, ref.mission_logits, ref.search_logits), strict=True
    ):
        assert got.dtype == np.float32 and got.shape == want.shape
        assert _max_err(got, want) < ATOL


@pytest.mark.parametrize("l2mm_size, ioe_size", PAIRS)
def test_ioe_matches_flax(l2mm_size: str, ioe_size: str) -> None:
    models, params, _, apply_ioe = _models(l2mm_size, ioe_size)
    ids = _ioe_ids(_sample_batch(seed=11), models.ioe_max_len)
    ref = jax.device_get(apply_ioe({"params": params["ioe"]}, ids))
    out = ioe_forward(params["ioe"], _shape(models.ioe.config), ids)
    assert out.dtype == np.float32 and out.shape == (BATCH, NUM_CLASSES)
    assert _max_err(out, ref) < ATOL


def test_encoder_matches_flax_cls_state() -> None:
    """The bare encoder (final LayerNorm scale and bias applied) on the real ids."""
    models, params, _, _ = _models("reference", "ioe")
    config = models.l2mm.config
    ids = _l2mm_ids(_sample_batch(seed=12), config.max_len)
    encoder = Encoder(TOK.vocab_size, config)
    ref = jax.jit(functools.partial(encoder.apply, deterministic=True))(
        {"params": params["l2mm"]["encoder"]}, ids
    )
    out = encoder_forward(params["l2mm"]["encoder"], _shape(config), ids)
    assert out.shape == (BATCH, config.d_model)
    assert _max_err(out, ref) < ATOL
    assert _max_err(encoder_forward(params["l2mm"], _shape(config), ids), out) == 0.0


def test_trimming_trailing_pad_is_exact() -> None:
    """The Flax model itself gives the same heads on ids[:, :n] (n = last non-PAD + 1),
    and on each row cut to its own length; the runtime trims to that n."""
    models, params, apply_l2mm, _ = _models("reference", "ioe")
    ids = _l2mm_ids(_sample_batch(seed=13), models.l2mm_max_len)
    lengths = (ids != text.PAD_ID).sum(-1)
    assert np.all(ids[np.arange(ids.shape[1])[None] >= lengths[:, None]] == text.PAD_ID)
    n = int(lengths.max())
    assert n < ids.shape[1]  # there is padding to trim
    assert numpy_models.trim_padding(ids).shape == (BATCH, n)
    apply = lambda x: jax.device_get(apply_l2mm({"params": params["l2mm"]}, x))
    full, trimmed = apply(ids), apply(ids[:, :n])
    for a, b in zip(
        (full.motion, full.mission_logits, full.search_logits),
        (trimmed.motion, trimmed.mission_logits, trimmed.search_logits),
    ):
        # float32 rounding only: XLA may sum the shorter rows in another order (seen: 1.4e-6 on
        # logits of a few units on one CPU)
        assert _max_err(a, b) < 1e-6 * max(1.0, float(np.abs(a).max()))
    row = int(np.argmin(lengths))
    alone = apply(ids[row : row + 1, : lengths[row]])
    assert _max_err(alone.motion, full.motion[row : row + 1]) < 1e-6
    untrimmed = l2mm_forward(params["l2mm"], _shape(models.l2mm.config), ids)
    cut = l2mm_forward(params["l2mm"], _shape(models.l2mm.config), ids[:, :n])
    assert all(np.array_equal(a, b) for a, b in zip(untrimmed, cut))


def test_all_pad_rows_and_padded_batches_stay_finite() -> None:
    models, params, apply_l2mm, _ = _models("tiny", "tiny")
    ids = _l2mm_ids(_sample_batch(seed=14, n=4), models.l2mm_max_len)
    ids[1] = text.PAD_ID
    ref = jax.device_get(apply_l2mm({"params": params["l2mm"]}, ids))
    out = l2mm_forward(params["l2mm"], _shape(models.l2mm.config), ids)
    assert np.isfinite(out.motion).all()
    assert _max_err(out.motion, ref.motion) < ATOL


@pytest.mark.parametrize("l2mm_size, ioe_size", PAIRS)
def test_memoised_runner_equals_the_stateless_path(
    l2mm_size: str, ioe_size: str
) -> None:
    """Frame after frame (same instructions, new detections), hits and misses alike."""
    models, params, _, _ = _models(l2mm_size, ioe_size)
    shape = _shape(models.l2mm.config)
    runner = EncoderRunner(fuse_encoder(params["l2mm"], shape, L2MM_HEADS))
    first = _sample_batch(seed=20, n=4)
    instructions = {k: first[k] for k in ("prev_ids", "prev_len", "cur_ids", "cur_len")}
    rows = []
    for frame in range(3):
        batch = {**_sample_batch(seed=20 + frame, n=4), **instructions}
        ids = _l2mm_ids(batch, shape.max_len)
        want = np.concatenate(l2mm_forward(params["l2mm"], shape, ids), axis=-1)
        assert _max_err(runner(ids), want) < ATOL
        assert _max_err(runner(ids), want) < ATOL  # a second pass, all memo hits
        rows.append(runner.cached_rows)
    assert rows == sorted(rows) and rows[-1] <= 3 * 4 * shape.max_len


@pytest.mark.parametrize("offset", [0.0, 200.0])
def test_softmax_keys_handles_far_apart_rows_and_masks(offset: float) -> None:
    """Unshifted (offset 0) or shifted logits, a row far under the rest (redone with
    its own maximum), PAD keys (weight exactly 0): the row-max softmax."""
    rng = np.random.default_rng(0)
    logits = (rng.standard_normal((2, 3, 4, 5)) * 3 + offset).astype(np.float32)
    logits[0, 1, 2] -= 300.0
    pad = np.zeros((2, 1, 1, 5), bool)
    pad[1, ..., 3:] = True
    want = np.where(pad, -np.inf, logits.astype(np.float64))
    want = np.exp(want - want.max(-1, keepdims=True))
    want /= want.sum(-1, keepdims=True)
    got = numpy_models.softmax_keys(logits.copy(), pad)
    assert got.dtype == np.float32
    assert _max_err(got, want) < 1e-6
    assert np.all(got[1, ..., 3:] == 0.0)


def test_runtime_step_matches_language_forward() -> None:
    """LanguageRuntime.step on sample arrays equals models.language.forward."""
    models, params, _, _ = _models("reference", "ioe")
    runtime = _runtime(models, params)
    batch = _sample_batch(seed=30)
    ref = jax.device_get(jax.jit(functools.partial(forward, models))(params, batch))
    out = runtime.step(*(batch[k] for k in INPUT_FIELDS))
    assert _max_err(out.motion, ref["motion"]) < ATOL
    assert _max_err(out.mission_probs, jax.nn.softmax(ref["mission_logits"])) < ATOL
    assert _max_err(out.search_probs, jax.nn.softmax(ref["search_logits"])) < ATOL
    assert np.allclose(out.mission_probs.sum(-1), 1.0, atol=1e-6)
    one = runtime.step(*(batch[k][0] for k in INPUT_FIELDS))
    assert one.motion.shape == (3,) and one.mission_probs.shape == (4,)
    assert _max_err(one.motion, out.motion[0]) < 1e-6


def test_step_reuses_the_outputs_of_identical_inputs() -> None:
    models, params, _, _ = _models("tiny", "tiny")
    runtime = _runtime(models, params)
    batch = _sample_batch(seed=32, n=3)
    args = [batch[k] for k in INPUT_FIELDS]
    first = runtime.step(*args)
    again = runtime.step(*[a.copy() for a in args])
    assert all(a is b for a, b in zip(first, again))
    assert not first.motion.flags.writeable
    args[5] = args[5] + 1  # another confidence
    other = runtime.step(*args)
    assert other.motion is not first.motion
    want = l2mm_forward(
        params["l2mm"],
        _shape(models.l2mm.config),
        _l2mm_ids(dict(zip(INPUT_FIELDS, args)), models.l2mm_max_len),
    )
    assert _max_err(other.motion, want.motion) < ATOL


def test_extract_object_matches_the_flax_ioe() -> None:
    models, params, _, apply_ioe = _models("reference", "ioe")
    runtime = _runtime(models, params)
    rng = np.random.default_rng(31)
    templates = rng.integers(0, len(VOCAB.templates), 4)
    phrases = rng.integers(0, len(VOCAB.phrases), 4)
    for template, phrase in zip(templates, phrases):
        instruction = text.fill_template(
            VOCAB.templates[template].text, VOCAB.phrases[phrase][1], 40
        )
        ids = TOK.encode_ioe(instruction, models.ioe_max_len)[None]
        probs = jax.device_get(
            jax.nn.softmax(apply_ioe({"params": params["ioe"]}, ids))
        )[0]
        index, confidence = runtime.extract_object(instruction)
        assert index == int(np.argmax(probs))
        assert abs(confidence - float(probs[index])) < ATOL
        assert _max_err(runtime.class_probs(instruction), probs) < ATOL


def test_step_and_construction_reject_bad_inputs() -> None:
    models, params, _, _ = _models("tiny", "tiny")
    runtime = _runtime(models, params)
    batch = _sample_batch(seed=40, n=2)
    for field, value in (
        ("detected_class", NUM_CLASSES),
        ("detected_class", -2),
        ("mission_in", 4),
        ("search_in", -1),
        ("cur_len", 10_000),
    ):
        args = [np.full(2, value) if k == field else batch[k] for k in INPUT_FIELDS]
        with pytest.raises(ValueError, match="must be in"):
            runtime.step(*args)
    shape = _shape(models.l2mm.config)
    broken = copy.deepcopy(params["l2mm"])
    broken["encoder"]["block_0"]["mlp_in"]["kernel"] = np.zeros((3, 3), np.float32)
    with pytest.raises(ValueError, match="encoder/block_0/mlp_in/kernel"):
        l2mm_forward(broken, shape, np.zeros((1, 4), np.int32))
    del broken["encoder"]["ln_final"]
    with pytest.raises(ValueError, match="missing encoder/ln_final"):
        l2mm_forward(broken, shape, np.zeros((1, 4), np.int32))
    with pytest.raises(ValueError, match="token ids"):
        l2mm_forward(params["l2mm"], shape, np.full((1, 4), TOK.vocab_size, np.int32))
    with pytest.raises(ValueError, match="max_len"):
        l2mm_forward(params["l2mm"], shape, np.ones((1, shape.max_len + 1), np.int32))
    with pytest.raises(ValueError, match="rows"):
        LanguageRuntime(
            text.Tokenizer(TOK.tokens[:-1]),
            VOCAB.class_names,
            params["l2mm"],
            shape,
            params["ioe"],
            _shape(models.ioe.config),
        )
    with pytest.raises(ValueError, match="divisible"):
        EncoderShape(d_model=30, num_layers=1, num_heads=4, d_ff=8)


def test_measure_latency_reports_its_fields() -> None:
    models, params, _, _ = _models("tiny", "tiny")
    result = measure_latency(_runtime(models, params), repeats=5, warmup=2)
    assert set(result) >= {"median_ms", "p99_ms"}
    assert all(math.isfinite(v) and v > 0 for v in result.values())


def test_limit_blas_threads_in_a_fresh_process() -> None:
    """It finds NumPy's OpenBLAS where there is one (process-wide: not in this one)."""
    code = (
        "import numpy\n"
        "from lovon_jax.runtime import blas\n"
        "found = bool(blas._loaded_openblas())\n"
        "assert blas.limit_blas_threads(1) is found\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)
    with pytest.raises(ValueError):
        limit_blas_threads(0)


def test_importing_the_runtime_leaves_jax_and_flax_out() -> None:
    code = (
        "import sys\n"
        "import lovon_jax.runtime\n"
        "roots = {m.split('.')[0] for m in sys.modules}\n"
        "bad = sorted(roots & {'jax', 'jaxlib', 'flax'})\n"
        "assert not bad, bad\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)


def test_runtime_params_accept_device_arrays() -> None:
    """jax arrays (e.g. from a checkpoint) are read as float32 NumPy copies."""
    models, params, _, _ = _models("tiny", "tiny")
    on_device = jax.tree_util.tree_map(jnp.asarray, params["l2mm"])
    ids = _l2mm_ids(_sample_batch(seed=50, n=3), models.l2mm_max_len)
    a = l2mm_forward(on_device, _shape(models.l2mm.config), ids)
    b = l2mm_forward(params["l2mm"], _shape(models.l2mm.config), ids)
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
