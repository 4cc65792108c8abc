"""A person at the keyboard (or a gamepad) driving the hand on the rig, through Meshcat.

:class:`Teleoperator` is the LeafSystem that takes the simulated person's place in the rig
(:func:`.rig.AddRig`) for a live demonstration (:mod:`.live`). It reads Meshcat's controls
(each key is a Meshcat button bound to a keycode, so a key held down repeats like any key in
a browser) and Meshcat's gamepad, moves an *aim* ``[y, z, θ]`` and an axial push ``p`` by
them, and drives the same hand impedance the simulated person uses, with no tremor added:

    ``q* = [y, z, θ] + axis(θ) · p / k_y``

so that ``p`` [N] is the force the person pushes along the spindle axis once the head bears on
a support (it compresses the spring-loaded head). The hand's target follows ``q*`` through a
first-order lag (a hand does not jump) and the grip ramps between held and let go.

Screen directions are those of the live view (:func:`.live.frame_the_rig`): looking down at
the base-board from above, ``+y`` is up the screen (away from the person, past the supports)
and ``+z`` is to the left (toward the left support); ``+θ`` turns the spindle anticlockwise.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from .hand import HAND_COMMAND_SIZE


@dataclass(frozen=True)
class Key:
    """One control: a Meshcat button (its label says the key) bound to a browser keycode.

    ``axis`` is the coordinate it moves (0 y, 1 z, 2 θ, 3 the axial push) and ``sign`` which
    way; ``axis`` ``None`` marks a toggle (``action`` names it).
    """

    label: str
    keycode: str
    axis: int | None = None
    sign: float = 0.0
    action: str = ""


#: The keyboard, in the order the controls panel lists it.
KEYS: tuple[Key, ...] = (
    Key("away  [↑ ArrowUp]", "ArrowUp", 0, +1.0),
    Key("toward  [↓ ArrowDown]", "ArrowDown", 0, -1.0),
    Key("left  [← ArrowLeft]", "ArrowLeft", 1, +1.0),
    Key("right  [→ ArrowRight]", "ArrowRight", 1, -1.0),
    Key("turn anticlockwise  [Q]", "KeyQ", 2, +1.0),
    Key("turn clockwise  [E]", "KeyE", 2, -1.0),
    Key("push along the axis  [W]", "KeyW", 3, +1.0),
    Key("ease the push  [S]", "KeyS", 3, -1.0),
    Key("fine steps on/off  [F]", "KeyF", action="fine"),
    Key("let go / grip  [G]", "KeyG", action="grip"),
)


@dataclass(frozen=True)
class TeleopConfig:
    """How far a key press moves the aim, how fast a gamepad does, and how the hand follows.

    Attributes
    ----------
    step : (4,) [m, m, rad, N]
        One key press in ``y``, ``z``, ``θ`` and the axial push ``p``.
    fine_step : (4,) [m, m, rad, N]
        The same with fine steps on (key F, or the gamepad's A button).
    gamepad_speed : (4,) [m/s, m/s, rad/s, N/s]
        Full deflection of a stick (left: ``y``, ``z``; right, horizontal: ``θ``) or a
        trigger (left eases, right pushes); fine steps scale it by ``fine_step / step``.
    dead_zone : float
        Stick deflection ignored around the centre.
    max_push : float [N]
        Largest axial push (the spring at full compression is about 8 N on the bundled rig).
    follow_s : float [s]
        Time constant of the hand's target following the aim.
    grip_s : float [s]
        Time to let go (or take hold again).
    rate : float [Hz]
        How often the controls are read.
    """

    step: tuple[float, float, float, float] = (0.001, 0.001, 0.02, 0.5)
    fine_step: tuple[float, float, float, float] = (0.0002, 0.0002, 0.004, 0.1)
    gamepad_speed: tuple[float, float, float, float] = (0.02, 0.02, 0.3, 4.0)
    dead_zone: float = 0.12
    max_push: float = 12.0
    follow_s: float = 0.12
    grip_s: float = 0.5
    rate: float = 60.0


#: Gamepad buttons (W3C standard mapping): A toggles fine steps, B lets go / grips, and the
#: triggers ease (6) and push (7).
GAMEPAD_FINE, GAMEPAD_GRIP, GAMEPAD_EASE, GAMEPAD_PUSH = 0, 1, 6, 7


@dataclass
class TeleopState:
    """What the operator keeps between readings of the controls.

    ``aim`` ``[y, z, θ, p]`` [m, m, rad, N]; ``target`` ``[y, z, θ]`` the hand's (lagged)
    target and ``rate`` its rate; ``grip`` in ``[0, 1]`` and ``holding`` where it is heading;
    ``clicks`` each button's count at the last reading; ``pad`` the gamepad's buttons then.
    """

    aim: np.ndarray
    target: np.ndarray
    rate: np.ndarray = field(default_factory=lambda: np.zeros(3))
    grip: float = 1.0
    holding: bool = True
    fine: bool = False
    clicks: dict = field(default_factory=dict)
    pad: tuple = ()

    def copy(self) -> TeleopState:
        return TeleopState(self.aim.copy(), self.target.copy(), self.rate.copy(), self.grip, self.holding,
                           self.fine, dict(self.clicks), tuple(self.pad))


class Teleoperator(LeafSystem):
    """A person at Meshcat's controls, in the demonstrator's place on the rig.

    Output ports
    ------------
    hand_command : (7) ``[q*(3), q̇*(3), grip]`` for the :class:`.hand.Hand` [m, rad, m/s, rad/s, 1]

    It has no input port: what the person sees is the Meshcat scene. Parameters: ``meshcat``
    (whose buttons and gamepad it reads; it adds the buttons of :data:`KEYS`), ``x0`` the
    spindle's start ``[y, z, θ, δ]``, ``hand_stiffness`` ``[N/m, N/m, N m/rad]``.
    """

    def __init__(self, meshcat, x0, hand_stiffness, config: TeleopConfig | None = None):
        super().__init__()
        self._meshcat = meshcat
        self._config = config or TeleopConfig()
        self._k = float(hand_stiffness[0])
        self._x0 = np.asarray(x0, dtype=float)
        for key in KEYS:
            meshcat.AddButton(key.label, key.keycode)
        self._state = self.DeclareAbstractState(AbstractValue.Make(self.initial_state(self._x0)))
        self.DeclarePeriodicUnrestrictedUpdateEvent(period_sec=1.0 / self._config.rate, offset_sec=0.0,
                                                    update=self._update)
        # the command changes only when the controls are read: cached until then, not recomputed
        # at every plant step
        self.DeclareVectorOutputPort(name="hand_command", size=HAND_COMMAND_SIZE, calc=self._calc,
                                     prerequisites_of_calc={self.abstract_state_ticket(self._state)})

    @property
    def config(self) -> TeleopConfig:
        return self._config

    def initial_state(self, x0) -> TeleopState:
        """Aim and target at ``x0`` (no push), gripping, coarse steps, the buttons' counts now."""
        aim = np.r_[np.asarray(x0, dtype=float)[:3], 0.0]
        return TeleopState(aim, self.hand_target(aim), clicks=self._read_clicks())

    def reset(self, context, x0) -> None:
        """Start again from ``x0`` (the session's discard and restart); ``context`` is this system's."""
        context.get_mutable_abstract_state(self._state).set_value(self.initial_state(x0))

    def state(self, context) -> TeleopState:
        """The operator's state in this system's ``context`` (a copy)."""
        return context.get_abstract_state(self._state).get_value().copy()

    def hand_target(self, aim) -> np.ndarray:
        """``q*`` ``[y, z, θ]`` for an aim ``[y, z, θ, p]``: the push ``p`` offsets it along the axis."""
        theta = aim[2]
        q = np.asarray(aim[:3], dtype=float).copy()
        q[:2] += np.array([-np.sin(theta), np.cos(theta)]) * aim[3] / self._k
        return q

    def _read_clicks(self) -> dict:
        return {key.label: self._meshcat.GetButtonClicks(key.label) for key in KEYS}

    def _update(self, context, state):
        c = self._config
        s = context.get_abstract_state(self._state).get_value().copy()
        dt = 1.0 / c.rate
        clicks = self._read_clicks()
        # toggles first: a fine-steps press and a move read together move finely
        for key in sorted(KEYS, key=lambda k: k.axis is not None):
            n = clicks[key.label] - s.clicks.get(key.label, 0)
            if n <= 0:
                continue
            if key.action == "fine":
                s.fine = s.fine ^ bool(n % 2)
            elif key.action == "grip":
                s.holding = s.holding ^ bool(n % 2)
            else:
                s.aim[key.axis] += key.sign * n * (c.fine_step if s.fine else c.step)[key.axis]
        s.clicks = clicks
        self._read_gamepad(s, dt)
        s.aim[3] = float(np.clip(s.aim[3], 0.0, c.max_push))
        previous = s.target.copy()
        s.target = s.target + (self.hand_target(s.aim) - s.target) * (1.0 - np.exp(-dt / c.follow_s))
        s.rate = (s.target - previous) / dt
        s.grip = float(np.clip(s.grip + (dt / c.grip_s) * (1.0 if s.holding else -1.0), 0.0, 1.0))
        state.get_mutable_abstract_state(self._state).set_value(s)

    def _read_gamepad(self, s: TeleopState, dt: float) -> None:
        pad = self._meshcat.GetGamepad()
        if pad.index is None:
            return
        c = self._config
        buttons = tuple(float(b) for b in pad.button_values)
        pressed = [b > 0.5 for b in buttons]
        was = [b > 0.5 for b in s.pad] + [False] * max(0, len(buttons) - len(s.pad))
        if len(pressed) > GAMEPAD_FINE and pressed[GAMEPAD_FINE] and not was[GAMEPAD_FINE]:
            s.fine = not s.fine
        if len(pressed) > GAMEPAD_GRIP and pressed[GAMEPAD_GRIP] and not was[GAMEPAD_GRIP]:
            s.holding = not s.holding
        s.pad = buttons
        axes = list(pad.axes) + [0.0] * 4

        def stick(v: float) -> float:
            return 0.0 if abs(v) < c.dead_zone else float(np.clip(v, -1.0, 1.0))

        # browsers report a stick pushed up as a negative axis 1; +z is to the screen's left
        deflection = np.array([-stick(axes[1]), -stick(axes[0]), -stick(axes[2]), 0.0])
        if len(buttons) > GAMEPAD_PUSH:
            deflection[3] = buttons[GAMEPAD_PUSH] - buttons[GAMEPAD_EASE]
        scale = np.asarray(c.fine_step) / np.asarray(c.step) if s.fine else np.ones(4)
        s.aim += deflection * np.asarray(c.gamepad_speed) * scale * dt

    def _calc(self, context, output):
        s = context.get_abstract_state(self._state).get_value()
        output.SetFromVector(np.r_[s.target, s.rate, s.grip])
