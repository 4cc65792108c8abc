"""A scripted person at the keys of a live session: key presses in place of a person.

:class:`KeyScript` plays a Table 5.1 strategy (:func:`.strategies.phase_plan`) on a
:class:`.live.LiveSession` the way a person at the keyboard would: it watches the scene (the
spindle's configuration, as the page shows it), and presses the keys of :data:`.teleop.KEYS`
(coarse steps while far from the next sub-goal, fine ones near it) and the session's buttons,
each delivered through Meshcat's own websocket message interface
(``Meshcat._InjectWebsocketMessage``), exactly as a browser sends a click. It keeps its own
count of where its presses have put the aim; it never reads the operator's state.

Used by the tests and the live benchmark; a person needs none of it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .features import TaskFeatures
from ..task.oracle import GOAL_STATE
from .live import FINISH, START, LiveSession
from .strategies import phase_plan
from .teleop import KEYS


def press(meshcat, label: str) -> None:
    """One click of the control ``label``, as a browser sends it."""
    import msgpack

    meshcat._InjectWebsocketMessage(msgpack.packb({"type": "button", "name": label}))


@dataclass
class _Aim:
    x: np.ndarray  # [y, z, θ, p]
    hold_s: float
    gain: float


class KeyScript:
    """Key presses that perform ``head`` + ``body`` (Table 5.1) on a live session.

    Call it as the session's ``on_step``. It presses Start recording first, then steers
    through each phase's sub-goals (at most one press per coordinate per step, as a held key
    repeats), waits each sub-goal's duration once there, and lets go where the strategy does.
    A phase that did not work (its check fails; for the seating, the spindle is not in the
    goal) is backed out of and tried again, pushing further, up to ``max_tries`` times, as the
    simulated person does. It presses Finish after the last phase (``done`` turns true).
    """

    def __init__(self, session: LiveSession, head: str = "direct-head", body: str = "direct-body", seed: int = 0,
                 max_tries: int = 4):
        self.session = session
        self.features = TaskFeatures.from_geometry(session.task.geometry)
        self.rng = np.random.default_rng(seed)
        self.phases = [gen for _, gen in phase_plan(head, body)]
        cfg = session.config.teleop
        self.step = np.asarray(cfg.step, float)
        self.fine_step = np.asarray(cfg.fine_step, float)
        self.k = float(session.config.rig.hand.stiffness[0])
        self.aim = np.r_[session.x0[:3], 0.0]
        self.fine = False
        self.holding = True
        self.queue: list[_Aim] = []
        self.phase = -1
        self.attempt = 0
        self.max_tries = max_tries
        self._current = None
        self._retry: int | None = None
        self.waiting_until: float | None = None
        self.started = False
        self.done = False
        self._keys = {(k.axis, k.sign): k.label for k in KEYS if k.axis is not None}
        self._toggle = {k.action: k.label for k in KEYS if k.action}

    def _queue_phase(self, attempt: int) -> None:
        x_now = self.session.true_configuration()
        self._current = self.phases[self.phase](self.features, self.rng, x_now, attempt)
        self.attempt = attempt
        self._queue(self._current.waypoints)

    def _queue(self, waypoints) -> None:
        for wp in waypoints:
            x = np.asarray(wp.x, float)
            p = self.features.spring_force(x[3]) if wp.push else 0.0
            self.queue.append(_Aim(np.r_[x[:3], p], wp.duration, wp.gain))

    def _worked(self) -> bool:
        ph = self._current
        if ph.done is not None:
            return bool(ph.done(self.session.true_configuration()))
        return self.session.pm_state() == GOAL_STATE if self.phase == len(self.phases) - 1 else True

    def _next_phase(self) -> bool:
        """Queue the next sub-goals: a retry of the phase that did not work (after backing out of
        it, from where that left the spindle), or the next phase."""
        if self._retry is not None:
            self._queue_phase(self._retry)
            self._retry = None
            return True
        if self._current is not None and not self._worked() and self.attempt + 1 < self.max_tries:
            self._retry = self.attempt + 1
            if self._current.retreat:
                self._queue(self._current.retreat)
                return True
            return self._next_phase()
        self.phase += 1
        if self.phase >= len(self.phases):
            return False
        self._queue_phase(0)
        return True

    def __call__(self, session: LiveSession) -> None:
        meshcat = session.meshcat
        t = session.context.get_time()
        if not self.started:
            press(meshcat, START)
            self.started = True
            return
        if self.done:
            return
        if not self.queue and not self._next_phase():
            press(meshcat, FINISH)
            self.done = True
            return
        goal = self.queue[0]
        if (goal.gain > 0) != self.holding:
            press(meshcat, self._toggle["grip"])
            self.holding = not self.holding
        diff = goal.x - self.aim
        want_fine = bool(np.all(np.abs(diff) < self.step))
        if want_fine != self.fine:
            press(meshcat, self._toggle["fine"])
            self.fine = want_fine
        step = self.fine_step if self.fine else self.step
        moved = False
        for axis in range(4):
            if abs(diff[axis]) > 0.5 * step[axis]:
                sign = 1.0 if diff[axis] > 0 else -1.0
                press(meshcat, self._keys[(axis, sign)])
                self.aim[axis] += sign * step[axis]
                moved = True
        if moved:
            self.waiting_until = None
            return
        if self.waiting_until is None:
            self.waiting_until = t + goal.hold_s
        elif t >= self.waiting_until:
            self.queue.pop(0)
            self.waiting_until = None
