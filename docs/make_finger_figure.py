"""The figure of docs/scenes.md: python docs/make_finger_figure.py

Writes docs/finger_junctions.png: the default Fin-Ray finger (finray_rs.FinRay(), the
library's own geometry and mesh) with its numbered junctions C0..Ck (contact side), B0..Bk
(back side) and the tip T, the clamped base, the frame and the load convention (a dead
force F along +x at Ci).
"""

from __future__ import annotations

import os

import numpy as np

import finray_rs as fr

HERE = os.path.dirname(os.path.abspath(__file__))


def finger_figure(finger=None):
    """The annotated finger as a matplotlib Figure (x, y in mm)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.collections import LineCollection
    from matplotlib.figure import Figure

    finger = fr.FinRay() if finger is None else finger
    mm = 1e3
    nodes = finger.nodes * mm
    fig = Figure(figsize=(5.4, 6.2), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    member = np.minimum(np.asarray(finger.member), 2)  # 0 contact side, 1 back side, >= 2 a rib
    colors = {0: "#31688e", 1: "#35b779", 2: "#b5432b"}
    names = {0: "contact side", 1: "back side", 2: "ribs (crossbeams)"}
    for code in (0, 1, 2):
        segs = nodes[finger.elements[member == code]]
        ax.add_collection(LineCollection(segs, colors=colors.get(code, "0.3"), linewidths=2.0,
                                         label=names.get(code, f"member {code}")))
    mesh = nodes[np.unique(finger.elements)]
    ax.plot(mesh[:, 0], mesh[:, 1], ".", color="0.35", ms=3, label="mesh nodes")
    k = finger.n_crossbeams
    for i, n in enumerate(finger.contact_junctions[: k + 1]):
        x, y = nodes[n]
        ax.plot(x, y, "o", color="#31688e", ms=6, zorder=5)
        ax.annotate(f"C{i}", (x, y), xytext=(4, 3), textcoords="offset points", ha="left", va="bottom")
    for i, n in enumerate(finger.back_junctions[: k + 1]):
        x, y = nodes[n]
        ax.plot(x, y, "o", color="#35b779", ms=6, zorder=5)
        ax.annotate(f"B{i}", (x, y), xytext=(6, 3), textcoords="offset points", ha="left", va="bottom")
    tx, ty = nodes[finger.tip]
    ax.plot(tx, ty, "o", color="black", ms=6, zorder=5)
    ax.annotate("T", (tx, ty), xytext=(0, 8), textcoords="offset points", ha="center", va="bottom")
    # the load convention: F along +x at C2
    cx, cy = nodes[finger.node(2)]
    ax.annotate("", xy=(cx, cy), xytext=(cx - 16, cy),
                arrowprops=dict(arrowstyle="-|>", color="black", lw=1.6, shrinkB=4))
    ax.annotate("F at node 2\n(along +x)", (cx - 16, cy), xytext=(0, 5), textcoords="offset points",
                ha="left", va="bottom", fontsize="small")
    # clamped base
    w = finger.width * mm
    ax.plot([-6, w + 6], [0, 0], color="0.2", lw=1.4)
    for xa in np.linspace(-4, w + 6, 14):
        ax.plot([xa, xa - 3], [0, -3], color="0.2", lw=0.7)
    ax.text(w / 2, -5, "clamped base (C0, B0)", ha="center", va="top", fontsize="small")
    ax.set_aspect("equal")
    ax.set_xlim(-22, w + 14)
    ax.set_ylim(-12, finger.height * mm + 8)
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_title(f"default finger: H = {finger.height * mm:g} mm, W = {w:g} mm, k = {k}", fontsize="medium")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize="small", framealpha=0.95)
    return fig


def main(out=os.path.join(HERE, "finger_junctions.png")) -> str:
    finger_figure().savefig(out, dpi=130)
    return out


if __name__ == "__main__":
    print(main())
