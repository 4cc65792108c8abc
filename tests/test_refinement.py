"""The pose-data checks that keep the refinement from merging two constraints."""

import numpy as np
import pytest

from pbd_drake.learning.refinement import bias_tolerance, near_fraction, surface_bias
from pbd_drake.task.contacts import true_parameters

SIGMA = 2.5e-4


@pytest.fixture
def surface(task):
    """Samples on the true a-11 surface (head tip on the left rebate bottom), by true placement."""
    params = true_parameters(task.geometry, task.oracle.by_label["a-11"])
    rng = np.random.default_rng(1)
    n = 400
    th = rng.uniform(-0.05, 0.05, n)
    dl = rng.uniform(0.005, 0.02, n)
    y = rng.uniform(0.025, 0.031, n)
    # solve φ = 0 for z at each (y, θ, δ): φ is affine in z with slope ∂φ/∂z
    from pbd_drake.task.contacts import phi, phi_gradient
    X = np.column_stack([y, np.zeros(n), th, dl])
    X[:, 1] -= phi(params, X) / phi_gradient(params, X)[:, 1]
    assert np.abs(phi(params, X)).max() < 1e-12
    return params, X, rng


def test_a_blob_one_noise_width_off_the_surface_is_biased(surface):
    params, X, rng = surface
    blob = X[:60] + rng.normal(0, SIGMA, (60, 4)) * [1, 1, 0, 0]
    assert surface_bias(params, blob) <= bias_tolerance(len(blob), SIGMA)
    normal = np.array([params.e, params.f])
    shifted = blob.copy()
    shifted[:, :2] += 1.2 * SIGMA * normal  # still within an RMS test's 2σ, but off the surface
    from pbd_drake.task.contacts import phi

    assert np.sqrt(np.mean(phi(params, shifted) ** 2)) < 2 * SIGMA
    assert surface_bias(params, shifted) > bias_tolerance(len(shifted), SIGMA)


def test_bias_tolerance_counts_correlated_samples_only_so_far():
    assert bias_tolerance(25, SIGMA) == pytest.approx(3 * SIGMA / 5)
    assert bias_tolerance(10_000, SIGMA) == bias_tolerance(25, SIGMA)
    assert bias_tolerance(4, SIGMA) == pytest.approx(3 * SIGMA / 2)


def test_near_fraction_tells_interpolation_from_extrapolation(surface):
    params, X, _ = surface
    inside = X[::7]
    assert near_fraction("hve", X, inside, 0.002, 0.09) == 1.0
    far = X[:20].copy()
    far[:, 0] += 0.02  # 20 mm along the bottom from any sample of X
    assert near_fraction("hve", X, far, 0.002, 0.09) == 0.0
    turned = X[:20].copy()
    turned[:, 2] += 0.3  # the same positions, turned by 0.3 rad (27 mm in the metric)
    assert near_fraction("hve", X, turned, 0.002, 0.09) == 0.0
