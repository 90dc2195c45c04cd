"""Pretraining: the run directory, learning, resume after SIGKILL, data parallelism."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import jax
import jax.numpy as jnp

from lovon_jax.config import apply_overrides
from lovon_jax.train import checkpoint
from lovon_jax.train.presets import language_preset
from lovon_jax.train.pretrain import load_language_run, train_language

REPO = Path(__file__).resolve().parents[1]
RESUME_OVERRIDES = ["data.num_samples=12000", "optim.batch_size=32", "steps_per_call=1"]


def test_run_directory_holds_everything(language_run: Path) -> None:
    for name in ("config.json", "vocab.json", "metrics.jsonl", "summary.json", "best", "data"):
        assert (language_run / name).exists(), name
    records = [json.loads(l) for l in (language_run / "metrics.jsonl").read_text().splitlines()]
    assert [r["epoch"] for r in records] == [0, 1]
    assert {"val/acc/mission", "val/acc/search", "val/acc/ioe", "val/mse/motion",
            "train/loss/motion_mse", "train/samples_per_s"} <= set(records[-1])  # fmt: skip
    assert sorted(p.name for p in (language_run / "checkpoints").iterdir() if p.name.isdigit()) == ["0", "1"]
    assert list((language_run / "tb").glob("events.out.tfevents.*"))


def test_training_learns_beyond_chance(language_run: Path) -> None:
    records = [json.loads(l) for l in (language_run / "metrics.jsonl").read_text().splitlines()]
    last = records[-1]
    # Chance: 1/4 mission states, 1/80 classes; two tiny epochs get well past it.
    assert last["val/acc/mission"] > 0.4
    assert last["val/acc/ioe"] > 0.4
    assert records[-1]["train/loss/mission_ce"] < records[0]["train/loss/mission_ce"]


def test_loaded_run_rebuilds_the_models(language_run: Path) -> None:
    run = load_language_run(language_run)
    assert run.models.ioe.num_classes == 80
    assert run.tokenizer.vocab_size == run.models.l2mm.vocab_size
    assert set(run.params) == {"l2mm", "ioe"}


def _train_script(out: Path) -> str:
    return textwrap.dedent(f"""
        from lovon_jax.config import apply_overrides
        from lovon_jax.train.presets import language_preset
        from lovon_jax.train.pretrain import train_language
        config = apply_overrides(language_preset("test"), {RESUME_OVERRIDES!r})
        train_language(config, {str(out)!r}, progress=False)
    """)


def test_resume_after_sigkill_matches_uninterrupted_run(tmp_path: Path) -> None:
    config = apply_overrides(language_preset("test"), RESUME_OVERRIDES)
    killed = tmp_path / "killed"
    process = subprocess.Popen([sys.executable, "-c", _train_script(killed)])
    metrics = killed / "metrics.jsonl"
    deadline = time.time() + 120
    while time.time() < deadline and process.poll() is None:
        if metrics.exists() and metrics.read_text().count("\n") >= 1:
            break
        time.sleep(0.05)
    time.sleep(0.3)  # well inside the second epoch
    assert process.poll() is None, "the run finished before it could be killed"
    os.kill(process.pid, signal.SIGKILL)
    process.wait()
    assert not (killed / "summary.json").exists()

    train_language(config, killed, progress=False)
    straight = tmp_path / "straight"
    train_language(config, straight, progress=False)
    for name in ("best",):
        a = checkpoint.load_params(killed / name)
        b = checkpoint.load_params(straight / name)
        for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b)):
            np.testing.assert_array_equal(np.asarray(x), np.asarray(y))
    lines = (killed / "metrics.jsonl").read_text().splitlines()
    assert [json.loads(l)["epoch"] for l in lines] == [0, 1]


TWO_DEVICE_SCRIPT = """
import json, sys
import jax, numpy as np
from jax.sharding import NamedSharding, PartitionSpec as P
from lovon_jax import text
from lovon_jax.models.language import build_models
from lovon_jax.train import checkpoint, pretrain
from lovon_jax.train.presets import language_preset
from lovon_jax.vocab import load_vocabulary

