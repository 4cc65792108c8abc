"""The oracle monitor in the skill's words (`systems/skill_vocabulary.py`) and the controller's
`StateSets`, which read the sets of states the skill never learned."""

import pytest

from pbd_drake.execution.config import ExecutionConfig
from pbd_drake.execution.diagram import MakeExecutionDiagram
from pbd_drake.learning.skill import Skill

from pbd_drake.systems.controller_config import ControllerConfig
from pbd_drake.systems.skill_vocabulary import SkillVocabulary
from pbd_drake.systems.state_relations import StateRelations, StateSets
from pbd_drake.task.oracle import FREE_STATE, GOAL_STATE


@pytest.fixture(scope="module")
def oracle(task):
    return task.oracle


@pytest.fixture(scope="module")
def sets_of(oracle):
    """A skill's states, keyed by the oracle's ids of their true contacts, with learned labels
    that are not the true ones (``j-2`` is ``hev-1`` alone and ``hev-3`` in the goal, as the
    identification labels C-surfaces, not contacts)."""
    sid = oracle.state_id
    return {FREE_STATE: [], sid({"a-11"}): ["hve-2"], sid({"b-11"}): ["hve-1"], sid({"j-2"}): ["hev-1"],
            sid({"a-11", "b-11"}): ["hve-1", "hve-2"], GOAL_STATE: ["bve-3", "bve-4", "hev-3", "hve-2"],
            sid({"a-11", "g-23"}): ["bve-4", "hve-2"]}


def test_a_state_of_learned_contacts_and_one_more_reads_as_containing_them(oracle, sets_of):
    words = SkillVocabulary(oracle, sets_of)
    now = oracle.state_id({"a-11", "b-11", "j-2"})              # the next state's contacts and a lip
    assert words.report(now) == now                               # no learned state is that
    assert words.decode(now) == {"hve-1", "hve-2", "hev-1"}        # the labels of its learned parts
    sets = StateSets(sets_of, words.decode)
    after = oracle.state_id({"a-11", "b-11"})
    assert StateRelations(sets, ControllerConfig()).contains(now, after, [FREE_STATE, after, GOAL_STATE])
    assert sets[after] == {"hve-1", "hve-2"}                      # a learned state reads as it was learned


def test_contacts_without_a_word_are_not_reported_and_the_goal_may_hold_one_more(oracle, sets_of):
    words = SkillVocabulary(oracle, sets_of)
    assert "w-7" not in words.known
    assert words.report(oracle.state_id({"a-11", "w-7"})) == oracle.state_id({"a-11"})
    assert words.report(oracle.state_id(oracle.goal | {"w-7"})) == GOAL_STATE
    assert words.report(oracle.state_id(oracle.goal | {"g-22"})) == GOAL_STATE       # as the scoring counts it
    for state in sets_of:
        assert words.report(state) == state and words.decode(state) == frozenset(sets_of[state])


def test_a_state_with_no_learned_part_stays_unknown_to_the_controller(oracle, sets_of):
    words = SkillVocabulary(oracle, sets_of)
    stranger = oracle.state_id({"b-9", "j-1"})
    assert words.decode(stranger) is None and words.report(stranger) == stranger
    sets = StateSets(sets_of, words.decode)
    assert stranger not in sets and sets.get(stranger) is None
    with pytest.raises(KeyError):
        sets[stranger]
    plain = StateSets(sets_of)                                   # without a decoder: the learned states only
    assert oracle.state_id({"a-11", "b-11", "j-2"}) not in plain and FREE_STATE in plain


def test_the_execution_diagrams_oracle_monitor_and_its_controller_speak_the_skills_words(task, learned):
    skill = Skill.load(learned[0])
    for monitor in ("oracle", "learned"):
        cell = MakeExecutionDiagram(task, skill, ExecutionConfig(monitor=monitor))
        context = cell.diagram.CreateDefaultContext()
        pm = cell.systems["process_monitor"]
        classifier = pm._classifier(pm.GetMyContextFromRoot(context))
        sets = cell.systems["discrete_event_controller"]._sets
        if monitor == "learned":                                 # the learned monitor knows the skill's states only
            assert not hasattr(classifier, "vocabulary") and sets.decode is None
            continue
        words = classifier.vocabulary                           # (the context's copy of the monitor's)
        assert isinstance(words, SkillVocabulary) and sets.decode is not None
        brush = task.oracle.state_id({"a-11", "b-11", "j-2"})    # the skill's 258 and the head's edge on the lip
        assert sets.get(brush) == words.decode(brush) and sets[258] < sets[brush]
        assert words.report(task.oracle.state_id(task.oracle.goal | {"w-7"})) == GOAL_STATE
