"""Every JSON file a user can hand pbd-drake loads cleanly or gives one line naming the file and the field.

One regression test per defect the loaders had: numbers that overflow or are not finite, out of
range fields, a skill without its geometry's hash, an automaton that drops an area, errors that
named no file, malformed nested parts, unknown saved parameters, bad trial files. The skill to
mutate is the one the session's ``learned`` fixture learns (tests/conftest.py).
"""

import copy
import json
import math
import re
import sys
from pathlib import Path

import pytest

from pbd_drake.cli import main
from pbd_drake.errors import InputError
from pbd_drake.learning.command_set import CommandSet
from pbd_drake.learning.cspace import CSpaceModel
from pbd_drake.learning.process_monitor import ProcessMonitorModel
from pbd_drake.learning.skill import Skill
from pbd_drake.learning.strategy import Automaton

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))   # not a package
from fuzz_mutators import trials_document


@pytest.fixture(scope="module")
def good(learned):
    """The learned skill's document (a fresh deep copy per use: ``copy.deepcopy(good)``)."""
    path, _, _ = learned
    return json.loads(path.read_text())


def edited(good, edit):
    d = copy.deepcopy(good)
    edit(d)
    return d


def save(tmp_path, d, name="bad.json", allow_nan=False):
    path = tmp_path / name
    path.write_text(json.dumps(d, allow_nan=allow_nan))
    return path


def one_line_error(capsys, argv) -> str:
    """Run the CLI in-process; it must exit 2 with exactly one line on stderr and nothing on stdout."""
    code = main(argv)
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("pbd-drake: error: "), err
    assert "Traceback" not in err and out == ""
    return lines[0]


def refused_by_execute(capsys, tmp_path, d, allow_nan=False) -> str:
    path = save(tmp_path, d, allow_nan=allow_nan)
    line = one_line_error(capsys, ["execute", "--skill", str(path), "--max-duration", "0.2"])
    assert f"pbd-drake: error: {path}: " in line
    return line


def test_the_learned_skill_still_loads_with_every_check(learned, good, task):
    path, _, _ = learned
    skill = Skill.load(path, geometry_sha256=task.geometry.sha256)
    assert skill.to_dict() == good
    again = Skill.from_dict(skill.to_dict(), source="again", geometry_sha256=task.geometry.sha256)
    assert again == skill


# ----- numbers that do not fit: 1e400, inf, 10**200 -------------------------------------

def test_1e400_in_a_file_is_one_line_naming_the_file(capsys, tmp_path, good):
    text = json.dumps(good).replace('"samples": ', '"samples": 1e400, "was": ', 1)
    path = tmp_path / "huge.json"
    path.write_text(text)
    line = one_line_error(capsys, ["execute", "--skill", str(path), "--max-duration", "0.2"])
    assert f"{path}: not valid JSON" in line and "out of range" in line


@pytest.mark.parametrize("where, edit, field", [
    ("commands", lambda d: d["commands"][0]["origin"][0].__setitem__(0, math.inf), r"commands\[0\]\.origin"),
    ("commands", lambda d: d["commands"][0].update(state=math.inf), r"commands\[0\]\.state"),
    ("commands", lambda d: d["commands"][0].update(outgoing=10 ** 200), r"commands\[0\]\.outgoing"),
    ("automaton", lambda d: d["arcs"][0].update(count=math.inf), r"arcs\[0\]\.count"),
    ("automaton", lambda d: d["arcs"][0].update(source=-math.inf), r"arcs\[0\]\.source"),
    ("cspace", lambda d: d["constraints"][0].update(samples=math.inf), r"constraints\[0\]\.samples"),
    ("cspace", lambda d: d["constraints"][0]["states"].append(math.inf), r"constraints\[0\]\.states\[\d+\]"),
    ("cspace", lambda d: d.update(free_state=math.inf), "free_state"),
])
def test_from_dict_refuses_numbers_that_do_not_fit(good, where, edit, field):
    """``int(inf)`` raised OverflowError (a traceback); the from_dicts check numbers whatever the caller."""
    load = {"commands": CommandSet.from_dict, "automaton": Automaton.from_dict, "cspace": CSpaceModel.from_dict}
    d = copy.deepcopy(good[where])
    edit(d)
    with pytest.raises(InputError, match=f"^here: {field}: "):
        load[where](d, source="here")


def test_a_skill_path_state_of_inf_names_its_field(good):
    d = edited(good, lambda d: d["presets"]["time"]["path"].__setitem__(1, math.inf))
    with pytest.raises(InputError, match=r"^s\.json: presets\.time\.path\[1\]: expected an integer"):
        Skill.from_dict(d, source="s.json")


