"""The goal formation: its configuration solved from the named contacts, and its checks.

The geometry file names the goal by its contacts (``goal.contacts``, thesis §2.2: both
spindle ends in their rebates, touching the rebates' inside front edges). The goal
configuration solves ``φ_k(x) = 0`` for those contacts; it must be a zero-DOF formation
(as many independent constraints as the C-space has dimensions), touch nothing else, and
need a head compression strictly inside ``(0, δmax)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from ..errors import InputError
from .contacts import phi, phi_gradient, true_parameters
from .geometry import TaskGeometry
from .oracle import ContactOracle

#: How many times the contact tolerance every non-goal feature must stay clear at the goal.
CLEARANCE_FACTOR = 2.0


@dataclass(frozen=True)
class GoalFormation:
    """The solved goal.

    Attributes
    ----------
    x : ndarray, shape (4,), [m, m, rad, m]
    contacts : tuple of str
    dof : int
        ``n − rank(∂φ/∂x)``; 0 for a proper goal.
    """

    x: np.ndarray
    contacts: tuple[str, ...]
    dof: int


def _starts(g: TaskGeometry):
    if g.goal_guess is not None:
        yield g.goal_guess
    left = g.polygons["left_support"].vertices
    right = g.polygons["right_support"].vertices
    body_min = g.polygons["body"].vertices[:, 1].min()
    head_max = g.polygons["head"].vertices[:, 1].max()
    y0 = 0.5 * (np.median(left[:, 0]) + np.median(right[:, 0]))
    z_mid = 0.5 * (left[:, 1].min() + right[:, 1].max())
    for frac in (0.3, 0.1, 0.6, 0.9):
        delta = frac * g.max_compression
        z0 = z_mid - 0.5 * (body_min + head_max - delta)  # spindle centred in the gap
        for dz in (0.0, -0.01, 0.01):
            yield np.array([y0, z0 + dz, 0.0, delta])


def solve_goal(g: TaskGeometry, oracle: ContactOracle) -> GoalFormation:
    """Solve and check the goal formation. Raises :class:`InputError` naming the field."""
    src = g.source
    # the oracle has already checked that every goal label is a candidate pair (load.py names the index)
    params = [true_parameters(g, oracle.by_label[label]) for label in g.goal_contacts]
    if len(set(g.goal_contacts)) != len(g.goal_contacts):
        raise InputError("a contact is listed twice", source=src, field="goal.contacts")

    def residual(x):
        return np.array([phi(p, x)[0] for p in params])

    def jac(x):
        return np.vstack([phi_gradient(p, x)[0] for p in params])

    best = None
    for x0 in _starts(g):
        sol = least_squares(residual, x0, jac=jac, xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=200)
        if best is None or sol.cost < best.cost:
            best = sol
        if sol.cost < 1e-22:
            break
    x = best.x
    x[2] = (x[2] + np.pi) % (2 * np.pi) - np.pi
    if np.sqrt(2 * best.cost) > 1e-9:
        raise InputError(
            f"the goal formation {list(g.goal_contacts)} has no solution (closest miss "
            f"{np.sqrt(2 * best.cost) * 1e3:.3f} mm); the contacts cannot all hold at once",
            source=src, field="goal.contacts")
    delta = x[3]
    if delta <= g.contact_tolerance:
        raise InputError(
            f"the head cannot reach its rebate: the goal formation needs δ = {delta * 1e3:.2f} mm "
            "(a stretched head); lengthen the head or the body, or move the supports closer",
            source=src, field="spindle.head.vertices")
    if delta >= g.max_compression:
        raise InputError(
            f"the goal formation needs δ = {delta * 1e3:.2f} mm, beyond the head's travel "
            f"{g.max_compression * 1e3:.2f} mm", source=src, field="spindle.spring.max_compression")
    rank = int(np.linalg.matrix_rank(jac(x), tol=1e-6))
    dof = 4 - rank
    if dof != 0:
        raise InputError(f"the goal formation leaves {dof} DOF; it needs 4 independent contacts",
                         source=src, field="goal.contacts")
    depth = oracle.penetration(x)
    if depth > 0:
        raise InputError(f"at the goal configuration the spindle penetrates a support by {depth * 1e3:.2f} mm",
                         source=src, field="goal.contacts")
    seen = oracle.active_contacts(x, tolerance=CLEARANCE_FACTOR * g.contact_tolerance)
    extra = sorted(seen - set(g.goal_contacts))
    missing = sorted(set(g.goal_contacts) - seen)
    if extra or missing:
        raise InputError(
            "the goal formation is degenerate: within "
            f"{CLEARANCE_FACTOR:g}× the contact tolerance the oracle also sees {extra}"
            + (f" and misses {missing}" if missing else "")
            + " (tilt a rebate wall a few degrees so each contact is a single vertex on an edge)",
            source=src, field="goal.contacts")
    return GoalFormation(x=x, contacts=tuple(g.goal_contacts), dof=dof)
