"""``ProcessMonitor``: the HDS's process monitor (thesis Fig. 2.3, §5.4.2) as a Drake LeafSystem.

Every ``1/rate`` s it reads one pose and wrench sample, updates its classifier and holds the
contact state it reports. On each change it also reports the thesis triple
``[γ, gl, ct]``: the new state, ``+1`` for a constraint gained or ``-1`` for one lost, and the
constraint's type (for a jump of several constraints, the net size change and the first
changed constraint's type).

Two classifiers:

- :class:`LearnedClassifier` (the default): the process monitor of the skill file
  (:class:`..learning.process_monitor.ProcessMonitorModel`) on the learned C-space;
- :class:`OracleClassifier`: the true geometry's contact oracle with the rig's debounce, for
  diagnosis (wire the true pose to its ``pose`` port); in the execution diagram it speaks the
  skill's words (:mod:`.skill_vocabulary`).

Input ports: ``pose`` (4: ``[y, z, θ, δ]`` [m, m, rad, m]), ``wrench`` (3: ``[Fy, Fz, T]``
[N, N, N m]), and, optionally, ``support_displacement`` (6: the online registration's
``[Δy, Δz, Δθ]`` of the left support then the right,
:mod:`.support_registration`): when connected, the learned classifier scores each C-surface,
and the data it was seen at, moved with its support's translation; and ``displacement_sigma``
(6: the registration's standard deviations of those, the same order): when connected, each
C-surface residual allows for its support's uncertain place
(:func:`..learning.process_monitor.effective_sigma`), so that before a support is registered
its C-surfaces are weak evidence and the force decides. Output ports:
``contact_state`` (1: state id), ``triple`` (abstract :class:`PMTriple`, the last change;
``None`` before the first); both depend on the system's state alone.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from ..learning.cspace import CSpaceModel
from ..learning.identification import label_type
from ..learning.process_monitor import ProcessMonitorModel
from . import timed


@dataclass(frozen=True)
class PMTriple:
    """One reported change: time [s], new state, ``gl`` (+1/-1), constraint type."""

    time: float
    state: int
    gl: int
    ct: str

    def __deepcopy__(self, memo) -> PMTriple:
        return self          # frozen, of immutable fields: the copy Drake makes at each update is itself


@dataclass(frozen=True)
class MonitorMemo:
    """The learned monitor's memory of a run: the averaging window's last poses ``X`` and wrenches
    ``W`` (tuples of ``(4,)`` and ``(3,)`` arrays) and the log belief ``(S,)``. Replaced at each
    sample, never changed, so the copy Drake makes of the abstract state at each update is itself."""

    X: tuple
    W: tuple
    belief: np.ndarray

    def __deepcopy__(self, memo) -> MonitorMemo:
        return self


class LearnedClassifier:
    """The learned process monitor, one sample at a time (causal average, then the filter).

    Stateless: the run's memory (the averaging window and the belief) is a memo that
    :meth:`start` creates and :meth:`push` returns anew, kept in the system's state.
    """

    def __init__(self, cspace: CSpaceModel, monitor: ProcessMonitorModel):
        self.cspace, self.monitor = cspace, monitor

    def start(self, state: int) -> MonitorMemo:
        return MonitorMemo((), (), self.monitor.initial_belief(state))

    def push(self, memo, x, w, shift: dict | None = None, shift_sigma: dict | None = None):
        """``(new memo, reported state)`` after one sample; ``shift``: support name → its
        translation (2,) [m], ``shift_sigma`` → its standard deviations (2,) [m]
        (:meth:`..learning.process_monitor.ProcessMonitorModel.step`)."""
        n = self.monitor.window
        X = (memo.X + (np.array(x, dtype=float),))[-n:]
        W = (memo.W + (np.array(w, dtype=float),))[-n:]
        belief = self.monitor.step(self.cspace, memo.belief, np.mean(X, axis=0), np.mean(W, axis=0), shift,
                                    shift_sigma)
        return MonitorMemo(X, W, belief), int(self.monitor.states[int(np.argmax(belief))])

    def constraints(self, state: int) -> dict[str, str]:
        """Label → type of each constraint of ``state``."""
        return {lab: label_type(lab) for lab in self.cspace.states.get(state, [])}


class OracleClassifier:
    """The contact oracle of the true geometry with the rig's debounce (stateless, like the above).
    With a ``vocabulary`` (:class:`.skill_vocabulary.SkillVocabulary`) it reports each state as
    the skill names it (:meth:`~.skill_vocabulary.SkillVocabulary.report`)."""

    def __init__(self, oracle, debounce: int = 3, vocabulary=None):
        self.oracle, self.debounce, self.vocabulary = oracle, debounce, vocabulary

    def start(self, state: int):
        from ..task.oracle import Debouncer

        return Debouncer(self.oracle.contacts_of_state(state), self.debounce)

    def push(self, memo, x, w, shift: dict | None = None, shift_sigma: dict | None = None):
        """As :meth:`LearnedClassifier.push`; the truth needs no registration (``shift`` unused)."""
        memo = copy.deepcopy(memo)
        reported, _ = memo.push(self.oracle.active_contacts(np.asarray(x, dtype=float)))
        state = int(self.oracle.state_id(reported))
        return memo, state if self.vocabulary is None else self.vocabulary.report(state)

    def constraints(self, state: int) -> dict[str, str]:
        return {c: self.oracle.type_of(c) for c in self.oracle.contacts_of_state(state)}


def change_triple(time: float, before: dict[str, str], after: dict[str, str], state: int) -> PMTriple:
    """The triple of a change between two constraint sets (label → type)."""
    gained, lost = sorted(set(after) - set(before)), sorted(set(before) - set(after))
    gl = 1 if len(after) > len(before) or (len(after) == len(before) and gained and not lost) else -1
    changed = (gained if gl > 0 else lost) or gained or lost
    return PMTriple(time, state, gl, after[changed[0]] if changed and changed[0] in after
                    else (before[changed[0]] if changed else ""))


class ProcessMonitor(LeafSystem):
    """See the module docstring.

    Parameters
    ----------
    classifier : LearnedClassifier or OracleClassifier
    start_state : int
        Where every run starts (the free state).
    rate : float [Hz]
        Sample rate (the pose sensor's, 120 Hz).
    """

    def __init__(self, classifier, start_state: int, rate: float = 120.0):
        super().__init__()
        self._classifier_param = self.DeclareAbstractParameter(AbstractValue.Make(classifier))
        self._start = int(start_state)
        self._pose_port = self.DeclareVectorInputPort(name="pose", size=4)
        self._wrench_port = self.DeclareVectorInputPort(name="wrench", size=3)
        self._shift_port = self.DeclareVectorInputPort(name="support_displacement", size=6)
        self._sigma_port = self.DeclareVectorInputPort(name="displacement_sigma", size=6)
        self._state_index = self.DeclareAbstractState(AbstractValue.Make(self._start))
        self._memo_index = self.DeclareAbstractState(AbstractValue.Make(classifier.start(self._start)))
        self._triple_index = self.DeclareAbstractState(AbstractValue.Make((None,)))
        self.DeclareInitializationUnrestrictedUpdateEvent(self._initialise)
        self.DeclarePeriodicUnrestrictedUpdateEvent(period_sec=1.0 / rate, offset_sec=0.0, update=self._sample)
        own = {self.all_state_ticket()}
        self.DeclareVectorOutputPort(name="contact_state", size=1, calc=self._calc_state, prerequisites_of_calc=own)
        self.DeclareAbstractOutputPort("triple", lambda: AbstractValue.Make((None,)), self._calc_triple,
                                       prerequisites_of_calc=own)

    @classmethod
    def learned(cls, cspace: CSpaceModel, monitor: ProcessMonitorModel, rate: float = 120.0) -> ProcessMonitor:
        return cls(LearnedClassifier(cspace, monitor), cspace.free_state, rate)

    @classmethod
    def oracle(cls, oracle, start_state: int, debounce: int = 3, rate: float = 120.0,
               vocabulary=None) -> ProcessMonitor:
        return cls(OracleClassifier(oracle, debounce, vocabulary), start_state, rate)

    def _classifier(self, context):
        return context.get_abstract_parameter(self._classifier_param).get_value()

    def _initialise(self, context, state):
        state.get_mutable_abstract_state(self._memo_index).set_value(self._classifier(context).start(self._start))
        state.get_mutable_abstract_state(self._state_index).set_value(self._start)
        state.get_mutable_abstract_state(self._triple_index).set_value((None,))

    @timed
    def _sample(self, context, state):
        classifier = self._classifier(context)
        before = context.get_abstract_state(self._state_index).get_value()
        shift = None
        if self._shift_port.HasValue(context):
            v = self._shift_port.Eval(context)
            shift = {"left_support": v[0:2], "right_support": v[3:5]}
        sigma = None
        if self._sigma_port.HasValue(context):
            v = self._sigma_port.Eval(context)
            sigma = {"left_support": v[0:2], "right_support": v[3:5]}
        memo, now = classifier.push(context.get_abstract_state(self._memo_index).get_value(),
                                    self._pose_port.Eval(context), self._wrench_port.Eval(context), shift, sigma)
        state.get_mutable_abstract_state(self._memo_index).set_value(memo)
        if now != before:
            triple = change_triple(context.get_time(), classifier.constraints(before), classifier.constraints(now), now)
            state.get_mutable_abstract_state(self._triple_index).set_value((triple,))
        state.get_mutable_abstract_state(self._state_index).set_value(now)

    @timed
    def _calc_state(self, context, output: BasicVector):
        output.SetFromVector([float(context.get_abstract_state(self._state_index).get_value())])

    @timed
    def _calc_triple(self, context, output):
        output.set_value(context.get_abstract_state(self._triple_index).get_value())
