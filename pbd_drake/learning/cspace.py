"""The learned partial configuration space (thesis §3.2, eq. 3.1) that Chapter 4 uses.

Per demonstrated state: its constraint labels; per constraint: its type and fitted
C-surface parameters. A state's C-surface is the intersection of its constraints' primitive
C-surfaces, ``φ_k(x) = 0`` for every ``k`` in the state. :meth:`CSpaceModel.project` finds
the nearest configuration on it in the C-space metric (§4.3.3).

Files are JSON with ``format = "pbd_drake.cspace"`` and a ``schema_version``.
"""

from __future__ import annotations

import math
import re
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..inputs import Fields, finite_float, integer
from ..jsonfile import check_format, read_json, write_json
from ..task.contact_type import ContactType
from ..task.contacts import CSurfaceParams, _gradient_ev, _gradient_ve, phi, phi_gradient
from ..task.metric import weights

FORMAT = "pbd_drake.cspace"
#: Singular value (of unit gradients in the metric's units) below which constraints count as
#: dependent in :meth:`CSpaceModel.dof`: normals within about 3° of a combination of the others.
RANK_TOLERANCE = 0.05
SCHEMA_VERSION = 1


@dataclass(frozen=True)
class LearnedConstraint:
    """One primitive C-surface learned from the demonstrations.

    Attributes
    ----------
    label : str
        ``hve-2`` and the like.
    params : CSurfaceParams
    rmse : float [m]
    samples : int
    conditioning : float
        How well the data separate vertex from offset (see :class:`.regression.Fit`).
    states : list of int
        The states whose samples made the data set.
    """

    label: str
    params: CSurfaceParams
    rmse: float
    samples: int
    conditioning: float
    states: list[int] = field(default_factory=list)


