"""Contact benchmark: the default finger pressed by a rigid cylinder (docs/scenes.md §4,
press-cylinder-R-y), frictionless, time beside error.

For each cylinder radius R and height (C2, C3) and mesh (elements per segment), the whole
force-travel curve (0 to 25 mm in 1 mm steps) is solved; the table gives the time of the
curve, its states and Newton iterations, the force |F| at 10 and 25 mm of travel, and the
difference from the finest mesh (its discretization error estimate). A path that stops at
self-contact says so.

Then the issue's speed target: the 30-step grasp curve (R = 10 mm at C2, 0 to 25 mm in 30
steps, 8 el/seg) of the paper model and of the joint model, with the time per Newton
iteration (per factorization, failed attempts included) beside that of a contact-free
load-control solve of the same finger (25 increments of a point load at C2 of the curve's
final force), in the same process.

    python benchmarks/contact.py            # about a minute
    python benchmarks/contact.py --quick    # one scene
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import finray_rs as fr
from finray_rs.contact import Circle, solve_contact
from finray_rs.selfcontact import SelfContactError


def curve(eps: int, radius: float, k: int, travel: float = 0.025, steps: int = 25, joint: bool = False):
    finger = fr.JointFinRay(elems_per_segment=eps) if joint else fr.FinRay(elems_per_segment=eps)
    y = finger.nodes[finger.node(k), 1]
    cyl = Circle(radius, x=-0.0005 - radius, y=y, motion=(1.0, 0.0))
    best = np.inf
    for _ in range(3):
        t0 = time.perf_counter()
        try:
            sol = solve_contact(finger, [cyl], travel=travel, steps=steps)
            stop = ""
        except SelfContactError as e:
            sol, stop = e.solution, "self-contact"
        except fr.ConvergenceError as e:
            sol, stop = e.solution, "no convergence"
        best = min(best, time.perf_counter() - t0)
    return sol, best, stop


def per_iteration(joint: bool) -> str:
    """The 30-step grasp curve and the time per iteration against the contact-free solve."""
    sol, secs, stop = curve(8, 0.010, 2, steps=30, joint=joint)
    finger = fr.JointFinRay(elems_per_segment=8) if joint else fr.FinRay(elems_per_segment=8)
    force = float(np.linalg.norm(sol.force()[-1]))
    free = np.inf
    for _ in range(3):
        t0 = time.perf_counter()
        plain = finger.solve(2, force, increments=25)
        free = min(free, time.perf_counter() - t0)
    it_contact = secs / sol.n_factorizations
    it_free = free / plain.n_factorizations
    note = f" (stopped: {stop})" if stop else ""
    return (f"| {'joint' if joint else 'paper'} 8 | {1e3 * secs:.1f}{note} | {len(sol)} | {sol.n_factorizations} | "
            f"{sol.n_cuts} | {1e6 * it_contact:.0f} | {1e3 * free:.1f} | {plain.n_factorizations} | "
            f"{1e6 * it_free:.0f} | {it_contact / it_free:.2f} |")


def force_at(sol, t: float) -> float:
    i = np.flatnonzero(np.isclose(sol.travel, t, rtol=0, atol=1e-12))
    return float(np.linalg.norm(sol.force()[i[0]])) if i.size else float("nan")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="one scene, two meshes")
    ap.add_argument("--joint", action="store_true", help="the joint model (JointFinRay) instead of the paper's")
    args = ap.parse_args(argv)
    scenes = [(0.010, 2)] if args.quick else [(0.010, 2), (0.010, 3), (0.020, 2), (0.020, 3)]
    meshes = (4, 8) if args.quick else (4, 8, 16)
    print("| scene | el/seg | curve time [ms] | states | Newton it | cuts | abs(F) at 10 mm [N] | abs(F) at 25 mm [N] | diff. from finest at 10 / 25 mm |")
    print("|---|---|---|---|---|---|---|---|---|")
    for radius, k in scenes:
        rows = [(eps, *curve(eps, radius, k, joint=args.joint)) for eps in meshes]
        ref = rows[-1][1]
        for eps, sol, secs, stop in rows:
            f10, f25 = force_at(sol, 0.010), force_at(sol, 0.025)
            e10 = abs(f10 / force_at(ref, 0.010) - 1)
            e25 = abs(f25 / force_at(ref, 0.025) - 1)
            note = f" (stopped: {stop} at {1e3 * sol.travel[-1]:.2f} mm)" if stop else ""
            print(f"| R = {1e3 * radius:g} mm at C{k} | {eps} | {1e3 * secs:.1f} | {len(sol)} | {sol.n_iterations} | "
                  f"{sol.n_cuts} | {f10:.4f} | {f25:.4f}{note} | {e10:.1e} / {e25:.1e} |")
    print()
    print("| 30-step curve, R = 10 mm at C2 | curve time [ms] | states | iterations (factorizations) | cuts "
          "| per iteration [µs] | contact-free solve [ms] | its | per iteration [µs] | ratio |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for joint in (False, True):
        print(per_iteration(joint))


if __name__ == "__main__":
    main()
