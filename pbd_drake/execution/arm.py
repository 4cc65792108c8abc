"""The 5-DOF arm (``models/scorbot/scorbot_er5.sdf``), its compliant grasp on the spindle, and IK.

The arm stands on the base-board in front of the supports (where the demonstrator sat), its
base yaw 0 pointing along the task's ``y`` (world ``X``). The gripper holds the spindle by the
craftwood block on top of the body through a ``LinearBushingRollPitchYaw`` between the tool
frame ``G`` and the block frame ``K``: the grasp's flexibility, the first of the two causes
of failure the thesis names (§5.4.2). ``K`` sits on the body's top at its origin, its ``x``
pointing down, ``y`` along the spindle axis, so that ``G = K`` when the tool points straight
down.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

ARM_JOINTS = ("base_yaw", "shoulder", "elbow", "wrist_pitch", "wrist_roll")
ARM_SDF = Path(__file__).resolve().parents[2] / "models" / "scorbot" / "scorbot_er5.sdf"


@dataclass(frozen=True)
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
    """

    base_position: tuple[float, float] = (-0.33, 0.0)
    block_height: float = 0.02
    grasp_force_stiffness: tuple[float, float, float] = (5000.0, 5000.0, 5000.0)
    grasp_force_damping: tuple[float, float, float] = (30.0, 30.0, 30.0)
    grasp_torque_stiffness: tuple[float, float, float] = (30.0, 30.0, 30.0)
    grasp_torque_damping: tuple[float, float, float] = (0.3, 0.3, 0.3)


@dataclass
class ArmModels:
    """What :func:`AddArm` added: the model instance, the joints, the tool and block frames, the grasp."""

    instance: object
    joints: list
    tool: object      # Frame G
    block: object     # Frame K (on the spindle body)
    grasp: object     # LinearBushingRollPitchYaw


def block_pose_in_body(spindle_height: float, block_height: float):
    """``X_BK``: the block frame on the body (see the module docstring)."""
    from pydrake.math import RigidTransform, RotationMatrix

    R_BK = RotationMatrix(np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]))
    return RigidTransform(R_BK, [0.0, 0.0, spindle_height / 2 + block_height])


def AddArm(plant, spindle_body, spindle_height: float, config: ArmConfig, *, parser=None) -> ArmModels:
    """Add the arm, welded to the world at ``config.base_position``, and its grasp on ``spindle_body``."""
    from pydrake.math import RigidTransform
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.tree import FixedOffsetFrame, LinearBushingRollPitchYaw

    parser = parser or Parser(plant)
    (instance,) = parser.AddModels(str(ARM_SDF))
    y, z = config.base_position
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base", instance), RigidTransform([y, z, 0.0]))
    block = plant.AddFrame(FixedOffsetFrame("block", spindle_body.body_frame(),
                                            block_pose_in_body(spindle_height, config.block_height)))
    tool = plant.GetFrameByName("tool", instance)
    grasp = plant.AddForceElement(LinearBushingRollPitchYaw(
        tool, block, np.asarray(config.grasp_torque_stiffness), np.asarray(config.grasp_torque_damping),
        np.asarray(config.grasp_force_stiffness), np.asarray(config.grasp_force_damping)))
    joints = [plant.GetJointByName(n, instance) for n in ARM_JOINTS]
    return ArmModels(instance, joints, tool, block, grasp)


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
        for joint, value in zip(arm.joints, q):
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
