"""A command of the skill timed for playing out (the discrete event controller's unit of
work): its points by arc length in the C-space metric, where the setpoint is at each moment,
and how a guarded command goes on past its end (:mod:`.discrete_event_controller`)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..task.metric import weights as metric_weights

#: The stretch [m] (C-space metric) at a command's end whose chord gives the way a guarded
#: command goes on past it (:attr:`TimedCommand.advance`).
ADVANCE_CHORD = 0.002


@dataclass(frozen=True)
class TimedCommand:
    """A command's points with their arc length [m] (C-space metric) for playing it out.

    When its event leaves contacts (``lift``, :attr:`..learning.position_commands.PositionCommand.lift`,
    non-zero), the setpoint goes on past the end for at most ``overrun`` metres along ``lift``,
    off the contacts to be left, ``F`` held: the end is where a demonstrator let go of them,
    and holding the pose there keeps the contact made (``overrun`` 0: held at the end). With
    ``lift_guard``, a lift still without its event once the setpoint has waited at the overrun
    for ``lift_wait`` (metres of travel at the command speed) goes on for at most ``lift_guard``
    further, ``slow`` times as fast: a support turned by a degree keeps a vertex within the
    contact tolerance of its edge after the demonstrated lift. Up to then the setpoint is the
    one without it.

    When its event only makes contacts (``guard`` > 0), the command is guarded: the last
    ``slow_zone`` metres before its end and the stretch past it are played ``slow`` times as
    fast, and past the end the setpoint goes on for at most ``guard`` metres along ``advance``,
    the direction of the command's last :data:`ADVANCE_CHORD` (the way the demonstrator was
    moving when the contact was made), until the contact is felt. The end is where the
    contact was made in the demonstrations' world; in a world a millimetre off, it is short of
    the contact, or past it (then the event comes early, and the next command is joined where
    the process is).
    """

    P: np.ndarray        # (N, 3) [y, z, θ]
    F: np.ndarray        # (N, 3)
    s: np.ndarray        # (N,) cumulative length
    lift: np.ndarray = field(default_factory=lambda: np.zeros(3))   # (3,) dp/ds past the end
    overrun: float = 0.0  # [m]
    advance: np.ndarray = field(default_factory=lambda: np.zeros(3))   # (3,) dp/ds past a guarded end
    guard: float = 0.0    # [m]
    slow: float = 1.0     # speed factor near and past a guarded end
    slow_zone: float = 0.0  # [m] before the end
    lift_guard: float = 0.0  # [m] past ``overrun``, at ``slow``
    lift_wait: float = 0.0   # [m] of travel at the command speed, at ``overrun`` before ``lift_guard``
    _PF: np.ndarray = field(init=False, repr=False, compare=False)   # (N, 6) [P F], for :meth:`at`

    def __post_init__(self):
        object.__setattr__(self, "_PF", np.hstack([np.asarray(self.P, dtype=float), np.asarray(self.F, dtype=float)]))

    @classmethod
    def of(cls, command, characteristic_length: float, overrun: float = 0.0, *, guard: float = 0.0,
           slow: float = 1.0, slow_zone: float = 0.0, normals=None, lift_guard: float = 0.0,
           lift_wait: float = 0.0) -> TimedCommand:
        """``command`` timed; ``overrun`` (and ``lift_guard`` after ``lift_wait``, at ``slow``)
        applies when it has a ``lift``, ``guard`` (with ``slow`` and ``slow_zone``) when it has
        none: the caller passes ``guard`` > 0 for a command whose event only makes contacts.
        With ``normals`` ``(k, 3)`` (``∇φ`` in ``(y, z, θ)`` of the contacts the event makes, at
        the command's end), ``advance`` is the last direction's part along them: toward those
        contacts' surfaces as the demonstrator went, without going on sideways (e.g. down onto a
        lip beside the wall the head is to meet)."""
        X = command.position.X
        steps = np.linalg.norm(np.diff(X, axis=0) * metric_weights(characteristic_length), axis=1)
        s = np.concatenate([[0.0], np.cumsum(steps)])
        lift = np.asarray(command.position.lift, dtype=float)
        lifts = bool(np.any(lift))
        advance = _chord(X[:, :3], s, characteristic_length) if guard > 0 and not lifts else np.zeros(3)
        if normals is not None and np.any(advance):
            advance = _along(advance, np.atleast_2d(normals), characteristic_length)
        guarded = bool(np.any(advance))
        lift_guard = float(lift_guard) if lifts and overrun > 0 else 0.0
        return cls(X[:, :3].copy(), command.force.F.copy(), s, lift.copy(), float(overrun) if lifts else 0.0,
                   advance, float(guard) if guarded else 0.0, float(slow) if guarded or lift_guard > 0 else 1.0,
                   float(slow_zone) if guarded else 0.0, lift_guard, float(lift_wait) if lift_guard > 0 else 0.0)

    @property
    def lifts(self) -> bool:
        """It goes on off the contacts its event leaves."""
        return self.overrun > 0

    @property
    def guarded(self) -> bool:
        """It goes on, slowly, past its end until the contact its event makes is felt."""
        return self.guard > 0

    @property
    def length(self) -> float:
        """Its arc length [m]."""
        return float(self.s[-1]) if len(self.s) else 0.0

    def arc(self, joined: float, travelled: float) -> float:
        """Arc length [m] reached ``travelled`` metres at the command speed after joining at
        ``joined``: slowed by ``slow`` from ``slow_zone`` before a guarded end on; past a lifting
        one's ``overrun``, held for ``lift_wait`` and then slowed by ``slow``."""
        s = joined + travelled
        if self.lift_guard > 0:
            start = max(joined, self.length + self.overrun)
            past = s - start - self.lift_wait
            return s if s <= start else start if past <= 0 else start + self.slow * past
        if not self.guarded:
            return s
        start = max(joined, self.length - self.slow_zone)
        return s if s <= start else start + self.slow * (s - start)

    def lag(self, setpoint, pose, characteristic_length: float) -> float:
        """How far [m] (C-space metric) ``setpoint`` is ahead of ``pose`` (both ``[y, z, θ]``) along
        :attr:`advance`, the way a guarded command goes on past its end."""
        w = metric_weights(characteristic_length)[:3]
        return float(((np.asarray(setpoint)[:3] - np.asarray(pose)[:3]) * w) @ (self.advance * w))

    def distances(self, p, characteristic_length: float) -> np.ndarray:
        """``(N,)`` metric distances [m] of the command's points from ``p = [y, z, θ]``."""
        w = metric_weights(characteristic_length)[:3]
        return np.linalg.norm((self.P - np.asarray(p)[:3]) * w, axis=1)

    def at(self, s: float) -> np.ndarray:
        """``[p, f]`` (6,) at arc length ``s`` (held at the start; past the end, held, lifted or
        guarded on)."""
        end = self.length
        if s > end and self.lifts:
            return np.concatenate([self.P[-1] + min(s - end, self.overrun + self.lift_guard) * self.lift, self.F[-1]])
        if s > end and self.guarded:
            return np.concatenate([self.P[-1] + min(s - end, self.guard) * self.advance, self.F[-1]])
        if len(self.s) == 1 or end <= 0:
            return np.concatenate([self.P[-1], self.F[-1]])
        s = float(np.clip(s, 0.0, end))
        # np.interp's arithmetic on all six columns at once (bit for bit the same as one call per column)
        j = int(np.searchsorted(self.s, s, side="right")) - 1
        if j >= len(self.s) - 1:
            return self._PF[-1].copy()
        if s == self.s[j]:
            return self._PF[j].copy()
        slope = (self._PF[j + 1] - self._PF[j]) / (self.s[j + 1] - self.s[j])
        return slope * (s - self.s[j]) + self._PF[j]


