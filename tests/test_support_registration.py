"""Online registration of the supports (`systems/support_registration.py`)."""

from dataclasses import replace

import numpy as np
import pytest

from pbd_drake.evaluation.coverage import _edge_local, place_on_surface
from pbd_drake.evaluation.monte_carlo import Perturbation, perturbed_task
from pbd_drake.learning.cspace import CSpaceModel, LearnedConstraint
from pbd_drake.systems.support_registration import (
    SUPPORTS,
    RegistrationConfig,
    RegistrationFilter,
    SupportRegistration,
    displaced_params,
    support_of,
)
from pbd_drake.task.contacts import phi, phi_gradient, true_parameters

#: Contacts the demonstrations make with each support (head vertices a, b on the left support's
#: top edge 11, its vertex j on the head's end edge 2; body vertices g, h on the right support's
#: edges 23 and 22), each as a state of its own.
LABELS = ("a-11", "b-11", "j-2", "g-23", "h-22")
RATE = 120.0


def true_cspace(task, conditioning: float = 1.0) -> CSpaceModel:
    """A C-space whose constraints are the nominal geometry's true C-surfaces (as if learned exactly,
    each with ``conditioning``)."""
    constraints = {lab: LearnedConstraint(lab, true_parameters(task.geometry, task.oracle.by_label[lab]), 0.0, 1000,
                                          conditioning) for lab in LABELS}
    states = {2: [], **{100 + i: [lab] for i, lab in enumerate(LABELS)}}
    return CSpaceModel(constraints, states, free_state=2, goal_state=1)


def at_centre(task, support: str, moved, centre) -> np.ndarray:
    """A drawn support displacement (about the polygon's centroid, as the simulation moves it) as
    ``(Δy, Δz, Δθ)`` about ``centre``: the same rigid motion."""
    dy, dz, dth = moved
    cp = task.geometry.polygons[support].vertices.mean(axis=0)
    c, s = np.cos(dth), np.sin(dth)
    R = np.array([[c, -s], [s, c]])
    t = R @ (centre - cp) + cp + np.array([dy, dz]) - centre
    return np.array([t[0], t[1], dth])


def contact_samples(task, moved_task, label, n, rng):
    """``n`` configurations on ``label``'s C-surface in the moved world, the contact spread over the
    middle of its edge and θ over ±0.1 rad, with the rig's pose noise."""
    pair = moved_task.oracle.by_label[label]
    P, Q = _edge_local(moved_task.geometry, pair)
    length = np.linalg.norm(Q - P)
    X = place_on_surface(moved_task.geometry, pair, rng.uniform(0.1, 0.9, n) * length, rng.uniform(-0.1, 0.1, n),
                         np.full(n, 0.002))
    assert np.allclose(phi(true_parameters(moved_task.geometry, pair), X), 0.0, atol=1e-12)
    return X + rng.normal(0.0, RegistrationConfig().pose_sigma, size=X.shape)


def feed(flt, memo, state, X, t0=0.0):
    for k, x in enumerate(X):
        memo = flt.update(memo, t0 + k / RATE, state, x)
    return memo


def test_each_type_belongs_to_its_support():
    assert [support_of(t) for t in ("hve", "hev", "bve", "bev", "hve_right", "bev_left")] == [
        "left_support", "left_support", "right_support", "right_support", "right_support", "left_support"]


