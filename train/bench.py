"""Benchmarks behind ``lovon bench``: each returns a JSON-able dict of figures."""

from __future__ import annotations

import platform
import resource
import subprocess
import sys
import tempfile
import time

DATA_SAMPLES = 1_000_000


def _device() -> str:
    import jax

    device = jax.devices()[0]
    return f"{device.platform}:{getattr(device, 'device_kind', '?')} x{jax.device_count()}"


def bench_data(overrides: list[str]) -> dict:
    """The whole ``lovon data generate`` command for 1M samples, as a user runs it."""
    num = DATA_SAMPLES
    for item in overrides:
        key, _, value = item.partition("=")
        if key != "num_samples":
            raise ValueError(f"bench data takes only --set num_samples=N, got {item!r}")
        num = int(value)
    with tempfile.TemporaryDirectory() as tmp:
        command = [sys.executable, "-m", "lovon_jax.cli", "data", "generate",
                   "--num-samples", str(num), "--seed", "0", "--out", f"{tmp}/data"]  # fmt: skip
        started = time.perf_counter()
        subprocess.run(command, check=True, capture_output=True)
        elapsed = time.perf_counter() - started
    peak_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    return {
        "benchmark": "data", "samples": num, "wall_s": round(elapsed, 3),
        "samples_per_s": round(num / elapsed), "peak_rss_mb": round(peak_mb),
        "cpu": platform.processor() or platform.machine(),
    }  # fmt: skip


def bench_language(overrides: list[str], chunks: int = 5) -> dict:
    """Pretraining throughput (samples/s) of a preset (default ``gpu``) on this machine.

    ``--set preset=NAME`` picks the preset, ``--set size=NAME`` the L2MM size; other
    ``--set`` items override the preset's fields.
    """
    import jax
    import numpy as np
    from jax.sharding import NamedSharding
    from jax.sharding import PartitionSpec as P
    from lovon_jax.train import pretrain
    from lovon_jax.train.presets import language_preset, with_size

    from lovon_jax import dataset, text
    from lovon_jax.config import apply_overrides
    from lovon_jax.models import count_params
    from lovon_jax.models.language import build_models
    from lovon_jax.samples import from_columns
    from lovon_jax.vocab import load_vocabulary

    options = dict(item.partition("=")[::2] for item in overrides if item.split("=")[0] in ("preset", "size"))
    rest = [item for item in overrides if item.split("=")[0] not in ("preset", "size")]
    config = apply_overrides(with_size(language_preset(options.get("preset", "gpu")), options.get("size")), rest)
    vocab = load_vocabulary(config.classes)
    tokenizer = text.Tokenizer.from_vocabulary(vocab)
    batch, steps = config.optim.batch_size, config.steps_per_call
    num = batch * steps * 2
    samples = from_columns(dataset.generate(vocab, num, 0), vocab, tokenizer)
    dtype = pretrain.compute_dtype(config.compute_dtype)
    models = build_models(tokenizer.vocab_size, text.class_tokens(tokenizer, vocab.class_names),
                          config.l2mm, config.ioe, dtype)  # fmt: skip
    mesh = pretrain.make_mesh()
    optimizer = pretrain.make_optimizer(config.optim, 10_000)
    state = jax.device_put(pretrain.init_state(models, optimizer, 0), NamedSharding(mesh, P()))
    data = jax.device_put({k: samples.arrays()[k] for k in pretrain.TRAIN_FIELDS}, NamedSharding(mesh, P()))
    train_chunk = pretrain.make_train_chunk(models, optimizer, config.optim.beta, mesh,
                                            tokenizer.droppable(vocab), config.word_dropout)  # fmt: skip
    index = jax.device_put(np.arange(num, dtype=np.int32)[: batch * steps].reshape(steps, batch),
                           pretrain.batch_sharding(mesh))  # fmt: skip
    started = time.perf_counter()
    state, _ = train_chunk(state, data, index)
    jax.block_until_ready(state.step)
    compile_s = time.perf_counter() - started
    started = time.perf_counter()
    for _ in range(chunks):
        state, _ = train_chunk(state, data, index)
    jax.block_until_ready(state.step)
    elapsed = time.perf_counter() - started
    return {
        "benchmark": "language", "device": _device(), "dtype": np.dtype(dtype).name,
        "l2mm_params": count_params(state.params["l2mm"]), "ioe_params": count_params(state.params["ioe"]),
        "batch_size": batch, "steps_timed": chunks * steps, "first_call_s": round(compile_s, 2),
        "samples_per_s": round(chunks * steps * batch / elapsed),
        "epoch_800k_s": round(800_000 / (chunks * steps * batch / elapsed), 2),
    }  # fmt: skip