# ----- NaN and ranges in the C-space model and the process monitor -------------------------

def test_nan_in_a_c_surface_parameter_is_refused(capsys, tmp_path, good):
    d = edited(good, lambda d: d["cspace"]["constraints"][3]["params"].update(b=math.nan))
    with pytest.raises(InputError, match=r"cspace\.constraints\[3\]\.params\.b: must be finite"):
        Skill.from_dict(d, source="s.json")
    line = refused_by_execute(capsys, tmp_path, d, allow_nan=True)   # the file's NaN: strict JSON
    assert "NaN is not a number JSON allows" in line


@pytest.mark.parametrize("edit, message", [
    (lambda c: c.update(rmse=-1e-4), r"constraints\[3\]\.rmse: must be ≥ 0"),
    (lambda c: c.update(samples=12.5), r"constraints\[3\]\.samples: expected an integer"),
    (lambda c: c.update(samples=-1), r"constraints\[3\]\.samples: must be ≥ 0"),
    (lambda c: c.update(conditioning="0.1"), r"constraints\[3\]\.conditioning: expected a number"),
    (lambda c: c["params"].update(e=0.5, f=0.5), r"constraints\[3\]\.params: \(e, f\) must be a unit normal"),
    (lambda c: c.update(type="xyz"), r"constraints\[3\]\.type: unknown constraint type"),
    (lambda c: c.update(type="hve" if c["type"] != "hve" else "bve"), r"constraints\[3\]\.label: a .* label"),
])
def test_c_surface_fields_must_be_in_range(good, edit, message):
    d = copy.deepcopy(good["cspace"])
    edit(d["constraints"][3])
    with pytest.raises(InputError, match=message):
        CSpaceModel.from_dict(d, source="m.json")


def test_characteristic_length_must_be_positive(good):
    for value in (0.0, -0.09):
        d = edited(good, lambda d, value=value: d["cspace"].update(characteristic_length=value))
        with pytest.raises(InputError, match=r"s\.json: cspace\.characteristic_length: must be > 0"):
            Skill.from_dict(d, source="s.json")


def test_nan_in_the_monitors_weights_is_refused(capsys, tmp_path, good):
    """A NaN θ loaded, and the monitor then reported the goal at 0.058 s."""
    d = edited(good, lambda d: d["process_monitor"]["theta"].__setitem__(2, math.nan))
    with pytest.raises(InputError, match=r"process_monitor\.theta: not finite at index \[2\]"):
        Skill.from_dict(d, source="s.json")
    refused_by_execute(capsys, tmp_path, d, allow_nan=True)


@pytest.mark.parametrize("key, value, message", [
    ("window", 0, "window: must be ≥ 1, got 0"),          # X[-0:] kept the whole history
    ("window", 2.5, "window: expected an integer"),
    ("switch_rate", 0.0, "switch_rate: must be > 0"),
    ("switch_rate", 1.5, "switch_rate: must be ≤ 1"),
    ("wrench_noise", [0.05, -0.05, 0.002], "wrench_noise: noise levels must be non-negative"),
    ("wrench_noise", [0.05, 0.05], r"wrench_noise: expected shape \(3\)"),
    ("states", [], "states: expected the candidate states"),
    ("events", [[2, 13, 5]], r"events\[0\]: expected an event"),
    ("support", {"hve-1": [[0.0, 0.0, math.nan, 0.0]]}, "support.hve-1: not finite"),
])
def test_monitor_fields_must_be_in_range(capsys, tmp_path, good, key, value, message):
    d = edited(good, lambda d: d["process_monitor"].update({key: value}))
    with pytest.raises(InputError, match=f"s\\.json: process_monitor\\.{message}"):
        Skill.from_dict(d, source="s.json")
    if key == "window":
        assert message in refused_by_execute(capsys, tmp_path, d)


def test_the_monitors_states_must_be_the_models(good):
    d = edited(good, lambda d: d["process_monitor"]["states"].append(987654321))
    with pytest.raises(InputError, match=r"process_monitor\.states: the monitor's states must be the C-space"):
        Skill.from_dict(d, source="s.json")


# ----- commands -------------------------------------------------------------------------

def test_nan_in_a_commands_p_is_refused_at_load(capsys, tmp_path, good):
    """It loaded, and Drake failed later in execution/arm.py."""
    d = edited(good, lambda d: d["commands"]["commands"][2]["P"][5].__setitem__(1, math.nan))
    with pytest.raises(InputError, match=r"s\.json: commands\.commands\[2\]\.P: not finite at index \[5, 1\]"):
        Skill.from_dict(d, source="s.json")
    refused_by_execute(capsys, tmp_path, d, allow_nan=True)


