"""The offline rule planner: split a long task at its connectives, one sub-goal each.

"go to the chair at 0.5 m/s, then find the person, and finally the backpack" →
``go to the chair at 0.5 m/s`` · ``find the person at 0.50 m/s`` ·
``go to the backpack at 0.50 m/s``. A piece that names no object ("then walk
over", "and follow them") belongs to the piece before it; a piece without a
speed takes the last speed named before it and, when it starts with no verb of
the training templates, is rewritten as ``go to the OBJECT at S m/s``; a piece
that states its speed is kept word for word (held-out phrasings included). The plan
advances on success; a failed sub-goal ends the task (later sub-goals usually
depend on earlier ones: "then" means after).
"""

from __future__ import annotations

import re
from collections.abc import Sequence

from lovon_jax.planner.base import PlanError, SubGoal, find_object, find_speed, make_subgoal
from lovon_jax.vocab import OBJECT_SLOT, DetectionClass, Vocabulary

_CONNECTIVE = re.compile(
    r"((?:\s*[,;.]\s*|\s+)(?:and\s+)?(?:then|after that|afterwards|next|finally|lastly|"
    r"and after that)\b\s*,?\s*|\s*;\s*|\.\s+)"
)

_ARTICLES = ("the", "a", "an", "that", "this")

EXTRA_VERBS = ("find", "search", "look", "go", "walk", "approach", "track", "follow", "locate")
"""Words that start a sub-task besides the training templates' first words."""


def template_verbs(vocab: Vocabulary) -> tuple[str, ...]:
    """First words of the templates (plus EXTRA_VERBS): a piece starting so is kept."""
    firsts = {t.text.split(" ", 1)[0].strip(",") for t in vocab.templates}
    firsts -= {OBJECT_SLOT, *_ARTICLES}  # "the backpack" alone is no sub-task phrasing
    return tuple(sorted(firsts | set(EXTRA_VERBS)))


def split_task(task: str, classes: Sequence[DetectionClass]) -> list[str]:
    """Splits a task into sub-task texts, each naming one object.

    Args:
        task: The whole task sentence.
        classes: The detection classes.

    Returns:
        The pieces, in order (a piece without an object is joined to the one
        before it, or to the next one at the start).

    Raises:
        PlanError: The task is empty or names no known object.
    """
    if not task or not task.strip():
        raise PlanError("the task is empty: say what to find, e.g. 'go to the chair at 0.5 m/s'")
    parts = _CONNECTIVE.split(task.strip())
    pieces: list[str] = []
    pending = ""  # text before the first object, or joiners
    for i in range(0, len(parts), 2):
        piece, joiner = parts[i], parts[i + 1] if i + 1 < len(parts) else ""
        if not piece.strip():
            pending += joiner
            continue
        if find_object(piece, classes) is None:
            if pieces:
                pieces[-1] += pending + piece
                pending = joiner
            else:
                pending += piece + joiner
            continue
        if not pieces and pending:
            piece = pending + piece
        pieces.append(piece)
        pending = joiner
    if not pieces:
        raise PlanError(
            f"the task {task.strip()!r} names none of the {len(classes)} detection classes "
            "(see `lovon data classes`)"
        )
    return [p.strip(" ,;.") for p in pieces]


class RulePlanner:
    """Splits a task into sub-goals and walks through them (see the module notes).

    Attributes:
        name: ``"rule"``.
        plan: The current task's sub-goals.
        index: The current sub-goal's index.
    """

    name = "rule"

    def __init__(self, vocab: Vocabulary):
        """Args: vocab: the bundle's vocabulary (classes and templates)."""
        self.classes = vocab.classes
        self.verbs = template_verbs(vocab)
        self.plan: list[SubGoal] = []
        self.index = 0

    def make_plan(self, task: str) -> list[SubGoal]:
        """The whole plan of a task (no state changes).

        Raises:
            PlanError: An empty task, no known object, or a bad speed.
        """
        plan, speed = [], None
        for piece in split_task(task, self.classes):
            goal = make_subgoal(piece, self.classes, speed, self.verbs)
            speed = find_speed(piece) or speed
            plan.append(goal)
        return plan

    def start(self, task: str) -> SubGoal:
        self.plan, self.index = self.make_plan(task), 0
        return self.plan[0]

    def skip_to(self, index: int) -> SubGoal | None:
        """Makes sub-goal ``index`` the current one (None past the end)."""
        self.index = index
        return self.plan[index] if index < len(self.plan) else None

    def report(self, success: bool) -> SubGoal | None:
        if not self.plan:
            raise PlanError("report() before start()")
        if not success:
            self.index = len(self.plan)
            return None
        return self.skip_to(self.index + 1)
