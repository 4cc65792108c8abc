"""The learned process monitor (thesis §5.4.2): measured pose and wrench → the current contact state.

The thesis trained a multilayer perceptron on the demonstrations (Hovland and McCarragher).
This monitor is trained on the demonstrations too, but its inputs are what Chapter 3 learned
about the task, so that one small model serves every state, including states some
demonstrations never visited. Its tunables (the caps, scales and the filter's beam below) are
a :class:`.monitor_config.MonitorConfig`, saved with what it learned.

1. **Per-sample scores** (:mod:`.monitor_features`). For a candidate state ``s`` with learned
   constraints ``Ω_s`` and a sample ``(x, w)``, seven features (:data:`FEATURES`):

   - ``residual``: ``−Σ_{k∈Ω_s} min(z_k², cap)``, ``z_k = φ_k(x) / σ_k`` (the C-surface
     residuals of Chapter 3, ``σ_k`` the fit's RMSE): the state's contacts should be closed;
   - ``unexplained``: ``−Σ_{k∉Ω_s} exp(−z_k² / 2) exp(−(d_k / d_0)²)``: other learned contacts
     should be open; lying on a learned C-surface far from where its contact was seen (``d_k``,
     below) is little evidence of that contact (without the second factor, a free-space path
     crossing the line of a contact past that contact's data is taken for it;
     docs/chapter5-strategy.md);
   - ``force_residual``: ``−|w̃ − Ñ_sᵀ λ|² / (|w̃|² + (k σ_w)²)``, the fraction of the
     supports' reaction (the recorded wrench is the push into the supports; its negation in
     dual coordinates ``w̃ = −[Fy, Fz, T/ρ]``) that the state's contact
     normals ``Ñ_s`` (unit rows along ``[∂y φ, ∂z φ, ∂θ φ / ρ]``) cannot explain, ``λ`` [N]
     by least squares, ``k`` = ``noise_sigmas``;
   - ``pulling``: ``−Σ min(λ_k, 0)² / (|w̃|² + (k σ_w)²)``: contacts push, never pull;
   - ``unloaded``: ``−Σ_{k∈Ω_s} exp(−λ_k / λ_0)``, ``λ_0`` the ``load_fraction`` of the load
     scale: a closed contact usually carries load;
   - ``size``: ``|Ω_s|``;
   - ``extent``: ``−Σ_{k∈Ω_s} min((d_k / d_0)², cap)``, ``d_k`` the C-space distance to the
     nearest of constraint ``k``'s own data (a learned C-surface is an infinite line or
     surface; the contact exists only where it was seen), ``d_0`` = ``extent_scale``.

   No feature says how often a state was demonstrated: with one, a state that only the
   held-out demonstration visited would be all but ruled out.
   ``p(s | x, w) = softmax_s(θ · f(x, w, s))`` over the candidate states; ``θ`` (seven
   numbers) maximises the likelihood of the demonstrations' PM labels (scipy L-BFGS).
   The pose and wrench are first averaged over the last :data:`WINDOW` samples (causal): one
   pose sample's noise can be as large as the contact tolerance.
2. **Filtering over A_D.** A causal forward filter over the states: it stays with
   probability ``1 − ε``, moves along a demonstrated event or to a state one learned
   constraint away with the rest, and elsewhere only with ``ε_other`` (``other_fraction`` of
   ``ε``). ``ε`` is the training data's event rate. Only the states within ``beam`` of the most
   probable one are scored. The output is the most probable state at each sample.

Every step reads only the learned C-space model and the recordings. Leave-one-out scoring is
in :mod:`.monitor_scoring`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize
from scipy.spatial import cKDTree

from ..inputs import Fields, finite_array, finite_float, integer
from ..task.metric import weights
from .cspace import CSpaceModel, state_id
from .monitor_config import MonitorConfig
from .monitor_features import (FEATURES, FeatureParts, causal_average, effective_sigma, feature_parts, features,
                               log_sum_exp, support_shifts, with_extent)
from .monitor_scoring import MonitorScore, leave_one_out, score_run

__all__ = [
    "FEATURES", "WINDOW", "MonitorConfig", "MonitorScore", "ProcessMonitorModel", "causal_average",
    "cross_validate", "effective_sigma", "features", "leave_one_out", "log_transition", "score_run",
    "support_points", "support_shifts", "train",
]

#: Samples in the causal moving average of pose and wrench (67 ms at 120 Hz).
WINDOW = 8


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
        Up to ``config.support_points`` of each constraint's data configurations (the extent feature).
    config : MonitorConfig
        The tunables it was trained with and runs with.
    """

    states: list[int]
    theta: np.ndarray
    events: list[tuple[int, int]]
    switch_rate: float
    wrench_noise: np.ndarray
    window: int = WINDOW
    support: dict = field(default_factory=dict)
    config: MonitorConfig = field(default_factory=MonitorConfig)
    _transition: np.ndarray | None = field(default=None, repr=False, compare=False)
    _trees: dict | None = field(default=None, repr=False, compare=False)

    def __eq__(self, other) -> bool:
        return isinstance(other, ProcessMonitorModel) and self.to_dict() == other.to_dict()

    # ----- per-sample scores ----------------------------------------------------------
    def features(self, model: CSpaceModel, X, W) -> np.ndarray:
        """Feature array ``(N, S, 7)`` of samples ``X`` ``(N, 4)`` [m, m, rad, m], ``W`` ``(N, 3)`` [N, N, N m]."""
        return features(model, self.states, self.wrench_noise, X, W, self.trees(model), config=self.config)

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
        return z - log_sum_exp(z, axis=1)[:, None]

    # ----- filtering ------------------------------------------------------------------
    def log_transition(self, model: CSpaceModel) -> np.ndarray:
        """``log T[from, to]``, shape ``(S, S)``."""
        if self._transition is None:
            self._transition = log_transition(model, self.states, self.events, self.switch_rate,
                                              self.config.other_fraction)
        return self._transition

    def initial_belief(self, state: int) -> np.ndarray:
        """Log belief certain of ``state`` (the run starts in the free state)."""
        b = np.full(len(self.states), -np.inf)
        b[self.states.index(state)] = 0.0
        return b

    def step(self, model: CSpaceModel, log_belief: np.ndarray, x, w, shift: dict | None = None,
             shift_sigma: dict | None = None) -> np.ndarray:
        """One filter update with one sample; returns the new normalised log belief ``(S,)``.

        Only the states in the beam (``config.beam``) are scored, which keeps the monitor cheap
        enough to run live; :meth:`track` gives the same result in one batch. ``shift``: each
        support's translation from where it was demonstrated, ``shift_sigma`` its uncertainty
        (:func:`features`).
        """
        predicted = predict(log_belief, self.log_transition(model))
        keep = np.flatnonzero(predicted >= predicted.max() - self.config.beam)
        f = features(model, [self.states[i] for i in keep], self.wrench_noise, np.atleast_2d(x), np.atleast_2d(w),
                     self.trees(model), shift, shift_sigma, self.config)
        b = np.full(len(self.states), -np.inf)
        b[keep] = (f[0] @ self.theta) + predicted[keep]
        return b - log_sum_exp(b)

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
            predicted = predict(b, T)
            b = np.where(predicted >= predicted.max() - self.config.beam, lp[i] + predicted, -np.inf)
            b -= log_sum_exp(b)
            out[i] = states[int(np.argmax(b))]
        return out

    # ----- files ----------------------------------------------------------------------
    def to_dict(self) -> dict:
        return {"features": list(FEATURES), "states": list(self.states), "theta": self.theta.tolist(),
                "events": [list(e) for e in self.events],
                "switch_rate": self.switch_rate, "wrench_noise": self.wrench_noise.tolist(), "window": self.window,
                "config": self.config.to_dict(),
                "support": {lab: P.tolist() for lab, P in sorted(self.support.items())}}

    @classmethod
    def from_dict(cls, d: dict, source="(process monitor)", prefix: str = "process_monitor.") -> ProcessMonitorModel:
        """Inverse of :meth:`to_dict`, every field checked: an :class:`InputError` names ``source``
        and the dotted field under ``prefix``. A document without ``config`` (saved before the
        tunables were) gets the defaults, the numbers the monitor then ran with."""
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
        config = MonitorConfig.from_dict(d["config"], source, prefix + "config.") if "config" in d else MonitorConfig()
        support = {}
        for lab, P in d["support"].items():   # a label without points has none to keep
            support[lab] = (np.zeros((0, 4)) if isinstance(P, list) and not P else
                            finite_array(P, shape=(-1, 4), **where(f"support.{lab}")))
        return cls(states, theta, events, switch_rate, noise, window, support, config)


