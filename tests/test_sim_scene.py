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
from lovon_jax.runtime.backends import sim
from lovon_jax.runtime.session import RunOptions, blur_threshold, parse_scene

REPO = Path(__file__).resolve().parents[1]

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
from lovon_jax import robots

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
# the shipped Go2 walks into a suitcase 0.9 m ahead (a face towards it): its camera must
# stay outside the box, and the colour detector must see the box fill the success region
from lovon_jax.perception.detectors import ColorDetector
suitcase = vocab.class_names.index("suitcase")
ahead = sim.SimScene((sim.SceneObject("suitcase", suitcase, (0.9, 0.0), sim.object_size("suitcase"), 0.0),))
walker = sim.SimBackend("go2", load_policy(SHIPPED), ahead)
box = walker.robot.model.geom(f"{sim.OBJECT_PREFIX}0")
cam = walker.robot.model.camera(str(walker.robot.spec.camera["name"])).id
walker.send(np.array([0.5, 0.0, 0.0]))
camera_inside, fallen = False, False
for _ in range(40):  # 4 s: the robot reaches the box after about 1.2 s
    walker.wait(0.1)
    local = walker.robot.data.geom_xmat[box.id].reshape(3, 3).T @ (
        walker.robot.data.cam_xpos[cam] - walker.robot.data.geom_xpos[box.id])
    camera_inside |= bool(np.all(np.abs(local) < box.size))
    fallen |= walker.fallen
seen = ColorDetector(len(vocab.class_names)).detect(walker.read(), suitcase)
bare = mujoco.MjModel.from_xml_path(str(robots.model_path("go2")))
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
    "blocks": arrays.object_blocks[: len(info.object_names)].tolist(),
    "guard": [int(model.geom_contype[model.geom(sim.CAMERA_GUARD).id]),
              int(model.geom_conaffinity[model.geom(sim.CAMERA_GUARD).id])],
    "robot_geoms_kept": all(model.geom(i).name == bare.geom(i).name for i in range(bare.ngeom)),
    "near_plane_m": float(model.vis.map.znear * model.stat.extent),
    "walk": {"camera_inside": camera_inside, "fallen": fallen, "base_x": float(walker.robot.data.qpos[0]),
             "cls": int(seen.cls), "w": float(seen.w), "h": float(seen.h),
             "thresholds": [vocab.classes[suitcase].w_threshold, vocab.classes[suitcase].h_threshold]},
}))
backend.close()
probe.close()
walker.close()
"""


@pytest.fixture(scope="module")
def fresh(tmp_path_factory) -> dict:
    policy = write_policy(tmp_path_factory.mktemp("scene") / "policy")
    code = (FRESH.replace("SEED", str(SEED)).replace("POLICY", repr(str(policy)))
            .replace("SHIPPED", repr(str(REPO / "robots" / "go2" / "policy"))))  # fmt: skip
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
        assert obj["name"] == name == cls
        assert obj["pos"] == pytest.approx(pos, abs=1e-5)  # on the floor or on a table top
        assert obj["size"] == pytest.approx(size, abs=1e-5)
    assert len(fresh["obstacles"]) == fresh["n_obstacles"] >= 5  # 4 walls, a partition, furniture
    for got, want in zip(fresh["obstacles"], fresh["obstacle_pos"]):
        assert got["pos"] == pytest.approx(want, abs=1e-5) and got["contype"] == sim.SOLID_CONTYPE
    assert fresh["base"] == pytest.approx(fresh["start"], abs=1e-5)
    assert fresh["feet_on_slab"]


def test_floor_objects_are_solid_and_the_camera_cannot_enter_them(fresh) -> None:
    """The Go2's camera sits 14 cm ahead of its trunk's collision box: without objects
    that stop a camera guard and a near plane of 1 cm (MuJoCo's default scales with the
    scene, 18 cm here), it walked into its target and lost it just short of success."""
    for obj, blocks in zip(fresh["objects"], fresh["blocks"]):
        assert obj["contype"] == (sim.OBJECT_CONTYPE if blocks else 0)  # table tops collide with nothing
    assert any(fresh["blocks"]) and not all(fresh["blocks"])
    assert fresh["guard"] == [0, sim.GUARD_CONAFFINITY] and fresh["robot_geoms_kept"]
    assert fresh["near_plane_m"] == pytest.approx(sim.NEAR_PLANE_M)
    walk = fresh["walk"]
    assert not walk["camera_inside"] and not walk["fallen"]
    # stopped with the guard on the face: 0.9 - 0.225 (half the box) - 0.33 (camera) - 0.06 = 0.29
    assert 0.2 < walk["base_x"] < 0.4
    w_threshold, h_threshold = walk["thresholds"]  # the suitcase's: 0.30, 0.40
    assert walk["cls"] >= 0 and walk["w"] >= w_threshold and walk["h"] >= h_threshold


def test_the_blur_gate_is_off_on_the_sims_renders_unless_asked_for() -> None:
    assert blur_threshold(RunOptions("b", "sim")) == 0.0  # renders never blur
    assert blur_threshold(RunOptions("b", "sim", blur_threshold=150.0)) == 150.0
    assert blur_threshold(RunOptions("b", "unitree")) == 150.0  # the paper's, for a real camera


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
