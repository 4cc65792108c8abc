"""Joining the pieces of a state's roadmap ``K`` (beyond the thesis; :mod:`.position_commands`).

A probabilistic roadmap's component-joining step: components of ``K`` that hold demonstrated
points are joined by their shortest arcs whose straight lines stay in the bounded region
(:func:`bridge_components`); and the arcs that join two demonstrations where they cross are
kept only where their straight lines do too (:func:`free_crossings`).
"""

from __future__ import annotations

import networkx as nx
import numpy as np
from scipy.spatial import cKDTree

from .bounded_region import BoundedRegion, lines_are_free
from .roadmap_graph import ArcGraph
from .state_surface import StateSurface

#: Arcs tried at most between two components of a roadmap when joining them (:func:`bridge_components`).
BRIDGE_ATTEMPTS = 16


def bridge_components(G: ArcGraph, surface: StateSurface, region: BoundedRegion, points: np.ndarray,
                       M: np.ndarray, inter: np.ndarray, radius: float, params,
                       attempts: int | None = None) -> int:
    """Join ``G``'s components that hold demonstrated points by their shortest free arcs up to
    ``radius`` (metric).

    Beyond the thesis, the component-joining step of a probabilistic roadmap: ``mcd_l`` (5 % of
    ``md``) keeps the thesis's arcs short enough for its four-point line test, and on a surface
    of three dimensions the likely free regions around separate boundary segments then stay
    apart (another demonstrator's state of one head contact: 552 components, the ways in and
    out in different ones). Only components holding interior-segment points (``inter``) are
    joined: a command starts and ends on them, and region points alone in a component are
    reached through arcs within ``mcd_l`` or not at all. Candidates are each node's
    ``roadmap_neighbours`` nearest nodes of the other such components within ``radius``,
    shortest first; an arc is added when its two components are still apart and its straight
    line stays in the bounded region (tested every ``line_check_step``, like every arc of
    ``K``), Kruskal's way, so that each join is the shortest free one found. At most
    ``attempts`` arcs are tried between any two components. ``params``: the
    :class:`.position_commands.PositionParameters` (``roadmap_neighbours``, ``line_checks``,
    ``line_check_step``). Returns the arcs added.
    """
    attempts = BRIDGE_ATTEMPTS if attempts is None else attempts
    comps = [c for c in G.components() if inter[c].any()]
    if len(comps) < 2:
        return 0
    comp = np.full(len(points), -1, dtype=int)
    for c, nodes in enumerate(comps):
        comp[nodes] = c
    found = []
    for c in range(len(comps)):  # each node's nearest nodes of the other components
        inside = np.flatnonzero(comp == c)
        outside = np.flatnonzero((comp >= 0) & (comp != c))
        k = min(max(params.roadmap_neighbours, 1), len(outside))
        d, j = cKDTree(M[outside]).query(M[inside], k=k, distance_upper_bound=radius)
        d, j = d.reshape(-1, k), j.reshape(-1, k)
        keep = np.isfinite(d)
        a = np.broadcast_to(inside[:, None], j.shape)[keep]
        b = outside[np.minimum(j[keep], len(outside) - 1)]
        found.append(np.column_stack([np.minimum(a, b), np.maximum(a, b)]))
    pair = np.unique(np.vstack(found), axis=0)
    if not len(pair):
        return 0
    pair = pair[np.argsort(np.linalg.norm(M[pair[:, 0]] - M[pair[:, 1]], axis=1), kind="stable")]
    # the shortest few of each pair of components, in order of length
    key = np.sort(np.column_stack([comp[pair[:, 0]], comp[pair[:, 1]]]), axis=1)
    rank = np.zeros(len(pair), dtype=int)
    seen: dict[tuple, int] = {}
    for n, (u, v) in enumerate(map(tuple, key)):
        rank[n] = seen.get((u, v), 0)
        seen[(u, v)] = rank[n] + 1
    pair = pair[rank < attempts]
    x, y = pair[:, 0], pair[:, 1]
    flip = ~inter[x] & inter[y]  # the demonstrated end first, as in build_roadmap
    x, y = np.where(flip, y, x), np.where(flip, x, y)
    eps = float(region.eps.max()) if len(region.eps) else 0.0
    free = lines_are_free(surface, region, points[x], points[y], params.line_checks, params.line_check_step,
                          np.where(inter[x], eps, 0.0))
    uf = nx.utils.UnionFind(range(len(comps)))
    joins = []
    for u, v in zip(x[free], y[free], strict=True):
        if uf[comp[u]] != uf[comp[v]]:
            uf.union(comp[u], comp[v])
            joins.append((int(u), int(v)))
    if joins:
        a, b = np.array(joins).T
        G.add(a, b, np.linalg.norm(M[a] - M[b], axis=1))
    return len(joins)


def free_crossings(surface: StateSurface, region: BoundedRegion, points: np.ndarray, crossing: list[tuple],
                   params) -> list[tuple]:
    """The arcs ``(a, b, length)`` of ``crossing`` (the thesis's D: two demonstrated points within
    ``mcd_d``) whose straight lines stay in the bounded region, checked every
    ``params.line_check_step`` like every arc of ``K``; either demonstrated end may leave the
    boundaries it lies within ``eps`` of.

    Beyond the thesis, which adds them unchecked: ``mcd_d`` is a demonstration's largest step,
    and one step where the head's spring relaxes as a contact is left made it 18 mm in another
    demonstrator's free state, whose command 2 → 13 then took two such arcs through the supports.
    """
    if not crossing:
        return []
    ab = np.array([(a, b) for a, b, _ in crossing], dtype=int)
    eps = float(region.eps.max()) if len(region.eps) else 0.0
    free = lines_are_free(surface, region, points[ab[:, 0]], points[ab[:, 1]], params.line_checks,
                          params.line_check_step, np.full(len(ab), eps), both_ends=True)
    return [c for c, ok in zip(crossing, free, strict=True) if ok]
