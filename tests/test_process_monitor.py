"""The learned process monitor: features, filter, scoring, files."""

import numpy as np
import pytest

from pbd_drake.demonstration.recording import load_recordings
from pbd_drake.errors import InputError
from pbd_drake.learning import process_monitor as pm
from pbd_drake.learning import support_extent
from pbd_drake.learning.partial_cspace import learn_cspace


@pytest.fixture(scope="module")
def trained():
    recordings = load_recordings()
    learning = learn_cspace(recordings)
    support = pm.support_points(learning.data, exclude=5)   # as the leave-one-out scoring does
    return recordings, learning.model, pm.train(learning.model, recordings[:5], support=support)


def test_causal_average_uses_only_the_past():
    A = np.arange(12.0).reshape(6, 2)
    out = pm.causal_average(A, 3)
    expected = np.array([A[max(0, i - 2):i + 1].mean(axis=0) for i in range(6)])
    assert np.allclose(out, expected)
    B = A.copy()
    B[4:] = 1e6                       # the future does not change the past
    assert np.allclose(pm.causal_average(B, 3)[:4], out[:4])


def test_transition_rows_are_distributions(trained):
    _, model, monitor = trained
    T = np.exp(monitor.log_transition(model))
    assert np.allclose(T.sum(axis=1), 1.0)
    i = monitor.states.index(model.free_state)
    assert T[i, i] == pytest.approx(1 - monitor.switch_rate)
    for a, b in monitor.events:       # demonstrated events are far likelier than unseen changes
        if a in monitor.states and b in monitor.states:
            ia, ib = monitor.states.index(a), monitor.states.index(b)
            assert T[ia, ib] > 100 * T[ia][~np.isin(np.arange(len(T)), [ia])].min()


def test_step_is_track_one_sample_at_a_time(trained):
    recordings, model, monitor = trained
    r = recordings[5]
    X, W = pm.causal_average(r.pose[:200], monitor.window), pm.causal_average(r.wrench[:200], monitor.window)
    b = monitor.initial_belief(model.free_state)
    stepped = []
    for x, w in zip(X, W, strict=True):
        b = monitor.step(model, b, x, w)
        stepped.append(monitor.states[int(np.argmax(b))])
    assert stepped == monitor.track(model, r.pose[:200], r.wrench[:200]).tolist()


def test_a_few_samples_get_the_kd_trees_extent_by_brute_force_to_the_bit(trained, monkeypatch):
    """Online (a sample at a time) the extent is measured over every support point at once;
    the features are those of the KD-tree queries exactly, the supports moved or not."""
    recordings, model, monitor = trained
    r = recordings[5]
    X, W = r.pose[::400][:6], r.wrench[::400][:6]
    assert len(X) <= support_extent.FEW_SAMPLES
    moved = {"left_support": np.array([0.001, -0.0005]), "right_support": np.array([-0.0007, 0.0003])}
    spread = {"left_support": np.array([3e-4, 2e-4]), "right_support": np.array([4e-4, 1e-4])}
    for shift, sigma in ((None, None), (moved, spread)):
        brute = pm.features(model, monitor.states, monitor.wrench_noise, X, W, monitor.trees(model), shift, sigma)
        with monkeypatch.context() as m:
            m.setattr(support_extent, "FEW_SAMPLES", 0)
            queried = pm.features(model, monitor.states, monitor.wrench_noise, X, W, monitor.trees(model), shift,
                                  sigma)
        np.testing.assert_array_equal(brute, queried)
        assert (brute[:, :, 6] < 0).any()                # the extent feature is in play


def test_a_folds_training_parts_are_the_rows_of_all_and_train_the_same_monitor(trained):
    """Leave-one-out computes the features but the extent once for all folds: a fold's rows of
    them train, to the bit, the monitor that its recordings alone train."""
    recordings, model, monitor = trained
    learning = learn_cspace(recordings)
    every = pm.training_parts(model, recordings)
    alone = pm.training_parts(model, recordings[:5])
    fold = every.rows(np.arange(len(alone.out)))        # the first five recordings' samples come first
    for name in ("out", "near", "Xw"):
        np.testing.assert_array_equal(getattr(fold, name), getattr(alone, name), err_msg=name)
    support = pm.support_points(learning.data, exclude=5)
    assert pm.train(model, recordings[:5], support=support, parts=fold) == monitor
    with pytest.raises(ValueError, match="samples"):                 # another set's parts are refused
        pm.train(model, recordings[:4], support=support, parts=fold)
    assert not every.out[:, :, [1, 6]].any()             # the extent's columns are left to with_extent


def test_the_prediction_over_the_possible_states_is_the_sum_over_all(trained):
    _, model, monitor = trained
    T = monitor.log_transition(model)
    rng = np.random.default_rng(0)
    b = np.where(rng.random(len(T)) < 0.2, rng.normal(-5.0, 3.0, len(T)), -np.inf)
    full = pm.log_sum_exp(b[:, None] + T, axis=0)
    np.testing.assert_array_equal(pm.predict(b, T), full)
    nothing = np.full(len(T), -np.inf)                  # no state possible: the sum over all, -inf
    with np.errstate(divide="ignore"):
        np.testing.assert_array_equal(pm.predict(nothing, T), pm.log_sum_exp(nothing[:, None] + T, axis=0))


