"""Adaptive per-segment meshes vs uniform meshes: elements, solve time and true error.

Default Fin-Ray (docs/scenes.md §1), 0.8 N at node 2; outputs: (u, w) of junctions 1..4;
error as in finray_rs.adaptive.output_error against a 128-elements-per-segment reference.
Run: python benchmarks/adaptive_mesh.py   (prints a Markdown table)
"""

import statistics
import time

import numpy as np

import finray_rs as fr
from finray_rs.adaptive import adapt_finray, output_error


def outputs(finger, sol):
    return [np.array([sol.displacements[finger.node(j), :2] for j in range(1, 5)])]


def timed_solve(finger, repeats=21):
    loads = finger.point_load(2, 0.8)
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        sol = finger.model.solve(loads)
        ts.append(time.perf_counter() - t)
    return sol, statistics.median(ts)


def main():
    ref_f = fr.FinRay(elems_per_segment=128)
    ref = outputs(ref_f, ref_f.solve(2, 0.8))
    uniform = []
    for n in (4, 8, 16, 32, 64):
        f = fr.FinRay(elems_per_segment=n)
        sol, t = timed_solve(f)
        uniform.append((n, f.model.n_free_dofs, t, output_error(outputs(f, sol), ref)))
    print("| mesh | free dofs | solve time (median of 21) | true error | mesh search |")
    print("|---|---|---|---|---|")
    for n, dofs, t, err in uniform:
        print(f"| uniform {n}/segment | {dofs} | {t * 1e3:.2f} ms | {err:.1e} | — |")
    for target in (1e-2, 1e-3, 1e-4):
        t0 = time.perf_counter()
        a = adapt_finray({}, [(2, 0.8)], target)
        search = time.perf_counter() - t0
        f = fr.FinRay(segment_elems=a.counts)
        sol, t = timed_solve(f)
        err = output_error(outputs(f, sol), ref)
        print(f"| adaptive, target {target:.0e} | {f.model.n_free_dofs} | {t * 1e3:.2f} ms | {err:.1e} | "
              f"{a.n_evaluations} evaluations, {search:.1f} s |")


if __name__ == "__main__":
    main()
