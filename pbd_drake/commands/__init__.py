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
                             "(controller.overrun; default: 3; 0 holds the end, as the thesis's robot did; "
                             "docs/chapter4-commands.md)")


def add_config_options(parser) -> None:
    """``--config FILE`` and ``--config-text YAML``: the execution's settings (:mod:`..execution.config`)."""
    parser.add_argument("--config", metavar="FILE", type=Path, default=None,
                        help="a YAML document of execution settings (an ExecutionConfig: preset, monitor, "
                             "max_duration_s, rig, arm, gains, contact, controller, registration, perturbation), "
                             "merged into this command's defaults; it names only what it changes (docs/execution.md)")
    parser.add_argument("--config-text", metavar="YAML", default=None,
                        help="settings as --config takes them, merged after it, e.g. "
                             "'{controller: {speed: 0.02}, registration: null}'. This command's own options "
                             "(--monitor, --max-duration, --replan, --lift-off, --preset) are applied last")


def resolve_config(args, defaults):
    """The :class:`..execution.config.ExecutionConfig` of a command: its ``defaults``, then ``--config``,
    then ``--config-text``, then the command's own options where given; checked."""
    from dataclasses import replace

    from ..configuration import load_config
    from ..errors import InputError

    config = load_config(defaults, file=args.config, text=args.config_text)
    own = {"preset": getattr(args, "preset", None), "monitor": getattr(args, "monitor", None),
           "max_duration_s": getattr(args, "max_duration", None)}
    config = replace(config, **{k: v for k, v in own.items() if v is not None})
    controller = {}
    if getattr(args, "replan", False):
        controller["replan"] = True
    if getattr(args, "lift_off", None) is not None:
        controller["overrun"] = args.lift_off * 1e-3
    if controller:
        config = replace(config, controller=replace(config.controller, **controller))
    try:
        config.check()
    except InputError as exc:
        source = "--config-text" if args.config_text is not None else args.config or "--config"
        raise InputError(exc.message, source=source, field=exc.field) from None
    return config


def add_skill_options(parser, monitor_help: str) -> None:
    """``--skill FILE`` and ``--monitor learned|oracle``, shared by the commands that run a skill."""
    parser.add_argument("--skill", metavar="FILE", type=Path, default=Path("out/skill.json"),
                        help="skill file (default: out/skill.json, as `make run` writes it)")
    parser.add_argument("--monitor", choices=("learned", "oracle"), default=None, help=monitor_help)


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
