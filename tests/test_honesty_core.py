"""Issue 14 ("no silent wrong state"), the solver-core cases: each returned state is the right
one, checked against a reference computed here with numpy (linear solves, dense eigenvalues)
or a closed form, never by the solver under test; or the solve raises a named error."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from finray_rs import (
    ConvergenceError,
    CriticalPointError,
    FinRay,
    FinrayError,
    Model,
    OptionsError,
    WorkLimitError,
    solve_prescribed,
)


def cantilever(n=8, angle=0.0, EA=1e4, shear=None):
    t = np.linspace(0.0, 1.0, n + 1)
    nodes = np.c_[0.3 + np.cos(angle) * t, -0.2 + np.sin(angle) * t]
    elements = np.c_[np.arange(n), np.arange(1, n + 1)]
    kw = {} if shear is None else {"shear": shear}
    return Model(nodes, elements, E=1.0, A=EA, I=1.0, supports={0: "clamped"}, **kw)


def linear_solution(model, loads):
    """u = K_ff⁻¹ F_f with numpy, K the undeformed tangent (the linear frame stiffness)."""
    n = model.n_nodes
    K = model.tangent_dense(np.zeros((n, 3)))
    free = ~model.fixed.reshape(-1)
    u = np.zeros(3 * n)
    u[free] = np.linalg.solve(K[np.ix_(free, free)], np.asarray(loads, float).reshape(-1)[free])
    return u.reshape(n, 3)


def free_residual(model, state, loads):
    """‖F_int − F‖ at the free dofs, from the element forces (independent of the solver)."""
    free = ~model.fixed.reshape(-1)
    r = (model.internal_force(state) - loads).reshape(-1)[free]
    return np.linalg.norm(r)


@pytest.mark.parametrize("angle", [0.0, 0.5, np.pi / 2])
@pytest.mark.parametrize("P", [1e-12, 1e-20])
def test_tiny_tip_loads_give_the_linear_answer(angle, P):
    # was: residual 7.7e-2 accepted at tol 1e-8 (P = 1e-12), deflection 5.5x linear (1e-20)
    m = cantilever(angle=angle)
    loads = np.zeros((m.n_nodes, 3))
    loads[-1, :2] = P * np.array([-np.sin(angle), np.cos(angle)])
    sol = m.solve(loads)
    ref = linear_solution(m, loads)
    assert np.allclose(sol.states[-1], ref, rtol=0, atol=1e-6 * np.abs(ref).max())
    assert free_residual(m, sol.states[-1], loads) <= 1e-6 * P


def test_tiny_load_on_the_finray_finger_gives_the_linear_answer():
    # was: FinRay().solve(2, 1e-14) returned a state with free-dof residual 0.80 of the load
    f = FinRay()
    loads = f.point_load(2, 1e-14)
    sol = f.solve(2, 1e-14)
    ref = linear_solution(f.model, loads)
    assert np.abs(sol.states[-1] - ref).max() <= 1e-6 * np.abs(ref).max()
    assert free_residual(f.model, sol.states[-1], loads) <= 1e-6 * np.linalg.norm(loads)


def test_prescribed_tip_deflection_of_a_timoshenko_cantilever_needs_the_shear_flexible_force():
    # closed form: P/w = 1/(L³/3EI + L/κGA) = 1/(1/3 + 1/5) = 1.875 (was 3.000, the EB value)
    m = cantilever(n=5, EA=1e4, shear=5.0)
    w = 1e-6
    sol = solve_prescribed(m, {5: (None, w)})
    P = sol.forces[-1][0]
    assert P / w == pytest.approx(1.0 / (1.0 / 3.0 + 1.0 / 5.0), rel=1e-5)
    loads = np.zeros((6, 3))
    loads[5, 1] = P
    assert m.solve(loads).states[-1][5, 1] == pytest.approx(w, rel=1e-5)


def test_the_partial_path_of_a_failed_solve_stores_its_true_stability():
    # was: stored count -1 and .stable False while the message said 0 negative eigenvalues
    f = FinRay()
    with pytest.raises(ConvergenceError) as e:
        f.solve(4, 50.0)
    s = e.value.solution
    assert np.all(s.negative_eigenvalues >= 0)
    last = s.states[-1]
    K = f.model.tangent_dense(last)
    free = ~f.model.fixed.reshape(-1)
    # (dropped rotations of fully released nodes are not dofs of the tangent)
    Kf = K[np.ix_(free, free)]
    keep = np.abs(np.diag(Kf)) > 0
    neg = int(np.sum(np.linalg.eigvalsh(Kf[np.ix_(keep, keep)]) < 0))
    assert int(s.negative_eigenvalues[-1]) == neg
    assert s.stable == (neg == 0)
    assert f"has {neg} negative tangent eigenvalue" in str(e.value)


def test_critical_point_errors_are_convergence_errors_and_finray_errors():
    assert issubclass(CriticalPointError, ConvergenceError)
    assert issubclass(WorkLimitError, ConvergenceError)
    assert issubclass(ConvergenceError, FinrayError)


def test_load_control_across_a_bifurcation_raises_naming_it():
    # imperfect-free column at 1.5 Pcr: the straight state beyond Pcr has a negative
    # eigenvalue; it is not returned
    n = 16
    nodes = np.c_[np.linspace(0, 1, n + 1), np.zeros(n + 1)]
    el = np.c_[np.arange(n), np.arange(1, n + 1)]
    m = Model(nodes, el, E=1.0, A=1e7, I=1.0, supports={0: "clamped"})
    loads = np.zeros((n + 1, 3))
    loads[-1, 0] = -1.5 * np.pi**2 / 4
    with pytest.raises(CriticalPointError) as e:
        m.solve(loads)
    s = e.value.solution
    assert np.all(s.negative_eigenvalues == 0)
    assert s.load_factors[-1] * 1.5 < 1.0 + 1e-3  # stopped at the bifurcation, Pcr(n=16) ≈ 1.0005 Pcr


def test_a_billion_increments_is_a_named_error_not_an_abort():
    m = cantilever()
    loads = np.zeros((m.n_nodes, 3))
    loads[-1, 1] = -1.0
    # beyond any count the API takes: refused at the boundary
    with pytest.raises(OptionsError, match="increments"):
        m.solve(loads, increments=10**9)
    # a count the API takes but the path could not store: refused by the core's work bound
    with pytest.raises(WorkLimitError):
        m.solve(loads, increments=10**6)


def test_ctrl_c_stops_a_long_solve_within_a_second():
    # A solve of minutes (many increments on a fine mesh); SIGINT after 0.5 s must end it with
    # KeyboardInterrupt well within a second of the signal.
    code = textwrap.dedent(
        """
        import os, signal, threading, time
        import numpy as np
        from finray_rs import Model
        # (a background job inherits SIGINT ignored: restore Python's handler)
        signal.signal(signal.SIGINT, signal.default_int_handler)
        n = 400
        nodes = np.c_[np.linspace(0, 1, n + 1), np.zeros(n + 1)]
        el = np.c_[np.arange(n), np.arange(1, n + 1)]
        m = Model(nodes, el, E=1.0, A=1e4, I=1.0, supports={0: "clamped"})
        loads = np.zeros((n + 1, 3)); loads[-1, 1] = -3.0
        t = {}
        def fire():
            t["sent"] = time.perf_counter()
            os.kill(os.getpid(), signal.SIGINT)
        threading.Timer(0.5, fire).start()
        try:
            m.solve(loads, increments=90000)
            print("FINISHED")
        except KeyboardInterrupt:
            print("LATENCY", time.perf_counter() - t["sent"])
        """
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert "LATENCY" in out.stdout, out.stdout + out.stderr
    latency = float(out.stdout.split("LATENCY")[1])
    assert latency < 1.0, latency


def constrained_eigenvalues(model, state):
    """Eigenvalues (numpy, dense) of the tangent restricted to the free dofs."""
    K = model.tangent_dense(state)
    free = ~model.fixed.reshape(-1)
    Kf = K[np.ix_(free, free)]
    keep = np.abs(np.diag(Kf)) > 0
    return np.linalg.eigvalsh(Kf[np.ix_(keep, keep)])


def test_max_allowable_force_does_not_depend_on_the_reference_force_or_the_first_step():
    # was: 1.7943 N by default, a 0.6975 N "limit" with reference_force=100, inf after the
    # path went to 1.2 MN with 1e5
    f = FinRay()
    base = f.max_allowable_force(4)
    for kw in [dict(reference_force=100.0), dict(reference_force=1e5), dict(initial_force_step=1.0)]:
        r = f.max_allowable_force(4, **kw)
        assert r.kind == base.kind == "limit"
        assert r.force == pytest.approx(base.force, rel=1e-6), kw
    # the located point is where the constrained tangent (numpy) becomes singular: its
    # smallest eigenvalue is tiny against the undeformed one
    lam0 = np.abs(constrained_eigenvalues(f.model, np.zeros((f.model.n_nodes, 3)))).min()
    lam = np.abs(constrained_eigenvalues(f.model, base.critical_point.state)).min()
    assert lam < 1e-5 * lam0


def test_max_allowable_force_reports_no_critical_point_off_the_primary_path():
    # was: -39.34 N "bifurcation" with default options (the first steps jumped); a fine path
    # has no critical point below max_force = 100 N. Every state of the returned path is
    # stable by numpy's eigenvalues.
    g = FinRay(n_crossbeams=5, elems_per_segment=2)
    r = g.max_allowable_force(1)
    # no critical point; since the base check tests a node's skin (half its thickness below
    # it), the first contact-side node's skin reaches the base plane at about 63 N: checked
    # here by numpy on the load-control state at that force
    assert r.kind == "self-contact" and 50 < r.force < 100, (r.force, r.kind)
    n = r.self_contact.node
    u = g.model.solve(g.point_load(1, r.force * (1 + 1e-6))).displacements
    assert g.nodes[n, 1] + u[n, 1] - 0.5e-3 < 0 < g.nodes[n, 1] - 0.5e-3
    s = r.solution
    assert np.all(s.load_factors >= 0)
    for k in range(0, len(s.load_factors), max(1, len(s.load_factors) // 8)):
        assert constrained_eigenvalues(g.model, s.states[k]).min() > 0


def test_a_failure_says_what_was_seen_and_suggests_units_for_a_millimetre_finger():
    # was: "most likely beyond a limit point" for a finger given in millimetres. Built, such
    # a finger draws a UnitsWarning; its path folds through itself, which FinRay.solve says
    # (with the units hint) instead of returning the folded states
    from finray_rs import SelfContactError, UnitsWarning

    with pytest.warns(UnitsWarning, match="millimetres"):
        f = FinRay(height=72, width=40)
    with pytest.raises(SelfContactError) as e:
        f.solve(2, 5.0)
    assert "millimetres" in str(e.value)
    # a load-control failure on it (here: cutting forbidden) says what was seen
    with pytest.raises(ConvergenceError) as e:
        f.model.solve(f.point_load(2, 5.0), increments=1, adaptive=False)
    msg = str(e.value)
    assert "millimetres" in msg
    assert "has 0 negative tangent eigenvalue" in msg


def test_the_force_that_holds_a_joint_finger_displacement_produces_it():
    # JointFinRay is Timoshenko by default: the prescribed solve ignored the shear rigidity,
    # so the "holding" force moved C2 by 5.035 mm instead of 5 mm
    from finray_rs import JointFinRay

    j = JointFinRay()
    node = j.node(2)
    F = solve_prescribed(j, {node: (0.005, None)}).forces[-1][0]
    loads = np.zeros((j.model.n_nodes, 3))
    loads[node, 0] = F
    assert j.model.solve(loads).states[-1][node, 0] == pytest.approx(0.005, rel=1e-6)


# ---------------------------------------------------------------------------------------
# item 2: the bifurcation of a nearly inextensible arch
# ---------------------------------------------------------------------------------------


def stiff_arch(ratio, n=80, half_deg=10.0):
    """Pinned shallow arch R = 100, 80 elements, E = 1e6, I = 0.5³/12, EA/EI = ``ratio``;
    unit downward load at the crown."""
    a = np.radians(half_deg)
    t = np.pi / 2 + a - 2 * a * np.arange(n + 1) / n
    nodes = np.c_[100 * np.cos(t), 100 * np.sin(t)]
    elements = np.c_[np.arange(n), np.arange(1, n + 1)]
    I = 0.5**3 / 12
    m = Model(nodes, elements, E=1e6, A=ratio * I, I=I, supports={0: "pinned", n: "pinned"})
    F = np.zeros((n + 1, 3))
    F[n // 2, 1] = -1.0
    return m, F


def numpy_critical_load(m, F, dlam=10.0, rtol=1e-11):
    """The load factor at which the constrained tangent's smallest eigenvalue (numpy eigvalsh
    of ``m.tangent_dense``) changes sign on the primary load-controlled path.

    Each state is found by Newton with numpy's dense solve from a tangent predictor off the
    last state below the root (steps of ``dlam`` until the sign changes, then Illinois regula
    falsi in λ to ``rtol``). Newton keeps its best iterate and stops after four iterations
    without a smaller residual: next to the critical point the update's component along the
    (nearly singular) mode is round-off amplified by 1/λ_min, so |Δu| → 0 is no usable test
    (the old reference stopped on it, or on a residual that rose in Newton's first
    iterations, and so left states off equilibrium: no sign change below λ = 300)."""
    free = ~m.fixed.reshape(-1)
    ix = np.ix_(free, free)
    f = F.reshape(-1)[free]

    def tangent(u):
        return m.tangent_dense(u.reshape(-1, 3))[ix]

    def equilibrium(lam, lam0, u0):
        u = u0.copy()
        u[free] += np.linalg.solve(tangent(u0), (lam - lam0) * f)
        best, best_r, stall = u.copy(), np.inf, 0
        for _ in range(40):
            r = m.internal_force(u.reshape(-1, 3)).reshape(-1)[free] - lam * f
            norm = np.linalg.norm(r)
            if norm < best_r:
                best, best_r, stall = u.copy(), norm, 0
            else:
                stall += 1
                if stall == 4:
                    break
            u[free] -= np.linalg.solve(tangent(u), r)
        assert best_r <= 1e-6 * abs(lam) * np.linalg.norm(f), (lam, best_r)
        return best

    def smallest(u):
        return np.linalg.eigvalsh(tangent(u))[0]

    a, ua = 0.0, np.zeros(3 * m.n_nodes)
    ga = smallest(ua)
    while True:
        b = a + dlam
        ub = equilibrium(b, a, ua)
        gb = smallest(ub)
        if gb < 0:
            break
        assert b < 300, "no sign change of the smallest eigenvalue below 300"
        a, ua, ga = b, ub, gb
    side = 0
    for _ in range(60):
        if b - a <= rtol * b:
            break
        c = b - gb * (b - a) / (gb - ga)
        uc = equilibrium(c, a, ua)
        gc = smallest(uc)
        if gc > 0:
            a, ua, ga = c, uc, gc
            gb *= 0.5 if side == -1 else 1.0
            side = -1
        else:
            b, gb = c, gc
            ga *= 0.5 if side == 1 else 1.0
            side = 1
    return 0.5 * (a + b)


ARCH_REFERENCE_RATIOS = (1e3, 1e4, 1e5)


@pytest.fixture(scope="module")
def arch_references():
    """{EA/EI: numpy_critical_load} for 1e2 and ARCH_REFERENCE_RATIOS, computed in a child
    process with single-threaded BLAS: on the shared CI machine a threaded eigvalsh of this
    239 x 239 tangent took 0.4 s instead of 5 ms (the reference then took minutes)."""
    code = textwrap.dedent(
        f"""
        import json, sys
        sys.path.insert(0, {os.path.dirname(os.path.abspath(__file__))!r})
        from test_honesty_core import numpy_critical_load, stiff_arch
        ratios = (1e2,) + {ARCH_REFERENCE_RATIOS!r}
        print(json.dumps([[r, numpy_critical_load(*stiff_arch(r))] for r in ratios]))
        """
    )
    threads = {k: "1" for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env={**os.environ, **threads}, timeout=120)
    assert out.returncode == 0, out.stderr
    import json

    return {r: lam for r, lam in json.loads(out.stdout.splitlines()[-1])}


def test_the_numpy_reference_critical_load_is_smooth_in_the_axial_compliance(arch_references):
    # The reference is trusted where dense eigvalsh resolves the eigenvalue: its round-off
    # eps*|K| ~ eps*EA/L0 is 1e-7 of the eigenvalue's slope dλ_min/dλ ~ 0.08 at EA/EI = 1e5.
    # There the load is a smooth function of 1/ratio: the successive differences from 1e2
    # to 1e5 shrink by the factor 10 of a leading linear term.
    lam = [arch_references[r] for r in (1e2, *ARCH_REFERENCE_RATIOS)]
    d = np.diff(lam)
    assert np.all(d > 0)
    assert d[1] / d[2] == pytest.approx(10.0, rel=0.02)
    assert d[0] / d[1] == pytest.approx(10.0, rel=0.05)
    assert 60 < lam[-1] < 80


def test_the_bifurcation_of_a_nearly_inextensible_arch_is_located_to_1e_6_or_raises(arch_references):
    # The located load factor used to be 1 % off at EA/EI >= 1e8 (a pivot below 1e-13 of its
    # diagonal, i.e. the critical point itself, ended the location; the eigenvalue came from
    # solves with a round-off of eps * EA/L0). numpy's critical loads at EA/EI = 1e3, 1e4,
    # 1e5 (where dense eigvalsh resolves the eigenvalue) give the larger ratios by a
    # quadratic in 1/ratio: the discrete model's load is smooth in the axial compliance
    # (test above); the extrapolation weights at 1/ratio -> 0 are 1.12, -0.12, 0.001, so the
    # extrapolated reference is as good as the one at 1e5 (~1e-7).
    refs = {r: arch_references[r] for r in ARCH_REFERENCE_RATIOS}
    x = np.array([1 / r for r in refs])
    coef = np.polyfit(x, np.array(list(refs.values())), 2)
    located = []
    for r in (1e3, 1e5, 1e6, 1e8, 1e10, 1e12):
        ref = refs.get(r, np.polyval(coef, 1 / r))
        m, F = stiff_arch(r)
        try:
            sol = m.solve_arclength(F, initial_load_step=5.0, max_load_factor=1e4, max_critical_points=1)
        except ConvergenceError as exc:
            # States at their float64 floor (EA L0²/EI ~ 2e9 and up) cannot locate it: the
            # trace ends with the path before it and says why (measured: 1e9 and 1e10 a
            # CriticalPointError naming the residual floor; 1e11 and 1e12 a step next to
            # the point whose tangent is singular to round-off).
            assert r >= 1e9, (r, str(exc))
            if isinstance(exc, CriticalPointError):
                assert "float64 round-off floor" in str(exc)
            else:
                assert "singular" in str(exc)
            s = exc.solution
            assert len(s.load_factors) > 1
            assert np.all(np.diff(s.load_factors) > 0)  # the primary path, up to the point
            assert np.max(s.load_factors) < ref
            # its last state is on the symmetric primary path (a numpy eigenvalue check is
            # no use here: eigvalsh's round-off eps*EA/L0 is 0.1 to 10 at these ratios)
            v = s.states[-1][:, 1]
            assert np.max(np.abs(v - v[::-1])) <= 1e-6 * np.max(np.abs(v))
            assert v[len(v) // 2] < 0
            continue
        assert sol.stop_reason == "critical_points", (r, sol.stop_reason)
        (c,) = sol.critical_points
        assert c.kind == "bifurcation"
        assert abs(c.load_factor - ref) <= 1e-6 * ref, (r, c.load_factor, ref)
        located.append(r)
    assert {1e3, 1e5, 1e6, 1e8} <= set(located)  # where float64 resolves it, it is located


# ---------------------------------------------------------------------------------------
# item 8: arc length at slenderness EA·L²/EI = 1e14–1e16
# ---------------------------------------------------------------------------------------


def numpy_load_path(m, F, lams):
    """States at the load factors ``lams`` by Newton with numpy's dense solve on
    ``m.tangent_dense`` (a tangent predictor from the previous state), to a relative
    correction of 1e-13: a reference independent of the solver's iterations."""
    free = ~m.fixed.reshape(-1)
    f = F.reshape(-1)[free]
    u, lam0, out = np.zeros(3 * m.n_nodes), 0.0, []
    for lam in lams:
        K = m.tangent_dense(u.reshape(-1, 3))[np.ix_(free, free)]
        u[free] += np.linalg.solve(K, (lam - lam0) * f)
        for _ in range(50):
            r = m.internal_force(u.reshape(-1, 3)).reshape(-1)[free] - lam * f
            du = np.linalg.solve(m.tangent_dense(u.reshape(-1, 3))[np.ix_(free, free)], -r)
            u[free] += du
            if np.max(np.abs(du)) <= 1e-13 * np.max(np.abs(u)):
                break
        else:
            raise AssertionError(f"numpy Newton did not converge at λ = {lam}")
        lam0 = lam
        out.append(u.reshape(-1, 3).copy())
    return out


