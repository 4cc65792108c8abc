"""The report's own figures (PNG), drawn from the learning and evaluation documents alone.

- :func:`automaton_figure`: ``A_D`` laid out in layers of event count from the free state, each
  state with its learned constraint labels (the analog of Fig. 3.1) or with the selected event
  paths drawn over it (the analog of Fig. 5.1);
- :func:`monitor_figure`: the learned process monitor's held-out accuracy per demonstration and
  its confusion matrix;
- :func:`success_figure`: Table 5.2's success rates with their 95 % intervals beside the thesis's;
- :func:`sweep_figure`: each path's success rate against the perturbation scale.

They read the typed documents of :mod:`.report_documents` and :mod:`.report_evaluations`.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import networkx as nx  # noqa: E402
import numpy as np  # noqa: E402

from ..jsonfile import save_figure  # noqa: E402

if TYPE_CHECKING:
    from .report_documents import Automaton, ProcessMonitorScores
    from .report_evaluations import EvaluationResults, PresetTrials

PATH_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown", "tab:pink")


def _graph(automaton: Automaton) -> nx.DiGraph:
    g = nx.DiGraph()
    for a in automaton.arcs:
        g.add_edge(int(a.source), int(a.target), count=int(a.count))
    return g


def layered_layout(g: nx.DiGraph, start: int) -> dict[int, tuple[float, float]]:
    """Positions: x = fewest events from ``start``, y = order in the layer by the mean height of
    the state's predecessors (one barycentre sweep, enough to keep most arcs short)."""
    hops = nx.single_source_shortest_path_length(g, start)
    deepest = max(hops.values(), default=0)
    layer = {n: hops.get(n, deepest + 1) for n in g.nodes}
    pos: dict[int, tuple[float, float]] = {}
    for x in range(max(layer.values(), default=0) + 1):
        members = [n for n in g.nodes if layer[n] == x]

        def height(n):
            ys = [pos[p][1] for p in g.predecessors(n) if p in pos]
            return (np.mean(ys) if ys else 0.0, n)

        members.sort(key=height)
        for k, n in enumerate(members):
            pos[n] = (float(x), k - (len(members) - 1) / 2.0)
    return pos


def automaton_figure(automaton: Automaton, path: Path, *, labels: dict | None = None, paths: dict | None = None,
                     title: str = "") -> Path:
    """Draw ``A_D`` (the learn document's ``automaton``, with its ``arcs``).

    ``labels``: state → text under the state (e.g. its constraint labels). ``paths``: name →
    state list, each drawn in its own colour over the arcs (names sharing a path share a line).
    """
    g = _graph(automaton)
    pos = layered_layout(g, int(automaton.start))
    width = max(x for x, _ in pos.values()) + 1
    height = max(abs(y) for _, y in pos.values()) * 2 + 1
    fig, ax = plt.subplots(figsize=(min(2.0 + 1.25 * width, 30), min(2.0 + 0.95 * height, 22)))
    for u, v in g.edges:
        (x0, y0), (x1, y1) = pos[u], pos[v]
        ax.annotate("", xy=(x1, y1), xytext=(x0, y0),
                    arrowprops=dict(arrowstyle="-|>", color="0.75", lw=0.6, shrinkA=7, shrinkB=7))
    legend = []
    if paths:
        grouped: dict[tuple, list[str]] = {}
        for name, states in paths.items():
            grouped.setdefault(tuple(states), []).append(name)
        for k, (states, names) in enumerate(grouped.items()):
            colour = PATH_COLOURS[k % len(PATH_COLOURS)]
            offset = 0.06 * (k - (len(grouped) - 1) / 2)
            xs = [pos[s][0] for s in states]
            ys = [pos[s][1] + offset for s in states]
            style = "--" if any(n == "avoided" for n in names) else "-"
            (line,) = ax.plot(xs, ys, style, color=colour, lw=2.2, alpha=0.85)
            legend.append((line, f"{', '.join(names)}: {'-'.join(map(str, states))}"))
    goal, start = int(automaton.goal), int(automaton.start)
    for n, (x, y) in pos.items():
        face = "gold" if n == goal else ("lightgreen" if n == start else "white")
        ax.text(x, y, str(n), ha="center", va="center", fontsize=6.5, zorder=4,
                bbox=dict(boxstyle="round,pad=0.3", fc=face, ec="0.3", lw=0.8))
        if labels and labels.get(n):
            ax.text(x, y - 0.28, labels[n], ha="center", va="top", fontsize=5.5, color="0.25")
    if legend:
        ax.legend([h for h, _ in legend], [t for _, t in legend], loc="upper left", fontsize=7, frameon=True)
    ax.set_title(title)
    ax.set_xlabel("events from the free state (fewest)")
    ax.set_yticks([])
    ax.set_xlim(-0.7, width - 0.3)
    ax.set_ylim(-height / 2 - 0.6, height / 2 + 0.6)
    for side in ("top", "right", "left"):
        ax.spines[side].set_visible(False)
    fig.tight_layout()
    try:
        return save_figure(fig, path, dpi=110)
    finally:
        plt.close(fig)


