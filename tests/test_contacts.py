"""True C-surface equations agree with the placed polygons; gradients with finite differences."""

import numpy as np
import pytest

from pbd_drake.task.contacts import (pair_from_label, phi, phi_and_gradients, phi_gradient, signed_distance,
                                     true_parameters)


def _random_configs(n, seed):
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-0.05, 0.08, n), rng.uniform(-0.05, 0.05, n),
                            rng.uniform(-0.6, 0.6, n), rng.uniform(0.0, 0.036, n)])


def test_phi_equals_signed_distance_for_every_pair(task):
    g = task.geometry
    X = _random_configs(5, seed=2)
    for pair in task.oracle.pairs:
        params = true_parameters(g, pair)
        values = phi(params, X)
        direct = [signed_distance(g, pair, x) for x in X]
        np.testing.assert_allclose(values, direct, atol=1e-12, err_msg=pair.label)


def test_gradient_matches_finite_differences(task):
    g = task.geometry
    X = _random_configs(4, seed=3)
    h = 1e-7
    for label in ("a-11", "j-2", "h-22", "g-23", "q-7", "b-9", "a-20", "q-2"):
        params = true_parameters(g, pair_from_label(g, label))
        grad = phi_gradient(params, X)
        for k in range(4):
            step = np.zeros(4)
            step[k] = h
            fd = (phi(params, X + step) - phi(params, X - step)) / (2 * h)
            np.testing.assert_allclose(grad[:, k], fd, atol=1e-6, err_msg=f"{label} d/dx{k}")


def test_all_surfaces_at_once_are_each_one_to_the_bit(task):
    """The batched φ and ∇φ are the single-surface formulas, element for element, every type mixed;
    with supports shifted, each surface is the spindle evaluated that much back."""
    g = task.geometry
    params = [true_parameters(g, pair) for pair in task.oracle.pairs]
    assert {p.type for p in params} == {"hev", "hve", "bev", "bve", "hev_right", "hve_right", "bev_left",
                                        "bve_left"}
    X = _random_configs(7, seed=4)
    Z, G = phi_and_gradients(params, X)
    assert Z.shape == (7, len(params)) and G.shape == (7, len(params), 4)
    for k, p in enumerate(params):
        np.testing.assert_array_equal(Z[:, k], phi(p, X))
        np.testing.assert_array_equal(G[:, k], phi_gradient(p, X))
    shift = np.random.default_rng(5).normal(0.0, 0.002, (len(params), 2))
    Zs, Gs = phi_and_gradients(params, X, shift)
    for k, p in enumerate(params):
        back = X - np.r_[shift[k], 0.0, 0.0]
        np.testing.assert_allclose(Zs[:, k], phi(p, back), atol=1e-15)
        np.testing.assert_allclose(Gs[:, k], phi_gradient(p, back), atol=1e-15)
    Z1, G1 = phi_and_gradients(params[:1], X)
    np.testing.assert_array_equal(Z1[:, 0], Z[:, 0])
    np.testing.assert_array_equal(G1[:, 0], G[:, 0])


def test_types_and_parameter_meaning(task):
    g = task.geometry
    a11 = pair_from_label(g, "a-11")
    assert (a11.type, a11.kind, a11.nominal) == ("hve", "ve", True)
    p = true_parameters(g, a11)
    assert (p.c, p.d) == pytest.approx((0.009, 0.1125))           # vertex a in the head frame
    assert np.hypot(p.e, p.f) == pytest.approx(1.0)                # unit normal of edge 11
    assert pair_from_label(g, "j-2").type == "hev"
    assert pair_from_label(g, "q-7").type == "bev"
    assert pair_from_label(g, "g-23").type == "bve"
    assert pair_from_label(g, "a-20").type == "hve_right"
    assert pair_from_label(g, "q-2").type == "hev_right"
    assert pair_from_label(g, "e-9").type == "bve_left"
    assert pair_from_label(g, "i-6").type == "bev_left"


def test_bad_labels_are_rejected(task):
    g = task.geometry
    for bad in ("a-3", "i-9", "zz-1", "a", "a-x"):
        with pytest.raises(ValueError):
            pair_from_label(g, bad)


def test_hidden_head_features_are_not_candidates(task):
    labels = {p.label for p in task.oracle.pairs}
    # c, d are the head's inner corners and 3 its inner end: always inside the body
    assert not any(lab.startswith(("c-", "d-")) for lab in labels)
    assert not any(lab.endswith("-3") for lab in labels)
    assert "a-11" in labels and "b-9" in labels


def test_a_states_gradient_at_one_configuration_is_phi_gradient_to_the_bit(task):
    """``CSpaceModel.gradient`` (the controllers' call at every update, on floats) gives
    :func:`phi_gradient`'s rows exactly, every type, signed zeros included; a changed parameter
    is seen."""
    from dataclasses import replace

    from pbd_drake.learning.cspace import CSpaceModel, LearnedConstraint

    g = task.geometry
    pairs = task.oracle.pairs
    cons = {p.label: LearnedConstraint(p.label, true_parameters(g, p), 1e-4, 10, 1.0) for p in pairs}
    labels = sorted(cons)
    states = {i + 10: labels[i:i + 3] for i in range(0, len(labels), 3)} | {2: []}
    model = CSpaceModel(cons, states)
    for x in _random_configs(20, seed=6):
        for s, labs in states.items():
            expected = (np.vstack([phi_gradient(cons[lab].params, np.atleast_2d(x))[0] for lab in labs])
                        if labs else np.zeros((0, 4)))
            assert model.gradient(s, x).tobytes() == expected.tobytes(), (s, x)
    lab = states[10][0]
    moved = replace(cons[lab].params, e=-cons[lab].params.e)
    model.constraints[lab] = replace(cons[lab], params=moved)
    x = _random_configs(1, seed=7)[0]
    np.testing.assert_array_equal(model.gradient(10, x)[0], phi_gradient(moved, np.atleast_2d(x))[0])
