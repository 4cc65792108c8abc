"""Chapter 3 end to end on the bundled demonstrations, and the C-space model."""

import json
import subprocess
import sys

import numpy as np
import pytest

from pbd_drake.demonstration.recording import load_recordings
from pbd_drake.errors import InputError
from pbd_drake.learning.cspace import CSpaceModel
from pbd_drake.learning.partial_cspace import learn_cspace
from pbd_drake.task.metric import weights


@pytest.fixture(scope="module")
def learning():
    return learn_cspace(load_recordings())


def test_labels_are_sound_and_refinement_only_adds(task, learning):
    from pbd_drake.evaluation.truth import score

    recs = load_recordings()
    thesis, refined = score(learning.thesis, recs), score(learning.refined, recs)
    assert thesis["sound"] and refined["sound"]
    assert refined["consistent"] >= thesis["consistent"]
    assert len(learning.refined.constraints()) <= len(learning.thesis.constraints())
    assert thesis["true_constraints"] == refined["true_constraints"] >= 12


def test_fits_are_at_the_noise_floor(learning):
    from pbd_drake.learning.partial_cspace import pose_noise
    from pbd_drake.learning.regression import expected_noise

    sigma = pose_noise(load_recordings())
    for label, fit in learning.fits.items():
        if fit.samples >= 50:
            assert fit.rmse <= 2 * expected_noise(fit.params, learning.data[label].X, sigma), label


def test_model_round_trip_and_projection(tmp_path, learning):
    model = learning.model
    path = model.save(tmp_path / "cspace.json")
    back = CSpaceModel.load(path)
    assert back.states == model.states and back.constraints.keys() == model.constraints.keys()
    state = next(s for s, labels in model.states.items() if len(labels) == 2)
    x = np.array([0.02, -0.01, 0.05, 0.01])
    on = model.project(state, x)
    assert np.abs(model.phi(state, on)).max() < 1e-9
    # nothing nearer on the surface: the step is orthogonal to it (in the metric)
    W = weights(model.characteristic_length) ** 2
    J = model.gradient(state, on)
    residual = W * (on - x)
    null = np.linalg.svd(J)[2][J.shape[0]:]
    assert np.abs(null @ residual).max() < 1e-8


def test_the_projection_step_solves_well_and_ill_conditioned_systems_as_the_pseudo_inverse():
    from pbd_drake.learning.cspace import _solve_gram

    rng = np.random.default_rng(3)
    J = rng.normal(size=(200, 3, 4))
    J[:50, 2] = J[:50, 0] + 1e-12 * rng.normal(size=(50, 4))     # dependent constraints: rank 2
    J[50:60] = 0.0                                                # no constraint at all
    A = J @ np.swapaxes(J, 1, 2)
    b = rng.normal(size=(200, 3))
    expected = np.einsum("nkl,nl->nk", np.linalg.pinv(A), b)
    got = _solve_gram(A, b)
    assert np.isfinite(got).all()
    assert np.allclose(got[60:], expected[60:], rtol=1e-9, atol=1e-12)   # well conditioned: LU, the same to rounding
    assert np.array_equal(got[:60], expected[:60])                       # near singular: the pseudo-inverse itself


def test_bad_model_files(tmp_path, learning):
    d = learning.model.to_dict()
    for edit, field in ((lambda d: d.update(schema_version=99), "schema_version"),
                        (lambda d: d.pop("states"), "states"),
                        (lambda d: d.update(format="other"), "format")):
        bad = json.loads(json.dumps(d))
        edit(bad)
        path = tmp_path / "bad.json"
        path.write_text(json.dumps(bad))
        with pytest.raises(InputError, match=field):
            CSpaceModel.load(path)