def bench_runtime(overrides: list[str], repeats: int = 2000) -> dict:
    """Batch-1 latency of the NumPy runtime's L2MM step, IOE and locomotion policy on
    this CPU, and of the whole ``lovon run`` loop on the sim back-end.

    Parameters are random (the latency does not depend on their values) at the
    ``reference`` and ``base`` sizes; one BLAS thread, as on the robot. With the
    ``onnx`` extra installed, the same L2MM step with the models in ONNX Runtime (one
    intra-op thread) too: ``l2mm_<size>_onnx_median_ms`` and ``_p99_ms``.
    """
    import dataclasses

    import jax
    import numpy as np

    from lovon_jax import runtime, text
    from lovon_jax.models import SIZES, init_params
    from lovon_jax.models.language import build_models
    from lovon_jax.runtime import mujoco_robot  # noqa: F401  (headless GL before mujoco loads)
    from lovon_jax.vocab import load_vocabulary

    if overrides:
        raise ValueError(f"bench runtime takes no --set, got {overrides}")
    runtime.limit_blas_threads(1)
    vocab = load_vocabulary()
    tokenizer = text.Tokenizer.from_vocabulary(vocab)
    results = {"benchmark": "runtime", "cpu": platform.processor() or platform.machine(),
               "batch": 1, "blas_threads": 1}  # fmt: skip
    for size in ("reference", "base"):
        l2mm_config = dataclasses.replace(SIZES[size], max_len=64)
        models = build_models(tokenizer.vocab_size, text.class_tokens(tokenizer, vocab.class_names),
                              l2mm_config, SIZES["ioe"])  # fmt: skip
        params = [jax.device_get(init_params(m, jax.random.PRNGKey(0))) for m in (models.l2mm, models.ioe)]
        shapes = [runtime.EncoderShape.from_config(dataclasses.asdict(c)) for c in (l2mm_config, SIZES["ioe"])]
        language = runtime.LanguageRuntime(tokenizer, vocab.class_names, params[0], shapes[0], params[1], shapes[1])
        step = runtime.measure_latency(language, repeats)
        results[f"l2mm_{size}_median_ms"] = round(step["median_ms"], 3)
        results[f"l2mm_{size}_p99_ms"] = round(step["p99_ms"], 3)
        results.update(_bench_onnx_step(models, params, shapes, tokenizer, vocab, size, repeats))
    times = []
    for i in range(200):  # the IOE runs once per sub-goal; each call a new instruction
        started = time.perf_counter()
        language.extract_object(f"go to the chair at {i / 100:.2f} m/s")
        times.append((time.perf_counter() - started) * 1e3)
    results["ioe_median_ms"] = round(float(np.median(times)), 3)
    results["ioe_p99_ms"] = round(float(np.quantile(times, 0.99)), 3)
    results.update(_bench_policy_and_loop(params, shapes, tokenizer, vocab))
    return results


def _bench_onnx_step(models, params, shapes, tokenizer, vocab, size: str, repeats: int) -> dict:
    """The L2MM step of :func:`bench_runtime` with both models in ONNX Runtime, or
    why it was not measured (no ``onnx`` extra)."""
    import importlib.util

    if not all(importlib.util.find_spec(m) for m in ("jax2onnx", "onnxruntime")):
        return {f"l2mm_{size}_onnx": "not measured: pip install 'lovon-jax[onnx]'"}
    from lovon_jax import onnx_export, runtime
    from lovon_jax.runtime import onnx_models

    def encoder(convert, model, model_params, shape):
        session = onnx_models.make_session(convert(model, model_params))
        return onnx_models.OnnxEncoder(session, tokenizer.vocab_size, shape.max_len)

    forwards = (encoder(onnx_export.l2mm_onnx, models.l2mm, params[0], shapes[0]),
                encoder(onnx_export.ioe_onnx, models.ioe, params[1], shapes[1]))  # fmt: skip
    language = runtime.LanguageRuntime(tokenizer, vocab.class_names, params[0], shapes[0], params[1],
                                       shapes[1], forwards=forwards)  # fmt: skip
    step = runtime.measure_latency(language, repeats)
    return {f"l2mm_{size}_onnx_median_ms": round(step["median_ms"], 3),
            f"l2mm_{size}_onnx_p99_ms": round(step["p99_ms"], 3)}  # fmt: skip


