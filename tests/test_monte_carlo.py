"""Monte Carlo trials (`evaluation/monte_carlo.py`) and `pbd-drake evaluate`."""

import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from pbd_drake.evaluation.monte_carlo import (Perturbation, PerturbationModel, TrialRow, perturbed_config,
                                              perturbed_task, run_trial, run_trials, summarise, trial_defaults,
                                              wilson_interval)
from pbd_drake.execution.config import ExecutionConfig
from pbd_drake.learning.skill import Skill



def trial_config(max_duration_s: float, model: PerturbationModel | None = None) -> ExecutionConfig:
    """The trials' configuration, at most ``max_duration_s`` long, under ``model`` (default: the default one)."""
    return replace(trial_defaults(), max_duration_s=max_duration_s, perturbation=model or PerturbationModel())

def test_perturbations_are_seeded_and_move_the_true_world(task):
    model = PerturbationModel()
    assert model.sample(3) == model.sample(3) and model.sample(3) != model.sample(4)
    none = PerturbationModel.none().sample(3)
    assert none == Perturbation() and perturbed_task(task, none) is task
    p = Perturbation(left_support=(0.001, -0.002, 0.01), grasp_offset=(0.0005, 0.0), grasp_stiffness=0.8,
                     backlash=1.5)
    moved = perturbed_task(task, p)
    left, nominal = moved.geometry.polygons["left_support"].vertices, task.geometry.polygons["left_support"].vertices
    assert np.allclose(left.mean(axis=0), nominal.mean(axis=0) + [0.001, -0.002])   # turned about its centre
    assert np.allclose(moved.geometry.polygons["right_support"].vertices,
                       task.geometry.polygons["right_support"].vertices)
    assert moved.geometry.sha256 != task.geometry.sha256                        # its own Drake models
    # the truth follows: the nominal goal configuration is no longer the goal in the moved world
    assert task.oracle.read(task.goal.x).state == 1 and moved.oracle.read(task.goal.x).state != 1
    config = perturbed_config(ExecutionConfig(), p)
    assert config.arm.grasp_offset == (0.0005, 0.0)
    assert np.allclose(config.arm.backlash, 1.5 * np.array(ExecutionConfig().arm.backlash))
    assert np.allclose(config.arm.grasp_force_stiffness, 0.8 * np.array(ExecutionConfig().arm.grasp_force_stiffness))


def test_a_trial_is_reproducible(learned):
    """The same seed gives the same row (the issue's rerun of seeds), another seed another draw."""
    a = run_trial(learned[0], "time", 5, trial_config(9.0))
    b = run_trial(learned[0], "time", 5, trial_config(9.0))
    assert a.perturbation == b.perturbation and a.state_sequence == b.state_sequence
    assert (a.success, a.stop_reason, a.true_state, a.task_time_s) == (b.success, b.stop_reason, b.true_state,
                                                                        b.task_time_s)
    assert a.state_sequence[0] == 2 and a.perturbation["grasp_stiffness"] != 1.0
    assert (a.monitor_agreed, a.monitor_samples) == (b.monitor_agreed, b.monitor_samples)
    assert 0 < a.monitor_agreed <= a.monitor_samples and a.monitor_samples >= 9.0 * 120 * 0.9   # ~120 Hz trace
    c = run_trial(learned[0], "time", 6, trial_config(1.0))
    assert c.perturbation != a.perturbation


def test_the_monitors_agreement_is_counted_against_the_trials_true_world(task):
    from types import SimpleNamespace

    from pbd_drake.evaluation.coverage import place_on_surface
    from pbd_drake.evaluation.monte_carlo import monitor_agreement, overall_agreement

    pair = task.oracle.by_label["a-11"]
    X = place_on_surface(task.geometry, pair, np.linspace(0.021, 0.026, 10), np.full(10, 0.05), np.full(10, 0.02))
    state = task.oracle.state_id(frozenset({"a-11"}))
    reported = np.array([2] * 3 + [state] * 7)              # the monitor lagged three samples behind
    assert monitor_agreement(task, SimpleNamespace(configuration=X, contact_state=reported)) == (7, 10)
    rows = [_row("time", 0, True, "goal"), _row("time", 1, True, "goal")]
    rows[0].monitor_agreed, rows[0].monitor_samples = 7, 10
    rows[1].monitor_agreed, rows[1].monitor_samples = 30, 30
    assert overall_agreement(rows) == pytest.approx(37 / 40) and overall_agreement([_row("x", 0, True, "goal")]) is None


def _row(preset, seed, success, reason, true_state=1, t=17.0):
    return TrialRow(preset, seed, "learned", {}, success, t, [2, 1], reason, true_state,
                    {"process_monitor": 1.0, "hybrid_controller": 2.0}, 5.0)


