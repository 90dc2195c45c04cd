"""The synthetic dataset (lovon_jax.dataset), its formats and samples.read_jsonl."""

import dataclasses
import json
import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lovon_jax import dataset, rules, samples, text
from lovon_jax.dataset import DatasetError, GeneratorOptions
from lovon_jax.vocab import VocabError, Vocabulary, load_vocabulary, parse_classes

VOCAB = load_vocabulary()
TOK = text.Tokenizer.from_vocabulary(VOCAB)
RAW = GeneratorOptions(balance=False)


@pytest.fixture(scope="module")
def balanced():
    return dataset.generate(VOCAB, 40_000, seed=11)


@pytest.fixture(scope="module")
def raw():
    return dataset.generate(VOCAB, 20_000, seed=12, options=RAW)


def instruction_texts(columns, vocab, k):
    templates = [t.text for t in vocab.templates]
    phrases = [p for _, p in vocab.phrases]
    t, p, s = (np.asarray(getattr(columns, f"{f}_{k}")) for f in ("template", "phrase", "speed"))
    return [text.fill_template(templates[a], phrases[b], int(c)) for a, b, c in zip(t, p, s)]


def phrase_class(vocab):
    return np.array([c for c, _ in vocab.phrases])


def recomputed_labels(columns, vocab):
    """The rules applied to the stored hundredths, with "same" from the texts."""
    same = np.array([a == b for a, b in zip(instruction_texts(columns, vocab, 0),
                                            instruction_texts(columns, vocab, 1))])  # fmt: skip
    target = phrase_class(vocab)[np.asarray(columns.phrase_1)]
    w_th = np.array([round(c.w_threshold * 100) for c in vocab.classes])[target]
    h_th = np.array([round(c.h_threshold * 100) for c in vocab.classes])[target]
    as_int = lambda a: np.asarray(a).astype(np.int64)
    return rules.apply_rules(
        same=same, target_detected=as_int(columns.detected_class) == target,
        conf_c=as_int(columns.conf), cx_c=as_int(columns.cx), w_c=as_int(columns.w),
        h_c=as_int(columns.h), w_threshold_c=w_th, h_threshold_c=h_th,
        speed_c=as_int(columns.speed_1), mission_in=as_int(columns.mission_in),
        search_in=as_int(columns.search_in),
    )  # fmt: skip


def assert_labels_match_rules(columns, vocab):
    expected = recomputed_labels(columns, vocab)
    np.testing.assert_array_equal(columns.mission_out, expected.mission_state)
    np.testing.assert_array_equal(columns.search_out, expected.search_state)
    np.testing.assert_array_equal(columns.motion, expected.motion)


def tree_bytes(directory):
    return {p.name: p.read_bytes() for p in sorted(directory.iterdir())}


# ------------------------------------------------------------------ determinism


def test_same_seed_same_bytes(tmp_path):
    for name in ("a", "b"):
        columns = dataset.generate(VOCAB, 3000, seed=7)
        dataset.write_columns(columns, tmp_path / name, VOCAB, {"seed": 7})
        dataset.write_jsonl(columns, tmp_path / f"{name}.jsonl", VOCAB)
    a, b = tree_bytes(tmp_path / "a"), tree_bytes(tmp_path / "b")
    assert set(a) == {f"{f}.npy" for f in dataset._FIELDS} | {"meta.json"}
    assert a == b
    assert (tmp_path / "a.jsonl").read_bytes() == (tmp_path / "b.jsonl").read_bytes()


def test_different_seed_differs(tmp_path):
    for seed in (7, 8):
        columns = dataset.generate(VOCAB, 3000, seed=seed)
        dataset.write_columns(columns, tmp_path / str(seed), VOCAB, {})
        dataset.write_jsonl(columns, tmp_path / f"{seed}.jsonl", VOCAB)
    a, b = tree_bytes(tmp_path / "7"), tree_bytes(tmp_path / "8")
    assert a["conf.npy"] != b["conf.npy"] and a["phrase_1.npy"] != b["phrase_1.npy"]
    assert (tmp_path / "7.jsonl").read_bytes() != (tmp_path / "8.jsonl").read_bytes()


def test_num_samples_must_be_positive():
    with pytest.raises(ValueError):
        dataset.generate(VOCAB, 0, seed=0)


# -------------------------------------------------------------------- balancing


