"""``lovon eval navigation``: closed-loop episodes on held-out (or training) scenes.

The policy is the rule teacher (``--policy rules``) or a pretrained language run
(``--policy RUN``): its IOE reads each sub-goal's instruction once and names the
class the simulated detector is asked for, its L2MM acts every step. Writes to
``--out DIR``: ``results.json`` (DESIGN.md's keys, plus a few), ``report.md``,
``trajectories.png`` (top-down paths among the objects), ``success_vs_distance.png``
and ``video_<scenario>.mp4`` (the robot's camera with the detection box drawn;
``"video_error"`` in the JSON says why there is none).
"""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from lovon_jax.runtime.headless import default_headless_gl

default_headless_gl()  # before anything imports mujoco: the video renders offscreen

from lovon_jax import rules, text
from lovon_jax.runtime import bundle as bundle_lib
from lovon_jax.runtime.locomotion_policy import META_FILE, policy_robot

SCENARIO_SECONDS = {"static": 60.0, "multigoal": 60.0, "moving": 50.0, "displaced": 60.0, "pushed": 60.0}
TRACKING_STEPS = 500  # the Gym-Unreal protocol's episode (50 s at 10 Hz)
RESULTS_FILE, REPORT_FILE = "results.json", "report.md"


@dataclasses.dataclass(frozen=True)
class NavEvalConfig:
    """Evaluation settings besides the command-line flags.

    Attributes:
        batch_size: episodes simulated together (memory on a CPU).
        video: render one episode per scenario.
        video_width, video_height: the camera view's size in the video, pixels.
        video_seconds: the longest stretch of the episode the video shows.
        plot_episodes: trajectories drawn in ``trajectories.png``.
        max_episode_s: cut every episode at this many seconds (None: the scenario's
            protocol length, ``episode_seconds``). Only the pipeline's ``test`` preset
            cuts, to keep its full-physics eval tiny; its figures are not the protocol's.
    """

    batch_size: int = 128
    video: bool = True
    video_width: int = 320
    video_height: int = 180
    video_seconds: float = 40.0
    plot_episodes: int = 6
    max_episode_s: float | None = None


class PolicyChoice:
    """``rules``, a language run or a bundle: the vocabulary, the policy and the IOE, and
    the bundle's locomotion policy (``bundle_locomotion``, else None)."""

    def __init__(self, policy: str):
        from lovon_jax.vocab import load_vocabulary

        self.name = policy
        self.run = None
        self.bundle_locomotion = None
        if policy == "rules":
            self.vocab = load_vocabulary()
            self.tokenizer = text.Tokenizer.from_vocabulary(self.vocab)
        else:
            from lovon_jax.train.pretrain import load_language_run

            if not Path(policy).exists():
                raise FileNotFoundError(f"--policy {policy}: use 'rules', a language RUN directory or a bundle")
            self.run = load_language_run(policy)
            self.vocab, self.tokenizer = self.run.vocab, self.run.tokenizer
            if bundle_lib.is_bundle(policy) and (Path(policy) / bundle_lib.POLICY_DIR / META_FILE).is_file():
                self.bundle_locomotion = Path(policy) / bundle_lib.POLICY_DIR

    def policy(self):
        from lovon_jax.envs import navigation as nav

        if self.run is None:
            return nav.rules_policy
        return nav.make_l2mm_policy(self.run.models, self.run.params)

    def query_classes(self, scenes) -> tuple[np.ndarray, float | None]:
        """[N, K] the class the detector is asked for per sub-goal, and the IOE's accuracy."""
        if self.run is None:
            return scenes.query_class, None
        import jax

        n, k = scenes.query_class.shape
        rows = scenes.instruction_ids[:, 1:].reshape(n * k, -1)
        lengths = scenes.instruction_len[:, 1:].reshape(n * k)
        ids = text.encode_ioe(rows, lengths, self.run.models.ioe_max_len)
        logits = self.run.models.ioe.apply({"params": self.run.params["ioe"]}, ids, deterministic=True)
        predicted = np.asarray(jax.device_get(logits)).argmax(-1).reshape(n, k).astype(np.int32)
        valid = np.arange(k)[None] < scenes.num_subgoals[:, None]
        accuracy = float(np.mean((predicted == scenes.query_class)[valid]))
        return np.where(valid, predicted, scenes.query_class), accuracy


def _bundle_policy_for(directory: Path, robot: str) -> Path | None:
    """A bundle's locomotion policy when it drives ``robot`` (else the robot's shipped one)."""
    return directory if policy_robot(directory) == robot else None


def episode_seconds(scenario: str, max_subgoals: int) -> float:
    base = SCENARIO_SECONDS[scenario]
    return base * max_subgoals if scenario == "multigoal" else base


