"""Matplotlib drawings of Fin-Ray fingers and their deformed shapes.

matplotlib is imported lazily inside the functions, so ``import finray_rs`` never
needs it.  Figures are built with :class:`matplotlib.figure.Figure` on an Agg canvas,
not through ``pyplot``: no global state, no GUI backend, safe on headless machines.
All drawings are in millimetres (model coordinates are metres).

A *finray* argument is a :class:`finray_rs.FinRay` (anything with ``nodes`` (n, 2) [m],
``elements`` (m, 2) int, ``node(i)``, ``height``, ``width``, ...); a *solution* is a
:class:`finray_rs.Solution` (its ``displacements`` (n, 3) = (u [m], w [m], theta [rad])).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .errors import ModelError
from .tables import finger_description, force_label

__all__ = ["plot_deformed", "plot_study", "describe_finger"]

_MM = 1000.0
_UNDEFORMED: dict = dict(color="0.62", linewidth=0.9, zorder=1)


def finish_frame_axes(ax, scale: float, title: str | None, *, margin: float) -> None:
    """Equal aspect, a margin, axis labels in mm (with the displacement scale), grid, title:
    the common finish of the frame figures."""
    ax.set_aspect("equal", adjustable="datalim")
    ax.autoscale_view()
    ax.margins(margin)
    ax.set_xlabel("x [mm]" if scale == 1.0 else f"x [mm]  (displacements x{scale:g})")
    ax.set_ylabel("y [mm]")
    ax.grid(True, linewidth=0.4, alpha=0.5)
    if title:
        ax.set_title(title)


def describe_finger(finray) -> str:
    """One-line description of a FinRay's parameters (see ``tables.finger_description``)."""
    return finger_description(
        height=float(finray.height),
        width=float(finray.width),
        n_crossbeams=int(finray.n_crossbeams),
        inclination=float(finray.inclination),
        connection=str(finray.connection),
        top_angle=float(finray.top_angle),
        elems_per_segment=getattr(finray, "elems_per_segment", None),
    )


def _new_figure(**kwargs):
    from ._mpl import require_matplotlib

    require_matplotlib()
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(**kwargs)
    FigureCanvasAgg(fig)
    return fig


def _force_colors(n: int):
    """``n`` colours from dark to light along viridis (the light end kept readable)."""
    from ._mpl import require_matplotlib

    matplotlib = require_matplotlib()

    cmap = matplotlib.colormaps["viridis"]
    if n == 1:
        return [cmap(0.35)]
    return [cmap(t) for t in np.linspace(0.0, 0.82, n)]


def _segments_mm(nodes: np.ndarray, elements: np.ndarray) -> list:
    """Element chords (m, 2, 2) in mm from node positions (n, 2) in m, as a list of (2, 2)."""
    return list(nodes[elements] * _MM)


def _normalize(solutions, forces):
    """-> (list of solutions (None allowed), list of forces or None)."""
    if isinstance(solutions, Mapping):
        keys = list(solutions.keys())
        sols = [solutions[k] for k in keys]
        if forces is None:
            forces = [float(k) for k in keys]
    elif solutions is None or hasattr(solutions, "displacements"):
        sols = [solutions]
    else:
        sols = list(solutions)
    if forces is not None:
        forces = [float(f) for f in forces]
        if len(forces) != len(sols):
            raise ModelError(f"{len(forces)} forces given for {len(sols)} solutions")
    return sols, forces


def _width(obj) -> float:
    """A length scale [m]: a finger's base width, else the model's bounding-box width/height."""
    w = getattr(obj, "width", None)
    if w is not None:
        return float(w)
    nodes = np.asarray(obj.nodes, dtype=float)
    span = nodes.max(axis=0) - nodes.min(axis=0)
    return float(max(span.max(), 1e-12))


def _draw_ground(ax, finray) -> None:
    """Hatched base line under the clamped supports C0 and B0 (y = 0); only for a finger."""
    if getattr(finray, "width", None) is None:
        return
    w = float(finray.width) * _MM
    x0, x1 = -0.08 * w, 1.08 * w
    ax.plot([x0, x1], [0.0, 0.0], color="0.2", linewidth=1.4, zorder=2, solid_capstyle="butt")
    n_ticks = 12
    dx = (x1 - x0) / n_ticks
    depth = 0.06 * w
    for j in range(n_ticks):
        xa = x0 + (j + 1) * dx
        ax.plot([xa, xa - depth], [0.0, -depth], color="0.2", linewidth=0.7, zorder=2)


def _is_converged(sol) -> bool:
    return bool(getattr(sol, "converged", True))


def _partial_note(sol) -> str:
    lf = getattr(sol, "load_factors", None)
    if lf is not None and len(lf):
        return f" (N.A.: stopped at {float(lf[-1]):.0%})"
    return " (N.A.)"


