"""The language models on the robot: the IOE and the L2MM in NumPy, without JAX.

:class:`LanguageRuntime` owns the tokenizer, the detection field's class table
and both models' params. Token ids are built by the same functions as in
training (:func:`lovon_jax.text.encode_l2mm` and :func:`lovon_jax.text.encode_ioe`
with ``xp=np``), so the robot reads exactly what the models were trained on.

What it caches, and why it is exact:

- an instruction's token ids (tokenized once per text, as the instruction only
  changes once per sub-goal);
- the last step's inputs and outputs: a step with exactly the same inputs (the
  same instructions and states, nothing detected, frame after frame while
  searching) returns the same outputs without recomputing;
- in each model, the input vector and the first block's query, key and value of
  every (token id, field, position in field, exact-match bit) seen so far: a pure
  function of that tuple (:class:`lovon_jax.runtime.numpy_models.EncoderRunner`).
  Nothing after the first block's projections is cached: attention is
  bidirectional, so from then on every token depends on the detection tokens.

Another engine can run both forward passes instead of the NumPy models
(``forwards``: ONNX Runtime's, :func:`lovon_jax.runtime.onnx_models.language_runtime`);
the instruction ids and the last step stay cached; the per-token memo is the
NumPy runner's own.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import numpy as np

from lovon_jax import rules, text
from lovon_jax.runtime.numpy_models import (
    IOE_HEAD,
    L2MM_HEADS,
    EncoderRunner,
    EncoderShape,
    Params,
    fuse_encoder,
    split_l2mm,
)

_STEP_FIELDS = (
    "prev_ids",
    "prev_len",
    "cur_ids",
    "cur_len",
    "detected_class",
    "conf_c",
    "cx_c",
    "cy_c",
    "w_c",
    "h_c",
    "mission",
    "search",
)
"""The arguments of :meth:`LanguageRuntime.step`, in order."""

Forward = Callable[[np.ndarray], np.ndarray]
"""A model's forward pass: token ids [B, L] int32 -> its heads side by side [B, K]
float32 (the L2MM's in ``L2MM_HEADS`` order), as :class:`EncoderRunner` computes."""

# Distinct instruction texts whose ids are kept (a task has a few sub-goals).
_TOKENIZE_CACHE_SIZE = 64


class StepOutput(NamedTuple):
    """What the L2MM says for one step, float32.

    Batched inputs give ``[B, ...]`` arrays; unbatched inputs give ``[...]``.
    """

    motion: np.ndarray  # [B, 3] (vx m/s, vy m/s, wz rad/s)
    mission_probs: np.ndarray  # [B, 4] over rules.MISSION_STATES
    search_probs: np.ndarray  # [B, 2] over rules.SEARCH_STATES


def softmax(logits: np.ndarray) -> np.ndarray:
    """Float32 softmax over the last axis.  # [..., K] -> [..., K]"""
    e = np.exp(logits - logits.max(axis=-1, keepdims=True))
    e /= e.sum(axis=-1, keepdims=True)
    return e


class LanguageRuntime:
    """The IOE and the L2MM of a trained run, in NumPy (not thread-safe).

    Attributes:
        tokenizer: The run's tokenizer.
        class_names: The detection classes, in the IOE's output order.
        class_table: Token ids of the detection field (row 0 is NULL).
        l2mm_shape: The L2MM's encoder size.
        ioe_shape: The IOE's encoder size.
    """

    def __init__(
        self,
        tokenizer: text.Tokenizer,
        class_names: Sequence[str],
        l2mm_params: Params,
        l2mm_shape: EncoderShape,
        ioe_params: Params,
        ioe_shape: EncoderShape,
        forwards: tuple[Forward, Forward] | None = None,
    ):
        """Reads both models' params (float32 copies; the inputs are not kept).

        Args:
            tokenizer: The tokenizer the models were trained with.
            class_names: The detection classes, in the IOE's output order.
            l2mm_params: The L2MM's ``"params"`` collection.
            l2mm_shape: Its encoder's size.
            ioe_params: The IOE's ``"params"`` collection.
            ioe_shape: Its encoder's size.
            forwards: The L2MM's and the IOE's :data:`Forward` to run instead of the
                NumPy models (which are still built: they check the params).

        Raises:
            ValueError: The params do not fit the shapes, the tokenizer or the classes.
        """
        self.tokenizer = tokenizer
        self.class_names = tuple(class_names)
        self.class_table = text.class_tokens(tokenizer, self.class_names)
        self.l2mm_shape = l2mm_shape
        self.ioe_shape = ioe_shape
        self._l2mm = EncoderRunner(fuse_encoder(l2mm_params, l2mm_shape, L2MM_HEADS))
        self._ioe = EncoderRunner(
            fuse_encoder(ioe_params, ioe_shape, ((IOE_HEAD, len(self.class_names)),))
        )
        for name, runner in (("L2MM", self._l2mm), ("IOE", self._ioe)):
            if runner.enc.vocab_size != tokenizer.vocab_size:
                raise ValueError(
                    f"the {name}'s token embedding has {runner.enc.vocab_size} rows, "
                    f"the tokenizer {tokenizer.vocab_size} tokens"
                )
        self._l2mm_forward, self._ioe_forward = forwards or (self._l2mm, self._ioe)
        self._tokenize = functools.lru_cache(maxsize=_TOKENIZE_CACHE_SIZE)(
            self._tokenize_text
        )
        self._last_inputs: tuple | None = None
        self._last_output: StepOutput | None = None

    @property
    def num_classes(self) -> int:
        """Number of detection classes C."""
        return len(self.class_names)

    def _tokenize_text(self, instruction: str) -> tuple[np.ndarray, int]:
        ids = self.tokenizer.ids(instruction)
        row = np.zeros(max(text.INSTRUCTION_WIDTH, len(ids)), np.int32)
        row[: len(ids)] = ids
        row.flags.writeable = False  # shared by every caller of the cache
        return row, len(ids)

    def instruction_ids(self, instruction: str) -> tuple[np.ndarray, int]:
        """An instruction's token ids (no ``[CLS]``), cached per text.

        Args:
            instruction: The instruction text.

        Returns:
            (ids [W] int32, read-only, W = max(32, length), length).
        """
        return self._tokenize(instruction)

    def class_probs(self, instruction: str) -> np.ndarray:
        """The IOE's class probabilities for one instruction.

        Args:
            instruction: The instruction text.

        Returns:
            Probabilities over :attr:`class_names`.  # [C] float32
        """
        ids, length = self.instruction_ids(instruction)
        ioe_ids = text.encode_ioe(
            ids[None], np.array([length], np.int32), self.ioe_shape.max_len, np
        )
        return softmax(self._ioe_forward(ioe_ids))[0]

    def extract_object(self, instruction: str) -> tuple[int, float]:
        """Which class an instruction names, by the IOE.

        Args:
            instruction: The instruction text.

        Returns:
            (class index into :attr:`class_names`, its probability).
        """
        probs = self.class_probs(instruction)
        index = int(np.argmax(probs))
        return index, float(probs[index])

    def l2mm_ids(self, *args: Any) -> np.ndarray:
        """The L2MM's token ids, by :func:`lovon_jax.text.encode_l2mm`.

        Args:
            *args: The batched arguments of :meth:`step`, in its order.

        Returns:
            Token ids.  # [B, max_len] int32

        Raises:
            ValueError: A length, class or state index is out of range.
        """
        if len(args) != len(_STEP_FIELDS):
            raise ValueError(f"expected {len(_STEP_FIELDS)} arrays, got {len(args)}")
        arrays = dict(zip(_STEP_FIELDS, (np.asarray(a) for a in args), strict=True))
        for ids_name, len_name in (("prev_ids", "prev_len"), ("cur_ids", "cur_len")):
            width = arrays[ids_name].shape[-1] if arrays[ids_name].ndim == 2 else -1
            _check_range(len_name, arrays[len_name], 0, width + 1)
        _check_range("detected_class", arrays["detected_class"], -1, self.num_classes)
        _check_range("mission", arrays["mission"], 0, len(rules.MISSION_STATES))
        _check_range("search", arrays["search"], 0, len(rules.SEARCH_STATES))
        return text.encode_l2mm(
            self.class_table,
            *arrays.values(),
            max_len=self.l2mm_shape.max_len,
            xp=np,
        )

    def step(
        self,
        prev_ids: Any,
        prev_len: Any,
        cur_ids: Any,
        cur_len: Any,
        detected_class: Any,
        conf_c: Any,
        cx_c: Any,
        cy_c: Any,
        w_c: Any,
        h_c: Any,
        mission: Any,
        search: Any,
    ) -> StepOutput:
        """One L2MM step: motion and next-state probabilities.

        Batched (``[B]`` arrays) or unbatched (scalars and ``[W]`` instruction ids).

        Args:
            prev_ids: Previous instruction's ids (see :meth:`instruction_ids`).
                # [B, W] int
            prev_len: Its length.  # [B] int
            cur_ids: Current instruction's ids.  # [B, W'] int
            cur_len: Its length.  # [B] int
            detected_class: Detected class index, -1 for NULL.  # [B] int
            conf_c: Detection confidence in hundredths.  # [B] int
            cx_c: Box centre x in hundredths (normalized image width).  # [B] int
            cy_c: Box centre y in hundredths.  # [B] int
            w_c: Box width in hundredths.  # [B] int
            h_c: Box height in hundredths.  # [B] int
            mission: Input mission state (``rules.MISSION_STATES`` index).  # [B] int
            search: Input search state (``rules.SEARCH_STATES`` index).  # [B] int

        Returns:
            Motion and the mission- and search-state probabilities, read-only: a
            step with exactly the previous step's inputs (searching with nothing
            detected, say) returns the previous arrays without recomputing.

        Raises:
            ValueError: A length, class or state index is out of range.
        """
        unbatched = np.ndim(prev_len) == 0
        given = (prev_ids, prev_len, cur_ids, cur_len, detected_class, conf_c)
        given += (cx_c, cy_c, w_c, h_c, mission, search)
        args = tuple(np.asarray(a)[None] if unbatched else np.asarray(a) for a in given)
        key = tuple((a.dtype.str, a.shape, a.tobytes()) for a in args)
        if key != self._last_inputs:
            out = split_l2mm(self._l2mm_forward(self.l2mm_ids(*args)))
            mission_probs, search_probs = (
                softmax(out.mission_logits),
                softmax(out.search_logits),
            )
            result = StepOutput(out.motion, mission_probs, search_probs)
            for array in result:  # an identical next step returns them again
                array.flags.writeable = False
            self._last_inputs, self._last_output = key, result
        result = self._last_output
        return StepOutput(*(a[0] for a in result)) if unbatched else result


def _check_range(name: str, values: np.ndarray, low: int, high: int) -> None:
    """Raises ValueError unless every value is in [low, high)."""
    if values.size and (values.min() < low or values.max() >= high):
        raise ValueError(f"{name} must be in [{low}, {high}), got {values}")


def latency_step_inputs(
    runtime: LanguageRuntime,
    total: int,
    seed: int = 0,
    instruction: str = "go to the chair at 0.40 m/s",
    previous: str = "find the person at 0.50 m/s",
) -> list[tuple]:
    """``total`` argument tuples of :meth:`LanguageRuntime.step` at batch 1, as on the
    robot: the instructions tokenized once, a new seeded detection every step, and
    no step equal to the last (whose outputs would be reused)."""
    rng = np.random.default_rng(seed)
    cur, cur_len = runtime.instruction_ids(instruction)
    prev, prev_len = runtime.instruction_ids(previous)
    detected = rng.integers(0, runtime.num_classes, total)
    detected[rng.random(total) < 0.2] = -1
    numbers = rng.integers(0, 101, (5, total))
    numbers[:, detected < 0] = 0
    # The mission state cycles: no two steps alike, so no step reuses the last.
    mission = np.arange(total) % len(rules.MISSION_STATES)
    search = rng.integers(0, len(rules.SEARCH_STATES), total)
    fixed = (prev[None], np.array([prev_len], np.int32), cur[None], np.array([cur_len], np.int32))

    def column(a: np.ndarray, i: int) -> np.ndarray:
        return a[i : i + 1].astype(np.int32)

    return [
        (
            *fixed,
            column(detected, i),
            *(column(n, i) for n in numbers),
            column(mission, i),
            column(search, i),
        )
        for i in range(total)
    ]


def measure_latency(
    runtime: LanguageRuntime,
    repeats: int = 1000,
    *,
    warmup: int = 50,
    seed: int = 0,
    instruction: str = "go to the chair at 0.40 m/s",
    previous: str = "find the person at 0.50 m/s",
) -> dict[str, float]:
    """Wall-clock latency of :meth:`LanguageRuntime.step` at batch 1.

    As on the robot: the instructions are tokenized once, the detection changes
    every step (seeded draws, made before the clock starts), and no step repeats
    the last (whose outputs would be reused).
    Times whatever BLAS threading the process has (see
    :func:`lovon_jax.runtime.blas.limit_blas_threads`).

    Args:
        runtime: The runtime to time.
        repeats: Timed steps.
        warmup: Untimed steps first (they also fill the memo).
        seed: Seed of the detections.
        instruction: The current instruction.
        previous: The previous instruction.

    Returns:
        ``median_ms``, ``p99_ms``, ``mean_ms`` and ``repeats``.
    """
    if repeats < 1:
        raise ValueError(f"repeats must be >= 1, got {repeats}")
    times = np.empty(repeats)
    steps = latency_step_inputs(runtime, warmup + repeats, seed, instruction, previous)
    for i, args in enumerate(steps):
        start = time.perf_counter()
        runtime.step(*args)
        if i >= warmup:
            times[i - warmup] = time.perf_counter() - start
    times_ms = times * 1e3
    return {
        "median_ms": float(np.median(times_ms)),
        "p99_ms": float(np.percentile(times_ms, 99)),
        "mean_ms": float(np.mean(times_ms)),
        "repeats": repeats,
    }
