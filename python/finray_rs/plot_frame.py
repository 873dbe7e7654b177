"""A drawing of any planar frame: undeformed and deformed shape, supports and load arrows,
optionally coloured by axial force or bending moment.

Works for a :class:`finray_rs.Model`, a :class:`finray_rs.FinRay` or a
:class:`finray_rs.JointFinRay` (anything with ``nodes`` (n, 2) [m], ``elements`` (m, 2) and a
support mask ``fixed`` (n, 3), or a ``.model`` that has them). Drawn in millimetres on a
:class:`matplotlib.figure.Figure` (no pyplot).
"""

from __future__ import annotations

import numpy as np

__all__ = ["plot", "plot_curve", "animate"]

_MM = 1000.0


def _model_of(obj):
    return obj.model if hasattr(obj, "model") and not hasattr(obj, "fixed") else obj


def _draw_supports(ax, nodes_mm: np.ndarray, fixed: np.ndarray, size: float) -> None:
    """Clamped: filled square; pinned: triangle; roller: circle (open)."""
    kinds: dict[str, list[int]] = {"clamped": [], "pinned": [], "roller": []}
    for i, (u, w, t) in enumerate(fixed):
        if u and w and t:
            kinds["clamped"].append(i)
        elif u and w:
            kinds["pinned"].append(i)
        elif u or w:
            kinds["roller"].append(i)
    style = {"clamped": dict(marker="s", mfc="0.2", mec="0.2"),
             "pinned": dict(marker="^", mfc="0.2", mec="0.2"),
             "roller": dict(marker="o", mfc="white", mec="0.2")}
    for kind, idx in kinds.items():
        if idx:
            p = nodes_mm[idx]
            ax.plot(p[:, 0], p[:, 1], ls="none", ms=size, zorder=5, label=f"{kind} support", **style[kind])


def _draw_loads(ax, pos_mm: np.ndarray, loads: np.ndarray, length: float) -> None:
    """Arrows of the nodal forces (fx, fy) ending at the (deformed) nodes, the largest ``length`` mm."""
    f = np.asarray(loads, dtype=float)[:, :2]
    mag = np.hypot(f[:, 0], f[:, 1])
    if not np.any(mag > 0):
        return
    scale = length / mag.max()
    first = True
    for i in np.flatnonzero(mag > 0):
        tail = pos_mm[i] - f[i] * scale
        ax.annotate("", xy=pos_mm[i], xytext=tail, zorder=7,
                    arrowprops=dict(arrowstyle="-|>", color="#b5432b", lw=1.6, shrinkA=0, shrinkB=2))
        ax.update_datalim([tail])
        if first:
            ax.plot([], [], color="#b5432b", lw=1.6, label="load")
            first = False