def test_summary_counts_successes_and_causes(learned):
    skill = Skill.load(learned[0])
    rows = [_row("time", 0, True, "goal", t=16.0), _row("time", 1, True, "goal", t=18.0),
            _row("time", 2, False, "unexpected state 13 in state 5 (expected 916)", true_state=13),
            _row("time", 3, False, "goal", true_state=36634),                    # the monitor was wrong
            _row("even", 0, False, "simulation failed at 15.022 s: The SAP solver failed", true_state=13)]
    time, even = summarise(rows, skill)
    assert (time.preset, time.trials, time.successes, time.false_goals) == ("time", 4, 2, 1)
    assert time.mean_task_time_s == pytest.approx(17.0)
    assert time.success_ci95 == pytest.approx(wilson_interval(2, 4))
    assert time.failures == {"unexpected state 13 in state 5 (expected 916)": 1,
                             "false goal: truly in state 36634": 1}
    assert even.failures == {"simulation failed (contact solver)": 1} and even.mean_task_time_s is None
    assert time.path == skill.path("time").states and time.mean_computation_s["hybrid_controller"] == 2.0
    lo, hi = wilson_interval(7, 10)
    assert 0.39 < lo < 0.40 and 0.89 < hi < 0.90                                  # the textbook 7/10


def test_evaluate_cli(learned, tmp_path):
    out = subprocess.run([sys.executable, "-m", "pbd_drake.cli", "evaluate", "--skill", str(learned[0]),
                          "--trials", "2", "--presets", "time,demonstrations", "--max-duration", "3", "--jobs", "2",
                          "--out", str(tmp_path / "trials.json"), "--json"], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert set(d["presets"]) == {"time", "demonstrations"}
    for s in d["presets"].values():
        for key in ("trials", "successes", "success_ci95", "mean_task_time_s", "failures"):
            assert key in s
        assert s["trials"] == 2 and s["successes"] == 0 and s["failures"] == {"max duration": 2}   # 3 s: too short
        assert 0.0 <= s["monitor_agreement"] <= 1.0
    assert 0.0 <= d["monitor_agreement"] <= 1.0            # over the distinct runs, by the true world's oracle
    assert "rows" not in d and d["rows_file"] == str(tmp_path / "trials.json")     # the rows go to --out
    saved = json.loads((tmp_path / "trials.json").read_text())
    assert [(r["preset"], r["seed"]) for r in saved["rows"]] == [("time", 0), ("time", 1), ("demonstrations", 0),
                                                                 ("demonstrations", 1)]
    assert saved["format"] == "pbd_drake.trials" and saved["schema_version"] == 1 and len(saved["rows"]) == 4
    other = json.loads(learned[0].read_text())
    other["provenance"]["geometry_sha256"] = "0" * 64                       # learned for another geometry
    (tmp_path / "other.json").write_text(json.dumps(other))
    for skill, args, where in ((learned[0], ["--trials", "0"], "--trials"),
                               (learned[0], ["--presets", "fastest"], "--presets"),
                               (tmp_path / "other.json", [],
                                "provenance.geometry_sha256: learned for another geometry")):
        bad = subprocess.run([sys.executable, "-m", "pbd_drake.cli", "evaluate", "--skill", str(skill), *args],
                             capture_output=True, text=True)
        assert bad.returncode == 2 and where in bad.stderr and "Traceback" not in bad.stderr


def test_presets_on_one_path_share_its_runs(learned):
    """time and reliability select one path here: one seeded run stands for both, each under its own name."""
    skill = Skill.load(learned[0])
    assert skill.path("time").states == skill.path("reliability").states
    calls = []
    rows = run_trials(learned[0], ["time", "reliability"], 1, trial_config(2.0, PerturbationModel.none()), jobs=1,
                      progress=lambda done, total, row: calls.append((done, total)))
    assert calls == [(1, 1)]                                                     # one run for the two presets
    assert [r.preset for r in rows] == ["time", "reliability"]
    assert rows[0].to_dict() | {"preset": "reliability"} == rows[1].to_dict()


def test_the_avoided_route_is_in_the_skill_and_runs(learned):
    """The control route is stored in the skill, named 'avoided' and executable like a preset."""
    skill = Skill.load(learned[0])
    assert skill.avoided is not None and "avoided" in skill.routes and "avoided" not in skill.presets
    assert skill.weights_of("avoided") is None and skill.path("avoided") == skill.avoided.path
    assert skill.avoided.path.states not in [p.path.states for p in skill.presets.values()]
    row = run_trial(learned[0], "avoided", 0, trial_config(1.0, PerturbationModel.none()))
    assert row.preset == "avoided" and row.state_sequence[0] == 2
    summary, = summarise([row], skill)
    assert summary.weights is None and summary.path == skill.avoided.path.states


def test_trials_run_in_the_world_of_the_geometry_file_given(learned):
    """evaluate --geometry FILE: the trials simulate FILE's supports, not the bundled task's."""
    from pbd_drake.evaluation import monte_carlo
    from pbd_drake.task import load_task

    wide = Path(__file__).resolve().parents[1] / "benchmarks" / "geometries" / "wide.yaml"
    run_trials(learned[0], ["time"], 1, trial_config(0.05, PerturbationModel.none()), jobs=1, geometry=wide)
    assert monte_carlo._WORKER["task"].geometry.sha256 == load_task(wide).geometry.sha256
    run_trials(learned[0], ["time"], 1, trial_config(0.05, PerturbationModel.none()), jobs=1)
    assert monte_carlo._WORKER["task"].geometry.sha256 == load_task().geometry.sha256