def test_a_displaced_surface_is_the_moved_worlds_true_one(task):
    moved = {"left_support": (0.0012, -0.0007, np.radians(0.6)), "right_support": (-0.0009, 0.0011, np.radians(-0.4))}
    world = perturbed_task(task, Perturbation(left_support=moved["left_support"], right_support=moved["right_support"]))
    rng = np.random.default_rng(1)
    X = np.column_stack([rng.uniform(-0.05, 0.05, 50), rng.uniform(0.0, 0.08, 50), rng.uniform(-0.3, 0.3, 50),
                         rng.uniform(0.0, 0.01, 50)])
    centre = np.array([0.01, 0.03])                                        # any centre: the same motion
    for lab in LABELS:
        pair = task.oracle.by_label[lab]
        nominal, truth = true_parameters(task.geometry, pair), true_parameters(world.geometry, pair)
        ours = displaced_params(nominal, at_centre(task, pair.support, moved[pair.support], centre), centre)
        assert np.allclose(phi(ours, X), phi(truth, X), atol=1e-12), lab


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_filter_recovers_a_support_displacement_from_contact(task, seed):
    """Synthetic contact samples with the rig's pose noise, 20 s of contact per constraint: the left
    support within 0.1 mm and 0.05° of the drawn displacement; the right support, seen only through
    two short edges (10 and 25 mm), within 0.1 mm and 0.1°; every error within three of the
    filter's own standard deviations."""
    moved = {"left_support": (0.0011, -0.0008, np.radians(0.5)), "right_support": (-0.0010, 0.0009, np.radians(-0.6))}
    world = perturbed_task(task, Perturbation(left_support=moved["left_support"], right_support=moved["right_support"]))
    flt = RegistrationFilter(true_cspace(task))
    rng = np.random.default_rng(seed)
    n = int(20 * RATE)
    memo, t = flt.start(), 0.0
    for i, lab in enumerate(LABELS):
        memo = feed(flt, memo, 100 + i, contact_samples(task, world, lab, n, rng), t0=t)
        t += 30.0
    assert memo.used > 0.97 * n * len(LABELS) and memo.rejected < 0.01 * n * len(LABELS)   # 0.1 s settles
    sigma = np.sqrt(np.diag(memo.cov))
    for k, (support, angle) in enumerate(zip(SUPPORTS, (0.05, 0.1), strict=True)):
        truth = at_centre(task, support, moved[support], flt.centres[support])
        err = memo.mean[3 * k:3 * k + 3] - truth
        assert np.all(np.abs(err[:2]) < 1e-4), (support, err)
        assert abs(err[2]) < np.radians(angle), (support, np.degrees(err[2]))
        assert np.all(np.abs(err) < 3 * sigma[3 * k:3 * k + 3]), (support, err, sigma)


def test_the_filter_does_not_move_without_contact_on_a_support(task):
    moved = Perturbation(left_support=(0.001, 0.001, 0.01), right_support=(0.001, -0.001, -0.01))
    world = perturbed_task(task, moved)
    flt = RegistrationFilter(true_cspace(task))
    rng = np.random.default_rng(3)
    start = flt.start()
    memo = feed(flt, start, LABELS.index("g-23") + 100, contact_samples(task, world, "g-23", 300, rng))
    assert np.array_equal(memo.mean[:3], start.mean[:3]) and np.array_equal(memo.cov[:3, :3], start.cov[:3, :3])
    assert np.abs(memo.mean[3:]).max() > 2e-4                                # the right support did move
    free = feed(flt, memo, 2, rng.normal(0.0, 0.01, (200, 4)), t0=20.0)     # the free state: nothing to learn
    assert np.array_equal(free.mean, memo.mean) and np.array_equal(free.cov, memo.cov)


def test_poorly_located_contacts_move_their_support_without_turning_it(task):
    """Constraints whose fits leave the contact unlocated along its edge carry the translation only."""
    moved = (0.0008, -0.0006, np.radians(0.5))
    world = perturbed_task(task, Perturbation(left_support=moved))
    flt = RegistrationFilter(true_cspace(task, conditioning=1e-4))
    rng = np.random.default_rng(4)
    memo = flt.start()
    for i, lab in enumerate(LABELS[:3]):
        memo = feed(flt, memo, 100 + i, contact_samples(task, world, lab, 600, rng), t0=10.0 * i)
    assert memo.mean[2] == 0.0 and memo.cov[2, 2] == flt.start().cov[2, 2]          # the rotation: at its prior
    # the translation stands for the support's motion where it was touched: the middle of its edge
    # 11 and its vertex j (what the nominal world says of them: scoring only)
    g = task.geometry
    P, Q = _edge_local(g, task.oracle.by_label["a-11"])
    owner, j = g.vertex_owner("j")
    touched = np.mean([(P + Q) / 2, g.polygons[owner].vertices[j]], axis=0)
    truth = flt.shift_at("left_support", touched, at_centre(task, "left_support", moved, flt.centres["left_support"]))
    assert np.linalg.norm(truth) > 9e-4                                              # a millimetre off
    assert np.linalg.norm(memo.mean[:2] - truth) < 1.5e-4, (memo.mean[:2], truth)


