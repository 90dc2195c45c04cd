"""Scene generation: determinism, splits that never overlap, class-true sizes,
realistic placement, and the rejection of overlapping, unreachable or infeasible targets."""

from __future__ import annotations

import numpy as np
import pytest
from lovon_jax.envs import camera as cam
from lovon_jax.envs import scenes
from lovon_jax.envs.scenes_geometry import check_target
from lovon_jax.envs.scenes_layout import CLASS_SIZES, FURNITURE_SIZES, SUPPORTS

from lovon_jax import text
from lovon_jax.vocab import load_vocabulary

VOCAB = load_vocabulary()
TOKENIZER = text.Tokenizer.from_vocabulary(VOCAB)
CONFIG = scenes.SceneConfig()


@pytest.fixture(scope="module")
def both_splits():
    return {split: scenes.generate_scenes("go2", split, "static", 6, 0, VOCAB, TOKENIZER) for split in scenes.SPLITS}


def _one(scene, i):
    return scenes.Scene(*(np.asarray(x)[i] for x in scene))


def test_the_same_seed_gives_the_same_scene() -> None:
    a, _ = scenes.generate_scene("go2", "train", "static", 3, 1, VOCAB, TOKENIZER)
    b, _ = scenes.generate_scene("go2", "train", "static", 3, 1, VOCAB, TOKENIZER)
    c, _ = scenes.generate_scene("go2", "train", "static", 3, 2, VOCAB, TOKENIZER)
    assert scenes.scene_digest(a) == scenes.scene_digest(b) != scenes.scene_digest(c)


def test_scenes_drawn_by_worker_processes_equal_those_drawn_in_one() -> None:
    one, infos = scenes.generate_scenes("go2", "train", "multigoal", 4, 7, VOCAB, TOKENIZER, workers=1)
    pooled, pooled_infos = scenes.generate_scenes("go2", "train", "multigoal", 4, 7, VOCAB, TOKENIZER, workers=2)
    assert all(np.array_equal(a, b) for a, b in zip(one, pooled)) and infos == pooled_infos
    assert scenes.default_scene_workers(32) == 1  # small sets stay in the caller's process


def test_train_and_heldout_never_share_scenes_layouts_or_templates(both_splits) -> None:
    digests = {s: {scenes.scene_digest(_one(b, i)) for i in range(6)} for s, (b, _) in both_splits.items()}
    assert not digests["train"] & digests["heldout"]
    families = {s: {info.family for info in infos} for s, (_, infos) in both_splits.items()}
    assert families["train"] <= set(scenes.SPLIT_FAMILIES["train"])
    assert families["heldout"] <= set(scenes.SPLIT_FAMILIES["heldout"])
    assert not set(scenes.SPLIT_FAMILIES["train"]) & set(scenes.SPLIT_FAMILIES["heldout"])
    for split, (_, infos) in both_splits.items():
        allowed = set(VOCAB.template_ids(split))
        assert all(set(info.templates) <= allowed for info in infos)


def test_objects_have_their_class_size_and_small_ones_stand_on_furniture(both_splits) -> None:
    batch, infos = both_splits["heldout"]
    on_support = 0
    for i, info in enumerate(infos):
        for j, name in enumerate(info.object_names):
            w, d, h, where = CLASS_SIZES[name]
            np.testing.assert_allclose(2 * batch.object_half[i, j], [w, d, h], rtol=1e-5)
            bottom = batch.object_pos[i, j, 2] - batch.object_half[i, j, 2]
            if where == "floor":
                assert bottom == pytest.approx(0.0, abs=1e-5)
                continue
            tops = [FURNITURE_SIZES[n][2] for n in SUPPORTS]
            assert min(abs(bottom - t) for t in tops) < 1e-4, (name, bottom)
            on_support += 1
        assert VOCAB.class_names[batch.query_class[i, 0]] == info.object_names[batch.goal_object[i, 0]]
    assert on_support > 0


def test_generated_targets_meet_their_thresholds_from_some_reachable_pose(both_splits) -> None:
    batch, infos = both_splits["train"]
    mount = cam.camera_mount("go2")
    for i in range(len(infos)):
        scene = _one(batch, i)
        target = int(scene.goal_object[0])
        thr = (scene.w_threshold_c[0] / 100, scene.h_threshold_c[0] / 100)
        reason, length, view = check_target(scene, mount, target, *thr, scenes.ROBOT_RADIUS["go2"], CONFIG)
        assert reason is None and length == pytest.approx(scene.shortest_path[0], abs=1e-4)
        assert length >= 1.0 and np.isfinite(view).all()
        text_ids = TOKENIZER.ids(infos[i].instructions[1])
        np.testing.assert_array_equal(scene.instruction_ids[1, : scene.instruction_len[1]], text_ids)
        assert infos[i].instructions[0] != infos[i].instructions[1]


