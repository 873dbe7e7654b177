"""Figures the commands write (``finray optimize``'s trade-off; the study's are in
:mod:`finray_rs.report`). Built on :class:`matplotlib.figure.Figure` (no pyplot); all axes in
mm, N, N/mm."""

from __future__ import annotations

import math

__all__ = ["tradeoff_figure", "readable_log_axis", "scene_figure"]


def readable_log_axis(ax, values, axis: str = "y") -> None:
    """A log scale only when ``values`` span more than a decade, with ticks at 1, 2, 5 × 10ⁿ in
    plain numbers (so a short range never shows just two labels); else a linear axis."""
    from matplotlib.ticker import LogLocator, NullFormatter, ScalarFormatter

    vals = [v for v in values if v > 0 and math.isfinite(v)]
    if not vals or max(vals) / min(vals) < 10:
        return
    axis_obj = ax.yaxis if axis == "y" else ax.xaxis
    (ax.set_yscale if axis == "y" else ax.set_xscale)("log")
    axis_obj.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
    fmt = ScalarFormatter()
    fmt.set_scientific(False)
    axis_obj.set_major_formatter(fmt)
    axis_obj.set_minor_formatter(NullFormatter())


def tradeoff_figure(res, min_allowable: float, node: int, fine: dict | None = None, screen_elems: int | None = None):
    """Compliance [mm/N] against maximum allowable force [N] of every design of an
    :class:`finray_rs.optimize.OptimizeResult`, its Pareto front, the bound and the optimum.

    ``fine``: the re-evaluation of :func:`finray_rs.optimize_accuracy.refine_result`; when
    given, the front and the optimum are drawn at their re-evaluated values with error bars
    (± the estimated discretization error) and the screened grid is labelled as such: its
    values carry the screening mesh's error (``screen_elems`` elements per segment), which is
    not estimated."""
    from ._mpl import require_matplotlib

    require_matplotlib()
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.5, 4.2), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    ok = [r for r in res.evaluated if r["valid"] and math.isfinite(r["compliance"]) and math.isfinite(r["allowable"])]
    grid_label = "designs of the grid" if fine is None else (
        f"grid, screening mesh ({screen_elems} el./seg.; error not estimated, a few %)" if screen_elems
        else "grid, screening mesh (error not estimated)")
    ax.scatter([r["compliance"] * 1e3 for r in ok], [r["allowable"] for r in ok], s=8, color="0.6",
               label=grid_label)
    if fine is None:
        front = [r for r in res.front if math.isfinite(r["allowable"])]
        ax.plot([r["compliance"] * 1e3 for r in front], [r["allowable"] for r in front], "-o", ms=4,
                color="#31688e", label="Pareto front")
        best = res.best
    else:
        front = [r for r in fine["front"] if math.isfinite(r["allowable"]) and math.isfinite(r["compliance"])]
        front.sort(key=lambda r: r["compliance"])
        ax.errorbar([r["compliance"] * 1e3 for r in front], [r["allowable"] for r in front],
                    xerr=[r["compliance_error"] * 1e3 for r in front], yerr=[r["allowable_error"] for r in front],
                    fmt="-o", ms=4, color="#31688e", capsize=2,
                    label="Pareto front, re-evaluated (± estimated mesh error, meets the targets)")
        best = fine["best"]
    ax.axhline(min_allowable, color="#b5432b", ls="--", label=f"bound {min_allowable:g} N")
    if best is not None and math.isfinite(best["allowable"]):
        ax.plot(best["compliance"] * 1e3, best["allowable"], "*", ms=14, color="#e8a33d",
                label="optimum" if fine is None else "optimum, re-evaluated")
    readable_log_axis(ax, [r["allowable"] for r in ok] + [min_allowable])
    ax.set_xlabel(f"compliance |d|/F at node {node} [mm/N]")
    ax.set_ylabel("maximum allowable force [N]")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    return fig


def scene_figure(results: list):
    """The fingers of a solved scene (:func:`finray_rs.scene.solve_scene`), one panel each:
    undeformed (grey) and deformed under every load case (x, y in mm)."""
    from ._mpl import require_matplotlib

    matplotlib = require_matplotlib()
    import numpy as np
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.collections import LineCollection
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    n = len(results)
    fig = Figure(figsize=(4.2 * n, 5.4), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, n, squeeze=False)[0]
    cmap = matplotlib.colormaps["viridis"]
    for ax, res in zip(axes, results):
        nodes = np.asarray(res["nodes_m"]) * 1e3
        el = np.asarray(res["elements"], dtype=int)
        ax.add_collection(LineCollection(list(nodes[el]), colors="0.45", linewidths=0.8, linestyles="--", zorder=3))
        handles = [Line2D([], [], color="0.45", lw=0.8, ls="--", label="undeformed")]
        cases = res["cases"]
        for j, case in enumerate(cases):
            c = cmap(0.82 * j / max(len(cases) - 1, 1))
            pos = nodes + np.asarray(case["state"])[:, :2] * 1e3
            ax.add_collection(LineCollection(list(pos[el]), colors=[c], linewidths=1.5))
            handles.append(Line2D([], [], color=c, lw=1.5, label=case["load"]))
        ax.set_aspect("equal", adjustable="datalim")
        ax.autoscale_view()
        ax.margins(0.08)
        ax.set_title(res["name"], fontsize="medium")
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("y [mm]")
        ax.grid(alpha=0.3)
        ax.legend(handles=handles, fontsize="small", loc="upper right")
    return fig