def _bench_policy_and_loop(params, shapes, tokenizer, vocab, steps: int = 200) -> dict:
    """Batch-1 latency of the NumPy locomotion policy (PPO's default 512-256-128 MLP,
    random weights) and of ``lovon run --backend sim`` per step on Go2: the loop's own
    compute (blur gate, colour detector, smoother, L2MM, executor, limiter), the
    front camera's offscreen render, and the whole step with 5 physics steps."""
    import numpy as np

    from lovon_jax import robots
    from lovon_jax.runtime import bundle as bundle_lib
    from lovon_jax.runtime.locomotion_policy import (
        load_policy,
        policy_action,
        save_policy,
    )
    from lovon_jax.runtime.session import RunOptions, run_session

    spec = robots.load_spec("go2")
    obs, nu, rng = 9 + 3 * spec.num_joints, spec.num_joints, np.random.default_rng(0)
    sizes = (obs, 512, 256, 128, 2 * nu)
    kernels = [rng.normal(0, 1 / np.sqrt(a), (a, b)).astype(np.float32) for a, b in zip(sizes, sizes[1:])]
    biases = [np.zeros(b, np.float32) for b in sizes[1:]]
    meta = {"robot": "go2", "control_dt": spec.control_dt, "action_scale": list(spec.action_scale),
            "default_pose": list(spec.default_pose)}  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        save_policy(f"{tmp}/policy", kernels, biases, np.zeros(obs, np.float32), np.ones(obs, np.float32), meta)
        policy = load_policy(f"{tmp}/policy")
        x = rng.normal(0, 1, (1, obs)).astype(np.float32)
        times = []
        for i in range(2050):
            started = time.perf_counter()
            policy_action(policy, x)
            if i >= 50:
                times.append((time.perf_counter() - started) * 1e3)
        bundle_lib.write_bundle(f"{tmp}/bundle", l2mm_params=params[0], ioe_params=params[1],
                                l2mm_shape=shapes[0], ioe_shape=shapes[1], tokenizer=tokenizer,
                                vocab=vocab, config={}, robot_spec=spec.to_dict(),
                                policy_dir=f"{tmp}/policy")  # fmt: skip
        task = "find the person at 0.5 m/s and follow them"  # following: runs all steps
        started = time.perf_counter()
        summary, _ = run_session(RunOptions(f"{tmp}/bundle", "sim", task, max_steps=steps))
        wall = (time.perf_counter() - started) * 1e3 / max(summary["steps"], 1)
    return {
        "policy_median_ms": round(float(np.median(times)), 4),
        "policy_p99_ms": round(float(np.quantile(times, 0.99)), 4),
        "loop_sim_steps": summary["steps"],
        "loop_stop_reason": summary["stop_reason"],
        "loop_compute_median_ms": summary["step_ms"]["median"],
        "loop_compute_p99_ms": summary["step_ms"]["p99"],
        "loop_render_median_ms": summary["frame_ms"]["median"],
        "loop_wall_per_step_ms": round(wall, 2),
    }


def bench_locomotion(overrides: list[str], calls: int = 3) -> dict:
    """Env steps/s of a robot's locomotion env: physics only (random actions, the env's
    full step with auto-reset) and PPO end to end (rollout + update), on this machine.

    ``--set robot=NAME`` (default go2), ``--set preset=NAME`` (default gpu); other
    ``--set`` items override the preset's fields (e.g. ``ppo.num_envs=8192``).
    """
    import jax
    from lovon_jax.envs.locomotion import make_env
    from lovon_jax.train import locomotion, ppo
    from lovon_jax.train.presets import locomotion_preset
    from lovon_jax.train.pretrain import make_mesh

    from lovon_jax.config import apply_overrides

    options, fields = split_options(overrides, {"robot": "go2", "preset": "gpu"})
    config = apply_overrides(locomotion_preset(options["preset"], options["robot"]), fields)
    env = make_env(options["robot"], config.env)
    env_fns = locomotion.env_functions(env)
    mesh = make_mesh()
    cfg = config.ppo
    cfg.check(mesh.devices.size)
    results = {"benchmark": "locomotion", "device": _device(), "robot": options["robot"],
               "num_envs": cfg.num_envs, "unroll_length": cfg.unroll_length}  # fmt: skip

    def physics(env_state, key):
        def one(state, key_t):
            action = jax.random.uniform(key_t, (cfg.num_envs, env.action_size), minval=-1, maxval=1)
            return env_fns.step(state, action), None

        return jax.lax.scan(one, env_state, jax.random.split(key, cfg.unroll_length))[0]

    env_state, tracker = ppo.start_envs(env_fns, jax.random.PRNGKey(0), cfg.num_envs, mesh)
    physics = jax.jit(physics, donate_argnums=0)
    started = time.perf_counter()
    env_state = jax.block_until_ready(physics(env_state, jax.random.PRNGKey(1)))
    results["physics_jit_s"] = round(time.perf_counter() - started, 2)
    started = time.perf_counter()
    for i in range(calls):
        env_state = physics(env_state, jax.random.PRNGKey(2 + i))
    jax.block_until_ready(env_state)
    results["physics_steps_per_s"] = round(calls * cfg.steps_per_iteration / (time.perf_counter() - started))
    networks = ppo.make_networks(cfg, env.observation_size, env.action_size)
    optimizer = ppo.make_optimizer(cfg)
    state = ppo.init_training_state(cfg, networks, env.observation_size, optimizer)
    state = ppo.replicate(state, mesh)
    train_call = ppo.make_train_call(env_fns, networks, optimizer, cfg, mesh)
    jit_s, call_s, _ = time_train_call(train_call, state, env_state, tracker, calls)
    results["ppo_jit_s"] = round(jit_s, 2)
    results["ppo_steps_per_s"] = round(cfg.steps_per_call / call_s)
    return results


