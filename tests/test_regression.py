"""C-surface regression (thesis §3.5): each model recovers known parameters from noisy samples."""

import numpy as np
import pytest

from pbd_drake.learning.regression import (coefficients_from_params, params_from_coefficients, tls_fit,
                                           transformed)
from pbd_drake.task.contacts import pair_from_label, phi, phi_gradient, true_parameters


def on_surface(params, n, rng, theta_range=0.2):
    """``n`` configurations with φ = 0, spread over y, z, θ and δ."""
    X = np.column_stack([rng.uniform(-0.02, 0.05, n), rng.uniform(-0.03, 0.03, n),
                         rng.uniform(-theta_range, theta_range, n), rng.uniform(0.0, 0.03, n)])
    for _ in range(6):  # Newton along the gradient
        g = phi_gradient(params, X)
        X -= (phi(params, X) / np.sum(g * g, axis=1))[:, None] * g
    return X


@pytest.mark.parametrize("label", ["a-11", "j-2", "q-7", "h-22"])   # hve, hev, bev, bve
def test_each_model_recovers_known_parameters(task, label):
    truth = true_parameters(task.geometry, pair_from_label(task.geometry, label))
    rng = np.random.default_rng(7)
    X = on_surface(truth, 1500, rng, theta_range=0.4)
    assert np.abs(phi(truth, X)).max() < 1e-10
    sigma = np.array([2.5e-4, 2.5e-4, 2.6e-3, 2.5e-4])
    noisy = X + rng.normal(0, sigma, X.shape)
    # ten gains: the configuration moved 1 mm toward the surface across each
    g = phi_gradient(truth, X[:10])
    toward = -0.001 * g / np.linalg.norm(g, axis=1, keepdims=True)
    motions = np.stack([X[:10], toward, np.tile([1.0, 0, 0, 0], (10, 1))], axis=1)
    fit = tls_fit(truth.type, noisy, motions)
    assert fit.sign_from == 10
    p = fit.params
    assert np.hypot(p.e - truth.e, p.f - truth.f) < 0.02
    assert abs(p.c - truth.c) < 0.002 and abs(p.d - truth.d) < 0.002 and abs(p.b - truth.b) < 0.002
    assert fit.rmse < 2 * 0.0004


@pytest.mark.parametrize("label", ["a-11", "j-2", "q-7", "h-22"])
def test_transformed_variables_are_linear_in_the_coefficients(task, label):
    truth = true_parameters(task.geometry, pair_from_label(task.geometry, label))
    X = np.random.default_rng(1).uniform(-0.05, 0.05, (50, 4))
    np.testing.assert_allclose(transformed(truth.type, X) @ coefficients_from_params(truth), phi(truth, X),
                               atol=1e-12)
    back = params_from_coefficients(truth.type, 3.0 * coefficients_from_params(truth))
    assert back.as_dict() == pytest.approx(truth.as_dict())


def test_little_range_leaves_the_normal_right_and_says_so(task):
    truth = true_parameters(task.geometry, pair_from_label(task.geometry, "h-22"))
    rng = np.random.default_rng(3)
    narrow = on_surface(truth, 400, rng, theta_range=0.002)
    wide = on_surface(truth, 400, rng, theta_range=0.2)
    sigma = np.array([2.5e-4, 2.5e-4, 2.6e-3, 2.5e-4])
    fit_narrow = tls_fit(truth.type, narrow + rng.normal(0, sigma, narrow.shape))
    fit_wide = tls_fit(truth.type, wide + rng.normal(0, sigma, wide.shape))
    assert abs(abs(fit_narrow.params.f) - abs(truth.f)) < 0.02          # the normal still holds
    assert fit_narrow.conditioning < 0.1 * fit_wide.conditioning       # ... the vertex does not
