"""The export bundle: everything the robot runtime loads, without JAX.

A bundle is a directory (``lovon export RUN --out BUNDLE`` writes it)::

    manifest.json            {"format": "lovon-bundle", "version": 1, "lovon_jax_version",
                              "created_utc", "robot", "source", "models", "weights",
                              "files": {relative path: SHA-256 of that file}}
    l2mm.safetensors         the L2MM's "params" collection, keys "a/b/c", stored as the
                             manifest's "weights" (float32, or float16 to halve the file;
                             absent: float32), loaded as float32 either way
    ioe.safetensors          the IOE's, likewise
    tokenizer.json           {"tokens": [...]}: the tokenizer's vocabulary, in id order
    classes.json             [{"name", "synonyms", "w_threshold", "h_threshold"}], in the
                             IOE's output order
    vocab.json               the training vocabulary (classes and templates)
    config.json              {"l2mm": encoder size, "ioe": encoder size, "language": the
                              language stage's config, "navigation": the fine-tuning
                              stage's config or null}
    robot.json               the robot spec (command ranges, camera, ...), or absent
    locomotion/policy.*      the locomotion policy (lovon_jax.runtime.locomotion_policy's
                             format), or absent
    l2mm.onnx, ioe.onnx,     with ``lovon export --onnx`` only: the same models as ONNX
    locomotion/policy.onnx   (lovon_jax.onnx_export), named in the manifest's "onnx"
                             entry {"l2mm", "ioe", "locomotion_policy": path}

Never pickle: tensors are safetensors, everything else JSON. :func:`load_bundle`
checks the format and version, that every file the manifest lists exists and
matches its checksum, and that the tensors fit the configs; each failure raises
:class:`BundleError` naming the file and what to do.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from lovon_jax import text
from lovon_jax.runtime import locomotion_policy
from lovon_jax.runtime.language import LanguageRuntime
from lovon_jax.runtime.numpy_models import EncoderShape
from lovon_jax.vocab import DetectionClass, Vocabulary, parse_classes

FORMAT = "lovon-bundle"
VERSION = 1
"""The bundle format's version: a loader reads exactly its own version."""

MANIFEST = "manifest.json"
L2MM_FILE = "l2mm.safetensors"
IOE_FILE = "ioe.safetensors"
TOKENIZER_FILE = "tokenizer.json"
CLASSES_FILE = "classes.json"
VOCAB_FILE = "vocab.json"
CONFIG_FILE = "config.json"
ROBOT_FILE = "robot.json"
POLICY_DIR = "locomotion"
REQUIRED_FILES = (L2MM_FILE, IOE_FILE, TOKENIZER_FILE, CLASSES_FILE, VOCAB_FILE, CONFIG_FILE)
WEIGHTS = ("float32", "float16")
"""How the L2MM's and the IOE's tensors may be stored (``lovon export --weights``)."""
ONNX_FILES = {
    "l2mm": "l2mm.onnx",
    "ioe": "ioe.onnx",
    "locomotion_policy": f"{POLICY_DIR}/policy.onnx",
}
"""Where each optional ONNX model goes in a bundle (:mod:`lovon_jax.runtime.onnx_models`)."""


class BundleError(ValueError):
    """A bundle that is missing, corrupt, incomplete or of another version."""


def is_bundle(path: str | Path) -> bool:
    """Whether ``path`` is a bundle directory (it has a manifest; :func:`load_bundle` checks it)."""
    return (Path(path) / MANIFEST).is_file()


def stored_weights(manifest: Mapping[str, Any]) -> str:
    """How a bundle stores its models' tensors (bundles written before ``weights``: float32)."""
    return manifest.get("weights", "float32")


def sha256_file(path: Path) -> str:
    """Hex SHA-256 of a file's bytes."""
    return locomotion_policy.file_sha256(Path(path))


