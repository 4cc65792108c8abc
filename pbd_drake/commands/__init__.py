"""One module per ``pbd-drake`` subcommand: ``add_parser(subparsers)`` and ``run(args)``."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

#: Version of every JSON document the CLI prints.
JSON_SCHEMA_VERSION = 1

#: Seeds are 32-bit unsigned (Drake's RandomGenerator and numpy alike take them).
MAX_SEED = 2**32 - 1


class OneLineParser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose errors are the CLI's one line ``pbd-drake: error: OPTION: what``."""

    def error(self, message: str):
        if message.startswith("argument "):  # "argument --seed: must be ..." -> "--seed: must be ..."
            message = message[len("argument "):]
        self.exit(2, f"pbd-drake: error: {message} (see `{self.prog} --help`)\n")


def _number(text: str, kind, what: str):
    try:
        value = kind(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
    if kind is float and not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return value


def seed_type(text: str) -> int:
    """An argparse type: a seed, an integer in ``[0, 2³² − 1]``."""
    value = _number(text, int, "an integer seed")
    if not 0 <= value <= MAX_SEED:
        raise argparse.ArgumentTypeError(f"must be in [0, {MAX_SEED}], got {value}")
    return value


def count_type(text: str) -> int:
    """An argparse type: an integer of at least 1 (trials, runs, jobs)."""
    value = _number(text, int, "an integer")
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def positive_type(text: str) -> float:
    """An argparse type: a finite number above 0 (durations)."""
    value = _number(text, float, "a number")
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be positive, got {text}")
    return value


def non_negative_type(text: str) -> float:
    """An argparse type: a finite number of at least 0 (lengths)."""
    value = _number(text, float, "a number")
    if value < 0:
        raise argparse.ArgumentTypeError(f"must not be negative, got {text}")
    return value


def add_geometry_option(parser) -> None:
    parser.add_argument("--geometry", metavar="FILE", type=Path, default=None,
                        help="task geometry file (default: the bundled models/spindle_task.yaml)")


def add_demos_option(parser, what: str = "recordings") -> None:
    """``--demos DIR``: the folder of .npz recordings (default: the bundled D1-D6)."""
    parser.add_argument("--demos", metavar="DIR", type=Path, default=None,
                        help=f"folder of .npz {what} (default: the bundled D1-D6)")


def add_jobs_option(parser) -> None:
    """``--jobs J``, ``--backend process|ray`` and ``--address``: where the trials run."""
    parser.add_argument("--jobs", type=count_type, default=None, metavar="J",
                        help="worker processes (default: one per core); with --backend ray, the most trials in "
                             "flight at once (default: as many as the cluster takes)")
    parser.add_argument("--backend", choices=("process", "ray"), default="process",
                        help="where the trials run: 'process', worker processes on this machine (default), or "
                             "'ray', one Ray task per trial (needs the ray extra: pip install 'pbd_drake[ray]')")
    parser.add_argument("--address", default=None, metavar="auto|HOST:PORT",
                        help="with --backend ray: the Ray cluster to join ('auto': the one `ray start` runs here; "
                             "default: start a local instance)")


def backend_of(args):
    """The :class:`..evaluation.backends.Backend` of ``--backend``, ``--jobs`` and ``--address``."""
    from ..errors import InputError
    from ..evaluation.backends import Backend, import_ray

    if args.address is not None and args.backend != "ray":
        raise InputError("only a Ray backend joins a cluster; add --backend ray", source="--address")
    if args.backend == "ray":
        import_ray()            # before any work: one line saying how to install it
    return Backend(args.backend, jobs=args.jobs, address=args.address)


def add_lift_off_option(parser) -> None:
    parser.add_argument("--lift-off", type=non_negative_type, default=None, metavar="MM",
                        help="beyond the thesis: when a command's event leaves contacts (e.g. the head lifted off an "
                             "edge) and has not happened at its end, go on up to MM millimetres off those contacts, "
                             "along the learned normals toward where the demonstrations were in the next state "
                             "(default: 3; 0 holds the end, as the thesis's robot did; docs/chapter4-commands.md)")


def lift_off_m(args) -> float | None:
    """``--lift-off`` in metres (``None``: the execution's default, 3 mm)."""
    return None if args.lift_off is None else args.lift_off * 1e-3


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


def add_json_option(parser, what: str = "the result") -> None:
    parser.add_argument("--json", action="store_true", help=f"print {what} as JSON on stdout")


def print_json(document: dict, indent: int | None = 2) -> None:
    """Print ``document`` (with ``schema_version``) as JSON on stdout (``indent=None``: one line)."""
    out = {"schema_version": JSON_SCHEMA_VERSION, **document}
    text = json.dumps(out, indent=indent, allow_nan=False)  # all or nothing: no half-printed document
    sys.stdout.write(text + "\n")
