"""Learning off the bundled set: another demonstrator seed's recordings learn a whole skill, and its
time preset reaches the goal.

Seed 1's D1 reaches states with five and six learned labels (the head's back flat on the left
rebate's back wall while the body sits in the right rebate's corner); before a state's DOF was
the rank of its normals, ``learn`` crashed there with networkx's "Contradictory paths found:
negative weights?".
"""

import json
import subprocess
import sys

import pytest

pytestmark = pytest.mark.slow(seconds=65)   # the module's fixture demonstrates and learns: 130 s for both


def cli(*args, timeout=900):
    return subprocess.run([sys.executable, "-m", "pbd_drake.cli", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout)


@pytest.fixture(scope="module")
def seed1_skill(tmp_path_factory):
    folder = tmp_path_factory.mktemp("seed1")
    demos = folder / "demos"
    # all six strategies: from two or four of them (D1 D2, D2 D3, D2-D5) the free state's roadmap
    # did not join the start to 13, or the run timed out in 13
    out = cli("demonstrate", "--seed", 1, "--out", demos)
    assert out.returncode == 0, out.stderr
    skill = folder / "skill.json"
    out = cli("learn", "--demos", demos, "--no-cross-validation", "--out", skill, "--json")
    assert out.returncode == 0, out.stderr
    return skill, json.loads(out.stdout)


def test_another_seed_learns_a_whole_skill(seed1_skill):
    skill, doc = seed1_skill
    most = max(len(labels) for sets in doc["states"].values() for labels in sets)
    assert most > 4                                           # a state with more labels than the task's n = 4
    saved = json.loads(skill.read_text())
    dofs = saved["automaton"]["dofs"]
    assert dofs and all(0 <= d <= 4 for d in dofs.values())
    assert set(doc["presets"]) >= {"time", "reliability", "effort", "demonstrations", "even"}


def test_another_seeds_skill_executes_its_time_preset_to_the_goal(seed1_skill):
    skill, doc = seed1_skill
    out = cli("execute", "--skill", skill, "--preset", "time", "--max-duration", 60, "--json")
    assert out.returncode == 0, out.stderr
    row = json.loads(out.stdout)
    assert row["preset"] == "time" and row["stop_reason"] == "goal", row["stop_reason"]
    assert row["success"] and row["true_state"] == doc["presets"]["time"]["path"][-1]
    assert row["state_sequence"][0] == 2
