"""Vocabulary data: detection classes with success thresholds and synonyms, and
instruction templates.

The built-in files (``classes.json``, ``templates.json``) sit beside this module. A
user can replace the class list with their own file in the same format (for example
an open-vocabulary detector's classes): a JSON list of
``{"name", "synonyms", "w_threshold", "h_threshold"}``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import re
from pathlib import Path

VOCAB_DIR = Path(__file__).resolve().parent
DEFAULT_CLASSES = VOCAB_DIR / "classes.json"
DEFAULT_TEMPLATES = VOCAB_DIR / "templates.json"

OBJECT_SLOT = "{object}"
SPEED_SLOT = "{speed}"
_PHRASE_RE = re.compile(r"^[a-z][a-z' -]*[a-z]$|^[a-z]$")


class VocabError(ValueError):
    """A vocabulary file is malformed; the message names the file and the entry."""


@dataclasses.dataclass(frozen=True)
class DetectionClass:
    """One detection class.

    Attributes:
        name: the detector's class name (e.g. ``"cell phone"``).
        synonyms: other words people use for it (never another class's name).
        w_threshold: normalised box width at which the target counts as reached.
        h_threshold: normalised box height at which the target counts as reached.
    """

    name: str
    synonyms: tuple[str, ...]
    w_threshold: float
    h_threshold: float

    @property
    def phrases(self) -> tuple[str, ...]:
        """Every way an instruction may name this class: the name, then synonyms."""
        return (self.name, *self.synonyms)


@dataclasses.dataclass(frozen=True)
class Template:
    """An instruction template with one ``{object}`` and one ``{speed}`` slot.

    Attributes:
        text: e.g. ``"go to the {object} at {speed} m/s"``.
        heldout: held out of training, to measure generalisation to new phrasing.
    """

    text: str
    heldout: bool


@dataclasses.dataclass(frozen=True)
class Vocabulary:
    """The classes and templates every other part of the project is built from."""

    classes: tuple[DetectionClass, ...]
    templates: tuple[Template, ...]

    @property
    def class_names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.classes)

    @property
    def phrases(self) -> tuple[tuple[int, str], ...]:
        """Flat list of (class index, phrase): the phrase ids the dataset stores."""
        return tuple(
            (i, phrase) for i, c in enumerate(self.classes) for phrase in c.phrases
        )

    def template_ids(self, split: str) -> tuple[int, ...]:
        """Indices of the templates of a split: ``train``, ``heldout`` or ``all``."""
        if split not in ("train", "heldout", "all"):
            raise ValueError(f"unknown split {split!r}: use train, heldout or all")
        return tuple(
            i
            for i, t in enumerate(self.templates)
            if split == "all" or t.heldout == (split == "heldout")
        )

    def to_json(self) -> dict:
        return {
            "classes": [dataclasses.asdict(c) for c in self.classes],
            "templates": [dataclasses.asdict(t) for t in self.templates],
        }

    @property
    def fingerprint(self) -> str:
        """A short hash that changes whenever a class, phrase or template changes."""
        blob = json.dumps(self.to_json(), sort_keys=True).encode()
        return hashlib.sha256(blob).hexdigest()[:16]

    @classmethod
    def from_json(cls, data: dict, source: str = "<vocabulary>") -> "Vocabulary":
        return cls(
            classes=parse_classes(data["classes"], source),
            templates=parse_templates(data["templates"], source),
        )


def class_indices(class_names, names, field: str, error: type[ValueError] = VocabError) -> tuple[int, ...]:
    """The indices of class ``names`` among ``class_names``; an unknown name raises
    ``error``, naming ``field`` (the setting to change) and the classes there are."""
    unknown = [n for n in names if n not in class_names]
    if unknown:
        raise error(f"{field}: {', '.join(map(repr, unknown))} not among the vocabulary's classes "
                    f"({', '.join(class_names[:8])}, ...)")  # fmt: skip
    return tuple(class_names.index(n) for n in names)


def _read_json(path: Path):
    try:
        return json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise VocabError(f"{path}: file not found") from None
    except json.JSONDecodeError as err:
        raise VocabError(f"{path}: not valid JSON (line {err.lineno}): {err.msg}") from None


def _threshold(entry: dict, field: str, where: str) -> float:
    if field not in entry:
        raise VocabError(f"{where}: missing field {field!r} (a number in (0, 1])")
    value = entry[field]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise VocabError(f"{where}: field {field!r} must be a number, got {value!r}")
    if not math.isfinite(value) or not 0.0 < value <= 1.0:
        raise VocabError(f"{where}: field {field!r} must be in (0, 1], got {value!r}")
    if abs(round(value * 100) - value * 100) > 1e-6:
        raise VocabError(f"{where}: field {field!r} must have at most 2 decimals")
    return float(value)


def _phrase(text, where: str) -> str:
    if not isinstance(text, str) or not _PHRASE_RE.match(text.strip().lower()):
        raise VocabError(
            f"{where}: {text!r} is not a phrase of letters, spaces, hyphens or "
            "apostrophes"
        )
    return " ".join(text.strip().lower().split())


def parse_classes(entries, source: str) -> tuple[DetectionClass, ...]:
    """Validates a class list (see module docstring); errors name source and entry."""
    if not isinstance(entries, list) or not entries:
        raise VocabError(f"{source}: expected a non-empty JSON list of classes")
    classes, owner = [], {}
    for i, entry in enumerate(entries):
        where = f"{source}: class {i}"
        if not isinstance(entry, dict) or "name" not in entry:
            raise VocabError(f"{where}: expected an object with a 'name' field")
        name = _phrase(entry["name"], f"{where} name")
        where = f"{source}: class {i} ({name!r})"
        synonyms = entry.get("synonyms", [])
        if not isinstance(synonyms, list):
            raise VocabError(f"{where}: 'synonyms' must be a list of strings")
        synonyms = tuple(_phrase(s, f"{where} synonym") for s in synonyms)
        for phrase in (name, *synonyms):
            if phrase in owner and owner[phrase] != name:
                raise VocabError(
                    f"{where}: phrase {phrase!r} already names class {owner[phrase]!r}"
                )
            owner[phrase] = name
        classes.append(
            DetectionClass(
                name=name,
                synonyms=tuple(dict.fromkeys(s for s in synonyms if s != name)),
                w_threshold=_threshold(entry, "w_threshold", where),
                h_threshold=_threshold(entry, "h_threshold", where),
            )
        )
    return tuple(classes)


def parse_templates(entries, source: str) -> tuple[Template, ...]:
    """Validates templates: one object slot, one speed slot followed by ``m/s``."""
    if not isinstance(entries, list) or not entries:
        raise VocabError(f"{source}: expected a non-empty list of templates")
    templates = []
    for i, entry in enumerate(entries):
        where = f"{source}: template {i}"
        if isinstance(entry, str):
            entry = {"text": entry, "heldout": False}
        text = entry.get("text") if isinstance(entry, dict) else None
        if not isinstance(text, str):
            raise VocabError(f"{where}: expected an object with a 'text' string")
        for slot in (OBJECT_SLOT, SPEED_SLOT):
            if text.count(slot) != 1:
                raise VocabError(
                    f"{where} ({text!r}): needs exactly one {slot} slot, "
                    f"found {text.count(slot)}"
                )
        if SPEED_SLOT + " m/s" not in text:
            raise VocabError(f"{where} ({text!r}): {SPEED_SLOT} must be followed by ' m/s'")
        if re.search(r"\d", text.replace(SPEED_SLOT, "")):
            raise VocabError(f"{where} ({text!r}): digits outside the speed slot")
        templates.append(Template(text=text.lower(), heldout=bool(entry.get("heldout"))))
    if len({t.text for t in templates}) != len(templates):
        raise VocabError(f"{source}: duplicate templates")
    return tuple(templates)


def load_classes(path: str | Path | None = None) -> tuple[DetectionClass, ...]:
    """Loads a class list: the built-in 80 COCO classes when ``path`` is None."""
    path = Path(path) if path is not None else DEFAULT_CLASSES
    return parse_classes(_read_json(path), str(path))


def load_templates(path: str | Path | None = None) -> tuple[Template, ...]:
    path = Path(path) if path is not None else DEFAULT_TEMPLATES
    data = _read_json(path)
    entries = data.get("templates") if isinstance(data, dict) else data
    return parse_templates(entries, str(path))


def load_vocabulary(
    classes_path: str | Path | None = None, templates_path: str | Path | None = None
) -> Vocabulary:
    """Loads the vocabulary; ``classes_path`` is the user's ``--classes FILE``."""
    vocab = Vocabulary(load_classes(classes_path), load_templates(templates_path))
    if not vocab.template_ids("train"):
        raise VocabError(f"{templates_path or DEFAULT_TEMPLATES}: no training templates")
    return vocab
