"""The bounded region of a state's C-surface (thesis §4.3.3–4.3.4) and the straight-line test in it.

The *known boundaries* of a state ``γ`` are the constraints of its *boundary states* (the
demonstrated states whose constraint sets strictly contain ``γ``'s) that ``γ`` lacks. The
bounded region is the part of ``c_γ`` at least ``eps_k`` from every known boundary, on a side
of them all that some demonstrated point of ``γ`` is on (a valid bounded sub-region); beyond
the thesis, optionally one-sided near where each boundary's contact was felt. The position
commands' likely free regions and roadmap arcs (:mod:`.position_commands`) must lie in it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from ..task import metric
from .cspace import CSpaceModel
from .paths import Span
from .state_surface import StateSurface


def boundary_states(model: CSpaceModel, state: int) -> list[int]:
    """Demonstrated states whose constraint sets strictly contain ``state``'s (§4.3.3)."""
    own = set(model.states[state])
    return sorted(s for s, labels in model.states.items() if s != state and own < set(labels))


@dataclass
class BoundedRegion:
    """The union of valid bounded sub-regions of ``c_γ``.

    Attributes
    ----------
    labels : list of str
        The known boundaries ``φ_k`` (constraints of boundary states that ``γ`` lacks).
    eps : ndarray, shape (k,) [m]
    patterns : ndarray of int, shape (P, k)
        The valid sign patterns: sides of every boundary that a demonstrated point of ``γ``
        is on at least ``eps`` away from all of them.
    seen : dict of str → cKDTree, optional
        Beyond the thesis: each boundary's demonstrated configurations (metric coordinates).
        A learned C-surface is a line fitted to where its contact was felt, and is known only
        there; the sign patterns treat it as infinite, so far from its data a demonstrated
        free point may lie "behind" it and make behind a valid side, and a path can then cut
        through the support right beside where the contact was felt. So a point within
        ``seen_radius`` of a boundary's data must lie on its free side (``φ > 0``, where the
        free state's own samples lie but for the noise; docs/chapter4-commands.md).
    seen_radius : float [m]
        :attr:`PositionParameters.seen_radius` (0: ``seen`` unused).
    """

    model: CSpaceModel
    labels: list[str]
    eps: np.ndarray
    patterns: np.ndarray
    seen: dict = field(default_factory=dict)
    seen_radius: float = 0.0

    def phi(self, X) -> np.ndarray:
        from ..task.contacts import phi

        X = np.atleast_2d(X)
        if not self.labels:
            return np.zeros((len(X), 0))
        return np.column_stack([phi(self.model.constraints[lab].params, X) for lab in self.labels])

    def near(self, X) -> np.ndarray:
        """Whether each configuration is within ``eps`` of each boundary, shape ``(N, k)``."""
        return np.abs(self.phi(X)) < self.eps

    def across(self, X, held=(), trees: dict | None = None, radius: float = 0.0) -> np.ndarray:
        """Whether each configuration ``(N, 4)`` lies across a known boundary (``labels`` ``held``
        excepted) from the side every valid pattern is on: in that contact or beyond it. With
        ``trees`` (:func:`seen_trees`), only within ``radius`` (metric) [m] of that boundary's
        demonstrated configurations: a learned C-surface is a line fitted where its contact was
        felt, and its far side far from there means nothing."""
        X = np.atleast_2d(X)
        out = np.zeros(len(X), dtype=bool)
        if not self.labels or not len(self.patterns):
            return out
        P = self.phi(X)
        M = X * metric.weights(self.model.characteristic_length)
        for k, lab in enumerate(self.labels):
            side = self.patterns[:, k]
            if lab in held or not (side == side[0]).all():
                continue
            behind = side[0] * P[:, k] < 0
            if trees is not None:
                tree = trees.get(lab)
                if tree is None:
                    continue
                i = np.flatnonzero(behind)
                behind[i] = tree.query(M[i], distance_upper_bound=radius)[0] <= radius
            out |= behind
        return out

    def signs(self, X) -> tuple[np.ndarray, np.ndarray]:
        """Sign pattern of each configuration, and whether it clears every boundary by ``eps``."""
        P = self.phi(X)
        return np.where(P >= 0, 1, -1), np.all(np.abs(P) >= self.eps, axis=1)

    def contains(self, X, waive: np.ndarray | None = None) -> np.ndarray:
        """Whether each configuration ``(N, 4)`` is in the region. ``waive`` ``(N, k)``: boundaries
        whose ``eps`` does not apply at that point (within it, either side matches)."""
        X = np.atleast_2d(X)
        if not self.labels:
            return np.ones(len(X), dtype=bool)
        if len(self.patterns) == 0:
            return np.zeros(len(X), dtype=bool)
        P = self.phi(X)
        s = np.where(P >= 0, 1, -1)
        within = np.abs(P) < self.eps
        if waive is None:
            clear = ~within.any(axis=1)
            match = (s[:, None, :] == self.patterns[None, :, :]).all(axis=2).any(axis=1)
        else:
            free = waive & within                          # either side matches there
            clear = ~(within & ~waive).any(axis=1)
            match = ((s[:, None, :] == self.patterns[None, :, :]) | free[:, None, :]).all(axis=2).any(axis=1)
        ok = clear & match
        if self.seen and self.seen_radius > 0 and ok.any():
            M = X[ok] * metric.weights(self.model.characteristic_length)
            behind = np.zeros(len(M), dtype=bool)
            sides = s[ok]
            for k, lab in enumerate(self.labels):
                tree = self.seen.get(lab)
                if tree is None:
                    continue
                r = self.seen_radius
                cand = np.flatnonzero((sides[:, k] < 0) & np.all(tree.mins - r <= M, axis=1)
                                      & np.all(tree.maxes + r >= M, axis=1))
                if len(cand):
                    near = tree.query(M[cand], distance_upper_bound=r)[0] < r
                    behind[cand[near]] = True
            ok[np.flatnonzero(ok)[behind]] = False
        return ok


