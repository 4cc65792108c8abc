"""Force-aided C-surface regression (thesis §6.3.1): the contact force as evidence on the surface.

Position data fix a C-surface only as well as they spread along it: a contact felt over under a
millimetre leaves its normal, its vertex, and which side of it is free, undetermined. The
thesis names the remedy: the friction-free contact force lies along the C-surface's normal.
This module makes that an estimate.

**The force model.** In the dual coordinates of the C-space metric, the supports' reaction on
the spindle ``w̃ = −[Fy, Fz, T/ρ]`` (the recordings hold the push into the supports) in a
state whose only contact is ``k`` is, quasi-statically,

    ``w̃ = λ N + t T``,

``N = [ν, (r × ν)/ρ]`` the contact's unit normal ``ν`` (the C-surface gradient
``∂φ/∂[y, z]``; ``N`` is ``∂φ/∂[y, z, θ]`` with its θ part over ρ), ``T = [τ, (r × τ)/ρ]``
its tangent ``τ`` (``ν`` turned by 90°), ``r`` the contact point from the spindle's frame
(:func:`contact_point`), ``λ ≥ 0`` the normal load and ``t`` the friction [N]. Coulomb
friction opposes sliding: while the contact point clearly slides along ``τ`` (its speed, from
the smoothed measured poses, above :data:`SLIDING_SIGMAS` times what the pose noise alone
gives), ``t = −μ s λ`` with ``s`` the sliding direction's sign: that is the thesis's "the
wrench less its component along the demonstrated velocity", written for a contact that also
turns. While the contact holds, the friction is whatever holding needs: a weak prior of zero
(worth one sample of width ``μ`` over all of them) keeps it determined. Three wrench rows and
one friction row, two unknowns: the two rows left over say where the force's line of action
runs (through the contact point, which fixes the vertex the position data cannot separate
from the offset) and, while sliding, which way the normal points.

**The estimate.** For each constraint, its parameters ``(b, c, d, α)`` (``(e, f) = (cos α,
sin α)``) minimise, in one weighted least squares (:func:`scipy.optimize.least_squares`),

- ``φ(x_i) / σ_φ`` over its whole data set (the position regression's residual; ``σ_φ`` what the
  pose noise gives on ``φ``), and
- at every loaded sample (``|F| >`` :data:`LOADED_SIGMAS` ``σ_w``) of a state where it is the
  only contact, the force model's residual once ``λ`` and ``t`` are eliminated by linear least
  squares: the wrench rows over ``σ_f = sqrt(σ_w² + (ε |w̃|)²)``, inflated by the square root of
  their residual's autocorrelation time (one push fills many consecutive samples), and the
  friction row;
- and a weak prior (:data:`VERTEX_PRIOR`) holding the vertex near the position fit's, for the
  direction along which nothing else fixes it.

``μ`` comes from the data first (:func:`friction_coefficient`: the median friction ratio of
clearly sliding samples), ``ε`` (how well the quasi-static model holds) is the median relative
wrench residual after each sweep. The sign of the normal comes from the force before the
fit: the supports push, never pull, so the median load must be positive. The parameters'
covariance is the Gauss–Newton one at the optimum; :attr:`ForceAided.normal_std` is the
normal angle's standard deviation [rad].

A constraint felt only in states with other contacts keeps its position fit. Two-contact
states with the other contact's force evidence projected out were tried (one more unknown
load and friction per contact) and made normals worse (docs/chapter3-cspace.md): near the
head's corners two almost parallel contacts share the load in proportions the model cannot
tell apart, and an imprecise partner's error is taken for this one's.

Every input is a recording or an earlier estimate: no ground truth.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares
from scipy.signal import savgol_coeffs, savgol_filter

from ..task.contact_type import ContactType
from ..task.contacts import CSurfaceParams, phi, phi_and_gradients
from ..task.metric import weights
from .regression import Fit, expected_noise

#: A sample counts as loaded when its force exceeds this many times the wrench noise.
LOADED_SIGMAS = 5.0
#: A contact point slides when its speed along the surface exceeds this many times the speed
#: the pose noise alone gives through the smoothing filter.
SLIDING_SIGMAS = 3.0
#: Samples (odd) and polynomial order of the Savitzky–Golay filter giving the pose's velocity.
VELOCITY_WINDOW = 15
VELOCITY_ORDER = 2
#: Standard deviation of the sliding friction ratio about ``μ`` (Coulomb's law is not exact:
#: stiction, the velocity estimate's lag).
SLIDING_FRICTION_SIGMA = 0.05
#: Friction coefficient assumed when fewer than :data:`MIN_FRICTION_SAMPLES` samples slide clearly.
DEFAULT_FRICTION = 0.3
MIN_FRICTION_SAMPLES = 20
#: Most loaded samples per constraint in the force rows (evenly spread): neighbours at 120 Hz
#: carry nearly the same evidence.
MAX_FORCE_SAMPLES = 1500
#: Fewest loaded one-contact samples for the force to take part (sign and fit).
MIN_FORCE_SAMPLES = 5
#: ``ε`` of the first sweep, and its bounds once estimated from the residuals.
INITIAL_MODEL_ERROR = 0.05
MIN_MODEL_ERROR = 0.02
MAX_MODEL_ERROR = 0.3
#: Width [m] of a weak prior holding the vertex ``(c, d)`` near the position fit's: where
#: neither the data's range in θ nor the force's line of action fixes it (a contact that never
#: turns), the fit would otherwise wander along the normal without changing anything it can see.
VERTEX_PRIOR = 0.05
#: Sweeps of sign, fit and ``ε``.
SWEEPS = 3


@dataclass(frozen=True)
class ForceAided:
    """One constraint's force-aided estimate beside its position-only one.

    Attributes
    ----------
    position_only : CSurfaceParams
        The position regression's parameters (sign by motion), as :mod:`.regression` gave them.
    params : CSurfaceParams
        The force-aided parameters (``position_only`` where no force took part).
    force_samples : int
        Loaded one-contact samples whose force rows entered the estimate.
    sign_flipped : bool
        Whether the force turned the position fit's normal around.
    normal_std : float [rad]
        Standard deviation of the normal's angle (NaN where no force took part).
    """

    position_only: CSurfaceParams
    params: CSurfaceParams
    force_samples: int
    sign_flipped: bool
    normal_std: float

    @property
    def normal_change(self) -> float:
        """``|n − n₀|`` of the force-aided normal from the position-only one."""
        return float(np.hypot(self.params.e - self.position_only.e, self.params.f - self.position_only.f))

    def as_dict(self) -> dict:
        return {"position_only": self.position_only.as_dict(), "params": self.params.as_dict(),
                "force_samples": self.force_samples, "sign_flipped": self.sign_flipped,
                "normal_std_rad": None if not np.isfinite(self.normal_std) else self.normal_std,
                "normal_change": self.normal_change}


# ----- geometry of one contact -------------------------------------------------------------
def contact_point(params: CSurfaceParams, X) -> np.ndarray:
    """The contact point from the spindle's frame origin, ``(N, 2)`` [m], at configurations ``X`` ``(N, 4)``.

    Vertex on a support edge (``*ve``): the moving vertex ``(c, d)`` of the body (or head) frame;
    support vertex on a moving edge (``*ev``): the support's vertex ``(c, d)`` less ``(y, z)``.
    """
    X = np.atleast_2d(X)
    y, z, th, dl = X.T
    ctype = ContactType.parse(params.type, any_suffix=True)
    if ctype.kind == "ve":
        qz = params.d - (dl if ctype.head else 0.0)
        ct, st = np.cos(th), np.sin(th)
        return np.column_stack([ct * params.c - st * qz, st * params.c + ct * qz])
    return np.column_stack([params.c - y, params.d - z])


def contact_velocity(params: CSurfaceParams, X, V) -> np.ndarray:
    """Velocity ``(N, 2)`` [m/s] of the spindle's material point at the contact (the supports stand still).

    ``V`` ``(N, 4)``: ``[ẏ, ż, θ̇, δ̇]``. A head contact moves with the head, which slides back
    along the spindle's axis as δ grows.
    """
    X, V = np.atleast_2d(X), np.atleast_2d(V)
    r = contact_point(params, X)
    v = V[:, :2] + V[:, 2:3] * np.column_stack([-r[:, 1], r[:, 0]])
    if ContactType.parse(params.type, any_suffix=True).head:
        th = X[:, 2]
        v = v + V[:, 3:4] * np.column_stack([np.sin(th), -np.cos(th)])
    return v


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The planar cross product ``a × b`` of row vectors ``(N, 2)``, shape ``(N,)``."""
    return a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]


