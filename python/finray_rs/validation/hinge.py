"""The simple (pinned) connection as a printed living hinge: the continuum finger whose ribs
end in necks of reduced thickness, against the beam models' pinned rib ends.

A pin is not a union of strips, so the continuum of :mod:`.geometry` has no simple
connection. A printed finger gets one by a living hinge: at each rib end the rib narrows to a
neck of thickness t (< h) over a free length g between the side's inner face and the rib's
full section. The neck bends with the rotational stiffness of a short beam, k ≈ E b t³ / (12 g),
which vanishes as t → 0 (t³), so the necked continuum tends to the pinned joint as the neck
thins; :func:`hinge_table` measures how fast, at every contact junction and the tip.

Geometry (:func:`hinge_segments`): every rib segment Cj–Bj of thickness h becomes a neck
strip of thickness t from the junction to the point g past the side's inner face (the rib's
centerline leaves the side's strip at h_side / (2 sin γ), γ the angle between the
centerlines), the rib's full strip between its two necks, and the second neck. The sides are
unchanged. Meshed with P2 triangles: ``size`` away from the necks and ``size_neck`` in a box
around each neck (gmsh Box fields), so that the neck has several elements through its
thickness without refining the whole finger.

Command: ``python -m finray_rs.validation hinge`` (needs gmsh; several minutes).
"""

from __future__ import annotations

import time

import numpy as np

from .fem import Mesh
from .geometry import finger_segments

__all__ = ["hinge_segments", "mesh_hinged_finger", "hinge_table", "NECKS", "NECK_GAP"]

#: Neck thicknesses t [m] of the table (h = 1 mm ribs: t/h = 0.5, 0.35, 0.25).
NECKS = (0.5e-3, 0.35e-3, 0.25e-3)
#: Free length g of a neck between the side's inner face and the rib's full section [m].
NECK_GAP = 1.0e-3


def hinge_segments(finger, neck: float, gap: float = NECK_GAP):
    """(segments [(P, Q, h)] of the solid, neck boxes [(center (2,), half extent [m])]):
    :func:`.geometry.finger_segments` with every rib replaced by neck, rib, neck."""
    segs = finger_segments(finger)
    k = finger.n_crossbeams
    n_side = 2 * (k + 1)
    sides, ribs = segs[:n_side], segs[n_side:]
    h_contact, h_back = segs[0][2], segs[k + 1][2]
    out, boxes = list(sides), []
    for p, q, h in ribs:
        p, q = np.asarray(p, float), np.asarray(q, float)
        L = float(np.linalg.norm(q - p))
        d = (q - p) / L
        ends = []
        for side_dir, h_side in ((sides[0][1] - sides[0][0], h_contact), (sides[k + 1][1] - sides[k + 1][0], h_back)):
            t = side_dir / np.linalg.norm(side_dir)
            sin_g = abs(d[0] * t[1] - d[1] * t[0])
            ends.append(h_side / (2.0 * sin_g) + gap)
        a, b = p + ends[0] * d, q - ends[1] * d
        if ends[0] + ends[1] >= 0.9 * L:
            raise ValueError(f"necks of {ends[0]:.3g} + {ends[1]:.3g} m leave no rib of a {L:.3g} m segment")
        out += [(p, a, neck), (a, b, h), (b, q, neck)]
        for c, e in ((p, a), (b, q)):
            boxes.append((0.5 * (c + e), 0.5 * float(np.linalg.norm(e - c)) + h))
    return out, boxes


