"""benchmarks/ablation.py: the arms differ only in their loss weights and seed, and the
summary's means and intervals are right on hand-made results."""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import pytest
from lovon_jax.train.presets import navigation_preset

from lovon_jax import config as config_lib

_PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "ablation.py"
_SPEC = importlib.util.spec_from_file_location("ablation", _PATH)
ablation = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(ablation)


def _flat(tree: dict, prefix: str = "") -> dict:
    out = {}
    for key, value in tree.items():
        if isinstance(value, dict):
            out.update(_flat(value, f"{prefix}{key}."))
        else:
            out[prefix + key] = value
    return out


def _differences(a, b) -> set[str]:
    fa, fb = _flat(config_lib.to_dict(a)), _flat(config_lib.to_dict(b))
    assert fa.keys() == fb.keys()
    return {k for k in fa if fa[k] != fb[k]}


def test_arms_differ_only_in_loss_weights_and_seed() -> None:
    base = navigation_preset("cpu")
    arms = ablation.arm_configs(base, seed=2)
    assert set(arms) == set(ablation.TRAINED_ARMS)
    assert _differences(arms["hybrid"], base) == {"ppo.seed"}
    assert arms["hybrid"].ppo.seed == 2
    assert _differences(arms["imitation"], arms["hybrid"]) == {"reinforcement_weight", "imitation_end"}
    assert (arms["imitation"].reinforcement_weight, arms["imitation"].imitation_start,
            arms["imitation"].imitation_end) == (0.0, 1.0, 1.0)  # fmt: skip
    assert _differences(arms["reinforcement"], arms["hybrid"]) == {"imitation_start", "imitation_end"}
    assert (arms["reinforcement"].reinforcement_weight, arms["reinforcement"].imitation_start,
            arms["reinforcement"].imitation_end) == (1.0, 0.0, 0.0)  # fmt: skip
    for config in arms.values():  # same schedule, hence the same env steps and updates
        assert config.ppo.steps_per_call == base.ppo.steps_per_call
        assert config.ppo.num_calls == base.ppo.num_calls


def _result(scenario: str, success: float, spl: float, reach: float | None, sr: float | None = None) -> dict:
    r = {"scenario": scenario, "episodes": 10, "success_rate": success, "spl": spl, "time_to_reach_s": reach}
    if sr is not None:
        r["tracking"] = {"success_rate": sr, "episode_length": 400.0}
    return r


def test_summary_means_and_intervals() -> None:
    results = {
        "hybrid": {0: {"static": _result("static", 0.8, 0.6, 10.0), "moving": _result("moving", 0.5, 0.2, 20.0, 0.3)},
                   1: {"static": _result("static", 0.9, 0.7, 12.0), "moving": _result("moving", 0.0, 0.0, None, 0.1)},
                   2: {"static": _result("static", 1.0, 0.8, 14.0), "moving": _result("moving", 0.4, 0.1, 16.0, 0.2)}},
    }  # fmt: skip
    table = ablation.summarize(results)["hybrid"]
    static = table["static"]
    assert (static["seeds"], static["episodes"], static["successes"]) == (3, 30, 27)
    assert static["success_rate"]["mean"] == pytest.approx(0.9)
    assert (static["success_rate"]["min"], static["success_rate"]["max"]) == (0.8, 1.0)
    # t-interval: sd 0.1, t(0.975, 2) = 4.302653, half = 4.302653 * 0.1 / sqrt(3)
    half = 4.302652729911275 * 0.1 / math.sqrt(3)
    assert static["success_rate"]["t95"] == pytest.approx([0.9 - half, 0.9 + half])
    # Wilson of 27 / 30 pooled
    p, n, z = 0.9, 30, 1.959963984540054
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    w = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    assert static["success_wilson95"] == pytest.approx([centre - w, centre + w])
    assert static["spl"]["mean"] == pytest.approx(0.7)
    assert static["time_to_reach_s"]["mean"] == pytest.approx(12.0)
    assert "tracking_sr" not in static
    moving = table["moving"]
    assert moving["successes"] == 9
    assert moving["time_to_reach_s"]["n"] == 2  # the seed without a success has no time
    assert moving["time_to_reach_s"]["mean"] == pytest.approx(18.0)
    assert moving["tracking_sr"]["mean"] == pytest.approx(0.2)
    reference = {seed: {k: {**r, "success_rate": r["success_rate"] - 0.1, "spl": 0.5}
                        for k, r in per_seed.items()} for seed, per_seed in results["hybrid"].items()}  # fmt: skip
    diff = ablation.paired_differences({**results, "pretrained": reference}, "hybrid")
    assert diff["static"]["success_rate"]["mean"] == pytest.approx(0.1)
    assert diff["static"]["spl"]["mean"] == pytest.approx(0.2)
    assert diff["moving"]["time_to_reach_s"]["n"] == 2 and diff["moving"]["time_to_reach_s"]["mean"] == 0.0
    single = ablation.seed_interval([0.5])
    assert single["t95"] is None and single["mean"] == single["min"] == single["max"] == 0.5


