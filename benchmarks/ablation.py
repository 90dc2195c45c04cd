"""The fine-tuning ablation (issue 5): pretrained only, imitation only, reinforcement
only and hybrid, over seeds, on held-out scenes of every scenario.

    python benchmarks/ablation.py --language DIR --out DIR [--seeds 0 1 2] [--episodes 100]
                                  [--preset cpu] [--scenarios ...] [--set field=value ...]

For each seed, three arms are fine-tuned from the SAME pretrained language run with
the navigation preset (``train.finetune.train_navigation``), differing only in the
loss weights (``arm_configs``) and all with ``ppo.seed`` = the seed, so env steps and
updates are equal; the fourth arm, ``pretrained``, is the language run itself. Every
arm x seed is then evaluated on the held-out split of every scenario, kinematic base,
with the eval seed = the seed (every arm of one seed sees the same scenes).

Layout of ``--out``: ``<arm>/seed<N>/finetune/`` (the fine-tuning run),
``<arm>/seed<N>/<scenario>/results.json``, and at the end ``ablation.json``,
``ablation.md``, ``success_rate.png``, ``spl.png``, ``time_to_reach.png``. Work whose
output exists is skipped and a cut fine-tune resumes from its checkpoint, so the
same command resumes a cut run. ``--merge ablation.json`` adds the seeds of an earlier
invocation (same language run, preset, episodes and overrides) whose runs are no longer
on disk, from that file's per-seed figures.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
import time
from pathlib import Path
from typing import Any

# the repo's persistent compile cache (as tests/conftest.py): one arm's fine-tune compiles once for all seeds
os.environ.setdefault("JAX_COMPILATION_CACHE_DIR", str(Path(__file__).resolve().parents[1] / ".jax_cache"))
os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "1")

from lovon_jax.eval.metrics import wilson_interval
from lovon_jax.train.presets import NavigationConfig

ARMS = ("pretrained", "imitation", "reinforcement", "hybrid")
TRAINED_ARMS = ARMS[1:]
SCENARIOS = ("static", "multigoal", "moving", "displaced", "pushed")
ROBOT = "go2"
FIGURES = ("success_rate", "spl", "time_to_reach_s", "tracking_sr")


def arm_configs(base: NavigationConfig, seed: int) -> dict[str, NavigationConfig]:
    """The fine-tuned arms' configs: the same preset, seed and schedule; only the loss
    weights differ (imitation only, reinforcement only, hybrid = the preset)."""
    seeded = dataclasses.replace(base, ppo=dataclasses.replace(base.ppo, seed=seed))
    return {
        "imitation": dataclasses.replace(seeded, reinforcement_weight=0.0, imitation_start=1.0, imitation_end=1.0),
        "reinforcement": dataclasses.replace(seeded, reinforcement_weight=1.0, imitation_start=0.0, imitation_end=0.0),
        "hybrid": seeded,
    }  # fmt: skip


def seed_interval(values: list[float]) -> dict[str, Any]:
    """Mean over seeds, min-max, and the 95 % t-interval of the mean (n - 1 degrees of
    freedom; None for a single seed)."""
    n = len(values)
    mean = sum(values) / n
    out: dict[str, Any] = {"mean": mean, "min": min(values), "max": max(values), "n": n, "t95": None}
    if n > 1:
        from scipy import stats

        sd = math.sqrt(sum((v - mean) ** 2 for v in values) / (n - 1))
        half = float(stats.t.ppf(0.975, n - 1)) * sd / math.sqrt(n)
        out["t95"] = [mean - half, mean + half]
    return out


def _figure(results: dict, name: str) -> float | None:
    if name == "tracking_sr":
        return results.get("tracking", {}).get("success_rate")
    return results.get(name)


def summarize(results: dict[str, dict[int, dict[str, dict]]]) -> dict[str, dict[str, dict]]:
    """Per arm x scenario, from ``results[arm][seed][scenario]`` (results.json dicts):
    each figure's mean over seeds with min-max and t-interval, and for success the
    Wilson interval of the episodes of all seeds pooled."""
    table: dict[str, dict[str, dict]] = {}
    for arm, seeds in results.items():
        scenarios = sorted({s for per_seed in seeds.values() for s in per_seed}, key=_scenario_order)
        table[arm] = {}
        for scenario in scenarios:
            runs = [seeds[seed][scenario] for seed in sorted(seeds) if scenario in seeds[seed]]
            trials = sum(int(r["episodes"]) for r in runs)
            successes = sum(round(r["success_rate"] * r["episodes"]) for r in runs)
            row: dict[str, Any] = {"seeds": len(runs), "episodes": trials, "successes": successes,
                                   "success_wilson95": list(wilson_interval(successes, trials))}  # fmt: skip
            for name in FIGURES:
                values = [v for v in (_figure(r, name) for r in runs) if v is not None]
                if values:
                    row[name] = seed_interval([float(v) for v in values])
            table[arm][scenario] = row
    return table


def paired_differences(results: dict[str, dict[int, dict[str, dict]]], arm: str,
                       reference: str = "pretrained") -> dict[str, dict[str, dict]]:
    """Per scenario, ``arm`` minus ``reference`` on the same seed (the same held-out
    scenes): success, SPL and time to reach, over seeds (mean, min-max, t-interval)."""
    out: dict[str, dict[str, dict]] = {}
    seeds = sorted(set(results.get(arm, {})) & set(results.get(reference, {})))
    for scenario in SCENARIOS:
        pairs = [(results[arm][s][scenario], results[reference][s][scenario]) for s in seeds
                 if scenario in results[arm][s] and scenario in results[reference][s]]  # fmt: skip
        if not pairs:
            continue
        row = {}
        for name in ("success_rate", "spl", "time_to_reach_s"):
            values = [a[name] - b[name] for a, b in pairs if a.get(name) is not None and b.get(name) is not None]
            if values:
                row[name] = seed_interval(values)
        out[scenario] = row
    return out


def _scenario_order(name: str) -> int:
    return SCENARIOS.index(name) if name in SCENARIOS else len(SCENARIOS)


def training_record(run_dir: Path) -> dict[str, Any]:
    """Env steps and SGD updates of a fine-tuning run (from metrics.jsonl and its
    config), and its synthetic held-out accuracy before and after (summary.json)."""
    config = json.loads((run_dir / "config.json").read_text())["config"]["ppo"]
    records = [json.loads(line) for line in (run_dir / "metrics.jsonl").read_text().splitlines() if line.strip()]
    summary = json.loads((run_dir / "summary.json").read_text())
    updates = len(records) * config["iterations_per_call"] * config["num_minibatches"] * config["num_updates_per_batch"]
    return {"env_steps": int(records[-1]["step"]), "updates": updates, "calls": len(records),
            "wall_clock_s": summary.get("wall_clock_s"),
            "heldout_mission": summary["heldout_finetuned"]["heldout/mission"],
            "heldout_search": summary["heldout_finetuned"]["heldout/search"],
            "heldout_mission_pretrained": summary["heldout_pretrained"]["heldout/mission"],
            "heldout_drop_points": summary["heldout_drop_points"]}  # fmt: skip


def summarize_training(records: dict[str, dict[int, dict]]) -> dict[str, dict]:
    """Per arm: env steps and updates per seed, held-out accuracy and drop over seeds."""
    out = {}
    for arm, seeds in records.items():
        rows = [seeds[s] for s in sorted(seeds)]
        out[arm] = {
            "env_steps": [r["env_steps"] for r in rows], "updates": [r["updates"] for r in rows],
            "heldout_mission": seed_interval([r["heldout_mission"] for r in rows]),
            "heldout_drop_points": seed_interval([r["heldout_drop_points"] for r in rows]),
        }  # fmt: skip
    return out


def _fmt(cell: dict | None, digits: int = 3) -> str:
    if cell is None:
        return "-"
    return f"{cell['mean']:.{digits}f} ({cell['min']:.{digits}f}–{cell['max']:.{digits}f})"


def _signed(cell: dict | None, digits: int) -> str:
    if cell is None:
        return "-"
    return f"{cell['mean']:+.{digits}f} ({cell['min']:+.{digits}f} to {cell['max']:+.{digits}f})"


def markdown(table: dict, training: dict, pretrained_mission: float | None, meta: dict,
             differences: dict | None = None) -> str:  # fmt: skip
    """The ablation's tables: figures per scenario and arm, then the training side."""
    lines = [
        f"# Ablation ({meta['preset']} preset, {meta['robot']}, held-out scenes, kinematic base)", "",
        (f"Seeds {meta['seeds']}, {meta['episodes']} episodes per seed and scenario. Success: mean over seeds "
         "[Wilson 95 % interval of all seeds' episodes pooled] (min–max over seeds); SPL, time to reach "
         "(s, mean over seeds of the mean over successful episodes) and Gym-Unreal SR (moving): mean over "
         "seeds (min–max over seeds). The t-intervals over seeds are in ablation.json."), "",
        "| scenario | arm | success [Wilson 95 %] (seeds min–max) | SPL | time to reach (s) | Gym-Unreal SR |",
        "| --- | --- | --- | --- | --- | --- |",
    ]  # fmt: skip
    for scenario in SCENARIOS:
        for arm in ARMS:
            row = table.get(arm, {}).get(scenario)
            if row is None:
                continue
            lo, hi = row["success_wilson95"]
            sr = row.get("success_rate")
            success = f"{sr['mean']:.3f} [{lo:.3f}, {hi:.3f}] ({sr['min']:.2f}–{sr['max']:.2f})"
            tracking = _fmt(row.get("tracking_sr"), 2) if scenario == "moving" else ""
            lines.append(f"| {scenario} | {arm} | {success} | {_fmt(row.get('spl'))} "
                         f"| {_fmt(row.get('time_to_reach_s'), 1)} | {tracking} |")  # fmt: skip
    lines += ["", ("| arm | env steps per seed | SGD updates per seed | synthetic held-out mission acc "
                   "(min–max) | drop vs pretrained, points (min–max) |"), "| --- | --- | --- | --- | --- |"]  # fmt: skip
    if pretrained_mission is not None:
        lines.append(f"| pretrained | 0 | 0 | {pretrained_mission:.4f} | 0 |")
    for arm in TRAINED_ARMS:
        if arm in training:
            t = training[arm]
            lines.append(f"| {arm} | {', '.join(f'{v:,}' for v in t['env_steps'])} "
                         f"| {', '.join(str(v) for v in t['updates'])} | {_fmt(t['heldout_mission'], 4)} "
                         f"| {_fmt(t['heldout_drop_points'], 2)} |")  # fmt: skip
    if differences:
        lines += ["", ("Paired with pretrained on the same seed's scenes: arm minus pretrained, mean over seeds "
                  "(min to max over seeds)."), "",
                  "| scenario | arm | success | SPL | time to reach (s) |", "| --- | --- | --- | --- | --- |"]  # fmt: skip
        for scenario in SCENARIOS:
            for arm, per_scenario in differences.items():
                d = per_scenario.get(scenario)
                if d is not None:
                    lines.append(f"| {scenario} | {arm} | {_signed(d.get('success_rate'), 3)} "
                                 f"| {_signed(d.get('spl'), 3)} | {_signed(d.get('time_to_reach_s'), 1)} |")  # fmt: skip
    return "\n".join(lines) + "\n"


