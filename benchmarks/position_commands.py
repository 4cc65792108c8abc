"""Benchmark of Chapter 4's position-command stage on the bundled demonstrations.

Learns the C-space (Chapter 3), then for the most visited states builds each roadmap and plans
every demonstrated (incoming, outgoing) pair, once with ``--points`` points per likely free
region and once with twice as many. Prints the wall time of each run, the roadmaps' sizes,
and how the time grows when the sampled points double (a ratio measured in this run).

    python benchmarks/position_commands.py [--states 10] [--points 300] [--seed 0]
"""

from __future__ import annotations

import argparse
import time


def run(model, spans, states, points: int, seed: int):
    import numpy as np

    from pbd_drake.learning import position_commands as pc

    by = pc.spans_by_state(spans)
    params = pc.PositionParameters(points_per_region=points)
    rng = np.random.default_rng(seed)
    start = time.perf_counter()
    nodes = edges = found = failed = 0
    for s in states:
        roadmap = pc.build_roadmap(model, s, by, params, rng)
        nodes += roadmap.graph.number_of_nodes()
        edges += roadmap.graph.number_of_edges()
        demonstrated = {(sp.previous, sp.next) for sp in by[s] if sp.next is not None and len(sp.X)}
        for a, b in demonstrated:
            try:
                pc.plan_position_command(roadmap, a, b, params)
                found += 1
            except pc.CommandError:
                failed += 1
    return time.perf_counter() - start, nodes, edges, found, failed


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--states", type=int, default=10, help="how many of the most visited states (0: all)")
    parser.add_argument("--points", type=int, default=300, help="points per likely free region (first run)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    from pbd_drake.demonstration.recording import load_recordings
    from pbd_drake.learning.partial_cspace import learn_cspace
    from pbd_drake.learning.paths import demonstration_spans
    from pbd_drake.learning.position_commands import demonstrated_pairs, spans_by_state

    recordings = load_recordings()
    learning = learn_cspace(recordings)
    spans = demonstration_spans(recordings, learning.thesis.numbered.states)
    by = spans_by_state(spans)
    states = sorted((s for s in demonstrated_pairs(spans) if s in learning.model.states),
                    key=lambda s: (-len(by[s]), s))
    if args.states:
        states = states[:args.states]
    print(f"{len(states)} states: {', '.join(map(str, states))}")
    rows = []
    for points in (args.points, 2 * args.points):
        wall, nodes, edges, found, failed = run(learning.model, spans, states, points, args.seed)
        rows.append(wall)
        print(f"{points:5d} points per region: {wall:6.1f} s wall, roadmaps {nodes} nodes / {edges} arcs, "
              f"{found} demonstrated commands found, {failed} not", flush=True)
    print(f"doubling the sampled points multiplies the wall time by {rows[1] / rows[0]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
