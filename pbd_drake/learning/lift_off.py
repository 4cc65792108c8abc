"""Which way to leave the contacts an event breaks (beyond the thesis).

A command ends at a demonstrated point where the process left its state. When the next state
holds fewer contacts, the demonstrator left those by easing off them (e.g. lifting the head's
vertex off an edge), which a path on the state's own C-surface cannot express: held at its
end, the arm stays in contact. :func:`lift_direction` gives, for such an event, the direction
off the contacts to be left, within the ones that stay, learned from the demonstrations; the
discrete event controller goes on that way past the command's end while the event has not
happened (``ExecutionConfig.overrun``, ``--lift-off``).

An event may also break some contacts and make others (the head's vertex rolling from one
learned edge onto the next: ``{hve-1, hve-2} → {hve-3}``). There no side of a broken
contact's surface says where to go; :func:`approach_direction` points from the command's end
toward where the demonstrations were first seen in the next state after this one, the
contacts both states hold kept closed. :func:`leave_direction` picks the one that applies.
"""

from __future__ import annotations

import numpy as np

from ..task.contacts import phi, phi_gradient
from .cspace import CSpaceModel
from .paths import Span
from .state_surface import StateSurface

#: Samples of the next state within this distance [m] of a contact's learned surface tell on
#: which side of it the contact is left (:func:`lift_direction`).
LIFT_SIDE_DISTANCE = 2e-3

#: Samples at the start of each following visit that say where the demonstrations went next
#: (:func:`approach_direction`; 83 ms at 120 Hz).
FOLLOWING_SAMPLES = 10


def lift_direction(model: CSpaceModel, state: int, outgoing: int | None, x, spans_by_state: dict[int, list[Span]]
                   ) -> np.ndarray:
    """Direction ``dp/ds`` (3,) at ``x`` off the contacts that leaving ``state`` for ``outgoing``
    breaks, within the contacts that stay; zeros when the event breaks none.

    Each broken constraint's normal is taken toward the side the demonstrations were on in
    ``outgoing`` (the sign of the median ``φ`` of its samples within
    :data:`LIFT_SIDE_DISTANCE` of the surface): learned, like every quantity of the command.
    The normals are summed in the C-space metric, the remaining constraints' normals taken out,
    and the result scaled to unit metric length.
    """
    if outgoing is None or outgoing not in model.states or state not in model.states:
        return np.zeros(3)
    kept, held = set(model.states[outgoing]), set(model.states[state])
    broken = sorted(held - kept)
    if not broken or not kept <= held:
        return np.zeros(3)
    surface = StateSurface(model, state)
    samples = [sp.X for sp in spans_by_state.get(outgoing, []) if len(sp.X) and not sp.instant]
    if not samples:
        return np.zeros(3)
    X = np.vstack(samples)
    x = np.asarray(x, dtype=float)
    d = np.zeros(4)
    for lab in broken:
        params = model.constraints[lab].params
        f = phi(params, X)
        near = np.abs(f) < LIFT_SIDE_DISTANCE
        side = np.sign(np.median(f[near] if near.any() else f))
        g = phi_gradient(params, x[None])[0] / surface.scale
        d += side * g / max(np.linalg.norm(g[:3]), 1e-12)
    d[3] = 0.0                                   # δ is not commanded
    return _unit_step(surface, _keeping_closed(model, sorted(kept), x, d, surface.scale))


def _keeping_closed(model: CSpaceModel, labels, x, d, scale) -> np.ndarray:
    """Metric direction ``d`` (4,) with the learned normals of ``labels`` at ``x`` taken out, so that
    those contacts stay closed (δ is not commanded)."""
    if not labels:
        return d
    J = np.vstack([phi_gradient(model.constraints[lab].params, np.atleast_2d(x))[0] for lab in labels]) / scale
    J[:, 3] = 0.0
    if not np.any(J):
        return d
    Q = np.linalg.qr(J.T)[0][:, :np.linalg.matrix_rank(J)]
    return d - Q @ (Q.T @ d)


def _unit_step(surface: StateSurface, d) -> np.ndarray:
    """``dp/ds`` (3,) of unit metric length along metric direction ``d``; zeros if ``d`` is."""
    n = np.linalg.norm(d)
    return surface.from_metric(d / n)[0][:3] if n > 1e-9 else np.zeros(3)


def approach_direction(model: CSpaceModel, state: int, outgoing: int | None, x,
                       spans_by_state: dict[int, list[Span]]) -> np.ndarray:
    """Direction ``dp/ds`` (3,) at ``x`` toward where the demonstrations were first seen in
    ``outgoing`` after ``state`` (the mean of the first :data:`FOLLOWING_SAMPLES` of each such
    visit), with the normals of the contacts both states hold taken out; unit metric length,
    zeros when no demonstration went from ``state`` to ``outgoing``."""
    if outgoing is None or outgoing not in model.states or state not in model.states:
        return np.zeros(3)
    following = [sp.X[:FOLLOWING_SAMPLES] for sp in spans_by_state.get(outgoing, [])
                 if sp.previous == state and len(sp.X) and not sp.instant]
    if not following:
        return np.zeros(3)
    surface = StateSurface(model, state)
    x = np.asarray(x, dtype=float)
    d = (np.vstack(following).mean(axis=0) - x) * surface.scale
    d[3] = 0.0                                   # δ is not commanded
    kept = sorted(set(model.states[state]) & set(model.states[outgoing]))
    return _unit_step(surface, _keeping_closed(model, kept, x, d, surface.scale))


def leave_direction(model: CSpaceModel, state: int, outgoing: int | None, x,
                    spans_by_state: dict[int, list[Span]]) -> np.ndarray:
    """The way past a command's end at ``x`` (3,): :func:`lift_direction` when the event only
    breaks contacts, :func:`approach_direction` when it breaks some and makes others, zeros
    when it breaks none (the command's end already lies on the next state's surface)."""
    if outgoing is None or outgoing not in model.states or state not in model.states:
        return np.zeros(3)
    held, kept = set(model.states[state]), set(model.states[outgoing])
    if not held - kept:
        return np.zeros(3)
    if kept <= held:
        return lift_direction(model, state, outgoing, x, spans_by_state)
    return approach_direction(model, state, outgoing, x, spans_by_state)
