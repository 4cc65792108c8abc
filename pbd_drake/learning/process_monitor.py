"""The learned process monitor (thesis §5.4.2): measured pose and wrench → the current contact state.

The thesis trained a multilayer perceptron on the demonstrations (Hovland and McCarragher).
This monitor is trained on the demonstrations too, but its inputs are what Chapter 3 learned
about the task, so that one small model serves every state, including states some
demonstrations never visited:

1. **Per-sample scores.** For a candidate state ``s`` with learned constraints ``Ω_s`` and
   a sample ``(x, w)``, seven features (:data:`FEATURES`):

   - ``residual``: ``−Σ_{k∈Ω_s} min(z_k², 100)``, ``z_k = φ_k(x) / σ_k`` (the C-surface
     residuals of Chapter 3, ``σ_k`` the fit's RMSE): the state's contacts should be closed;
   - ``unexplained``: ``−Σ_{k∉Ω_s} exp(−z_k² / 2) exp(−(d_k / d_0)²)``: other learned contacts
     should be open; lying on a learned C-surface far from where its contact was seen (``d_k``,
     below) is little evidence of that contact (without the second factor, a free-space path
     crossing the line of a lip contact 8 mm past its data was taken for that contact: seed 1);
   - ``force_residual``: ``−|w̃ − Ñ_sᵀ λ|² / (|w̃|² + 9σ_w²)``, the fraction of the
     supports' reaction (the recorded wrench is the push into the supports; its negation in
     dual coordinates ``w̃ = −[Fy, Fz, T/ρ]``) that the state's contact
     normals ``Ñ_s`` (unit rows along ``[∂y φ, ∂z φ, ∂θ φ / ρ]``) cannot explain, ``λ`` [N]
     by least squares;
   - ``pulling``: ``−Σ min(λ_k, 0)² / (|w̃|² + 9σ_w²)``: contacts push, never pull;
   - ``unloaded``: ``−Σ_{k∈Ω_s} exp(−λ_k / λ_0)``, ``λ_0`` a tenth of the load scale: a
     closed contact usually carries load;
   - ``size``: ``|Ω_s|``;
   - ``extent``: ``−Σ_{k∈Ω_s} min((d_k / d_0)², 100)``, ``d_k`` the C-space distance to the
     nearest of constraint ``k``'s own data (a learned C-surface is an infinite line or
     surface; the contact exists only where it was seen), ``d_0`` = :data:`EXTENT_SCALE`.

   No feature says how often a state was demonstrated: with one, a state that only the
   held-out demonstration visited is all but ruled out (0.80 of held-out samples right
   instead of 0.84 on the bundled set).
   ``p(s | x, w) = softmax_s(θ · f(x, w, s))`` over the candidate states; ``θ`` (seven
   numbers) maximises the likelihood of the demonstrations' PM labels (scipy L-BFGS).
   The pose and wrench are first averaged over the last :data:`WINDOW` samples (causal): a
   single 120 Hz pose sample's noise (0.25 mm) is as large as the contact tolerance.
2. **Filtering over A_D.** A causal forward filter over the states: it stays with
   probability ``1 − ε``, moves along a demonstrated event or to a state one learned
   constraint away with the rest, and elsewhere only with ``ε_other``. ``ε`` is the training
   data's event rate. Only the states within a beam of the most probable one are scored
   (:data:`BEAM`). The output is the most probable state at each sample.

Every step reads only the learned C-space model and the recordings.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize
from scipy.spatial import cKDTree

from ..errors import InputError
from ..inputs import Fields, finite_array, finite_float, integer
from ..task.contacts import phi_and_gradients
from ..task.metric import weights
from .cspace import CSpaceModel, state_id
from .support_extent import nearest_support

FEATURES = ("residual", "unexplained", "force_residual", "pulling", "unloaded", "size", "extent")

#: Cap on a squared, normalised residual: one wild sample must not decide alone.
CAP = 100.0

#: ``d_0`` of the extent and unexplained features [m]. Held-out samples right, with the unexplained
#: feature weighted by extent: bundled set 0.848, seed 1 0.861, seed 3 0.740 (20 mm: seed 1 0.861,
#: seed 3 0.776). 10 mm because the executions leave the demonstrations' paths: with 20 mm the
#: seed-1 time path's free-space move is still taken for lip contact 55 for 67 ms at 8 mm from its
#: data, with 10 mm it is not; unperturbed, seed 1's time path then reaches the goal in 5 of 5.
EXTENT_SCALE = 0.01

#: Most data points kept per constraint for the extent feature.
SUPPORT_POINTS = 400

#: Samples in the causal moving average of pose and wrench (67 ms at 120 Hz).
WINDOW = 8

#: Beam [nats]: a state is scored only if its predicted log belief is within this of the best
#: (a change the demonstrations never showed, ``ε_other``, falls outside it).
BEAM = 12.0

#: Probability per sample of a change the demonstrations never showed, relative to ``ε``.
OTHER_FRACTION = 1e-3


@dataclass(eq=False)
class ProcessMonitorModel:
    """What the process monitor learned.

    Attributes
    ----------
    states : list of int
        Candidate states (the C-space model's).
    theta : ndarray, shape (7,)
        Feature weights, in the order of :data:`FEATURES`.
    events : list of (int, int)
        Demonstrated events (arcs of A_D) the filter favours.
    switch_rate : float
        ``ε``: probability per sample of leaving the current state.
    wrench_noise : ndarray, shape (3,)
        ``[σFy, σFz, σT]`` [N, N, N m].
    window : int
        Samples in the causal moving average of the inputs.
    support : dict of label → ndarray, shape (M, 4)
        Up to :data:`SUPPORT_POINTS` of each constraint's data configurations (the extent feature).
    """

    states: list[int]
    theta: np.ndarray
    events: list[tuple[int, int]]
    switch_rate: float
    wrench_noise: np.ndarray
    window: int = WINDOW
    support: dict = field(default_factory=dict)
    _transition: np.ndarray | None = field(default=None, repr=False, compare=False)
    _trees: dict | None = field(default=None, repr=False, compare=False)

    def __eq__(self, other) -> bool:
        return isinstance(other, ProcessMonitorModel) and self.to_dict() == other.to_dict()

    # ----- per-sample scores ----------------------------------------------------------
    def features(self, model: CSpaceModel, X, W) -> np.ndarray:
        """Feature array ``(N, S, 7)`` of samples ``X`` ``(N, 4)`` [m, m, rad, m], ``W`` ``(N, 3)`` [N, N, N m]."""
        return features(model, self.states, self.wrench_noise, X, W, self.trees(model))

    def trees(self, model: CSpaceModel) -> dict:
        """KD-trees of the support points (metric-scaled), built once."""
        if self._trees is None:
            w = weights(model.characteristic_length)
            self._trees = {lab: cKDTree(P * w) for lab, P in self.support.items() if len(P)}
        return self._trees

    def log_posterior(self, model: CSpaceModel, X, W) -> np.ndarray:
        """``log p(s | x, w)`` per sample, shape ``(N, S)``."""
        f = self.features(model, X, W)
        z = f @ self.theta
        return z - _lse(z, axis=1)[:, None]

    # ----- filtering ------------------------------------------------------------------
    def log_transition(self, model: CSpaceModel) -> np.ndarray:
        """``log T[from, to]``, shape ``(S, S)``."""
        if self._transition is None:
            self._transition = log_transition(model, self.states, self.events, self.switch_rate)
        return self._transition

    def initial_belief(self, state: int) -> np.ndarray:
        """Log belief certain of ``state`` (the run starts in the free state)."""
        b = np.full(len(self.states), -np.inf)
        b[self.states.index(state)] = 0.0
        return b

    def step(self, model: CSpaceModel, log_belief: np.ndarray, x, w, shift: dict | None = None,
             shift_sigma: dict | None = None) -> np.ndarray:
        """One filter update with one sample; returns the new normalised log belief ``(S,)``.

        Only the states in the beam (:data:`BEAM`) are scored, which keeps the monitor cheap
        enough to run live; :meth:`track` gives the same result in one batch. ``shift``: each
        support's translation from where it was demonstrated, ``shift_sigma`` its uncertainty
        (:func:`features`).
        """
        predicted = _lse(log_belief[:, None] + self.log_transition(model), axis=0)
        keep = np.flatnonzero(predicted >= predicted.max() - BEAM)
        f = features(model, [self.states[i] for i in keep], self.wrench_noise, np.atleast_2d(x), np.atleast_2d(w),
                     self.trees(model), shift, shift_sigma)
        b = np.full(len(self.states), -np.inf)
        b[keep] = (f[0] @ self.theta) + predicted[keep]
        return b - _lse(b)

    def track(self, model: CSpaceModel, X, W, start: int | None = None) -> np.ndarray:
        """Most probable state at each sample of one run, shape ``(N,)`` (causal: uses only the past).

        ``X`` ``(N, 4)`` and ``W`` ``(N, 3)`` are the raw measurements; they are averaged here.
        """
        lp = self.log_posterior(model, causal_average(X, self.window), causal_average(W, self.window))
        T = self.log_transition(model)
        b = self.initial_belief(model.free_state if start is None else start)
        out = np.empty(len(lp), dtype=np.int64)
        states = np.array(self.states)
        for i in range(len(lp)):
            predicted = _lse(b[:, None] + T, axis=0)
            b = np.where(predicted >= predicted.max() - BEAM, lp[i] + predicted, -np.inf)
            b -= _lse(b)
            out[i] = states[int(np.argmax(b))]
        return out

    # ----- files ----------------------------------------------------------------------
    def to_dict(self) -> dict:
        return {"features": list(FEATURES), "states": list(self.states), "theta": self.theta.tolist(),
                "events": [list(e) for e in self.events],
                "switch_rate": self.switch_rate, "wrench_noise": self.wrench_noise.tolist(), "window": self.window,
                "support": {lab: P.tolist() for lab, P in sorted(self.support.items())}}

    @classmethod
    def from_dict(cls, d: dict, source="(process monitor)", prefix: str = "process_monitor.") -> ProcessMonitorModel:
        """Inverse of :meth:`to_dict`, every field checked: an :class:`InputError` names ``source``
        and the dotted field under ``prefix``."""
        fields = Fields(source, prefix)
        fail, where = fields.fail, fields.at

        if not isinstance(d, dict):
            fail(f"expected an object, got {type(d).__name__}")
        features = d.get("features")
        if not isinstance(features, list) or features != list(FEATURES):
            fail(f"features {features} are not {list(FEATURES)}", "features")
        for key in ("states", "theta", "events", "switch_rate", "wrench_noise", "window", "support"):
            if key not in d:
                fail("missing", key)
        for key, kind, name in (("states", list, "a list"), ("events", list, "a list"), ("support", dict, "an object")):
            if not isinstance(d[key], kind):
                fail(f"expected {name}, got {type(d[key]).__name__}", key)
        states = [state_id(s, **where(f"states[{i}]")) for i, s in enumerate(d["states"])]
        if not states or len(set(states)) != len(states):
            fail("expected the candidate states, each once", "states")
        theta = finite_array(d["theta"], **where("theta"))
        if theta.shape != (len(FEATURES),):
            fail(f"theta has the wrong length (expected {len(FEATURES)} weights, shape {theta.shape})", "theta")
        events = []
        for i, e in enumerate(d["events"]):
            if not isinstance(e, list) or len(e) != 2:
                fail("expected an event [from, to]", f"events[{i}]")
            events.append(tuple(state_id(s, **where(f"events[{i}][{j}]")) for j, s in enumerate(e)))
        switch_rate = finite_float(d["switch_rate"], lo=0.0, lo_open=True, hi=1.0, **where("switch_rate"))
        noise = finite_array(d["wrench_noise"], shape=(3,), **where("wrench_noise"))
        if noise.min() < 0:
            fail(f"noise levels must be non-negative, got {noise.tolist()}", "wrench_noise")
        window = integer(d["window"], lo=1, **where("window"))
        support = {}
        for lab, P in d["support"].items():   # a label without points has none to keep
            support[lab] = (np.zeros((0, 4)) if isinstance(P, list) and not P else
                            finite_array(P, shape=(-1, 4), **where(f"support.{lab}")))
        return cls(states, theta, events, switch_rate, noise, window, support)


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


def _lse(a, axis=None):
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
    from ..task.contacts import support_of_type

    _, _, _, params = _prepared(model)
    names = _SIDES.get(id(model))
    if names is None or names[0] is not model:
        names = _SIDES[id(model)] = (model, [support_of_type(p.type) for p in params])
    zero = np.zeros(2)
    return np.array([np.asarray(shift.get(name, zero), dtype=float)[:2] for name in names[1]])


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


def features(model: CSpaceModel, states, wrench_noise, X, W, trees: dict | None = None,
             shift: dict | None = None, shift_sigma: dict | None = None) -> np.ndarray:
    """See the module docstring; shape ``(N, S, 7)``. ``trees``: label → KD-tree of its support.
    ``shift``: support name → its translation (2,) [m] from where it was demonstrated (the online
    registration's): each C-surface, and the data it was seen at, moved with its support.
    ``shift_sigma``: support name → the standard deviations (2,) [m] of that translation's ``y``
    and ``z`` (the registration's): a C-surface whose place is that uncertain is that much weaker
    evidence (:func:`effective_sigma`)."""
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
    sw = float(np.mean(np.asarray(wrench_noise, dtype=float)[:2]))
    scale2 = (Wd ** 2).sum(axis=1) + (3.0 * sw) ** 2           # |w̃|² + (3σ_w)², per sample
    load0 = np.maximum(0.1 * np.sqrt(scale2), 3.0 * sw)        # a contact carries ≳ 10 % of the load, above the noise
    near = (sigma / spread) * np.exp(-0.5 * Z ** 2)
    sq = np.minimum(Z ** 2, CAP)
    far = np.zeros_like(Z)
    if trees:
        Xw = X * weights(rho)
        used = {lab for s in states for lab in model.states[s]}   # the candidates' own constraints,
        close = {labels[k] for k in np.flatnonzero((near > 1e-3).any(axis=0))}  # and those near enough to count
        wanted = sorted((used | close) & set(trees))
        offsets = None if shifts is None else {lab: np.array([*shifts[index[lab]], 0.0, 0.0]) for lab in wanted}
        for lab, d in nearest_support(trees, wanted, Xw, offsets).items():
            far[:, index[lab]] = np.minimum((d / EXTENT_SCALE) ** 2, CAP)
    near = near * np.exp(-far)    # on a C-surface far from where its contact was seen is little evidence of it
    out = np.zeros((len(X), len(states), len(FEATURES)))
    near_all = near.sum(axis=1)
    by_count: dict[int, list] = {}        # the states with k constraints, scored together: (N, m, k, ...)
    for j, s in enumerate(states):
        by_count.setdefault(len(model.states[s]), []).append((j, [index[lab] for lab in model.states[s]]))
    for k, members in by_count.items():
        J = np.array([j for j, _ in members])                       # (m,) columns of out
        KS = np.array([ks for _, ks in members], dtype=int).reshape(len(members), k)
        out[:, J, 0] = -sq[:, KS].sum(axis=2)
        out[:, J, 1] = -(near_all[:, None] - near[:, KS].sum(axis=2))
        if k:
            N = G[:, KS, :]                                         # (N, m, k, 3)
            A = N @ np.swapaxes(N, 2, 3) + 1e-9 * np.eye(k)
            lam = np.linalg.solve(A, np.einsum("nmkj,nj->nmk", N, Wd)[..., None])[..., 0]  # (N, m, k)
            norm = np.linalg.norm(N, axis=3)
            lam *= norm                                             # load along each unit normal [N]
            res = Wd[:, None, :] - np.einsum("nmkj,nmk->nmj", N, lam / norm)
            out[:, J, 3] = -np.minimum((np.minimum(lam, 0.0) ** 2).sum(axis=2) / scale2[:, None], CAP)
            out[:, J, 4] = -np.exp(-np.maximum(lam, 0.0) / load0[:, None, None]).sum(axis=2)
        else:
            res = Wd[:, None, :]
        out[:, J, 2] = -(res ** 2).sum(axis=2) / scale2[:, None]
        out[:, J, 5] = k
        out[:, J, 6] = -far[:, KS].sum(axis=2)
    return out


def log_transition(model: CSpaceModel, states, events, switch_rate: float) -> np.ndarray:
    """``log T[from, to]`` of the filter (see the module docstring), shape ``(S, S)``."""
    S = len(states)
    pos = {s: i for i, s in enumerate(states)}
    likely = np.zeros((S, S), dtype=bool)
    for a, b in events:
        if a in pos and b in pos:
            likely[pos[a], pos[b]] = True
    sets = [set(model.states[s]) for s in states]
    for i in range(S):
        for j in range(S):
            if i != j and len(sets[i] ^ sets[j]) == 1:
                likely[i, j] = True
    T = np.zeros((S, S))
    for i in range(S):
        n_likely = likely[i].sum()
        n_other = S - 1 - n_likely
        other = switch_rate * OTHER_FRACTION
        T[i, likely[i]] = (switch_rate - other * (n_other > 0)) / max(n_likely, 1)
        rest = ~likely[i]
        rest[i] = False
        T[i, rest] = other / max(n_other, 1) if n_likely else switch_rate / max(n_other, 1)
        T[i, i] = 1.0 - switch_rate
    with np.errstate(divide="ignore"):
        return np.log(T)


def support_points(data: dict, exclude: int | None = None) -> dict:
    """Up to :data:`SUPPORT_POINTS` evenly spread rows of each constraint's data ``X`` (label → DataSet).

    ``exclude``: leave out the rows from that recording (by index), for leave-one-out scoring.
    """
    out = {}
    for lab, d in data.items():
        X = np.asarray(d.X, dtype=float)
        if exclude is not None:
            X = X[np.asarray(d.source)[:, 0] != exclude] if len(X) else X
        if not len(X):
            continue
        step = max(1, int(np.ceil(len(X) / SUPPORT_POINTS)))
        out[lab] = X[::step].copy()
    return out


def train(model: CSpaceModel, recordings, *, support: dict | None = None, l2: float = 1e-3,
          window: int = WINDOW) -> ProcessMonitorModel:
    """Fit the process monitor to ``recordings`` (their PM labels are the targets).

    ``support``: label → ``(M, 4)`` data configurations of each learned constraint
    (:func:`support_points`); without it the extent feature is zero.
    """
    support = {lab: P for lab, P in (support or {}).items() if lab in model.constraints}
    w = weights(model.characteristic_length)
    trees = {lab: cKDTree(P * w) for lab, P in support.items() if len(P)}
    states = sorted(model.states)
    pos = {s: i for i, s in enumerate(states)}
    X = np.vstack([causal_average(r.pose, window) for r in recordings])
    W = np.vstack([causal_average(r.wrench, window) for r in recordings])
    y = np.concatenate([r.sample_states() for r in recordings])
    noise = [r.metadata.wrench_noise for r in recordings if r.metadata.wrench_noise]
    wrench_noise = np.max(np.array(noise, dtype=float), axis=0) if noise else np.array([0.05, 0.05, 0.002])
    known = np.array([s in pos for s in y])
    target = np.array([pos[s] for s in y[known]])
    F = features(model, states, wrench_noise, X[known], W[known], trees)
    rows = np.arange(len(target))
    flat = F.reshape(-1, F.shape[2])                 # (N S, 7): both products below are one BLAS call
    chosen = F[rows, target].mean(axis=0)

    def nll(theta):
        z = (flat @ theta).reshape(F.shape[:2])
        lse = _lse(z, axis=1)
        p = np.exp(z - lse[:, None])
        value = np.mean(lse - z[rows, target]) + 0.5 * l2 * theta @ theta
        grad = (p.reshape(-1) @ flat) / len(rows) - chosen + l2 * theta
        return value, grad

    result = minimize(nll, np.zeros(len(FEATURES)), jac=True, method="L-BFGS-B")
    events = sorted({(int(a), int(b)) for r in recordings for a, b in zip(r.state_sequence()[:-1],
                                                                             r.state_sequence()[1:], strict=True)})
    n_events = sum(len(r.triple_states) for r in recordings)
    switch_rate = float(np.clip(n_events / len(y), 1e-4, 0.5))
    return ProcessMonitorModel(states, result.x, events, switch_rate, wrench_noise, window, support)


@dataclass
class MonitorScore:
    """Leave-one-demonstration-out figures of the process monitor.

    Attributes
    ----------
    sample_accuracy : float
        Fraction of held-out samples given their PM label.
    per_demo : dict of str → float
    events, recognised : int
        Held-out state changes (into a visit with at least one sample), and how many the
        monitor reported before the next change.
    delays_s : list of float
        For each recognised event, the time from the change to the first sample it was reported.
    confusion : dict of (true, predicted) → int
        Sample counts, correct ones included.
    """

    sample_accuracy: float
    per_demo: dict[str, float]
    events: int
    recognised: int
    delays_s: list[float]
    confusion: dict[tuple[int, int], int]

    @property
    def event_recall(self) -> float:
        return self.recognised / self.events if self.events else 1.0

    def to_dict(self) -> dict:
        d = np.asarray(self.delays_s)
        return {"protocol": "leave one demonstration out", "sample_accuracy": self.sample_accuracy,
                "per_demo": self.per_demo, "events": self.events, "recognised": self.recognised,
                "event_recall": self.event_recall,
                "max_event_delay_s": float(d.max()) if len(d) else None,
                "median_event_delay_s": float(np.median(d)) if len(d) else None,
                "events_within_50ms": int(np.sum(d <= 0.05 + 1e-9)),
                "confusion": [[int(a), int(b), int(n)] for (a, b), n in sorted(self.confusion.items())]}


def score_run(truth: np.ndarray, predicted: np.ndarray, t: np.ndarray):
    """``(correct samples, events, recognised, delays [s], confusion)`` of one run."""
    confusion: dict[tuple[int, int], int] = {}
    for pair in zip(truth.tolist(), predicted.tolist(), strict=True):
        confusion[pair] = confusion.get(pair, 0) + 1
    changes = np.flatnonzero(np.diff(truth)) + 1
    ends = np.append(changes[1:], len(truth))
    delays = []
    for start, end in zip(changes, ends, strict=True):
        hit = np.flatnonzero(predicted[start:end] == truth[start])
        if len(hit):
            delays.append(float(t[start + hit[0]] - t[start]))
    return int(np.sum(truth == predicted)), len(changes), len(delays), delays, confusion


def cross_validate(model: CSpaceModel, recordings, *, data: dict | None = None, window: int = WINDOW,
                   progress=None) -> MonitorScore:
    """Train on all recordings but one, track the one left out; for each in turn.

    The C-space model (states, C-surfaces) is the one learned from all of them, as the skill
    holds it; the monitor's parameters and its support points (from ``data``, label →
    DataSet of the recordings in this order) are refitted without the held-out run.
    ``progress(i, n, name)`` is called after each fold.
    """
    def held_out(i, held, rest):
        support = support_points(data, exclude=i) if data is not None else None
        monitor = train(model, rest, support=support, window=window)
        return monitor.track(model, held.pose, held.wrench, start=int(held.metadata.free_state))

    return leave_one_out(recordings, held_out, progress)


def leave_one_out(recordings, held_out, progress=None) -> MonitorScore:
    """The :class:`MonitorScore` of a monitor design, leaving one demonstration out in turn:
    ``held_out(i, held, rest)`` trains on ``rest`` and returns the states it reports for the
    samples of ``held`` (recording ``i``), shape ``(N,)``. ``progress(i, n, name)`` after each fold."""
    recordings = list(recordings)
    if len(recordings) < 2:
        raise InputError("leave-one-out needs at least two demonstrations")
    correct = total = events = recognised = 0
    delays: list[float] = []
    confusion: dict[tuple[int, int], int] = {}
    per_demo = {}
    for i, held in enumerate(recordings):
        truth = held.sample_states()
        c, e, r, d, conf = score_run(truth, held_out(i, held, recordings[:i] + recordings[i + 1:]), held.t)
        correct += c
        total += len(truth)
        events += e
        recognised += r
        delays += d
        for k, n in conf.items():
            confusion[k] = confusion.get(k, 0) + n
        per_demo[held.metadata.name] = c / len(truth)
        if progress is not None:
            progress(i, len(recordings), held.metadata.name)
    return MonitorScore(correct / total, per_demo, events, recognised, delays, confusion)
