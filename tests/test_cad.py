"""A finger you can print (finray_rs.cad): the DXF/SVG outline re-imported and checked against
the model's own geometry to 1e-6 m, the STL checked watertight with the volume of the outline's
shoelace area × b; and models built from DXF drawings of centerlines, checked against the
parametric FinRay, with named errors for drawings that are no frame."""

from __future__ import annotations

import os
import re
import struct
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import finray_rs as fr

ezdxf = pytest.importorskip("ezdxf")
pytest.importorskip("shapely")
trimesh = pytest.importorskip("trimesh")
from matplotlib.path import Path as MplPath  # noqa: E402
from scipy.spatial import Delaunay  # noqa: E402

from finray_rs import cad  # noqa: E402

TOL = 1e-6  # [m]: how closely the outline must follow the model's geometry
# random designs of the property test (FINRAY_CAD_EXAMPLES=300 for a deeper search; 150 pass)
RANDOM_DESIGNS = int(os.environ.get("FINRAY_CAD_EXAMPLES", "15"))


# --- the model's solid, computed from nodes, elements and sections alone -------------------------

def model_solid(model, base):
    """inside(points (k, 2) [m]) -> bool (k,): the solid of docs/export.md computed directly:
    element rectangles of thickness sqrt(12 I/A) (continued past a base plane and cut there), and
    at each node where elements meet the convex hull of their flat ends."""
    d = model.description()
    X, els = d["nodes"], d["elements"]
    h = np.sqrt(12 * d["I"] / d["A"])
    rects, ends = [], {}
    for e, (i, j) in enumerate(els):
        a, b = X[i].copy(), X[j].copy()
        t = (b - a) / np.linalg.norm(b - a)
        n = np.array([-t[1], t[0]])
        for p, sign in ((a, -1), (b, 1)):
            if base is not None and abs(p[1] - base) < 1e-12:
                p += sign * t * (h[e] / 2 * abs(t[0] / t[1]) + h[e] / 2)
        rects.append((a, b, n, h[e] / 2))
        for k in (i, j):
            ends.setdefault(int(k), []).extend([X[k] + n * h[e] / 2, X[k] - n * h[e] / 2])
    hulls = []
    for p in ends.values():  # joints of two or more elements that are not all collinear
        p = np.array(p)
        if len(p) >= 4 and np.linalg.matrix_rank(p - p.mean(axis=0), tol=1e-12) == 2:
            hulls.append(Delaunay(p))

    def inside(P):
        P = np.atleast_2d(P)
        hit = np.zeros(len(P), bool)
        for a, b, n, hh in rects:
            L = np.linalg.norm(b - a)
            t = (b - a) / L
            s = (P - a) @ t
            hit |= (s >= 0) & (s <= L) & (np.abs((P - a) @ n) <= hh)
        for hull in hulls:
            hit |= hull.find_simplex(P) >= 0
        if base is not None:
            hit &= P[:, 1] >= base
        return hit

    return inside


def boundary_follows_the_model(rings, inside):
    """Every ring edge (at its midpoint and near both ends) has the model's solid within TOL on
    its inner side and none within TOL on its outer side (exteriors ccw, holes cw): the outline
    is the model's boundary to 1e-6 m. A probe steps TOL from its edge, or less where another
    edge of the outline is nearer than 2 TOL (in a sharp corner, or across a thin wall): half
    that distance, so that it stays on its own edge's side."""
    a = np.vstack(rings)
    b = np.vstack([np.roll(r, -1, axis=0) for r in rings])
    for f in (0.5, 0.02, 0.98):
        p = a + f * (b - a)
        d = b - a
        normal = np.column_stack([d[:, 1], -d[:, 0]]) / np.linalg.norm(d, axis=1)[:, None]  # outward
        ab = b - a  # distance of every probe point to every edge
        t = np.clip(np.einsum("pkj,kj->pk", p[:, None, :] - a[None], ab) / np.einsum("kj,kj->k", ab, ab), 0, 1)
        dist = np.linalg.norm(p[:, None, :] - (a[None] + t[..., None] * ab[None]), axis=2)
        np.fill_diagonal(dist, np.inf)  # not its own edge
        step = np.minimum(TOL, dist.min(axis=1) / 2)[:, None]
        assert inside(p - step * normal).all(), "outline edge is outside the model by more than 1e-6 m"
        assert not inside(p + step * normal).any(), "model reaches more than 1e-6 m beyond the outline"


