"""A long fuzzing campaign of every loader a user can hand a file to; prints what it tried and found.

Each case is a valid file (a skill, a trials file, a ``.npz`` recording, a CSV recording, the
geometry YAML) mutated by the functions of ``fuzz_mutators.py`` (beside this file) with its own
seed, then handed to the loader as the command line would:

=========  ==========================================================================
loader     what is called
=========  ==========================================================================
skill      ``Skill.load(FILE, geometry_sha256=...)`` (what ``execute``/``evaluate`` load)
trials     ``commands.report.read_trials(FILE)`` (what ``report --trials`` reads)
recording  ``load_recording(FILE)`` (what ``learn --demos`` reads)
csv        ``pbd-drake import-csv FILE --out OUT --incomplete`` (in-process ``cli.main``)
geometry   ``pbd-drake task --geometry FILE --json`` (in-process ``cli.main``)
=========  ==========================================================================

Every outcome is one of: **loaded**, **clean error** (an ``InputError``, or exit code 2 with one
``pbd-drake: error:`` line), **traceback** (any other exception), **hang** (longer than
``--timeout`` seconds) or **partial output** (a failed ``import-csv`` that left a file behind,
or a success with a stray temporary). Anything but the first two is a finding: the case's bytes
are kept under ``--findings DIR`` with the mutators and seed that made it. Seeded: the same
``--seed`` tries the same cases. Exit status 1 if anything was found.

    python benchmarks/fuzz_loaders.py [--cases 10000] [--seed 0] [--skill out/skill.json] [--loaders skill,csv]
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import signal
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import fuzz_file_mutators as ffm
import fuzz_mutators as fm

LOADERS = ("skill", "trials", "recording", "csv", "geometry")
OUTCOMES = ("loaded", "clean error", "traceback", "hang", "partial output")


class Hang(Exception):
    """Raised by the alarm when one case takes longer than its time limit."""


def _alarm(signum, frame):
    raise Hang()


def run_cli(argv) -> tuple[int, str]:
    """``pbd_drake.cli.main(argv)`` in this process: its exit code and its standard error."""
    from pbd_drake.cli import main

    err = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        try:
            code = main([str(a) for a in argv])
        except SystemExit as exc:
            code = exc.code
    return int(code or 0), err.getvalue()


def _clean_cli_error(code: int, err: str) -> bool:
    lines = [line for line in err.splitlines() if line.strip()]
    return code == 2 and len(lines) == 1 and lines[0].startswith("pbd-drake: error: ")


def make_seeds(skill_path: Path, work: Path) -> dict[str, tuple[bytes, str, tuple]]:
    """``loader → (valid bytes, file name, mutators)``."""
    from pbd_drake.demonstration.recording import bundled_recordings_dir, load_recording
    from pbd_drake.task.load import default_geometry_path

    skill_doc = json.loads(skill_path.read_text())
    small = fm.small_skill(skill_doc)
    recording = load_recording(bundled_recordings_dir() / "D1.npz")
    return {
        "skill": (json.dumps(small).encode(), "skill.json", tuple(fm.MUTATORS.values())),
        "trials": (json.dumps(fm.trials_document(small)).encode(), "trials.json", tuple(fm.MUTATORS.values())),
        "recording": ((bundled_recordings_dir() / "D1.npz").read_bytes(), "D1.npz", ffm.NPZ_MUTATORS),
        "csv": (ffm.recording_csv(recording), "demo.csv", ffm.CSV_MUTATORS),
        "geometry": (Path(default_geometry_path()).read_bytes(), "task.yaml", ffm.YAML_MUTATORS),
    }


def try_case(loader: str, path: Path, geometry_sha: str) -> str:
    """Hand ``path`` to ``loader``; the outcome's name (see the module docstring)."""
    from pbd_drake.commands.report import read_trials
    from pbd_drake.demonstration.recording import load_recording
    from pbd_drake.errors import InputError
    from pbd_drake.learning.skill import Skill

    folder = path.parent
    if loader in ("csv", "geometry"):
        out = folder / "out.npz"
        argv = (["import-csv", path, "--out", out, "--incomplete"] if loader == "csv"
                else ["task", "--geometry", path, "--json"])
        code, err = run_cli(argv)
        left = sorted(p.name for p in folder.iterdir()) if loader == "csv" else []
        if code == 0:
            return "loaded" if loader != "csv" or left == sorted([path.name, out.name]) else "partial output"
        if not _clean_cli_error(code, err):
            return "traceback"
        return "clean error" if loader != "csv" or left == [path.name] else "partial output"
    try:
        if loader == "skill":
            Skill.load(path, geometry_sha256=geometry_sha)
        elif loader == "trials":
            read_trials(path)
        else:
            load_recording(path)
    except InputError:
        return "clean error"
    return "loaded"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cases", type=int, default=10_000, help="cases in all, shared evenly by the loaders")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--skill", type=Path, default=Path("out/skill.json"),
                        help="a learned skill to mutate (default: out/skill.json; learned here if missing)")
    parser.add_argument("--loaders", default=",".join(LOADERS), help=f"a comma list of {', '.join(LOADERS)}")
    parser.add_argument("--timeout", type=float, default=20.0, help="seconds before a case counts as a hang")
    parser.add_argument("--findings", type=Path, default=Path("out/fuzz_findings"),
                        help="where the cases that found something are kept")
    args = parser.parse_args()
    loaders = [s.strip() for s in args.loaders.split(",") if s.strip()]
    unknown = sorted(set(loaders) - set(LOADERS))
    if unknown:
        parser.error(f"unknown loaders {unknown}")

    from pbd_drake.task import load_task

    geometry_sha = load_task().geometry.sha256
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        skill_path = args.skill
        if not skill_path.exists():
            skill_path = work / "skill.json"
            print(f"{args.skill} is missing: learning a skill first (about a minute) ...", file=sys.stderr)
            code, err = run_cli(["learn", "--no-cross-validation", "--out", skill_path])
            if code != 0:
                print(err, file=sys.stderr)
                return 2
        seeds = make_seeds(skill_path, work)
        counts = {lo: dict.fromkeys(OUTCOMES, 0) for lo in loaders}
        elapsed = dict.fromkeys(loaders, 0.0)
        findings = []
        per = max(1, args.cases // len(loaders))
        signal.signal(signal.SIGALRM, _alarm)
        start = time.perf_counter()
        for li, loader in enumerate(loaders):
            data0, name, mutators = seeds[loader]
            for i in range(per):
                rng = np.random.default_rng([args.seed, li, i])
                data = ffm.mutate_file(data0, rng, mutators)
                case = work / "case"
                case.mkdir()
                path = case / name
                path.write_bytes(data)
                t0 = time.perf_counter()
                signal.setitimer(signal.ITIMER_REAL, args.timeout)
                what = ""
                try:
                    outcome = try_case(loader, path, geometry_sha)
                except Hang:
                    outcome = "hang"
                except Exception as exc:  # noqa: BLE001 - a traceback is what the campaign looks for
                    outcome, what = "traceback", f": {type(exc).__name__}: {str(exc)[:200]}"
                finally:
                    signal.setitimer(signal.ITIMER_REAL, 0)
                elapsed[loader] += time.perf_counter() - t0
                counts[loader][outcome] += 1
                if outcome not in ("loaded", "clean error"):
                    findings.append((loader, i, outcome + what, data))
                for p in sorted(case.rglob("*"), reverse=True):
                    p.unlink() if p.is_file() else p.rmdir()
                case.rmdir()
                if (i + 1) % 250 == 0 or i + 1 == per:
                    print(f"\r{loader}: {i + 1}/{per} cases, {counts[loader]['traceback']} tracebacks, "
                          f"{counts[loader]['hang']} hangs, {counts[loader]['partial output']} partial outputs",
                          end="" if i + 1 < per else "\n", file=sys.stderr, flush=True)
        wall = time.perf_counter() - start

    total = {o: sum(c[o] for c in counts.values()) for o in OUTCOMES}
    print(f"fuzz_loaders: {sum(total.values())} generated files (seed {args.seed}) in {wall:.0f} s")
    print(f"{'loader':10s} " + " ".join(f"{o:>14s}" for o in OUTCOMES) + "   ms/case")
    for lo in loaders:
        n = sum(counts[lo].values())
        print(f"{lo:10s} " + " ".join(f"{counts[lo][o]:14d}" for o in OUTCOMES) + f"   {1e3 * elapsed[lo] / n:7.1f}")
    print(f"{'total':10s} " + " ".join(f"{total[o]:14d}" for o in OUTCOMES))
    if findings:
        args.findings.mkdir(parents=True, exist_ok=True)
        for loader, i, what, data in findings:
            (args.findings / f"{loader}-{args.seed}-{i}.bin").write_bytes(data)
            print(f"  found: {loader} case {i}: {what}")
        print(f"{len(findings)} finding(s) kept in {args.findings}")
        return 1
    print("found nothing: every case loaded or gave the one-line error")
    return 0


if __name__ == "__main__":
    sys.exit(main())