@pytest.mark.parametrize("n", [8, 32])
def test_arc_length_at_slenderness_1e14_to_1e16_reaches_its_target_on_the_elastica(n):
    # was: 105 steps at 1e14 and a crawl to max_steps at 1e15-1e16 (λ = 0.23-0.38 of the
    # target), accepting residuals up to 5.5 relative on the way (PL²/EI = 5: 1e15 stopped
    # at λ = 0.28 with 8 elements, 1e14 at 0.24 with 32). The residual floor of
    # float64 here is 0.02-2 of the load (axial forces EA/L0·ε|u|): such states are accepted
    # there, within the documented conditioning cap, and are the elastica: numpy's states of
    # the same mesh at EA·L²/EI = 1e8 (where nothing is at a floor) agree to the axial
    # strain P/EA ~ 1e-8 that separates the two models.
    import honesty

    P = 5.0
    ref_model = cantilever(n=n, EA=1e8)
    F = np.zeros((n + 1, 3))
    F[-1, 1] = -P
    (ref,) = numpy_load_path(ref_model, F, [0.25, 0.5, 0.75, 1.0])[-1:]
    for ratio in (1e14, 1e15, 1e16):
        m = cantilever(n=n, EA=ratio)
        # 1e16 raised: the bending pivots (EI/(EA·L²) ~ 1e-16 of the axial ones) were
        # below float64's resolution. Such a tangent is now factorized in double-double
        sol = m.solve_arclength(F, max_load_factor=1.0, max_steps=200)
        assert sol.extended_precision or ratio < 1e16, ratio
        assert sol.stop_reason == "max_load_factor" and sol.load_factors[-1] == pytest.approx(1.0)
        assert len(sol.load_factors) - 1 <= 200
        assert honesty.check_solution(m, sol, F, kind="arclength", tol=1e-8,
                                      max_load_factor=1.0) == []
        err = np.max(np.abs(sol.states[-1] - ref))
        assert err <= 2 * P / 1e8, (ratio, err)  # twice the reference's axial strain


