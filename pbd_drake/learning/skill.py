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
``process_monitor``    the learned process monitor (§5.4.2) with its tunables (``config``)
``provenance``         the recordings (name, sha256 of their data), the geometry's sha256,
                       parameters, the pbd_drake version
=====================  ===========================================================

:meth:`Skill.load` rejects a file that is not valid JSON (e.g. truncated), is not a skill
file, has a newer schema version, is malformed, or (when asked) was learned for another
geometry, each with one line naming the file and the field.
"""

from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import __version__
from ..errors import InputError
from ..inputs import finite_float
from ..jsonfile import check_format, read_json, write_json
from .command_set import CommandSet
from .cspace import CSpaceModel, state_id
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
        """Inverse of :meth:`to_dict`, every part checked: an :class:`InputError` names ``source``
        and the dotted field (``cspace.constraints[3].params.b``). With ``geometry_sha256`` the skill
        must have been learned for that geometry."""
        if not isinstance(d, dict):
            raise InputError("not a skill file (expected a JSON object)", source=source)
        check_format(d, FORMAT, SCHEMA_VERSION, source)
        part = "provenance"
        try:
            provenance = _provenance(d["provenance"], source)
            if geometry_sha256 is not None and provenance.geometry_sha256 != geometry_sha256:
                raise InputError(f"learned for another geometry (sha256 {provenance.geometry_sha256[:12]}…, "
                                 f"not {geometry_sha256[:12]}…)", source=source, field="provenance.geometry_sha256")
            part = "cspace"
            cspace = CSpaceModel.from_dict(d["cspace"], source=source, prefix="cspace.")
            part = "commands"
            commands = CommandSet.from_dict(d["commands"], source=source, prefix="commands.")
            part = "automaton"
            automaton = Automaton.from_dict(d["automaton"], source=source, prefix="automaton.")
            part = "process_monitor"
            monitor = ProcessMonitorModel.from_dict(d["process_monitor"], source=source, prefix="process_monitor.")
            strangers = [s for s in monitor.states if s not in cspace.states]
            if strangers or cspace.free_state not in monitor.states:
                raise InputError(f"the monitor's states must be the C-space model's, with its free state "
                                 f"{cspace.free_state}" + (f" (not {strangers[:5]})" if strangers else ""),
                                 source=source, field="process_monitor.states")
            part = "weights"
            weights = None if d["weights"] is None else _weights(d["weights"], source, part)
            part = "presets"
            if not isinstance(d["presets"], dict) or not d["presets"]:
                raise InputError("expected an object of at least one preset", source=source, field=part)
            presets = {}
            for name, p in d["presets"].items():
                part = f"presets.{name}"
                if not isinstance(p, dict):
                    raise InputError(f"expected an object, got {type(p).__name__}", source=source, field=part)
                presets[name] = Preset(_weights(p["weights"], source, f"{part}.weights"),
                                       _event_path(p, automaton, source, part))
            part = "avoided"
            a = d.get("avoided")
            if a is not None and not (isinstance(a, dict) and isinstance(a.get("demonstration"), str)):
                raise InputError("expected null or an object naming its demonstration", source=source, field=part)
            avoided = None if a is None else AvoidedRoute(a["demonstration"], _event_path(a, automaton, source, part))
        except InputError as exc:
            if exc.source is None:   # raised without the file (e.g. Weights' own check)
                raise InputError(exc.message, source=source, field=exc.field or part) from None
            raise
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise InputError(f"malformed ({type(exc).__name__}: {exc})", source=source, field=part) from None
        return cls(cspace, commands, automaton, presets, monitor, provenance, weights, avoided)


_SHA256 = re.compile(r"[0-9a-f]{64}")


def _is_sha256(value) -> bool:
    return isinstance(value, str) and _SHA256.fullmatch(value) is not None


def _provenance(pv: dict, source) -> Provenance:
    """The provenance; the geometry's sha256 is required (without it no geometry check could be made)."""
    if not isinstance(pv, dict):
        raise InputError(f"expected an object, got {type(pv).__name__}", source=source, field="provenance")
    recordings = pv["recordings"]
    if not isinstance(recordings, list) or not all(
            isinstance(r, dict) and isinstance(r.get("name"), str) and _is_sha256(r.get("sha256")) for r in recordings):
        raise InputError("expected a list of {name, sha256 (64 hex digits)}", source=source,
                         field="provenance.recordings")
    sha = pv["geometry_sha256"]
    if not _is_sha256(sha):
        raise InputError(f"expected the sha256 of the geometry it was learned for (64 hex digits), got {sha!r}",
                         source=source, field="provenance.geometry_sha256")
    for key, kind, name in (("parameters", dict, "an object"), ("version", str, "a string")):
        if not isinstance(pv[key], kind):
            raise InputError(f"expected {name}, got {type(pv[key]).__name__}", source=source,
                             field=f"provenance.{key}")
    return Provenance([dict(r) for r in recordings], sha, dict(pv["parameters"]), pv["version"])


def _weights(w: dict, source, field: str) -> Weights:
    """Saved weights: every area's, finite and non-negative, not all zero."""
    if not isinstance(w, dict) or set(w) != set(AREAS):
        raise InputError(f"expected an object of the weights of {', '.join(AREAS)}", source=source, field=field)
    try:
        return Weights(**{a: finite_float(w[a], source=source, field=f"{field}.{a}", lo=0.0) for a in AREAS})
    except InputError as exc:
        raise InputError(exc.message, source=source, field=exc.field or field) from None


def _event_path(d: dict, automaton: Automaton, source, field: str) -> EventPath:
    """An :class:`EventPath` from its document: from the automaton's start to its goal along its
    arcs, with a non-negative cost in each of its areas."""
    states = d["path"]
    if not isinstance(states, list) or not states:
        raise InputError("expected a list of states", source=source, field=f"{field}.path")
    states = [state_id(s, source=source, field=f"{field}.path[{i}]") for i, s in enumerate(states)]
    if (states[0], states[-1]) != (automaton.start, automaton.goal):
        raise InputError(f"must lead from the start {automaton.start} to the goal {automaton.goal}, "
                         f"not from {states[0]} to {states[-1]}", source=source, field=f"{field}.path")
    missing = [e for e in zip(states[:-1], states[1:], strict=True) if e not in automaton.arcs]
    if missing:
        raise InputError(f"path uses events {missing} that are not in the automaton", source=source,
                         field=f"{field}.path")
    costs = d["costs"]
    if not isinstance(costs, dict) or set(costs) != set(automaton.areas):
        raise InputError(f"expected the path's cost in each of the automaton's areas ({', '.join(automaton.areas)})",
                         source=source, field=f"{field}.costs")
    return EventPath(states, {a: finite_float(costs[a], source=source, field=f"{field}.costs.{a}", lo=0.0)
                              for a in automaton.areas},
                     finite_float(d["total"], source=source, field=f"{field}.total", lo=0.0))
