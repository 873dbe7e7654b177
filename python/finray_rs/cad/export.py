"""Files to print or machine a finger from, in millimetres: its outline as DXF and SVG, and the
solid extruded by the members' width b as STL.

* DXF (ezdxf; ``$INSUNITS`` = mm): layer ``OUTLINE``, one closed polyline per ring (the outer
  boundary and each hole); layers ``CENTERLINE_<h>mm``, one LINE per element, grouped by the
  member thickness h (the drawing :func:`finray_rs.cad.model_from_dxf` reads back); points on
  layers ``CLAMPED``, ``PINNED``, ``ROLLER_X``, ``ROLLER_Y`` at the supports.
* SVG: one path ``outline`` (even-odd fill) of every ring, the centerlines as one group
  ``CENTERLINE_<h>mm`` (a path) per member thickness and the supports as circles in groups
  ``CLAMPED``, ``PINNED``, ``ROLLER_X``, ``ROLLER_Y`` (the drawing
  :func:`finray_rs.cad.model_from_svg` reads back), in mm (``width``/``height`` in mm; path
  coordinates are the model's (x, −y) in mm, so the finger stands up in SVG's y-down frame).
* STL (binary, trimesh): the outline extruded from z = 0 to z = b, a closed, consistently
  oriented (watertight) triangle mesh; the faces of the outline are a constrained Delaunay
  triangulation of its vertices (shapely), with no added points.

See :mod:`finray_rs.cad.outline` for what the solid is. Needs the ``cad`` extra.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..errors import GeometryError, ModelError
from ._deps import require
from .outline import SUPPORT_LAYERS, Outline, outline

__all__ = ["to_dxf", "to_svg", "to_stl", "export", "solid_mesh", "FORMATS"]

MM = 1e3  # millimetres per metre

#: File suffixes :func:`export` writes.
FORMATS = (".dxf", ".svg", ".stl")


def _outline_of(obj, **kw) -> Outline:
    return obj if isinstance(obj, Outline) else outline(obj, **kw)


def _layer_name(h: float) -> str:
    return f"CENTERLINE_{round(h * MM, 9):g}mm"


def to_dxf(obj, path, **outline_options) -> Path:
    """Write the outline, centerlines and supports of ``obj`` (a Model, FinRay, JointFinRay or
    an :class:`Outline`) as a DXF in mm (module docstring). ``outline_options``: as
    :func:`finray_rs.cad.outline`. Returns the path."""
    ezdxf = require("ezdxf", "writing DXF")
    units = require("ezdxf.units", "writing DXF")
    out = _outline_of(obj, **outline_options)
    doc = ezdxf.new("R2010", units=units.MM)
    msp = doc.modelspace()
    doc.layers.add("OUTLINE", color=7)
    for ext, holes in out.polygons:
        for ring in [ext, *holes]:
            msp.add_lwpolyline((ring * MM).tolist(), format="xy", close=True, dxfattribs={"layer": "OUTLINE"})
    f = out.frame
    for e, (i, j) in enumerate(f.elements):
        layer = _layer_name(float(f.thickness[e]))
        if layer not in doc.layers:
            doc.layers.add(layer, color=1)
        msp.add_line(tuple(f.nodes[i] * MM), tuple(f.nodes[j] * MM), dxfattribs={"layer": layer})
    for name, mask in SUPPORT_LAYERS.items():
        for node in np.flatnonzero(np.all(f.supports == np.array(mask), axis=1)):
            if name not in doc.layers:
                doc.layers.add(name, color=3)
            msp.add_point(tuple(f.nodes[node] * MM), dxfattribs={"layer": name})
    path = Path(path)
    try:
        doc.saveas(path)
    except OSError as exc:
        raise OSError(f"cannot write {path}: {exc.strerror or exc}") from None
    return path


def _svg_path(rings) -> str:
    return " ".join("M " + " L ".join(f"{x * MM:.9f},{-y * MM:.9f}" for x, y in ring) + " Z" for ring in rings)


def to_svg(obj, path, *, margin: float = 0.002, **outline_options) -> Path:
    """Write the outline of ``obj`` as an SVG in mm (module docstring), with ``margin`` [m]
    around it. Path coordinates are the model's (x, −y) in mm (SVG's y points down), so a
    point of the drawing is a point of the model. Returns the path."""
    out = _outline_of(obj, **outline_options)
    x0, y0, x1, y1 = out.bounds()
    x0, y0, x1, y1 = x0 - margin, y0 - margin, x1 + margin, y1 + margin
    w, h = (x1 - x0) * MM, (y1 - y0) * MM
    rings = [r for ext, holes in out.polygons for r in (ext, *holes)]
    f = out.frame
    by_layer: dict[str, list[str]] = {}
    for e, (i, j) in enumerate(f.elements):
        by_layer.setdefault(_layer_name(float(f.thickness[e])), []).append(
            f"M {f.nodes[i, 0] * MM:.9f},{-f.nodes[i, 1] * MM:.9f} L {f.nodes[j, 0] * MM:.9f},{-f.nodes[j, 1] * MM:.9f}")
    centerlines = "".join(f'  <g id="{layer}"><path fill="none" stroke="red" stroke-width="0.05" '
                          f'd="{" ".join(d)}"/></g>\n' for layer, d in by_layer.items())
    marks = ""
    for name, mask in SUPPORT_LAYERS.items():
        nodes = np.flatnonzero(np.all(f.supports == np.array(mask), axis=1))
        if len(nodes):
            marks += f'  <g id="{name}" fill="green">' + "".join(
                f'<circle cx="{f.nodes[k, 0] * MM:.9f}" cy="{-f.nodes[k, 1] * MM:.9f}" r="0.3"/>' for k in nodes) + "</g>\n"
    text = (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{w:.6f}mm" height="{h:.6f}mm" '
        f'viewBox="{x0 * MM:.9f} {-y1 * MM:.9f} {w:.9f} {h:.9f}">\n'
        "  <title>finray_rs frame: outline, centerlines (a group per thickness) and supports; "
        "coordinates (x, -y) in mm</title>\n"
        f'  <path id="outline" fill="#9ab" stroke="black" stroke-width="0.1" fill-rule="evenodd" '
        f'd="{_svg_path(rings)}"/>\n'
        + centerlines + marks + "</svg>\n")
    path = Path(path)
    path.write_text(text)
    return path


def solid_mesh(obj, *, b: float | None = None, **outline_options):
    """The outline extruded from z = 0 to z = ``b`` [m] (default: the members' common width),
    as (vertices (v, 3) [mm], faces (f, 3) int, outward by the right-hand rule).

    Raises :class:`GeometryError` when the members' widths differ and no ``b`` is given."""
    shapely = require("shapely", "the 3-D solid")
    geometry = require("shapely.geometry", "the 3-D solid")
    out = _outline_of(obj, **outline_options)
    depth = out.width if b is None else float(b)
    if not np.isfinite(depth) or depth <= 0:
        raise ModelError(f"b (the extrusion depth) must be a positive number [m], got {b!r}")
    verts: list = []
    index: dict = {}

    def vid(p) -> int:
        key = (float(p[0]), float(p[1]))
        if key not in index:
            index[key] = len(verts)
            verts.append(key)
        return index[key]

    tris, walls = [], []
    for ext, holes in out.polygons:
        poly = geometry.Polygon(ext, holes)
        for ring in [ext, *holes]:
            ids = [vid(p) for p in ring]
            walls += [(ids[k], ids[(k + 1) % len(ids)]) for k in range(len(ids))]
        for tri in shapely.constrained_delaunay_triangles(poly).geoms:
            c = np.asarray(tri.exterior.coords)[:3]
            ids = [vid(p) for p in c]
            if len(set(ids)) < 3:
                raise GeometryError("the triangulation of the outline added a point or a degenerate triangle")
            area2 = (c[1, 0] - c[0, 0]) * (c[2, 1] - c[0, 1]) - (c[2, 0] - c[0, 0]) * (c[1, 1] - c[0, 1])
            tris.append(ids if area2 > 0 else [ids[0], ids[2], ids[1]])
    n = len(verts)
    xy = np.asarray(verts) * MM
    vertices = np.vstack([np.column_stack([xy, np.zeros(n)]), np.column_stack([xy, np.full(n, depth * MM)])])
    t = np.asarray(tris, dtype=np.int64)
    w = np.asarray(walls, dtype=np.int64)
    faces = np.vstack([
        t[:, ::-1],                                     # bottom, facing -z
        t + n,                                          # top, facing +z
        np.column_stack([w[:, 0], w[:, 1], w[:, 1] + n]),   # walls: rings are ccw (holes cw), so
        np.column_stack([w[:, 0], w[:, 1] + n, w[:, 0] + n]),  # a -> b -> b' faces outward
    ])
    return vertices, faces


def to_stl(obj, path, *, b: float | None = None, **outline_options) -> Path:
    """Write the solid of ``obj`` extruded by ``b`` [m] (default: the members' width) as a
    binary STL in mm (:func:`solid_mesh`). Returns the path."""
    trimesh = require("trimesh", "writing STL")
    vertices, faces = solid_mesh(obj, b=b, **outline_options)
    mesh = trimesh.Trimesh(vertices=vertices, faces=faces, process=False)
    path = Path(path)
    try:
        mesh.export(path, file_type="stl")
    except OSError as exc:
        raise OSError(f"cannot write {path}: {exc.strerror or exc}") from None
    return path


def export(obj, *paths, b: float | None = None, **outline_options) -> list[Path]:
    """Write ``obj`` to each of ``paths``, the format by the suffix (.dxf, .svg, .stl; module
    docstring). The outline is computed once. Returns the paths."""
    for p in paths:
        if Path(p).suffix.lower() not in FORMATS:
            raise ModelError(f"{os.fspath(p)}: unknown format {Path(p).suffix!r}; use one of {', '.join(FORMATS)}")
    out = _outline_of(obj, **outline_options)
    written = []
    for p in paths:
        suffix = Path(p).suffix.lower()
        if suffix == ".dxf":
            written.append(to_dxf(out, p))
        elif suffix == ".svg":
            written.append(to_svg(out, p))
        else:
            written.append(to_stl(out, p, b=b))
    return written
