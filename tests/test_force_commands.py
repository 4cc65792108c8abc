"""Force commands (thesis §4.4) on the toy plane of the position-command tests."""

import numpy as np
from scipy.signal import welch

from pbd_drake.learning import force_commands as fc
from pbd_drake.learning import position_commands as pc
from pbd_drake.task.metric import weights
from test_position_commands import RHO, toy  # noqa: F401  (fixture)


def _with_wrenches(demos, rng):
    """Give every span a pushing wrench: 2 N into the plane (−z on the spindle's side, so the
    spindle presses +z... sign as measured), friction along the motion, sensor noise."""
    out = []
    for demo in demos:
        spans = []
        for sp in demo:
            n = len(sp.X)
            v = np.gradient(sp.X[:, :2], axis=0)
            t = v / (np.linalg.norm(v, axis=1, keepdims=True) + 1e-12)
            W = np.zeros((n, 3))
            W[:, 1] = -2.0 + 0.3 * np.sin(np.linspace(0, 3, n))     # normal load, slowly varying
            W[:, :2] += 0.3 * 2.0 * t                               # friction: tangential
            W[:, 2] = 0.01 * rng.normal(size=n)
            W += rng.normal(0, [0.2, 0.2, 0.005], (n, 3))           # F/T sensor noise
            spans.append(sp.__class__(sp.demo, sp.index, sp.state, sp.previous, sp.next, sp.X, W, sp.t))
        out.append(spans)
    return out


def _plan(model, demos, state, a, b):
    params = pc.PositionParameters()
    roadmap = pc.build_roadmap(model, state, pc.spans_by_state(demos), params, np.random.default_rng(0))
    cmd = pc.plan_position_command(roadmap, a, b, params)
    return roadmap, cmd, fc.force_command(model, roadmap, cmd)


def test_force_is_normal_continuous_and_smoothed(toy):  # noqa: F811
    model, demos = toy
    demos = _with_wrenches(demos, np.random.default_rng(2))
    roadmap, cmd, force = _plan(model, demos, 10, 11, 12)
    F = force.F
    assert set(force.kind) >= {"a", "b"}                        # demonstrated and generated points
    tang = fc.tangential_fraction(model, 10, cmd.X, F)
    assert tang.max() < 0.01
    np.testing.assert_allclose(F[:, 0], 0.0, atol=1e-9)          # friction along y removed
    assert np.all(F[:, 1] < 0)                                    # keeps pressing into the plane
    # continuous: no step bigger than a few times the typical one
    steps = np.linalg.norm(np.diff(F, axis=0), axis=1)
    assert steps.max() < 0.1 * np.abs(F[:, 1]).mean()
    # smoothing lowers the power above 10 Hz by at least 10x on a demonstrated segment
    seg = max(roadmap.interior, key=lambda s: len(s.X))
    projected, smoothed = fc.clean_segment_force(model, 10, seg.X, seg.span.W, fc.ForceParameters())
    f, p0 = welch(projected[:, 1], fs=120.0, nperseg=64)
    _, p1 = welch(smoothed[:, 1], fs=120.0, nperseg=64)
    assert p1[f > 10].sum() * 10 <= p0[f > 10].sum()


def test_force_basis_is_orthonormal_and_spans_the_gradients(toy):  # noqa: F811
    model, _ = toy
    x = np.array([0.0, 0.0, 0.1, 0.0])
    S = fc.force_basis(model, 11, x)
    assert S.shape == (3, 2)
    np.testing.assert_allclose(S.T @ S, np.eye(2), atol=1e-12)
    G = model.gradient(11, x)[:, :3] / weights(RHO)[:3]
    np.testing.assert_allclose(S @ (S.T @ G.T), G.T, atol=1e-12)
    assert fc.force_basis(model, 2, x).shape == (3, 0)


def test_a_cubic_bridges_undemonstrated_points():
    # the magnitudes of eq. 4.12 meet both ends and their rates (eq. 4.10)
    f0, f1, d0, d1, L = 1.0, 3.0, 0.5, -2.0, 0.02
    h = 1e-9

    def f(s):
        return fc.magnitude_spline(f0, f1, d0, d1, L, s)

    assert np.isclose(f(0.0), f0) and np.isclose(f(L), f1)
    assert np.isclose((f(h) - f(0.0)) / h, d0, rtol=1e-3) and np.isclose((f(L) - f(L - h)) / h, d1, rtol=1e-3)
