"""The analogs of thesis Figs. 4.8, 4.9 and 4.11 (PNG).

- ``fig_4_8_demonstrated.png``: a demonstrated position command, the noisy demonstrated path
  beside the derived one, as spindle outlines in the plane (and ``y``, ``z``, ``θ`` against
  path length);
- ``fig_4_9_undemonstrated.png``: an undemonstrated one, between events no demonstration
  joined directly;
- ``fig_4_11_force.png``: the force components of a command in contact (measured,
  projected onto the force-control space, and final), one with both demonstrated and
  generated points if there is one.

The demonstrated command shown is the obstacle-free one (by ground truth) with a demonstrated
path of at least 10 mm that removes the most of it; the undemonstrated one, the longest
obstacle-free one.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Polygon as PolygonPatch  # noqa: E402

from ..jsonfile import save_figure  # noqa: E402
from ..task.plot import _page  # noqa: E402


def _event(a) -> str:
    return "start" if a is None else str(a)


def _pick(report: dict, demonstrated: bool):
    rows = [r for r in report["commands"] if r["demonstrated"] == demonstrated]
    good = [r for r in rows if r["obstacle_free"]] or rows
    if not good:
        return None
    if demonstrated:  # a path long enough to show (10 mm), shortened the most
        long = [r for r in good if (r["demonstrated_length"] or 0) >= 0.01] or good
        return min(long, key=lambda r: (r["length_ratio"] if r["length_ratio"] is not None else 9, -r["points"]))
    return max(good, key=lambda r: r["length"])


def _pick_force(report: dict, command_set, model):
    """A command in contact with both demonstrated and generated points, the longest such."""
    best = None
    for r in report["commands"]:
        if not model.states.get(r["state"]):
            continue
        kinds = set(command_set.get(r["state"], r["incoming"], r["outgoing"]).force.kind)
        score = (r["obstacle_free"], "a" in kinds and len(kinds) > 1, r["points"])
        if best is None or score > best[0]:
            best = (score, r)
    return None if best is None else best[1]


def _outlines(ax, task, X, colour, alpha, every):
    g = task.geometry
    for x in X[::every]:
        for name in ("head", "body"):
            ax.add_patch(PolygonPatch(_page(g.placed(name, x)), closed=True, fill=False, edgecolor=colour,
                                      alpha=alpha, lw=0.6))


def _scene(ax, task, X_all):
    g = task.geometry
    for name in ("left_support", "right_support"):
        ax.add_patch(PolygonPatch(_page(g.polygons[name].vertices), closed=True, facecolor="0.85", edgecolor="black",
                                  lw=1.0))
    pts = _page(np.vstack([g.placed(n, x) for x in X_all[:: max(len(X_all) // 20, 1)] for n in ("head", "body")]))
    pad = 0.01
    ax.set_xlim(pts[:, 0].min() - pad, pts[:, 0].max() + pad)
    ax.set_ylim(pts[:, 1].min() - pad, pts[:, 1].max() + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("−z [m]")
    ax.set_ylabel("y [m]")


def _path_figure(task, command_set, row, path: Path, title: str) -> Path:
    c = command_set.get(row["state"], row["incoming"], row["outgoing"])
    p = c.position
    roadmap = command_set.roadmaps.get(p.state)
    raw = None
    if p.demonstrated and roadmap is not None:
        seg = next((s for s in roadmap.interior if s.span.previous == p.incoming and s.span.next == p.outgoing), None)
        raw = seg.span.X if seg is not None else None
    fig, axes = plt.subplots(1, 2, figsize=(13, 5.5), gridspec_kw={"width_ratios": [1.4, 1]})
    ax = axes[0]
    _scene(ax, task, p.X if raw is None else np.vstack([p.X, raw]))
    if raw is not None:
        _outlines(ax, task, raw, "tab:red", 0.35, max(len(raw) // 12, 1))
    _outlines(ax, task, p.X, "tab:blue", 0.8, max(len(p.X) // 12, 1))
    ax.set_title(title)
    if raw is not None:
        ax.plot([], [], color="tab:red", label="demonstrated (measured)")
    ax.plot([], [], color="tab:blue", label="derived P(t)")
    ax.legend(loc="lower left", fontsize=8)
    ax2 = axes[1]
    scale = np.array([1e3, 1e3, np.degrees(1.0)])
    for k, (name, colour) in enumerate((("y [mm]", "tab:green"), ("z [mm]", "tab:purple"), ("θ [deg]", "tab:orange"))):
        s = np.linspace(0, 1, len(p.X))
        ax2.plot(s, p.X[:, k] * scale[k] - (p.X[0, k] * scale[k]), color=colour, label=f"derived {name}")
        if raw is not None:
            ax2.plot(np.linspace(0, 1, len(raw)), raw[:, k] * scale[k] - (p.X[0, k] * scale[k]), color=colour,
                     alpha=0.35, lw=0.8)
    ax2.set_xlabel("fraction of the path")
    ax2.set_ylabel("change from the start")
    ax2.legend(fontsize=8)
    ax2.grid(True, lw=0.3)
    fig.tight_layout()
    try:
        return save_figure(fig, path, dpi=120)
    finally:
        plt.close(fig)


def _force_figure(command_set, row, path: Path) -> Path:
    c = command_set.get(row["state"], row["incoming"], row["outgoing"])
    f = c.force
    s = np.arange(len(f.F))
    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    for k, (ax, name) in enumerate(zip(axes, ("Fy [N]", "Fz [N]", "T [N m]"), strict=True)):
        ax.plot(s, f.demonstrated[:, k], ".", ms=3, color="0.6", label="measured")
        ax.plot(s, f.projected[:, k], "--", color="tab:red", lw=1, label="projected")
        ax.plot(s, f.F[:, k], color="tab:blue", lw=1.5, label="final F(t)")
        ax.set_ylabel(name)
        ax.grid(True, lw=0.3)
    axes[0].legend(fontsize=8, ncol=3)
    axes[0].set_title(f"Fig. 4.11 analog: F(t) of command {row['number']} (state {row['state']}, "
                      f"{_event(row['incoming'])} → {row['outgoing']})")
    axes[-1].set_xlabel("point of P(t)")
    fig.tight_layout()
    try:
        return save_figure(fig, path, dpi=120)
    finally:
        plt.close(fig)


def write_command_plots(task, command_set, report: dict, model, out_dir) -> list[Path]:
    """Write the three figures to ``out_dir``; returns their paths."""
    out_dir = Path(out_dir)
    written = []
    dem, und = _pick(report, True), _pick(report, False)
    if dem is not None:
        written.append(_path_figure(task, command_set, dem, out_dir / "fig_4_8_demonstrated.png",
                                    f"Fig. 4.8 analog: command {dem['number']} in state {dem['state']} "
                                    f"({_event(dem['incoming'])} → {dem['outgoing']}), {dem['length_ratio']:.0%} "
                                    "of the demonstrated length"))
    forced = _pick_force(report, command_set, model)
    if forced is not None:
        written.append(_force_figure(command_set, forced, out_dir / "fig_4_11_force.png"))
    if und is not None:
        written.append(_path_figure(task, command_set, und, out_dir / "fig_4_9_undemonstrated.png",
                                    f"Fig. 4.9 analog: undemonstrated command {und['number']} in state "
                                    f"{und['state']} ({_event(und['incoming'])} → {und['outgoing']})"))
    return written
