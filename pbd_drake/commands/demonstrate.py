"""``pbd-drake demonstrate``: run the demonstration rig and write recordings."""

from __future__ import annotations

import contextlib
import sys
from pathlib import Path

from ..errors import InputError
from ..replay import Replay, add_meshcat_host_option, check_host
from . import add_geometry_option, add_json_option, print_json, seed_type


def add_parser(sub) -> None:
    p = sub.add_parser(
        "demonstrate", help="run the simulated demonstrator on the rig and write the recordings",
        description="Simulate a blindfolded, non-expert person demonstrating the spindle assembly on the "
                    "rig of thesis Fig. 2.5 (pose sensor at 120 Hz, force/torque sensors under the supports, "
                    "the contact-state oracle as the process monitor) and write one .npz recording per "
                    "demonstration. Without --strategy it runs the bundled set of six (D1-D6); with the "
                    "default seed it reproduces the bundled recordings exactly. With --live a person "
                    "demonstrates instead, in real time, from a browser: the rig is drawn in Meshcat (the URL is "
                    "printed), the keyboard (or a gamepad) drives the hand, and Finish writes one recording in the "
                    "same format (metadata.source = \"live\"). Keys: arrows move the spindle (up the screen is +y, "
                    "left is +z), Q/E turn it anticlockwise/clockwise, W/S push along its axis harder/softer "
                    "(the head compresses against a support), F toggles fine steps, G lets go or grips again.")
    add_geometry_option(p)
    p.add_argument("--out", metavar="DIR", type=Path, default=None,
                   help="folder for the recordings (default: out/demonstrations); written only when every run "
                        "has finished. With --live: the recording's FILE (default: "
                        "out/demonstrations/live-<date>-<time>.npz), written only at Finish")
    p.add_argument("--live", action="store_true",
                   help="a person demonstrates in the browser in real time (see above); Ctrl-C or closing the "
                        "page writes nothing")
    p.add_argument("--incomplete", action="store_true",
                   help="with --live: keep a run that is not in the goal at Finish (marked incomplete); without "
                        "it such a run is not written")
    p.add_argument("--name", metavar="NAME", default=None,
                   help="with --live: the recording's name (default: the file's stem)")
    p.add_argument("--seed", metavar="N", type=seed_type, default=None,
                   help="seed of the set (default: 2001, the bundled one); the i-th run gets its own seed from it. "
                        "With --live: seeds the start pose, the sensors' noise and the hand")
    p.add_argument("--strategy", metavar="NAME", nargs="+", default=None,
                   help="demonstrations to run: HEAD+BODY pairs (e.g. guided+push-forward), bundled names "
                        "(D1..D6), or one strategy name for every bundled demonstration that uses it. "
                        "Head strategies: direct-head, guided, delayed; body: direct-body, push-forward, "
                        "creep-over (delayed pairs with direct-body)")
    p.add_argument("--html", metavar="FILE", type=Path, default=None,
                   help="write a self-contained Meshcat replay (one file per demonstration: FILE, or "
                        "FILE_<name>.html when several run)")
    add_meshcat_host_option(p)
    add_json_option(p, "the summary")
    p.set_defaults(run=run)


def build_args(argv):
    """Parse ``demonstrate`` arguments alone (for calling :func:`run` in-process)."""
    import argparse

    sub = argparse.ArgumentParser(prog="pbd-drake").add_subparsers()
    add_parser(sub)
    return sub.choices["demonstrate"].parse_args(argv)


def select(names) -> list:
    """``(index, spec)`` of the demonstrations named on the command line (see ``--strategy``).

    A bundled demonstration keeps its index in the bundled set (and so its seed); others
    are numbered after the bundled six.
    """
    from ..demonstration.session import BUNDLED_SET, DemonstrationSpec
    from ..demonstration.strategies import BODY_STRATEGIES, HEAD_STRATEGIES, phase_plan

    if not names:
        return list(enumerate(BUNDLED_SET))
    out = []
    for name in names:
        bundled = [s for s in BUNDLED_SET if s.name == name or name in s.strategy]
        if "+" in name:
            head, _, body = name.partition("+")
            try:
                phase_plan(head, body)
            except ValueError as exc:
                raise InputError(str(exc), source="--strategy", field=name) from None
            out.append((len(BUNDLED_SET) + len(out), DemonstrationSpec(f"S{len(out) + 1}", head, body)))
        elif bundled:
            out.extend((BUNDLED_SET.index(s), s) for s in bundled if (BUNDLED_SET.index(s), s) not in out)
        else:
            raise InputError(f"unknown demonstration or strategy (head: {', '.join(HEAD_STRATEGIES)}; body: "
                             f"{', '.join(BODY_STRATEGIES)}; or D1..D6, or HEAD+BODY)", source="--strategy",
                             field=name)
    return out


def _table(rows: list[dict]) -> str:
    lines = [f"{'name':<5} {'strategy':<27} {'duration':>9} {'samples':>8} {'events':>7} {'C-length':>9}  goal  "
             "state sequence"]
    for r in rows:
        seq = "-".join(str(s) for s in r["state_sequence"])
        lines.append(f"{r['name']:<5} {'+'.join(r['strategy']):<27} {r['duration_s']:8.1f}s {r['samples']:8d} "
                     f"{r['events']:7d} {r['path_length']:8.3f}m  {'yes' if r['reached_goal'] else 'NO ':<4}  {seq}")
    return "\n".join(lines)


