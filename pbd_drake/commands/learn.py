"""``pbd-drake learn``: offline learning from the demonstrations (thesis Chapters 3–5)."""

from __future__ import annotations

import sys
from pathlib import Path

from ..errors import InputError
from . import add_geometry_option, add_json_option, print_json

STAGES = ("cspace", "commands")


def add_parser(sub) -> None:
    p = sub.add_parser(
        "learn", help="learn from the demonstrations: constraints and C-surfaces (Ch. 3), commands (Ch. 4)",
        description="Learn from recordings alone. Stage cspace: constraint identification (generation, "
                    "numbering, merging; thesis §3.4), settled further with pose data, and C-surface regression "
                    "by total least squares (§3.5); prints the analogs of Fig. 3.1 and Tables 3.2 and 3.3. "
                    "Stage commands adds Chapter 4: a position command P(t) on each state's learned C-surface "
                    "for every demonstrated way through the state and every other pairing of its demonstrated "
                    "events (§4.3), and a force command F(t) along it (§4.4); prints the analog of Table 4.1. "
                    "True values (from the geometry file and the recordings' ground truth) appear only in the "
                    "report.")
    add_geometry_option(p)
    p.add_argument("--demos", metavar="DIR", type=Path, default=None,
                   help="folder of .npz recordings (default: the bundled D1-D6)")
    p.add_argument("--stage", choices=STAGES, default=STAGES[-1], help=f"how far to go (default: {STAGES[-1]})")
    p.add_argument("--out", metavar="FILE", type=Path, default=None, help="write the learned C-space model (JSON)")
    p.add_argument("--thesis-only", action="store_true", help="skip the pose-data refinement of the labels")
    p.add_argument("--commands", metavar="FILE", type=Path, default=None,
                   help="write the command set (JSON; stage commands)")
    p.add_argument("--plots", metavar="DIR", type=Path, default=None,
                   help="write the Fig. 4.8, 4.9 and 4.11 analogs (PNG) to DIR (stage commands)")
    p.add_argument("--pairs", choices=("all", "demonstrated"), default="all",
                   help="plan every pairing of a state's demonstrated events (default) or only the ways "
                        "demonstrated (stage commands)")
    p.add_argument("--seed", type=int, default=0, help="seed of the roadmaps' sampling (default: 0)")
    add_json_option(p, "the report")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..demonstration.recording import load_recordings
    from ..evaluation.cspace_tables import cspace_report, format_report
    from ..learning.partial_cspace import learn_cspace
    from ..task import load_task

    if args.stage == "cspace":
        for option, value in (("--commands", args.commands), ("--plots", args.plots)):
            if value is not None:
                raise InputError("needs --stage commands (Chapter 4)", source=option)
    recordings = load_recordings(args.demos)
    task = load_task(args.geometry)
    for rec in recordings:
        sha = rec.metadata.geometry_sha256
        if sha is not None and sha != task.geometry.sha256:
            raise InputError(f"was recorded with another geometry file (sha256 {sha[:12]}…, not "
                             f"{task.geometry.sha256[:12]}…); pass that file with --geometry",
                             source=rec.metadata.name, field="metadata.geometry_sha256")
    print(f"learning from {len(recordings)} recordings ...", file=sys.stderr, flush=True)
    learning = learn_cspace(recordings, refine_with_poses=not args.thesis_only,
                            characteristic_length=task.geometry.characteristic_length)
    doc: dict = {"demonstrations": [r.metadata.name for r in recordings]}
    if all(r.truth_contacts is not None for r in recordings):
        doc.update(cspace_report(learning, recordings, task))
    if args.out is not None:
        doc["model"] = str(learning.model.save(args.out))
    text = [format_report(doc) if "identification" in doc else "(no ground truth in these recordings)"]
    if args.stage == "commands":
        text.append(_commands(args, learning, recordings, task, doc))
    if args.json:
        print_json(doc)
    else:
        print("\n\n".join(text))
        for key in ("model", "commands_file"):
            if key in doc:
                print(f"\nwrote {doc[key]}")
        for path in doc.get("plots", []):
            print(f"wrote {path}")
    return 0


def _commands(args, learning, recordings, task, doc: dict) -> str:
    """Chapter 4: synthesise, score, write; returns the text report."""
    import time

    from ..evaluation.command_tables import commands_report, format_commands_report
    from ..learning.command_set import synthesise
    from ..learning.paths import demonstration_spans

    spans = demonstration_spans(recordings, learning.thesis.numbered.states)

    def progress(i, n, state, found, failed):
        print(f"  commands: state {state} ({i + 1}/{n}): {found} found" + (f", {failed} not" if failed else ""),
              file=sys.stderr, flush=True)

    start = time.perf_counter()
    command_set = synthesise(learning.model, spans, pairs=args.pairs, seed=args.seed, progress=progress,
                             keep_roadmaps=True)
    wall = time.perf_counter() - start
    if args.commands is not None:
        doc["commands_file"] = str(command_set.save(args.commands))
    has_truth = all(r.truth_contacts is not None for r in recordings)
    if not has_truth:
        return f"{len(command_set.commands)} commands, {len(command_set.failures)} pairs without one"
    import numpy as np

    rate = float(recordings[0].metadata.sample_rate_hz or 1.0 / np.median(np.diff(recordings[0].t)))
    report = commands_report(command_set, learning.model, task, rate_hz=rate)
    report["commands_summary"]["wall_time_s"] = wall
    doc.update(report)
    if args.plots is not None:
        from ..evaluation.command_plots import write_command_plots

        doc["plots"] = [str(p) for p in write_command_plots(task, command_set, report, learning.model, args.plots)]
    return format_commands_report(report)
