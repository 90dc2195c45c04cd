"""An experiment, not a feature: a synthetic dataset relabelled by the follow teacher
(envs.navigation.follow_teacher_labels, the rules with its four departures), so that the
L2MM is pretrained on the follow teacher's labels instead of imitating them in closed loop.
The inputs stay those drawn by `lovon data generate`; only mission_out, search_out and
motion change (no re-balancing). `relabel` and `write` also serve
../2026-12-24-cpu-follow-person/relabel.py. Usage: python relabel.py DATASET_IN DATASET_OUT"""
import dataclasses
import sys

import jax.numpy as jnp
import numpy as np

from lovon_jax import dataset
from lovon_jax.envs.navigation import follow_teacher_labels


def relabel(columns: dataset.Columns, vocab, followed) -> dataset.Columns:
    """``columns`` with the follow teacher's labels where ``followed`` ([N] bool, or True),
    its own (the rules') elsewhere."""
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
    followed = np.broadcast_to(np.asarray(followed), (len(columns),))

    def pick(new, old):
        return np.where(followed.reshape(followed.shape + (1,) * (old.ndim - 1)), np.asarray(new).astype(old.dtype), old)

    return dataclasses.replace(
        columns, mission_out=pick(labels.mission_state, columns.mission_out),
        search_out=pick(labels.search_state, columns.search_out), motion=pick(labels.motion, columns.motion))


def write(old: dataset.Columns, new: dataset.Columns, vocab, meta: dict, out: str, relabelled_by: str) -> None:
    """Prints how many labels changed and writes ``new`` with ``meta``'s own fields."""
    for name in ("mission_out", "search_out"):
        print(f"{name}: {np.mean(getattr(new, name) != getattr(old, name)):.4f} of labels changed")
    print(f"motion: {np.mean(np.any(np.abs(new.motion - old.motion) > 1e-6, axis=1)):.4f} of samples changed")
    keep = {k: v for k, v in meta.items() if k not in ("format", "version", "num_samples", "vocabulary",
                                                       "vocabulary_fingerprint", "sha256")}
    dataset.write_columns(new, out, vocab, {**keep, "relabelled_by": relabelled_by})


if __name__ == "__main__":
    columns, vocab, meta = dataset.read_columns(sys.argv[1])
    write(columns, relabel(columns, vocab, True), vocab, meta, sys.argv[2], "follow_teacher_labels")
