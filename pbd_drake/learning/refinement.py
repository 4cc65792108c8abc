"""Beyond the thesis: settle correspondences from pose data, and find repeat estimates.

Merging from the sequences alone (§3.4.3) leaves two things open, and pose data can settle
both, since labels that stand for one constraint have their samples on one C-surface:

1. **Open pairings.** A state holding two constraints of one type recurs, and nothing says
   which label of one occurrence is which of the other. When the data show one label
   *compatible* (below) with exactly one label on the other side, and clearly not with the
   others, that pair is merged; the sequences then pair the rest.
2. **Repeat estimates** (the thesis's b-8 as ``hve-1`` and ``hve-3``): a constraint met in
   states that never recur gets a label of its own each time. Two labels of one type that
   are never present together are merged when compatible and both fits are reliable (a
   blob of samples near where two surfaces meet fits either).
   Merging a label whose own fit is unreliable into a reliable one (``one_sided``) is
   available but off by default: it is not sound on every demonstration set.

Two labels are *compatible* when each has enough samples to fit, spread far enough along
the surface to fix its normal (``min_spread``, a few times the pose noise; data that only
pivot about the contact point do not), their fitted unit normals agree within
``normal_tol``, and the better-determined fit's surface runs through the other's samples:

- their RMS ``φ`` is at most ``cross_factor`` times the noise floor (the RMS of ``φ`` that
  the pose sensor's stated noise alone gives),
- their mean ``φ`` is no larger than noise explains (``bias_factor`` standard errors,
  counting at most ``independent_samples`` samples, since one slow motion's samples are
  correlated): a blob a noise-width off the surface passes an RMS test but not this,
- and, when only one of the two fits is reliable, they lie near its own data
  (``near_fraction`` of them within ``near_m`` in the C-space metric): a fit with a poorly
  determined vertex/offset split extrapolates badly and can pass through another
  constraint's samples far from its own.

The pooled fit must also be about as good as the separate ones. Two short segments of
different surfaces can share one hyperplane, so the cross-prediction, not the pooled fit,
carries the decision. Still, two vertices on one edge, or one vertex on two
collinear edges, give surfaces that differ only as ``θ`` turns, and the data may not tell
them apart. So a label is merged only when its evidence is unambiguous: when none of the
labels it is compatible with are known to be distinct (present together in some state).
Where the data cannot tell, the labels stay apart (a label must never stand for two
constraints).

After every merge the sequence merging is rerun (a merge may settle more), the fits are
redone, and the search starts again until nothing passes.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations

import numpy as np

from . import datasets
from .identification import Identification, Numbered, label_type, merge
from scipy.spatial import cKDTree

from ..task.contacts import phi
from .regression import Fit, expected_noise, frame_origin, residual_rmse, tls_fit


@dataclass(frozen=True)
class RefinementConfig:
    """Thresholds of the compatibility test (see the module docstring)."""

    min_samples: int = 20
    min_spread: float = 0.001
    normal_tol: float = 0.05
    cross_factor: float = 2.0
    pooled_factor: float = 1.3
    bias_factor: float = 3.0
    independent_samples: int = 25
    near_m: float = 0.002
    near_fraction: float = 0.9
    characteristic_length: float = 0.09
    #: Also merge a label whose own fit is unreliable into one reliable label whose surface
    #: runs through its samples. Off by default: on fresh demonstration sets (benchmark
    #: ``cspace_robustness.py``, docs/chapter3-cspace.md) it can merge paths along the line where
    #: two surfaces meet, which pose data within the PM's contact tolerance cannot tell apart.
    one_sided: bool = False


@dataclass(frozen=True)
class Decision:
    """One pair judged to be one constraint, and why."""

    a: str
    b: str
    reason: str  # "pairing" or "repeat"
    normal_angle: float
    cross_rmse: float
    pooled_rmse: float
    noise: float
    bias: float = 0.0
    near: float = 1.0


class _Evidence:
    """Fits and compatibility tests over one identification's data sets."""

    def __init__(self, ident: Identification, recordings, sigma, config: RefinementConfig, trim: int,
                 data: dict | None = None, fits: dict | None = None):
        """``data``, ``fits``: ``ident``'s data sets and fits if already built (label → DataSet, Fit)."""
        self.config = config
        self.sigma = np.asarray(sigma, dtype=float)
        self.data = data if data is not None else datasets.build(ident, recordings, trim=trim)
        self.fits: dict[str, Fit] = {}
        self.reliable: set[str] = set()
        for label, d in self.data.items():
            if len(d.X) >= config.min_samples:
                fit = (fits or {}).get(label) or tls_fit(label_type(label), d.X, d.motions)
                self.fits[label] = fit
                if fit.spread >= config.min_spread:
                    self.reliable.add(label)

    def test(self, a: str, b: str) -> tuple[bool, float, dict]:
        """Whether ``a`` and ``b`` are compatible, a score (lower is better), and the evidence.

        At least one of the two needs a reliable fit (enough spread along its surface); that
        fit (the better determined, if both are) must run through the other's samples.
        """
        if a not in self.fits or b not in self.fits or not ({a, b} & self.reliable):
            return False, np.inf, {}
        fa, fb = self.fits[a], self.fits[b]
        angle = 0.0
        if a in self.reliable and b in self.reliable:
            na, nb = np.array([fa.params.e, fa.params.f]), np.array([fb.params.e, fb.params.f])
            # unsigned: a sign voted from a poorly determined surface can be wrong, and the
            # offsets (checked by the cross-prediction) tell opposite faces apart anyway
            cos = abs(na @ nb)
            angle = float(np.arccos(np.clip(cos, -1.0, 1.0)))
        Xa, Xb = self.data[a].X, self.data[b].X
        both = np.vstack([Xa, Xb])
        pooled = tls_fit(label_type(a), both)
        noise = expected_noise(pooled.params, both, self.sigma)

        r, u = self.roles(a, b)
        Xu = self.data[u].X
        cross = residual_rmse(self.fits[r].params, Xu)
        bias = self.bias(r, u)
        near = self.near(r, u)
        floor = max(fa.rmse, fb.rmse, noise)
        c = self.config
        ok = (angle <= c.normal_tol and cross <= c.cross_factor * noise and pooled.rmse <= c.pooled_factor * floor
              and bias <= self.bias_tolerance(u, noise))
        if not {a, b} <= self.reliable:  # one surface carries the other's samples: interpolate only
            ok = ok and near >= c.near_fraction
        evidence = dict(normal_angle=angle, cross_rmse=cross, pooled_rmse=pooled.rmse, noise=noise, bias=bias,
                        near=near)
        return ok, cross / noise, evidence

    def roles(self, a: str, b: str) -> tuple[str, str]:
        """``(r, u)``: the better-determined label of the two (its surface is the reference), then the other."""
        def information(label):
            fit = self.fits[label]
            return (label in self.reliable, fit.conditioning * fit.samples)

        return (a, b) if information(a) >= information(b) else (b, a)

    def bias(self, r: str, u: str) -> float:
        """|mean φ| [m] of ``u``'s samples on ``r``'s fitted surface (0 if they lie on it)."""
        return surface_bias(self.fits[r].params, self.data[u].X)

    def bias_tolerance(self, u: str, noise: float) -> float:
        c = self.config
        return bias_tolerance(len(self.data[u].X), noise, c.bias_factor, c.independent_samples)

    def near(self, r: str, u: str) -> float:
        c = self.config
        return near_fraction(label_type(r), self.data[r].X, self.data[u].X, c.near_m, c.characteristic_length)