@dataclass
class CSpaceModel:
    """States and their constraints, with C-surface equations.

    Attributes
    ----------
    constraints : dict of str → LearnedConstraint
    states : dict of int → list of str
        Each demonstrated state's constraint labels (``Ω̂_i``).
    free_state, goal_state : int
    characteristic_length : float [m]
        ``ρ`` weighting ``θ`` in the C-space metric of :meth:`project`.
    """

    constraints: dict[str, LearnedConstraint]
    states: dict[int, list[str]]
    free_state: int = 2
    goal_state: int = 1
    characteristic_length: float = 0.09

    # ----- equations ------------------------------------------------------------------
    def phi(self, state: int, X) -> np.ndarray:
        """``φ_k`` of the state's constraints at ``X`` ``(N, 4)`` → ``(N, k)`` [m]."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        labels = self.states[state]
        if not labels:
            return np.zeros((len(X), 0))
        return np.column_stack([phi(self.constraints[lab].params, X) for lab in labels])

    def gradient(self, state: int, x) -> np.ndarray:
        """``∇φ_k`` at one configuration ``x``, shape ``(k, 4)``: :func:`..task.contacts.phi_gradient`'s
        formulas on the floats of one configuration (the controllers call this at every update,
        where numpy's per-call overhead on arrays of one row is most of the cost)."""
        surfaces = self._state_surfaces(state)
        if not surfaces:
            return np.zeros((0, 4))
        X = np.atleast_2d(np.asarray(x, dtype=float))
        y, z, dl = float(X[0, 0]), float(X[0, 1]), float(X[0, 3])
        ct, st = float(np.cos(X[:, 2])[0]), float(np.sin(X[:, 2])[0])
        rows = []
        for ve, head, c, d, e, f in surfaces:
            g = (_gradient_ve(ct, st, d + (-dl if head else 0.0), c, e, f) if ve
                 else _gradient_ev(y, z, ct, st, c, d, e, f))
            rows.append((g[0], g[1], g[2], g[3] if head else 0.0))
        return np.array(rows)

    def _state_surfaces(self, state: int) -> list:
        """``[(ve, head, c, d, e, f)]`` of the state's constraints, in its labels' order; kept while
        its labels and their parameters stay the same objects."""
        labels = self.states[state]
        cache = self.__dict__.setdefault("_surfaces_cache", {})
        entry = cache.get(state)
        if (entry is None or entry[0] != labels
                or any(p is not self.constraints[lab].params for p, lab in zip(entry[1], labels, strict=True))):
            params = [self.constraints[lab].params for lab in labels]
            types = [ContactType.parse(p.type, any_suffix=True) for p in params]
            entry = cache[state] = (list(labels), params,
                                    [(t.kind == "ve", t.head, float(p.c), float(p.d), float(p.e), float(p.f))
                                     for t, p in zip(types, params, strict=True)])
        return entry[2]

    def dof(self, state: int, X=None) -> int:
        """The state's degrees of freedom: ``n − rank`` of its constraints' gradients, in ``[0, n]``.

        ``dof = n − |Ω|`` (THESIS-NOTES) when the state's constraints are independent, as they are
        in every state of the thesis's examples. A state can hold more labels than independent
        constraints: refinement may leave one contact with two labels, and a flush edge (two
        vertices on one edge) adds two labels whose normals differ only through the lever arm.
        So the DOF counts independent normals: the numerical rank of the gradients at the
        state's demonstrated configurations ``X`` ``(N, 4)`` (their median pose), each row
        taken in the metric's units (``∂/∂(ρθ)``) and scaled to unit length; a singular value
        below :data:`RANK_TOLERANCE` counts as dependent. Without ``X`` the labels are counted,
        capped at ``n``.
        """
        n = 4
        labels = self.states[state]
        if not labels:
            return n
        if X is None or len(np.atleast_2d(X)) == 0:
            return max(0, n - len(labels))
        x = np.median(np.atleast_2d(np.asarray(X, dtype=float)), axis=0)
        J = self.gradient(state, x) * (1.0 / weights(self.characteristic_length))
        J = J / np.maximum(np.linalg.norm(J, axis=1, keepdims=True), 1e-300)
        s = np.linalg.svd(J, compute_uv=False)
        return n - int(np.sum(s > RANK_TOLERANCE))

    def gradients(self, state: int, X) -> np.ndarray:
        """``∇φ_k`` at many configurations ``X`` ``(N, 4)``, shape ``(N, k, 4)``."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        labels = self.states[state]
        if not labels:
            return np.zeros((len(X), 0, 4))
        return np.stack([phi_gradient(self.constraints[lab].params, X) for lab in labels], axis=1)

    def project(self, state: int, x, tol: float = 1e-10, max_iter: int = 50) -> np.ndarray:
        """Nearest configuration to ``x`` on the state's C-surface (metric ``W = diag(1, 1, ρ², 1)``).

        Sequential linearisation of ``min (x' − x)ᵀ W (x' − x)`` s.t. ``φ(x') = 0``: at each
        iterate ``x_k``, ``x_{k+1} = x − W⁻¹ Jᵀ (J W⁻¹ Jᵀ)⁻¹ (φ(x_k) + J (x − x_k))``, which at
        convergence satisfies ``W (x' − x) ∈ range(Jᵀ)``, the optimality condition.
        """
        return self.project_many(state, np.atleast_2d(x), tol, max_iter)[0]

    def project_many(self, state: int, X, tol: float = 1e-10, max_iter: int = 50) -> np.ndarray:
        """:meth:`project` of every row of ``X`` ``(N, 4)`` at once → ``(N, 4)``."""
        X0 = np.atleast_2d(np.asarray(X, dtype=float))
        if not self.states[state] or len(X0) == 0:
            return X0.copy()
        Winv = 1.0 / weights(self.characteristic_length ** 2)     # W = diag(1, 1, ρ², 1)
        Xk = X0.copy()
        active = np.ones(len(X0), dtype=bool)
        for _ in range(max_iter):
            idx = np.flatnonzero(active)
            if len(idx) == 0:
                break
            xk, x0 = Xk[idx], X0[idx]
            f = self.phi(state, xk)                       # (n, k)
            J = self.gradients(state, xk)                 # (n, k, 4)
            JW = J * Winv                                 # (n, k, 4)
            A = JW @ np.swapaxes(J, 1, 2)                 # (n, k, k)
            rhs = f + np.einsum("nkj,nj->nk", J, x0 - xk)
            lam = _solve_gram(A, rhs)
            x_next = x0 - np.einsum("nkj,nk->nj", JW, lam)
            done = (np.max(np.abs(x_next - xk), axis=1) < tol) & (np.max(np.abs(f), axis=1) < tol)
            Xk[idx] = x_next
            active[idx[done]] = False
        return Xk

    # ----- files ----------------------------------------------------------------------
    def to_dict(self) -> dict:
        return {
            "format": FORMAT, "schema_version": SCHEMA_VERSION,
            "free_state": self.free_state, "goal_state": self.goal_state,
            "characteristic_length": self.characteristic_length,
            "states": {str(k): v for k, v in sorted(self.states.items())},
            "constraints": [{**{k: v for k, v in asdict(c).items() if k != "params"},
                             "type": c.params.type, "params": c.params.as_dict()}
                            for c in self.constraints.values()],
        }

    def save(self, path: str | Path) -> Path:
        return write_json(path, self.to_dict(), indent=1)

    @classmethod
    def from_dict(cls, d: dict, source="(model)", prefix: str = "") -> "CSpaceModel":
        """Inverse of :meth:`to_dict`, every field checked: an :class:`InputError` names ``source``
        and the dotted field, under ``prefix`` (``"cspace."`` inside a skill file)."""
        fail = Fields(source, prefix).fail

        check_format(d, FORMAT, SCHEMA_VERSION, source, prefix)
        for key in ("constraints", "states", "free_state", "goal_state", "characteristic_length"):
            if key not in d:
                fail("missing", key)
        if not isinstance(d["constraints"], list):
            fail(f"expected a list, got {type(d['constraints']).__name__}", "constraints")
        constraints = {}
        for i, c in enumerate(d["constraints"]):
            at = f"constraints[{i}]"
            try:
                label, constraint = _constraint(c, source, prefix + at)
            except InputError:
                raise
            except (KeyError, TypeError, ValueError, AttributeError) as exc:
                fail(f"malformed constraint ({type(exc).__name__}: {exc})", at)
            if label in constraints:
                fail(f"constraint {label!r} is given twice", at + ".label")
            constraints[label] = constraint
        if not isinstance(d["states"], dict):
            fail(f"expected an object, got {type(d['states']).__name__}", "states")
        states = {}
        for key, labels in d["states"].items():
            s = state_id(key, source=source, field=f"{prefix}states.{key}", key=True)
            if s in states:
                fail(f"state {s} is given twice", f"states.{key}")
            if not isinstance(labels, list) or not all(isinstance(lab, str) for lab in labels):
                fail("expected a list of constraint labels", f"states.{key}")
            unknown = [lab for lab in labels if lab not in constraints]
            if unknown:
                fail(f"state {s} names unknown constraint {unknown[0]!r}", f"states.{key}")
            if len(set(labels)) != len(labels):
                fail(f"state {s} names a constraint twice", f"states.{key}")
            states[s] = list(labels)
        free, goal = (state_id(d[k], source=source, field=prefix + k) for k in ("free_state", "goal_state"))
        if free not in states:
            fail(f"the free state {free} is not one of the model's states", "free_state")
        rho = finite_float(d["characteristic_length"], source=source, field=prefix + "characteristic_length",
                           lo=0.0, lo_open=True)
        return cls(constraints, states, free, goal, rho)

    @classmethod
    def load(cls, path: str | Path) -> "CSpaceModel":
        return cls.from_dict(read_json(path), source=Path(path))


#: How far ``|(e, f)|`` of a saved C-surface may be from 1 (the fit normalises it exactly).
UNIT_NORMAL_TOLERANCE = 1e-6

#: Range of a state id (the recordings hold them as int64).
STATE_ID_RANGE = {"lo": -(2 ** 63), "hi": 2 ** 63 - 1}


def state_id(value, *, source=None, field=None, key: bool = False) -> int:
    """A state id read from a file: an integer of :data:`STATE_ID_RANGE`, or an InputError.

    With ``key``, ``value`` is a JSON object's key: a string of decimal digits.
    """
    if key:
        if not (isinstance(value, str) and re.fullmatch(r"-?[0-9]{1,19}", value)):
            raise InputError(f"expected a state id (an integer), got {value!r}", source=source, field=field)
        value = int(value)
    return integer(value, source=source, field=field, **STATE_ID_RANGE)


def _constraint(c: dict, source, at: str) -> tuple[str, LearnedConstraint]:
    """``(label, constraint)`` of one saved constraint (``at``: its dotted field)."""
    def fail(message, field):
        raise InputError(message, source=source, field=f"{at}.{field}")

    if not isinstance(c, dict):
        raise InputError(f"expected an object, got {type(c).__name__}", source=source, field=at)
    label, ctype, p = c["label"], c["type"], c["params"]
    if not isinstance(label, str):
        fail(f"expected a string, got {type(label).__name__}", "label")
    if not ContactType.known(ctype, any_suffix=True):
        thesis = ", ".join(t.value for t in ContactType.thesis())
        fail(f"unknown constraint type {ctype!r} (expected {thesis}, optionally with a _suffix)", "type")
    if label.rsplit("-", 1)[0] != ctype:
        fail(f"a {ctype} constraint's label must be {ctype}-N, got {label!r}", "label")
    if not isinstance(p, dict):
        fail(f"expected an object, got {type(p).__name__}", "params")
    b, cv, dv, e, f = (finite_float(p[k], source=source, field=f"{at}.params.{k}") for k in "bcdef")
    if abs(math.hypot(e, f) - 1.0) > UNIT_NORMAL_TOLERANCE:
        fail(f"(e, f) must be a unit normal, got |(e, f)| = {math.hypot(e, f):.6g}", "params")
    seen = c.get("states", [])
    if not isinstance(seen, list):
        fail(f"expected a list, got {type(seen).__name__}", "states")
    return label, LearnedConstraint(
        label, CSurfaceParams(ctype, b, cv, dv, e, f),
        finite_float(c["rmse"], source=source, field=f"{at}.rmse", lo=0.0),
        integer(c["samples"], source=source, field=f"{at}.samples", lo=0),
        finite_float(c["conditioning"], source=source, field=f"{at}.conditioning", lo=0.0),
        [state_id(s, source=source, field=f"{at}.states[{j}]") for j, s in enumerate(seen)])


#: Below this Hadamard ratio ``det A / Π A_ii`` (1 for a diagonal Gram matrix, 0 for a singular
#: one) :func:`_solve_gram` takes the pseudo-inverse: the constraints are near dependent there.
WELL_CONDITIONED_RATIO = 1e-8


def _solve_gram(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``A⁺ b`` for a batch of small symmetric positive semi-definite matrices ``A`` ``(n, k, k)``
    and right-hand sides ``b`` ``(n, k)``: an LU solve where ``A`` is well conditioned (twenty
    times faster than numpy's batched SVD, and the same to rounding), the pseudo-inverse where
    its Hadamard ratio is below :data:`WELL_CONDITIONED_RATIO` (dependent constraints)."""
    diag = np.einsum("nii->ni", A).prod(axis=1)
    det = np.linalg.det(A)
    good = (diag > 0) & (det > WELL_CONDITIONED_RATIO * diag)
    out = np.empty_like(b)
    if good.any():
        out[good] = np.linalg.solve(A[good], b[good][..., None])[..., 0]
    if not good.all():
        out[~good] = np.einsum("nkl,nl->nk", np.linalg.pinv(A[~good]), b[~good])
    return out