def plot(model, solution=None, *, loads=None, ax=None, scale: float = 1.0, color_by: str | None = None,
         state: int = -1, title: str | None = None):
    """Draw a frame undeformed (grey) and, with a solution, deformed (x, y in mm).

    Parameters
    ----------
    model : Model, FinRay or JointFinRay
        The structure.
    solution : Solution, optional
        Its state ``state`` (default the last) is drawn, displacements times ``scale``.
    loads : (n, 3) array, optional
        Nodal loads (fx [N], fy [N], M [N m]) drawn as arrows at the (deformed) nodes;
        multiplied by the state's load factor.
    ax : matplotlib Axes, optional
        Target axes; default a new Figure.
    scale : float
        Displacement magnification (1 = true scale).
    color_by : None, "axial" or "moment"
        Colour the deformed elements by the axial force N [N] or the larger end moment
        |M| [N mm] (``Model.local_forces``), with a colour bar.
    state : int
        Which state of the solution's path to draw.
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    from ._mpl import require_matplotlib

    require_matplotlib()
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.collections import LineCollection
    from matplotlib.figure import Figure

    m = _model_of(model)
    nodes = np.asarray(m.nodes, dtype=float)
    elements = np.asarray(m.elements, dtype=int)
    if ax is None:
        fig = Figure(figsize=(5.0, 5.0), layout="constrained")
        FigureCanvasAgg(fig)
        ax = fig.add_subplot()
    fig = ax.figure
    size_mm = float(max(np.ptp(nodes, axis=0).max(), 1e-12)) * _MM
    ax.add_collection(LineCollection(nodes[elements] * _MM, colors="0.65", linewidths=0.9, zorder=1,
                                     label="undeformed"))
    pos = nodes
    lam = 1.0
    if solution is not None:
        u = np.asarray(solution.states[state], dtype=float)
        lam = float(solution.load_factors[state])
        pos = nodes + scale * u[:, :2]
        segs = pos[elements] * _MM
        if color_by is None:
            ax.add_collection(LineCollection(segs, colors="#31688e", linewidths=1.8, zorder=3, label="deformed"))
        else:
            if color_by not in ("axial", "moment"):
                from .errors import OptionsError

                raise OptionsError(f'color_by must be None, "axial" or "moment", got {color_by!r}')
            lf = np.asarray(m.local_forces(u), dtype=float)
            if color_by == "axial":
                values, label, cmap = lf[:, 0], "axial force N [N]", "coolwarm"
            else:
                values, label, cmap = np.abs(lf[:, 1:]).max(axis=1) * 1e3, "bending moment |M| [N mm]", "viridis"
            lc = LineCollection(segs, array=values, cmap=cmap, linewidths=2.2, zorder=3, label="deformed")
            ax.add_collection(lc)
            fig.colorbar(lc, ax=ax, label=label, shrink=0.8)
    if loads is not None:
        _draw_loads(ax, pos * _MM, lam * np.asarray(loads, dtype=float), 0.25 * size_mm)
    fixed = np.asarray(getattr(m, "fixed", np.zeros((len(nodes), 3), bool)))
    _draw_supports(ax, nodes * _MM, fixed, 7)
    from .plotting import finish_frame_axes

    finish_frame_axes(ax, scale, title, margin=0.08)
    ax.legend(loc="best", fontsize="small", framealpha=0.9)
    return fig


def plot_curve(solution, node: int, dof="u", *, reference_force: float = 1.0, ax=None, label=None):
    """Force against one displacement of ``node`` along the solution's path.

    x: the displacement (u or w [mm], theta [deg], or "magnitude" [mm]); y: load factor times
    ``reference_force`` [N] (with the default 1.0 the load factor itself). Critical points on
    the path are marked ×. Returns the Figure."""
    from ._mpl import require_matplotlib

    require_matplotlib()
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    lam, x = solution.curve(node, dof)
    angle = dof in ("theta", 2)
    x = np.degrees(x) if angle else x * _MM
    if ax is None:
        fig = Figure(figsize=(5.0, 3.8), layout="constrained")
        FigureCanvasAgg(fig)
        ax = fig.add_subplot()
    ax.plot(x, lam * reference_force, "-", lw=1.5, label=label)
    j = {"u": 0, "w": 1, "theta": 2}.get(dof, dof)
    for cp in solution.critical_points:
        st = np.asarray(cp.state)[node]
        cx = np.hypot(st[0], st[1]) * _MM if dof == "magnitude" else (
            np.degrees(st[2]) if angle else st[j] * _MM)
        ax.plot(cx, cp.load_factor * reference_force, "x", ms=9, mew=2, color="#b5432b")
    name = {"u": "u", 0: "u", "w": "w", 1: "w", "theta": "θ", 2: "θ", "magnitude": "|d|"}[dof]
    ax.set_xlabel(f"{name} at node {node} [{'deg' if angle else 'mm'}]")
    ax.set_ylabel("force [N]" if reference_force != 1.0 else "load factor (× reference load)")
    ax.grid(alpha=0.3)
    if label:
        ax.legend(fontsize="small")
    return ax.figure


def animate(model, solution, path, *, fps: int = 8, scale: float = 1.0, loads=None, dpi: int = 100):
    """Write the solution's path as an animation, one frame per state: a ``.gif`` (Pillow,
    installed with matplotlib) or any format of an installed matplotlib movie writer (e.g.
    ``.mp4`` with ffmpeg). Returns the path."""
    from ._mpl import require_matplotlib

    require_matplotlib()
    from matplotlib.animation import FuncAnimation, PillowWriter

    fig = plot(model, solution, loads=loads, scale=scale, state=0)
    ax = fig.axes[0]
    m = _model_of(model)
    nodes = np.asarray(m.nodes, dtype=float)
    elements = np.asarray(m.elements, dtype=int)
    states = np.asarray(solution.states, dtype=float)
    every = np.vstack([nodes + scale * st[:, :2] for st in states]) * _MM
    ax.update_datalim(every)
    ax.autoscale_view()
    deformed = next(c for c in ax.collections if c.get_label() == "deformed")
    title = ax.set_title("")

    def frame(k):
        deformed.set_segments(list((nodes + scale * states[k][:, :2])[elements] * _MM))
        title.set_text(f"state {k}: load factor {float(solution.load_factors[k]):.4g}")
        return deformed, title

    anim = FuncAnimation(fig, frame, frames=len(states), blit=False)
    path = str(path)
    if path.endswith(".gif"):
        anim.save(path, writer=PillowWriter(fps=fps), dpi=dpi)
    else:
        anim.save(path, fps=fps, dpi=dpi)
    return path
