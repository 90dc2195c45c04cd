"""The ONNX path: lovon_jax.onnx_export (jax2onnx) and lovon_jax.runtime.onnx_models
(ONNX Runtime).

The claims: the L2MM, the IOE and the locomotion policy in ONNX Runtime give the
Flax models' and the NumPy runtime's outputs within 1e-5 (float32, random
non-trivial params, real tokenizer inputs, dynamic batch and length);
``lovon export --onnx`` writes the three files with their SHA-256 in the manifest,
and the ONNX language runtime steps as the NumPy one; a corrupted .onnx file is
refused; asking a bundle without ONNX files, or a machine without the packages,
for the ONNX engine is a clear error; converting leaves jax.numpy as it was; the
ONNX runtime never imports jax.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from runtime_helpers import write_policy
from test_runtime_numpy import (
    PAIRS,
    TOK,
    _ioe_ids,
    _l2mm_ids,
    _max_err,
    _models,
    _sample_batch,
    _shape,
)

from lovon_jax import onnx_export
from lovon_jax.cli import main
from lovon_jax.export import export_run
from lovon_jax.runtime import bundle as bundle_lib
from lovon_jax.runtime import (
    ioe_forward,
    l2mm_forward,
    latency_step_inputs,
    onnx_models,
)
from lovon_jax.runtime.locomotion_policy import load_policy, policy_action
from lovon_jax.runtime.numpy_models import split_l2mm

ATOL = 1e-5
CUMSUM = jnp.cumsum  # before any conversion in this process
PAIR_IDS = [f"{l2mm}-{ioe}" for l2mm, ioe in PAIRS]


@pytest.fixture(scope="module")
def converted() -> dict:
    """ONNX Runtime sessions of the L2MM and the IOE for each size pair of
    tests/test_runtime_numpy.py (the same perturbed params)."""
    sessions = {}
    for pair in PAIRS:
        models, params, _, _ = _models(*pair)
        sessions[pair] = (
            onnx_models.make_session(
                onnx_export.l2mm_onnx(models.l2mm, params["l2mm"])
            ),
            onnx_models.make_session(onnx_export.ioe_onnx(models.ioe, params["ioe"])),
        )
    return sessions


@pytest.fixture(scope="module")
def onnx_bundle(language_run: Path, tmp_path_factory) -> Path:
    """``lovon export --onnx`` of the suite's language run with a policy."""
    root = tmp_path_factory.mktemp("onnx_export")
    policy = write_policy(root / "policy", "go2", stand=False)
    out = root / "bundle"
    args = ["export", str(language_run), "--out", str(out), "--robot", "go2"]
    assert main([*args, "--policy", str(policy), "--onnx"]) == 0
    return out


@pytest.mark.parametrize("pair", PAIRS, ids=PAIR_IDS)
def test_l2mm_onnx_equals_flax_and_numpy(converted: dict, pair) -> None:
    models, params, apply_l2mm, _ = _models(*pair)
    session = converted[pair][0]
    assert [o.name for o in session.get_outputs()] == list(onnx_export.L2MM_OUTPUTS)
    ids = _l2mm_ids(_sample_batch(seed=30), models.l2mm_max_len)
    ref = jax.device_get(apply_l2mm({"params": params["l2mm"]}, ids))
    ref = (ref.motion, ref.mission_logits, ref.search_logits)
    numpy_out = l2mm_forward(params["l2mm"], _shape(models.l2mm.config), ids)
    encoder = onnx_models.OnnxEncoder(session, TOK.vocab_size, models.l2mm_max_len)
    trimmed = split_l2mm(encoder(ids))  # [PAD] columns cut first
    one_row = session.run(None, {"ids": ids[:1]})  # another batch size
    for name, got, cut, want, numpy_got, row in zip(
        onnx_export.L2MM_OUTPUTS,
        session.run(None, {"ids": ids}),
        trimmed,
        ref,
        numpy_out,
        one_row,
    ):
        assert got.dtype == np.float32 and got.shape == want.shape, name
        assert _max_err(got, want) < ATOL and _max_err(got, numpy_got) < ATOL, name
        assert _max_err(cut, want) < ATOL and _max_err(row, want[:1]) < ATOL, name


@pytest.mark.parametrize("pair", PAIRS, ids=PAIR_IDS)
def test_ioe_onnx_equals_flax_and_numpy(converted: dict, pair) -> None:
    models, params, _, apply_ioe = _models(*pair)
    session = converted[pair][1]
    ids = _ioe_ids(_sample_batch(seed=31), models.ioe_max_len)
    ref = jax.device_get(apply_ioe({"params": params["ioe"]}, ids))
    (got,) = session.run(None, {"ids": ids})
    assert got.dtype == np.float32 and got.shape == ref.shape
    assert _max_err(got, ref) < ATOL
    assert (
        _max_err(got, ioe_forward(params["ioe"], _shape(models.ioe.config), ids)) < ATOL
    )
    encoder = onnx_models.OnnxEncoder(session, TOK.vocab_size, models.ioe_max_len)
    assert _max_err(encoder(ids), ref) < ATOL
    with pytest.raises(ValueError, match="max_len"):
        encoder(np.ones((1, models.ioe_max_len + 1), np.int32))