def flatten_params(params: Mapping[str, Any], prefix: str = "") -> dict[str, np.ndarray]:
    """A nested params mapping as ``{"a/b/c": float32 array}`` (contiguous copies)."""
    flat: dict[str, np.ndarray] = {}
    for key, value in params.items():
        if "/" in key:
            raise ValueError(f"a params key may not contain '/': {key!r}")
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat.update(flatten_params(value, name + "/"))
        else:
            flat[name] = np.ascontiguousarray(np.asarray(value, np.float32))
    return flat


def unflatten_params(flat: Mapping[str, np.ndarray]) -> dict[str, Any]:
    """The inverse of :func:`flatten_params`."""
    tree: dict[str, Any] = {}
    for name, array in flat.items():
        *parents, leaf = name.split("/")
        node = tree
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = array
    return tree


@dataclasses.dataclass(frozen=True)
class Bundle:
    """A loaded bundle (NumPy arrays, plain data).

    Attributes:
        path: The bundle directory.
        manifest: ``manifest.json``.
        tokenizer: The models' tokenizer.
        classes: The detection classes with their success thresholds, in the IOE's
            output order.
        vocab: The training vocabulary (classes and templates).
        config: ``config.json``.
        l2mm_params, ioe_params: The models' ``"params"`` collections.
        l2mm_shape, ioe_shape: Their encoder sizes.
        robot_spec: ``robot.json`` as a dict, or None.
        policy: The locomotion policy, or None when the bundle has none.
    """

    path: Path
    manifest: dict[str, Any]
    tokenizer: text.Tokenizer
    classes: tuple[DetectionClass, ...]
    vocab: Vocabulary
    config: dict[str, Any]
    l2mm_params: dict[str, Any]
    ioe_params: dict[str, Any]
    l2mm_shape: EncoderShape
    ioe_shape: EncoderShape
    robot_spec: dict[str, Any] | None
    policy: locomotion_policy.LocomotionPolicy | None

    @property
    def class_names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.classes)

    @property
    def robot(self) -> str | None:
        return self.manifest.get("robot")

    def language_runtime(self) -> LanguageRuntime:
        """The IOE and the L2MM of this bundle, ready to run."""
        return LanguageRuntime(
            self.tokenizer,
            self.class_names,
            self.l2mm_params,
            self.l2mm_shape,
            self.ioe_params,
            self.ioe_shape,
        )


def _write_json(path: Path, data: Any) -> None:
    path.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")


def _stored(flat: dict[str, np.ndarray], weights: str, file: str) -> dict[str, np.ndarray]:
    """The float32 tensors as ``weights``; float16 only where every value fits it."""
    if weights == "float32":
        return flat
    limit = np.finfo(np.float16).max
    for name, array in flat.items():
        if not np.all(np.abs(array) <= limit):
            raise ValueError(f"{file} {name}: values beyond float16's range (or not finite); "
                             "export with --weights float32")  # fmt: skip
    return {name: array.astype(np.float16) for name, array in flat.items()}


