"""The executor: LOVON's functional execution logic around the L2MM's outputs.

Array logic for NumPy or ``jax.numpy`` (pass ``xp``), batched over any leading
shape; the navigation env (inside jit), its teacher, the metrics and the robot
runtime (``lovon run``, NumPy) all step the same function.

A task is a list of K sub-goals, each an instruction (plus the instruction that
preceded the first one, which a caller may make anything that differs from the
first). The L2MM reads (previous instruction, current instruction, detection,
mission state, search state); the executor decides which instructions it reads,
feeds its states back, turns its motion into a safe command and tells when a
sub-goal succeeded, failed or must be re-issued.

API (all a caller needs)::

    config = ExecutorConfig(control_dt=0.1, subgoal_timeout_s=60.0)
    state = initial_state(batch_shape=(), xp=np)
    # each control step:
    same = state.same          # feed prev = current sub-goal's text if same,
                               # else the text before it (sub-goal - 1, or the
                               # task's preceding instruction for sub-goal 0)
    inputs: state.subgoal (which instruction is current), state.mission,
            state.search (the L2MM's input states)
    state, command, events = executor_step(
        state, config, motion=..., mission_out=..., search_out=...,
        target_seen=..., w_c=..., h_c=..., w_threshold_c=..., h_threshold_c=...,
        follow=..., num_subgoals=K, command_low=..., command_high=..., xp=np)
    # send `command` (clamped, finite); stop when state.done (state.failed says
    # whether a sub-goal timed out).

What one step does, in order:

1. **Validation.** A mission or search state outside the enums
   (``rules.MISSION_STATES``/``SEARCH_STATES``) is an error:
   :func:`check_states` raises ``ValueError`` on NumPy input; inside jit the step
   reports ``events.invalid_state``, stops the robot and keeps the old states (the
   env's rollout then raises on the host).
2. **Command.** The motion is clamped to the robot's command ranges; a
   non-finite motion stops the robot (zero command) and is reported
   (``events.nonfinite``). After the task ended the command is zero.
3. **States.** The L2MM's next states are fed back; ``same`` becomes True (the
   instruction just read is now the previous one).
4. **Success.** A sub-goal succeeds once the mission state stays ``success``
   (whose motion is zero: the robot stops) for ``success_frames`` steps. Then the
   next sub-goal is issued: ``subgoal`` + 1 and ``same`` False, so the L2MM sees a
   new instruction (rule 1: a new mission starts searching). After the last one,
   ``done``.
5. **Following** (``follow`` True for the current sub-goal, e.g. "follow the
   person"). A succeeded following sub-goal does not advance: rule 2 latches
   success, so a target that walks away would be lost for good. Instead the
   executor re-arms it (DESIGN.md) when, while in ``success``, the target is lost or
   its box is below ``(1 - rearm_margin)`` x either threshold for
   ``rearm_frames`` consecutive steps: it re-issues the instruction, i.e. sets
   ``same`` False for one step (a new mission, as a person would repeat it).
   A following sub-goal ends only with the episode.
6. **Timeout.** A sub-goal that has not succeeded within ``subgoal_timeout_s``
   fails: ``done`` and ``failed`` (the task fails; later sub-goals are not tried).
   A following sub-goal that was reached once never times out.

Numbers (box, thresholds) are integer hundredths, as in :mod:`lovon_jax.rules`.
"""

from __future__ import annotations

import dataclasses
from typing import Any, NamedTuple

import numpy as np

from lovon_jax import rules

NUM_MISSION_STATES = len(rules.MISSION_STATES)
NUM_SEARCH_STATES = len(rules.SEARCH_STATES)


