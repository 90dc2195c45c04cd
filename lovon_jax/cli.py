"""The ``lovon`` command line: a thin dispatcher over importable functions.

Heavy imports (jax, flax, mujoco) happen inside the handlers, so ``lovon data``
starts in a fraction of a second. Exit codes: 0 success, 1 a failed check or run,
2 bad input (the message says what was wrong and what to do).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path


class UsageError(Exception):
    """Bad input from the user: printed without a traceback, exit code 2."""


def _add_set(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--set", action="append", default=[], metavar="FIELD=VALUE",
        help="override a preset field, e.g. --set optim.epochs=3 (repeatable)",
    )  # fmt: skip


def _add_classes(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--classes", metavar="FILE",
        help='your own class list: JSON list of {"name", "synonyms", "w_threshold", "h_threshold"}',
    )  # fmt: skip


# --- data ---------------------------------------------------------------------


def cmd_data_classes(args) -> int:
    from lovon_jax.vocab import load_classes

    classes = load_classes(args.classes)
    if args.format == "json":
        print(json.dumps([{"name": c.name, "synonyms": list(c.synonyms),
                           "w_threshold": c.w_threshold, "h_threshold": c.h_threshold}
                          for c in classes], indent=1))  # fmt: skip
    else:
        for c in classes:
            print(f"{c.name:<16} w ≥ {c.w_threshold:.2f}  h ≥ {c.h_threshold:.2f}  "
                  f"{', '.join(c.synonyms)}")  # fmt: skip
    return 0


def cmd_data_generate(args) -> int:
    from lovon_jax import dataset
    from lovon_jax.config import apply_overrides
    from lovon_jax.vocab import load_vocabulary

    vocab = load_vocabulary(args.classes)
    options = apply_overrides(dataset.GeneratorOptions(), args.set)
    started = time.perf_counter()
    columns = dataset.generate(vocab, args.num_samples, args.seed, args.split, options,
                               progress=args.num_samples >= 200_000)  # fmt: skip
    meta = {"seed": args.seed, "split": args.split, "options": vars(options)}
    if args.format == "jsonl":
        dataset.write_jsonl(columns, args.out, vocab)
    else:
        dataset.write_columns(columns, args.out, vocab, meta)
    print(f"wrote {len(columns):,} samples to {args.out} ({args.format}) in "
          f"{time.perf_counter() - started:.2f} s", file=sys.stderr)  # fmt: skip
    return 0


def cmd_data_stats(args) -> int:
    from lovon_jax.samples import format_stats, label_stats, load_samples
    from lovon_jax.vocab import load_vocabulary

    vocab = load_vocabulary(args.classes) if args.classes else None
    samples, _ = load_samples(args.path, vocab)
    stats = label_stats(samples)
    print(json.dumps(stats, indent=1) if args.format == "json" else format_stats(stats))
    return 0


# --- train, eval, predict -----------------------------------------------------


def _join_processes() -> None:
    """A multi-process launch (LOVON_COORDINATOR, LOVON_NUM_PROCESSES, LOVON_PROCESS_ID:
    docs/finetune.md) joins here, before any JAX work; without them nothing happens."""
    from lovon_jax.train.distributed import initialize_from_env

    initialize_from_env()


def cmd_train_language(args) -> int:
    from lovon_jax.config import apply_overrides
    from lovon_jax.train.presets import language_preset, with_size
    from lovon_jax.train.pretrain import train_language

    config = with_size(language_preset(args.preset), args.size)
    if args.classes:
        config = apply_overrides(config, [f"classes={Path(args.classes).absolute()}"])
    config = apply_overrides(config, args.set)
    summary = train_language(config, args.out, args.data)
    print(json.dumps(summary, indent=1))
    return 0


def cmd_train_pipeline(args) -> int:
    from lovon_jax.config import apply_overrides
    from lovon_jax.robots import load_spec
    from lovon_jax.train.pipeline import pipeline_preset, run_pipeline
    from lovon_jax.train.presets import PRESET_NAMES

    _join_processes()

    missing = [f"--{n}" for n in ("preset", "robot", "out") if getattr(args, f"pipeline_{n}") is None]
    if missing:
        raise UsageError(f"lovon train needs {', '.join(missing)} (or a stage: language, locomotion, "
                         "navigation; see lovon train --help)")  # fmt: skip
    if args.pipeline_preset not in PRESET_NAMES:
        raise UsageError(f"unknown preset {args.pipeline_preset!r}: choose one of {', '.join(PRESET_NAMES)}")
    load_spec(args.pipeline_robot)
    config = apply_overrides(pipeline_preset(args.pipeline_preset, args.pipeline_robot), args.pipeline_set)
    max_seconds = None if args.pipeline_max_minutes is None else 60.0 * args.pipeline_max_minutes
    run_pipeline(config, args.pipeline_robot, args.pipeline_out, max_seconds=max_seconds)
    return 0


def cmd_train_locomotion(args) -> int:
    from lovon_jax.config import apply_overrides
    from lovon_jax.robots import load_spec
    from lovon_jax.train.locomotion import train_locomotion
    from lovon_jax.train.presets import locomotion_preset

    _join_processes()

    load_spec(args.robot)  # an unknown robot is bad input, before any compile
    config = apply_overrides(locomotion_preset(args.preset, args.robot), args.set)
    max_seconds = None if args.max_minutes is None else 60.0 * args.max_minutes
    summary = train_locomotion(config, args.robot, args.out, max_seconds=max_seconds)
    print(json.dumps(summary, indent=1))
    return 0 if summary["finished"] or max_seconds is not None else 1


def cmd_train_navigation(args) -> int:
    from lovon_jax.config import apply_overrides
    from lovon_jax.robots import load_spec
    from lovon_jax.train.finetune import train_navigation
    from lovon_jax.train.presets import navigation_preset

    _join_processes()

    load_spec(args.robot)
    config = apply_overrides(navigation_preset(args.preset), args.set)
    max_seconds = None if args.max_minutes is None else 60.0 * args.max_minutes
    summary = train_navigation(config, getattr(args, "from"), args.robot, args.out,
                               max_seconds=max_seconds,
                               locomotion_policy_dir=args.locomotion_policy)  # fmt: skip
    print(json.dumps(summary, indent=1))
    return 0


def cmd_eval_language(args) -> int:
    from lovon_jax.eval.language import evaluate_language, markdown_report

    results = evaluate_language(args.run, args.out)
    print(markdown_report(results))
    return 0


def cmd_eval_locomotion(args) -> int:
    from lovon_jax.config import apply_overrides
    from lovon_jax.eval.locomotion import LocomotionEvalConfig, evaluate_locomotion
    from lovon_jax.eval.locomotion_report import markdown_report

    if args.run is None and args.robot is None:
        raise UsageError("give a locomotion RUN directory, or --robot NAME for its shipped policy")
    flags = {k: getattr(args, k) for k in ("episodes", "seconds", "seed")}
    config = LocomotionEvalConfig(**{k: v for k, v in flags.items() if v is not None})
    config = apply_overrides(config, args.set)
    results = evaluate_locomotion(args.run, args.out, config, args.robot)
    print(markdown_report(results))
    print(f"wrote {results['out']}", file=sys.stderr)
    return 0


def cmd_eval_navigation(args) -> int:
    from lovon_jax.eval.navigation import evaluate_navigation
    from lovon_jax.eval.report import navigation_markdown

    results = evaluate_navigation(args.policy, args.robot, args.split, args.scenario, args.episodes,
                                  args.kinematic, args.seed, args.out, args.locomotion_policy)  # fmt: skip
    print(navigation_markdown(results))
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


def cmd_predict(args) -> int:
    import numpy as np

    from lovon_jax import rules
    from lovon_jax.models.language import make_predict, predict_arrays
    from lovon_jax.samples import read_jsonl
    from lovon_jax.train.pretrain import load_language_run

    if (args.instruction is None) == (args.batch is None):
        raise UsageError("give either --instruction TEXT or --batch IN.jsonl --out OUT.jsonl")
    run = load_language_run(args.run)
    if args.instruction is not None:
        import jax

        ids = run.tokenizer.encode_ioe(args.instruction, run.models.ioe_max_len)[None]
        logits = run.models.ioe.apply({"params": run.params["ioe"]}, ids, deterministic=True)
        probs = np.asarray(jax.nn.softmax(logits))[0]
        best = int(probs.argmax())
        print(json.dumps({"object": run.vocab.class_names[best], "confidence": float(probs[best])}))
        return 0
    if args.out is None:
        raise UsageError("--batch needs --out OUT.jsonl")
    samples, records = read_jsonl(args.batch, run.vocab, run.tokenizer, labels=False)
    out = predict_arrays(make_predict(run.models), run.params, samples.arrays(), 4096)
    names = run.vocab.class_names
    with open(args.out, "w") as f:
        for i, record in enumerate(records):
            record = dict(record)
            record["pred_object"] = names[int(out["class_probs"][i].argmax())]
            record["pred_object_confidence"] = float(out["class_probs"][i].max())
            record["pred_motion_vector"] = [float(v) for v in out["motion"][i]]
            record["pred_mission_state"] = rules.MISSION_STATES[int(out["mission_probs"][i].argmax())]
            record["pred_search_state"] = rules.SEARCH_STATES[int(out["search_probs"][i].argmax())]
            f.write(json.dumps(record) + "\n")
    print(f"wrote {len(records)} predictions to {args.out}", file=sys.stderr)
    return 0


# --- robots, bench ------------------------------------------------------------


def cmd_robots(args) -> int:
    from lovon_jax.robots import check

    if args.action == "list":
        return check.main_list()
    if not args.names:
        raise UsageError("robots check needs one or more robot names (see `lovon robots list`)")
    return check.main_check(args.names)


def cmd_bench(args) -> int:
    from lovon_jax.train import bench

    results = bench.run(args.what, args.set)
    print(bench.format_table(results))
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(json.dumps(results, indent=1))
    return 0


def cmd_calibrate_blur(args) -> int:
    from lovon_jax.runtime.video import calibrate_blur

    if not 0.0 < args.blurred_share < 1.0:
        raise UsageError(f"--blurred-share must be in (0, 1), got {args.blurred_share}")
    result = calibrate_blur(args.video, args.blurred_share)
    print(json.dumps(result, indent=1))
    return 0


# --- export, run (the robot runtime) ---------------------------------------------


def cmd_export(args) -> int:
    from lovon_jax.export import export_run

    try:
        summary = export_run(args.run, args.out, args.robot, args.policy, args.onnx, args.weights)
    except ImportError as err:
        if not args.onnx:
            raise
        raise UsageError(str(err)) from err  # --onnx without the onnx extra
    print(json.dumps(summary, indent=1))
    return 0


def cmd_run(args) -> int:
    from lovon_jax.runtime.session import RunOptions, run_session

    options = {k: v for k, v in vars(args).items() if k not in ("command", "handler")}
    # The runtime never imports envs/: the CLI hands it the (NumPy) scene generator.
    generate = None
    if args.scene is not None:
        from lovon_jax.envs.scenes import generate_scene as generate
    summary, code = run_session(RunOptions(**options), generate)
    print(json.dumps(summary, indent=1))
    return code


# --- the parser ---------------------------------------------------------------


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="lovon", description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True)

    data = commands.add_parser("data", help="the synthetic instruction dataset").add_subparsers(
        dest="data_command", required=True)  # fmt: skip
    p = data.add_parser("classes", help="list the detection classes")
    p.add_argument("--format", choices=("text", "json"), default="text")
    _add_classes(p)
    p.set_defaults(handler=cmd_data_classes)
    p = data.add_parser("generate", help="generate a labelled dataset")
    p.add_argument("--num-samples", type=int, required=True)
    p.add_argument("--seed", type=int, required=True)
    p.add_argument("--format", choices=("npz", "jsonl"), default="npz")
    p.add_argument("--out", required=True)
    p.add_argument("--split", choices=("train", "heldout", "all"), default="train",
                   help="which templates to draw from (default: the training templates)")  # fmt: skip
    _add_classes(p)
    _add_set(p)
    p.set_defaults(handler=cmd_data_generate)
    p = data.add_parser("stats", help="print a dataset's label distribution")
    p.add_argument("path")
    p.add_argument("--format", choices=("text", "json"), default="text")
    _add_classes(p)
    p.set_defaults(handler=cmd_data_stats)

    pipeline = commands.add_parser(
        "train", help="the whole pipeline (no stage named), or one stage",
        description="`lovon train --preset P --robot R --out RUN_DIR` runs every stage: data, "
                    "language, locomotion, navigation, eval, bundle; `lovon train STAGE ...` runs one.")  # fmt: skip
    pipeline.add_argument("--preset", dest="pipeline_preset", help="test, cpu, gpu or paper")
    pipeline.add_argument("--robot", dest="pipeline_robot", help="go2, b2 or h1_2")
    pipeline.add_argument("--out", dest="pipeline_out", metavar="RUN_DIR")
    pipeline.add_argument("--max-minutes", dest="pipeline_max_minutes", type=float,
                          help="cut the training stages and the eval after this long (checkpointed); "
                               "the same command goes on from there")  # fmt: skip
    pipeline.add_argument("--set", dest="pipeline_set", action="append", default=[], metavar="FIELD=VALUE",
                          help="override a field, e.g. --set language.optim.epochs=1 --set eval.episodes=20")  # fmt: skip
    pipeline.set_defaults(handler=cmd_train_pipeline)
    train = pipeline.add_subparsers(dest="train_command", required=False)
    p = train.add_parser("language", help="pretrain the L2MM and the IOE")
    p.add_argument("--preset", required=True, help="test, cpu, gpu or paper")
    p.add_argument("--out", required=True)
    p.add_argument("--size", help="L2MM size: tiny, small, base, large or reference")
    p.add_argument("--data", help="train on this dataset instead of generating one")
    _add_classes(p)
    _add_set(p)
    p.set_defaults(handler=cmd_train_language)

    p = train.add_parser("locomotion", help="train a robot's walking policy with PPO on MJX")
    p.add_argument("--preset", required=True, help="test, cpu, gpu or paper")
    p.add_argument("--robot", required=True, help="go2, b2 or h1_2")
    p.add_argument("--out", required=True)
    p.add_argument("--max-minutes", type=float,
                   help="stop after this long (checkpointed); the same command resumes")  # fmt: skip
    _add_set(p)
    p.set_defaults(handler=cmd_train_locomotion)

    p = train.add_parser("navigation", help="fine-tune the L2MM in closed loop (PPO + imitation)")
    p.add_argument("--preset", required=True, help="test, cpu, gpu or paper")
    p.add_argument("--robot", required=True, help="go2, b2 or h1_2")
    p.add_argument("--from", required=True, metavar="RUN",
                   help="the pretrained language run (or a pipeline RUN_DIR holding one)")  # fmt: skip
    p.add_argument("--out", required=True)
    p.add_argument("--max-minutes", type=float,
                   help="stop after this long (checkpointed); the same command resumes")  # fmt: skip
    p.add_argument("--locomotion-policy", metavar="DIR",
                   help="physics mode: the frozen locomotion policy (default robots/ROBOT/policy)")  # fmt: skip
    _add_set(p)
    p.set_defaults(handler=cmd_train_navigation)

    evaluate = commands.add_parser("eval", help="evaluate a trained stage").add_subparsers(
        dest="eval_command", required=True)  # fmt: skip
    p = evaluate.add_parser("language", help="held-out phrasing metrics of a language run")
    p.add_argument("run")
    p.add_argument("--out", help="output directory (default: RUN/report)")
    p.set_defaults(handler=cmd_eval_language)
    p = evaluate.add_parser("locomotion", help="velocity tracking, falls and energy of a locomotion policy")
    p.add_argument("run", nargs="?", help="a locomotion run, a pipeline RUN_DIR or a policy directory")
    p.add_argument("--robot", help="with no RUN: the policy shipped at robots/ROBOT/policy")
    p.add_argument("--episodes", type=int, help="episodes, batched in MJX (default 128)")
    p.add_argument("--seconds", type=float, help="length of an episode, s (default 10)")
    p.add_argument("--seed", type=int, help="seed of commands, physics and pushes (default 0)")
    p.add_argument("--out", help="output directory (default: RUN/report)")
    _add_set(p)
    p.set_defaults(handler=cmd_eval_locomotion)
    p = evaluate.add_parser("navigation", help="closed-loop object navigation on held-out scenes")
    p.add_argument("--policy", required=True, help="'rules' (the rule teacher), a language RUN directory or a bundle")
    p.add_argument("--robot", default="go2", help="go2, b2 or h1_2 (default go2)")
    p.add_argument("--split", default="heldout", help="heldout (default) or train scenes")
    p.add_argument("--episodes", type=int, default=100, help="episodes (default 100)")
    p.add_argument("--scenario", default="static", help="static, multigoal, moving, displaced or pushed")
    p.add_argument("--kinematic", action="store_true", help="kinematic base instead of full physics")
    p.add_argument("--seed", type=int, default=0, help="seed of the scenes and the noise (default 0)")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--locomotion-policy", metavar="DIR",
                   help="physics mode: the locomotion policy (default: a bundle's own, "
                        "when it drives ROBOT, else robots/ROBOT/policy)")  # fmt: skip
    p.set_defaults(handler=cmd_eval_navigation)

    p = commands.add_parser("predict", help="run the pretrained models on text or records")
    p.add_argument("run")
    p.add_argument("--instruction")
    p.add_argument("--batch", metavar="IN.jsonl")
    p.add_argument("--out", metavar="OUT.jsonl")
    p.set_defaults(handler=cmd_predict)

    p = commands.add_parser("robots", help="the robot models")
    p.add_argument("action", choices=("list", "check"))
    p.add_argument("names", nargs="*")
    p.set_defaults(handler=cmd_robots)

    p = commands.add_parser("bench", help="benchmarks")
    p.add_argument("what", choices=("data", "language", "locomotion", "navigation", "runtime"))
    p.add_argument("--out", metavar="FILE.json")
    _add_set(p)
    p.set_defaults(handler=cmd_bench)

    p = commands.add_parser("calibrate-blur", help="suggest a blur threshold from a video clip")
    p.add_argument("video")
    p.add_argument("--blurred-share", type=float, default=0.2,
                   help="share of the clip's frames expected to be blurred (default 0.2)")  # fmt: skip
    p.set_defaults(handler=cmd_calibrate_blur)

    p = commands.add_parser("export", help="write a runtime bundle from a trained run")
    p.add_argument("run", help="a language stage directory or a pipeline RUN_DIR")
    p.add_argument("--out", required=True, metavar="BUNDLE")
    p.add_argument("--robot", help="the robot (picks its shipped policy and spec)")
    p.add_argument("--policy", metavar="DIR", help="bundle this locomotion policy directory")
    p.add_argument("--onnx", action="store_true",
                   help="also write the models as ONNX (needs: pip install 'lovon-jax[onnx]')")  # fmt: skip
    p.add_argument("--weights", choices=("float32", "float16"), default="float32",
                   help="how the L2MM and the IOE are stored: float16 halves the bundle "
                        "(they run in float32 either way; default float32)")  # fmt: skip
    p.set_defaults(handler=cmd_export)

    p = commands.add_parser("run", help="run a task: frames in, velocity commands out")
    p.add_argument("--bundle", required=True, metavar="B")
    p.add_argument("--robot", metavar="R")
    p.add_argument("--backend", required=True, choices=("sim", "unitree", "ros2", "log"))
    p.add_argument("--task", metavar="TEXT", help="the task (required, except with --scene: its own task)")
    p.add_argument("--camera", metavar="sim|video:PATH|device:N")
    p.add_argument("--scene", metavar="heldout:SEED",
                   help="sim: a generated scene (heldout:SEED or train:SEED) for the robot")  # fmt: skip
    p.add_argument("--max-steps", type=int, default=3000, metavar="N")
    p.add_argument("--out", metavar="DIR", help="summary.json (and on the sim video.mp4) go here")
    p.add_argument("--detector", choices=("color", "projection", "yolo"),
                   help="default: color on the sim, yolo elsewhere")  # fmt: skip
    p.add_argument("--yolo-weights", metavar="PATH")
    p.add_argument("--planner", choices=("rule", "chat"), default="rule")
    p.add_argument("--planner-url", help="OpenAI-compatible API root (else LOVON_PLANNER_URL)")
    p.add_argument("--planner-model", help="else LOVON_PLANNER_MODEL")
    p.add_argument("--planner-key", help="else LOVON_PLANNER_KEY or OPENAI_API_KEY")
    p.add_argument("--blur-threshold", type=float, default=None,
                   help="T_blur (default 150, the paper's; 0 on the sim, whose renders never blur)")  # fmt: skip
    p.add_argument("--control-dt", type=float, default=0.1, help="s per loop step (default 0.1)")
    p.add_argument("--ros-topic", default="cmd_vel")
    p.add_argument("--network-interface", help="the unitree back-end's network interface")
    p.set_defaults(handler=cmd_run)
    return parser


def main(argv: list[str] | None = None) -> int:
    from lovon_jax.runtime.headless import default_headless_gl

    default_headless_gl()  # before any command imports mujoco: offscreen video without a display
    args = build_parser().parse_args(argv)
    try:
        return args.handler(args)
    except (UsageError, ValueError, FileNotFoundError) as err:
        # Bad input (ConfigError, DatasetError and VocabError are ValueErrors).
        if os.environ.get("LOVON_DEBUG"):
            raise
        print(f"lovon: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