def run_episodes(choice: PolicyChoice, robot: str, split: str, scenario: str, episodes: int, kinematic: bool,
                 seed: int, locomotion_policy=None, config: NavEvalConfig = NavEvalConfig()) -> dict[str, Any]:  # fmt: skip
    """Generates the scenes and runs every episode; returns per-episode arrays and traces."""
    import jax
    import jax.numpy as jnp
    from lovon_jax.envs import navigation as nav
    from lovon_jax.envs import scenes as scene_lib

    if episodes < 1:
        raise ValueError(f"--episodes must be at least 1, got {episodes}")
    scene_config = scene_lib.SceneConfig()
    batch, infos = scene_lib.generate_scenes(robot, split, scenario, episodes, seed, choice.vocab,
                                             choice.tokenizer, scene_config)  # fmt: skip
    query, ioe_accuracy = choice.query_classes(batch)
    batch = batch.replace(query_class=query)
    if locomotion_policy is None and choice.bundle_locomotion is not None and not kinematic:
        locomotion_policy = _bundle_policy_for(choice.bundle_locomotion, robot)
    seconds = episode_seconds(scenario, scene_config.max_subgoals)
    if config.max_episode_s is not None:
        seconds = min(seconds, config.max_episode_s)
    nav_config = nav.NavConfig(kinematic=kinematic, episode_length_s=seconds)
    env = nav.make_nav_env(robot, nav_config, locomotion_policy, choice.vocab.class_names)
    steps = nav_config.episode_steps
    rollout = nav.make_rollout(env, choice.policy(), steps, record=True)
    keys = jax.random.split(jax.random.PRNGKey(seed), episodes)
    finals, traces = [], []
    started = time.perf_counter()
    for start in range(0, episodes, config.batch_size):
        window = slice(start, start + config.batch_size)
        part = jax.tree.map(lambda x, window=window: jnp.asarray(x[window]), batch)
        final, trace = rollout(part, keys[window])
        finals.append(jax.device_get(final))
        traces.append(jax.device_get(trace))
    wall = time.perf_counter() - started
    final = jax.tree.map(lambda *xs: np.concatenate(xs), *finals)
    trace = {k: np.concatenate([t[k] for t in traces], axis=1) for k in traces[0]}
    invalid = np.asarray(final.stats["invalid"])
    if invalid.any():
        raise ValueError(f"policy output outside the state enums in {int((invalid > 0).sum())} episodes "
                         f"(mission {rules.MISSION_STATES}, search {rules.SEARCH_STATES})")  # fmt: skip
    return {"final": final, "trace": trace, "scenes": batch, "infos": infos, "env": env, "steps": steps,
            "wall_s": wall, "ioe_accuracy": ioe_accuracy, "success": np.asarray(nav.episode_success(final))}  # fmt: skip


def per_episode(outcome: dict) -> dict[str, np.ndarray]:
    from lovon_jax.envs.scenes import task_shortest_path

    final, scenes = outcome["final"], outcome["scenes"]
    arrays = {name: np.asarray(v) for name, v in final.stats.items()}
    arrays["success"] = outcome["success"]
    arrays["num_subgoals"] = np.asarray(scenes.num_subgoals)
    arrays["shortest_path"] = task_shortest_path(scenes)
    n = len(arrays["num_subgoals"])
    arrays["start_distance"] = np.linalg.norm(
        scenes.object_pos[np.arange(n), scenes.goal_object[:, 0], :2] - scenes.start[:, :2], axis=1)
    return arrays


def evaluate_navigation(policy: str, robot: str, split: str, scenario: str, episodes: int, kinematic: bool,
                        seed: int, out: str | Path, locomotion_policy=None,
                        config: NavEvalConfig = NavEvalConfig()) -> dict[str, Any]:  # fmt: skip
    """Runs the evaluation and writes results.json, report.md, plots and the video.

    Raises:
        ValueError: an unknown scenario, robot or split (the message lists the
            valid ones), or policy outputs outside the state enums.
        FileNotFoundError: a RUN that is not a language run, or physics mode
            without a locomotion policy.
    """
    from lovon_jax.envs import scenes as scene_lib
    from lovon_jax.eval import metrics, report

    scene_lib.check_inputs(robot, split, scenario)
    choice = PolicyChoice(policy)
    outcome = run_episodes(choice, robot, split, scenario, episodes, kinematic, seed, locomotion_policy, config)
    arrays = per_episode(outcome)
    dt = outcome["env"].config.control_dt
    figures = metrics.navigation_metrics(arrays, dt)
    results = {"policy": policy, "robot": robot, "split": split, "scenario": scenario, **figures,
               "kinematic": kinematic, "seed": seed, "steps_per_episode": outcome["steps"],
               "control_dt": dt, "ioe_accuracy": outcome["ioe_accuracy"],
               "nav_steps_per_s": round(episodes * outcome["steps"] / outcome["wall_s"], 1)}  # fmt: skip
    if scenario == "moving":
        results["tracking"] = metrics.tracking_protocol(arrays["tracking_length"], min(TRACKING_STEPS, outcome["steps"]))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    results.update(report.write_navigation_figures(out, outcome, arrays, config))
    if config.video:
        results.update(report.try_navigation_video(out, robot, scenario, outcome, choice.vocab, config))
    (out / RESULTS_FILE).write_text(json.dumps(results, indent=1) + "\n")
    (out / REPORT_FILE).write_text(report.navigation_markdown(results))
    return results


