"""LOVON's labelling rules: one vectorised function, the single source of truth.

The synthetic dataset, the navigation env's teacher and the runtime all call
:func:`apply_rules`. It runs on NumPy arrays and, unchanged, inside ``jax.jit`` on
``jax.numpy`` arrays (pass ``xp``).

Numbers enter as integer hundredths ("centi" units), exactly the two decimals the
L2MM reads in its text input, so a threshold comparison can never flip between
float32 and float64 or between the text and the label.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

MISSION_STATES = ("success", "searching_1", "searching_0", "running")
SEARCH_STATES = ("had_searching_1", "had_searching_0")
SUCCESS, SEARCHING_1, SEARCHING_0, RUNNING = range(4)
HAD_SEARCHING_1, HAD_SEARCHING_0 = range(2)

MIN_CONFIDENCE_C = 10  # a detection counts from confidence 0.10
CENTRE_C = 50  # the image centre, 0.50
OFF_CENTRE_C = 25  # |cx - 0.5| > 0.25 keeps a search turning
SEARCH_YAW_RATE = 0.3  # rad/s while searching
CENTRING_GAIN = 2.0  # wz = -gain * (cx - 0.5) while running
FOLLOW_SEARCH_YAW_RATE = 0.6  # rad/s: the follow teacher's search turn, twice the rules'
TEACHERS = ("rules", "follow")  # who labels: LOVON's rules, or the rules with follow_departures


class RuleLabels(NamedTuple):
    """What the rules say for a batch of inputs.

    Attributes:
        motion: [..., 3] float32 (vx m/s, vy m/s, wz rad/s), from the INPUT state.
        mission_state: [...] int32 next mission state (index into MISSION_STATES).
        search_state: [...] int32 next search state (index into SEARCH_STATES).
        rule: [...] int32 the rule that decided the states (index into RULE_NAMES).
    """

    motion: Any
    mission_state: Any
    search_state: Any
    rule: Any


RULE_NAMES = (
    "1 new instruction: search left",
    "2 success holds",
    "3 lost while running (had_searching_1): search right",
    "4 searching_0 goes on",
    "5 lost while running (had_searching_0): search left",
    "6 searching_1 goes on",
    "7 target reached: success",
    "7 target off-centre: keep turning",
    "7 target seen: run",
    "8 nothing applies: keep states",
)


def to_centi(x, xp=np):
    """Quantises a value to integer hundredths (round half to even), as printed."""
    return xp.round(xp.asarray(x) * 100).astype(xp.int32)


def centring_turn(cx_c, xp=np):
    """The running state's yaw rate, −2·(cx − 0.5) rad/s, for a box centre in hundredths."""
    return (-CENTRING_GAIN * (xp.asarray(cx_c) - CENTRE_C)).astype(xp.float32) / 100


def motion_from_state(mission_in, speed_c, cx_c, xp=np):
    """Motion label of the INPUT mission state.

    running → [v, 0, −2·(cx − 0.5)]; searching_1 → [0, 0, +0.3];
    searching_0 → [0, 0, −0.3]; success → [0, 0, 0].
    """
    running = mission_in == RUNNING
    zero = xp.zeros(xp.shape(mission_in), xp.float32)
    vx = xp.where(running, xp.asarray(speed_c).astype(xp.float32) / 100, zero)
    wz = xp.where(running, centring_turn(cx_c, xp), zero)
    wz = xp.where(mission_in == SEARCHING_1, xp.float32(SEARCH_YAW_RATE), wz)
    wz = xp.where(mission_in == SEARCHING_0, xp.float32(-SEARCH_YAW_RATE), wz)
    return xp.stack([vx, zero, wz], axis=-1)


