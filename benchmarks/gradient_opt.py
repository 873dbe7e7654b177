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
3. One adjoint sensitivity (factorization of the converged state, three solves for the
   node's (u, w, theta), dR/dp over the touched elements for every variable, in one pass
   per group of 8 variables) against one
   Newton iteration (element sweep + numeric LDLT refactorization + triangular solve,
   ``_core.profile_iteration``), medians.

Run: ``python benchmarks/gradient_opt.py [--run-grid] [--starts 3]`` (after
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


def adjoint_vs_newton(repeats: int = 30):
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
    adj, fac, solve = [], [], []
    for _ in range(repeats):
        r = _core.finray_design_evaluate(params, vals, names, 2, 0.4, [])
        adj.append(r["time_adjoint"])
        fac.append(r["time_adjoint_factorization"])
        solve.append(r["time_solve"])
    a = statistics.median(adj)
    own = statistics.median([x - y for x, y in zip(adj, fac)])
    print("\n## 3. Adjoint sensitivity vs one Newton iteration (grid optimum, 8 elements per segment, "
          f"{f.model.n_free_dofs} free dofs)\n")
    print(f"one Newton iteration (sweep {prof['sweep'] * 1e6:.0f} us + refactor {prof['refactor'] * 1e6:.0f} us + "
          f"solve {prof['trisolve'] * 1e6:.0f} us): {newton * 1e6:.0f} us")
    print(f"adjoint gradient of (u, w, theta) of node 2 for {len(names)} variables (incl. its own assembly and "
          f"factorization of the converged state): {a * 1e6:.0f} us = {a / newton:.2f} Newton iterations")
    print(f"  of which the adjoint itself (dR/dp of the 8 variables, 3 solves, dot products; given the factorization "
          f"of the converged state): {own * 1e6:.0f} us = {own / newton:.2f} Newton iterations")
    print(f"forward solve (load control, tight tolerances): {statistics.median(solve) * 1e3:.2f} ms")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--run-grid", action="store_true", help="re-run the 2,250-design grid (11 min)")
    ap.add_argument("--starts", type=int, default=3)
    args = ap.parse_args(argv)
    grid_problem(args.starts)
    if args.run_grid:
        run_grid()
    else:
        g = GRID_README
        print(f"grid (README, measured with the self-contact guard): {g['designs']} designs, ~{g['time_s'] / 60:.0f} min, "
              f"best {g['compliance_mm_per_N']} mm/N at {g['allowable_N']} N ({g['design']})")
    ten_variables(args.starts)
    adjoint_vs_newton()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
