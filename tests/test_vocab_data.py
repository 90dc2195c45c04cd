"""Checks on the hand-written vocabulary data (classes.json, templates.json)."""
import json
import re
from pathlib import Path

import pytest

REPO = Path(__file__).parents[1]
VOCAB = REPO / "lovon_jax" / "vocab"

MAX_TOKENS = 18
TOKEN_RE = re.compile(r"m/s|[a-z']+|[^\sa-z']")
PHRASE_RE = re.compile(r"^[a-z' -]+$")
TEMPLATE_CHARS_RE = re.compile(r"^[a-z ,.?'{}/]+$")


def tokenize(text):
    """Simplified project tokenizer: lowercase, words, single punctuation marks,
    'm/s' kept whole; a negative number counts as 3 tokens."""
    text = text.lower().replace("-0.00", " neg int frac ")
    return TOKEN_RE.findall(text)


@pytest.fixture(scope="module")
def classes():
    with open(VOCAB / "classes.json") as f:
        return json.load(f)


@pytest.fixture(scope="module")
def templates():
    with open(VOCAB / "templates.json") as f:
        data = json.load(f)
    assert set(data) == {"templates"}
    return data["templates"]


# ----------------------------------------------------------------- classes


def test_class_count_and_fields(classes):
    assert isinstance(classes, list)
    assert len(classes) == 80
    for c in classes:
        assert set(c) == {"name", "synonyms", "w_threshold", "h_threshold"}, c
        assert isinstance(c["name"], str)
        assert isinstance(c["synonyms"], list)
        assert isinstance(c["w_threshold"], float)
        assert isinstance(c["h_threshold"], float)
        assert 0.0 < c["w_threshold"] <= 1.0
        assert 0.0 < c["h_threshold"] <= 1.0


def test_classes_match_reference_csv(classes, reference_class_rows):
    rows = reference_class_rows
    assert len(rows) == 80
    assert [c["name"] for c in classes] == [r["class"] for r in rows]
    for c, r in zip(classes, rows):
        assert c["w_threshold"] == pytest.approx(float(r["w_threshold"])), c["name"]
        assert c["h_threshold"] == pytest.approx(float(r["h_threshold"])), c["name"]


def test_class_names_unique(classes):
    names = [c["name"] for c in classes]
    assert len(set(names)) == len(names)


def test_synonym_count(classes):
    for c in classes:
        assert 3 <= len(c["synonyms"]) <= 6, c["name"]


def test_synonym_format(classes):
    for c in classes:
        for s in c["synonyms"]:
            assert isinstance(s, str)
            assert s == s.strip() and "  " not in s, (c["name"], s)
            assert PHRASE_RE.match(s), (c["name"], s)  # lowercase letters, space, ' and -
            assert 1 <= len(s.split()) <= 3, (c["name"], s)
            assert len(tokenize(s)) <= 3, (c["name"], s)


def test_class_names_fit_three_tokens(classes):
    for c in classes:
        assert len(tokenize(c["name"])) <= 3, c["name"]


def test_synonyms_unique_and_not_class_names(classes):
    names = {c["name"] for c in classes}
    seen = {}
    for c in classes:
        for s in c["synonyms"]:
            assert s not in names, f"synonym {s!r} of {c['name']!r} is a class name"
            assert s not in seen, f"synonym {s!r} under both {seen[s]!r} and {c['name']!r}"
            seen[s] = c["name"]


# --------------------------------------------------------------- templates

HELDOUT_SHAPES = {
    # the speed phrase comes before the object
    "speed_first": lambda t: t.index("{speed}") < t.index("{object}"),
    # a question: "could you ... ?"
    "question": lambda t: "?" in t or re.match(r"^(could|can|would|will) you\b", t) is not None,
    # indirect request: "i need you to ...", "i'd like you to ..."
    "indirect": lambda t: re.match(r"^i(\s|')", t) is not None or " you to " in t,
    # two clauses introduced by an existential: "there is a {object} ..., get to it ..."
    "existential": lambda t: t.startswith("there"),
    # noun / passive form: "your target is the {object} ..."
    "target_noun": lambda t: re.search(r"\b(target|goal|destination)\b", t) is not None,
}


