"""Evaluation of a pretrained language stage on held-out phrasing.

The test set is generated fresh from the held-out templates (never trained on)
with the preset's held-out seed. Reported: mission- and search-state accuracy,
motion MSE per component, IOE accuracy, and the paper's speed-tracking figures
(its Table 2): 1000 running-state inputs at 0.40 m/s with varied detections,
σ_v = std of the predicted vx, ε_v = mean |vx − 0.40|; and the mission-state accuracy
on boxes at each class's success thresholds (within 0.1 of them, a tenth filling the
image), overall and for the worst classes: the held-out set's uniform boxes hardly
test a narrow threshold such as the person's h >= 0.95. Float32 throughout.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from lovon_jax import dataset, rules
from lovon_jax.models.language import make_predict, predict_arrays
from lovon_jax.runtime.bundle import is_bundle
from lovon_jax.samples import TokenizedSamples, from_columns
from lovon_jax.train.pretrain import LanguageRun, load_language_run

TRACKING_SPEED_C = 40  # 0.40 m/s, the paper's Table 2
TRACKING_SAMPLES = 1000
BOUNDARY_SAMPLES = 10_000
WORST_CLASSES = 5


def heldout_samples(run: LanguageRun, teacher: str | None = None) -> TokenizedSamples:
    """The synthetic held-out set, labelled by the run's teacher (or ``teacher``)."""
    data = run.config.data
    options = dataclasses.replace(data.generator, teacher=teacher or data.generator.teacher)
    columns = dataset.generate(run.vocab, data.heldout_samples, data.heldout_seed, "heldout", options)
    return from_columns(columns, run.vocab, run.tokenizer)


def boundary_samples(run: LanguageRun, seed: int) -> TokenizedSamples:
    """Held-out phrasing with every box near its class's thresholds (raw draws)."""
    options = dataclasses.replace(run.config.data.generator, boundary_prob=1.0,
                                  full_extent_prob=0.1, balance=False)  # fmt: skip
    columns = dataset.generate(run.vocab, BOUNDARY_SAMPLES, seed, "heldout", options)
    return from_columns(columns, run.vocab, run.tokenizer)


def boundary_metrics(outputs: dict, samples: TokenizedSamples, vocab) -> dict:
    """Mission-state accuracy on boundary boxes: overall, on success labels, by class."""
    ok = outputs["mission_probs"].argmax(-1) == samples.mission_out
    success = samples.mission_out == rules.SUCCESS
    by_class = sorted(
        (float(ok[samples.target_class == c].mean()), int((samples.target_class == c).sum()), cls.name)
        for c, cls in enumerate(vocab.classes) if (samples.target_class == c).any()
    )  # fmt: skip
    return {
        "samples": len(samples),
        "mission_state_accuracy": float(ok.mean()),
        "success_recall": float(ok[success].mean()),
        "worst_classes": [{"class": name, "samples": n, "mission_state_accuracy": acc}
                          for acc, n, name in by_class[:WORST_CLASSES]],
    }  # fmt: skip


def tracking_samples(run: LanguageRun, seed: int) -> TokenizedSamples:
    """Running-state inputs at 0.40 m/s, same instruction, varied detections."""
    rng = np.random.default_rng(seed)
    pool = np.array(run.vocab.template_ids("heldout"))
    raw = dataset.draw_candidates(rng, TRACKING_SAMPLES, pool, dataset.VocabArrays(run.vocab),
                                  run.config.data.generator)  # fmt: skip
    speed = np.full(TRACKING_SAMPLES, TRACKING_SPEED_C, np.int16)
    columns = dataclasses.replace(
        raw, template_0=raw.template_1, phrase_0=raw.phrase_1, speed_0=speed, speed_1=speed,
        mission_in=np.full(TRACKING_SAMPLES, rules.RUNNING, np.int8),
    )  # fmt: skip
    return from_columns(columns, run.vocab, run.tokenizer)


def language_metrics(outputs: dict, samples: TokenizedSamples) -> dict:
    squared = (outputs["motion"] - samples.motion) ** 2
    return {
        "samples": len(samples),
        "mission_state_accuracy": float(np.mean(outputs["mission_probs"].argmax(-1) == samples.mission_out)),
        "search_state_accuracy": float(np.mean(outputs["search_probs"].argmax(-1) == samples.search_out)),
        "ioe_accuracy": float(np.mean(outputs["class_probs"].argmax(-1) == samples.target_class)),
        "motion_mse": float(squared.mean()),
        "motion_mse_vx": float(squared[:, 0].mean()),
        "motion_mse_vy": float(squared[:, 1].mean()),
        "motion_mse_wz": float(squared[:, 2].mean()),
    }  # fmt: skip


def deciding_rules(samples: TokenizedSamples, vocab) -> np.ndarray:
    """[N] the index (into rules.RULE_NAMES) of the rule that labels each sample."""
    arrays = dataset.VocabArrays(vocab)
    return rules.apply_rules(
        same=samples.same, target_detected=samples.detected_class == samples.target_class,
        conf_c=samples.conf, cx_c=samples.cx, w_c=samples.w, h_c=samples.h,
        w_threshold_c=arrays.w_threshold_c[samples.target_class],
        h_threshold_c=arrays.h_threshold_c[samples.target_class],
        speed_c=np.zeros(len(samples), np.int32), mission_in=samples.mission_in,
        search_in=samples.search_in,
    ).rule  # fmt: skip


