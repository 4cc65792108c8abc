"""Benchmark of Chapter 4's command stage on the bundled demonstrations.

Learns the C-space (Chapter 3), then synthesises the whole command set (every state: its
roadmap, a P(t) and F(t) for every pairing of its demonstrated events), once with
``--points`` points per likely free region and once with twice as many. Prints the wall time
of each run, the roadmaps' sizes and how the time grows when the sampled points double (a
ratio measured in this run). The planner's parameters are the learning pipeline's default
(``KEEP_CLEAR``), or the thesis's least length alone with ``--least-length``.

    python benchmarks/command_stage.py [--points 300] [--seed 0] [--pairs all|demonstrated] [--least-length]
"""

from __future__ import annotations

import argparse
import time


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--points", type=int, default=300, help="points per likely free region (first run)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--pairs", choices=("all", "demonstrated"), default="all")
    parser.add_argument("--least-length", action="store_true", help="the thesis's least length alone")
    args = parser.parse_args()

    from pbd_drake.demonstration.recording import load_recordings
    from pbd_drake.learning.command_set import synthesise
    from pbd_drake.learning.partial_cspace import learn_cspace
    from pbd_drake.learning.paths import demonstration_spans
    from pbd_drake.learning.position_commands import KEEP_CLEAR, PositionParameters

    recordings = load_recordings()
    learning = learn_cspace(recordings)
    spans = demonstration_spans(recordings, learning.thesis.numbered.states)
    walls = []
    for points in (args.points, 2 * args.points):
        start = time.perf_counter()
        cs = synthesise(learning.model, spans, pairs=args.pairs, seed=args.seed, keep_roadmaps=True,
                        position=PositionParameters(points_per_region=points,
                                                    **({} if args.least_length else KEEP_CLEAR)))
        wall = time.perf_counter() - start
        walls.append(wall)
        nodes = sum(r.graph.number_of_nodes() for r in cs.roadmaps.values())
        arcs = sum(r.graph.number_of_edges() for r in cs.roadmaps.values())
        print(f"{points:5d} points per region: {wall:6.1f} s wall for {len(cs.roadmaps)} states, roadmaps {nodes} "
              f"nodes / {arcs} arcs, {len(cs.commands)} commands, {len(cs.failures)} pairs not connected", flush=True)
    print(f"doubling the sampled points multiplies the wall time by {walls[1] / walls[0]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
