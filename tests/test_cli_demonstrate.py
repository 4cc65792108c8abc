"""`pbd-drake demonstrate`, `import-csv` and `diagrams` from the command line."""

import json
import subprocess
import sys

import pytest
from conftest import assert_reproduces

from pbd_drake.commands import demonstrate as demonstrate_cmd
from pbd_drake.demonstration.recording import bundled_recordings_dir, load_recording
from pbd_drake.diagrams import all_graphviz
from pbd_drake.errors import InputError


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "pbd_drake.cli", *map(str, args)], capture_output=True, text=True)


def test_one_bundled_demonstration_with_replay(tmp_path):
    html = tmp_path / "replay.html"
    out = run_cli("demonstrate", "--strategy", "D5", "--out", tmp_path / "recs", "--html", html, "--json")
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    (row,) = doc["demonstrations"]
    assert row["name"] == "D5" and row["strategy"] == ["delayed", "direct-body"] and row["reached_goal"]
    assert row["state_sequence"][0] == 2 and row["state_sequence"][-1] == 1
    assert row["samples"] > 1000 and row["duration_s"] > 5 and row["path_length"] > 0.1
    assert "[1/1] D5" in out.stderr                      # progress on stderr
    # the same seed as the bundled D5: the same recording
    mine = load_recording(tmp_path / "recs" / "D5.npz")
    ref = load_recording(bundled_recordings_dir() / "D5.npz")
    assert_reproduces(mine, ref)
    text = html.read_text()
    assert "<html" in text.lower() and "meshcat" in text.lower()
    assert "<script src=\"http" not in text                # self-contained, opens offline


def test_bad_strategy_is_one_line_and_writes_nothing(tmp_path):
    out = run_cli("demonstrate", "--strategy", "guided+sideways", "--out", tmp_path / "recs")
    assert out.returncode == 2
    assert out.stderr.strip().count("\n") == 0 and "--strategy" in out.stderr and "sideways" in out.stderr
    assert not (tmp_path / "recs").exists()
    out = run_cli("demonstrate", "--strategy", "delayed+push-forward", "--out", tmp_path / "recs")
    assert out.returncode == 2 and "direct-body" in out.stderr


def test_a_failing_run_leaves_nothing_half_written(tmp_path, monkeypatch):
    import pbd_drake.demonstration.session as session

    calls = []
    real = session.run_demonstration

    def flaky(task, spec, seed, **kw):
        calls.append(spec.name)
        if len(calls) == 2:
            raise RuntimeError("the rig fell over")
        return real(task, spec, seed, **kw)

    monkeypatch.setattr(session, "run_demonstration", flaky)
    args = demonstrate_cmd.build_args(["--strategy", "D5", "D3", "--out", str(tmp_path / "recs")])
    with pytest.raises(RuntimeError):
        args.run(args)
    assert calls == ["D3", "D5"] or calls == ["D5", "D3"]
    assert not (tmp_path / "recs").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".demonstrate-")]


def test_select_names():
    names = [spec.name for _, spec in demonstrate_cmd.select(["guided"])]
    assert names == ["D3", "D6"]
    (index, spec), = demonstrate_cmd.select(["direct-head+creep-over"])
    assert spec.strategy == ("direct-head", "creep-over") and index >= 6
    with pytest.raises(InputError, match="unknown demonstration or strategy"):
        demonstrate_cmd.select(["D9"])


def test_import_csv_command(tmp_path):
    from test_recording import CSV

    src = tmp_path / "mine.csv"
    src.write_text(CSV)
    out = run_cli("import-csv", src, "--incomplete", "--json")
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["state_sequence"] == [2, 5, 7, 5, 2]
    assert load_recording(tmp_path / "mine.npz").metadata.name == "mine"
    src.write_text(CSV.replace("t,y", "tt,y"))
    out = run_cli("import-csv", src, "--incomplete")
    assert out.returncode == 2 and "header" in out.stderr and "Traceback" not in out.stderr


def test_diagrams_are_up_to_date(task):
    """Fails when diagrams/ is stale: regenerate with `pbd-drake diagrams`."""
    from pbd_drake.commands.diagrams import default_dir

    for name, text in all_graphviz(task).items():
        committed = default_dir() / f"{name}.dot"
        assert committed.exists(), f"diagrams/{name}.dot is missing"
        assert committed.read_text() == text, f"diagrams/{name}.dot is stale"
        assert (default_dir() / f"{name}.svg").exists()


def test_graphviz_names_every_system(task):
    diagrams = all_graphviz(task)
    text = diagrams["demonstration_rig"]
    for name in ("demonstrator", "hand", "pose_sensor", "left_jr3", "right_jr3", "spindle_wrench", "pm",
                 "base_board_friction", "plant"):
        assert f"name={name}<" in text or f"name={name}\n" in text, name
    live = diagrams["live_demonstration_rig"]
    for name in ("teleoperator", "hand", "pose_sensor", "left_jr3", "right_jr3", "spindle_wrench",
                 "base_board_friction", "plant"):
        assert f"name={name}<" in live or f"name={name}\n" in live, name
    assert "name=demonstrator" not in live and "name=pm<" not in live