def mesh_hinged_finger(finger, size: float, neck: float, gap: float = NECK_GAP, size_neck: float | None = None) -> Mesh:
    """P2 mesh [m] of the finger with necks (:func:`hinge_segments`), cut at y = 0; element
    size ``size`` away from the necks and ``size_neck`` (default t / 3) within a box of one
    rib thickness around each neck."""
    import gmsh  # optional dependency

    from .geometry import _rectangle

    segs, boxes = hinge_segments(finger, neck, gap)
    size_neck = neck / 3.0 if size_neck is None else size_neck
    extent = 4.0 * max(finger.height, finger.width)
    gmsh.initialize()
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("hinged finger")
        occ = gmsh.model.occ
        surfs = [_rectangle(occ, np.asarray(p, float), np.asarray(q, float), h) for p, q, h in segs]
        out, _ = occ.fuse([(2, surfs[0])], [(2, s) for s in surfs[1:]])
        box = occ.addRectangle(-extent, 0.0, 0.0, 2 * extent, extent)
        out, _ = occ.intersect(out, [(2, box)])
        occ.synchronize()
        fields = []
        for c, r in boxes:
            f = gmsh.model.mesh.field.add("Box")
            for key, v in (("VIn", size_neck), ("VOut", size), ("XMin", c[0] - r), ("XMax", c[0] + r),
                           ("YMin", c[1] - r), ("YMax", c[1] + r), ("Thickness", 2 * r)):
                gmsh.model.mesh.field.setNumber(f, key, v)
            fields.append(f)
        fmin = gmsh.model.mesh.field.add("Min")
        gmsh.model.mesh.field.setNumbers(fmin, "FieldsList", fields)
        gmsh.model.mesh.field.setAsBackgroundMesh(fmin)
        gmsh.option.setNumber("Mesh.MeshSizeMin", size_neck)
        gmsh.option.setNumber("Mesh.MeshSizeMax", size)
        gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
        gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
        gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
        gmsh.option.setNumber("Mesh.ElementOrder", 2)
        gmsh.option.setNumber("Mesh.SecondOrderLinear", 1)
        gmsh.model.mesh.generate(2)
        tags, coords, _ = gmsh.model.mesh.getNodes()
        _, enodes = gmsh.model.mesh.getElementsByType(9)
        order = np.argsort(tags)
        pts = coords.reshape(-1, 3)[order, :2]
        tri = np.searchsorted(tags[order], enodes).reshape(-1, 6)
        used = np.unique(tri)
        remap = -np.ones(len(pts), dtype=np.int64)
        remap[used] = np.arange(len(used))
        info = {"gmsh": gmsh.__version__, "element": "P2 triangle (6-node)", "size": float(size),
                "size_neck": float(size_neck), "neck": float(neck), "gap": float(gap),
                "n_triangles": int(len(tri)), "n_nodes": int(len(used))}
        return Mesh(pts[used], remap[tri], info=info)
    finally:
        gmsh.finalize()


def hinge_table(necks=NECKS, *, gap: float = NECK_GAP, size: float = 2.5e-4, node: int = 2,
                forces=(0.2, 0.4), params: dict | None = None, log=print) -> list[str]:
    """Markdown: the beam models with the simple connection (pinned rib ends; 32 elements per
    segment) against the necked continuum at C1..Ck and T, per neck thickness, loaded at
    ``node``: signed error of |d| (%, + = the beam too compliant), and the rigid-connection
    joint model for comparison (the neck's other limit, t → h)."""
    from ..joints import build_finger
    from .continuum import solve_scene

    params = dict(params or {})
    beams = {m: build_finger(m, {**params, "connection": "simple"}, elems_per_segment=32) for m in ("paper", "joint")}
    beams["joint, rigid"] = build_finger("joint", params, elems_per_segment=32)
    k = beams["paper"].n_crossbeams
    labels = [f"C{j}" for j in range(1, k + 1)] + ["T"]
    lines = [f"Loaded at C{node}; necks of free length g = {gap * 1e3:g} mm; continuum P2 of size "
             f"{size * 1e3:g} mm, t/3 in the necks; beams on 32 elements per segment. Cell: signed error "
             "of |d| of the beam model against the necked continuum (%).", "",
             "| neck t [mm] | force [N] | model | " + " | ".join(labels) + " | continuum dofs |",
             "|---|---|---|" + "---|" * (len(labels) + 1)]
    for t in necks:
        t0 = time.perf_counter()
        res = solve_scene(params, size=size, forces=forces, nodes=[node],
                          mesher=lambda f, s, t=t: mesh_hinged_finger(f, s, t, gap))
        log(f"neck {t * 1e3:g} mm: {res['mesh']['n_dofs']} dofs, {time.perf_counter() - t0:.0f} s")
        for j, F in enumerate(forces):
            cont = np.linalg.norm(np.asarray(res["cases"][str(node)][j], float), axis=-1)
            for name, b in beams.items():
                pts = [b.node(i) for i in range(1, k + 1)] + [int(b.tip)]
                d = np.linalg.norm(b.solve(node, float(F)).displacements[pts, :2], axis=-1)
                cells = " | ".join(f"{100 * (x - c) / c:+.1f}" for x, c in zip(d, cont))
                lines.append(f"| {t * 1e3:g} | {F:g} | {name} | {cells} | {res['mesh']['n_dofs']} |")
    return lines


def neck_stiffness(E: float, b: float, t: float, gap: float = NECK_GAP) -> float:
    """Rotational stiffness [N m/rad] of a neck as a short beam, E b t³ / (12 g)."""
    return E * b * t**3 / (12.0 * gap)
