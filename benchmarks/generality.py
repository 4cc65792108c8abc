"""Benchmark: does learning hold on demonstration sets other than the bundled one?

For each set (a demonstrator seed on a geometry file) it does what a new user would, through
the command line: ``pbd-drake demonstrate --seed N``, ``learn`` (with the process monitor's
leave-one-demonstration-out score), ``evaluate --perturbation none`` over every distinct path
the presets select; then it prints one table row per set:

- learn ok (or the one-line error it gave);
- the presets' commands: planned / needed, and of those planned, obstacle-free by ground
  truth (``pbd-drake learn --json``'s ``commands[].obstacle_free``: on the state's true
  C-surface, where force control presses it, no penetration and no sample in a state other
  than the command's own) and, stricter, with the points as they are (``strict_free``);
- the monitor's held-out accuracy (and the true-geometry oracle's, for reference);
- the successes of each distinct path, and the stop reasons of the failed runs.

Sets: the bundled demonstrations D1-D6 as a reference (``--no-bundled`` leaves them out), the
bundled geometry with demonstrator seeds 1-5 (``--seeds``) and the changed geometry files in
``benchmarks/geometries/`` (``--geometries``) with seed 2001, the bundled set's seed.
Everything goes under ``--work`` (kept: a second run with ``--reuse`` skips what is there).
``--json FILE`` also writes the table as JSON (``format = "pbd_drake.generality"``).

    python benchmarks/generality.py [--seeds 1,2,3,4,5] [--geometries wide,rebates] [--trials 5]
                                    [--work DIR] [--reuse] [--jobs J] [--json FILE]

About 8 minutes per set on a 2-core machine with 5 trials per path.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
GEOMETRIES = HERE / "geometries"
BUNDLED_SEED = 2001
FORMAT = "pbd_drake.generality"
SCHEMA_VERSION = 1


def _cli(*args: str, log: Path) -> tuple[bool, str]:
    """Run ``pbd-drake ARGS``; ``(ok, stdout)``; stderr goes to ``log``, its last line is the error."""
    with open(log, "w") as err:
        done = subprocess.run([sys.executable, "-m", "pbd_drake.cli", *args], stdout=subprocess.PIPE, stderr=err,
                              text=True)
    if done.returncode != 0:
        lines = [ln for ln in log.read_text().splitlines() if ln.strip()]
        return False, lines[-1] if lines else f"exit code {done.returncode}"
    return True, done.stdout


def path_commands(path: list[int]) -> list[tuple]:
    """``(state, incoming, outgoing)`` of every state on ``path`` but the goal."""
    return [(s, path[i - 1] if i else None, path[i + 1]) for i, s in enumerate(path[:-1])]


def run_set(name: str, geometry: Path | None, seed: int | None, work: Path, trials: int, jobs: int,
            reuse: bool) -> dict:
    """Demonstrate, learn and evaluate one set; its row."""
    work.mkdir(parents=True, exist_ok=True)
    geo = ["--geometry", str(geometry)] if geometry else []
    row: dict = {"set": name, "seed": seed, "geometry": geometry.name if geometry else "bundled"}
    demos, skill, learned, evaluated = work / "demos", work / "skill.json", work / "learn.json", work / "evaluate.json"
    t0 = time.perf_counter()
    if seed is None:  # the bundled demonstrations, as they ship
        demos = Path(__file__).resolve().parents[1] / "pbd_drake" / "data" / "demonstrations"
        row["seed"] = BUNDLED_SEED
    elif not (reuse and demos.is_dir()):
        ok, out = _cli("demonstrate", *geo, "--seed", str(seed), "--out", str(demos), "--json",
                       log=work / "demonstrate.err")
        if not ok:
            return {**row, "learn_ok": False, "error": f"demonstrate: {out}"}
        goals = json.loads(out)
        row["demonstrations_at_goal"] = sum(bool(d["reached_goal"]) for d in goals["demonstrations"])
    if not (reuse and learned.is_file() and skill.is_file()):
        ok, out = _cli("learn", *geo, "--demos", str(demos), "--out", str(skill), "--json", log=work / "learn.err")
        if not ok:
            return {**row, "learn_ok": False, "error": f"learn: {out}"}
        learned.write_text(out)
    doc = json.loads(learned.read_text())
    row["learn_ok"] = True
    scored = {(c["state"], c["incoming"], c["outgoing"]): c for c in doc.get("commands", [])}
    paths = {tuple(p["path"]) for p in doc["presets"].values()}
    needed = sorted({k for p in paths for k in path_commands(list(p))},   # point states' commands too
                    key=lambda k: tuple(-1 if v is None else v for v in k))
    planned = [k for k in needed if k in scored]
    free = [k for k in planned if scored[k]["obstacle_free"]]
    strict = [k for k in planned if scored[k].get("strict_free")]
    row["commands"] = {"needed": len(needed), "planned": len(planned), "obstacle_free": len(free),
                       "strict_free": len(strict),
                       "missing": [list(k) for k in needed if k not in scored],
                       "not_obstacle_free": [list(k) for k in planned if k not in free]}
    pm = doc.get("process_monitor", {})
    row["monitor_accuracy"] = pm.get("sample_accuracy")
    row["monitor_oracle_reference"] = pm.get("oracle_reference_accuracy")
    if not (reuse and evaluated.is_file()):
        ok, out = _cli("evaluate", *geo, "--skill", str(skill), "--trials", str(trials), "--perturbation", "none",
                       "--presets", ",".join(doc["presets"]), "--jobs", str(jobs), "--json",
                       log=work / "evaluate.err")
        if not ok:
            return {**row, "error": f"evaluate: {out}"}
        evaluated.write_text(out)
    ev = json.loads(evaluated.read_text())
    by_path: dict[tuple, dict] = {}
    for preset, r in ev["presets"].items():
        p = by_path.setdefault(tuple(r["path"]), {"path": list(r["path"]), "presets": [], "trials": r["trials"],
                                                  "successes": r["successes"], "failures": r["failures"]})
        p["presets"].append(preset)
    row["paths"] = list(by_path.values())
    row["wall_time_s"] = time.perf_counter() - t0
    return row


def format_row(row: dict) -> list[str]:
    head = f"{row['set']:<10} {row['geometry']:<13}"
    if not row.get("learn_ok"):
        return [f"{head} learn FAILED: {row.get('error', '')}"]
    c = row["commands"]
    acc = row.get("monitor_accuracy")
    ref = row.get("monitor_oracle_reference")
    commands = (f"{head} learn ok; commands planned {c['planned']}/{c['needed']}, obstacle-free "
                f"{c['obstacle_free']}/{c['planned']} (strictly {c.get('strict_free', '?')})")
    out = [commands + (f"; monitor held-out {acc:.3f}" + (f" (oracle {ref:.3f})" if ref is not None else "")
                       if acc is not None else "")]
    if row.get("error"):
        out.append(f"    {row['error']}")
    for p in row.get("paths", []):
        fails = "; ".join(f"{n}× {why}" for why, n in p["failures"].items())
        out.append(f"    {'/'.join(p['presets']):<28} {p['successes']}/{p['trials']}"
                   + (f"   failed: {fails}" if fails else "") + f"   {p['path']}")
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", default="1,2,3,4,5", help="demonstrator seeds on the bundled geometry")
    parser.add_argument("--geometries", default="wide,rebates",
                        help="changed geometry files (names in benchmarks/geometries/, or paths), demonstrated "
                             f"with seed {BUNDLED_SEED}; '' for none")
    parser.add_argument("--no-bundled", action="store_true",
                        help="leave out the reference row: the bundled demonstrations D1-D6 (seed 2001)")
    parser.add_argument("--trials", type=int, default=5, help="unperturbed trials of every distinct preset path")
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--work", type=Path, default=None,
                        help="folder for every set's files (default: a temporary one)")
    parser.add_argument("--reuse", action="store_true",
                        help="keep demonstrations, skills and results already in --work")
    parser.add_argument("--json", type=Path, default=None, help="also write the table as JSON here")
    args = parser.parse_args()

    sets: list[tuple[str, Path | None, int | None]] = [] if args.no_bundled else [("bundled", None, None)]
    sets += [(f"seed {s}", None, int(s)) for s in args.seeds.split(",") if s]
    for g in (x for x in args.geometries.split(",") if x):
        path = Path(g) if Path(g).suffix else GEOMETRIES / f"{g}.yaml"
        if not path.is_file():
            parser.error(f"--geometries: {path}: no such file")
        sets.append((path.stem, path.resolve(), BUNDLED_SEED))
    work = args.work or Path(tempfile.mkdtemp(prefix="generality-"))
    rows = []
    for i, (name, geometry, seed) in enumerate(sets):
        print(f"[{i + 1}/{len(sets)}] {name} ...", file=sys.stderr, flush=True)
        row = run_set(name, geometry, seed, work / name.replace(" ", ""), args.trials, args.jobs, args.reuse)
        rows.append(row)
        for line in format_row(row):
            print(line, flush=True)

    ok = [r for r in rows if r.get("learn_ok") and r["set"] != "bundled"]
    needed = sum(r["commands"]["needed"] for r in ok)
    planned = sum(r["commands"]["planned"] for r in ok)
    free = sum(r["commands"]["obstacle_free"] for r in ok)
    strict = sum(r["commands"].get("strict_free", 0) for r in ok)
    paths = [p for r in ok for p in r.get("paths", [])]
    good = [p for p in paths if p["successes"] >= 0.9 * p["trials"]]
    others = [r for r in rows if r["set"] != "bundled"]
    print(f"\nother than the bundled set: learn ok on {len(ok)}/{len(others)} sets; presets' commands planned "
          f"{planned}/{needed}, obstacle-free {free}/{planned} ({100 * free / max(planned, 1):.0f} %; strictly "
          f"{strict}); distinct paths reaching the goal in ≥ 90 % of trials: {len(good)}/{len(paths)}; work files "
          f"in {work}")
    if args.json:
        args.json.write_text(json.dumps({"format": FORMAT, "schema_version": SCHEMA_VERSION, "trials": args.trials,
                                         "sets": rows}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
