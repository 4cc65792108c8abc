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
4. **Graphs** (§4.3.6; arrays of arcs searched by scipy's csgraph, :mod:`.roadmap_graph`): ``L``
   joins region points closer than ``mcd_l`` whose straight line stays in the bounded region;
   ``D`` chains each interior segment and joins
   points of two segments closer than ``mcd_d`` (and, beyond the thesis, two points of one
   segment that far apart in time, where its path loops back on itself); ``K`` is both, plus interior–region arcs
   closer than ``mcd_l``. Neighbours come from a KD-tree (scipy), never from all pairs.
   The least-cost path (Dijkstra, cost = distance in the C-space metric) from start to end
   is the command's via points.
5. **The path**: demonstrated points between via points of one interior segment, a cubic
   spline (by arc length; shape-preserving, PCHIP) through the via points elsewhere, every point projected onto
   ``c_γ``.

Parameters follow §4.3.7 by default (:class:`PositionParameters`); every one can be
overridden. Distances use the metric ``(y, z, ρθ, δ)`` of :mod:`pbd_drake.task.metric`.
The compression ``δ`` is not commanded: in states without a head contact it is held at 0
(the spring at rest), elsewhere it moves with the surface.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import PchipInterpolator
from scipy.spatial import cKDTree

from .bounded_region import (
    BoundedRegion,
    boundary_states,
    bounded_region,
    lines_are_free,
    seen_trees,
)
from .cspace import CSpaceModel
from .likely_free import likely_free_region, within_corridor
from .paths import Span
from .roadmap_bridge import bridge_components, free_crossings
from .roadmap_graph import ArcGraph
from .segments import Segment, boundary_segments, interior_segments, trimmed_across
from ..task.metric import path_length
from .state_surface import StateSurface

#: Two points of one interior segment are joined when the path between them is at least this
#: many times their distance (plus ``mcd_d``) long: the segment looped back.
LOOP_FACTOR = 3.0
#: Undemonstrated points put at least between two via points (bridges for the force).
MIN_BRIDGE_POINTS = 4


class CommandError(ValueError):
    """A command was asked for that the demonstrations do not support."""


@dataclass(frozen=True)
class PositionParameters:
    """Parameters of :func:`plan_position_command` (§4.3.7 rules as defaults).

    Attributes
    ----------
    md_factor : float
        ``md`` of a likely free region = this × its boundary segment's length.
    eps_factor : float
        ``eps_k`` = this × the RMSE of boundary constraint ``k``.
    mcd_l_factor : float
        ``mcd_l`` = this × the mean ``md`` of the surface's regions (§4.3.7) ...
    mcd_l_neighbours : int
        ... but at least the median distance from a region point to its this-many-th nearest
        region point. With a few hundred points per region (the thesis does not say how
        many), 5 % of ``md`` is far below their spacing and ``L`` falls apart into single
        points; this keeps it a connected roadmap (0: the thesis's rule alone).
    mcd_d : float or None [m]
        Interior-segment crossing distance; ``None``: the largest spacing between
        consecutive points of an interior segment (§4.3.7).
    points_per_region : int
        Points generated in each likely free region.
    line_checks : int
        At least this many intermediate points are tested on each straight line of ``L`` ...
    line_check_step : float [m]
        ... and beyond the thesis, so many that they lie at most this far apart (metric), on
        every arc of ``K`` with a region point at either end (interior–region arcs too). A fixed
        count let long lines of a sparse roadmap jump across a support between two tested
        points (seed 2's free state: an 85 mm straight line 5.5 mm deep into the left support's
        lip). 0 (this class's default, the thesis's): ``line_checks`` points on lines of ``L`` only.
    roadmap_neighbours : int
        Beyond the thesis: each node is joined to at most this many of its nearest nodes within
        ``mcd_l`` (a k-nearest PRM), not to every node within it: in free space the region
        points are sparse, ``mcd_l`` grows to hundreds of millimetres, and every pair within it
        would be an arc to check. 0 (the thesis's): every pair.
    seen_radius : float [m]
        Beyond the thesis: within this metric distance of a boundary's demonstrated
        configurations, a point of the bounded region must lie on its free side
        (:attr:`BoundedRegion.seen`); 0 (the thesis's): the sign patterns alone.
    smoothing_window : int
        Samples in the Savitzky–Golay window applied to interior segments before projection
        (1: none). The pose sensor's noise along the surface would otherwise stay in the
        command; the thesis's projection removes only the part across it.
    step : float [m]
        Spacing (metric) of the spline points between via points; along an interior
        segment the path keeps the demonstrated samples.
    min_boundary_conditioning : float
        Known boundaries whose learned fit is worse conditioned than this are left out of
        the bounded region (beyond the thesis; 0 keeps every boundary, as the thesis does).
    clearance : float [m]
        Beyond the thesis: a node of ``K`` closer than this (metric) to a demonstrated
        configuration of a boundary state other than the command's own two states is
        *close*: there the demonstrator touched a contact the command must not make. Such
        places are where a learned boundary, fitted from little range, is least to be
        trusted, so the search keeps away from them if it can. A node within ``eps`` of a
        known boundary that neither of the command's two states holds is close too (the
        bounded region's test, which the thesis applies to region points only, applied to
        the demonstrated points as well), unless ``clearance_exempts_demonstrations``.
    clearance_penalty : float
        An arc with a close end costs this many times its length (1, this class's default:
        the thesis's plain least length, and the clearance is unused; the learning pipeline
        plans with :data:`KEEP_CLEAR`'s 10, which clears all 13 commands of the bundled set).
    clearance_exempts_demonstrations : bool
        The points of a demonstration of the command's own pair of events are never close:
        the demonstrator went that way from one event to the other. (Measured on the bundled
        set: without this exception, the penalty moved the end of state 258's command to
        another demonstration's exit, which the arm then never reached.)
    clear_ends : bool
        Beyond the thesis: requirement 3 of §4.3.1 (the path keeps within every boundary but
        the two it starts and ends on) applied to the choice of its start and end among the
        demonstrated ones (:func:`_clear_ends`): a start within ``eps`` of the next state's
        boundary, or an end beyond a boundary the next state does not hold, is passed over
        when another demonstration's is clear.
    bridge_factor : float
        Beyond the thesis: components of ``K`` left apart are joined by their shortest free
        arcs up to this × the mean ``md`` long (:func:`.roadmap_bridge.bridge_components`; 0, this class's
        default: not joined, the thesis's graph).
    corridor : float [m]
        Beyond the thesis: a likely free region's point farther than this (metric) from every
        demonstrated configuration, of any state, is dropped. A boundary segment the
        demonstrator slid along for 50 mm grows a region 150 mm wide by §4.3.7's rule, and an
        unknown boundary (a support no demonstration touched from this state) can lie inside
        it: seed 3's command in state 13 went 10 mm from every demonstration and 4.2 mm into
        the right support there. What the demonstrator passed through is free, and so, likely,
        is its near neighbourhood. 0 (this class's default, the thesis's): no such limit.
    trim_radius : float [m]
        Beyond the thesis: where an interior segment's event breaks a contact, its last points
        that lie across a known boundary neither the state nor the next state holds, within this
        (metric) of where that boundary's contact was demonstrated, are cut off (:func:`trimmed_across`).
        Seen: an end 0.7 mm from the lip's data went into the lip (seed 1's state 258); lines 9 to
        45 mm from their data have far sides that mean nothing. 0 (this class's default, the
        thesis's): every demonstrated point is kept.
    """

    md_factor: float = 3.0
    eps_factor: float = 3.0
    mcd_l_factor: float = 0.05
    mcd_l_neighbours: int = 8
    mcd_d: float | None = None
    points_per_region: int = 300
    line_checks: int = 4
    line_check_step: float = 0.0
    roadmap_neighbours: int = 0
    seen_radius: float = 0.0
    smoothing_window: int = 15
    step: float = 0.0005
    min_boundary_conditioning: float = 1e-5
    clearance: float = 0.001
    clearance_penalty: float = 1.0
    clearance_exempts_demonstrations: bool = True
    clear_ends: bool = False
    bridge_factor: float = 0.0
    corridor: float = 0.0
    trim_radius: float = 0.0


#: Overrides of :class:`PositionParameters` that keep the commands clear of every contact but
#: their own two states': the learning pipeline's default (``pbd-drake learn``; ``--least-length``
#: plans by the thesis's rule alone). On the bundled demonstrations all 13 commands of the
#: presets' paths are then obstacle-free by ground truth (8 by least length). The end of state
#: 258's command is then where a demonstrator lifted the head off an edge: held there, the arm
#: stays on it, so the execution goes on past the end off that contact
#: (``ExecutionConfig.overrun``, :mod:`.lift_off`; docs/chapter4-commands.md). Every arc of ``K`` with
#: a region point is checked at most 1 mm apart, and each node joined to its 12 nearest region
#: points (``line_check_step``, ``roadmap_neighbours``): without them another demonstrator's
#: free-space command ran 5.5 mm deep through the left support's lip (docs/chapter4-commands.md).
KEEP_CLEAR = {"clearance_penalty": 10.0, "clearance_exempts_demonstrations": False, "clear_ends": True,
              "line_check_step": 0.001, "roadmap_neighbours": 12, "bridge_factor": 1.0, "corridor": 0.002,
              "trim_radius": 0.005}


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


# ---------------------------------------------------------------------------------------
# the graph and the search (§4.3.6)
# ---------------------------------------------------------------------------------------

@dataclass
class Roadmap:
    """Graph ``K`` of one state's surface, and what its nodes stand for."""

    surface: StateSurface
    region: BoundedRegion
    interior: list[Segment]
    regions: list[np.ndarray]
    graph: ArcGraph
    points: np.ndarray  # (nodes, 4) configurations; node i is points[i]
    segment_of: np.ndarray  # interior segment index of a node, −1 for region points
    offsets: list[int]  # first node of each interior segment
    mcd_l: float
    mcd_d: float
    #: (only with a clearance penalty) boundary state → metric distance ``(nodes,)`` from each
    #: node to its nearest demonstrated sample
    boundary_distance: dict[int, np.ndarray] = field(default_factory=dict)
    #: known boundary (label) → whether each node is within its ``eps`` of it, ``(nodes,)``
    boundary_near: dict[str, np.ndarray] = field(default_factory=dict)

    def shortest_from(self, sources, penalised=None) -> tuple[np.ndarray, np.ndarray]:
        """Least-cost distances and predecessors from each of ``sources`` over ``graph``.

        scipy's compiled Dijkstra (``scipy.sparse.csgraph``) on the graph's arcs.
        ``penalised``, ``(close, factor)``, multiplies the weight of every edge with a node
        where ``close`` ``(nodes,)`` is true by ``factor``. Returns ``(len(sources), nodes)``
        distances (``inf`` where unreachable) and predecessors (−9999 for none).
        """
        u, v, w = self.graph.arcs()
        if penalised is not None:
            close, factor = penalised
            w = np.where(close[u] | close[v], w * factor, w)
        return self.graph.shortest_from(sources, w)

    def close_nodes(self, incoming: int | None, outgoing: int, clearance: float) -> np.ndarray:
        """Whether each node is close to a contact the command must not make, shape ``(nodes,)``:
        within ``clearance`` of a sample of a boundary state other than ``incoming`` and
        ``outgoing`` (:attr:`PositionParameters.clearance`), or within ``eps`` of a known
        boundary that neither of those two states holds."""
        close = np.zeros(len(self.points), dtype=bool)
        for b, d in self.boundary_distance.items():
            if b not in (incoming, outgoing):
                close |= d < clearance
        model = self.surface.model
        allowed = {lab for s in (incoming, outgoing) if s in model.states for lab in model.states[s]}
        for lab, near in self.boundary_near.items():
            if lab not in allowed:
                close |= near
        return close


def _near_pairs(tree: cKDTree, M: np.ndarray, region: np.ndarray, radius: float, neighbours: int) -> np.ndarray:
    """Node pairs ``(P, 2)`` (``i < j``) within ``radius`` with a region point (``region``, a mask)
    at one end at least: every such pair, or with ``neighbours > 0`` each node joined to its that
    many nearest region points (the union over both ends)."""
    if neighbours <= 0:
        pairs = tree.query_pairs(radius, output_type="ndarray").reshape(-1, 2)
        pairs = pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]          # in order, as sorted tuples
        return pairs[region[pairs[:, 0]] | region[pairs[:, 1]]]
    idx = np.flatnonzero(region)
    if len(idx) == 0:
        return np.zeros((0, 2), dtype=int)
    k = min(neighbours + 1, len(idx))
    d, j = cKDTree(M[idx]).query(M, k=k, distance_upper_bound=radius)
    d, j = d.reshape(len(M), k), j.reshape(len(M), k)
    i = np.broadcast_to(np.arange(len(M))[:, None], j.shape)
    keep = np.isfinite(d)
    other = idx[np.minimum(j, len(idx) - 1)]
    keep &= other != i
    return np.unique(np.sort(np.column_stack([i[keep], other[keep]]), axis=1), axis=0).reshape(-1, 2)


