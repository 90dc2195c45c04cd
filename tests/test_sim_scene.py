"""``lovon run --backend sim --scene heldout:SEED``: a scene of the project's generator
(envs/scenes.py) in the sim's MuJoCo model, without jax.

The claims: the NumPy generator and the sim model load in a fresh interpreter with
no jax or flax in ``sys.modules``; the model holds the generator's objects (count,
class, position, size, height) and its walls and furniture, which collide with the
robot's feet; the robot starts at the scene's start pose; the same seed gives the
same scene; ``heldout:abc``, ``foo:1`` and a task naming an object the scene lacks
are bad input (exit 2); without ``--task`` the scene's own held-out instructions run.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from runtime_helpers import write_policy

from lovon_jax.cli import main
from lovon_jax.export import export_run
from lovon_jax.runtime.session import parse_scene

SEED = 1  # go2, heldout, multigoal: a studio (walls, furniture) drawn in well under a second

FRESH = r"""
import json, sys
from lovon_jax.runtime.headless import default_headless_gl
default_headless_gl()
import numpy as np
import mujoco
from lovon_jax import text
from lovon_jax.envs import scenes
from lovon_jax.runtime.backends import sim
from lovon_jax.runtime.locomotion_policy import load_policy
from lovon_jax.vocab import load_vocabulary

vocab = load_vocabulary()
tokenizer = text.Tokenizer.from_vocabulary(vocab)
arrays, info = scenes.generate_scene("go2", "heldout", "multigoal", SEED, 0, vocab, tokenizer)
again, _ = scenes.generate_scene("go2", "heldout", "multigoal", SEED, 0, vocab, tokenizer)
other, _ = scenes.generate_scene("go2", "heldout", "multigoal", SEED + 1, 0, vocab, tokenizer)
scene = sim.generated_scene(arrays, info, vocab.class_names)
backend = sim.SimBackend("go2", load_policy(POLICY), scene)
model, data = backend.robot.model, backend.robot.data
objects = []
for i, obj in enumerate(scene.objects):
    geom = model.geom(f"{sim.OBJECT_PREFIX}{i}")
    objects.append({"name": obj.name, "cls": obj.cls, "pos": data.geom_xpos[geom.id].tolist(),
                    "size": (2 * geom.size).tolist(), "contype": int(model.geom_contype[geom.id])})
obstacles = [model.geom(f"{sim.OBSTACLE_PREFIX}{i}") for i in range(len(scene.obstacles))]
# a slab under the robot's feet: the obstacles collide with them
slab = sim.Obstacle("furniture", (0.0, 0.0, 0.0), (1.0, 1.0, 0.06))
probe = sim.SimBackend("go2", load_policy(POLICY), sim.SimScene((), obstacles=(slab,)))
slab_id = probe.robot.model.geom(f"{sim.OBSTACLE_PREFIX}0").id
feet = {probe.robot.model.geom(g).id for g in probe.robot.spec.all_foot_geoms}
touching = {int(c.geom1) if int(c.geom2) == slab_id else int(c.geom2)
            for c in probe.robot.data.contact[: probe.robot.data.ncon] if slab_id in (int(c.geom1), int(c.geom2))}
