"""The demonstration rig and the bundled set: reproducible, rich enough, noisy like real sensors."""

import numpy as np
import pytest
from conftest import assert_reproduces

from pbd_drake.demonstration.features import TaskFeatures
from pbd_drake.demonstration.recording import load_recordings
from pbd_drake.demonstration.session import (
    BUNDLED_SET,
    DEFAULT_SEED,
    demonstration_seed,
    run_demonstration,
)
from pbd_drake.demonstration.strategies import body_in_rebate, head_in_rebate


@pytest.fixture(scope="module")
def bundled():
    return load_recordings()


def test_bundled_set_covers_the_strategies(bundled):
    strategies = {name for r in bundled for name in r.metadata.strategy}
    assert strategies == {"direct-head", "guided", "delayed", "direct-body", "push-forward", "creep-over"}
    pairs = [tuple(r.metadata.strategy) for r in bundled]
    assert any(pairs.count(p) >= 2 for p in pairs)          # one strategy demonstrated twice
    assert sum(bool(r.metadata.loops) for r in bundled) >= 2


def test_bundled_set_is_rich(task, bundled):
    states = {s for r in bundled for s in r.state_sequence()}
    contacts = {c for r in bundled for c in r.truth_contacts}
    types = {task.oracle.type_of(c) for c in contacts}
    assert len(states) >= 25 and len(contacts) >= 12
    assert {"hev", "hve", "bev", "bve"} <= types


def _phase_routes(task, rec):
    """State sequences of the head- and body-insertion phases, split by where the ends go in."""
    F = TaskFeatures.from_geometry(task.geometry)
    states = rec.sample_states()
    head_in = np.array([head_in_rebate(F, x) for x in rec.true_pose])
    body_in = np.array([body_in_rebate(F, x) for x in rec.true_pose])
    first_head = int(np.argmax(head_in))
    both = int(np.argmax(head_in & body_in))
    compress = lambda seq: tuple(s for i, s in enumerate(seq) if i == 0 or s != seq[i - 1])  # noqa: E731
    if first_head > int(np.argmax(body_in)):                     # delayed: the body went in first
        return compress(states[:int(np.argmax(body_in))]), compress(states[:both])
    return compress(states[:first_head + 1]), compress(states[first_head:both + 1])


def test_two_routes_through_each_phase(task, bundled):
    heads, bodies = zip(*(_phase_routes(task, r) for r in bundled), strict=True)
    assert len(set(heads)) >= 2 and len(set(bodies)) >= 2


def test_loops_show_in_state_sequences(bundled):
    """A demonstration with a loop returns to a state it left (like the thesis's 8-38-8)."""
    for rec in bundled:
        if rec.metadata.loops:
            seq = rec.state_sequence()
            assert len(seq) > len(set(seq)), rec.metadata.name


def test_pose_noise_matches_the_sensor(bundled):
    rec = bundled[0]
    err = rec.pose - rec.true_pose
    sigma = np.array(rec.metadata.pose_noise)
    np.testing.assert_allclose(err.std(axis=0), sigma, rtol=0.1)
    assert np.all(np.abs(err.mean(axis=0)) < 0.2 * sigma)


def test_wrench_noise_in_free_space(bundled):
    rec = bundled[1]
    free = rec.sample_states() == rec.metadata.free_state
    free[:5] = False
    w = rec.wrench[free]
    sigma = np.array(rec.metadata.wrench_noise)
    # the two support sensors' noise adds up: sqrt(2) sigma; no contact, no mean force
    np.testing.assert_allclose(w[:, :2].std(axis=0), np.sqrt(2) * sigma[:2], rtol=0.2)
    assert np.all(np.abs(w[:, :2].mean(axis=0)) < 0.02)


def test_friction_shows_while_sliding(task, bundled):
    """Sliding in one contact, the wrench has a tangential part against the motion (μ = 0.3)."""
    g, o = task.geometry, task.oracle
    ratios = []
    for rec in bundled:
        states = rec.sample_states()
        v = np.gradient(rec.true_pose, rec.t, axis=0)
        for i in range(2, len(rec.t) - 2):
            contacts = o.contacts_of_state(int(states[i]))
            if len(contacts) != 1:
                continue
            (label,) = contacts
            pair = o.by_label[label]
            ebody, ei = g.edge_owner(pair.edge)
            epoly = g.placed(ebody, rec.true_pose[i])
            p, q = epoly[ei], epoly[(ei + 1) % len(epoly)]
            tangent = (q - p) / np.linalg.norm(q - p)
            normal = np.array([tangent[1], -tangent[0]])
            vbody, vi = g.vertex_owner(pair.vertex)
            # velocity of the vertex relative to the edge, along the edge
            h = 1e-3
            xa, xb = rec.true_pose[i] - h * v[i], rec.true_pose[i] + h * v[i]
            rel = ((g.placed(vbody, xb)[vi] - g.placed(ebody, xb)[ei])
                   - (g.placed(vbody, xa)[vi] - g.placed(ebody, xa)[ei]))
            slide = rel @ tangent / (2 * h)
            f = rec.wrench[i, :2]
            fn = abs(f @ normal)
            if abs(slide) > 0.005 and fn > 0.5:
                ratios.append(abs(f @ tangent) / fn)
    assert len(ratios) > 50
    assert 0.15 < np.median(ratios) < 0.6


@pytest.mark.slow(seconds=15)
@pytest.mark.parametrize("index", range(6))  # the whole bundled set: code and data stay in step
def test_a_bundled_demonstration_reproduces_exactly(task, bundled, index):
    rec, info = run_demonstration(task, BUNDLED_SET[index], demonstration_seed(DEFAULT_SEED, index))
    assert_reproduces(rec, bundled[index])
    assert info.stop_reason.endswith("ReachedTerminationCondition")


def test_another_seed_differs_and_reaches_the_goal(task, bundled):
    rec, _ = run_demonstration(task, BUNDLED_SET[4], seed=12345)
    assert not rec.metadata.incomplete
    assert rec.state_sequence()[-1] == 1
    assert not np.array_equal(rec.pose[:100], bundled[4].pose[:100])
