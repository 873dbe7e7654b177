"""Path following from Python: arc-length and displacement control, critical points, the
maximum allowable force of a Fin-Ray finger (docs/scenes.md section 1)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import reference

fr = pytest.importorskip("finray_rs")

from structures import lee_frame, point_load, polyline, shallow_arch  # noqa: E402


def test_negative_pivots_equal_dense_numpy_negative_eigenvalues_along_lees_frame():
    # Sylvester's law of inertia: the LDL^T's negative pivots count the negative
    # eigenvalues of the constrained tangent; checked with numpy.linalg.eigvalsh at every
    # state of a path that goes through both limit points (0 -> 1 -> 0 negatives).
    m, ln = lee_frame(1)
    sol = m.solve_arclength(point_load(m, ln, (0, -1, 0)), initial_load_step=0.2,
                            max_load_factor=3.0)
    free = ~m.fixed.reshape(-1)
    counts = []
    for state, neg in zip(sol.states, sol.negative_eigenvalues):
        K = m.tangent_dense(state)[np.ix_(free, free)]
        ev = np.linalg.eigvalsh(K)
        counts.append(int(np.sum(ev < 0)))
        assert int(neg) == counts[-1]
    assert max(counts) == 1 and counts[0] == 0 and counts[-1] == 0


def test_negative_pivots_equal_dense_eigenvalues_on_the_shallow_arch_branches():
    # The flat arch's unstable branch between its limit points has one negative eigenvalue,
    # the higher arch's path after bifurcation and limit point two.
    for half, thick, expect in ((5.0, 0.5, 1), (10.0, 0.5, 2)):
        m, crown = shallow_arch(20, half, thick)
        sol = m.solve_arclength(point_load(m, crown, (0, -1, 0)), initial_load_step=2.0,
                                max_load_factor=1e4, max_critical_points=2)
        free = ~m.fixed.reshape(-1)
        for state, neg in zip(sol.states, sol.negative_eigenvalues):
            ev = np.linalg.eigvalsh(m.tangent_dense(state)[np.ix_(free, free)])
            assert int(neg) == int(np.sum(ev < 0))
        assert max(sol.negative_eigenvalues) >= expect


def test_lee_frame_limit_points_and_negative_load_from_python():
    m, ln = lee_frame(4)
    sol = m.solve_arclength(point_load(m, ln, (0, -1, 0)), initial_load_step=0.2,
                            max_load_factor=5.0)
    assert sol.stop_reason == "max_load_factor" and sol.load_factors[-1] == 5.0
    kinds = [c.kind for c in sol.critical_points]
    assert kinds[:2] == ["limit", "limit"]
    c1, c2 = sol.critical_points[:2]
    # the values of rust/tests/path_following.rs at n = 4 (1.85825, -0.94653; the exact rod
    # gives 1.855673, -0.941443, see the tests at the end of this file)
    assert c1.load_factor == pytest.approx(1.85825, rel=1e-4)
    assert c2.load_factor == pytest.approx(-0.94653, rel=1e-4)
    assert sol.load_factors.min() < 0
    assert c1.state.shape == (m.n_nodes, 3) and c1.mode.shape == (m.n_nodes, 3)
    assert np.all(c1.mode[m.fixed] == 0)
    assert len(sol.path_length) == len(sol.load_factors)
    assert np.all(np.diff(sol.path_length) > 0)


def test_arc_length_reaches_pl2_over_ei_ten_on_the_elastica():
    # Bisshopp & Drucker elastica (tests/reference.py), 64 elements: O(h^2) error ~3e-5.
    n = 64
    nodes, elems = polyline([(0, 0), (1, 0)], [n])
    m = fr.Model(nodes, elems, E=1.0, A=1e7, I=1.0, supports={0: "clamped"})
    sol = m.solve_arclength(point_load(m, n, (0, -10, 0)))
    u, w, th = reference.elastica_cantilever_tip(10.0)
    tip = sol.states[-1][n]
    assert sol.load_factors[-1] == 1.0
    assert np.hypot(tip[0] - u, tip[1] - w) / np.hypot(u, w) < 1e-4
    assert abs(tip[2] - th) / abs(th) < 1e-4
    # load control in one step lands on the same equilibrium
    lc = m.solve(point_load(m, n, (0, -10, 0)), increments=None)
    np.testing.assert_allclose(lc.states[-1][n], tip, atol=1e-7)


def test_displacement_control_passes_both_limit_points_of_the_snapping_arch():
    m, crown = shallow_arch(40, 5.0, 0.5)
    F = point_load(m, crown, (0, -1, 0))
    rise = 100 * (1 - math.cos(math.radians(5.0)))
    d = m.solve_displacement(crown, "w", -2 * rise, F, increments=20)
    a = m.solve_arclength(F, initial_load_step=2.0, max_load_factor=1e4,
                          max_displacement=(crown, "w", 2.2 * rise))
    assert d.stop_reason == "target" and a.stop_reason == "max_displacement"
    assert [c.kind for c in d.critical_points] == ["limit", "limit"]
    for cd, ca in zip(d.critical_points, a.critical_points):
        assert cd.load_factor == pytest.approx(ca.load_factor, rel=1e-6)
    assert d.states[-1][crown, 1] == pytest.approx(-2 * rise, rel=1e-12)
    # past the snap the arch is stable again and carries more than the first limit load
    assert d.negative_eigenvalues[-1] == 0
    assert a.load_factors[-1] > a.critical_points[0].load_factor


def test_finray_max_allowable_force_is_the_first_critical_point():
    f = fr.FinRay()
    r = f.max_allowable_force(4)
    assert r.found and r.kind == "limit"
    assert r.node == f.node(4)
    # measured with this mesh (4 elements per segment; rust/tests/path_following.rs: the
    # mesh-converged value is 1.623 N, this mesh is 10 % high)
    assert r.force == pytest.approx(1.79432, rel=1e-4)
    np.testing.assert_allclose(r.displacement, r.critical_point.state[r.node, :2])
    assert r.magnitude == pytest.approx(float(np.hypot(*r.displacement)))
    assert r.solution.stop_reason == "critical_points"
    # the structure is stable below it: load control reaches 0.95 F, and fails past 1.05 F
    # saying a limit point was passed
    below = f.solve(4, 0.95 * r.force)
    assert below.stable
    with pytest.raises(fr.ConvergenceError, match="limit point"):
        f.solve(4, 1.05 * r.force)


def test_finray_max_allowable_force_does_not_depend_on_the_reference_force():
    f = fr.FinRay(elems_per_segment=2)
    a = f.max_allowable_force(3)
    b = f.max_allowable_force(3, reference_force=0.25)
    assert a.found and b.found
    assert a.force == pytest.approx(b.force, rel=1e-6)


def test_finray_path_is_continued_past_collapse():
    f = fr.FinRay(elems_per_segment=2)
    r = f.max_allowable_force(4, continue_past=True, max_steps=60)
    sol = r.solution
    assert len(sol.critical_points) >= 1
    assert len(sol.load_factors) > r.critical_point.step + 5
    assert r.force == pytest.approx(f.max_allowable_force(4).force, rel=1e-9)


def test_max_allowable_force_reports_none_below_max_force():
    f = fr.FinRay(elems_per_segment=2)
    r = f.max_allowable_force(4, max_force=0.05)
    assert not r.found and r.force == math.inf and r.kind is None
    assert r.solution.stop_reason == "max_load_factor"
    assert r.solution.load_factors[-1] == pytest.approx(0.05)


def test_bad_path_following_input_raises_named_errors():
    m, ln = lee_frame(1)
    F = point_load(m, ln, (0, -1, 0))
    with pytest.raises(fr.ModelError):
        m.solve_arclength(np.zeros((m.n_nodes, 3)))        # nothing to follow
    with pytest.raises(fr.ModelError):
        m.solve_arclength(F[:-1])
    with pytest.raises(fr.OptionsError):
        m.solve_arclength(F, arc_length=-1.0)
    with pytest.raises(fr.OptionsError):
        m.solve_arclength(F, max_steps=0)
    with pytest.raises(fr.OptionsError):
        m.solve_arclength(F, psi=float("nan"))
    with pytest.raises(fr.OptionsError, match="max_arc_length"):
        m.solve_arclength(F, max_arc_length=-0.1)
    with pytest.raises(fr.ModelError):
        m.solve_arclength(F, max_displacement=(m.n_nodes, "u", 1.0))
    with pytest.raises(fr.OptionsError):
        m.solve_displacement(0, "u", 1.0, F)                 # a pinned dof
    with pytest.raises(fr.ModelError):
        m.solve_displacement(ln, "x", 1.0, F)
    with pytest.raises(fr.OptionsError):
        m.solve_displacement(ln, "w", 0.0, F)
    with pytest.raises(fr.ModelError):
        fr.FinRay().max_allowable_force(9)
    with pytest.raises(fr.OptionsError):
        fr.FinRay().max_allowable_force(4, reference_force=0.0)


def test_a_failed_arclength_solve_keeps_its_path():
    m, ln = lee_frame(1)
    F = point_load(m, ln, (0, -1, 0))
    # one Newton iteration per step cannot converge anything: the error keeps the start
    with pytest.raises(fr.ConvergenceError) as ei:
        m.solve_arclength(F, max_iter=1, min_arc_ratio=0.1)
    sol = ei.value.solution
    assert not sol.converged and len(sol.load_factors) >= 1
    assert sol.critical_points == ()


from hypothesis import given, strategies as st  # noqa: E402


@given(
    half=st.floats(3.0, 20.0),
    thick=st.floats(0.3, 2.0),
    offset=st.floats(-0.3, 0.3),
    clamped=st.booleans(),
)
def test_negative_pivots_equal_dense_eigenvalue_count_on_random_arches(half, thick, offset, clamped):
    # Any shallow arch, load anywhere near the crown, pinned or clamped: at every state of
    # the arc-length path (which may cross limit points and bifurcations) the LDL^T's
    # negative pivots equal numpy's count of negative eigenvalues.
    n = 10
    a = math.radians(half)
    t = np.pi / 2 + a - 2 * a * np.arange(n + 1) / n
    nodes = np.column_stack([100 * np.cos(t), 100 * np.sin(t)])
    elems = np.column_stack([np.arange(n), np.arange(1, n + 1)])
    sup = "clamped" if clamped else "pinned"
    m = fr.Model(nodes, elems, E=1e6, A=thick, I=thick**3 / 12, supports={0: sup, n: sup})
    node = n // 2 + int(round(offset * n))
    F = point_load(m, node, (0, -1, 0))
    sol = m.solve_arclength(F, initial_load_step=5.0, max_load_factor=1e5, max_steps=25,
                            max_critical_points=2)
    free = ~m.fixed.reshape(-1)
    for state, neg in zip(sol.states, sol.negative_eigenvalues):
        ev = np.linalg.eigvalsh(m.tangent_dense(state)[np.ix_(free, free)])
        # eigenvalues within round-off of zero would make the count ambiguous; a converged
        # state sits there only by accident
        if np.min(np.abs(ev)) < 1e-9 * np.max(np.abs(ev)):
            continue
        assert int(neg) == int(np.sum(ev < 0))


DESIGNS = [dict(n_crossbeams=k) for k in (2, 3, 5)] + [
    dict(top_angle=math.radians(20)), dict(top_angle=math.radians(40)),
    dict(inclination=math.radians(-10)), dict(inclination=math.radians(10)),
    dict(connection="simple"),
]


@pytest.mark.parametrize("design", DESIGNS, ids=lambda d: "-".join(f"{k}={v:.3g}" if isinstance(v, float) else f"{k}={v}" for k, v in d.items()))
def test_max_allowable_force_over_the_design_study_is_consistent_with_load_control(design):
    # The paper's design studies (docs/scenes.md section 1), every contact node: a found
    # force is where the tangent stops being positive definite. Load control to 98 % of it
    # stays stable; none found means a stable path up to max_force / max_displacement.
    f = fr.FinRay(**design)
    found = 0
    for i in range(1, f.n_crossbeams + 2):
        r = f.max_allowable_force(i)
        if not r.found:
            assert r.force == math.inf and r.solution.stop_reason in ("max_load_factor", "max_displacement")
            assert all(int(n) == 0 for n in r.solution.negative_eigenvalues)
            continue
        found += 1
        if r.kind == "self-contact":
            # members touch before any critical point: just below the force the finger is
            # stable and free of self-contact, just above it touches (checked on load-control
            # solves, independently of the traced path)
            from finray_rs.selfcontact import first_self_contact

            below = f.solve(i, (1 - 1e-6) * r.force)
            assert below.stable and first_self_contact(f, below.states[-1:]) is None
            above = f.model.solve(f.point_load(i, (1 + 1e-6) * r.force))
            assert first_self_contact(f, above.states[-1:]) is not None
            # and FinRay.solve does not return that state: it raises, keeping the path before
            with pytest.raises(fr.SelfContactError) as err:
                f.solve(i, (1 + 1e-6) * r.force)
            assert first_self_contact(f, err.value.solution.states) is None
            continue
        assert r.kind in ("limit", "bifurcation") and r.force > 0
        assert f.solve(i, 0.98 * r.force).stable
        # Past it, load control never returns a stable state: it fails saying a limit
        # point was passed, or (a bifurcation, or a limit point with an unstable branch
        # close by: at the tip, where the back side buckles, the mode-load alignment is
        # ~1e-3) converges onto an unstable equilibrium and reports its negative eigenvalue.
        try:
            beyond = f.solve(i, 1.02 * r.force)
        except fr.ConvergenceError as e:
            assert "limit point" in str(e)
        else:
            assert not beyond.stable
    assert found >= 1


# ---------------------------------------------------------------------------
# Lee's frame and Williams' toggle against the exact rod solution
# ---------------------------------------------------------------------------
# The published curves of these frames (Lee, Manuel & Rossow 1968 for the frame, an
# inextensible elastica by elliptic integrals; Williams 1964 for the toggle) could not be
# retrieved here, so the reference is the exact solution of the same rod theory, computed
# independently by shooting (tests/reference.py, ShootingFrame: ODE tolerance 1e-12,
# limit points refined by Brent). Its formulation is checked against the linear beam
# solution below; the finite element must converge to it at O(h^2).

LEE_VERTICES = [(0, 0), (0, 120), (24, 120), (120, 120)]
TOGGLE = dict(vertices=[(-12.943, 0), (0, 0.386), (12.943, 0)], b=0.753, h=0.243, E=10.3e6)


@pytest.fixture(scope="module")
def lee_exact():
    """Limit loads (max, min) of Lee's frame, extensible (EA = 4320) and inextensible."""
    out = {}
    for EA in (720.0 * 6.0, math.inf):
        frame = reference.ShootingFrame(LEE_VERTICES, ("pinned", "pinned"), 720.0 * 2.0, EA,
                                        load_at=2)
        path = frame.trace(np.zeros(3), 0.05, 3.0, P_min=-3.0)
        out[EA] = [p for p, _ in frame.limit_points(path)]
    return out