print(json.dumps({
    "jax_free": sorted({m.split(".")[0] for m in sys.modules} & {"jax", "jaxlib", "flax", "optax", "orbax"}),
    "same_seed": scenes.scene_digest(arrays) == scenes.scene_digest(again),
    "other_seed": scenes.scene_digest(arrays) != scenes.scene_digest(other),
    "names": [str(n) for n in info.object_names],
    "classes": [vocab.class_names[int(c)] for c in arrays.object_class[: len(info.object_names)]],
    "object_pos": arrays.object_pos[: len(info.object_names)].tolist(),
    "object_size": (2 * arrays.object_half[: len(info.object_names)]).tolist(),
    "n_obstacles": int(arrays.obstacle_valid.sum()),
    "obstacle_pos": arrays.obstacle_pos[arrays.obstacle_valid].tolist(),
    "obstacles": [{"pos": data.geom_xpos[g.id].tolist(), "contype": int(model.geom_contype[g.id])} for g in obstacles],
    "objects": objects,
    "start": arrays.start.tolist(), "base": [*data.qpos[:2].tolist(), backend.state.yaw],
    "feet_on_slab": bool(touching) and touching <= feet,
    "task": scene.task, "instructions": list(info.instructions),
    "frame": list(backend.read().shape),
}))
backend.close()
probe.close()
"""


@pytest.fixture(scope="module")
def fresh(tmp_path_factory) -> dict:
    policy = write_policy(tmp_path_factory.mktemp("scene") / "policy")
    code = FRESH.replace("SEED", str(SEED)).replace("POLICY", repr(str(policy)))
    result = subprocess.run([sys.executable, "-c", code], check=False, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    return json.loads(result.stdout.strip().splitlines()[-1])


def test_the_generated_scene_loads_in_the_sim_without_jax(fresh) -> None:
    assert fresh["jax_free"] == []
    assert fresh["frame"] == [180, 320, 3]


def test_the_sim_model_holds_the_generators_objects_walls_and_start(fresh) -> None:
    assert len(fresh["objects"]) == len(fresh["names"]) >= 3
    for obj, name, cls, pos, size in zip(fresh["objects"], fresh["names"], fresh["classes"],
                                         fresh["object_pos"], fresh["object_size"]):  # fmt: skip
        assert obj["name"] == name == cls and obj["contype"] == 0  # objects are visual only
        assert obj["pos"] == pytest.approx(pos, abs=1e-5)  # on the floor or on a table top
        assert obj["size"] == pytest.approx(size, abs=1e-5)
    assert len(fresh["obstacles"]) == fresh["n_obstacles"] >= 5  # 4 walls, a partition, furniture
    for got, want in zip(fresh["obstacles"], fresh["obstacle_pos"]):
        assert got["pos"] == pytest.approx(want, abs=1e-5) and got["contype"] == 1
    assert fresh["base"] == pytest.approx(fresh["start"], abs=1e-5)
    assert fresh["feet_on_slab"]


def test_the_same_seed_gives_the_same_scene(fresh) -> None:
    assert fresh["same_seed"] and fresh["other_seed"]


def test_the_scenes_own_task_is_its_heldout_instructions(fresh) -> None:
    rows = fresh["instructions"]  # row 0 is the instruction before the task
    assert fresh["task"].split(", then ") == rows[1:] and len(rows) - 1 >= 2


def test_bad_scene_specs_are_clear_errors() -> None:
    assert parse_scene("heldout:7") == ("heldout", 7)
    assert parse_scene("train:0") == ("train", 0)
    for bad in ("heldout:abc", "foo:1", "heldout:", "heldout", "heldout:-1", "heldout:1.5", ""):
        with pytest.raises(ValueError, match="use heldout:SEED or train:SEED"):
            parse_scene(bad)


@pytest.fixture(scope="module")
def bundle(language_run, tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("scene_bundle")
    export_run(language_run, root / "bundle", robot="go2", policy=write_policy(root / "policy"))
    return root / "bundle"


def test_bad_scene_input_through_the_cli_exits_2(bundle, capsys) -> None:
    common = ["run", "--bundle", str(bundle), "--backend", "sim"]
    assert main([*common, "--scene", "heldout:abc"]) == 2
    assert "use heldout:SEED" in capsys.readouterr().err
    assert main([*common, "--scene", "foo:1", "--task", "go to the chair"]) == 2
    assert main([*common]) == 2  # no task and no scene
    assert "give --task" in capsys.readouterr().err
    assert main([*common, "--scene", f"heldout:{SEED}", "--task", "go to the car at 0.5 m/s"]) == 2
    assert "has no car" in capsys.readouterr().err  # a studio has no car


def test_a_heldout_scene_runs_its_own_task_through_the_cli(bundle, tmp_path) -> None:
    out = tmp_path / "run"
    command = [sys.executable, "-m", "lovon_jax.cli", "run", "--bundle", str(bundle), "--backend", "sim",
               "--scene", f"heldout:{SEED}", "--max-steps", "4", "--out", str(out)]  # fmt: skip
    result = subprocess.run(command, check=False, capture_output=True, text=True, timeout=300)
    assert result.returncode == 1, result.stderr[-2000:]  # 4 steps finish no task
    summary = json.loads((out / "summary.json").read_text())
    scene = summary["scene"]
    assert scene["spec"] == f"heldout:{SEED}" and scene["split"] == "heldout" and scene["family"] == "studio"
    assert summary["task"] == ", then ".join(scene["instructions"]) and summary["steps"] == 4
    assert summary["subgoals"][0]["object"] == scene["goals"][0]