def accuracy_by_rule(outputs: dict, samples: TokenizedSamples, vocab) -> list[dict]:
    """State accuracies split by the rule that labels the sample (where it errs)."""
    rule = deciding_rules(samples, vocab)
    mission_ok = outputs["mission_probs"].argmax(-1) == samples.mission_out
    search_ok = outputs["search_probs"].argmax(-1) == samples.search_out
    return [
        {"rule": name, "samples": int((rule == i).sum()),
         "mission_state_accuracy": float(mission_ok[rule == i].mean()),
         "search_state_accuracy": float(search_ok[rule == i].mean())}
        for i, name in enumerate(rules.RULE_NAMES) if (rule == i).any()
    ]  # fmt: skip


def tracking_metrics(outputs: dict) -> dict:
    vx = outputs["motion"][:, 0].astype(np.float64)
    target = TRACKING_SPEED_C / 100
    return {
        "speed_mps": target,
        "samples": int(len(vx)),
        "sigma_v": float(vx.std()),
        "epsilon_v": float(np.abs(vx - target).mean()),
    }


def markdown_report(results: dict) -> str:
    h, t, b = results["heldout"], results["tracking"], results["boundary"]
    rows = [
        ("mission-state accuracy", f"{h['mission_state_accuracy']:.4%}"),
        ("search-state accuracy", f"{h['search_state_accuracy']:.4%}"),
        ("IOE accuracy", f"{h['ioe_accuracy']:.4%}"),
        ("motion MSE (mean of vx, vy, wz)", f"{h['motion_mse']:.3e}"),
        ("motion MSE vx / vy / wz",
         f"{h['motion_mse_vx']:.2e} / {h['motion_mse_vy']:.2e} / {h['motion_mse_wz']:.2e}"),
        (f"σ_v at {t['speed_mps']:.2f} m/s", f"{t['sigma_v']:.2e}"),
        (f"ε_v at {t['speed_mps']:.2f} m/s", f"{t['epsilon_v']:.2e}"),
    ]  # fmt: skip
    lines = [
        f"# Language stage on held-out phrasing: `{results['run']}`",
        "",
        f"{h['samples']} held-out samples (templates never trained on, seed "
        f"{results['heldout_seed']}); speed tracking over {t['samples']} running-state inputs.",
        "",
        "| metric | value |",
        "| --- | --- |",
        *[f"| {name} | {value} |" for name, value in rows],
        "",
        *([f"On the rules' labels ({results['heldout_rules']['samples']} samples drawn alike; this run's "
           f"teacher departs from them): mission state {results['heldout_rules']['mission_state_accuracy']:.4%}, "
           f"search state {results['heldout_rules']['search_state_accuracy']:.4%}.", ""]
          if "heldout_rules" in results else []),
        "State accuracy by the rule that labels the sample:",
        "",
        "| rule | samples | mission state | search state |",
        "| --- | --- | --- | --- |",
        *[f"| {r['rule']} | {r['samples']} | {r['mission_state_accuracy']:.2%} | "
          f"{r['search_state_accuracy']:.2%} |" for r in results["by_rule"]],
        "",
        (f"Mission state on {b['samples']} boxes at the class thresholds (held-out phrasing): "
         f"{b['mission_state_accuracy']:.2%}, success recall {b['success_recall']:.2%}; "
         "worst classes:"),
        "",
        "| class | samples | mission state |",
        "| --- | --- | --- |",
        *[f"| {w['class']} | {w['samples']} | {w['mission_state_accuracy']:.2%} |"
          for w in b["worst_classes"]],
    ]  # fmt: skip
    return "\n".join(lines) + "\n"


def evaluate_language(run_path: str | Path, out: str | Path | None = None,
                      batch_size: int = 4096) -> dict:  # fmt: skip
    """Evaluates a language run; writes ``language_eval.json`` and ``.md``.

    Args:
        run_path: a language stage directory, a pipeline RUN_DIR or a bundle.
        out: where to write (default: the stage's ``report/``; a bundle needs one).
        batch_size: inference batch.
    """
    run = load_language_run(run_path)
    if out is None and is_bundle(run.path):
        raise ValueError(f"{run.path} is a bundle, which an evaluation does not write into: pass --out DIR")
    predict = make_predict(run.models)
    heldout = heldout_samples(run)
    tracking = tracking_samples(run, run.config.data.heldout_seed + 1)
    boundary = boundary_samples(run, run.config.data.heldout_seed + 2)
    outputs = predict_arrays(predict, run.params, heldout.arrays(), batch_size)
    boundary_outputs = predict_arrays(predict, run.params, boundary.arrays(), batch_size)
    results = {
        "run": str(run.path),
        "heldout_seed": run.config.data.heldout_seed,
        "heldout": language_metrics(outputs, heldout),
        "by_rule": accuracy_by_rule(outputs, heldout, run.vocab),
        "tracking": tracking_metrics(predict_arrays(predict, run.params, tracking.arrays(), batch_size)),
        "boundary": boundary_metrics(boundary_outputs, boundary, run.vocab),
    }  # fmt: skip
    if run.config.data.generator.teacher != "rules":  # the paper's measure too: the rules' labels
        rules_heldout = heldout_samples(run, "rules")
        results["heldout_rules"] = language_metrics(
            predict_arrays(predict, run.params, rules_heldout.arrays(), batch_size), rules_heldout)
    out = Path(out) if out is not None else run.path / "report"
    out.mkdir(parents=True, exist_ok=True)
    (out / "language_eval.json").write_text(json.dumps(results, indent=2))
    (out / "language_eval.md").write_text(markdown_report(results))
    return results
