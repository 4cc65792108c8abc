"""Property tests: a mutated skill or trial file loads cleanly or raises InputError, never anything else.

The mutators (byte flips, truncation, spliced spans, JSON-aware value swaps, NaN and 1e400, deep
nesting, wrapping, ...) are benchmarks/fuzz_mutators.py's, shared with a long fuzzing campaign;
the strategies here choose among them and draw their seeds, or, JSON-aware, draw a path into the
document and what to put there. The loaders run in-process on temporary files, and a clean load
is used a little (re-serialised, its routes looked up, one monitor step), so that "loaded" means
usable. The seeds are the session's learned skill cut down to a few points per command
(:func:`fuzz_mutators.small_skill`) and a trials file made for it (:func:`fuzz_mutators.trials_document`).

Run with ``--hypothesis-show-statistics`` to see how many examples loaded and how many were refused.
"""

import copy
import json
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, currently_in_test_context, event, given, settings
from hypothesis import strategies as st

from pbd_drake.errors import InputError
from pbd_drake.jsonfile import parse_json
from pbd_drake.learning.command_set import CommandSet
from pbd_drake.learning.cspace import CSpaceModel
from pbd_drake.learning.process_monitor import ProcessMonitorModel
from pbd_drake.learning.skill import Skill
from pbd_drake.learning.strategy import Automaton

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))   # not a package
import fuzz_mutators as fm

FUZZ = settings(max_examples=100, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])


@pytest.fixture(scope="module")
def seeds(learned, tmp_path_factory):
    path, _, _ = learned
    skill = fm.small_skill(json.loads(path.read_text()))
    Skill.from_dict(skill)   # the seed itself must load
    trials = fm.trials_document(skill)
    return {"skill": skill, "trials": trials, "dir": tmp_path_factory.mktemp("fuzz"),
            "skill_bytes": json.dumps(skill).encode(), "trials_bytes": json.dumps(trials, indent=1).encode()}


def outcome(load, *args) -> str:
    """Run a loader: ``"loaded"`` or ``"refused"`` (an InputError); any other exception fails the test."""
    try:
        load(*args)
    except InputError as exc:
        assert exc.source, f"an InputError without a file: {exc}"
        result = f"refused: {exc.field.split('.')[0].split('[')[0] if exc.field else '(whole file)'}"
    else:
        result = "loaded"
    if currently_in_test_context():
        event(result)
    return result.split(":")[0]


def written(seeds, name: str, data: bytes) -> Path:
    path = seeds["dir"] / name
    path.write_bytes(data)
    return path


def use_skill(skill: Skill, strict: bool = True) -> None:
    """What a clean load must allow: writing it back, every route, one process-monitor step."""
    json.dumps(skill.to_dict(), allow_nan=not strict)
    for name in skill.routes:
        skill.weights_of(name)
    c = next(iter(skill.commands.commands.values()), None)
    x = c.position.X[0] if c is not None else np.zeros(4)
    belief = skill.process_monitor.initial_belief(skill.cspace.free_state)
    skill.process_monitor.step(skill.cspace, belief, x, np.zeros(3))


def load_skill_file(path: Path) -> None:
    use_skill(Skill.load(path))


def load_trials_file(path: Path) -> None:
    from pbd_drake.commands.report import check_trials_presets, read_trials
    from pbd_drake.evaluation.report import table_5_2

    d = read_trials(path)
    check_trials_presets(path, d)
    table_5_2([d], {}, {"automaton": {"start": 2}, "presets": {}, "commands": []})


# ----- strategies -------------------------------------------------------------------------

mutator_runs = st.tuples(st.lists(st.sampled_from(sorted(fm.MUTATORS)), min_size=1, max_size=3),
                         st.integers(0, 2 ** 32 - 1))

scalars = st.one_of(st.none(), st.booleans(), st.integers(-(10 ** 6), 10 ** 6),
                    st.sampled_from([2 ** 63, -(2 ** 63) - 1, 10 ** 100, 0, -1, 1e-320, 1e308]),
                    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=6))
values = st.recursive(scalars, lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=4), inner,
                                                                                            max_size=3), max_leaves=6)


@st.composite
def edited_document(draw, doc):
    """``doc`` with one node (a path drawn level by level) deleted, replaced, wrapped, or given a key."""
    doc = copy.deepcopy(doc)
    path, node = [], doc
    while isinstance(node, (dict, list)) and node and draw(st.integers(0, 9)) < 8:
        key = draw(st.sampled_from(sorted(node))) if isinstance(node, dict) else draw(st.integers(0, len(node) - 1))
        path.append(key)
        node = node[key]
    parent = doc
    for key in path[:-1]:
        parent = parent[key]
    how = draw(st.sampled_from(["replace", "delete", "wrap", "add key"]))
    if not path:
        return [doc] if how == "wrap" else draw(values) if how == "replace" else doc
    if how == "delete":
        del parent[path[-1]]
    elif how == "wrap":
        parent[path[-1]] = [node]
    elif how == "add key" and isinstance(node, dict):
        node[draw(st.text(max_size=6))] = draw(values)
    else:
        parent[path[-1]] = draw(values)
    return doc


