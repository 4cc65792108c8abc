"""``SkillVocabulary``: the true geometry's contact states in a learned skill's words, for the oracle
process monitor.

The oracle (:class:`..task.oracle.ContactOracle`) names every contact state of the true
geometry, demonstrated or not; the skill knows only the states it learned, each a set of learned
constraint labels (``CSpaceModel.states``, keyed by the oracle's ids of the demonstrations' PM
states, so that each learned state's true contacts are known too). In a displaced world the
spindle meets formations nobody demonstrated: the goal with a body vertex brushing a rebate's
wall besides, or the next state's contacts and the head's edge on a lip. A learned monitor can
only name those in the skill's states; an oracle that names them in the truth's leaves the
discrete event controller with states it knows nothing of, and the run ends "unexpected state"
where recognition, not control, failed. The oracle monitor measures the controller and the
registration alone, so it speaks the skill's words:

- a state holding the goal's contacts is the goal, as the scoring counts it
  (:func:`..execution.run.in_goal_formation`: in a world a fixture's half-degree off, the goal
  formation may hold one more contact);
- a true contact no learned state holds has no word (nothing was learned of it): a state whose
  other contacts are a learned state's is reported as that state (:meth:`SkillVocabulary.report`);
- any other state keeps its true id, and the controller reads it as the learned labels of every
  learned state made of some of its contacts (:meth:`SkillVocabulary.decode`): e.g. the next
  state's contacts and one more is a state that contains the next one's, a brush. (One true
  contact may carry different learned labels in different states, as the identification of
  Chapter 3 labels C-surfaces, not contacts: so the words come from whole states.)

The true contacts are the oracle's, which is ground truth: this serves the oracle monitor alone,
never the learned one.
"""

from __future__ import annotations

from ..task.oracle import GOAL_STATE


class SkillVocabulary:
    """The ``oracle``'s states in the words of ``learned_sets`` (state id → learned constraint
    labels, ``CSpaceModel.states``); see the module docstring.

    Attributes
    ----------
    known : frozenset of str
        The true contacts of the learned states, together.
    """

    def __init__(self, oracle, learned_sets: dict):
        self.oracle = oracle
        self.learned = {int(state): frozenset(labels) for state, labels in learned_sets.items()}
        self.truth = {state: oracle.contacts_of_state(state) for state in self.learned}
        self.known = frozenset().union(*self.truth.values())
        self._by_truth = {contacts: state for state, contacts in self.truth.items()}

    def report(self, state: int) -> int:
        """``state`` as the skill names it: itself when the skill learned it; the goal when it holds
        the goal's contacts; the learned state whose true contacts are its contacts that have
        words (some: a contact without one is not the free state); else ``state``."""
        if state in self.learned:
            return state
        contacts = self.oracle.contacts_of_state(state)
        if GOAL_STATE in self.learned and self.oracle.goal <= contacts:
            return GOAL_STATE
        worded = contacts & self.known
        return self._by_truth.get(worded, state) if worded else state   # never the free state for a contact

    def decode(self, state: int) -> frozenset | None:
        """The learned labels of ``state`` as :meth:`report` gives it: a learned state's set, or
        those of every learned state made of some of its contacts; ``None`` for a contact state
        with no such learned state."""
        if state in self.learned:
            return self.learned[state]
        contacts = self.oracle.contacts_of_state(state)
        words = frozenset().union(*(self.learned[s] for s, truth in self.truth.items() if truth and truth <= contacts))
        return words if words or not contacts else None
