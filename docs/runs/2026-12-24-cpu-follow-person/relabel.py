"""An experiment, not a feature: the follow teacher's departures (envs.navigation.
follow_teacher_labels) only where the current instruction names a person, the one class that
walks in the held-out scenes; every other sample keeps the rules' labels. A person is 1 in 80
classes, so the person-target samples of a second draw of EXTRA samples (same generator
options, seed 1) are added, relabelled the same way, for about a tenth of the set.
Usage: python relabel.py DATASET_IN EXTRA DATASET_OUT"""
import dataclasses
import sys

import jax.numpy as jnp
import numpy as np

from lovon_jax.envs.navigation import follow_teacher_labels
from lovon_jax import dataset
from lovon_jax.train import presets

columns, vocab, meta = dataset.read_columns(sys.argv[1])
arrays = dataset.VocabArrays(vocab)
person_class = vocab.class_names.index("person")
options = presets.language_preset("cpu").data.generator  # the options DATASET_IN was drawn with
extra = dataset.generate(vocab, int(sys.argv[2]), seed=1, options=options)
extra = extra.select(arrays.phrase_class[extra.phrase_1] == person_class)
columns = dataset.Columns(**{f: np.concatenate([getattr(columns, f), getattr(extra, f)])
                             for f in dataset._FIELDS})  # fmt: skip
target = arrays.phrase_class[columns.phrase_1].astype(np.int64)
person = target == person_class
same = ((columns.template_0 == columns.template_1) & (columns.phrase_0 == columns.phrase_1)
        & (columns.speed_0 == columns.speed_1))
obs = dict(same=same, detected_class=columns.detected_class.astype(np.int32),
           target_class=target.astype(np.int32), conf=columns.conf, cx=columns.cx, w=columns.w,
           h=columns.h, w_threshold_c=arrays.w_threshold_c[target],
           h_threshold_c=arrays.h_threshold_c[target], speed_c=columns.speed_1,
           mission_in=columns.mission_in, search_in=columns.search_in)
labels = follow_teacher_labels({k: jnp.asarray(v) for k, v in obs.items()})


def pick(new, old):
    """The follow teacher's label for a person target, the rules' otherwise."""
    return np.where(person.reshape(person.shape + (1,) * (old.ndim - 1)), np.asarray(new).astype(old.dtype), old)


new = dataclasses.replace(
    columns, mission_out=pick(labels.mission_state, columns.mission_out),
    search_out=pick(labels.search_state, columns.search_out), motion=pick(labels.motion, columns.motion))
print(f"{len(new)} samples, {len(extra)} added; person targets: {person.mean():.4f} of samples")
for name in ("mission_out", "search_out"):
    print(f"{name}: {np.mean(getattr(new, name) != getattr(columns, name)):.4f} of labels changed")
print(f"motion: {np.mean(np.any(np.abs(new.motion - columns.motion) > 1e-6, axis=1)):.4f} of samples changed")
keep = {k: v for k, v in meta.items() if k not in ("format", "version", "num_samples", "vocabulary",
                                                   "vocabulary_fingerprint", "sha256")}
dataset.write_columns(new, sys.argv[3], vocab, {**keep, "relabelled_by": "follow_teacher_labels for person targets"})
