"""Chapter 4 end to end: a P(t), F(t) for every (state, incoming, outgoing) the execution may need.

For every demonstrated state with a demonstrated way in and a way out, one roadmap is built
(:func:`.position_commands.build_roadmap`) and a command planned for each pair of a state it
was entered from and a state it was left for: the pairs some demonstration went through
directly (*demonstrated*) and, when ``pairs="all"``, the other combinations (*undemonstrated*,
thesis Table 4.1), except going straight back where it came from. A pair the roadmap cannot
connect is kept as a failure with its reason. States whose C-surface is a single point have no
path to plan (§4.3.1, requirement 3); they are listed, and commanded by their point, held and
left as the demonstrations left it (:mod:`.point_commands`, beyond the thesis).

Files are JSON, ``format = "pbd_drake.commands"`` with a ``schema_version``; arrays are lists
of rows ``[y, z, θ, δ]`` [m, m, rad, m] and ``[Fy, Fz, T]`` [N, N, N m]; each point's
``origin`` (``[interior segment, sample]``, ``-1`` if generated) and, at demonstrated points,
the ``measured`` and ``projected`` wrench (``null`` elsewhere) are kept for reports; ``lift``
(optional, ``[dy, dz, dθ]`` per metre of metric length) is the way off the contacts the
command's event leaves (:mod:`.lift_off`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..inputs import Fields, finite_array, finite_float, integer, optional_float
from ..jsonfile import check_format, read_json, write_json
from .cspace import CSpaceModel, state_id
from .force_commands import ForceCommand, ForceParameters, force_command
from .lift_off import leave_direction
from .paths import Span
from .point_commands import plan_point_command
from .position_commands import (CommandError, PositionCommand, PositionParameters, Roadmap, build_roadmap,
                                plan_position_command, spans_by_state)
from .state_surface import StateSurface

FORMAT = "pbd_drake.commands"
SCHEMA_VERSION = 1


@dataclass
class Command:
    """``u(t) = [P(t), F(t)]`` for one (state, incoming, outgoing)."""

    position: PositionCommand
    force: ForceCommand

    @property
    def key(self) -> tuple[int, int | None, int]:
        p = self.position
        return (p.state, p.incoming, p.outgoing)


@dataclass
class CommandSet:
    """Every command found, the pairs that failed, and the parameters used.

    Attributes
    ----------
    commands : dict of (state, incoming, outgoing) → Command
    failures : dict of (state, incoming, outgoing) → str
    point_states : list of int
        States whose C-surface is a point (dimension 0): no path to plan there (§4.3.1,
        requirement 3); their commands are one point each (:mod:`.point_commands`).
    roadmaps : dict of state → Roadmap (kept in memory for reports; not written)
    """

    commands: dict[tuple, Command]
    failures: dict[tuple, str]
    position_parameters: PositionParameters
    force_parameters: ForceParameters
    seed: int
    point_states: list[int] = field(default_factory=list)
    roadmaps: dict[int, Roadmap] = field(default_factory=dict, repr=False)

    def merged(self, other: "CommandSet") -> "CommandSet":
        """This set with ``other``'s commands, failures, point states and roadmaps added (both
        planned with the same parameters and seed)."""
        return CommandSet({**self.commands, **other.commands},
                          {k: v for k, v in {**self.failures, **other.failures}.items()
                           if k not in self.commands and k not in other.commands},
                          self.position_parameters, self.force_parameters, self.seed,
                          sorted(set(self.point_states) | set(other.point_states)), {**self.roadmaps, **other.roadmaps})

    def get(self, state: int, incoming: int | None, outgoing: int) -> Command:
        """The command for a pair, or a :class:`CommandError` naming it."""
        key = (state, incoming, outgoing)
        if key in self.commands:
            return self.commands[key]
        why = self.failures.get(key, "no demonstration supports this pair")
        raise CommandError(f"no command in state {state} from {incoming} to {outgoing}: {why}")

    # ----- files ----------------------------------------------------------------------
    def to_dict(self) -> dict:
        def row(c: Command):
            p, f = c.position, c.force
            return {"state": p.state, "incoming": p.incoming, "outgoing": p.outgoing, "demonstrated": p.demonstrated,
                    "length": p.length, "demonstrated_length": p.demonstrated_length, "sources": p.sources,
                    "lift": p.lift.tolist(),
                    "P": p.X.tolist(), "F": f.F.tolist(), "kind": "".join(f.kind), "origin": p.origin.tolist(),
                    "measured": np.where(np.isnan(f.demonstrated), None, f.demonstrated).tolist(),
                    "projected": np.where(np.isnan(f.projected), None, f.projected).tolist()}

        return {"format": FORMAT, "schema_version": SCHEMA_VERSION, "seed": self.seed,
                "point_states": self.point_states,
                "position_parameters": self.position_parameters.__dict__,
                "force_parameters": self.force_parameters.__dict__,
                "commands": [row(c) for _, c in sorted(self.commands.items(), key=lambda kv: sort_key(kv[0]))],
                "failures": [{"state": k[0], "incoming": k[1], "outgoing": k[2], "reason": v}
                             for k, v in sorted(self.failures.items(), key=lambda kv: sort_key(kv[0]))]}

    def save(self, path: str | Path) -> Path:
        return write_json(path, self.to_dict())

    @classmethod
    def load(cls, path: str | Path) -> "CommandSet":
        return cls.from_dict(read_json(path), source=Path(path))

    @classmethod
    def from_dict(cls, d: dict, source="(commands)", prefix: str = "") -> "CommandSet":
        """Inverse of :meth:`to_dict`, every field checked: an :class:`InputError` names ``source``
        and the dotted field, under ``prefix`` (``"commands."`` inside a skill file)."""
        fail = Fields(source, prefix).fail

        check_format(d, FORMAT, SCHEMA_VERSION, source, prefix)
        lists = {key: d.get(key, []) for key in ("commands", "failures", "point_states")}
        for key, value in lists.items():
            if not isinstance(value, list):
                fail(f"expected a list, got {type(value).__name__}", key)
        commands, failures = {}, {}
        for key, rows, read in (("commands", commands, _command), ("failures", failures, _failure)):
            for i, c in enumerate(lists[key]):
                at = f"{key}[{i}]"
                try:
                    k, value = read(c, source, prefix + at)
                except InputError:
                    raise
                except (KeyError, TypeError, ValueError, AttributeError) as exc:
                    fail(f"malformed {key[:-1]} ({type(exc).__name__}: {exc})", at)
                if k in rows:
                    fail(f"a second {key[:-1]} for (state, incoming, outgoing) = {k}", at)
                rows[k] = value
        saved = d.get("position_parameters", {})
        if isinstance(saved, dict):  # files from before the clearance were planned without it
            saved = {"clearance_penalty": 1.0, **saved}
        pp = _parameters(PositionParameters, saved, source, prefix + "position_parameters")
        fp = _parameters(ForceParameters, d.get("force_parameters", {}), source, prefix + "force_parameters")
        seed = integer(d.get("seed", 0), source=source, field=prefix + "seed", lo=0)
        points = [state_id(s, source=source, field=f"{prefix}point_states[{i}]")
                  for i, s in enumerate(lists["point_states"])]
        return cls(commands, failures, pp, fp, seed, points)


#: What every saved parameter of the planners must be: ``(lo, lo_open)`` (all finite).
PARAMETER_RANGES = {
    "md_factor": (0.0, False), "eps_factor": (0.0, False), "mcd_l_factor": (0.0, False),
    "mcd_l_neighbours": (0, False), "mcd_d": (0.0, False), "points_per_region": (1, False),
    "line_checks": (0, False), "line_check_step": (0.0, False), "roadmap_neighbours": (0, False),
    "seen_radius": (0.0, False), "corridor": (0.0, False), "bridge_factor": (0.0, False), "trim_radius": (0.0, False),
    "smoothing_window": (1, False), "step": (0.0, True),
    "min_boundary_conditioning": (0.0, False), "clearance": (0.0, False), "clearance_penalty": (1.0, False),
    "window": (1, False), "repeats": (0, False),
}


def _parameters(kind, saved, source, at: str):
    """A :class:`PositionParameters` or :class:`ForceParameters` from its saved fields (missing ones
    take their defaults, files from before them having been planned so); each is checked for type and
    :data:`PARAMETER_RANGES`."""
    if not isinstance(saved, dict):
        raise InputError(f"expected an object, got {type(saved).__name__}", source=source, field=at)
    fields = {f.name: f for f in dataclasses.fields(kind)}
    unknown = sorted(set(saved) - set(fields))
    if unknown:
        raise InputError(f"unknown parameter {unknown[0]!r} (known: {', '.join(fields)})", source=source,
                         field=f"{at}.{unknown[0]}")
    values = {}
    for name, value in saved.items():
        where = {"source": source, "field": f"{at}.{name}"}
        lo, lo_open = PARAMETER_RANGES.get(name, (None, False))
        ftype = fields[name].type
        ftype = (ftype if isinstance(ftype, str) else getattr(ftype, "__name__", str(ftype))).replace(" ", "")
        if ftype == "bool":
            if not isinstance(value, bool):
                raise InputError(f"expected true or false, got {value!r}", **where)
        elif ftype == "int":
            value = integer(value, lo=lo, **where)
        elif ftype == "float":
            value = finite_float(value, lo=lo, lo_open=lo_open, **where)
        elif ftype == "float|None":
            value = optional_float(value, lo=lo, lo_open=lo_open, **where)
        else:  # a new parameter of another type: its check belongs here
            raise InputError(f"cannot check a parameter of type {ftype}", **where)
        values[name] = value
    return kind(**values)


#: The fields every saved command has (``lift`` and ``sources`` are optional: older files lack them).
COMMAND_FIELDS = ("state", "incoming", "outgoing", "demonstrated", "length", "demonstrated_length", "P", "F",
                  "kind", "origin", "measured", "projected")


def _key(c: dict, source, at: str) -> tuple:
    """``(state, incoming, outgoing)`` of a saved command or failure; ``incoming`` may be null."""
    return (state_id(c["state"], source=source, field=f"{at}.state"),
            None if c["incoming"] is None else state_id(c["incoming"], source=source, field=f"{at}.incoming"),
            state_id(c["outgoing"], source=source, field=f"{at}.outgoing"))


def _command(c: dict, source, at: str) -> tuple[tuple, Command]:
    """``(key, command)`` of one saved command (``at``: its dotted field)."""
    if not isinstance(c, dict):
        raise InputError(f"expected an object, got {type(c).__name__}", source=source, field=at)
    missing = [k for k in COMMAND_FIELDS if k not in c]
    if missing:
        raise InputError(f"missing {', '.join(missing)}", source=source, field=at)

    def array(name, shape, allow_nan=False):
        return finite_array(c[name], source=source, field=f"{at}.{name}", shape=shape, allow_nan=allow_nan)

    key = _key(c, source, at)
    X = array("P", (-1, 4))
    n = len(X)
    F = array("F", (n, 3))
    measured, projected = array("measured", (n, 3), True), array("projected", (n, 3), True)  # null: none there
    origin = array("origin", (n, 2))
    if np.any(origin != np.round(origin)) or origin.min() < -1 or origin.max() > 2 ** 53:
        raise InputError("expected [segment, sample] indices (integers, -1 where generated)", source=source,
                         field=f"{at}.origin")
    kind = c["kind"]
    if not isinstance(kind, str) or len(kind) != n or set(kind) - set("abc"):
        raise InputError(f"expected {n} kinds, each a, b or c (one per point)", source=source, field=f"{at}.kind")
    if not isinstance(c["demonstrated"], bool):
        raise InputError(f"expected true or false, got {c['demonstrated']!r}", source=source,
                         field=f"{at}.demonstrated")
    sources = c.get("sources", [])
    if not isinstance(sources, list) or not all(isinstance(x, str) for x in sources):
        raise InputError("expected a list of demonstration names", source=source, field=f"{at}.sources")
    p = PositionCommand(*key, c["demonstrated"], X, origin.astype(np.int64), X[[0, -1]],
                        finite_float(c["length"], source=source, field=f"{at}.length", lo=0.0),
                        optional_float(c["demonstrated_length"], source=source, field=f"{at}.demonstrated_length",
                                       lo=0.0),
                        list(sources))
    if "lift" in c:  # files from before it have none (held at the end, as then)
        p.lift = array("lift", (3,))
    return key, Command(p, ForceCommand(F, np.array(list(kind)), measured, projected))


def _failure(f: dict, source, at: str) -> tuple[tuple, str]:
    """``(key, reason)`` of one saved failure."""
    if not isinstance(f, dict):
        raise InputError(f"expected an object, got {type(f).__name__}", source=source, field=at)
    if not isinstance(f["reason"], str):
        raise InputError(f"expected a string, got {type(f['reason']).__name__}", source=source, field=f"{at}.reason")
    return _key(f, source, at), f["reason"]


def sort_key(key: tuple) -> tuple:
    """Order ``(state, incoming, outgoing)`` numerically, the start (``None``) first."""
    return tuple(-1 if k is None else k for k in key)


def wanted_pairs(spans: list[list[Span]], model: CSpaceModel, pairs: str = "all") -> dict[int, list]:
    """Per state, the ``(incoming, outgoing, demonstrated)`` to plan.

    Visits without a sample (two changes at one sample) do not count: nothing was
    demonstrated in the state itself.
    """
    direct: dict[int, set] = {}
    for demo in spans:
        for sp in demo:
            if sp.next is not None and len(sp.X) and sp.state in model.states:
                direct.setdefault(sp.state, set()).add((sp.previous, sp.next))
    out = {}
    for state, ways in direct.items():
        wanted = [(a, b, True) for a, b in sorted(ways, key=str)]
        if pairs == "all":
            ins, outs = {a for a, _ in ways}, {b for _, b in ways}
            wanted += [(a, b, False) for a in sorted(ins, key=str) for b in sorted(outs)
                       if a != b and (a, b) not in ways]
        out[state] = wanted
    return out


def unsupported_reason(key: tuple) -> str:
    """Why ``(state, incoming, outgoing)`` has no command when no demonstration supports it."""
    state, a, b = key
    came = "from the start" if a is None else f"entering from {a}"
    return (f"state {state}: no demonstrated path in this state {came} and none leaving for {b} "
            f"(or the state has no samples), so no command can be planned")


def supported_pairs(model: CSpaceModel, spans: list[list[Span]]) -> set[tuple]:
    """Every ``(state, incoming, outgoing)`` a command can be planned for (``pairs="all"``)."""
    return {(s, a, b) for s, w in wanted_pairs(spans, model, "all").items() for a, b, _ in w}


def synthesise(model: CSpaceModel, spans: list[list[Span]], *, pairs: str = "all",
               position: PositionParameters | None = None, force: ForceParameters | None = None,
               seed: int = 0, progress=None, keep_roadmaps: bool = False, only=None) -> CommandSet:
    """Plan every wanted command (see the module docstring).

    ``only``, a collection of ``(state, incoming, outgoing)``, plans just those (e.g. the
    commands of the strategy presets' paths, :func:`.strategy.path_commands`); one that no
    demonstration supports is kept as a failure. ``progress(i, n, state, found, failed)`` is
    called after each state.
    """
    position = position or PositionParameters()
    force = force or ForceParameters()
    by = spans_by_state(spans)
    wanted = wanted_pairs(spans, model, "all" if only is not None else pairs)
    commands: dict[tuple, Command] = {}
    failures: dict[tuple, str] = {}
    if only is not None:
        only = set(only)
        supported = {(s, a, b) for s, w in wanted.items() for a, b, _ in w}
        for key in sorted(only - supported, key=sort_key):
            failures[key] = unsupported_reason(key)
        wanted = {s: [(a, b, d) for a, b, d in w if (s, a, b) in only] for s, w in wanted.items()}
        wanted = {s: w for s, w in wanted.items() if w}
    roadmaps = {}
    points = sorted(s for s in wanted if StateSurface(model, s).dimension <= 0)
    for state in points:   # a point held and left as demonstrated (beyond the thesis: .point_commands)
        for a, b, _ in wanted[state]:
            try:
                commands[(state, a, b)] = Command(*plan_point_command(model, state, a, b, by, force))
            except CommandError as exc:
                failures[(state, a, b)] = str(exc)
    wanted = {s: w for s, w in wanted.items() if s not in points}
    for i, state in enumerate(sorted(wanted)):
        rng = np.random.default_rng([seed, state])  # per state: the same whichever states are planned
        roadmap = build_roadmap(model, state, by, position, rng)
        found = failed = 0
        for a, b, _ in wanted[state]:
            try:
                p = plan_position_command(roadmap, a, b, position)
                p.lift = leave_direction(model, state, b, p.X[-1], by)
            except CommandError as exc:
                failures[(state, a, b)] = str(exc)
                failed += 1
                continue
            commands[(state, a, b)] = Command(p, force_command(model, roadmap, p, force))
            found += 1
        if keep_roadmaps:
            roadmaps[state] = roadmap
        if progress is not None:
            progress(i, len(wanted), state, found, failed)
    return CommandSet(commands, failures, position, force, seed, points, roadmaps)
