"""Chapter 4 scored against ground truth: the analog of Table 4.1, and the force criteria.

Per command: its state and events, demonstrated or not, derived length over demonstrated
length, and whether it is obstacle-free by ground truth (:mod:`.command_check`); for its
force, the largest tangential fraction and the largest step between neighbouring points.
For the smoothing, the power above 10 Hz of each demonstrated segment's projected force
magnitude before and after smoothing.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import welch

from ..learning.command_set import CommandSet, sort_key
from ..learning.cspace import CSpaceModel
from ..learning.force_commands import clean_segment_force, tangential_fraction
from ..task import metric
from .command_check import check_command

#: A demonstrated path at least this many times longer than the straight line between its ends
#: holds a loop, a retreat or a detour.
DETOUR_FACTOR = 1.5
#: Frequency above which smoothing must cut the force's power [Hz], and the segment length
#: (samples) from which that is measured.
HIGH_FREQUENCY_HZ = 10.0
MIN_SPECTRUM_SAMPLES = 128


def _event(a) -> str:
    return "start" if a is None else str(a)


def smoothing_ratios(model: CSpaceModel, command_set: CommandSet, rate_hz: float) -> list[float]:
    """Per long demonstrated segment used by a command: power above 10 Hz of the projected
    force magnitude over that of the smoothed one."""
    rho = model.characteristic_length
    out = []
    seen = set()
    for c in command_set.commands.values():
        roadmap = command_set.roadmaps.get(c.position.state)
        if roadmap is None or not model.states[c.position.state]:
            continue
        for g in sorted({int(g) for g in c.position.origin[:, 0] if g >= 0}):
            seg = roadmap.interior[g]
            key = (c.position.state, seg.span.demo, seg.span.index)
            if key in seen or len(seg.X) < MIN_SPECTRUM_SAMPLES:
                continue
            seen.add(key)
            projected, smoothed = clean_segment_force(model, c.position.state, seg.X, seg.span.W,
                                                      command_set.force_parameters)
            m0 = np.linalg.norm(projected / metric.weights(rho)[:3], axis=1)
            m1 = np.linalg.norm(smoothed / metric.weights(rho)[:3], axis=1)
            f, p0 = welch(m0, fs=rate_hz, nperseg=64)
            _, p1 = welch(m1, fs=rate_hz, nperseg=64)
            hi = f > HIGH_FREQUENCY_HZ
            if p0[hi].sum() > 0:
                out.append(float(p0[hi].sum() / max(p1[hi].sum(), 1e-300)))
    return out


def commands_report(command_set: CommandSet, model: CSpaceModel, task, rate_hz: float = 120.0) -> dict:
    """JSON-ready: the ``commands`` rows, the failures, and a summary."""
    rows = []
    for n, (_, c) in enumerate(sorted(command_set.commands.items(), key=lambda kv: sort_key(kv[0])), start=1):
        p, f = c.position, c.force
        check = check_command(task, p.X, p.state, p.incoming, p.outgoing)
        w = metric.weights(model.characteristic_length)
        mags = np.linalg.norm(f.F / w[:3], axis=1)
        chord = float(np.linalg.norm((p.X[-1] - p.X[0]) * w))
        detour = bool(p.demonstrated and p.demonstrated_length is not None
                      and p.demonstrated_length >= DETOUR_FACTOR * max(chord, 1e-9))
        steps = np.linalg.norm(np.diff(f.F / w[:3], axis=0), axis=1)
        rows.append({
            "number": n, "state": p.state, "incoming": p.incoming, "outgoing": p.outgoing,
            "demonstrated": p.demonstrated, "length": p.length, "demonstrated_length": p.demonstrated_length,
            "length_ratio": p.length_ratio, "obstacle_free": check.obstacle_free,
            "strict_free": check.strict_free, "off_surface": check.off_surface,
            "demonstrated_detour": detour,
            "penetration": check.penetration, "wrong_state_fraction": check.wrong_state_fraction,
            "other_states": [other_state(task, p.state, s, frac) for s, frac in check.other_states],
            "start_state": check.states_seen[0] if check.states_seen else None,
            "points": int(len(p.X)),
            "force_tangential_max": float(tangential_fraction(model, p.state, p.X, f.F).max()) if len(p.X) else 0.0,
            "force_max_step_fraction": float(steps.max() / mags.mean()) if len(steps) and mags.mean() > 0 else 0.0,
        })
    ratios = smoothing_ratios(model, command_set, rate_hz)
    dem = [r for r in rows if r["demonstrated"]]
    summary = {
        "found": len(rows), "demonstrated": len(dem), "undemonstrated": len(rows) - len(dem),
        "failed": len(command_set.failures),
        "point_states": list(command_set.point_states),
        "obstacle_free": sum(r["obstacle_free"] for r in rows),
        "strict_free": sum(bool(r["strict_free"]) for r in rows),
        "obstacle_free_demonstrated": sum(r["obstacle_free"] for r in dem),
        "obstacle_free_undemonstrated": sum(r["obstacle_free"] for r in rows if not r["demonstrated"]),
        "demonstrated_at_most_70_percent": sum(1 for r in dem if r["length_ratio"] is not None
                                               and r["length_ratio"] <= 0.7),
        "detours": sum(r["demonstrated_detour"] for r in dem),
        "detours_shortened": sum(1 for r in dem if r["demonstrated_detour"] and r["length_ratio"] < 1.0),
        "demonstrated_longer_than_demonstration": sum(1 for r in dem if r["length_ratio"] is not None
                                                      and r["length_ratio"] > 1.0),
        "force_tangential_max": max((r["force_tangential_max"] for r in rows), default=0.0),
        "smoothing_high_frequency_ratio_min": min(ratios) if ratios else None,
        "smoothing_segments": len(ratios),
    }
    failures = [{"state": k[0], "incoming": k[1], "outgoing": k[2], "reason": v}
                for k, v in sorted(command_set.failures.items(), key=lambda kv: sort_key(kv[0]))]
    return {"commands": rows, "command_failures": failures, "commands_summary": summary}


def other_state(task, state: int, other: int, fraction: float) -> dict:
    """A state a command's path strays into: its id, the fraction of the scored points, and the
    true contacts it has beyond, and lacks from, the intended state (by the oracle)."""
    want, got = task.oracle.contacts_of_state(state), task.oracle.contacts_of_state(other)
    return {"state": other, "fraction": fraction, "extra_contacts": sorted(got - want),
            "missing_contacts": sorted(want - got)}


def _stray(o: dict) -> str:
    diff = [f"+{c}" for c in o["extra_contacts"]] + [f"-{c}" for c in o["missing_contacts"]]
    return f"{o['state']} ({' '.join(diff)}) {o['fraction']:.0%}"


def obstacle_verdict(row: dict) -> str:
    """``yes``, or ``no:`` and why, for a ``commands`` row."""
    if row["obstacle_free"]:
        return "yes"
    if row["penetration"] > 0:
        return f"no: {row['penetration'] * 1e3:.2f} mm penetration"
    others = row.get("other_states") or []
    if row["wrong_state_fraction"] > 0:
        where = f" ({'; '.join(_stray(o) for o in others[:3])})" if others else ""
        return f"no: {row['wrong_state_fraction']:.0%} of the path in another state{where}"
    if row.get("start_state") is not None and row["start_state"] not in (row["state"], row["incoming"]):
        return f"no: it starts in {row['start_state']}, not in {row['state']} or {row['incoming']}"
    return "no: an end in another state"


def format_commands_report(report: dict) -> str:
    mm = 1e3
    out = ["Table 4.1 analog: position commands (lengths in the C-space metric)",
           "    no    state  from ->  to            dem.   length  dem.len  ratio  obstacle-free (truth)"]
    for r in report["commands"]:
        ratio = f"{r['length_ratio']:.2f}" if r["length_ratio"] is not None else "  - "
        dl = f"{r['demonstrated_length'] * mm:7.1f}" if r["demonstrated_length"] is not None else "      -"
        why = obstacle_verdict(r)
        out.append(f"  {r['number']:4d} {r['state']:>8}  {_event(r['incoming']):>7} -> {r['outgoing']:<8}  "
                   f"{'dem' if r['demonstrated'] else 'undem':<5} {r['length'] * mm:7.1f}  {dl}  {ratio:>5}  {why}")
    s = report["commands_summary"]
    hf = s["smoothing_high_frequency_ratio_min"]
    out += ["", f"  {s['found']} commands ({s['demonstrated']} demonstrated, {s['undemonstrated']} undemonstrated), "
                f"{s['failed']} pairs the roadmaps do not connect; obstacle-free by ground truth: {s['obstacle_free']} "
                f"({s['obstacle_free_demonstrated']} demonstrated, {s['obstacle_free_undemonstrated']} "
                "undemonstrated).",
            f"  States whose C-surface is a point (commanded by that point): {len(s['point_states'])}.",
            f"  Demonstrated commands at most 70% of their demonstrated length: "
            f"{s['demonstrated_at_most_70_percent']}; demonstrated paths with a loop, retreat or detour (at least "
            f"{DETOUR_FACTOR}x the straight line): {s['detours']}, of which shortened: {s['detours_shortened']}; "
            f"commands longer than their demonstration: {s['demonstrated_longer_than_demonstration']}.",
            f"  F(t): largest tangential fraction {s['force_tangential_max']:.1e}; smoothing cuts the power above "
            f"{HIGH_FREQUENCY_HZ:.0f} Hz by at least "
            + (f"{hf:.0f}x" if hf is not None else "(no segment long enough)")
            + f" over {s['smoothing_segments']} demonstrated segments."]
    if report["command_failures"]:
        out += ["", "  Pairs without a command:"]
        out += [f"    {f['reason']}" for f in report["command_failures"]]
    return "\n".join(out)
