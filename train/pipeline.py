"""The whole training in one command: ``lovon train --preset P --robot R --out RUN_DIR``.

Stages, each a directory of RUN_DIR, each skipped when its output exists and
resumed when it was cut (every stage checkpoints as it goes):

    data/        the synthetic instruction dataset          (lovon data generate)
    language/    L2MM + IOE pretraining                     (lovon train language)
    locomotion/  the robot's walking policy: trained with PPO, or the policy shipped
                 in robots/R/policy copied in (``locomotion_source``)
    navigation/  the L2MM fine-tuned in closed loop          (lovon train navigation)
    eval/        held-out scenes, every scenario             (lovon eval navigation)
    bundle/      the export for the robot runtime            (lovon export)

The end is a summary table (``RUN_DIR/summary.md`` and ``summary.json``) with the
report's path.

With several processes (``train/distributed.py``) the PPO stages (locomotion when
trained, navigation) run on every process's devices; the others run on process 0
alone (the language stage on its own devices) while the rest wait, so RUN_DIR must
be on a filesystem every host sees.
"""

from __future__ import annotations

import dataclasses
import json
import shutil
import time
from pathlib import Path

from lovon_jax import config as config_lib
from lovon_jax import robots
from lovon_jax.runtime import bundle as bundle_lib

from . import checkpoint, distributed
from .presets import (
    LanguageConfig,
    LocomotionConfig,
    NavigationConfig,
    language_preset,
    locomotion_preset,
    navigation_preset,
)
from .pretrain import _printer

SCENARIOS = ("static", "multigoal", "moving", "displaced", "pushed")


@dataclasses.dataclass(frozen=True)
class PipelineEvalConfig:
    """The held-out evaluation at the end of the pipeline.

    Attributes:
        episodes: episodes per scenario.
        scenarios: the scenarios evaluated.
        kinematic: evaluate on the kinematic base instead of full physics.
        seed: the held-out scenes' seed.
        video: render one episode per scenario.
        max_episode_s: cut every episode at this many seconds (None: each scenario's
            protocol length; the ``test`` preset cuts at 5 s, a CPU test's budget).
    """

    episodes: int = 100
    scenarios: tuple[str, ...] = SCENARIOS
    kinematic: bool = False
    seed: int = 0
    video: bool = True
    max_episode_s: float | None = None


@dataclasses.dataclass(frozen=True)
class PipelineConfig:
    """Every stage's config (``--set language.optim.epochs=1``, ``eval.episodes=20``, ...).

    Attributes:
        language, locomotion, navigation: the stages' configs.
        locomotion_source: ``train`` (PPO on MJX) or ``shipped`` (robots/R/policy).
        eval: the held-out evaluation.
        bundle_weights: how the bundle stores the L2MM and the IOE (``lovon export
            --weights``): float16 for the base-size models of the gpu and paper presets,
            to keep their bundle a few MB.
    """

    language: LanguageConfig = LanguageConfig()
    locomotion: LocomotionConfig = LocomotionConfig()
    navigation: NavigationConfig = NavigationConfig()
    locomotion_source: str = "train"
    eval: PipelineEvalConfig = PipelineEvalConfig()
    bundle_weights: str = "float32"

    def __post_init__(self):
        if self.locomotion_source not in ("train", "shipped"):
            raise config_lib.ConfigError(
                f"locomotion_source must be 'train' or 'shipped', got {self.locomotion_source!r}"
            )
        if self.bundle_weights not in bundle_lib.WEIGHTS:
            raise config_lib.ConfigError(f"bundle_weights must be one of {bundle_lib.WEIGHTS}, "
                                         f"got {self.bundle_weights!r}")  # fmt: skip
        unknown = set(self.eval.scenarios) - set(SCENARIOS)
        if unknown:
            raise config_lib.ConfigError(f"eval.scenarios: unknown {sorted(unknown)}; use {SCENARIOS}")
        if self.eval.max_episode_s is not None and self.eval.max_episode_s <= 0:
            raise config_lib.ConfigError(f"eval.max_episode_s must be positive or none (the protocol's "
                                         f"length), got {self.eval.max_episode_s}")  # fmt: skip


_EVAL = {
    "test": PipelineEvalConfig(episodes=2, scenarios=("static", "moving"), video=False, max_episode_s=5.0),
    "cpu": PipelineEvalConfig(episodes=20),
    "gpu": PipelineEvalConfig(episodes=100),
    "paper": PipelineEvalConfig(episodes=100),
}


def pipeline_preset(name: str, robot: str) -> PipelineConfig:
    """The stages' presets of one name; the cpu preset uses the shipped walking policy."""
    return PipelineConfig(
        language=language_preset(name),
        locomotion=locomotion_preset(name, robot),
        navigation=navigation_preset(name),
        locomotion_source="shipped" if name == "cpu" else "train",
        eval=_EVAL[name],
        bundle_weights="float16" if name in ("gpu", "paper") else "float32",
    )