def same_region_as_the_model(rings, inside, bounds, n=160):
    """A grid of points over the bounding box: inside the rings (even-odd) iff inside the model,
    except within TOL of the outline."""
    x0, y0, x1, y1 = bounds
    g = np.stack(np.meshgrid(np.linspace(x0, x1, n), np.linspace(y0, y1, 2 * n)), -1).reshape(-1, 2)
    parity = np.zeros(len(g), bool)
    for ring in rings:
        parity ^= MplPath(ring).contains_points(g)
    near = np.zeros(len(g), bool)
    for ring in rings:
        a, b = ring, np.roll(ring, -1, axis=0)
        for k in range(len(a)):
            ab = b[k] - a[k]
            t = np.clip((g - a[k]) @ ab / (ab @ ab), 0, 1)
            near |= np.linalg.norm(g - (a[k] + t[:, None] * ab), axis=1) < 2 * TOL
    mismatch = (parity != inside(g)) & ~near
    assert not mismatch.any(), g[mismatch][:5]
    return parity.sum()


def shoelace(ring):
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * (x @ np.roll(y, -1) - np.roll(x, -1) @ y)


def dxf_rings(path):
    doc = ezdxf.readfile(str(path))
    assert doc.header["$INSUNITS"] == 4  # mm
    return [np.array([(x, y) for x, y in e.get_points("xy")]) * 1e-3
            for e in doc.modelspace().query("LWPOLYLINE") if e.dxf.layer == "OUTLINE" and e.closed]


def l_frame():
    """A Model that is no finger: an L of two members of different thickness, plus a brace."""
    nodes = np.array([[0, 0], [0, 0.03], [0, 0.06], [0.02, 0.06], [0.04, 0.06]], float)
    els = np.array([[0, 1], [1, 2], [2, 3], [3, 4], [1, 3]])
    b, h = 0.01, np.array([2e-3, 2e-3, 1.5e-3, 1.5e-3, 1e-3])
    return fr.Model(nodes, els, E=2e7, A=b * h, I=b * h**3 / 12, supports={0: "clamped"})


FRAMES = {
    "default FinRay": (lambda: fr.FinRay(h=0.002), 0.0),
    "JointFinRay, thick sides, inclined ribs": (
        lambda: fr.JointFinRay(h={"contact": 0.003, "back": 0.0025, "ribs": 0.0012}, inclination_deg=15,
                               elems_per_segment=3), 0.0),
    "simple, 2 ribs, top angle 40 deg": (lambda: fr.FinRay(n_crossbeams=2, connection="simple", h=0.004,
                                                           top_angle_deg=40), 0.0),
    "a Model (no base)": (l_frame, None),
}


@pytest.mark.parametrize("name", FRAMES)
def test_dxf_outline_is_the_models_solid_to_1e_6_m(tmp_path, name):
    make, base = FRAMES[name]
    obj = make()
    path = cad.to_dxf(obj, tmp_path / "f.dxf")
    rings = dxf_rings(path)
    inside = model_solid(getattr(obj, "model", obj), base)
    boundary_follows_the_model(rings, inside)
    pts = np.vstack(rings)
    same_region_as_the_model(rings, inside, (pts[:, 0].min(), pts[:, 1].min(), pts[:, 0].max(), pts[:, 1].max()))
    if base is not None:  # a flat base: the lowest vertices lie on y = 0
        assert pts[:, 1].min() == pytest.approx(0.0, abs=1e-9)
    # the centerline layers hold every element, at the model's nodes, on the layer of its thickness
    d = (obj.model if hasattr(obj, "model") else obj).description()
    h = np.sqrt(12 * d["I"] / d["A"])
    doc = ezdxf.readfile(str(path))
    lines = [(np.array(e.dxf.start)[:2] * 1e-3, np.array(e.dxf.end)[:2] * 1e-3, e.dxf.layer)
             for e in doc.modelspace().query("LINE")]
    assert len(lines) == len(d["elements"])
    for (a, b, layer), (i, j), hk in zip(lines, d["elements"], h):
        assert np.abs(a - d["nodes"][i]).max() < 1e-12 and np.abs(b - d["nodes"][j]).max() < 1e-12
        assert float(re.fullmatch(r"CENTERLINE_(.+)mm", layer).group(1)) * 1e-3 == pytest.approx(hk, rel=1e-9)
    clamped = [np.array(e.dxf.location)[:2] * 1e-3 for e in doc.modelspace().query("POINT") if e.dxf.layer == "CLAMPED"]
    assert len(clamped) == int(np.all(d["supports"], axis=1).sum())