def test_policy_onnx_equals_numpy_and_jax(tmp_path: Path) -> None:
    """Normaliser included: the test policy's mean and std are not 0 and 1."""
    policy = load_policy(write_policy(tmp_path / "policy", "go2", stand=False))
    run = onnx_models.OnnxPolicy(
        onnx_models.make_session(onnx_export.policy_onnx(policy))
    )
    obs = (
        np.random.default_rng(0)
        .normal(0, 1, (16, policy.observation_size))
        .astype(np.float32)
    )
    got = run(obs)
    jax_action = policy_action(policy.as_arrays(jnp.asarray), jnp.asarray(obs), xp=jnp)
    assert got.dtype == np.float32 and got.shape == (16, policy.action_size)
    assert _max_err(got, policy_action(policy, obs)) < ATOL
    assert _max_err(got, jax_action) < ATOL
    assert _max_err(run(obs[:1]), got[:1]) < ATOL
    assert np.abs(got).max() > 1e-3  # not a trivially zero policy


def test_conversion_leaves_jax_numpy_as_it_was(converted: dict) -> None:
    """jax2onnx replaces jnp.cumsum for the process on its first conversion; the
    converter puts it back, so the Flax models still trace afterwards."""
    assert jnp.cumsum is CUMSUM
    models, params, _, _ = _models(*PAIRS[0])
    ids = _l2mm_ids(_sample_batch(seed=32, n=2), models.l2mm_max_len)
    jitted = jax.jit(
        lambda p, x: models.l2mm.apply({"params": p}, x, deterministic=True)
    )
    assert np.isfinite(jitted(params["l2mm"], ids).motion).all()


def test_export_onnx_writes_checked_files(onnx_bundle: Path) -> None:
    manifest = json.loads((onnx_bundle / "manifest.json").read_text())
    assert manifest["onnx"] == bundle_lib.ONNX_FILES
    for name in bundle_lib.ONNX_FILES.values():
        assert manifest["files"][name] == bundle_lib.sha256_file(onnx_bundle / name)
    loaded = bundle_lib.load_bundle(onnx_bundle)
    numpy_runtime, onnx_runtime = (
        loaded.language_runtime(),
        onnx_models.language_runtime(loaded),
    )
    for args in latency_step_inputs(numpy_runtime, 40, seed=1):
        for a, b in zip(
            numpy_runtime.step(*args), onnx_runtime.step(*args), strict=True
        ):
            assert _max_err(a, b) < ATOL
    for task in ("go to the chair at 0.40 m/s", "find the person, then follow them"):
        assert (
            onnx_runtime.extract_object(task)[0]
            == numpy_runtime.extract_object(task)[0]
        )
        assert (
            _max_err(onnx_runtime.class_probs(task), numpy_runtime.class_probs(task))
            < ATOL
        )
    obs = np.random.default_rng(1).normal(0, 1, (4, loaded.policy.observation_size))
    assert (
        _max_err(
            onnx_models.load_policy(loaded)(obs), policy_action(loaded.policy, obs)
        )
        < ATOL
    )


def test_corrupted_onnx_file_is_refused(onnx_bundle: Path, tmp_path: Path) -> None:
    bundle = Path(shutil.copytree(onnx_bundle, tmp_path / "bundle"))
    loaded = bundle_lib.load_bundle(bundle)
    data = bytearray((bundle / "l2mm.onnx").read_bytes())
    data[len(data) // 2] ^= 0xFF
    (bundle / "l2mm.onnx").write_bytes(bytes(data))
    with pytest.raises(bundle_lib.BundleError, match="l2mm.onnx.*SHA-256"):
        bundle_lib.load_bundle(bundle)
    with pytest.raises(bundle_lib.BundleError, match="l2mm.onnx.*SHA-256"):
        onnx_models.language_runtime(loaded)  # changed after loading: checked again


def test_bundle_without_onnx_refuses_the_onnx_engine(
    language_run: Path, tmp_path: Path
) -> None:
    policy = write_policy(tmp_path / "policy", "go2")
    summary = export_run(language_run, tmp_path / "bundle", policy=policy)
    assert summary["onnx"] == []
    loaded = bundle_lib.load_bundle(tmp_path / "bundle")
    assert "onnx" not in loaded.manifest
    with pytest.raises(bundle_lib.BundleError, match="no ONNX l2mm model.*--onnx"):
        onnx_models.language_runtime(loaded)
    with pytest.raises(bundle_lib.BundleError, match="no ONNX locomotion_policy model"):
        onnx_models.load_policy(loaded)


def test_missing_packages_are_clear_errors(
    language_run: Path, tmp_path: Path, monkeypatch, capsys
) -> None:
    monkeypatch.setitem(sys.modules, "onnxruntime", None)  # import fails
    with pytest.raises(ImportError, match=r"pip install 'lovon-jax\[onnx\]'"):
        onnx_models.make_session(b"")
    monkeypatch.setitem(sys.modules, "jax2onnx", None)
    out = tmp_path / "bundle"
    assert main(["export", str(language_run), "--out", str(out), "--onnx"]) == 2
    assert onnx_export.MISSING_EXTRA in capsys.readouterr().err
    assert not out.exists()  # nothing written


def test_onnx_runtime_leaves_jax_and_flax_out(onnx_bundle: Path) -> None:
    code = (
        "import sys\n"
        "from lovon_jax.runtime import bundle, onnx_models\n"
        "loaded = bundle.load_bundle(sys.argv[1])\n"
        "runtime = onnx_models.language_runtime(loaded)\n"
        "assert runtime.extract_object('go to the chair at 0.40 m/s')[1] > 0\n"
        "onnx_models.load_policy(loaded)\n"
        "roots = {m.split('.')[0] for m in sys.modules}\n"
        "bad = sorted(roots & {'jax', 'jaxlib', 'flax', 'optax', 'orbax', 'jax2onnx'})\n"
        "assert not bad, bad\n"
    )
    subprocess.run(
        [sys.executable, "-c", code, str(onnx_bundle)], check=True, timeout=60
    )