def write_bundle(
    out: str | Path,
    *,
    l2mm_params: Mapping[str, Any],
    ioe_params: Mapping[str, Any],
    l2mm_shape: EncoderShape,
    ioe_shape: EncoderShape,
    tokenizer: text.Tokenizer,
    vocab: Vocabulary,
    config: Mapping[str, Any],
    robot_spec: Mapping[str, Any] | None = None,
    policy_dir: str | Path | None = None,
    source: Mapping[str, Any] | None = None,
    lovon_jax_version: str = "unknown",
    created_utc: str = "",
    onnx: Mapping[str, bytes] | None = None,
    weights: str = "float32",
) -> Path:
    """Writes a bundle directory (the manifest last, so a cut export never loads).

    Args:
        out: The bundle directory (created; files of an older bundle are replaced).
        l2mm_params, ioe_params: The models' ``"params"`` (any arrays).
        l2mm_shape, ioe_shape: Their encoder sizes.
        tokenizer: The tokenizer the models were trained with.
        vocab: The training vocabulary; its classes are the IOE's outputs.
        config: Stage configs to keep (``language``, ``navigation``).
        robot_spec: The robot spec as a dict, or None.
        policy_dir: A locomotion policy directory to copy (checked first), or None.
        source: Where each part came from (paths), for the manifest.
        lovon_jax_version: The exporting package's version.
        created_utc: An ISO timestamp.
        onnx: Serialized ONNX models by :data:`ONNX_FILES` key (``locomotion_policy``
            only with ``policy_dir``), or None.
        weights: How the two models' tensors are stored (:data:`WEIGHTS`); the
            locomotion policy keeps its own format.

    Returns:
        The bundle directory.

    Raises:
        ValueError: Unknown ``weights``, or a tensor float16 cannot hold.
    """
    from safetensors.numpy import save

    if weights not in WEIGHTS:
        raise ValueError(f"weights must be one of {WEIGHTS}, got {weights!r}")
    tensors = {name: _stored(flatten_params(params), weights, name)
               for name, params in ((L2MM_FILE, l2mm_params), (IOE_FILE, ioe_params))}  # fmt: skip
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / MANIFEST).unlink(missing_ok=True)
    for name in ONNX_FILES.values():  # an older bundle's, of other weights
        (out / name).unlink(missing_ok=True)
    for name, flat in tensors.items():
        (out / name).write_bytes(save(flat))  # save_file would make it owner-only (0600)
    _write_json(out / TOKENIZER_FILE, {"tokens": list(tokenizer.tokens)})
    _write_json(out / CLASSES_FILE, vocab.to_json()["classes"])
    _write_json(out / VOCAB_FILE, vocab.to_json())
    models = {"l2mm": dataclasses.asdict(l2mm_shape), "ioe": dataclasses.asdict(ioe_shape)}
    _write_json(out / CONFIG_FILE, {**models, **config})
    files = list(REQUIRED_FILES)
    robot = None
    if robot_spec is not None:
        _write_json(out / ROBOT_FILE, dict(robot_spec))
        files.append(ROBOT_FILE)
        robot = robot_spec.get("name")
    if policy_dir is not None:
        policy = locomotion_policy.load_policy(policy_dir)  # checked before copying
        if robot is not None and policy.robot != robot:
            raise BundleError(
                f"{policy_dir} is a policy for {policy.robot!r}, the bundle's robot is {robot!r}"
            )
        target = out / POLICY_DIR
        target.mkdir(exist_ok=True)
        for name in (locomotion_policy.TENSORS_FILE, locomotion_policy.META_FILE):
            (target / name).write_bytes((Path(policy_dir) / name).read_bytes())
            files.append(f"{POLICY_DIR}/{name}")
        robot = robot or policy.robot
    onnx_files = {role: ONNX_FILES[role] for role in onnx or {}}
    for role, name in onnx_files.items():
        (out / name).write_bytes(onnx[role])
        files.append(name)
    manifest = {
        "format": FORMAT,
        "version": VERSION,
        "lovon_jax_version": lovon_jax_version,
        "created_utc": created_utc,
        "robot": robot,
        "source": dict(source or {}),
        "models": models,
        "weights": weights,
        "files": {name: sha256_file(out / name) for name in files},
    }
    if onnx_files:
        manifest["onnx"] = onnx_files
    tmp = out / (MANIFEST + ".tmp")
    _write_json(tmp, manifest)
    tmp.replace(out / MANIFEST)
    return out


def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise BundleError(f"{path}: cannot read it as JSON ({err}); export the bundle again") from err


def read_manifest(path: str | Path) -> dict[str, Any]:
    """Reads and checks ``manifest.json``: format, version and every file's SHA-256.

    Raises:
        BundleError: Not a bundle, another version, a missing or altered file.
    """
    path = Path(path)
    manifest_path = path / MANIFEST
    if not manifest_path.is_file():
        raise BundleError(
            f"{path} is not a bundle (no {MANIFEST}); write one with `lovon export RUN --out {path}`"
        )
    manifest = _read_json(manifest_path)
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        raise BundleError(f"{manifest_path}: not a {FORMAT!r} manifest")
    version = manifest.get("version")
    if version != VERSION:
        newer = isinstance(version, int) and version > VERSION
        hint = "upgrade lovon-jax" if newer else "export it again with this lovon-jax"
        raise BundleError(
            f"{path}: bundle format version {version!r}, this lovon-jax reads version "
            f"{VERSION} ({hint})"
        )
    if stored_weights(manifest) not in WEIGHTS:
        raise BundleError(f"{manifest_path}: weights {manifest['weights']!r}, this lovon-jax reads {WEIGHTS}")
    files = manifest.get("files")
    if not isinstance(files, dict) or not set(REQUIRED_FILES) <= set(files):
        raise BundleError(f"{manifest_path}: the file list lacks some of {REQUIRED_FILES}")
    for name, digest in files.items():
        file = path / name
        if not file.is_file():
            raise BundleError(f"{file} is missing from the bundle; export it again")
        if sha256_file(file) != digest:
            raise BundleError(
                f"{file} does not match its SHA-256 in {MANIFEST}: the file is corrupt or "
                "was changed; export or copy the bundle again"
            )
    return manifest


