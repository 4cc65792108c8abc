"""The discrete event controller's state: its :class:`Mode`, its :class:`Progress` on the path
(both in the abstract state of its context) and the :class:`Step` one update reads.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass


class Mode(enum.Enum):
    """The controller's mode, kept with its :class:`Progress` in the abstract state.

    Each update of :class:`.discrete_event_controller.DiscreteEventController` dispatches on the
    mode (an ended run stays ended, a replanning one takes the planner's answer first) and takes
    one transition: an event (``_advance``, ``_take_alternate``), staying in place, leaving the
    path (``_off_path``: then falling back, replanning or ending), or a limit (``_limits``)."""

    FOLLOWING = "following"     # playing the current state's command out toward the next state
    AWAITING = "awaiting"       # a state ahead is reported or felt, and has not lasted its hold yet
    OFF_PATH = "off path"       # in a state off the path, for less than unexpected_hold_s so far
    REPLANNING = "replanning"   # a new path is asked of the event path planner (replan_from)
    SETTLING = "settling"       # at the goal, held where it was taken for goal_settle_s
    ENDED = "ended"             # the run is over; Progress.outcome says why

    @staticmethod
    def of(outcome: str | None, p: Progress) -> Mode:
        """The mode of progress ``p`` with ``outcome``."""
        if outcome is not None:
            return Mode.ENDED
        if p.held is not None:
            return Mode.SETTLING
        if p.replan_from:
            return Mode.REPLANNING
        if p.off_path_since is not None:
            return Mode.OFF_PATH
        if p.pending or p.felt_since is not None:
            return Mode.AWAITING
        return Mode.FOLLOWING


@dataclass(frozen=True)
class Step:
    """What one update of the controller reads: the time [s], the path in force and the commands,
    whether the path was replanned, the monitor's state ``now``, the states visited with it, and
    the current, next and previous states on the path (``None`` past either end)."""

    t: float
    path: tuple
    table: dict
    replanned: bool
    now: int
    visited: tuple
    current: int
    following: int | None
    previous: int | None


@dataclass(frozen=True)
class Progress:
    """Where the run is on its path.

    Attributes
    ----------
    mode : Mode
        What the controller is doing (:class:`Mode`).
    index : int
        ``w``: position of the current state in the desired path.
    since : float [s]
        When the current command started.
    joined : float [m]
        Arc length along the command where it was joined.
    off_path_since : float or None [s]
        When the process left the path (a state neither current nor next), if it has.
    visited : tuple of int
        States reported so far, in order.
    outcome : str or None
        Why the run ended (``"goal"``, ``"unexpected state …"``, ``"time-out …"``, ``"no command …"``).
    fallbacks : int
        How often the process fell back to an earlier state of the path.
    path : tuple of int or None
        The path in force once a new one was asked for (the states so far, then the planner's
        σ from the unexpected state); ``None`` while the planner's first path holds.
    replan_from : int
        The unexpected state a new path is asked for (0: none asked).
    replans : int
        How often the path was replanned.
    base : int
        Index in ``path`` where the last replan's σ begins (falling back stays after it).
    asked : float [s]
        When the new path was asked for (the planner has ``unexpected_hold_s`` to answer).
    pending : int
        A state ahead on the path that the monitor reports but that has not yet lasted
        ``event_hold_s`` (0: none).
    pending_since : float [s]
        Since when it has been reported.
    entry : tuple of float or None
        With ``approach``: the measured ``[y, z, θ]`` where the command was joined, from which
        the setpoint goes straight to the joined point before it follows the command.
    approach : float [m]
        The metric length of that straight stretch (0: none).
    alternates : int
        How often an off-path state took the place of one on the path (``alternates``).
    felt_since : float or None [s]
        With ``felt_event_s``: since when the contacts the next event makes have been felt on their
        supports' sensors while the monitor reports none of them (``None``: they are not).
    searches : int
        With ``search_tries``: how often the current command has been tried again, moved across
        its guarded way, since its state was entered.
    offset : tuple of float [m, m]
        ``(Δy, Δz)`` the last try moved its command by (zeros: none): where the search met the
        contact, it stands for the displacement of that contact's support the online
        registration has not yet estimated, and moves every later command too, less what the
        registration has estimated since along it (:meth:`.command_search.CommandSearch.offset`).
    offset_support : int
        The support (0 left, 1 right) of the contacts the searched event makes.
    offset_base : tuple of float [m, m]
        That support's registered translation when the try began.
    spent_since : float or None [s]
        Since when the current guarded command's guard has been played out, the spindle
        following it, without its event (``None``: it has not).
    held : tuple of float or None [m, m, rad]
        With ``goal_settle_s``: the measured ``[y, z, θ]`` where the goal was taken, the setpoint
        while the goal settles (``None``: not at the goal).
    """

    mode: Mode = Mode.FOLLOWING
    index: int = 0
    since: float = 0.0
    joined: float = 0.0
    off_path_since: float | None = None
    visited: tuple = ()
    outcome: str | None = None
    fallbacks: int = 0
    path: tuple | None = None
    replan_from: int = 0
    replans: int = 0
    base: int = 0
    asked: float = 0.0
    pending: int = 0
    pending_since: float = 0.0
    entry: tuple | None = None
    approach: float = 0.0
    alternates: int = 0
    felt_since: float | None = None
    searches: int = 0
    offset: tuple = (0.0, 0.0)
    offset_support: int = 0
    offset_base: tuple = (0.0, 0.0)
    spent_since: float | None = None
    held: tuple | None = None

    def __deepcopy__(self, memo) -> "Progress":
        """Itself: every field is immutable (numbers, strings, tuples), and the controller replaces
        a progress rather than changes it, so the copy Drake makes of the abstract state at each
        update need not walk its tuples."""
        return self


def command_key(path, w: int) -> tuple | None:
    """``(state, incoming, outgoing)`` of the command at index ``w`` of ``path`` (``None``: the goal)."""
    if w + 1 >= len(path):
        return None
    return (path[w], path[w - 1] if w > 0 else None, path[w + 1])


def lookup_command(table: dict, key: tuple | None, replanned: bool):
    """The command for ``key``; after a replan, else any command of that state toward the same
    next state (sorted, so the choice is reproducible)."""
    if key is None or key in table or not replanned:
        return table.get(key) if key is not None else None
    others = sorted((k for k in table if k[0] == key[0] and k[2] == key[2]), key=str)
    return table[others[0]] if others else None
