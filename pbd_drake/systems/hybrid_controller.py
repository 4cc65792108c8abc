"""``HybridForcePositionController``: the HDS's continuous controller (Raibert and Craig; thesis §2.3, §4.2).

In the current state, the gradients of the learned C-surface's rigid constraints at the
measured pose span the force-control directions (Gram–Schmidt, dual coordinates
``[Fy, Fz, T/ρ]``); position is controlled in the orthogonal complement, the surface's
tangent space, so the two never fight. A constraint is *compliant* when it is held through
the head's spring: its ``φ`` changes with the head's compression ``δ`` at least
``compliant_ratio`` times as fast as with the pose (the head's vertices on an edge across
the slide). Along such a normal the arm cannot push against a rigid wall: it sets the
spring's compression, so the pose is controlled there too, and the commanded force is
fed forward (it is what the spring needs at the planned pose). The planar generalized
force the arm is to apply to the spindle is

    u = P_t K_p (p* − p) − D ṗ_g + P_f (f* + K_f (f* − w)) + P_t f* − K_p max(0, −n·(p* − p) − b) n

with ``p`` the measured pose ``[y, z, ρθ]``, ``p*`` and ``f*`` the setpoint of ``u(t)``
(``f*``, like the measured ``w``, is the push of the spindle into the supports, the wrench
the demonstrator applied), ``ṗ_g`` the gripper's planar velocity from the arm's joints, ``P_f``
and ``P_t = I − P_f`` the projectors, ``n`` the unit push ``P_f f*`` and ``b`` the ``travel``
(beyond the thesis: a spindle that runs more than ``b`` past its setpoint along the push, the
contact not there, is pulled back). The out-of-plane freedoms (the gripper's height and
tilt) are held stiffly at the grasp. The joint torques are ``τ = Jᵀ F − τ_g`` with ``J`` the
tool frame's spatial Jacobian and ``τ_g`` gravity (an arm-only plant, its unactuated joints,
e.g. gear play, held at zero: the controller knows only the motor side), clipped to the
actuators' limits. The torques are computed at ``rate`` (250 Hz by default, a rate an
educational arm's controller runs at) and held between updates.

Input ports: ``measured_pose`` (4), ``measured_wrench`` (3), ``setpoint`` (6: ``[y, z, θ]``,
``[Fy, Fz, T]``), ``surface_state`` (1), ``arm_state`` (10: the actuated joints' angles and
rates, motor side).
Output port: ``joint_torques`` (5) [N m].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem, ValueProducer

from ..configuration import yaml_schema
from ..learning.cspace import CSpaceModel
from ..learning.force_commands import span_basis
from ..task.coordinates import FORCE, POSE
from ..task.metric import weights
from . import timed


@yaml_schema
@dataclass
class HybridGains:
    """Gains of the hybrid controller (dual coordinates: ``θ`` scaled by ``ρ``).

    Attributes
    ----------
    position : float [N/m]
        Stiffness along the tangent space.
    damping : float [N s/m]
        On the gripper's planar velocity, every direction.
    force : float
        Proportional force-error gain ``K_f`` (dimensionless), below 1: a rigid contact gives back
        by the next sample the push applied along its normal, so the sampled loop
        ``w ← f* + K_f (f* − w)`` has the eigenvalue ``−K_f``; at 1 the push flips between two
        values every sample and never settles (docs/guarded-transitions.md).
    height, height_damping : float [N/m], [N s/m]
        On the gripper's height.
    tilt, tilt_damping : float [N m/rad], [N m s/rad]
        On the tool axis's tilt from the vertical.
    travel : float [m]
        How far (C-space metric) the spindle may run past its setpoint along the commanded push
        before the position stiffness pulls it back. The push is toward a contact that is to be
        there; where it is not (a state the monitor takes for another, a support further than
        registered), the spindle would run on along the push and tip over (0: no bound, the
        plain Raibert–Craig split).
    compliant_ratio : float
        A constraint with ``|∂φ/∂δ| ≥ compliant_ratio · |∂φ/∂(y, z, ρθ)|`` is compliant
        (module docstring); ``inf`` force-controls every constraint (the plain Raibert–Craig
        split), which on the bundled skill loses the head's contact in state 5 (docs/execution.md).
    """

    position: float = 4000.0
    damping: float = 100.0
    force: float = 0.5
    height: float = 4000.0
    height_damping: float = 80.0
    tilt: float = 40.0
    tilt_damping: float = 0.8
    compliant_ratio: float = 0.5
    travel: float = 0.003


class HybridForcePositionController(LeafSystem):
    """See the module docstring.

    Parameters
    ----------
    cspace : CSpaceModel
        The learned C-space (gradients of each state's constraints).
    arm_plant : MultibodyPlant
        A finalized plant of the arm alone (its base welded where the cell has it), for the
        Jacobian and gravity.
    tool_frame_name : str
    grasp_height : float [m]
        Height of the tool frame over the base-board when grasping.
    gains : HybridGains
    rate : float [Hz]
        Control rate.
    """

    def __init__(self, cspace: CSpaceModel, arm_plant, grasp_height: float, gains: HybridGains | None = None,
                 tool_frame_name: str = "tool", rate: float = 250.0):
        super().__init__()
        self._cspace = self.DeclareAbstractParameter(AbstractValue.Make(cspace))
        self._gains = HybridGains() if gains is None else gains
        self._plant = arm_plant
        self._tool = arm_plant.GetFrameByName(tool_frame_name)
        actuators = [arm_plant.get_joint_actuator(i) for i in arm_plant.GetJointActuatorIndices()]
        self._n = len(actuators)
        self._limit = np.array([a.effort_limit() for a in actuators])
        self._q_index = np.array([a.joint().position_start() for a in actuators])
        self._v_index = np.array([a.joint().velocity_start() for a in actuators])
        self._height = float(grasp_height)
        self._pose_port = self.DeclareVectorInputPort(name="measured_pose", size=4)
        self._wrench_port = self.DeclareVectorInputPort(name="measured_wrench", size=3)
        self._setpoint_port = self.DeclareVectorInputPort(name="setpoint", size=6)
        self._surface_port = self.DeclareVectorInputPort(name="surface_state", size=1)
        self._arm_port = self.DeclareVectorInputPort(name="arm_state", size=2 * self._n)
        self._torques = self.DeclareDiscreteState(self._n)
        # the arm plant's context at the measured joint angles: in the system's context, not in this object
        self._arm_context = self.DeclareCacheEntry(
            description="the arm plant at the measured joint angles",
            value_producer=ValueProducer(allocate=lambda: AbstractValue.Make(arm_plant.CreateDefaultContext()),
                                         calc=self._calc_arm_context),
            prerequisites_of_calc={self._arm_port.ticket()})
        # the tool's Jacobian, velocity and pose and the gravity torques there, once per arm state
        self._kinematics = self.DeclareCacheEntry(
            description="the arm's kinematics at the measured joint state",
            value_producer=ValueProducer(allocate=lambda: AbstractValue.Make(()), calc=self._calc_kinematics),
            prerequisites_of_calc={self._arm_port.ticket()})
        self.DeclareInitializationDiscreteUpdateEvent(self._update)
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=1.0 / rate, offset_sec=0.0, update=self._update)
        self.DeclareStateOutputPort("joint_torques", self._torques)

    # ----- pieces, public for tests -----------------------------------------------------
    @staticmethod
    def _dual_gradients(cspace: CSpaceModel, state: int, x) -> np.ndarray:
        """The state's ``∇φ`` ``(k, 4)`` at ``x`` in dual coordinates (``θ`` scaled by ``ρ``)."""
        if state not in cspace.states or not cspace.states[state]:
            return np.zeros((0, 4))
        return cspace.gradient(state, x) / weights(cspace.characteristic_length)

    def _rigid_rows(self, G: np.ndarray) -> np.ndarray:
        return np.abs(G[:, 3]) < self._gains.compliant_ratio * np.linalg.norm(G[:, :3], axis=1)

    def rigid(self, cspace: CSpaceModel, state: int, x) -> np.ndarray:
        """Which of the state's constraints are rigid (not compliant), ``(k,)`` bool, at ``x`` (4,)."""
        return self._rigid_rows(self._dual_gradients(cspace, state, x))

    def projectors(self, cspace: CSpaceModel, state: int, x) -> tuple[np.ndarray, np.ndarray]:
        """``(P_f, P_t)``, each ``(3, 3)``, dual coordinates, at configuration ``x`` (4,).

        ``P_f`` projects onto the span of the rigid constraints' gradients (the gradients are
        evaluated once per call).
        """
        G = self._dual_gradients(cspace, state, x)
        Q = span_basis(G[self._rigid_rows(G), :3])
        Pf = Q @ Q.T
        return Pf, np.eye(3) - Pf

    def planar_force(self, context) -> np.ndarray:
        """``u`` of the module docstring in physical units ``[Fy, Fz, T]`` [N, N, N m]."""
        cspace = context.get_abstract_parameter(self._cspace).get_value()
        scale = weights(cspace.characteristic_length)[:3]
        x = self._pose_port.Eval(context)
        sp = self._setpoint_port.Eval(context)
        state = int(round(self._surface_port.Eval(context)[0]))
        g = self._gains
        if not np.isfinite(sp).all():
            sp = np.concatenate([x[POSE], np.zeros(3)])     # no command: hold still
        Pf, Pt = self.projectors(cspace, state, x)
        p_err = (sp[POSE] - x[POSE]) * scale
        f_d = sp[FORCE] / scale
        w = self._wrench_port.Eval(context) / scale
        v_g = self._gripper_velocity(context)[:3] * scale
        u = Pt @ (g.position * p_err + f_d) - g.damping * v_g + Pf @ (f_d + g.force * (f_d - w))
        push = Pf @ f_d
        size = np.linalg.norm(push)
        if g.travel > 0 and size > 0:
            n = push / size
            past = -(n @ p_err) - g.travel          # how far the spindle has run past the band along the push
            if past > 0:                            # a spring pulls it back
                u = u - g.position * past * n
        return u * scale

    def _gripper_velocity(self, context) -> np.ndarray:
        """The tool frame's planar velocity ``[ẏ, ż, θ̇]`` from the arm's joints."""
        V = self._kinematics.Eval(context)[1]           # [ω; v] in world
        return np.array([V[3], V[4], V[2]])

    def _calc_kinematics(self, context, value) -> None:
        """``(J, V, X_WG, gravity)``: the tool's Jacobian ``(6, 5)`` on the motors' velocities, its
        spatial velocity ``[ω; v]`` (6,) in the world, its pose, and the gravity torques ``(5,)``."""
        arm_context = self._arm_context.Eval(context)
        J = self._jacobian(context)
        V = J @ self._arm_port.Eval(context)[self._n:]
        gravity = self._plant.CalcGravityGeneralizedForces(arm_context)[self._v_index]
        value.set_value((J, V, self._tool.CalcPoseInWorld(arm_context), gravity))

    def _calc_arm_context(self, context, value) -> None:
        q = np.zeros(self._plant.num_positions())
        q[self._q_index] = self._arm_port.Eval(context)[:self._n]
        self._plant.SetPositions(value.get_mutable_value(), q)

    def _jacobian(self, context) -> np.ndarray:
        from pydrake.multibody.tree import JacobianWrtVariable

        J = self._plant.CalcJacobianSpatialVelocity(
            self._arm_context.Eval(context), JacobianWrtVariable.kV, self._tool, np.zeros(3),
            self._plant.world_frame(), self._plant.world_frame())
        return J[:, self._v_index]

    @timed
    def _update(self, context, discrete_state):
        discrete_state.get_mutable_vector(self._torques).SetFromVector(self.torques(context))

    def torques(self, context) -> np.ndarray:
        """The joint torques ``(5,)`` [N m] for the inputs in ``context`` (what the next update holds)."""
        g = self._gains
        u = self.planar_force(context)
        J, V, X_WG, gravity = self._kinematics.Eval(context)
        axis = X_WG.rotation().matrix()[:, 0]           # the tool axis, wanted along -Z
        tilt = (-axis[1], axis[0])                      # axis × (0, 0, -1): the rotation taking it there (small angles)
        torque = np.array([g.tilt * tilt[0] - g.tilt_damping * V[0], g.tilt * tilt[1] - g.tilt_damping * V[1], u[2]])
        force = np.array([u[0], u[1], g.height * (self._height - X_WG.translation()[2]) - g.height_damping * V[5]])
        tau = J.T @ np.concatenate([torque, force]) - gravity
        return np.clip(tau, -self._limit, self._limit)