def test_learn_command_json():
    out = subprocess.run([sys.executable, "-m", "pbd_drake.cli", "learn", "--stage", "cspace", "--json"],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    i = d["identification"]
    assert {"sound", "consistent_thesis", "consistent_refined", "true_constraints"} <= set(i)
    row = d["constraints"][0]
    assert {"label", "type", "true_constraint", "params", "true_params", "rmse", "states"} <= set(row)
    g = d["regression"]
    assert g["constraints"] == len(d["constraints"]) and g["rmse_within_twice_noise"] == g["constraints"]
    for row in d["constraints"]:
        cov = row["coverage"]
        assert cov["u_span"] >= 0 and 0 <= cov["theta_span"] <= 2 * 0.8
        # every constraint falling short of the bounds says why in its note
        if not (row["normal_ok"] and row["vertex_offset_ok"]):
            assert row["note"], row["label"]
    # every true constraint the refined step leaves with several labels says why, per pair of them
    for row in i["table_3_2"]:
        n = len(row["refined_labels"])
        assert len(row.get("apart", [])) == n * (n - 1) // 2, row["true_constraint"]
        assert all(p["why"] and {p["a"], p["b"]} <= set(row["refined_labels"]) for p in row.get("apart", []))
    assert i["consistent_refined"] == sum(len(row["refined_labels"]) == 1 for row in i["table_3_2"])


def test_project_many_finds_each_nearest_point(learning):
    model = learning.model
    rng = np.random.default_rng(4)
    for state in [s for s, labels in model.states.items() if 1 <= len(labels) <= 3][:6]:
        X = np.array([0.02, -0.01, 0.05, 0.01]) + rng.normal(0, [0.003, 0.003, 0.05, 0.003], (20, 4))
        many = model.project_many(state, X)
        assert np.abs(model.phi(state, many)).max() < 1e-9
        W = weights(model.characteristic_length) ** 2
        for x, m in zip(X, many, strict=True):  # optimality: the step is orthogonal to the surface
            J = model.gradient(state, m)
            null = np.linalg.svd(J)[2][J.shape[0]:]
            assert np.abs(null @ (W * (m - x))).max() < 1e-8


def test_chapter_4_options_need_the_commands_stage(tmp_path):
    out = subprocess.run([sys.executable, "-m", "pbd_drake.cli", "learn", "--stage", "cspace", "--plots",
                          str(tmp_path)], capture_output=True, text=True)
    assert out.returncode == 2 and "--plots" in out.stderr and "Traceback" not in out.stderr
    assert not any(tmp_path.iterdir())
    out = subprocess.run([sys.executable, "-m", "pbd_drake.cli", "learn", "--stage", "cspace", "--least-length"],
                         capture_output=True, text=True)
    assert out.returncode == 2 and "--least-length" in out.stderr and "Traceback" not in out.stderr


def test_force_aided_regression_on_the_bundled_set(task, learning):
    """§6.3.1 against the truth (scoring only): the force turns the one normal whose free side the
    motion got wrong, fixes the vertex the position data leave open, and makes no normal worse."""
    from pbd_drake.evaluation.cspace_tables import cspace_report

    report = cspace_report(learning, load_recordings(), task)
    g = report["regression"]
    assert g["force_aided_labels"] >= 5 and g["normals_worse_with_force"] == 0
    assert g["normal_within_tolerance"] >= g["normal_within_tolerance_position_only"]
    assert 0.2 <= g["friction"] <= 0.4                     # the simulated Coulomb friction is 0.3
    rows = {c["label"]: c for c in report["constraints"]}
    aided = [c for c in rows.values() if c.get("force_samples") and "vertex_error" in c]
    assert sum(c["vertex_error"] for c in aided) < 0.25 * sum(c["vertex_error_position_only"] for c in aided)
    turned = [c for c in aided if c["sign_flipped_by_force"]]
    assert turned and all(c["normal_error_position_only"] > 1.5 > 0.2 > c["normal_error"] for c in turned)
    without = learn_cspace(load_recordings(), force_aided=False)
    assert without.force is None and all(without.fits[k].params == learning.position_fits[k].params
                                         for k in without.fits)
