"""The execution cell: the arm, the hybrid controller alone, a closed-loop contact, whole executions, the CLI."""

import json
from dataclasses import replace
import subprocess
import sys

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from pbd_drake.execution.arm import ARM_JOINTS, PLAY_JOINTS, ArmConfig, motor_state_selector, solve_grasp
from pbd_drake.execution.config import ExecutionConfig
from pbd_drake.execution.diagram import MakeExecutionDiagram, _arm_only_plant
from pbd_drake.execution.run import simulate_execution
from pbd_drake.learning.force_commands import force_basis
from pbd_drake.learning.skill import Skill
from pbd_drake.task.contact_type import ContactType
from pbd_drake.systems.hybrid_controller import HybridForcePositionController, HybridGains


@pytest.fixture(scope="module")
def skill(learned):
    return Skill.load(learned[0])


def start(cell, skill, preset, seed=0):
    """A simulator at the first command's start, the arm grasping the block, the sensor noise seeded (as
    ``simulate_execution`` seeds it: otherwise each noise source's seed depends on how many were built before)."""
    from pydrake.common import RandomGenerator

    path = skill.path(preset).states
    first = skill.commands.get(path[0], None, path[1])
    simulator = Simulator(cell.diagram)
    context = simulator.get_mutable_context()
    cell.diagram.SetRandomContext(context, RandomGenerator(seed))
    pc = cell.plant.GetMyMutableContextFromRoot(context)
    cell.models.set_configuration(cell.plant, pc, first.position.X[0])
    for joint, q in zip(cell.arm.joints, solve_grasp(cell.plant, pc, cell.arm), strict=True):
        joint.set_angle(pc, float(q))
    simulator.Initialize()
    return simulator, context, pc


def test_the_arm_reaches_the_task_with_the_tool_down(task, skill):
    cell = MakeExecutionDiagram(task, skill, ExecutionConfig(monitor="oracle"))
    plant = cell.plant
    assert [j.name() for j in cell.arm.joints] == list(ARM_JOINTS)
    gear = [plant.get_joint_actuator(i).default_gear_ratio() for i in plant.GetJointActuatorIndices(cell.arm.instance)]
    assert gear == [127.1, 127.1, 127.1, 65.5, 65.5]
    context = plant.CreateDefaultContext()
    for x in ([-0.12, 0.0, -0.25, 0.0], [0.04, 0.0, 0.0, 0.01], [-0.05, 0.04, 0.4, 0.0], [0.0, -0.05, -0.5, 0.0]):
        cell.models.set_configuration(plant, context, np.array(x))
        q = solve_grasp(plant, context, cell.arm)
        for joint, value in zip(cell.arm.joints, q, strict=True):
            assert joint.position_lower_limits()[0] <= value <= joint.position_upper_limits()[0]
            joint.set_angle(context, float(value))
        X_WG = cell.arm.tool.CalcPoseInWorld(context)
        X_WK = cell.arm.block.CalcPoseInWorld(context)
        assert np.linalg.norm(X_WG.translation() - X_WK.translation()) < 1e-4
        assert X_WG.rotation().matrix()[:, 0] @ [0, 0, -1] > 1 - 1e-6      # the tool points down


def test_backlash_is_a_play_joint_per_motor(task, skill):
    """Each motor drives its link through a play joint limited to ±backlash/2; the controller reads the motors."""
    config = ExecutionConfig(arm=ArmConfig(backlash=(0.001, 0.002, 0.003, 0.004, 0.005)))
    cell = MakeExecutionDiagram(task, skill, config)
    plant, arm = cell.plant, cell.arm
    assert [j.name() for j in arm.play] == list(PLAY_JOINTS)
    for joint, b in zip(arm.play, config.arm.backlash, strict=True):
        assert joint.position_lower_limits()[0] == pytest.approx(-b / 2)
        assert joint.position_upper_limits()[0] == pytest.approx(b / 2)
        assert joint.num_positions() == 1 and plant.num_actuated_dofs(arm.instance) == 5
    # the encoders see the motor side only
    context = plant.CreateDefaultContext()
    for k, (motor, play) in enumerate(zip(arm.joints, arm.play, strict=True)):
        motor.set_angle(context, 0.1 * (k + 1))
        play.set_angle(context, -0.0004)
        motor.set_angular_rate(context, k + 1.0)
        play.set_angular_rate(context, 7.0)
    S = motor_state_selector(plant, arm.instance)
    state = plant.GetPositionsAndVelocities(context, arm.instance)
    assert np.allclose(S @ state, np.r_[0.1 * np.arange(1, 6), np.arange(1, 6)])
    with pytest.raises(ValueError, match="backlash"):
        MakeExecutionDiagram(task, skill, ExecutionConfig(arm=ArmConfig(backlash=(0.001,) * 4)))


