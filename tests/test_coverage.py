"""How much of a true C-surface a data set covers (the report's range criterion)."""

import numpy as np

from pbd_drake.evaluation.coverage import (COMPARABLE, contact_coordinate, coverage, place_on_surface,
                                           surface_samples)
from pbd_drake.task.contacts import phi, phi_gradient, true_parameters


def _on_surface(task, label, y, th, dl):
    params = true_parameters(task.geometry, task.oracle.by_label[label])
    X = np.column_stack([y, np.zeros_like(y), th, dl])
    X[:, 1] -= phi(params, X) / phi_gradient(params, X)[:, 1]
    return X


def test_goal_lies_on_the_sampled_extent_of_each_goal_contact(task):
    for label in task.goal.contacts:
        pair = task.oracle.by_label[label]
        surf = surface_samples(task.geometry, pair, task.oracle)
        u = contact_coordinate(task.geometry, pair, task.x_goal[None])[0]
        th = task.x_goal[2]
        assert len(surf) > 20, label
        # the goal is a corner of each patch (zero DOF), which the grid reaches to a step or two
        assert surf[:, 0].min() - 2e-3 <= u <= surf[:, 0].max() + 2e-3, label
        assert surf[:, 1].min() - 0.05 <= th <= surf[:, 1].max() + 0.05, label


def test_contact_coordinate_moves_with_the_contact(task):
    # head tip corner a on the rebate bottom (edge 11): sliding the spindle 3 mm along y
    # moves the contact about 3 mm along the (nearly horizontal) edge
    X = _on_surface(task, "a-11", np.array([0.025, 0.028]), np.zeros(2), np.full(2, 0.01))
    u = contact_coordinate(task.geometry, task.oracle.by_label["a-11"], X)
    assert abs(abs(u[1] - u[0]) - 0.003) < 2e-5


def test_a_blob_covers_little_and_a_sweep_of_both_covers_much(task):
    pair = task.oracle.by_label["a-11"]
    rng = np.random.default_rng(3)
    n = 500
    blob = _on_surface(task, "a-11", np.full(n, 0.028), np.zeros(n), np.full(n, 0.01))
    c = coverage(task.geometry, pair, task.oracle, blob)
    assert c.u_span < 1e-9 and c.theta_span < 1e-9 and not c.comparable
    surf = surface_samples(task.geometry, pair, task.oracle)
    pick = surf[rng.integers(len(surf), size=n)]  # feasible (u, θ) spread over the whole patch
    X = place_on_surface(task.geometry, pair, pick[:, 0], pick[:, 1], np.full(n, 0.01))
    assert np.abs(phi(true_parameters(task.geometry, pair), X)).max() < 1e-12
    c = coverage(task.geometry, pair, task.oracle, X)
    assert c.u_fraction > COMPARABLE and c.theta_fraction > COMPARABLE and c.comparable