def test_shooting_reference_reproduces_the_linear_frame_at_small_load():
    # The shooting ODEs (signs, kinks, load jump) against the linear stiffness-matrix
    # solution of Lee's frame: relative difference O(P) at P = 1e-5.
    frame = reference.ShootingFrame(LEE_VERTICES, ("pinned", "pinned"), 1440.0, 4320.0,
                                    load_at=2)
    P = 1e-5
    corner, load_pt = frame.integrate(frame.solve(P), P, record=True)[[1, 2]]
    nodes, elems = polyline(LEE_VERTICES, [5, 1, 4])
    fixed = np.zeros((len(nodes), 3), bool)
    fixed[[0, -1], :2] = True
    loads = np.zeros((len(nodes), 3))
    loads[6] = (0, -P, 0)
    lin = reference.linear_solution(nodes, elems, 720.0, 6.0, 2.0, fixed, loads)
    for got, node in ((corner, 5), (load_pt, 6)):
        disp = got[:2] - nodes[node]
        np.testing.assert_allclose(disp, lin[node, :2], rtol=1e-4, atol=1e-4 * abs(lin[6, 1]))
        assert got[2] == pytest.approx(lin[node, 2], rel=1e-4)


def test_lee_frame_limit_loads_converge_to_the_exact_rod_at_second_order(lee_exact):
    # exact (EA = 4320): max 1.855673, min -0.941443; measured errors of the finite
    # element at n = 4 / 8 / 16 elements per 24: max 1.39e-3 / 3.48e-4 / 8.7e-5,
    # min 5.4e-3 / 1.35e-3 / 3.4e-4 (too stiff, O(h^2)).
    exact = lee_exact[720.0 * 6.0]
    assert exact[0] == pytest.approx(1.85567, abs=1e-5) and exact[1] < 0
    errors = []
    for n in (4, 8):
        m, ln = lee_frame(n)
        sol = m.solve_arclength(point_load(m, ln, (0, -1, 0)), initial_load_step=0.2,
                                max_load_factor=5.0)
        got = [c.load_factor for c in sol.critical_points[:2]]
        errors.append([(g - e) / abs(e) for g, e in zip(got, exact)])
    (max4, min4), (max8, min8) = errors
    assert 0 < max8 < 4e-4 and 0 < -min8 < 1.5e-3  # the element is too stiff
    for coarse, fine in ((max4, max8), (min4, min8)):
        assert 3.7 < coarse / fine < 4.3
        # Richardson extrapolation of n = 4, 8 removes the O(h^2) term
        assert abs((4 * fine - coarse) / 3) < 2e-5


