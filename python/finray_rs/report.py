"""The design-study report: Markdown tables in the paper's layout, CSVs of every number, and
figures (deformed shapes per study, force–displacement curves, a stiffness summary)."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

__all__ = ["write_report"]


def _fmt_mm(v) -> str:
    return "N.A." if v is None else f"{v * 1e3:.3f}"


def _row_stats(values_mm):
    vals = [v for v in values_mm if v is not None]
    if not vals:
        return None, None
    return float(np.mean(vals)), float(np.std(vals))  # population SD, as the paper's tables


def _with_error(value, error, tolerance, scale=1e3, decimals=3) -> str:
    """``value ± error`` (scaled) when the result carries error estimates."""
    from .accuracy_tables import cell

    return cell(value, error, tolerance, scale=scale, decimals=decimals)


def _design_table(res: dict) -> list[str]:
    forces = res["forces"]
    errs = res.get("errors")
    head = "| node | " + " | ".join(f"|d| [mm] at {f:g} N" for f in forces) + " | mean [mm] | SD [mm] |"
    lines = [head, "|" + "---|" * (len(forces) + 3)]
    for i in sorted(res["displacement"], key=int):
        row = res["displacement"][i]
        mean, sd = _row_stats([None if v is None else v * 1e3 for v in row])
        if errs is None:
            stats = "N.A. | N.A." if mean is None else f"{mean:.3f} | {sd:.3f}"
            cells = [_fmt_mm(v) for v in row]
        else:
            # per-cell estimates; the mean's error is at most their mean, the SD's at most their max
            e = [x for v, x in zip(row, errs["displacement"][i]) if v is not None]
            t = res["targets"][0]
            cells = [_with_error(v, x, math.inf if v is None else t * v) for v, x in zip(row, errs["displacement"][i])]
            stats = "N.A. | N.A." if mean is None else (
                _with_error(mean / 1e3, float(np.mean(e)), t * mean / 1e3) + " | "
                + _with_error(sd / 1e3, float(np.max(e)), math.inf))
        lines.append(f"| {i} | " + " | ".join(cells) + f" | {stats} |")
    return lines


def _stiffness_table(studies: dict, results: dict) -> list[str]:
    kmax = max(r["n_crossbeams"] for rs in results.values() for r in rs)
    lines = ["| study | design | " + " | ".join(f"node {i} [N/mm]" for i in range(1, kmax + 1)) + " |",
             "|" + "---|" * (kmax + 2)]
    for study, variants in studies.items():
        for (label, _), res in zip(variants, results[study]):
            cells = []
            for i in range(1, kmax + 1):
                s = res["stiffness"].get(i)
                errs = res.get("errors")
                text = ("N.A." if s is None else f"{s / 1e3:.3f}") if errs is None or s is None else _with_error(
                    s, errs["stiffness"][i], res["targets"][0] * s, scale=1e-3)
                cells.append("" if i > res["n_crossbeams"] else text)
            lines.append(f"| {study} | {label} | " + " | ".join(cells) + " |")
    return lines


def _allowable_table(studies: dict, results: dict) -> list[str]:
    rows = []
    for study, variants in studies.items():
        for (label, _), res in zip(variants, results[study]):
            if "allowable" not in res:
                continue
            cells = []
            errs = res.get("errors")
            t_f = res["targets"][1] if errs else None

            def force(v, e):
                return f"{v:.3f}" if errs is None else _with_error(v, e, t_f * v, scale=1.0)

            for i in range(1, res["n_crossbeams"] + 1):
                a = res["allowable"][i]
                e = errs["allowable"][i] if errs else None
                cells.append(f"none up to |d| = {a['searched_to'] * 1e3:.0f} mm" if a["force"] is None
                             else f"{force(a['force'], e)} ({a['kind']}, |d| {a['displacement'] * 1e3:.1f} mm)")
            d = res.get("design_allowable")
            summary = "none found" if d is None else (
                f"**{force(d['force'], errs['design_allowable'] if errs else None)}** at node {d['node']}")
            rows.append(f"| {study} | {label} | {summary} | " + " | ".join(cells) + " |")
    if not rows:
        return []
    kmax = max(r["n_crossbeams"] for rs in results.values() for r in rs)
    return ["| study | design | finger [N] | " + " | ".join(f"node {i}: F [N] (kind, |d| [mm] there)" for i in range(1, kmax + 1)) + " |",
            "|" + "---|" * (kmax + 3), *rows]


_COLORS = ["#440154", "#31688e", "#35b779", "#b5de2b", "#fde725"]
_MARKERS = ["o", "s", "^", "D", "v"]


def _new_figure(**kwargs):
    from ._mpl import require_matplotlib

    require_matplotlib()
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(layout="constrained", **kwargs)
    FigureCanvasAgg(fig)
    return fig


def shapes_figure(study: str, variants, rs, shape_node: int):
    """Deformed shapes of one study's designs (x, y [mm]) under each force at ``shape_node``."""
    fig = _new_figure(figsize=(3.2 * len(rs), 4.4))
    axes = fig.subplots(1, len(rs), sharey=True, squeeze=False)[0]
    for ax, (label, _), res in zip(axes, variants, rs):
        nodes = np.array(res["nodes"]) * 1e3
        el = np.array(res["elements"])
        ax.plot(nodes[el][..., 0].T, nodes[el][..., 1].T, color="0.75", lw=0.8)
        for f, pos, c in zip(res["forces"], res["shapes"], _COLORS):
            if pos is None:
                continue
            seg = (np.array(pos) * 1e3)[el]
            ax.plot(seg[..., 0].T, seg[..., 1].T, color=c, lw=1.2)
        ax.set_title(f"{study}: {label}", fontsize="medium")
        ax.set_aspect("equal")
        ax.set_xlabel("x [mm]")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("y [mm]")
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color="0.75", lw=0.8, label="undeformed")]
    handles += [Line2D([], [], color=c, lw=1.2, label=f"{f:g} N")
                for f, c in zip(rs[0]["forces"], _COLORS)]
    fig.legend(handles=handles, loc="outside lower center", ncol=len(handles), frameon=False,
               title=f"dead force F along +x at node {shape_node}", fontsize="small")
    return fig