def mesh_is_closed_and_oriented(faces):
    """Every directed edge of the triangles appears once and its reverse once."""
    directed = {}
    for t in faces:
        for a, c in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0])):
            directed[(int(a), int(c))] = directed.get((int(a), int(c)), 0) + 1
    return all(n == 1 for n in directed.values()) and all((c, a) in directed for a, c in directed)


@settings(max_examples=RANDOM_DESIGNS, deadline=None)
@given(k=st.integers(1, 6), top=st.floats(15.0, 45.0), incl=st.floats(-15.0, 15.0),
       hc=st.floats(0.6, 3.0), hb=st.floats(0.6, 3.0), hr=st.floats(0.4, 2.5), simple=st.booleans())
def test_random_fingers_export_the_models_solid(k, top, incl, hc, hb, hr, simple):
    """Over random designs: the outline follows the model's solid to 1e-6 m, and the extruded
    mesh is closed, consistently oriented, with the volume area × b."""
    try:
        finger = fr.FinRay(n_crossbeams=k, top_angle_deg=top, inclination_deg=incl,
                           connection="simple" if simple else "rigid", elems_per_segment=2,
                           h={"contact": hc * 1e-3, "back": hb * 1e-3, "ribs": hr * 1e-3})
    except fr.GeometryError:
        assume(False)
    shape = cad.outline(finger)
    rings = [r for ext, holes in shape.polygons for r in (ext, *holes)]
    inside = model_solid(finger.model, 0.0)
    boundary_follows_the_model(rings, inside)
    same_region_as_the_model(rings, inside, shape.bounds(), n=50)
    v, f = cad.solid_mesh(shape)
    assert mesh_is_closed_and_oriented(f)
    t = v[f]
    volume = np.einsum("ij,ij->i", t[:, 0], np.cross(t[:, 1], t[:, 2])).sum() / 6.0
    assert volume == pytest.approx(sum(shoelace(r) for r in rings) * 1e6 * 20.0, rel=1e-12)


def test_the_holes_are_the_cells_between_the_ribs(tmp_path):
    """k ribs close k cells (and the base cell is open to the base): k holes, each with the area
    of its cell shrunk by the members, computed here from the junction coordinates."""
    f = fr.FinRay(h=0.002)
    out = cad.outline(f)
    assert len(out.polygons) == 1 and len(out.polygons[0][1]) == f.n_crossbeams
    X, c, b = f.nodes, f.contact_junctions, f.back_junctions
    # cell between ribs j and j+1 (j = k: the top cell, up to the tip): the quadrilateral
    # (or triangle) of centerlines, each side moved inward by h/2
    from shapely.geometry import Polygon

    areas = []
    for j in range(1, f.n_crossbeams + 1):
        quad = [X[c[j]], X[b[j]], X[b[j + 1]], X[c[j + 1]]] if j < f.n_crossbeams else [X[c[j]], X[b[j]], X[f.tip]]
        areas.append(Polygon(quad).buffer(-0.001, join_style="mitre").area)
    holes = sorted(out.polygons[0][1], key=shoelace, reverse=True)  # cw: smallest |area| first
    for hole, want in zip(holes, sorted(areas)):
        # vertices snapped to the 1 nm grid (cad.GRID) move the area by at most perimeter × GRID
        perimeter = np.linalg.norm(np.roll(hole, -1, axis=0) - hole, axis=1).sum()
        assert abs(-shoelace(hole) - want) <= perimeter * cad.GRID, (-shoelace(hole), want)


def test_svg_outline_is_the_same_in_mm(tmp_path):
    f = fr.FinRay(h=0.0015, inclination_deg=-10)
    text = cad.to_svg(f, tmp_path / "f.svg").read_text()
    assert re.search(r'width="[\d.]+mm" height="[\d.]+mm"', text)
    d = re.search(r'<path id="outline"[^>]*\sd="([^"]+)"', text).group(1)
    rings = [np.array([[float(v) for v in p.split(",")] for p in re.findall(r"-?[\d.]+,-?[\d.]+", sub)])
             for sub in d.split("Z") if sub.strip()]
    rings = [r * np.array([1e-3, -1e-3]) for r in rings]  # (x, -y) mm -> (x, y) m
    inside = model_solid(f.model, 0.0)
    boundary_follows_the_model(rings, inside)
    assert len(rings) == 1 + f.n_crossbeams
    area = sum(shoelace(r) for r in rings)
    assert area == pytest.approx(cad.outline(f).area, rel=1e-12)