def test_lee_frame_inextensible_limit_is_lee_manuels_elastica(lee_exact):
    # Lee et al. (1968) solved the inextensible frame (exact here: max 1.855875, min
    # -0.942129). With EA x 100 the finite element (n = 8) approaches it with the same
    # discretization error as the extensible frame, and the change that extensibility
    # makes (exact: -2.02e-4 / +6.86e-4) is reproduced to a few per cent.
    ext, inext = lee_exact[720.0 * 6.0], lee_exact[math.inf]
    got = {}
    for A in (6.0, 600.0):
        nodes, elems = polyline(LEE_VERTICES, [40, 8, 32])
        m = fr.Model(nodes, elems, E=720.0, A=A, I=2.0,
                     supports={0: "pinned", len(nodes) - 1: "pinned"})
        sol = m.solve_arclength(point_load(m, 48, (0, -1, 0)), initial_load_step=0.2,
                                max_load_factor=5.0, max_steps=1000)
        assert sol.stop_reason == "max_load_factor"
        got[A] = [c.load_factor for c in sol.critical_points[:2]]
    assert 0 < (got[600.0][0] - inext[0]) / inext[0] < 4e-4
    assert 0 < (inext[1] - got[600.0][1]) / -inext[1] < 1.5e-3
    for k in (0, 1):
        fe_change = got[6.0][k] - got[600.0][k]
        assert fe_change == pytest.approx(ext[k] - inext[k], rel=0.03)