ARM_AT_REST = np.concatenate([[0.0, 0.6, -1.3, -0.87, 0.0], np.zeros(5)])   # motor angles [rad], rates [rad/s]


def _one_body_contact(skill):
    """A state of one rigid body constraint (its φ does not depend on the head's compression) and
    a configuration (4,) on its C-surface."""
    state = next(s for s, labels in skill.cspace.states.items()
                 if len(labels) == 1 and not ContactType.of_label(labels[0]).head)
    return state, skill.cspace.project(state, np.array([0.0, 0.0, -0.2, 0.0]))


def _controller(skill, gains, **ports):
    """A hybrid controller with ``gains`` and a context with ``ports`` (name → value) fixed."""
    cc = HybridForcePositionController(skill.cspace, _arm_only_plant(ExecutionConfig().arm), grasp_height=0.042,
                                       gains=gains)
    context = cc.CreateDefaultContext()
    for name, value in ports.items():
        cc.GetInputPort(name).FixValue(context, value)
    return cc, context


def test_controller_splits_force_and_position(task, skill):
    """Position error acts only in the tangent space, force only along the normals; gravity is compensated."""
    arm_plant = _arm_only_plant(ExecutionConfig().arm)
    cc = HybridForcePositionController(skill.cspace, arm_plant, grasp_height=0.042, gains=HybridGains())
    state, x = _one_body_contact(skill)
    context = cc.CreateDefaultContext()
    assert cc.rigid(skill.cspace, state, x).tolist() == [True]
    Q = force_basis(skill.cspace, state, x)
    rho = skill.cspace.characteristic_length
    cc.GetInputPort("measured_pose").FixValue(context, x)
    cc.GetInputPort("surface_state").FixValue(context, [float(state)])
    cc.GetInputPort("arm_state").FixValue(context, ARM_AT_REST)
    cc.GetInputPort("measured_wrench").FixValue(context, np.zeros(3))
    # a position error, no force: u is tangent
    cc.GetInputPort("setpoint").FixValue(context, np.concatenate([x[:3] + [0.002, -0.001, 0.01], np.zeros(3)]))
    u = cc.planar_force(context) / [1, 1, rho]
    assert np.linalg.norm(u) > 1.0 and abs(Q[:, 0] @ u) < 1e-9 * np.linalg.norm(u)
    # no position error, a force: u is normal, f* + K_f (f* - w)
    f = 2.0 * Q[:, 0] * [1, 1, rho]
    cc.GetInputPort("setpoint").FixValue(context, np.concatenate([x[:3], f]))
    u = cc.planar_force(context)
    assert np.allclose(u, (1 + HybridGains().force) * f, atol=1e-9)
    # nothing commanded at the grasp height and level: the torques are gravity compensation
    cc.GetInputPort("setpoint").FixValue(context, np.concatenate([x[:3], np.zeros(3)]))
    pc = arm_plant.CreateDefaultContext()
    motors = [arm_plant.GetJointByName(n) for n in ARM_JOINTS]
    for joint, q in zip(motors, ARM_AT_REST[:5], strict=True):     # the gear play at 0
        joint.set_angle(pc, q)
    height = cc._tool.CalcPoseInWorld(pc).translation()[2]
    cc2 = HybridForcePositionController(skill.cspace, arm_plant, grasp_height=height, gains=HybridGains())
    c2 = cc2.CreateDefaultContext()
    for name in ("measured_pose", "surface_state", "arm_state", "measured_wrench", "setpoint"):
        cc2.GetInputPort(name).FixValue(c2, cc.GetInputPort(name).Eval(context))
    tilt = cc2._tool.CalcPoseInWorld(pc).rotation().matrix()[:, 0]
    expected = -arm_plant.CalcGravityGeneralizedForces(pc)[[j.velocity_start() for j in motors]]
    tau = cc2.torques(c2)
    J = cc2._jacobian(c2)
    residual_tilt = J[:2].T @ (HybridGains().tilt * np.cross(tilt, [0, 0, -1])[:2])
    assert np.allclose(tau, np.clip(expected + residual_tilt, -cc2._limit, cc2._limit), atol=1e-9)