@pytest.mark.parametrize("n", [4000, 40_000])
def test_balanced_quarters_and_halves(n, balanced):
    columns = balanced if n == 40_000 else dataset.generate(VOCAB, n, seed=3)
    assert len(columns) == n
    assert np.bincount(columns.mission_out, minlength=4).tolist() == [n // 4] * 4
    assert np.bincount(columns.search_in, minlength=2).tolist() == [n // 2] * 2


def test_balanced_not_divisible():
    columns = dataset.generate(VOCAB, 1001, seed=3)
    assert len(columns) == 1001
    assert np.bincount(columns.mission_out, minlength=4).max() <= 251
    assert np.bincount(columns.search_in, minlength=2).max() <= 501


def greedy_loop(mission_out, search_in, counts_m, counts_s, cap_m, cap_s):
    """The plain per-sample reference: keep while both categories are under their caps."""
    keep = np.zeros(len(mission_out), bool)
    for i, (m, s) in enumerate(zip(mission_out, search_in)):
        if counts_m[m] < cap_m[m] and counts_s[s] < cap_s[s]:
            keep[i] = True
            counts_m[m] += 1
            counts_s[s] += 1
    return keep


@settings(max_examples=200, deadline=None)
@given(
    n=st.integers(0, 400),
    weights_m=st.lists(st.sampled_from([0, 0, 1, 2, 5, 20]), min_size=4, max_size=4),
    weights_s=st.lists(st.sampled_from([0, 1, 3, 10]), min_size=2, max_size=2),
    cap_m=st.lists(st.integers(0, 120), min_size=4, max_size=4),
    cap_s=st.lists(st.integers(0, 240), min_size=2, max_size=2),
    start_fill=st.floats(0, 1),
    chunks=st.integers(1, 4),
    seed=st.integers(0, 2**32 - 1),
)
def test_balance_greedy_equals_loop(n, weights_m, weights_s, cap_m, cap_s, start_fill,
                                    chunks, seed):  # fmt: skip
    rng = np.random.default_rng(seed)
    pm = np.array(weights_m, float) + 1e-12 * (sum(weights_m) == 0)
    ps = np.array(weights_s, float) + 1e-12 * (sum(weights_s) == 0)
    mission = rng.choice(4, n, p=pm / pm.sum()).astype(np.int8)  # some categories never drawn
    search = rng.choice(2, n, p=ps / ps.sum()).astype(np.int8)
    cap_m, cap_s = np.array(cap_m), np.array(cap_s)
    start_m = np.floor(cap_m * start_fill).astype(np.int64)
    start_s = np.floor(cap_s * start_fill).astype(np.int64)
    ref_m, ref_s = start_m.copy(), start_s.copy()
    expected = greedy_loop(mission, search, ref_m, ref_s, cap_m, cap_s)
    counts_m, counts_s = start_m.copy(), start_s.copy()
    got = np.concatenate([
        dataset.balance_greedy(m, s, counts_m, counts_s, cap_m, cap_s)
        for m, s in zip(np.array_split(mission, chunks), np.array_split(search, chunks))
    ])  # fmt: skip
    np.testing.assert_array_equal(got, expected)
    np.testing.assert_array_equal(counts_m, ref_m)
    np.testing.assert_array_equal(counts_s, ref_s)


def test_balance_greedy_hand_worked():
    mission = np.array([0, 0, 0, 1, 1, 2, 0, 1])
    search = np.array([0, 1, 0, 0, 1, 0, 1, 0])
    counts_m, counts_s = np.zeros(4, np.int64), np.zeros(2, np.int64)
    keep = dataset.balance_greedy(mission, search, counts_m, counts_s,
                                  np.array([2, 2, 2, 2]), np.array([3, 3]))  # fmt: skip
    # 0:(0,0) k; 1:(0,1) k -> m0 full; 2:(0,0) no; 3:(1,0) k; 4:(1,1) k -> m1 full;
    # 5:(2,0) k -> s0 full; 6:(0,1) no (m0); 7:(1,0) no (m1 and s0)
    assert keep.tolist() == [True, True, False, True, True, True, False, False]
    assert counts_m.tolist() == [2, 2, 1, 0] and counts_s.tolist() == [3, 2]


# ----------------------------------------------------------------------- labels


def test_labels_equal_rules_on_stored_hundredths(balanced, raw):
    assert_labels_match_rules(balanced, VOCAB)
    assert_labels_match_rules(raw, VOCAB)


def test_labels_after_write_and_read(tmp_path, balanced):
    part = balanced.select(slice(0, 5000))
    dataset.write_columns(part, tmp_path / "d", VOCAB, {"seed": 11})
    columns, vocab, meta = dataset.read_columns(tmp_path / "d")
    assert vocab.fingerprint == VOCAB.fingerprint and meta["num_samples"] == 5000
    assert meta["seed"] == 11
    assert_labels_match_rules(columns, vocab)
    for name in dataset._FIELDS:
        np.testing.assert_array_equal(getattr(columns, name), getattr(part, name))


def test_null_samples_are_zero(balanced, raw):
    for columns in (balanced, raw):
        null = columns.detected_class == -1
        assert null.any() and (~null).any()
        for field in ("conf", "cx", "cy", "w", "h"):
            assert (getattr(columns, field)[null] == 0).all(), field
        assert (columns.detected_class >= -1).all()
        assert (columns.detected_class < len(VOCAB.classes)).all()
        # no distractors by default: a detection is always of the target
        target = phrase_class(VOCAB)[columns.phrase_1]
        assert (columns.detected_class[~null] == target[~null]).all()


def test_numbers_within_ranges(balanced):
    for field in ("conf", "cx", "cy", "w", "h"):
        values = getattr(balanced, field)
        assert values.min() >= 0 and values.max() <= 100, field
    for field in ("speed_0", "speed_1"):
        values = getattr(balanced, field)
        assert values.min() >= -800 and values.max() <= 800, field
    assert balanced.template_1.max() < len(VOCAB.template_ids("train"))  # train split only


def test_speeds_are_clipped_to_the_limit():
    columns = dataset.generate(VOCAB, 2000, seed=5, options=GeneratorOptions(
        speed_std=50.0, balance=False))  # fmt: skip
    for field in ("speed_0", "speed_1"):
        values = getattr(columns, field)
        assert values.min() == -800 and values.max() == 800


def test_heldout_split_uses_heldout_templates():
    columns = dataset.generate(VOCAB, 1000, seed=5, split="heldout")
    heldout = set(VOCAB.template_ids("heldout"))
    assert set(np.unique(columns.template_0)) <= heldout
    assert set(np.unique(columns.template_1)) == heldout


def _share_close(values, p, n_se=4.0):
    n = len(values)
    se = math.sqrt(p * (1 - p) / n)
    share = float(np.mean(values))
    assert abs(share - p) < n_se * se, (share, p, se)


def test_raw_draw_shares(raw):
    texts_0, texts_1 = instruction_texts(raw, VOCAB, 0), instruction_texts(raw, VOCAB, 1)
    same = np.array([a == b for a, b in zip(texts_0, texts_1)])
    _share_close(same, 2 / 3)
    _share_close(raw.detected_class >= 0, 0.8)
    _share_close(raw.search_in == 0, 0.5)
    _share_close(raw.mission_in == rules.RUNNING, 0.25)


def test_kept_same_instruction_share(balanced):
    tokenized = samples.from_columns(balanced, VOCAB, TOK)
    assert 0.77 <= float(tokenized.same.mean()) <= 0.83


# ------------------------------------------------------------------------ JSONL


def test_jsonl_fields_and_values(tmp_path):
    columns = dataset.generate(VOCAB, 400, seed=9)
    dataset.write_jsonl(columns, tmp_path / "d.jsonl", VOCAB)
    lines = (tmp_path / "d.jsonl").read_text().splitlines()
    assert len(lines) == 400
    names = VOCAB.class_names
    texts_1 = instruction_texts(columns, VOCAB, 1)
    for i, line in enumerate(lines):
        record = json.loads(line)
        assert tuple(record) == dataset.JSONL_FIELDS
        assert isinstance(record["confidence"], list) and len(record["confidence"]) == 1
        assert record["confidence"][0] == columns.conf[i] / 100
        assert record["object_xyn"] == [columns.cx[i] / 100, columns.cy[i] / 100]
        assert record["object_whn"] == [columns.w[i] / 100, columns.h[i] / 100]
        d = int(columns.detected_class[i])
        assert record["predicted_object"] == (names[d] if d >= 0 else "NULL")
        assert record["mission_instruction_1"] == texts_1[i]
        assert record["mission_object_1"] == names[phrase_class(VOCAB)[columns.phrase_1[i]]]
        assert record["mission_state_in"] == rules.MISSION_STATES[columns.mission_in[i]]
        assert record["search_state_out"] == rules.SEARCH_STATES[columns.search_out[i]]
        assert len(record["motion_vector"]) == 3


def test_jsonl_round_trip(tmp_path):
    columns = dataset.generate(VOCAB, 3000, seed=10)
    dataset.write_jsonl(columns, tmp_path / "d.jsonl", VOCAB)
    from_jsonl, records = samples.read_jsonl(tmp_path / "d.jsonl", VOCAB, TOK)
    from_cols = samples.from_columns(columns, VOCAB, TOK)
    assert len(records) == len(from_jsonl) == 3000
    width = text.INSTRUCTION_WIDTH
    for key in ("prev_ids", "cur_ids"):
        got, expected = getattr(from_jsonl, key), getattr(from_cols, key)
        np.testing.assert_array_equal(got[:, :width], expected[:, :width], err_msg=key)
        assert (got[:, width:] == 0).all()
    for key in ("prev_len", "cur_len", "target_class", "detected_class", "conf", "cx", "cy",
                "w", "h", "mission_in", "search_in", "mission_out", "search_out", "motion"):
        np.testing.assert_array_equal(getattr(from_jsonl, key), getattr(from_cols, key),
                                      err_msg=key)  # fmt: skip
    # load_samples reads both formats to the same samples
    dataset.write_columns(columns, tmp_path / "d", VOCAB, {})
    loaded, vocab = samples.load_samples(tmp_path / "d")
    assert vocab.fingerprint == VOCAB.fingerprint
    np.testing.assert_array_equal(loaded.cur_ids, from_cols.cur_ids)
    loaded_jsonl, _ = samples.load_samples(tmp_path / "d.jsonl", VOCAB)
    np.testing.assert_array_equal(loaded_jsonl.mission_out, from_cols.mission_out)


def test_jsonl_without_labels(tmp_path):
    columns = dataset.generate(VOCAB, 20, seed=10)
    dataset.write_jsonl(columns, tmp_path / "d.jsonl", VOCAB)
    lines = [json.loads(line) for line in (tmp_path / "d.jsonl").read_text().splitlines()]
    for record in lines:
        for field in dataset.LABEL_FIELDS:
            del record[field]
    (tmp_path / "in.jsonl").write_text("".join(json.dumps(r) + "\n" for r in lines))
    tokenized, _ = samples.read_jsonl(tmp_path / "in.jsonl", VOCAB, TOK, labels=False)
    assert tokenized.motion is None and tokenized.mission_out is None
    with pytest.raises(DatasetError, match="in.jsonl:1: missing field 'motion_vector'"):
        samples.read_jsonl(tmp_path / "in.jsonl", VOCAB, TOK, labels=True)


def _write_records(path, records, raw_lines=None):
    lines = [json.dumps(r) for r in records]
    for index, line in (raw_lines or {}).items():
        lines[index] = line
    path.write_text("\n".join(lines) + "\n")


@pytest.fixture
def three_records(tmp_path):
    columns = dataset.generate(VOCAB, 3, seed=4)
    dataset.write_jsonl(columns, tmp_path / "ok.jsonl", VOCAB)
    return [json.loads(x) for x in (tmp_path / "ok.jsonl").read_text().splitlines()]


def _set(field, value):
    return lambda r: r.__setitem__(field, value)


@pytest.mark.parametrize(
    "edit, field",
    [
        (lambda r: r.pop("object_whn"), "object_whn"),
        (lambda r: r.pop("mission_instruction_0"), "mission_instruction_0"),
        (_set("confidence", [float("nan")]), "confidence"),
        (_set("confidence", [5.0]), "confidence"),
        (_set("object_whn", [0.2, -0.1]), "object_whn"),
        (_set("object_xyn", [0.5, float("inf")]), "object_xyn"),
        (_set("motion_vector", [0.1, float("nan"), 0.0]), "motion_vector"),
        (_set("confidence", "high"), "confidence"),
        (_set("object_whn", [0.5]), "object_whn"),
        (_set("predicted_object", "flibbertigibbet"), "predicted_object"),
        (_set("mission_object_1", "unicorn"), "mission_object_1"),
        (_set("mission_state_in", "searching_2"), "mission_state_in"),
        (_set("search_state_in", "had_searching"), "search_state_in"),
        (_set("mission_state_out", "done"), "mission_state_out"),
        (_set("search_state_out", "had_searching_2"), "search_state_out"),
        (_set("mission_instruction_1", 3), "mission_instruction_1"),
    ],
)
def test_jsonl_errors_name_file_line_and_field(tmp_path, three_records, edit, field):
    records = [dict(r) for r in three_records]
    edit(records[1])
    path = tmp_path / "bad.jsonl"
    _write_records(path, records)
    with pytest.raises(DatasetError) as err:
        samples.read_jsonl(path, VOCAB, TOK)
    message = str(err.value)
    assert f"{path}:2" in message, message
    assert repr(field) in message, message


def test_jsonl_nan_literal(tmp_path, three_records):
    """A NaN written as the bare NaN literal (as json.dumps and other writers do)."""
    line = json.dumps(three_records[2]).replace(
        f'"confidence": {json.dumps(three_records[2]["confidence"])}', '"confidence": [NaN]')
    assert "[NaN]" in line
    path = tmp_path / "nan.jsonl"
    _write_records(path, three_records, {2: line})
    with pytest.raises(DatasetError, match=r"nan\.jsonl:3: field 'confidence'"):
        samples.read_jsonl(path, VOCAB, TOK)


def test_jsonl_bad_json_and_empty(tmp_path, three_records):
    path = tmp_path / "broken.jsonl"
    _write_records(path, three_records, {0: '{"mission_instruction_0": '})
    with pytest.raises(DatasetError, match=r"broken\.jsonl:1: not valid JSON"):
        samples.read_jsonl(path, VOCAB, TOK)
    (tmp_path / "empty.jsonl").write_text("\n\n")
    with pytest.raises(DatasetError, match="no records"):
        samples.read_jsonl(tmp_path / "empty.jsonl", VOCAB, TOK)
    with pytest.raises(DatasetError, match="no such file"):
        samples.read_jsonl(tmp_path / "missing.jsonl", VOCAB, TOK)


# -------------------------------------------------------------- npz integrity


@pytest.fixture
def small_dir(tmp_path):
    columns = dataset.generate(VOCAB, 500, seed=2)
    dataset.write_columns(columns, tmp_path / "d", VOCAB, {"seed": 2})
    return tmp_path / "d"


@pytest.mark.parametrize("column", ["conf", "motion", "mission_out"])
def test_corrupt_column(small_dir, column):
    path = small_dir / f"{column}.npy"
    data = bytearray(path.read_bytes())
    data[-1] ^= 0xFF
    path.write_bytes(bytes(data))
    with pytest.raises(DatasetError, match=f"{column}.npy"):
        dataset.read_columns(small_dir)
    dataset.read_columns(small_dir, verify=False)  # the hash is what caught it


def test_truncated_and_missing_column(small_dir):
    path = small_dir / "cx.npy"
    path.write_bytes(path.read_bytes()[:-10])
    with pytest.raises(DatasetError, match="cx.npy"):
        dataset.read_columns(small_dir)
    path.unlink()
    with pytest.raises(DatasetError, match="cx.npy: missing column"):
        dataset.read_columns(small_dir)


def test_missing_or_bad_meta(small_dir):
    meta = json.loads((small_dir / "meta.json").read_text())
    (small_dir / "meta.json").write_text(json.dumps({**meta, "version": 99}))
    with pytest.raises(DatasetError, match="version"):
        dataset.read_columns(small_dir)
    (small_dir / "meta.json").write_text("{not json")
    with pytest.raises(DatasetError, match="meta.json"):
        dataset.read_columns(small_dir)
    (small_dir / "meta.json").unlink()
    with pytest.raises(DatasetError, match="meta.json"):
        dataset.read_columns(small_dir)
    with pytest.raises(DatasetError):
        samples.load_samples(small_dir)


def test_load_samples_rejects_other_vocabulary(small_dir, tmp_path):
    other = Vocabulary(parse_classes([{"name": "chair", "w_threshold": 0.4, "h_threshold": 0.8}],
                                     "x"), VOCAB.templates)  # fmt: skip
    with pytest.raises(DatasetError, match="another vocabulary"):
        samples.load_samples(small_dir, other)


# ------------------------------------------------------------------ atomic writes


def test_write_is_atomic(tmp_path):
    columns = dataset.generate(VOCAB, 300, seed=1)
    dataset.write_columns(columns, tmp_path / "d", VOCAB, {})
    dataset.write_columns(columns, tmp_path / "d", VOCAB, {})  # overwrite a dataset
    dataset.write_jsonl(columns, tmp_path / "d.jsonl", VOCAB)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d", "d.jsonl"]
    before = tree_bytes(tmp_path / "d")
    # a failure late in the write (meta.json not serialisable) leaves the old dataset
    other = dataset.generate(VOCAB, 300, seed=2)
    with pytest.raises(TypeError):
        dataset.write_columns(other, tmp_path / "d", VOCAB, {"bad": object()})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d", "d.jsonl"]
    assert tree_bytes(tmp_path / "d") == before
    # a failure in the middle of a JSONL write leaves nothing behind
    broken = dataclasses.replace(other, detected_class=np.full(300, 999, np.int16))
    with pytest.raises(IndexError):
        dataset.write_jsonl(broken, tmp_path / "new.jsonl", VOCAB)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d", "d.jsonl"]


def test_write_refuses_a_directory_that_is_not_a_dataset(tmp_path):
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("keep me")
    columns = dataset.generate(VOCAB, 100, seed=1)
    with pytest.raises(DatasetError, match="not a dataset"):
        dataset.write_columns(columns, tmp_path / "mine", VOCAB, {})
    assert (tmp_path / "mine" / "notes.txt").read_text() == "keep me"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine"]


# -------------------------------------------------------------- user class lists

USER_CLASSES = [
    {"name": "robot dog", "synonyms": ["quadruped", "mechanical hound"],
     "w_threshold": 0.3, "h_threshold": 0.4},
    {"name": "traffic cone", "synonyms": ["pylon"], "w_threshold": 0.15, "h_threshold": 0.25},
    {"name": "charging station", "synonyms": ["charger", "dock"],
     "w_threshold": 0.5, "h_threshold": 0.6},
]  # fmt: skip


def test_user_class_list_flows(tmp_path):
    path = tmp_path / "classes.json"
    path.write_text(json.dumps(USER_CLASSES))
    vocab = load_vocabulary(path)
    assert vocab.class_names == ("robot dog", "traffic cone", "charging station")
    tok = text.Tokenizer.from_vocabulary(vocab)
    for word in ("robot", "dog", "quadruped", "mechanical", "hound", "traffic", "cone", "pylon",
                 "charging", "station", "charger", "dock"):  # fmt: skip
        assert tok.token_id(word) != text.UNK_ID, word
    assert tok.token_id("chair") == text.UNK_ID  # a COCO class that is not in the list
    columns = dataset.generate(vocab, 2000, seed=0)
    assert set(np.unique(columns.detected_class)) == {-1, 0, 1, 2}
    assert len(vocab.phrases) == 8  # 3 + 2 + 3 phrases
    assert set(np.unique(columns.phrase_1)) == set(range(8))
    assert_labels_match_rules(columns, vocab)
    dataset.write_jsonl(columns, tmp_path / "d.jsonl", vocab)
    records = [json.loads(x) for x in (tmp_path / "d.jsonl").read_text().splitlines()]
    phrases = [p for _, p in vocab.phrases]
    for r in records:
        assert r["mission_object_0"] in vocab.class_names
        assert r["mission_object_1"] in vocab.class_names
        assert r["predicted_object"] in vocab.class_names + ("NULL",)
        assert any(re.search(rf"\b{p}\b", r["mission_instruction_1"]) for p in phrases)
    tokenized, _ = samples.read_jsonl(tmp_path / "d.jsonl", vocab, tok)
    assert text.UNK_ID not in tokenized.cur_ids
    dataset.write_columns(columns, tmp_path / "d", vocab, {})
    _, stored_vocab, _ = dataset.read_columns(tmp_path / "d")
    assert stored_vocab == vocab


def _write(tmp_path, name, data):
    path = tmp_path / name
    path.write_text(json.dumps(data))
    return path


GOOD_TEMPLATE = {"text": "go to the {object} at {speed} m/s", "heldout": False}


@pytest.mark.parametrize(
    "bad, words",
    [
        ({"text": "go home at {speed} m/s"}, ["template 1", "{object}"]),
        ({"text": "go to the {object} at {speed} km/h"}, ["template 1", "m/s"]),
        ({"text": "go to the {object} at {speed}"}, ["template 1", "m/s"]),
        ({"text": "go to the {object} quickly"}, ["template 1", "{speed}"]),
        ({"text": "go to the {object} and the {object} at {speed} m/s"},
         ["template 1", "{object}"]),
        ({"text": "go to the {object} at {speed} m/s in 2 steps"}, ["template 1", "digits"]),
    ],
)  # fmt: skip
def test_template_errors(tmp_path, bad, words):
    path = _write(tmp_path, "templates.json", {"templates": [GOOD_TEMPLATE, bad]})
    with pytest.raises(VocabError) as err:
        load_vocabulary(None, path)
    message = str(err.value)
    assert str(path) in message
    for word in words:
        assert word in message, message


def _classes_with(index, **changes):
    classes = [dict(c) for c in USER_CLASSES]
    classes[index].update(changes)
    return classes


@pytest.mark.parametrize(
    "classes, words",
    [
        ([USER_CLASSES[0], {"name": "traffic cone", "h_threshold": 0.25}],
         ["class 1", "traffic cone", "w_threshold"]),
        (_classes_with(2, h_threshold=1.5), ["class 2", "charging station", "h_threshold", "1.5"]),
        (_classes_with(1, w_threshold=0.0), ["class 1", "w_threshold"]),
        (_classes_with(1, w_threshold="big"), ["class 1", "w_threshold"]),
        (_classes_with(0, w_threshold=0.333), ["class 0", "w_threshold", "2 decimals"]),
        (_classes_with(2, synonyms=["charger", "pylon"]), ["class 2", "pylon", "traffic cone"]),
        (_classes_with(2, synonyms=["robot dog"]), ["class 2", "robot dog"]),
        (_classes_with(1, synonyms=["cone #2"]), ["class 1", "cone #2"]),
        ([{"synonyms": []}], ["class 0", "name"]),
        ([], ["non-empty"]),
    ],
)  # fmt: skip
def test_class_errors(tmp_path, classes, words):
    path = _write(tmp_path, "classes.json", classes)
    with pytest.raises(VocabError) as err:
        load_vocabulary(path)
    message = str(err.value)
    assert str(path) in message
    for word in words:
        assert word in message, message


def test_vocab_file_errors(tmp_path):
    with pytest.raises(VocabError, match="file not found"):
        load_vocabulary(tmp_path / "nope.json")
    (tmp_path / "broken.json").write_text("[{")
    with pytest.raises(VocabError, match="not valid JSON"):
        load_vocabulary(tmp_path / "broken.json")
    heldout_only = _write(tmp_path, "t.json", [{**GOOD_TEMPLATE, "heldout": True}])
    with pytest.raises(VocabError, match="no training templates"):
        load_vocabulary(None, heldout_only)


# -------------------------------------------------------------------- options


def test_distractors_are_labelled_as_null():
    options = GeneratorOptions(distractor_prob=1.0, balance=False)
    columns = dataset.generate(VOCAB, 4000, seed=6, options=options)
    target = phrase_class(VOCAB)[columns.phrase_1]
    shown = columns.detected_class >= 0
    assert shown.mean() > 0.7
    assert (columns.detected_class[shown] != target[shown]).all()
    assert_labels_match_rules(columns, VOCAB)  # target_detected = (class == target): False
    # the states are exactly those of a NULL sample with the same inputs
    null = dataclasses.replace(columns, **{f: np.zeros_like(getattr(columns, f))
                                         for f in ("conf", "cx", "cy", "w", "h")},
                             detected_class=np.full_like(columns.detected_class, -1))  # fmt: skip
    as_null = recomputed_labels(null, VOCAB)
    np.testing.assert_array_equal(columns.mission_out, as_null.mission_state)
    np.testing.assert_array_equal(columns.search_out, as_null.search_state)
    np.testing.assert_array_equal(columns.motion, as_null.motion)  # no turning to it
    # and a detection of the target with the same box would often say otherwise
    seen = dataclasses.replace(columns, detected_class=np.where(shown, target, -1))
    assert (recomputed_labels(seen, VOCAB).mission_state != columns.mission_out).mean() > 0.1


def test_distractor_share():
    options = GeneratorOptions(distractor_prob=0.5, balance=False)
    columns = dataset.generate(VOCAB, 20_000, seed=6, options=options)
    target = phrase_class(VOCAB)[columns.phrase_1]
    shown = columns.detected_class >= 0
    _share_close(columns.detected_class[shown] != target[shown], 0.5)
    stats = samples.label_stats(samples.from_columns(columns, VOCAB, TOK))
    assert abs(stats["other_class_detected"] - 0.4) < 0.02


def test_single_class_vocabulary_never_shows_a_distractor():
    one = Vocabulary(parse_classes([{"name": "chair", "w_threshold": 0.4, "h_threshold": 0.8}],
                                   "x"), VOCAB.templates)  # fmt: skip
    columns = dataset.generate(one, 2000, seed=6, options=GeneratorOptions(distractor_prob=1.0))
    assert set(np.unique(columns.detected_class)) == {-1, 0}
    assert_labels_match_rules(columns, one)


def test_consistent_boxes_stay_inside():
    loose = dataset.generate(VOCAB, 5000, seed=8, options=RAW)
    tight = dataset.generate(VOCAB, 5000, seed=8, options=GeneratorOptions(
        consistent_boxes=True, balance=False))  # fmt: skip

    def inside(c):
        cx, cy, w, h = (getattr(c, f).astype(float) for f in ("cx", "cy", "w", "h"))
        # each of cx, w is rounded to a hundredth: allow 1 hundredth at each edge
        return ((cx - w / 2 >= -1) & (cx + w / 2 <= 101)
                & (cy - h / 2 >= -1) & (cy + h / 2 <= 101))  # fmt: skip

    assert inside(tight).all()
    assert inside(loose).mean() < 0.6  # the reference's boxes often poke out
    assert_labels_match_rules(tight, VOCAB)


def test_boundary_and_full_extent_boxes_teach_narrow_thresholds():
    # The person's success region (w >= 0.32, h >= 0.95) is 3 % of the square: drawn
    # uniformly it is hardly ever shown succeeding; with boundary draws it is.
    options = GeneratorOptions(boundary_prob=0.5, full_extent_prob=0.1, balance=False)
    plain = dataset.generate(VOCAB, 20000, seed=9, options=RAW)
    focused = dataset.generate(VOCAB, 20000, seed=9, options=options)
    arrays = dataset.VocabArrays(VOCAB)

    def near_threshold(c):
        target = arrays.phrase_class[c.phrase_1]
        detected = c.detected_class >= 0
        near_w = np.abs(c.w - arrays.w_threshold_c[target]) <= 10
        near_h = np.abs(c.h - arrays.h_threshold_c[target]) <= 10
        return float((detected & near_w & near_h).mean())

    assert near_threshold(focused) > 0.3 > 0.1 > near_threshold(plain)
    detected = focused.detected_class >= 0
    full_w = float(np.mean(focused.w[detected] == 100))
    assert 0.08 < full_w < 0.2  # 0.1 drawn, plus boundary draws clipped at 1.00
    assert float(np.mean(plain.w[plain.detected_class >= 0] == 100)) < 0.01
    assert_labels_match_rules(focused, VOCAB)


def test_focus_options_off_leave_the_reference_draws_unchanged():
    a = dataset.generate(VOCAB, 3000, seed=4, options=RAW)
    b = dataset.generate(VOCAB, 3000, seed=4, options=GeneratorOptions(
        boundary_prob=0.0, full_extent_prob=0.0, boundary_width=0.3, balance=False))  # fmt: skip
    for field in ("w", "h", "cx", "cy", "conf", "mission_out"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))


def test_boundary_boxes_sit_at_the_thresholds():
    # What `lovon eval language` tests the thresholds on (eval/language.py).
    options = GeneratorOptions(boundary_prob=1.0, full_extent_prob=0.1, balance=False)
    columns = dataset.generate(VOCAB, 3000, seed=3, split="heldout", options=options)
    arrays = dataset.VocabArrays(VOCAB)
    target = arrays.phrase_class[columns.phrase_1]
    detected = columns.detected_class >= 0
    for size, thresholds in (("w", arrays.w_threshold_c), ("h", arrays.h_threshold_c)):
        values = getattr(columns, size)[detected]
        near = np.abs(values - thresholds[target][detected]) <= 10
        assert (near | (values == 100)).all(), size


def test_the_follow_teacher_labels_followed_targets_and_leaves_the_rest_to_the_rules():
    import jax.numpy as jnp

    from lovon_jax.envs.navigation import follow_teacher_labels

    options = GeneratorOptions(balance=False, followed_prob=0.3)
    plain = dataset.generate(VOCAB, 20000, seed=13, options=options)
    follow = dataset.generate(VOCAB, 20000, seed=13, options=dataclasses.replace(options, teacher="follow"))
    for field in set(dataset._FIELDS) - {"mission_out", "search_out", "motion"}:  # the same draws
        np.testing.assert_array_equal(getattr(plain, field), getattr(follow, field))
    target = phrase_class(VOCAB)[follow.phrase_1]
    person = target == VOCAB.class_names.index("person")
    assert 0.25 < person.mean() < 0.35  # 0.3 drawn, plus a person among the uniform draws
    assert_labels_match_rules(follow.select(~person), VOCAB)
    assert_labels_match_rules(plain, VOCAB)
    # on a person the env's follow teacher (JAX) on the same inputs: the one teacher, two namespaces
    arrays = dataset.VocabArrays(VOCAB)
    same = np.array([a == b for a, b in zip(instruction_texts(follow, VOCAB, 0), instruction_texts(follow, VOCAB, 1))])
    obs = {"same": same, "detected_class": follow.detected_class, "target_class": target, "conf": follow.conf,
           "cx": follow.cx, "w": follow.w, "h": follow.h, "w_threshold_c": arrays.w_threshold_c[target],
           "h_threshold_c": arrays.h_threshold_c[target], "speed_c": follow.speed_1,
           "mission_in": follow.mission_in, "search_in": follow.search_in}  # fmt: skip
    expected = follow_teacher_labels({k: jnp.asarray(v if k == "same" else np.asarray(v).astype(np.int32))
                                      for k, v in obs.items()})  # fmt: skip
    np.testing.assert_array_equal(follow.mission_out[person], np.asarray(expected.mission_state)[person])
    np.testing.assert_array_equal(follow.search_out[person], np.asarray(expected.search_state)[person])
    np.testing.assert_allclose(follow.motion[person], np.asarray(expected.motion)[person], atol=1e-6)
    assert np.mean(follow.search_out[person] != plain.search_out[person]) > 0.05  # the departures are there


def test_bad_teacher_options_are_clear_errors():
    from lovon_jax.config import ConfigError

    with pytest.raises(ConfigError, match="unknown teacher 'oracle'; choose one of rules, follow"):
        GeneratorOptions(teacher="oracle")
    with pytest.raises(ConfigError, match=r"followed_prob must be in \[0, 1\]"):
        GeneratorOptions(followed_prob=1.5)
    with pytest.raises(DatasetError, match="'unicorn' not among the vocabulary's classes"):
        dataset.generate(VOCAB, 100, seed=0, options=GeneratorOptions(teacher="follow", followed_classes=("unicorn",)))
