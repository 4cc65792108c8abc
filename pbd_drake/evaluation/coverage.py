"""How much of a true C-surface a constraint's data cover (scoring only; uses ground truth).

A primitive C-surface (one vertex on one edge) is parametrised by where along the edge the
contact is (``u`` [m] from the edge's first vertex), the orientation ``θ`` and, for the head,
the compression ``δ``. Its *extent* is the range of ``u`` and of ``θ`` over which the contact
can be made, at some compression, without any body penetrating another (sampled on a grid,
with ``|θ| ≤`` :data:`THETA_LIMIT`). A data set covers the surface in proportion to the spans of its own
``u`` and ``θ`` (5th to 95th percentile, from the true poses where the recordings have them).

The thesis (§3.5.3) explains inaccurate estimates by this: data on a small part of a surface
(or along one curve of it) fit a family of surfaces, and turning is what separates the
vertex from the offset. :data:`COMPARABLE` is the fraction of
the extent above which a data set counts as covering a surface.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..task.contacts import ContactPair
from ..task.geometry import SUPPORTS, TaskGeometry, rotation

#: Orientations [rad] considered when sampling a surface's extent.
THETA_LIMIT = 0.8
#: A data span of at least this fraction of the extent is "comparable" to it.
COMPARABLE = 0.5


@dataclass(frozen=True)
class Coverage:
    """Spans of a data set against the extent of its true C-surface.

    Attributes
    ----------
    u_span, u_extent : float [m]
        Along the edge: the data's span and the surface's.
    theta_span, theta_extent : float [rad]
    """

    u_span: float
    u_extent: float
    theta_span: float
    theta_extent: float

    @property
    def u_fraction(self) -> float:
        return self.u_span / self.u_extent if self.u_extent > 0 else 1.0

    @property
    def theta_fraction(self) -> float:
        return self.theta_span / self.theta_extent if self.theta_extent > 0 else 1.0

    @property
    def known(self) -> bool:
        """Whether the sampling found the surface's extent (a contact possible only at one
        point, such as a vertex meeting a corner, has none on the grid)."""
        return self.u_extent > 0 and self.theta_extent > 0

    @property
    def comparable(self) -> bool:
        """The data cover a comparable part of the surface both along the edge and in θ.

        Both are needed: a single sweep (one curve on the two-dimensional surface) fits a
        whole family of surfaces, so sliding alone, or turning alone, leaves it open.
        """
        return self.known and self.u_fraction >= COMPARABLE and self.theta_fraction >= COMPARABLE

    def as_dict(self) -> dict:
        return {"u_span": self.u_span, "u_extent": self.u_extent, "theta_span": self.theta_span,
                "theta_extent": self.theta_extent, "extent_known": self.known,
                "comparable": self.comparable}


def _edge_local(g: TaskGeometry, pair: ContactPair) -> tuple[np.ndarray, np.ndarray]:
    body, i = g.edge_owner(pair.edge)
    poly = g.polygons[body].vertices
    return poly[i], poly[(i + 1) % len(poly)]


def _origins(g: TaskGeometry, moving: str, frame_origin: np.ndarray, theta: np.ndarray,
             delta: np.ndarray) -> np.ndarray:
    """Spindle configurations ``(N, 4)`` whose ``moving`` frame sits at ``frame_origin``."""
    p = frame_origin.copy()
    if moving == "head":  # frame_pose: head origin = (y, z) + R(θ)(0, −δ)
        p[:, 0] -= delta * np.sin(theta)
        p[:, 1] += delta * np.cos(theta)
    return np.column_stack([p, theta, delta])


def contact_coordinate(g: TaskGeometry, pair: ContactPair, X) -> np.ndarray:
    """Where along its edge the contact is, ``u`` [m], at configurations ``X`` ``(N, 4)``."""
    X = np.atleast_2d(np.asarray(X, dtype=float))
    vbody, vi = g.vertex_owner(pair.vertex)
    ebody, _ = g.edge_owner(pair.edge)
    P, Q = _edge_local(g, pair)
    out = np.empty(len(X))
    for k, x in enumerate(X):
        Rv, pv = g.frame_pose(vbody, x)
        Re, pe = g.frame_pose(ebody, x)
        v = Rv @ g.polygons[vbody].vertices[vi] + pv
        p, q = Re @ P + pe, Re @ Q + pe
        t = (q - p) / np.linalg.norm(q - p)
        out[k] = t @ (v - p)
    return out


def place_on_surface(g: TaskGeometry, pair: ContactPair, u, theta, delta) -> np.ndarray:
    """Configurations ``(N, 4)`` with ``pair``'s contact at ``u`` [m] along its edge, at
    orientations ``theta`` [rad] and compressions ``delta`` [m] (arrays of one length)."""
    U, TH, DL = (np.atleast_1d(np.asarray(a, dtype=float)) for a in (u, theta, delta))
    P, Q = _edge_local(g, pair)
    T = (Q - P) / np.linalg.norm(Q - P)
    vbody, vi = g.vertex_owner(pair.vertex)
    if pair.kind == "ve":  # the moving vertex at the support edge's point u
        v = g.polygons[vbody].vertices[vi]
        origin = P + U[:, None] * T - np.array([rotation(t) @ v for t in TH])
    else:  # the moving edge's point u at the support vertex
        w = g.polygons[vbody].vertices[vi]
        origin = w - np.array([rotation(t) @ e for t, e in zip(TH, P + U[:, None] * T, strict=True)])
    return _origins(g, pair.moving_body, origin, TH, DL)


def surface_samples(g: TaskGeometry, pair: ContactPair, oracle, n_u: int = 60, n_theta: int = 41) -> np.ndarray:
    """Feasible ``(u, θ)`` pairs on the true C-surface of ``pair``, shape ``(M, 2)``."""
    P, Q = _edge_local(g, pair)
    # δ for the body's contacts too: the spindle only fits between the supports compressed
    deltas = np.linspace(0.0, g.max_compression, 5)
    U, TH, DL = (a.ravel() for a in np.meshgrid(np.linspace(0.0, float(np.linalg.norm(Q - P)), n_u),
                                                  np.linspace(-THETA_LIMIT, THETA_LIMIT, n_theta), deltas))
    ok = oracle.penetration_many(place_on_surface(g, pair, U, TH, DL)) == 0.0
    return np.column_stack([U[ok], TH[ok]])


def coverage(g: TaskGeometry, pair: ContactPair, oracle, X) -> Coverage:
    """Coverage of the true C-surface of ``pair`` by configurations ``X`` on it."""
    assert pair.edge_body in SUPPORTS or pair.vertex_body in SUPPORTS
    surf = surface_samples(g, pair, oracle)
    X = np.atleast_2d(np.asarray(X, dtype=float))
    if len(X) == 0:
        u_span = th_span = 0.0
    else:
        u = contact_coordinate(g, pair, X)
        lo, hi = np.percentile(u, [5, 95])
        u_span = float(hi - lo)
        lo, hi = np.percentile(X[:, 2], [5, 95])
        th_span = float(hi - lo)
    if len(surf) == 0:
        return Coverage(u_span, 0.0, th_span, 0.0)
    return Coverage(u_span, float(np.ptp(surf[:, 0])), th_span, float(np.ptp(surf[:, 1])))
