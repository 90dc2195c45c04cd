"""An experiment, not a feature: the follow teacher's departures (lovon_jax.rules.
follow_departures) only where the current instruction names a person, the one class that
walks in the held-out scenes; every other sample keeps the rules' labels. A person is 1 in 80
classes, so the person-target samples of a second draw of EXTRA samples (same generator
options, seed 1) are added, relabelled the same way, for about a tenth of the set. Relabels
with ../2026-12-24-cpu-follow-labels/relabel.py's functions.
Usage: python relabel.py DATASET_IN EXTRA DATASET_OUT"""
import sys
from pathlib import Path

import numpy as np

from lovon_jax import dataset
from lovon_jax.train import presets

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "2026-12-24-cpu-follow-labels"))
from relabel import relabel, write  # noqa: E402

columns, vocab, meta = dataset.read_columns(sys.argv[1])
arrays = dataset.VocabArrays(vocab)
person_class = vocab.class_names.index("person")
options = presets.LanguageDataConfig().generator  # the rules-labelled draws DATASET_IN was made with
extra = dataset.generate(vocab, int(sys.argv[2]), seed=1, options=options)
extra = extra.select(arrays.phrase_class[extra.phrase_1] == person_class)
columns = dataset.Columns(**{f: np.concatenate([getattr(columns, f), getattr(extra, f)])
                             for f in dataset._FIELDS})  # fmt: skip
person = arrays.phrase_class[columns.phrase_1] == person_class
print(f"{len(columns)} samples, {len(extra)} added; person targets: {person.mean():.4f} of samples")
write(columns, relabel(columns, vocab, person), vocab, meta, sys.argv[3], "follow_teacher_labels for person targets")