def test_training_record_counts_steps_and_updates(tmp_path: Path) -> None:
    ppo = {"iterations_per_call": 5, "num_minibatches": 4, "num_updates_per_batch": 2}
    (tmp_path / "config.json").write_text(json.dumps({"config": {"ppo": ppo}}))
    lines = [json.dumps({"call": c, "step": 10240 * (c + 1)}) for c in range(10)]
    (tmp_path / "metrics.jsonl").write_text("\n".join(lines) + "\n")
    (tmp_path / "summary.json").write_text(json.dumps({
        "wall_clock_s": 400.0, "heldout_drop_points": 0.2,
        "heldout_pretrained": {"heldout/mission": 0.9975, "heldout/search": 1.0},
        "heldout_finetuned": {"heldout/mission": 0.9955, "heldout/search": 0.998}}))  # fmt: skip
    record = ablation.training_record(tmp_path)
    assert (record["env_steps"], record["updates"], record["calls"]) == (102400, 400, 10)
    assert record["heldout_drop_points"] == 0.2
    markdown = ablation.markdown(ablation.summarize({"hybrid": {0: {"static": _result("static", 0.8, 0.6, 10.0)}}}),
                                 ablation.summarize_training({"hybrid": {0: record}}), 0.9975,
                                 {"preset": "cpu", "robot": "go2", "seeds": [0], "episodes": 10})  # fmt: skip
    assert "| static | hybrid | 0.800 [" in markdown and "| hybrid | 102,400 | 400 |" in markdown


def test_merge_adds_an_earlier_invocations_seeds_of_the_same_experiment() -> None:
    meta = {"language": "runs/lang", "preset": "cpu", "episodes": 10, "set": []}
    earlier = {"meta": {**meta, "seeds": [0]},
               "per_seed": {"pretrained": {"0": {"static": _result("static", 1.0, 0.9, 10.0)}},
                            "hybrid": {"0": {"static": _result("static", 0.8, 0.6, 11.0)}}},
               "training_per_seed": {"hybrid": {"0": {"env_steps": 100}}}}  # fmt: skip
    results = {"pretrained": {1: {"static": _result("static", 0.9, 0.8, 10.0)}},
               "hybrid": {1: {"static": _result("static", 0.7, 0.5, 12.0)}}}  # fmt: skip
    training = {"hybrid": {1: {"env_steps": 100}}}
    ablation.merge_seeds(results, training, earlier, meta, "earlier.json")
    assert sorted(results["hybrid"]) == [0, 1] and sorted(training["hybrid"]) == [0, 1]
    diff = ablation.paired_differences(results, "hybrid")["static"]["success_rate"]
    assert diff["n"] == 2 and diff["mean"] == pytest.approx(-0.2)
    with pytest.raises(ValueError, match="its episodes is 10, this run's 100"):
        ablation.merge_seeds(results, training, earlier, {**meta, "episodes": 100}, "earlier.json")