def test_a_misreported_state_is_gated_out(task):
    """Samples far off the reported state's surface (a contact the monitor reports but is not made)."""
    flt = RegistrationFilter(true_cspace(task))
    world = perturbed_task(task, Perturbation(left_support=(0.0, 0.004, 0.0)))   # lifted 4 mm off where it was
    X = contact_samples(task, world, "a-11", 200, np.random.default_rng(5))
    X[:, 1] += 0.01                                                           # 1 cm above it: no contact
    memo = feed(flt, flt.start(), 100, X)
    assert memo.used == 0 and memo.rejected > 150 and np.array_equal(memo.mean, flt.start().mean)


def test_the_system_estimates_in_a_diagram(task):
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource

    moved = (0.0, 0.0008, 0.0)
    world = perturbed_task(task, Perturbation(left_support=moved))
    x = place_on_surface(world.geometry, world.oracle.by_label["a-11"], [0.004], [0.0], [0.002])[0]
    builder = DiagramBuilder()
    reg = builder.AddSystem(SupportRegistration(true_cspace(task), rate=RATE))
    pose = builder.AddSystem(ConstantVectorSource(x))
    state = builder.AddSystem(ConstantVectorSource([100.0]))
    builder.Connect(pose.get_output_port(), reg.GetInputPort("pose"))
    builder.Connect(state.get_output_port(), reg.GetInputPort("contact_state"))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(1.0)
    context = reg.GetMyContextFromRoot(simulator.get_context())
    shift = reg.GetOutputPort("support_displacement").Eval(context)
    sigma = reg.GetOutputPort("displacement_sigma").Eval(context)
    # one contact on the top edge: the lift along its normal is seen, the rest stays at the prior
    n = np.array([true_parameters(task.geometry, task.oracle.by_label["a-11"]).e,
                  true_parameters(task.geometry, task.oracle.by_label["a-11"]).f])
    assert abs(n @ moved[:2]) > 0.00079                                      # moved (nearly) along its normal
    assert n @ shift[:2] == pytest.approx(n @ moved[:2], abs=5e-5)
    assert np.all(shift[3:] == 0.0) and sigma[3] == pytest.approx(RegistrationConfig().prior_sigma[0])
    assert reg.memo(context).used > 100
    # the monitor widens only the C-surfaces of a support not yet registered: the right one here
    unregistered = reg.GetOutputPort("unregistered_sigma").Eval(context)
    assert np.all(unregistered[:3] == 0.0)
    assert np.allclose(unregistered[3:], RegistrationConfig().prior_sigma)


def test_the_monitors_features_move_with_the_supports(task):
    """The learned monitor's features with a support translation are those of the C-surfaces (and
    the data they were seen at) moved with it: evaluating the moved model at x is evaluating the
    model at x − t."""
    from pbd_drake.learning.process_monitor import features

    model = true_cspace(task)
    rng = np.random.default_rng(2)
    X = np.column_stack([rng.uniform(0.0, 0.04, 20), rng.uniform(0.0, 0.02, 20), rng.uniform(-0.1, 0.1, 20),
                         np.full(20, 0.002)])
    W = rng.normal(0.0, 2.0, (20, 3))
    shift = {"left_support": np.array([0.0008, -0.0003]), "right_support": np.array([-0.0005, 0.0006])}
    moved = CSpaceModel({lab: replace(c, params=displaced_params(c.params, (*shift[support_of(c.params.type)], 0.0),
                                                                 np.zeros(2)))
                         for lab, c in model.constraints.items()}, model.states, free_state=2, goal_state=1)
    states = sorted(model.states)
    assert np.allclose(features(model, states, np.full(3, 0.05), X, W, shift=shift),
                       features(moved, states, np.full(3, 0.05), X, W))
    assert not np.allclose(features(model, states, np.full(3, 0.05), X, W),
                           features(moved, states, np.full(3, 0.05), X, W))


