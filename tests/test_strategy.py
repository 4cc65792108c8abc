"""Chapter 5 strategy selection: costs of eqs. 5.1-5.5, least-cost paths, the claims of §5.4.1."""

import networkx as nx
import numpy as np
import pytest

from pbd_drake.demonstration.recording import load_recordings
from pbd_drake.errors import InputError
from pbd_drake.learning.partial_cspace import learn_cspace
from pbd_drake.learning.paths import demonstration_spans
from pbd_drake.learning.pipeline import automaton_from
from pbd_drake.learning.strategy import (PRESETS, Automaton, StrategyError, Weights, avoided_route, build_automaton,
                                         loop_erased, path_commands, select_path, select_presets,
                                         selectable_paths)

MM = 1e-3


@pytest.fixture(scope="module")
def bundled():
    recordings = load_recordings()
    cspace = learn_cspace(recordings)
    return automaton_from(cspace, demonstration_spans(recordings, cspace.thesis.numbered.states))


def brute_force(automaton: Automaton, weights: Weights):
    g = automaton.graph(weights)
    best = min(nx.all_simple_paths(g, automaton.start, automaton.goal),
               key=lambda p: sum(g.edges[e]["cost"] for e in zip(p[:-1], p[1:], strict=True)))
    return sum(g.edges[e]["cost"] for e in zip(best[:-1], best[1:], strict=True))


def test_presets_are_least_cost_paths_on_the_bundled_automaton(bundled):
    assert len(bundled.states) > 40 and bundled.areas == ("time", "reliability", "effort", "demonstrations")
    for name, w in {**PRESETS, "lopsided": Weights(0.3, 2.0, 0.0, 0.5)}.items():
        path = select_path(bundled, w)
        assert path.states[0] == bundled.start and path.states[-1] == bundled.goal
        assert all(e in bundled.arcs for e in path.events), name
        assert path.total == pytest.approx(brute_force(bundled, w), rel=1e-12), name


def test_costs_follow_the_equations():
    # two demonstrations: 1-2-3-4 and 1-2-1-3-4 (the event 1->2 twice, a loop back)
    seqs = [[1, 2, 3, 4], [1, 2, 1, 3, 4]]
    lengths = [[10 * MM, 20 * MM, 30 * MM, 0], [30 * MM, 5 * MM, 40 * MM, 10 * MM, 0]]
    A = build_automaton(seqs, lengths=lengths, dofs={1: 4, 2: 3, 3: 1, 4: 0}, task_dof=4)
    a12 = A.arcs[(1, 2)]
    assert a12.count == 2 and a12.mean_length == pytest.approx(20 * MM)
    assert a12.costs["time"] == pytest.approx(20.0)                       # eq. 5.1, in mm
    # state 1 neighbours 2 and 3 (either direction): S = 2
    assert a12.costs["reliability"] == pytest.approx(4 * 20.0 * 2 + 1)   # eq. 5.2
    assert a12.costs["effort"] == 1.0                                    # eq. 5.3
    assert A.arcs[(2, 3)].costs["demonstrations"] == (2 - 1) ** 4 + 1     # eq. 5.4, N_max = 2
    assert a12.costs["demonstrations"] == 1.0
    assert A.arcs[(3, 4)].costs["reliability"] == pytest.approx(1 * 20.0 * 3 + 1)  # 3 neighbours 1, 2, 4


def test_time_prefers_the_short_direct_route():
    seqs = [[1, 2, 9], [1, 3, 4, 9]]
    lengths = [[100 * MM, 100 * MM, 0], [40 * MM, 40 * MM, 40 * MM, 0]]
    A = build_automaton(seqs, lengths=lengths, dofs={1: 4, 2: 3, 3: 3, 4: 3})
    assert select_path(A, PRESETS["time"]).states == [1, 3, 4, 9]
    assert select_path(A, PRESETS["effort"]).states == [1, 2, 9]


def test_reliability_prefers_moving_in_low_dof_states():
    # route a moves far in the free state (dof 4); route b gets into a 1-DOF state early and moves there
    seqs = [[1, 2, 9], [1, 3, 9]]
    lengths = [[50 * MM, 10 * MM, 0], [10 * MM, 60 * MM, 0]]
    A = build_automaton(seqs, lengths=lengths, dofs={1: 4, 2: 3, 3: 1})
    assert select_path(A, PRESETS["time"]).states == [1, 2, 9]
    assert select_path(A, PRESETS["reliability"]).states == [1, 3, 9]


