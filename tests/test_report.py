"""The report (`evaluation/report.py`, `pbd-drake report`) and the main job (`pbd-drake run`)."""

import copy
import json
import subprocess
import sys

import pytest

from pbd_drake.errors import InputError
from pbd_drake.evaluation import thesis
from pbd_drake.evaluation.monte_carlo import wilson_interval
from pbd_drake.evaluation.report import REPORT_NAME, normals_within, render_report, write_report
from pbd_drake.evaluation.report_documents import LearnResults
from pbd_drake.evaluation.report_evaluations import EvaluationResults

PNG = b"\x89PNG\r\n\x1a\n"


def test_the_thesis_figures_come_from_its_printed_values():
    assert thesis.table_3_2_consistent() == (12, 14)                    # §3.4.4: "12 out of the 14"
    assert thesis.fig_5_1_distinct_paths() == 4                         # Fig. 5.1: four selected paths
    assert thesis.table_3_3_normals_within(0.02) == (4, 16)             # c1, c8, c9, c13
    assert sum(not row[2] for row in thesis.TABLE_4_1) == 5             # P(t) 6, 17, 19, 21, 25
    assert [r[0] for r in thesis.TABLE_4_1] == list(range(1, 34))
    assert thesis.TABLE_5_2["demonstrations"] == thesis.TABLE_5_2["reliability"]
    assert sum(r[0] for r in thesis.TABLE_5_2_ROWS.values()) == 39
    assert thesis.normal_error((0.0, -1.0), (0.0, 1.0)) == 0.0          # either sign


def _evaluation(doc, perturbation, successes):
    """An evaluate document for the learned presets, with made-up counts (the report only formats them)."""
    presets = {name: {"path": p["path"], "weights": p["weights"], "trials": 4, "successes": successes,
                      "success_ci95": list(wilson_interval(successes, 4)),
                      "mean_task_time_s": 17.0 if successes else None,
                      "mean_computation_s": {"process_monitor": 1.0}, "failures":
                          {} if successes == 4 else {"unexpected state 55 in state 2 (expected 13)": 4 - successes}}
               for name, p in doc["presets"].items()}
    presets["avoided"] = {**presets["time"], "path": doc["avoided"]["path"], "weights": None,
                          "mean_task_time_s": 14.0 if successes else None}
    model = {"support_offset": 0.001, "support_rotation": 0.0087, "grasp_offset": 0.0005,
             "grasp_stiffness": [0.8, 1.2], "backlash": [0.5, 1.5]}
    return {"perturbation": perturbation, "perturbation_model": model, "trials_per_preset": 4,
            "monitor": "learned", "presets": presets, "monitor_agreement": 0.25 + 0.125 * successes}


def test_the_report_sets_every_table_beside_the_thesis(learned, tmp_path):
    doc = learned[1]
    evaluations = [_evaluation(doc, "none", 4), _evaluation(doc, "default", 1)]
    text = render_report(doc, evaluations, {})
    for title in ("Fig. 3.1 analog", "Table 3.2 analog", "Table 3.3 analog", "Table 4.1 analog", "Fig. 5.1 analog",
                  "Table 5.2 analog", "process monitor"):
        assert title in text, title
    assert "Learned from 6 demonstrations (D1 (simulated), D2 (simulated)" in text   # each one's source
    i = doc["identification"]
    assert f"{i['consistent_refined']}/{i['true_constraints']}" in text and "12/14" in text
    assert f"{doc['distinct_paths']} distinct paths here, 4 in the thesis" in text
    if doc["distinct_paths"] != 4:
        assert "distinct paths here, 4 in the thesis (**differs from the thesis**)" in text
    ours, n = normals_within(doc, 0.02)
    assert f"{ours}/{n}" in text and "4/16" in text
    for e in evaluations:                             # the monitor against the truth in the executions
        assert f"at {e['monitor_agreement']:.1%} of the runs' samples" in text
    pm = doc["process_monitor"]                       # the deployed monitor beside the thesis's MLP
    mlp = pm["baselines"]["mlp"]
    assert mlp["protocol"] == pm["protocol"] and 0.0 < mlp["sample_accuracy"] < 1.0
    assert f"| the thesis's MLP (pose and the wrench's spectrum in, one output per state) | " \
           f"{mlp['sample_accuracy']:.3f} | {mlp['recognised']}/{mlp['events']} |" in text
    assert f"| {pm['sample_accuracy']:.3f} | {pm['recognised']}/{pm['events']} |" in text
    for r in i["table_3_2"]:                          # each label pair kept apart, with its evidence
        for p in r.get("apart", []):
            assert f"- {r['true_constraint']}: {p['a']} / {p['b']}: {p['why']}" in text
    sel = doc["selectable_paths"]                     # how many paths any weights could select
    assert f"Of the {sel['simple_paths']} simple paths from the start to the goal in A_D, {len(sel['paths'])}" in text
    for row in doc["commands"]:                                        # every command has its Table 4.1 row
        assert f"| {row['number']} | {row['state']} |" in text
    assert "| avoided | n/a (control) |" in text and "6/10, 34.3 s, 1.04 s" in text
    distinct = len({tuple(p["path"]) for p in evaluations[1]["presets"].values()})
    assert f"{3 * distinct} of the {3 * distinct} failed runs met an unexpected contact while still in the free " \
           "state 2" in text
    written = write_report(tmp_path, doc, evaluations)
    on_disk = written.read_text()
    assert written.name == REPORT_NAME and text.split("## Chapter 3")[0].split("\n", 3)[3] in on_disk
    for name in ("fig_3_1_automaton.png", "fig_5_1_paths.png", "process_monitor.png", "table_5_2_success.png",
                 "perturbation_sweep.png"):
        assert (tmp_path / name).read_bytes()[:8] == PNG and f"]({name})" in on_disk, name


