"""The Fin-Ray finger as a solid: the union of its member strips, meshed by gmsh.

Every member segment (contact side and back side between neighbouring junctions, every rib
from Cj to Bj) becomes the rectangle of its centerline ± h/2 (h the member's thickness);
gmsh's OpenCASCADE kernel fuses them (the overlaps at the junctions and the wedge at the
tip are whatever the union gives) and the result is cut at the base plane y = 0, where the
finger is clamped. Meshed with 6-node (P2) triangles of target size ``size``.

Needs the optional ``gmsh`` package (``pip install .[validation]``).
"""

from __future__ import annotations

import numpy as np

from .fem import Mesh

__all__ = ["finger_segments", "mesh_polygons", "mesh_finger", "mesh_strip"]


def finger_segments(finger) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """Centerline segments (P, Q, h) [m] of a :class:`finray_rs.FinRay`, one per member segment.

    The two base segments are extended below y = 0 (cut away again by the base plane).
    """
    nodes = finger.nodes
    cj, bj = finger.contact_junctions, finger.back_junctions
    h: dict[int, float] = {int(m): 0.0 for m in np.unique(finger.member)}
    for m in h:
        e = np.flatnonzero(finger.member == m)[0]
        # I = b h³ / 12, A = b h  ->  h = sqrt(12 I / A)
        h[m] = float(np.sqrt(12.0 * finger.I[e] / finger.A[e]))
    segs = []
    for a, c in zip(cj[:-1], cj[1:]):
        segs.append((nodes[a], nodes[c], h[0]))
    for a, c in zip(bj[:-1], bj[1:]):
        segs.append((nodes[a], nodes[c], h[1]))
    for j in range(1, finger.n_crossbeams + 1):
        segs.append((nodes[cj[j]], nodes[bj[j]], h[1 + j]))
    # the two base segments reach below y = 0, so that the cut at the base plane leaves a
    # full-width clamped edge (a slanted strip ending square at B0 would be clamped on
    # half its width only)
    for k in (0, len(cj) - 1):
        p, q, hh = segs[k]
        d = (q - p) / np.linalg.norm(q - p)
        ext = hh * (1.0 + abs(d[0]) / d[1])
        segs[k] = (p - ext * d, q, hh)
    return segs


def _rectangle(occ, p, q, h):
    d = (q - p) / np.linalg.norm(q - p)
    n = np.array([-d[1], d[0]]) * h / 2
    pts = [p - n, q - n, q + n, p + n]
    tags = [occ.addPoint(x[0], x[1], 0.0) for x in pts]
    lines = [occ.addLine(tags[i], tags[(i + 1) % 4]) for i in range(4)]
    loop = occ.addCurveLoop(lines)
    return occ.addPlaneSurface([loop])


def mesh_polygons(segments, size: float, *, cut_below: float | None = 0.0, extent: float = 1.0) -> Mesh:
    """Union of the strips of ``segments`` [(P, Q, h)], cut at y = ``cut_below``; P2 mesh.

    ``size`` [m] is the target element size (gmsh Mesh.MeshSizeMin/Max).
    """
    import gmsh  # optional dependency

    gmsh.initialize()
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("finger")
        occ = gmsh.model.occ
        surfs = [_rectangle(occ, np.asarray(p, float), np.asarray(q, float), h) for p, q, h in segments]
        if len(surfs) > 1:
            out, _ = occ.fuse([(2, surfs[0])], [(2, s) for s in surfs[1:]])
        else:
            out = [(2, surfs[0])]
        if cut_below is not None:
            box = occ.addRectangle(-extent, cut_below, 0.0, 2 * extent, extent)
            out, _ = occ.intersect(out, [(2, box)])
        occ.synchronize()
        gmsh.option.setNumber("Mesh.MeshSizeMin", size)
        gmsh.option.setNumber("Mesh.MeshSizeMax", size)
        gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
        gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
        gmsh.option.setNumber("Mesh.ElementOrder", 2)
        gmsh.option.setNumber("Mesh.SecondOrderLinear", 1)
        gmsh.model.mesh.generate(2)
        tags, coords, _ = gmsh.model.mesh.getNodes()
        etags, enodes = gmsh.model.mesh.getElementsByType(9)  # 6-node triangles
        order = np.argsort(tags)
        pts = coords.reshape(-1, 3)[order, :2]
        tri = np.searchsorted(tags[order], enodes).reshape(-1, 6)
        # drop nodes not used by any triangle (geometry points and the like)
        used = np.unique(tri)
        remap = -np.ones(len(pts), dtype=np.int64)
        remap[used] = np.arange(len(used))
        info = {
            "gmsh": gmsh.__version__,
            "element": "P2 triangle (6-node)",
            "size": float(size),
            "n_triangles": int(len(tri)),
            "n_nodes": int(len(used)),
        }
        return Mesh(pts[used], remap[tri], info=info)
    finally:
        gmsh.finalize()


def mesh_finger(finger, size: float) -> Mesh:
    """P2 mesh [m] of the solid finger of :class:`finray_rs.FinRay` ``finger``."""
    extent = 4.0 * max(finger.height, finger.width)
    return mesh_polygons(finger_segments(finger), size, cut_below=0.0, extent=extent)


def mesh_strip(length: float, h: float, size: float) -> Mesh:
    """P2 gmsh mesh of the strip [0, length] × [−h/2, h/2] (for verification)."""
    return mesh_polygons([(np.array([0.0, 0.0]), np.array([length, 0.0]), h)], size, cut_below=None)
