"""The demonstrator's hand on the spindle's block, and the base-board's sliding friction.

Both act on the spindle's planar joint as generalized forces ``[Fy, Fz, T, 0]`` (task-frame
force [N] on the body frame origin, torque [N m] about the vertical; nothing on the head).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import LeafSystem
from ..configuration import yaml_schema

#: Size of the hand command: target ``q = [y, z, θ]``, its rate ``[ẏ, ż, θ̇]``, grip gain.
HAND_COMMAND_SIZE = 7


@yaml_schema
@dataclass
class HandConfig:
    """A human hand holding the block: stiff enough to steer, soft enough to comply.

    Attributes
    ----------
    stiffness : (float, float, float)
        ``[N/m, N/m, N m/rad]`` toward the target pose.
    damping_ratio : float
    tremor_force, tremor_torque : float
        Amplitudes [N, N m] of physiological tremor (8–12 Hz) on the grip.
    """

    stiffness: list[float] = (400.0, 400.0, 4.0)
    damping_ratio: float = 0.9
    tremor_force: float = 0.08
    tremor_torque: float = 0.002


class Hand(LeafSystem):
    """Impedance of the hand: ``F = g (K (q* − q) + D (q̇* − q̇)) + tremor``.

    Input ports
    -----------
    spindle_state : [y, z, θ, δ, ẏ, ż, θ̇, δ̇] (true)
    hand_command : [y*, z*, θ*, ẏ*, ż*, θ̇*, g] (g: grip, 0 = let go)

    Output ports
    ------------
    generalized_force : [Fy, Fz, T, 0]
    """

    def __init__(self, config: HandConfig, spindle_mass: float, spindle_inertia: float, seed: int):
        super().__init__()
        self._config = config
        self._K = np.asarray(config.stiffness, dtype=float)
        m = np.array([spindle_mass, spindle_mass, spindle_inertia])
        self._D = 2.0 * config.damping_ratio * np.sqrt(self._K * m)
        rng = np.random.default_rng(seed)
        # tremor: five sinusoids per axis, 8-12 Hz, random phases (deterministic per seed)
        self._freq = rng.uniform(8.0, 12.0, size=(3, 5))
        self._phase = rng.uniform(0.0, 2 * np.pi, size=(3, 5))
        amp = np.array([config.tremor_force, config.tremor_force, config.tremor_torque])
        self._amp = amp[:, None] * rng.uniform(0.5, 1.0, size=(3, 5)) / np.sqrt(5 / 2)
        self._tremor_free = not np.any(amp)
        self._state_port = self.DeclareVectorInputPort(name="spindle_state", size=8)
        self._command_port = self.DeclareVectorInputPort(name="hand_command", size=HAND_COMMAND_SIZE)
        self.DeclareVectorOutputPort(name="generalized_force", size=4, calc=self._calc)

    def tremor(self, t: float) -> np.ndarray:
        """Tremor wrench ``[Fy, Fz, T]`` at time ``t`` (before the grip gain)."""
        if self._tremor_free:
            return np.zeros(3)
        return np.sum(self._amp * np.sin(2 * np.pi * self._freq * t + self._phase), axis=1)

    def _calc(self, context, output):
        x = self._state_port.Eval(context)
        cmd = self._command_port.Eval(context)
        q, v = x[:3], x[4:7]
        gain = min(max(float(cmd[6]), 0.0), 1.0)       # np.clip's value; a scalar's clip costs more than the step
        F = gain * (self._K * (cmd[:3] - q) + self._D * (cmd[3:6] - v) + self.tremor(context.get_time()))
        value = output.get_mutable_value()  # (4,): written in place, this runs every plant step
        value[:3] = F
        value[3] = 0.0


class BaseBoardFriction(LeafSystem):
    """Coulomb friction of the spindle's block sliding on the base-board (regularised).

    ``F = −μ m g · v / max(|v|, v_s)`` on the translation and ``−μ m g r · ω / max(|ω| r, v_s)``
    on the rotation, with ``v_s`` the stiction speed and ``r`` the block's friction radius.

    Input ports: ``spindle_state``. Output ports: ``generalized_force`` ``[Fy, Fz, T, 0]``.
    """

    def __init__(self, mu: float, weight: float, radius: float, stiction_speed: float = 2e-3):
        super().__init__()
        self._f = mu * weight
        self._r = radius
        self._vs = stiction_speed
        self._state_port = self.DeclareVectorInputPort(name="spindle_state", size=8)
        self.DeclareVectorOutputPort(name="generalized_force", size=4, calc=self._calc)

    def _calc(self, context, output):
        x = self._state_port.Eval(context)
        v, w = x[4:6], x[6]
        Fxy = -self._f * v / max(np.linalg.norm(v), self._vs)
        T = -self._f * self._r * w * self._r / max(abs(w) * self._r, self._vs)
        output.SetFromVector([Fxy[0], Fxy[1], T, 0.0])