def read_binary_stl(path):
    data = path.read_bytes()
    (n,) = struct.unpack_from("<I", data, 80)
    assert len(data) == 84 + 50 * n
    rec = np.frombuffer(data, dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]), count=n, offset=84)
    return rec["v"].astype(float)


@pytest.mark.parametrize("name", ["default FinRay", "JointFinRay, thick sides, inclined ribs"])
def test_stl_is_watertight_with_the_volume_of_area_times_b(tmp_path, name):
    make, _ = FRAMES[name]
    obj = make()
    b = 0.020  # [m]: the width both fingers are built with (FinRay's default)
    paths = cad.export(obj, tmp_path / "f.dxf", tmp_path / "f.stl")
    area_mm2 = sum(shoelace(r) for r in dxf_rings(paths[0])) * 1e6  # exteriors ccw +, holes cw -
    tri = read_binary_stl(paths[1])  # (f, 3, 3) mm
    # closed and consistently oriented: every directed edge appears once, its reverse once
    keys = {tuple(p) for p in tri.reshape(-1, 3)}
    index = {k: i for i, k in enumerate(sorted(keys))}
    ids = np.array([[index[tuple(p)] for p in t] for t in tri])
    directed = {}
    for t in ids:
        for a, c in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0])):
            directed[(a, c)] = directed.get((a, c), 0) + 1
    assert all(n == 1 for n in directed.values()), "an edge used twice in the same direction"
    assert all((c, a) in directed for a, c in directed), "an open edge: the mesh is not watertight"
    # signed volume by the divergence theorem vs the outline's area × b
    volume = np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum() / 6.0
    surface = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum()
    float32_shift = np.abs(tri).max() * 2.0**-23  # largest rounding of a float32 vertex [mm]
    assert abs(volume - area_mm2 * b * 1e3) <= surface * float32_shift, (volume, area_mm2 * b * 1e3)
    assert np.ptp(tri[:, :, 2]) == pytest.approx(b * 1e3, rel=1e-7)
    # ... and trimesh, reading the file on its own, agrees
    mesh = trimesh.load(paths[1])
    assert mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0
    assert mesh.volume == pytest.approx(volume, rel=1e-9)
    # the float64 mesh before the file: exact to rounding
    v, f = cad.solid_mesh(obj)
    t64 = v[f]
    v64 = np.einsum("ij,ij->i", t64[:, 0], np.cross(t64[:, 1], t64[:, 2])).sum() / 6.0
    assert v64 == pytest.approx(cad.outline(obj).area * b * 1e9, rel=1e-12)


def test_different_widths_need_an_explicit_depth(tmp_path):
    f = fr.FinRay(b={"contact": 0.02, "back": 0.02, "ribs": 0.015})
    with pytest.raises(fr.GeometryError, match="widths b differ"):
        cad.to_stl(f, tmp_path / "f.stl")
    v, faces = cad.solid_mesh(f, b=0.02)
    assert np.ptp(v[:, 2]) == pytest.approx(20.0)
    with pytest.raises(fr.ModelError, match="unknown format"):
        cad.export(f, tmp_path / "f.step")
    with pytest.raises(fr.ModelError, match="thickness"):
        cad.outline(f, thickness=-1.0)


@pytest.mark.parametrize("module, call", [
    ("ezdxf", lambda p: cad.to_dxf(fr.FinRay(), p / "f.dxf")),
    ("shapely", lambda p: cad.outline(fr.FinRay())),
    ("trimesh", lambda p: cad.to_stl(fr.FinRay(), p / "f.stl")),
])
def test_a_missing_optional_dependency_is_named(monkeypatch, tmp_path, module, call):
    for name in list(sys.modules):
        if name == module or name.startswith(module + "."):
            monkeypatch.setitem(sys.modules, name, None)
    monkeypatch.setitem(sys.modules, module, None)
    with pytest.raises(fr.MissingDependencyError, match=r"finray_rs\[cad\]") as info:
        call(tmp_path)
    assert module in str(info.value) and isinstance(info.value, fr.FinRayError)


