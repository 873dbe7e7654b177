"""Benchmarks with exact answers (docs/scenes.md section 2).

cantilever-tip: L = 1, EI = 1, EA = 1e7, clamped at x = 0, dead tip force
downward; end-moment: the same cantilever under a tip moment M = f 2 pi EI/L.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import reference

fr = pytest.importorskip("finray_rs")

L = 1.0
EI = 1.0
EA_CANT = 1e7


def cantilever(n_el, EA=EA_CANT, L=L, EI=EI):
    n = n_el + 1
    nodes = np.column_stack([np.linspace(0.0, L, n), np.zeros(n)])
    elems = np.column_stack([np.arange(n_el), np.arange(1, n)])
    # E = 1 so that A = EA and I = EI
    return fr.Model(nodes, elems, E=1.0, A=EA, I=EI, supports={0: "clamped"})


def tip_force(n_el, P):
    F = np.zeros((n_el + 1, 3))
    F[-1, 1] = -P
    return F


def tip_moment(n_el, M):
    F = np.zeros((n_el + 1, 3))
    F[-1, 2] = M
    return F


# ---------------------------------------------------------------------------
# the references themselves
# ---------------------------------------------------------------------------

def test_elastica_reference_matches_bisshopp_drucker_at_unit_load():
    u, w, th = reference.elastica_cantilever_tip(1.0)
    # published 5-digit values (Bisshopp & Drucker 1945), rounding error <= 5e-6
    assert w == pytest.approx(-0.30172, abs=5e-5)
    assert u == pytest.approx(-0.05643, abs=5e-5)
    assert th == pytest.approx(-0.46135, abs=5e-5)


@pytest.mark.parametrize("P", [0.5, 1.0, 2.0, 5.0, 10.0])
def test_elastica_shooting_and_quadrature_agree(P):
    a = np.array(reference.elastica_cantilever_tip(P))
    b = np.array(reference.elastica_cantilever_tip_quadrature(P))
    # two independent routes (ODE shooting at rtol 1e-12, adaptive quadrature at
    # 1e-13): they must agree far below the 1e-4 used against the library
    assert np.abs(a - b).max() <= 1e-9


def test_elastica_reference_has_linear_limit():
    P = 1e-5
    u, w, th = reference.elastica_cantilever_tip(P)
    # PL^3/3EI and PL^2/2EI, relative nonlinear correction O(P^2) ~ 1e-10
    assert w / P == pytest.approx(-1.0 / 3.0, rel=1e-8)
    assert th / P == pytest.approx(-0.5, rel=1e-8)


@pytest.mark.parametrize("f", [0.25, 0.5, 0.75, 1.0, 2.0])
@pytest.mark.parametrize("n", [4, 8, 32])
def test_polygon_formula_equals_direct_polygon_sum(f, n):
    u, w, th = reference.end_moment_polygon(f, n)
    pos, rots = reference.end_moment_polygon_nodes(f, n)
    assert np.allclose([u + L, w], pos[-1], rtol=0, atol=1e-13)
    assert th == pytest.approx(rots[-1], rel=1e-15)


# ---------------------------------------------------------------------------
# cantilever under a tip force
# ---------------------------------------------------------------------------

def test_cantilever_tip_deflection_in_linear_limit_is_PL3_over_3EI():
    n_el = 8
    # PL^2/EI = 1e-3: the elastica's relative correction to w is 0.114 P^2 ~ 1e-7.
    # EA = 1e4 and tol = 1e-6 keep this test about the beam theory only: an
    # implementation forming positions X + u (eq. 2) has a residual round-off
    # floor ~ eps * EA * |X| / (L0 P) ~ 2e-8 here. (Convergence at tiny loads is
    # tested on its own in test_solution.py.) tol_disp = 1e-13 (absolute, in units
    # of L) pins the displacement to ~1e-10 of w.
    P = 1e-3
    sol = cantilever(n_el, EA=1e4).solve(tip_force(n_el, P), increments=1, tol=1e-6, tol_disp=1e-13)
    u, w, th = sol.displacements[-1]
    # Hermite elements are exact for end-loaded linear beams
    assert w / P == pytest.approx(-L**3 / (3 * EI), rel=1e-6)
    assert th / P == pytest.approx(-L**2 / (2 * EI), rel=1e-6)
    # axial shortening is second order: u = -P^2 L^3/15 (elastica) = -6.7e-8,
    # plus nothing from EA (no axial load)
    assert u == pytest.approx(-P**2 / 15.0, rel=1e-2)


def _elastica_errors(n_el, P, increments=10):
    # residual tol 1e-7: with EA = 1e7 the last bit of a displacement changes N by
    # ~eps * EA * |u| / L0 ~ 1e-8 P, a round-off floor just under the default 1e-8
    sol = cantilever(n_el).solve(tip_force(n_el, P), increments=increments, tol=1e-7)
    tip = sol.displacements[-1]
    ref = np.array(reference.elastica_cantilever_tip(P))
    e_disp = np.linalg.norm(tip[:2] - ref[:2]) / np.linalg.norm(ref[:2])
    e_rot = abs(tip[2] - ref[2]) / abs(ref[2])
    return e_disp, e_rot, tip


@pytest.mark.parametrize("P", [1.0, 2.0, 5.0])
def test_cantilever_tip_force_32_elements_matches_elastica_to_1e4(P):
    e_disp, e_rot, tip = _elastica_errors(32, P)
    # the co-rotational element's discretisation error is O(h^2): with 32 elements
    # it is 4e-5 .. 1e-4 (P = 1 .. 5) in a reference implementation of eqs. 1-19
    assert e_disp < 1e-4, (tip, reference.elastica_cantilever_tip(P))
    assert e_rot < 1e-4, (tip, reference.elastica_cantilever_tip(P))


def test_cantilever_tip_force_PL2_10_matches_elastica():
    # At PL^2/EI = 10 the O(h^2) error of this element with 32 elements is about
    # 1.1e-4 (tip curvature ~ 4/L); the brief's 1e-4 needs 64 elements. Test both:
    # 32 elements within 1.5e-4, 64 elements within 1e-4 (expected ~3e-5).
    e_disp, e_rot, tip = _elastica_errors(32, 10.0, increments=20)
    assert e_disp < 1.5e-4 and e_rot < 1.5e-4, (e_disp, e_rot)
    e_disp, e_rot, tip = _elastica_errors(64, 10.0, increments=20)
    assert e_disp < 1e-4 and e_rot < 1e-4, (e_disp, e_rot)


@pytest.mark.parametrize("P", [1.0, 2.0, 5.0, 10.0])
def test_cantilever_tip_force_error_is_second_order_and_extrapolates_to_elastica(P):
    e16, r16, t16 = _elastica_errors(16, P)
    e32, r32, t32 = _elastica_errors(32, P)
    ref = np.array(reference.elastica_cantilever_tip(P))
    # h^2 convergence: halving h divides the error by ~4
    assert 3.5 <= e16 / e32 <= 4.5, (e16, e32)
    # Richardson extrapolation removes the h^2 term; what remains is O(h^4) plus
    # the extensibility P/EA = 1e-6 (ref is inextensible): ~1e-6, allow 5e-6
    rich = (4.0 * t32 - t16) / 3.0
    assert np.linalg.norm(rich[:2] - ref[:2]) / np.linalg.norm(ref[:2]) < 5e-6
    assert abs(rich[2] - ref[2]) / abs(ref[2]) < 5e-6


# ---------------------------------------------------------------------------
# cantilever under a tip moment
# ---------------------------------------------------------------------------
# In the exact n-element equilibrium (reference.end_moment_polygon) every element
# has N = 0 and L = L0 exactly, so EA plays no role at all. The residual has a
# round-off floor ~ eps * EA * |x| / (L0 M) (one ulp of a coordinate changes N by
# EA eps |x| / L0): ~1e-10 for EA = 1e4 and 32 elements. EA = 1e2 puts it near
# 1e-12, so tol = 1e-10 is reachable and the < 1e-9 comparisons below meaningful.
EA_MOMENT = 1e2
TOL_MOMENT = dict(tol=1e-10, tol_disp=1e-13)


def _moment_tip(n_el, f, EA=EA_MOMENT, **opts):
    M = f * 2.0 * math.pi * EI / L
    kw = dict(increments=max(10, int(20 * f)))
    kw.update(TOL_MOMENT)
    kw.update(opts)
    sol = cantilever(n_el, EA=EA).solve(tip_moment(n_el, M), **kw)
    assert sol.converged
    return sol


@pytest.mark.parametrize("f", [0.25, 0.5, 0.75])
def test_end_moment_matches_polygon_to_roundoff(f):
    for n_el in (8, 16, 32):
        sol = _moment_tip(n_el, f)
        tip = sol.displacements[-1]
        ref = np.array(reference.end_moment_polygon(f, n_el))
        # the polygon is the exact discrete equilibrium: only Newton tolerance and
        # round-off remain (~1e-12 of L)
        assert np.linalg.norm(tip[:2] - ref[:2]) <= 1e-9 * np.linalg.norm(ref[:2]), (n_el, tip, ref)
        assert tip[2] == pytest.approx(ref[2], rel=1e-9)
        # and every node lies on the polygon, not only the tip
        pos, rots = reference.end_moment_polygon_nodes(f, n_el)
        assert np.abs(sol.positions - pos).max() <= 1e-9 * L
        assert np.abs(sol.displacements[:, 2] - rots).max() <= 1e-9 * abs(rots[-1])


@pytest.mark.parametrize("f", [0.25, 0.5, 0.75])
def test_end_moment_error_against_arc_falls_as_h_squared(f):
    ref = np.array(reference.end_moment_arc(f))
    errs = []
    for n_el in (8, 16, 32):
        tip = _moment_tip(n_el, f).displacements[-1]
        errs.append(np.linalg.norm(tip[:2] - ref[:2]) / np.linalg.norm(ref[:2]))
        # the tip rotation of the chain is exactly M L/EI for any mesh
        assert tip[2] == pytest.approx(ref[2], rel=1e-9)
    r1, r2 = errs[0] / errs[1], errs[1] / errs[2]
    # (x/sin x - 1) with x = m/2n: ratio 4 (1 + O(x^2)), 4.00..4.03 here
    assert abs(r1 - 4.0) <= 0.3, errs
    assert abs(r2 - 4.0) <= 0.3, errs


@pytest.mark.parametrize("f", [1.0, 2.0])
def test_full_turn_moments_close_the_circle(f):
    # f = 1: one closed circle; f = 2: wound twice. The tip returns to the root.
    sol = _moment_tip(32, f)
    tip_pos = sol.positions[-1]
    assert np.linalg.norm(tip_pos) < 1e-6 * L, tip_pos
    assert sol.displacements[-1, 2] == pytest.approx(2.0 * math.pi * f, rel=1e-9)


@pytest.mark.parametrize("f", [1.0, 2.0])
def test_full_turn_moments_close_the_circle_with_stiff_axial_section(f):
    # the benchmark's own EA = 1e7 (residual floor ~1e-8 -> tol 1e-7): the polygon
    # still closes, to the accuracy that tolerance allows
    sol = _moment_tip(32, f, EA=EA_CANT, tol=1e-7, tol_disp=1e-10)
    assert np.linalg.norm(sol.positions[-1]) < 1e-6 * L
    assert sol.displacements[-1, 2] == pytest.approx(2.0 * math.pi * f, rel=1e-7)