def plot_deformed(
    finray,
    solutions,
    ax=None,
    *,
    title: str | None = None,
    scale: float = 1.0,
    node: int | None = None,
    forces: Sequence[float] | None = None,
    labels: Sequence[str] | None = None,
    colors: Sequence | None = None,
    legend: bool = True,
    undeformed: bool = True,
):
    """Draw a finger undeformed (thin grey) and deformed by one or more solutions.

    Parameters
    ----------
    finray : FinRay or Model
        The finger (or any :class:`finray_rs.Model`); its ``nodes`` (n, 2) [m] and
        ``elements`` (m, 2) are used. For a Model there is no base line and ``node`` is a
        mesh node index.
    solutions : Solution, sequence of Solution, or mapping ``{force_N: Solution}``
        Each solution's deformed shape is drawn as the element chords between the
        deformed node positions ``nodes + scale * displacements[:, :2]``.  ``None``
        entries are skipped; a solution with ``converged == False`` (e.g. the
        ``.solution`` of a ``ConvergenceError``) is drawn dashed at its last converged
        state.  With a mapping, the keys are the applied forces [N].
    ax : matplotlib Axes, optional
        Target axes; default: a new Figure with one Axes.
    title : str, optional
        Axes title.
    scale : float
        Displacement magnification (1.0 = true scale; noted in the x-label otherwise).
    node : int, optional
        The loaded node i (paper numbering, ``finray.node(i)``).  When given, the node is
        marked on each shape and, when forces are known, the applied dead force (F, 0)
        is drawn as an arrow pointing at the deformed node (length proportional to F).
    forces : sequence of float, optional
        Applied force [N] per solution (taken from the mapping keys if not given).
    labels : sequence of str, optional
        Legend labels per solution (default "0.2 N", ... or "solution j").
    colors : sequence of colours, optional
        One per solution (default: viridis from dark to light).
    legend : bool
        Add a legend to the axes.
    undeformed : bool
        Draw the undeformed finger.

    Returns
    -------
    matplotlib.figure.Figure
        The figure holding ``ax``.
    """
    from matplotlib.collections import LineCollection

    sols, forces = _normalize(solutions, forces)
    if ax is None:
        fig = _new_figure(figsize=(4.2, 5.6), layout="constrained")
        ax = fig.add_subplot()
    fig = ax.figure
    if colors is None:
        colors = _force_colors(len(sols))
    if labels is None:
        labels = ([force_label(f) for f in forces] if forces is not None
                  else [f"solution {j + 1}" for j in range(len(sols))])

    nodes = np.asarray(finray.nodes, dtype=float)
    elements = np.asarray(finray.elements, dtype=int)
    if node is None:
        loaded = None
    elif hasattr(finray, "node"):
        loaded = finray.node(node)  # a finger: node = contact junction Ci
    else:
        loaded = int(node)  # any model: node = the mesh node index
    fmax = max((abs(f) for f in forces), default=0.0) if forces is not None else 0.0
    arrow_len = 0.35 * _width(finray) * _MM  # mm, for the largest force

    _draw_ground(ax, finray)
    if undeformed:
        ax.add_collection(LineCollection(_segments_mm(nodes, elements), label="undeformed",
                                         **_UNDEFORMED))
        if loaded is not None:
            p0 = nodes[loaded] * _MM
            ax.plot(p0[0], p0[1], "o", mfc="white", mec="0.45", ms=5, zorder=3)

    for j, sol in enumerate(sols):
        if sol is None:
            continue
        disp = np.asarray(sol.displacements, dtype=float)[:, :2]
        pos = nodes + scale * disp
        ok = _is_converged(sol)
        label = labels[j] + ("" if ok else _partial_note(sol))
        ax.add_collection(LineCollection(
            _segments_mm(pos, elements), colors=[colors[j]], linewidths=1.6,
            linestyles="solid" if ok else (0, (4, 2)), label=label, zorder=4))
        if loaded is not None:
            p = pos[loaded] * _MM
            ax.plot(p[0], p[1], "o", color=colors[j], ms=5, mec="black", mew=0.5, zorder=6)
            if forces is not None and fmax > 0 and forces[j] != 0:
                length = arrow_len * abs(forces[j]) / fmax
                tail = (p[0] - math.copysign(length, forces[j]), p[1])
                # smaller forces on top of the longer arrows they overlap
                z = 7 + (1.0 - abs(forces[j]) / fmax)
                ax.annotate("", xy=(p[0], p[1]), xytext=tail, zorder=z,
                            arrowprops=dict(arrowstyle="-|>", color=colors[j], lw=1.5,
                                            shrinkA=0, shrinkB=3, mutation_scale=11))
                # keep the arrow tail inside the autoscaled view
                ax.update_datalim([tail])

    finish_frame_axes(ax, scale, title, margin=0.06)
    if legend:
        ax.legend(loc="upper right", fontsize="small", framealpha=0.9)
    return fig