@dataclasses.dataclass(frozen=True)
class ExecutorConfig:
    """How the executor judges success, timeouts and re-arming.

    Attributes:
        control_dt: period of one executor step (the L2MM's rate), s.
        subgoal_timeout_s: a sub-goal not reached within this time fails, s.
        success_frames: consecutive ``success`` steps that make a sub-goal succeed
            (the robot has stopped at the target).
        rearm_margin: a following sub-goal re-arms when the box is below
            ``(1 - rearm_margin)`` x a threshold (hysteresis against flicker).
        rearm_frames: consecutive steps of a lost or shrunk target before re-arming.
    """

    control_dt: float = 0.1
    subgoal_timeout_s: float = 60.0
    success_frames: int = 3
    rearm_margin: float = 0.15
    rearm_frames: int = 5

    def __post_init__(self) -> None:
        if not self.control_dt > 0 or not self.subgoal_timeout_s > 0:
            raise ValueError(
                f"ExecutorConfig: control_dt ({self.control_dt}) and subgoal_timeout_s "
                f"({self.subgoal_timeout_s}) must be positive"
            )
        if self.success_frames < 1 or self.rearm_frames < 1:
            raise ValueError("ExecutorConfig: success_frames and rearm_frames must be >= 1")
        if not 0.0 <= self.rearm_margin < 1.0:
            raise ValueError(f"ExecutorConfig.rearm_margin must be in [0, 1), got {self.rearm_margin}")

    @property
    def timeout_steps(self) -> int:
        """The sub-goal time limit in steps."""
        return max(1, round(self.subgoal_timeout_s / self.control_dt))


class ExecutorState(NamedTuple):
    """The executor's memory, batched over any leading shape [...].

    Attributes:
        subgoal: int32, index of the current sub-goal (K once every one is done).
        same: bool, the next L2MM input's previous instruction is the current one.
        mission: int32, the mission state the L2MM reads next (fed back).
        search: int32, the search state the L2MM reads next (fed back).
        subgoal_steps: int32, steps spent on the current sub-goal.
        success_streak: int32, consecutive steps in ``success``.
        rearm_streak: int32, consecutive steps of a lost or shrunk target while a
            following sub-goal is in ``success``.
        reached: bool, the current sub-goal has succeeded at least once (following).
        done: bool, the task has ended (every sub-goal done, or one failed).
        failed: bool, a sub-goal timed out.
    """

    subgoal: Any
    same: Any
    mission: Any
    search: Any
    subgoal_steps: Any
    success_streak: Any
    rearm_streak: Any
    reached: Any
    done: Any
    failed: Any


class StepEvents(NamedTuple):
    """What happened in one step (each [...] bool).

    Attributes:
        succeeded: the current sub-goal succeeded this step (a following sub-goal:
            the first time only).
        timed_out: the current sub-goal failed on its time limit.
        rearmed: a following sub-goal was re-issued.
        nonfinite: the motion had NaN or inf; the robot was stopped.
        invalid_state: the policy's states were outside the enums; the robot was
            stopped and the states kept.
        searching: the mission state fed back is a searching state (for N_s, T_s).
        new_search: a search began (a new mission, or a search entered from
            running or success).
    """

    succeeded: Any
    timed_out: Any
    rearmed: Any
    nonfinite: Any
    invalid_state: Any
    searching: Any
    new_search: Any


def initial_state(batch_shape: tuple[int, ...] = (), xp=np) -> ExecutorState:
    """A task's first step: sub-goal 0 is issued (``same`` False).

    The input states are those a new mission gives (searching_1, had_searching_1),
    what rule 1 outputs anyway.
    """
    zeros = xp.zeros(batch_shape, xp.int32)
    false = xp.zeros(batch_shape, bool)
    return ExecutorState(
        subgoal=zeros, same=false, mission=zeros + rules.SEARCHING_1,
        search=zeros + rules.HAD_SEARCHING_1, subgoal_steps=zeros, success_streak=zeros,
        rearm_streak=zeros, reached=false, done=false, failed=false,
    )  # fmt: skip


def check_states(mission, search) -> None:
    """Raises ValueError if any mission or search state is outside its enum (NumPy)."""
    mission, search = np.asarray(mission), np.asarray(search)
    for name, values, count in (("mission", mission, NUM_MISSION_STATES),
                                ("search", search, NUM_SEARCH_STATES)):  # fmt: skip
        bad = (values < 0) | (values >= count)
        if np.any(bad):
            raise ValueError(
                f"policy output: {name} state {values[bad].ravel()[:5].tolist()} is "
                f"outside 0..{count - 1} ({', '.join(getattr(rules, name.upper() + '_STATES'))})"
            )


def clamp_command(motion, command_low, command_high, xp=np):
    """Clamps a motion [..., 3] to the command ranges; non-finite rows become zero.

    Returns:
        (command [..., 3] float32, nonfinite [...] bool).
    """
    motion = xp.asarray(motion, xp.float32)
    nonfinite = ~xp.all(xp.isfinite(motion), -1)
    safe = xp.where(nonfinite[..., None], xp.float32(0), motion)
    low = xp.asarray(command_low, xp.float32)
    high = xp.asarray(command_high, xp.float32)
    return xp.clip(safe, low, high), nonfinite


