"""The Solution object and the load-control solver (README.md, Model.solve, Solution)."""

from __future__ import annotations

import numpy as np
import pytest

import reference

fr = pytest.importorskip("finray_rs")

L = 1.0


def cantilever_data(n_el, L=L):
    n = n_el + 1
    nodes = np.column_stack([np.linspace(0.0, L, n), np.zeros(n)])
    elems = np.column_stack([np.arange(n_el), np.arange(1, n)])
    return nodes, elems


def cantilever(n_el, EA=1e4, EI=1.0):
    nodes, elems = cantilever_data(n_el)
    return fr.Model(nodes, elems, E=1.0, A=EA, I=EI, supports={0: "clamped"})


def tip_load(n, P):
    F = np.zeros((n, 3))
    F[-1, 1] = -P
    return F


@pytest.fixture(scope="module")
def cant_solution():
    m = cantilever(8)
    F = tip_load(9, 2.0)
    return m, F, m.solve(F, increments=5, adaptive=False, tol=1e-10)


def test_solution_fields_have_the_documented_shapes_and_dtypes(cant_solution):
    m, F, sol = cant_solution
    n = m.n_nodes
    k = len(sol.load_factors)
    assert sol.displacements.shape == (n, 3) and sol.displacements.dtype == np.float64
    assert sol.positions.shape == (n, 2) and sol.positions.dtype == np.float64
    assert sol.reactions.shape == (n, 3) and sol.reactions.dtype == np.float64
    assert sol.load_factors.shape == (k,) and sol.load_factors.dtype == np.float64
    assert sol.states.shape == (k, n, 3) and sol.states.dtype == np.float64
    assert sol.iterations.shape == (k,) and np.issubdtype(sol.iterations.dtype, np.integer)
    assert sol.residuals.shape == (k,) and sol.residuals.dtype == np.float64
    assert isinstance(sol.n_factorizations, int) and isinstance(sol.n_iterations, int)
    assert bool(sol.converged) is True


def test_fixed_increments_give_equal_load_steps_from_zero_to_one(cant_solution):
    m, F, sol = cant_solution
    # adaptive=False, increments=5: exactly the output resolution 0, 0.2, ..., 1
    assert np.allclose(sol.load_factors, np.linspace(0.0, 1.0, 6), rtol=0, atol=1e-14)
    assert sol.load_factors[0] == 0.0 and sol.load_factors[-1] == 1.0


def test_states_start_undeformed_and_end_at_the_displacements(cant_solution):
    m, F, sol = cant_solution
    assert np.all(sol.states[0] == 0.0)
    assert np.array_equal(sol.states[-1], sol.displacements)
    assert np.array_equal(sol.positions, m.nodes + sol.displacements[:, :2])
    # the tip goes down monotonically with the load
    w_tip = sol.states[:, -1, 1]
    assert np.all(np.diff(w_tip) < 0)


def test_iteration_counts_and_residuals_are_consistent(cant_solution):
    m, F, sol = cant_solution
    assert sol.iterations[0] == 0          # the initial state needs no iteration
    assert np.all(np.isfinite(sol.residuals))
    assert np.all(sol.iterations[1:] >= 1)
    # tol = 1e-10 was asked for: every converged increment reports a residual below it
    assert np.all(sol.residuals[1:] <= 1e-10)
    # no step was cut (adaptive=False): the totals are the sums
    assert sol.n_iterations == int(sol.iterations.sum())
    assert 1 <= sol.n_factorizations <= sol.n_iterations + len(sol.load_factors)


def test_every_state_is_an_equilibrium_at_its_load_factor(cant_solution):
    m, F, sol = cant_solution
    free = ~m.fixed
    for lam, s in zip(sol.load_factors, sol.states):
        R = m.internal_force(s) - lam * F
        # solved to 1e-10 relative to max(|F|, |reactions|) ~ |F|; 10x slack
        assert np.linalg.norm(R[free]) <= 1e-9 * np.linalg.norm(F)


def test_reactions_are_zero_at_free_dofs_and_balance_the_loads(cant_solution):
    m, F, sol = cant_solution
    assert np.all(sol.reactions[~m.fixed] == 0.0)
    total = sol.reactions[:, :2].sum(axis=0) + F[:, :2].sum(axis=0)
    assert np.all(np.abs(total) <= 1e-9 * 2.0)
    # definition: reaction = F_int - F_ext at fixed dofs
    R = m.internal_force(sol.displacements) - F
    assert np.allclose(sol.reactions[m.fixed], R[m.fixed], rtol=1e-12, atol=1e-12)


def test_cantilever_root_reaction_is_the_tip_load_and_its_moment_arm(cant_solution):
    m, F, sol = cant_solution
    P = 2.0
    rx, ry, rm = sol.reactions[0]
    u_tip = sol.displacements[-1, 0]
    # the load (0, -P) acts at x = L + u_tip (deformed): the clamp pushes up with
    # +P and resists the moment P (L + u_tip) counter-clockwise
    assert ry == pytest.approx(P, rel=1e-9)
    assert abs(rx) <= 1e-9 * P
    assert rm == pytest.approx(P * (L + u_tip), rel=1e-9)
    assert u_tip < -0.05  # really large deflection: the arm is visibly shorter than L


def test_no_loads_gives_the_undeformed_state():
    m = cantilever(4)
    sol = m.solve()
    assert sol.converged
    assert np.all(sol.displacements == 0.0)
    assert np.all(sol.reactions == 0.0)
    assert sol.load_factors[-1] == 1.0


