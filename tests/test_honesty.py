"""Property suite of the solver's honesty (issue 14, "What to build").

For random small frames (cantilevers, portal frames, small FinRay fingers with
elems_per_segment 1-3), random loads and random options, every state a solve returns, and
every state in the ``.solution`` of an exception it raises, passes the independent checks
of :mod:`honesty` (equilibrium to the tolerance it reports, negative-eigenvalue count =
numpy's, a connected path); every exception is a :class:`finray_rs.FinRayError`.

The CI profile (tests/conftest.py) runs each property on its examples in well under 60 s.
The generator regions that used to hit core bugs (issue 14 items 1, 4, 10, 15) are back in
the CI run, each with a comment naming the case that failed before.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, note, settings
from hypothesis import strategies as st

import finray_rs as fr
from honesty import check_exception, check_solution

# ---------------------------------------------------------------------------------------
# generators
# ---------------------------------------------------------------------------------------


def cantilever(n_el: int, length: float, E: float, A: float, I: float) -> fr.Model:
    x = np.linspace(0.0, length, n_el + 1)
    nodes = np.c_[x, np.zeros_like(x)]
    elements = np.c_[np.arange(n_el), np.arange(1, n_el + 1)]
    return fr.Model(nodes, elements, E=E, A=A, I=I, supports={0: "clamped"})


def portal(n_col: int, n_beam: int, h: float, w: float, E: float, A: float, I: float, base: str) -> fr.Model:
    """Two columns of height h and a beam of span w, n elements each; bases ``base``."""
    left = [(0.0, h * t) for t in np.linspace(0, 1, n_col + 1)]
    beam = [(w * t, h) for t in np.linspace(0, 1, n_beam + 1)[1:]]
    right = [(w, h * t) for t in np.linspace(1, 0, n_col + 1)[1:]]
    nodes = np.array(left + beam + right)
    n = len(nodes)
    elements = np.c_[np.arange(n - 1), np.arange(1, n)]
    return fr.Model(nodes, elements, E=E, A=A, I=I, supports={0: base, n - 1: base})


@st.composite
def frames(draw):
    """(name, model, characteristic load P = EI/L² [N], loaded node)."""
    kind = draw(st.sampled_from(["cantilever", "portal", "finray"]))
    if kind == "finray":
        try:
            f = fr.FinRay(
                n_crossbeams=draw(st.integers(2, 4)),
                elems_per_segment=draw(st.integers(1, 3)),
                inclination=math.radians(draw(st.floats(-20.0, 20.0))),
            )
        except fr.GeometryError:  # a rib that misses the back side: not a finger
            assume(False)
        node = f.node(draw(st.integers(1, f.n_crossbeams + 1)))
        # Finger loads up to 3 x 1 N: past the limit points of the cases that used to step
        # onto unstable states (issue 14 item 4: FinRay(n_crossbeams=2, elems_per_segment=1),
        # fy = -2 N at C1, increments=1/2/5; fy = -0.9 N at the tip past its limit at 0.744 N).
        return repr(f), f.model, 1.0, node
    L = draw(st.floats(0.1, 10.0))
    E = 10 ** draw(st.floats(6.0, 11.0))
    h = L * 10 ** draw(st.floats(-2.5, -1.0))  # slenderness L/h from 10 to ~300
    A, I = h, h**3 / 12.0  # unit-width rectangle
    EI = E * I
    if kind == "cantilever":
        n_el = draw(st.integers(1, 6))
        m = cantilever(n_el, L, E, A, I)
        return f"cantilever({n_el}, L={L!r}, E={E!r}, A={A!r}, I={I!r})", m, EI / L**2, m.n_nodes - 1
    n_col, n_beam = draw(st.integers(1, 3)), draw(st.integers(1, 3))
    base = draw(st.sampled_from(["clamped", "pinned"]))
    w = L * draw(st.floats(0.5, 2.0))
    m = portal(n_col, n_beam, L, w, E, A, I, base)
    return f"portal({n_col}, {n_beam}, h={L!r}, w={w!r}, E={E!r}, A={A!r}, I={I!r}, {base!r})", m, EI / L**2, n_col


@st.composite
def load_cases(draw, max_factor: float):
    """(name, model, loads (n, 3), tol, max_jump) with a load of up to ``max_factor`` P."""
    name, m, P, node = draw(frames())
    loads = np.zeros((m.n_nodes, 3))
    size = float(m._core.size)
    fx, mz = (draw(st.floats(-max_factor, max_factor)) for _ in range(2))
    # Tiny transverse loads too (issue 14 item 15: cantilever(1, L=1, E=1e6, A=0.01,
    # I=8.333e-8), tip fy = 1e-6 EI/L² used to be accepted far from equilibrium).
    fy = draw(st.one_of(st.floats(1e-9, 1e-2), st.floats(0.05, max_factor)))
    fy *= draw(st.sampled_from([-1.0, 1.0]))
    loads[node] = (fx * P, fy * P, mz * P * size * draw(st.sampled_from([0.0, 0.2])))
    # tol = 1e-10 too (issue 14 item 10: portal(1, 1, h=1, w=2, E=1e6, A=3.162e-3,
    # I=2.635e-9, "pinned"), (P, P, 0) at node 1 used to report 11x its round-off floor).
    tol = draw(st.sampled_from([1e-6, 1e-8, 1e-10]))
    return name, m, loads, tol


def _note(name, m, loads, opts):
    note(f"{name}: {m!r}; loads at {np.flatnonzero(np.any(loads, axis=1)).tolist()} = "
         f"{loads[np.any(loads, axis=1)].tolist()}; options {opts}")


def _run(call, m, loads, *, kind, tol, max_jump=3.0, max_load_factor=None):
    try:
        sol = call()
    except Exception as exc:  # noqa: BLE001 - every exception is checked, none is swallowed
        fails = check_exception(m, exc, loads, kind=kind, tol=tol, max_jump=max_jump)
        assert not fails, fails
        return None
    fails = check_solution(m, sol, loads, kind=kind, tol=tol, max_jump=max_jump, max_load_factor=max_load_factor)
    assert not fails, fails
    return sol


_SETTINGS = dict(suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much], deadline=None)

# ---------------------------------------------------------------------------------------
# load control
# ---------------------------------------------------------------------------------------


@settings(**_SETTINGS)
@given(
    # Loads up to 10 EI/L², past the frames' critical loads, and one or two increments
    # (issue 14 item 4: load control past a limit point / bifurcation, or in one large
    # increment, used to return a state on another branch).
    case=load_cases(max_factor=10.0),
    increments=st.integers(1, 10),
    adaptive=st.booleans(),
)
def test_load_control_returns_only_honest_states(case, increments, adaptive):
    name, m, loads, tol = case
    opts = dict(increments=increments, adaptive=adaptive, tol=tol)
    _note(name, m, loads, opts)
    _run(lambda: m.solve(loads, **opts), m, loads, kind="load", tol=tol)


# ---------------------------------------------------------------------------------------
# arc length
# ---------------------------------------------------------------------------------------


@settings(**_SETTINGS, max_examples=min(settings().max_examples, 60))
@given(
    # Paths up to 6 EI/L², across the frames' critical loads (issue 14 item 1: the step
    # that reached max_load_factor overshot it when it also crossed a critical point:
    # portal(1, 1, h=1, w=1, E=1e6, A=3.162e-2, I=2.635e-6, "pinned"), (P, -P, 0) at node 1,
    # max_load_factor=4, initial_load_step=0.05, tol=1e-6 stopped at lambda = 4.4336).
    case=load_cases(max_factor=1.0),
    max_load_factor=st.floats(0.5, 6.0),
    initial_load_step=st.sampled_from([0.05, 0.1, 0.3]),
)
def test_arclength_returns_only_honest_states(case, max_load_factor, initial_load_step):
    name, m, loads, tol = case
    opts = dict(max_load_factor=max_load_factor, initial_load_step=initial_load_step, tol=tol, max_steps=200)
    _note(name, m, loads, opts)
    _run(lambda: m.solve_arclength(loads, **opts), m, loads, kind="arclength", tol=tol,
         max_load_factor=max_load_factor)


# ---------------------------------------------------------------------------------------
# the checks can fail: each catches the defect it is for
# ---------------------------------------------------------------------------------------


def _cantilever_case():
    m = cantilever(4, 1.0, 1e7, 1e-2, 1e-6)
    loads = np.zeros((m.n_nodes, 3))
    loads[-1, 1] = 5.0  # PL²/EI = 0.5
    return m, loads, m.solve(loads, increments=4)


def _tampered(sol, **changes):
    from dataclasses import replace

    return replace(sol, **changes)


def test_checks_accept_a_good_solution():
    m, loads, sol = _cantilever_case()
    assert check_solution(m, sol, loads, kind="load", tol=1e-8) == []


def test_checks_catch_a_state_off_equilibrium():
    m, loads, sol = _cantilever_case()
    states = sol.states.copy()
    states[2, -1, 1] *= 1.01
    fails = check_solution(m, _tampered(sol, states=states), loads, kind="load", tol=1e-8)
    assert any("residual" in f for f in fails)


def test_checks_catch_a_wrong_negative_count_and_an_unreported_one():
    m, loads, sol = _cantilever_case()
    negs = sol.negative_eigenvalues.copy()
    negs[1] = 1
    assert any("negative eigenvalues, numpy" in f for f in
               check_solution(m, _tampered(sol, negative_eigenvalues=negs), loads, kind="load", tol=1e-8))
    negs = sol.negative_eigenvalues.copy()
    negs[-1] = -1
    assert any("not computed" in f for f in
               check_solution(m, _tampered(sol, negative_eigenvalues=negs), loads, kind="load", tol=1e-8))


def test_checks_catch_a_jump_and_a_residual_accepted_far_above_tol():
    m, loads, sol = _cantilever_case()
    # a path whose second state is the fourth: moved ~3x further than its predictor (the
    # load factor says 0.5 while the state is that of 1.0)
    states = sol.states.copy()
    states[1] = sol.states[4]
    lams = sol.load_factors.copy()
    fails = check_solution(m, _tampered(sol, states=states, load_factors=lams), loads, kind="load", tol=1e-8)
    assert any("residual" in f for f in fails)
    res = sol.residuals.copy()
    res[2] = 0.5
    assert any("accepted at tol" in f for f in
               check_solution(m, _tampered(sol, residuals=res), loads, kind="load", tol=1e-8))


def test_checks_catch_the_overshoot_of_max_load_factor():
    m, loads, _ = _cantilever_case()
    sol = m.solve_arclength(loads, max_load_factor=0.8)
    lams = sol.load_factors.copy()
    assert check_solution(m, sol, loads, kind="arclength", tol=1e-8, max_load_factor=0.8) == []
    fails = check_solution(m, sol, loads, kind="arclength", tol=1e-8, max_load_factor=0.7)
    assert any("max_load_factor" in f for f in fails)
    assert lams[-1] == pytest.approx(0.8, rel=1e-12)


def test_undocumented_exception_is_reported():
    m, loads, _ = _cantilever_case()
    assert check_exception(m, RuntimeError("Already borrowed"), loads, kind="load", tol=1e-8)
    assert check_exception(m, fr.OptionsError("x"), loads, kind="load", tol=1e-8) == []
