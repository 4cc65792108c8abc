"""The rig's LeafSystems, each alone: fixed inputs in, outputs checked."""

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce

from pbd_drake.demonstration.features import TaskFeatures
from pbd_drake.demonstration.hand import BaseBoardFriction, Hand, HandConfig
from pbd_drake.demonstration.person import DemonstratorConfig, Person
from pbd_drake.demonstration.sensors import LiveContactMonitor, PoseSensor, SpindleWrench, SupportForceSensor
from pbd_drake.demonstration.strategies import phase_plan


def test_hand_is_an_impedance_toward_its_target():
    hand = Hand(HandConfig(tremor_force=0.0, tremor_torque=0.0), spindle_mass=0.17, spindle_inertia=5e-4, seed=0)
    ctx = hand.CreateDefaultContext()
    hand.GetInputPort("spindle_state").FixValue(ctx, np.zeros(8))
    hand.GetInputPort("hand_command").FixValue(ctx, [0.01, -0.02, 0.1, 0, 0, 0, 1.0])
    f = hand.GetOutputPort("generalized_force").Eval(ctx)
    np.testing.assert_allclose(f, [400 * 0.01, 400 * -0.02, 4.0 * 0.1, 0.0])
    hand.GetInputPort("hand_command").FixValue(ctx, [0.01, -0.02, 0.1, 0, 0, 0, 0.0])
    np.testing.assert_allclose(hand.GetOutputPort("generalized_force").Eval(ctx), 0.0)   # let go


def test_hand_tremor_is_small_and_fast():
    hand = Hand(HandConfig(), 0.17, 5e-4, seed=3)
    t = np.arange(0, 2, 1e-3)
    tremor = np.array([hand.tremor(ti) for ti in t])
    assert 0.02 < tremor[:, 0].std() < 0.1
    spectrum = np.abs(np.fft.rfft(tremor[:, 0]))
    freq = np.fft.rfftfreq(len(t), 1e-3)
    assert 7.5 < freq[np.argmax(spectrum)] < 12.5


def test_base_board_friction_opposes_sliding():
    fr = BaseBoardFriction(mu=0.3, weight=1.0, radius=0.02)
    ctx = fr.CreateDefaultContext()
    fr.GetInputPort("spindle_state").FixValue(ctx, [0, 0, 0, 0, 0.1, 0.0, 0, 0])
    f = fr.GetOutputPort("generalized_force").Eval(ctx)
    np.testing.assert_allclose(f[:2], [-0.3, 0.0])
    fr.GetInputPort("spindle_state").FixValue(ctx, [0, 0, 0, 0, 0.0005, 0.0, 0, 0])
    assert abs(fr.GetOutputPort("generalized_force").Eval(ctx)[0]) < 0.3    # regularised near rest


def test_pose_sensor_adds_scaled_noise():
    sensor = PoseSensor(sigma=[1e-3, 2e-3, 3e-3, 4e-3])
    ctx = sensor.CreateDefaultContext()
    sensor.GetInputPort("spindle_state").FixValue(ctx, [0.1, 0.2, 0.3, 0.01, 9, 9, 9, 9])
    sensor.GetInputPort("noise").FixValue(ctx, [1.0, -1.0, 0.0, 2.0])
    np.testing.assert_allclose(sensor.GetOutputPort("measured_pose").Eval(ctx), [0.101, 0.198, 0.3, 0.018])


def test_support_sensor_reports_what_the_spindle_pushes():
    sensor = SupportForceSensor(joint_index=1, sigma=[0, 0, 0])
    ctx = sensor.CreateDefaultContext()
    reaction = SpatialForce(tau=[0, 0, 0.5], f=[1.0, -2.0, 9.0])    # the world holding the support
    sensor.GetInputPort("reaction_forces").FixValue(ctx, AbstractValue.Make([SpatialForce(), reaction]))
    sensor.GetInputPort("noise").FixValue(ctx, np.zeros(3))
    np.testing.assert_allclose(sensor.GetOutputPort("wrench").Eval(ctx), [-1.0, 2.0, -0.5])