def test_held_out_demonstration_is_mostly_recognised(trained):
    recordings, model, monitor = trained
    r = recordings[5]                 # not in the training set
    predicted = monitor.track(model, r.pose, r.wrench)
    truth = r.sample_states()
    assert predicted[0] == model.free_state
    assert np.mean(predicted == truth) > 0.8
    assert predicted[-1] == model.goal_state


def test_score_run_counts_events_and_delays():
    truth = np.array([2, 2, 5, 5, 5, 7, 7, 1, 1])
    predicted = np.array([2, 2, 2, 5, 5, 5, 5, 5, 1])
    t = np.arange(9) / 100.0
    correct, events, recognised, delays, confusion = pm.score_run(truth, predicted, t)
    assert correct == 5 and events == 3 and recognised == 2   # 7 never reported
    assert delays == pytest.approx([0.01, 0.01])
    assert confusion[(7, 5)] == 2 and confusion[(2, 2)] == 2


def test_support_points_leave_out_a_recording():
    learning = learn_cspace(load_recordings())
    full, without = pm.support_points(learning.data), pm.support_points(learning.data, exclude=4)
    assert all(len(P) <= pm.MonitorConfig().support_points for P in full.values())
    assert all(len(P) <= 50 for P in pm.support_points(learning.data, most=50).values())
    only_d5 = [lab for lab, d in learning.data.items() if set(d.source[:, 0]) == {4}]
    assert only_d5 and all(lab in full and lab not in without for lab in only_d5)


def test_round_trip_and_bad_files(trained):
    _, _, monitor = trained
    again = pm.ProcessMonitorModel.from_dict(monitor.to_dict())
    assert again == monitor and set(again.support) == set(monitor.support)
    bad = monitor.to_dict()
    bad["features"] = ["residual"]
    with pytest.raises(InputError, match="process_monitor.features"):
        pm.ProcessMonitorModel.from_dict(bad)
    bad = monitor.to_dict()
    bad["theta"] = [1.0]
    with pytest.raises(InputError, match="process_monitor.theta: theta has the wrong length"):
        pm.ProcessMonitorModel.from_dict(bad)


def test_the_tunables_are_saved_with_the_monitor_and_read_back(trained):
    _, _, monitor = trained
    d = monitor.to_dict()
    assert d["config"] == pm.MonitorConfig().to_dict()
    changed = pm.ProcessMonitorModel.from_dict({**d, "config": {**d["config"], "beam": 6.0, "support_points": 9}})
    assert changed.config == pm.MonitorConfig(beam=6.0, support_points=9)
    assert changed != monitor and changed.to_dict()["config"]["beam"] == 6.0


def test_a_monitor_saved_without_tunables_runs_with_the_defaults(trained):
    _, _, monitor = trained
    d = monitor.to_dict()
    del d["config"]                      # as skill files were written before the tunables were saved
    again = pm.ProcessMonitorModel.from_dict(d)
    assert again.config == pm.MonitorConfig() and again == monitor
    partial = pm.ProcessMonitorModel.from_dict({**d, "config": {"cap": 50.0}})
    assert partial.config == pm.MonitorConfig(cap=50.0)


@pytest.mark.parametrize("config, field", [([], "process_monitor.config"),
                                           ({"bream": 1.0}, "process_monitor.config.bream"),
                                           ({"beam": 0.0}, "process_monitor.config.beam"),
                                           ({"cap": "x"}, "process_monitor.config.cap"),
                                           ({"support_points": 2.5}, "process_monitor.config.support_points"),
                                           ({"other_fraction": 1.5}, "process_monitor.config.other_fraction")])
def test_bad_tunables_are_refused_by_name(trained, config, field):
    _, _, monitor = trained
    with pytest.raises(InputError, match=field.replace(".", r"\.")):
        pm.ProcessMonitorModel.from_dict({**monitor.to_dict(), "config": config})


def test_the_monitor_runs_with_its_own_tunables(trained):
    recordings, model, monitor = trained
    r = recordings[5]
    X, W = r.pose[:40], r.wrench[:40]
    tight = pm.ProcessMonitorModel.from_dict({**monitor.to_dict(), "config": {"extent_scale": 0.001, "cap": 5.0}})
    assert not np.array_equal(tight.features(model, X, W), monitor.features(model, X, W))
    np.testing.assert_array_equal(monitor.features(model, X, W),
                                  pm.features(model, monitor.states, monitor.wrench_noise, X, W, monitor.trees(model)))


def test_the_tunables_load_from_yaml_as_drake_reads_them():
    from pydrake.common.yaml import yaml_load_typed

    config = yaml_load_typed(schema=pm.MonitorConfig, data="beam: 10.0\nsupport_points: 200\n")
    assert config == pm.MonitorConfig(beam=10.0, support_points=200)
