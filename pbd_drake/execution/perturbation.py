"""The world an execution runs in, off the demonstrated one: a perturbation model and its draws.

:class:`PerturbationModel` gives the spreads; a seed draws one :class:`Perturbation` from it
(all independent, zero-mean unless said):

- each support's pose: offsets in ``y`` and ``z`` [m] and a rotation [rad] about the
  base-board normal, moving the true geometry (the simulated world and the contact-state
  oracle that scores the run) while the skill keeps what it learned on the nominal one
  (:func:`perturbed_task`);
- the grasp: where the gripper holds the block on the body (``y``, ``z`` offsets [m]) and the
  grasp's stiffness (a factor on the bushing's), and the arm's backlash, a factor on every
  joint's gear play (:func:`perturbed_config`).

The sensors' noise is the rig's, seeded apart. Nothing that runs in the execution reads a
draw: it moves the simulated world and the truth that scores the run, nothing else.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

import numpy as np

from ..configuration import yaml_schema


@yaml_schema
@dataclass
class PerturbationModel:
    """Spreads of the perturbations a trial draws (standard deviations unless said).

    Attributes
    ----------
    support_offset : float [m]
        Of each support's ``y`` and ``z`` (a millimetre: supports placed by hand on a board).
    support_rotation : float [rad]
        Of each support's rotation (0.5°).
    grasp_offset : float [m]
        Of the grasp point on the block, along ``y`` and ``z`` of the body.
    grasp_stiffness : (float, float)
        Range of the uniform factor on the grasp bushing's stiffness.
    backlash : (float, float)
        Range of the uniform factor on the arm's gear play.
    scale : float
        The factor on the default model this one is (:meth:`scaled`; 1 for the default, 0 for
        :meth:`none`); recorded with every trial.
    """

    support_offset: float = 0.001
    support_rotation: float = float(np.radians(0.5))
    grasp_offset: float = 0.0005
    grasp_stiffness: list[float] = (0.8, 1.2)
    backlash: list[float] = (0.5, 1.5)
    scale: float = 1.0

    @classmethod
    def none(cls) -> "PerturbationModel":
        """No perturbation: only the sensor noise differs between seeds."""
        return cls.scaled(0.0)

    @classmethod
    def scaled(cls, k: float) -> "PerturbationModel":
        """The default model with every spread times ``k`` ≥ 0: offsets and rotations ``k``× as
        large, the stiffness and backlash factors' ranges ``k``× as far from 1 (a factor stays
        above 5 % of nominal). ``scaled(0)`` is :meth:`none`, ``scaled(1)`` the default."""
        return cls().times(k)

    def times(self, k: float) -> "PerturbationModel":
        """This model with every spread times ``k`` ≥ 0, as :meth:`scaled` makes the default one
        (``PerturbationModel().times(k) == PerturbationModel.scaled(k)``); its ``scale`` is this
        one's times ``k``."""
        if not (k >= 0 and np.isfinite(k)):
            raise ValueError(f"a perturbation scale must be finite and at least 0, got {k}")

        def spread(lo_hi):
            return tuple(float(max(0.05, 1.0 + k * (v - 1.0))) for v in lo_hi)

        return PerturbationModel(support_offset=k * self.support_offset, support_rotation=k * self.support_rotation,
                                 grasp_offset=k * self.grasp_offset, grasp_stiffness=spread(self.grasp_stiffness),
                                 backlash=spread(self.backlash), scale=float(k * self.scale))

    def to_dict(self) -> dict:
        return {**asdict(self), "grasp_stiffness": list(self.grasp_stiffness), "backlash": list(self.backlash)}

    def sample(self, seed: int) -> "Perturbation":
        rng = np.random.default_rng([int(seed), 5042])   # apart from the sensor-noise stream
        return Perturbation(
            left_support=tuple(float(v) for v in rng.normal(0, [self.support_offset] * 2 + [self.support_rotation])),
            right_support=tuple(float(v) for v in rng.normal(0, [self.support_offset] * 2 + [self.support_rotation])),
            grasp_offset=tuple(float(v) for v in rng.normal(0, self.grasp_offset, size=2)),
            grasp_stiffness=float(rng.uniform(*self.grasp_stiffness)),
            backlash=float(rng.uniform(*self.backlash)))


@dataclass(frozen=True)
class Perturbation:
    """What one trial drew (see :class:`PerturbationModel`).

    ``left_support``, ``right_support``: ``(dy [m], dz [m], dθ [rad])``; ``grasp_offset``:
    ``(dy, dz)`` [m]; ``grasp_stiffness``, ``backlash``: factors.
    """

    left_support: tuple = (0.0, 0.0, 0.0)
    right_support: tuple = (0.0, 0.0, 0.0)
    grasp_offset: tuple = (0.0, 0.0)
    grasp_stiffness: float = 1.0
    backlash: float = 1.0

    def to_dict(self) -> dict:
        return asdict(self)


def perturbed_task(task, p: Perturbation):
    """``task`` with its supports moved by ``p``: the geometry and the oracle follow (the
    simulated world and the truth that scores the run). ``goal`` stays the nominal
    formation's solution: nothing in an execution uses it, and a moved support may bring a
    rebate wall within the nominal file's clearance check of the body's end."""
    import hashlib

    from ..task.geometry import rotation
    from ..task.load import ContactOracle, Task

    g = task.geometry
    if not any(p.left_support) and not any(p.right_support):
        return task
    polygons = dict(g.polygons)
    for name, (dy, dz, dth) in (("left_support", p.left_support), ("right_support", p.right_support)):
        poly = polygons[name]
        centre = poly.vertices.mean(axis=0)
        polygons[name] = replace(poly, vertices=(poly.vertices - centre) @ rotation(dth).T + centre + [dy, dz])
    tag = hashlib.sha256(f"{g.sha256}:{p.left_support}:{p.right_support}".encode()).hexdigest()
    geometry = replace(g, polygons=polygons, sha256=tag, _vertex_index={}, _edge_index={})
    return Task(geometry=geometry, oracle=ContactOracle(geometry), goal=task.goal)


def perturbed_config(config, p: Perturbation):
    """``config`` (an :class:`..execution.diagram.ExecutionConfig`) with ``p``'s grasp and backlash."""
    arm = config.arm
    arm = replace(arm, grasp_offset=tuple(p.grasp_offset),
                  grasp_force_stiffness=tuple(p.grasp_stiffness * k for k in arm.grasp_force_stiffness),
                  grasp_torque_stiffness=tuple(p.grasp_stiffness * k for k in arm.grasp_torque_stiffness),
                  backlash=tuple(p.backlash * b for b in arm.backlash))
    return replace(config, arm=arm)