def bounded_region(model: CSpaceModel, state: int, boundary_states: list[int], interior: list[np.ndarray],
                   eps_factor: float, min_conditioning: float = 0.0, seen: dict | None = None,
                   seen_radius: float = 0.0, clear_patterns_only: bool = False) -> BoundedRegion:
    """The bounded region of ``state``, validated by its demonstrated points ``interior``.

    A sign pattern is valid where a demonstrated point clears every boundary by ``eps`` and has
    it (the thesis's validation, with the points too close to call left out). Where no point
    clears them all, the patterns of every point count instead, each boundary within ``eps``
    on its free side (``clear_patterns_only``: not even then, no valid sub-region).

    Boundaries whose fit separates vertex from offset worse than ``min_conditioning``
    (:attr:`.regression.Fit.conditioning`) are left out: their lines are right only near
    their few data and cut the surface elsewhere at random.
    """
    own = set(model.states[state])
    labels = sorted(lab for lab in {lab for b in boundary_states for lab in model.states[b]} - own
                    if model.constraints[lab].conditioning >= min_conditioning)
    eps = np.array([eps_factor * model.constraints[lab].rmse for lab in labels])
    region = BoundedRegion(model, labels, eps, np.zeros((0, len(labels)), dtype=int),
                           {lab: tree for lab, tree in (seen or {}).items() if lab in labels}, seen_radius)
    if labels and interior:
        X = np.vstack(interior)
        s, clear = region.signs(X)
        if clear.any():
            region.patterns = np.unique(s[clear], axis=0)
        elif not clear_patterns_only:
            # no demonstrated point clears every boundary by eps: each point's pattern then counts
            # a boundary it is within eps of on its free side (it is not in that contact; its
            # measured side there is the noise's)
            region.patterns = np.unique(np.where(region.near(X), 1, s), axis=0)
    return region