def force_displacement_figure(studies: dict, results: dict, shape_node: int):
    """F [N, log scale] against |d| [mm] at ``shape_node`` per design: the arc-length path of the
    maximum-allowable-force search up to its critical point (marked ×), or to the search limit
    when there is none (marked ○); without that search, the load-control path. The band is the
    study's force range."""
    from .figures import readable_log_axis

    fig = _new_figure(figsize=(4.0 * len(studies), 4.2))
    axes = fig.subplots(1, len(studies), squeeze=False)[0]
    any_path = False
    for ax, (study, variants) in zip(axes, studies.items()):
        forces_all = []
        for (label, _), res, c in zip(variants, results[study], _COLORS):
            path = res.get("path", {}).get(shape_node) or res.get("path", {}).get(str(shape_node))
            curve = path or res["curve"].get(shape_node)
            if not curve:
                continue
            f, d = np.array(curve).T
            keep = f > 0
            f, d = f[keep], d[keep]
            forces_all += list(f)
            a = res.get("allowable", {}).get(shape_node) or res.get("allowable", {}).get(str(shape_node))
            end = ""
            if path:
                any_path = True
                if a and a["force"] is not None:
                    ax.plot(a["displacement"] * 1e3, a["force"], "x", ms=9, mew=2, color=c, zorder=5)
                    end = f" (× {a['force']:.2f} N)"
                else:
                    ax.plot(d[-1] * 1e3, f[-1], "o", ms=6, mfc="white", mec=c, zorder=5)
                    end = " (no critical point)"
            ax.plot(d * 1e3, f, "-", lw=1.4, color=c, label=label + end)
        fs = results[study][0]["forces"]
        ax.axhspan(min(fs), max(fs), color="0.85", zorder=0, lw=0)
        readable_log_axis(ax, forces_all + list(fs))
        ax.set_title(study, fontsize="medium")
        ax.set_xlabel(f"|d| at node {shape_node} [mm]")
        ax.set_ylabel(f"F at node {shape_node} [N]")
        ax.grid(alpha=0.3, which="major")
        ax.legend(fontsize=7, loc="upper left")
    if any_path:
        fig.suptitle("paths traced by arc length to the first critical point (× = maximum allowable force "
                     "at this node) or to the search limit (○); grey band: the study's forces",
                     fontsize="small")
    return fig


def summary_figure(studies: dict, results: dict, shape_node: int):
    """Secant stiffness [N/mm] at ``shape_node`` against the finger's maximum allowable force
    [N] per design (colour = study, marker = variant, legend outside the axes); a bar chart of
    the stiffness when no allowable force was computed."""
    fig = _new_figure(figsize=(8.0, 4.6))
    ax = fig.subplots()
    has_allowable = any(res.get("design_allowable") for rs in results.values() for res in rs)
    if has_allowable:
        for (study, variants), c in zip(studies.items(), _COLORS):
            for (label, _), res, m in zip(variants, results[study], _MARKERS):
                s = res["stiffness"].get(shape_node)
                a = res.get("design_allowable")
                if s is None or not a:
                    continue
                ax.scatter(s / 1e3, a["force"], color=c, marker=m, s=40, label=f"{study}: {label}")
        ax.set_xlabel(f"secant stiffness at node {shape_node} [N/mm]")
        ax.set_ylabel("max. allowable force\nof the finger [N]")
        ax.set_title("stiffness against maximum allowable force (weakest node) per design", fontsize="medium")
        fig.legend(loc="outside right upper", fontsize=7, frameon=False, title="colour: study", title_fontsize=7)
    else:
        labels, values = [], []
        for study, variants in studies.items():
            for (label, _), res in zip(variants, results[study]):
                labels.append(f"{study}: {label}")
                values.append((res["stiffness"].get(shape_node) or 0.0) / 1e3)
        ax.barh(labels, values, color="#31688e")
        ax.invert_yaxis()
        ax.set_xlabel(f"secant stiffness at node {shape_node} [N/mm]")
        ax.set_title("stiffness per design", fontsize="medium")
    ax.grid(alpha=0.3)
    return fig


