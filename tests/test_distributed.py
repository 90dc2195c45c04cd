"""Several processes joined by jax.distributed train as one: two processes on localhost
(one CPU device each, gloo collectives) resume the PPO loop of tests/test_ppo.py's reach
env from a one-process run cut after one call, and must split the envs between them,
end with the parameters and metrics of one process on one device, and leave the files
to process 0. Also: the launch's environment variables are checked, and the CLI refuses
an inconsistent launch."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import jax
import numpy as np
import pytest
from lovon_jax.train import distributed

from lovon_jax.config import ConfigError

# One worker: the launch comes from LOVON_* (absent: one process); the reach env's PPO
# through ppo_loop.run_calls, for 1 call then 2 (resuming), or for 2 where a run holds 1.
WORKER = """
import dataclasses, json, shutil, sys
from pathlib import Path
sys.path.insert(0, sys.argv[1])
from lovon_jax.train import distributed
joined = distributed.initialize_from_env()
import jax, numpy as np
import test_ppo as t
from lovon_jax.train import ppo, ppo_loop
from lovon_jax.train.pretrain import make_mesh
out, result = Path(sys.argv[2]), sys.argv[3]
config = dataclasses.replace(t.CONFIG, iterations_per_call=1)
mesh = make_mesh(jax.devices())
networks = ppo.make_networks(config, t.REACH_OBS, 2)
optimizer = ppo.make_optimizer(config)
def run(calls):
    cfg = dataclasses.replace(config, num_timesteps=calls * config.steps_per_call)
    state = ppo.init_training_state(cfg, networks, t.REACH_OBS, optimizer)
    return ppo_loop.run_calls(out, state, t.REACH, networks, optimizer, cfg, mesh, log=lambda m: None)
for calls in map(int, sys.argv[4].split(",")):
    state, summary = run(calls)  # resumes where a run of fewer calls stopped
    if len(sys.argv) > 5 and calls == 1:
        shutil.copytree(out, sys.argv[5])  # the run after its first call, for the others
np.savez(result, *[np.asarray(x) for x in jax.tree.leaves(jax.device_get(state.params))])
print(json.dumps({"joined": joined, "process_count": jax.process_count(),
                  "process_index": jax.process_index(), "devices": jax.device_count(),
                  "local_devices": jax.local_device_count(), **summary}))
"""
TIMEOUT_S = 240


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _cpu_env(**extra: str) -> dict[str, str]:
    """This environment (the compilation cache included) on one CPU device, no launch."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("LOVON_")}
    flags = [f for f in env.get("XLA_FLAGS", "").split() if "device_count" not in f]
    env.update(XLA_FLAGS=" ".join(flags), JAX_PLATFORMS="cpu", **extra)
    return env


def _run_all(commands: dict[str, tuple[list[str], dict]]) -> dict[str, str]:
    """Starts every command, waits for all; the first failure stops the others (a
    process whose partner died would wait for it until the coordinator gives up)."""
    procs = {name: subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for name, (cmd, env) in commands.items()}  # fmt: skip
    deadline = time.monotonic() + TIMEOUT_S
    try:
        while any(p.poll() is None for p in procs.values()):
            failed = [n for n, p in procs.items() if p.poll() not in (None, 0)]
            if failed or time.monotonic() > deadline:
                break
            time.sleep(0.2)
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
    outputs = {name: p.communicate() for name, p in procs.items()}
    for name, p in procs.items():
        assert p.returncode == 0, f"{name} exited {p.returncode}:\n{outputs[name][1][-3000:]}"
    return {name: out for name, (out, _) in outputs.items()}