@pytest.mark.parametrize("key, value, message", [
    ("F", "row", r"F: expected an array of numbers"),
    ("F", [[0.0, 0.0]], r"F: expected shape \(\d+, 3\)"),
    ("lift", [0.0, math.nan, 0.0], r"lift: not finite"),
    ("lift", [0.0, 0.0], r"lift: expected shape \(3\)"),
    ("measured", [[math.inf, 0, 0]], r"measured: expected shape"),
    ("kind", "xyz", r"kind: expected \d+ kinds"),
    ("demonstrated", "yes", r"demonstrated: expected true or false"),
    ("length", -1.0, r"length: must be ≥ 0"),
    ("incoming", "start", r"incoming: expected an integer"),
])
def test_command_fields_must_be_finite_and_in_range(good, key, value, message):
    d = copy.deepcopy(good["commands"])
    d["commands"][0][key] = value
    with pytest.raises(InputError, match=r"c\.json: commands\[0\]\." + message):
        CommandSet.from_dict(d, source="c.json")


def test_measured_and_projected_may_be_null_but_not_infinite(good):
    d = copy.deepcopy(good["commands"])
    n = len(d["commands"][0]["P"])
    d["commands"][0]["measured"] = [[None, None, None]] * n
    assert CommandSet.from_dict(d).commands  # null: no demonstrated wrench there, by design
    d["commands"][0]["projected"] = [[math.inf, 0.0, 0.0]] * n
    with pytest.raises(InputError, match=r"commands\[0\]\.projected: not finite"):
        CommandSet.from_dict(d)


@pytest.mark.parametrize("part, edit, message", [
    ("position_parameters", lambda p: p.update(speed=2.0), r"position_parameters\.speed: unknown parameter"),
    ("force_parameters", lambda p: p.update(width=3), r"force_parameters\.width: unknown parameter"),
    ("position_parameters", lambda p: p.update(step=0.0), r"position_parameters\.step: must be > 0"),
    ("position_parameters", lambda p: p.update(md_factor=-3.0), r"position_parameters\.md_factor: must be ≥ 0"),
    ("position_parameters", lambda p: p.update(points_per_region=2.5),
     r"position_parameters\.points_per_region: expected an integer"),
    ("position_parameters", lambda p: p.update(clear_ends=1), r"position_parameters\.clear_ends: expected true"),
    ("position_parameters", lambda p: p.update(mcd_d="auto"), r"position_parameters\.mcd_d: expected a number"),
    ("force_parameters", lambda p: p.update(window=0), r"force_parameters\.window: must be ≥ 1"),
    ("force_parameters", lambda p: p.update(repeats=-1), r"force_parameters\.repeats: must be ≥ 0"),
])
def test_saved_parameters_are_known_finite_and_in_range(good, part, edit, message):
    """``PositionParameters(**saved)`` raised TypeError on an unknown key and took any value."""
    d = edited(good, lambda d: edit(d["commands"][part]))
    with pytest.raises(InputError, match=r"^s\.json: commands\." + message):
        Skill.from_dict(d, source="s.json")


def test_an_older_file_without_some_parameters_takes_their_defaults(good):
    d = copy.deepcopy(good["commands"])
    del d["position_parameters"]["clearance_penalty"], d["force_parameters"]["repeats"]
    c = CommandSet.from_dict(d)
    assert c.position_parameters.clearance_penalty == 1.0 and c.force_parameters.repeats == 3


# ----- provenance -----------------------------------------------------------------------

@pytest.mark.parametrize("sha", [None, "", "0" * 63, "g" * 64, 12])
def test_the_geometry_hash_is_required(capsys, tmp_path, good, sha):
    """``geometry_sha256: null`` skipped the geometry check: a skill ran on another geometry."""
    d = edited(good, lambda d: d["provenance"].update(geometry_sha256=sha))
    line = refused_by_execute(capsys, tmp_path, d)
    assert "provenance.geometry_sha256: expected the sha256 of the geometry" in line


# ----- the automaton --------------------------------------------------------------------

def test_an_automaton_without_dofs_is_refused_not_left_without_reliability(capsys, tmp_path, good):
    d = edited(good, lambda d: d["automaton"].update(dofs={}))
    line = refused_by_execute(capsys, tmp_path, d)
    assert "automaton.dofs: the reliability area needs the DOF of every state an event leaves" in line


