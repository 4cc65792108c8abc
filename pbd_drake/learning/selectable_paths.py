"""Which of ``A_D``'s event paths any weights can select (beyond the thesis: a bound on what presets give).

Eq. 5.5 is linear in the weights, so whether some weights make a path the unique least-cost one
is a linear program per path (:func:`selectable_paths`).
"""

from __future__ import annotations

from dataclasses import dataclass

import networkx as nx
import numpy as np

from .automaton import Automaton
from .cost_weights import AREAS, Weights


@dataclass(frozen=True)
class SelectablePath:
    """An event path that some weights select: for them it is the unique least-cost path.

    Attributes
    ----------
    states : list of int
        From the start to the goal.
    costs : dict of area → float
        Raw cost per area summed along the path.
    weights : Weights
        A witness: weights (summing to 1 over the areas with data) under which this path's
        eq. 5.5 cost is lowest by the widest margin.
    margin : float
        Under ``weights``, how much cheaper (in normalised cost, ``Ĉa`` of eq. 5.5) this path
        is than the next cheapest path; ``inf`` when it is the only path.
    """

    states: list[int]
    costs: dict[str, float]
    weights: Weights
    margin: float


@dataclass(frozen=True)
class Selectable:
    """Which of ``A_D``'s event paths any choice of weights can select (:func:`selectable_paths`).

    Attributes
    ----------
    paths : list of SelectablePath
    simple_paths : int
        Start-to-goal simple paths compared (loops never lower a cost, so no least-cost
        path has one).
    complete : bool
        False when there were more than the enumeration limit; ``paths`` then covers only
        the paths enumerated.
    """

    paths: list[SelectablePath]
    simple_paths: int
    complete: bool


def selectable_paths(automaton: Automaton, limit: int = 20000, margin_tol: float = 1e-9) -> Selectable:
    """The event paths that some non-negative weights make the unique least-cost path.

    Eq. 5.5 is linear in the weights, so a path is selectable exactly when its vector of
    normalised area costs can be made strictly lowest by some weights on the simplex. For each
    path that no other path dominates, a linear program (scipy ``linprog``) finds the weights
    that maximise its lead over every other such path; a positive lead means some weights
    select it. This bounds what any set of presets can give: no weights select a path
    outside this list. Paths with equal cost vectors count once (the search picks one).
    """
    from itertools import islice

    from scipy.optimize import linprog

    g = automaton.graph()
    areas = list(automaton.areas)
    found = list(islice(nx.all_simple_paths(g, automaton.start, automaton.goal), limit + 1))
    complete = len(found) <= limit
    found = found[:limit]
    if not found:
        return Selectable([], 0, complete)
    arc_cost = {k: np.array([arc.costs[a] / automaton.scale[a] for a in areas]) for k, arc in automaton.arcs.items()}
    C = np.array([np.sum([arc_cost[e] for e in zip(p[:-1], p[1:], strict=True)], axis=0) for p in found])
    # one representative per cost vector
    _, first = np.unique(np.round(C, 9), axis=0, return_index=True)
    candidates = sorted(int(i) for i in first)
    # the non-dominated ones: a path can only be dominated by one with a smaller cost sum, and
    # then also by a non-dominated one, so each is checked against the front found so far
    front: list[int] = []
    for i in sorted(candidates, key=lambda k: (C[k].sum(), k)):
        ahead = C[front] if front else np.zeros((0, len(areas)))
        if not np.any(np.all(ahead <= C[i], axis=1) & np.any(ahead < C[i], axis=1)):
            front.append(i)
    out = []
    for i in front:
        others = [j for j in front if j != i]
        if not others:
            w, margin = np.full(len(areas), 1.0 / len(areas)), float("inf")
        else:
            # variables [w_1 .. w_A, t]: maximise t with w·(C_j − C_i) ≥ t for every other j
            D = C[others] - C[i]
            res = linprog(np.r_[np.zeros(len(areas)), -1.0],
                          A_ub=np.hstack([-D, np.ones((len(others), 1))]), b_ub=np.zeros(len(others)),
                          A_eq=np.r_[np.ones(len(areas)), 0.0][None, :], b_eq=[1.0],
                          bounds=[(0.0, None)] * len(areas) + [(None, None)], method="highs")
            if not res.success:
                continue
            w, margin = res.x[:len(areas)], float(res.x[-1])
        if margin > margin_tol:
            full = {a: 0.0 for a in AREAS}
            full.update({a: max(0.0, float(round(x, 12))) for a, x in zip(areas, w, strict=True)})
            out.append(SelectablePath([int(s) for s in found[i]], automaton.path_costs(found[i]),
                                      Weights(**full), margin))
    out.sort(key=lambda p: (len(p.states), p.states))
    return Selectable(out, len(found), complete)