def predict(log_belief: np.ndarray, T: np.ndarray) -> np.ndarray:
    """The filter's prediction ``log Σ_i exp(b_i + log T[i, j])`` ``(S,)`` of a log belief ``(S,)``
    through ``log T`` ``(S, S)``, summed over the states the belief holds possible alone (a
    state at ``-inf`` adds an exact zero to a sum taken row by row: the same bits as over all)."""
    held = np.flatnonzero(log_belief > -np.inf)
    if not len(held):                 # nothing possible (or not a number): the sum over all, as it is
        held = np.arange(len(log_belief))
    return log_sum_exp(log_belief[held, None] + T[held], axis=0)


def log_transition(model: CSpaceModel, states, events, switch_rate: float,
                   other_fraction: float = MonitorConfig.other_fraction) -> np.ndarray:
    """``log T[from, to]`` of the filter (see the module docstring), shape ``(S, S)``; a change the
    demonstrations never showed has ``other_fraction`` of ``switch_rate``."""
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
        other = switch_rate * other_fraction
        T[i, likely[i]] = (switch_rate - other * (n_other > 0)) / max(n_likely, 1)
        rest = ~likely[i]
        rest[i] = False
        T[i, rest] = other / max(n_other, 1) if n_likely else switch_rate / max(n_other, 1)
        T[i, i] = 1.0 - switch_rate
    with np.errstate(divide="ignore"):
        return np.log(T)