def test_increments_none_solves_adaptively_from_one_full_step():
    m = cantilever(16)
    F = tip_load(17, 5.0)
    a = m.solve(F, increments=None, tol=1e-10)
    b = m.solve(F, increments=10, tol=1e-10)
    assert a.converged
    assert a.load_factors[0] == 0.0 and a.load_factors[-1] == 1.0
    assert np.all(np.diff(a.load_factors) > 0)
    # same elastic equilibrium whatever the path (both at tol 1e-10)
    assert np.allclose(a.displacements, b.displacements, rtol=0, atol=1e-8)


def test_adaptive_solve_recovers_from_a_too_large_step():
    # PL^2/EI = 10 in one step with only 4 iterations allowed: the step must be cut
    m = cantilever(16)
    F = tip_load(17, 10.0)
    sol = m.solve(F, increments=1, adaptive=True, max_iter=4)
    assert sol.converged and sol.load_factors[-1] == 1.0
    assert len(sol.load_factors) > 2
    assert np.all(np.diff(sol.load_factors) > 0)
    assert np.all(sol.iterations[1:] <= 4)
    ref = m.solve(F, increments=20)
    assert np.allclose(sol.displacements, ref.displacements, rtol=0, atol=1e-6)


def test_tiny_load_on_axially_stiff_cantilever_converges_at_default_tolerance():
    # SCENES cantilever (EA = 1e7) with PL^2/EI = 1e-6: the relative tolerance must
    # be reachable whatever the load scale. (Evaluating the strain from positions
    # X + u, eq. 2 taken literally, leaves a residual floor ~ eps EA |X| / (L0 P)
    # ~ 1e-2 here; from the displacement differences it is ~ eps EA |u|/(L0 P) ~ 3e-9.)
    m = cantilever(8, EA=1e7)
    P = 1e-6
    sol = m.solve(tip_load(9, P))
    assert sol.converged
    assert sol.displacements[-1, 1] / P == pytest.approx(-1.0 / 3.0, rel=1e-6)


# ---------------------------------------------------------------------------
# distributed loads
# ---------------------------------------------------------------------------

def test_uniform_load_on_cantilever_reaches_qL4_over_8EI_in_linear_limit():
    n_el = 32
    m = cantilever(n_el, EA=1e4)
    q = 1e-3  # qL^3/EI = 1e-3: nonlinear terms ~1e-7 relative
    dist = np.zeros((n_el, 2))
    dist[:, 1] = -q
    sol = m.solve(distributed=dist, increments=1, tol=1e-6, tol_disp=1e-13)
    w_tip = sol.displacements[-1, 1]
    # lumping qL0/2 to the nodes differs from the continuous load by O(h^2)
    assert w_tip == pytest.approx(-q * L**4 / 8.0, rel=1e-2)
    # ... and exactly equals the linear frame under those lumped nodal loads
    nodes, elems = cantilever_data(n_el)
    F = np.zeros((n_el + 1, 3))
    L0 = L / n_el
    F[:-1, 1] += -q * L0 / 2
    F[1:, 1] += -q * L0 / 2
    u_lin = reference.linear_solution(nodes, elems, 1.0, 1e4, 1.0, m.fixed, F)
    # (w, theta) are first order in q: nonlinear terms ~ (qL^3/EI)^2 ~ 1e-6 relative
    d, r = sol.displacements[:, 1:], u_lin[:, 1:]
    err = np.abs(d - r).max() / np.abs(r).max()
    assert err < 1e-5, err
    # u is second order (shortening ~ int w'^2/2 ~ 9e-9 here), zero in linear theory
    assert np.all(u_lin[:, 0] == 0.0)
    assert np.abs(sol.displacements[:, 0]).max() < 1e-7


def test_axial_distributed_load_gives_the_exact_bar_elongation():
    n_el = 8
    EA = 1e4
    m = cantilever(n_el, EA=EA)
    qx = 1.0  # strain ~1e-4: geometric effects ~1e-8 (the bar stays straight)
    dist = np.zeros((n_el, 2))
    dist[:, 0] = qx
    sol = m.solve(distributed=dist, tol=1e-10)
    x = m.nodes[:, 0]
    # linear bar elements with consistent (= lumped) nodal loads are nodally exact:
    # u(x) = q (L x - x^2 / 2) / EA; the co-rotational bar is exactly linear axially
    u_exact = qx * (L * x - x**2 / 2) / EA
    assert np.allclose(sol.displacements[:, 0], u_exact, rtol=1e-9, atol=1e-15)
    assert np.all(np.abs(sol.displacements[:, 1:]) <= 1e-14)
    assert sol.reactions[0, 0] == pytest.approx(-qx * L, rel=1e-9)


def test_point_and_distributed_loads_add_up():
    n_el = 8
    m = cantilever(n_el, EA=1e4)
    dist = np.zeros((n_el, 2))
    dist[:, 1] = -0.5
    P = tip_load(n_el + 1, 0.7)
    both = m.solve(P, distributed=dist, tol=1e-10)
    # lumped equivalent as point loads
    F = P.copy()
    L0 = L / n_el
    F[:-1, 1] += -0.5 * L0 / 2
    F[1:, 1] += -0.5 * L0 / 2
    lumped = m.solve(F, tol=1e-10)
    assert np.allclose(both.displacements, lumped.displacements, rtol=0, atol=1e-9)
    assert both.reactions[0, 1] == pytest.approx(0.7 + 0.5 * L, rel=1e-9)