def surface_bias(params, X) -> float:
    """|mean φ| [m] of samples ``X`` ``(N, 4)`` on a surface: 0 when they scatter about it."""
    return float(abs(np.mean(phi(params, X))))


def bias_tolerance(samples: int, noise: float, factor: float = 3.0, independent: int = 25) -> float:
    """The largest mean offset [m] that pose noise ``noise`` explains over ``samples`` samples.

    Samples of one slow motion are not independent, so at most ``independent`` of them count.
    """
    return factor * noise / np.sqrt(max(min(samples, independent), 1))


def near_fraction(ctype: str, Xr, Xu, near_m: float, characteristic_length: float) -> float:
    """Fraction of the samples ``Xu`` within ``near_m`` of one of ``Xr`` (C-space metric).

    Distances are between the moving frames' origins, with ``θ`` weighted by the
    characteristic length, found with a KD-tree. A fitted surface is trusted only near its
    own data: its vertex/offset split may be poorly determined, so far away it can pass
    through another constraint's samples.
    """
    def points(X):
        X = np.atleast_2d(X)
        return np.column_stack([frame_origin(ctype, X), characteristic_length * X[:, 2]])

    dist, _ = cKDTree(points(Xr)).query(points(Xu), k=1)
    return float(np.mean(dist <= near_m))