def _lengths(M: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Metric lengths ``(P,)`` of the arcs from nodes ``a`` to nodes ``b``."""
    return np.sqrt(np.einsum("ij,ij->i", M[b] - M[a], M[b] - M[a]))


def _add_arcs(G: ArcGraph, M: np.ndarray, a: np.ndarray, b: np.ndarray) -> None:
    """Add the arcs ``a[i]``–``b[i]`` to ``G`` in order, each weighted by its metric length."""
    G.add(a, b, _lengths(M, a, b))


def build_roadmap(model: CSpaceModel, state: int, spans_by_state: dict[int, list[Span]],
                  params: PositionParameters, rng: np.random.Generator) -> Roadmap:
    """Boundary and interior segments, likely free regions and graph ``K`` of ``state``."""
    surface = StateSurface(model, state)
    interior = interior_segments(surface, spans_by_state.get(state, []), model, params.smoothing_window)
    region = bounded_region(model, state, boundary_states(model, state), [s.X for s in interior], params.eps_factor,
                            params.min_boundary_conditioning,
                            seen_trees(model, state, spans_by_state) if params.seen_radius > 0 else None,
                            params.seen_radius)
    if params.trim_radius > 0:
        trees = seen_trees(model, state, spans_by_state)
        interior = [trimmed_across(s, region, model, trees, params.trim_radius) for s in interior]
    bsegs = boundary_segments(model, state, spans_by_state, params.smoothing_window)
    mds = [params.md_factor * path_length(s.M, None) for s in bsegs]
    regions = [likely_free_region(surface, region, s.X, md, params.points_per_region, rng)
               for s, md in zip(bsegs, mds, strict=True)]
    if params.corridor > 0:
        regions = within_corridor(surface, regions, spans_by_state, params.corridor)
    regions = [r for r in regions if len(r)]
    mcd_l = params.mcd_l_factor * float(np.mean(mds)) if mds else 0.0
    region_points = np.vstack(regions) if regions else np.zeros((0, 4))
    k = params.mcd_l_neighbours
    if k > 0 and len(region_points) > k:
        Mr = surface.metric(region_points)
        spacing = float(np.median(cKDTree(Mr).query(Mr, k=k + 1)[0][:, k]))
        mcd_l = max(mcd_l, spacing)
    if params.mcd_d is not None:
        mcd_d = params.mcd_d
    else:
        gaps = [np.linalg.norm(np.diff(s.M, axis=0), axis=1).max() for s in interior if len(s.M) > 1]
        mcd_d = float(max(gaps)) if gaps else 0.0

    pts = [s.X for s in interior] + regions
    points = np.vstack(pts) if pts else np.zeros((0, 4))
    M = surface.metric(points)
    segment_of = np.concatenate([np.full(len(s.X), i) for i, s in enumerate(interior)]
                                + [np.full(len(r), -1) for r in regions]).astype(int) if pts else np.zeros(0, int)
    offsets = list(np.cumsum([0] + [len(s.X) for s in interior])[:-1])
    G = ArcGraph(len(points))
    # D: each interior segment a chain ...
    for i, s in enumerate(interior):
        chain = np.arange(offsets[i], offsets[i] + len(s.X))
        _add_arcs(G, M, chain[:-1], chain[1:])
    tree = cKDTree(M) if len(M) else None
    if tree is not None:
        inter = segment_of >= 0
        # ... joined where two segments cross, or one crosses itself (a loop), within mcd_d
        if mcd_d > 0:
            along = np.concatenate([np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(sg.M, axis=0), axis=1))]
                                    for sg in interior] + [np.zeros(len(r)) for r in regions])
            ab = tree.query_pairs(mcd_d, output_type="ndarray").reshape(-1, 2)
            ab = ab[inter[ab[:, 0]] & inter[ab[:, 1]]]
            a, b = ab[:, 0], ab[:, 1]
            d = _lengths(M, a, b)
            # within one segment only where its path went away and came back (a loop)
            keep = (segment_of[a] != segment_of[b]) | (np.abs(along[a] - along[b]) >= LOOP_FACTOR * d + mcd_d)
            crossing = list(zip(a[keep].tolist(), b[keep].tolist(), d[keep].tolist(), strict=True))
            if params.line_check_step > 0:   # 0 keeps the thesis's unchecked crossings
                crossing = free_crossings(surface, region, points, crossing, params)
            if crossing:
                G.add(*zip(*crossing, strict=True))
        # L and the interior–region arcs of K (within mcd_l)
        if mcd_l > 0:
            pairs = _near_pairs(tree, M, ~inter, mcd_l, params.roadmap_neighbours)
            checked = (~inter[pairs[:, 0]] & ~inter[pairs[:, 1]]) if params.line_check_step <= 0 else \
                np.ones(len(pairs), dtype=bool)
            # the demonstrated end first: what lies within a boundary's eps of it is not tested
            a, b = pairs[checked, 0], pairs[checked, 1]
            flip = ~inter[a] & inter[b]
            a, b = np.where(flip, b, a), np.where(flip, a, b)
            skip = np.where(inter[a], float(region.eps.max()) if len(region.eps) else 0.0, 0.0)
            ok = np.ones(len(pairs), dtype=bool)
            ok[checked] = lines_are_free(surface, region, points[a], points[b], params.line_checks,
                                          params.line_check_step, skip)
            _add_arcs(G, M, pairs[ok, 0], pairs[ok, 1])
        if params.bridge_factor > 0 and mds:
            bridge_components(G, surface, region, points, M, inter, params.bridge_factor * float(np.mean(mds)),
                               params)
    distance, near = {}, {}
    clearance_used = params.clearance_penalty != 1.0 and params.clearance > 0
    if clearance_used and len(points):
        for b in boundary_states(model, state):
            S = [sp.X for sp in spans_by_state.get(b, []) if len(sp.X) and not sp.instant]
            if S:
                distance[b] = cKDTree(surface.metric(np.vstack(S))).query(M)[0]
    if clearance_used and len(points) and region.labels:
        within = region.near(points)
        near = {lab: within[:, k] for k, lab in enumerate(region.labels)}
    return Roadmap(surface, region, interior, regions, G, points, segment_of, offsets, mcd_l, mcd_d, distance,
                   near)


def _render(roadmap: Roadmap, nodes: list[int], step: float) -> tuple[np.ndarray, np.ndarray]:
    """The path through ``nodes`` and where each of its points comes from.

    Along one interior segment the path is that segment's demonstrated points; elsewhere
    a shape-preserving cubic spline (PCHIP) by arc length through the via points, sampled every
    ``step``: each coordinate stays between its values at the two via points of an arc, within
    the box of the straight arc that ``K`` checked (a natural cubic spline swung past two via
    points of seed 1's state 5 by 1 mm, into the lip's contact). Every
    point is projected onto the surface. Returns ``X`` ``(N, 4)`` and ``origin`` ``(N, 2)``:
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
