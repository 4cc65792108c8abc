"""Commands in states whose C-surface is a single point (beyond the thesis).

With as many independent contacts as the configuration has freedoms (e.g. the spindle wedged
with its body on both supports' edges and its head on a vertex and an edge), the learned
C-surface ``c_γ`` is one configuration: there is no path to plan on it (§4.3.1, requirement 3),
and the thesis lists such states without a command. A demonstrator nevertheless passed through
them, and an event path through one needs something to play out there. The command is that
point held and left the way the demonstrations left it:

- ``P``: the state's point, the mean of every demonstrated sample in the state projected onto
  ``c_γ`` (the projection must land within :data:`.likely_free.PROJECTION_TOLERANCE`
  of the samples, or the state's surfaces do not meet where it was demonstrated);
- ``F``: the mean cleaned demonstrated wrench (:func:`.force_commands.clean_segment_force`)
  of the visits that left for ``outgoing``;
- ``lift``: :func:`.lift_off.leave_direction`: off the contacts the event breaks, or, when it
  also makes others, toward where the demonstrations were first seen in ``outgoing`` after
  this state, the contacts both states hold kept closed.

The discrete event controller plays a one-point command as it plays any command's end: it
holds the point, and with ``--lift-off`` goes on along ``lift`` until the event happens.
Any pair ``(incoming, outgoing)`` with a demonstrated way in and a demonstrated way out can be
commanded, since the point is the same whichever way the state was entered.
"""

from __future__ import annotations

import numpy as np

from .cspace import CSpaceModel
from .force_commands import ForceCommand, ForceParameters, clean_segment_force
from .lift_off import leave_direction
from .likely_free import PROJECTION_TOLERANCE
from .paths import Span
from .position_commands import CommandError, PositionCommand
from .state_surface import StateSurface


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
    lift = leave_direction(model, state, outgoing, x, spans_by_state)
    demonstrated = any(sp.previous == incoming and sp.next == outgoing for sp in visits)
    position = PositionCommand(
        state=state, incoming=incoming, outgoing=outgoing, demonstrated=demonstrated, X=x[None].copy(),
        origin=np.full((1, 2), -1, dtype=int), via=x[None].copy(), length=0.0,
        demonstrated_length=0.0 if demonstrated else None,
        sources=sorted({sp.demo for sp in visits if sp.previous == incoming or sp.next == outgoing}), lift=lift)
    force = ForceCommand(F[None].copy(), np.array(["a"]), np.full((1, 3), np.nan), np.full((1, 3), np.nan))
    return position, force