def _done(path: Path) -> bool:
    """The stage wrote its summary and was not cut by a time limit."""
    path = path / "summary.json"
    return path.exists() and json.loads(path.read_text()).get("finished", True) is not False


def _locomotion_stage(config: PipelineConfig, robot: str, out: Path, log, max_seconds: float | None) -> dict:
    from lovon_jax.runtime.locomotion_policy import load_policy

    from .locomotion import train_locomotion

    if config.locomotion_source == "train":
        return train_locomotion(config.locomotion, robot, out, max_seconds=max_seconds)
    shipped = robots.robot_dir(robot) / "policy"
    policy = load_policy(shipped)  # checks the files' checksum and version
    out.mkdir(parents=True, exist_ok=True)
    shutil.copytree(shipped, out / "policy", dirs_exist_ok=True)
    record = {"stage": "locomotion", "robot": robot, "source": str(shipped),
              "config": config_lib.to_dict(config.locomotion)}  # fmt: skip
    (out / "config.json").write_text(json.dumps(record, indent=2, sort_keys=True))
    summary = {"stage": "locomotion", "robot": robot, "source": "shipped",
               "hidden_sizes": policy.meta["hidden_sizes"]}  # fmt: skip
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    log(f"locomotion: the shipped {robot} policy ({shipped})")
    return summary


def _eval_stage(config: PipelineEvalConfig, robot: str, run_dir: Path, out: Path, seconds_left) -> None:
    """Evaluates the scenarios not done yet, until ``seconds_left()`` runs out (then
    ``summary.json`` is not written and the next run goes on from the next scenario)."""
    from lovon_jax.eval.navigation import NavEvalConfig, evaluate_navigation

    results = {}
    for scenario in config.scenarios:
        target = out / scenario
        if not (target / "results.json").exists():
            left = seconds_left()
            if left is not None and left <= 0:
                return
            evaluate_navigation(str(run_dir / "navigation"), robot, "heldout", scenario,
                                config.episodes, config.kinematic, config.seed, target,
                                run_dir / "locomotion" / "policy",
                                NavEvalConfig(video=config.video, max_episode_s=config.max_episode_s))  # fmt: skip
        results[scenario] = json.loads((target / "results.json").read_text())
    (out / "summary.json").write_text(json.dumps({"stage": "eval", "scenarios": results}, indent=2))


def summary_table(stages: dict, eval_summary: dict, run_dir: Path) -> str:
    lines = ["| stage | seconds | result |", "| --- | ---: | --- |"]
    for name, (seconds, note) in stages.items():
        lines.append(f"| {name} | {seconds:.0f} | {note} |")
    lines += ["", "| scenario (held-out) | episodes | episode (s) | success | 95 % CI | SPL | time to reach (s) |",
              "| --- | ---: | ---: | ---: | --- | ---: | ---: |"]  # fmt: skip
    for scenario, r in eval_summary["scenarios"].items():
        lo, hi = r["success_ci95"]
        reach = r["time_to_reach_s"]
        seconds = r["steps_per_episode"] * r["control_dt"]  # the protocol's, or eval.max_episode_s
        lines.append(f"| {scenario} | {r['episodes']} | {seconds:.0f} | {r['success_rate']:.3f} | [{lo:.3f}, {hi:.3f}] "
                     f"| {r['spl']:.3f} | {'-' if reach is None else f'{reach:.1f}'} |")  # fmt: skip
    lines += ["", f"Reports: {run_dir / 'eval'}/<scenario>/report.md; bundle: {run_dir / 'bundle'}"]
    return "\n".join(lines) + "\n"


