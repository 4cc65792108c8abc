"""Benchmark of Chapter 3's robustness: identification and regression on other demonstration sets.

For each seed, records the bundled set's six strategies afresh (in parallel over the cores),
learns the partial C-space from those recordings, and prints what the report scores:
whether every label is sound (thesis-only and refined), how many true constraints are
identified consistently, how many fits have their RMSE within twice the pose noise's effect,
and the learning's wall time. A label standing for two true constraints on any seed is a
failure (exit status 1).

    python benchmarks/cspace_robustness.py --seeds 1 2 3 [--workers 2] [--save DIR]
"""

from __future__ import annotations

import argparse
import os
import time
from multiprocessing import Pool
from pathlib import Path


def _record(args):
    seed, index = args
    from pbd_drake.demonstration.session import BUNDLED_SET, demonstration_seed, run_demonstration
    from pbd_drake.task import load_task

    rec, _ = run_demonstration(load_task(), BUNDLED_SET[index], demonstration_seed(seed, index))
    return seed, index, rec


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--save", metavar="DIR", type=Path, default=None,
                        help="also write each seed's recordings to DIR/seed-N/ (to study a failure)")
    args = parser.parse_args()

    from pbd_drake.evaluation.cspace_tables import cspace_report
    from pbd_drake.learning.partial_cspace import learn_cspace
    from pbd_drake.task import load_task

    task = load_task()
    sets: dict[int, dict[int, object]] = {s: {} for s in args.seeds}
    with Pool(args.workers) as pool:
        for seed, index, rec in pool.imap_unordered(_record, [(s, i) for s in args.seeds for i in range(6)]):
            sets[seed][index] = rec
            if args.save is not None:
                rec.save(args.save / f"seed-{seed}" / f"{rec.metadata.name}.npz")
            print(f"seed {seed}: recorded {rec.metadata.name}"
                  f"{'' if not rec.metadata.incomplete else ' (INCOMPLETE)'}", flush=True)
    unsound = 0
    print(f"\n{'seed':>6} {'sound':>11} {'true':>5} {'thesis':>7} {'refined':>8} {'labels':>7} {'rmse ok':>8} "
          f"{'learn s':>8}")
    for seed in args.seeds:
        recs = [sets[seed][i] for i in range(6)]
        start = time.perf_counter()
        learning = learn_cspace(recs)
        wall = time.perf_counter() - start
        r = cspace_report(learning, recs, task)
        i, g = r["identification"], r["regression"]
        sound = f"{'yes' if i['sound_thesis'] else 'NO'}/{'yes' if i['sound_refined'] else 'NO'}"
        unsound += not i["sound"]
        print(f"{seed:>6} {sound:>11} {i['true_constraints']:>5} {i['consistent_thesis']:>7} "
              f"{i['consistent_refined']:>8} {i['labels_refined']:>7} "
              f"{g['rmse_within_twice_noise']:>4}/{g['constraints']:<3} {wall:8.2f}")
    print("\nsound: thesis-only/refined; thesis, refined: true constraints with exactly one label")
    return 1 if unsound else 0


if __name__ == "__main__":
    raise SystemExit(main())
