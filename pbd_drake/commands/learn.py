"""``pbd-drake learn``: offline learning from the demonstrations (thesis Chapters 3–5)."""

from __future__ import annotations

import sys
from pathlib import Path

from ..errors import InputError
from . import add_geometry_option, add_json_option, print_json

STAGES = ("cspace",)


def add_parser(sub) -> None:
    p = sub.add_parser(
        "learn", help="learn from the demonstrations: constraints and C-surfaces (Ch. 3)",
        description="Learn from recordings alone: constraint identification (generation, numbering, merging; "
                    "thesis §3.4), settled further with pose data, and C-surface regression by total least "
                    "squares (§3.5). Prints the analogs of Fig. 3.1 and Tables 3.2 and 3.3; true values (from "
                    "the geometry file and the recordings' ground truth) appear only in the report.")
    add_geometry_option(p)
    p.add_argument("--demos", metavar="DIR", type=Path, default=None,
                   help="folder of .npz recordings (default: the bundled D1-D6)")
    p.add_argument("--stage", choices=STAGES, default="cspace", help="how far to go (default: cspace)")
    p.add_argument("--out", metavar="FILE", type=Path, default=None, help="write the learned C-space model (JSON)")
    p.add_argument("--thesis-only", action="store_true", help="skip the pose-data refinement of the labels")
    add_json_option(p, "the report")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..demonstration.recording import load_recordings
    from ..evaluation.cspace_tables import cspace_report, format_report
    from ..learning.partial_cspace import learn_cspace
    from ..task import load_task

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
    if args.json:
        print_json(doc)
    else:
        print(format_report(doc) if "identification" in doc else "(no ground truth in these recordings)")
        if args.out is not None:
            print(f"\nwrote {doc['model']}")
    return 0