def test_two_processes_train_as_one_device(tmp_path: Path) -> None:
    """One process on one device trains 1 call and resumes for a 2nd; two processes
    resume a copy of its 1-call run (process 0 holds it, process 1 has no files) and
    must end where it ended."""
    tests_dir = str(Path(__file__).parent)
    worker = [sys.executable, "-c", WORKER, tests_dir]
    reference = _run_all({"one device": (worker + [str(tmp_path / "one"), str(tmp_path / "one.npz"),
                                                   "1,2", str(tmp_path / "run0")], _cpu_env())})  # fmt: skip
    launch = {"LOVON_COORDINATOR": f"127.0.0.1:{_free_port()}", "LOVON_NUM_PROCESSES": "2"}
    outputs = _run_all({
        f"process {i}": (worker + [str(tmp_path / f"run{i}"), str(tmp_path / f"p{i}.npz"), "2"],
                         _cpu_env(**launch, LOVON_PROCESS_ID=str(i)))
        for i in range(2)
    })  # fmt: skip
    reports = {name: json.loads(out.strip().splitlines()[-1]) for name, out in {**reference, **outputs}.items()}
    one = reports["one device"]
    assert (one["joined"], one["process_count"], one["devices"]) == (False, 1, 1)
    num_envs = one["local_envs"]
    expected = np.load(tmp_path / "one.npz")
    for i in range(2):
        r = reports[f"process {i}"]
        assert r["joined"] and r["process_index"] == i
        assert (r["process_count"], r["devices"], r["local_devices"]) == (2, 2, 1)
        assert r["num_processes"] == 2 and r["num_devices"] == 2
        assert r["local_envs"] == num_envs // 2  # this process's shards hold half the envs
        assert r["last"]["call"] == 1 and r["env_steps"] == one["env_steps"]  # resumed, one more call
        for key, value in one["last"].items():  # the same metrics, up to reduction order
            if key not in ("time_s", "env_steps_per_s"):
                assert r["last"][key] == pytest.approx(value, rel=1e-5, abs=1e-7), key
        # the same parameters (normaliser, policy, value) as on one device
        got = np.load(tmp_path / f"p{i}.npz")
        assert len(got.files) == len(expected.files) > 0
        for name in expected.files:
            a, b = expected[name].astype(np.float64), got[name]
            assert float(np.max(np.abs(a - b))) / max(float(np.max(np.abs(a))), 1e-6) < 1e-5, name
    # process 0 alone wrote the run: its second call's line and checkpoint
    run0 = tmp_path / "run0"
    assert sorted(p.name for p in (run0 / "checkpoints").iterdir()) == ["0", "1"]
    lines = (run0 / "metrics.jsonl").read_text().splitlines()
    assert [json.loads(line)["call"] for line in lines] == [0, 1]
    assert not (tmp_path / "run1").exists()
    # and its checkpoint is one a single process resumes from: the same files
    import test_ppo as t
    from lovon_jax.train import checkpoint, ppo

    networks = ppo.make_networks(t.CONFIG, t.REACH_OBS, 2)
    state = ppo.init_training_state(t.CONFIG, networks, t.REACH_OBS, ppo.make_optimizer(t.CONFIG))
    restored = checkpoint.restore(checkpoint.manager(run0 / "checkpoints"), state)
    assert int(restored.iteration) == 2
    written = np.load(tmp_path / "p0.npz")
    for i, leaf in enumerate(jax.tree.leaves(jax.device_get(restored.params))):
        np.testing.assert_array_equal(leaf, written[f"arr_{i}"])


def test_launch_variables_are_checked() -> None:
    coordinator = {"LOVON_COORDINATOR": "10.0.0.1:1234", "LOVON_NUM_PROCESSES": "2"}
    assert distributed.launch_from_env({}) is None
    assert distributed.launch_from_env({**coordinator, "LOVON_PROCESS_ID": "1"}) == distributed.Launch(
        "10.0.0.1:1234", 2, 1)  # fmt: skip
    launch = distributed.launch_from_env({**coordinator, "LOVON_PROCESS_ID": "0",
                                          "LOVON_LOCAL_DEVICE_IDS": "0,1"})  # fmt: skip
    assert launch.local_device_ids == (0, 1)
    bad = {
        "process id 2 with 2 processes": ({**coordinator, "LOVON_PROCESS_ID": "2"}, "0..1"),
        "negative id": ({**coordinator, "LOVON_PROCESS_ID": "-1"}, "0..1"),
        "no process id": (coordinator, "not LOVON_PROCESS_ID"),
        "only an id": ({"LOVON_PROCESS_ID": "0"}, "LOVON_COORDINATOR, LOVON_NUM_PROCESSES"),
        "no port": ({**coordinator, "LOVON_COORDINATOR": "10.0.0.1", "LOVON_PROCESS_ID": "0"}, "HOST:PORT"),
        "zero processes": ({**coordinator, "LOVON_NUM_PROCESSES": "0", "LOVON_PROCESS_ID": "0"}, "at least 1"),
        "a word": ({**coordinator, "LOVON_PROCESS_ID": "first"}, "not an integer"),
        "device ids alone": ({"LOVON_LOCAL_DEVICE_IDS": "0"}, "is set but not"),
    }  # fmt: skip
    for name, (environ, match) in bad.items():
        with pytest.raises(ConfigError, match=match):
            distributed.launch_from_env(environ)
            pytest.fail(name)


def test_cli_refuses_an_inconsistent_launch(tmp_path: Path, monkeypatch, capsys) -> None:
    from lovon_jax.cli import main

    monkeypatch.setenv("LOVON_COORDINATOR", "127.0.0.1:1")
    monkeypatch.setenv("LOVON_NUM_PROCESSES", "2")
    monkeypatch.setenv("LOVON_PROCESS_ID", "2")
    argv = ["train", "locomotion", "--preset", "test", "--robot", "go2", "--out", str(tmp_path / "run")]
    assert main(argv) == 2
    assert "LOVON_PROCESS_ID=2" in capsys.readouterr().err
    assert not (tmp_path / "run").exists()