def test_finray_export_command_writes_the_files(tmp_path, capsys):
    from finray_rs.cli import main

    out = [tmp_path / "f.dxf", tmp_path / "f.svg", tmp_path / "f.stl"]
    assert main(["export", *map(str, out), "--crossbeams", "3", "--h", "1.5", "--top-angle", "30"]) == 0
    assert all(p.stat().st_size > 0 for p in out)
    text = capsys.readouterr().out
    assert "mm" in text and str(out[2]) in text
    import math

    finger = fr.FinRay(n_crossbeams=3, h=0.0015, top_angle=math.radians(30.0))
    rings = dxf_rings(out[0])
    assert sum(shoelace(r) for r in rings) == pytest.approx(cad.outline(finger).area, rel=1e-12)
    assert main(["export", str(tmp_path / "f.iges")]) == 1
    assert "unknown format" in capsys.readouterr().err
    assert main(["export", str(tmp_path / "no" / "such" / "dir" / "f.svg")]) == 1
    assert "finray: error:" in capsys.readouterr().err
    # a scene's finger, and its options refused beside --scene
    scene = "examples/design_variants.toml"
    root = Path(__file__).resolve().parents[1]
    assert main(["export", str(tmp_path / "s.dxf"), "--scene", str(root / scene)]) == 0
    want = cad.outline(fr.FinRay(inclination=math.radians(-10.0))).area
    assert sum(shoelace(r) for r in dxf_rings(tmp_path / "s.dxf")) == pytest.approx(want, rel=1e-12)
    assert main(["export", str(tmp_path / "s.dxf"), "--scene", str(root / scene), "--h-ribs", "0.5"]) == 1
    assert "leave out --h-ribs" in capsys.readouterr().err
    # per-member thickness: sides --h, ribs --h-ribs
    assert main(["export", str(tmp_path / "r.dxf"), "--h", "1.2", "--h-ribs", "0.6"]) == 0
    want = cad.outline(fr.FinRay(h={"contact": 0.0012, "back": 0.0012, "ribs": 0.0006})).area
    assert sum(shoelace(r) for r in dxf_rings(tmp_path / "r.dxf")) == pytest.approx(want, rel=1e-12)


def test_finray_export_without_the_cad_extra_says_what_to_install(monkeypatch, tmp_path, capsys):
    from finray_rs.cli import main

    monkeypatch.setitem(sys.modules, "ezdxf", None)
    assert main(["export", str(tmp_path / "f.dxf")]) == 1
    err = capsys.readouterr().err
    assert "ezdxf" in err and "finray_rs[cad]" in err and "Traceback" not in err


# --- a model from a drawing --------------------------------------------------------------------

def draw_finray(path, finger, *, units=ezdxf.units.MM, scale=1e3, extra=None, supports=True, ribs_short=0.0,
                sides="two"):
    """The centerlines of ``finger`` as a designer would draw them: each side one entity from
    base to tip (the contact side a LINE, the back side a 2-point LWPOLYLINE; ``sides="one"``:
    both as one POLYLINE C0 -> T -> B0), each rib a LINE from the contact side to the back
    side, clamps as POINTs."""
    doc = ezdxf.new("R2010", units=units)
    msp = doc.modelspace()
    X, c, b = finger.nodes * scale, finger.contact_junctions, finger.back_junctions
    if sides == "one":
        msp.add_polyline2d([tuple(X[c[0]]), tuple(X[finger.tip]), tuple(X[b[0]])], dxfattribs={"layer": "SIDES"})
    else:
        msp.add_line(tuple(X[c[0]]), tuple(X[finger.tip]), dxfattribs={"layer": "SIDES"})
        msp.add_lwpolyline([tuple(X[b[0]]), tuple(X[finger.tip])], dxfattribs={"layer": "SIDES"})
    for j in range(1, finger.n_crossbeams + 1):
        end = X[b[j]] + (X[c[j]] - X[b[j]]) * (ribs_short / np.linalg.norm(X[c[j]] - X[b[j]]))
        msp.add_line(tuple(X[c[j]]), tuple(end), dxfattribs={"layer": "RIBS"})
    if supports:
        for k in (c[0], b[0]):
            msp.add_point(tuple(X[k]), dxfattribs={"layer": "CLAMPED"})
    msp.add_text("Fin-Ray, centerlines", dxfattribs={"layer": "NOTES"})
    if extra:
        extra(msp, X)
    doc.saveas(path)
    return path


def c2_displacement(frame_or_finger, xy, force=(0.8, 0.0)):
    loads = np.zeros((len(frame_or_finger.nodes), 3))
    i = int(np.argmin(np.linalg.norm(frame_or_finger.nodes - xy, axis=1)))
    loads[i, :2] = force
    return frame_or_finger.model.solve(loads).displacements[i]


