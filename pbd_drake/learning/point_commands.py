"""Commands in states whose C-surface is a single point (beyond the thesis).

With as many independent contacts as the configuration has freedoms (e.g. the spindle wedged
with its body on both supports' edges and its head on a vertex and an edge), the learned
C-surface ``c_γ`` is one configuration: there is no path to plan on it (§4.3.1, requirement 3),
and the thesis lists such states without a command. A demonstrator nevertheless passed through
them, and an event path through one needs something to play out there. The command is that
point held and left the way the demonstrations left it:

- ``P``: the state's point, the mean of every demonstrated sample in the state projected onto
  ``c_γ`` (the projection must land within :data:`.position_commands.PROJECTION_TOLERANCE`
  of the samples, or the state's surfaces do not meet where it was demonstrated);
- ``F``: the mean cleaned demonstrated wrench (:func:`.force_commands.clean_segment_force`)
  of the visits that left for ``outgoing`` (of every visit if none did);
- ``lift``: when the event only breaks contacts, :func:`.lift_off.lift_direction`; otherwise
  (it breaks some and makes others) the way from the point to where the demonstrations were
  first seen in ``outgoing`` after this state, with the normals of the contacts both states
  hold taken out so that those stay closed.

The discrete event controller plays a one-point command as it plays any command's end: it
holds the point, and with ``--lift-off`` goes on along ``lift`` until the event happens.
Any pair ``(incoming, outgoing)`` with a demonstrated way in and a demonstrated way out can be
commanded, since the point is the same whichever way the state was entered.
"""

from __future__ import annotations

import numpy as np

from .cspace import CSpaceModel
from .force_commands import ForceCommand, ForceParameters, clean_segment_force
from .lift_off import lift_direction
from .paths import Span
from .position_commands import PROJECTION_TOLERANCE, CommandError, PositionCommand
from .state_surface import StateSurface

#: Samples at the start of each following visit that say where the demonstrations went next.
FOLLOWING_SAMPLES = 10


def state_point(model: CSpaceModel, state: int, visits: list[Span]) -> np.ndarray:
    """The point ``(4,)`` [m, m, rad, m] of ``state``'s C-surface where ``visits`` were demonstrated."""
    X = np.vstack([sp.X for sp in visits if len(sp.X)])
    surface = StateSurface(model, state)
    x = surface.project(X.mean(axis=0))[0]
    gap = float(np.min(np.linalg.norm(surface.metric(X) - surface.metric(x)[0], axis=1)))
    if not np.all(np.isfinite(x)) or gap > PROJECTION_TOLERANCE:
        raise CommandError(f"state {state}: its learned C-surfaces meet {gap * 1e3:.1f} mm from where it was "
                           "demonstrated (or not at all)")
    return x


def approach_direction(model: CSpaceModel, state: int, outgoing: int, x, following: list[Span]) -> np.ndarray:
    """Unit metric direction ``(3,)`` from ``x`` toward the first samples of ``following`` (the
    visits of ``outgoing`` entered from ``state``), the contacts both states hold kept closed."""
    if not following:
        return np.zeros(3)
    surface = StateSurface(model, state)
    target = np.vstack([sp.X[:FOLLOWING_SAMPLES] for sp in following]).mean(axis=0)
    d = (target - x) * surface.scale
    d[3] = 0.0                                   # δ is not commanded
    kept = sorted(set(model.states[state]) & set(model.states.get(outgoing, ())))
    if kept:
        J = np.vstack([model.gradient(state, x)[model.states[state].index(lab)] for lab in kept]) / surface.scale
        J[:, 3] = 0.0
        if np.any(J):
            Q = np.linalg.qr(J.T)[0][:, :np.linalg.matrix_rank(J)]
            d = d - Q @ (Q.T @ d)
    n = np.linalg.norm(d)
    return surface.from_metric(d / n)[0][:3] if n > 1e-9 else np.zeros(3)


def plan_point_command(model: CSpaceModel, state: int, incoming: int | None, outgoing: int,
                       spans_by_state: dict[int, list[Span]], params: ForceParameters
                       ) -> tuple[PositionCommand, ForceCommand]:
    """``P(t)`` (one point) and ``F(t)`` for a pass through point state ``state`` (module docstring)."""
    visits = [sp for sp in spans_by_state.get(state, []) if len(sp.X)]
    if not any(sp.previous == incoming for sp in visits) or not any(sp.next == outgoing for sp in visits):
        raise CommandError(f"state {state}: no demonstration enters it from {incoming} or none leaves for {outgoing}")
    x = state_point(model, state, visits)
    leaving = [sp for sp in visits if sp.next == outgoing]
    F = np.mean(np.vstack([clean_segment_force(model, state, sp.X, sp.W, params)[1] for sp in leaving]), axis=0)
    lift = lift_direction(model, state, outgoing, x, spans_by_state)
    if not np.any(lift):
        following = [sp for sp in spans_by_state.get(outgoing, []) if sp.previous == state and len(sp.X)
                     and not sp.instant]
        lift = approach_direction(model, state, outgoing, x, following)
    demonstrated = any(sp.previous == incoming and sp.next == outgoing for sp in visits)
    position = PositionCommand(
        state=state, incoming=incoming, outgoing=outgoing, demonstrated=demonstrated, X=x[None].copy(),
        origin=np.full((1, 2), -1, dtype=int), via=x[None].copy(), length=0.0,
        demonstrated_length=0.0 if demonstrated else None,
        sources=sorted({sp.demo for sp in visits if sp.previous == incoming or sp.next == outgoing}), lift=lift)
    force = ForceCommand(F[None].copy(), np.array(["a"]), np.full((1, 3), np.nan), np.full((1, 3), np.nan))
    return position, force