def seen_trees(model: CSpaceModel, state: int, spans_by_state: dict[int, list[Span]]) -> dict:
    """``label → cKDTree`` of the demonstrated configurations (metric) of every boundary state
    holding that label (:attr:`BoundedRegion.seen`)."""
    w = metric.weights(model.characteristic_length)
    samples: dict[str, list] = {}
    for b in boundary_states(model, state):
        X = [sp.X for sp in spans_by_state.get(b, []) if len(sp.X) and not sp.instant]
        for lab in model.states[b]:
            samples.setdefault(lab, []).extend(X)
    return {lab: cKDTree(np.vstack(S) * w) for lab, S in samples.items() if S}


#: Intermediate points tested at once by :func:`lines_are_free` (a few hundred MB of work arrays).
LINE_POINTS_PER_BATCH = 500_000


def line_samples(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Where ``n[i]`` evenly spaced intermediate points of line ``i`` lie: each point's line,
    ``(Σn,)`` ints, and its fraction along it, ``(Σn,)`` in (0, 1), ``k / (n[i] + 1)`` for
    ``k = 1 … n[i]``."""
    line = np.repeat(np.arange(len(n)), n)
    return line, ((np.arange(len(line)) - np.repeat(np.cumsum(n) - n, n)) + 1) / np.repeat(n + 1, n)


def lines_are_free(surface: StateSurface, region: BoundedRegion, A: np.ndarray, B: np.ndarray,
                    checks: int, step: float = 0.0, skip: np.ndarray | None = None,
                    both_ends: bool = False) -> np.ndarray:
    """Whether each straight line ``A[i]``–``B[i]`` stays in the bounded region (its
    intermediate points, projected onto the surface, are all inside): at least ``checks`` of
    them, and with ``step > 0`` at most ``step`` apart (metric). ``skip`` ``(N,)`` [m]: the
    points that close to ``A[i]`` are not tested (``A[i]`` is a demonstrated point, free by the
    process monitor's word, and so is what lies within a boundary's ``eps`` of it);
    ``both_ends``: ``B[i]`` is a demonstrated point too, and ``skip`` applies at both ends."""
    if len(A) == 0:
        return np.ones(len(A), dtype=bool)
    n = np.full(len(A), checks, dtype=int)
    length = np.linalg.norm(surface.metric(B) - surface.metric(A), axis=1)
    if step > 0:
        n = np.maximum(n, np.ceil(length / step).astype(int) - 1)
    if not n.any():
        return np.ones(len(A), dtype=bool)
    if n.sum() > LINE_POINTS_PER_BATCH and len(A) > 1:  # in batches of lines, so that memory stays bounded
        cut = np.searchsorted(np.cumsum(n), np.arange(1, int(np.ceil(n.sum() / LINE_POINTS_PER_BATCH)))
                              * LINE_POINTS_PER_BATCH)
        parts = np.split(np.arange(len(A)), np.unique(np.clip(cut, 1, len(A) - 1)))
        return np.concatenate([lines_are_free(surface, region, A[i], B[i], checks, step,
                                              None if skip is None else skip[i], both_ends) for i in parts])
    line, s = line_samples(n)
    waive = None
    if skip is not None:
        tested = s * length[line] >= skip[line]
        if both_ends:
            tested &= (1 - s) * length[line] >= skip[line]
        line, s = line[tested], s[tested]
        # boundaries the demonstrated end lies within eps of: it was free there, so is the line near it
        if len(region.labels):
            near = region.near(A) | (region.near(B) if both_ends else False)
            waive = near[line] & (skip[line] > 0)[:, None]
    P = A[line] * (1 - s)[:, None] + B[line] * s[:, None]
    inside = region.contains(surface.project(P), waive)
    free = np.ones(len(A), dtype=bool)
    free[np.unique(line[~inside])] = False
    return free
