"""Position commands P(t) on a learned C-surface (thesis §4.3).

For a state ``γ`` with an incoming event (from state ``α``) and an outgoing event (to state
``β``), the command is a path on ``γ``'s C-surface ``c_γ`` from a demonstrated point where
the process entered ``γ`` from ``α`` to one where it left ``γ`` for ``β``:

1. **Boundary segments** (§4.3.3): the demonstrated spans of every *boundary state* (a state
   whose constraint set strictly contains ``γ``'s), projected onto that state's C-surface.
2. **Likely free regions** (§4.3.4), one per boundary segment: points ``Q`` on ``c_γ`` a
   distance ``dst ∈ (0, md]`` from a random point ``R`` of the segment, kept only inside the
   *bounded region*: every known boundary ``φ_k`` (a constraint of some boundary state, not
   of ``γ``) at least ``eps_k`` away, on a side that some demonstrated point of ``γ`` is on for
   all of them at once (a *valid bounded sub-region*, a sign pattern of the boundary
   inequality set) (:mod:`.likely_free`, :mod:`.bounded_region`).
3. **Interior segments** (§4.3.5): ``γ``'s own demonstrated spans, smoothed along time and
   projected onto ``c_γ``, their ends projected onto the boundary they meet.
4. **Graphs** (§4.3.6, :mod:`.roadmap`; arrays of arcs searched by scipy's csgraph,
   :mod:`.roadmap_graph`): ``L`` joins region points closer than ``mcd_l`` whose straight line
   stays in the bounded region; ``D`` chains each interior segment and joins points of two
   segments closer than ``mcd_d`` (and, beyond the thesis, two points of one segment that far
   apart in time, where its path loops back on itself); ``K`` is both, plus interior–region
   arcs closer than ``mcd_l``. Neighbours come from a KD-tree (scipy), never from all pairs.
   The least-cost path (Dijkstra, cost = distance in the C-space metric) from start to end
   is the command's via points.
5. **The path**: demonstrated points between via points of one interior segment, a cubic
   spline (by arc length; shape-preserving, PCHIP) through the via points elsewhere, every
   point projected onto ``c_γ``.

Parameters follow §4.3.7 by default (:class:`.position_parameters.PositionParameters`); every
one can be overridden. Distances use the metric ``(y, z, ρθ, δ)`` of :mod:`pbd_drake.task.metric`.
The compression ``δ`` is not commanded: in states without a head contact it is held at 0
(the spring at rest), elsewhere it moves with the surface.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import PchipInterpolator

from ..task.metric import path_length
from .paths import Span
from .position_parameters import KEEP_CLEAR, PositionParameters
from .roadmap import LOOP_FACTOR, Roadmap, build_roadmap

__all__ = [
    "KEEP_CLEAR", "LOOP_FACTOR", "MIN_BRIDGE_POINTS", "CommandError", "PositionCommand", "PositionParameters",
    "Roadmap", "build_roadmap", "plan_position_command", "spans_by_state",
]

#: Undemonstrated points put at least between two via points (bridges for the force).
MIN_BRIDGE_POINTS = 4


class CommandError(ValueError):
    """A command was asked for that the demonstrations do not support."""


@dataclass
class PositionCommand:
    """A position command ``P(t)`` as a path on its state's C-surface.

    Attributes
    ----------
    state, incoming, outgoing : int
        The state, the state it is entered from (``None``: the start) and the one it is
        left for.
    demonstrated : bool
        Some demonstration went straight from ``incoming`` through ``state`` to ``outgoing``.
    X : ndarray, shape (N, 4)
        The path ``[y, z, θ, δ]``, on the learned C-surface; ``X[:, :3]`` is ``P``.
    origin : ndarray of int, shape (N, 2)
        ``[interior segment, sample]`` each point was demonstrated at (indices into the
        roadmap's ``interior``), ``[-1, -1]`` for undemonstrated points.
    via : ndarray, shape (M, 4)
        The least-cost path's nodes.
    demonstrated_length : float or None [m]
        Length (metric) of the demonstrated path it replaces, if demonstrated: the interior
        segment, smoothed and on the surface (the raw samples' length is mostly sensor
        noise).
    length : float [m]
    sources : list of str
        The demonstrations whose start and end points it uses.
    graph_size : (int, int)
        Nodes and arcs of ``K``.
    lift : ndarray, shape (3,)
        When the event leaves contacts: the direction ``dp/ds`` [m/m, m/m, rad/m] off them (or,
        when it also makes others, toward where the demonstrations went next), per metre of
        metric length, at the path's end (:func:`.lift_off.leave_direction`); zeros otherwise.
    """

    state: int
    incoming: int | None
    outgoing: int
    demonstrated: bool
    X: np.ndarray
    origin: np.ndarray
    via: np.ndarray
    length: float
    demonstrated_length: float | None
    sources: list[str] = field(default_factory=list)
    graph_size: tuple[int, int] = (0, 0)
    lift: np.ndarray = field(default_factory=lambda: np.zeros(3))

    @property
    def length_ratio(self) -> float | None:
        if not self.demonstrated_length:
            return None
        return self.length / self.demonstrated_length


def _render(roadmap: Roadmap, nodes: list[int], step: float) -> tuple[np.ndarray, np.ndarray]:
    """The path through ``nodes`` and where each of its points comes from.

    Along one interior segment the path is that segment's demonstrated points; elsewhere
    a shape-preserving cubic spline (PCHIP) by arc length through the via points, sampled every
    ``step``: each coordinate stays between its values at the two via points of an arc, within
    the box of the straight arc that ``K`` checked (a natural cubic spline can swing past two
    via points into a contact: docs/chapter4-commands.md). Every point is projected onto the
    surface. Returns ``X`` ``(N, 4)`` and ``origin`` ``(N, 2)``:
    ``[interior segment, sample]`` of each point, ``[-1, -1]`` where it is undemonstrated.
    """
    surface, seg = roadmap.surface, roadmap.segment_of
    M = surface.metric(roadmap.points[nodes])
    origin_of = np.array([[seg[n], n - roadmap.offsets[seg[n]]] if seg[n] >= 0 else [-1, -1] for n in nodes])

    def chained(i):  # nodes i and i+1 are consecutive points of one interior segment
        return seg[nodes[i]] >= 0 and seg[nodes[i + 1]] == seg[nodes[i]] and abs(nodes[i + 1] - nodes[i]) == 1

    pieces: list[tuple[np.ndarray, np.ndarray]] = []
    i = 0
    while i < len(nodes) - 1:
        j = i
        while j < len(nodes) - 1 and chained(j):
            j += 1
        if j > i:  # along one interior segment: its demonstrated points
            pieces.append((M[i:j + 1], origin_of[i:j + 1]))
            i = j
            continue
        j = i + 1  # through via points up to the next interior chain
        while j < len(nodes) - 1 and not chained(j):
            j += 1
        V = M[i:j + 1]
        s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(V, axis=0), axis=1))]
        keep = np.r_[True, np.diff(s) > 1e-12]
        V, s = V[keep], s[keep]
        # at least a few points even across a short jump, so that F(t) can be bridged there
        n = max(int(np.ceil(s[-1] / step)), MIN_BRIDGE_POINTS + 1) if s[-1] > 0 else 0
        if n and len(V) >= 3:
            P = PchipInterpolator(s, V, axis=0)(np.linspace(0, s[-1], n + 1))
        elif n:
            P = np.column_stack([np.interp(np.linspace(0, s[-1], n + 1), s, V[:, k]) for k in range(4)])
        else:
            P = V[:1]
        o = np.full((len(P), 2), -1)
        o[0], o[-1] = origin_of[i], origin_of[j]
        pieces.append((P, o))
        i = j
    if not pieces:
        return surface.from_metric(M), origin_of
    path = np.vstack([pieces[0][0]] + [p[1:] for p, _ in pieces[1:]])
    origin = np.vstack([pieces[0][1]] + [o[1:] for _, o in pieces[1:]])
    X = surface.project(surface.from_metric(path))
    demo = origin[:, 0] >= 0  # demonstrated points exactly as the roadmap has them
    X[demo] = roadmap.points[[roadmap.offsets[g] + k for g, k in origin[demo]]]
    X[0], X[-1] = roadmap.points[nodes[0]], roadmap.points[nodes[-1]]
    return X, origin


def _clear_ends(roadmap: Roadmap, incoming: int | None, outgoing: int, starts: list[int], ends: list[int],
                demonstrating: list[int]) -> tuple[list[int], list[int], list[int]]:
    """The candidate start and end segments whose end points keep ``eps`` clear of every known
    boundary but the one they lie on (requirement 3 of §4.3.1 at the ends themselves).

    A start must clear the boundaries that ``incoming`` does not hold, an end those that
    ``outgoing`` does not hold; a start within ``eps`` of the next state's boundary would make
    the event at once, an end beyond another boundary would make another. A visit of no
    duration (:attr:`.paths.Span.instant`) is the exception: there the demonstrator made the
    next event at once, so its start may lie on the next state's boundary. Demonstrations of
    the pair with both ends clear are preferred; failing that, any clear start and end; the
    candidates are kept as they are when none is clear.
    """
    region, model = roadmap.region, roadmap.surface.model
    if not region.labels:
        return starts, ends, demonstrating

    def clear(x, *others):
        held = {lab for other in others if other is not None for lab in model.states.get(other, ())}
        within = region.near(x[None])[0]
        return not any(within[k] for k, lab in enumerate(region.labels) if lab not in held)

    # a visit of no duration starts on its own next state's boundary: the demonstrator made both events at once
    ok_start = {i: clear(roadmap.interior[i].X[0], incoming,
                         *((roadmap.interior[i].span.next,) if roadmap.interior[i].span.instant else ()))
                for i in starts}
    ok_end = {i: clear(roadmap.interior[i].X[-1], outgoing) for i in ends}
    both = [i for i in demonstrating if ok_start[i] and ok_end[i]]
    if both:
        return starts, ends, both
    clear_starts, clear_ends = [i for i in starts if ok_start[i]], [i for i in ends if ok_end[i]]
    if clear_starts and clear_ends:
        return clear_starts, clear_ends, []
    return starts, ends, demonstrating


def _path(predecessor: np.ndarray, src: int, dst: int) -> list[int]:
    """The nodes from ``src`` to ``dst`` along a Dijkstra predecessor row."""
    nodes = [dst]
    while nodes[-1] != src:
        nodes.append(int(predecessor[nodes[-1]]))
    return nodes[::-1]


def plan_position_command(roadmap: Roadmap, incoming: int | None, outgoing: int,
                          params: PositionParameters) -> PositionCommand:
    """The least-cost ``P(t)`` on ``roadmap``'s surface from ``incoming`` to ``outgoing``."""
    state = roadmap.surface.state
    # a visit of no duration is the pass between its own two events, not a way in or out for others
    starts = [i for i, s in enumerate(roadmap.interior) if s.span.previous == incoming
              and (not s.span.instant or s.span.next == outgoing)]
    ends = [i for i, s in enumerate(roadmap.interior) if s.span.next == outgoing
            and (not s.span.instant or s.span.previous == incoming)]
    if not starts or not ends:
        missing = "incoming" if not starts else "outgoing"
        raise CommandError(f"state {state}: no demonstration enters it from {incoming} and leaves for {outgoing} "
                           f"(no demonstrated {missing} event)")
    demonstrating = [i for i in starts if i in ends]
    G = roadmap.graph
    penalised = None
    if params.clearance_penalty != 1.0 and params.clearance > 0:
        close = roadmap.close_nodes(incoming, outgoing, params.clearance)
        if params.clearance_exempts_demonstrations:
            close[np.isin(roadmap.segment_of, demonstrating)] = False  # a demonstration of this very pair: trusted
        if close.any():
            penalised = (close, params.clearance_penalty)
    preferred = demonstrating
    if params.clear_ends:
        starts, ends, preferred = _clear_ends(roadmap, incoming, outgoing, starts, ends, demonstrating)
    best = None
    pairs = [(i, i) for i in preferred] or [(a, b) for a in starts for b in ends]
    ends_of = {(a, b): (roadmap.offsets[a], roadmap.offsets[b] + len(roadmap.interior[b].X) - 1) for a, b in pairs}
    sources = sorted({src for src, _ in ends_of.values()})
    distance, predecessor = roadmap.shortest_from(sources, penalised)
    row = {src: k for k, src in enumerate(sources)}
    for a, b in pairs:
        src, dst = ends_of[(a, b)]
        cost = float(distance[row[src], dst])
        if not np.isfinite(cost):
            continue
        if best is None or cost < best[0]:
            best = (cost, _path(predecessor[row[src]], src, dst), a, b)
    if best is None:
        raise CommandError(f"state {state}: the roadmap does not connect entering from {incoming} with leaving "
                           f"for {outgoing}")
    _, nodes, a, b = best
    X, origin = _render(roadmap, nodes, params.step)
    surface = roadmap.surface
    demonstrated = bool(demonstrating)
    # the demonstrated path it replaces: its own, or (clear ends from other demonstrations) the shortest
    replaced = a if a in demonstrating else min(demonstrating, key=lambda i: path_length(roadmap.interior[i].M, None),
                                                 default=a)
    return PositionCommand(
        state=state, incoming=incoming, outgoing=outgoing, demonstrated=demonstrated, X=X, origin=origin,
        via=roadmap.points[nodes], length=path_length(surface.metric(X), None),
        demonstrated_length=path_length(roadmap.interior[replaced].M, None) if demonstrated else None,
        sources=sorted({roadmap.interior[a].span.demo, roadmap.interior[b].span.demo}),
        graph_size=(G.number_of_nodes(), G.number_of_edges()))


def spans_by_state(spans: list[list[Span]]) -> dict[int, list[Span]]:
    out: dict[int, list[Span]] = {}
    for demo in spans:
        for sp in demo:
            out.setdefault(sp.state, []).append(sp)
    return out
