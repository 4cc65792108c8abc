"""The process monitor's per-sample scores: the features of each candidate state (thesis §5.4.2).

:func:`features` computes, for every sample and candidate state, the seven numbers of
:data:`FEATURES` that the learned weights combine (the :mod:`.process_monitor` docstring says
what each measures); :func:`causal_average` is the inputs' moving average, :func:`log_sum_exp`
the filter's normaliser.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..task.contacts import phi_and_gradients, support_of_type
from ..task.metric import weights
from .cspace import CSpaceModel
from .monitor_config import MonitorConfig
from .support_extent import nearest_support

FEATURES = ("residual", "unexplained", "force_residual", "pulling", "unloaded", "size", "extent")


def causal_average(A, n: int) -> np.ndarray:
    """Mean of the last ``n`` rows at each row of ``A`` ``(N, m)`` (fewer at the start)."""
    A = np.atleast_2d(np.asarray(A, dtype=float))
    if n <= 1 or len(A) == 0:
        return A.copy()
    c = np.cumsum(np.vstack([np.zeros((1, A.shape[1])), A]), axis=0)
    i = np.arange(1, len(A) + 1)
    lo = np.maximum(i - n, 0)
    return (c[i] - c[lo]) / (i - lo)[:, None]


_PREPARED: dict[int, tuple] = {}


#: Per model object: its constraints' supports, in :func:`_prepared`'s order.
_SIDES: dict = {}


def _prepared(model: CSpaceModel):
    """``(labels, label → column, σ_k, params)`` of a model, computed once per model object."""
    entry = _PREPARED.get(id(model))
    if entry is None or entry[0] is not model:
        labels = sorted(model.constraints)
        entry = (model, labels, {lab: i for i, lab in enumerate(labels)},
                 np.array([max(model.constraints[lab].rmse, 1e-5) for lab in labels]),
                 [model.constraints[lab].params for lab in labels])
        _PREPARED[id(model)] = entry
    return entry[1:]


#: Per model object and tuple of candidate states: their groups of equal constraint count.
_GROUPS: dict = {}

_RIDGES: dict[int, np.ndarray] = {}


def _groups(model: CSpaceModel, states, index: dict) -> list:
    """``[(k, J (m,), KS (m, k))]``: the candidate ``states`` with ``k`` constraints each, their
    columns ``J`` in the output and their constraints' columns ``KS``, scored together; once per
    model and tuple of states (the online monitor's beam keeps few distinct ones)."""
    key = (id(model), tuple(states))
    entry = _GROUPS.get(key)
    if entry is None or entry[0] is not model:
        by_count: dict[int, list] = {}
        for j, s in enumerate(states):
            by_count.setdefault(len(model.states[s]), []).append((j, [index[lab] for lab in model.states[s]]))
        groups = [(k, np.array([j for j, _ in members]),
                   np.array([ks for _, ks in members], dtype=int).reshape(len(members), k))
                  for k, members in by_count.items()]
        if len(_GROUPS) > 4096:
            _GROUPS.clear()
        entry = _GROUPS[key] = (model, groups)
    return entry[1]


def _ridge(k: int) -> np.ndarray:
    """``1e-9 I_k``: what keeps each state's normal equations solvable."""
    ridge = _RIDGES.get(k)
    if ridge is None:
        ridge = _RIDGES[k] = 1e-9 * np.eye(k)
    return ridge


def log_sum_exp(a, axis=None):
    """``log Σ exp(a)`` (plain numpy: scipy's carries an overhead per call that the filter's one
    call per sample and the training's one per objective evaluation paid many times over)."""
    m = np.max(a, axis=axis, keepdims=True)
    m = np.where(np.isfinite(m), m, 0.0)
    out = np.log(np.sum(np.exp(a - m), axis=axis, keepdims=True)) + m
    return out.squeeze(axis) if axis is not None else out.item()


def support_shifts(model: CSpaceModel, shift: dict | None):
    """``(K, 2)`` [m]: each constraint's support translation of ``shift`` (support name → (2,)),
    in :func:`_prepared`'s order; ``None`` for no shift. (Used alike for the translations'
    standard deviations.)"""
    if not shift:
        return None
    entry = _SIDES.get(id(model))
    if entry is None or entry[0] is not model:
        _, _, _, params = _prepared(model)
        names = [support_of_type(p.type) for p in params]
        sides = sorted(set(names), key=str)
        entry = _SIDES[id(model)] = (model, sides, np.array([sides.index(n) for n in names], dtype=int))
    _, sides, owner = entry
    zero = np.zeros(2)
    return np.array([np.asarray(shift.get(name, zero), dtype=float)[:2] for name in sides])[owner]


def effective_sigma(sigma: np.ndarray, G: np.ndarray, shift_sigma: np.ndarray | None) -> np.ndarray:
    """``σ_k`` of each C-surface residual at each sample, ``(N, K)`` [m], with its support's place
    uncertain: ``√(σ_k² + (∂φ_k/∂y)² σ_y² + (∂φ_k/∂z)² σ_z²)`` (moving a support by ``t`` moves
    its C-surfaces as moving the spindle by ``−t`` would, so a translation's spread reaches the
    residual through the translation part of ``∇φ_k``; the translations' correlation is left
    out, which errs on the wide side only where a support's uncertainty is oblique to both axes).

    ``sigma`` ``(K,)``: the fits' RMSE; ``G`` ``(N, K, 3)``: ``∂φ/∂[y, z, θ]``; ``shift_sigma``
    ``(K, 2)`` [m] (:func:`support_shifts` of the registration's standard deviations) or
    ``None`` (the place known: ``σ_k`` alone). The feature then uses ``z_k = φ_k / σ_eff``, and a
    contact's *nearness* in ``unexplained`` is the Gaussian density's ratio to the known-place
    one, ``(σ_k / σ_eff) exp(−z_k² / 2)``: a C-surface smeared over a millimetre says little
    about whether its contact is open, rather than that it might be closed everywhere."""
    base = np.broadcast_to(sigma, G.shape[:2])
    if shift_sigma is None:
        return base
    extra = (G[:, :, 0] * shift_sigma[:, 0]) ** 2 + (G[:, :, 1] * shift_sigma[:, 1]) ** 2
    return np.sqrt(base ** 2 + extra)


@dataclass(frozen=True)
class FeatureParts:
    """What :func:`features` computes before the extent term: everything but the columns
    ``unexplained`` and ``extent``, which need the support points' KD-trees (:func:`with_extent`).
    Every array is row-wise (one row per sample), so the rows of a training set's parts are the
    parts of those samples: leave-one-out training computes them once for all its folds.

    ``out`` ``(N, S, 7)``: the features, those two columns zero; ``near`` ``(N, K)``: each
    C-surface's nearness (:func:`effective_sigma`) before the extent term; ``Xw`` ``(N, 4)``: the
    samples, metric-scaled; ``shifts`` ``(K, 2)`` [m] or ``None``: each constraint's support
    translation (:func:`support_shifts`)."""

    out: np.ndarray
    near: np.ndarray
    Xw: np.ndarray
    shifts: np.ndarray | None

    def rows(self, index) -> FeatureParts:
        """The parts of the samples ``index`` (an index or mask array) alone."""
        return FeatureParts(self.out[index], self.near[index], self.Xw[index], self.shifts)


def features(model: CSpaceModel, states, wrench_noise, X, W, trees: dict | None = None,
             shift: dict | None = None, shift_sigma: dict | None = None,
             config: MonitorConfig | None = None) -> np.ndarray:
    """The features of :data:`FEATURES` (the :mod:`.process_monitor` docstring) of every sample of
    ``X`` ``(N, 4)`` [m, m, rad, m] and ``W`` ``(N, 3)`` [N, N, N m] for each of the candidate
    ``states``, shape ``(N, S, 7)``; ``wrench_noise`` ``(3,)``: ``[σFy, σFz, σT]``; ``config``: the
    tunables (default :class:`.monitor_config.MonitorConfig`). ``trees``: label → KD-tree of its support.
    ``shift``: support name → its translation (2,) [m] from where it was demonstrated (the online
    registration's): each C-surface, and the data it was seen at, moved with its support.
    ``shift_sigma``: support name → the standard deviations (2,) [m] of that translation's ``y``
    and ``z`` (the registration's): a C-surface whose place is that uncertain is that much weaker
    evidence (:func:`effective_sigma`). :func:`feature_parts`, then :func:`with_extent`."""
    parts = feature_parts(model, states, wrench_noise, X, W, shift, shift_sigma, config)
    return with_extent(model, states, parts, trees, config)


def feature_parts(model: CSpaceModel, states, wrench_noise, X, W, shift: dict | None = None,
                  shift_sigma: dict | None = None, config: MonitorConfig | None = None) -> FeatureParts:
    """:func:`features` without the support points' extent term (:class:`FeatureParts`); the
    arguments are :func:`features`'."""
    config = MonitorConfig() if config is None else config
    X = np.atleast_2d(np.asarray(X, dtype=float))
    W = np.atleast_2d(np.asarray(W, dtype=float))
    rho = model.characteristic_length
    labels, index, sigma, params = _prepared(model)
    shifts = support_shifts(model, shift)
    Z, G = phi_and_gradients(params, X, shifts)               # (N, K), (N, K, 4)
    G = np.ascontiguousarray(G[:, :, :3])                     # ∂φ/∂[y, z, θ]: the wrench has no δ part
    spread = effective_sigma(sigma, G, support_shifts(model, shift_sigma))
    Z = Z / spread
    G[:, :, 2] /= rho
    Wd = -W * (1.0 / weights(rho)[:3])   # the supports' reaction: the recordings hold the push
    noise = np.asarray(wrench_noise, dtype=float)
    sw = (float(noise[0]) + float(noise[1])) / 2.0    # the mean of the two force noises
    k_sw = config.noise_sigmas * sw
    scale2 = (Wd ** 2).sum(axis=1) + k_sw ** 2                 # |w̃|² + (k σ_w)², per sample
    load0 = np.maximum(config.load_fraction * np.sqrt(scale2), k_sw)   # a contact's share of the load, above the noise
    near = (sigma / spread) * np.exp(-0.5 * Z ** 2)
    sq = np.minimum(Z ** 2, config.cap)
    out = np.zeros((len(X), len(states), len(FEATURES)))
    for k, J, KS in _groups(model, states, index):
        out[:, J, 0] = -sq[:, KS].sum(axis=2)
        if k:
            N = G[:, KS, :]                                         # (N, m, k, 3)
            A = N @ np.swapaxes(N, 2, 3) + _ridge(k)
            b = np.einsum("nmkj,nj->nmk", N, Wd)[..., None]
            # one constraint: the solve is the division (LAPACK's 1 x 1 solve gives the same bits)
            lam = (b / A if k == 1 else np.linalg.solve(A, b))[..., 0]     # (N, m, k)
            norm = np.linalg.norm(N, axis=3)
            lam *= norm                                             # load along each unit normal [N]
            res = Wd[:, None, :] - np.einsum("nmkj,nmk->nmj", N, lam / norm)
            out[:, J, 3] = -np.minimum((np.minimum(lam, 0.0) ** 2).sum(axis=2) / scale2[:, None], config.cap)
            out[:, J, 4] = -np.exp(-np.maximum(lam, 0.0) / load0[:, None, None]).sum(axis=2)
        else:
            res = Wd[:, None, :]
        out[:, J, 2] = -(res ** 2).sum(axis=2) / scale2[:, None]
        out[:, J, 5] = k
    return FeatureParts(out, near, X * weights(rho), shifts)


def with_extent(model: CSpaceModel, states, parts: FeatureParts, trees: dict | None = None,
                config: MonitorConfig | None = None) -> np.ndarray:
    """:func:`features` from its :class:`FeatureParts` (of these ``states``): the extent term from
    the support points' KD-trees (label → tree; ``None`` or empty: no extent) and the
    unexplained nearness it weights; ``(N, S, 7)`` (a new array: ``parts`` is left as it was)."""
    config = MonitorConfig() if config is None else config
    labels, index, _, _ = _prepared(model)
    near, out = parts.near, parts.out.copy()
    far = np.zeros_like(near)
    if trees:
        used = {lab for s in states for lab in model.states[s]}   # the candidates' own constraints,
        close = {labels[k] for k in np.flatnonzero((near > config.near_threshold).any(axis=0))}  # and those near
        wanted = sorted((used | close) & set(trees))
        columns = np.array([index[lab] for lab in wanted], dtype=int)
        offsets = None
        if parts.shifts is not None:
            offsets = np.zeros((len(wanted), 4))
            offsets[:, :2] = parts.shifts[columns]
        d = nearest_support(trees, wanted, parts.Xw, offsets)             # (N, len(wanted))
        far[:, columns] = np.minimum((d / config.extent_scale) ** 2, config.cap)
    near = near * np.exp(-far)    # on a C-surface far from where its contact was seen is little evidence of it
    near_all = near.sum(axis=1)
    for _, J, KS in _groups(model, states, index):
        out[:, J, 1] = -(near_all[:, None] - near[:, KS].sum(axis=2))
        out[:, J, 6] = -far[:, KS].sum(axis=2)
    return out
