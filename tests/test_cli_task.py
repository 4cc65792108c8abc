"""`pbd-drake task` and `pbd-drake models` from the command line, good input and bad."""

import json
import subprocess
import sys

import pytest

from pbd_drake.task import default_geometry_path

BUNDLED = default_geometry_path().read_text()


def run_cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "pbd_drake.cli", *map(str, args)],
                          capture_output=True, text=True, cwd=cwd)


def test_task_json_describes_goal_and_labels():
    out = run_cli("task", "--json")
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert d["schema_version"] == 1
    assert {b["name"] for b in d["bodies"]} == {"head", "body", "left_support", "right_support"}
    assert [v["label"] for v in d["vertices"]][:4] == ["a", "b", "c", "d"]
    assert [e["label"] for e in d["edges"]] == list(range(1, 25))
    assert d["goal"]["dof"] == 0 and len(d["goal"]["contacts"]) == 4
    assert {c["type"] for c in d["goal"]["contacts"]} == {"hve", "hev", "bve"}
    assert d["goal"]["state"] == 1 and d["free_state"] == 2
    assert d["spindle"]["uncompressed_length"] > d["spindle"]["support_gap"]


def test_task_text_and_plot(tmp_path):
    png = tmp_path / "task.png"
    out = run_cli("task", "--plot", png)
    assert out.returncode == 0, out.stderr
    assert "Goal formation (state 1), DOF 0" in out.stdout
    assert "a-11" in out.stdout and "hve" in out.stdout
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 50_000
    assert not list(tmp_path.glob(".*tmp*"))


def test_models_command_writes_a_loadable_package(tmp_path):
    out = run_cli("models", "--out", tmp_path, "--json")
    assert out.returncode == 0, out.stderr
    files = json.loads(out.stdout)["files"]
    assert (tmp_path / "package.xml").exists() and (tmp_path / "spindle_task.dmd.yaml").exists()
    assert any(f.endswith("supports.sdf") for f in files)


def test_help_explains_each_command():
    out = run_cli("--help")
    assert out.returncode == 0 and "task" in out.stdout and "models" in out.stdout
    out = run_cli("task", "--help")
    assert "--geometry" in out.stdout and "--plot" in out.stdout and "vertex-edge" in out.stdout


# Each bad file: (edit to the bundled text, field that must be named, words of the message)
BAD_FILES = {
    "missing field": (lambda s: s.replace("    stiffness: 200.0        # N/m\n", ""),
                      "spindle.spring.stiffness", "missing required field"),
    "wrong type": (lambda s: s.replace("stiffness: 200.0", "stiffness: stiff"),
                   "spindle.spring.stiffness", "expected a number"),
    "non-simple polygon": (lambda s: s.replace("      - [0.080, 0.115]\n", "      - [0.080, 0.060]\n"),
                           "supports.left.vertices", "not a simple polygon"),
    "head cannot reach its rebate": (lambda s: s.replace("0.1125", "0.1020").replace(
        "max_compression: 0.036", "max_compression: 0.030"),
                                     "spindle.head.vertices", "cannot reach its rebate"),
    "clockwise polygon": (lambda s: s.replace(
        "[[0.011, 0.0675], [-0.011, 0.0675], [-0.011, -0.0675], [0.011, -0.0675]]",
        "[[0.011, -0.0675], [-0.011, -0.0675], [-0.011, 0.0675], [0.011, 0.0675]]"),
        "spindle.body.vertices", "clockwise"),
    "newer schema": (lambda s: s.replace("schema_version: 1", "schema_version: 7"),
                     "schema_version", "newer"),
    "yaml syntax": (lambda s: s.replace("name: spindle-assembly", "name: [spindle"), "line", "not valid YAML"),
    "unknown goal contact": (lambda s: s.replace("[a-11, j-2, h-22, g-23]", "[a-3, j-2, h-22, g-23]"),
                             "goal.contacts[0]", "not a vertex-edge pair"),
    "degenerate goal": (lambda s: s.replace("[0.016405, -0.085]", "[0.015, -0.085]"),
                        "goal.contacts", "degenerate"),
    "unknown field": (lambda s: s.replace("  friction: 0.3", "  fricton: 0.3"), "drake.fricton", "unknown field"),
    "negative stiffness": (lambda s: s.replace("stiffness: 200.0", "stiffness: -200.0"),
                           "spindle.spring.stiffness", "must be positive"),
    "short polygon": (lambda s: s.replace(
        "[[0.009, 0.1125], [-0.009, 0.1125], [-0.009, 0.0525], [0.009, 0.0525]]",
        "[[0.009, 0.1125], [-0.009, 0.1125]]"), "spindle.head.vertices", "at least 3 vertices"),
}


@pytest.mark.parametrize("case", list(BAD_FILES))
def test_bad_geometry_gives_one_clear_line(tmp_path, case):
    edit, field, words = BAD_FILES[case]
    text = edit(BUNDLED)
    assert text != BUNDLED, "the edit did not apply"
    bad = tmp_path / "bad_task.yaml"
    bad.write_text(text)
    out = run_cli("task", "--geometry", bad, "--json")
    assert out.returncode == 2
    assert out.stdout == ""
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1, out.stderr
    assert "Traceback" not in out.stderr
    assert str(bad) in lines[0] and field in lines[0] and words in lines[0], lines[0]


def test_missing_geometry_file(tmp_path):
    out = run_cli("task", "--geometry", tmp_path / "nope.yaml")
    assert out.returncode == 2 and "cannot read the geometry file" in out.stderr and "nope.yaml" in out.stderr


def test_plot_failure_leaves_nothing_half_written(tmp_path):
    target = tmp_path / "sub" / "task.png"
    bad = tmp_path / "bad.yaml"
    bad.write_text(BUNDLED.replace("schema_version: 1", "schema_version: 9"))
    out = run_cli("task", "--geometry", bad, "--plot", target)
    assert out.returncode == 2 and not target.exists()