# ---------------------------------------------------------------------------------------
# item 11: a cut step behaves like a fresh solve of the same load
# ---------------------------------------------------------------------------------------


def test_a_huge_tip_load_is_cut_down_to_steps_newton_can_take():
    # was: at PL²/EI = 1e6 the first step was cut to 1e-6 of the total load (1.53 N,
    # PL²/EI = 1.5) and failed there: from the straight cantilever one Newton step of that
    # load ends on an unstable looped equilibrium (1 negative eigenvalue), which a fresh
    # solve of 1.53 N rejects and cuts the same way, but min_step (a fraction of the total
    # load) forbade the cut. The smallest step is now measured against the load whose
    # linear response is the model's size (here ~3e-6 of the total).
    n, P = 32, 1e6
    m = cantilever(n)
    F = np.zeros((n + 1, 3))
    F[-1, 1] = -P
    sol = m.solve(F, increments=10)
    assert sol.load_factors[-1] == 1.0
    assert np.all(sol.negative_eigenvalues == 0)
    # the first accepted state is what a fresh solve of its load gives
    lam1 = sol.load_factors[1]
    fresh = m.solve(lam1 * F, increments=1)
    np.testing.assert_allclose(fresh.states[-1], sol.states[1], rtol=0, atol=1e-9)
    # the final state against numpy's Newton on the dense tangent along the same load factors
    ref = numpy_load_path(m, F, list(sol.load_factors[1:]))
    assert np.max(np.abs(sol.states[-1] - ref[-1])) <= 1e-8
    # the rod hangs straight down from a short bent root and stretches by P/EA = 100
    # (EA = 1e4): the tip at w ≈ −(L + PL/EA) = −101 L, u ≈ −L
    assert sol.states[-1][-1, 1] == pytest.approx(-101.0, rel=1e-3)
    assert sol.states[-1][-1, 0] == pytest.approx(-1.0, abs=0.05)