def plot_study(
    finray,
    results: Mapping[int, Mapping[float, Any]],
    path=None,
    *,
    title: str | None = None,
    scale: float = 1.0,
    dpi: int = 150,
):
    """Figure of a design study: one panel per loaded node, the forces overlaid.

    Parameters
    ----------
    finray : FinRay
        The finger that was solved.
    results : mapping ``{node_i: {force_N: Solution or None}}``
        For each loaded node i (1..k) the solution of ``finray.solve(i, F)`` per force.
        ``None`` = no result (not drawn); a non-converged partial Solution is drawn
        dashed at its last converged state.
    path : str or os.PathLike, optional
        Where to save the PNG (not saved when None).
    title : str, optional
        Figure title; default: the finger's parameters.
    scale : float
        Displacement magnification (1.0 = true scale).
    dpi : int
        Resolution of the saved PNG.

    Returns
    -------
    matplotlib.figure.Figure
        One Axes per node, same scale in all (x, y in mm, equal aspect); colour by force,
        a shared legend under the panels.
    """
    from matplotlib.lines import Line2D

    nodes_i = sorted(results)
    if not nodes_i:
        raise ModelError("results is empty: nothing to plot")
    forces = sorted({float(f) for cells in results.values() for f in cells})
    colors = _force_colors(len(forces))
    color_of: dict[float, Any] = dict(zip(forces, colors))

    # common view (mm) over every shape drawn, arrow tails and the base line
    base = np.asarray(finray.nodes, dtype=float)
    pts = [base * _MM]
    for cells in results.values():
        for sol in cells.values():
            if sol is not None:
                pts.append((base + scale * np.asarray(sol.displacements)[:, :2]) * _MM)
    allp = np.vstack(pts)
    w_mm = float(finray.width) * _MM
    xmin = min(allp[:, 0].min() - 0.35 * w_mm - 1.0, -0.1 * w_mm)
    xmax = max(allp[:, 0].max(), 1.1 * w_mm)
    ymin = min(allp[:, 1].min(), -0.08 * w_mm)
    ymax = allp[:, 1].max()
    padx, pady = 0.05 * (xmax - xmin), 0.04 * (ymax - ymin)
    xlim, ylim = (xmin - padx, xmax + padx), (ymin - pady, ymax + pady)

    n = len(nodes_i)
    ncols = n if n <= 5 else math.ceil(n / 2)
    nrows = math.ceil(n / ncols)
    panel_h = 5.2
    panel_w = max(2.2, panel_h * (xlim[1] - xlim[0]) / (ylim[1] - ylim[0]) + 0.5)
    fig = _new_figure(figsize=(panel_w * ncols + 0.4, panel_h * nrows + 1.3),
                      layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False, sharex=True, sharey=True)

    any_partial = False
    for a, i in enumerate(nodes_i):
        ax = axes[a // ncols][a % ncols]
        cells = results[i]
        fs = [f for f in forces if any(math.isclose(float(k), f) for k in cells)]
        sols = [next(v for k, v in cells.items() if math.isclose(float(k), f)) for f in fs]
        any_partial |= any(s is not None and not _is_converged(s) for s in sols)
        plot_deformed(finray, sols, ax, node=i, forces=fs, colors=[color_of[f] for f in fs],
                      scale=scale, legend=False, title=f"force at node {i}")
        ax.set_xlim(*xlim)
        ax.set_ylim(*ylim)
        ax.set_aspect("equal", adjustable="box")
        # partial (N.A.) results: say so in the panel
        notes = [f"{force_label(f)}: N.A." for f, s in zip(fs, sols)
                 if s is None or not _is_converged(s)]
        if notes:
            ax.text(0.03, 0.97, "\n".join(notes), transform=ax.transAxes, va="top",
                    ha="left", fontsize="small", color="firebrick")
    for a in range(n, nrows * ncols):
        axes[a // ncols][a % ncols].set_visible(False)
    for a in range(n):
        ax = axes[a // ncols][a % ncols]
        xlabel = ax.get_xlabel()
        ax.label_outer()
        if a + ncols >= n:  # nothing drawn below this panel: keep its x labels
            ax.xaxis.set_tick_params(labelbottom=True)
            ax.set_xlabel(xlabel)

    handles = [Line2D([], [], color=color_of[f], lw=1.8, label=force_label(f)) for f in forces]
    handles.append(Line2D([], [], color=_UNDEFORMED["color"], lw=1.0, label="undeformed"))
    handles.append(Line2D([], [], ls="none", marker="o", mfc="0.5", mec="black", mew=0.5,
                          label="loaded node"))
    if any_partial:
        handles.append(Line2D([], [], color="0.3", lw=1.6, ls=(0, (4, 2)),
                              label="not converged (last converged state)"))
    fig.legend(handles=handles, loc="outside lower center", ncol=len(handles),
               frameon=False, title="dead point force F (+x) at the loaded node")
    fig.suptitle(title if title is not None else describe_finger(finray), fontsize="medium")
    if path is not None:
        fig.savefig(path, dpi=dpi)
    return fig