# ----- the skill file -----------------------------------------------------------------------

@FUZZ
@given(run=mutator_runs)
def test_a_mutated_skill_file_loads_or_is_refused(seeds, run):
    names, seed = run
    rng = np.random.default_rng(seed)
    data = seeds["skill_bytes"]
    for name in names:
        data = fm.MUTATORS[name](data, rng)
    outcome(load_skill_file, written(seeds, "skill.json", data))


@FUZZ
@given(data=st.data())
def test_a_skill_document_edited_anywhere_loads_or_is_refused(seeds, data):
    """Through the file (strict JSON), and as a dict handed to from_dict (NaN and inf get through)."""
    doc = data.draw(edited_document(seeds["skill"]))
    text = json.dumps(doc, allow_nan=True).encode()
    outcome(load_skill_file, written(seeds, "skill.json", text))

    def from_dict():
        use_skill(Skill.from_dict(doc, source="(dict)"), strict=False)

    outcome(from_dict)


@FUZZ
@given(part=st.sampled_from(["cspace", "commands", "automaton", "process_monitor"]), data=st.data())
def test_each_part_of_a_skill_loads_alone_or_is_refused(seeds, part, data):
    """The parts' own loaders, without the skill's net for unexpected errors."""
    doc = data.draw(edited_document(seeds["skill"][part]))
    if part == "cspace":
        outcome(CSpaceModel.load, written(seeds, "cspace.json", json.dumps(doc, allow_nan=True).encode()))
    elif part == "commands":
        outcome(CommandSet.load, written(seeds, "commands.json", json.dumps(doc, allow_nan=True).encode()))
    load = {"cspace": CSpaceModel.from_dict, "commands": CommandSet.from_dict, "automaton": Automaton.from_dict,
            "process_monitor": ProcessMonitorModel.from_dict}[part]
    outcome(load, doc, "(part)")


@FUZZ
@given(part=st.sampled_from(["cspace", "commands", "automaton", "process_monitor"]), run=mutator_runs)
def test_each_part_of_a_skill_mutated_as_bytes_loads_alone_or_is_refused(seeds, part, run):
    names, seed = run
    rng = np.random.default_rng(seed)
    data = json.dumps(seeds["skill"][part]).encode()
    for name in names:
        data = fm.MUTATORS[name](data, rng)
    load = {"cspace": CSpaceModel.from_dict, "commands": CommandSet.from_dict, "automaton": Automaton.from_dict,
            "process_monitor": ProcessMonitorModel.from_dict}[part]
    outcome(lambda: load(parse_json(data.decode("utf-8", "replace"), "(part)"), "(part)"))


# ----- the trials file ----------------------------------------------------------------------

@FUZZ
@given(run=mutator_runs)
def test_a_mutated_trials_file_loads_or_is_refused(seeds, run):
    names, seed = run
    rng = np.random.default_rng(seed)
    data = seeds["trials_bytes"]
    for name in names:
        data = fm.MUTATORS[name](data, rng)
    outcome(load_trials_file, written(seeds, "trials.json", data))


@FUZZ
@given(data=st.data())
def test_a_trials_document_edited_anywhere_loads_or_is_refused(seeds, data):
    doc = data.draw(edited_document(seeds["trials"]))
    outcome(load_trials_file, written(seeds, "trials.json", json.dumps(doc, allow_nan=True).encode()))


# ----- the mutators themselves --------------------------------------------------------------

def test_the_seeds_load_and_every_mutator_changes_something(seeds):
    assert outcome(load_skill_file, written(seeds, "skill.json", seeds["skill_bytes"])) == "loaded"
    assert outcome(load_trials_file, written(seeds, "trials.json", seeds["trials_bytes"])) == "loaded"
    rng = np.random.default_rng(0)
    for name, mutator in fm.MUTATORS.items():
        assert any(mutator(seeds["skill_bytes"], rng) != seeds["skill_bytes"] for _ in range(20)), name
    assert fm.mutate(b"not json", rng, names=fm.JSON_MUTATORS) == b"not json"   # unparsable: unchanged
    special = [fm.MUTATORS["special_number"](b'{"a": [1, 2]}', rng) for _ in range(200)]
    for literal in (b"NaN", b"Infinity", b"1e400", b"9" * 150):   # literals strict JSON refuses
        assert any(literal in s for s in special), literal
