"""``CommandSearch``: a guarded command tried again across its way when its guard met nothing.

Beyond the thesis (``ControllerConfig.search_tries``). A guarded command goes on past its end
along its way until the contact its event makes is felt (:class:`.timed_command.TimedCommand`).
When the guard is played out with the spindle following the setpoint, nothing was met: the
support is further off, or elsewhere, than the demonstrations' world had it (e.g. the body's
end coming down on the right support's lip, a millimetre and a half lower than demonstrated,
instead of beside its wall). As a person feeling for a hole does, the controller tries again,
``search_back`` before the end, moved across the way by ``search_step`` times 1, −1, 2, −2, ….
With ``search_stopped`` it does so too when the spindle is stopped short of the setpoint and the
event still does not come: something else met stops it (the head's side wedged on the left
lip's corner above the rebate bottom it was to reach).
The offset that finds the contact stands for the part of that support's displacement the online
registration has not yet estimated: it moves the later commands as well, less whatever the
registration estimates of that support's translation along it from the try on.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..task.metric import weights
from .controller_config import ControllerConfig
from .controller_state import Progress
from .timed_command import TimedCommand


def search_direction(advance) -> np.ndarray:
    """The unit ``(y, z)`` direction (2,) across a guarded command's way ``advance`` (3: ``dp/ds``),
    turned a quarter to the left of its ``(y, z)`` part; ``(0, 1)`` when it has none."""
    d = np.asarray(advance, dtype=float)[:2]
    n = float(np.linalg.norm(d))
    return np.array([-d[1], d[0]]) / n if n > 1e-12 else np.array([0.0, 1.0])


class CommandSearch:
    """The search of one controller: its ``config`` (``search_*``) and ``ρ`` [m] of the C-space metric."""

    def __init__(self, config: ControllerConfig, characteristic_length: float):
        self.config, self._rho = config, float(characteristic_length)

    def step(self, p: Progress, timed: TimedCommand | None, t: float, arc, stopped, where) -> Progress:
        """``p`` after one update of the command ``timed`` at time ``t`` [s], its setpoint at arc length
        ``arc()`` [m]: for a guarded command, a new try once the guard has been played out for
        ``search_hold_s`` with ``stopped()`` false (the spindle follows) or, with ``search_stopped``,
        whatever ``stopped()`` says, at most ``search_tries`` times.

        ``where()``, asked only for a new try, gives ``(pose, shift, support, registered)``: the
        measured ``[y, z, θ]`` (3), the command's registered move (3), the support (0 left, 1 right)
        of the contacts the event makes and its registered translation now (2) [m, m, rad]."""
        c = self.config
        if (timed is None or not timed.guarded or arc() < timed.length + timed.guard - 1e-12
                or (not c.search_stopped and stopped())):
            return replace(p, spent_since=None) if p.spent_since is not None else p   # playing, or met
        since = p.spent_since if p.spent_since is not None else t
        if t - since < c.search_hold_s - 1e-12 or p.searches >= c.search_tries:
            return replace(p, spent_since=since)
        k = p.searches
        pose, shift, support, registered = where()
        offset = c.search_step * (k // 2 + 1) * (1.0 if k % 2 == 0 else -1.0) * search_direction(timed.advance)
        joined = max(0.0, timed.length - c.search_back)
        pose = np.asarray(pose, dtype=float)
        target = timed.at(joined)[:3] + np.asarray(shift, dtype=float) + np.array([offset[0], offset[1], 0.0])
        w = weights(self._rho)[:3]
        return replace(p, searches=k + 1, offset=(float(offset[0]), float(offset[1])), spent_since=None, since=t,
                       joined=joined, entry=tuple(float(v) for v in pose),
                       approach=float(np.linalg.norm((target - pose) * w)), offset_support=int(support),
                       offset_base=tuple(float(v) for v in registered))

    @staticmethod
    def offset(p: Progress, registered) -> np.ndarray:
        """``[Δy, Δz, 0, 0, 0, 0]`` [m]: the found offset less what the registration has estimated of
        its support's translation along it since the try began (``registered`` (2): now)."""
        out = np.zeros(6)
        offset = np.asarray(p.offset, dtype=float)
        size = float(np.linalg.norm(offset))
        if size <= 0.0:
            return out
        u = offset / size
        since = float((np.asarray(registered, dtype=float) - np.asarray(p.offset_base)) @ u)
        out[:2] = max(0.0, size - max(0.0, since)) * u
        return out
