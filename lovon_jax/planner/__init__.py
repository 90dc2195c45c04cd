"""Task planners: a long task sentence in, one sub-instruction at a time out.

:class:`RulePlanner` (offline, the default) splits the task at its connectives
("then", "after that", "finally", ...); :class:`ChatPlanner` asks any
OpenAI-compatible chat-completions server and falls back to the rule planner
when the server is unreachable or its answer is malformed. Both follow the
:class:`Planner` protocol: ``start(task)`` gives the first sub-goal,
``report(success)`` gives the next one (None when the task is over).

This package never imports jax: it runs on the robot.
"""

from lovon_jax.planner.base import (
    DEFAULT_SPEED,
    PlanError,
    Planner,
    SubGoal,
    find_object,
    find_speed,
)
from lovon_jax.planner.chat import ChatPlanner, ChatPlannerConfig
from lovon_jax.planner.rule import RulePlanner, split_task

__all__ = [
    "DEFAULT_SPEED",
    "ChatPlanner",
    "ChatPlannerConfig",
    "PlanError",
    "Planner",
    "RulePlanner",
    "SubGoal",
    "find_object",
    "find_speed",
    "split_task",
]