def _open_pairings(ident: Identification) -> list[tuple[list[str], list[str]]]:
    """Same-type label groups of recurring states that the sequences left unpaired."""
    out = []
    numbered = ident.numbered
    sets = ident.sets()
    for occ in numbered.occurrences().values():
        for (p1, r1), (p2, r2) in combinations(occ, 2):
            A, B = sets[p1][r1], sets[p2][r2]
            for t in {label_type(x) for x in A | B}:
                left = sorted(x for x in A - B if label_type(x) == t)
                right = sorted(x for x in B - A if label_type(x) == t)
                if len(left) >= 2 and len(left) == len(right):
                    group = (left, right)
                    if group not in out:
                        out.append(group)
    return out


def _one_sure_pair(ev: _Evidence, left, right):
    """A pair of an open group that the data make certain: a label compatible with exactly
    one label on the other side, each of the others clearly not (the rest then follows
    from the sequences)."""
    for side, other in ((left, right), (right, left)):
        for a in side:
            results = {b: ev.test(a, b) for b in other}
            good = [b for b, (ok, _, _) in results.items() if ok]
            tested = all(ev_ok or score < np.inf for ev_ok, score, _ in results.values())
            if len(good) == 1 and tested:
                b = good[0]
                return a, b, results[b][2]
    return None


def _one_sided_repeat(ev: _Evidence, apart: set[frozenset[str]]):
    """A label whose samples cannot fix its own surface, lying on exactly one other label's.

    Its samples must lie on that label's reliable surface and on no other fitted surface of
    its type (apart from labels present with it, which are other constraints); the other
    label's samples must in turn be on no other label's surface.
    """
    def runs_through(r: str, u: str) -> bool:
        noise = expected_noise(ev.fits[r].params, ev.data[u].X, ev.sigma)
        return residual_rmse(ev.fits[r].params, ev.data[u].X) <= ev.config.cross_factor * noise

    best = None
    for u in sorted(set(ev.fits) - ev.reliable):
        others = [r for r in ev.fits if r != u and label_type(r) == label_type(u)
                  and frozenset((r, u)) not in apart]
        on = [r for r in others if runs_through(r, u)]
        if len(on) != 1 or on[0] not in ev.reliable:
            continue
        r = on[0]
        rivals = [w for w in ev.fits if w not in (r, u) and label_type(w) == label_type(r)
                  and frozenset((w, r)) not in apart and runs_through(w, r)]
        if rivals:
            continue
        ok, score, evidence = ev.test(r, u)
        if ok and (best is None or score < best[0]):
            best = (score, Decision(r, u, "repeat (one-sided)", **evidence))
    return best


def _ambiguous(label: str, compatible: dict[str, dict], apart: set[frozenset[str]]) -> bool:
    """Whether ``label`` is compatible with two labels known to be distinct."""
    partners = sorted(compatible[label])
    return any(frozenset((p, q)) in apart for i, p in enumerate(partners) for q in partners[i + 1:])


def refine(numbered: Numbered, recordings, sigma, config: RefinementConfig | None = None,
           trim: int = datasets.DEFAULT_TRIM) -> tuple[Identification, list[Decision]]:
    """The identification with correspondences settled by pose data (see the module docstring).

    ``sigma``: the pose sensor's noise ``[σy, σz, σθ, σδ]`` (from the recordings' metadata).
    """
    config = config or RefinementConfig()
    decisions: list[Decision] = []
    extra: list[tuple[str, str]] = []
    while True:
        ident = merge(numbered, extra)
        ev = _Evidence(ident, recordings, sigma, config, trim)
        decision = _sure_pairing(ev, ident) or _best_repeat(ev, ident, config)
        if decision is None:
            return ident, decisions
        decisions.append(decision)
        extra.append((decision.a, decision.b))


def _sure_pairing(ev: _Evidence, ident: Identification) -> Decision | None:
    """The first open pairing of the sequences that the pose data settle (:func:`_one_sure_pair`)."""
    for left, right in _open_pairings(ident):
        sure = _one_sure_pair(ev, left, right)
        if sure:
            a, b, evidence = sure
            return Decision(a, b, "pairing", **evidence)
    return None


