"""The Fin-Ray finger builder (docs/scenes.md section 1, README.md FinRay)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import reference

fr = pytest.importorskip("finray_rs")

H = 0.072
W = 0.040
K = 4
EPS = 4
E_DEF, B_DEF, H_DEF = 2e7, 0.020, 0.001


@pytest.fixture(scope="module")
def fin():
    return fr.FinRay()


def expected_back_junction(j, H=H, W=W, k=K, phi=0.0):
    """Where rib j (from Cj = (0, jH/(k+1)) in direction (cos phi, sin phi)) meets x/W + y/H = 1."""
    yj = j * H / (k + 1)
    t = (1.0 - yj / H) / (math.cos(phi) / W + math.sin(phi) / H)
    return np.array([t * math.cos(phi), yj + t * math.sin(phi)])


# ---------------------------------------------------------------------------
# geometry and bookkeeping
# ---------------------------------------------------------------------------

def test_default_parameters_are_the_papers(fin):
    assert fin.height == pytest.approx(H)
    assert fin.width == pytest.approx(W)
    assert fin.top_angle == pytest.approx(math.atan(W / H), rel=1e-12)
    assert fin.n_crossbeams == K
    assert fin.inclination == 0.0
    assert fin.connection == "rigid"
    assert fin.elems_per_segment == EPS


def test_default_junction_coordinates(fin):
    nodes = fin.nodes
    cj = np.asarray(fin.contact_junctions)
    bj = np.asarray(fin.back_junctions)
    assert cj.shape == (K + 2,) and bj.shape == (K + 2,)
    for i in range(K + 2):
        assert np.allclose(nodes[cj[i]], [0.0, i * H / (K + 1)], rtol=0, atol=1e-15)
    assert np.allclose(nodes[bj[0]], [W, 0.0], rtol=0, atol=1e-15)
    for j in range(1, K + 1):
        # phi = 0: Bj = (W (1 - j/(k+1)), j H/(k+1))
        assert np.allclose(nodes[bj[j]], [W * (1 - j / (K + 1)), j * H / (K + 1)], rtol=0, atol=1e-15)
    assert bj[K + 1] == cj[K + 1] == fin.tip
    assert np.allclose(nodes[fin.tip], [0.0, H], rtol=0, atol=1e-15)


def test_node_i_is_contact_junction_i(fin):
    for i in range(K + 2):
        idx = fin.node(i)
        assert idx == fin.contact_junctions[i]
        assert np.allclose(fin.nodes[idx], [0.0, i * H / 5], rtol=0, atol=1e-15)


@pytest.mark.parametrize("bad", [-1, K + 2, 100])
def test_node_index_out_of_range_is_an_error(fin, bad):
    with pytest.raises((fr.ModelError, IndexError, ValueError)):
        fin.node(bad)


def test_counts_of_nodes_elements_and_members(fin):
    # contact and back sides: (k+1) segments of e elements each; ribs: e elements;
    # nodes: both sides (sharing T) plus the e-1 interior nodes of each rib
    n_el = 2 * (K + 1) * EPS + K * EPS
    n_nodes = (K + 1) * EPS + 1 + (K + 1) * EPS + K * (EPS - 1)
    assert fin.elements.shape == (n_el, 2)
    assert fin.nodes.shape == (n_nodes, 2)
    assert fin.model.n_nodes == n_nodes and fin.model.n_elements == n_el
    member = np.asarray(fin.member)
    assert member.shape == (n_el,)
    assert np.sum(member == 0) == (K + 1) * EPS
    assert np.sum(member == 1) == (K + 1) * EPS
    for j in range(1, K + 1):
        assert np.sum(member == 2 + j - 1) == EPS
    assert set(np.unique(member)) == set(range(K + 2))


def test_every_element_lies_on_its_member_and_segments_are_evenly_meshed(fin):
    nodes, elems, member = fin.nodes, fin.elements, np.asarray(fin.member)
    bj = fin.back_junctions
    lengths = np.linalg.norm(nodes[elems[:, 1]] - nodes[elems[:, 0]], axis=1)
    for e, (i, j) in enumerate(elems):
        p, q = nodes[i], nodes[j]
        if member[e] == 0:
            assert abs(p[0]) < 1e-15 and abs(q[0]) < 1e-15
            assert lengths[e] == pytest.approx(H / (K + 1) / EPS, rel=1e-12)
        elif member[e] == 1:
            for r in (p, q):
                assert r[0] / W + r[1] / H == pytest.approx(1.0, abs=1e-12)
            seg = np.linalg.norm(nodes[bj[1]] - nodes[bj[0]])
            assert lengths[e] == pytest.approx(seg / EPS, rel=1e-12)
        else:
            j_rib = member[e] - 1
            y = j_rib * H / (K + 1)
            assert p[1] == pytest.approx(y, abs=1e-15) and q[1] == pytest.approx(y, abs=1e-15)
            assert lengths[e] == pytest.approx(W * (1 - j_rib / (K + 1)) / EPS, rel=1e-12)


def test_ribs_connect_their_two_junctions(fin):
    elems, member = fin.elements, np.asarray(fin.member)
    for j in range(1, K + 1):
        ends = elems[member == 2 + j - 1].ravel()
        vals, counts = np.unique(ends, return_counts=True)
        # a chain: the two end nodes appear once, interior nodes twice
        assert set(vals[counts == 1]) == {fin.contact_junctions[j], fin.back_junctions[j]}
        assert np.all(counts[counts != 1] == 2)


def test_supports_clamp_C0_and_B0_only(fin):
    fixed = fin.model.fixed
    expected = np.zeros_like(fixed)
    expected[fin.contact_junctions[0]] = True
    expected[fin.back_junctions[0]] = True
    assert np.array_equal(fixed, expected)


def test_rigid_connection_has_no_releases_and_simple_releases_each_rib_end(fin):
    assert not np.any(fin.releases)
    s = fr.FinRay(connection="simple")
    rel = np.asarray(s.releases)
    member = np.asarray(s.member)
    elems = s.elements
    assert rel.shape == (len(elems), 2)
    assert not np.any(rel[member < 2])
    assert rel.sum() == 2 * K
    for j in range(1, K + 1):
        released_nodes = {elems[e, end] for e in np.nonzero(member == 1 + j)[0] for end in (0, 1) if rel[e, end]}
        assert released_nodes == {s.contact_junctions[j], s.back_junctions[j]}


def test_top_angle_sets_the_width():
    ang = math.radians(30.0)
    f = fr.FinRay(top_angle=ang)
    assert f.width == pytest.approx(H * math.tan(ang), rel=1e-12)
    assert f.top_angle == pytest.approx(ang, rel=1e-12)
    assert np.allclose(f.nodes[f.back_junctions[0]], [H * math.tan(ang), 0.0], rtol=0, atol=1e-15)


@pytest.mark.parametrize("phi_deg", [-10.0, 10.0, 25.0])
def test_inclined_ribs_meet_the_back_side_where_expected(phi_deg):
    phi = math.radians(phi_deg)
    f = fr.FinRay(inclination=phi)
    for j in range(1, K + 1):
        assert np.allclose(f.nodes[f.back_junctions[j]], expected_back_junction(j, phi=phi), rtol=0, atol=1e-14)


@pytest.mark.parametrize("k", [1, 2, 3, 5])
def test_number_of_crossbeams(k):
    f = fr.FinRay(n_crossbeams=k, elems_per_segment=2)
    assert len(f.contact_junctions) == k + 2
    assert f.model.n_elements == 2 * (k + 1) * 2 + k * 2
    for i in range(k + 2):
        assert np.allclose(f.nodes[f.node(i)], [0.0, i * H / (k + 1)], rtol=0, atol=1e-15)


# ---------------------------------------------------------------------------
# invalid geometry / parameters
# ---------------------------------------------------------------------------

PHI_B0 = -math.atan2(H / (K + 1), W)   # rib 1 aimed exactly at B0


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(inclination=math.radians(-80.0)),      # ribs point away from the back side
        dict(inclination=PHI_B0 - 0.02),            # rib 1 passes below B0
        dict(inclination=math.pi / 2),              # ribs run along the contact side
        dict(inclination=-math.pi / 2),
        dict(height=0.0),
        dict(height=-0.07),
        dict(width=0.0),
        dict(width=-0.04),
        dict(top_angle=0.0),
        dict(top_angle=math.pi / 2),
        dict(top_angle=-0.3),
    ],
    ids=repr,
)
def test_impossible_geometry_raises_geometry_error(kwargs):
    # API.md: GeometryError = "impossible Fin-Ray geometry (rib misses the back
    # side, H<=0, ...)": a non-positive size or a top angle outside (0, pi/2) is
    # such a geometry, and ribs at +-90 deg never reach the back side
    with pytest.raises(fr.GeometryError):
        fr.FinRay(**kwargs)


def test_rib_close_to_but_above_B0_is_valid():
    f = fr.FinRay(inclination=PHI_B0 + 0.02)
    p = f.nodes[f.back_junctions[1]]
    assert 0.0 < p[1] < 0.01 * H * 5


def test_top_angle_and_width_together_is_a_model_error():
    with pytest.raises(fr.ModelError):
        fr.FinRay(width=0.04, top_angle=0.5)


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(connection="welded"),
        dict(height=math.nan),
        dict(elems_per_segment=0),
        dict(E=-1.0),
        dict(h=0.0),
        dict(b={"ribs": -0.01}),
        dict(E={"rib": 1e7}),   # misspelt member key must not be silently ignored
    ],
    ids=repr,
)
def test_invalid_parameters_raise_model_error(kwargs):
    with pytest.raises(fr.ModelError):
        fr.FinRay(**kwargs)


# ---------------------------------------------------------------------------
# stiffness and sections
# ---------------------------------------------------------------------------

def _section_arrays(f, E=E_DEF, b=B_DEF, h=H_DEF):
    member = np.asarray(f.member)

    def per_member(v, default):
        d = {"contact": default, "back": default, "ribs": default}
        if isinstance(v, dict):
            d.update(v)
        else:
            d = {k_: v for k_ in d}
        return np.where(member == 0, d["contact"], np.where(member == 1, d["back"], d["ribs"])).astype(float)

    Ev, bv, hv = per_member(E, E_DEF), per_member(b, B_DEF), per_member(h, H_DEF)
    return Ev, bv * hv, bv * hv**3 / 12.0


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(),
        dict(connection="simple"),
        dict(E={"ribs": 1e7}, h={"contact": 0.0015}),
        dict(E=3e7, b=0.01, inclination=0.1, n_crossbeams=3, elems_per_segment=3),
    ],
    ids=repr,
)
def test_undeformed_tangent_is_the_linear_frame_of_the_geometry(kwargs):
    f = fr.FinRay(**kwargs)
    E, A, I = _section_arrays(f, **{k_: kwargs[k_] for k_ in ("E", "b", "h") if k_ in kwargs})
    K_lib = f.model.tangent_dense(np.zeros((f.model.n_nodes, 3)))
    K_ref = reference.linear_frame_stiffness(f.nodes, f.elements, E, A, I, f.releases)
    # A = b h, I = b h^3/12 per member; eq. 18 at the undeformed state is the
    # textbook frame: round-off only. Rotations scaled by a segment length.
    s = np.tile([1.0, 1.0, H / 5], f.model.n_nodes)
    Ks, Kr = K_lib * s[:, None] * s[None, :], K_ref * s[:, None] * s[None, :]
    assert np.linalg.norm(Ks - Kr) <= 1e-10 * np.linalg.norm(Kr)


def test_small_load_matches_linear_frame_solution():
    f = fr.FinRay()
    F = f.point_load(2, 1e-4)
    # central difference in the load cancels the O(F) nonlinear term: at 1e-4 N
    # (the paper's loads are 0.2..0.8 N) what remains is ~1e-8 relative
    opts = dict(increments=1, tol=1e-6, tol_disp=1e-14)
    u = (f.model.solve(F, **opts).displacements - f.model.solve(-F, **opts).displacements) / 2.0
    E, A, I = _section_arrays(f)
    u_lin = reference.linear_solution(f.nodes, f.elements, E, A, I, f.model.fixed, F, f.releases)
    scale = np.array([1.0, 1.0, H])
    err = np.abs((u - u_lin) * scale).max() / np.abs(u_lin * scale).max()
    assert err < 1e-6, err


# ---------------------------------------------------------------------------
# loads and solutions
# ---------------------------------------------------------------------------

def test_point_load_pushes_node_i_toward_the_back_side(fin):
    F = fin.point_load(2, 0.8)
    assert F.shape == (fin.model.n_nodes, 3)
    expected = np.zeros_like(F)
    expected[fin.node(2), 0] = 0.8
    assert np.array_equal(F, expected)


@pytest.fixture(scope="module")
def default_solution(fin):
    return fin.solve(2, 0.8, tol=1e-10)


def test_paper_load_at_node_2_solves_and_moves_the_node_toward_the_back(fin, default_solution):
    sol = default_solution
    assert sol.converged
    u, w, th = sol.displacements[fin.node(2)]
    assert u > 0.0
    # 0.8 N on this finger gives millimetres (measured 11.5 mm), not metres
    # nor micrometres
    assert 1e-3 < math.hypot(u, w) < 0.03


def test_reactions_balance_the_applied_load(fin, default_solution):
    sol = default_solution
    F = fin.point_load(2, 0.8)
    total = sol.reactions[:, :2].sum(axis=0) + F[:, :2].sum(axis=0)
    # force balance of the whole finger; solved to tol 1e-10, checked at 1e-8
    assert np.all(np.abs(total) <= 1e-8 * 0.8)
    # moment balance about the origin with the deformed positions
    allF = sol.reactions + F
    x, y = sol.positions[:, 0], sol.positions[:, 1]
    moment = np.sum(allF[:, 2] + x * allF[:, 1] - y * allF[:, 0])
    assert abs(moment) <= 1e-8 * 0.8 * H
    # reactions only at the two clamps
    supported = {fin.contact_junctions[0], fin.back_junctions[0]}
    for i in range(fin.model.n_nodes):
        if i not in supported:
            assert np.all(sol.reactions[i] == 0.0)


def test_simple_connection_is_more_compliant_than_rigid(fin, default_solution):
    s = fr.FinRay(connection="simple")
    sol_s = s.solve(2, 0.8)
    d_rigid = np.linalg.norm(default_solution.displacements[fin.node(2), :2])
    d_simple = np.linalg.norm(sol_s.displacements[s.node(2), :2])
    # pinned rib ends remove moment paths: strictly larger deflection
    # (measured 22.7 mm vs 11.5 mm)
    assert d_simple > d_rigid * 1.01, (d_simple, d_rigid)


def test_softer_ribs_make_the_finger_more_compliant(fin, default_solution):
    soft = fr.FinRay(E={"ribs": E_DEF / 4})
    d_soft = np.linalg.norm(soft.solve(2, 0.8).displacements[soft.node(2), :2])
    d_def = np.linalg.norm(default_solution.displacements[fin.node(2), :2])
    assert d_soft > d_def


def test_mesh_refinement_changes_node_2_displacement_by_less_than_one_percent(fin, default_solution):
    fine = fr.FinRay(elems_per_segment=8)
    d4 = default_solution.displacements[fin.node(2), :2]
    d8 = fine.solve(2, 0.8, tol=1e-10).displacements[fine.node(2), :2]
    # junction nodes coincide in both meshes. Measured (finray_rs 0.1.0):
    # d4 = (11.228, -2.477) mm, |d4| = 11.50 mm; |d8 - d4|/|d8| = 2.3e-3 and
    # |d16 - d8|/|d16| = 6.0e-4 (ratio 3.8: the element's O(h^2) error)
    rel = np.linalg.norm(d8 - d4) / np.linalg.norm(d8)
    assert rel < 0.01, (d4, d8, rel)


def test_one_and_ten_increments_reach_the_same_equilibrium(fin, default_solution):
    one = fin.solve(2, 0.8, increments=1, tol=1e-10)
    d1 = one.displacements
    d10 = default_solution.displacements
    scale = np.array([1.0, 1.0, H])
    # path independence of an elastic (conservative) problem; both solved to 1e-10
    err = np.abs((d1 - d10) * scale).max() / np.abs(d10 * scale).max()
    assert err < 1e-7, err


@pytest.mark.parametrize("i", [1, 2, 3, 4, 5])
def test_loads_at_every_node_including_the_tip_solve(fin, i):
    sol = fin.solve(i, 0.4)
    assert sol.converged
    assert sol.displacements[fin.node(i), 0] > 0.0