def test_the_force_loop_settles_against_a_stiff_contact(task, skill):
    """A rigid contact gives back, by the next control sample, the push the arm applied along its
    normal (quasi-static: the wrench sensors read the contact's reaction). The loop
    ``w ← f* + K_f (f* − w)`` then has the eigenvalue ``−K_f``: the default gain settles, as a
    gain of 1 does not (a push that flips between two values every sample: the chatter of a
    body vertex at the goal that let the run end on the sample the contact was lost)."""
    state, x = _one_body_contact(skill)
    rho = skill.cspace.characteristic_length
    f = 2.0 * force_basis(skill.cspace, state, x)[:, 0] * [1, 1, rho]

    def error_after(gains, samples=12):
        cc, context = _controller(skill, gains, measured_pose=x, surface_state=[float(state)],
                                  setpoint=np.concatenate([x[:3], f]), arm_state=ARM_AT_REST)
        w = np.zeros(3)                      # the contact just made: nothing felt yet
        for _ in range(samples):
            cc.GetInputPort("measured_wrench").FixValue(context, w)
            w = cc.planar_force(context)     # what the contact gives back at the next sample
        return np.linalg.norm(w - f) / np.linalg.norm(f)

    assert HybridGains().force < 1.0
    assert error_after(HybridGains()) < 0.01
    assert error_after(HybridGains(force=1.0)) > 0.99


def test_a_spindle_run_past_its_setpoint_along_the_push_is_pulled_back(task, skill):
    """Along the commanded push the position is free up to ``travel`` past the setpoint (the
    contact may be a little further than learned); beyond it the position stiffness pulls the
    spindle back, as where the contact is not there. Short of the setpoint nothing is added."""
    assert HybridGains().travel == 0.003
    state, x = _one_body_contact(skill)
    rho = skill.cspace.characteristic_length
    n = force_basis(skill.cspace, state, x)[:, 0]                 # unit, dual coordinates
    f = 2.0 * n * [1, 1, rho]

    def push_at(run, gains):
        """``u`` along ``n`` with the spindle ``run`` [m] past its setpoint along the push."""
        pose = x.copy()
        pose[:3] += run * n / [1, 1, rho]
        cc, context = _controller(skill, gains, surface_state=[float(state)], measured_wrench=f, measured_pose=pose,
                                  arm_state=ARM_AT_REST, setpoint=np.concatenate([x[:3], f]))
        return (cc.planar_force(context) / [1, 1, rho]) @ n

    for run in (-0.005, 0.0, 0.002, 0.0029):
        assert push_at(run, HybridGains()) == push_at(run, HybridGains(travel=0.0))
    pulled = push_at(0.005, HybridGains()) - push_at(0.005, HybridGains(travel=0.0))
    assert np.isclose(pulled, -HybridGains().position * 0.002, rtol=0.01)


def test_controller_position_controls_compliant_contacts(task, skill):
    """A head constraint is held through the spring: position control along its normal, F(t) fed forward."""
    arm_plant = _arm_only_plant(ExecutionConfig().arm)
    gains = HybridGains()
    assert gains.compliant_ratio == 0.5
    cc = HybridForcePositionController(skill.cspace, arm_plant, grasp_height=0.042, gains=gains)
    state = 13
    x = skill.cspace.project(state, np.array([0.0, -0.01, -0.25, 0.01]))
    assert cc.rigid(skill.cspace, state, x).tolist() == [False]
    Pf, Pt = cc.projectors(skill.cspace, state, x)
    assert np.allclose(Pf, 0) and np.allclose(Pt, np.eye(3))
    context = cc.CreateDefaultContext()
    for name, value in (("measured_pose", x), ("surface_state", [13.0]), ("measured_wrench", np.zeros(3)),
                        ("arm_state", ARM_AT_REST)):
        cc.GetInputPort(name).FixValue(context, value)
    rho = skill.cspace.characteristic_length
    error, f = np.array([0.001, -0.002, 0.01]), np.array([0.3, 2.0, 0.02])
    cc.GetInputPort("setpoint").FixValue(context, np.concatenate([x[:3] + error, f]))
    expected = gains.position * error * [1, 1, rho * rho] + f       # K_p (p* - p) + f*, physical units
    assert np.allclose(cc.planar_force(context), expected, atol=1e-9)
    # with compliant_ratio = inf every constraint is force-controlled (the plain Raibert-Craig split)
    plain = HybridForcePositionController(skill.cspace, arm_plant, grasp_height=0.042,
                                          gains=HybridGains(compliant_ratio=float("inf")))
    assert plain.rigid(skill.cspace, state, x).tolist() == [True]


