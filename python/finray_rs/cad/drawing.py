"""A model from a drawing: the member centerlines of any gripper drawn in CAD, as a DXF.

The drawing: LINE, LWPOLYLINE and POLYLINE entities (straight segments; a bulge or an arc is
refused) on one or more layers, each layer one kind of member with its in-plane thickness h;
POINT entities on the layers ``CLAMPED``, ``PINNED``, ``ROLLER_X``, ``ROLLER_Y`` mark the
supports. Lengths in the drawing's units (``$INSUNITS``: mm, cm, m or in; unitless is read as
mm). Entities on other layers (dimensions, text, the outline of :func:`finray_rs.cad.to_dxf`)
are ignored.

How it becomes a model:

1. Segment ends closer than ``snap`` [m] are one point (a junction).
2. A segment end that lies on another segment (closer than ``snap``) splits it there: a rib
   drawn up to the side is joined to it (a T-junction).
3. Every resulting member segment, between two junctions, is meshed with ``elems_per_segment``
   beam elements (rigid joints), E·A and E·I from E, b and the layer's h (a b × h rectangle).

Errors (all :class:`DrawingError`, a :class:`GeometryError`): a missing or unreadable
file; an empty drawing or no
supports; an unknown entity type on a member layer; two members that cross without a junction
(:class:`DrawingError` names the point); a member end joined to nothing and not supported:
:class:`OpenGeometryError` when another member passes within ``gap`` of it (a gap in the
drawing, e.g. a rib that stops short of the side), else :class:`DanglingMemberError`; a part
of the drawing connected to no support (:class:`DrawingError`). Each names the layer, the
entity handle and the point in the drawing's units.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Union

import numpy as np

from ..errors import GeometryError, ModelError
from ..model import Model
from ._deps import require
from .outline import SUPPORT_LAYERS

__all__ = ["model_from_dxf", "model_from_svg", "DrawnFrame", "DrawingError", "OpenGeometryError", "DanglingMemberError"]

# $INSUNITS code -> metres per drawing unit (0 = unitless, read as mm)
_UNITS = {0: 1e-3, 1: 0.0254, 4: 1e-3, 5: 1e-2, 6: 1.0}
_UNIT_NAMES = {0: "mm (unitless)", 1: "in", 4: "mm", 5: "cm", 6: "m"}

LayerValue = Union[float, Mapping[str, float]]


class DrawingError(GeometryError):
    """A drawing that does not make a frame (see :mod:`finray_rs.cad.drawing`). Attributes:
    ``layer``, ``handle`` (the DXF entity) and ``point`` (x, y) in drawing units, where known."""

    def __init__(self, message: str, *, layer: str | None = None, handle: str | None = None, point=None):
        super().__init__(message)
        self.layer, self.handle, self.point = layer, handle, point


class OpenGeometryError(DrawingError):
    """A member end that stops short of another member (a gap narrower than ``gap``)."""


class DanglingMemberError(DrawingError):
    """A member end joined to no other member and to no support."""


@dataclass
class DrawnFrame:
    """A frame built from a drawing.

    Attributes:
        model: the :class:`finray_rs.Model`.
        nodes: (n, 2) [m].
        elements: (m, 2).
        layer: (m,) layer name of each element.
        thickness: (m,) in-plane thickness h [m].
        junctions: (j, 2) [m] the points where drawn segments meet or end (the nodes of the
            drawing before meshing).
        junction_nodes: (j,) their node indices.
        units: the drawing's unit (e.g. "mm").
    """

    model: Model
    nodes: np.ndarray
    elements: np.ndarray
    layer: np.ndarray
    thickness: np.ndarray
    junctions: np.ndarray
    junction_nodes: np.ndarray
    units: str
    supports: dict = field(default_factory=dict)

    def node_at(self, x: float, y: float, *, tol: float = 1e-6) -> int:
        """Index of the node at (x, y) [m] (within ``tol`` [m]); :class:`ModelError` if none."""
        d = np.hypot(self.nodes[:, 0] - x, self.nodes[:, 1] - y)
        i = int(np.argmin(d))
        if d[i] > tol:
            raise ModelError(f"no node at ({x:.6g}, {y:.6g}) m: the nearest, {i}, is {d[i]:.3g} m away")
        return i

    def solve(self, loads=None, **options):
        """:meth:`finray_rs.Model.solve` of the model."""
        return self.model.solve(loads, **options)


def _per_layer(name: str, value: LayerValue, layers: list[str], *, where: str) -> dict[str, float]:
    if isinstance(value, Mapping):
        missing = [layer for layer in layers if layer not in value]
        if missing:
            raise ModelError(f"{name}: no value for layer(s) {missing} ({where})")
        out = {layer: value[layer] for layer in layers}
    else:
        out = {layer: value for layer in layers}
    for layer, v in out.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v) or v <= 0:
            raise ModelError(f"{name}[{layer!r}] must be a positive number, got {v!r}")
    return {k: float(v) for k, v in out.items()}


def _segments(doc, layers: set[str] | None, scale: float):
    """[(p, q, layer, handle)] of straight pieces [m] on the member layers."""
    segs = []
    for e in doc.modelspace():
        layer = e.dxf.layer
        if layer.upper() in SUPPORT_LAYERS or layer == "OUTLINE" or (layers is not None and layer not in layers):
            continue
        kind = e.dxftype()
        handle = e.dxf.handle
        if kind == "LINE":
            pts = [(e.dxf.start.x, e.dxf.start.y), (e.dxf.end.x, e.dxf.end.y)]
            closed = False
        elif kind == "LWPOLYLINE":
            raw = list(e.get_points("xyb"))
            if any(abs(b) > 0 for *_, b in raw):
                raise DrawingError(f"{kind} {handle} on layer {layer!r} has arc segments (bulges): draw members "
                                   "as straight lines", layer=layer, handle=handle)
            pts = [(x, y) for x, y, _ in raw]
            closed = bool(e.closed)
        elif kind == "POLYLINE":
            if not e.is_2d_polyline and not e.is_3d_polyline:
                raise DrawingError(f"POLYLINE {handle} on layer {layer!r} is a mesh, not a line", layer=layer,
                                   handle=handle)
            if any(abs(v.dxf.get("bulge", 0.0)) > 0 for v in e.vertices):
                raise DrawingError(f"{kind} {handle} on layer {layer!r} has arc segments (bulges): draw members "
                                   "as straight lines", layer=layer, handle=handle)
            pts = [(v.dxf.location.x, v.dxf.location.y) for v in e.vertices]
            closed = bool(e.is_closed)
        elif kind == "POINT":
            continue
        else:
            if layers is None:
                continue  # not a member layer's business: text, dimensions, hatches...
            raise DrawingError(f"{kind} {handle} on member layer {layer!r}: only LINE, LWPOLYLINE and POLYLINE "
                               "(straight segments) can be members", layer=layer, handle=handle)
        if closed and len(pts) > 2:
            pts = pts + [pts[0]]
        for a, b in zip(pts[:-1], pts[1:]):
            p, q = np.array(a, float) * scale, np.array(b, float) * scale
            if np.hypot(*(q - p)) > 0:
                segs.append((p, q, layer, handle))
    return segs


def _point_segment(p, a, b):
    """(distance, parameter t in [0, 1]) of point p to segment a-b."""
    d = b - a
    t = float(np.clip(np.dot(p - a, d) / np.dot(d, d), 0.0, 1.0))
    return float(np.hypot(*(p - (a + t * d)))), t


def _cross(a, b, c, d):
    """Parameters (s, t) where segments a-b and c-d cross at interior points, or None."""
    r, s_ = b - a, d - c
    den = r[0] * s_[1] - r[1] * s_[0]
    if den == 0:
        return None
    ca = c - a
    s = (ca[0] * s_[1] - ca[1] * s_[0]) / den
    t = (ca[0] * r[1] - ca[1] * r[0]) / den
    eps = 1e-9
    return (s, t) if eps < s < 1 - eps and eps < t < 1 - eps else None


def model_from_dxf(
    path,
    thickness: LayerValue | None = None,
    *,
    E: LayerValue = 2e7,
    b: LayerValue = 0.020,
    elems_per_segment: int = 4,
    snap: float = 1e-6,
    gap: float | None = None,
    supports: Mapping[str, str] | None = None,
) -> DrawnFrame:
    """Build a frame from a DXF of member centerlines (module docstring).

    Args:
        path: the .dxf file.
        thickness: in-plane member thickness h [m]: one number for every layer that holds
            lines, or ``{layer: h}``, whose layers are then the member layers; None (the
            default): the layers named ``CENTERLINE_<h>mm`` (as :func:`finray_rs.cad.to_dxf`
            writes them), each with the h of its name.
        E: Young's modulus [Pa] (2e7); b: out-of-plane width [m] (0.020): a number or
            ``{layer: value}``.
        elems_per_segment: beam elements per drawn segment between junctions (4).
        snap: ends and junctions closer than this [m] are one point (1e-6 m).
        gap: a free end this close [m] to another member is a gap (:class:`OpenGeometryError`);
            default 3 × the largest thickness.
        supports: extra support layers, ``{layer: kind}`` (kinds of :data:`finray_rs.SUPPORT_TYPES`),
            besides ``CLAMPED``, ``PINNED``, ``ROLLER_X``, ``ROLLER_Y``.

    Returns a :class:`DrawnFrame`. Raises :class:`DrawingError` (and its subclasses) for a
    drawing that is no frame, :class:`ModelError` for bad arguments, :class:`MissingDependencyError`
    without ezdxf.
    """
    from .._validate import integer, number

    ezdxf = require("ezdxf", "reading DXF")
    elems_per_segment = integer("elems_per_segment", elems_per_segment, minimum=1, maximum=10_000, error=ModelError)
    snap = number("snap", snap, positive=True, error=ModelError)
    path = Path(path)
    if not path.is_file():
        raise DrawingError(f"{path}: cannot read (no such file)")
    try:
        doc = ezdxf.readfile(str(path))
    except (OSError, ezdxf.DXFError, ValueError) as exc:  # ezdxf: IOError "is not a DXF file", structure errors
        raise DrawingError(f"{path}: not a readable DXF ({exc})") from None
    code = int(doc.header.get("$INSUNITS", 0))
    if code not in _UNITS:
        raise DrawingError(f"{path}: drawing units $INSUNITS = {code} are not supported (use mm, cm, m or in)")
    scale, unit = _UNITS[code], _UNIT_NAMES[code]
    if thickness is None:
        thickness = _named_thickness(path, [layer.dxf.name for layer in doc.layers])
    layers = set(thickness) if isinstance(thickness, Mapping) else None
    segs = _segments(doc, layers, scale)
    if not segs:
        raise DrawingError(f"{path}: no member lines" + (f" on layers {sorted(layers)}" if layers else ""))
    marks = [(np.array([e.dxf.location.x, e.dxf.location.y], float) * scale, e.dxf.layer, e.dxf.handle)
             for e in doc.modelspace().query("POINT")]
    return _frame(path, segs, marks, thickness, scale, unit, E=E, b=b, elems_per_segment=elems_per_segment,
                  snap=snap, gap=gap, supports=supports, how="POINT entities")


def _named_thickness(path, names) -> dict[str, float]:
    """{layer: h [m]} of the layers named ``CENTERLINE_<h>mm``."""
    named = {}
    for name in names:
        m = re.fullmatch(r"CENTERLINE_(\d+(?:\.\d*)?(?:[eE][-+]?\d+)?)mm", name)
        if m:
            named[name] = float(m.group(1)) * 1e-3
    if not named:
        raise DrawingError(f"{path}: no CENTERLINE_<h>mm layers: give the member thickness (thickness=h or "
                           "{layer: h} [m])")
    return named


def _frame(path, segs, marks, thickness, scale, unit, *, E, b, elems_per_segment, snap, gap, supports, how):
    """The frame of straight member pieces ``segs`` [(p, q, layer, handle)] [m] and support
    marks ``marks`` [(point [m], layer, handle)] (steps 1-4 of the module docstring); ``scale``
    [m per drawing unit] and ``unit`` name the drawing's units in messages."""
    from .._validate import number
    from ..model import SUPPORT_TYPES

    member_layers = sorted({s[2] for s in segs})
    h_of = _per_layer("thickness", thickness, member_layers, where=str(path))
    E_of = _per_layer("E", E, member_layers, where=str(path))
    b_of = _per_layer("b", b, member_layers, where=str(path))
    gap = 3.0 * max(h_of.values()) if gap is None else number("gap", gap, nonnegative=True, error=ModelError)

    def where(p) -> str:
        return f"({p[0] / scale:.6g}, {p[1] / scale:.6g}) {unit}"

    # 1. junction points: every end, merged within snap
    points: list[np.ndarray] = []

    def point_id(p) -> int:
        for k, q in enumerate(points):
            if np.hypot(*(p - q)) <= snap:
                return k
        points.append(p)
        return len(points) - 1

    ends = [(point_id(p), point_id(q)) for p, q, _, _ in segs]
    # crossings without a junction
    for i in range(len(segs)):
        for j in range(i + 1, len(segs)):
            hit = _cross(segs[i][0], segs[i][1], segs[j][0], segs[j][1])
            if hit is not None:
                a, bq = segs[i][0], segs[i][1]
                p = a + hit[0] * (bq - a)
                if min(np.hypot(*(p - points[k])) for k in ends[i] + ends[j]) > snap:
                    raise DrawingError(
                        f"members {segs[i][3]} (layer {segs[i][2]!r}) and {segs[j][3]} (layer {segs[j][2]!r}) cross "
                        f"at {where(p)} without a junction: end one at the other, or split both there",
                        layer=segs[i][2], handle=segs[i][3], point=tuple(p / scale))
    # 2. T-junctions: split each segment at the junction points on its interior
    pieces = []  # (point a, point b, layer, handle)
    for (p, q, layer, handle), (ia, ib) in zip(segs, ends):
        on = []
        for k, c in enumerate(points):
            if k in (ia, ib):
                continue
            dist, t = _point_segment(c, p, q)
            if dist <= snap and 0.0 < t < 1.0:
                on.append((t, k))
        chain = [ia] + [k for _, k in sorted(on)] + [ib]
        pieces += [(u, v, layer, handle) for u, v in zip(chain[:-1], chain[1:]) if u != v]
    seen: dict = {}
    for u, v, layer, handle in pieces:
        key = (min(u, v), max(u, v))
        if key in seen:
            raise DrawingError(f"member {handle} on layer {layer!r} repeats {seen[key]} between {where(points[u])} "
                               f"and {where(points[v])}", layer=layer, handle=handle, point=tuple(points[u] / scale))
        seen[key] = handle
    # supports
    kinds = {name: mask for name, mask in SUPPORT_LAYERS.items()}
    for layer, kind in (supports or {}).items():
        if kind not in SUPPORT_TYPES:
            raise ModelError(f"supports[{layer!r}]: unknown support {kind!r}; use one of {sorted(SUPPORT_TYPES)}")
        kinds[layer.upper()] = SUPPORT_TYPES[kind]
    fixed: dict[int, tuple] = {}
    for p, mark_layer, handle in marks:
        name = mark_layer.upper()
        if name not in kinds:
            continue
        hit = next((k for k, q in enumerate(points) if np.hypot(*(p - q)) <= snap), None)
        if hit is None:
            raise DrawingError(f"support point {handle} (layer {mark_layer!r}) at {where(p)} is on no member end "
                               "or junction", layer=mark_layer, handle=handle, point=tuple(p / scale))
        fixed[hit] = tuple(a or b_ for a, b_ in zip(fixed.get(hit, (False, False, False)), kinds[name]))
    if not fixed:
        raise DrawingError(f"{path}: no supports: put {how} on a layer CLAMPED (or PINNED, ROLLER_X, "
                           "ROLLER_Y) at the supported junctions")
    # 3. free ends and connectivity
    degree = np.zeros(len(points), int)
    for u, v, _, _ in pieces:
        degree[u] += 1
        degree[v] += 1
    for u, v, layer, handle in pieces:
        for k in (u, v):
            if degree[k] == 1 and k not in fixed:
                c = points[k]
                near = min((_point_segment(c, points[a], points[b_])[0] for a, b_, _, _ in pieces
                            if k not in (a, b_)), default=np.inf)
                if near <= gap:
                    raise OpenGeometryError(
                        f"member {handle} on layer {layer!r} ends at {where(c)}, {near / scale:.4g} {unit} short of "
                        f"another member: close the gap (or raise snap = {snap:g} m)",
                        layer=layer, handle=handle, point=tuple(c / scale))
                raise DanglingMemberError(
                    f"member {handle} on layer {layer!r} ends at {where(c)} joined to nothing and not supported",
                    layer=layer, handle=handle, point=tuple(c / scale))
    parent = list(range(len(points)))

    def root(k: int) -> int:
        while parent[k] != k:
            parent[k] = parent[parent[k]]
            k = parent[k]
        return k

    for u, v, _, _ in pieces:
        parent[root(u)] = root(v)
    held = {root(k) for k in fixed}
    for u, v, layer, handle in pieces:
        if root(u) not in held:
            raise DrawingError(f"member {handle} on layer {layer!r} (at {where(points[u])}) belongs to a part of "
                               "the drawing joined to no support", layer=layer, handle=handle,
                               point=tuple(points[u] / scale))
    # 4. the mesh
    nodes = [p.copy() for p in points]
    elements, el_layer = [], []
    n = elems_per_segment
    for u, v, layer, _ in pieces:
        ids = [u]
        for s in range(1, n):
            nodes.append(points[u] + (s / n) * (points[v] - points[u]))
            ids.append(len(nodes) - 1)
        ids.append(v)
        elements += list(zip(ids[:-1], ids[1:]))
        el_layer += [layer] * n
    X = np.array(nodes)
    h = np.array([h_of[layer] for layer in el_layer])
    bb = np.array([b_of[layer] for layer in el_layer])
    model = Model(X, np.array(elements, dtype=np.int64), E=np.array([E_of[layer] for layer in el_layer]),
                  A=bb * h, I=bb * h**3 / 12.0, supports={int(k): mask for k, mask in fixed.items()})
    return DrawnFrame(model, X, np.array(elements, dtype=np.int64), np.array(el_layer), h, np.array(points),
                      np.arange(len(points)), unit, {int(k): m for k, m in fixed.items()})