def test_an_uncertain_support_place_weakens_its_surfaces_evidence(task):
    """With a support's place uncertain (``shift_sigma``), its C-surfaces' residuals are divided by
    ``√(σ_k² + |∇φ|² σ²)`` and their nearness scaled by the densities' ratio; the other support's,
    and every feature with no uncertainty given, are as before."""
    from pbd_drake.learning.process_monitor import FEATURES, features

    model = true_cspace(task)                      # as if fitted to 0.3 mm
    model = CSpaceModel({lab: replace(c, rmse=3e-4) for lab, c in model.constraints.items()}, model.states,
                        free_state=2, goal_state=1)
    states = sorted(model.states)
    noise = np.full(3, 0.05)
    # 1 mm off the left support's rebate-bottom contact b-11, nowhere near the right support
    x = place_on_surface(task.geometry, task.oracle.by_label["b-11"], [0.004], [0.0], [0.002])[0]
    X = np.array([x + [0.0, 0.001, 0.0, 0.0]])
    W = np.array([[0.0, -3.0, 0.0]])
    plain = features(model, states, noise, X, W)
    zero = {"left_support": np.zeros(2), "right_support": np.zeros(2)}
    assert np.array_equal(features(model, states, noise, X, W, shift_sigma=zero), plain)
    wide = features(model, states, noise, X, W, shift_sigma={"left_support": np.full(2, 1.5e-3),
                                                               "right_support": np.zeros(2)})
    residual, extent = FEATURES.index("residual"), FEATURES.index("extent")
    b11 = states.index(100 + LABELS.index("b-11"))
    g23 = states.index(100 + LABELS.index("g-23"))
    # |φ| = 1 mm: (1/0.3)² ≈ 11 with the place known, (1 / √(0.3² + 1.5²))² ≈ 0.43 with it uncertain
    assert plain[0, b11, residual] == pytest.approx(-(1e-3 / 3e-4) ** 2, rel=0.05)
    assert wide[0, b11, residual] == pytest.approx(-1e-6 / (9e-8 + 2.25e-6), rel=0.05)
    assert wide[0, g23, residual] == plain[0, g23, residual]      # the right support's surfaces as before
    assert np.array_equal(wide[..., extent], plain[..., extent])


def test_a_first_touch_felt_on_a_supports_sensor_counts_as_the_expected_contact(task):
    """In a state with the head on the left support, a load on the right support's own sensor
    along the next state's new right-support contact is that contact while the right support's
    place along that contact's normal is uncertain; a load across its normal, or on a support
    registered along it, is not."""
    model = CSpaceModel(true_cspace(task).constraints, {2: [], 5: ["a-11"], 916: ["a-11", "g-23"]},
                        free_state=2, goal_state=1)
    flt = RegistrationFilter(model)
    prior = flt.start()
    x = place_on_surface(task.geometry, task.oracle.by_label["a-11"], [0.01], [0.0], [0.002])
    n = phi_gradient(model.constraints["g-23"].params, x)[0][:2]
    along = np.zeros((2, 3))
    along[1, :2] = -3.0 * n / np.linalg.norm(n)             # the spindle pushes the support: −reaction
    assert flt.felt_on_supports(["a-11"], 916, x, along, prior.mean, prior.cov) == ["g-23"]
    registered = prior.cov.copy()
    registered[3:6, 3:6] = np.eye(3) * 1e-8                  # the right support known to 0.1 mm, 0.006°
    assert flt.felt_on_supports(["a-11"], 916, x, along, prior.mean, registered) == []
    across = np.zeros((2, 3))
    across[1, :2] = 3.0 * np.array([-n[1], n[0]]) / np.linalg.norm(n)
    assert flt.felt_on_supports(["a-11"], 916, x, across, prior.mean, prior.cov) == []
    assert flt.felt_on_supports(["a-11"], 916, x, 0.2 * along, prior.mean, prior.cov) == []   # below the load