def test_effort_takes_the_fewest_events():
    seqs = [[1, 2, 3, 4, 9], [1, 5, 9]]
    lengths = [[1 * MM] * 5, [80 * MM, 80 * MM, 0]]
    A = build_automaton(seqs, lengths=lengths, dofs={s: 2 for s in (1, 2, 3, 4, 5)})
    assert select_path(A, PRESETS["time"]).states == [1, 2, 3, 4, 9]
    assert select_path(A, PRESETS["effort"]).states == [1, 5, 9]


def test_demonstrations_copies_what_was_shown_often():
    seqs = [[1, 2, 9]] * 3 + [[1, 3, 9]]
    lengths = [[30 * MM, 30 * MM, 0]] * 3 + [[5 * MM, 5 * MM, 0]]
    A = build_automaton(seqs, lengths=lengths, dofs={1: 4, 2: 2, 3: 2})
    assert select_path(A, PRESETS["time"]).states == [1, 3, 9]
    assert select_path(A, PRESETS["demonstrations"]).states == [1, 2, 9]


def test_plain_sequences_leave_out_areas_without_data():
    A = build_automaton([[1, 2, 9], [1, 3, 4, 9], [1, 3, 4, 9]])
    assert A.areas == ("effort", "demonstrations")
    path = select_path(A, Weights(5.0, 5.0, 1.0, 0.0))  # time and reliability weights have nothing to act on
    assert path.states == [1, 2, 9] and set(path.costs) == {"effort", "demonstrations"}
    assert select_path(A, PRESETS["demonstrations"]).states == [1, 3, 4, 9]
    with pytest.raises(StrategyError, match="nothing on the areas with data"):
        select_path(A, Weights(1.0, 1.0, 0.0, 0.0))
    A2 = build_automaton([[1, 2, 9]], lengths=[[1 * MM, 1 * MM, 0]])  # lengths without DOFs: no reliability
    assert A2.areas == ("time", "effort", "demonstrations")


def test_round_trip_and_presets():
    A = build_automaton([[1, 2, 9], [1, 3, 9]], lengths=[[1 * MM, 2 * MM, 0], [3 * MM, 1 * MM, 0]],
                        dofs={1: 4, 2: 1, 3: 2})
    assert Automaton.from_dict(A.to_dict()) == A
    assert set(select_presets(A)) == {"time", "reliability", "effort", "demonstrations", "even"}
    assert path_commands([1, 3, 9]) == [(1, None, 3), (3, 1, 9)]
    assert loop_erased([2, 78, 2, 13, 5, 916, 5, 1203, 1]) == [2, 13, 5, 1203, 1]


def test_bad_input():
    with pytest.raises(StrategyError, match="no demonstrated event path from state 1 to state 7"):
        select_path(build_automaton([[1, 2, 9], [7, 1]], start=1, goal=9), PRESETS["even"], goal=7)
    with pytest.raises(StrategyError, match="state 5 is not in"):
        select_path(build_automaton([[1, 2, 9]]), PRESETS["even"], goal=5)
    with pytest.raises(InputError, match="repeats state 2"):
        build_automaton([[1, 2, 2, 9]])
    with pytest.raises(InputError, match="dofs lack states \\[2\\]"):
        build_automaton([[1, 2, 9]], lengths=[[0, 0, 0]], dofs={1: 4})
    with pytest.raises(InputError, match="--weights: expected four numbers"):
        Weights.parse("1,2")
    with pytest.raises(InputError, match="--weights: expected four numbers"):
        Weights.parse("1,a,0,0")
    with pytest.raises(InputError, match="--weights: weights must be"):
        Weights.parse("0,0,0,0")
    with pytest.raises(InputError, match="--weights: weights must be"):
        Weights.parse("1,-1,0,0")
    assert Weights.parse(" 1, 0.5 ,0,2") == Weights(1.0, 0.5, 0.0, 2.0)