def apply_rules(
    *,
    same,
    target_detected,
    conf_c,
    cx_c,
    w_c,
    h_c,
    w_threshold_c,
    h_threshold_c,
    speed_c,
    mission_in,
    search_in,
    xp=np,
) -> RuleLabels:
    """Labels a batch with LOVON's rules (DESIGN.md), first matching rule wins.

    Args:
        same: [...] bool, previous instruction text equals the current one.
        target_detected: [...] bool, the detector reports the target class (False
            is NULL; a detection of another class counts as NULL).
        conf_c, cx_c, w_c, h_c: [...] int, confidence, box centre x, box width and
            height in hundredths (0 on NULL).
        w_threshold_c, h_threshold_c: [...] int, the target class's thresholds in
            hundredths.
        speed_c: [...] int, the instruction's speed in hundredths of m/s.
        mission_in: [...] int, the input mission state.
        search_in: [...] int, the input search state.
        xp: the array namespace, ``numpy`` or ``jax.numpy``.

    Returns:
        RuleLabels with the motion vector and the next states.
    """
    m, s = mission_in, search_in
    null = ~target_detected
    had_1, had_0 = s == HAD_SEARCHING_1, s == HAD_SEARCHING_0
    seen = target_detected & (conf_c >= MIN_CONFIDENCE_C)
    reached = seen & (w_c >= w_threshold_c) & (h_c >= h_threshold_c)
    searching = (m == SEARCHING_1) | (m == SEARCHING_0)
    keep_turning = searching & (xp.abs(cx_c - CENTRE_C) > OFF_CENTRE_C)
    # (condition, next mission state, next search state); None keeps the input.
    rules = (
        (~same, SEARCHING_1, HAD_SEARCHING_1),
        (same & (m == SUCCESS), SUCCESS, HAD_SEARCHING_1),
        ((m == RUNNING) & had_1 & null, SEARCHING_0, HAD_SEARCHING_0),
        ((m == SEARCHING_0) & had_0 & null, SEARCHING_0, HAD_SEARCHING_0),
        ((m == RUNNING) & had_0 & null, SEARCHING_1, HAD_SEARCHING_1),
        ((m == SEARCHING_1) & had_1 & null, SEARCHING_1, HAD_SEARCHING_1),
        (reached, SUCCESS, HAD_SEARCHING_1),
        (seen & ~reached & keep_turning, None, None),
        (seen & ~reached & ~keep_turning, RUNNING, None),
    )
    mission_out, search_out, rule = _first_match(rules, m, s, xp)
    return RuleLabels(
        # Centring follows the target only: another class's box is NULL here too.
        motion=motion_from_state(m, speed_c, xp.where(target_detected, cx_c, 0), xp),
        mission_state=mission_out,
        search_state=search_out,
        rule=rule,
    )


def follow_departures(labels: RuleLabels, *, followed, seen, same, cx_c, mission_in, xp=np) -> RuleLabels:
    """The follow teacher: the rules' labels with four departures that keep a walking
    target in view, where ``followed`` (the instruction names a class that walks, a
    person). Each is a function of the L2MM's inputs (docs/navigation.md, "What an SR of
    0.95 takes"; applied to every target they cost the fixed ones, docs/finetune.md):

    * side memory: while running with the target in view, the search state names the box's
      side (``had_searching_1`` right of centre, so rule 3's search turns right), so a loss
      searches where the target went rather than alternating;
    * a search that sees the target off-centre turns towards it (rule 7 keeps its way);
    * searches turn at ``FOLLOW_SEARCH_YAW_RATE``;
    * in ``success`` with the target in view, the running centring turn (the rules stand).

    Args:
        labels: :func:`apply_rules`' labels of these inputs.
        followed: [...] bool, where the departures apply.
        seen: [...] bool, the target detected with a confidence the rules count.
        same, cx_c, mission_in: as for :func:`apply_rules`.
    """
    mission, search = labels.mission_state, labels.search_state
    right = cx_c > CENTRE_C
    side = xp.where(right, HAD_SEARCHING_1, HAD_SEARCHING_0)
    search = xp.where(followed & (mission == RUNNING) & seen, side, search)
    towards = followed & ((mission == SEARCHING_1) | (mission == SEARCHING_0)) & seen & same
    mission = xp.where(towards, xp.where(right, SEARCHING_0, SEARCHING_1), mission)
    search = xp.where(towards, xp.where(right, HAD_SEARCHING_0, HAD_SEARCHING_1), search)
    wz = labels.motion[..., 2]
    searching_in = (mission_in == SEARCHING_1) | (mission_in == SEARCHING_0)
    wz = xp.where(followed & searching_in, wz * (FOLLOW_SEARCH_YAW_RATE / SEARCH_YAW_RATE), wz)
    wz = xp.where(followed & (mission_in == SUCCESS) & seen, centring_turn(cx_c, xp), wz)
    motion = xp.concatenate([labels.motion[..., :2], wz[..., None].astype(labels.motion.dtype)], axis=-1)
    return labels._replace(motion=motion, mission_state=xp.asarray(mission).astype(xp.int32),
                           search_state=xp.asarray(search).astype(xp.int32))  # fmt: skip


def _first_match(rules, mission_in, search_in, xp):
    """Applies (condition, mission, search) rules so that the first match wins."""
    mission_out = xp.asarray(mission_in).astype(xp.int32)
    search_out = xp.asarray(search_in).astype(xp.int32)
    kept_mission, kept_search = mission_out, search_out
    rule = xp.full(xp.shape(mission_out), len(rules), xp.int32)
    # Walk from the lowest priority up, so the first matching rule writes last;
    # a rule that keeps a state writes the INPUT state, hiding lower rules.
    for index in reversed(range(len(rules))):
        condition, mission, search = rules[index]
        new_mission = kept_mission if mission is None else xp.int32(mission)
        new_search = kept_search if search is None else xp.int32(search)
        mission_out = xp.where(condition, new_mission, mission_out)
        search_out = xp.where(condition, new_search, search_out)
        rule = xp.where(condition, xp.int32(index), rule)
    return mission_out, search_out, rule