def test_spindle_wrench_moves_the_torque_to_the_body_origin():
    w = SpindleWrench()
    ctx = w.CreateDefaultContext()
    w.GetInputPort("left_wrench").FixValue(ctx, [0.0, 2.0, 0.0])      # +z push on the left support
    w.GetInputPort("right_wrench").FixValue(ctx, [1.0, 0.0, 0.0])
    w.GetInputPort("measured_pose").FixValue(ctx, [0.5, 0.0, 0.0, 0.0])
    F = w.GetOutputPort("measured_wrench").Eval(ctx)
    # torque about the origin 0; about p = (0.5, 0): T - (p_y F_z - p_z F_y) = -(0.5 * 2)
    np.testing.assert_allclose(F, [1.0, 2.0, -1.0])


def test_live_monitor_debounces(task):
    from pydrake.systems.analysis import Simulator

    pm = LiveContactMonitor(task.oracle, rate=120.0, debounce=3)
    ctx = pm.CreateDefaultContext()
    port = pm.GetInputPort("spindle_state")
    port.FixValue(ctx, np.r_[task.x_goal, np.zeros(4)])
    sim = Simulator(pm, ctx)
    sim.Initialize()
    assert pm.GetOutputPort("contact_state").Eval(ctx)[0] == 1
    port.FixValue(ctx, np.r_[-0.05, 0.0, 0.0, 0.0, np.zeros(4)])          # now free
    sim.AdvanceTo(2.5 / 120)                                             # two samples seen
    assert pm.GetOutputPort("contact_state").Eval(ctx)[0] == 1          # not yet reported
    sim.AdvanceTo(3.5 / 120)                                             # the third
    assert pm.GetOutputPort("contact_state").Eval(ctx)[0] == 2


def test_person_plans_and_moves_smoothly(task):
    F = TaskFeatures.from_geometry(task.geometry)
    x0 = F.from_tip([-0.045, 0.045], -0.25, 0.0)
    person = Person(F, DemonstratorConfig("guided", "push-forward"), seed=4, x0=x0, stiffness=np.array([400, 400, 4.0]))
    commands = []
    for k in range(240):                        # two seconds at 120 Hz, nothing felt
        t = k / 120
        person.step(t, x0, 0.0)
        commands.append(person.command(t))
    commands = np.array(commands)
    assert person.history[0].name == "head insertion (guided)"
    assert np.all(np.abs(np.diff(commands[:, :3], axis=0)) < 0.01)     # no jumps in the target
    assert np.ptp(commands[:, 0]) > 0.01                                 # ... but it moves
    assert np.all(commands[:, 6] == 1.0)


def test_phase_plans(task):
    assert [k for k, _ in phase_plan("delayed", "direct-body")] == ["head", "body", "body", "head", "seat"]
    assert [k for k, _ in phase_plan("guided", "creep-over")] == ["head", "body", "seat"]
    with pytest.raises(ValueError, match="direct-body"):
        phase_plan("delayed", "creep-over")
    with pytest.raises(ValueError, match="unknown head"):
        phase_plan("sideways", "creep-over")


def test_features_follow_the_geometry(task):
    F = TaskFeatures.from_geometry(task.geometry)
    assert F.left.mouth == pytest.approx((0.015, 0.041)) and F.right.mouth == pytest.approx((0.015, 0.041))
    assert F.left.inner_z == pytest.approx(0.075) and F.right.inner_z == pytest.approx(-0.075)
    assert F.length == pytest.approx(0.18)
    x = F.from_tip_and_end([0.03, 0.08], [0.02, -0.08])
    np.testing.assert_allclose(F.tip_of(x), [0.03, 0.08], atol=1e-12)
    np.testing.assert_allclose(F.end_of(x), [0.02, -0.08], atol=1e-12)
    g = task.geometry
    head = g.placed("head", x)
    np.testing.assert_allclose(F.tip_of(x), head[:2].mean(axis=0), atol=1e-12)   # a, b: the tip corners