def _hand_scene(objects, walls=()):
    """A 6 x 6 m room with a table; ``objects`` are (class, centre, yaw)."""
    base, _ = scenes.generate_scene("go2", "train", "static", 0, 0, VOCAB, TOKENIZER)
    nb, no = CONFIG.max_obstacles, CONFIG.max_objects
    boxes = [([3.0, 5.6, 0.375], [0.6, 0.35, 0.375])] + list(walls)
    obstacle_pos = np.zeros((nb, 3), np.float32)
    obstacle_half = np.full((nb, 3), 1e-3, np.float32)
    obstacle_pos[:, 2] = -100
    valid = np.arange(nb) < len(boxes)
    for k, (p, h) in enumerate(boxes):
        obstacle_pos[k], obstacle_half[k] = p, h
    pos = np.zeros((no, 3), np.float32)
    half = np.full((no, 3), 1e-3, np.float32)
    yaw = np.zeros(no, np.float32)
    cls = np.full(no, -1, np.int32)
    for k, (name, centre, angle) in enumerate(objects):
        w, d, h, _ = CLASS_SIZES[name]
        pos[k], half[k], yaw[k] = centre, (w / 2, d / 2, h / 2), angle
        cls[k] = VOCAB.class_names.index(name)
    n = len(objects)
    blocks = np.array([k < n and CLASS_SIZES[objects[k][0]][3] == "floor" for k in range(no)])
    return base.replace(obstacle_pos=obstacle_pos, obstacle_half=obstacle_half, obstacle_yaw=np.zeros(nb, np.float32),
                        obstacle_valid=valid, object_class=cls, object_pos=pos, object_half=half, object_yaw=yaw,
                        object_valid=np.arange(no) < n, object_blocks=blocks,
                        bounds=np.float32([0, 0, 6, 6]), start=np.float32([1, 1, 0]))  # fmt: skip


def _reason(scene, obj, robot="go2"):
    name = VOCAB.class_names[scene.object_class[obj]]
    c = VOCAB.classes[VOCAB.class_names.index(name)]
    return check_target(scene, cam.camera_mount(robot), obj, c.w_threshold, c.h_threshold,
                        scenes.ROBOT_RADIUS[robot], CONFIG)[0]  # fmt: skip


def test_the_checker_rejects_infeasible_unreachable_and_overlapping_targets() -> None:
    bottle_on_table = ("bottle", [3.0, 5.45, 0.75 + 0.125], 0.0)
    chair = ("chair", [3.0, 3.0, 0.45], 0.0)
    scene = _hand_scene([bottle_on_table, chair])
    assert _reason(scene, 1) is None  # a chair in the open: fine for a Go2
    assert _reason(scene, 0) == "infeasible"  # its camera at 0.37 m never frames a bottle on a table
    # a microwave on a counter is out of a Go2's view, but an H1-2 looks down on it
    microwave = _hand_scene([("microwave", [3.0, 5.5, 0.75 + 0.15], 0.0)])
    assert _reason(microwave, 0, "go2") == "infeasible" and _reason(microwave, 0, "h1_2") is None
    walls = [([3.0, 2.2, 1.25], [1.2, 0.05, 1.25]), ([3.0, 3.8, 1.25], [1.2, 0.05, 1.25]),
             ([1.8, 3.0, 1.25], [0.05, 0.8, 1.25]), ([4.2, 3.0, 1.25], [0.05, 0.8, 1.25])]  # fmt: skip
    assert _reason(_hand_scene([chair], walls), 0) == "unreachable"  # walled in
    overlapping = _hand_scene([chair, ("backpack", [3.1, 3.1, 0.225], 0.0)])
    assert _reason(overlapping, 0) == "overlap"


def test_scenarios_draw_their_events() -> None:
    moving, _ = scenes.generate_scene("go2", "heldout", "moving", 0, 0, VOCAB, TOKENIZER)
    assert moving.follow[0] and 0.3 <= moving.move_speed <= 1.0 and moving.path_length[-1] > 3.0
    assert VOCAB.class_names[moving.query_class[0]] == "person"
    displaced, _ = scenes.generate_scene("go2", "heldout", "displaced", 0, 0, VOCAB, TOKENIZER)
    goal = displaced.goal_object[0]
    assert displaced.displace_step > 0
    assert np.linalg.norm(displaced.displace_pos[:2] - displaced.object_pos[goal, :2]) >= 1.5
    pushed, _ = scenes.generate_scene("go2", "heldout", "pushed", 0, 0, VOCAB, TOKENIZER)
    assert pushed.push_step > 0 and 0.8 <= np.linalg.norm(pushed.push_velocity) <= 1.5
    multi, info = scenes.generate_scene("go2", "train", "multigoal", 0, 0, VOCAB, TOKENIZER)
    k = int(multi.num_subgoals)
    assert 2 <= k <= CONFIG.max_subgoals and len(set(multi.goal_object[:k].tolist())) == k
    assert len(info.instructions) == k + 1


@pytest.mark.parametrize(("robot", "split", "scenario", "match"), [
    ("spot", "heldout", "static", "unknown robot"), ("go2", "test", "static", "unknown split"),
    ("go2", "heldout", "dancing", "unknown scenario"),
])  # fmt: skip
def test_bad_input_is_a_clear_error(robot, split, scenario, match) -> None:
    with pytest.raises(ValueError, match=match):
        scenes.generate_scenes(robot, split, scenario, 1, 0, VOCAB, TOKENIZER)
