"""Graph ``K`` of one state's C-surface and the least-cost search over it (thesis §4.3.6).

:func:`build_roadmap` makes the state's boundary and interior segments, its likely free regions
and the graph ``K`` joining them (the arcs of ``L`` and ``D``, and beyond the thesis the checks
and bridges of :class:`.position_parameters.PositionParameters`); :class:`Roadmap` holds it and
finds least-cost paths over it (:mod:`.position_commands` turns them into commands).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from ..task.metric import path_length
from .bounded_region import BoundedRegion, boundary_states, bounded_region, lines_are_free, seen_trees
from .cspace import CSpaceModel
from .likely_free import likely_free_region, within_corridor
from .paths import Span
from .position_parameters import PositionParameters
from .roadmap_bridge import bridge_components, free_crossings
from .roadmap_graph import ArcGraph
from .segments import Segment, boundary_segments, interior_segments, trimmed_across
from .state_surface import StateSurface

#: Two points of one interior segment are joined when the path between them is at least this
#: many times their distance (plus ``mcd_d``) long: the segment looped back.
LOOP_FACTOR = 3.0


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
    interior, region = _interior_and_region(model, surface, spans_by_state, params)
    regions, mds = _likely_free_regions(model, surface, region, spans_by_state, params, rng)
    mcd_l, mcd_d = _crossing_distances(surface, interior, regions, mds, params)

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
    if len(M):
        tree = cKDTree(M)
        inter = segment_of >= 0
        if mcd_d > 0:
            _join_crossings(G, tree, M, points, interior, regions, segment_of, mcd_d, surface, region, params)
        if mcd_l > 0:
            _join_near(G, tree, M, points, inter, mcd_l, surface, region, params)
        if params.bridge_factor > 0 and mds:
            bridge_components(G, surface, region, points, M, inter, params.bridge_factor * float(np.mean(mds)),
                              params)
    distance, near = _clearance_maps(model, state, spans_by_state, surface, region, points, M, params)
    return Roadmap(surface, region, interior, regions, G, points, segment_of, offsets, mcd_l, mcd_d, distance,
                   near)


def _interior_and_region(model: CSpaceModel, surface: StateSurface, spans_by_state: dict[int, list[Span]],
                         params: PositionParameters) -> tuple[list[Segment], BoundedRegion]:
    """The state's interior segments (§4.3.5; trimmed across known boundaries with
    ``params.trim_radius``) and its bounded region."""
    state = surface.state
    interior = interior_segments(surface, spans_by_state.get(state, []), model, params.smoothing_window)
    region = bounded_region(model, state, boundary_states(model, state), [s.X for s in interior], params.eps_factor,
                            params.min_boundary_conditioning,
                            seen_trees(model, state, spans_by_state) if params.seen_radius > 0 else None,
                            params.seen_radius)
    if params.trim_radius > 0:
        trees = seen_trees(model, state, spans_by_state)
        interior = [trimmed_across(s, region, model, trees, params.trim_radius) for s in interior]
    return interior, region


def _likely_free_regions(model: CSpaceModel, surface: StateSurface, region: BoundedRegion,
                         spans_by_state: dict[int, list[Span]], params: PositionParameters,
                         rng: np.random.Generator) -> tuple[list[np.ndarray], list[float]]:
    """The likely free regions (§4.3.4) that hold points, one per boundary segment, and each
    boundary segment's ``md`` (those of empty regions too)."""
    bsegs = boundary_segments(model, surface.state, spans_by_state, params.smoothing_window)
    mds = [params.md_factor * path_length(s.M, None) for s in bsegs]
    regions = [likely_free_region(surface, region, s.X, md, params.points_per_region, rng)
               for s, md in zip(bsegs, mds, strict=True)]
    if params.corridor > 0:
        regions = within_corridor(surface, regions, spans_by_state, params.corridor)
    return [r for r in regions if len(r)], mds


def _crossing_distances(surface: StateSurface, interior: list[Segment], regions: list[np.ndarray],
                        mds: list[float], params: PositionParameters) -> tuple[float, float]:
    """``(mcd_l, mcd_d)`` [m, metric] of §4.3.7 (``mcd_l`` at least the region points' spacing,
    :attr:`PositionParameters.mcd_l_neighbours`)."""
    mcd_l = params.mcd_l_factor * float(np.mean(mds)) if mds else 0.0
    region_points = np.vstack(regions) if regions else np.zeros((0, 4))
    k = params.mcd_l_neighbours
    if k > 0 and len(region_points) > k:
        Mr = surface.metric(region_points)
        spacing = float(np.median(cKDTree(Mr).query(Mr, k=k + 1)[0][:, k]))
        mcd_l = max(mcd_l, spacing)
    if params.mcd_d is not None:
        return mcd_l, params.mcd_d
    gaps = [np.linalg.norm(np.diff(s.M, axis=0), axis=1).max() for s in interior if len(s.M) > 1]
    return mcd_l, float(max(gaps)) if gaps else 0.0


def _join_crossings(G: ArcGraph, tree: cKDTree, M: np.ndarray, points: np.ndarray, interior: list[Segment],
                    regions: list[np.ndarray], segment_of: np.ndarray, mcd_d: float, surface: StateSurface,
                    region: BoundedRegion, params: PositionParameters) -> None:
    """``D``'s arcs between interior points within ``mcd_d``: where two segments cross, or one
    crosses itself (a loop, :data:`LOOP_FACTOR`); checked in the bounded region with
    ``params.line_check_step`` (:func:`.roadmap_bridge.free_crossings`)."""
    inter = segment_of >= 0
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


def _join_near(G: ArcGraph, tree: cKDTree, M: np.ndarray, points: np.ndarray, inter: np.ndarray, mcd_l: float,
               surface: StateSurface, region: BoundedRegion, params: PositionParameters) -> None:
    """``L`` and the interior–region arcs of ``K``: node pairs within ``mcd_l`` with a region point
    at one end whose straight lines stay in the bounded region."""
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


def _clearance_maps(model: CSpaceModel, state: int, spans_by_state: dict[int, list[Span]],
                    surface: StateSurface, region: BoundedRegion, points: np.ndarray, M: np.ndarray,
                    params: PositionParameters) -> tuple[dict[int, np.ndarray], dict[str, np.ndarray]]:
    """:attr:`Roadmap.boundary_distance` and :attr:`Roadmap.boundary_near` (only with a clearance
    penalty; empty otherwise)."""
    distance, near = {}, {}
    if not (params.clearance_penalty != 1.0 and params.clearance > 0 and len(points)):
        return distance, near
    for b in boundary_states(model, state):
        S = [sp.X for sp in spans_by_state.get(b, []) if len(sp.X) and not sp.instant]
        if S:
            distance[b] = cKDTree(surface.metric(np.vstack(S))).query(M)[0]
    if region.labels:
        within = region.near(points)
        near = {lab: within[:, k] for k, lab in enumerate(region.labels)}
    return distance, near