def is_searching(mission, xp=np):
    return (mission == rules.SEARCHING_1) | (mission == rules.SEARCHING_0)


def executor_step(
    state: ExecutorState,
    config: ExecutorConfig,
    *,
    motion,
    mission_out,
    search_out,
    target_seen,
    w_c,
    h_c,
    w_threshold_c,
    h_threshold_c,
    follow,
    num_subgoals,
    command_low,
    command_high,
    xp=np,
) -> tuple[ExecutorState, Any, StepEvents]:
    """One control step of the executor (see the module docstring).

    Args:
        state: the executor's memory.
        config: thresholds and time limits.
        motion: [..., 3] the policy's (vx m/s, vy m/s, wz rad/s).
        mission_out, search_out: [...] int, the policy's next states.
        target_seen: [...] bool, the (gated, smoothed) detection is the current
            sub-goal's target with confidence >= 0.10 (what the L2MM read).
        w_c, h_c: [...] int, that detection's box size in hundredths.
        w_threshold_c, h_threshold_c: [...] int, the current target's thresholds.
        follow: [...] bool, the current sub-goal follows its target.
        num_subgoals: [...] int, K.
        command_low, command_high: [3] the robot's command ranges.
        xp: ``numpy`` or ``jax.numpy``.

    Returns:
        (next state, command [..., 3] float32, StepEvents).
    """
    mission_out = xp.asarray(mission_out).astype(xp.int32)
    search_out = xp.asarray(search_out).astype(xp.int32)
    # Python bools would turn ``~`` into integer NOT (~False == -1, truthy): arrays only.
    follow, target_seen = xp.asarray(follow, bool), xp.asarray(target_seen, bool)
    invalid = ((mission_out < 0) | (mission_out >= NUM_MISSION_STATES)
               | (search_out < 0) | (search_out >= NUM_SEARCH_STATES))  # fmt: skip
    command, nonfinite = clamp_command(motion, command_low, command_high, xp)
    active = ~state.done
    stop = invalid | ~active
    command = xp.where(stop[..., None], xp.float32(0), command)
    mission = xp.where(invalid | ~active, state.mission, mission_out)
    search = xp.where(invalid | ~active, state.search, search_out)

    in_success = active & (mission == rules.SUCCESS)
    success_streak = xp.where(in_success, state.success_streak + 1, 0)
    reached_now = success_streak >= config.success_frames
    first_reach = reached_now & ~state.reached
    advance = reached_now & ~follow  # a following sub-goal never advances

    keep_pct = 100 - round(100 * config.rearm_margin)  # integer arithmetic, exact
    shrunk = (w_c * 100 < w_threshold_c * keep_pct) | (h_c * 100 < h_threshold_c * keep_pct)
    slipping = follow & state.reached & in_success & (~target_seen | shrunk)
    rearm_streak = xp.where(slipping, state.rearm_streak + 1, 0)
    rearm = rearm_streak >= config.rearm_frames

    subgoal_steps = state.subgoal_steps + active.astype(xp.int32)
    reached = state.reached | first_reach
    timed_out = active & ~reached & ~advance & (subgoal_steps >= config.timeout_steps)

    subgoal = state.subgoal + advance.astype(xp.int32)
    finished = advance & (subgoal >= num_subgoals)
    new_issue = (advance & ~finished) | rearm
    was_searching = is_searching(state.mission, xp)
    searching = active & is_searching(mission, xp)
    new_search = searching & (~was_searching | ~state.same)
    zero = xp.zeros_like(success_streak)
    next_state = ExecutorState(
        subgoal=subgoal,
        same=active & ~new_issue,
        mission=mission,
        search=search,
        subgoal_steps=xp.where(advance, zero, subgoal_steps),
        success_streak=xp.where(advance | rearm, zero, success_streak),
        rearm_streak=xp.where(rearm, zero, rearm_streak),
        reached=reached & ~advance,
        done=state.done | finished | timed_out,
        failed=state.failed | timed_out,
    )
    events = StepEvents(
        succeeded=first_reach,
        timed_out=timed_out,
        rearmed=rearm,
        nonfinite=nonfinite & active,
        invalid_state=invalid & active,
        searching=searching,
        new_search=new_search,
    )
    return next_state, command, events