def test_a_contact_on_a_support_registered_along_other_directions_is_felt_along_its_own(task):
    """With the head on the left rebate's back wall (its depth registered, its height not), a
    push on the left support's sensor along the lip's contact (the goal's j-2), beyond what the
    back-wall contact carries, is that contact; a push along the back wall's normal is not, nor a
    sideways load smaller than the wall's push (the friction of the head sliding on it)."""
    model = CSpaceModel(true_cspace(task).constraints, {5: ["a-11"], 1539: ["a-11", "j-2"]},
                        free_state=2, goal_state=1)
    flt = RegistrationFilter(model)
    prior = flt.start()
    x = place_on_surface(task.geometry, task.oracle.by_label["a-11"], [0.5], [0.0], [0.0])
    wall = phi_gradient(model.constraints["a-11"].params, x)[0][:2]
    cov = prior.cov.copy()
    u = wall / np.linalg.norm(wall)                          # known along the wall's normal only
    cov[0:2, 0:2] = 1e-8 * np.outer(u, u) + prior.cov[0, 0] * (np.eye(2) - np.outer(u, u))
    cov[2, 2] = 1e-10                                        # and its rotation
    lip = phi_gradient(model.constraints["j-2"].params, x)[0][:2]
    both = np.zeros((2, 3))
    both[0, :2] = -5.0 * lip / np.linalg.norm(lip) - 4.0 * u   # the back wall's push and the lip's
    assert flt.felt_on_supports(["a-11"], 1539, x, both, prior.mean, cov) == ["j-2"]
    dragged = np.zeros((2, 3))                                  # the wall's push and its friction
    dragged[0, :2] = -2.0 * lip / np.linalg.norm(lip) - 4.0 * u
    assert flt.felt_on_supports(["a-11"], 1539, x, dragged, prior.mean, cov) == []
    wall_only = np.zeros((2, 3))
    wall_only[0, :2] = -4.0 * u
    assert flt.felt_on_supports(["a-11"], 1539, x, wall_only, prior.mean, cov) == []


def test_a_brush_counts_as_the_paths_state_and_a_silent_support_not_at_all(task):
    """While the controller holds the run to be in a state, a monitor state with that state's
    contacts and one more (a brush) registers with the path state's contacts alone; another state
    does not register. With the supports' own sensors, a contact whose support reads no push does
    not register either (the monitor may report a contact a millimetre short of it), nor one whose
    support's load is across its normal (the monitor may take a neighbouring contact for it)."""
    world = perturbed_task(task, Perturbation(left_support=(0.0, 0.0008, 0.0)))
    model = true_cspace(task)
    model = CSpaceModel(model.constraints, {**model.states, 300: ["a-11", "j-2"]}, free_state=2, goal_state=1)
    flt = RegistrationFilter(model)
    X = contact_samples(task, world, "a-11", 240, np.random.default_rng(6))
    a11 = 100 + LABELS.index("a-11")

    def run(state, on_path, loads=None):
        memo = flt.start()
        for k, x in enumerate(X):
            memo = flt.update(memo, k / RATE, state, x, on_path=on_path, support_loads=loads)
        return memo

    alone, brush = run(a11, a11), run(300, a11)
    assert alone.used > 200 and brush.used == alone.used
    np.testing.assert_allclose(brush.mean, alone.mean)                  # j-2's constraint never used
    assert run(100 + LABELS.index("b-11"), a11).used == 0              # another state: nothing
    n = phi_gradient(model.constraints["a-11"].params, X[:1])[0][:2]
    n = n / np.linalg.norm(n)
    pushed, across, silent = np.zeros((2, 3)), np.zeros((2, 3)), np.zeros((2, 3))
    pushed[0, :2] = -3.0 * n                                           # the spindle's push on the support
    across[0, :2] = 3.0 * np.array([-n[1], n[0]])                       # a load no push along a-11 makes
    assert run(a11, a11, pushed).used == alone.used
    assert run(a11, a11, silent).used == 0 and run(a11, a11, across).used == 0


