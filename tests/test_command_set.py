"""The command set: every pair planned, files round-trip, clear errors."""

import json
import subprocess
import sys

import numpy as np
import pytest

from pbd_drake.errors import InputError
from pbd_drake.learning.command_set import CommandSet, synthesise
from pbd_drake.learning.position_commands import CommandError
from test_force_commands import _with_wrenches
from test_position_commands import toy  # noqa: F401  (fixture)


@pytest.fixture
def command_set(toy):  # noqa: F811
    model, demos = toy
    return synthesise(model, _with_wrenches(demos, np.random.default_rng(1)), seed=3)


def test_every_demonstrated_way_gets_a_command(command_set):
    keys = set(command_set.commands)
    assert (10, 11, 12) in keys and (11, None, 10) in keys
    c = command_set.get(10, 11, 12)
    assert c.position.demonstrated and len(c.force.F) == len(c.position.X)


def test_same_seed_same_set(toy, command_set):  # noqa: F811
    model, demos = toy
    again = synthesise(model, _with_wrenches(demos, np.random.default_rng(1)), seed=3)
    for key, c in command_set.commands.items():
        np.testing.assert_array_equal(again.commands[key].position.X, c.position.X)
        np.testing.assert_array_equal(again.commands[key].force.F, c.force.F)


def test_round_trip(tmp_path, command_set):
    first = next(iter(command_set.commands.values())).position
    first.lift = np.array([0.1, -0.2, 3.0])   # (the toy's events leave no contact mid-way)
    path = command_set.save(tmp_path / "commands.json")
    back = CommandSet.load(path)
    assert back.commands.keys() == command_set.commands.keys()
    for key, c in command_set.commands.items():
        np.testing.assert_allclose(back.commands[key].position.X, c.position.X, rtol=0, atol=0)
        np.testing.assert_allclose(back.commands[key].force.F, c.force.F, rtol=0, atol=0)
        assert "".join(back.commands[key].force.kind) == "".join(c.force.kind)
        np.testing.assert_array_equal(back.commands[key].position.origin, c.position.origin)
        np.testing.assert_array_equal(back.commands[key].force.projected, c.force.projected)  # NaN where generated
        np.testing.assert_array_equal(back.commands[key].position.lift, c.position.lift)
    old = command_set.to_dict()
    for row in old["commands"]:
        del row["lift"]                      # a file from before the lift: held at the end, as then
    path.write_text(json.dumps(old))
    assert not any(np.any(c.position.lift) for c in CommandSet.load(path).commands.values())
    assert back.position_parameters == command_set.position_parameters and back.seed == 3


def test_a_pair_without_a_command_names_it(command_set):
    with pytest.raises(CommandError, match="state 10 from 12 to 11"):
        command_set.get(10, 12, 11)


def test_bad_files(tmp_path, command_set):
    good = command_set.to_dict()
    for edit, field in ((lambda d: d.update(format="other"), "format"),
                        (lambda d: d.update(schema_version=99), "schema_version"),
                        (lambda d: d["commands"][0].update(P=[[0, 0, 0]]), "commands\\[0\\]"),
                        (lambda d: d["commands"][0].pop("F"), "commands\\[0\\]"),
                        (lambda d: d["commands"][0].update(origin=[[0, 0]]), "commands\\[0\\]"),
                        (lambda d: d["commands"][0].update(lift=[0, 1]), "commands\\[0\\]")):
        bad = json.loads(json.dumps(good))
        edit(bad)
        path = tmp_path / "bad.json"
        path.write_text(json.dumps(bad))
        with pytest.raises(InputError, match=field):
            CommandSet.load(path)


@pytest.mark.slow(seconds=45)
def test_learn_commands_json(tmp_path):
    out = subprocess.run([sys.executable, "-m", "pbd_drake.cli", "learn", "--stage", "commands", "--pairs",
                          "demonstrated", "--json", "--plots", str(tmp_path), "--commands",
                          str(tmp_path / "commands.json")], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert d["commands"], "no commands"
    paths = [p["path"] for p in d["presets"].values()] + [d["avoided"]["path"]]
    needed = {(s, a, b) for path in paths for s, a, b in zip(path[:-1], [None] + path[:-2], path[1:], strict=True)}
    for row in d["commands"]:
        assert {"state", "incoming", "outgoing", "demonstrated", "length_ratio", "obstacle_free"} <= set(row)
        # every demonstrated pair, and the undemonstrated ones the presets' and the control's paths need
        assert row["demonstrated"] or (row["state"], row["incoming"], row["outgoing"]) in needed
        assert row["force_tangential_max"] < 0.01
    assert any(not row["demonstrated"] for row in d["commands"])
    s = d["commands_summary"]
    assert s["found"] == len(d["commands"]) and s["smoothing_high_frequency_ratio_min"] >= 10
    assert "commands: state" in out.stderr  # progress on the long stage
    for name in ("fig_4_8_demonstrated.png", "fig_4_9_undemonstrated.png", "fig_4_11_force.png"):
        assert (tmp_path / name).stat().st_size > 10_000
    assert len(CommandSet.load(tmp_path / "commands.json").commands) == s["found"]


def test_visits_of_no_duration_hold_the_one_sample_where_they_happened():
    from pbd_drake.demonstration.recording import load_recordings
    from pbd_drake.learning.datasets import spans as sample_spans
    from pbd_drake.learning.paths import demonstration_spans

    recordings = load_recordings()
    ids = [list(range(len(r.triple_samples) + 1)) for r in recordings]
    spans = demonstration_spans(recordings, ids)
    instants = 0
    for rec, visits in zip(recordings, spans, strict=True):
        for (start, end), sp in zip(sample_spans(rec), visits, strict=True):
            assert sp.instant == (end == start)
            if sp.instant:
                instants += 1
                np.testing.assert_array_equal(sp.X, rec.pose[start:start + 1])
            else:
                assert len(sp.X) == end - start
    assert instants > 0   # the bundled set has such visits (e.g. D2's ninth state)