#: Least share of the last direction's metric length along the new contacts' normals for
#: :func:`_along` to keep that part alone (else the whole direction is kept).
ALONG_SHARE = 0.2


def _along(d: np.ndarray, normals: np.ndarray, characteristic_length: float) -> np.ndarray:
    """``d`` (3,) of unit metric length with only its part along the span of ``normals`` (k, 3)
    (``∇φ`` rows, in the C-space metric), rescaled to unit metric length; ``d`` itself when that
    part is under :data:`ALONG_SHARE` of it."""
    w = metric_weights(characteristic_length)[:3]
    N = normals / w                                    # ∇φ in metric coordinates (y, z, ρθ)
    if not np.any(N):
        return d
    Q = np.linalg.qr(N.T)[0][:, :np.linalg.matrix_rank(N)]
    m = Q @ (Q.T @ (d * w))
    n = np.linalg.norm(m)
    return m / w / n if n >= ALONG_SHARE else d


def _chord(P: np.ndarray, s: np.ndarray, characteristic_length: float) -> np.ndarray:
    """``dp/ds`` (3,) of unit metric length along the chord of ``P``'s last :data:`ADVANCE_CHORD`
    (zeros for a command too short to have one)."""
    if len(s) < 2 or s[-1] <= 0:
        return np.zeros(3)
    k = int(np.searchsorted(s, s[-1] - ADVANCE_CHORD, side="right")) - 1
    d = P[-1] - P[max(k, 0)]
    n = np.linalg.norm(d * metric_weights(characteristic_length)[:3])
    return d / n if n > 1e-9 else np.zeros(3)