def normal_and_tangent(params: CSurfaceParams, X, rho: float):
    """``N`` and ``T`` ``(N, 3)`` of a contact at configurations ``X`` in dual coordinates
    ``[·, ·, ·/ρ]`` (module docstring), and its contact point ``(N, 2)``."""
    X = np.atleast_2d(X)
    _, G = phi_and_gradients([params], X)
    nu = G[:, 0, :2]                                     # unit for every type
    tau = np.column_stack([-nu[:, 1], nu[:, 0]])
    r = contact_point(params, X)
    N = np.column_stack([nu, _cross(r, nu) / rho])
    T = np.column_stack([tau, _cross(r, tau) / rho])
    return N, T, r


# ----- inputs from the recordings ----------------------------------------------------------
def _rate(r) -> float:
    return float(r.metadata.sample_rate_hz or 1.0 / np.median(np.diff(r.t)))


def pose_velocities(recordings) -> list[np.ndarray]:
    """Each recording's smoothed pose velocity ``(N, 4)`` [m/s, m/s, rad/s, m/s] (Savitzky–Golay)."""
    out = []
    for r in recordings:
        n = min(VELOCITY_WINDOW, len(r.t) - (1 - len(r.t) % 2))
        if n <= VELOCITY_ORDER:
            out.append(np.zeros_like(r.pose))
            continue
        out.append(savgol_filter(r.pose, n, VELOCITY_ORDER, deriv=1, axis=0) * _rate(r))
    return out


