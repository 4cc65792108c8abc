"""C-surface regression (thesis §3.5): the four models linearised, total least squares by SVD.

Each constraint type has one regression model (eqs. 3.3–3.8). In the parameters
``(b, c, d, e, f)`` of :mod:`pbd_drake.task.contacts` (``(c, d)`` the vertex, ``(e, f)`` the
edge's unit normal, ``b`` its offset), every model is linear in five transformed variables
``X`` (eq. 3.9), with ``p = (y, z)`` the moving frame's origin — the body frame for body
types, the head frame ``p + R(θ)(0, −δ)`` for head types:

- vertex on a support edge (``bve``, ``hve``):
  ``X = [p_y, p_z, cos θ, sin θ, 1]``, ``w = [e, f, ec + fd, fc − ed, −b]``;
- support vertex on a moving edge (``bev``, ``hev``):
  ``X = [cos θ, sin θ, p_y cos θ + p_z sin θ, p_y sin θ − p_z cos θ, 1]``,
  ``w = [ec + fd, ed − fc, −e, f, −b]``.

``X w = φ`` is the vertex's distance from the edge's line once ``‖(e, f)‖ = 1``. The fit
minimises the sum of squared distances ``Σ φ²`` (eq. 3.11's SSE, measured as the physical
distance): a partial total least squares (Golub and Van Loan). The two columns that carry
the normal ``(e, f)`` are fitted by SVD under ``‖(e, f)‖ = 1``, after projecting out the
other three by least squares (their coefficients give the vertex and the offset). Plain TLS
of all five columns (the thesis's normalisation) collapses when ``θ`` hardly varies, since
``cos θ``, ``sin θ`` and ``1`` are then nearly collinear; the partial form keeps the normal
well determined and leaves only the vertex/offset split to the data's range, which
:attr:`Fit.conditioning` reports. The physical parameters follow in closed form. The sign of
``(e, f, b)`` (which side of the surface is free) is not in the contact data; it comes from the
motion across the constraint's gains and losses: making a contact decreases ``φ`` and breaking
one increases it, so with the right sign
``∇φ · Δx < 0`` at a gain and ``> 0`` at a loss (votes weighted by their size).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..task.contact_type import ContactType
from ..task.contacts import CSurfaceParams, phi


def model_of(ctype: str) -> tuple[str, str]:
    """``(moving body, kind)`` of a constraint type: ``("head" | "body", "ve" | "ev")``."""
    t = ContactType.parse(ctype, any_suffix=True)
    return t.moving_body, t.kind


def frame_origin(ctype: str, X: np.ndarray) -> np.ndarray:
    """Moving frame origin ``(N, 2)`` for configurations ``X`` ``(N, 4)``."""
    X = np.atleast_2d(X)
    body, _ = model_of(ctype)
    p = X[:, :2].copy()
    if body == "head":
        th, dl = X[:, 2], X[:, 3]
        p[:, 0] += dl * np.sin(th)
        p[:, 1] -= dl * np.cos(th)
    return p


def transformed(ctype: str, X: np.ndarray) -> np.ndarray:
    """The transformed variables of eq. 3.9, shape ``(N, 5)``."""
    p = frame_origin(ctype, X)
    th = np.atleast_2d(X)[:, 2]
    c, s = np.cos(th), np.sin(th)
    one = np.ones_like(c)
    if model_of(ctype)[1] == "ve":
        return np.column_stack([p[:, 0], p[:, 1], c, s, one])
    return np.column_stack([c, s, p[:, 0] * c + p[:, 1] * s, p[:, 0] * s - p[:, 1] * c, one])


def params_from_coefficients(ctype: str, w: np.ndarray) -> CSurfaceParams:
    """Physical ``(b, c, d, e, f)`` from transformed coefficients ``w`` (any scale)."""
    w = np.asarray(w, dtype=float)
    if model_of(ctype)[1] == "ve":
        e, f = w[0], w[1]
    else:
        e, f = -w[2], w[3]
    scale = np.hypot(e, f)
    if scale < 1e-12:
        raise ValueError("degenerate fit: no normal direction")
    w = w / scale
    if model_of(ctype)[1] == "ve":
        e, f, k1, k2 = w[0], w[1], w[2], w[3]
        c, d = e * k1 + f * k2, f * k1 - e * k2
    else:
        e, f, k1, k2 = -w[2], w[3], w[0], w[1]
        c, d = e * k1 - f * k2, f * k1 + e * k2
    return CSurfaceParams(ctype, float(-w[4]), float(c), float(d), float(e), float(f))


def coefficients_from_params(p: CSurfaceParams) -> np.ndarray:
    """Inverse of :func:`params_from_coefficients` (unit normal), shape ``(5,)``."""
    if model_of(p.type)[1] == "ve":
        return np.array([p.e, p.f, p.e * p.c + p.f * p.d, p.f * p.c - p.e * p.d, -p.b])
    return np.array([p.e * p.c + p.f * p.d, p.e * p.d - p.f * p.c, -p.e, p.f, -p.b])


@dataclass(frozen=True)
class Fit:
    """A fitted primitive C-surface.

    Attributes
    ----------
    params : CSurfaceParams
    rmse : float [m]
        Root mean square of ``φ`` over the data set.
    samples : int
    singular_values : ndarray, shape (5,)
        The two of the normal's projected columns, then the three of the vertex/offset
        columns ``A2`` (their smallest relative to their largest says how well the data
        separate vertex from offset: small means too little range in ``θ``).
    sign_from : int
        Gains and losses whose motion fixed the normal's sign (0: the SVD's sign was kept).
    sign_agreement : float
        ``|Σ votes| / Σ |votes|`` of those: 1 when they all agree, near 0 when noise decided.
    """

    params: CSurfaceParams
    rmse: float
    samples: int
    singular_values: np.ndarray
    sign_from: int
    sign_agreement: float = 0.0

    @property
    def sign_is_sure(self) -> bool:
        """At least three gains or losses, agreeing by a clear majority."""
        return self.sign_from >= 3 and self.sign_agreement >= 0.5

    @property
    def spread(self) -> float:
        """RMS spread [m] of the data along the surface, after the orientation is projected out.

        The normal is only as good as this is large compared with the pose noise: data that
        only pivot about the contact point, or sit still, leave it undetermined.
        """
        return float(self.singular_values[0] / np.sqrt(max(self.samples, 1)))

    @property
    def conditioning(self) -> float:
        """Smallest over largest singular value of the vertex/offset columns (0: unidentifiable)."""
        s = self.singular_values[2:]
        return float(s.min() / max(s.max(), 1e-300))


def tls_fit(ctype: str, X: np.ndarray, motions: np.ndarray | None = None) -> Fit:
    """Fit the model of ``ctype`` to configurations ``X`` ``(N, 4)`` on its C-surface.

    ``motions`` ``(M, 3, 4)``: per gain or loss of the constraint, the configuration there,
    the motion across it and ``[±1, 0, 0, 0]`` (see :mod:`.datasets`); they fix the normal's
    sign.
    """
    X = np.atleast_2d(np.asarray(X, dtype=float))
    if len(X) < 5:
        raise ValueError(f"need at least 5 samples for a {ctype} fit, got {len(X)}")
    A = transformed(ctype, X)
    normal_cols = [0, 1] if model_of(ctype)[1] == "ve" else [2, 3]
    other_cols = [k for k in range(5) if k not in normal_cols]
    A1, A2 = A[:, normal_cols], A[:, other_cols]
    # project A1 onto the orthogonal complement of A2's columns (least squares in A2)
    coef, *_ = np.linalg.lstsq(A2, A1, rcond=1e-10)
    R1 = A1 - A2 @ coef
    _, s1, vt = np.linalg.svd(R1, full_matrices=False)
    n = vt[-1]                                   # unit 2-vector of the normal's coefficients
    w = np.zeros(5)
    w[normal_cols] = n
    w[other_cols] = -coef @ n
    s = np.r_[s1, np.linalg.svd(A2, compute_uv=False)]
    params = params_from_coefficients(ctype, w)
    used, agreement = 0, 0.0
    if motions is not None and len(motions):
        from ..task.contacts import phi_gradient

        at, moved, kind = motions[:, 0], motions[:, 1], motions[:, 2, 0]
        votes = kind * -np.einsum("ij,ij->i", phi_gradient(params, at), moved)  # > 0: sign right
        used = len(votes)
        agreement = float(abs(votes.sum()) / max(np.abs(votes).sum(), 1e-300))
        if votes.sum() < 0:
            params = CSurfaceParams(ctype, -params.b, params.c, params.d, -params.e, -params.f)
    rmse = float(np.sqrt(np.mean(phi(params, X) ** 2)))
    return Fit(params, rmse, len(X), s, used, agreement)


def residual_rmse(params: CSurfaceParams, X: np.ndarray) -> float:
    """RMS of ``φ`` [m] of a surface over configurations ``X``."""
    return float(np.sqrt(np.mean(phi(params, np.atleast_2d(X)) ** 2)))


def expected_noise(params: CSurfaceParams, X: np.ndarray, sigma) -> float:
    """The RMS of ``φ`` that pose noise ``σ = [σy, σz, σθ, σδ]`` alone would give on ``X``."""
    from ..task.contacts import phi_gradient

    G = phi_gradient(params, np.atleast_2d(X))
    return float(np.sqrt(np.mean(np.sum((G * np.asarray(sigma)) ** 2, axis=1))))
