"""An experiment, not a feature: a synthetic dataset relabelled by the follow teacher
(envs.navigation.follow_teacher_labels, the rules with its four departures), so that the
L2MM is pretrained on the follow teacher's labels instead of imitating them in closed loop.
The inputs stay those drawn by `lovon data generate`; only mission_out, search_out and
motion change (no re-balancing). Usage: python relabel.py DATASET_IN DATASET_OUT"""
import dataclasses
import sys

import jax.numpy as jnp
import numpy as np

from lovon_jax.envs.navigation import follow_teacher_labels
from lovon_jax import dataset

columns, vocab, meta = dataset.read_columns(sys.argv[1])
arrays = dataset.VocabArrays(vocab)
target = arrays.phrase_class[columns.phrase_1].astype(np.int64)
same = ((columns.template_0 == columns.template_1) & (columns.phrase_0 == columns.phrase_1)
        & (columns.speed_0 == columns.speed_1))
obs = dict(same=same, detected_class=columns.detected_class.astype(np.int32),
           target_class=target.astype(np.int32), conf=columns.conf, cx=columns.cx, w=columns.w,
           h=columns.h, w_threshold_c=arrays.w_threshold_c[target],
           h_threshold_c=arrays.h_threshold_c[target], speed_c=columns.speed_1,
           mission_in=columns.mission_in, search_in=columns.search_in)
labels = follow_teacher_labels({k: jnp.asarray(v) for k, v in obs.items()})
new = dataclasses.replace(
    columns, mission_out=np.asarray(labels.mission_state).astype(columns.mission_out.dtype),
    search_out=np.asarray(labels.search_state).astype(columns.search_out.dtype),
    motion=np.asarray(labels.motion).astype(columns.motion.dtype))
for name in ("mission_out", "search_out"):
    print(f"{name}: {np.mean(getattr(new, name) != getattr(columns, name)):.4f} of labels changed")
print(f"motion: {np.mean(np.any(np.abs(new.motion - columns.motion) > 1e-6, axis=1)):.4f} of samples changed")
keep = {k: v for k, v in meta.items() if k not in ("format", "version", "num_samples", "vocabulary",
                                                   "vocabulary_fingerprint", "sha256")}
dataset.write_columns(new, sys.argv[2], vocab, {**keep, "relabelled_by": "follow_teacher_labels"})