def velocity_noise(recordings, pose_sigma) -> np.ndarray:
    """``[σẏ, σż, σθ̇, σδ̇]``: what the pose noise alone gives through :func:`pose_velocities`' filter."""
    gain = np.linalg.norm(savgol_coeffs(VELOCITY_WINDOW, VELOCITY_ORDER, deriv=1)) * max(map(_rate, recordings))
    return np.asarray(pose_sigma, dtype=float) * gain


@dataclass(frozen=True)
class ForceSamples:
    """The force evidence of one constraint: its loaded samples in states where it is the only contact.

    Attributes
    ----------
    X, V : ndarray, shape (n, 4)
        Measured configurations and their smoothed velocities.
    W : ndarray, shape (n, 3)
        The supports' reaction ``w̃`` in dual coordinates [N].
    """

    X: np.ndarray
    V: np.ndarray
    W: np.ndarray

    @classmethod
    def of(cls, data, velocities, wrench_sigma: float, rho: float) -> ForceSamples:
        """From a :class:`.datasets.DataSet` and :func:`pose_velocities` of its recordings."""
        Wd = -np.asarray(data.W, dtype=float) * (1.0 / weights(rho)[:3])
        alone = np.array([len(data.contacts[s]) == 1 for s in data.span], dtype=bool)
        idx = np.flatnonzero(alone & (np.linalg.norm(Wd[:, :2], axis=1) > LOADED_SIGMAS * wrench_sigma))
        if len(idx) > MAX_FORCE_SAMPLES:
            idx = idx[np.linspace(0, len(idx) - 1, MAX_FORCE_SAMPLES).round().astype(int)]
        V = np.array([velocities[p][j] for p, j in data.source[idx]]).reshape(-1, 4)
        return cls(data.X[idx], V, Wd[idx])

    def __len__(self) -> int:
        return len(self.W)