def run(args) -> int:
    if args.live:
        return run_live(args)
    for option, given in (("--incomplete", args.incomplete), ("--name", args.name is not None)):
        if given:
            raise InputError("goes with --live only", source=option)
    args.out = args.out if args.out is not None else Path("out/demonstrations")
    from ..demonstration import session
    from ..demonstration.session import DEFAULT_SEED, demonstration_seed, summary
    from ..inputs import check_output_dir, check_output_file
    from ..jsonfile import written_together
    from ..task import load_task

    check_output_dir(args.out, "--out")
    check_output_file(args.html, "--html")
    check_host(args.meshcat_host)
    task = load_task(args.geometry)
    specs = select(args.strategy)
    seed = DEFAULT_SEED if args.seed is None else args.seed
    rows, html_files, files = [], [], {}  # kept in memory, written together at the end: all or nothing
    # the replay's Meshcat (if any) is dropped when the last demonstration is recorded
    with Replay(args.meshcat_host) if args.html is not None else contextlib.nullcontext() as replay:
        for n, (i, spec) in enumerate(specs):
            print(f"[{n + 1}/{len(specs)}] {spec.name} {'+'.join(spec.strategy)} ...", file=sys.stderr, flush=True)
            if replay is not None:
                _frame_the_task(replay.meshcat)
            recording, info = session.run_demonstration(task, spec, demonstration_seed(seed, i),
                                                        meshcat=None if replay is None else replay.meshcat)
            files[args.out / f"{spec.name}.npz"] = recording.npz_bytes()
            row = summary(task, recording)
            row["wall_time_s"] = info.wall_time_s
            rows.append(row)
            print(f"      {row['duration_s']:.1f} s simulated in {info.wall_time_s:.1f} s, {row['events']} events, "
                  f"{'goal' if row['reached_goal'] else 'INCOMPLETE'}", file=sys.stderr, flush=True)
            if replay is not None:
                target = args.html if len(specs) == 1 else args.html.with_name(
                    f"{args.html.stem}_{spec.name}{args.html.suffix or '.html'}")
                files[target] = replay.static_html().encode("utf-8")
                html_files.append(target)
    written_together(files)
    document = {"seed": seed, "out": str(args.out), "geometry_sha256": task.geometry.sha256,
                "demonstrations": rows, "html": [str(h) for h in html_files]}
    if args.json:
        print_json(document)
    else:
        print(_table(rows))
        print(f"\n{len(rows)} recordings in {args.out}" + (f"; replays: {', '.join(map(str, html_files))}"
                                                         if html_files else ""))
    return 0


def _frame_the_task(meshcat) -> None:
    """A fresh scene, looking down at the supports from in front and above."""
    meshcat.Delete()
    meshcat.SetProperty("/Axes", "visible", False)
    meshcat.SetCameraPose(camera_in_world=[-0.22, 0.0, 0.30], target_in_world=[0.03, 0.0, 0.0])


def run_live(args, person=None, pace: bool = True, max_wall_s: float | None = None) -> int:
    """``demonstrate --live``: a person drives the rig from the browser; Finish writes the recording.

    ``person(session)``, if given, returns the session's ``on_step`` (a scripted person, see
    :mod:`..demonstration.keyscript`); ``pace=False`` runs as fast as the machine can and
    ``max_wall_s`` bounds the session (tests).
    """
    import time

    from ..demonstration.live import LiveSession
    from ..demonstration.session import DEFAULT_SEED, summary
    from ..inputs import check_output_file
    from ..jsonfile import written_together
    from ..task import load_task

    for option, given in (("--strategy", args.strategy is not None), ("--html", args.html is not None)):
        if given:
            raise InputError("does not go with --live", source=option)
    out = args.out if args.out is not None else Path("out/demonstrations") / time.strftime("live-%Y%m%d-%H%M%S.npz")
    if out.suffix != ".npz":
        raise InputError(f"{out} is not a .npz file name (a live demonstration is one recording)", source="--out")
    check_output_file(out, "--out")
    check_host(args.meshcat_host)
    task = load_task(args.geometry)
    seed = DEFAULT_SEED if args.seed is None else args.seed
    with Replay(args.meshcat_host) as page:
        session = LiveSession(task, page.meshcat, seed=seed, name=args.name or out.stem,
                              incomplete_ok=args.incomplete)
        print(f"live demonstration: open {page.meshcat.web_url()} in a browser on this machine; "
              "Start recording (in the free state), demonstrate, Finish. Ctrl-C leaves without saving.",
              file=sys.stderr, flush=True)
        outcome = session.run(pace=pace, on_step=None if person is None else person(session), max_wall_s=max_wall_s)
    print(outcome.rtf_line(), file=sys.stderr)
    kept = outcome.recording
    if kept is not None:
        written_together({out: kept.npz_bytes()})
    why = {"finished": "", "left": "Finish without a recording to keep",
           "interrupted": "interrupted (Ctrl-C)", "closed": "the browser page was closed",
           "timeout": "the session's time ran out"}[outcome.ended]
    document = {"out": str(out) if kept is not None else None, "ended": outcome.ended,
                "reached_goal": outcome.reached_goal, "real_time_factor": outcome.real_time_factor,
                "pacing": outcome.pacing, "simulated_s": outcome.simulated_s, "restarts": outcome.restarts,
                "geometry_sha256": task.geometry.sha256}
    if kept is not None:
        document["demonstration"] = summary(task, kept)
        message = (f"kept {out}: {kept.t[-1]:.1f} s, {len(kept.triple_samples)} events, "
                   f"{'goal' if outcome.reached_goal else 'INCOMPLETE'}")
    else:
        recorded = session.recording()
        message = (f"nothing written ({why}); "
                   + (f"the {recorded.t[-1]:.1f} s recorded were discarded" if recorded is not None
                      else "nothing had been recorded"))
    print(message, file=sys.stderr)
    if args.json:
        print_json(document)
    return 0 if kept is not None else (130 if outcome.ended == "interrupted" else 1)

