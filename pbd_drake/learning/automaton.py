"""The automaton ``A_D`` of the demonstrated states and events, with each event's costs (thesis §5.3).

Each demonstrated event ``τ_k = (i1, i2)`` gets a cost in four areas:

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
so Dijkstra's algorithm (networkx, :func:`.strategy.select_path`) finds the same least-cost path
as the thesis's "double-sweep" search.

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
from .cost_weights import AREAS, Weights

#: Lengths enter eqs. 5.1 and 5.2 in this unit [m] (millimetres, see the module docstring).
COST_LENGTH_UNIT = 1e-3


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
        fields = Fields(source, prefix)
        if not isinstance(d, dict):
            fields.fail(f"expected an object, got {type(d).__name__}")
        missing = [k for k in ("start", "goal", "task_dof", "areas", "dofs", "arcs") if k not in d]
        if missing:
            fields.fail(f"malformed (missing {', '.join(missing)})")
        for key, kind, name in (("areas", list, "a list"), ("dofs", dict, "an object"), ("arcs", list, "a list")):
            if not isinstance(d[key], kind):
                fields.fail(f"expected {name}, got {type(d[key]).__name__}", key)
        areas = d["areas"]
        unknown = [a for a in areas if a not in AREAS]
        if unknown:
            fields.fail(f"unknown area {unknown[0]!r} (known: {', '.join(AREAS)})", "areas")
        task_dof = integer(d["task_dof"], lo=0, hi=_MOST_DOF, **fields.at("task_dof"))
        dofs = _saved_dofs(d["dofs"], task_dof, fields)
        arcs = _saved_arcs(d["arcs"], "time" in areas, fields)
        lacking = sorted({s for s, _ in arcs} - set(dofs))
        if "reliability" in areas and lacking:
            fields.fail(f"the reliability area needs the DOF of every state an event leaves; none for {len(lacking)} "
                        f"(states {', '.join(map(str, lacking[:5]))}{', ...' if len(lacking) > 5 else ''})", "dofs")
        start, goal = (_state(d[k], fields, k) for k in ("start", "goal"))
        try:
            automaton = _with_costs(arcs, dofs, start, goal, task_dof, has_lengths="time" in areas)
        except InputError as exc:
            fields.fail(exc.message, exc.field or "")
        if list(automaton.areas) != areas:
            fields.fail(f"areas {areas} are not those the data give ({list(automaton.areas)})", "areas")
        return replace(automaton, blocked=_saved_blocked(d.get("blocked", []), fields))  # files from before it: none


#: Bounds of a saved automaton's numbers: (N_max − N_k)^dof of eq. 5.4 stays a float.
_MOST_DOF, _MOST_COUNT, _LONGEST = 16, 10 ** 6, 1e6


def _state(value, fields: Fields, field_name: str, key: bool = False) -> int:
    """A saved state id (:func:`.cspace.state_id`; ``key``: an object's key, a string)."""
    from .cspace import state_id

    return state_id(value, key=key, **fields.at(field_name))


def _saved_dofs(saved: dict, task_dof: int, fields: Fields) -> dict[int, int]:
    """``dofs``: state → its DOF in ``[0, task_dof]``, each state once."""
    dofs = {}
    for k, v in saved.items():
        dofs[_state(k, fields, f"dofs.{k}", key=True)] = integer(v, lo=0, hi=task_dof, **fields.at(f"dofs.{k}"))
    if len(dofs) != len(saved):
        fields.fail("a state is given twice", "dofs")
    return dofs


def _saved_arcs(saved: list, has_lengths: bool, fields: Fields) -> dict[tuple[int, int], EventArc]:
    """``arcs``: at least one, each a change of state given once, with a length per occurrence
    when the time area is among the file's areas (``has_lengths``)."""
    arcs: dict[tuple[int, int], EventArc] = {}
    for i, a in enumerate(saved):
        w = f"arcs[{i}]"
        if not isinstance(a, dict) or any(k not in a for k in ("source", "target", "count", "lengths")):
            fields.fail("expected an object with source, target, count and lengths", w)
        key = tuple(_state(a[k], fields, f"{w}.{k}") for k in ("source", "target"))
        if key[0] == key[1] or key in arcs:
            fields.fail(f"event {key} {'does not change the state' if key[0] == key[1] else 'is given twice'}", w)
        count = integer(a["count"], lo=1, hi=_MOST_COUNT, **fields.at(f"{w}.count"))
        if not isinstance(a["lengths"], list) or (has_lengths and len(a["lengths"]) != count):
            fields.fail(f"expected a list of lengths{f', one per occurrence ({count})' if has_lengths else ''}",
                        f"{w}.lengths")
        arcs[key] = EventArc(*key, count, [finite_float(x, lo=0.0, hi=_LONGEST, **fields.at(f"{w}.lengths[{j}]"))
                                           for j, x in enumerate(a["lengths"])])
    if not arcs:
        fields.fail("no event", "arcs")
    return arcs


def _saved_blocked(saved, fields: Fields) -> frozenset:
    """``blocked``: ``[state, incoming or null, outgoing]`` passes."""
    if not isinstance(saved, list):
        fields.fail(f"expected a list, got {type(saved).__name__}", "blocked")
    keys = set()
    for i, k in enumerate(saved):
        if not isinstance(k, list) or len(k) != 3:
            fields.fail("expected [state, incoming or null, outgoing]", f"blocked[{i}]")
        keys.add((_state(k[0], fields, f"blocked[{i}][0]"),
                  None if k[1] is None else _state(k[1], fields, f"blocked[{i}][1]"),
                  _state(k[2], fields, f"blocked[{i}][2]")))
    return frozenset(keys)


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


def path_commands(path: list[int]) -> list[tuple[int, int | None, int]]:
    """The ``(state, incoming, outgoing)`` of each state a path passes through (start included)."""
    out = []
    for w in range(len(path) - 1):
        out.append((path[w], path[w - 1] if w > 0 else None, path[w + 1]))
    return out
