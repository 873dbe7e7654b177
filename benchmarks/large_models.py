"""Large models (issue 14 item 9): time, memory and error of a cantilever of n elements.

Run from the repository root (each size in its own child process, single-threaded BLAS):

    python benchmarks/large_models.py                       # n = 1e3 ... 1e5
    python benchmarks/large_models.py --sizes 1000 1000000  # any sizes

Two loads on the cantilever L = 1, EI = 1, EA = 1e4 (EA·L²/EI = 1e4), clamped at x = 0:

* **end moment** M = EI/L (tip rotation 1 rad), 10 load increments. Closed form: the
  continuum bends into a circular arc of curvature M/EI; the discrete model's nodes lie on
  a regular polygon (N = 0: each chord keeps its length L/n and turns by κL/n), so its
  error against that polygon is the solver's alone (the mesh error is shown beside it);
* **tip load** P = EI/L² (PL²/EI = 1), 10 increments. Reference: the elastica of Bisshopp &
  Drucker (1945), w/L = −0.30172, u/L = −0.05643 (5 digits: errors below 1e-5 are its own).

Per size: the outcome (solved, or the named error), wall time of the solve, the peak
resident memory of the child process (and in brackets its growth from before the model was
built: the model and the solve alone, without the interpreter and numpy), Newton iterations,
step cuts, the largest relative residual
accepted with the bound it was accepted under (``Solution.residual_bounds``: tol, or the
round-off bound of docs/design.md "The round-off rule"), whether the tangent was float64 or
double-double (docs/design.md "Double-double tangents"), and the tip error. The fitted log-log slopes of time and memory use the
sizes that solved.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import subprocess
import sys
import time

THREADS = {k: "1" for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")}


def _child(n: int, case: str) -> dict:
    """Solve one case in this process; returns its measurements."""
    import numpy as np

    import finray_rs as fr

    EA = 1e4
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    x = np.linspace(0.0, 1.0, n + 1)
    model = fr.Model(np.c_[x, np.zeros_like(x)], np.c_[np.arange(n), np.arange(1, n + 1)],
                     E=1.0, A=EA, I=1.0, supports={0: "clamped"})
    F = np.zeros((n + 1, 3))
    if case == "moment":
        F[-1, 2] = 1.0
    else:
        F[-1, 1] = -1.0
    t0 = time.perf_counter()
    try:
        sol = model.solve(F, increments=10)
    except fr.FinRayError as exc:
        return {"n": n, "case": case, "outcome": type(exc).__name__, "detail": str(exc)[:300],
                "seconds": time.perf_counter() - t0,
                "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                "model_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024 - rss0}
    seconds = time.perf_counter() - t0
    tip = sol.states[-1][-1]
    if case == "moment":
        # the discrete model's exact answer: under a pure moment N = 0, so every chord keeps
        # its length L0 = 1/n and turns by κ L0 per element (angle (k + 1/2) κ L0)
        kappa, h = 1.0, 1.0 / n
        chord = h
        ang = (np.arange(n) + 0.5) * kappa * h
        exact = (np.sum(chord * np.cos(ang)) - 1.0, np.sum(chord * np.sin(ang)), kappa)
        continuum = (math.sin(kappa) / kappa - 1.0, (1.0 - math.cos(kappa)) / kappa, kappa)
        err = float(np.max(np.abs(tip - np.array(exact))))
        mesh = float(np.max(np.abs(np.array(exact) - np.array(continuum))))
    else:
        exact = (-0.05643, -0.30172)
        err = float(np.max(np.abs(tip[:2] - np.array(exact))))
        mesh = float("nan")
    return {"n": n, "case": case, "outcome": "solved", "seconds": seconds,
            "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
            "model_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024 - rss0,
            "cuts": int(sol.n_cuts),
            "iterations": int(sol.n_iterations) if hasattr(sol, "n_iterations") else int(np.sum(sol.iterations)),
            "states": len(sol.load_factors), "max_residual": float(np.max(sol.residuals)),
            "max_bound": float(np.max(sol.residual_bounds)),
            "precision": "double-double" if sol.extended_precision else "float64",
            "error": err, "mesh_error": mesh}


def run(n: int, case: str, timeout: float) -> dict:
    cmd = [sys.executable, os.path.abspath(__file__), "--child", str(n), case]
    try:
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout,
                             env={**os.environ, **THREADS})
    except subprocess.TimeoutExpired:
        return {"n": n, "case": case, "outcome": f"timeout > {timeout:.0f} s"}
    if out.returncode != 0:
        return {"n": n, "case": case, "outcome": f"child died ({out.returncode})",
                "detail": out.stderr[-300:]}
    return json.loads(out.stdout.splitlines()[-1])


def slope(rows, key):
    pts = [(math.log(r["n"]), math.log(r[key])) for r in rows if r.get("outcome") == "solved"]
    if len(pts) < 2:
        return float("nan")
    xs, ys = zip(*pts)
    mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
    return sum((x - mx) * (y - my) for x, y in pts) / sum((x - mx) ** 2 for x in xs)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 3000, 10_000, 30_000, 100_000])
    ap.add_argument("--cases", nargs="+", default=["moment", "tip_load"], choices=["moment", "tip_load"])
    ap.add_argument("--timeout", type=float, default=1800.0, help="seconds per solve")
    ap.add_argument("--child", nargs=2, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.child:
        print(json.dumps(_child(int(a.child[0]), a.child[1])))
        return 0
    print("| case | elements | outcome | time [s] | peak RSS [MB] (model + solve) | Newton its | cuts | "
          "states | max accepted residual (its bound) | tangent | tip error | (mesh error) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for case in a.cases:
        rows = []
        for n in a.sizes:
            r = run(n, case, a.timeout)
            rows.append(r)
            if r["outcome"] == "solved":
                print(f"| {case} | {n} | solved | {r['seconds']:.2f} | {r['rss_mb']:.0f} "
                      f"({r['model_mb']:.0f}) | {r['iterations']} | {r['cuts']} | {r['states']} | "
                      f"{r['max_residual']:.2e} "
                      f"({r['max_bound']:.2e}) | {r['precision']} | "
                      f"{r['error']:.1e} | {r['mesh_error']:.1e} |", flush=True)
            else:
                print(f"| {case} | {n} | {r['outcome']}: {r.get('detail', '')[:160]} | "
                      f"{r.get('seconds', float('nan')):.2f} | {r.get('rss_mb', float('nan')):.0f} "
                      f"| | | | | | | |", flush=True)
        print(f"| {case} | fitted log-log slope | | time {slope(rows, 'seconds'):.2f} | "
              f"memory {slope(rows, 'rss_mb'):.2f} (model + solve {slope(rows, 'model_mb'):.2f}) "
              f"| | | | | | | |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
