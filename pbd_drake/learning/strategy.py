"""Task-level strategy selection (thesis Chapter 5): least-cost event paths through ``A_D``.

A task-level strategy is a sequence of events (§5.2); the event path planner picks, among the
demonstrated events only, the sequence from the free state to the goal with the least total
cost (§5.3.2) under the user's weights of the four cost areas. The parts, each in its module
and all importable from here:

- :mod:`.cost_weights`: the areas, the weights of eq. 5.5 and the presets;
- :mod:`.automaton`: ``A_D`` with the costs of eqs. 5.1–5.4, built from the demonstrations'
  state sequences or read back from a file;
- this module: :func:`select_path` (the least-cost path, Dijkstra's algorithm) and the control
  route no preset selected (:func:`avoided_route`);
- :mod:`.selectable_paths`: which paths any weights can select.
"""

from __future__ import annotations

from dataclasses import dataclass

import networkx as nx

from ..errors import InputError
from .automaton import COST_LENGTH_UNIT, Automaton, EventArc, build_automaton, path_commands
from .cost_weights import AREAS, PRESETS, TIE_BREAK, Weights
from .selectable_paths import Selectable, SelectablePath, selectable_paths

__all__ = [
    "AREAS", "COST_LENGTH_UNIT", "PRESETS", "TIE_BREAK", "Automaton", "AvoidedRoute", "EventArc", "EventPath",
    "Selectable", "SelectablePath", "StrategyError", "Weights", "avoided_route", "build_automaton", "loop_erased",
    "path_commands", "select_path", "select_presets", "selectable_paths",
]


class StrategyError(InputError):
    """No event path: the goal is not reachable from the start in ``A_D``."""


@dataclass(frozen=True)
class EventPath:
    """A desired event path ``σ``.

    Attributes
    ----------
    states : list of int
        From the start to the goal; the events are consecutive pairs.
    costs : dict of area → float
        Raw cost per area summed along the path (predicted performance).
    total : float
        Sum of ``C_k`` (eq. 5.5) under the weights that selected it.
    """

    states: list[int]
    costs: dict[str, float]
    total: float

    @property
    def events(self) -> list[tuple[int, int]]:
        return list(zip(self.states[:-1], self.states[1:], strict=True))


#: Simple paths :func:`select_path` tries, cheapest first, for one that makes no blocked pass.
MAX_PATHS_TRIED = 10_000


def select_path(automaton: Automaton, weights: Weights, start: int | None = None,
                goal: int | None = None, arcs=None) -> EventPath:
    """The least-cost event path from ``start`` to ``goal`` (default: the automaton's) that makes
    none of the automaton's blocked passes (:attr:`Automaton.blocked`); with ``arcs`` (a
    collection of ``(source, target)``), only through those events of ``A_D`` (e.g. the ones a
    skill holds a command for)."""
    start = automaton.start if start is None else start
    goal = automaton.goal if goal is None else goal
    if not any(weights.as_dict()[a] > 0 for a in automaton.areas):
        raise StrategyError(f"the weights {weights.as_dict()} put nothing on the areas with data "
                            f"({', '.join(automaton.areas)})")
    g = automaton.graph(weights)
    if arcs is not None:
        g = g.edge_subgraph([e for e in g.edges if e in set(arcs)]).copy()
        g.add_nodes_from([start, goal])
    for s in (start, goal):
        if s not in g:
            raise StrategyError(f"state {s} is not in the demonstrated automaton")
    try:
        states = nx.dijkstra_path(g, start, goal, weight="cost")
    except nx.NetworkXNoPath:
        raise StrategyError(f"no demonstrated event path from state {start} to state {goal}"
                            + (" through the events given" if arcs is not None else "")) from None
    from_start = start == automaton.start
    if automaton.blocks(states, from_start):  # the next cheapest simple paths, until one makes no blocked pass
        for n, states in enumerate(nx.shortest_simple_paths(g, start, goal, weight="cost")):
            if not automaton.blocks(states, from_start):
                break
            if n >= MAX_PATHS_TRIED:
                states = None
                break
        else:
            states = None
        if states is None:
            raise StrategyError(f"no demonstrated event path from state {start} to state {goal} that makes none "
                                f"of the {len(automaton.blocked)} passes without a command")
    total = float(sum(g.edges[e]["cost"] for e in zip(states[:-1], states[1:], strict=True)))
    return EventPath([int(s) for s in states], automaton.path_costs(states), total)


def select_presets(automaton: Automaton, presets: dict[str, Weights] | None = None) -> dict[str, EventPath]:
    """:func:`select_path` for each preset (default :data:`PRESETS`)."""
    return {name: select_path(automaton, w) for name, w in (presets or PRESETS).items()}


def loop_erased(sequence) -> list[int]:
    """A demonstration's state sequence with its loops cut out (chronological loop erasure).

    Revisiting a state drops everything since its first visit, so the result is a simple
    path made of the demonstration's own events.
    """
    out: list[int] = []
    for s in sequence:
        s = int(s)
        if s in out:
            del out[out.index(s) + 1:]
        else:
            out.append(s)
    return out


@dataclass(frozen=True)
class AvoidedRoute:
    """The control strategy: a demonstrated route that no preset selected (thesis Table 5.2's "delayed").

    Attributes
    ----------
    demonstration : str
        The demonstration whose route (loops cut out, :func:`loop_erased`) this is.
    path : EventPath
        Its states with the raw costs per area; ``total`` is its eq. 5.5 cost under even weights.
    """

    demonstration: str
    path: EventPath


def avoided_route(automaton: Automaton, routes: dict[str, list[int]], selected,
                  feasible=None) -> AvoidedRoute | None:
    """Of the demonstrated ``routes`` (name → state sequence, loops cut out here) that reach the
    goal from the start and differ from every ``selected`` path, the one with the highest cost
    under even weights: the strategy the framework most clearly rejects, run as a control as the
    thesis ran its delayed path (§5.4.2). ``feasible(states)``, if given, must also hold (e.g.
    every state on it can have a command planned). ``None`` when no route qualifies.
    """
    even = PRESETS["even"]
    chosen = {tuple(p) for p in selected}
    best = None
    for name, sequence in routes.items():
        route = loop_erased(sequence)
        if route[0] != automaton.start or route[-1] != automaton.goal or tuple(route) in chosen:
            continue
        if feasible is not None and not feasible(route):
            continue
        total = float(sum(automaton.overall_cost(automaton.arcs[e], even)
                          for e in zip(route[:-1], route[1:], strict=True)))
        if best is None or total > best.path.total:
            best = AvoidedRoute(name, EventPath(route, automaton.path_costs(route), total))
    return best
