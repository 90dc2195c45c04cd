"""Batched rollouts of the navigation env: one jitted ``lax.scan`` over control steps."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import jax
import jax.numpy as jnp

if TYPE_CHECKING:
    from .navigation import NavAction, NavEnv, NavState


def make_rollout(env: NavEnv, policy: Callable[[dict], NavAction], steps: int, record: bool = False):
    """A jitted ``rollout(scenes, keys) -> (final state, trace)`` over a batch of scenes.

    Args:
        env: the env; policy: batched obs -> NavAction; steps: control steps.
        record: also return per-step arrays [T, B, ...] (``pose``, the detection the
            policy read, its states and motion, the teacher's labels of the same
            input, the goal's position, and in physics mode ``qpos``) for plots,
            videos and imitation; else the trace is None.
    """

    def body(state: NavState, _):
        action = policy(state.obs)
        new = jax.vmap(env.step)(state, action)
        if not record:
            return new, None
        goal = state.scene.goal_object[:, 0]
        trace = {
            "pose": state.pose, "motion": action.motion, "mission": state.obs["mission_in"],
            "detected_class": state.obs["detected_class"],
            "box": jnp.stack([state.obs[k] for k in ("conf", "cx", "cy", "w", "h")], -1),
            "subgoal": state.executor.subgoal, "done": state.done, "velocity": new.velocity,
            "teacher_motion": state.teacher.motion, "teacher_mission": state.teacher.mission_state,
            "teacher_search": state.teacher.search_state, "action_mission": action.mission_state,
            "goal_pos": jnp.take_along_axis(state.scene.object_pos, goal[:, None, None], 1)[:, 0],
        }  # fmt: skip
        if env.physics is not None:
            trace["qpos"] = state.loco.data.qpos
        return new, trace

    @jax.jit
    def rollout(scenes, keys):
        state = jax.vmap(env.reset)(scenes, keys)
        return jax.lax.scan(body, state, None, length=steps)

    return rollout
