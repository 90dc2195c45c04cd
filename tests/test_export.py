"""lovon export and the bundle: round trip, Flax-vs-NumPy parity through the bundle,
checks on corrupted files and other versions, stage discovery, and no jax in the
runtime's imports.

The claims: the bundle holds every part (L2MM, IOE, policy, tokenizer, classes with
thresholds, configs, manifest with SHA-256) as safetensors and JSON; the NumPy
forward passes of the loaded bundle equal the Flax models within 1e-5 (float32,
random inputs); a flipped byte, a missing file, a truncated manifest, another
format version or tensors that do not fit the config are BundleErrors naming the
file; a pipeline RUN_DIR's fine-tuned L2MM is preferred to the pretrained one; a
float16 bundle is half the size, loads as float32 and predicts what the float32
one does.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from lovon_jax import rules, text
from lovon_jax.export import export_run
from lovon_jax.runtime import bundle as bundle_lib
from lovon_jax.runtime import ioe_forward, l2mm_forward
from lovon_jax.runtime.locomotion_policy import policy_action
from lovon_jax.train.pretrain import load_language_run
from runtime_helpers import write_policy

ATOL = 1e-5


@pytest.fixture(scope="module")
def bundle_dir(language_run, tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("export")
    policy = write_policy(root / "policy", "go2", stand=False)
    out = root / "bundle"
    summary = export_run(language_run, out, robot="go2", policy=policy)
    assert summary["locomotion_policy"] and summary["robot"] == "go2"
    assert summary["l2mm_from"] == "language"
    return out


def _copy(bundle_dir: Path, tmp_path: Path) -> Path:
    return Path(shutil.copytree(bundle_dir, tmp_path / "bundle"))


def test_bundle_holds_every_part(bundle_dir: Path, language_run: Path) -> None:
    manifest = json.loads((bundle_dir / "manifest.json").read_text())
    assert manifest["format"] == bundle_lib.FORMAT and manifest["version"] == bundle_lib.VERSION
    assert manifest["robot"] == "go2" and manifest["lovon_jax_version"]
    for name, digest in manifest["files"].items():
        assert bundle_lib.sha256_file(bundle_dir / name) == digest
    assert set(bundle_lib.REQUIRED_FILES) <= set(manifest["files"])
    umask = os.umask(0)
    os.umask(umask)
    for name in (bundle_lib.L2MM_FILE, bundle_lib.IOE_FILE):  # readable as any file written here
        assert (bundle_dir / name).stat().st_mode & 0o777 == 0o666 & ~umask, name
    assert "locomotion/policy.safetensors" in manifest["files"]
    assert not list(bundle_dir.rglob("*.pkl")) and not list(bundle_dir.rglob("*.pickle"))
    loaded = bundle_lib.load_bundle(bundle_dir)
    run = load_language_run(language_run)
    assert loaded.tokenizer.tokens == run.tokenizer.tokens
    assert loaded.class_names == run.vocab.class_names
    person = loaded.classes[loaded.class_names.index("person")]
    assert (person.w_threshold, person.h_threshold) == (0.32, 0.95)
    assert loaded.robot_spec["command_ranges"]["vx"] == [-1.0, 1.0]
    assert loaded.config["language"]["l2mm"]["d_model"] == loaded.l2mm_shape.d_model
    assert loaded.policy is not None and loaded.policy.robot == "go2"


def _random_ids(runtime, n: int, seed: int) -> np.ndarray:
    """L2MM token ids of random instructions, detections and states."""
    rng = np.random.default_rng(seed)
    templates = [t.text for t in runtime.vocab.templates]
    phrases = [p for _, p in runtime.vocab.phrases]
    rows = []
    for _ in range(2 * n):
        template = templates[rng.integers(len(templates))]
        speed = int(rng.integers(10, 100))
        rows.append(text.fill_template(template, phrases[rng.integers(len(phrases))], speed))
    language = runtime.language_runtime()
    ids = [language.instruction_ids(r) for r in rows]
    width = max(i.shape[0] for i, _ in ids)
    pad = lambda a: np.pad(a, (0, width - a.shape[0]))
    prev = np.stack([pad(i) for i, _ in ids[:n]])
    cur = np.stack([pad(i) for i, _ in ids[n:]])
    lengths = np.array([l for _, l in ids], np.int32)
    detected = rng.integers(-1, language.num_classes, n).astype(np.int32)
    numbers = rng.integers(0, 101, (5, n)).astype(np.int32)
    numbers[:, detected < 0] = 0
    mission = rng.integers(0, len(rules.MISSION_STATES), n).astype(np.int32)
    search = rng.integers(0, len(rules.SEARCH_STATES), n).astype(np.int32)
    return language.l2mm_ids(prev, lengths[:n], cur, lengths[n:], detected, *numbers, mission, search), cur, lengths[n:]


def test_numpy_bundle_equals_flax(bundle_dir: Path, language_run: Path) -> None:
    loaded = bundle_lib.load_bundle(bundle_dir)
    run = load_language_run(language_run)
    ids, cur, cur_len = _random_ids(loaded, 32, seed=3)
    flax_out = run.models.l2mm.apply({"params": run.params["l2mm"]}, jnp.asarray(ids), deterministic=True)
    numpy_out = l2mm_forward(loaded.l2mm_params, loaded.l2mm_shape, ids)
    for name in ("motion", "mission_logits", "search_logits"):
        a, b = np.asarray(getattr(flax_out, name)), getattr(numpy_out, name)
        assert a.dtype == b.dtype == np.float32
        assert np.max(np.abs(a - b)) <= ATOL, name
    ioe_ids = text.encode_ioe(cur, cur_len, loaded.ioe_shape.max_len, np)
    flax_logits = run.models.ioe.apply({"params": run.params["ioe"]}, jnp.asarray(ioe_ids), deterministic=True)
    assert np.max(np.abs(np.asarray(flax_logits) - ioe_forward(loaded.ioe_params, loaded.ioe_shape, ioe_ids))) <= ATOL


def test_numpy_policy_in_bundle_equals_jax(bundle_dir: Path) -> None:
    policy = bundle_lib.load_bundle(bundle_dir).policy
    obs = np.random.default_rng(0).normal(0, 1, (16, policy.observation_size)).astype(np.float32)
    numpy_action = policy_action(policy, obs)
    jax_action = policy_action(policy.as_arrays(jnp.asarray), jnp.asarray(obs), xp=jnp)
    assert numpy_action.dtype == np.float32
    assert np.max(np.abs(numpy_action - np.asarray(jax_action))) <= ATOL
    assert np.abs(numpy_action).max() > 1e-3  # not a trivially zero policy


def test_float16_bundle_is_half_the_size_and_predicts_the_same(bundle_dir: Path, language_run: Path,
                                                               tmp_path: Path) -> None:  # fmt: skip
    policy = bundle_dir / "locomotion"
    summary = export_run(language_run, tmp_path / "half", robot="go2", policy=policy, weights="float16")
    assert summary["weights"] == "float16"
    full, half = bundle_lib.load_bundle(bundle_dir), bundle_lib.load_bundle(tmp_path / "half")
    assert half.manifest["weights"] == "float16" and full.manifest["weights"] == "float32"
    size = lambda b: (b / "l2mm.safetensors").stat().st_size
    assert size(tmp_path / "half") < 0.55 * size(bundle_dir)
    ids, _, _ = _random_ids(full, 64, seed=5)
    a = l2mm_forward(full.l2mm_params, full.l2mm_shape, ids)
    b = l2mm_forward(half.l2mm_params, half.l2mm_shape, ids)
    assert b.motion.dtype == np.float32
    assert np.max(np.abs(a.motion - b.motion)) < 1e-2
    for name in ("mission_logits", "search_logits"):
        x, y = getattr(a, name), getattr(b, name)
        assert np.max(np.abs(x - y)) < 5e-2 and np.max(np.abs(x - y)) > 0, name  # rounded, not equal
        assert np.mean(x.argmax(-1) == y.argmax(-1)) >= 0.95, name


def test_weights_other_than_the_manifest_says_are_refused(bundle_dir: Path, tmp_path: Path) -> None:
    from safetensors.numpy import load_file, save_file

    bundle = _copy(bundle_dir, tmp_path)
    flat = {k: v.astype(np.float16) for k, v in load_file(str(bundle / "ioe.safetensors")).items()}
    save_file(flat, str(bundle / "ioe.safetensors"))
    manifest = json.loads((bundle / "manifest.json").read_text())
    manifest["files"]["ioe.safetensors"] = bundle_lib.sha256_file(bundle / "ioe.safetensors")
    (bundle / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(bundle_lib.BundleError, match="ioe.safetensors.*float16.*float32"):
        bundle_lib.load_bundle(bundle)
    manifest["weights"] = "int8"
    (bundle / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(bundle_lib.BundleError, match="int8"):
        bundle_lib.load_bundle(bundle)
    with pytest.raises(ValueError, match="float16"):
        bundle_lib._stored({"w": np.array([1e6], np.float32)}, "float16", "l2mm.safetensors")


def test_a_bundle_reads_as_the_language_run_it_came_from(bundle_dir: Path, language_run: Path) -> None:
    from lovon_jax.eval.language import evaluate_language

    as_run, run = load_language_run(bundle_dir), load_language_run(language_run)
    assert as_run.config == run.config and as_run.tokenizer.tokens == run.tokenizer.tokens
    assert as_run.vocab.class_names == run.vocab.class_names
    for model in ("l2mm", "ioe"):
        a, b = (bundle_lib.flatten_params(jax.device_get(r.params[model])) for r in (as_run, run))
        assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
    with pytest.raises(ValueError, match="--out"):
        evaluate_language(bundle_dir)  # never written into


def test_corrupted_tensor_file_is_refused(bundle_dir: Path, tmp_path: Path) -> None:
    bundle = _copy(bundle_dir, tmp_path)
    data = bytearray((bundle / "l2mm.safetensors").read_bytes())
    data[len(data) // 2] ^= 0xFF
    (bundle / "l2mm.safetensors").write_bytes(bytes(data))
    with pytest.raises(bundle_lib.BundleError, match="l2mm.safetensors.*SHA-256"):
        bundle_lib.load_bundle(bundle)


def test_corrupted_policy_is_refused(bundle_dir: Path, tmp_path: Path) -> None:
    bundle = _copy(bundle_dir, tmp_path)
    (bundle / "locomotion" / "policy.safetensors").write_bytes(b"garbage")
    with pytest.raises(bundle_lib.BundleError, match="policy.safetensors"):
        bundle_lib.load_bundle(bundle)


@pytest.mark.parametrize("version, hint", [(bundle_lib.VERSION + 1, "upgrade"), (0, "export it again")])
def test_other_format_version_is_refused(bundle_dir: Path, tmp_path: Path, version, hint) -> None:
    bundle = _copy(bundle_dir, tmp_path)
    manifest = json.loads((bundle / "manifest.json").read_text())
    manifest["version"] = version
    (bundle / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(bundle_lib.BundleError, match=hint):
        bundle_lib.load_bundle(bundle)


def test_broken_bundles_are_refused(bundle_dir: Path, tmp_path: Path) -> None:
    with pytest.raises(bundle_lib.BundleError, match="not a bundle"):
        bundle_lib.load_bundle(tmp_path / "nothing")
    bundle = _copy(bundle_dir, tmp_path)
    (bundle / "tokenizer.json").unlink()
    with pytest.raises(bundle_lib.BundleError, match="tokenizer.json is missing"):
        bundle_lib.load_bundle(bundle)
    (bundle / "manifest.json").write_text('{"format": "lovon-bun')
    with pytest.raises(bundle_lib.BundleError, match="JSON"):
        bundle_lib.load_bundle(bundle)


def test_tensors_that_do_not_fit_the_config_are_refused(bundle_dir: Path, tmp_path: Path) -> None:
    """A config edited consistently (checksum updated) still has to fit the tensors."""
    bundle = _copy(bundle_dir, tmp_path)
    config = json.loads((bundle / "config.json").read_text())
    config["l2mm"]["d_model"] *= 2
    (bundle / "config.json").write_text(json.dumps(config))
    manifest = json.loads((bundle / "manifest.json").read_text())
    manifest["files"]["config.json"] = bundle_lib.sha256_file(bundle / "config.json")
    (bundle / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(bundle_lib.BundleError, match="do not fit"):
        bundle_lib.load_bundle(bundle)


def test_pipeline_run_dir_prefers_the_fine_tuned_l2mm(language_run: Path, tmp_path: Path) -> None:
    from lovon_jax.train import checkpoint

    run_dir = tmp_path / "pipeline"
    shutil.copytree(language_run, run_dir / "language")
    write_policy(run_dir / "locomotion" / "policy", "go2")
    params = load_language_run(language_run).params["l2mm"]
    tuned = jax.tree.map(lambda x: np.asarray(x) + np.float32(0.01), params)
    (run_dir / "navigation").mkdir()
    (run_dir / "navigation" / "config.json").write_text(json.dumps({"stage": "navigation", "config": {"x": 1}}))
    checkpoint.save_params(run_dir / "navigation" / "best", {"l2mm": tuned})
    summary = export_run(run_dir, tmp_path / "bundle")
    assert summary["l2mm_from"] == "navigation" and summary["robot"] == "go2"
    loaded = bundle_lib.load_bundle(tmp_path / "bundle")
    flat_tuned = bundle_lib.flatten_params(jax.device_get(tuned))
    flat_loaded = bundle_lib.flatten_params(loaded.l2mm_params)
    assert all(np.array_equal(flat_tuned[k], flat_loaded[k]) for k in flat_tuned)
    assert loaded.config["navigation"] == {"x": 1}
    with pytest.raises(ValueError, match="b2"):
        export_run(run_dir, tmp_path / "other", robot="b2")  # the run's policy is go2's


def test_export_cli_and_missing_run(language_run: Path, tmp_path: Path) -> None:
    from lovon_jax.cli import main

    assert main(["export", str(tmp_path / "none"), "--out", str(tmp_path / "b")]) == 2
    assert main(["export", str(language_run), "--out", str(tmp_path / "b")]) == 0
    loaded = bundle_lib.load_bundle(tmp_path / "b")
    assert loaded.policy is None and loaded.robot is None  # no robot asked, none shipped


def test_importing_the_runtime_side_leaves_jax_and_flax_out() -> None:
    code = (
        "import sys\n"
        "import lovon_jax.runtime, lovon_jax.runtime.bundle, lovon_jax.runtime.loop\n"
        "import lovon_jax.runtime.session, lovon_jax.runtime.backends.sim\n"
        "import lovon_jax.runtime.backends.ros2, lovon_jax.runtime.backends.unitree\n"
        "import lovon_jax.planner, lovon_jax.perception.detectors\n"
        "roots = {m.split('.')[0] for m in sys.modules}\n"
        "bad = sorted(roots & {'jax', 'jaxlib', 'flax', 'optax', 'orbax'})\n"
        "assert not bad, bad\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)
