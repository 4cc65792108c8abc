"""The thesis's own results, transcribed, for the report to set ours beside.

Only numbers printed in the thesis are here (J. R. Chen, 2001; the section of each is named),
never ours. Derived figures (how many normals within 0.02, how many paths are distinct) are
computed from these by the functions below, the same way the report computes ours.
"""

from __future__ import annotations

import numpy as np

#: §2.5 / Table 5.1: six demonstrations of the spindle-assembly task.
DEMONSTRATIONS = 6

#: Fig. 3.1: the states of A (demonstrated states) with their constraint set estimates.
FIG_3_1_STATES = 35

#: Table 3.2: true constraints and the estimates the gnm-process gave each.
TABLE_3_2 = {
    "h-3": ["bev-1"], "i-4": ["bev-2"], "j-3": ["bev-9"], "b-10": ["hve-2"], "a-11": ["hve-5", "hve-13"],
    "d-13": ["bve-1"], "d-16": ["bve-2"], "c-15": ["bve-3"], "d-17": ["bve-4"], "d-14": ["bve-12"],
    "e-1": ["hev-5"], "f-6": ["hev-1"], "g-1": ["hev-8"], "b-8": ["hve-1", "hve-3"],
}

#: Table 3.3: per C-surface c_m*, its label, the estimated (ê, f̂) and the true (e, f): the unit
#: normal of the contact edge. Row c15's true values look shifted (THESIS-NOTES); its true
#: normal is taken as its neighbours' (0, -1).
TABLE_3_3_NORMALS = {
    "c1 bev-1": ((0.019, -0.998), (0, 1)), "c2 bev-2": ((0.992, 0.127), (1, 0)),
    "c3 bev-9": ((0.730, 0.634), (0, 1)), "c4 bve-1": ((-0.972, 0.234), (-1, 0)),
    "c5 bve-2": ((0.033, 0.999), (0, 1)), "c6 bve-3": ((0.996, 0.088), (1, 0)),
    "c7 bve-4": ((-0.997, 0.079), (-1, 0)), "c8 bve-12": ((0.001, 0.996), (0, 1)),
    "c9 hev-2": ((0.019, -0.998), (0, -1)), "c10 hev-5": ((-0.999, -0.105), (-1, 0)),
    "c11 hev-8": ((-0.985, -0.120), (-1, 0)), "c12 hve-1": ((0.157, -0.988), (0, -1)),
    "c13 hve-2": ((0.009, -0.997), (0, -1)), "c14 hve-3": ((0.084, -0.996), (0, -1)),
    "c15 hve-5": ((0.084, -0.996), (0, -1)), "c16 hve-13": ((-0.980, 0.259), (-1, 0)),
}

#: Table 4.1: (number, state, demonstrated, noise removed: "yes" / "no" / "no noise" / None for
#: undemonstrated, obstacle-free).
TABLE_4_1 = [
    (1, 2, True, "no noise", True), (2, 5, True, "yes", True), (3, 75, True, "no noise", True),
    (4, 6, True, "no noise", True), (5, 7, True, "no", True), (6, 8, False, None, True),
    (7, 54, True, "no noise", True), (8, 47, True, "no noise", True), (9, 2, True, "yes", True),
    (10, 21, True, "yes", True), (11, 29, True, "no noise", True), (12, 28, True, "no noise", True),
    (13, 9, True, "no", True), (14, 65, True, "no noise", True), (15, 55, True, "no noise", True),
    (16, 54, True, "yes", True), (17, 21, False, None, True), (18, 27, True, "no noise", True),
    (19, 8, False, None, True), (20, 8, True, "yes", True), (21, 38, False, None, True),
    (22, 77, True, "no", True), (23, 43, True, "no noise", True), (24, 47, True, "no noise", True),
    (25, 21, False, None, True), (26, 30, True, "no noise", True), (27, 11, True, "no", True),
    (28, 66, True, "no noise", True), (29, 61, True, "no noise", True), (30, 56, True, "no", True),
    (31, 49, True, "no noise", True), (32, 79, True, "no noise", True), (33, 47, True, "no noise", True),
]