@pytest.mark.parametrize("units, scale, sides", [(ezdxf.units.MM, 1e3, "two"), (ezdxf.units.M, 1.0, "two"),
                                                 (ezdxf.units.MM, 1e3, "one")])
def test_a_drawn_finray_is_the_parametric_finray(tmp_path, units, scale, sides):
    """Sides drawn as single entities, ribs ending on them (T-junctions split the sides), 4
    elements per drawn segment: the same frame as FinRay(elems_per_segment=4), so the same
    answer under 0.8 N at C2 (to rounding: the nodes are computed two ways)."""
    finger = fr.FinRay(elems_per_segment=4, h={"contact": 0.001, "back": 0.001, "ribs": 0.0008})
    path = draw_finray(tmp_path / "drawn.dxf", finger, units=units, scale=scale, sides=sides)
    frame = cad.model_from_dxf(path, {"SIDES": 0.001, "RIBS": 0.0008}, elems_per_segment=4)
    assert frame.model.n_elements == finger.model.n_elements and len(frame.nodes) == len(finger.nodes)
    assert frame.units == ("mm" if scale == 1e3 else "m")
    c2 = finger.nodes[finger.node(2)]
    frame.node_at(*c2)
    np.testing.assert_allclose(c2_displacement(frame, c2), c2_displacement(finger, c2), rtol=1e-9, atol=1e-15)