def _best_repeat(ev: _Evidence, ident: Identification, config: RefinementConfig) -> Decision | None:
    """The most compatible pair of same-type labels, never present together, both fits determined
    and neither compatible with two labels known to be distinct; failing that (with
    ``config.one_sided``) the best one-sided repeat."""
    apart = ident.co_occurring()
    labels = sorted(ev.fits)
    compatible: dict[str, dict[str, tuple[float, dict]]] = {lab: {} for lab in labels}
    for i, a in enumerate(labels):
        for b in labels[i + 1:]:
            if label_type(a) != label_type(b) or frozenset((a, b)) in apart:
                continue
            if not {a, b} <= ev.reliable:  # an open merge needs both surfaces well determined
                continue
            ok, score, evidence = ev.test(a, b)
            if ok:
                compatible[a][b] = compatible[b][a] = (score, evidence)
    best = None
    for a in labels:
        for b, (score, evidence) in compatible[a].items():
            if (a < b and not _ambiguous(a, compatible, apart) and not _ambiguous(b, compatible, apart)
                    and (best is None or score < best[0])):
                best = (score, Decision(a, b, "repeat", **evidence))
    if best is None and config.one_sided:
        best = _one_sided_repeat(ev, apart)
    return None if best is None else best[1]


def why_apart(ident: Identification, recordings, sigma, pairs, config: RefinementConfig | None = None,
              trim: int = datasets.DEFAULT_TRIM, data: dict | None = None,
              fits: dict | None = None) -> dict[tuple[str, str], str]:
    """For each label pair ``(a, b)`` that :func:`refine` left apart, the evidence that kept it so.

    Meant for reports (e.g. the pairs that ground truth says are one constraint): it reruns
    the compatibility test of the module docstring on ``ident``'s data and says which of its
    conditions the pair missed, in the order :func:`refine` checks them. ``data`` and ``fits``:
    ``ident``'s data sets and fits, if already built (e.g. :class:`.partial_cspace.CSpaceLearning`'s).
    """
    config = config or RefinementConfig()
    ev = _Evidence(ident, recordings, sigma, config, trim, data, fits)
    apart = ident.co_occurring()
    pairing = {frozenset((x, y)) for left, right in _open_pairings(ident) for x in left for y in right}
    mm = 1e3
    out = {}
    for a, b in pairs:
        if frozenset((a, b)) in apart:
            out[(a, b)] = f"{a} and {b} are present together in one state"
            continue
        few = [lab for lab in (a, b) if lab not in ev.fits]
        if few:
            out[(a, b)] = "; ".join(f"{lab} has {len(ev.data[lab].X) if lab in ev.data else 0} samples "
                                    f"(a fit needs {config.min_samples})" for lab in few)
            continue
        spread = {lab: ev.fits[lab].spread for lab in (a, b)}
        if not {a, b} & ev.reliable:
            out[(a, b)] = (f"neither fit is determined: their samples spread {spread[a] * mm:.2f} and "
                           f"{spread[b] * mm:.2f} mm along the surface ({config.min_spread * mm:.1f} mm needed)")
            continue
        ok, _, e = ev.test(a, b)
        r, u = ev.roles(a, b)
        if not {a, b} <= ev.reliable:
            why = (f"only {r}'s fit is determined ({u}'s samples spread {spread[u] * mm:.2f} mm, "
                   f"{config.min_spread * mm:.1f} mm needed)")
        else:
            why = "both fits are determined"
        missed = []
        if e["normal_angle"] > config.normal_tol:
            missed.append(f"their normals differ by {e['normal_angle']:.3f} rad (at most {config.normal_tol})")
        if e["cross_rmse"] > config.cross_factor * e["noise"]:
            missed.append(f"{u}'s samples lie {e['cross_rmse'] * mm:.2f} mm RMS off {r}'s surface "
                          f"(at most {config.cross_factor:g} × the noise's {e['noise'] * mm:.2f} mm)")
        if e["bias"] > ev.bias_tolerance(u, e["noise"]):
            missed.append(f"with a mean offset of {e['bias'] * mm:.2f} mm")
        if not {a, b} <= ev.reliable and e["near"] < config.near_fraction:
            missed.append(f"only {e['near']:.0%} of {u}'s samples lie within {config.near_m * mm:.0f} mm of "
                          f"{r}'s data ({config.near_fraction:.0%} needed)")
        # an open pairing may rest on one determined fit; a repeat estimate needs both (unless one-sided)
        if not {a, b} <= ev.reliable and frozenset((a, b)) not in pairing and not config.one_sided:
            out[(a, b)] = "; ".join([why + ", and a merge needs both (one-sided merges are off)", *missed])
        elif ok:
            out[(a, b)] = why + ", compatible, but also compatible with a label known to be distinct: ambiguous"
        else:
            out[(a, b)] = why + "; " + ("; ".join(missed) if missed
                                        else "the pooled fit is worse than the separate ones")
    return out
