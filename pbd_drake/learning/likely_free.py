"""Likely free regions (thesis §4.3.4): points on a C-surface grown in front of each boundary segment.

A point ``Q`` is drawn a distance ``dst ∈ (0, md]`` from a random point ``R`` of a boundary
segment, on the surface (:func:`likely_free_region`), and kept only inside the bounded region
(:mod:`.bounded_region`). Beyond the thesis, :func:`within_corridor` keeps only the points near
some demonstrated configuration, and :func:`projected_near` drops points whose projection onto a
learned surface ran off. :mod:`.position_commands` joins them into its roadmap.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from .bounded_region import BoundedRegion
from .paths import Span
from .state_surface import StateSurface

#: Farthest a point may move (metric) [m] when projected onto a learned C-surface and still
#: count as a boundary segment's or a likely free region's point (:func:`projected_near`).
PROJECTION_TOLERANCE = 0.005


def projected_near(surface: StateSurface, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``X`` projected onto the surface, and whether each point moved less than
    :data:`PROJECTION_TOLERANCE` (metric): where the learned constraints are near dependent the
    projection can run off (seen: metres), and such a point stands for nothing demonstrated."""
    P = surface.project(X)
    return P, np.linalg.norm(surface.metric(P) - surface.metric(X), axis=1) < PROJECTION_TOLERANCE


def likely_free_region(surface: StateSurface, region: BoundedRegion, segment: np.ndarray, md: float, count: int,
                       rng: np.random.Generator) -> np.ndarray:
    """Points ``(≤ count, 4)`` on ``c_γ`` within ``md`` of a boundary segment's points
    ``segment`` ``(M, 4)``, in the bounded region (§4.3.4)."""
    if md <= 0:
        return np.zeros((0, 4))
    kept = []
    for _ in range(4):  # a few rounds of candidates; most land inside near a demonstrated boundary
        n = count - sum(len(k) for k in kept)
        if n <= 0:
            break
        R = segment[rng.integers(len(segment), size=n)]
        dst = md * (1.0 - rng.random(n))  # uniform on (0, md]
        U = np.empty_like(R)           # a random unit tangent at each R, metric coordinates
        bases = surface.tangent_bases(R)
        dims = {B.shape[1] for B in bases}
        if len(dims) == 1:             # one draw of every point's coefficients, in the same order
            coefficients = rng.normal(size=(n, dims.pop()))
            U = np.einsum("nij,nj->ni", np.stack(bases), coefficients)
        else:
            for i, B in enumerate(bases):
                U[i] = B @ rng.normal(size=B.shape[1])
        Q = surface.from_metric(surface.metric(R) + dst[:, None] * U / np.linalg.norm(U, axis=1, keepdims=True))
        Q, near = projected_near(surface, Q)
        Q = Q[near]
        kept.append(Q[region.contains(Q)])
    return np.vstack(kept) if kept else np.zeros((0, 4))


def within_corridor(surface: StateSurface, regions: list[np.ndarray], spans_by_state: dict[int, list[Span]],
                    corridor: float) -> list[np.ndarray]:
    """Each region's points ``(n, 4)`` that lie within ``corridor`` (metric) [m] of some
    demonstrated configuration of any state (:attr:`PositionParameters.corridor`)."""
    seen = [sp.X for spans in spans_by_state.values() for sp in spans if len(sp.X)]
    if not seen:
        return [r[:0] for r in regions]
    tree = cKDTree(surface.metric(np.vstack(seen)))
    return [r[tree.query(surface.metric(r), distance_upper_bound=corridor)[0] <= corridor] if len(r) else r
            for r in regions]
