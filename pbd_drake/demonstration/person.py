"""The simulated demonstrator: a blindfolded, non-expert person (thesis §2.5).

The person knows the rough layout (:class:`.features.TaskFeatures`, remembered with an error
of about a millimetre), feels contact through the spindle (the wrench it pushes into the
supports) and knows where the spindle is from the pose of their own arm. They follow a
strategy (:mod:`.strategies`) phase by phase and are imperfect in the ways the thesis
describes: hand tremor (in :class:`.hand.Hand`), sub-goals missed by a little, hesitation,
overshoot and correction, detours, and retreats with retries when a phase does not feel
right, or when they are unsure (``loops``), which leaves loops in the state sequence.

:class:`Person` is plain Python (testable alone); :class:`Demonstrator` wraps it as a
LeafSystem. At the end the experimenter watches the rig's PM: when the spindle has been let
go and sits in the goal, the demonstration is over; if it was let go short of the goal the
person takes hold again and re-seats it.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field, replace

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import EventStatus, LeafSystem

from ..task.oracle import GOAL_STATE
from .features import TaskFeatures
from .hand import HAND_COMMAND_SIZE
from .strategies import Phase, Waypoint, phase_plan, seat


@dataclass(frozen=True)
class DemonstratorConfig:
    """How one demonstration is performed.

    Attributes
    ----------
    head_strategy, body_strategy : str
        Table 5.1 names (see :mod:`.strategies`).
    loops : tuple of str
        Phases (``"head"``, ``"body"``) the person backs out of once and redoes.
    knowledge_sigma : float [m]
        Error of the remembered support positions.
    target_sigma : (4,) [m, m, rad, m]
        Spread of each sub-goal actually aimed at.
    duration_jitter : (low, high)
        Each move takes its nominal time times a uniform factor in this range.
    hesitate_probability, hesitate_s : float, (low, high) [s]
        Chance of pausing before a move, and how long.
    overshoot_probability, overshoot_fraction : float, float
        Chance that a free move overshoots its target by this fraction, then corrects.
    detour_probability, detour_m : float, float [m]
        Chance that a free move bends through a via point this far off the straight line.
    wander_m, wander_rad : float [m, rad]
        Amplitude of the slow wander of the hand about its aim (a person does not hold a
        pose still); it is what spreads a demonstration over its C-surfaces.
    wander_hz : (low, high) [Hz]
        Frequencies of the wander (one per coordinate, drawn per demonstration).
    max_tries : int
        Attempts at a phase before the person moves on regardless.
    rate : float [Hz]
        How often the person reconsiders.
    goal_hold_s : float [s]
        How long the let-go spindle must sit in the goal before the run ends.
    """

    head_strategy: str
    body_strategy: str
    loops: tuple[str, ...] = ()
    knowledge_sigma: float = 0.0007
    target_sigma: tuple[float, float, float, float] = (0.0005, 0.0005, 0.008, 0.0008)
    duration_jitter: tuple[float, float] = (0.85, 1.4)
    hesitate_probability: float = 0.3
    hesitate_s: tuple[float, float] = (0.3, 1.0)
    overshoot_probability: float = 0.35
    overshoot_fraction: float = 0.3
    detour_probability: float = 0.35
    detour_m: float = 0.010
    wander_m: float = 0.0008
    wander_rad: float = 0.025
    wander_hz: tuple[float, float] = (0.2, 0.6)
    max_tries: int = 3
    rate: float = 120.0
    goal_hold_s: float = 0.5


@dataclass
class _Segment:
    t0: float
    duration: float
    q0: np.ndarray
    q1: np.ndarray
    g0: float
    g1: float
    until_force: float | None
    note: str


@dataclass
class PhaseRecord:
    """What the person did in one phase (kept in the recording's metadata)."""

    name: str
    start_s: float
    tries: int = 1
    succeeded: bool = False


def _copied_generator(rng: np.random.Generator) -> np.random.Generator:
    """A generator that draws what ``rng`` would from here on: its bit generator's state copied
    (a third of what ``copy.deepcopy`` of a generator costs, for the same stream)."""
    bits = type(rng.bit_generator)(0)
    bits.state = rng.bit_generator.state
    return np.random.Generator(bits)


@dataclass
class Person:
    """The demonstrator's mind: the plan, the current move, and the noise of doing it.

    Parameters
    ----------
    features : TaskFeatures
        The true features (the person's memory of them is perturbed from these).
    config : DemonstratorConfig
    seed : int
    x0 : ndarray, shape (4,)
        Where the spindle starts.
    stiffness : (3,)
        The hand's stiffness, which the person compensates when pushing against the spring.
    """

    features: TaskFeatures
    config: DemonstratorConfig
    seed: int
    x0: np.ndarray
    stiffness: np.ndarray
    rng: np.random.Generator = field(init=False)
    known: TaskFeatures = field(init=False)
    history: list[PhaseRecord] = field(init=False, default_factory=list)

    def __post_init__(self):
        self.rng = np.random.default_rng(self.seed)
        self.known = self.features.perturbed(self.rng, self.config.knowledge_sigma)
        c = self.config
        self._wander_amp = np.array([c.wander_m, c.wander_m, c.wander_rad])
        self._wander_w = 2 * np.pi * self.rng.uniform(*c.wander_hz, size=3)
        self._wander_phase = self.rng.uniform(0, 2 * np.pi, size=3)
        plan = phase_plan(self.config.head_strategy, self.config.body_strategy)
        self._keys = [key for key, _ in plan]
        self._phases = [gen for _, gen in plan]
        self._phase_index = -1
        self._phase: Phase | None = None
        self._queue: list[Waypoint] = []
        self._looped: set[str] = set()
        self._pending: list = []
        self._regrabs = 0
        q = self._target_of(self.x0)
        self._segment = _Segment(0.0, 0.0, q, q, 1.0, 1.0, None, "start")
        self.finished = False
        self.finished_at: float | None = None

    def __deepcopy__(self, memo) -> "Person":
        """A copy that owns all the person changes while acting (the random stream, the plan's
        progress and the history) and shares what the person only reads (the true and remembered
        features, the configuration, the phases' waypoints and checks). The simulator copies its
        state twice per update; a whole deep copy of the features made that a third of a
        demonstration's wall time, for the same copy."""
        new = copy.copy(self)
        new.rng = _copied_generator(self.rng)
        new.history = [replace(record) for record in self.history]   # a record's tries change in place
        for name in ("_keys", "_phases", "_queue", "_pending", "_phase_retreat"):
            if name in self.__dict__:
                setattr(new, name, list(getattr(self, name)))
        new._looped = set(self._looped)
        return new

    # ----- hand targets ---------------------------------------------------------------
    def _target_of(self, x, push: bool = True) -> np.ndarray:
        """Hand target ``[y, z, θ]`` for a desired configuration: push as hard as δ needs."""
        x = np.asarray(x, dtype=float)
        push = self.known.spring_force(x[3]) / self.stiffness[0] if push else 0.0
        q = x[:3].copy()
        q[:2] += self.known.axis(x[2]) * push
        return q

    def wander(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Slow wander of the aim ``[y, z, θ]`` and its rate at time ``t``."""
        arg = self._wander_w * t + self._wander_phase
        return self._wander_amp * np.sin(arg), self._wander_amp * self._wander_w * np.cos(arg)

    def command(self, t: float) -> np.ndarray:
        """Hand command ``[q*(3), q̇*(3), grip]`` at time ``t``."""
        s = self._segment
        dq, dv = self.wander(t)
        # concatenate and min/max: np.r_'s and np.clip's values, at a fraction of their cost per plant step
        if s.duration <= 0:
            return np.concatenate((s.q1 + dq, dv, [s.g1]))
        u = min(max(float((t - s.t0) / s.duration), 0.0), 1.0)
        b = 10 * u**3 - 15 * u**4 + 6 * u**5
        db = (30 * u**2 - 60 * u**3 + 30 * u**4) / s.duration if u < 1.0 else 0.0
        q = s.q0 + b * (s.q1 - s.q0)
        return np.concatenate((q + dq, db * (s.q1 - s.q0) + dv, [s.g0 + u * (s.g1 - s.g0)]))

    # ----- planning -------------------------------------------------------------------
    def _expand(self, wp: Waypoint, q_from: np.ndarray) -> list[tuple[np.ndarray, float, float, float | None, str]]:
        """A waypoint as the person actually does it: (q, duration, gain, until_force, note)."""
        c, rng = self.config, self.rng
        x = np.asarray(wp.x, dtype=float).copy()
        if wp.gain > 0:
            x += rng.normal(0.0, c.target_sigma)
            x[3] = float(np.clip(x[3], 0.0, self.known.max_compression))
        q = self._target_of(x, wp.push)
        steps = []  # (target, duration, until_force, note)
        if rng.random() < c.hesitate_probability:
            steps.append((q_from, rng.uniform(*c.hesitate_s), None, "hesitate"))
        duration = wp.duration * rng.uniform(*c.duration_jitter)
        if wp.free and rng.random() < c.detour_probability:
            mid = 0.5 * (q_from + q)
            d = q[:2] - q_from[:2]
            n = np.array([-d[1], d[0]]) / (np.linalg.norm(d) + 1e-9)
            mid[:2] += n * rng.uniform(-1, 1) * c.detour_m
            steps.append((mid, 0.5 * duration, None, "detour"))
            duration *= 0.6
        if wp.free and rng.random() < c.overshoot_probability:
            steps.append((q + c.overshoot_fraction * (q - q_from), duration, None, "overshoot"))
            steps.append((q, 0.5 * duration, None, "correct"))
        else:
            steps.append((q, duration, wp.until_force, wp.note))
        return [(target, dur, wp.gain, until, note) for target, dur, until, note in steps]

    def _start_phase(self, t: float, x: np.ndarray, retry: bool) -> None:
        gen = self._phases[self._phase_index]
        attempt = self.history[-1].tries if retry else 0
        if self._keys[self._phase_index] == "seat":
            attempt += self._regrabs
        self._phase = gen(self.known, self.rng, x, attempt=attempt)
        if retry:
            self.history[-1].tries += 1
            self._queue = list(self._phase_retreat) + list(self._phase.waypoints)
        else:
            self.history.append(PhaseRecord(self._phase.name, t))
            self._queue = list(self._phase.waypoints)
        self._phase_retreat = list(self._phase.retreat)

    def _next_phase(self, t: float, x: np.ndarray) -> None:
        self._phase_index += 1
        if self._phase_index >= len(self._phases):
            self.finished, self.finished_at = True, t
            self._phase = None
            return
        self._start_phase(t, x, retry=False)

    def _phase_complete(self, t: float, x: np.ndarray) -> None:
        ph, key = self._phase, self._keys[self._phase_index]
        ok = ph.done is None or ph.done(x)
        record = self.history[-1]
        if ok and key in self.config.loops and key not in self._looped:
            self._looped.add(key)  # unsure: back out and do it again
            self._start_phase(t, x, retry=True)
            return
        if not ok and record.tries < self.config.max_tries:
            self._start_phase(t, x, retry=True)
            return
        record.succeeded = ok
        self._next_phase(t, x)

    def regrab(self, t: float, x: np.ndarray) -> None:
        """Let go short of the goal: take hold where the spindle is and seat it again."""
        q = self._target_of(np.r_[x[:3], 0.0])
        self._regrabs += 1
        self._segment = _Segment(t, 0.3, q, q, 0.0, 1.0, None, "take hold again")
        self._phases.append(seat)
        self._keys.append("seat")
        self._phase_index = len(self._phases) - 2
        self._phase = Phase("take hold again", [])
        self.history.append(PhaseRecord(self._phase.name, t))
        self._queue, self._pending = [], []
        self.finished, self.finished_at = False, None

    def step(self, t: float, x: np.ndarray, felt_force: float) -> None:
        """Reconsider at time ``t`` given the spindle's pose ``x`` and the felt force [N]."""
        if self._phase_index < 0:
            self._next_phase(t, x)
        s = self._segment
        if (s.until_force is not None and felt_force > s.until_force and t > s.t0 + 0.1
                and t < s.t0 + s.duration):
            held = self.command(t)[:3] - self.wander(t)[0]
            self._segment = s = _Segment(t, 0.0, held, held, s.g1, s.g1, None, s.note + " (felt)")
        if t < s.t0 + s.duration or self.finished:
            return
        if not self._pending:
            while not self._queue and not self.finished:
                self._phase_complete(t, x)
            if self.finished:
                return
            self._pending = self._expand(self._queue.pop(0), s.q1)
        q, duration, gain, until, note = self._pending.pop(0)
        self._segment = _Segment(t, duration, s.q1, q, s.g1, gain, until, note)


class Demonstrator(LeafSystem):
    """The :class:`Person` as a LeafSystem that drives the :class:`.hand.Hand`.

    Input ports
    -----------
    spindle_state : (8) true state; the person's sense of where the spindle is
    felt_wrench : (3) the wrench the spindle presses into the supports, as felt
    pm_state : (1) the rig's PM, read only by the experimenter to end the run

    Output ports
    ------------
    hand_command : (7) ``[q*, q̇*, grip]`` for the hand

    The run ends (``EventStatus.ReachedTermination``) once the let-go spindle has sat in
    the goal for ``config.goal_hold_s``.
    """

    def __init__(self, person: Person):
        super().__init__()
        self._config = person.config
        self._state_port = self.DeclareVectorInputPort(name="spindle_state", size=8)
        self._wrench_port = self.DeclareVectorInputPort(name="felt_wrench", size=3)
        self._pm_port = self.DeclareVectorInputPort(name="pm_state", size=1)
        self._person = self.DeclareAbstractState(AbstractValue.Make(person))
        self._goal_since = self.DeclareAbstractState(AbstractValue.Make(-1.0))
        self.DeclarePeriodicUnrestrictedUpdateEvent(period_sec=1.0 / person.config.rate, offset_sec=0.0,
                                                    update=self._update)
        self.DeclareVectorOutputPort(name="hand_command", size=HAND_COMMAND_SIZE, calc=self._calc)

    def person(self, context) -> Person:
        return context.get_abstract_state(self._person).get_value()

    def _update(self, context, state):
        t = context.get_time()
        person = self.person(context)
        x = self._state_port.Eval(context)[:4]
        felt = float(np.linalg.norm(self._wrench_port.Eval(context)[:2]))
        person.step(t, x, felt)
        status = EventStatus.Succeeded()
        since = context.get_abstract_state(self._goal_since).get_value()
        if person.finished:
            in_goal = int(round(self._pm_port.Eval(context)[0])) == GOAL_STATE
            if in_goal:
                since = t if since < 0 else since
                if t - since >= self._config.goal_hold_s:
                    status = EventStatus.ReachedTermination(self, "the let-go spindle sits in the goal")
            else:
                since = -1.0
                if t - person.finished_at > 1.0:
                    person.regrab(t, x)
        state.get_mutable_abstract_state(self._person).set_value(person)
        state.get_mutable_abstract_state(self._goal_since).set_value(since)
        return status

    def _calc(self, context, output):
        output.SetFromVector(self.person(context).command(context.get_time()))
