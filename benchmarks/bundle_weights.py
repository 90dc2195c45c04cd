"""What storing a bundle's L2MM and IOE as float16 costs: the language stage's held-out
figures (``lovon eval language``'s: held-out phrasing, boxes at the class thresholds,
speed tracking) computed with the run's own float32 params and with each bundle's, as
the runtime loads them.

    python benchmarks/bundle_weights.py RUN BUNDLE [BUNDLE ...] [--out FILE.json]

RUN is the language (or navigation) stage the bundles were exported from; its models
give the architecture, each bundle the weights.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from lovon_jax.eval.language import (boundary_metrics, boundary_samples, heldout_samples, language_metrics,
                           tracking_metrics, tracking_samples)  # fmt: skip
from lovon_jax.models.language import make_predict, predict_arrays
from lovon_jax.runtime import bundle as bundle_lib
from lovon_jax.train.pretrain import load_language_run


def figures(predict, params, samples) -> dict:
    heldout, tracking, boundary, vocab = samples
    arrays = lambda s: predict_arrays(predict, params, s.arrays(), 4096)
    return {
        "heldout": language_metrics(arrays(heldout), heldout),
        "tracking": tracking_metrics(arrays(tracking)),
        "boundary": boundary_metrics(arrays(boundary), boundary, vocab),
    }


def largest_change(a, b) -> float:
    flat_a, flat_b = bundle_lib.flatten_params(a), bundle_lib.flatten_params(b)
    return max(float(np.max(np.abs(flat_a[k] - flat_b[k]))) for k in flat_a)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run")
    parser.add_argument("bundles", nargs="+")
    parser.add_argument("--out")
    args = parser.parse_args()
    run = load_language_run(args.run, finetuned=True)
    predict = make_predict(run.models)
    seed = run.config.data.heldout_seed
    samples = (heldout_samples(run), tracking_samples(run, seed + 1), boundary_samples(run, seed + 2), run.vocab)
    own = jax.device_get(run.params)
    results = {"run": {"path": args.run, **figures(predict, run.params, samples)}}
    for path in args.bundles:
        loaded = bundle_lib.load_bundle(path)
        params = {"l2mm": loaded.l2mm_params, "ioe": loaded.ioe_params}
        results[path] = {
            "weights": bundle_lib.stored_weights(loaded.manifest),
            "l2mm_file_bytes": (Path(path) / bundle_lib.L2MM_FILE).stat().st_size,
            "largest_weight_change": largest_change(own["l2mm"], loaded.l2mm_params),
            **figures(predict, jax.tree.map(jnp.asarray, params), samples),
        }
    text = json.dumps(results, indent=1)
    print(text)
    if args.out:
        Path(args.out).write_text(text + "\n")


if __name__ == "__main__":
    main()