def test_a_sweep_of_perturbation_scales_is_drawn_and_tabled(learned, tmp_path):
    """Evaluations at several scales (a file from before scales counts none as 0, default as 1):
    success of each distinct path against the scale, listed once per path."""
    doc = learned[1]
    evaluations = [_evaluation(doc, "default", 2), _evaluation(doc, "none", 4), _evaluation(doc, "x2", 1)]
    evaluations[2]["perturbation_model"] = {**evaluations[2]["perturbation_model"], "scale": 2.0}
    written = write_report(tmp_path, doc, evaluations)
    text = written.read_text()
    assert (tmp_path / "perturbation_sweep.png").read_bytes()[:8] == PNG
    assert "### Success against the world's uncertainty" in text and "| ×0 | ×1 | ×2 |" in text
    routes = {tuple(p["path"]) for p in evaluations[0]["presets"].values()}
    rows = [line for line in text.split("### Success against")[1].split("###")[0].splitlines()
            if line.startswith("| ") and line.endswith("| 4/4 | 2/4 | 1/4 |")]
    assert len(rows) == len(routes)                                      # each distinct path once, in scale order
    only = write_report(tmp_path / "one", doc, [evaluations[0]])         # one scale: no sweep
    assert "Success against the world" not in only.read_text()


def test_a_document_without_a_field_the_report_reads_is_refused_naming_it(learned, tmp_path):
    """A missing or mistyped field is an InputError naming its path, before anything is written."""
    doc = copy.deepcopy(learned[1])
    del doc["identification"]["true_constraints"]
    with pytest.raises(InputError, match=r"^learn document: identification\.true_constraints: missing$"):
        render_report(doc, [], {})
    with pytest.raises(InputError, match=r"identification\.true_constraints"):
        write_report(tmp_path / "r", doc, [])
    assert not (tmp_path / "r").exists()
    bad = copy.deepcopy(learned[1])
    bad["commands"][0]["length"] = "long"
    with pytest.raises(InputError, match=r"commands\[0\]\.length: expected a number, got str"):
        render_report(bad, [], {})
    evaluation = _evaluation(learned[1], "default", 2)
    del evaluation["perturbation_model"]["backlash"]                # the report describes the model's draws
    with pytest.raises(InputError, match=r"^evaluation document: perturbation_model\.backlash: missing$"):
        render_report(learned[1], [evaluation], {})
    evaluation = _evaluation(learned[1], "none", 2)
    evaluation["presets"]["time"]["success_ci95"] = [0.1]
    with pytest.raises(InputError, match=r"^evaluation document 2: presets\.time\.success_ci95: expected a list of 2"):
        render_report(learned[1], [_evaluation(learned[1], "none", 2), evaluation], {})


