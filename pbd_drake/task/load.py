"""One call from a geometry file to a ready task: geometry, oracle and solved goal."""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from ..errors import InputError
from .contacts import candidate_contacts
from .geometry import TaskGeometry, read_geometry
from .goal import GoalFormation, solve_goal
from .oracle import ContactOracle


def default_geometry_path() -> Path:
    """The bundled spindle-assembly geometry, ``models/spindle_task.yaml``."""
    return Path(str(resources.files("pbd_drake_models") / "spindle_task.yaml"))


@dataclass(frozen=True)
class Task:
    """The spindle-assembly task as every other part of the system uses it.

    Attributes
    ----------
    geometry : TaskGeometry
    oracle : ContactOracle
    goal : GoalFormation
    """

    geometry: TaskGeometry
    oracle: ContactOracle
    goal: GoalFormation

    @property
    def x_goal(self) -> np.ndarray:
        """Goal configuration ``[y, z, θ, δ]``, shape ``(4,)``."""
        return self.goal.x.copy()


def load_task(path: str | Path | None = None) -> Task:
    """Load, validate and prepare a task geometry file (default: the bundled one).

    Raises
    ------
    InputError
        One clear message naming the file and the field.
    """
    path = Path(path) if path is not None else default_geometry_path()
    geometry = read_geometry(path)
    length, gap = geometry.uncompressed_length(), geometry.support_gap()
    if length <= gap:
        raise InputError(
            f"the uncompressed spindle ({length * 1e3:.1f} mm) must be longer than the gap between "
            f"the supports ({gap * 1e3:.1f} mm), so that insertion needs compression",
            source=path, field="spindle")
    candidates = {p.label for p in candidate_contacts(geometry)}
    for i, label in enumerate(geometry.goal_contacts):
        if label not in candidates:
            raise InputError(f"{label!r} is not a vertex-edge pair between a moving body and a support "
                             "(see `pbd-drake task` for the labels)", source=path, field=f"goal.contacts[{i}]")
    oracle = ContactOracle(geometry)
    return Task(geometry=geometry, oracle=oracle, goal=solve_goal(geometry, oracle))
