"""The L2MM, the IOE and the locomotion policy as ONNX models (extra ``onnx``).

``lovon export RUN --out BUNDLE --onnx`` writes them into the bundle
(:data:`lovon_jax.runtime.bundle.ONNX_FILES`); :mod:`lovon_jax.runtime.onnx_models`
runs them with ONNX Runtime, without JAX. Each model is float32 with a dynamic
batch ``B``:

- L2MM: ``ids`` [B, L] int32, L <= max_len -> ``motion`` [B, 3],
  ``mission_logits`` [B, 4], ``search_logits`` [B, 2] (the Flax model's apply);
- IOE: ``ids`` [B, L] int32 -> ``class_logits`` [B, C];
- policy: ``obs`` [B, obs] float32 -> ``action`` [B, nu]
  (:func:`lovon_jax.runtime.locomotion_policy.policy_action`, normaliser included).

The length L is dynamic too, so the runtime can cut trailing ``[PAD]`` columns
(exact, see :func:`lovon_jax.runtime.numpy_models.trim_padding`).

Each function is traced to a jaxpr by JAX itself and jax2onnx converts that
jaxpr's primitives: jax2onnx's own tracing swaps ``jax.numpy`` functions for its
versions, and its ``jnp.cumsum`` refuses the positional axis that
:mod:`lovon_jax.text` passes. The graph so holds the primitives ``jit`` compiles.
"""

from __future__ import annotations

import contextlib
import logging
from collections.abc import Callable, Iterator
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from jax.extend.core import jaxpr_as_fun

from lovon_jax.models import IOE, L2MM, Params
from lovon_jax.runtime.locomotion_policy import LocomotionPolicy, policy_action

OPSET = 21
"""ONNX opset of the exported models (ONNX Runtime implements it from 1.18; tested
with 1.32)."""

MISSING_EXTRA = "ONNX export needs the onnx extra: pip install 'lovon-jax[onnx]'"

L2MM_OUTPUTS = ("motion", "mission_logits", "search_logits")


def _jax2onnx() -> Any:
    """The jax2onnx module (the ``onnx`` extra)."""
    try:
        import jax2onnx
    except ImportError as err:
        raise ImportError(MISSING_EXTRA) from err
    return jax2onnx


@contextlib.contextmanager
def _jax_numpy_kept() -> Iterator[None]:
    """Puts back the ``jax.numpy`` functions jax2onnx replaces for the whole process
    when it first converts (0.17.1: ``jnp.cumsum``, which then refuses
    ``cumsum(x, -1)``, so the Flax models would no longer trace afterwards)."""
    saved = dict(vars(jnp))
    try:
        yield
    finally:
        for name, value in saved.items():
            if getattr(jnp, name, None) is not value:
                setattr(jnp, name, value)


@contextlib.contextmanager
def _quiet(name: str) -> Iterator[None]:
    """Silences a logger's warnings (onnx_ir warns about every untyped shape constant)."""
    logger = logging.getLogger(name)
    level = logger.level
    logger.setLevel(logging.ERROR)
    try:
        yield
    finally:
        logger.setLevel(level)


def to_onnx(
    fn: Callable[..., Any],
    inputs: dict[str, jax.ShapeDtypeStruct],
    outputs: tuple[str, ...],
    name: str,
) -> bytes:
    """Converts a JAX function to a serialized ONNX model.

    Args:
        fn: The function (its closure's arrays become the model's initializers).
        inputs: Name and shape (symbolic dimensions allowed) of each argument.
        outputs: Names of its outputs, in order.
        name: The model's name.

    Returns:
        The ONNX model's bytes.

    Raises:
        ImportError: jax2onnx is not installed (the ``onnx`` extra).
    """
    jax2onnx = _jax2onnx()
    specs = list(inputs.values())
    traced = jaxpr_as_fun(jax.make_jaxpr(fn)(*specs))
    with _jax_numpy_kept(), _quiet("onnx_ir"):
        model = jax2onnx.to_onnx(
            traced,
            specs,
            model_name=name,
            opset=OPSET,
            input_names=list(inputs),
            output_names=list(outputs),
        )
    # jax2onnx can leave a constant that no node reads; ONNX Runtime warns on each load.
    read = _names_read(model.graph)
    kept = [tensor for tensor in model.graph.initializer if tensor.name in read]
    del model.graph.initializer[:]
    model.graph.initializer.extend(kept)
    return model.SerializeToString()


def _names_read(graph: Any) -> set[str]:
    """Every value name a graph's nodes (and subgraphs) read, and its outputs."""
    names = {value.name for value in graph.output}
    for node in graph.node:
        names.update(node.input)
        for attribute in node.attribute:
            subgraphs = [attribute.g] if attribute.HasField("g") else attribute.graphs
            for subgraph in subgraphs:
                names |= _names_read(subgraph)
    return names


def _ids_spec(max_len: int) -> jax.ShapeDtypeStruct:
    """Token ids [B, L] int32 with 1 <= L <= max_len."""
    shape = jax.export.symbolic_shape("B, L", constraints=(f"L <= {max_len}",))
    return jax.ShapeDtypeStruct(shape, jnp.int32)


def _device(params: Params) -> Params:
    # NumPy leaves cannot be indexed by tracers (the position embedding's gather).
    return jax.tree.map(jnp.asarray, params)


def l2mm_onnx(model: L2MM, params: Params) -> bytes:
    """The L2MM as ONNX: ``ids`` [B, L] int32 -> :data:`L2MM_OUTPUTS` (float32).

    Args:
        model: The Flax module (float32 compute dtype).
        params: Its ``"params"`` collection.
    """
    variables = {"params": _device(params)}

    def apply(ids: jax.Array) -> tuple[jax.Array, ...]:
        out = model.apply(variables, ids, deterministic=True)
        return out.motion, out.mission_logits, out.search_logits

    return to_onnx(
        apply, {"ids": _ids_spec(model.config.max_len)}, L2MM_OUTPUTS, "l2mm"
    )


def ioe_onnx(model: IOE, params: Params) -> bytes:
    """The IOE as ONNX: ``ids`` [B, L] int32 -> ``class_logits`` [B, C] float32.

    Args:
        model: The Flax module (float32 compute dtype).
        params: Its ``"params"`` collection.
    """
    variables = {"params": _device(params)}

    def apply(ids: jax.Array) -> jax.Array:
        return model.apply(variables, ids, deterministic=True)

    return to_onnx(
        apply, {"ids": _ids_spec(model.config.max_len)}, ("class_logits",), "ioe"
    )


def policy_onnx(policy: LocomotionPolicy) -> bytes:
    """The locomotion policy as ONNX: ``obs`` [B, obs] float32 -> ``action`` [B, nu].

    The same arithmetic as :func:`policy_action` (normaliser, swish MLP, ``tanh`` of
    the mean half).
    """
    arrays = policy.as_arrays(lambda a: jnp.asarray(a, jnp.float32))

    def act(obs: jax.Array) -> jax.Array:
        return policy_action(arrays, obs, xp=jnp)

    (batch,) = jax.export.symbolic_shape("B")
    obs = jax.ShapeDtypeStruct((batch, policy.observation_size), np.float32)
    return to_onnx(act, {"obs": obs}, ("action",), "locomotion_policy")