# --- SVG -------------------------------------------------------------------------------------

_SVG = "{http://www.w3.org/2000/svg}"
_INKSCAPE_LABEL = "{http://www.inkscape.org/namespaces/inkscape}label"
#: SVG user unit -> metres
_SVG_UNITS = {"mm": 1e-3, "cm": 1e-2, "m": 1.0, "in": 0.0254, "px": 0.0254 / 96.0}
_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def _svg_path_points(d: str, where: str) -> list[tuple[list[tuple[float, float]], bool]]:
    """The subpaths [(points, closed)] of an SVG path of straight commands (M L H V Z, either
    case); a curve or arc command is a :class:`DrawingError`."""
    tokens = re.findall(r"[A-Za-z]|" + _NUMBER.pattern, d)
    out: list = []
    pts: list = []
    cur = (0.0, 0.0)
    start = cur
    cmd = None
    i = 0

    def num() -> float:
        nonlocal i
        if i >= len(tokens) or tokens[i].isalpha():
            raise DrawingError(f"{where}: path data {d[:40]!r} is incomplete")
        i += 1
        return float(tokens[i - 1])

    while i < len(tokens):
        t = tokens[i]
        if t.isalpha():
            cmd = t
            i += 1
            if cmd in "Zz":
                if pts:
                    out.append((pts, True))
                pts, cur = [], start
                continue
            if cmd not in "MmLlHhVv":
                raise DrawingError(f"{where}: path command {cmd!r} draws a curve or arc: draw members as straight "
                                   "lines (M, L, H, V, Z)")
        elif cmd is None:
            raise DrawingError(f"{where}: path data {d[:40]!r} does not start with a command")
        rel = cmd.islower()
        if cmd in "Mm":
            x, y = num(), num()
            cur = (cur[0] + x, cur[1] + y) if rel else (x, y)
            if len(pts) > 1:
                out.append((pts, False))
            pts, start = [cur], cur
            cmd = "l" if rel else "L"  # further pairs are line-tos
        elif cmd in "Ll":
            x, y = num(), num()
            cur = (cur[0] + x, cur[1] + y) if rel else (x, y)
            pts.append(cur)
        elif cmd in "Hh":
            x = num()
            cur = (cur[0] + x if rel else x, cur[1])
            pts.append(cur)
        else:
            y = num()
            cur = (cur[0], cur[1] + y if rel else y)
            pts.append(cur)
    if len(pts) > 1:
        out.append((pts, False))
    return out


