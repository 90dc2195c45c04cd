"""How much of the moving-target SR a memory of the side the person was last seen on is
worth: the rule teacher against the same rules whose search state, while running with the
target in view, names the side of the box, so that a loss searches towards it (rule 3 turns
right after had_searching_1, rule 5 left after had_searching_0). An upper-bound experiment,
not a policy the project ships: the rules stay the paper's.

Usage: python side_memory.py [EPISODES] [SEED]   (held-out moving scenes, Go2, kinematic)
"""

from __future__ import annotations

import json
import sys

import jax.numpy as jnp

from lovon_jax import rules
from lovon_jax.envs import navigation as nav
from lovon_jax.eval import metrics
from lovon_jax.eval.navigation import TRACKING_STEPS, PolicyChoice, per_episode, run_episodes


def variant(side: bool = True, search_yaw_rate: float = rules.SEARCH_YAW_RATE,
            centring_gain: float = rules.CENTRING_GAIN, face_in_success: bool = False,
            search_towards_box: bool = False):
    """The rules with: the search state naming the box's side while running (``side``); the
    search turn at ``search_yaw_rate``; the running turn at ``centring_gain`` (capped at
    1 rad/s, the Go2's command range); the centring turn also in ``success`` (the rules
    stand still there; ``face_in_success``); a search that sees the box off-centre turning
    towards it rather than on the way it was going (``search_towards_box``)."""
    def policy(obs):
        action = nav.rules_policy(obs)
        mission, search = action.mission_state, action.search_state
        seen = (obs["detected_class"] == obs["target_class"]) & (obs["conf"] >= rules.MIN_CONFIDENCE_C)
        right = obs["cx"] > rules.CENTRE_C
        if side:
            towards = jnp.where(right, rules.HAD_SEARCHING_1, rules.HAD_SEARCHING_0)
            search = jnp.where((mission == rules.RUNNING) & seen, towards, search)
        searching_out = (mission == rules.SEARCHING_1) | (mission == rules.SEARCHING_0)
        if search_towards_box:
            turn = jnp.where(right, rules.SEARCHING_0, rules.SEARCHING_1)  # searching_0 turns right
            flip = searching_out & seen & obs["same"]
            mission = jnp.where(flip, turn, mission)
            search = jnp.where(flip, jnp.where(right, rules.HAD_SEARCHING_0, rules.HAD_SEARCHING_1), search)
        m_in = obs["mission_in"]
        wz = action.motion[..., 2]
        wz = jnp.where((m_in == rules.SEARCHING_1) | (m_in == rules.SEARCHING_0),
                       wz * (search_yaw_rate / rules.SEARCH_YAW_RATE), wz)
        wz = jnp.where(m_in == rules.RUNNING, jnp.clip(wz * (centring_gain / rules.CENTRING_GAIN), -1.0, 1.0), wz)
        if face_in_success:
            centring = jnp.clip(-centring_gain * (obs["cx"] - rules.CENTRE_C) / 100.0, -1.0, 1.0)
            wz = jnp.where((m_in == rules.SUCCESS) & seen, centring, wz)
        return nav.NavAction(action.motion.at[..., 2].set(wz), mission.astype(jnp.int32), search.astype(jnp.int32))
    return policy


class Choice(PolicyChoice):
    def __init__(self, policy_fn):
        super().__init__("rules")
        self._policy_fn = policy_fn

    def policy(self):
        return self._policy_fn


def measure(policy_fn, scenario: str, episodes: int, seed: int, kinematic: bool = True) -> dict:
    """One policy on held-out Go2 scenes: the study's figures (and the Gym-Unreal EL and SR
    on moving scenes)."""
    outcome = run_episodes(Choice(policy_fn), "go2", "heldout", scenario, episodes, kinematic, seed)
    arrays = per_episode(outcome)
    figures = metrics.navigation_metrics(arrays, outcome["env"].config.control_dt)
    row = {"success": figures["success_rate"], "spl": figures["spl"], "time_to_reach_s": figures["time_to_reach_s"],
           "n_searches": figures["n_searches"], "collisions": figures["collisions_per_episode"],
           "falls": figures["falls_per_episode"], "false_successes": figures["false_successes"]}
    if scenario == "moving":
        tracking = metrics.tracking_protocol(arrays["tracking_length"], min(TRACKING_STEPS, outcome["steps"]))
        row.update(tracking_el=tracking["episode_length"], tracking_sr=tracking["success_rate"])
    return row


def main(episodes: int, seed: int) -> None:
    best = dict(search_yaw_rate=0.6, centring_gain=4.0)
    variants = {"rules": nav.rules_policy,
                "rules + side memory": variant(),
                "rules, search at 0.6 rad/s": variant(side=False, search_yaw_rate=0.6),
                "rules + side memory, search at 0.6 rad/s": variant(search_yaw_rate=0.6),
                "rules + side memory, search at 0.6 rad/s, centring gain 4": variant(**best),
                "rules + side memory, search at 1.0 rad/s, centring gain 4": variant(search_yaw_rate=1.0, centring_gain=4.0),
                "the last + facing the person in success": variant(**best, face_in_success=True),
                "the last + a search turns towards a seen box": variant(**best, face_in_success=True, search_towards_box=True)}
    rows = {}
    for name, fn in variants.items():
        rows[name] = measure(fn, "moving", episodes, seed)
        print(name, json.dumps(rows[name]), flush=True)
    json.dump(rows, open(f"side_memory_seed{seed}.json", "w"), indent=1)


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 100, int(sys.argv[2]) if len(sys.argv) > 2 else 0)