def support_points(data: dict, exclude: int | None = None, most: int = MonitorConfig.support_points) -> dict:
    """Up to ``most`` evenly spread rows of each constraint's data ``X`` (label → DataSet).

    ``exclude``: leave out the rows from that recording (by index), for leave-one-out scoring.
    """
    out = {}
    for lab, d in data.items():
        X = np.asarray(d.X, dtype=float)
        if exclude is not None:
            X = X[np.asarray(d.source)[:, 0] != exclude] if len(X) else X
        if not len(X):
            continue
        step = max(1, int(np.ceil(len(X) / most)))
        out[lab] = X[::step].copy()
    return out


def train(model: CSpaceModel, recordings, *, support: dict | None = None, l2: float = 1e-3,
          window: int = WINDOW, config: MonitorConfig | None = None,
          parts: FeatureParts | None = None) -> ProcessMonitorModel:
    """Fit the process monitor to ``recordings`` (their PM labels are the targets).

    ``support``: label → ``(M, 4)`` data configurations of each learned constraint
    (:func:`support_points`); without it the extent feature is zero. ``config``: the tunables
    (default :class:`.monitor_config.MonitorConfig`), kept in the model. ``parts``: the
    :func:`.monitor_features.feature_parts` of the recordings' labelled samples, in order, if
    already computed (:func:`training_parts`; the same numbers, to the bit).
    """
    config = MonitorConfig() if config is None else config
    support = {lab: P for lab, P in (support or {}).items() if lab in model.constraints}
    w = weights(model.characteristic_length)
    trees = {lab: cKDTree(P * w) for lab, P in support.items() if len(P)}
    states = sorted(model.states)
    pos = {s: i for i, s in enumerate(states)}
    y = np.concatenate([r.sample_states() for r in recordings])
    wrench_noise = _wrench_noise(recordings)
    known = np.array([s in pos for s in y])
    target = np.array([pos[s] for s in y[known]])
    if parts is None:
        parts = training_parts(model, recordings, window=window, config=config)
    elif len(parts.out) != len(target):
        raise ValueError(f"the feature parts hold {len(parts.out)} samples; the recordings label {len(target)}")
    F = with_extent(model, states, parts, trees, config)
    rows = np.arange(len(target))
    flat = F.reshape(-1, F.shape[2])                 # (N S, 7): both products below are one BLAS call
    chosen = F[rows, target].mean(axis=0)

    def nll(theta):
        z = (flat @ theta).reshape(F.shape[:2])
        lse = log_sum_exp(z, axis=1)
        p = np.exp(z - lse[:, None])
        value = np.mean(lse - z[rows, target]) + 0.5 * l2 * theta @ theta
        grad = (p.reshape(-1) @ flat) / len(rows) - chosen + l2 * theta
        return value, grad

    result = minimize(nll, np.zeros(len(FEATURES)), jac=True, method="L-BFGS-B")
    events = sorted({(int(a), int(b)) for r in recordings for a, b in zip(r.state_sequence()[:-1],
                                                                             r.state_sequence()[1:], strict=True)})
    n_events = sum(len(r.triple_states) for r in recordings)
    switch_rate = float(np.clip(n_events / len(y), 1e-4, 0.5))
    return ProcessMonitorModel(states, result.x, events, switch_rate, wrench_noise, window, support, config)


