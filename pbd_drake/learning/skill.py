"""The skill file: everything the execution diagram loads, learned from the demonstrations alone.

One JSON document, ``format = "pbd_drake.skill"`` with a ``schema_version``:

=====================  ===========================================================
key                    holds
=====================  ===========================================================
``cspace``             the C-space model (Chapter 3; :class:`.cspace.CSpaceModel`)
``commands``           ``P(t), F(t)`` of every command on the presets' paths (Chapter 4)
``automaton``          ``A_D`` with each event's count, lengths, costs (Chapter 5)
``weights``            the user's weights (``--weights``), if any
``presets``            per preset: its weights, event path, predicted costs per area
``avoided``            the demonstrated route no preset selected, run as a control
                       (Table 5.2's "delayed" row; absent or null when there is none)
``process_monitor``    the learned process monitor (§5.4.2)
``provenance``         the recordings (name, sha256 of their data), the geometry's sha256,
                       parameters, the pbd_drake version
=====================  ===========================================================

:meth:`Skill.load` rejects a file that is not valid JSON (e.g. truncated), is not a skill
file, has a newer schema version, is malformed, or (when asked) was learned for another
geometry, each with one line naming the file and the field.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import __version__
from ..errors import InputError
from ..jsonfile import check_format, read_json, write_json
from .command_set import CommandSet
from .cspace import CSpaceModel
from .process_monitor import ProcessMonitorModel
from .strategy import AREAS, Automaton, AvoidedRoute, EventPath, Weights

FORMAT = "pbd_drake.skill"
SCHEMA_VERSION = 1


def recording_digest(recording) -> str:
    """sha256 of what learning reads from a recording (times, pose, wrench, PM triples)."""
    h = hashlib.sha256()
    for a in (recording.t, recording.pose, recording.wrench, recording.triple_samples, recording.triple_states,
              recording.triple_gl):
        h.update(np.ascontiguousarray(a).tobytes())
    h.update("\0".join(str(x) for x in recording.triple_types).encode())
    return h.hexdigest()


@dataclass
class Provenance:
    """Where a skill came from.

    Attributes
    ----------
    recordings : list of dict
        ``{"name", "sha256"}`` per demonstration (:func:`recording_digest`).
    geometry_sha256 : str or None
        The geometry the recordings were made with (their metadata).
    parameters : dict
        The options learning ran with (seed, pairs, window, ...).
    version : str
        pbd_drake's version.
    """

    recordings: list[dict]
    geometry_sha256: str | None
    parameters: dict = field(default_factory=dict)
    version: str = __version__


@dataclass
class Preset:
    """One weight setting and the event path it selects."""

    weights: Weights
    path: EventPath


@dataclass(eq=False)
class Skill:
    """The learned skill (see the module docstring). Equal when their documents are."""

    cspace: CSpaceModel
    commands: CommandSet
    automaton: Automaton
    presets: dict[str, Preset]
    process_monitor: ProcessMonitorModel
    provenance: Provenance
    weights: Weights | None = None
    avoided: AvoidedRoute | None = None

    #: The name :meth:`path` and the CLI give the avoided route.
    AVOIDED = "avoided"

    def __eq__(self, other) -> bool:
        return isinstance(other, Skill) and self.to_dict() == other.to_dict()

    def path(self, preset: str) -> EventPath:
        """The event path of ``preset`` (``"custom"`` for the user's weights, ``"avoided"`` for the control)."""
        if preset == self.AVOIDED and self.avoided is not None:
            return self.avoided.path
        if preset not in self.presets:
            raise InputError(f"no preset {preset!r}; this skill has {', '.join(self.routes)}", source="--preset")
        return self.presets[preset].path

    @property
    def routes(self) -> list[str]:
        """Every runnable event path's name: the presets, then ``"avoided"`` if there is one."""
        return list(self.presets) + ([self.AVOIDED] if self.avoided is not None else [])

    def weights_of(self, preset: str) -> Weights | None:
        """The weights that selected ``preset``'s path (``None`` for the avoided route)."""
        self.path(preset)  # an unknown name fails here
        return None if preset == self.AVOIDED and self.avoided is not None else self.presets[preset].weights

    # ----- files ----------------------------------------------------------------------
    def to_dict(self) -> dict:
        return {
            "format": FORMAT, "schema_version": SCHEMA_VERSION,
            "provenance": {"recordings": self.provenance.recordings,
                           "geometry_sha256": self.provenance.geometry_sha256,
                           "parameters": self.provenance.parameters, "version": self.provenance.version},
            "weights": None if self.weights is None else self.weights.as_dict(),
            "presets": {name: {"weights": p.weights.as_dict(), "path": p.path.states, "costs": p.path.costs,
                               "total": p.path.total} for name, p in self.presets.items()},
            "avoided": None if self.avoided is None else {
                "demonstration": self.avoided.demonstration, "path": self.avoided.path.states,
                "costs": self.avoided.path.costs, "total": self.avoided.path.total},
            "automaton": self.automaton.to_dict(),
            "process_monitor": self.process_monitor.to_dict(),
            "cspace": self.cspace.to_dict(),
            "commands": self.commands.to_dict(),
        }

    def save(self, path: str | Path) -> Path:
        """Write atomically (a temporary file renamed into place)."""
        return write_json(path, self.to_dict())

    @classmethod
    def load(cls, path: str | Path, geometry_sha256: str | None = None) -> "Skill":
        """Read a skill file; with ``geometry_sha256``, also check it was learned for that geometry."""
        return cls.from_dict(read_json(path), source=Path(path), geometry_sha256=geometry_sha256)

    @classmethod
    def from_dict(cls, d: dict, source="(skill)", geometry_sha256: str | None = None) -> "Skill":
        if not isinstance(d, dict):
            raise InputError("not a skill file (expected a JSON object)", source=source)
        check_format(d, FORMAT, SCHEMA_VERSION, source)
        part = "provenance"
        try:
            pv = d["provenance"]
            provenance = Provenance([dict(r) for r in pv["recordings"]], pv["geometry_sha256"],
                                    dict(pv["parameters"]), str(pv["version"]))
            if geometry_sha256 is not None and provenance.geometry_sha256 not in (None, geometry_sha256):
                raise InputError(f"learned for another geometry (sha256 {provenance.geometry_sha256[:12]}…, "
                                 f"not {geometry_sha256[:12]}…)", source=source, field="provenance.geometry_sha256")
            part = "cspace"
            cspace = CSpaceModel.from_dict(d["cspace"], source=source)
            part = "commands"
            commands = CommandSet.from_dict(d["commands"], source=source)
            part = "automaton"
            automaton = Automaton.from_dict(d["automaton"])
            part = "process_monitor"
            monitor = ProcessMonitorModel.from_dict(d["process_monitor"], source=source)
            part = "weights"
            weights = None if d["weights"] is None else Weights(**d["weights"])
            part = "presets"
            presets = {}
            for name, p in d["presets"].items():
                presets[name] = Preset(Weights(**p["weights"]), _event_path(p, automaton, source, f"presets.{name}"))
            part = "avoided"
            a = d.get("avoided")
            avoided = None if a is None else AvoidedRoute(str(a["demonstration"]),
                                                          _event_path(a, automaton, source, "avoided"))
        except InputError:
            raise
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise InputError(f"malformed ({type(exc).__name__}: {exc})", source=source, field=part) from None
        return cls(cspace, commands, automaton, presets, monitor, provenance, weights, avoided)


def _event_path(d: dict, automaton: Automaton, source, field: str) -> EventPath:
    """An :class:`EventPath` from its document; its events must be arcs of ``automaton``."""
    states = [int(s) for s in d["path"]]
    missing = [e for e in zip(states[:-1], states[1:]) if e not in automaton.arcs]
    if missing:
        raise InputError(f"path uses events {missing} that are not in the automaton", source=source,
                         field=f"{field}.path")
    return EventPath(states, {a: float(v) for a, v in d["costs"].items() if a in AREAS}, float(d["total"]))