#: §4.3.8 / Fig. 4.8: P(t) number 20 (state 8, 27 → 38) had 62 % of its demonstrated length.
FIG_4_8_COMMAND = 20
FIG_4_8_LENGTH_RATIO = 0.62

#: Table 5.1: the demonstrator's head-insertion strategies, which reached the goal through different states.
TABLE_5_1_HEAD_INSERTION_STRATEGIES = 3

#: Fig. 5.1: the event path selected per emphasis (reliability and demonstrations coincide).
FIG_5_1 = {
    "time": [2, 5, 75, 6, 7, 8, 54, 47, 1],
    "reliability": [2, 21, 29, 28, 9, 65, 60, 55, 54, 47, 1],
    "effort": [2, 21, 27, 8, 54, 47, 1],
    "demonstrations": [2, 21, 29, 28, 9, 65, 60, 55, 54, 47, 1],
    "even": [2, 21, 27, 8, 38, 77, 43, 47, 1],
}

#: Table 5.2: ten attempts per path on the robot: (successes, trials, execution time [s],
#: computation time [s]); "avoided" is the thesis's delayed path (demonstrated once, in D5).
TABLE_5_2_ROWS = {
    "time": (6, 10, 34.3, 1.04),
    "reliability": (10, 10, 52.7, 1.29),     # "Reliab./N.Dems.": one row for both presets
    "effort": (7, 10, 39.1, 0.81),
    "even": (8, 10, 42.0, 1.12),
    "avoided": (8, 10, 69.6, 1.51),
}
#: Each preset's row of Table 5.2.
TABLE_5_2 = {**TABLE_5_2_ROWS, "demonstrations": TABLE_5_2_ROWS["reliability"]}

#: §5.4.2: why the time path failed on the robot (its four failures).
TABLE_5_2_TIME_FAILURES = ("three of four: state 8 → 9, the spindle head touching the side of the left support's "
                           "rebate; one: state 2 → 4, the head clipping the front edge of that rebate on its way")
TABLE_5_2_AVOIDED_PATH = [2, 21, 30, 11, 66, 61, 56, 49, 78, 79, 48, 47, 1]
#: The one demonstration of the delayed path.
TABLE_5_2_AVOIDED_DEMONSTRATION = "D5"


def table_5_2_fastest() -> tuple[str, float]:
    """The path of Table 5.2 with the shortest execution time, and that time [s]."""
    name = min(TABLE_5_2_ROWS, key=lambda k: TABLE_5_2_ROWS[k][2])
    return name, TABLE_5_2_ROWS[name][2]


def table_5_2_success(name: str) -> float:
    """The share of Table 5.2's attempts on path ``name`` that succeeded."""
    successes, trials = TABLE_5_2[name][:2]
    return successes / trials

#: §5.4.2: the process monitor (Hovland and McCarragher's MLP) recognised 95 % of events/samples.
PROCESS_MONITOR_ACCURACY = 0.95


def normal_error(estimate, truth) -> float:
    """``|n̂ − n|`` of two 2-vectors, whichever sign the estimate has (TLS fixes no sign)."""
    a, b = np.asarray(estimate, float), np.asarray(truth, float)
    a = a / np.linalg.norm(a)
    return float(min(np.linalg.norm(a - b), np.linalg.norm(a + b)))


def table_3_3_normals_within(tolerance: float = 0.02) -> tuple[int, int]:
    """How many of Table 3.3's estimated normals lie within ``tolerance`` of its true ones."""
    errors = [normal_error(e, t) for e, t in TABLE_3_3_NORMALS.values()]
    return sum(err <= tolerance for err in errors), len(errors)


def table_3_2_consistent() -> tuple[int, int]:
    """True constraints given one estimate throughout, of all of Table 3.2's."""
    return sum(len(v) == 1 for v in TABLE_3_2.values()), len(TABLE_3_2)


def fig_5_1_distinct_paths() -> int:
    return len({tuple(p) for p in FIG_5_1.values()})