def test_the_typed_results_carry_the_documents_values(learned):
    doc = learned[1]
    r = LearnResults.from_doc(doc)
    assert r.identification.true_constraints == doc["identification"]["true_constraints"]
    assert [t.true_constraint for t in r.identification.table_3_2] == \
           [t["true_constraint"] for t in doc["identification"]["table_3_2"]]
    assert r.regression.friction == doc["regression"]["friction"]
    assert r.commands_summary.found == doc["commands_summary"]["found"] == len(r.commands)
    assert [(c.number, c.state, c.incoming, c.length) for c in r.commands] == \
           [(c["number"], c["state"], c["incoming"], c["length"]) for c in doc["commands"]]
    assert [c.params.e for c in r.constraints] == [c["params"]["e"] for c in doc["constraints"]]
    assert {k: list(p.path) for k, p in r.presets.items()} == {k: p["path"] for k, p in doc["presets"].items()}
    assert r.process_monitor.sample_accuracy == doc["process_monitor"]["sample_accuracy"]
    assert r.process_monitor.baselines["mlp"].recognised == doc["process_monitor"]["baselines"]["mlp"]["recognised"]
    assert list(r.states) == list(doc["states"]) and r.distinct_paths == doc["distinct_paths"]
    assert r.avoided.demonstration == doc["avoided"]["demonstration"]
    e = _evaluation(doc, "x2", 1)
    e["perturbation_model"]["scale"] = 2.0
    typed = EvaluationResults.from_doc(e)
    assert typed.scale == 2.0 and typed.presets["time"].successes == 1 and typed.presets["avoided"].weights is None
    assert typed.presets["time"].success_ci95 == tuple(e["presets"]["time"]["success_ci95"])
    assert render_report(r, [typed], {}) == render_report(doc, [e], {})    # typed documents pass through


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "pbd_drake.cli", *args], capture_output=True, text=True)


def test_report_refuses_bad_trial_files(tmp_path):
    bad = tmp_path / "bad.json"
    for content, where in (("{", "bad.json"), ('{"format": "pbd_drake.skill", "schema_version": 1}', "format"),
                           ('{"format": "pbd_drake.trials", "schema_version": 1}', "presets")):
        bad.write_text(content)
        out = _cli("report", "--trials", str(bad), "--out", str(tmp_path / "r"))
        assert out.returncode == 2 and where in out.stderr and "Traceback" not in out.stderr, out.stderr
    other = {"format": "pbd_drake.trials", "schema_version": 1, "presets": {}, "perturbation": "none",
             "perturbation_model": {}, "trials_per_preset": 1, "monitor": "learned",
             "skill_provenance": {"recordings": [{"name": "D1", "sha256": "0" * 64}], "parameters": {}}}
    bad.write_text(json.dumps(other))
    out = _cli("report", "--trials", str(bad), "--out", str(tmp_path / "r"))
    assert out.returncode == 2 and "skill_provenance.recordings" in out.stderr and "other recordings" in out.stderr
    out = _cli("report", "--runs", "0")
    assert out.returncode == 2 and "--runs" in out.stderr
    assert not (tmp_path / "r").exists()                               # nothing half-written


@pytest.mark.slow(seconds=190)
def test_the_main_job_runs_end_to_end(tmp_path):
    """`pbd-drake run` with one trial per path: every file, every table and figure of the report."""
    out = _cli("run", "--out", str(tmp_path), "--trials", "1", "--json")
    assert out.returncode == 0, out.stderr[-2000:]
    d = json.loads(out.stdout)
    for name in ("skill.json", "learning.json", "execution.html", "trials_none.json", "trials_default.json"):
        assert (tmp_path / name).stat().st_size > 0, name
    assert d["execution"]["success"] and d["execution"]["stop_reason"] == "goal"   # the time preset, nominal
    assert set(d["successes"]) == {"none", "default"}
    assert all(set(v) == {"time", "reliability", "effort", "demonstrations", "even", "avoided"}
               for v in d["successes"].values())
    report = tmp_path / "report" / REPORT_NAME
    text = report.read_text()
    for title in ("Fig. 3.1 analog", "Table 3.2 analog", "Table 3.3 analog", "Table 4.1 analog", "Fig. 4.8 analog",
                  "Fig. 4.9 analog", "Fig. 4.11 analog", "Fig. 5.1 analog", "Table 5.2 analog"):
        assert title in text, title
    pngs = sorted(p.name for p in report.parent.glob("*.png"))
    assert pngs == ["fig_3_1_automaton.png", "fig_4_11_force.png", "fig_4_8_demonstrated.png",
                    "fig_4_9_undemonstrated.png", "fig_5_1_paths.png", "perturbation_sweep.png",
                    "process_monitor.png", "table_5_2_success.png"]
    for png in pngs:
        assert f"]({png})" in text, png
    trials = json.loads((tmp_path / "trials_none.json").read_text())
    assert trials["format"] == "pbd_drake.trials" and len(trials["rows"]) == 6