def model_from_svg(
    path,
    thickness: LayerValue | None = None,
    *,
    unit: str = "mm",
    E: LayerValue = 2e7,
    b: LayerValue = 0.020,
    elems_per_segment: int = 4,
    snap: float = 1e-6,
    gap: float | None = None,
    supports: Mapping[str, str] | None = None,
) -> DrawnFrame:
    """Build a frame from an SVG of member centerlines, as :func:`model_from_dxf` from a DXF.

    The drawing: ``<line>``, ``<polyline>``, ``<polygon>`` and ``<path>`` elements of straight
    commands (M, L, H, V, Z; a curve or arc is refused) inside groups ``<g>``, each group one
    layer, named by its ``inkscape:label`` or else its ``id`` (the nearest enclosing group
    names an element's layer; elements outside any group are on layer "0"); ``<circle>``
    elements in the groups ``CLAMPED``, ``PINNED``, ``ROLLER_X``, ``ROLLER_Y`` mark the
    supports at their centres. Coordinates are the model's (x, −y) in ``unit`` per user unit
    (SVG's y points down; "mm", the default, as :func:`finray_rs.cad.to_svg` writes them,
    "cm", "m", "in" or "px" = 1/96 in). A ``transform`` attribute is refused (flatten the
    drawing first). Other elements (text, rectangles, the outline path ``id="outline"``) are
    ignored unless they sit on a member layer named in ``thickness``.

    Args and the rest as :func:`model_from_dxf` (thickness None: the groups named
    ``CENTERLINE_<h>mm``). Raises :class:`DrawingError` (and its subclasses) for a drawing that
    is no frame or no readable SVG, :class:`ModelError` for bad arguments.
    """
    import xml.etree.ElementTree as ET

    from .._validate import integer, number

    elems_per_segment = integer("elems_per_segment", elems_per_segment, minimum=1, maximum=10_000, error=ModelError)
    snap = number("snap", snap, positive=True, error=ModelError)
    if unit not in _SVG_UNITS:
        raise ModelError(f"unit must be one of {sorted(_SVG_UNITS)}, got {unit!r}")
    scale = _SVG_UNITS[unit]
    path = Path(path)
    if not path.is_file():
        raise DrawingError(f"{path}: cannot read (no such file)")
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
        raise DrawingError(f"{path}: not a readable SVG ({exc})") from None
    if root.tag != _SVG + "svg":
        raise DrawingError(f"{path}: not an SVG (root element {root.tag!r})")
    items = []  # (element, layer, handle)
    group_names = []

    def walk(el, layer, depth_index):
        for k, child in enumerate(el):
            tag = child.tag[len(_SVG):] if child.tag.startswith(_SVG) else child.tag
            handle = child.get("id") or f"{tag}#{depth_index}.{k}"
            if child.get("transform"):
                raise DrawingError(f"{path}: element {handle} has a transform: flatten the drawing's transforms "
                                   "before import", handle=handle)
            if tag == "g":
                name = child.get(_INKSCAPE_LABEL) or child.get("id") or layer
                group_names.append(name)
                walk(child, name, f"{depth_index}.{k}")
            else:
                items.append((child, tag, layer, handle))

    walk(root, "0", "0")
    if thickness is None:
        thickness = _named_thickness(path, group_names)
    layers = set(thickness) if isinstance(thickness, Mapping) else None
    segs, marks = [], []

    def attr(el, name, handle):
        try:
            return float(el.get(name, "0"))
        except ValueError:
            raise DrawingError(f"{path}: element {handle}: {name} = {el.get(name)!r} is not a number "
                               "(give plain user units)", handle=handle) from None

    for el, tag, layer, handle in items:
        if layer.upper() in SUPPORT_LAYERS or (supports and layer in supports):
            if tag == "circle":
                marks.append((np.array([attr(el, "cx", handle), -attr(el, "cy", handle)]) * scale, layer, handle))
            continue
        member = layers is None or layer in layers
        if not member or handle == "outline":
            continue
        where = f"{tag} {handle} on layer {layer!r}"
        if tag == "line":
            runs = [([(attr(el, "x1", handle), attr(el, "y1", handle)), (attr(el, "x2", handle),
                                                                       attr(el, "y2", handle))], False)]
        elif tag in ("polyline", "polygon"):
            v = [float(x) for x in _NUMBER.findall(el.get("points", ""))]
            if len(v) % 2 or len(v) < 4:
                raise DrawingError(f"{path}: {where}: points need x,y pairs (at least two)", layer=layer, handle=handle)
            runs = [(list(zip(v[0::2], v[1::2])), tag == "polygon")]
        elif tag == "path":
            runs = _svg_path_points(el.get("d", ""), f"{path}: {where}")
        elif layers is None or tag in ("title", "desc", "metadata", "defs", "style"):
            continue  # not a member layer's business
        else:
            raise DrawingError(f"{path}: {where}: only line, polyline, polygon and path (straight segments) can "
                               "be members", layer=layer, handle=handle)
        for pts, closed in runs:
            if closed and len(pts) > 2:
                pts = pts + [pts[0]]
            for a, c in zip(pts[:-1], pts[1:]):
                p = np.array([a[0], -a[1]], float) * scale
                q = np.array([c[0], -c[1]], float) * scale
                if np.hypot(*(q - p)) > 0:
                    segs.append((p, q, layer, handle))
    if not segs:
        raise DrawingError(f"{path}: no member lines" + (f" on layers {sorted(layers)}" if layers else ""))
    return _frame(path, segs, marks, thickness, scale, unit, E=E, b=b, elems_per_segment=elems_per_segment,
                  snap=snap, gap=gap, supports=supports, how="<circle> elements")
