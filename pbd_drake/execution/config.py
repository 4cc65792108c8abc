"""The execution's configuration tree: :class:`ExecutionConfig` and the :class:`ControllerConfig` in it.

One tree holds every setting of an execution: which preset and monitor, the plant and its
contact model, the rig's sensors, the arm, the hybrid controller's gains, the discrete event
controller's options, the online registration and the perturbation model of the world. The
command line builds it from the command's defaults, ``--config FILE``, ``--config-text YAML``
and its own options, in that order (:func:`..configuration.load_config`), passes it whole to
the execution and writes it, resolved, beside every result (``execute --json``, ``evaluate
--out``). The learned skill's own parameters (the process monitor's among them) are in the
skill file, not here.

A document names only what it changes, e.g. ``{controller: {speed: 0.02}, registration: null}``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..configuration import yaml_schema
from ..demonstration.rig import RigConfig
from ..systems.controller_config import ControllerConfig
from ..systems.hybrid_controller import HybridGains
from ..systems.support_registration import RegistrationConfig
from .arm import ArmConfig
from .perturbation import PerturbationModel


@yaml_schema
@dataclass
class ExecutionConfig:
    """The execution cell and how it runs.

    Attributes
    ----------
    preset : str
        Which of the skill's presets gives the event path.
    monitor : str
        ``"learned"`` (the skill's process monitor) or ``"oracle"`` (true geometry, true pose).
    max_duration_s : float [s]
        Longest run.
    rig : RigConfig
        Plant step, sensor rate and noise, base-board friction: the demonstration rig's, with
        a 2 ms plant step (the arm's reflected inertia keeps it stable; 1 ms halves the speed).
    arm : ArmConfig
    gains : HybridGains
        The hybrid force/position controller's.
    contact : str
        ``"hydroelastic"`` (compliant spindle, rigid supports: pressure fields,
        :func:`..task.drake_models.UseHydroelasticContact`) or ``"point"`` (the demonstration
        rig's contact). Point contact between the convex pieces reports a wrong normal when a
        spindle corner sits in a support's rebate just past a piece's corner (the penetration
        solver's direction, not the geometry's); the pressure fields do not.
    hydroelastic_modulus : float [Pa]
    contact_approximation : str
        The plant's discrete contact approximation (:func:`..task.drake_models.plant_config`;
        ``"similar"``: with ``"sap"``, the demonstration rig's, the contact solver failed to
        converge in some runs with the head chattering on an edge; docs/execution.md).
    controller : ControllerConfig
        The discrete event controller's options.
    registration : RegistrationConfig or None
        The online registration of the supports
        (:class:`..systems.support_registration.SupportRegistration`): its prior and gates
        (``None``: none in the diagram).
    perturbation : PerturbationModel
        The world's perturbation a run's seed draws (:mod:`.perturbation`; none by default:
        the world the skill was demonstrated in; ``evaluate`` uses the default model).
    """

    preset: str = "even"
    monitor: str = "learned"
    max_duration_s: float = 120.0
    rig: RigConfig = field(default_factory=lambda: RigConfig(time_step=2e-3))
    arm: ArmConfig = field(default_factory=ArmConfig)
    gains: HybridGains = field(default_factory=HybridGains)
    contact: str = "hydroelastic"
    hydroelastic_modulus: float = 3e8
    contact_approximation: str = "similar"
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    registration: RegistrationConfig | None = field(default_factory=RegistrationConfig)
    perturbation: PerturbationModel = field(default_factory=PerturbationModel.none)

    def check(self) -> None:
        """Raise :class:`..errors.InputError` (naming the field) for a setting no execution can run with."""
        from ..errors import InputError

        choices = {"monitor": ("learned", "oracle"), "contact": ("hydroelastic", "point"),
                   "contact_approximation": ("sap", "similar", "lagged")}
        for name, allowed in choices.items():
            if getattr(self, name) not in allowed:
                raise InputError(f"must be one of {', '.join(allowed)}, not {getattr(self, name)!r}", field=name)
        positive = {"max_duration_s": self.max_duration_s, "rig.time_step": self.rig.time_step,
                    "rig.sample_rate": self.rig.sample_rate, "controller.speed": self.controller.speed,
                    "controller.timeout_s": self.controller.timeout_s}
        for name, value in positive.items():
            if not (np.isfinite(value) and value > 0):
                raise InputError(f"must be a positive number, not {value!r}", field=name)
        if self.registration is not None and self.registration.every < 1:
            raise InputError(f"must be at least 1, not {self.registration.every}", field="registration.every")