def batched_least_squares(A, b) -> np.ndarray:
    """The least-squares solutions ``(n, k)`` of ``n`` small systems ``A`` ``(n, r, k)``, ``b`` ``(n, r)``
    (normal equations, a hair of ridge so that a degenerate sample gives zeros, not an error)."""
    AtA = np.einsum("nri,nrj->nij", A, A) + 1e-12 * np.eye(A.shape[2])
    return np.linalg.solve(AtA, np.einsum("nri,nr->ni", A, b)[..., None])[..., 0]


# ----- the force model ---------------------------------------------------------------------
@dataclass(frozen=True)
class ForceModel:
    """The quasi-static force model of the module docstring, with its noise levels.

    Attributes
    ----------
    rho : float [m]
        The metric's characteristic length.
    friction : float
        ``μ``.
    velocity_sigma : ndarray, shape (4,)
        What pose noise gives on the filtered velocity (:func:`velocity_noise`).
    wrench_sigma : float [N]
        The wrench sensor's noise.
    model_error : float
        ``ε``, the model's relative error.
    """

    rho: float
    friction: float
    velocity_sigma: np.ndarray
    wrench_sigma: float
    model_error: float = INITIAL_MODEL_ERROR

    def sliding(self, p: CSurfaceParams, X, V, T) -> np.ndarray:
        """Sign ``(n,)`` of the contact point's sliding along the tangent ``T`` ``(n, 3)``; 0 where it is not clear."""
        vt = np.einsum("nj,nj->n", contact_velocity(p, X, V), T[:, :2])
        v = self.velocity_sigma
        noise = np.sqrt(v[0] ** 2 + (v[2] * np.linalg.norm(contact_point(p, X), axis=1)) ** 2
                        + (v[3] if ContactType.parse(p.type, any_suffix=True).head else 0.0) ** 2)
        return np.where(np.abs(vt) > SLIDING_SIGMAS * noise, np.sign(vt), 0.0)

    def solve(self, p: CSurfaceParams, s: ForceSamples, holding_width: float | None = None,
              correlation: float = 1.0):
        """``(residual rows (n, 4), [λ, t] (n, 2) [N], σ_f (n,) [N], sliding sign (n,))`` of contact
        ``p`` at samples ``s``.

        Rows: the wrench (3) over ``σ_f``; the friction against Coulomb's law while sliding, or
        the prior of zero while holding, of width ``holding_width`` (relative to the load; default
        worth one sample of width ``μ`` over all of them: :func:`holding_width`). ``correlation``:
        how many consecutive samples carry one sample's worth of evidence on the wrench rows (their
        ``σ_f`` grows by its square root).
        """
        n = len(s)
        N, T, _ = normal_and_tangent(p, s.X, self.rho)
        scale = np.linalg.norm(s.W, axis=1)
        sf = np.sqrt(self.wrench_sigma ** 2 + (self.model_error * scale) ** 2) * np.sqrt(correlation)
        mu = self.friction
        slide = self.sliding(p, s.X, s.V, T)
        hold = max(mu, 0.05) * np.sqrt(max(n, 1)) if holding_width is None else holding_width
        width = np.where(slide != 0, SLIDING_FRICTION_SIGMA, hold) * scale
        A = np.zeros((n, 4, 2))
        A[:, :3, 0] = N / sf[:, None]
        A[:, :3, 1] = T / sf[:, None]
        A[:, 3, 0] = mu * slide / width
        A[:, 3, 1] = 1.0 / width
        b = np.zeros((n, 4))
        b[:, :3] = s.W / sf[:, None]
        u = batched_least_squares(A, b)
        return b - np.einsum("nri,ni->nr", A, u), u, sf, slide

    def relative_errors(self, p: CSurfaceParams, s: ForceSamples) -> np.ndarray:
        """``|wrench residual| / |w̃|`` ``(n,)`` (for ``ε``)."""
        res, _, sf, _ = self.solve(p, s)
        return np.linalg.norm(res[:, :3] * sf[:, None], axis=1) / np.linalg.norm(s.W, axis=1)