def test_williams_toggle_limit_loads_converge_to_the_exact_rod():
    # Clamped toggle, apex load: exact rod limit loads 33.8704 lb (snap-through maximum)
    # and 31.2818 lb (the minimum after it); the finite element at n = 4 / 8 / 16 per
    # member is 5.27 % / 1.29 % / 0.32 % too stiff.
    t = TOGGLE
    EI, EA = t["E"] * t["b"] * t["h"] ** 3 / 12, t["E"] * t["b"] * t["h"]
    frame = reference.ShootingFrame(t["vertices"], ("clamped", "clamped"), EI, EA, load_at=1)
    exact = [p for p, _ in frame.limit_points(frame.trace(np.zeros(3), 1.0, 60.0))]
    assert len(exact) == 2 and exact[0] == pytest.approx(33.8704, abs=1e-3)
    errors = []
    for n in (8, 16):
        nodes, elems = polyline(t["vertices"], [n, n])
        m = fr.Model(nodes, elems, E=t["E"], A=t["b"] * t["h"], I=t["b"] * t["h"] ** 3 / 12,
                     supports={0: "clamped", 2 * n: "clamped"})
        sol = m.solve_arclength(point_load(m, n, (0, -1, 0)), initial_load_step=2.0,
                                max_load_factor=1e4, max_displacement=(n, "w", 1.0))
        assert [c.kind for c in sol.critical_points] == ["limit", "limit"]
        errors.append([(c.load_factor - e) / e for c, e in zip(sol.critical_points, exact)])
    (max8, min8), (max16, min16) = errors
    assert 0 < max16 < 3.5e-3 and 0 < min16 < 3.5e-3
    for coarse, fine in ((max8, max16), (min8, min16)):
        assert 3.8 < coarse / fine < 4.3
        # Richardson extrapolation (n = 4, 8 still leaves 2.9e-4 of higher order)
        assert abs((4 * fine - coarse) / 3) < 5e-5


