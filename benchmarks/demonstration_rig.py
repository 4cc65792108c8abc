"""Benchmark of the demonstration rig: how often the simulated person reaches the goal, and how fast.

Runs the bundled set's six demonstrations for each seed given (in parallel over the cores)
and prints, per demonstration and overall: reached the goal or not, simulated time, wall
time and the real-time factor (simulated / wall seconds, measured in this run).

    python benchmarks/demonstration_rig.py --seeds 1 2 3 [--workers 2]
"""

from __future__ import annotations

import argparse
import os
from multiprocessing import Pool


def _one(args):
    seed, index = args
    from pbd_drake.demonstration.session import BUNDLED_SET, demonstration_seed, run_demonstration
    from pbd_drake.task import load_task

    rec, info = run_demonstration(load_task(), BUNDLED_SET[index], demonstration_seed(seed, index))
    return seed, BUNDLED_SET[index].name, not rec.metadata.incomplete, float(rec.t[-1]), info.wall_time_s


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    args = parser.parse_args()
    jobs = [(s, i) for s in args.seeds for i in range(6)]
    rows = []
    with Pool(args.workers) as pool:
        for seed, name, goal, sim, wall in pool.imap(_one, jobs):
            rows.append((goal, sim, wall))
            print(f"seed {seed:>6} {name}: {'goal' if goal else 'INCOMPLETE':<10} {sim:6.1f} s simulated "
                  f"in {wall:5.1f} s wall (real-time factor {sim / wall:4.1f})", flush=True)
    goals = sum(r[0] for r in rows)
    sim, wall = sum(r[1] for r in rows), sum(r[2] for r in rows)
    print(f"\n{goals}/{len(rows)} demonstrations reached the goal; mean real-time factor {sim / wall:.1f} "
          f"({sim:.0f} s simulated in {wall:.0f} s of wall time over {args.workers} workers)")
    return 0 if goals == len(rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