def run_pipeline(
    config: PipelineConfig, robot: str, run_dir: str | Path, progress: bool = True, max_seconds: float | None = None
) -> dict:
    """Runs every stage that has not finished; returns the summary (also on disk).

    With ``max_seconds`` the training stages (locomotion when trained, navigation)
    stop at their first checkpoint past the limit and the evaluation between two
    scenarios; the pipeline then returns ``{"finished": False, "cut_at": STAGE}``
    and the same call goes on from there (for commands of a fixed length, such as a
    GPU machine's 10 minutes). The language stage is not cut: it resumes from its
    last checkpoint when killed.
    """
    import jax

    from lovon_jax import dataset
    from lovon_jax.export import export_run
    from lovon_jax.vocab import load_vocabulary

    from .finetune import train_navigation
    from .pretrain import train_language

    robots.load_spec(robot)
    run_dir = Path(run_dir)
    log = _printer(progress)
    alone = distributed.run_on_primary  # process 0 alone (the work itself with one process)
    record = {"stage": "pipeline", "robot": robot, "config": config_lib.to_dict(config)}
    alone(lambda: checkpoint.claim_run_dir(run_dir, record, "robot or config"))
    local_devices = jax.local_devices() if distributed.process_count() > 1 else None
    stages: dict[str, tuple[float, str]] = {}
    deadline = None if max_seconds is None else time.perf_counter() + max_seconds

    def seconds_left() -> float | None:
        return None if deadline is None else deadline - time.perf_counter()

    def stage(name: str, done, work, note, every_process: bool = False) -> bool:
        """Runs one stage unless ``done()``; False when it is still not done after (cut)."""
        started = time.perf_counter()
        if distributed.share_from_primary(bool(done())):
            log(f"[{name}] done before, skipped")
        else:
            log(f"[{name}] running")
            work() if every_process else alone(work)
            if not distributed.share_from_primary(bool(done())):
                log(f"[{name}] cut by the time limit: run the same command again to go on")
                return False
        stages[name] = (time.perf_counter() - started, note())
        return True

    def cut(name: str) -> dict:
        return {"stage": "pipeline", "robot": robot, "finished": False, "cut_at": name}

    data = config.language.data
    data_dir = run_dir / "data"

    def make_data():
        vocab = load_vocabulary(config.language.classes)
        columns = dataset.generate(vocab, data.num_samples, data.seed, "train", data.generator, progress)
        dataset.write_columns(columns, data_dir, vocab, {"seed": data.seed, "split": "train"})

    language_dir = run_dir / "language"
    # the dataset feeds the language stage alone: not remade once that is done (a
    # finished language stage carried to a fresh machine)
    stage("data", lambda: (data_dir / "meta.json").exists() or _done(language_dir), make_data,
          lambda: f"{data.num_samples:,} samples")  # fmt: skip
    stage("language", lambda: _done(language_dir), lambda: train_language(config.language, language_dir, str(data_dir), progress, local_devices),
          lambda: _note(language_dir, lambda s: f"val mission {s['final_val'].get('val/acc/mission', 0):.4f}"))  # fmt: skip
    locomotion_dir = run_dir / "locomotion"
    if not stage("locomotion", lambda: _done(locomotion_dir),
                 lambda: _locomotion_stage(config, robot, locomotion_dir, log, seconds_left()),
                 lambda: _note(locomotion_dir, lambda s: s.get("source", f"{s.get('env_steps', 0):,} env steps")),
                 every_process=config.locomotion_source == "train"):  # fmt: skip
        return cut("locomotion")
    navigation_dir = run_dir / "navigation"
    if not stage("navigation", lambda: _done(navigation_dir),
                 lambda: train_navigation(config.navigation, run_dir, robot, navigation_dir, progress,
                                          max_seconds=seconds_left(), locomotion_policy_dir=locomotion_dir / "policy"),
                 lambda: _note(navigation_dir, lambda s: f"held-out mission drop {s['heldout_drop_points']:.2f} points"),
                 every_process=True):  # fmt: skip
        return cut("navigation")
    eval_dir = run_dir / "eval"
    if not stage("eval", lambda: _done(eval_dir) and _eval_complete(eval_dir, config.eval),
                 lambda: _eval_stage(config.eval, robot, run_dir, eval_dir, seconds_left),
                 lambda: f"{len(config.eval.scenarios)} scenarios x {config.eval.episodes} episodes"):  # fmt: skip
        return cut("eval")
    bundle_dir = run_dir / "bundle"
    stage("export", (bundle_dir / "manifest.json").exists,
          lambda: export_run(run_dir, bundle_dir, robot, weights=config.bundle_weights),
          lambda: str(bundle_dir))  # fmt: skip

    def write_summary() -> dict:
        eval_summary = json.loads((eval_dir / "summary.json").read_text())
        table = summary_table(stages, eval_summary, run_dir)
        (run_dir / "summary.md").write_text(table)
        summary = {"stage": "pipeline", "robot": robot, "finished": True, "stages": {k: {"seconds": round(v[0], 1), "result": v[1]}
                   for k, v in stages.items()}, "eval": {s: {k: r[k] for k in ("success_rate", "success_ci95", "spl")}
                   for s, r in eval_summary["scenarios"].items()}, "report": str(eval_dir)}  # fmt: skip
        (run_dir / "summary.json").write_text(json.dumps(summary, indent=2))
        print(table)
        return summary

    return distributed.share_from_primary(alone(write_summary))


def _eval_complete(eval_dir: Path, config: PipelineEvalConfig) -> bool:
    return all((eval_dir / s / "results.json").exists() for s in config.scenarios)


def _note(directory: Path, describe) -> str:
    path = directory / "summary.json"
    if not path.exists():
        return "not finished"
    try:
        return describe(json.loads(path.read_text()))
    except (KeyError, TypeError, ValueError):
        return "finished"
