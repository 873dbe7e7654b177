"""The printable shape of a frame: the region its members fill in the plane.

Each element is a rectangle of its in-plane thickness h (h = √(12 I / A), exact for
rectangular sections) centred on its chord, with flat ends at its nodes. At a node where two
or more elements meet, the gaps between their flat ends are filled by the convex hull of the
ends (a bevelled joint: the outer corner of the tip of a Fin-Ray finger is cut straight between
the corners of the two sides). The solid is the union of these pieces. A finger (FinRay,
JointFinRay) stands on its base plane y = 0: members that end on it are continued below it and
the solid is cut flat there, so the printed base is flat.

Lengths in metres here; the files (:mod:`finray_rs.cad.export`) are written in millimetres.
Needs shapely (the ``cad`` extra).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import GeometryError, ModelError
from ..model import Model
from ._deps import require

__all__ = ["Outline", "outline", "frame_of", "GRID", "SUPPORT_LAYERS"]

#: Grid [m] the union snaps its vertices to (robust overlay): 1 nm, far below print
#: resolution and the 1e-6 m to which the tests hold the outline to the model.
GRID = 1e-9

#: Layer of the points that mark each kind of support in a DXF (export and import).
SUPPORT_LAYERS = {"CLAMPED": (True, True, True), "PINNED": (True, True, False),
                  "ROLLER_X": (False, True, False), "ROLLER_Y": (True, False, False)}


@dataclass(frozen=True)
class Frame:
    """What the outline is made from: ``nodes`` (n, 2) [m], ``elements`` (m, 2), member
    ``thickness`` h (m,) [m] and out-of-plane width ``b`` (m,) [m], ``supports`` (n, 3) bool,
    and the ``base`` plane y [m] (a finger's: 0) or None."""

    nodes: np.ndarray
    elements: np.ndarray
    thickness: np.ndarray
    b: np.ndarray
    supports: np.ndarray
    base: float | None


@dataclass(frozen=True)
class Outline:
    """The solid of a frame in the plane.

    Attributes:
        polygons: list of (exterior (k, 2), [holes (k, 2)]) rings [m], not closed (the last
            vertex is not the first again); exteriors counter-clockwise, holes clockwise.
        frame: the :class:`Frame` it was made from.
    """

    polygons: list
    frame: Frame

    @property
    def area(self) -> float:
        """Area [m²] by the shoelace formula (exteriors minus holes)."""
        return float(sum(_shoelace(ext) + sum(_shoelace(h) for h in holes) for ext, holes in self.polygons))

    @property
    def width(self) -> float:
        """The out-of-plane width b [m] of the members, when they all share it (the extrusion
        depth of the 3-D solid); :class:`GeometryError` when they differ."""
        b = self.frame.b
        if np.ptp(b) > 1e-12 * np.max(b):
            raise GeometryError(f"the members' out-of-plane widths b differ ({np.min(b):.6g} .. {np.max(b):.6g} m): "
                                "give the extrusion depth explicitly (b=...)")
        return float(b[0])

    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) [m]."""
        pts = np.vstack([ext for ext, _ in self.polygons])
        return float(pts[:, 0].min()), float(pts[:, 1].min()), float(pts[:, 0].max()), float(pts[:, 1].max())


def _shoelace(ring: np.ndarray) -> float:
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def frame_of(obj, *, thickness=None, base="auto") -> Frame:
    """The :class:`Frame` of a :class:`Model`, :class:`FinRay` or :class:`JointFinRay`.

    Args:
        thickness: in-plane member thickness [m], a scalar or (m,) per element; default
            √(12 I / A) of each element.
        base: y [m] of a flat base plane to cut the solid at, None for none; "auto" (the
            default): 0 for a finger, None for a Model.
    """
    model = obj if isinstance(obj, Model) else getattr(obj, "model", None)
    if not isinstance(model, Model):
        raise ModelError(f"expected a Model, FinRay or JointFinRay, got {type(obj).__name__}")
    d = model.description()
    A, I = np.asarray(d["A"], float), np.asarray(d["I"], float)
    m = len(d["elements"])
    h = np.sqrt(12.0 * I / A)
    if thickness is not None:
        h = np.broadcast_to(np.asarray(thickness, dtype=float), (m,)).copy() if np.ndim(thickness) == 0 \
            else np.asarray(thickness, dtype=float)
        if h.shape != (m,) or not np.all(np.isfinite(h)) or np.any(h <= 0):
            raise ModelError(f"thickness must be a positive number or {m} positive numbers [m], got {thickness!r}")
    if isinstance(base, str):
        if base != "auto":
            raise ModelError(f'base must be a number [m], None or "auto", got {base!r}')
        base_y = 0.0 if hasattr(obj, "contact_junctions") else None
    else:
        base_y = None if base is None else float(base)
    return Frame(np.asarray(d["nodes"], float), np.asarray(d["elements"], np.int64), h, A / np.sqrt(12.0 * I / A),
                 np.asarray(d["supports"], bool), base_y)


def _pieces(frame: Frame) -> list:
    """The element rectangles and joint hulls (shapely polygons) whose union is the solid."""
    geometry = require("shapely.geometry", "the outline of a frame")
    X, els, h = frame.nodes, frame.elements, frame.thickness
    parts = []
    ends: dict[int, list] = {}
    scale = max(float(np.ptp(X, axis=0).max()), float(h.max()))
    for e, (i, j) in enumerate(els):
        a, b = X[i], X[j]
        t = (b - a) / np.linalg.norm(b - a)
        n = np.array([-t[1], t[0]])
        hh = 0.5 * h[e]
        ext = [0.0, 0.0]
        for k, p in enumerate((a, b)):
            if frame.base is not None and abs(p[1] - frame.base) <= 1e-12 * scale:
                if abs(t[1]) < 1e-3:
                    raise GeometryError(f"element {e} meets the base plane y = {frame.base} at a grazing angle "
                                        f"({np.degrees(np.arcsin(abs(t[1]))):.3g} deg): no flat base can be cut")
                ext[k] = hh * abs(t[0] / t[1]) + hh  # past the base by at least hh: cut flat below
        a2, b2 = a - t * ext[0], b + t * ext[1]
        parts.append(geometry.Polygon([a2 + n * hh, b2 + n * hh, b2 - n * hh, a2 - n * hh]))
        for node in (int(i), int(j)):
            ends.setdefault(node, []).extend([X[node] + n * hh, X[node] - n * hh])
    for node, pts in ends.items():
        if len(pts) >= 4:  # two or more elements meet
            hull = geometry.MultiPoint(pts).convex_hull
            if hull.geom_type == "Polygon":
                parts.append(hull)
    return parts


def outline(obj, *, thickness=None, base="auto") -> Outline:
    """The solid of ``obj`` (a :class:`Model`, :class:`FinRay` or :class:`JointFinRay`) in the
    plane, as polygons with holes [m] (module docstring; arguments as :func:`frame_of`).

    Raises :class:`GeometryError` for a member meeting the base at a grazing angle (< 0.06°),
    :class:`MissingDependencyError` without shapely.
    """
    shapely = require("shapely", "the outline of a frame")
    geometry = require("shapely.geometry", "the outline of a frame")
    orient = require("shapely.geometry.polygon", "the outline of a frame").orient
    frame = frame_of(obj, thickness=thickness, base=base)
    solid = shapely.union_all(_pieces(frame), grid_size=GRID)
    if frame.base is not None:
        x0, _, x1, y1 = solid.bounds
        solid = shapely.intersection(solid, geometry.box(x0 - 1.0, frame.base, x1 + 1.0, y1 + 1.0), grid_size=GRID)
    solid = solid.simplify(GRID, preserve_topology=True)
    polys = list(solid.geoms) if solid.geom_type == "MultiPolygon" else [solid]
    out = []
    for poly in sorted(polys, key=lambda p: -p.area):
        poly = orient(poly, 1.0)
        ext = np.asarray(poly.exterior.coords)[:-1]
        # overlay artefacts far below a micrometre squared are not holes of the design
        holes = [np.asarray(r.coords)[:-1] for r in poly.interiors if abs(_shoelace(np.asarray(r.coords))) > 1e-12]
        out.append((ext, holes))
    return Outline(out, frame)