def monitor_figure(pm: ProcessMonitorScores, path: Path, *, thesis_accuracy: float, top: int = 14) -> Path:
    """Per-demonstration held-out accuracy, and the row-normalised confusion matrix of the
    ``top`` states with the most samples (``pm``: the learn document's ``process_monitor``)."""
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(14, 6), gridspec_kw={"width_ratios": [1, 1.6]})
    names = list(pm.per_demo)
    ax0.bar(names, [pm.per_demo[n] for n in names], color="tab:blue", alpha=0.8)
    ax0.axhline(pm.sample_accuracy, color="tab:blue", lw=1, label=f"all samples {pm.sample_accuracy:.3f}")
    ax0.axhline(thesis_accuracy, color="k", ls="--", lw=1, label=f"thesis's PM {thesis_accuracy:.2f}")
    if pm.oracle_reference_accuracy is not None:
        ax0.axhline(pm.oracle_reference_accuracy, color="tab:red", ls=":", lw=1.2,
                    label=f"true geometry, same poses {pm.oracle_reference_accuracy:.3f}")
    ax0.set_ylim(0, 1.02)
    ax0.set_ylabel("samples labelled right (held out)")
    ax0.set_title("Process monitor, leave one demonstration out")
    ax0.legend(fontsize=8, loc="lower left")
    counts: dict[int, int] = {}
    for true, _, n in pm.confusion:
        counts[true] = counts.get(true, 0) + n
    states = sorted(counts, key=lambda s: -counts[s])[:top]
    index = {s: k for k, s in enumerate(states)}
    m = np.zeros((len(states), len(states) + 1))    # last column: any other state
    for true, said, n in pm.confusion:
        if true in index:
            m[index[true], index.get(said, len(states))] += n
    m /= np.maximum(m.sum(axis=1, keepdims=True), 1)
    im = ax1.imshow(m, cmap="Blues", vmin=0, vmax=1)
    ax1.set_xticks(range(len(states) + 1), [str(s) for s in states] + ["other"], rotation=60, fontsize=7)
    ax1.set_yticks(range(len(states)), [f"{s} ({counts[s]})" for s in states], fontsize=7)
    ax1.set_xlabel("reported state")
    ax1.set_ylabel("true state (samples)")
    ax1.set_title(f"Confusion, row-normalised ({len(states)} states with the most samples)")
    fig.colorbar(im, ax=ax1, fraction=0.04)
    fig.tight_layout()
    try:
        return save_figure(fig, path, dpi=110)
    finally:
        plt.close(fig)


def scale_of(evaluation: EvaluationResults) -> float:
    """The perturbation scale of an evaluation (files from before scales: none 0, default 1)."""
    return evaluation.scale