def random_language_run(preset: str):
    """A language run of ``preset``'s sizes with untrained params (an L2MM step costs the
    same as a trained one's)."""
    import jax
    from lovon_jax.train.presets import language_preset
    from lovon_jax.train.pretrain import LanguageRun

    from lovon_jax import text
    from lovon_jax.models import init_params
    from lovon_jax.models.language import build_models
    from lovon_jax.vocab import load_vocabulary

    config = language_preset(preset)
    vocab = load_vocabulary(config.classes)
    tokenizer = text.Tokenizer.from_vocabulary(vocab)
    models = build_models(tokenizer.vocab_size, text.class_tokens(tokenizer, vocab.class_names),
                          config.l2mm, config.ioe)  # fmt: skip
    params = {"l2mm": init_params(models.l2mm, jax.random.PRNGKey(0)),
              "ioe": init_params(models.ioe, jax.random.PRNGKey(1))}  # fmt: skip
    return LanguageRun(None, config, vocab, tokenizer, models, params)


def split_options(overrides: list[str], defaults: dict) -> tuple[dict, list[str]]:
    """(the benchmark's own ``--set`` options over ``defaults``, the other items: preset fields)."""
    fields = [item for item in overrides if item.partition("=")[0] not in defaults]
    options = {**defaults, **dict(item.partition("=")[::2] for item in overrides if item not in fields)}
    return options, fields


def time_train_call(train_call, state, env_state, tracker, calls: int) -> tuple[float, float, dict]:
    """(seconds of the compile and first call, seconds per call of the next ``calls``, the
    last call's metrics) of a jitted ``ppo.make_train_call``."""
    import jax

    started = time.perf_counter()
    state, env_state, tracker, metrics = train_call(state, env_state, tracker)
    jax.block_until_ready(metrics)
    jit_s = time.perf_counter() - started
    started = time.perf_counter()
    for _ in range(calls):
        state, env_state, tracker, metrics = train_call(state, env_state, tracker)
    jax.block_until_ready(metrics)
    return jit_s, (time.perf_counter() - started) / calls, metrics


def bench_navigation(overrides: list[str]) -> dict:
    """Nav steps/s (one step = 0.1 s: 5 locomotion steps in physics mode) with the
    rules policy, kinematic and full physics, and with the L2MM in the loop.

    ``--set`` keys: ``envs`` (parallel scenes, default 4096; physics uses
    ``physics_envs``, default 1024), ``steps`` (timed steps per call, default 100),
    ``robot`` (go2), ``language`` (a language RUN for the L2MM figures; default
    a randomly initialised base-size L2MM), ``locomotion_policy`` (a policy dir;
    default robots/ROBOT/policy, else a random one, named in the output).
    """
    from lovon_jax.train import bench_navigation as nav_bench

    return nav_bench.run(overrides)


def run(what: str, overrides: list[str]) -> dict:
    benches = {"data": bench_data, "language": bench_language, "runtime": bench_runtime,
               "locomotion": bench_locomotion, "navigation": bench_navigation}  # fmt: skip
    return benches[what](overrides)


def format_table(results: dict) -> str:
    width = max(len(k) for k in results)
    return "\n".join(f"{k:<{width}}  {v}" for k, v in results.items())