def _load_tensors(file: Path, weights: str) -> dict[str, Any]:
    """A model's tensors, which must be stored as the manifest says, as float32."""
    from safetensors.numpy import load_file

    try:
        flat = load_file(str(file))
    except Exception as err:  # safetensors raises its own error types
        raise BundleError(f"{file}: not a readable safetensors file ({err})") from err
    for name, array in flat.items():
        if array.dtype != np.dtype(weights):
            raise BundleError(f"{file}: tensor {name!r} is {array.dtype}, the manifest says "
                              f"{weights}; export the bundle again")  # fmt: skip
    return unflatten_params({name: array.astype(np.float32, copy=False) for name, array in flat.items()})


def _shape(config: Mapping[str, Any], name: str, where: Path) -> EncoderShape:
    try:
        return EncoderShape.from_config(config[name])
    except (KeyError, TypeError, ValueError) as err:
        raise BundleError(f"{where}: bad {name!r} encoder size ({err})") from err


def load_bundle(path: str | Path) -> Bundle:
    """Loads and checks a bundle (see the module notes).

    Raises:
        BundleError: Anything wrong with the bundle; the message names the file.
    """
    path = Path(path)
    manifest = read_manifest(path)
    config = _read_json(path / CONFIG_FILE)
    l2mm_shape = _shape(config, "l2mm", path / CONFIG_FILE)
    ioe_shape = _shape(config, "ioe", path / CONFIG_FILE)
    try:
        tokenizer = text.Tokenizer(_read_json(path / TOKENIZER_FILE)["tokens"])
        classes = parse_classes(_read_json(path / CLASSES_FILE), str(path / CLASSES_FILE))
        vocab = Vocabulary.from_json(_read_json(path / VOCAB_FILE), str(path / VOCAB_FILE))
    except (KeyError, TypeError, ValueError) as err:
        raise BundleError(f"{path}: bad tokenizer or class list ({err})") from err
    if tuple(c.name for c in classes) != vocab.class_names:
        raise BundleError(f"{path}: {CLASSES_FILE} and {VOCAB_FILE} list other classes")
    policy = None
    if f"{POLICY_DIR}/{locomotion_policy.META_FILE}" in manifest["files"]:
        try:
            policy = locomotion_policy.load_policy(path / POLICY_DIR)
        except locomotion_policy.PolicyFileError as err:
            raise BundleError(str(err)) from err
    robot_spec = _read_json(path / ROBOT_FILE) if ROBOT_FILE in manifest["files"] else None
    bundle = Bundle(
        path=path,
        manifest=manifest,
        tokenizer=tokenizer,
        classes=classes,
        vocab=vocab,
        config=config,
        l2mm_params=_load_tensors(path / L2MM_FILE, stored_weights(manifest)),
        ioe_params=_load_tensors(path / IOE_FILE, stored_weights(manifest)),
        l2mm_shape=l2mm_shape,
        ioe_shape=ioe_shape,
        robot_spec=robot_spec,
        policy=policy,
    )
    try:
        bundle.language_runtime()  # the tensors fit the sizes, tokenizer and classes
    except (KeyError, ValueError) as err:
        raise BundleError(f"{path}: the model tensors do not fit config.json ({err})") from err
    return bundle
