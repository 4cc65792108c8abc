"""Chapter 4 end to end: a P(t), F(t) for every (state, incoming, outgoing) the execution may need.

For every demonstrated state with a demonstrated way in and a way out, one roadmap is built
(:func:`.position_commands.build_roadmap`) and a command planned for each pair of a state it
was entered from and a state it was left for: the pairs some demonstration went through
directly (*demonstrated*) and, when ``pairs="all"``, the other combinations (*undemonstrated*,
thesis Table 4.1), except going straight back where it came from. A pair the roadmap cannot
connect is kept as a failure with its reason. States whose C-surface is a single point are
listed, not planned (§4.3.1, requirement 3).

Files are JSON, ``format = "pbd_drake.commands"`` with a ``schema_version``; arrays are lists
of rows ``[y, z, θ, δ]`` [m, m, rad, m] and ``[Fy, Fz, T]`` [N, N, N m]; each point's
``origin`` (``[interior segment, sample]``, ``-1`` if generated) and, at demonstrated points,
the ``measured`` and ``projected`` wrench (``null`` elsewhere) are kept for reports; ``lift``
(optional, ``[dy, dz, dθ]`` per metre of metric length) is the way off the contacts the
command's event leaves (:mod:`.lift_off`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..jsonfile import check_format, read_json, write_json
from .cspace import CSpaceModel
from .force_commands import ForceCommand, ForceParameters, force_command
from .paths import Span
from .position_commands import (CommandError, PositionCommand, PositionParameters, Roadmap, StateSurface,
                                build_roadmap, plan_position_command, spans_by_state)
from .lift_off import lift_direction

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
        States whose C-surface is a point (dimension 0): no motion to command there, and
        noisy demonstrations cannot lie on them (§4.3.1, requirement 3).
    roadmaps : dict of state → Roadmap (kept in memory for reports; not written)
    """

    commands: dict[tuple, Command]
    failures: dict[tuple, str]
    position_parameters: PositionParameters
    force_parameters: ForceParameters
    seed: int
    point_states: list[int] = field(default_factory=list)
    roadmaps: dict[int, Roadmap] = field(default_factory=dict, repr=False)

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
    def from_dict(cls, d: dict, source="(commands)") -> "CommandSet":
        check_format(d, FORMAT, SCHEMA_VERSION, source)
        commands = {}
        for i, c in enumerate(d.get("commands", [])):
            try:
                X, F = np.array(c["P"], dtype=float), np.array(c["F"], dtype=float)
                if X.ndim != 2 or X.shape[1] != 4 or F.shape != (len(X), 3) or len(c["kind"]) != len(X):
                    raise ValueError("P must be (N, 4), F (N, 3) and kind N long")
                origin = np.array(c["origin"], dtype=int).reshape(-1, 2)

                def with_nan(rows):
                    return np.array([[np.nan if v is None else v for v in r] for r in rows], dtype=float)

                measured, projected = with_nan(c["measured"]), with_nan(c["projected"])
                if origin.shape != (len(X), 2) or measured.shape != F.shape or projected.shape != F.shape:
                    raise ValueError("origin, measured and projected must match P")
                p = PositionCommand(int(c["state"]), None if c["incoming"] is None else int(c["incoming"]),
                                    int(c["outgoing"]), bool(c["demonstrated"]), X, origin, X[[0, -1]],
                                    float(c["length"]),
                                    None if c["demonstrated_length"] is None else float(c["demonstrated_length"]),
                                    list(c.get("sources", [])))
                if "lift" in c:  # files from before it have none (held at the end, as then)
                    p.lift = np.array(c["lift"], dtype=float).reshape(3)
                cmd = Command(p, ForceCommand(F, np.array(list(c["kind"])), measured, projected))
            except (KeyError, TypeError, ValueError) as exc:
                raise InputError(f"malformed command ({exc})", source=source, field=f"commands[{i}]") from None
            commands[cmd.key] = cmd
        failures = {(f["state"], f["incoming"], f["outgoing"]): f["reason"] for f in d.get("failures", [])}
        saved = dict(d.get("position_parameters", {}))
        saved.setdefault("clearance_penalty", 1.0)  # files from before the clearance were planned without it
        pp = PositionParameters(**saved)
        fp = ForceParameters(**d.get("force_parameters", {}))
        return cls(commands, failures, pp, fp, int(d.get("seed", 0)), [int(s) for s in d.get("point_states", [])])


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
    wanted = {s: w for s, w in wanted.items() if s not in points}
    for i, state in enumerate(sorted(wanted)):
        rng = np.random.default_rng([seed, state])  # per state: the same whichever states are planned
        roadmap = build_roadmap(model, state, by, position, rng)
        found = failed = 0
        for a, b, _ in wanted[state]:
            try:
                p = plan_position_command(roadmap, a, b, position)
                p.lift = lift_direction(model, state, b, p.X[-1], by)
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
