"""Benchmark: the gradient optimizer (exact sensitivities + SLSQP) against the grid search
(not a test).

1. The grid's own problem (``finray optimize --min-allowable 1.5``: compliance at node 2
   under 0.4 N, allowable force >= 1.5 N with the self-contact guard, 8 elements per
   segment, k = 2..6 x rigid/simple, thickness 0.8-1.2 mm for sides and ribs, top angle
   20-40 deg, inclination -10..10 deg): designs solved (each one load-controlled solve and k
   arc-length traces), time, the best objective. The grid is re-run only with
   ``--run-grid`` (11 min on the 2-core machine); otherwise its measured result from the
   README is quoted.
2. Ten continuous variables (k = 3: contact and back side, each rib's thickness and height,
   top angle, inclination): solves, time, objective.
3. One adjoint sensitivity (the compliance: factorization of the converged state, one
   solve, dR/dp over the touched elements for every variable in one pass per group of 8
   variables; and the three solves of the node's (u, w, theta) Jacobian) against one
   Newton iteration (element sweep + numeric LDLT refactorization + triangular solve,
   ``_core.profile_iteration``), medians.

4. Grasp objectives (press scene: frictionless cylinder R = 10 mm at 28.8 mm, 12 mm of
   travel, k = 3, 8 elements per segment): one press evaluation (contact path, its Newton
   iterations, the adjoint gradient of the push force and the point-force norm for ten
   variables against the mean contact Newton iteration of the same path); the firmest grasp
   (press-force-max) under a mass bound and the allowable force: solves, time, objective; and
   the press-force gradient against central differences of full contact solves over random
   designs and travels (worst relative error, steps that changed the contact set).

Run: ``python benchmarks/gradient_opt.py [--run-grid] [--starts 3] [--only-grasp]`` (after
``maturin develop --release``).
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np

from finray_rs import FinRay, _core
from finray_rs.gradient_opt import DesignEvaluator, DesignProblem, describe, optimize_design, optimize_gradient

GRID_README = {"designs": 2250, "time_s": 11 * 60, "compliance_mm_per_N": 72.1, "allowable_N": 1.78,
               "design": "k=2, rigid, 40 deg, -10 deg, 0.8 mm"}


def grid_problem(starts: int):
    res = optimize_gradient(1.5, node=2, force=0.4, starts=starts)
    b = res.best
    print("## 1. The grid's problem (min allowable 1.5 N, node 2, 0.4 N)\n")
    print(f"gradient: {res.forward_solves} designs solved ({res.traces} arc-length traces), {res.time:.1f} s")
    if b is not None:
        print(f"  optimum {describe(b)}: {b.compliance * 1e3:.2f} mm/N, allowable {b.allowable:.3f} N "
              f"({b.allowable_kind}, node {b.allowable_node}); active: {'; '.join(b.active)}")
    feas = sum(r.feasible for r in res.runs)
    print(f"  runs: {len(res.runs)} ({feas} feasible)")
    return res


def run_grid():
    from finray_rs.optimize import optimize_grid

    t = time.perf_counter()
    g = optimize_grid(1.5)
    dt = time.perf_counter() - t
    b = g.best
    print(f"grid (re-run): {len(g.evaluated)} designs, {dt:.0f} s, best {b['compliance'] * 1e3:.2f} mm/N at "
          f"{b['allowable']:.3f} N: {b['design']}")


def ten_variables(starts: int):
    vs = ("h_contact", "h_back", "h_rib1", "h_rib2", "h_rib3", "y_rib1", "y_rib2", "y_rib3", "top_angle", "inclination")
    p = DesignProblem(n_crossbeams=3, connection="rigid", min_allowable=1.5, node=2, variables=vs)
    ev = DesignEvaluator(p)
    t = time.perf_counter()
    runs = optimize_design(p, starts=starts, evaluator=ev)
    dt = time.perf_counter() - t
    ok = [r for r in runs if r.feasible]
    print("\n## 2. Ten variables (k = 3, rigid)\n")
    print(f"{ev.forward_solves} designs solved ({ev.traces} traces), {dt:.1f} s, {len(ok)}/{len(runs)} runs feasible")
    if ok:
        b = max(ok, key=lambda r: r.compliance)
        print(f"  best {describe(b)}: {b.compliance * 1e3:.2f} mm/N, allowable {b.allowable:.3f} N ({b.allowable_kind})")
        print("  note: with rib heights free, node 2 (the loaded junction C2) moves with y_rib2")


def adjoint_vs_newton(repeats: int = 60):
    design = dict(n_crossbeams=2, top_angle=math.radians(40), inclination=math.radians(-10), h=0.0008,
                  elems_per_segment=8)
    f = FinRay(**design)
    sol = f.solve(2, 0.4)
    loads = f.point_load(2, 0.4)
    prof = _core.profile_iteration(f.model._core, sol.displacements, loads, repeats)
    newton = prof["sweep"] + prof["refactor"] + prof["trisolve"]
    params = {"n_crossbeams": 2, "connection": "rigid", "elems_per_segment": 8}
    vals = {"h_contact": 0.8e-3, "h_back": 0.8e-3, "h_ribs": [0.8e-3] * 2, "top_angle": math.radians(40),
            "inclination": math.radians(-10)}
    names = ["h_contact", "h_back", "h_rib1", "h_rib2", "y_rib1", "y_rib2", "top_angle", "inclination"]
    # the one-solve and three-solve variants alternate, so that the machine's load shifts both alike
    runs: dict[bool, list] = {False: [], True: []}
    for _ in range(repeats):
        for full in (False, True):
            r = _core.finray_design_evaluate(params, vals, names, 2, 0.4, [], full_jacobian=full)
            runs[full].append((r["time_adjoint"], r["time_adjoint_factorization"], r["time_solve"]))

    def med(full, f):
        return statistics.median(f(*x) for x in runs[full])

    a1, own1 = med(False, lambda a, f, s: a), med(False, lambda a, f, s: a - f)
    fac1, solve1 = med(False, lambda a, f, s: f), med(False, lambda a, f, s: s)
    a3, own3 = med(True, lambda a, f, s: a), med(True, lambda a, f, s: a - f)
    print("\n## 3. Adjoint sensitivity vs one Newton iteration (grid optimum, 8 elements per segment, "
          f"{f.model.n_free_dofs} free dofs)\n")
    print(f"one Newton iteration (sweep {prof['sweep'] * 1e6:.0f} us + refactor {prof['refactor'] * 1e6:.0f} us + "
          f"solve {prof['trisolve'] * 1e6:.0f} us): {newton * 1e6:.0f} us")
    print(f"one adjoint sensitivity (the compliance |d|/F at node 2, {len(names)} variables: one adjoint solve), "
          f"incl. its own assembly and factorization of the converged state ({fac1 * 1e6:.0f} us): {a1 * 1e6:.0f} us "
          f"= {a1 / newton:.2f} Newton iterations; the adjoint itself (dR/dp of the {len(names)} variables in one VD "
          f"pass, one solve, dot products): {own1 * 1e6:.0f} us = {own1 / newton:.2f}")
    print(f"the Jacobian of node 2's (u, w, theta) (three adjoint solves, full_jacobian=True): {a3 * 1e6:.0f} us "
          f"= {a3 / newton:.2f} Newton iterations (adjoint itself {own3 * 1e6:.0f} us = {own3 / newton:.2f})")
    print(f"forward solve (load control, tight tolerances): {solve1 * 1e3:.2f} ms")


TEN = ["h_contact", "h_back", "h_rib1", "h_rib2", "h_rib3", "y_rib1", "y_rib2", "y_rib3", "top_angle", "inclination"]


def _press_values(k=3, h=(1e-3, 1e-3, 1e-3), dy=(0.0,) * 3, angle=30.0, incl=0.0):
    gap = 0.072 / (k + 1)
    return {"h_contact": h[0], "h_back": h[1], "h_ribs": [h[2]] * k, "rib_heights": [(j + 1 + dy[j]) * gap for j in range(k)],
            "top_angle": math.radians(angle), "inclination": math.radians(incl)}


def grasp(starts: int, checks: int = 12):
    from finray_rs.gradient_opt import PRESS_HEIGHT

    print("\n## 4. Grasp objectives (press scene: R = 10 mm at 28.8 mm, 12 mm travel, k = 3)\n")
    params = {"n_crossbeams": 3, "elems_per_segment": 8}
    rs = [_core.finray_press_evaluate(params, _press_values(), TEN, 0.012, height=PRESS_HEIGHT) for _ in range(10)]
    r = rs[-1]
    solve = statistics.median(x["time_solve"] for x in rs)
    adj = statistics.median(x["time_adjoint"] for x in rs)
    per_it = solve / r["newton_iterations"]
    print(f"press evaluation: push {r['push']:.4f} N, {r['n_contacts']} contact point(s), polished {r['polished']}; "
          f"path {r['forward_solves']} steps, {r['newton_iterations']} contact Newton iterations, {solve * 1e3:.1f} ms")
    print(f"adjoint (push force and point-force norm, {len(TEN)} variables, own factorization): {adj * 1e6:.0f} us "
          f"= {adj / per_it:.2f} mean contact Newton iterations of the path ({per_it * 1e6:.0f} us each, polishing included)")
    base = dict(n_crossbeams=3, variables=("h_contact", "h_back", "h_ribs", "top_angle"), min_allowable=1.5)
    m0 = DesignEvaluator(DesignProblem(**base)).evaluate(np.full(4, 0.5))["mass"]
    p = DesignProblem(**base, objective="press-force-max", max_mass=m0)
    ev = DesignEvaluator(p)
    t = time.perf_counter()
    runs = optimize_design(p, starts=starts, evaluator=ev)
    dt = time.perf_counter() - t
    ok = [x for x in runs if x.feasible]
    print(f"firmest grasp under mass <= {m0 * 1e3:.4f} g and allowable >= 1.5 N: {ev.forward_solves} designs solved "
          f"({ev.contact_solves} contact paths, {ev.traces} traces), {dt:.1f} s, {len(ok)}/{len(runs)} runs feasible")
    if ok:
        b = max(ok, key=lambda x: x.score)
        print(f"  best {describe(b)}: push {b.press:.4f} N (centre of the box {runs[0].history[0]['objective']:.4f} N), "
              f"allowable {b.allowable:.3f} N; active: {'; '.join(b.active)}")
    rng = np.random.default_rng(1)
    worst, checked, changed, unpolished = 0.0, 0, 0, 0
    for _ in range(checks):
        v = _press_values(h=tuple(rng.uniform(0.8e-3, 1.3e-3, 3)), dy=tuple(rng.uniform(-0.15, 0.15, 3)),
                          angle=rng.uniform(22, 38), incl=rng.uniform(-8, 8))
        travel, height = rng.uniform(0.003, 0.022), rng.uniform(0.02, 0.045)
        r = _core.finray_press_evaluate(params, v, TEN, travel, height=height)
        if not r["polished"]:
            unpolished += 1
            continue
        sig = (tuple(r["active_elements"]), tuple(r["active_nodes"]))
        for j, name in enumerate(TEN):
            def at(x):
                w = {**v, "h_ribs": list(v["h_ribs"]), "rib_heights": list(v["rib_heights"])}
                if name.startswith("h_rib"):
                    w["h_ribs"][int(name[5:]) - 1] = x
                elif name.startswith("y_rib"):
                    w["rib_heights"][int(name[5:]) - 1] = x
                else:
                    w[name] = x
                return _core.finray_press_evaluate(params, w, [], travel, height=height)
            x0 = (v["h_ribs"][int(name[5:]) - 1] if name.startswith("h_rib") else
                  v["rib_heights"][int(name[5:]) - 1] if name.startswith("y_rib") else v[name])
            h = 1e-5 * (abs(x0) if name.startswith(("h_", "y_")) else 1.0)
            rp, rm = at(x0 + h), at(x0 - h)
            if any((tuple(q["active_elements"]), tuple(q["active_nodes"])) != sig or not q["polished"] for q in (rp, rm)):
                changed += 1
                continue
            checked += 1
            fd = (rp["push"] - rm["push"]) / (2 * h)
            worst = max(worst, abs(fd - r["push_gradient"][j]) / abs(r["push_gradient"][j]))
    print(f"press-force gradient vs central differences of full contact solves ({checks} random designs/travels, "
          f"8 el/seg, step 1e-5 relative): {checked} components compared, worst relative error {worst:.1e}; "
          f"{changed} steps changed the contact set (not compared); {unpolished} states not polished (skipped)")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--run-grid", action="store_true", help="re-run the 2,250-design grid (11 min)")
    ap.add_argument("--starts", type=int, default=3)
    ap.add_argument("--only-grasp", action="store_true", help="only section 4 (grasp objectives)")
    args = ap.parse_args(argv)
    if args.only_grasp:
        grasp(args.starts)
        return 0
    grid_problem(args.starts)
    if args.run_grid:
        run_grid()
    else:
        g = GRID_README
        print(f"grid (README, measured with the self-contact guard): {g['designs']} designs, ~{g['time_s'] / 60:.0f} min, "
              f"best {g['compliance_mm_per_N']} mm/N at {g['allowable_N']} N ({g['design']})")
    ten_variables(args.starts)
    adjoint_vs_newton()
    grasp(args.starts)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
