"""The synthetic instruction dataset: a vectorised, seeded sampler and its writers.

Samples are drawn as the paper's code draws them, labelled by :mod:`lovon_jax.rules`
on the rounded values the model sees, then balanced by rejection as the reference
does (each output mission state a quarter of the kept samples, each input search
state a half; first come, first kept).

Two formats:

- ``npz`` (default): a directory of ``.npy`` columns (memory-mappable) holding codes,
  not strings: template, phrase and speed of both instructions, the detection in
  hundredths, the states and the labels; ``meta.json`` holds the vocabulary, the
  options and a SHA-256 per column, so a corrupt or truncated file is detected.
- ``jsonl``: one record per line with the reference implementation's field names,
  so datasets interchange with it.

Options the reference lacks (off by default, so the default matches it):
``distractor_prob`` shows a detection of another class (labelled as NULL, since the
detector is asked for the target), ``consistent_boxes`` keeps the whole box
inside the image, ``boundary_prob`` draws boxes near the target class's success
thresholds and ``full_extent_prob`` boxes that fill the image along an axis.

Why the last two: the reference's uniform w and h in [0, 1) give a class a share
of the success labels in proportion to its success region, so a class with a
narrow one (person: h >= 0.95, 3 % of the square) is hardly ever shown succeeding,
and 1.00 (a close-up clipped at both borders, as a person near a B2's camera
always is) is printed in 0.5 % of boxes. A small model trained so never learns the
person's threshold and reads w or h = 1.00 wrongly (measured on the cpu preset's
L2MM: docs/navigation.md, "B2 following").
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import shutil
import tempfile
from pathlib import Path
from typing import Iterator

import numpy as np

from lovon_jax import rules, text
from lovon_jax.config import ConfigError
from lovon_jax.vocab import Vocabulary, class_indices

FORMAT_NAME = "lovon-instructions"
FORMAT_VERSION = 1
JSONL_FIELDS = (
    "mission_instruction_0", "mission_object_0", "mission_instruction_1",
    "mission_object_1", "predicted_object", "confidence", "object_xyn", "object_whn",
    "mission_state_in", "search_state_in", "motion_vector", "mission_state_out",
    "search_state_out",
)  # fmt: skip
LABEL_FIELDS = ("motion_vector", "mission_state_out", "search_state_out")


class DatasetError(ValueError):
    """A dataset file is missing, corrupt or malformed; the message says where."""


@dataclasses.dataclass(frozen=True)
class GeneratorOptions:
    """How samples are drawn (defaults: the reference implementation's draws).

    Attributes:
        same_prob: probability that the previous instruction equals the current.
        detect_prob: probability that the target is detected (else NULL).
        speed_mean: mean of the speed draw, m/s.
        speed_std: standard deviation of the speed draw, m/s.
        speed_limit: speeds are clipped to [-limit, limit] m/s.
        conf_mean: mean of the confidence draw of a detection.
        conf_std: standard deviation of the confidence draw.
        distractor_prob: probability that a detection is of another class (NULL).
        consistent_boxes: keep the whole box inside the image.
        boundary_prob: probability that a detection's w and h are drawn within
            ``boundary_width`` of the target class's thresholds (every class's
            success boundary gets samples, whatever the size of its region).
        boundary_width: half-width of that band.
        full_extent_prob: probability that w (and, drawn apart, h) is 1.00: the
            object fills the image along that axis.
        balance: balance by rejection (off: the raw draws).
        teacher: who labels: ``rules`` (LOVON's) or ``follow`` (the rules with
            :func:`lovon_jax.rules.follow_departures` where the current instruction
            names one of ``followed_classes``).
        followed_classes: the classes that walk, whose targets the follow teacher
            keeps in view (names of the vocabulary's classes).
        followed_prob: probability that an instruction names one of
            ``followed_classes`` (else every class alike): a person is 1 of 80 COCO
            classes, too few samples for a small L2MM to learn its departures.
    """

    same_prob: float = 2 / 3
    detect_prob: float = 0.8
    speed_mean: float = 0.5
    speed_std: float = 1.0
    speed_limit: float = 8.0
    conf_mean: float = 0.8
    conf_std: float = 0.2
    distractor_prob: float = 0.0
    consistent_boxes: bool = False
    boundary_prob: float = 0.0
    boundary_width: float = 0.1
    full_extent_prob: float = 0.0
    balance: bool = True
    teacher: str = "rules"
    followed_classes: tuple[str, ...] = ("person",)
    followed_prob: float = 0.0

    def __post_init__(self):
        if self.teacher not in rules.TEACHERS:
            raise ConfigError(f"generator.teacher: unknown teacher {self.teacher!r}; choose one of {', '.join(rules.TEACHERS)}")
        if not 0.0 <= self.followed_prob <= 1.0:
            raise ConfigError(f"generator.followed_prob must be in [0, 1], got {self.followed_prob}")


@dataclasses.dataclass(frozen=True)
class Columns:
    """A dataset as columns of codes (what the ``npz`` format stores).

    Instruction 0 is the previous instruction, 1 the current one. Numbers are in
    hundredths; ``detected_class`` is -1 for NULL.
    """

    template_0: np.ndarray  # [N] int16
    phrase_0: np.ndarray  # [N] int16
    speed_0: np.ndarray  # [N] int16, cm/s
    template_1: np.ndarray
    phrase_1: np.ndarray
    speed_1: np.ndarray
    detected_class: np.ndarray  # [N] int16
    conf: np.ndarray  # [N] int16
    cx: np.ndarray
    cy: np.ndarray
    w: np.ndarray
    h: np.ndarray
    mission_in: np.ndarray  # [N] int8
    search_in: np.ndarray
    mission_out: np.ndarray
    search_out: np.ndarray
    motion: np.ndarray  # [N, 3] float32

    def __len__(self) -> int:
        return len(self.template_1)

    def select(self, index) -> "Columns":
        return Columns(**{f: getattr(self, f)[index] for f in _FIELDS})


_FIELDS = tuple(f.name for f in dataclasses.fields(Columns))
_DTYPES = {
    **{f: np.int16 for f in _FIELDS},
    **{f: np.int8 for f in ("mission_in", "search_in", "mission_out", "search_out")},
    "motion": np.float32,
}


class VocabArrays:
    """Per-class and per-phrase arrays the sampler and labeller index into."""

    def __init__(self, vocab: Vocabulary):
        counts = np.array([len(c.phrases) for c in vocab.classes])
        self.num_classes = len(vocab.classes)
        self.phrase_start = np.concatenate([[0], np.cumsum(counts)[:-1]])
        self.phrase_count = counts
        self.phrase_class = np.array([c for c, _ in vocab.phrases], np.int16)
        self.w_threshold_c = rules.to_centi([c.w_threshold for c in vocab.classes])
        self.h_threshold_c = rules.to_centi([c.h_threshold for c in vocab.classes])
        self.class_names = vocab.class_names

    def class_ids(self, names) -> np.ndarray:
        """The indices of class ``names`` (``generator.followed_classes``); an unknown name is a DatasetError."""
        return np.array(class_indices(self.class_names, names, "generator.followed_classes", DatasetError), np.int64)


def _draw_instructions(rng, n, template_pool, arrays: VocabArrays, options):
    template = template_pool[rng.integers(0, len(template_pool), n)]
    target = rng.integers(0, arrays.num_classes, n)
    if options.followed_prob > 0.0:  # at 0 nothing is drawn: the reference's draws stay
        followed = arrays.class_ids(options.followed_classes)
        pick = rng.random(n) < options.followed_prob
        target = np.where(pick, followed[rng.integers(0, len(followed), n)], target)
    phrase = arrays.phrase_start[target] + np.floor(
        rng.random(n) * arrays.phrase_count[target]
    ).astype(np.int64)
    speed = rng.normal(options.speed_mean, options.speed_std, n)
    speed_c = rules.to_centi(np.clip(speed, -options.speed_limit, options.speed_limit))
    return template, phrase, speed_c


def _draw_box(rng, n, options, w_threshold, h_threshold):
    """Box centre and size in [0, 1]; the thresholds (fractions, [n]) are the target
    class's. An option at 0 draws nothing, so the default draws stay the reference's."""
    w, h = rng.random(n), rng.random(n)
    if options.boundary_prob > 0.0:
        near = rng.random(n) < options.boundary_prob
        band = options.boundary_width * (2 * rng.random((2, n)) - 1)
        w = np.where(near, np.clip(w_threshold + band[0], 0.0, 1.0), w)
        h = np.where(near, np.clip(h_threshold + band[1], 0.0, 1.0), h)
    if options.full_extent_prob > 0.0:
        full = rng.random((2, n)) < options.full_extent_prob
        w, h = np.where(full[0], 1.0, w), np.where(full[1], 1.0, h)
    if options.consistent_boxes:
        cx = w / 2 + rng.random(n) * (1 - w)
        cy = h / 2 + rng.random(n) * (1 - h)
    else:
        cx, cy = rng.random(n), rng.random(n)
    return cx, cy, w, h


def draw_candidates(
    rng: np.random.Generator,
    n: int,
    template_pool: np.ndarray,
    arrays: VocabArrays,
    options: GeneratorOptions,
) -> Columns:
    """Draws and labels (by ``options.teacher``) ``n`` raw samples (before balancing)."""
    t1, p1, s1 = _draw_instructions(rng, n, template_pool, arrays, options)
    t0, p0, s0 = _draw_instructions(rng, n, template_pool, arrays, options)
    copy = rng.random(n) < options.same_prob
    t0, p0, s0 = np.where(copy, t1, t0), np.where(copy, p1, p0), np.where(copy, s1, s0)
    same = (t0 == t1) & (p0 == p1) & (s0 == s1)
    detected = rng.random(n) < options.detect_prob
    conf = np.clip(rng.normal(options.conf_mean, options.conf_std, n), 0.0, 1.0)
    target = arrays.phrase_class[p1].astype(np.int64)
    box = _draw_box(rng, n, options, arrays.w_threshold_c[target] / 100,
                    arrays.h_threshold_c[target] / 100)  # fmt: skip
    conf_c, cx_c, cy_c, w_c, h_c = (
        np.where(detected, rules.to_centi(v), 0) for v in (conf, *box)
    )
    # with one class there is no other class to show: never a distractor
    distractor = detected & (rng.random(n) < options.distractor_prob)
    distractor &= arrays.num_classes > 1
    other = (target + rng.integers(1, max(arrays.num_classes, 2), n)) % arrays.num_classes
    detected_class = np.where(detected, np.where(distractor, other, target), -1)
    mission_in = rng.integers(0, len(rules.MISSION_STATES), n)
    search_in = rng.integers(0, len(rules.SEARCH_STATES), n)
    labels = rules.apply_rules(
        same=same,
        target_detected=detected & ~distractor,
        conf_c=conf_c,
        cx_c=cx_c,
        w_c=w_c,
        h_c=h_c,
        w_threshold_c=arrays.w_threshold_c[target],
        h_threshold_c=arrays.h_threshold_c[target],
        speed_c=s1,
        mission_in=mission_in,
        search_in=search_in,
    )
    if options.teacher == "follow":
        seen = detected & ~distractor & (conf_c >= rules.MIN_CONFIDENCE_C)
        labels = rules.follow_departures(
            labels, followed=np.isin(target, arrays.class_ids(options.followed_classes)), seen=seen,
            same=same, cx_c=cx_c, mission_in=mission_in)  # fmt: skip
    values = dict(
        template_0=t0, phrase_0=p0, speed_0=s0, template_1=t1, phrase_1=p1,
        speed_1=s1, detected_class=detected_class, conf=conf_c, cx=cx_c, cy=cy_c,
        w=w_c, h=h_c, mission_in=mission_in, search_in=search_in,
        mission_out=labels.mission_state, search_out=labels.search_state,
        motion=labels.motion,
    )  # fmt: skip
    return Columns(**{k: np.asarray(v).astype(_DTYPES[k]) for k, v in values.items()})


def balance_greedy(mission_out, search_in, counts_m, counts_s, cap_m, cap_s):
    """First-come-first-kept rejection, vectorised.

    Keeps a sample while its output mission state and its input search state are
    both below their caps, exactly as a per-sample loop would, but in at most one
    pass per cap that fills (a cap filling is the only event that changes which
    categories are accepted).

    Args:
        mission_out, search_in: [n] int categories, in draw order.
        counts_m, counts_s: kept so far per category (updated in place).
        cap_m, cap_s: caps per category.

    Returns:
        [n] bool, the kept samples.
    """
    n = len(mission_out)
    keep = np.zeros(n, bool)
    start = 0
    while start < n:
        open_m, open_s = counts_m < cap_m, counts_s < cap_s
        if not open_m.any() or not open_s.any():
            break
        accepted = start + np.flatnonzero(
            open_m[mission_out[start:]] & open_s[search_in[start:]]
        )
        end = n  # exclusive end of this stretch: where the first open cap fills
        for category, counts, caps in ((mission_out, counts_m, cap_m),
                                       (search_in, counts_s, cap_s)):  # fmt: skip
            for value in np.flatnonzero(counts < caps):
                room = caps[value] - counts[value]
                hits = accepted[category[accepted] == value]
                if len(hits) >= room:
                    end = min(end, hits[room - 1] + 1)
        taken = accepted[accepted < end]
        keep[taken] = True
        counts_m += np.bincount(mission_out[taken], minlength=len(counts_m))
        counts_s += np.bincount(search_in[taken], minlength=len(counts_s))
        start = end
    return keep


def generate(
    vocab: Vocabulary,
    num_samples: int,
    seed: int,
    split: str = "train",
    options: GeneratorOptions = GeneratorOptions(),
    progress: bool = False,
) -> Columns:
    """Draws a labelled, balanced dataset; the same seed gives the same bytes.

    Args:
        vocab: the vocabulary.
        num_samples: samples to keep.
        seed: the seed of NumPy's PCG64 generator.
        split: ``train`` (training templates), ``heldout`` or ``all``.
        options: how samples are drawn.
        progress: show a progress bar.
    """
    if num_samples <= 0:
        raise ValueError(f"--num-samples must be positive, got {num_samples}")
    rng = np.random.default_rng(seed)
    pool = np.array(vocab.template_ids(split))
    arrays = VocabArrays(vocab)
    if not options.balance:
        return draw_candidates(rng, num_samples, pool, arrays, options)
    num_m, num_s = len(rules.MISSION_STATES), len(rules.SEARCH_STATES)
    cap_m = np.full(num_m, math.ceil(num_samples / num_m))
    cap_s = np.full(num_s, math.ceil(num_samples / num_s))
    counts_m, counts_s = np.zeros(num_m, np.int64), np.zeros(num_s, np.int64)
    chunk = max(num_samples, 1024)
    kept: list[Columns] = []
    bar = _progress(num_samples, progress)
    while sum(len(k) for k in kept) < num_samples:
        candidates = draw_candidates(rng, chunk, pool, arrays, options)
        keep = balance_greedy(
            candidates.mission_out, candidates.search_in, counts_m, counts_s, cap_m, cap_s
        )
        kept.append(candidates.select(keep))
        bar.update(min(len(kept[-1]), num_samples - bar.n))
        if len(kept) > 1000:
            raise RuntimeError("balancing made no progress: a state is never drawn")
    bar.close()
    merged = Columns(
        **{f: np.concatenate([getattr(k, f) for k in kept])[:num_samples] for f in _FIELDS}
    )
    return merged


def _progress(total: int, enabled: bool):
    from tqdm import tqdm

    return tqdm(total=total, disable=None if enabled else True, unit="sample", desc="generate")


# ---------------------------------------------------------------------------
# The npz (columnar) format.
# ---------------------------------------------------------------------------


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 22), b""):
            digest.update(block)
    return digest.hexdigest()


def _atomic_dir(out: Path) -> Path:
    out.parent.mkdir(parents=True, exist_ok=True)
    return Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))


def write_columns(columns: Columns, out: str | Path, vocab: Vocabulary, meta: dict) -> None:
    """Writes the columnar format; the directory appears whole or not at all."""
    out = Path(out)
    if out.exists() and not (out / "meta.json").exists():
        raise DatasetError(f"{out}: exists and is not a dataset; choose another --out")
    tmp = _atomic_dir(out)
    try:
        checksums = {}
        for name in _FIELDS:
            np.save(tmp / f"{name}.npy", getattr(columns, name))
            checksums[name] = _sha256(tmp / f"{name}.npy")
        header = {
            "format": FORMAT_NAME,
            "version": FORMAT_VERSION,
            "num_samples": len(columns),
            **meta,
            "vocabulary": vocab.to_json(),
            "vocabulary_fingerprint": vocab.fingerprint,
            "sha256": checksums,
        }
        (tmp / "meta.json").write_text(json.dumps(header, indent=1))
        if out.exists():
            shutil.rmtree(out)
        os.replace(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def read_meta(path: str | Path) -> dict:
    meta_path = Path(path) / "meta.json"
    try:
        meta = json.loads(meta_path.read_text())
    except FileNotFoundError:
        raise DatasetError(f"{path}: no meta.json; not a dataset directory") from None
    except json.JSONDecodeError as err:
        raise DatasetError(f"{meta_path}: corrupt ({err.msg}, line {err.lineno})") from None
    if meta.get("format") != FORMAT_NAME or meta.get("version") != FORMAT_VERSION:
        raise DatasetError(
            f"{meta_path}: format {meta.get('format')!r} version {meta.get('version')!r}; "
            f"this version reads {FORMAT_NAME!r} version {FORMAT_VERSION}: regenerate it"
        )
    return meta


def read_columns(path: str | Path, verify: bool = True) -> tuple[Columns, Vocabulary, dict]:
    """Reads the columnar format (memory-mapped), checking every column's hash."""
    path = Path(path)
    meta = read_meta(path)
    vocab = Vocabulary.from_json(meta["vocabulary"], f"{path}/meta.json")
    values = {}
    for name in _FIELDS:
        file = path / f"{name}.npy"
        if not file.exists():
            raise DatasetError(f"{file}: missing column; regenerate the dataset")
        if verify and _sha256(file) != meta["sha256"][name]:
            raise DatasetError(f"{file}: checksum mismatch (corrupt or modified)")
        try:
            values[name] = np.load(file, mmap_mode="r")
        except ValueError as err:
            raise DatasetError(f"{file}: unreadable ({err})") from None
        if len(values[name]) != meta["num_samples"]:
            raise DatasetError(f"{file}: {len(values[name])} rows, meta says "
                               f"{meta['num_samples']}")  # fmt: skip
    return Columns(**values), vocab, meta


# ---------------------------------------------------------------------------
# The JSON Lines format (the reference implementation's field names).
# ---------------------------------------------------------------------------


def iter_jsonl_records(columns: Columns, vocab: Vocabulary) -> Iterator[dict]:
    """Yields records with the reference's field names."""
    names = vocab.class_names
    phrases = [p for _, p in vocab.phrases]
    templates = [t.text for t in vocab.templates]
    phrase_class = VocabArrays(vocab).phrase_class
    for i in range(len(columns)):
        c = columns
        detected = int(c.detected_class[i])
        yield {
            "mission_instruction_0": text.fill_template(
                templates[c.template_0[i]], phrases[c.phrase_0[i]], int(c.speed_0[i])),
            "mission_object_0": names[phrase_class[c.phrase_0[i]]],
            "mission_instruction_1": text.fill_template(
                templates[c.template_1[i]], phrases[c.phrase_1[i]], int(c.speed_1[i])),
            "mission_object_1": names[phrase_class[c.phrase_1[i]]],
            "predicted_object": names[detected] if detected >= 0 else "NULL",
            "confidence": [int(c.conf[i]) / 100],
            "object_xyn": [int(c.cx[i]) / 100, int(c.cy[i]) / 100],
            "object_whn": [int(c.w[i]) / 100, int(c.h[i]) / 100],
            "mission_state_in": rules.MISSION_STATES[c.mission_in[i]],
            "search_state_in": rules.SEARCH_STATES[c.search_in[i]],
            "motion_vector": [round(float(v), 4) for v in c.motion[i]],
            "mission_state_out": rules.MISSION_STATES[c.mission_out[i]],
            "search_state_out": rules.SEARCH_STATES[c.search_out[i]],
        }  # fmt: skip


def write_jsonl(columns: Columns, out: str | Path, vocab: Vocabulary) -> None:
    """Writes JSON Lines atomically (a temporary file renamed at the end)."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{out.name}.", dir=out.parent)
    try:
        with os.fdopen(fd, "w") as f:
            for record in iter_jsonl_records(columns, vocab):
                f.write(json.dumps(record) + "\n")
        os.replace(tmp, out)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
