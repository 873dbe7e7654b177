"""Exact design gradients through the bindings against central differences of the forward
solve, cross-checks with the independent Python paths (FinRay.solve, the grid's
evaluate_tradeoff with FinRay.max_allowable_force), and the gradient optimizer."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from finray_rs import FinRay, Model, _core
from finray_rs.errors import GeometryError, ModelError, OptionsError
from finray_rs.gradient_opt import DesignEvaluator, DesignProblem, optimize_design, optimize_gradient
from finray_rs.optimize import evaluate_tradeoff

pytest.importorskip("scipy")


def _params(k, connection, elems=4):
    return {"n_crossbeams": k, "connection": connection, "elems_per_segment": elems}


def _vars(k):
    return (["h_contact", "h_back"] + [f"h_rib{j}" for j in range(1, k + 1)]
            + [f"y_rib{j}" for j in range(1, k + 1)] + ["top_angle", "inclination"])


def _set(vals, name, x):
    v = {**vals, "h_ribs": list(vals["h_ribs"]), "rib_heights": list(vals["rib_heights"])}
    if name.startswith("h_rib"):
        v["h_ribs"][int(name[5:]) - 1] = x
    elif name.startswith("y_rib"):
        v["rib_heights"][int(name[5:]) - 1] = x
    else:
        v[name] = x
    return v


def _get(vals, name):
    if name.startswith("h_rib"):
        return vals["h_ribs"][int(name[5:]) - 1]
    if name.startswith("y_rib"):
        return vals["rib_heights"][int(name[5:]) - 1]
    return vals[name]


def _step(name, vals):
    return 1e-5 * _get(vals, name) if name.startswith("h_") else (1e-7 if name.startswith("y_") else 1e-5)


def _agree(names, vals, exact, fd, rtol):
    """Scaled relative agreement (each derivative times its variable's typical size)."""
    s = np.array([_step(n, vals) * 1e5 for n in names])
    e, f = np.asarray(exact) * s, np.asarray(fd) * s
    big = np.abs(f).max()
    assert big > 0
    err = np.abs(e - f) / np.maximum(np.abs(f), 1e-3 * big)
    assert err.max() <= rtol, {n: (a, b, r) for n, a, b, r in zip(names, exact, fd, err)}


designs = st.fixed_dictionaries({
    "k": st.integers(2, 4),
    "connection": st.sampled_from(["rigid", "simple"]),
    "h": st.lists(st.floats(0.8e-3, 1.3e-3), min_size=6, max_size=6),
    "dy": st.lists(st.floats(-0.15, 0.15), min_size=4, max_size=4),
    "top": st.floats(25.0, 40.0),
    "incl": st.floats(-8.0, 8.0),
    "node": st.integers(1, 4),
})


def _values(d):
    k = d["k"]
    gap = 0.072 / (k + 1)
    return {"h_contact": d["h"][0], "h_back": d["h"][1], "h_ribs": d["h"][2:2 + k],
            "rib_heights": [(j + 1) * gap + d["dy"][j] * gap for j in range(k)],
            "top_angle": math.radians(d["top"]), "inclination": math.radians(d["incl"])}


@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(designs)
def test_compliance_and_volume_gradients_equal_central_differences(d):
    k, node = d["k"], min(d["node"], d["k"])
    params, vals, names = _params(k, d["connection"]), _values(d), _vars(k)
    r = _core.finray_design_evaluate(params, vals, names, node, 0.4, [])

    def at(name, x):
        return _core.finray_design_evaluate(params, _set(vals, name, x), names, node, 0.4, [])

    fd_c, fd_v = [], []
    for n in names:
        h = _step(n, vals)
        p, m = at(n, _get(vals, n) + h), at(n, _get(vals, n) - h)
        fd_c.append((p["compliance"] - m["compliance"]) / (2 * h))
        fd_v.append((p["volume"] - m["volume"]) / (2 * h))
    _agree(names, vals, r["compliance_gradient"], fd_c, 1e-6)
    _agree(names, vals, r["volume_gradient"], fd_v, 1e-6)


@settings(max_examples=3, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(designs)
def test_allowable_force_gradient_equals_central_differences(d):
    """Critical load (limit point) or self-contact load, whichever comes first, at one junction;
    Richardson-extrapolated central differences (the located point's small error would swamp a
    tiny step)."""
    k, node = d["k"], min(d["node"], d["k"])
    params, vals, names = _params(k, d["connection"]), _values(d), _vars(k)

    def allow(v):
        c = _core.finray_design_evaluate(params, v, names, 0, 0.4, [node])["critical"][0]
        if c["self_contact"] is not None:
            return c["self_contact"]["force"], np.asarray(c["self_contact"]["gradient"]), "self-contact"
        return c["force"], np.asarray(c["gradient"]), c["kind"]

    f0, g0, kind = allow(vals)
    if not math.isfinite(f0) or kind == "bifurcation":
        # none up to 100 N / one finger height; bifurcations: see the numpy test below
        return
    fd = []
    for n in names:
        h = 20 * _step(n, vals)

        def central(hh):
            return (allow(_set(vals, n, _get(vals, n) + hh))[0] - allow(_set(vals, n, _get(vals, n) - hh))[0]) / (2 * hh)

        fd.append((4 * central(h) - central(2 * h)) / 3)
    _agree(names, vals, g0, fd, 1e-6)


def _finger_model(vals, k=4, connection="simple", elems=4):
    """The finger of design values ``vals`` built without the design parametrization: FinRay's
    mesh (build_finray) with each member's A = b h, I = b h³/12 set from its member index."""
    f = FinRay(n_crossbeams=k, connection=connection, top_angle=vals["top_angle"], elems_per_segment=elems,
               h={"contact": vals["h_contact"], "back": vals["h_back"], "ribs": 1e-3})
    assert np.allclose(vals["rib_heights"], [f.nodes[f.node(j), 1] for j in range(1, k + 1)], rtol=0, atol=1e-15)
    h = np.array([vals["h_contact"], vals["h_back"], *vals["h_ribs"]])[f.member]  # member 0, 1, 1 + j
    b = 0.020
    m = Model(f.nodes, f.elements, E=f.E, A=b * h, I=b * h ** 3 / 12, releases=f.releases,
              supports={int(c): "clamped" for c in f.clamped})
    return f, m


def _bifurcation_load_by_numpy(vals, node, lam0, deltas=(2e-3, 1.5e-3, 1e-3, 5e-4)):
    """The load factor where the eigenvalue of the dense tangent closest to zero (numpy eigvalsh
    over the free dofs) crosses zero on the load-controlled primary path: a cubic through it at
    λ0 (1 − δ) for the four δ, its real root nearest λ0."""
    f, m = _finger_model(vals)
    free = np.ones(3 * len(f.nodes), bool)
    for c in f.clamped:
        free[3 * int(c):3 * int(c) + 3] = False
    lams = np.array([lam0 * (1 - d) for d in deltas])
    mus = []
    for lam in lams:
        state = m.solve(f.point_load(node, lam), tol=1e-13, tol_disp=1e-14).displacements
        w = np.linalg.eigvalsh(m.tangent_dense(state)[np.ix_(free, free)])
        mus.append(w[np.argmin(np.abs(w))])
    roots = np.roots(np.polyfit(lams - lam0, mus, len(lams) - 1))
    roots = roots[np.abs(roots.imag) < 1e-12].real + lam0
    return float(roots[np.argmin(np.abs(roots - lam0))])


def test_bifurcation_load_and_gradient_against_numpy_eigenvalues():
    """Found by hypothesis: k = 4, simple, node 1, a rib's buckling (a pitchfork: φᵀF ≈ 1e-12).
    The path's location stops with an eigenvalue of 6.1e-8 (dμ/dλ ≈ −1.5e-3), 3.4e-5 short of
    the bifurcation in λ; central differences of located loads with steps of 1e-8 m measured
    that error (the old strict xfail: 3006 against 5726 N/m). The sensitivity layer now refines
    the point (Newton on R = 0, μ = 0): its load equals numpy's zero crossing of the dense
    tangent's eigenvalue, and its exact dλc/dh_contact the central differences of that
    reference (measured 4e-7; the reference's own noise is ~1e-7)."""
    gap = 0.072 / 5
    params = _params(4, "simple")
    vals = {"h_contact": 0.0012892925506509459, "h_back": 0.0012,
            "h_ribs": [0.0011443594438610306, 0.0008, 0.0008, 0.001154986414935463],
            "rib_heights": [(j + 1) * gap for j in range(4)], "top_angle": math.radians(25), "inclination": 0.0}
    c = _core.finray_design_evaluate(params, vals, ["h_contact"], 0, 0.4, [1])["critical"][0]
    assert c["kind"] == "bifurcation" and c["refined"] and c["refinement_iterations"] >= 1
    ref = _bifurcation_load_by_numpy(vals, 1, c["force"])
    assert abs(c["force"] - ref) <= 1e-8 * ref, (c["force"], c["located_force"], ref)
    g = c["gradient"][0]
    h = 3e-7
    fd = (_bifurcation_load_by_numpy(_set(vals, "h_contact", vals["h_contact"] + h), 1, c["force"] + g * h)
          - _bifurcation_load_by_numpy(_set(vals, "h_contact", vals["h_contact"] - h), 1, c["force"] - g * h)) / (2 * h)
    assert abs(g - fd) <= 1e-6 * abs(fd), (g, fd)


def test_values_equal_the_independent_python_paths_on_the_grid_optimum():
    """The grid's best design (72.1 mm/N at 1.78 N, self-contact at node 2): the compliance
    equals FinRay.solve's, the allowable force FinRay.max_allowable_force's (bisection to 1e-8)."""
    design = dict(n_crossbeams=2, top_angle=math.radians(40), inclination=math.radians(-10), connection="rigid",
                  h_ribs=0.0008, h_sides=0.0008)
    grid = evaluate_tradeoff(design)
    ev = DesignEvaluator(DesignProblem(n_crossbeams=2, connection="rigid"))
    e = ev.evaluate([0.0, 0.0, 1.0, 0.0])
    assert np.allclose(ev.x_of([0, 0, 1, 0]), [0.8e-3, 0.8e-3, math.radians(40), math.radians(-10)])
    assert abs(e["compliance"] - grid["compliance"]) <= 1e-12 * grid["compliance"]
    allow, node, kind = ev.allowable(e)
    assert (node, kind) == (grid["allowable_node"], grid["kind"]) == (2, "self-contact")
    assert abs(allow - grid["allowable"]) <= 2e-8 * allow
    f = FinRay(n_crossbeams=2, top_angle=math.radians(40), inclination=math.radians(-10), h=0.0008,
               elems_per_segment=8)
    d = f.solve(2, 0.4).displacement(f.node(2))
    assert abs(e["compliance"] - d / 0.4) <= 1e-9 * e["compliance"]


def test_gradient_optimizer_reaches_the_grid_optimum_with_far_fewer_solves():
    runs = optimize_design(DesignProblem(n_crossbeams=2, connection="rigid", min_allowable=1.5), starts=2)
    best = max((r for r in runs if r.feasible), key=lambda r: r.compliance)
    assert best.compliance >= 0.0721 and best.allowable >= 1.5
    assert sum(r.evaluations for r in runs) <= 2250 // 20
    assert best.history[-1]["compliance"] == pytest.approx(best.compliance)
    assert any("lower bound" in a for a in best.active)


def test_per_rib_variables_and_printability_constraints_hold_at_the_optimum():
    p = DesignProblem(n_crossbeams=2, connection="rigid", min_allowable=1.5, node=2,
                      variables=("h_sides", "h_rib1", "h_rib2", "y_rib1", "y_rib2", "top_angle", "inclination"))
    ev = DesignEvaluator(p)
    runs = optimize_design(p, starts=2, maxiter=40, evaluator=ev)
    ok = [r for r in runs if r.feasible]
    assert ok, [r.message for r in runs]
    for r in ok:
        g, _, names = ev.constraints((r.x - ev.lo) / (ev.hi - ev.lo))
        assert np.all(g >= -1e-6), dict(zip(names, g))
        assert any(n.startswith("rib gap") for n in names)
        assert all(x >= 0.8e-3 - 1e-15 for v, x in zip(r.variables, r.x) if v.startswith("h_"))
        assert r.allowable >= 1.5 * (1 - 1e-6)
        assert r.compliance > r.history[0]["compliance"]


def test_bad_problems_are_named_errors():
    with pytest.raises(OptionsError):
        DesignProblem(n_crossbeams=2, variables=("h_rib3",))
    with pytest.raises(OptionsError):
        DesignProblem(n_crossbeams=2, connection="glued")
    with pytest.raises(OptionsError):
        optimize_gradient(1.5, node=3, ks=(2,))
    with pytest.raises(GeometryError):
        _core.finray_design_evaluate(_params(2, "rigid"), {"rib_heights": [0.03, 0.02]}, ["h_contact"], 1, 0.4, [])
    with pytest.raises(ModelError, match="unknown design variable"):
        _core.finray_design_evaluate(_params(2, "rigid"), {}, ["thickness"], 1, 0.4, [])


def test_cli_method_gradient_writes_the_report(tmp_path):
    from finray_rs.cli import main

    out = tmp_path / "opt"
    assert main(["optimize", "--method", "gradient", "--quick", "--starts", "1", "--pareto", "2", "--no-plot",
                 "--quiet", "--out", str(out)]) == 0
    text = (out / "optimize.md").read_text()
    assert text.startswith("# Most compliant finger with maximum allowable force >= 1.5 N (gradient)")
    assert "**Optimum**: k=2, rigid" in text and "72.13 mm/N" in text
    for section in ("Active constraints:", "## Convergence of the best run", "## Runs", "## Pareto front"):
        assert section in text
    assert main(["optimize", "--method", "gradient", "--quick", "--node", "4", "--no-plot", "--quiet",
                 "--out", str(out)]) == 1


def test_cli_grasp_objective_writes_the_report(tmp_path):
    from finray_rs.cli import main

    out = tmp_path / "opt"
    assert main(["optimize", "--method", "gradient", "--quick", "--starts", "1", "--objective", "press-force-min",
                 "--travel", "0.01", "--elems", "4", "--no-plot", "--quiet", "--out", str(out)]) == 0
    text = (out / "optimize.md").read_text()
    assert text.startswith("# Gentlest finger (smallest press force at 10 mm of travel) with maximum allowable force")
    assert "press scene: frictionless rigid cylinder R = 10 mm" in text and "push force" in text
    assert "| press-force-min |" in text


def test_joint_model_parameter_gradients_equal_central_differences():
    """ζ (rigid zones, tip included), the rigid zones' stiffness factor and the shear factor κ of
    JointFinRay: the compliance gradient against central differences of JointFinRay.solve (the
    Python model, independent of the design fields), the first critical load's against
    Richardson-extrapolated central differences of the located load."""
    from finray_rs import JointFinRay
    from finray_rs.joint_design import evaluate_joint_design

    names = ["rigid_zones", "rigid_factor", "shear_factor"]
    opts = dict(n_crossbeams=3, elems_per_segment=4, rigid_zones=0.4)
    x0 = {"rigid_zones": 0.4, "rigid_factor": 1e3, "shear_factor": 5.0 / 6.0}
    r = evaluate_joint_design(names, node=2, force=0.4, critical_node=3, **opts)
    assert r["critical"]["found"] and r["critical"]["kind"] == "limit"

    def with_(name, x):
        return {**opts, name: x}

    def compliance(o):
        j = JointFinRay(**o)
        return j.solve(2, 0.4, tol=1e-13, tol_disp=1e-14).displacement(j.node(2)) / 0.4

    def critical(o):
        return evaluate_joint_design(names, node=2, force=0.4, critical_node=3, **o)["critical"]["force"]

    fd_c, fd_l = [], []
    for n in names:
        h = 1e-4 * x0[n]
        fd_c.append((compliance(with_(n, x0[n] + h)) - compliance(with_(n, x0[n] - h))) / (2 * h))

        def central(hh):
            return (critical(with_(n, x0[n] + hh)) - critical(with_(n, x0[n] - hh))) / (2 * hh)

        fd_l.append((4 * central(1e-3 * x0[n]) - central(2e-3 * x0[n])) / 3)
    for exact, fd in ((r["compliance_gradient"], fd_c), (r["critical"]["gradient"], fd_l)):
        scaled_e, scaled_f = np.asarray(exact) * [x0[n] for n in names], np.asarray(fd) * [x0[n] for n in names]
        big = np.abs(scaled_f).max()
        err = np.abs(scaled_e - scaled_f) / np.maximum(np.abs(scaled_f), 1e-3 * big)
        assert err.max() <= 1e-6, (exact, fd, err)


def test_joint_design_errors_are_named():
    from finray_rs.joint_design import joint_fields

    with pytest.raises(ModelError, match="unknown joint design variable"):
        joint_fields(["zeta"], n_crossbeams=2)
    with pytest.raises(ModelError, match="positive value"):
        joint_fields(["rigid_zones"], n_crossbeams=2, rigid_zones=0.0)
    with pytest.raises(ModelError, match="tip_zone"):
        joint_fields(["tip_zone"], n_crossbeams=2)
    with pytest.raises(ModelError, match="Timoshenko"):
        joint_fields(["shear_factor"], n_crossbeams=2, timoshenko=False)


def test_racing_the_discrete_choices_keeps_the_optimum_with_fewer_solves():
    """The race (6 screening iterations from the centre, then only the choices within 25 % of
    the best go on) finds the optimum every choice run to its end finds, with fewer solves."""
    kw = dict(node=2, force=0.4, ks=(2, 4), connections=("rigid",), starts=1)
    race = optimize_gradient(1.5, **kw)
    full = optimize_gradient(1.5, screen_iter=None, **kw)
    assert race.best is not None and full.best is not None
    assert race.best.compliance == pytest.approx(full.best.compliance, rel=1e-9)
    assert race.forward_solves < full.forward_solves


def _fd_z(fun, z, j, h=1e-5):
    """d fun / d z_j by central differences inside the box, by the second-order one-sided
    formula at a bound (the evaluator clips z to [0, 1])."""
    e = np.zeros(len(z))
    e[j] = h
    if z[j] - h < 0.0:
        return (-3 * fun(z) + 4 * fun(z + e) - fun(z + 2 * e)) / (2 * h)
    if z[j] + h > 1.0:
        return (3 * fun(z) - 4 * fun(z - e) + fun(z - 2 * e)) / (2 * h)
    return (fun(z + e) - fun(z - e)) / (2 * h)


@pytest.mark.parametrize("objective", ["press-force-max", "peak-force-min"])
def test_grasp_objective_optimum_is_a_kkt_point(objective):
    """A grasp objective (press scene, k = 3) with the allowable force and a mass bound: at the
    optimum (i) the exact gradients of the objective and the active constraints equal finite
    differences of the evaluator (full contact solves and arc-length traces; grouped variables
    through the z scaling), and (ii) the objective's gradient is a non-negative combination of
    the active constraints' and bounds' gradients (KKT, multipliers by NNLS)."""
    from scipy.optimize import nnls

    base = dict(n_crossbeams=3, variables=("h_contact", "h_back", "h_ribs", "top_angle"), elems_per_segment=4,
                min_allowable=1.0)
    m0 = DesignEvaluator(DesignProblem(**base)).evaluate(np.full(4, 0.5))["mass"]
    p = DesignProblem(**base, objective=objective, max_mass=m0)
    ev = DesignEvaluator(p)
    r = optimize_design(p, starts=1, evaluator=ev, maxiter=40)[0]
    assert r.success and r.feasible, r.message
    assert r.objective == objective and math.isfinite(r.value) and r.n_contacts >= 1 and r.polished
    z = (r.x - ev.lo) / (ev.hi - ev.lo)
    e = ev.evaluate(z)
    sc, grad = ev.score(e)
    assert sc == pytest.approx(r.score)
    # (i) gradient check at the optimum (press force / point-force norm and every constraint)
    for j in range(len(z)):
        fd = _fd_z(lambda zz: ev.score(ev.evaluate(zz))[0], z, j)
        assert abs(fd - grad[j]) <= 1e-5 * np.abs(grad).max(), (j, fd, grad[j])
    g, jac, names = ev.constraints(z)
    act = [i for i, v in enumerate(g) if abs(v) <= 1e-6]
    assert act, f"no active constraint: {dict(zip(names, g))}"
    for i in act:
        for j in range(len(z)):
            fd = _fd_z(lambda zz: ev.constraints(zz)[0][i], z, j)
            assert abs(fd - jac[i][j]) <= 1e-5 * max(np.abs(jac[i]).max(), 1e-12), (names[i], j, fd, jac[i][j])
    # (ii) KKT for max score s.t. g >= 0, 0 <= z <= 1: -grad(score) = sum mu grad(g) + nu_lo e_lo - nu_hi e_hi
    cols = [jac[i] for i in act]
    cols += [np.eye(len(z))[j] for j in range(len(z)) if z[j] <= 1e-9]
    cols += [-np.eye(len(z))[j] for j in range(len(z)) if z[j] >= 1 - 1e-9]
    A = np.array(cols).T
    mult, res = nnls(A, -grad)
    assert res <= 1e-4 * np.linalg.norm(grad), (res, mult, names)
    assert mult[0] > 0.0, mult  # the active constraint does hold the optimum back
    # a free variable inside its box has a zero reduced gradient: h_back here (the mass bound)
    assert any(1e-6 < zi < 1 - 1e-6 for zi in z), z


def test_a_self_contact_in_the_step_that_passes_the_limit_point_is_found():
    """The −10° design at C3: the ribs touch at 4.56 N, the limit point is at 5.13 N, and the
    traced path's step that passes the limit also jumps past the first touch (its chords
    cross, which the gap's end-point distances did not see). Both screenings now report the
    self-contact: the design evaluator's load equals FinRay.max_allowable_force's (bisection
    on load control, another route), and its gradient the central differences."""
    f = FinRay(inclination=math.radians(-10), elems_per_segment=4)
    gap = 0.072 / 5
    vals = {"h_contact": 1e-3, "h_back": 1e-3, "h_ribs": [1e-3] * 4,
            "rib_heights": [(j + 1) * gap for j in range(4)], "top_angle": f.top_angle,
            "inclination": math.radians(-10)}
    params = _params(4, "rigid")
    c = _core.finray_design_evaluate(params, vals, ["h_contact"], 0, 0.4, [3])["critical"][0]
    ref = f.max_allowable_force(3)
    assert ref.kind == "self-contact" and c["self_contact"] is not None
    assert c["self_contact"]["kind"] == "members" and c["kind"] == "limit"
    assert abs(c["self_contact"]["force"] - ref.force) <= 1e-7 * ref.force
    h = 1e-7

    def load(x):
        r = _core.finray_design_evaluate(params, _set(vals, "h_contact", x), ["h_contact"], 0, 0.4, [3])
        return r["critical"][0]["self_contact"]["force"]

    fd = (load(1e-3 + h) - load(1e-3 - h)) / (2 * h)
    g = c["self_contact"]["gradient"][0]
    assert abs(g - fd) <= 1e-5 * abs(fd), (g, fd)