@settings(max_examples=10, deadline=None)
@given(k=st.integers(1, 6), top=st.floats(15.0, 45.0), incl=st.floats(-15.0, 15.0), eps=st.integers(1, 4))
def test_random_drawn_fingers_are_their_parametric_fingers(tmp_path_factory, k, top, incl, eps):
    """A drawing's joints are rigid, so the reference is the rigid FinRay."""
    try:
        finger = fr.FinRay(n_crossbeams=k, top_angle_deg=top, inclination_deg=incl, elems_per_segment=eps)
    except fr.GeometryError:
        assume(False)
    path = draw_finray(tmp_path_factory.mktemp("d") / "f.dxf", finger)
    frame = cad.model_from_dxf(path, 0.001, elems_per_segment=eps)
    assert frame.model.n_free_dofs == finger.model.n_free_dofs
    xy = finger.nodes[finger.node(max(1, k // 2))]
    np.testing.assert_allclose(c2_displacement(frame, xy, (0.3, 0.05)), c2_displacement(finger, xy, (0.3, 0.05)),
                               rtol=1e-9, atol=1e-15)


def test_an_exported_finger_reads_back_as_the_same_model(tmp_path):
    """to_dxf -> model_from_dxf (one element per drawn LINE): the same frame; the OUTLINE
    layer is ignored, the CLAMPED points are the supports."""
    finger = fr.FinRay(inclination_deg=10, h=0.0012)
    path = cad.to_dxf(finger, tmp_path / "f.dxf")
    frame = cad.model_from_dxf(path, 0.0012, elems_per_segment=1)
    assert frame.model.n_free_dofs == finger.model.n_free_dofs
    for node in (2, 4, 5):
        xy = finger.nodes[finger.node(node)]
        np.testing.assert_allclose(c2_displacement(frame, xy), c2_displacement(finger, xy), rtol=1e-9, atol=1e-15)


def test_member_thicknesses_read_back_from_the_layer_names(tmp_path):
    """to_dxf writes each element on CENTERLINE_<h>mm; model_from_dxf without a thickness
    takes h from there: a finger of three thicknesses reads back as the same model."""
    finger = fr.FinRay(h={"contact": 0.0012, "back": 0.001, "ribs": 0.0007}, n_crossbeams=3)
    path = cad.to_dxf(finger, tmp_path / "f.dxf")
    frame = cad.model_from_dxf(path, elems_per_segment=1)
    assert sorted(set(frame.layer)) == ["CENTERLINE_0.7mm", "CENTERLINE_1.2mm", "CENTERLINE_1mm"]
    d, mine = finger.model.description(), frame.model.description()
    assert np.allclose(sorted(d["I"]), sorted(mine["I"]), rtol=1e-12, atol=0)
    xy = finger.nodes[finger.node(2)]
    np.testing.assert_allclose(c2_displacement(frame, xy), c2_displacement(finger, xy), rtol=1e-9, atol=1e-15)
    plain = tmp_path / "plain.dxf"
    draw_finray(plain, finger)
    with pytest.raises(cad.DrawingError, match="no CENTERLINE_<h>mm layers"):
        cad.model_from_dxf(plain)


def test_a_member_grazing_the_base_has_no_flat_base():
    m = fr.Model(np.array([[0.0, 0.0], [0.05, 0.0], [0.05, 0.03]]), np.array([[0, 1], [1, 2]]), E=2e7, A=2e-5,
                 I=1.6e-12, supports={0: "clamped"})
    with pytest.raises(fr.GeometryError, match="grazing angle"):
        cad.outline(m, base=0.0)
    assert len(cad.outline(m).polygons) == 1  # a Model has no base plane by default


def test_drawing_errors_are_named(tmp_path):
    f = fr.FinRay()

    def expect(error, match, **kw):
        thickness = kw.pop("thickness", {"SIDES": 0.001, "RIBS": 0.001})
        E = kw.pop("E", 2e7)
        path = draw_finray(tmp_path / "bad.dxf", f, **kw)
        with pytest.raises(error, match=match) as info:
            cad.model_from_dxf(path, thickness, E=E)
        assert isinstance(info.value, fr.GeometryError) or error is fr.ModelError
        return info.value

    err = expect(cad.OpenGeometryError, r"short of another member", ribs_short=0.5)
    assert err.layer == "RIBS" and err.point is not None
    expect(cad.DanglingMemberError, "joined to nothing",
           extra=lambda msp, X: msp.add_line(tuple(X[f.tip]), tuple(X[f.tip] + (0, 20)), dxfattribs={"layer": "RIBS"}))
    expect(cad.DrawingError, "cross at",
           extra=lambda msp, X: msp.add_line((5, 5), (-5, 40), dxfattribs={"layer": "RIBS"}))
    expect(cad.DrawingError, "no supports", supports=False)
    expect(cad.DrawingError, "joined to no support",
           extra=lambda msp, X: [msp.add_lwpolyline([(100, 0), (120, 0), (110, 15)], close=True,
                                                    dxfattribs={"layer": "RIBS"})])
    expect(cad.DrawingError, "only LINE, LWPOLYLINE and POLYLINE",
           extra=lambda msp, X: msp.add_circle((10, 10), 3, dxfattribs={"layer": "RIBS"}))
    expect(cad.DrawingError, "bulges",
           extra=lambda msp, X: msp.add_lwpolyline([(0, 0, 0.5), (-10, 0)], format="xyb", dxfattribs={"layer": "RIBS"}))
    expect(cad.DrawingError, "on no member end",
           extra=lambda msp, X: msp.add_point((3, 3), dxfattribs={"layer": "CLAMPED"}))
    expect(fr.ModelError, r"E: no value for layer\(s\) \['RIBS'\]", E={"SIDES": 2e7})
    expect(cad.DrawingError, "no member lines on layers", thickness={"CONTACT": 0.001})
    not_dxf = tmp_path / "not.dxf"
    not_dxf.write_text("this is no drawing\n")
    with pytest.raises(cad.DrawingError, match="not a readable DXF"):
        cad.model_from_dxf(not_dxf, 0.001)
    with pytest.raises(cad.DrawingError, match="no such file"):
        cad.model_from_dxf(tmp_path / "missing.dxf", 0.001)
    with pytest.raises(fr.ModelError, match="elems_per_segment"):
        cad.model_from_dxf(draw_finray(tmp_path / "ok.dxf", f), 0.001, elems_per_segment=0)
    with pytest.raises(fr.ModelError, match="unknown support"):
        cad.model_from_dxf(tmp_path / "ok.dxf", 0.001, supports={"FIX": "glued"})
    with pytest.raises(fr.ModelError, match=r"thickness\['RIBS'\] must be a positive number"):
        cad.model_from_dxf(tmp_path / "ok.dxf", {"SIDES": 0.001, "RIBS": -1.0})


# --- a model from an SVG -------------------------------------------------------------------------

def draw_finray_svg(path, finger, *, extra="", rib_path=None, transform=False):
    """The centerlines of ``finger`` as an SVG in mm, (x, -y): both sides one polyline
    C0 -> T -> B0 in the group "sides", each rib a path with a relative line-to in the group
    "ribs", clamps as circles in the group CLAMPED."""
    X = finger.nodes * 1e3 * np.array([1.0, -1.0])
    c, b = finger.contact_junctions, finger.back_junctions
    sides = " ".join(f"{X[k, 0]:.12f},{X[k, 1]:.12f}" for k in (c[0], finger.tip, b[0]))
    ribs = "".join(
        f'<path id="rib{j}" d="{rib_path or "M"} {X[c[j], 0]:.12f} {X[c[j], 1]:.12f} '
        f'l {X[b[j], 0] - X[c[j], 0]:.12f},{X[b[j], 1] - X[c[j], 1]:.12f}"/>'
        for j in range(1, finger.n_crossbeams + 1))
    clamps = "".join(f'<circle cx="{X[k, 0]:.12f}" cy="{X[k, 1]:.12f}" r="0.5"/>' for k in (c[0], b[0]))
    t = ' transform="translate(1,0)"' if transform else ""
    path.write_text('<svg xmlns="http://www.w3.org/2000/svg" '
                    'xmlns:inkscape="http://www.inkscape.org/namespaces/inkscape">'
                    f'<g inkscape:label="sides" id="layer1"{t}><polyline points="{sides}"/></g>'
                    f'<g id="ribs">{ribs}</g><g id="CLAMPED">{clamps}</g>'
                    f'<text x="0" y="0">Fin-Ray</text>{extra}</svg>')
    return path


def test_a_finray_drawn_as_svg_is_the_parametric_finray(tmp_path):
    finger = fr.FinRay(elems_per_segment=4, h={"contact": 0.001, "back": 0.001, "ribs": 0.0008})
    path = draw_finray_svg(tmp_path / "drawn.svg", finger)
    frame = cad.model_from_svg(path, {"sides": 0.001, "ribs": 0.0008}, elems_per_segment=4)
    assert frame.model.n_elements == finger.model.n_elements and len(frame.nodes) == len(finger.nodes)
    c2 = finger.nodes[finger.node(2)]
    np.testing.assert_allclose(c2_displacement(frame, c2), c2_displacement(finger, c2), rtol=1e-9, atol=1e-15)


def test_an_exported_svg_reads_back_as_its_model(tmp_path):
    f = fr.FinRay(n_crossbeams=3, elems_per_segment=2, h={"contact": 0.0012, "back": 0.001, "ribs": 0.0008})
    frame = cad.model_from_svg(cad.to_svg(f, tmp_path / "f.svg"), elems_per_segment=1)
    assert frame.model.n_elements == f.model.n_elements and frame.model.n_free_dofs == f.model.n_free_dofs
    # every node of the model is a node of the frame to 1e-9 m (the file's 1e-9 mm digits)
    d = np.linalg.norm(frame.nodes[:, None, :] - f.nodes[None, :, :], axis=2).min(axis=0)
    assert d.max() <= 1e-9
    np.testing.assert_allclose(sorted(frame.thickness), sorted(np.sqrt(12 * f.I / f.A)), rtol=1e-9)
    xy = f.nodes[f.node(2)]
    np.testing.assert_allclose(c2_displacement(frame, xy), c2_displacement(f, xy), rtol=1e-7, atol=1e-15)


def test_svg_drawings_that_are_no_frame_are_named_errors(tmp_path):
    finger = fr.FinRay(elems_per_segment=2)
    h = {"sides": 0.001, "ribs": 0.001}
    with pytest.raises(cad.DrawingError, match="curve or arc"):
        p = draw_finray_svg(tmp_path / "c.svg", finger, extra='<g id="ribs2"><path d="M 0 0 C 1 1 2 2 3 3"/></g>')
        cad.model_from_svg(p, {**h, "ribs2": 0.001})
    with pytest.raises(cad.DrawingError, match="transform"):
        cad.model_from_svg(draw_finray_svg(tmp_path / "t.svg", finger, transform=True), h)
    with pytest.raises(cad.DrawingError, match="not a readable SVG"):
        (tmp_path / "bad.svg").write_text("<svg")
        cad.model_from_svg(tmp_path / "bad.svg", h)
    with pytest.raises(cad.DrawingError, match="no CENTERLINE"):
        cad.model_from_svg(draw_finray_svg(tmp_path / "n.svg", finger))
    with pytest.raises(cad.DrawingError, match="no supports"):
        p = draw_finray_svg(tmp_path / "s.svg", finger)
        p.write_text(p.read_text().replace('id="CLAMPED"', 'id="NOTES"'))
        cad.model_from_svg(p, h)
    with pytest.raises(fr.ModelError, match="unit"):
        cad.model_from_svg(draw_finray_svg(tmp_path / "u.svg", finger), h, unit="pt")