def test_a_contact_is_held_while_its_command_is_traversed(task, skill):
    """In state 13 (the head on the left support) of the time path: the contact holds and the force follows F(t)."""
    path = skill.path("time").states
    assert 13 in path
    cell = MakeExecutionDiagram(task, skill, ExecutionConfig(monitor="oracle", preset="time"))
    simulator, context, pc = start(cell, skill, "time")
    dec, cc = cell.systems["discrete_event_controller"], cell.systems["hybrid_controller"]
    dc, ccx = dec.GetMyContextFromRoot(context), cc.GetMyContextFromRoot(context)
    rho = skill.cspace.characteristic_length
    rows, t = [], 0.0
    while t < 25.0 and dec.outcome(dc) is None:
        t += 1 / 120
        simulator.AdvanceTo(t)
        if int(dec.GetOutputPort("surface_state").Eval(dc)[0]) != 13:
            if rows:
                break
            continue
        if not rows:
            entered, approach = dec.progress(dc).since, dec.progress(dc).approach
        x, w = cc.GetInputPort("measured_pose").Eval(ccx), cc.GetInputPort("measured_wrench").Eval(ccx)
        n = force_basis(skill.cspace, 13, x)[:, 0]
        f_d = dec.GetOutputPort("setpoint").Eval(dc)[3:]
        true = task.oracle.active_contacts(cell.models.configuration(cell.plant, pc))
        rows.append((t, n @ (w / [1, 1, rho]), n @ (f_d / [1, 1, rho]), "b-11" in true,
                     task.oracle.state_id(true) in path[path.index(13) + 1:]))
    rows = np.array(rows, dtype=float)
    assert rows[-1, 0] - rows[0, 0] > 3.0, "state 13 was left too soon"
    # the desired contact (b-11) is not lost while P(t) is traversed. At the very end the head may rock
    # from vertex b onto vertex a a few samples before both touch (13 -> 5, passing 258 within a sample,
    # which the controller accepts): the last 0.2 s before it switched commands are not held to it.
    # Nor at the start: F(t) begins where the demonstrator's force did, at 0.4 N, and with the
    # force-aided C-surfaces the head bounced off once, 0.7 mm for 0.15 s, 0.3 s after it first met the
    # support (seed 0); from half a second after joining the command on, b-11 must hold throughout.
    event = int(np.flatnonzero(rows[:, 4])[0])
    on_command = entered + approach / ExecutionConfig().controller.speed
    held = (rows[:, 0] < rows[-1, 0] - 0.2) & (rows[:, 0] >= on_command + 0.5)
    assert held.sum() > 0.8 * len(rows) and rows[held, 3].all()
    assert (rows[:, 3] == 0).sum() <= 24                                    # any bounce lasts under 0.2 s
    assert rows[-1, 0] - rows[event, 0] < 0.1                              # the event is reported in 0.1 s
    # after 1 s of settling once on the command (the setpoint first goes straight from where the head met
    # the support to the command's nearest point, ControllerConfig.approach, with F(t) held at that point's
    # value meanwhile), the normal force stays within ±30 % of F(t) (0.25 s means: the sensor is noisy).
    # In the first second it is up to 1.5 times F(t) (with the plant's former "sap" approximation and no
    # approach, 0.5 s of settling sufficed).
    settled = rows[rows[:, 0] >= on_command + 1.0][:-3]
    for k in range(0, len(settled) - 30, 30):
        seg = settled[k:k + 30]
        assert 0.7 <= seg[:, 1].mean() / seg[:, 2].mean() <= 1.3, seg[0, 0]


