"""Benchmark of `pbd-drake learn` (Chapters 3-5) on the bundled demonstrations: time per stage.

Runs the whole learning pipeline as the CLI does (C-space, strategy, the presets' commands,
the process monitor with its leave-one-demonstration-out figures, the skill file written to
a temporary folder) and prints the wall time of each stage, the total, and the share of the
2-minute budget it uses, and whether it is within the 30 s target. One run; figures measured in it.

    python benchmarks/learn_stages.py [--seed 0] [--pairs presets|demonstrated|all] [--serial]

On a machine with two cores the process monitor's stage runs in a second process beside the
command planning (its time overlaps the commands'); ``--serial`` also runs it after them, in
the same run, and prints both totals and their ratio.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

BUDGET_S = 120.0
#: The performance target for the whole of learn on the bundled set [s].
TARGET_S = 30.0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--pairs", choices=("presets", "demonstrated", "all"), default="presets")
    parser.add_argument("--serial", action="store_true", help="also time the stages one after another")
    args = parser.parse_args()

    from pbd_drake.demonstration.recording import load_recordings
    from pbd_drake.learning.pipeline import learn_skill
    from pbd_drake.task import load_task

    start = time.perf_counter()
    recordings = load_recordings()
    task = load_task()
    loading = time.perf_counter() - start
    learning = learn_skill(recordings, characteristic_length=task.geometry.characteristic_length,
                           pairs=args.pairs, seed=args.seed)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        path = learning.skill.save(Path(tmp) / "skill.json")
        size = path.stat().st_size
    writing = time.perf_counter() - t0
    total = time.perf_counter() - start
    print(f"learn on {len(recordings)} bundled demonstrations (pairs {args.pairs}, seed {args.seed})")
    print(f"  {'loading':<16} {loading:7.2f} s")
    for stage, seconds in learning.timings_s.items():
        print(f"  {stage:<16} {seconds:7.2f} s")
    print(f"  {'writing':<16} {writing:7.2f} s   ({size / 1e3:.0f} kB skill file)")
    print(f"  {'total':<16} {total:7.2f} s   ({100 * total / BUDGET_S:.0f} % of the {BUDGET_S:.0f} s budget, "
          f"{'within' if total <= TARGET_S else 'over'} the {TARGET_S:.0f} s target; "
          "the CLI adds the ground-truth report)")
    if args.serial:
        t0 = time.perf_counter()
        serial = learn_skill(recordings, characteristic_length=task.geometry.characteristic_length,
                             pairs=args.pairs, seed=args.seed, parallel=False)
        serial_total = time.perf_counter() - t0 + loading
        same = serial.skill == learning.skill
        print(f"  one stage after another: {serial_total:7.2f} s ({serial_total / total:.2f}x the parallel run's "
              f"time); the skills are {'identical' if same else 'DIFFERENT'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
