"""A bundle's ONNX models (``lovon export --onnx``) in ONNX Runtime, without JAX.

Only NumPy and ``onnxruntime`` (imported when a session is made; ``pip install
'lovon-jax[onnx]'``, or ``onnxruntime`` alone on the robot). The models and their
inputs are :mod:`lovon_jax.onnx_export`'s; the NumPy runtime stays the path that
is always there.

- :func:`language_runtime`: a :class:`~lovon_jax.runtime.language.LanguageRuntime`
  whose L2MM and IOE forward passes run in ONNX Runtime (:class:`OnnxEncoder`);
  tokenizing, token ids and the step cache are the NumPy runtime's.
- :func:`load_policy`: the locomotion policy (:class:`OnnxPolicy`).

Each model's bytes are read once, checked against the manifest's SHA-256, and the
session is built from those bytes. Sessions use one intra-op thread by default, as
the NumPy runtime uses one BLAS thread (:func:`lovon_jax.runtime.limit_blas_threads`).
"""

from __future__ import annotations

import hashlib
from typing import Any

import numpy as np

from lovon_jax.runtime import bundle as bundle_lib
from lovon_jax.runtime.language import LanguageRuntime
from lovon_jax.runtime.numpy_models import check_ids, trim_padding

MISSING_RUNTIME = "the ONNX engine needs onnxruntime: pip install 'lovon-jax[onnx]'"


def make_session(model: bytes, threads: int = 1) -> Any:
    """An ONNX Runtime CPU session of a serialized model.

    Args:
        model: The ONNX model's bytes.
        threads: Intra-op threads (one op's work); ops run one after another.

    Raises:
        ImportError: onnxruntime is not installed.
    """
    try:
        import onnxruntime
    except ImportError as err:
        raise ImportError(MISSING_RUNTIME) from err
    options = onnxruntime.SessionOptions()
    options.intra_op_num_threads = threads
    options.inter_op_num_threads = 1
    options.execution_mode = onnxruntime.ExecutionMode.ORT_SEQUENTIAL
    return onnxruntime.InferenceSession(
        model, options, providers=["CPUExecutionProvider"]
    )


def read_model(bundle: bundle_lib.Bundle, role: str) -> bytes:
    """A bundle's ONNX model, checked against the manifest.

    Args:
        bundle: A loaded bundle.
        role: A :data:`lovon_jax.runtime.bundle.ONNX_FILES` key.

    Raises:
        BundleError: The bundle has no such ONNX model, or the file does not match
            its SHA-256.
    """
    name = bundle.manifest.get("onnx", {}).get(role)
    digest = bundle.manifest["files"].get(name)
    if name is None or digest is None:
        raise bundle_lib.BundleError(
            f"{bundle.path} has no ONNX {role} model; export it with "
            f"`lovon export RUN --out {bundle.path} --onnx`"
        )
    path = bundle.path / name
    try:
        model = path.read_bytes()
    except OSError as err:
        raise bundle_lib.BundleError(
            f"{path}: cannot read it ({err}); export it again"
        ) from err
    if hashlib.sha256(model).hexdigest() != digest:
        raise bundle_lib.BundleError(
            f"{path} does not match its SHA-256 in {bundle_lib.MANIFEST}: the file is "
            "corrupt or was changed; export or copy the bundle again"
        )
    return model


class OnnxEncoder:
    """An encoder with its heads in ONNX Runtime, called as the NumPy
    :class:`~lovon_jax.runtime.numpy_models.EncoderRunner` is (not thread-safe)."""

    def __init__(self, session: Any, vocab_size: int, max_len: int):
        """Wraps a session of :mod:`lovon_jax.onnx_export`'s L2MM or IOE.

        Args:
            session: From :func:`make_session`.
            vocab_size: Number of token ids V (ids are checked before running).
            max_len: Longest sequence the model covers.
        """
        self.session = session
        self.vocab_size = vocab_size
        self.max_len = max_len
        self._input = session.get_inputs()[0].name

    def __call__(self, ids: Any) -> np.ndarray:
        """The heads' outputs side by side, in the model's output order.

        Trailing ``[PAD]`` columns are cut first (exact: see :func:`trim_padding`).

        Args:
            ids: Token ids.  # [B, L] int

        Returns:
            The heads.  # [B, K] float32

        Raises:
            ValueError: Bad ids (see :func:`check_ids`).
        """
        ids = trim_padding(check_ids(ids, self.vocab_size, self.max_len))
        heads = self.session.run(None, {self._input: np.ascontiguousarray(ids)})
        return np.concatenate(heads, axis=-1)


class OnnxPolicy:
    """The locomotion policy in ONNX Runtime: ``policy_action``'s result."""

    def __init__(self, session: Any):
        """Wraps a session of :func:`lovon_jax.onnx_export.policy_onnx`'s model."""
        self.session = session
        self._input = session.get_inputs()[0].name

    def __call__(self, obs: Any) -> np.ndarray:
        """The deterministic action.  # [B, obs] float -> [B, nu] float32"""
        obs = np.ascontiguousarray(obs, np.float32)
        return self.session.run(None, {self._input: obs})[0]


def language_runtime(bundle: bundle_lib.Bundle, threads: int = 1) -> LanguageRuntime:
    """The bundle's language runtime with the L2MM and the IOE in ONNX Runtime.

    Args:
        bundle: A loaded bundle exported with ``--onnx``.
        threads: Intra-op threads of each session.

    Raises:
        BundleError: No ONNX models in the bundle, or a corrupt one.
        ImportError: onnxruntime is not installed.
    """
    vocab_size = bundle.tokenizer.vocab_size
    l2mm, ioe = (
        OnnxEncoder(
            make_session(read_model(bundle, role), threads), vocab_size, shape.max_len
        )
        for role, shape in (("l2mm", bundle.l2mm_shape), ("ioe", bundle.ioe_shape))
    )
    return LanguageRuntime(
        bundle.tokenizer,
        bundle.class_names,
        bundle.l2mm_params,
        bundle.l2mm_shape,
        bundle.ioe_params,
        bundle.ioe_shape,
        forwards=(l2mm, ioe),
    )


def load_policy(bundle: bundle_lib.Bundle, threads: int = 1) -> OnnxPolicy:
    """The bundle's locomotion policy in ONNX Runtime.

    Raises:
        BundleError: No ONNX policy in the bundle, or a corrupt one.
        ImportError: onnxruntime is not installed.
    """
    return OnnxPolicy(make_session(read_model(bundle, "locomotion_policy"), threads))
