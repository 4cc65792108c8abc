"""The skill file and `pbd-drake learn` (stage skill): a learn-write-read round trip, bad files."""

import json
import subprocess
import sys

import pytest

from pbd_drake.errors import InputError
from pbd_drake.learning.skill import SCHEMA_VERSION, Skill
from pbd_drake.learning.strategy import PRESETS, select_path
from pbd_drake.task import load_task


def test_learn_json(learned):
    path, d, stderr = learned
    assert set(d["presets"]) == set(PRESETS) | {"custom"}
    for name, p in d["presets"].items():
        assert p["path"][0] == 2 and p["path"][-1] == 1, name
        assert set(p["costs"]) == {"time", "reliability", "effort", "demonstrations"}
        assert p["costs"]["effort"] == len(p["path"]) - 1
    pm = d["process_monitor"]
    assert 0 < pm["sample_accuracy"] <= 1 and 0 < pm["event_recall"] <= 1 and pm["max_event_delay_s"] >= 0
    assert pm["protocol"] == "leave one demonstration out" and len(pm["per_demo"]) == 6
    assert set(d["timings_s"]) == {"cspace", "strategy", "commands", "process_monitor"}
    paths = [p["path"] for p in d["presets"].values()] + [d["avoided"]["path"]]    # and the control route
    needed = {(s, a, b) for path in paths for s, a, b in zip(path[:-1], [None] + path[:-2], path[1:], strict=True)}
    planned = {(c["state"], c["incoming"], c["outgoing"]) for c in d["commands"]}
    failed = {(f["state"], f["incoming"], f["outgoing"]) for f in d["command_failures"]}
    assert planned | failed == needed   # exactly the presets' and the control's commands were asked for
    for stage in ("stage cspace", "stage commands", "commands: state", "stage process monitor"):
        assert stage in stderr           # progress
    assert d["skill"] == str(path)


def test_round_trip(learned):
    path, d, _ = learned
    task = load_task()
    skill = Skill.load(path, geometry_sha256=task.geometry.sha256)
    again_path = path.with_name("again.json")
    skill.save(again_path)
    again = Skill.load(again_path)
    assert again == skill
    assert again.cspace == skill.cspace and again.automaton == skill.automaton
    assert again.process_monitor == skill.process_monitor
    assert again.to_dict()["commands"] == skill.to_dict()["commands"]
    assert again.avoided == skill.avoided and skill.avoided.path.states == d["avoided"]["path"]
    for name, preset in skill.presets.items():   # the stored path is still the least-cost one
        assert select_path(skill.automaton, preset.weights).states == preset.path.states == d["presets"][name]["path"]
    assert [r["name"] for r in skill.provenance.recordings] == [f"D{i}" for i in range(1, 7)]
    assert all(len(r["sha256"]) == 64 for r in skill.provenance.recordings)
    assert skill.provenance.geometry_sha256 == task.geometry.sha256


def test_bad_skill_files(learned, tmp_path):
    path, _, _ = learned
    text = path.read_text()
    truncated = tmp_path / "truncated.json"
    truncated.write_text(text[: len(text) // 2])
    with pytest.raises(InputError, match="truncated.json: not valid JSON"):
        Skill.load(truncated)
    good = json.loads(text)
    cases = [
        (lambda d: d.update(schema_version=SCHEMA_VERSION + 1), "schema_version: schema version 2"),
        (lambda d: d.update(format="pbd_drake.commands"), "format"),
        (lambda d: d.pop("process_monitor"), "process_monitor: malformed"),
        (lambda d: d["presets"]["time"].update(path=[2, 999, 1]), "presets.time.path"),
        (lambda d: d["automaton"].pop("arcs"), "automaton: malformed"),
    ]
    for edit, message in cases:
        bad = json.loads(text)
        edit(bad)
        f = tmp_path / "bad.json"
        f.write_text(json.dumps(bad))
        with pytest.raises(InputError, match=message):
            Skill.load(f)
    f = tmp_path / "other.json"
    f.write_text(json.dumps(good))
    with pytest.raises(InputError, match="provenance.geometry_sha256: learned for another geometry"):
        Skill.load(f, geometry_sha256="0" * 64)


def test_bad_weights_are_one_line_errors(tmp_path):
    out = subprocess.run([sys.executable, "-m", "pbd_drake.cli", "learn", "--weights", "1,2,3",
                          "--out", str(tmp_path / "skill")], capture_output=True, text=True)
    assert out.returncode == 2 and "--weights" in out.stderr and "Traceback" not in out.stderr
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize("pairs", ["presets", "demonstrated"])
def test_learning_always_plans_the_presets_and_the_controls_commands(monkeypatch, pairs):
    """With --pairs demonstrated the presets still need their undemonstrated commands (e.g. the free
    state's start -> 13): every mode plans them, and the wider modes add their own pairs."""
    from pbd_drake.demonstration.recording import load_recordings
    from pbd_drake.learning import pipeline
    from pbd_drake.learning.command_set import CommandSet, wanted_pairs
    from pbd_drake.learning.force_commands import ForceParameters
    from pbd_drake.learning.position_commands import PositionParameters
    from pbd_drake.learning.strategy import path_commands

    asked = {}

    def record(model, spans, *, pairs, seed, only, progress, keep_roadmaps, position):  # no planning: what is asked
        asked.update(model=model, spans=spans, pairs=pairs, only=set(only), position=position)
        return CommandSet({}, {}, PositionParameters(), ForceParameters(), seed)

    monkeypatch.setattr(pipeline, "synthesise", record)
    task = load_task()
    skill = pipeline.learn_skill(load_recordings(), characteristic_length=task.geometry.characteristic_length,
                                 pairs=pairs, cross_validate=False).skill
    needed = {k for name in skill.routes for k in path_commands(skill.path(name).states)}
    assert (2, None, 13) in needed and needed <= asked["only"]
    demonstrated = {(s, a, b) for s, ways in wanted_pairs(asked["spans"], asked["model"], "demonstrated").items()
                    for a, b, _ in ways}
    assert (asked["only"] == needed) if pairs == "presets" else (asked["only"] == needed | demonstrated)
