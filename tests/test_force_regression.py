"""Force-aided C-surface regression (thesis §6.3.1) on synthetic sliding samples with friction."""

from types import SimpleNamespace

import numpy as np
import pytest

from pbd_drake.learning import force_regression as fr
from pbd_drake.learning.datasets import DataSet
from pbd_drake.learning.regression import tls_fit
from pbd_drake.task.contacts import CSurfaceParams, phi
from pbd_drake.task.metric import weights

RHO = 0.09
RATE = 120.0
POSE_SIGMA = np.array([2.5e-4, 2.5e-4, 2.6e-3, 2.5e-4])
WRENCH_SIGMA = 0.05
MU = 0.3
#: A body vertex (10, 80) mm on a support edge whose normal leans 0.15 rad from +z.
TRUTH = CSurfaceParams("bve", b=0.09, c=0.010, d=0.080, e=float(np.sin(0.15)), f=float(np.cos(0.15)))


def sliding_demonstration(seed: int, amplitude=4e-4, load=6.0):
    """A body sliding to and fro over ``amplitude`` along ``TRUTH`` (the pose noise is of that
    order, so position alone barely fixes the normal), pressed on with ``load`` [N]; the
    recorded wrench is the push into the support with Coulomb friction ``MU``."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, 3.0, 1.0 / RATE)
    th = 0.05 + 0.05 * np.sin(2 * np.pi * 0.7 * t)   # rocked a few degrees
    u = amplitude * np.sin(2 * np.pi * 4.0 * t)                 # along the edge
    y = -0.02 + u * TRUTH.f
    # z on the surface: φ = e (y + cθ c − sθ d) + f (z + sθ c + cθ d) − b = 0
    ct, st = np.cos(th), np.sin(th)
    z = (TRUTH.b - TRUTH.e * (y + ct * TRUTH.c - st * TRUTH.d)) / TRUTH.f - (st * TRUTH.c + ct * TRUTH.d)
    X = np.column_stack([y, z, th, np.zeros_like(t)])
    assert np.abs(phi(TRUTH, X)).max() < 1e-12
    V = np.gradient(X, 1.0 / RATE, axis=0)
    N, T, _ = fr.normal_and_tangent(TRUTH, X, RHO)
    slide = np.sign(np.einsum("nj,nj->n", fr.contact_velocity(TRUTH, X, V), T[:, :2]))
    lam = load * (1.0 + 0.2 * np.sin(2 * np.pi * 0.3 * t))
    reaction = lam[:, None] * N - (MU * slide * lam)[:, None] * T         # dual coordinates
    W = -reaction * weights(RHO)[:3] + rng.normal(0.0, WRENCH_SIGMA, reaction.shape)
    pose = X + rng.normal(0.0, POSE_SIGMA, X.shape)
    rec = SimpleNamespace(t=t, pose=pose,
                          metadata=SimpleNamespace(sample_rate_hz=RATE, wrench_noise=[WRENCH_SIGMA] * 3))
    n = len(t)
    data = DataSet("bve-1", pose, W, np.zeros((0, 3, 4)), [("S", 1)], np.column_stack([np.zeros(n, int), np.arange(n)]),
                   [("bve-1",)], np.zeros(n, dtype=int))
    return rec, data


def normal_error(p, q=TRUTH) -> float:
    return float(np.hypot(p.e - q.e, p.f - q.f))


def test_contact_velocity_of_a_turn_is_omega_cross_r():
    p = CSurfaceParams("bve", 0.0, 0.02, 0.05, 0.0, 1.0)
    X = np.array([[0.0, 0.0, 0.0, 0.0]])
    v = fr.contact_velocity(p, X, np.array([[0.0, 0.0, 2.0, 0.0]]))
    np.testing.assert_allclose(v, [[-2.0 * 0.05, 2.0 * 0.02]])           # ω × r, r = (0.02, 0.05)
    head = CSurfaceParams("hve", 0.0, 0.0, 0.05, 0.0, 1.0)               # the head slides back as δ grows
    np.testing.assert_allclose(fr.contact_velocity(head, X, np.array([[0.0, 0.0, 0.0, 0.1]])), [[0.0, -0.1]])


def test_normal_and_tangent_match_the_c_surface_gradient():
    X = np.array([[-0.02, 0.01, 0.07, 0.0], [0.01, -0.03, -0.2, 0.0]])
    N, T, _ = fr.normal_and_tangent(TRUTH, X, RHO)
    h = 1e-7
    for i in range(3):   # N is ∂φ/∂[y, z, θ] with its θ part over ρ
        dX = X.copy()
        dX[:, i] += h
        d = (phi(TRUTH, dX) - phi(TRUTH, X)) / h
        np.testing.assert_allclose(N[:, i], d / (RHO if i == 2 else 1.0), atol=1e-5)
    np.testing.assert_allclose(np.einsum("nj,nj->n", N[:, :2], T[:, :2]), 0.0, atol=1e-12)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_force_recovers_a_known_normal_from_sliding_samples_with_friction(seed):
    rec, data = sliding_demonstration(seed)
    position = tls_fit("bve", data.X)
    truth_side = position.params if position.params.e * TRUTH.e + position.params.f * TRUTH.f > 0 else \
        fr.flipped(position.params)
    before = normal_error(truth_side)
    fits, reg = fr.force_aided_fits({"bve-1": position}, {"bve-1": data}, [rec], POSE_SIGMA, rho=RHO)
    p = fits["bve-1"].params
    assert normal_error(p) < 0.01, (before, normal_error(p))          # sign and direction
    assert normal_error(p) < before                                   # better than position alone
    vertex = np.hypot(p.c - TRUTH.c, p.d - TRUTH.d)                  # the line of action fixes the vertex
    assert vertex < 0.005 and vertex < np.hypot(position.params.c - TRUTH.c, position.params.d - TRUTH.d)
    assert abs(reg.friction - MU) < 0.03                              # μ from the sliding samples
    record = reg.constraints["bve-1"]
    assert record.force_samples > 100 and record.normal_std < 0.01
    assert record.sign_flipped == (position.params.e * TRUTH.e + position.params.f * TRUTH.f < 0)


def test_the_force_turns_a_normal_whose_free_side_is_wrong():
    rec, data = sliding_demonstration(4)
    position = tls_fit("bve", data.X)
    wrong = fr.flipped(position.params) if position.params.e * TRUTH.e + position.params.f * TRUTH.f > 0 \
        else position.params
    fit = type(position)(wrong, position.rmse, position.samples, position.singular_values, 0)
    fits, reg = fr.force_aided_fits({"bve-1": fit}, {"bve-1": data}, [rec], POSE_SIGMA, rho=RHO)
    assert reg.constraints["bve-1"].sign_flipped
    assert normal_error(fits["bve-1"].params) < 0.01


def test_a_constraint_never_felt_alone_keeps_its_position_fit():
    rec, data = sliding_demonstration(5)
    data.contacts[0] = ("bve-1", "hve-2")       # always with another contact: no force evidence of its own
    position = tls_fit("bve", data.X)
    fits, reg = fr.force_aided_fits({"bve-1": position}, {"bve-1": data}, [rec], POSE_SIGMA, rho=RHO)
    assert fits["bve-1"].params == position.params
    assert reg.constraints["bve-1"].force_samples == 0
    assert reg.friction == fr.DEFAULT_FRICTION   # nothing slid alone