@pytest.mark.parametrize("edit, message", [
    (lambda a: a.update(areas=["time", "speed"]), r"automaton\.areas: unknown area 'speed'"),
    (lambda a: a.update(areas=["time", "effort", "demonstrations"]), r"automaton\.areas: areas .* are not those"),
    (lambda a: a["arcs"][0].update(count=-2), r"automaton\.arcs\[0\]\.count: must be ≥ 1"),
    (lambda a: a["arcs"][0]["lengths"].__setitem__(0, -0.1), r"automaton\.arcs\[0\]\.lengths\[0\]: must be ≥ 0"),
    (lambda a: a["arcs"][0]["lengths"].pop(), r"automaton\.arcs\[0\]\.lengths: expected a list of lengths, one per"),
    (lambda a: a["arcs"][1].update(source=a["arcs"][0]["source"], target=a["arcs"][0]["target"]),
     r"automaton\.arcs\[1\]: event .* is given twice"),
    (lambda a: a.update(arcs=[]), r"automaton\.arcs: no event"),
    (lambda a: a.update(task_dof=10 ** 6), r"automaton\.task_dof: must be ≤ 16"),
    (lambda a: a["dofs"].update({"2": 7}), r"automaton\.dofs\.2: must be ≤ 4"),
    (lambda a: a["dofs"].update({"two": 1}), r"automaton\.dofs\.two: expected a state id"),
])
def test_automaton_fields_are_checked(good, edit, message):
    d = edited(good, lambda d: edit(d["automaton"]))
    with pytest.raises(InputError, match=r"^s\.json: " + message):
        Skill.from_dict(d, source="s.json")


def test_a_skills_automaton_error_names_the_file(capsys, tmp_path, good):
    """``Automaton.from_dict(d["automaton"])`` had no source: its errors named no file."""
    d = edited(good, lambda d: d["automaton"]["arcs"][2].update(count="six"))
    line = refused_by_execute(capsys, tmp_path, d)
    assert line.endswith("automaton.arcs[2].count: expected an integer, got str")


@pytest.mark.parametrize("edit, field", [
    (lambda d: d["cspace"]["constraints"][3]["params"].update(b="0.1"), r"cspace\.constraints\[3\]\.params\.b"),
    (lambda d: d["commands"]["commands"][2].update(P=[[0.0, 0.0, 0.0, 0.0], [1.0]]), r"commands\.commands\[2\]\.P"),
    (lambda d: d["automaton"].update(start="2"), r"automaton\.start"),
    (lambda d: d["process_monitor"].update(switch_rate=None), r"process_monitor\.switch_rate"),
    (lambda d: d["presets"]["even"]["weights"].update(time=-1.0), r"presets\.even\.weights\.time"),
    (lambda d: d.update(weights={"time": 0.0, "reliability": 0.0, "effort": 0.0, "demonstrations": 0.0}),
     r"weights"),
    (lambda d: d["presets"]["time"]["costs"].update(time=math.nan), r"presets\.time\.costs\.time"),
    (lambda d: d["presets"]["time"].update(path=[2, 13]), r"presets\.time\.path"),
])
def test_every_error_of_a_skill_names_the_file_and_a_dotted_field(good, edit, field):
    with pytest.raises(InputError, match=f"^skill\\.json: {field}: "):
        Skill.from_dict(edited(good, edit), source="skill.json")


# ----- malformed nesting: a list for an object, a string for a number, ... ---------------

@pytest.mark.parametrize("edit, field", [
    (lambda d: d.update(cspace=[]), "cspace"),
    (lambda d: d["cspace"].update(constraints={}), r"cspace\.constraints"),
    (lambda d: d["cspace"]["constraints"].__setitem__(0, "hve-1"), r"cspace\.constraints\[0\]"),
    (lambda d: d["cspace"]["constraints"][0].update(params=[1, 2, 3, 4, 5]), r"cspace\.constraints\[0\]\.params"),
    (lambda d: d["cspace"]["constraints"][0].pop("rmse"), r"cspace\.constraints\[0\]"),
    (lambda d: d["cspace"]["states"].update({"2": "hve-1"}), r"cspace\.states\.2"),
    (lambda d: d["commands"].update(commands={"0": {}}), r"commands\.commands"),
    (lambda d: d["commands"]["commands"].__setitem__(1, [1, 2]), r"commands\.commands\[1\]"),
    (lambda d: d["commands"].update(failures=[{"state": 2}]), r"commands\.failures\[0\]"),
    (lambda d: d["commands"].update(position_parameters=[3.0]), r"commands\.position_parameters"),
    (lambda d: d.update(automaton="A_D"), "automaton"),
    (lambda d: d["automaton"].update(arcs=[[2, 78, 6]]), r"automaton\.arcs\[0\]"),
    (lambda d: d["automaton"].update(dofs=[4, 3]), r"automaton\.dofs"),
    (lambda d: d["process_monitor"].update(support=[]), r"process_monitor\.support"),
    (lambda d: d["process_monitor"].update(features="residual"), r"process_monitor\.features"),
    (lambda d: d.update(presets=[]), "presets"),
    (lambda d: d["presets"].update(time=None), r"presets\.time"),
    (lambda d: d["presets"]["time"].update(weights=[1, 0, 0, 0]), r"presets\.time\.weights"),
    (lambda d: d.update(avoided="D1"), "avoided"),
    (lambda d: d["provenance"].update(recordings={"D1": "x"}), r"provenance\.recordings"),
    (lambda d: d.update(provenance=None), "provenance"),
])
def test_malformed_parts_are_input_errors_naming_the_part(good, edit, field):
    with pytest.raises(InputError, match=f"^s\\.json: {field}: "):
        Skill.from_dict(edited(good, edit), source="s.json")