def holding_width(model: ForceModel, p: CSurfaceParams, s: ForceSamples) -> float:
    """Width of the holding-friction prior per sample, relative to the load.

    While a contact holds, the friction is whatever the person's push makes it, inside the
    friction cone ``|t| ≤ μλ``: its prior is zero with the cone's half width ``μ/2`` as one
    standard deviation, counted once per *independent* sample: consecutive samples of one hold
    carry nearly the same push, so the width grows by the square root of the friction ratios'
    integrated autocorrelation time (in samples; :func:`autocorrelation_time`, at ``p``).
    """
    _, u, _, slide = model.solve(p, s)
    holding = (slide == 0) & (u[:, 0] > 0)
    cone = max(model.friction, 0.05) / 2.0
    if holding.sum() < MIN_FORCE_SAMPLES:
        return cone * np.sqrt(max(len(s), 1))
    ratio = u[holding, 1] / u[holding, 0]
    spread = min(float(np.sqrt(np.mean(ratio ** 2))), cone)
    return float(spread * np.sqrt(autocorrelation_time(ratio)))


def autocorrelation_time(x) -> float:
    """Integrated autocorrelation time [samples] of a series: ``1 + 2 Σ ρ_k`` up to the first
    negative autocorrelation (≥ 1)."""
    x = np.asarray(x, dtype=float) - np.mean(x)
    n = len(x)
    if n < 3 or not np.any(x):
        return 1.0
    f = np.fft.rfft(x, 2 * n)
    acf = np.fft.irfft(f * np.conj(f))[:n]
    acf /= acf[0]
    negative = np.flatnonzero(acf[1:] < 0)
    k = negative[0] + 1 if len(negative) else n
    return float(max(1.0, 1.0 + 2.0 * acf[1:k].sum()))


def friction_coefficient(params: dict, samples: dict, velocity_sigma, wrench_sigma: float, rho: float) -> float:
    """``μ``: the median ``|t / λ|`` of the clearly sliding, loaded samples (friction left free).

    :data:`DEFAULT_FRICTION` if fewer than :data:`MIN_FRICTION_SAMPLES` slide.
    """
    probe = ForceModel(rho, DEFAULT_FRICTION, np.asarray(velocity_sigma), wrench_sigma)
    ratios = []
    for lab, s in samples.items():
        if not len(s):
            continue
        p = params[lab]
        N, T, _ = normal_and_tangent(p, s.X, rho)
        slide = probe.sliding(p, s.X, s.V, T) != 0
        if not slide.any():
            continue
        A = np.stack([N[slide], T[slide]], axis=2)                       # (m, 3, 2)
        u = batched_least_squares(A, s.W[slide])
        ok = u[:, 0] > 0
        ratios.extend(np.abs(u[ok, 1] / u[ok, 0]).tolist())
    return float(np.median(ratios)) if len(ratios) >= MIN_FRICTION_SAMPLES else DEFAULT_FRICTION


# ----- the estimate ------------------------------------------------------------------------
def _angle_params(p: CSurfaceParams) -> np.ndarray:
    return np.array([p.b, p.c, p.d, np.arctan2(p.f, p.e)])


def _from_angle(ctype: str, v) -> CSurfaceParams:
    return CSurfaceParams(ctype, float(v[0]), float(v[1]), float(v[2]), float(np.cos(v[3])), float(np.sin(v[3])))


def flipped(p: CSurfaceParams) -> CSurfaceParams:
    """The same surface with the other side free."""
    return CSurfaceParams(p.type, -p.b, p.c, p.d, -p.e, -p.f)


@dataclass(frozen=True)
class ForceRegression:
    """What :func:`force_aided_fits` found besides the fits.

    Attributes
    ----------
    constraints : dict of label → ForceAided
    friction : float
        ``μ`` estimated from the sliding samples.
    model_error : float
        ``ε`` after the last sweep.
    """

    constraints: dict
    friction: float
    model_error: float

    def as_dict(self) -> dict:
        return {"friction": self.friction, "model_error": self.model_error,
                "constraints": {lab: c.as_dict() for lab, c in sorted(self.constraints.items())}}