def test_a_push_along_the_next_states_contact_registers_while_the_monitor_sees_neither(task):
    """The controller in a state with a right-support contact the monitor does not see (it
    reports the head's state alone), the body pushing on the right support along the contact
    the next state gains instead: that contact registers the right support (the body met on the
    rebate's wall rather than its bottom); with the path's state expected alone, nothing does."""
    model = CSpaceModel(true_cspace(task).constraints,
                        {2: [], 5: ["a-11"], 1203: ["a-11", "h-22"], 36634: ["a-11", "h-22", "g-23"]},
                        free_state=2, goal_state=1)
    flt = RegistrationFilter(model)
    X = place_on_surface(task.geometry, task.oracle.by_label["g-23"], np.linspace(0.004, 0.006, 120),
                         np.zeros(120), np.full(120, 0.002))
    n = phi_gradient(model.constraints["g-23"].params, X[:1])[0][:2]
    h = phi_gradient(model.constraints["h-22"].params, X[:1])[0][:2]
    assert abs(n @ h) / np.linalg.norm(n) / np.linalg.norm(h) < np.cos(RegistrationConfig().felt_angle)
    loads = np.zeros((2, 3))
    loads[1, :2] = -5.0 * n / np.linalg.norm(n)              # the spindle pushes the support: −reaction

    def run(expected):
        memo = flt.start()
        for k, x in enumerate(X):
            memo = flt.update(memo, k / RATE, 5, x, expected=expected, on_path=1203, support_loads=loads)
        return memo

    ahead, alone = run(36634), run(1203)
    assert ahead.touched[1] and ahead.used > 0
    assert not alone.touched[1] and alone.used == 0


@pytest.mark.parametrize("reopen_after", [0, RegistrationConfig().reopen_after])
def test_an_estimate_a_misread_contact_made_confident_reopens_on_the_true_contacts(task, reopen_after):
    """Two seconds of a contact taken for one a few millimetres from it (the lip on the head's side
    read as the head's vertex on the rebate bottom) make the filter sure of the left support's
    nominal place; the true contact, 2.4 mm further, is then gated out sample after sample. Its
    support's covariance is reopened after ``reopen_after`` updates of nothing but gated-out
    measurements, and the estimate ends at the true shift; without (0), it stays where the misread
    left it. A consistent estimate is never reopened."""
    shift = np.array([0.0, 0.0024, 0.0])
    world = perturbed_task(task, Perturbation(left_support=tuple(shift)))
    flt = RegistrationFilter(true_cspace(task), replace(RegistrationConfig(), reopen_after=reopen_after))
    rng = np.random.default_rng(8)
    b11 = 100 + LABELS.index("b-11")
    misread = feed(flt, flt.start(), b11, contact_samples(task, task, "b-11", 240, rng))
    assert misread.reopened == 0 and np.sqrt(misread.cov[1, 1]) < 2e-4 and abs(misread.mean[1]) < 1e-4
    memo = feed(flt, misread, b11, contact_samples(task, world, "b-11", 600, rng), t0=5.0)
    if reopen_after == 0:
        assert memo.reopened == 0 and memo.rejected > 590 and abs(memo.mean[1]) < 1e-4
    else:
        assert memo.reopened == 1 and memo.mean[1] == pytest.approx(shift[1], abs=1e-4)
        assert np.sqrt(memo.cov[1, 1]) < 2e-4 and np.array_equal(memo.cov[3:, 3:], misread.cov[3:, 3:])
        again = feed(flt, memo, b11, contact_samples(task, world, "b-11", 1200, rng), t0=20.0)
        assert again.reopened == 1 and again.rejected - memo.rejected < 12   # consistent: never again
