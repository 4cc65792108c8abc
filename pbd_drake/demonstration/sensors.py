"""The rig's sensors (thesis Fig. 2.5) and its live process monitor, as LeafSystems.

- :class:`PoseSensor`: the Polhemus: ``[y, z, θ, δ]`` of body and head at 120 Hz, with noise.
- :class:`SupportForceSensor`: a JR3 under one support: the planar wrench the spindle
  applies on that support, about the task origin, with high-frequency noise.
- :class:`SpindleWrench`: the wrench the demonstrator applies to the spindle, computed from
  both supports' sensors as the thesis did (quasi-static: what the hand pushes into the
  supports), about the spindle body frame's origin.
- :class:`LiveContactMonitor`: the oracle as the rig's perfect PM, live at 120 Hz.

Wrenches are ``[Fy, Fz, T]``: task-frame force [N] and torque [N m] about the vertical.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.systems.framework import BasicVector, LeafSystem

from ..task.oracle import ContactOracle, Debouncer


class PoseSensor(LeafSystem):
    """The true configuration plus Gaussian noise; the noise input changes at the sensor's rate.

    The rig's loggers sample this output at the sensor rate (120 Hz), at the same instants
    as the true state, so a recorded pose is the configuration of its own sample plus noise.

    Input ports: ``spindle_state`` (8, true), ``noise`` (4, standard normal, sampled at 120 Hz).
    Output ports: ``measured_pose`` (4) ``[y, z, θ, δ]`` [m, m, rad, m].
    """

    def __init__(self, sigma):
        super().__init__()
        self._sigma = np.asarray(sigma, dtype=float)
        self._state_port = self.DeclareVectorInputPort(name="spindle_state", size=8)
        self._noise_port = self.DeclareVectorInputPort(name="noise", size=4)
        self.DeclareVectorOutputPort(name="measured_pose", size=4, calc=self._calc)

    def _calc(self, context, output):
        x = self._state_port.Eval(context)[:4]
        output.SetFromVector(x + self._sigma * self._noise_port.Eval(context))


def planar(force: SpatialForce) -> np.ndarray:
    """``[Fy, Fz, T]`` of a Drake spatial force expressed in the world (X_W = y, Y_W = z)."""
    f, tau = force.translational(), force.rotational()
    return np.array([f[0], f[1], tau[2]])


class SupportForceSensor(LeafSystem):
    """Force/torque sensor between one support and the world.

    Reads the support's weld reaction (``plant.get_reaction_forces_output_port()``, the
    force the world applies on the support at its frame, which is the task origin) and
    reports its opposite, the wrench the spindle applies on the support, plus noise.

    Input ports: ``reaction_forces`` (abstract list of SpatialForce), ``noise`` (3).
    Output ports: ``wrench`` (3) ``[Fy, Fz, T]`` about the task origin.
    """

    def __init__(self, joint_index: int, sigma):
        super().__init__()
        self._joint = int(joint_index)
        self._sigma = np.asarray(sigma, dtype=float)
        self._reactions = self.DeclareAbstractInputPort("reaction_forces", AbstractValue.Make([SpatialForce()]))
        self._noise_port = self.DeclareVectorInputPort(name="noise", size=3)
        self.DeclareVectorOutputPort(name="wrench", size=3, calc=self._calc)

    def _calc(self, context, output):
        reaction = self._reactions.Eval(context)[self._joint]
        output.SetFromVector(-planar(reaction) + self._sigma * self._noise_port.Eval(context))


class SpindleWrench(LeafSystem):
    """Demonstrator's wrench on the spindle from the two support sensors and the measured pose.

    ``F = F_left + F_right``; ``T = T_left + T_right − (p × F)`` moves the torque from the task
    origin to the measured body origin ``p``.

    Input ports: ``left_wrench`` (3), ``right_wrench`` (3), ``measured_pose`` (4).
    Output ports: ``measured_wrench`` (3).
    """

    def __init__(self):
        super().__init__()
        self._left = self.DeclareVectorInputPort(name="left_wrench", size=3)
        self._right = self.DeclareVectorInputPort(name="right_wrench", size=3)
        self._pose = self.DeclareVectorInputPort(name="measured_pose", size=4)
        self.DeclareVectorOutputPort(name="measured_wrench", size=3, calc=self._calc)

    def _calc(self, context, output):
        w = self._left.Eval(context) + self._right.Eval(context)
        p = self._pose.Eval(context)[:2]
        torque = w[2] - (p[0] * w[1] - p[1] * w[0])
        output.SetFromVector([w[0], w[1], torque])


class LiveContactMonitor(LeafSystem):
    """The contact-state oracle running live: the rig's perfect process monitor.

    Every ``1/rate`` s it reads the true configuration, debounces the contact set over
    ``debounce`` samples (the same rule the recordings are labelled with) and holds the
    reported state.

    Input ports: ``spindle_state`` (8, true). Output ports: ``contact_state`` (1, state id).
    """

    def __init__(self, oracle: ContactOracle, rate: float, debounce: int):
        super().__init__()
        self._oracle = oracle
        self._debounce = debounce
        self._state_port = self.DeclareVectorInputPort(name="spindle_state", size=8)
        self._monitor = self.DeclareAbstractState(AbstractValue.Make(Debouncer(frozenset(), debounce)))
        self.DeclareInitializationUnrestrictedUpdateEvent(self._initialise)
        self.DeclarePeriodicUnrestrictedUpdateEvent(period_sec=1.0 / rate, offset_sec=1.0 / rate,
                                                    update=self._sample)
        self.DeclareVectorOutputPort(name="contact_state", size=1, calc=self._calc)

    def _initialise(self, context, state):
        x = self._state_port.Eval(context)[:4]
        state.get_mutable_abstract_state(self._monitor).set_value(
            Debouncer(self._oracle.active_contacts(x), self._debounce))

    def _sample(self, context, state):
        monitor = context.get_abstract_state(self._monitor).get_value()
        monitor.push(self._oracle.active_contacts(self._state_port.Eval(context)[:4]))
        state.get_mutable_abstract_state(self._monitor).set_value(monitor)

    def _calc(self, context, output: BasicVector):
        monitor = context.get_abstract_state(self._monitor).get_value()
        output.SetFromVector([self._oracle.state_id(monitor.reported)])