def fit_constraint(model: ForceModel, start: CSurfaceParams, position_only: CSurfaceParams, X, s: ForceSamples,
                   pose_sigma) -> tuple[CSurfaceParams, float]:
    """One constraint's force-aided parameters from ``start`` and the normal angle's standard
    deviation [rad]: position rows ``φ(X)/σ_φ``, the force rows at ``s`` (the holding prior's
    width and the wrench rows' autocorrelation measured at ``start``), and the weak prior
    holding the vertex near ``position_only``'s."""
    hold = holding_width(model, start, s)
    tau = autocorrelation_time(np.linalg.norm(model.solve(start, s)[0][:, :3], axis=1))  # one push, many samples
    sigma_phi = max(expected_noise(start, X, pose_sigma), 1e-6)
    anchor = _angle_params(position_only)[1:3]

    def residuals(v):
        p = _from_angle(start.type, v)
        return np.concatenate([phi(p, X) / sigma_phi, model.solve(p, s, hold, tau)[0].ravel(),
                               (v[1:3] - anchor) / VERTEX_PRIOR])

    sol = least_squares(residuals, _angle_params(start), x_scale=np.array([1e-3, 1e-3, 1e-3, 1e-2]))
    cov = np.linalg.pinv(sol.jac.T @ sol.jac) * (2 * sol.cost / max(len(sol.fun) - 4, 1))
    return _from_angle(start.type, sol.x), float(np.sqrt(max(cov[3, 3], 0.0)))


def force_aided_fits(fits: dict[str, Fit], data: dict, recordings, pose_sigma, *,
                     rho: float) -> tuple[dict[str, Fit], ForceRegression]:
    """The force-aided estimate of every fitted constraint (module docstring).

    ``fits``: label → position-only :class:`.regression.Fit`; ``data``: label →
    :class:`.datasets.DataSet` of the same labels, from ``recordings`` in their order;
    ``pose_sigma`` ``[σy, σz, σθ, σδ]``; ``rho`` the C-space metric's characteristic length [m].
    Returns the new fits (parameters and RMSE replaced where the force took part) and the
    :class:`ForceRegression` record.
    """
    noise = [r.metadata.wrench_noise for r in recordings if r.metadata.wrench_noise]
    wrench_sigma = float(np.mean(np.max(np.array(noise, dtype=float), axis=0)[:2])) if noise else 0.05
    velocities = pose_velocities(recordings)
    v_sigma = velocity_noise(recordings, pose_sigma)
    params = {lab: f.params for lab, f in fits.items()}
    samples = {lab: ForceSamples.of(data[lab], velocities, wrench_sigma, rho) for lab in fits}
    used = sorted(lab for lab, s in samples.items() if len(s) >= MIN_FORCE_SAMPLES)
    model = ForceModel(rho, friction_coefficient(params, samples, v_sigma, wrench_sigma, rho), v_sigma, wrench_sigma)
    std = dict.fromkeys(fits, float("nan"))
    for _ in range(SWEEPS):
        for lab in used:
            # the sign first: supports push, never pull
            if np.median(model.solve(params[lab], samples[lab])[1][:, 0]) < 0:
                params[lab] = flipped(params[lab])
            params[lab], std[lab] = fit_constraint(model, params[lab], fits[lab].params, data[lab].X, samples[lab],
                                                   pose_sigma)
        if used:   # ε from what this sweep left
            rel = np.concatenate([model.relative_errors(params[lab], samples[lab]) for lab in used])
            model = ForceModel(rho, model.friction, v_sigma, wrench_sigma,
                               float(np.clip(np.median(rel), MIN_MODEL_ERROR, MAX_MODEL_ERROR)))

    new_fits, records = {}, {}
    for lab, f in fits.items():
        p = params[lab]
        rmse = float(np.sqrt(np.mean(phi(p, data[lab].X) ** 2)))
        new_fits[lab] = Fit(p, rmse, f.samples, f.singular_values, f.sign_from, f.sign_agreement)
        records[lab] = ForceAided(f.params, p, len(samples[lab]) if lab in used else 0,
                                  bool(p.e * f.params.e + p.f * f.params.f < 0), std[lab])
    return new_fits, ForceRegression(records, model.friction, model.model_error)