def test_a_standalone_monitor_or_automaton_that_is_not_an_object(good):
    for load in (ProcessMonitorModel.from_dict, Automaton.from_dict, CSpaceModel.from_dict, CommandSet.from_dict):
        with pytest.raises(InputError, match="^x: "):
            load([1, 2], source="x")


# ----- trial files (evaluate --out, read by report --trials) -----------------------------

def test_trial_files_with_bad_fields_are_one_line_errors(capsys, tmp_path, good):
    base = trials_document(good)
    cases = [
        (lambda d: d["presets"]["time"].update(successes=5), r"presets\.time\.successes: must be ≤ 2"),
        (lambda d: d["presets"]["time"].update(trials=0), r"presets\.time\.trials: must be ≥ 1"),
        (lambda d: d["presets"]["time"].update(success_ci95=[0.9, 0.1]), r"presets\.time\.success_ci95\[1\]"),
        (lambda d: d["presets"]["time"].update(mean_task_time_s="fast"), r"presets\.time\.mean_task_time_s"),
        (lambda d: d["presets"]["time"].update(weights={}), r"presets\.time\.weights"),
        (lambda d: d["presets"]["time"]["failures"].update(x="two"), r"presets\.time\.failures\.x"),
        (lambda d: d["presets"]["time"].update(path=[2, "13"]), r"presets\.time\.path\[1\]"),
        (lambda d: d.update(trials_per_preset=1e3 + 0.5), "trials_per_preset"),
        (lambda d: d.update(perturbation=None), "perturbation"),
        (lambda d: d["perturbation_model"].pop("backlash"), r"perturbation_model\.backlash"),
        (lambda d: d["skill_provenance"].update(recordings=["D1"]), r"skill_provenance\.recordings"),
        (lambda d: d.update(presets=[]), "presets"),
    ]
    for edit, message in cases:
        d = copy.deepcopy(base)
        edit(d)
        path = save(tmp_path, d, "trials.json")
        line = one_line_error(capsys, ["report", "--trials", str(path), "--out", str(tmp_path / "r")])
        assert line.startswith(f"pbd-drake: error: {path}: ") and re.search(message, line), line
    assert not (tmp_path / "r").exists()


def test_the_valid_trial_file_reads_and_its_table_renders(tmp_path, good):
    from pbd_drake.commands.report import check_trials_presets, read_trials
    from pbd_drake.evaluation.report import table_5_2

    path = save(tmp_path, trials_document(good), "trials.json")
    d = read_trials(path)
    check_trials_presets(path, d)
    assert "### default perturbation: 2 trials per path" in "\n".join(table_5_2([d], {}, good_learn_document(good)))


def good_learn_document(good) -> dict:
    """What `table_5_2` reads of the learn document besides the trials."""
    return {"automaton": {"start": good["automaton"]["start"]}, "presets": good["presets"], "commands": []}


def test_trials_of_the_avoided_route_alone_are_refused_before_learning(capsys, tmp_path, good):
    from pbd_drake.demonstration.recording import load_recordings
    from pbd_drake.learning.skill import recording_digest

    d = trials_document(good)
    d["presets"] = {"avoided": d["presets"]["avoided"]}
    d["skill_provenance"]["recordings"] = [{"name": r.metadata.name, "sha256": recording_digest(r)}
                                           for r in load_recordings()]
    path = save(tmp_path, d, "trials.json")
    line = one_line_error(capsys, ["report", "--trials", str(path), "--out", str(tmp_path / "r")])
    assert f"{path}: presets: no preset's trials" in line
