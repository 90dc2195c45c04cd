"""The command line: the contract's names, flags and outputs, and clear errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from lovon_jax import cli
from lovon_jax.dataset import JSONL_FIELDS

PRED_FIELDS = ("pred_object", "pred_object_confidence", "pred_motion_vector",
               "pred_mission_state", "pred_search_state")  # fmt: skip


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = cli.main(list(argv))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_data_classes_json(capsys, reference_class_rows) -> None:
    code, out, _ = run(capsys, "data", "classes", "--format", "json")
    classes = json.loads(out)
    assert code == 0 and len(classes) == 80
    assert all(set(c) == {"name", "synonyms", "w_threshold", "h_threshold"} for c in classes)
    by_name = {c["name"]: c for c in classes}
    assert (by_name["person"]["w_threshold"], by_name["person"]["h_threshold"]) == (0.32, 0.95)
    assert [r["class"] for r in reference_class_rows] == [c["name"] for c in classes]


def test_data_classes_from_a_user_file(capsys, tmp_path: Path) -> None:
    path = tmp_path / "classes.json"
    path.write_text(json.dumps([{"name": "door", "synonyms": ["doorway"], "w_threshold": 0.3,
                                 "h_threshold": 0.8}]))  # fmt: skip
    code, out, _ = run(capsys, "data", "classes", "--format", "json", "--classes", str(path))
    assert code == 0 and [c["name"] for c in json.loads(out)] == ["door"]


def test_generate_and_stats(capsys, tmp_path: Path) -> None:
    code, _, _ = run(capsys, "data", "generate", "--num-samples", "2000", "--seed", "3",
                     "--out", str(tmp_path / "d"))  # fmt: skip
    assert code == 0 and (tmp_path / "d" / "meta.json").exists()
    code, out, _ = run(capsys, "data", "stats", str(tmp_path / "d"), "--format", "json")
    stats = json.loads(out)
    assert code == 0 and stats["num_samples"] == 2000
    assert stats["mission_state_out"] == {"success": 0.25, "searching_1": 0.25,
                                          "searching_0": 0.25, "running": 0.25}  # fmt: skip
    assert stats["search_state_in"] == {"had_searching_1": 0.5, "had_searching_0": 0.5}
    code, _, _ = run(capsys, "data", "generate", "--num-samples", "50", "--seed", "3",
                     "--format", "jsonl", "--out", str(tmp_path / "d.jsonl"))  # fmt: skip
    lines = (tmp_path / "d.jsonl").read_text().splitlines()
    assert code == 0 and len(lines) == 50 and tuple(json.loads(lines[0])) == JSONL_FIELDS
    code, _, _ = run(capsys, "data", "generate", "--num-samples", "2000", "--seed", "3", "--out", str(tmp_path / "f"),
                     "--set", "teacher=follow", "--set", "followed_prob=0.5")  # fmt: skip
    meta = json.loads((tmp_path / "f" / "meta.json").read_text())
    assert code == 0 and meta["options"]["teacher"] == "follow" and meta["options"]["followed_classes"] == ["person"]
    code, out, _ = run(capsys, "data", "stats", str(tmp_path / "d.jsonl"))
    assert code == 0 and "same_instruction" in out


@pytest.mark.parametrize(
    "argv, message",
    [
        (("train", "language", "--preset", "huge", "--out", "x"), "unknown preset 'huge'"),
        (("train", "language", "--preset", "test", "--out", "x", "--set", "optim.nope=1"),
         "has no field 'nope'"),
        (("train", "language", "--preset", "test", "--out", "x", "--set", "optim.epochs=two"),
         "expected int"),
        (("data", "classes", "--classes", "/nonexistent.json"), "file not found"),
        (("data", "generate", "--num-samples", "0", "--seed", "1", "--out", "x"), "positive"),
        (("data", "stats", "/nonexistent"), "no such file"),
        (("data", "generate", "--num-samples", "10", "--seed", "1", "--out", "x", "--set", "teacher=oracle"),
         "unknown teacher 'oracle'"),
        (("data", "generate", "--num-samples", "10", "--seed", "1", "--out", "x", "--set", "teacher=follow",
          "--set", "followed_classes=unicorn"), "'unicorn' not among the vocabulary's classes"),
    ],
)
def test_bad_input_is_a_clear_error(capsys, argv, message) -> None:
    code, _, err = run(capsys, *argv)
    assert code == 2 and message in err and "Traceback" not in err


def test_eval_language_writes_json_and_markdown(capsys, language_run: Path, tmp_path: Path) -> None:
    code, out, _ = run(capsys, "eval", "language", str(language_run), "--out", str(tmp_path))
    results = json.loads((tmp_path / "language_eval.json").read_text())
    assert code == 0 and "mission-state accuracy" in out
    assert set(results["heldout"]) >= {"mission_state_accuracy", "search_state_accuracy",
                                       "ioe_accuracy", "motion_mse_vx", "motion_mse_vy",
                                       "motion_mse_wz"}  # fmt: skip
    assert results["tracking"]["samples"] == 1000 and results["tracking"]["sigma_v"] >= 0
    assert sum(r["samples"] for r in results["by_rule"]) == results["heldout"]["samples"]
    boundary = results["boundary"]
    worst = [w["mission_state_accuracy"] for w in boundary["worst_classes"]]
    assert boundary["samples"] == 10_000 and len(worst) == 5 and worst == sorted(worst)
    assert worst[0] <= boundary["mission_state_accuracy"] <= 1.0
    report = (tmp_path / "language_eval.md").read_text()
    assert report.startswith("# Language stage")
    # the test preset's teacher is the follow teacher for a person: the rules' labels are scored too
    rules_heldout = results["heldout_rules"]
    assert rules_heldout["samples"] == results["heldout"]["samples"] and "On the rules' labels" in report
    assert 0.0 <= rules_heldout["mission_state_accuracy"] <= 1.0


def test_predict_instruction(capsys, language_run: Path) -> None:
    code, out, _ = run(capsys, "predict", str(language_run), "--instruction",
                       "go to the chair at 0.5 m/s")  # fmt: skip
    answer = json.loads(out)
    assert code == 0 and set(answer) == {"object", "confidence"}
    assert 0.0 <= answer["confidence"] <= 1.0


def test_predict_batch_keeps_records_and_adds_predictions(capsys, language_run: Path,
                                                          tmp_path: Path) -> None:  # fmt: skip
    records = tmp_path / "in.jsonl"
    assert run(capsys, "data", "generate", "--num-samples", "20", "--seed", "5", "--format",
               "jsonl", "--out", str(records))[0] == 0  # fmt: skip
    out = tmp_path / "out.jsonl"
    code, _, _ = run(capsys, "predict", str(language_run), "--batch", str(records), "--out", str(out))
    inputs = [json.loads(l) for l in records.read_text().splitlines()]
    outputs = [json.loads(l) for l in out.read_text().splitlines()]
    assert code == 0 and len(outputs) == 20
    for given, predicted in zip(inputs, outputs):
        assert {k: predicted[k] for k in given} == given
        assert set(predicted) - set(given) == set(PRED_FIELDS)
        assert len(predicted["pred_motion_vector"]) == 3


def test_predict_batch_names_the_bad_record(capsys, language_run: Path, tmp_path: Path) -> None:
    records = tmp_path / "in.jsonl"
    run(capsys, "data", "generate", "--num-samples", "3", "--seed", "5", "--format", "jsonl",
        "--out", str(records))  # fmt: skip
    lines = records.read_text().splitlines()
    broken = json.loads(lines[1])
    del broken["object_whn"]
    records.write_text("\n".join([lines[0], json.dumps(broken), lines[2]]) + "\n")
    code, _, err = run(capsys, "predict", str(language_run), "--batch", str(records),
                       "--out", str(tmp_path / "out.jsonl"))  # fmt: skip
    assert code == 2 and f"{records}:2" in err and "object_whn" in err
    assert not (tmp_path / "out.jsonl").exists()


def test_user_classes_flow_into_the_trained_models(capsys, tmp_path: Path) -> None:
    classes = tmp_path / "classes.json"
    classes.write_text(json.dumps([
        {"name": "door", "synonyms": ["doorway", "exit"], "w_threshold": 0.3, "h_threshold": 0.8},
        {"name": "fire extinguisher", "synonyms": ["extinguisher"], "w_threshold": 0.1,
         "h_threshold": 0.25},
        {"name": "person", "synonyms": ["human"], "w_threshold": 0.32, "h_threshold": 0.95},
    ]))  # fmt: skip
    out = tmp_path / "run"
    code, _, _ = run(capsys, "train", "language", "--preset", "test", "--out", str(out),
                     "--classes", str(classes), "--set", "data.num_samples=1000",
                     "--set", "optim.epochs=1")  # fmt: skip
    assert code == 0
    from lovon_jax.train.pretrain import load_language_run

    trained = load_language_run(out)
    assert trained.vocab.class_names == ("door", "fire extinguisher", "person")
    assert trained.models.ioe.num_classes == 3
    assert trained.params["ioe"]["class_head"]["kernel"].shape[-1] == 3
    assert trained.tokenizer.token_id("extinguisher") != trained.tokenizer.token_id("[UNK]")
    stats = json.loads(run(capsys, "data", "stats", str(out / "data"), "--format", "json")[1])
    assert stats["num_samples"] == 1000
    code, answer, _ = run(capsys, "predict", str(out), "--instruction", "go to the exit at 1 m/s")
    assert code == 0 and json.loads(answer)["object"] in trained.vocab.class_names
