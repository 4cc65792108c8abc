"""Chapter 5 report: the presets' event paths (thesis Fig. 5.1) and the process monitor's figures.

The process monitor's leave-one-out figures use only the recordings' PM labels. One
reference figure uses ground truth: the true geometry's contact oracle applied to the same
averaged *measured* poses, i.e. the best a pose-only monitor with perfect C-surfaces could do
with this sensor noise.
"""

from __future__ import annotations

import numpy as np

from ..learning.process_monitor import causal_average
from ..learning.strategy import AREAS, loop_erased, path_commands, selectable_paths


def strategy_report(learning) -> dict:
    """JSON-ready ``automaton``, ``presets`` and ``process_monitor`` of a :class:`.pipeline.Learning`."""
    skill = learning.skill
    A = skill.automaton
    def missing(states):
        return [list(k) for k in path_commands(states) if k not in skill.commands.commands]

    presets = {name: {"weights": p.weights.as_dict(), "path": p.path.states, "events": len(p.path.events),
                      "costs": p.path.costs, "total": p.path.total, "commands_missing": missing(p.path.states)}
               for name, p in skill.presets.items()}
    avoided = None
    if skill.avoided is not None:
        a = skill.avoided
        avoided = {"demonstration": a.demonstration, "path": a.path.states, "events": len(a.path.events),
                   "costs": a.path.costs, "total_even": a.path.total, "commands_missing": missing(a.path.states)}
    demonstrated = []
    for demo in learning.spans:
        route = loop_erased([sp.state for sp in demo])
        if route[0] == A.start and route[-1] == A.goal:
            demonstrated.append({"demonstration": demo[0].demo, "path": route, "events": len(route) - 1,
                                 "costs": A.path_costs(route)})
    doc = {
        "demonstrated_routes": demonstrated,
        "automaton": {"states": len(A.states), "events": len(A.arcs), "areas": list(A.areas),
                      "start": A.start, "goal": A.goal, "scale": A.scale,
                      "dofs": {str(k): v for k, v in A.dofs.items()},
                      "arcs": [{"source": a.source, "target": a.target, "count": a.count, "costs": a.costs}
                               for a in A.arcs.values()],
                      "blocked": A.to_dict()["blocked"]},
        "presets": presets,
        "avoided": avoided,
        "distinct_paths": len({tuple(p["path"]) for p in presets.values()}),
        "selectable_paths": selectable_document(A),
    }
    if learning.monitor_score is not None:
        doc["process_monitor"] = learning.monitor_score.to_dict()
        baselines = getattr(learning, "baselines", {}) or {}
        doc["process_monitor"]["baselines"] = {name: score.to_dict() for name, score in baselines.items()}
    return doc


def monitor_reference(recordings, task, window: int) -> float:
    """Fraction of samples the true-geometry oracle labels right from the averaged measured pose."""
    from ..task.oracle import ContactOracle, debounced

    oracle = ContactOracle(task.geometry)
    correct = total = 0
    for r in recordings:
        if r.truth_contacts is None:
            continue
        sets = [oracle.active_contacts(x) for x in causal_average(r.pose, window)]
        states = np.array([oracle.state_id(s) for s in debounced(sets, int(r.metadata.pm_debounce or 1))])
        truth = r.sample_states()
        correct += int(np.sum(states == truth))
        total += len(truth)
    return correct / total if total else float("nan")


def selectable_document(automaton) -> dict:
    """JSON-ready :func:`.strategy.selectable_paths`: the paths any weights can select."""
    sel = selectable_paths(automaton)
    return {"simple_paths": sel.simple_paths, "complete": sel.complete,
            "paths": [{"path": p.states, "costs": p.costs, "weights": p.weights.as_dict(),
                       "margin": p.margin if np.isfinite(p.margin) else None}
                      for p in sel.paths]}


