"""The figure of docs/export.md: python docs/make_export_figure.py

Writes docs/export_outline.png: the outline that finray_rs.cad.outline computes (what the DXF,
SVG and STL files hold) over the beam model's centerlines, for the default FinRay with 1.5 mm
members and for a JointFinRay with 2.5 mm sides, 1 mm ribs inclined by 15 deg; x, y in mm.
"""

from __future__ import annotations

import os

import numpy as np

import finray_rs as fr
from finray_rs import cad

HERE = os.path.dirname(os.path.abspath(__file__))


def export_figure():
    """The two outlines as a matplotlib Figure."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.collections import LineCollection
    from matplotlib.figure import Figure
    from matplotlib.patches import PathPatch
    from matplotlib.path import Path

    fingers = [("FinRay(h=1.5 mm)", fr.FinRay(h=0.0015)),
               ("JointFinRay: sides 2.5 mm, ribs 1 mm, 15°",
                fr.JointFinRay(h={"contact": 0.0025, "back": 0.0025, "ribs": 0.001}, inclination_deg=15))]
    fig = Figure(figsize=(7.6, 5.6), layout="constrained")
    FigureCanvasAgg(fig)
    for ax, (title, finger) in zip(fig.subplots(1, 2), fingers):
        shape = cad.outline(finger)
        for ext, holes in shape.polygons:
            rings = [np.vstack([r, r[:1]]) * 1e3 for r in (ext, *holes)]
            codes = np.concatenate([[Path.MOVETO] + [Path.LINETO] * (len(r) - 2) + [Path.CLOSEPOLY] for r in rings])
            ax.add_patch(PathPatch(Path(np.vstack(rings), codes), facecolor="#b8c8d8", edgecolor="black", lw=0.8,
                                   label="outline (DXF, SVG; STL extruded by b)"))
        segs = finger.nodes[finger.elements] * 1e3
        ax.add_collection(LineCollection(segs, colors="tab:red", linewidths=0.6, label="beam centerlines"))
        ax.set_title(f"{title}\narea {shape.area * 1e6:.1f} mm², {len(shape.polygons[0][1])} holes", fontsize=9)
        ax.set_aspect("equal")
        ax.autoscale_view()
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("y [mm]")
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(handles[-2:], labels[-2:], loc="outside lower center", ncols=2, fontsize=8)
    return fig


if __name__ == "__main__":
    path = os.path.join(HERE, "export_outline.png")
    export_figure().savefig(path, dpi=110)
    print(f"wrote {path}")
