"""The 5-DOF arm (``models/scorbot/scorbot_er5.sdf``), its compliant grasp on the spindle, and IK.

The arm stands on the base-board in front of the supports (where the demonstrator sat), its
base yaw 0 pointing along the task's ``y`` (world ``X``). The gripper holds the spindle by the
craftwood block on top of the body through a ``LinearBushingRollPitchYaw`` between the tool
frame ``G`` and the block frame ``K``: the grasp's flexibility, the first of the two causes
of failure the thesis names (§5.4.2). ``K`` sits on the body's top at its origin, its ``x``
pointing down, ``y`` along the spindle axis, so that ``G = K`` when the tool points straight
down.

Backlash, the second cause: each motor joint drives a light gear carrier, and the link hangs
on the carrier through an unactuated *play* joint on the same axis whose position limits are
``±backlash/2`` (``ArmConfig.backlash``). The contact solver enforces the limits implicitly,
so the dead band is stable at the plant's step. The controller sees only the motor side
(encoders on the motors, as on the real arm): :func:`motor_state_selector`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..task.drake_models import bundled_models_root
from ..configuration import yaml_schema

ARM_JOINTS = ("base_yaw", "shoulder", "elbow", "wrist_pitch", "wrist_roll")
#: The unactuated gear-play joint between each motor joint's carrier and its link.
PLAY_JOINTS = tuple(f"{name}_play" for name in ARM_JOINTS)
#: The arm's model, in the data package ``pbd_drake_models`` (the repository's ``models/``), found
#: as the task's models are, so that an installed wheel and an editable checkout load the same file.
ARM_SDF = bundled_models_root() / "scorbot" / "scorbot_er5.sdf"


@yaml_schema
@dataclass
class ArmConfig:
    """Where the arm stands and how it holds the spindle.

    Attributes
    ----------
    base_position : (float, float) [m]
        Task ``(y, z)`` of the base's axis.
    block_height : float [m]
        Height of the grasped block above the spindle's top.
    grasp_force_stiffness, grasp_force_damping : (3,) [N/m], [N s/m]
        The bushing's translational stiffness and damping (in ``G``'s axes).
    grasp_torque_stiffness, grasp_torque_damping : (3,) [N m/rad], [N m s/rad]
    grasp_offset : (2,) [m]
        Where the gripper holds the block, off its nominal place on the body (``y``, ``z`` of the
        body frame): a perturbation for Monte Carlo trials.
    backlash : (5,) [rad]
        Total gear play of each joint (link side), in ``ARM_JOINTS`` order. The defaults,
        0.1° on the base, shoulder and elbow and 0.2° on the wrist, put about 1 mm of play at
        the gripper, what a small educational arm with spur-gear and belt drives has (an
        assumption: the thesis gives no figure).
    """

    base_position: list[float] = (-0.33, 0.0)
    block_height: float = 0.02
    grasp_force_stiffness: list[float] = (5000.0, 5000.0, 5000.0)
    grasp_force_damping: list[float] = (30.0, 30.0, 30.0)
    grasp_torque_stiffness: list[float] = (30.0, 30.0, 30.0)
    grasp_torque_damping: list[float] = (0.05, 0.05, 0.05)
    backlash: list[float] = (0.00175, 0.00175, 0.00175, 0.0035, 0.0035)
    grasp_offset: list[float] = (0.0, 0.0)


@dataclass
class ArmModels:
    """What :func:`AddArm` added: the model instance, the joints, the tool and block frames, the grasp."""

    instance: object
    joints: list
    tool: object      # Frame G
    block: object     # Frame K (on the spindle body)
    grasp: object     # LinearBushingRollPitchYaw
    play: list = field(default_factory=list)  # the gear-play joints, ARM_JOINTS order


def block_pose_in_body(spindle_height: float, block_height: float, offset=(0.0, 0.0)):
    """``X_BK``: the block frame on the body (see the module docstring), ``offset`` [m] along its ``y, z``."""
    from pydrake.math import RigidTransform, RotationMatrix

    R_BK = RotationMatrix(np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]))
    return RigidTransform(R_BK, [float(offset[0]), float(offset[1]), spindle_height / 2 + block_height])


def AddArmModel(plant, config: ArmConfig, *, parser=None):
    """Add the arm's model (``models/scorbot``) to ``plant``, its base welded to the world at
    ``config.base_position``; returns its model instance. The execution cell's plant and the
    hybrid controller's arm-only plant (:func:`ArmOnlyPlant`) are both built by this."""
    from pydrake.math import RigidTransform
    from pydrake.multibody.parsing import Parser

    parser = parser or Parser(plant)
    (instance,) = parser.AddModels(str(ARM_SDF))
    y, z = config.base_position
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base", instance), RigidTransform([y, z, 0.0]))
    return instance