def format_strategy_report(doc: dict) -> str:
    out = [f"Fig. 5.1 analog: event paths selected on A_D ({doc['automaton']['states']} states, "
           f"{doc['automaton']['events']} demonstrated events; areas {', '.join(doc['automaton']['areas'])})",
           "  preset          events  " + "  ".join(f"{a:>14}" for a in AREAS) + "   path"]
    for name, p in doc["presets"].items():
        costs = "  ".join(f"{p['costs'][a]:14.1f}" if a in p["costs"] else f"{'-':>14}" for a in AREAS)
        out.append(f"  {name:<15} {p['events']:>6}  {costs}   {'-'.join(map(str, p['path']))}")
        if p["commands_missing"]:
            out.append(f"  {'':<15} no command for (state, from, to) {p['commands_missing']}")
    out.append(f"  {doc['distinct_paths']} distinct paths (time and reliability costs use lengths in mm)")
    blocked = doc["automaton"].get("blocked")
    if blocked:
        out.append(f"  chosen around {len(blocked)} passes with no command (state, from, to): {blocked}")
    sel = doc.get("selectable_paths")
    if sel:
        if sel["complete"]:
            out.append(f"  {len(sel['paths'])} of the {sel['simple_paths']} simple paths from the start to the goal "
                       "are the least-cost path for some weights; no choice of weights selects any other:")
        else:
            out.append(f"  {len(sel['paths'])} of the first {sel['simple_paths']} simple paths from the start to the "
                       "goal (the enumeration stopped there) are the least-cost path among those for some weights:")
        for p in sel["paths"]:
            w = ",".join(f"{p['weights'][a]:.3g}" for a in AREAS)
            out.append(f"    {'-'.join(map(str, p['path']))}   e.g. --weights {w}")
    a = doc.get("avoided")
    if a:
        costs = "  ".join(f"{a['costs'][k]:14.1f}" if k in a["costs"] else f"{'-':>14}" for k in AREAS)
        out.append(f"  {'avoided':<15} {a['events']:>6}  {costs}   {'-'.join(map(str, a['path']))}")
        out.append(f"  {'':<15} the control: {a['demonstration']}'s route, the costliest demonstrated route no "
                   f"preset selected")
        if a["commands_missing"]:
            out.append(f"  {'':<15} no command for (state, from, to) {a['commands_missing']}")
    if doc.get("demonstrated_routes"):
        out.append("  each demonstration's own route, loops cut out, for comparison:")
        for r in doc["demonstrated_routes"]:
            costs = "  ".join(f"{r['costs'][a]:14.1f}" if a in r["costs"] else f"{'-':>14}" for a in AREAS)
            out.append(f"  {r['demonstration']:<15} {r['events']:>6}  {costs}   {'-'.join(map(str, r['path']))}")
    pm = doc.get("process_monitor")
    if pm:
        delay = pm["max_event_delay_s"]
        out += ["", "Process monitor, trained on the demonstrations (leave one demonstration out)",
                f"  samples right: {pm['sample_accuracy']:.3f} (" + ", ".join(
                    f"{k} {v:.3f}" for k, v in pm["per_demo"].items()) + ")",
                f"  events recognised: {pm['recognised']}/{pm['events']} ({pm['event_recall']:.2f}); "
                f"{pm['events_within_50ms']} within 50 ms; median delay "
                f"{1e3 * (pm['median_event_delay_s'] or 0):.0f} ms, longest "
                + (f"{1e3 * delay:.0f} ms" if delay is not None else "-")]
        for name, b in pm.get("baselines", {}).items():
            title = {"mlp": "the thesis's MLP (pose and the wrench's spectrum in, one output per state)"}.get(name,
                                                                                                              name)
            out.append(f"  baseline, {title}: samples right {b['sample_accuracy']:.3f}; events recognised "
                       f"{b['recognised']}/{b['events']} ({b['event_recall']:.2f}), {b['events_within_50ms']} "
                       "within 50 ms")
        if "oracle_reference_accuracy" in pm:
            out.append(f"  reference (ground truth): the true geometry on the same averaged measured poses "
                       f"labels {pm['oracle_reference_accuracy']:.3f} of samples right")
        conf = [(n, a, b) for a, b, n in pm["confusion"] if a != b]
        if conf:
            out.append("  most confused (true -> reported: samples): " + ", ".join(
                f"{a}->{b}: {n}" for n, a, b in sorted(conf, reverse=True)[:6]))
    return "\n".join(out)