def _figures(studies: dict, results: dict, out: Path, shape_node: int) -> list[str]:
    written = []
    for study, variants in studies.items():
        fig = shapes_figure(study, variants, results[study], shape_node)
        path = out / f"shapes_{study.replace(' ', '_')}.png"
        fig.savefig(path, dpi=120)
        written.append(path.name)
    for name, fig in (("force_displacement.png", force_displacement_figure(studies, results, shape_node)),
                      ("summary.png", summary_figure(studies, results, shape_node))):
        fig.savefig(out / name, dpi=120)
        written.append(name)
    return written


def write_report(studies: dict, results: dict, out_dir, *, title="Fin-Ray design study",
                 settings: str = "", shape_node: int = 2, figures: bool = True) -> Path:
    """Write ``report.md``, ``displacements.csv``, ``stiffness.csv`` (and figures) to out_dir.

    Args:
        studies: {study: [(label, params), ...]} as from :func:`finray_rs.study.paper_studies`.
        results: {study: [evaluate_design result, ...]} in the same order.
    Returns the path of report.md.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "displacements.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["study", "design", "node", "force_N", "u_mm", "w_mm", "d_mm"])
        for study, variants in studies.items():
            for (label, _), res in zip(variants, results[study]):
                for i in sorted(res["displacement"], key=int):
                    for f, d, uw in zip(res["forces"], res["displacement"][i], res["uw"][i]):
                        if d is None:
                            w.writerow([study, label, i, f, "", "", ""])
                        else:
                            w.writerow([study, label, i, f, f"{uw[0]*1e3:.6f}", f"{uw[1]*1e3:.6f}", f"{d*1e3:.6f}"])
    with open(out / "stiffness.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["study", "design", "node", "secant_stiffness_N_per_mm"])
        for study, variants in studies.items():
            for (label, _), res in zip(variants, results[study]):
                for i, s in sorted(res["stiffness"].items(), key=lambda kv: int(kv[0])):
                    w.writerow([study, label, i, "" if s is None else f"{s / 1e3:.6g}"])
    lines = [f"# {title}", ""]
    if settings:
        lines += [settings, ""]
    lines += ["Displacement magnitude |d| [mm] of the loaded contact junction (node i) under a dead force",
              "F along +x at that node, in the layout of the paper's tables; mean and population SD over the",
              "forces of each row. N.A.: the solve failed (the load is past a limit point).", ""]
    for study, variants in studies.items():
        lines += [f"## {study}", ""]
        for (label, _), res in zip(variants, results[study]):
            lines += [f"### {study}: {label}", "", *_design_table(res), ""]
            for key, msg in sorted(res["failures"].items()):
                i, fi = key.split(",")
                lines.append(f"- N.A. at node {i}, {res['forces'][int(fi)]:g} N: {msg.splitlines()[0][:300]}")
            if res["failures"]:
                lines.append("")
    lines += ["## Stiffness", "", "Secant stiffness F/|d| [N/mm] at the smallest force, per loaded node.", "",
              *_stiffness_table(studies, results), ""]
    allow = _allowable_table(studies, results)
    if allow:
        lines += ["## Maximum allowable force", "",
                  "The first critical point (limit point or bifurcation) on the equilibrium path of a growing",
                  "dead force at each node, found by arc-length path following (docs/scenes.md §1), with the",
                  "displacement magnitude there; 'none up to d': no critical point before the node moved that far.",
                  "The finger's value is the smallest over its nodes.", "", *allow, ""]
    if figures:
        names = _figures(studies, results, out, shape_node)
        lines += ["## Figures", ""] + [f"![{n}]({n})" for n in names] + [""]
    total = sum(r["seconds"] for rs in results.values() for r in rs)
    iters = sum(r["iterations"] for rs in results.values() for r in rs)
    lines += [f"Solve time {total:.2f} s in all ({iters} Newton iterations)."]
    path = out / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path