def ArmOnlyPlant(config: ArmConfig):
    """A finalized continuous plant of the arm alone, as the cell places it: the hybrid
    controller's kinematics (its Jacobian, tool pose and gravity torques)."""
    from pydrake.multibody.plant import MultibodyPlant

    plant = MultibodyPlant(0.0)
    AddArmModel(plant, config)
    plant.Finalize()
    return plant


def AddArm(plant, spindle_body, spindle_height: float, config: ArmConfig, *, parser=None) -> ArmModels:
    """Add the arm (:func:`AddArmModel`) and its grasp on ``spindle_body``."""
    from pydrake.multibody.tree import FixedOffsetFrame, LinearBushingRollPitchYaw

    instance = AddArmModel(plant, config, parser=parser)
    block = plant.AddFrame(FixedOffsetFrame("block", spindle_body.body_frame(),
                                            block_pose_in_body(spindle_height, config.block_height,
                                                               config.grasp_offset)))
    tool = plant.GetFrameByName("tool", instance)
    grasp = plant.AddForceElement(LinearBushingRollPitchYaw(
        tool, block, np.asarray(config.grasp_torque_stiffness), np.asarray(config.grasp_torque_damping),
        np.asarray(config.grasp_force_stiffness), np.asarray(config.grasp_force_damping)))
    joints = [plant.GetJointByName(n, instance) for n in ARM_JOINTS]
    play = [plant.GetJointByName(n, instance) for n in PLAY_JOINTS]
    if len(config.backlash) != len(play) or min(config.backlash) < 0:
        raise ValueError(f"ArmConfig.backlash: {len(play)} plays >= 0 [rad] wanted, not {config.backlash!r}")
    for joint, b in zip(play, config.backlash, strict=True):
        joint.set_position_limits([-b / 2], [b / 2])
    return ArmModels(instance, joints, tool, block, grasp, play)


def motor_state_selector(plant, instance) -> np.ndarray:
    """``(10, n_state)`` matrix taking the arm instance's state to the motor joints' ``[q; v]``
    (``ARM_JOINTS`` order): what the arm's encoders measure."""
    nq, nv = plant.num_positions(instance), plant.num_velocities(instance)
    marks_q, marks_v = np.zeros(plant.num_positions()), np.zeros(plant.num_velocities())
    for k, name in enumerate(ARM_JOINTS, start=1):
        joint = plant.GetJointByName(name, instance)
        marks_q[joint.position_start()] = k
        marks_v[joint.velocity_start()] = k
    in_q = plant.GetPositionsFromArray(instance, marks_q)
    in_v = plant.GetVelocitiesFromArray(instance, marks_v)
    S = np.zeros((2 * len(ARM_JOINTS), nq + nv))
    for k in range(len(ARM_JOINTS)):
        S[k, int(np.flatnonzero(in_q == k + 1)[0])] = 1.0
        S[len(ARM_JOINTS) + k, nq + int(np.flatnonzero(in_v == k + 1)[0])] = 1.0
    return S


def solve_grasp(plant, context, arm: ArmModels, q_guess=None) -> np.ndarray:
    """Arm joint angles ``(5,)`` [rad] that put ``G`` on ``K`` for the spindle pose in ``context``.

    Least squares (scipy) on the tool-to-block position [m] and rotation-vector [rad] errors;
    raises ``RuntimeError`` if the arm cannot reach the block within 0.1 mm and 1 mrad.
    """
    from scipy.optimize import least_squares

    X_WK = arm.block.CalcPoseInWorld(context)
    scratch = plant.CreateDefaultContext()
    plant.SetPositions(scratch, plant.GetPositions(context))

    def residual(q):
        for joint, value in zip(arm.joints, q, strict=True):
            joint.set_angle(scratch, float(value))
        X_WG = arm.tool.CalcPoseInWorld(scratch)
        dR = (X_WG.rotation().inverse() @ X_WK.rotation()).ToAngleAxis()
        return np.concatenate([X_WG.translation() - X_WK.translation(), 0.05 * dR.angle() * dR.axis()])

    q0 = np.array([0.0, 0.6, -1.3, -0.9, 0.0]) if q_guess is None else np.asarray(q_guess, dtype=float)
    lower = [j.position_lower_limits()[0] for j in arm.joints]
    upper = [j.position_upper_limits()[0] for j in arm.joints]
    best = None
    for roll in (0.0, np.pi, -np.pi):   # the roll that matches θ may be a half turn away
        start = np.clip(q0 + [0, 0, 0, 0, roll], lower, upper)
        sol = least_squares(residual, start, bounds=(lower, upper), xtol=1e-12, ftol=1e-12)
        if best is None or sol.cost < best.cost:
            best = sol
    r = residual(best.x)
    if np.abs(r[:3]).max() > 1e-4 or np.abs(r[3:]).max() > 0.05 * 1e-3:
        raise RuntimeError(f"the arm cannot reach the block (residual {np.abs(r[:3]).max() * 1e3:.2f} mm)")
    return best.x
