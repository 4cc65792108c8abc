"""Force commands F(t) along a position command (thesis §4.4).

A command's points are of three kinds (Fig. 4.10): (a) demonstrated points of one interior
segment, (b) undemonstrated points from likely free regions, (c) undemonstrated points
between two interior segments. For each:

- **(a)** the wrench measured there, projected onto the force-control space (the span of
  the state's C-surface gradients, made orthonormal by Gram–Schmidt, eqs. 4.6–4.8), which
  removes friction (it lies in the tangent space), then smoothed along time by a moving
  average repeated a few times, and projected again;
- **(b), (c)** the direction from the force-control space at the point (the neighbours'
  directions interpolated by arc length, then projected), and the magnitude a cubic in arc
  length matching the smoothed magnitudes and their rates at both ends (eqs. 4.9–4.12).
  A demonstrated run of a single point has no rate of its own: at the end of the command
  it is zero, elsewhere the mean of the secant slopes to its neighbours (§4.4.3).
  Eq. 4.11 as printed gives ``a3`` a ``−(ḟ_end + ḟ_0)/L²`` term; the cubic only meets
  the end conditions of eq. 4.10 with ``+``, which is used here.

Forces and gradients are compared in the coordinates ``(Fy, Fz, T/ρ)`` dual to the metric
``(y, z, ρθ)``, so that "orthogonal" means no power along the surface whatever the units.
Wrenches are ``[Fy, Fz, T]`` [N, N, N m], what the spindle presses into the supports.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import uniform_filter1d

from ..task.metric import weights
from .cspace import CSpaceModel
from .position_commands import PositionCommand, Roadmap


@dataclass(frozen=True)
class ForceParameters:
    """Smoothing of demonstrated force (§4.4.1).

    Attributes
    ----------
    window : int
        Samples in the moving average (at the recordings' rate).
    repeats : int
        How many times it is applied.
    """

    window: int = 9
    repeats: int = 3


@dataclass
class ForceCommand:
    """``F(t)``: one force vector per point of a position command.

    Attributes
    ----------
    F : ndarray, shape (N, 3)
        The command ``[Fy, Fz, T]`` [N, N, N m].
    kind : ndarray of str, shape (N,)
        ``"a"``, ``"b"`` or ``"c"`` (see the module docstring).
    demonstrated, projected : ndarray, shape (N, 3)
        At (a) points, the measured wrench and its projection before smoothing (NaN elsewhere).
    """

    F: np.ndarray
    kind: np.ndarray
    demonstrated: np.ndarray
    projected: np.ndarray


def force_basis(model: CSpaceModel, state: int, x, only=None) -> np.ndarray:
    """Orthonormal basis ``(3, k)`` of the force-control space at ``x``, dual coordinates.

    Gram–Schmidt (a QR factorisation) of the state's gradients ``∂φ_j/∂(y, z, ρθ)``; gradients
    that depend on the others add nothing. ``only``, a boolean mask over the state's
    constraints, keeps just those.
    """
    if not model.states[state] or (only is not None and not np.any(only)):
        return np.zeros((3, 0))
    rho = model.characteristic_length
    G = model.gradient(state, x)[:, :3] / weights(rho)[:3]
    if only is not None:
        G = G[np.asarray(only, dtype=bool)]
    return span_basis(G)


def span_basis(G: np.ndarray) -> np.ndarray:
    """Orthonormal basis ``(3, k)`` of the span of the rows of ``G`` ``(m, 3)`` (QR, dependent rows dropped)."""
    if len(G) == 0:
        return np.zeros((3, 0))
    Q, R = np.linalg.qr(np.asarray(G, dtype=float).T)
    keep = np.abs(np.diag(R)) > 1e-9 * max(np.abs(R).max(), 1e-300)
    return Q[:, keep]


def _dual(W, rho) -> np.ndarray:
    return np.asarray(W, dtype=float) / weights(rho)[:3]


def _physical(Fd, rho) -> np.ndarray:
    return np.asarray(Fd, dtype=float) * weights(rho)[:3]


def project_onto_force_space(model: CSpaceModel, state: int, X, W) -> np.ndarray:
    """Each wrench ``W[i]`` projected onto the force-control space at ``X[i]`` (eq. 4.8)."""
    rho = model.characteristic_length
    out = np.zeros((len(X), 3))
    for i, (x, w) in enumerate(zip(np.atleast_2d(X), _dual(np.atleast_2d(W), rho), strict=True)):
        S = force_basis(model, state, x)
        out[i] = S @ (S.T @ w)
    return _physical(out, rho)


def smooth(F: np.ndarray, params: ForceParameters) -> np.ndarray:
    """Moving average of ``params.window`` samples, ``params.repeats`` times (ends held)."""
    out = np.asarray(F, dtype=float).copy()
    if len(out) < 2 or params.window <= 1:
        return out
    for _ in range(params.repeats):
        out = uniform_filter1d(out, size=min(params.window, len(out)), axis=0, mode="nearest")
    return out


def clean_segment_force(model: CSpaceModel, state: int, X, W, params: ForceParameters):
    """A demonstrated segment's force: projected, smoothed, projected again → ``(N, 3)`` each."""
    projected = project_onto_force_space(model, state, X, W)
    return projected, project_onto_force_space(model, state, X, smooth(projected, params))


def tangential_fraction(model: CSpaceModel, state: int, X, F) -> np.ndarray:
    """``|f − proj(f)| / |f|`` per point (0 for a zero force): the part along the surface."""
    rho = model.characteristic_length
    out = np.zeros(len(F))
    for i, (x, f) in enumerate(zip(np.atleast_2d(X), _dual(np.atleast_2d(F), rho), strict=True)):
        n = np.linalg.norm(f)
        if n > 0:
            S = force_basis(model, state, x)
            out[i] = np.linalg.norm(f - S @ (S.T @ f)) / n
    return out


def force_command(model: CSpaceModel, roadmap: Roadmap, command: PositionCommand,
                  params: ForceParameters | None = None) -> ForceCommand:
    """``F(t)`` for ``command``, planned on ``roadmap`` (which holds the demonstrated wrenches)."""
    params = params or ForceParameters()
    state, X, origin = command.state, command.X, command.origin
    rho = model.characteristic_length
    n = len(X)
    F = np.zeros((n, 3))
    demo = np.full((n, 3), np.nan)
    proj = np.full((n, 3), np.nan)
    kind = np.full(n, "b", dtype="<U1")
    cleaned: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    for g in sorted({int(g) for g in origin[:, 0] if g >= 0}):
        seg = roadmap.interior[g]
        cleaned[g] = clean_segment_force(model, state, seg.X, seg.span.W, params)
    is_a = origin[:, 0] >= 0
    for i in np.flatnonzero(is_a):
        g, k = int(origin[i, 0]), int(origin[i, 1])
        F[i], proj[i], demo[i] = cleaned[g][1][k], cleaned[g][0][k], roadmap.interior[g].span.W[k]
        kind[i] = "a"
    if not model.states[state] or is_a.all():
        return ForceCommand(F, kind, demo, proj)

    M = roadmap.surface.metric(X)
    arc = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(M, axis=0), axis=1))]
    Fd = _dual(F, rho)
    mag = np.linalg.norm(Fd, axis=1)
    # (a) runs, inclusive, split where the path jumps to another segment or sample
    runs = [piece for run in _runs(is_a) for piece in _split_jumps(origin, *run)]
    # each (a) run's magnitude rate at its two ends [N per metre of path]
    rates = []
    for s, e in runs:
        if e > s:
            rates.append(((mag[min(s + 1, e)] - mag[s]) / max(arc[min(s + 1, e)] - arc[s], 1e-12),
                          (mag[e] - mag[max(e - 1, s)]) / max(arc[e] - arc[max(e - 1, s)], 1e-12)))
        else:
            rates.append(None)
    for r, (s, _) in enumerate(runs):  # single-point runs (§4.4.3)
        if rates[r] is not None:
            continue
        if r == 0 or r == len(runs) - 1:
            rates[r] = (0.0, 0.0)
        else:
            back = (mag[s] - mag[runs[r - 1][1]]) / max(arc[s] - arc[runs[r - 1][1]], 1e-12)
            ahead = (mag[runs[r + 1][0]] - mag[s]) / max(arc[runs[r + 1][0]] - arc[s], 1e-12)
            rates[r] = (0.5 * (back + ahead),) * 2
    for r in range(len(runs) - 1):  # the gaps: kinds (b) and (c)
        i0, i1 = runs[r][1], runs[r + 1][0]
        if i1 - i0 < 2:
            continue
        between = origin[i0, 0] != origin[i1, 0]
        L = arc[i1] - arc[i0]
        for i in range(i0 + 1, i1):
            Ll = arc[i] - arc[i0]
            magnitude = magnitude_spline(mag[i0], mag[i1], rates[r][1], rates[r + 1][0], L, Ll)
            u = Ll / L
            guess = (1 - u) * Fd[i0] + u * Fd[i1]
            S = force_basis(model, state, X[i])
            d = S @ (S.T @ guess)
            if np.linalg.norm(d) < 1e-12:
                d = S[:, 0]
            Fd[i] = max(magnitude, 0.0) * d / np.linalg.norm(d)
            kind[i] = "c" if between else "b"
    return ForceCommand(_physical(Fd, rho), kind, demo, proj)