def sweep_figure(evaluations: list[EvaluationResults], path: Path) -> Path:
    """Success rate of each distinct event path against the perturbation scale (the evaluations,
    one per scale, sorted), with 95 % Wilson intervals; presets on one path are drawn once."""
    evaluations = sorted(evaluations, key=scale_of)
    scales = [scale_of(e) for e in evaluations]
    shown: dict[tuple, str] = {}
    for e in evaluations:
        for name, s in e.presets.items():
            shown.setdefault(s.path, name)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for k, (route, name) in enumerate(shown.items()):
        names = [n for e in evaluations for n, s in e.presets.items() if s.path == route]
        label = ", ".join(dict.fromkeys(names))
        xs, rates, lo, hi = [], [], [], []
        for x, e in zip(scales, evaluations, strict=True):
            s = e.presets.get(name)
            if s is None:
                continue
            xs.append(x)
            for column, v in zip((rates, lo, hi), _rate(s), strict=True):
                column.append(v)
        ax.errorbar(np.array(xs) + 0.015 * (k - (len(shown) - 1) / 2), rates, yerr=[lo, hi], marker="o", capsize=3,
                    color=PATH_COLOURS[k % len(PATH_COLOURS)], label=label)
    ax.set_xticks(scales)
    ax.set_ylim(-0.02, 1.05)
    ax.set_xlabel("perturbation scale (× the default model's spreads)")
    return _finish(fig, ax, path, "Success against the world's uncertainty, 95 % Wilson intervals", "lower left")


def _rate(summary: PresetTrials) -> tuple[float, float, float]:
    """A preset summary's success rate and the lengths of its 95 % interval below and above it."""
    r = summary.rate
    return r, max(r - summary.success_ci95[0], 0.0), max(summary.success_ci95[1] - r, 0.0)


def _finish(fig, ax, path: Path, title: str, legend: str) -> Path:
    """Label a success-rate figure, save it and close it."""
    ax.set_ylabel("successful executions")
    ax.set_title(title)
    ax.legend(fontsize=8, loc=legend)
    fig.tight_layout()
    try:
        return save_figure(fig, path, dpi=110)
    finally:
        plt.close(fig)


def success_figure(evaluations: list[EvaluationResults], path: Path, *, thesis: dict) -> Path:
    """Success rate per preset with its 95 % interval, one bar group per evaluation (e.g. with and
    without perturbation), and the thesis's rate as a black mark (``thesis``: preset → (s, n, …))."""
    presets = list(dict.fromkeys(p for e in evaluations for p in e.presets))
    fig, ax = plt.subplots(figsize=(max(7, 1.3 * len(presets) + 3), 4.5))
    width = 0.8 / max(len(evaluations), 1)
    for k, e in enumerate(evaluations):
        xs, rates, lo, hi = [], [], [], []
        for i, p in enumerate(presets):
            s = e.presets.get(p)
            if s is None:
                continue
            xs.append(i + (k - (len(evaluations) - 1) / 2) * width)
            for column, v in zip((rates, lo, hi), _rate(s), strict=True):
                column.append(v)
        ax.bar(xs, rates, width * 0.9, yerr=[lo, hi], capsize=3, alpha=0.8,
               color=PATH_COLOURS[k % len(PATH_COLOURS)],
               label=f"{e.perturbation} perturbation{', replanning' if e.replan else ''} "
                     f"({e.trials_per_preset} trials)")
    tx = [i for i, p in enumerate(presets) if p in thesis]
    ax.plot(tx, [thesis[presets[i]][0] / thesis[presets[i]][1] for i in tx], "k_", ms=22, mew=2.5,
            label="thesis, robot (10 attempts)")
    ax.set_xticks(range(len(presets)), presets)
    ax.set_ylim(0, 1.05)
    return _finish(fig, ax, path, "Table 5.2 analog: success rate per event path, 95 % Wilson intervals", "lower right")