def plot(table: dict, out: Path) -> list[str]:
    """Grouped bars per scenario and arm: success (Wilson pooled error bars), SPL and
    time to reach (min–max over seeds); returns the files written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    arms = [a for a in ARMS if a in table]
    for name, label in (("success_rate", "success rate"), ("spl", "SPL"), ("time_to_reach_s", "time to reach (s)")):
        fig, ax = plt.subplots(figsize=(9, 4.2))
        width = 0.8 / max(1, len(arms))
        for i, arm in enumerate(arms):
            xs, ys, low, high = [], [], [], []
            for j, scenario in enumerate(SCENARIOS):
                cell = table[arm].get(scenario, {}).get(name)
                if cell is None:
                    continue
                lo, hi = table[arm][scenario]["success_wilson95"] if name == "success_rate" else (cell["min"], cell["max"])
                xs.append(j + (i - (len(arms) - 1) / 2) * width)
                ys.append(cell["mean"])
                # equal seeds: the mean can round a hair past min or max, and matplotlib refuses a negative bar
                low.append(max(0.0, cell["mean"] - lo))
                high.append(max(0.0, hi - cell["mean"]))
            ax.bar(xs, ys, width, yerr=[low, high], capsize=3, label=arm)
        ax.set_xticks(range(len(SCENARIOS)), SCENARIOS)
        ax.set_ylabel(label)
        bars = "Wilson 95 %, seeds pooled" if name == "success_rate" else "min–max over seeds"
        ax.set_title(f"{label} per scenario and arm (error bars: {bars})")
        if name != "time_to_reach_s":
            ax.set_ylim(0, 1.05)
        ax.legend(fontsize=8, ncol=len(arms), loc="upper center", bbox_to_anchor=(0.5, -0.1), frameon=False)
        fig.tight_layout()
        path = out / f"{name.removesuffix('_s')}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path.name)
    return written


def _log(message: str) -> None:
    print(f"[{time.strftime('%H:%M:%S')}] {message}", flush=True)


def run(args: argparse.Namespace) -> dict:
    """Fine-tunes and evaluates whatever is missing, then writes the summary."""
    from lovon_jax.eval.navigation import NavEvalConfig, evaluate_navigation
    from lovon_jax.train.finetune import train_navigation
    from lovon_jax.train.presets import navigation_preset

    from lovon_jax.config import apply_overrides

    out, language = Path(args.out), Path(args.language)
    out.mkdir(parents=True, exist_ok=True)
    base = apply_overrides(navigation_preset(args.preset), ["nav.kinematic=true", *args.set])
    started = time.perf_counter()
    results: dict[str, dict[int, dict[str, dict]]] = {arm: {} for arm in ARMS}
    training: dict[str, dict[int, dict]] = {arm: {} for arm in TRAINED_ARMS}
    for seed in args.seeds:
        policies = {"pretrained": language}
        for arm, config in arm_configs(base, seed).items():
            run_dir = out / arm / f"seed{seed}" / "finetune"
            policies[arm] = run_dir
            summary_file = run_dir / "summary.json"
            if not (summary_file.exists() and json.loads(summary_file.read_text()).get("finished")):
                _log(f"fine-tuning {arm} seed {seed} -> {run_dir}")
                t0 = time.perf_counter()
                train_navigation(config, language, ROBOT, run_dir)
                _log(f"fine-tuned {arm} seed {seed} in {time.perf_counter() - t0:.0f} s")
            training[arm][seed] = training_record(run_dir)
        for arm in ARMS:
            results[arm][seed] = {}
            for scenario in args.scenarios:
                target = out / arm / f"seed{seed}" / scenario
                if not (target / "results.json").exists():
                    t0 = time.perf_counter()
                    r = evaluate_navigation(str(policies[arm]), ROBOT, "heldout", scenario, args.episodes, True,
                                            seed, target, None, NavEvalConfig(video=False))  # fmt: skip
                    _log(f"eval {arm} seed {seed} {scenario}: success {r['success_rate']:.2f}, "
                         f"SPL {r['spl']:.2f} ({time.perf_counter() - t0:.0f} s)")  # fmt: skip
                results[arm][seed][scenario] = json.loads((target / "results.json").read_text())
    meta = vars(args)
    for path in args.merge:
        merge_seeds(results, training, json.loads(Path(path).read_text()), meta, path)
    meta = {**meta, "seeds": sorted(results["pretrained"])}
    return write_summary(out, results, training, meta, time.perf_counter() - started)


MERGE_KEYS = ("language", "preset", "episodes", "set")


def merge_seeds(results: dict, training: dict, earlier: dict, meta: dict, source: str) -> None:
    """Adds an earlier ablation.json's seeds that this invocation did not run (in place).

    Raises:
        ValueError: the earlier run differs in language run, preset, episodes or
            overrides, so its seeds are not the same experiment.
    """
    theirs = earlier["meta"]
    for key in MERGE_KEYS:
        if str(theirs.get(key)) != str(meta.get(key)):
            raise ValueError(f"--merge {source}: its {key} is {theirs.get(key)!r}, this run's {meta.get(key)!r}; "
                             "only the same experiment's seeds can be merged")  # fmt: skip
    for arm, seeds in earlier["per_seed"].items():
        for seed, per in seeds.items():
            if int(seed) not in results.setdefault(arm, {}):
                results[arm][int(seed)] = per
    for arm, seeds in earlier.get("training_per_seed", {}).items():
        for seed, record in seeds.items():
            training.setdefault(arm, {}).setdefault(int(seed), record)


def write_summary(out: Path, results: dict, training: dict, meta: dict, wall_s: float) -> dict:
    """ablation.json, ablation.md and the plots from the collected results."""
    table = summarize(results)
    train_table = summarize_training({a: s for a, s in training.items() if s})
    pretrained_mission = next((r["heldout_mission_pretrained"] for s in training.values() for r in s.values()), None)
    meta = {**{k: (str(v) if isinstance(v, Path) else v) for k, v in meta.items()}, "robot": ROBOT}
    record = {"meta": meta, "wall_s_this_invocation": round(wall_s, 1), "figures": table, "training": train_table,
              "training_per_seed": {a: {str(k): v for k, v in s.items()} for a, s in training.items()},
              "pretrained_heldout_mission": pretrained_mission}  # fmt: skip
    keep = ("episodes", "success_rate", "success_ci95", "spl", "time_to_reach_s", "tracking", "n_searches",
            "search_time_s", "collisions_per_episode", "false_successes")  # fmt: skip
    record["per_seed"] = {arm: {str(seed): {scenario: {k: r[k] for k in keep if k in r} for scenario, r in per.items()}
                                for seed, per in seeds.items()} for arm, seeds in results.items()}  # fmt: skip
    differences = {arm: paired_differences(results, arm) for arm in TRAINED_ARMS if results.get(arm)}
    record["vs_pretrained"] = differences
    record["plots"] = plot(table, out)
    (out / "ablation.json").write_text(json.dumps(record, indent=1) + "\n")
    (out / "ablation.md").write_text(markdown(table, train_table, pretrained_mission, meta, differences))
    _log(f"wrote {out / 'ablation.md'} and {out / 'ablation.json'}")
    return record


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--language", required=True, help="the pretrained language run every arm starts from")
    parser.add_argument("--out", required=True)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--episodes", type=int, default=100, help="episodes per seed and scenario")
    parser.add_argument("--preset", default="cpu", help="the navigation preset (nav.kinematic is set true)")
    parser.add_argument("--scenarios", nargs="+", default=list(SCENARIOS), choices=SCENARIOS)
    parser.add_argument("--set", action="append", default=[], help="override of the navigation config")
    parser.add_argument("--merge", action="append", default=[], metavar="ABLATION_JSON",
                        help="add the seeds of an earlier invocation of the same experiment")
    args = parser.parse_args(argv)
    record = run(args)
    print((Path(args.out) / "ablation.md").read_text())
    print(f"wall time of this invocation: {record['wall_s_this_invocation']:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
