"""The thesis's MLP process monitor (the baseline beside the deployed one)."""

from types import SimpleNamespace

import numpy as np
import pytest

from pbd_drake.errors import InputError
from pbd_drake.learning import mlp_monitor as mm

RATE = 120.0


def _recording(name: str, seed: int, n: int = 1440) -> SimpleNamespace:
    """Two states at one pose and one mean force, told apart only by the force's frequency
    content: in state 13 the contact chatters at 30 Hz, in state 2 it does not."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / RATE
    states = np.where((t % 2.0) < 1.0, 2, 13)
    pose = np.array([0.01, -0.02, 0.1, 0.0]) + 2e-4 * rng.normal(size=(n, 4))
    wrench = np.array([0.0, 5.0, 0.0]) + 0.05 * rng.normal(size=(n, 3))
    wrench[:, 1] += np.where(states == 13, 1.5 * np.sin(2 * np.pi * 30.0 * t + rng.uniform(0, 6)), 0.0)
    return SimpleNamespace(t=t, pose=pose, wrench=wrench, metadata=SimpleNamespace(name=name),
                           sample_states=lambda s=states: s)


def test_inputs_are_the_mean_pose_and_the_wrenchs_short_time_spectrum():
    n, w = 64, mm.SPECTRUM_WINDOW
    t = np.arange(n) / RATE
    bin_k = 4                                   # a sinusoid at exactly the 4th bin of the window
    wrench = np.column_stack([np.full(n, 2.0), np.cos(2 * np.pi * bin_k * RATE / w * t), np.zeros(n)])
    pose = np.tile([0.01, 0.02, 0.3, 0.004], (n, 1))
    X = mm.mlp_inputs(pose, wrench, characteristic_length=0.09)
    bins = w // 2 + 1
    assert X.shape == (n, 4 + 3 * bins)
    assert np.allclose(X[:, :4], [0.01, 0.02, 0.09 * 0.3, 0.004])        # [y, z, ρθ, δ]
    spectrum = X[-1, 4:].reshape(3, bins)                                # [Fy, Fz, T/ρ] × bins
    assert spectrum[0, 0] == pytest.approx(2.0) and np.allclose(spectrum[0, 1:], 0, atol=1e-12)
    assert np.argmax(spectrum[1]) == bin_k and spectrum[1, bin_k] == pytest.approx(0.5)
    later = wrench.copy()
    later[40:] += 10.0                                                   # causal: the past does not see it
    assert np.array_equal(mm.mlp_inputs(pose, later, 0.09)[:40], X[:40])


def test_the_mlp_trains_and_tells_states_apart_by_the_force_spectrum():
    monitor = mm.MLPMonitor(characteristic_length=0.09, seed=0).fit([_recording("A", 1), _recording("B", 2)])
    assert monitor.states == [2, 13]
    held = _recording("C", 3)
    predicted = monitor.predict(held.pose, held.wrench)
    truth = held.sample_states()
    settled = np.abs((held.t % 1.0) - 0.5) < 0.35     # away from the changes (the window spans them)
    assert predicted.shape == truth.shape and set(np.unique(predicted)) <= {2, 13}
    assert np.mean(predicted[settled] == truth[settled]) > 0.9
    again = mm.MLPMonitor(characteristic_length=0.09, seed=0).fit([_recording("A", 1), _recording("B", 2)])
    assert np.array_equal(again.predict(held.pose, held.wrench), predicted)   # seeded: reproducible


def test_leave_one_out_scores_the_mlp_as_the_deployed_monitor_is_scored():
    recs = [_recording(f"D{i}", i) for i in range(1, 4)]
    score = mm.cross_validate(recs, characteristic_length=0.09, seed=0)
    assert set(score.per_demo) == {"D1", "D2", "D3"}
    assert score.sample_accuracy > 0.8 and score.events == 3 * 11 and score.recognised >= 30
    doc = score.to_dict()
    assert doc["protocol"] == "leave one demonstration out" and sum(n for _, _, n in doc["confusion"]) == 3 * 1440


def test_bad_training_sets_say_what_is_wrong():
    with pytest.raises(InputError, match="two demonstrations"):
        mm.cross_validate([_recording("A", 1)], characteristic_length=0.09)
    one = _recording("A", 1)
    one.sample_states = lambda: np.full(len(one.t), 2)
    with pytest.raises(InputError, match="at least two states"):
        mm.MLPMonitor(0.09).fit([one])
    with pytest.raises(RuntimeError, match="before fit"):
        mm.MLPMonitor(0.09).predict(one.pose, one.wrench)