# Circular arches against the exact rod (ShootingFrame.circular_arch); the values are also
# written into rust/tests/path_following.rs, so this checks them too.

def test_shooting_reference_reproduces_the_linear_arch_at_small_load():
    # curvature terms of the shooting ODEs against the linear stiffness solution of a fine
    # polygon (400 chords: polygon error ~1e-5) of the 10-degree pinned arch
    th = 0.5
    arch = reference.ShootingFrame.circular_arch(100.0, math.radians(10.0), ("pinned", "pinned"),
                                                 1e6 * th**3 / 12, 1e6 * th)
    P = 1e-3
    crown = arch.integrate(arch.solve(P), P, record=True)[1]
    n = 400
    t = np.pi / 2 + math.radians(10.0) * (1 - 2 * np.arange(n + 1) / n)
    nodes = np.column_stack([100 * np.cos(t), 100 * np.sin(t)])
    elems = np.column_stack([np.arange(n), np.arange(1, n + 1)])
    fixed = np.zeros((n + 1, 3), bool)
    fixed[[0, n], :2] = True
    loads = np.zeros((n + 1, 3))
    loads[n // 2, 1] = -P
    lin = reference.linear_solution(nodes, elems, 1e6, th, th**3 / 12, fixed, loads)
    assert crown[1] - 100.0 == pytest.approx(lin[n // 2, 1], rel=1e-4)
    assert abs(crown[0]) < 1e-9 and abs(crown[2]) < 1e-9  # symmetric


@pytest.mark.parametrize("half, kinds, exact", [
    (10.0, ["bifurcation", "limit"], [65.678099, 73.063054]),
    (5.0, ["limit", "limit"], [45.270074, 29.632633]),
])
def test_shallow_arch_critical_points_converge_to_the_exact_rod(half, kinds, exact):
    # measured errors n = 40 / 80: 10 deg: bifurcation 1.87e-3 / 4.67e-4, limit 3.20e-3 /
    # 8.0e-4; 5 deg: -4.0e-4 / -1.0e-4, 6.7e-4 / 1.67e-4 (O(h^2))
    th = 0.5
    arch = reference.ShootingFrame.circular_arch(100.0, math.radians(half), ("pinned", "pinned"),
                                                 1e6 * th**3 / 12, 1e6 * th)
    ref = arch.critical_points(arch.trace(np.zeros(3), 1.0, 200.0, P_min=0.0, max_steps=300))
    assert [k for k, _, _ in ref] == kinds
    np.testing.assert_allclose([p for _, p, _ in ref], exact, rtol=2e-7)
    errors = []
    for n in (40, 80):
        m, crown = shallow_arch(n, half, th)
        sol = m.solve_arclength(point_load(m, crown, (0, -1, 0)), initial_load_step=2.0,
                                max_load_factor=1e4, max_critical_points=2)
        assert [c.kind for c in sol.critical_points] == kinds
        errors.append([(c.load_factor - e) / e for c, e in zip(sol.critical_points, exact)])
    for coarse, fine in zip(*errors):
        assert 3.8 < coarse / fine < 4.2
        assert abs(fine) < 1e-3


def test_deep_arch_limit_load_converges_to_the_exact_rod():
    # DaDeppo & Schmidt (1975): P R^2/EI = 8.97; exact rod (EA R^2/EI = 1e6) 897.2949; the
    # element (n = 40 / 80) is 4.2e-3 / 1.07e-3 too stiff
    arch = reference.ShootingFrame.circular_arch(100.0, math.radians(107.5),
                                                 ("clamped", "pinned"), 1e6, 1e8)
    path = arch.trace(np.zeros(3), 20.0, 1000.0, max_steps=120)
    peak = int(np.argmax(path[:, 3]))
    (kind, exact, _), = arch.critical_points(path[: peak + 2])
    assert kind == "limit" and exact == pytest.approx(897.29495, rel=1e-7)
    assert round(exact / 100, 2) == 8.97
    errors = []
    for n in (40, 80):
        a = math.radians(107.5)
        t = np.pi / 2 + a - 2 * a * np.arange(n + 1) / n
        nodes = np.column_stack([100 * np.cos(t), 100 * np.sin(t)])
        elems = np.column_stack([np.arange(n), np.arange(1, n + 1)])
        m = fr.Model(nodes, elems, E=1e6, A=100.0, I=1.0,
                     supports={0: "clamped", n: "pinned"})
        sol = m.solve_arclength(point_load(m, n // 2, (0, -1, 0)), initial_load_step=100.0,
                                max_load_factor=2000.0, max_critical_points=1)
        (c,) = sol.critical_points
        errors.append((c.load_factor - exact) / exact)
    assert 3.8 < errors[0] / errors[1] < 4.2 and 0 < errors[1] < 1.2e-3