def magnitude_spline(f0: float, f1: float, d0: float, d1: float, L: float, s):
    """The cubic of eqs. 4.10–4.12 at arc length ``s``: ``f0``, ``f1`` at ``0`` and ``L`` with
    rates ``d0``, ``d1`` there."""
    a2 = 3 / L**2 * (f1 - f0) - 2 / L * d0 - 1 / L * d1
    a3 = -2 / L**3 * (f1 - f0) + 1 / L**2 * (d1 + d0)
    return f0 + d0 * s + a2 * s**2 + a3 * s**3


def _split_jumps(origin: np.ndarray, start: int, end: int) -> list[tuple[int, int]]:
    """Split the (a) run ``start..end`` where consecutive points are not consecutive samples
    of one segment."""
    out, s = [], start
    for i in range(start, end):
        if origin[i + 1, 0] != origin[i, 0] or abs(origin[i + 1, 1] - origin[i, 1]) != 1:
            out.append((s, i))
            s = i + 1
    out.append((s, end))
    return out


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Inclusive ``(start, end)`` of each run of True."""
    out, start = [], None
    for i, m in enumerate(mask):
        if m and start is None:
            start = i
        if not m and start is not None:
            out.append((start, i - 1))
            start = None
    if start is not None:
        out.append((start, len(mask) - 1))
    return out
