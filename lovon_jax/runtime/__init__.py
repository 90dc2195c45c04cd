"""The robot runtime: NumPy forward passes of the language models, without JAX.

Nothing under this package may import jax or flax, directly or indirectly (a test
checks ``sys.modules`` after ``import lovon_jax.runtime`` in a fresh interpreter).
"""

from lovon_jax.runtime.blas import limit_blas_threads
from lovon_jax.runtime.language import (
    LanguageRuntime,
    StepOutput,
    latency_step_inputs,
    measure_latency,
    softmax,
)
from lovon_jax.runtime.numpy_models import (
    IOE_HEAD,
    L2MM_HEADS,
    LAYER_NORM_EPS,
    EncoderRunner,
    EncoderShape,
    FusedEncoder,
    L2MMOutputs,
    encoder_forward,
    fuse_encoder,
    ioe_forward,
    l2mm_forward,
)

__all__ = [
    "IOE_HEAD",
    "L2MM_HEADS",
    "LAYER_NORM_EPS",
    "EncoderRunner",
    "EncoderShape",
    "FusedEncoder",
    "L2MMOutputs",
    "LanguageRuntime",
    "StepOutput",
    "encoder_forward",
    "fuse_encoder",
    "ioe_forward",
    "l2mm_forward",
    "latency_step_inputs",
    "limit_blas_threads",
    "measure_latency",
    "softmax",
]