out, one_device_run = sys.argv[1], sys.argv[2]  # the suite's language run: the same preset on 1 device
config = language_preset("test")
two = pretrain.train_language(config, out + "/two", progress=False)
a = checkpoint.load_params(one_device_run + "/best")
b = checkpoint.load_params(out + "/two/best")
diff = max(float(np.max(np.abs(np.asarray(x) - np.asarray(y))))
           for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b)))
one = json.load(open(one_device_run + "/summary.json"))

mesh = pretrain.make_mesh()
batch = config.optim.batch_size
index = jax.device_put(np.zeros((2, batch), np.int32), pretrain.batch_sharding(mesh))
vocab = load_vocabulary()
tok = text.Tokenizer.from_vocabulary(vocab)
models = build_models(tok.vocab_size, text.class_tokens(tok, vocab.class_names), config.l2mm, config.ioe)
optimizer = pretrain.make_optimizer(config.optim, 10)
state = jax.device_put(pretrain.init_state(models, optimizer, 0), NamedSharding(mesh, P()))
data = {k: np.zeros((10,) + ((32,) if k.endswith("_ids") else (3,) if k == "motion" else ()), np.float32 if k == "motion" else np.int32)
        for k in pretrain.TRAIN_FIELDS}
hlo = pretrain.make_train_chunk(models, optimizer, 1.0, mesh, tok.droppable(vocab), 0.1).lower(state, data, index).compile().as_text()
print(json.dumps({
    "devices": jax.device_count(), "summary_devices": [one["num_devices"], two["num_devices"]],
    "shards": [list(s.data.shape) for s in index.addressable_shards], "max_param_diff": diff,
    "per_device_ids": f"s32[{batch // 2},64]" in hlo, "whole_batch_ids": f"s32[{batch},64]" in hlo,
}))
"""


def test_data_parallel_on_two_cpu_devices(language_run: Path, tmp_path: Path) -> None:
    env = dict(os.environ, XLA_FLAGS="--xla_force_host_platform_device_count=2")
    result = subprocess.run([sys.executable, "-c", TWO_DEVICE_SCRIPT, str(tmp_path), str(language_run)], env=env,
                            capture_output=True, text=True, timeout=300)  # fmt: skip
    assert result.returncode == 0, result.stderr[-3000:]
    report = json.loads(result.stdout.strip().splitlines()[-1])
    assert report["devices"] == 2 and report["summary_devices"] == [1, 2]
    assert report["shards"] == [[2, 64], [2, 64]]  # the batch of 128 is split in two
    assert report["per_device_ids"] and not report["whole_batch_ids"]
    # Reduction order differs between 1 and 2 devices; Adam amplifies it a little (50 steps
    # at lr 3e-3; they agree to ~8e-4). A wrong split (other samples on a device, half the
    # batch dropped) changes every step's gradient, not only its rounding.
    assert report["max_param_diff"] < 2e-3


def test_params_saved_on_a_gpu_load_on_this_machine(tmp_path: Path) -> None:
    """A GPU run's best/ names its arrays' device (cuda:0); loading it on a CPU machine
    gives the same values as NumPy instead of refusing the unknown device."""
    params = {"l2mm": {"kernel": jnp.arange(6.0).reshape(2, 3)}, "ioe": {"bias": jnp.ones(4)}}
    checkpoint.save_params(tmp_path / "best", params)
    sharding = tmp_path / "best" / "_sharding"
    on_gpu = json.dumps({"sharding_type": "SingleDeviceSharding", "device_str": "cuda:0"})
    sharding.write_text(json.dumps({name: on_gpu for name in json.loads(sharding.read_text())}))
    loaded = checkpoint.load_params(tmp_path / "best")
    np.testing.assert_array_equal(loaded["l2mm"]["kernel"], params["l2mm"]["kernel"])
    np.testing.assert_array_equal(loaded["ioe"]["bias"], params["ioe"]["bias"])
