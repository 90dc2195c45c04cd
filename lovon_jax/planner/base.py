"""What every planner shares: the sub-goal, the protocol, and reading a sub-task."""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Sequence
from typing import Protocol

from lovon_jax.vocab import DetectionClass

DEFAULT_SPEED = 0.5
"""Speed (m/s) of a sub-goal whose text names none and follows no other speed."""

MAX_SPEED = 3.0
"""No sub-goal asks for more than this (m/s); the loop clamps to the robot anyway."""

_SPEED_RE = re.compile(r"(\d+(?:\.\d+)?|\.\d+)\s*(?:m/s|mps|meters? per second|metres? per second)")
_FOLLOW_RE = re.compile(r"\b(?:follow|track|keep up with|walk with|accompany)\b")


class PlanError(ValueError):
    """A task (or a sub-task) that names nothing the robot can look for."""


@dataclasses.dataclass(frozen=True)
class SubGoal:
    """One sub-task of a plan.

    Attributes:
        instruction: The text the IOE and the L2MM read (it names a speed).
        class_name: The detection class the text names (by its phrases; the IOE
            decides in the loop, this is the planner's own reading).
        speed: The speed the text names (m/s).
        follow: Keep following the target after reaching it ("follow them").
    """

    instruction: str
    class_name: str
    speed: float
    follow: bool = False


class Planner(Protocol):
    """A stateful task planner (one task at a time)."""

    name: str
    """Which planner is answering now (``rule``, ``chat`` or ``chat->rule``)."""

    def start(self, task: str) -> SubGoal:
        """Begins a task and returns its first sub-goal.

        Raises:
            PlanError: The task is empty or names no known object.
        """
        ...

    def report(self, success: bool) -> SubGoal | None:
        """Feedback on the current sub-goal; returns the next one, None when done."""
        ...


def normalise(text: str) -> str:
    """Lower case, single spaces."""
    return " ".join(text.lower().split())


def find_object(text: str, classes: Sequence[DetectionClass]) -> tuple[str, str] | None:
    """The detection class a text names, by the longest phrase found in it.

    Args:
        text: Any text.
        classes: The detection classes (names and synonyms).

    Returns:
        (class name, the phrase found), or None.
    """
    lowered = normalise(text)
    best: tuple[int, int, str, str] | None = None  # (-length, position, name, phrase)
    for c in classes:
        for phrase in c.phrases:
            match = re.search(rf"(?<![a-z0-9']){re.escape(phrase)}(?![a-z0-9'])", lowered)
            if match is None:
                continue
            key = (-len(phrase), match.start(), c.name, phrase)
            if best is None or key < best:
                best = key
    return None if best is None else (best[2], best[3])


def find_speed(text: str) -> float | None:
    """The speed a text names ("at 0.4 m/s"), or None.

    Raises:
        PlanError: A speed that is not finite, not positive or above MAX_SPEED.
    """
    match = _SPEED_RE.search(normalise(text))
    if match is None:
        return None
    speed = float(match.group(1))
    if not math.isfinite(speed) or not 0.0 < speed <= MAX_SPEED:
        raise PlanError(f"speed {match.group(0)!r} is outside (0, {MAX_SPEED}] m/s")
    return speed


def wants_follow(text: str) -> bool:
    """Does a sub-task ask to follow its target ("follow them", "track the dog")?"""
    return _FOLLOW_RE.search(normalise(text)) is not None


def make_subgoal(
    text: str,
    classes: Sequence[DetectionClass],
    speed: float | None = None,
    verbs: Sequence[str] = (),
) -> SubGoal:
    """A sub-goal from one sub-task's text, in the form the models were trained on.

    A text that names a speed is a whole phrasing and is kept as it is ("the goal
    is the puppy, travel at 0.5 m/s", a held-out template, stays so); one without
    gets ``at S m/s`` (the ``speed`` given, else DEFAULT_SPEED), and if it does not
    start with one of ``verbs`` ("the backpack", "and the cup") it becomes ``go to
    the OBJECT at S m/s``.

    Raises:
        PlanError: The text names no known object, or a bad speed.
    """
    found = find_object(text, classes)
    if found is None:
        raise PlanError(
            f"{text.strip()!r} names none of the {len(classes)} detection classes "
            "(see `lovon data classes`)"
        )
    name, phrase = found
    stated = find_speed(text)
    value = stated if stated is not None else (speed if speed is not None else DEFAULT_SPEED)
    instruction = normalise(text).strip(" ,.;")
    first = instruction.split(" ", 1)[0]
    if stated is None and verbs and first not in verbs:
        instruction = f"go to the {phrase} at {value:.2f} m/s"
    elif stated is None:
        instruction = f"{instruction} at {value:.2f} m/s"
    return SubGoal(instruction, name, value, wants_follow(text))
