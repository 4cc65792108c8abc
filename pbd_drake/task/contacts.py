"""Vertex–edge contacts, their thesis types, and true C-surface equations (thesis §3.3, §3.5.1).

A contact pairs a vertex of one body with an edge of another, one of them a moving body
(head or spindle body) and the other a support. Its constraint type
(:class:`.contact_type.ContactType`) is one of the thesis's four

=======  =====================================  ==========================
type     vertex / edge                          regression model (thesis)
=======  =====================================  ==========================
``hev``  left-support vertex on a head edge     eq. 3.6
``hve``  head vertex on a left-support edge     eq. 3.7
``bev``  right-support vertex on a body edge    eq. 3.4
``bve``  body vertex on a right-support edge    eq. 3.3
=======  =====================================  ==========================

or, for the head/right-support and body/left-support contacts which the thesis's demonstrator
never made, ``hev_right``, ``hve_right``, ``bev_left`` and ``bve_left``.

C-surface parameters ``(b, c, d, e, f)`` (our reading of eqs. 3.3–3.8; the thesis's
figures that fix the convention are not in its text). ``M`` is the moving body's frame
(``B`` for the body, ``H`` for the head, where ``H`` is ``B`` shifted by ``s(δ) = (0, -δ)``):

- ``*ve`` (moving vertex on a support edge): ``(c, d)`` is the vertex in ``M``; ``(e, f)``
  the edge's unit outward normal in ``T``; ``b`` its offset, ``(e, f)·q = b`` on the edge line.
  ``φ = (e, f) · (p + R(θ) ((c, d) + s(δ))) − b``.
- ``*ev`` (support vertex on a moving edge): ``(c, d)`` is the vertex in ``T``; ``(e, f)``
  the edge's unit outward normal in ``M``; ``b`` its offset in ``M``.
  ``φ = (e, f) · (R(θ)ᵀ ((c, d) − p) − s(δ)) − b``.

``s(δ) = 0`` for the body. ``φ`` is the signed distance [m] of the vertex from the edge's
line, positive on the free side, so ``φ = 0`` on the C-surface.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import polygon as pg
from .contact_type import NOMINAL_SUPPORT, ContactType
from .geometry import BODY_NAMES, MOVING_BODIES, SUPPORTS, TaskGeometry


@dataclass(frozen=True)
class ContactPair:
    """A vertex of one body against an edge of another (not yet "active")."""

    vertex: str
    edge: int
    vertex_body: str
    edge_body: str

    @property
    def label(self) -> str:
        """Thesis-style name, ``vertex-edge`` (``"a-11"``)."""
        return f"{self.vertex}-{self.edge}"

    @property
    def moving_body(self) -> str:
        return self.vertex_body if self.vertex_body in MOVING_BODIES else self.edge_body

    @property
    def support(self) -> str:
        return self.edge_body if self.vertex_body in MOVING_BODIES else self.vertex_body

    @property
    def kind(self) -> str:
        """``"ve"``: moving vertex on support edge; ``"ev"``: support vertex on moving edge."""
        return "ve" if self.vertex_body in MOVING_BODIES else "ev"

    @property
    def nominal(self) -> bool:
        """Head with left support or body with right support (the thesis's four types)."""
        return NOMINAL_SUPPORT[self.moving_body] == self.support

    @property
    def type(self) -> str:
        """``hev``, ``hve``, ``bev``, ``bve``, or one of those with ``_left``/``_right``
        (the value of its :class:`.contact_type.ContactType`)."""
        return ContactType.of(self.moving_body, self.kind, self.support).value


def support_of_type(ctype: str) -> str:
    """The support of a constraint type: ``hev``, ``hve`` → ``left_support``; ``bev``, ``bve`` →
    ``right_support``; a ``_left``/``_right`` suffix says so (``bve_left`` → ``left_support``).
    (:attr:`.contact_type.ContactType.support` of the type, read as saved models may write it.)"""
    return ContactType.parse(ctype, any_suffix=True).support


@dataclass(frozen=True)
class CSurfaceParams:
    """Parameters of one primitive C-surface (see the module docstring).

    Attributes
    ----------
    type : str
        Contact type (``"hve"`` …); fixes the model.
    b : float, [m]
    c, d : float, [m]
    e, f : float, unit vector components
    """

    type: str
    b: float
    c: float
    d: float
    e: float
    f: float

    def as_dict(self) -> dict[str, float]:
        return {"b": self.b, "c": self.c, "d": self.d, "e": self.e, "f": self.f}


def _hidden_head_features(g: TaskGeometry) -> tuple[set[int], set[int]]:
    """Head vertex/edge indices that stay inside the body for every δ (they can never touch)."""
    head = g.polygons["head"].vertices
    body = g.polygons["body"].vertices
    deltas = np.linspace(0.0, g.max_compression, 9)
    hidden_v = {i for i in range(len(head))
                if all(pg.points_inside(head[i:i + 1] - [0.0, dl], body)[0] for dl in deltas)}
    hidden_e = set()
    for i in range(len(head)):
        j = (i + 1) % len(head)
        mid = 0.5 * (head[i] + head[j])
        if i in hidden_v and j in hidden_v and all(
            pg.points_inside(mid[None] - [0.0, dl], body)[0] for dl in deltas
        ):
            hidden_e.add(i)
    return hidden_v, hidden_e


def candidate_contacts(g: TaskGeometry) -> tuple[ContactPair, ...]:
    """Every vertex–edge pair that can ever be in contact, in canonical order.

    Canonical order: the thesis's four types first, then the others; within each, by
    vertex (labelling order) then edge number. State ids are built on this order.
    Head vertices and edges hidden inside the body for every δ are left out.
    """
    hidden_v, hidden_e = _hidden_head_features(g)
    vertex_rank = {v: i for i, v in enumerate(g.vertex_labels)}
    pairs = []
    for moving in MOVING_BODIES:
        mpoly = g.polygons[moving]
        for support in SUPPORTS:
            spoly = g.polygons[support]
            for i, v in enumerate(mpoly.vertex_labels):
                if moving == "head" and i in hidden_v:
                    continue
                for e in spoly.edge_labels:
                    pairs.append(ContactPair(v, e, moving, support))
            for v in spoly.vertex_labels:
                for i, e in enumerate(mpoly.edge_labels):
                    if moving == "head" and i in hidden_e:
                        continue
                    pairs.append(ContactPair(v, e, support, moving))
    pairs.sort(key=lambda c: (not c.nominal, vertex_rank[c.vertex], c.edge))
    return tuple(pairs)


def pair_from_label(g: TaskGeometry, label: str) -> ContactPair:
    """The :class:`ContactPair` named ``label`` (``"a-11"``). ``ValueError`` if none."""
    try:
        v, e = label.rsplit("-", 1)
        edge = int(e)
        vbody, _ = g.vertex_owner(v)
        ebody, _ = g.edge_owner(edge)
    except (ValueError, KeyError):
        raise ValueError(f"{label!r} does not name a vertex-edge pair of this task") from None
    pair = ContactPair(v, edge, vbody, ebody)
    if (vbody in MOVING_BODIES) == (ebody in MOVING_BODIES):
        raise ValueError(f"{label!r} pairs two {'moving bodies' if vbody in MOVING_BODIES else 'supports'}")
    return pair


def true_parameters(g: TaskGeometry, pair: ContactPair) -> CSurfaceParams:
    """Ground-truth ``(b, c, d, e, f)`` of ``pair``'s C-surface, from the geometry file."""
    vbody, vi = g.vertex_owner(pair.vertex)
    ebody, ei = g.edge_owner(pair.edge)
    vpoly, epoly = g.polygons[vbody], g.polygons[ebody]
    c, d = vpoly.vertices[vi]
    n = epoly.outward_normals[ei]
    b = float(n @ epoly.vertices[ei])
    return CSurfaceParams(pair.type, b, float(c), float(d), float(n[0]), float(n[1]))


def _unpack(X):
    X = np.atleast_2d(np.asarray(X, dtype=float))
    return X[:, 0], X[:, 1], X[:, 2], X[:, 3]


# The C-surface formulas of the module docstring, once. Their arguments broadcast: one surface's
# floats against a run of samples (:func:`phi`, :func:`phi_gradient`), or every surface's
# parameters (K,) against the samples as columns (N, 1) (:func:`phi_and_gradients`). ``s_z`` is
# the head's shift along z_B, ``−δ`` (``0`` for the body); ``qz = d + s_z``.

def _phi_ve(y, z, ct, st, qz, c, e, f, b):
    """``φ`` of a moving vertex ``(c, d)`` on a support edge."""
    return e * (y + ct * c - st * qz) + f * (z + st * c + ct * qz) - b


def _phi_ev(y, z, ct, st, s_z, c, d, e, f, b):
    """``φ`` of a support vertex ``(c, d)`` on a moving edge."""
    ry, rz = c - y, d - z
    return e * (ct * ry + st * rz) + f * (-st * ry + ct * rz - s_z) - b


def _gradient_ve(ct, st, qz, c, e, f):
    """``∂φ/∂[y, z, θ]`` and ``∂φ/∂δ`` of a head vertex (a body vertex's is 0) on a support edge."""
    return e, f, e * (-st * c - ct * qz) + f * (ct * c - st * qz), e * st - f * ct


def _gradient_ev(y, z, ct, st, c, d, e, f):
    """``∂φ/∂[y, z, θ]`` and ``∂φ/∂δ`` of a support vertex on a head edge (a body edge's is 0)."""
    ry, rz = c - y, d - z
    return -(e * ct - f * st), -(e * st + f * ct), e * (-st * ry + ct * rz) + f * (-ct * ry - st * rz), f


def phi(params: CSurfaceParams, X) -> np.ndarray:
    """C-surface function ``φ(x)`` [m] at configurations ``X``, shape ``(N, 4)`` → ``(N,)``."""
    y, z, th, dl = _unpack(X)
    ctype = ContactType.parse(params.type, any_suffix=True)
    s_z = -dl if ctype.head else np.zeros_like(dl)
    ct, st = np.cos(th), np.sin(th)
    if ctype.kind == "ve":
        return _phi_ve(y, z, ct, st, params.d + s_z, params.c, params.e, params.f, params.b)
    return _phi_ev(y, z, ct, st, s_z, params.c, params.d, params.e, params.f, params.b)


def phi_gradient(params: CSurfaceParams, X) -> np.ndarray:
    """``∇φ = ∂φ/∂[y, z, θ, δ]`` at ``X``, shape ``(N, 4)`` → ``(N, 4)`` [1, 1, m, 1]."""
    y, z, th, dl = _unpack(X)
    ctype = ContactType.parse(params.type, any_suffix=True)
    ct, st = np.cos(th), np.sin(th)
    out = np.zeros((len(y), 4))
    if ctype.kind == "ve":
        s_z = -dl if ctype.head else np.zeros_like(dl)
        columns = _gradient_ve(ct, st, params.d + s_z, params.c, params.e, params.f)
    else:
        columns = _gradient_ev(y, z, ct, st, params.c, params.d, params.e, params.f)
    for k in range(4 if ctype.head else 3):
        out[:, k] = columns[k]
    return out


#: Per list of C-surface parameters: its types and coefficients as arrays (:func:`_surface_arrays`).
_SURFACES: dict[int, tuple] = {}


def _surface_arrays(params) -> tuple:
    """``(ve, head, c, d, e, f, b)``, each ``(K,)``, of the C-surfaces ``params``; computed once per
    list object (the process monitor evaluates the same list at every sample)."""
    entry = _SURFACES.get(id(params))
    if entry is None or entry[0] is not params:
        types = [ContactType.parse(p.type, any_suffix=True) for p in params]
        entry = (params, np.array([t.kind == "ve" for t in types], dtype=bool),
                 np.array([t.head for t in types], dtype=bool),
                 *(np.array([getattr(p, key) for p in params], dtype=float) for key in "cdefb"))
        if len(_SURFACES) > 64:
            _SURFACES.clear()
        _SURFACES[id(params)] = entry
    return entry[1:]


def phi_and_gradients(params, X, shift=None) -> tuple[np.ndarray, np.ndarray]:
    """``φ_k`` ``(N, K)`` [m] and ``∇φ_k = ∂φ_k/∂[y, z, θ, δ]`` ``(N, K, 4)`` [1, 1, m, 1] of the
    C-surfaces ``params`` (a list of K) at configurations ``X`` ``(N, 4)``, all at once: the
    formulas of :func:`phi` and :func:`phi_gradient`, element for element (both forms are
    evaluated for every surface and each surface takes its own).

    ``shift`` ``(K, 2)`` [m]: each C-surface with its support moved by that much (the spindle
    evaluated that much back).
    """
    X = np.atleast_2d(np.asarray(X, dtype=float))
    n, k = len(X), len(params)
    y, z, th, dl = (X[:, i:i + 1] for i in range(4))
    if shift is not None:
        y, z = y - shift[:, 0], z - shift[:, 1]
    ve, head, c, d, e, f, b = _surface_arrays(params)
    ct, st = np.cos(th), np.sin(th)
    s_z = np.where(head, -dl, 0.0)                         # (N, K)
    qz = d + s_z
    Z = np.where(ve, _phi_ve(y, z, ct, st, qz, c, e, f, b), _phi_ev(y, z, ct, st, s_z, c, d, e, f, b))
    on_edge, on_vertex = _gradient_ve(ct, st, qz, c, e, f), _gradient_ev(y, z, ct, st, c, d, e, f)
    G = np.empty((n, k, 4))
    for j in range(3):
        G[:, :, j] = np.where(ve, on_edge[j], on_vertex[j])
    G[:, :, 3] = np.where(head, np.where(ve, on_edge[3], on_vertex[3]), 0.0)
    return Z, G


def signed_distance(g: TaskGeometry, pair: ContactPair, x) -> float:
    """``φ`` evaluated directly on the placed polygons (independent of the parameters)."""
    vbody, vi = g.vertex_owner(pair.vertex)
    ebody, ei = g.edge_owner(pair.edge)
    v = g.placed(vbody, x)[vi]
    epoly = g.placed(ebody, x)
    p, q = epoly[ei], epoly[(ei + 1) % len(epoly)]
    t = (q - p) / np.linalg.norm(q - p)
    n = np.array([t[1], -t[0]])
    return float(n @ (v - p))


__all__ = [
    "ContactType", "ContactPair", "CSurfaceParams", "candidate_contacts", "pair_from_label",
    "true_parameters", "phi", "phi_gradient", "phi_and_gradients", "signed_distance", "BODY_NAMES",
]
