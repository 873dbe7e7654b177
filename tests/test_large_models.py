"""Issue 14 item 9 (size) and item 10 (the residual bound of every state), on cantilevers fine
enough that a float64 tangent cannot describe them (docs/design.md "Double-double tangents").

References are computed another way than the code under test: the elastica by shooting
(tests/reference.py) and the exact nodal answer of cubic elements."""

from __future__ import annotations

import numpy as np
import pytest

from finray_rs import ConvergenceError, Model
from reference import elastica_cantilever_tip


def cantilever(n, EA):
    x = np.linspace(0.0, 1.0, n + 1)
    return Model(np.c_[x, np.zeros_like(x)], np.c_[np.arange(n), np.arange(1, n + 1)],
                 E=1.0, A=EA, I=1.0, supports={0: "clamped"})


def test_an_8000_element_cantilever_in_double_double_follows_the_elastica():
    # was: 3e4 elements raised (a "critical point" under 1e-2 of the load), 1e5 raised
    # ConvergenceError in the first step: the float64 tangent's corrections were noise.
    # 8,000 elements at EA·L²/EI = 1e8 (eps·kappa_1 > 10) already take the double-double
    # path and keep the test short; 1e5 and 1e6: benchmarks/large_models.py
    n, EA, P = 8_000, 1e8, 1.0
    m = cantilever(n, EA)
    F = np.zeros((n + 1, 3))
    F[-1, 1] = -P
    sol = m.solve(F, increments=1)
    assert sol.extended_precision
    # no step was cut: before the rotation relaxation (docs/design.md "Double-double
    # tangents"), Newton's first corrections left a spurious double-curvature shear
    # ~12 EI (a³/3)/h² in every element whose geometric stiffness made the iterates'
    # tangents indefinite, and the inertia guard cut the step (5 cuts here, 15 at 10⁵)
    assert sol.n_cuts == 0
    u, w, th = elastica_cantilever_tip(P)
    tip = sol.states[-1][-1]
    # mesh error ~ (PL²/EI)·h² ~ 1e-9 and the axial strain P/EA = 1e-8: far below 1e-6
    assert tip == pytest.approx([u, w, th], abs=1e-6)
    # the stable elastica: no negative eigenvalue anywhere on the path
    assert np.all(sol.negative_eigenvalues == 0)
    # every residual within the bound it was accepted under (tol or its float64 floor)
    assert np.all(sol.residuals <= sol.residual_bounds)
    assert np.all(np.isfinite(sol.residual_bounds)) and np.all(sol.residual_bounds[1:] > 0)


def test_residual_bounds_are_tol_or_the_stated_floor():
    # a coarse cantilever converges to tol: its bounds are tol (the initial state 0)
    m = cantilever(8, 1e4)
    F = np.zeros((9, 3))
    F[-1, 1] = -1.0
    sol = m.solve(F, increments=2, tol=1e-9)
    assert not sol.extended_precision
    assert sol.residual_bounds[0] == 0.0
    assert np.all(sol.residual_bounds[1:] == 1e-9)
    assert np.all(sol.residuals <= sol.residual_bounds)
    # a very stiff one (EA·L²/EI = 1e15) is accepted at its float64 floor, above tol: its
    # bound says so and the residual respects it
    m = cantilever(8, 1e15)
    F[-1, 1] = -5.0
    sol = m.solve(F, increments=10)
    above = sol.residuals > 1e-8
    assert above.any()
    assert np.all(sol.residuals <= sol.residual_bounds)
    assert np.all(sol.residual_bounds[above] > 1e-8)
    # the bound of a floor state is the floor from the element forces, 4 eps (f_ro + |λ| |F|)
    # / scale: with axial forces EA/L0·eps|u| ~ 1e16·1e-16, of order the load itself
    assert np.all(sol.residual_bounds[above] < 1e2)


def test_a_failed_solve_reports_the_floor_of_its_last_attempt():
    # a load control solve that cannot converge (one increment, no adaptivity, huge load)
    m = cantilever(8, 1e4)
    F = np.zeros((9, 3))
    F[-1, 1] = -200.0
    with pytest.raises(ConvergenceError) as info:
        m.solve(F, increments=1, adaptive=False, max_iter=3)
    msg = str(info.value)
    assert "round-off floor at the last iterate" in msg
    part = info.value.solution
    assert part is not None and part.residual_bounds is not None
    assert np.all(part.residuals <= part.residual_bounds)
