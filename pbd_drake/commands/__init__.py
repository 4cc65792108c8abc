"""One module per ``pbd-drake`` subcommand: ``add_parser(subparsers)`` and ``run(args)``."""

from __future__ import annotations

import json
import sys
from pathlib import Path

#: Version of every JSON document the CLI prints.
JSON_SCHEMA_VERSION = 1


def add_geometry_option(parser) -> None:
    parser.add_argument("--geometry", metavar="FILE", type=Path, default=None,
                        help="task geometry file (default: the bundled models/spindle_task.yaml)")


def add_demos_option(parser, what: str = "recordings") -> None:
    """``--demos DIR``: the folder of .npz recordings (default: the bundled D1-D6)."""
    parser.add_argument("--demos", metavar="DIR", type=Path, default=None,
                        help=f"folder of .npz {what} (default: the bundled D1-D6)")


def add_jobs_option(parser) -> None:
    """``--jobs J``: worker processes for the trials."""
    parser.add_argument("--jobs", type=int, default=None, metavar="J", help="worker processes (default: one per core)")


def add_lift_off_option(parser) -> None:
    parser.add_argument("--lift-off", type=float, default=None, metavar="MM",
                        help="beyond the thesis: when a command's event leaves contacts (e.g. the head lifted off an "
                             "edge) and has not happened at its end, go on up to MM millimetres off those contacts, "
                             "along the learned normals toward where the demonstrations were in the next state "
                             "(default: 3; 0 holds the end, as the thesis's robot did; README, Chapter 4)")


def lift_off_m(args) -> float | None:
    """``--lift-off`` in metres (``None``: the execution's default, 3 mm); a negative value is refused."""
    from ..errors import InputError

    if args.lift_off is None:
        return None
    if args.lift_off < 0:
        raise InputError("must not be negative", source="--lift-off")
    return args.lift_off * 1e-3


def add_skill_options(parser, monitor_help: str) -> None:
    """``--skill FILE`` and ``--monitor learned|oracle``, shared by the commands that run a skill."""
    parser.add_argument("--skill", metavar="FILE", type=Path, default=Path("out/skill.json"),
                        help="skill file (default: out/skill.json, as `make run` writes it)")
    parser.add_argument("--monitor", choices=("learned", "oracle"), default="learned", help=monitor_help)


def load_skill(args):
    """``(task, skill)`` for ``--geometry`` and ``--skill``; a skill learned on another geometry is refused."""
    from ..learning.skill import Skill
    from ..task import load_task

    task = load_task(args.geometry)
    return task, Skill.load(args.skill, geometry_sha256=task.geometry.sha256)


def require_at_least_one(args, *names: str) -> None:
    """Refuse an integer option below 1 (``None``, i.e. not given, is fine) with a one-line error."""
    from ..errors import InputError

    for name in names:
        value = getattr(args, name)
        if value is not None and value < 1:
            raise InputError("must be at least 1", source="--" + name.replace("_", "-"))


def add_json_option(parser, what: str = "the result") -> None:
    parser.add_argument("--json", action="store_true", help=f"print {what} as JSON on stdout")


def print_json(document: dict, indent: int | None = 2) -> None:
    """Print ``document`` (with ``schema_version``) as JSON on stdout (``indent=None``: one line)."""
    out = {"schema_version": JSON_SCHEMA_VERSION, **document}
    text = json.dumps(out, indent=indent, allow_nan=False)  # all or nothing: no half-printed document
    sys.stdout.write(text + "\n")