def test_a_load_that_folds_the_finger_is_a_self_contact_error_not_a_state():
    # was: FinRay().solve(2, 30.0) returned states with members 42 and 44 crossing
    from finray_rs import JointFinRay, SelfContactError
    from finray_rs.selfcontact import first_self_contact

    for f in (FinRay(), JointFinRay()):
        with pytest.raises(SelfContactError) as e:
            f.solve(2, 30.0)
        before = e.value.solution
        assert first_self_contact(f, before.states) is None  # what it keeps is clean
        # the path it keeps is the load-control path, and the next state touches
        full = f.model.solve(f.point_load(2, 30.0))
        k = len(before.states)
        np.testing.assert_array_equal(before.states, full.states[:k])
        assert first_self_contact(f, full.states[k]) is not None
        # reactions of the last kept state balance its load (numpy, from the state)
        load = before.load_factors[-1] * f.point_load(2, 30.0)
        assert np.abs((load + before.reactions)[:, :2].sum(axis=0)).max() < 1e-9
        # a batch puts the same error in that case's place
        ok, bad = f.solve_many([(2, 0.8), (2, 30.0)], return_exceptions=True)
        assert ok.stable and isinstance(bad, SelfContactError)
        with pytest.raises(SelfContactError):
            f.solve_many([(2, 0.8), (2, 30.0)])


def test_displacement_control_of_a_junction_stops_at_self_contact():
    # was (issue 11): displacement control of C2 to u = 30 mm returned 29 N with the finger
    # folded through itself
    from finray_rs import SelfContactError
    from finray_rs.selfcontact import first_self_contact

    f = FinRay()
    sol = f.solve_displacement(2, 0.01)
    push = sol.load_factors[-1]
    # the push that holds u = 10 mm, by load control of that force (another solver)
    u = f.solve(2, push).states[-1][f.node(2), 0]
    assert u == pytest.approx(0.01, abs=1e-8)
    with pytest.raises(SelfContactError) as e:
        f.solve_displacement(2, 0.03)
    kept = e.value.solution
    assert kept.stop_reason == "self-contact"
    assert first_self_contact(f, kept.states) is None
    assert kept.states[-1][f.node(2), 0] < 0.03