def test_the_avoided_route_is_the_costliest_unselected_demonstrated_route():
    """Table 5.2's control: a demonstrated route (loops cut out) no preset selected, the costliest under even
    weights; one that cannot be planned (``feasible``) or that a preset took is skipped."""
    seqs = {"D1": [1, 2, 9], "D2": [1, 3, 4, 9], "D3": [1, 3, 5, 3, 4, 6, 9], "D4": [1, 2, 7],
            "D5": [1, 3, 5, 4, 9]}
    lengths = [[100 * MM, 100 * MM, 0], [40 * MM, 40 * MM, 40 * MM, 0],
               [40 * MM, 10 * MM, 10 * MM, 40 * MM, 40 * MM, 80 * MM, 0], [100 * MM, 10 * MM, 0],
               [40 * MM, 60 * MM, 60 * MM, 40 * MM, 0]]
    A = build_automaton(list(seqs.values()), lengths=lengths, dofs={s: 3 for s in range(1, 10)}, start=1, goal=9)
    chosen = [select_path(A, w).states for w in PRESETS.values()]
    a = avoided_route(A, seqs, chosen)
    assert a.demonstration == "D3" and a.path.states == [1, 3, 4, 6, 9]            # loops cut, D4 misses the goal
    assert a.path.costs == A.path_costs([1, 3, 4, 6, 9])
    assert tuple(a.path.states) not in {tuple(c) for c in chosen}
    second = avoided_route(A, seqs, chosen, feasible=lambda states: 6 not in states)
    assert second.demonstration == "D5" and second.path.states == [1, 3, 5, 4, 9]
    assert avoided_route(A, {"D2": seqs["D2"]}, [[1, 3, 4, 9]]) is None            # every route was selected


def test_selectable_paths_are_exactly_those_some_weights_select():
    # three routes, each cheapest in one area, and a fourth that another route beats everywhere
    seqs = [[1, 2, 9], [1, 3, 4, 9], [1, 5, 6, 7, 9], [1, 3, 4, 9], [1, 8, 9]]
    lengths = [[90 * MM, 90 * MM, 0], [20 * MM, 20 * MM, 20 * MM, 0], [40 * MM, 1 * MM, 1 * MM, 1 * MM, 0],
               [20 * MM, 20 * MM, 20 * MM, 0], [95 * MM, 95 * MM, 0]]
    dofs = {1: 4, 2: 3, 3: 3, 4: 3, 5: 1, 6: 1, 7: 1, 8: 3}
    A = build_automaton(seqs, lengths=lengths, dofs=dofs)
    sel = selectable_paths(A)
    assert sel.complete and sel.simple_paths == 4
    found = {tuple(p.states) for p in sel.paths}
    assert found == {(1, 2, 9), (1, 3, 4, 9), (1, 5, 6, 7, 9)}      # 1-8-9 is dominated by 1-2-9
    for p in sel.paths:                                            # each witness selects its own path
        assert select_path(A, p.weights).states == p.states and p.margin > 0
        assert sum(p.weights.as_tuple()) == pytest.approx(1.0)
    # and sampled weights never select anything else
    rng = np.random.default_rng(0)
    for _ in range(300):
        w = Weights(*(rng.dirichlet(np.ones(4)) * 10 ** rng.uniform(-3, 3, 4)))
        assert tuple(select_path(A, w).states) in found


def test_the_presets_stay_within_the_selectable_paths(bundled):
    sel = selectable_paths(bundled)
    found = {tuple(p.states) for p in sel.paths}
    assert sel.complete and 1 <= len(found) < sel.simple_paths
    for name, w in PRESETS.items():
        assert tuple(select_path(bundled, w).states) in found, name


def test_a_blocked_pass_is_avoided_by_the_next_cheapest_path_and_kept_in_files():
    from dataclasses import replace

    seqs = [[1, 2, 9], [1, 3, 4, 9], [5, 3, 2, 9]]
    lengths = [[100 * MM, 100 * MM, 0], [40 * MM, 40 * MM, 40 * MM, 0], [10 * MM, 10 * MM, 10 * MM, 0]]
    A = build_automaton(seqs, lengths=lengths, dofs={1: 4, 2: 3, 3: 3, 4: 3, 5: 3}, start=1, goal=9)
    assert select_path(A, PRESETS["time"]).states == [1, 3, 2, 9]
    # no command in 3 from 1 to 2: the time path is the next cheapest one, through 4
    B = replace(A, blocked=frozenset({(3, 1, 2)}))
    assert select_path(B, PRESETS["time"]).states == [1, 3, 4, 9]
    assert B.blocks([1, 3, 2, 9]) == [(3, 1, 2)] and B.blocks([3, 2, 9], from_start=False) == []
    # planned from state 3 (its way in unknown), the pass is not judged
    assert select_path(B, PRESETS["time"], start=3).states == [3, 2, 9]
    assert Automaton.from_dict(B.to_dict()) == B
    assert Automaton.from_dict({k: v for k, v in A.to_dict().items() if k != "blocked"}) == A   # older files
    with pytest.raises(InputError, match=r"blocked\[0\]"):
        Automaton.from_dict({**B.to_dict(), "blocked": [[3, 1]]})
    # every way blocked: a clear error
    with pytest.raises(StrategyError, match="passes without a command"):
        select_path(replace(A, blocked=frozenset({(1, None, 2), (1, None, 3)})), PRESETS["time"])
