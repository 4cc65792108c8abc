"""``pbd-drake task``: the labelled task geometry and its goal formation."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np

from . import add_geometry_option, add_json_option, print_json


def add_parser(sub) -> None:
    p = sub.add_parser(
        "task", help="show the task: bodies, labelled vertices and edges, the goal formation and its DOF",
        description="Load and validate the task geometry file; print every body with its lettered vertices "
                    "and numbered edges (a contact is named vertex-edge, e.g. a-11), the candidate contacts by "
                    "thesis type (hev, hve, bev, bve), and the goal formation solved from its contacts.")
    add_geometry_option(p)
    add_json_option(p, "the description")
    p.add_argument("--plot", metavar="FILE", type=Path, default=None,
                   help="write a labelled top view (PNG, SVG or PDF, by the file's extension)")
    p.set_defaults(run=run)


def describe(task) -> dict:
    """The task as a JSON-ready dictionary (lengths in metres, angles in radians)."""
    from ..task.contacts import true_parameters
    from ..task.oracle import FREE_STATE, GOAL_STATE

    g = task.geometry
    frames = {"head": "H", "body": "B", "left_support": "T", "right_support": "T"}
    bodies, vertices, edges = [], [], []
    for name, poly in g.polygons.items():
        bodies.append({"name": name, "frame": frames[name], "vertices": list(poly.vertex_labels),
                       "edges": list(poly.edge_labels)})
        for label, (y, z) in zip(poly.vertex_labels, poly.vertices, strict=True):
            vertices.append({"label": label, "body": name, "frame": frames[name], "y": float(y), "z": float(z)})
        k = len(poly.vertices)
        normals = poly.outward_normals
        for i, label in enumerate(poly.edge_labels):
            a, b = poly.vertices[i], poly.vertices[(i + 1) % k]
            edges.append({"label": label, "body": name, "frame": frames[name],
                          "from": poly.vertex_labels[i], "to": poly.vertex_labels[(i + 1) % k],
                          "length": float(np.linalg.norm(b - a)), "outward_normal": normals[i].tolist()})
    oracle = task.oracle
    goal_contacts = []
    for label in task.goal.contacts:
        pair = oracle.by_label[label]
        goal_contacts.append({"label": label, "type": pair.type,
                              "params": true_parameters(g, pair).as_dict()})
    types = Counter(p.type for p in oracle.pairs)
    return {
        "name": g.name,
        "geometry": {"file": str(g.source), "sha256": g.sha256},
        "frames": {"T": "task: y away from the demonstrator, z toward the left support, x up",
                   "B": "spindle body: z_B along the spindle axis toward the head",
                   "H": "head: B shifted by -delta along z_B"},
        "bodies": bodies,
        "vertices": vertices,
        "edges": edges,
        "spindle": {"uncompressed_length": g.uncompressed_length(), "support_gap": g.support_gap(),
                    "max_compression": g.max_compression, "spring_stiffness": g.spring.stiffness,
                    "spring_preload": g.spring.preload},
        "candidate_contacts": {"total": len(oracle.pairs), "by_type": dict(sorted(types.items()))},
        "goal": {"state": GOAL_STATE, "contacts": goal_contacts, "dof": task.goal.dof,
                 "x": task.x_goal.tolist()},
        "free_state": FREE_STATE,
        "metric": {"characteristic_length": g.characteristic_length},
        "oracle": {"contact_tolerance": g.contact_tolerance},
    }


def _print_text(d: dict) -> None:
    mm = 1e3
    print(f"{d['name']}  ({d['geometry']['file']}, sha256 {d['geometry']['sha256'][:12]})")
    for key, text in d["frames"].items():
        print(f"  frame {key}: {text}")
    print("\nBodies")
    for b in d["bodies"]:
        print(f"  {b['name']:<14} frame {b['frame']}  vertices {' '.join(b['vertices'])}   "
              f"edges {b['edges'][0]}..{b['edges'][-1]}")
    print("\nVertices                     y [mm]    z [mm]")
    for v in d["vertices"]:
        print(f"  {v['label']:<3} {v['body']:<14} {v['frame']}  {v['y'] * mm:9.3f} {v['z'] * mm:9.3f}")
    print("\nEdges                        from to  length [mm]  outward normal (y, z)")
    for e in d["edges"]:
        n = e["outward_normal"]
        print(f"  {e['label']:<3} {e['body']:<14} {e['frame']}  {e['from']:>3} {e['to']:<3} {e['length'] * mm:9.3f}"
              f"      ({n[0]:+.3f}, {n[1]:+.3f})")
    s = d["spindle"]
    print(f"\nSpindle: {s['uncompressed_length'] * mm:.1f} mm uncompressed, supports {s['support_gap'] * mm:.1f} mm "
          f"apart (insertion needs compression); head travel 0..{s['max_compression'] * mm:.1f} mm; spring "
          f"{s['spring_stiffness']:g} N/m, preload {s['spring_preload']:g} N")
    c = d["candidate_contacts"]
    print(f"Candidate contacts: {c['total']} ("
          + ", ".join(f"{t} {n}" for t, n in c["by_type"].items()) + ")")
    g = d["goal"]
    y, z, th, dl = g["x"]
    print(f"\nGoal formation (state {g['state']}), DOF {g['dof']}:")
    print(f"  x_goal = [y {y * mm:.2f} mm, z {z * mm:.2f} mm, θ {np.degrees(th):.3f}°, δ {dl * mm:.2f} mm]")
    print("  contact  type      b [mm]    c [mm]    d [mm]      e        f")
    for gc in g["contacts"]:
        p = gc["params"]
        print(f"  {gc['label']:<8} {gc['type']:<5} {p['b'] * mm:9.3f} {p['c'] * mm:9.3f} {p['d'] * mm:9.3f}"
              f"  {p['e']:+.4f}  {p['f']:+.4f}")
    print(f"Free state: {d['free_state']}")


def run(args) -> int:
    from ..inputs import check_output_file
    from ..task import load_task

    check_output_file(args.plot, "--plot")
    task = load_task(args.geometry)
    d = describe(task)
    if args.plot is not None:
        from ..task.plot import plot_task

        d["plot"] = str(plot_task(task, args.plot))
    if args.json:
        print_json(d)
    else:
        _print_text(d)
        if args.plot is not None:
            print(f"\nwrote {d['plot']}")
    return 0