def shapes_of(text):
    return {name for name, f in HELDOUT_SHAPES.items() if f(text)}


def test_template_count(templates):
    assert len(templates) >= 60
    for t in templates:
        assert set(t) == {"text", "heldout"}
        assert isinstance(t["text"], str)
        assert isinstance(t["heldout"], bool)


def test_template_slots(templates):
    for t in templates:
        text = t["text"]
        assert text.count("{object}") == 1, text
        assert text.count("{speed}") == 1, text
        assert text.count("{") == 2 and text.count("}") == 2, text
        assert text.count("{speed} m/s") == 1, text
        assert text.count("m/s") == 1, text
        # formattable with exactly these two names
        text.format(object="x", speed="0.5")


def test_template_characters(templates):
    for t in templates:
        text = t["text"]
        assert text == text.lower(), text
        assert text == text.strip() and "  " not in text, text
        assert not re.search(r"\d", text), text
        bare = text.replace("{object}", "").replace("{speed}", "").replace("m/s", "")
        assert re.match(r"^[a-z ,.?']*$", bare), text


def test_templates_unique_and_no_prefix(templates):
    texts = [t["text"] for t in templates]
    assert len(set(texts)) == len(texts)
    for a in texts:
        for b in texts:
            if a != b:
                assert not b.startswith(a), (a, b)


def test_heldout_fraction(templates):
    n_held = sum(t["heldout"] for t in templates)
    frac = n_held / len(templates)
    assert 0.17 <= frac <= 0.25, (n_held, len(templates))


def test_heldout_structurally_distinct(templates):
    used = set()
    for t in templates:
        s = shapes_of(t["text"])
        if t["heldout"]:
            assert s, f"held-out template has no held-out shape: {t['text']!r}"
            used |= s
        else:
            assert not s, f"training template shares held-out shape {s}: {t['text']!r}"
    assert len(used) >= 3, used


def test_training_templates_varied(templates):
    train = [t["text"] for t in templates if not t["heldout"]]
    first_words = {t.split()[0] for t in train}
    assert len(first_words) >= 10, first_words


def test_token_budget(templates, classes):
    longest = max(
        [c["name"] for c in classes] + [s for c in classes for s in c["synonyms"]],
        key=lambda s: len(tokenize(s)),
    )
    for t in templates:
        for obj in ("obja objb objc", longest):
            n = len(tokenize(t["text"].format(object=obj, speed="-0.00")))
            assert n <= MAX_TOKENS, (t["text"], n)


def test_token_budget_mostly_short(templates):
    counts = [
        len(tokenize(t["text"].format(object="obja objb objc", speed="-0.00")))
        for t in templates
    ]
    assert sum(c <= 15 for c in counts) >= 0.75 * len(counts), sorted(counts)


def test_tokenizer_rule_sanity():
    assert tokenize("go to the hot dog at -0.53 m/s".replace("-0.53", "-0.00")) == [
        "go", "to", "the", "hot", "dog", "at", "neg", "int", "frac", "m/s"
    ]
    assert tokenize("could you, x?") == ["could", "you", ",", "x", "?"]


def test_no_template_word_is_part_of_an_object_phrase(classes, templates):
    """Instructions are read as bags of words, so a template word that also belongs
    to a phrase ("travel" and "travel bag") would name an object by itself."""
    template_words = {w for t in templates
                      for w in TOKEN_RE.findall(t["text"].replace("{object}", " ").replace("{speed}", " "))}
    phrase_words = {w for c in classes for p in [c["name"], *c["synonyms"]] for w in p.split()}
    assert template_words & phrase_words == set()
