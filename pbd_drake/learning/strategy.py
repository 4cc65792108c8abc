"""Task-level strategy selection (thesis Chapter 5): the automaton ``A_D``, event costs, least-cost paths.

A task-level strategy is a sequence of events (§5.2); the event path planner picks, among the
demonstrated events only, the sequence from the free state to the goal with the least total
cost (§5.3.2). Each demonstrated event ``τ_k = (i1, i2)`` gets a cost in four areas:

=================  ==============================================  ========
area               cost of event ``k``                             eq.
=================  ==============================================  ========
time               ``Ct_k = L_av^k``                               5.1
reliability        ``Cr_k = dof(i1) · L_av^k · S(i1) + 1``         5.2
control effort     ``Ce_k = 1``                                    5.3
demonstrations     ``Cn_k = (N_max − N_k)^dof + 1``                5.4
=================  ==============================================  ========

``L_av^k`` is the mean C-space length of the demonstrated paths in ``i1`` that ended with the
event, ``dof(i1) = n − |Ω_i1|`` (THESIS-NOTES), ``S(i1)`` the number of states adjacent to
``i1`` in ``A_D`` (either direction: a state is physically reachable again from any state it
was demonstrated next to, footnote 2 of §5.3.2), ``N_k`` how often the event occurs in all the
demonstrations (every occurrence counts), ``dof`` the task's (4 here). Lengths enter the costs
in millimetres, the thesis's unit (its pose data were in mm): in metres, the ``+ 1`` of eq. 5.2,
meant only to keep costs positive, would outweigh ``dof · L · S`` and make the reliability
area count events like the effort area.

The overall cost (eq. 5.5) is ``C_k = Σ_a W_a · Ĉa_k``. The four areas have different units
(metres, metres, events, demonstrations^dof); so that equal weights mean an even emphasis,
each area's costs enter divided by their mean over ``A_D``'s arcs, ``Ĉa_k = Ca_k / mean(Ca)``.
With only one weight nonzero this gives the same path as the raw costs. Costs are positive,
so Dijkstra's algorithm (networkx) finds the same least-cost path as the thesis's
"double-sweep" search.

The functions run on plain state sequences; lengths and DOFs are optional, and an area
without its data (time and reliability need lengths, reliability needs DOFs) is left out.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from numbers import Integral

import networkx as nx
import numpy as np

from ..errors import InputError
from ..inputs import Fields, finite_float, integer

AREAS = ("time", "reliability", "effort", "demonstrations")

#: Lengths enter eqs. 5.1 and 5.2 in this unit [m] (millimetres, see the module docstring).
COST_LENGTH_UNIT = 1e-3


@dataclass(frozen=True)
class Weights:
    """``W_t, W_r, W_e, W_n`` of eq. 5.5 (non-negative, not all zero)."""

    time: float = 1.0
    reliability: float = 1.0
    effort: float = 1.0
    demonstrations: float = 1.0

    def __post_init__(self):
        values = self.as_tuple()
        if any(not np.isfinite(v) or v < 0 for v in values) or not any(values):
            raise InputError(f"weights must be finite, non-negative and not all zero, got {values}")

    def as_tuple(self) -> tuple[float, float, float, float]:
        return (self.time, self.reliability, self.effort, self.demonstrations)

    def as_dict(self) -> dict[str, float]:
        return dict(zip(AREAS, self.as_tuple(), strict=True))

    @classmethod
    def parse(cls, text: str, source: str = "--weights") -> "Weights":
        """``"t,r,e,n"`` → Weights, or an :class:`InputError` naming ``source``."""
        parts = [p.strip() for p in str(text).split(",")]
        try:
            values = [float(p) for p in parts]
        except ValueError:
            raise InputError(f"expected four numbers t,r,e,n, got {text!r}", source=source) from None
        if len(values) != 4:
            raise InputError(f"expected four numbers t,r,e,n, got {len(values)}", source=source)
        try:
            return cls(*values)
        except InputError as exc:
            raise InputError(exc.message, source=source) from None


#: Weight of the areas a preset does not emphasise: enough to break ties, too little to matter.
TIE_BREAK = 1e-3

#: The paths of thesis Fig. 5.1, plus one per remaining area: one area emphasised, or all evenly.
PRESETS: dict[str, Weights] = {
    "time": Weights(1.0, TIE_BREAK, TIE_BREAK, TIE_BREAK),
    "reliability": Weights(TIE_BREAK, 1.0, TIE_BREAK, TIE_BREAK),
    "effort": Weights(TIE_BREAK, TIE_BREAK, 1.0, TIE_BREAK),
    "demonstrations": Weights(TIE_BREAK, TIE_BREAK, TIE_BREAK, 1.0),
    "even": Weights(1.0, 1.0, 1.0, 1.0),
}


class StrategyError(InputError):
    """No event path: the goal is not reachable from the start in ``A_D``."""


@dataclass
class EventArc:
    """One demonstrated event ``(source, target)`` of ``A_D`` and its costs.

    Attributes
    ----------
    source, target : int
    count : int
        ``N_k``: occurrences over all demonstrations.
    lengths : list of float [m]
        C-space length of each demonstrated path in ``source`` that ended with this event
        (empty when lengths are not known).
    costs : dict of area → float
        The raw costs of eqs. 5.1–5.4 of the areas with data (time in mm).
    """

    source: int
    target: int
    count: int
    lengths: list[float] = field(default_factory=list)
    costs: dict[str, float] = field(default_factory=dict)

    @property
    def mean_length(self) -> float | None:
        """``L_av^k`` [m]."""
        return float(np.mean(self.lengths)) if self.lengths else None


@dataclass
class Automaton:
    """``A_D``: the demonstrated states and events, with the costs of each event.

    Attributes
    ----------
    arcs : dict of (source, target) → EventArc
    dofs : dict of state → int, or empty if unknown
    start, goal : int
    task_dof : int
        The exponent of eq. 5.4.
    areas : tuple of str
        The areas whose costs could be computed from the data given.
    scale : dict of area → float
        Mean raw cost of each area over the arcs (the normaliser of eq. 5.5).
    blocked : frozenset of (state, incoming, outgoing)
        Beyond the thesis: passes through a state that no command could be planned for
        (Chapter 4's failures, ``incoming`` ``None`` at the start): :func:`select_path` picks the
        least-cost path that makes none of them. Empty: every path of ``A_D`` is open, as in
        the thesis.
    """

    arcs: dict[tuple[int, int], EventArc]
    dofs: dict[int, int]
    start: int
    goal: int
    task_dof: int
    areas: tuple[str, ...]
    scale: dict[str, float]
    blocked: frozenset = frozenset()

    def blocks(self, states, from_start: bool = True) -> list[tuple]:
        """The blocked passes a state sequence makes (its first state's only ``from_start``: a
        path planned from a later state has an unknown way in)."""
        if not self.blocked:
            return []
        keys = path_commands(list(states))
        return [k for k in (keys if from_start else keys[1:]) if k in self.blocked]

    @property
    def states(self) -> list[int]:
        return sorted({s for arc in self.arcs for s in arc})

    def graph(self, weights: Weights | None = None) -> nx.DiGraph:
        """``A_D`` as a networkx graph; with ``weights``, each edge's ``cost`` is ``C_k`` (eq. 5.5)."""
        g = nx.DiGraph()
        g.add_nodes_from(self.states)
        for key, arc in self.arcs.items():
            attrs = {"count": arc.count, **arc.costs}
            if weights is not None:
                attrs["cost"] = self.overall_cost(arc, weights)
            g.add_edge(*key, **attrs)
        return g

    def overall_cost(self, arc: EventArc, weights: Weights) -> float:
        """``C_k`` of eq. 5.5 over the areas with data, each normalised by its mean."""
        w = weights.as_dict()
        return float(sum(w[a] * arc.costs[a] / self.scale[a] for a in self.areas))

    def path_costs(self, states: list[int]) -> dict[str, float]:
        """Raw cost per area summed along a state sequence (its events must be arcs)."""
        return {a: float(sum(self.arcs[(u, v)].costs[a] for u, v in zip(states[:-1], states[1:], strict=True)))
                for a in self.areas}

    # ----- files ----------------------------------------------------------------------
    def to_dict(self) -> dict:
        return {
            "start": self.start, "goal": self.goal, "task_dof": self.task_dof, "areas": list(self.areas),
            "dofs": {str(k): v for k, v in sorted(self.dofs.items())},
            "arcs": [{"source": a.source, "target": a.target, "count": a.count, "lengths": a.lengths,
                      "costs": a.costs} for a in self.arcs.values()],
            "blocked": [list(k) for k in sorted(self.blocked, key=lambda k: tuple(-1 if v is None else v for v in k))],
        }

    @classmethod
    def from_dict(cls, d: dict, source="(automaton)", prefix: str = "") -> "Automaton":
        """Inverse of :meth:`to_dict`; the costs are recomputed from the counts, lengths and DOFs.

        Every field is checked, and the areas must be those the data give (``time`` needs a length
        per occurrence of each event, ``reliability`` the DOF of every state an event leaves): an
        :class:`InputError` names ``source`` and the dotted field under ``prefix``.
        """
        from .cspace import state_id

        most_dof, most_count, longest = 16, 10 ** 6, 1e6   # (N_max − N_k)^dof of eq. 5.4 stays a float

        fields = Fields(source, prefix)
        fail, at = fields.fail, fields.at

        if not isinstance(d, dict):
            fail(f"expected an object, got {type(d).__name__}")
        missing = [k for k in ("start", "goal", "task_dof", "areas", "dofs", "arcs") if k not in d]
        if missing:
            fail(f"malformed (missing {', '.join(missing)})")
        for key, kind, name in (("areas", list, "a list"), ("dofs", dict, "an object"), ("arcs", list, "a list")):
            if not isinstance(d[key], kind):
                fail(f"expected {name}, got {type(d[key]).__name__}", key)
        areas = d["areas"]
        unknown = [a for a in areas if a not in AREAS]
        if unknown:
            fail(f"unknown area {unknown[0]!r} (known: {', '.join(AREAS)})", "areas")
        task_dof = integer(d["task_dof"], lo=0, hi=most_dof, **at("task_dof"))
        dofs = {}
        for k, v in d["dofs"].items():
            dofs[state_id(k, key=True, **at(f"dofs.{k}"))] = integer(v, lo=0, hi=task_dof, **at(f"dofs.{k}"))
        if len(dofs) != len(d["dofs"]):
            fail("a state is given twice", "dofs")
        arcs = {}
        for i, a in enumerate(d["arcs"]):
            w = f"arcs[{i}]"
            if not isinstance(a, dict) or any(k not in a for k in ("source", "target", "count", "lengths")):
                fail("expected an object with source, target, count and lengths", w)
            key = tuple(state_id(a[k], **at(f"{w}.{k}")) for k in ("source", "target"))
            if key[0] == key[1] or key in arcs:
                fail(f"event {key} {'does not change the state' if key[0] == key[1] else 'is given twice'}", w)
            count = integer(a["count"], lo=1, hi=most_count, **at(f"{w}.count"))
            if not isinstance(a["lengths"], list) or ("time" in areas and len(a["lengths"]) != count):
                fail(f"expected a list of lengths{f', one per occurrence ({count})' if 'time' in areas else ''}",
                     f"{w}.lengths")
            arcs[key] = EventArc(*key, count, [finite_float(x, lo=0.0, hi=longest, **at(f"{w}.lengths[{j}]"))
                                               for j, x in enumerate(a["lengths"])])
        if not arcs:
            fail("no event", "arcs")
        lacking = sorted({s for s, _ in arcs} - set(dofs))
        if "reliability" in areas and lacking:
            fail(f"the reliability area needs the DOF of every state an event leaves; none for {len(lacking)} "
                 f"(states {', '.join(map(str, lacking[:5]))}{', ...' if len(lacking) > 5 else ''})", "dofs")
        start, goal = (state_id(d[k], **at(k)) for k in ("start", "goal"))
        try:
            automaton = _with_costs(arcs, dofs, start, goal, task_dof, has_lengths="time" in areas)
        except InputError as exc:
            fail(exc.message, exc.field or "")
        if list(automaton.areas) != areas:
            fail(f"areas {areas} are not those the data give ({list(automaton.areas)})", "areas")
        blocked = d.get("blocked", [])  # files from before it have none
        if not isinstance(blocked, list):
            fail(f"expected a list, got {type(blocked).__name__}", "blocked")
        keys = set()
        for i, k in enumerate(blocked):
            if not isinstance(k, list) or len(k) != 3:
                fail("expected [state, incoming or null, outgoing]", f"blocked[{i}]")
            keys.add((state_id(k[0], **at(f"blocked[{i}][0]")),
                      None if k[1] is None else state_id(k[1], **at(f"blocked[{i}][1]")),
                      state_id(k[2], **at(f"blocked[{i}][2]"))))
        return replace(automaton, blocked=frozenset(keys))


def build_automaton(sequences, *, lengths=None, dofs: dict | None = None, task_dof: int = 4,
                    start: int | None = None, goal: int | None = None) -> Automaton:
    """``A_D`` from demonstrated state sequences.

    Parameters
    ----------
    sequences : list of list of int
        Each demonstration's visited states, in order (consecutive entries differ).
    lengths : list of list of float, optional
        ``lengths[p][r]`` [m]: C-space length of demonstration ``p``'s path in its ``r``-th
        state (the visit that ended with the event ``(seq[r], seq[r+1])``).
    dofs : dict of state → int, optional
        Degrees of freedom of each state (all states with an outgoing event).
    start, goal : int, optional
        Default: the state every sequence starts in, and the one every sequence ends in. Without
        them, sequences that start or end in different states, or hold a single state, are
        refused (an incomplete demonstration needs an explicit ``goal``).
    """
    sequences = [_state_sequence(seq, p) for p, seq in enumerate(sequences)]
    if not sequences or not any(len(s) > 1 for s in sequences):
        raise InputError("no demonstrated event: every sequence has fewer than two states")
    for p, seq in enumerate(sequences):
        if not seq:
            raise InputError(f"sequence {p} is empty: a demonstration starts in a state")
    start = _common_end(sequences, 0, "start") if start is None else _state_id(start, "start")
    goal = _common_end(sequences, -1, "goal") if goal is None else _state_id(goal, "goal")
    if lengths is not None and (len(lengths) != len(sequences)
                                or any(len(lp) < len(sp) - 1 for lp, sp in zip(lengths, sequences, strict=True))):
        raise InputError("lengths must give one value per visit of each sequence")
    arcs: dict[tuple[int, int], EventArc] = {}
    for p, seq in enumerate(sequences):
        for r, (a, b) in enumerate(zip(seq[:-1], seq[1:], strict=True)):
            if a == b:
                raise InputError(f"sequence {p} repeats state {a} at position {r}: an event changes the state")
            arc = arcs.setdefault((a, b), EventArc(a, b, 0))
            arc.count += 1
            if lengths is not None:
                arc.lengths.append(float(lengths[p][r]))
    dofs = {int(k): int(v) for k, v in (dofs or {}).items()}
    if dofs:
        missing = sorted({a for a, _ in arcs} - set(dofs))
        if missing:
            raise InputError(f"dofs lack states {missing}")
    return _with_costs(arcs, dofs, start, goal, task_dof, has_lengths=lengths is not None)


def _state_id(value, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, Integral):
        raise InputError(f"a state id is an integer, got {value!r}", source=what)
    return int(value)


def _state_sequence(seq, p: int) -> list[int]:
    try:
        states = list(seq)
    except TypeError:
        raise InputError(f"sequence {p}: expected a list of state ids, got {type(seq).__name__}") from None
    return [_state_id(s, f"sequence {p}") for s in states]


def _common_end(sequences: list[list[int]], at: int, what: str) -> int:
    """The state every sequence starts (``at = 0``) or ends (``at = -1``) in, or an InputError."""
    for p, seq in enumerate(sequences):
        if len(seq) < 2:
            raise InputError(f"sequence {p} holds one state ({seq[0]}); without an explicit start and goal "
                             "every sequence must run from the start to the goal")
    ends = {seq[at] for seq in sequences}
    if len(ends) > 1:
        first = sequences[0][at]
        p = next(p for p, seq in enumerate(sequences) if seq[at] != first)
        raise InputError(f"the sequences {'start' if at == 0 else 'end'} in different states ({first} in sequence "
                         f"0, {sequences[p][at]} in sequence {p}); give the {what} explicitly")
    return sequences[0][at]


def _with_costs(arcs, dofs, start, goal, task_dof, *, has_lengths: bool) -> Automaton:
    """Fill each arc's raw costs (eqs. 5.1–5.4) and the per-area normalisers.

    Every cost is non-negative by construction (those of eqs. 5.2–5.4 at least 1): DOFs lie in
    ``[0, task_dof]`` and lengths and counts are non-negative. A DOF or a length outside that
    range is refused here, where the automaton is built, rather than found later by the search.
    """
    bad_dofs = {s: d for s, d in dofs.items() if not 0 <= d <= task_dof}
    if bad_dofs:
        raise InputError(f"state DOFs must lie in [0, {task_dof}]: {bad_dofs}", field="dofs")
    bad_lengths = [k for k, a in arcs.items()
                   if has_lengths and not (a.lengths and all(np.isfinite(v) and v >= 0 for v in a.lengths))]
    if bad_lengths:
        raise InputError(f"lengths must be given, finite and non-negative: events {bad_lengths}", field="arcs")
    g = nx.Graph()
    g.add_edges_from(arcs)
    mm = 1.0 / COST_LENGTH_UNIT
    n_max = max(a.count for a in arcs.values())
    areas = [a for a in AREAS if (a != "time" or has_lengths) and (a != "reliability" or (has_lengths and dofs))]
    for (i1, _), arc in arcs.items():
        arc.costs = {}
        if has_lengths:
            arc.costs["time"] = arc.mean_length * mm                                # eq. 5.1
        if "reliability" in areas:
            neighbours = len(set(g.neighbors(i1)) - {i1})
            arc.costs["reliability"] = dofs[i1] * arc.mean_length * mm * neighbours + 1.0  # eq. 5.2
        arc.costs["effort"] = 1.0                                                    # eq. 5.3
        arc.costs["demonstrations"] = float((n_max - arc.count) ** task_dof + 1)    # eq. 5.4
    assert all(c >= 0.0 for arc in arcs.values() for c in arc.costs.values()), "a negative cost"
    scale = {a: float(np.mean([arc.costs[a] for arc in arcs.values()])) for a in areas}
    for a in areas:
        if not scale[a] > 0:  # e.g. every demonstrated length zero: the area cannot rank anything
            scale[a] = 1.0
    return Automaton(arcs, dofs, start, goal, task_dof, tuple(areas), scale)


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


def path_commands(path: list[int]) -> list[tuple[int, int | None, int]]:
    """The ``(state, incoming, outgoing)`` of each state a path passes through (start included)."""
    out = []
    for w in range(len(path) - 1):
        out.append((path[w], path[w - 1] if w > 0 else None, path[w + 1]))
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