def test_a_whole_execution_runs(task, skill):
    # the learned monitor (the default), as the acceptance asks; `pbd-drake evaluate` gives the rates over
    # seeds (10/10 with the learned monitor and no perturbation when this was written, 8/10 with the oracle)
    result = simulate_execution(skill, task, preset="time", seed=0, config=ExecutionConfig(max_duration_s=40.0))
    assert result.path == skill.path("time").states
    # free, head on the support, into the rebate, in order (258, both head vertices on the support, may
    # pass within a sample)
    seen = iter(result.state_sequence)
    assert result.path[:4] == [2, 13, 258, 5]
    assert all(state in seen for state in (2, 13, 5)), result.state_sequence
    assert result.stop_reason and (result.success == (result.stop_reason == "goal"))
    # the time preset's path is executed to the goal, truly
    assert result.success and result.true_state == 1 and result.state_sequence[-1] == 1, result.stop_reason
    assert 0 < result.task_time_s <= 40.0 and result.wall_time_s > 0 and result.real_time_factor > 0
    assert set(result.computation_s) == {"process_monitor", "event_path_planner", "discrete_event_controller",
                                         "hybrid_controller", "support_registration"}
    assert all(v >= 0 for v in result.computation_s.values())
    # in the world it was demonstrated in, the registration finds the supports where they were
    shift = np.array(result.support_displacement)
    assert np.all(np.abs(shift[[0, 1, 3, 4]]) < 3e-4) and shift[2] == shift[5] == 0.0, shift   # no rotation seen
    assert result.trace.support_displacement.shape == (len(result.trace.t), 6)


def test_execute_cli(learned, tmp_path):
    out = subprocess.run([sys.executable, "-m", "pbd_drake.cli", "execute", "--skill", str(learned[0]),
                          "--preset", "time", "--max-duration", "4", "--html", str(tmp_path / "run.html"),
                          "--json"], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert len(out.stdout.strip().splitlines()) == 1          # one line per run
    d = json.loads(out.stdout)
    for key in ("success", "task_time_s", "state_sequence", "stop_reason", "wall_time_s", "real_time_factor",
                "computation_s"):
        assert key in d
    assert d["stop_reason"] == "max duration" and d["task_time_s"] == pytest.approx(4.0)
    html = (tmp_path / "run.html").read_text()
    assert len(html) > 100_000 and "meshcat" in html.lower()
    bad = subprocess.run([sys.executable, "-m", "pbd_drake.cli", "execute", "--skill", str(learned[0]),
                          "--preset", "fastest"], capture_output=True, text=True)
    assert bad.returncode == 2 and "--preset" in bad.stderr and "Traceback" not in bad.stderr


def test_two_contexts_simulated_alternately_give_what_each_gives_alone(learned, task):
    """Nothing of a run lives in the systems' Python objects: two contexts of one execution cell,
    advanced in turns, end where each ends when simulated alone (the planner's plans and the
    hybrid controller's arm kinematics are cache entries of the context; the controller's
    progress and the registration's filter are its state)."""
    from pydrake.systems.analysis import Simulator

    from pbd_drake.execution.run import initial_context

    skill = Skill.load(learned[0])
    fast = ExecutionConfig(preset="time", controller=replace(ExecutionConfig().controller, speed=0.04))
    cell = MakeExecutionDiagram(task, skill, fast)      # 4x the speed: the first contact within seconds
    path = skill.path("time").states
    X = skill.commands.get(path[0], None, path[1]).position.X
    x0 = X[0]
    dec = cell.systems["discrete_event_controller"]

    def final(context):
        plant = cell.plant.GetMyContextFromRoot(context)
        return (cell.plant.GetPositionsAndVelocities(plant).copy(), dec.progress(dec.GetMyContextFromRoot(context)))

    alone = []
    for seed in (1, 2):
        simulator = Simulator(cell.diagram, initial_context(cell, x0, seed))
        simulator.AdvanceTo(5.0)
        alone.append(final(simulator.get_context()))
    simulators = [Simulator(cell.diagram, initial_context(cell, x0, seed)) for seed in (1, 2)]
    for k in range(1, 21):
        for simulator in simulators:
            simulator.AdvanceTo(0.25 * k)
    for simulator, (x, progress) in zip(simulators, alone, strict=True):
        y, other = final(simulator.get_context())
        assert np.array_equal(x, y) and other == progress
    assert not np.array_equal(alone[0][0], alone[1][0])       # the seeds' runs differ: the test can tell
    assert len(alone[0][1].visited) >= 2                      # and each left the free state
