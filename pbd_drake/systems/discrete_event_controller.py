"""``DiscreteEventController``: the HDS's discrete event controller (thesis Fig. 2.3, Chapter 4).

On each state change reported by the process monitor it picks the learned command
``u(t) = [P(t), F(t)]`` for ``(γ_w, τ_w, τ_w+1)``: the state it is in, the state it came from
and the next state on the desired event path; then it plays that command out, moving along
``P(t)`` at a constant speed in the C-space metric and giving ``F(t)`` at the same point. A
command is joined where it passes closest to the measured pose at the event (the process
seldom changes state exactly at the demonstrated boundary point the command starts from),
so the setpoint does not jump.

A state further along the path than the next one is accepted as well: the states between
were passed too quickly for the monitor to report them (e.g. the head's two vertices
meeting an edge at once, across a state that exists only at an instant). So is a state
whose learned constraint set strictly contains the next state's (when ``constraint_sets``
is given): every contact the event was to make is made, and one more brushes (e.g. the
body's bottom edge resting on a support's lip as its corner lands in the rebate); the
next command then plays out from there, and while the extra contact lasts the process
counts as in that state. Likewise a state containing the current one's contacts and more,
off the path, is a brush, not an unexpected state. The goal itself must be reached exactly.

When the process falls back, for longer than ``unexpected_hold_s``, to a state earlier on
the path than the one it just came from (e.g. the head rocking from one vertex back onto
the other), the controller goes back there: the rest of the path from that state is the
event path planner's σ from it (thesis Fig. 2.3), so that state's command plays out again,
joined at its point nearest the measured pose.

Beyond the thesis, each off in the thesis's controller (:meth:`.controller_config.ControllerConfig.thesis`)
and described field by field in :class:`.controller_config.ControllerConfig`:

- ``replan``: a state off the path that persists is handed to the event path planner
  (``replan_from``), whose σ from it, if A_D has one, becomes the rest of the path;
- ``alternates``: an off-path state for which the skill holds a command toward the path's next
  state (another demonstrated route) takes the current or the next state's place
  (:meth:`.state_relations.StateRelations.alternate`);
- ``guard``: a command whose event only makes contacts goes on past its end, slowly, along its
  last direction until the contact is felt (:class:`TimedCommand`); met early, the contact is
  the event as ever;
- ``overrun`` (and, after a wait, ``lift_guard``): a command whose event leaves contacts goes
  on off them past its end, and ``surface_state`` is the next state: the force no longer holds them;
- ``event_hold_s``: a state ahead is taken only once reported for that long (a shorter report
  is a flicker); ``approach``: on an event the setpoint goes straight from the measured pose to
  the next command's nearest point instead of jumping there;
- ``contact_load``, ``confirm_load``, ``felt_event_s``, ``goal_lag``: the forces weigh the
  monitor's report (:mod:`.contact_evidence`): a change the sensors belie is not taken, an event
  whose contacts the supports' sensors feel is taken before the monitor sees it, and the goal
  only once the spindle has stopped on it. In a world a millimetre off, the monitor reads the
  pose against C-surfaces not yet moved by the registration;
- ``made_shift``: a command whose event makes contacts moves toward its end with the registered
  supports of the contacts it makes (:meth:`_shift`);
- ``stall_events``: an event that makes contacts is taken once the spindle is stopped on the
  guarded command's way and the new contacts carry load, as the goal is with ``goal_lag``;
- ``search_tries``: a guarded command whose guard met nothing is tried again, moved across its
  way (:mod:`.command_search`).

The controller's :class:`.controller_state.Mode` and :class:`.controller_state.Progress` are its
abstract state; each update dispatches on the mode and takes one transition (:meth:`_update`).

It ends the run (``EventStatus.ReachedTermination``) when the goal is reached (and has settled
for ``goal_settle_s``, held where it was taken), when the process stays for longer than
``unexpected_hold_s`` in a state that is not on the path (nor the current one with a brush)
and no new path is had, when a state has no command, or on a time-out (per visit of a
state). The reason is kept in its state (:meth:`outcome`).

Input ports: ``contact_state`` (1), ``desired_path`` (abstract tuple of state ids),
``measured_pose`` (4), and, optionally, ``measured_wrench`` (3: ``[Fy, Fz, T]`` [N, N, N m]),
``left_wrench`` and ``right_wrench`` (3 each: each support's own force sensor, what the spindle
applies on it) and ``support_displacement`` (6: the online registration's ``[Δy, Δz, Δθ]`` of
the left support then the right; each command then moves with the supports its state touches,
:mod:`.command_supports`).
Output ports: ``setpoint`` (6: ``[y, z, θ]`` [m, m, rad] and ``[Fy, Fz, T]`` [N, N, N m]),
``path_states`` (2: the state the run is in on its path and the next one; 0 for none, e.g. once
the run has ended), ``surface_state`` (1: the state whose C-surface the setpoint lies on, i.e.
whose constraint normals the force acts along), ``replan_from`` (1: the state the planner
should plan from, 0 for its own start; it depends on this system's state only).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

from ..learning.command_set import CommandSet
from . import timed
from .contact_evidence import ContactEvidence
from .controller_config import ControllerConfig
from .command_search import CommandSearch
from .command_supports import SupportShares, makes_contacts_only
from .controller_state import Mode, Progress, Step, command_key, lookup_command
from .state_relations import StateRelations, StateSets
from .timed_command import TimedCommand


class DiscreteEventController(LeafSystem):
    """See the module docstring.

    Parameters
    ----------
    commands : CommandSet
    characteristic_length : float [m]
        ``ρ`` of the C-space metric.
    config : ControllerConfig, optional
        The options (:class:`.controller_config.ControllerConfig`; ``None``: the thesis's
        controller, :meth:`~.controller_config.ControllerConfig.thesis`).
    rate : float [Hz]
    constraint_sets : dict of int → collection of str, or StateSets, optional
        The learned constraint labels of each state (``CSpaceModel.states``), for accepting a
        state that contains the next one's contacts (module docstring); a
        :class:`.state_relations.StateSets` also names the monitor's states the skill never learned.
    contact_normals : dict of key → ndarray (k, 3), optional
        Per command whose event only makes contacts, ``∇φ`` of those contacts at its end
        (:func:`.command_supports.contact_normals_of`): a guarded command goes on along their normals.
    cspace : CSpaceModel, optional
        The learned C-space (its constraints' parameters), for ``confirm_load``,
        ``felt_event_s`` and ``goal_lag``.
    """

    def __init__(self, commands: CommandSet, characteristic_length: float, config: ControllerConfig | None = None, *,
                 rate: float = 120.0, constraint_sets: dict | None = None, contact_normals: dict | None = None,
                 cspace=None):
        super().__init__()
        c = self.config = ControllerConfig.thesis() if config is None else config
        self._cspace = cspace
        self._sets = constraint_sets if isinstance(constraint_sets, StateSets) else StateSets(constraint_sets)
        self._evidence = ContactEvidence(self._sets, cspace, c)
        self._relations = StateRelations(self._sets, c)
        self._searcher = CommandSearch(c, characteristic_length)
        self._shares = SupportShares(self._sets, commands.commands, made=c.made_shift)
        normals = contact_normals or {}
        timed = {key: TimedCommand.of(command, characteristic_length, c.overrun,
                                      guard=c.guard if makes_contacts_only(self._sets, key) else 0.0,
                                      slow=c.guard_slow, slow_zone=c.guard_zone, normals=normals.get(key),
                                      lift_guard=c.lift_guard, lift_wait=c.lift_hold_s * c.speed)
                 for key, command in commands.commands.items()}
        self._commands = self.DeclareAbstractParameter(AbstractValue.Make(timed))
        self._rho = float(characteristic_length)
        self._state_port = self.DeclareVectorInputPort(name="contact_state", size=1)
        self._path_port = self.DeclareAbstractInputPort("desired_path", AbstractValue.Make(()))
        self._pose_port = self.DeclareVectorInputPort(name="measured_pose", size=4)
        self._shift_port = self.DeclareVectorInputPort(name="support_displacement", size=6)
        self._wrench_port = self.DeclareVectorInputPort(name="measured_wrench", size=3)
        self._support_ports = [self.DeclareVectorInputPort(name=f"{side}_wrench", size=3) for side in ("left", "right")]
        self._progress = self.DeclareAbstractState(AbstractValue.Make(Progress()))
        # the current command's move with its supports, refreshed at the sample rate (the setpoint
        # is read far more often than that)
        self._shift_state = self.DeclareDiscreteState(6)
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=1.0 / rate, offset_sec=0.0, update=self._update_shift)
        self.DeclareInitializationUnrestrictedUpdateEvent(self._initialise)
        self.DeclarePeriodicUnrestrictedUpdateEvent(period_sec=1.0 / rate, offset_sec=0.0, update=self._update)
        self.DeclareVectorOutputPort(name="setpoint", size=6, calc=self._calc_setpoint)
        self.DeclareVectorOutputPort(name="surface_state", size=1, calc=self._calc_surface)
        self.DeclareVectorOutputPort(name="replan_from", size=1, calc=self._calc_replan_from,
                                     prerequisites_of_calc={self.abstract_state_ticket(self._progress)})
        self.DeclareVectorOutputPort(name="path_states", size=2, calc=self._calc_path_states,
                                     prerequisites_of_calc={self.abstract_state_ticket(self._progress),
                                                            self._path_port.ticket()})

    # ----- what the runner reads --------------------------------------------------------
    def progress(self, context) -> Progress:
        return context.get_abstract_state(self._progress).get_value()

    def outcome(self, context) -> str | None:
        return self.progress(context).outcome

    def command_key(self, context) -> tuple | None:
        """``(state, incoming, outgoing)`` of the command being played out."""
        return command_key(self._path(context), self.progress(context).index)

    def _path(self, context, p: Progress | None = None) -> tuple:
        """The path in force: the planner's, or the one a replan put together."""
        p = self.progress(context) if p is None else p
        return p.path if p.path is not None else self._path_port.Eval(context)

    # ----- events -----------------------------------------------------------------------
    def _initialise(self, context, state):
        path = self._path_port.Eval(context)
        state.get_mutable_abstract_state(self._progress).set_value(
            Progress(mode=Mode.FOLLOWING, index=0, since=context.get_time(), visited=(int(path[0]),) if path else ()))

    # ----- the discrete update: one transition of the mode per sensor sample --------------
    @timed
    def _update(self, context, state):
        p = self.progress(context)
        if p.mode is Mode.ENDED:
            return EventStatus.ReachedTermination(self, p.outcome)
        t = context.get_time()
        if p.mode is Mode.SETTLING:        # the goal taken: the run ends once it has settled
            if t - p.since < self.config.goal_settle_s - 1e-12:
                return EventStatus.Succeeded()
            state.get_mutable_abstract_state(self._progress).set_value(replace(p, outcome="goal", mode=Mode.ENDED))
            return EventStatus.ReachedTermination(self, "goal")
        if p.mode is Mode.REPLANNING:
            p = self._adopt_new_path(context, p, t)
            if p.mode is Mode.ENDED:
                state.get_mutable_abstract_state(self._progress).set_value(p)
                return EventStatus.ReachedTermination(self, p.outcome)
        step = self._observe(context, p, t)
        before = (p.index, p.path)
        p, now, ahead, slot = self._weigh(context, p, step)
        if slot is not None:
            p = self._take_alternate(context, p, step, now, slot)
        elif not ahead and self._in_place(context, step, now):
            p = replace(p, off_path_since=None, visited=step.visited, replan_from=0)
        elif ahead:
            p = self._advance(context, p, step, now)
        else:
            p = self._off_path(context, p, step, now)
        if (p.index, p.path) != before:
            p = replace(p, searches=0, spent_since=None)      # a found offset stays (_offset)
        elif p.outcome is None and not p.replan_from and self.config.search_tries > 0:
            p = self._search(context, p, step)
        p = self._limits(p, step)
        state.get_mutable_abstract_state(self._progress).set_value(p)
        return EventStatus.ReachedTermination(self, p.outcome) if p.outcome else EventStatus.Succeeded()

    def _observe(self, context, p: Progress, t: float) -> Step:
        """What this update reads: the path in force, the commands and the monitor's state."""
        path = self._path(context, p)
        now = int(round(self._state_port.Eval(context)[0]))
        return Step(t=t, path=path, table=context.get_abstract_parameter(self._commands).get_value(),
                    replanned=p.replans > 0, now=now,
                    visited=p.visited if p.visited and p.visited[-1] == now else p.visited + (now,),
                    current=path[p.index], following=path[p.index + 1] if p.index + 1 < len(path) else None,
                    previous=path[p.index - 1] if p.index > 0 else None)

    def _weigh(self, context, p: Progress, step: Step):
        """The monitor's report weighed against the forces and the holds: ``(p, now, ahead, slot)``,
        the state the process is taken to be in, whether it is ahead on the path (an event) and the
        path index an alternate takes (``None``: none). ``p`` carries the holds' timers."""
        c, t, path, current = self.config, step.t, step.path, step.current
        now = step.now
        pose, loads = self._pose_port.Eval(context), self._loads(context)
        wrench = self._wrench_port.Eval(context) if self._wrench_port.HasValue(context) else None
        if (not self._evidence.felt(current, now, wrench) or not self._evidence.confirmed(current, now, pose, loads)
                or (now == path[-1] and c.goal_lag > 0 and not self._stopped(context, p, t, True))):
            # a contact made, or all lost, that the wrench belies; or a contact gained that its
            # support's sensor does not feel: the process is held to be where it was (an event hold
            # starts again: a new contact must be felt for event_hold_s, as friction across a held
            # contact's normal can show for a sample as a load along the new one's)
            now = current
        ahead = now in path[p.index + 1:] or (now not in path and self._relations.contains(now, step.following, path))
        slot = None if ahead else self._relations.alternate(step.table, path, p, now)
        if (ahead or slot is not None) and c.event_hold_s > 0:
            # an event is taken once the monitor has reported it for event_hold_s
            if p.pending != now:
                p = replace(p, pending=now, pending_since=t)
            if t - p.pending_since < c.event_hold_s - 1e-12:
                ahead, slot, now = False, None, current
        elif p.pending:
            p = replace(p, pending=0)
        if c.felt_event_s > 0 and not ahead and slot is None:
            stopped = lambda unknown: self._stopped(context, p, t, unknown)  # noqa: E731
            if now in (current, step.previous) and self._evidence.felt_next(
                    current, step.following, path[-1], pose, loads, stopped):
                # the next event's contacts are felt on their supports though the monitor, its
                # C-surfaces a fraction of a millimetre off the displaced supports, sees none yet
                since = p.felt_since if p.felt_since is not None else t
                p = replace(p, felt_since=since)
                if t - since >= c.felt_event_s - 1e-12:
                    ahead, now = True, step.following
            elif p.felt_since is not None:
                p = replace(p, felt_since=None)
        return p, now, ahead, slot

    def _in_place(self, context, step: Step, now: int) -> bool:
        """The process is where the run is: in the current state or the one before it, a state
        that holds the current one's contacts and more (a brush) or part of the next event, or a
        state the monitor reports with contacts missing that the sensors still feel."""
        current, path = step.current, step.path
        if now in (current, step.previous):
            return True
        rel = self._relations
        if now not in path and (rel.contains(now, current, path) or rel.partial(now, current, step.following)):
            return True
        return self._evidence.held_by_force(now, current, self._pose_port.Eval(context), self._loads(context))

    def _take_alternate(self, context, p: Progress, step: Step, now: int, slot: int) -> Progress:
        """An alternate of the current or the next state takes that state's place on the path; its
        command, toward the same state after it, plays from where the process is."""
        path = step.path[:slot] + (now,) + step.path[slot + 1:]
        p = replace(p, path=path, index=slot, since=step.t, joined=0.0, off_path_since=None, visited=step.visited,
                    replan_from=0, pending=0, entry=None, approach=0.0, alternates=p.alternates + 1)
        return self._join(p, lookup_command(step.table, command_key(path, slot), step.replanned), context)

    def _advance(self, context, p: Progress, step: Step, now: int) -> Progress:
        """The event: the next state, a later one when the states between were passed within a
        sample, or the next one's contacts and one more. At the goal the run ends."""
        path = step.path
        index = p.index + 1 + path[p.index + 1:].index(now) if now in path[p.index + 1:] else p.index + 1
        p = replace(p, index=index, since=step.t, joined=0.0, off_path_since=None, visited=step.visited,
                    replan_from=0, pending=0, entry=None, approach=0.0, felt_since=None)
        if p.index == len(path) - 1:
            if self.config.goal_settle_s > 0:
                return replace(p, held=tuple(self._pose_port.Eval(context)[:3]))
            return replace(p, outcome="goal")
        timed = lookup_command(step.table, command_key(path, p.index), step.replanned)
        return self._join(p, timed, context) if timed is not None else p

    def _off_path(self, context, p: Progress, step: Step, now: int) -> Progress:
        """A state off the path: once it has lasted ``unexpected_hold_s``, fall back to it if it is
        earlier on the path, else ask for a new path (``replan``), else end the run."""
        c, t, path = self.config, step.t, step.path
        since = p.off_path_since if p.off_path_since is not None else t
        p = replace(p, off_path_since=since, visited=step.visited)
        hold = c.approach_hold_s if c.approach_hold_s > 0 and step.current == path[0] else c.unexpected_hold_s
        if t - since < hold - 1e-12:
            return p
        if c.fall_back and now in path[p.base:p.index]:
            # back in an earlier state of the path: the rest of the path from there is the event
            # path planner's σ from it, so its command plays out again
            index = p.base + path[p.base:].index(now)
            p = replace(p, index=index, since=t, off_path_since=None, fallbacks=p.fallbacks + 1)
            return self._join(p, lookup_command(step.table, command_key(path, index), step.replanned), context)
        if c.replan and p.replans < c.max_replans and now != path[-1]:
            if p.replan_from != now:     # the planner answers by the next update; its port then gives the new σ
                p = replace(p, replan_from=now, asked=t, path=tuple(path))
            return p
        return replace(p, outcome=f"unexpected state {now} in state {step.current} (expected {step.following})")

    def _limits(self, p: Progress, step: Step) -> Progress:
        """The time-out per state and a state with no command end the run; the mode follows."""
        outcome = p.outcome
        if outcome is None and step.t - p.since > self.config.timeout_s:
            outcome = f"time-out: {self.config.timeout_s:.0f} s in state {step.path[p.index]}"
        if outcome is None and not p.replan_from:
            key = command_key(step.path, p.index)
            if key is not None and lookup_command(step.table, key, step.replanned) is None:
                outcome = f"no command in state {key[0]} from {key[1]} to {key[2]}"
        return replace(p, outcome=outcome, mode=Mode.of(outcome, p))

    def _adopt_new_path(self, context, p: Progress, t: float) -> Progress:
        """Take the planner's σ from ``p.replan_from`` as the rest of the path (or end the run)."""
        now, old = p.replan_from, self._path(context, p)
        new = tuple(self._path_port.Eval(context))
        current = old[p.index]
        following = old[p.index + 1] if p.index + 1 < len(old) else None
        if new and new[0] != now and t - p.asked < self.config.unexpected_hold_s:
            return p                                   # not answered yet
        if not new or new[0] != now:
            outcome = f"unexpected state {now} in state {current} (expected {following}); no demonstrated path from it"
            return replace(p, replan_from=0, outcome=outcome, mode=Mode.ENDED)
        path = tuple(old[:p.index + 1]) + new          # entered from the current state
        p = replace(p, path=path, index=p.index + 1, since=t, off_path_since=None, replan_from=0,
                    replans=p.replans + 1, base=p.index + 1, mode=Mode.FOLLOWING)
        table = context.get_abstract_parameter(self._commands).get_value()
        timed = lookup_command(table, command_key(path, p.index), True)
        return self._join(p, timed, context)

    def _search(self, context, p: Progress, step: Step) -> Progress:
        """With ``search_tries``: the command tried again across its way (:class:`.command_search.CommandSearch`)."""
        timed = lookup_command(step.table, command_key(step.path, p.index), step.replanned)
        def where():                 # asked only for a new try
            gained = sorted(self._sets.get(step.following, frozenset()) - self._sets.get(step.current, frozenset()))
            support = self._evidence.support_index.get(gained[0], 0) if gained else 0
            return (self._pose_port.Eval(context)[:3], context.get_discrete_state(self._shift_state).get_value()[:3],
                    support, self._registered(context, support))
        return self._searcher.step(p, timed, step.t, lambda: self._arc(p, step.t, timed),
                                   lambda: self._stopped(context, p, step.t, False), where)

    def _registered(self, context, support: int) -> np.ndarray:
        """The online registration's translation ``(Δy, Δz)`` [m] of ``support`` (zeros unconnected)."""
        v = self._shift_port.Eval(context) if self._shift_port.HasValue(context) else np.zeros(6)
        return np.asarray(v, dtype=float)[3 * support:3 * support + 2]

    def _offset(self, p: Progress, context) -> np.ndarray:
        """``[Δy, Δz, 0, 0, 0, 0]`` [m]: the searches' move of the current command (:mod:`.command_search`)."""
        if not any(p.offset):
            return np.zeros(6)
        return self._searcher.offset(p, self._registered(context, p.offset_support))

    def _loads(self, context):
        """The supports' own sensors ``(2, 3)``, or ``None`` when they are not connected."""
        if not all(q.HasValue(context) for q in self._support_ports):
            return None
        return np.array([q.Eval(context) for q in self._support_ports])

    def _join(self, p: Progress, timed: TimedCommand | None, context) -> Progress:
        """Join ``timed`` at its point nearest the measured pose (and, with ``approach``, go
        there straight from the measured pose)."""
        if timed is None:
            return replace(p, joined=0.0, entry=None, approach=0.0)
        pose = self._pose_port.Eval(context)[:3]
        d = timed.distances(pose, self._rho)
        k = int(np.argmin(d))
        if not self.config.approach:
            return replace(p, joined=float(timed.s[k]), entry=None, approach=0.0)
        return replace(p, joined=float(timed.s[k]), entry=tuple(float(v) for v in pose), approach=float(d[k]))

    def _arc(self, p: Progress, t: float, timed: TimedCommand) -> float:
        """Arc length [m] along ``timed`` (the command played out) the setpoint has reached
        (after the approach; slowed near and past a guarded end)."""
        return timed.arc(p.joined, max(0.0, self.config.speed * (t - p.since) - p.approach))

    def _stopped(self, context, p: Progress, t: float, unknown: bool) -> bool:
        """With ``goal_lag``: the current guarded command's setpoint is at least ``goal_lag`` (C-space
        metric) ahead of the measured pose along the way the command goes on past its end (toward
        the contacts its event makes): something stops the spindle (a head sliding on toward the lip
        drags its support by friction as the lip's push does; only the stop tells them apart).
        ``unknown`` for a command that is not guarded (no such way)."""
        timed = lookup_command(context.get_abstract_parameter(self._commands).get_value(),
                               command_key(self._path(context, p), p.index), p.replans > 0)
        if timed is None or not timed.guarded:
            return unknown
        setpoint = (timed.at(self._arc(p, t, timed))[:3] + context.get_discrete_state(self._shift_state).get_value()[:3]
                    + self._offset(p, context)[:3])
        return timed.lag(setpoint, self._pose_port.Eval(context)[:3], self._rho) >= self.config.goal_lag

    # ----- outputs ----------------------------------------------------------------------
    def _timed(self, context) -> TimedCommand | None:
        p = self.progress(context)
        path = self._path(context, p)
        key = command_key(path, p.index)
        if key is None:  # at the goal: hold the last command's end
            key = command_key(path, p.index - 1)
        return lookup_command(context.get_abstract_parameter(self._commands).get_value(), key, p.replans > 0)

    def _update_shift(self, context, discrete_state):
        discrete_state.set_value(self._shift_state, self._shift(context))

    def _shift(self, context) -> np.ndarray:
        """``[Δy, Δz, 0, 0, 0, 0]`` [m]: how far the current command moves with its supports."""
        out = np.zeros(6)
        if not self._shift_port.HasValue(context):
            return out
        key = command_key(*self._path_and_index(context))
        if key is None:
            return out
        left = self._shares.left(key, lambda: self._played(context))
        if left is None:
            return out
        v = self._shift_port.Eval(context)
        out[:2] = left * v[0:2] + (1.0 - left) * v[3:5]
        return out

    def _played(self, context) -> float | None:
        """How much of the current command is played out, from where it was joined (0 to 1;
        ``None``: no command, or joined at its end)."""
        p = self.progress(context)
        timed = self._timed(context)
        if timed is None or timed.length <= p.joined:
            return None
        return float(np.clip((self._arc(p, context.get_time(), timed) - p.joined) / (timed.length - p.joined), 0, 1))

    def _path_and_index(self, context) -> tuple[tuple, int]:
        p = self.progress(context)
        path = self._path(context, p)
        index = p.index if command_key(path, p.index) is not None else p.index - 1
        return path, index

    @timed
    def _calc_setpoint(self, context, output: BasicVector):
        timed = self._timed(context)
        if timed is None:
            output.SetFromVector(np.full(6, np.nan))
            return
        p = self.progress(context)
        if p.held is not None:      # the goal settling: where it was taken, with the last command's push
            output.SetFromVector(np.concatenate([p.held, timed.at(timed.length)[3:]]))
            return
        shift = context.get_discrete_state(self._shift_state).get_value() + self._offset(p, context)
        travelled = self.config.speed * (context.get_time() - p.since)
        if p.entry is not None and travelled < p.approach:
            # on the straight stretch from where the command was joined to its nearest point
            u = travelled / p.approach
            joined = timed.at(p.joined) + shift
            output.SetFromVector(np.concatenate([np.asarray(p.entry) + u * (joined[:3] - np.asarray(p.entry)),
                                                 joined[3:]]))
            return
        output.SetFromVector(timed.at(self._arc(p, context.get_time(), timed)) + shift)

    def lifting(self, context) -> bool:
        """The command is played out and the setpoint goes on off the contacts its event leaves."""
        if self.config.overrun <= 0:
            return False
        timed = self._timed(context)
        p = self.progress(context)
        return bool(timed is not None and timed.lifts and p.index + 1 < len(self._path(context, p))
                    and self._arc(p, context.get_time(), timed) > timed.s[-1])

    @timed
    def _calc_surface(self, context, output: BasicVector):
        p = self.progress(context)
        path = self._path(context, p)
        w = min(p.index, len(path) - 1)
        # lifting off: the contacts to be left are no longer held by force (the next state's surface)
        output.SetFromVector([float(path[w + 1] if self.lifting(context) else path[w])])

    def _calc_path_states(self, context, output: BasicVector):
        p = self.progress(context)
        path = self._path(context, p)
        if p.outcome is not None or not path:
            output.SetFromVector([0.0, 0.0])
            return
        w = min(p.index, len(path) - 1)
        output.SetFromVector([float(path[w]), float(path[w + 1]) if w + 1 < len(path) else 0.0])

    def _calc_replan_from(self, context, output: BasicVector):
        output.SetFromVector([float(self.progress(context).replan_from)])