def _wrench_noise(recordings) -> np.ndarray:
    """``[σFy, σFz, σT]`` the monitor assumes: the largest of the recordings' (a default without)."""
    noise = [r.metadata.wrench_noise for r in recordings if r.metadata.wrench_noise]
    return np.max(np.array(noise, dtype=float), axis=0) if noise else np.array([0.05, 0.05, 0.002])


def training_parts(model: CSpaceModel, recordings, *, window: int = WINDOW,
                   config: MonitorConfig | None = None) -> FeatureParts:
    """The :func:`.monitor_features.feature_parts` that :func:`train` scores: each of the
    recordings' samples whose PM label is one of the model's states, averaged over ``window``,
    in order."""
    states = sorted(model.states)
    X = np.vstack([causal_average(r.pose, window) for r in recordings])
    W = np.vstack([causal_average(r.wrench, window) for r in recordings])
    y = np.concatenate([r.sample_states() for r in recordings])
    known = np.isin(y, states)
    return feature_parts(model, states, _wrench_noise(recordings), X[known], W[known],
                         config=MonitorConfig() if config is None else config)


def cross_validate(model: CSpaceModel, recordings, *, data: dict | None = None, window: int = WINDOW,
                   progress=None, config: MonitorConfig | None = None,
                   parts: FeatureParts | None = None) -> MonitorScore:
    """Train on all recordings but one, track the one left out; for each in turn.

    The C-space model (states, C-surfaces) is the one learned from all of them, as the skill
    holds it; the monitor's parameters and its support points (from ``data``, label →
    DataSet of the recordings in this order) are refitted without the held-out run.
    ``progress(i, n, name)`` is called after each fold; ``config``: the tunables (:func:`train`);
    ``parts``: :func:`training_parts` of all the recordings, if already computed.
    """
    config = MonitorConfig() if config is None else config
    # each fold's training samples are all the others' in order: their features but the extent
    # (which needs the fold's support points) computed once, for every fold (the same to the bit)
    if parts is None:
        parts = training_parts(model, recordings, window=window, config=config)
    states = sorted(model.states)
    owner = np.concatenate([np.full(int(np.isin(r.sample_states(), states).sum()), i)   # whose sample each row is
                            for i, r in enumerate(recordings)])
    noise = _wrench_noise(recordings)

    def held_out(i, held, rest):
        support = support_points(data, exclude=i, most=config.support_points) if data is not None else None
        same = np.array_equal(_wrench_noise(rest), noise)      # else the force features differ
        monitor = train(model, rest, support=support, window=window, config=config,
                        parts=parts.rows(owner != i) if same else None)
        return monitor.track(model, held.pose, held.wrench, start=int(held.metadata.free_state))

    return leave_one_out(recordings, held_out, progress)
