"""``ControllerConfig``: the discrete event controller's options, one typed home for them.

The execution cell's defaults go beyond the thesis (guarded commands, events confirmed by the
supports' own force sensors, registered commands); :meth:`ControllerConfig.thesis` is the
thesis's controller. What each option does is in
:mod:`.discrete_event_controller`'s docstring and docs/guarded-transitions.md.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..configuration import yaml_schema


@yaml_schema
@dataclass
class ControllerConfig:
    """The discrete event controller's options (:class:`..systems.discrete_event_controller.DiscreteEventController`).

    The defaults are the execution cell's; :meth:`thesis` gives the thesis's controller, which
    switched at once on the monitor's word, joined the next command where it stood and held a
    command's end.

    Attributes
    ----------
    speed : float [m/s]
        Along each ``P(t)``, in the C-space metric.
    timeout_s : float [s]
        Longest time in one state.
    unexpected_hold_s : float [s]
        How long an off-path state must persist to end the run (or to fall back or replan).
    approach_hold_s : float [s]
        The same while the process is still in the path's first state, the free approach: a
        contact the approach brushes on a moved support (the head's side on the left lip's
        corner) that the command carries the spindle past (0: ``unexpected_hold_s`` there too).
    fall_back : bool
        Go back to an earlier state of the path when the process returns there for
        ``unexpected_hold_s``, rather than end the run.
    replan : bool
        On an unexpected state, continue on the event path planner's σ from it when A_D has
        one (off by default: the thesis's robot counted an unexpected state as a failure).
    max_replans : int
        At most this many replans, and as many alternates.
    overrun : float [m]
        How far past a command's end the setpoint goes off the contacts its event leaves while
        the event has not happened (:class:`.timed_command.TimedCommand`; 0: held at
        the end, as the thesis's robot did; the CLI's ``--lift-off``).
    lift_guard : float [m]
        How much further than ``overrun`` the setpoint goes on off those contacts, at
        ``guard_slow``, once it has waited ``lift_hold_s`` at the overrun without the event: a
        support turned by a degree keeps the head's vertex within the contact tolerance of its
        rebate bottom after the demonstrated lift (0: ``overrun`` alone).
    lift_hold_s : float [s]
        That wait; a run whose event comes during it takes the course it takes without
        ``lift_guard``.
    event_hold_s : float [s]
        How long the process monitor must report a state ahead on the path before the
        controller takes the event (0: at once, as in the thesis).
    approach : bool
        On an event, go straight from the measured pose to the next command's nearest point at
        the command speed, instead of jumping there.
    guard : float [m]
        How far past its end a command whose event only makes contacts goes on, slowly, along
        its last direction until the contact is felt (0: held at the end).
    guard_slow : float
        The speed factor past such a command's end (and over its last ``guard_zone``), and of
        a lift past its overrun (``lift_guard``).
    guard_zone : float [m]
        How far before the end such a command slows down already (0 in the cell: slowing near
        the goal let the learned monitor take the goal's lip contact from the pose for longer;
        docs/guarded-transitions.md).
    contact_load : float [N]
        The least measured force that shows the first contact made, and whose absence shows
        all lost (0: the monitor's word alone).
    confirm_load : float [N]
        The least load each contact an event gains must carry by its support's own force sensor
        before the event is taken (0: the monitor's word alone). Above 0 the cell connects the
        supports' sensors to the controller.
    alternates : bool
        Let an off-path state for which the skill holds a command toward the path's next state
        (from another demonstrated route) take the current or the next state's place.
    made_shift : bool
        A command whose event makes contacts moves, toward its end, with the registered
        translation of the supports of the contacts it makes rather than of those its state
        holds (off in the cell; docs/guarded-transitions.md has what it was measured to do).
    felt_event_s : float [s]
        An event that makes contacts is taken once its contacts have been felt for this long on
        their supports' own sensors along their learned normals, while the monitor does not yet
        report them (needs ``confirm_load`` > 0; 0: the monitor's word alone). It should outlast
        the registration's settling and felt samples, so that the support is registered from the
        contact before the next command plays.
    felt_load : float [N]
        The least push along a contact's normal, beyond what the held contacts with its support
        explain, for ``felt_event_s`` and ``goal_lag``.
    felt_angle : float [rad]
        The largest angle between that push and the contact's normal (friction tilts it).
    goal_lag : float [m]
        The goal is taken only once the goal's guarded command's setpoint is this far (C-space
        metric) ahead of the measured pose (the spindle stopped by the goal's contact), by the
        monitor's report or, with ``felt_event_s``, by its new contacts' load alone (0: the
        monitor's report, load-confirmed).
    stall_events : bool
        An event that makes contacts is taken, as the goal is with ``goal_lag``, once the guarded
        command's setpoint is ``goal_lag`` ahead of the measured pose along its way and the new
        contacts carry ``felt_load`` by their supports' sensors, split along the next state's
        normals: the spindle is stopped where the contact was to be made, though its push cannot
        show which contact stops it (two parallel contacts with one support; needs
        ``felt_event_s``).
    search_tries : int
        A guarded command whose guard has been played out without its event, the spindle
        following the setpoint (nothing met: the support is further or elsewhere than
        demonstrated), for ``search_hold_s`` is tried again up to this many times, from
        ``search_back`` before its end, moved across its guarded way (in ``(y, z)``) by
        ``search_step`` times 1, −1, 2, −2, … (0: held at the guard's end).
    search_step : float [m]
    search_hold_s : float [s]
    search_back : float [m]
        Arc length (C-space metric) before the command's end where a try joins it again.
    search_stopped : bool
        A guarded command whose guard has been played out with the spindle stopped short of
        the setpoint (``goal_lag`` behind it) and still without its event for ``search_hold_s``
        is tried again the same way: something met stops it, not the contact its event makes
        (the head's side wedged on the left lip's corner above the rebate bottom).
    goal_settle_s : float [s]
        Once the goal is taken, the spindle is held this long where it was measured then, with
        the last command's force, before the run ends (0: the run ends at once): the setpoint no
        longer runs on past the goal's guard, so the contacts settle under the goal's own push
        and the run ends in the formation it was recognised in.
    """

    speed: float = 0.01
    timeout_s: float = 15.0
    unexpected_hold_s: float = 0.1
    approach_hold_s: float = 1.0
    fall_back: bool = True
    replan: bool = False
    max_replans: int = 3
    overrun: float = 0.003
    lift_guard: float = 0.003
    lift_hold_s: float = 1.0
    event_hold_s: float = 0.05
    approach: bool = True
    guard: float = 0.004
    guard_slow: float = 0.25
    guard_zone: float = 0.0
    contact_load: float = 0.5
    confirm_load: float = 0.3
    alternates: bool = True
    made_shift: bool = False
    felt_event_s: float = 0.25
    felt_load: float = 1.0
    felt_angle: float = float(np.radians(35.0))
    goal_lag: float = 0.001
    stall_events: bool = True
    search_tries: int = 4
    search_step: float = 0.001
    search_hold_s: float = 0.5
    search_back: float = 0.005
    search_stopped: bool = True
    goal_settle_s: float = 0.25

    @classmethod
    def thesis(cls, **changes) -> ControllerConfig:
        """The thesis's controller (every option beyond it off, a 20 s time-out), with ``changes``."""
        base = dict(speed=0.01, timeout_s=20.0, unexpected_hold_s=0.1, approach_hold_s=0.0, fall_back=True,
                    replan=False, max_replans=3, overrun=0.0, lift_guard=0.0, lift_hold_s=1.0,
                    event_hold_s=0.0, approach=False, guard=0.0, guard_slow=0.25, guard_zone=0.002,
                    contact_load=0.0, confirm_load=0.0, alternates=False, made_shift=False, felt_event_s=0.0,
                    felt_load=1.0, felt_angle=float(np.radians(35.0)), goal_lag=0.0,
                    stall_events=False, search_tries=0, search_step=0.001, search_hold_s=0.5, search_back=0.005,
                    search_stopped=False,
                    goal_settle_s=0.0)
        return cls(**{**base, **changes})
