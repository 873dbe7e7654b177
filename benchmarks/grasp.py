"""Grasp benchmark: two mirrored default fingers closing by 20 mm on a free cylinder
(R = 10 mm at the height of C2, contact sides 2R + 4 mm apart, μ = 0.5; docs/grasp.md), time
beside error.

For each mesh (elements per segment): the time of the 30-step closing curve and of the hold-force
search, the squeeze and hold force, and their difference from the finest mesh (the
discretization error estimate); the hold force also carries its own search/step error.

    python benchmarks/grasp.py            # a few minutes
    python benchmarks/grasp.py --quick    # 4 and 8 elements per segment
"""

from __future__ import annotations

import argparse
import time

import finray_rs as fr
from finray_rs.contact import Circle
from finray_rs.grasp import Gripper, grasp, hold_force, three_mesh_error


def case(eps: int):
    g = Gripper(fr.FinRay(elems_per_segment=eps), opening=0.024)
    cyl = Circle(0.010, y=0.0288, friction=0.5, free=True)
    t0 = time.perf_counter()
    closed = grasp(g, cyl, travel=0.020, steps=30)
    t1 = time.perf_counter()
    h = hold_force(closed)
    t2 = time.perf_counter()
    return closed, h, t1 - t0, t2 - t1


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    meshes = (4, 8) if args.quick else (4, 8, 16)
    rows = []
    for eps in meshes:
        try:
            rows.append((eps, *case(eps)))
        except fr.FinRayError as e:
            rows.append((eps, None, e, 0.0, 0.0))
    ok = [r for r in rows if r[1] is not None]
    fine = ok[-1] if ok else None
    print("| el/seg | closing time [ms] | states | Newton it | squeeze at 20 mm [N] | diff. from finest | "
          "hold time [ms] | hold force [N] | diff. from finest |")
    print("|---|---|---|---|---|---|---|---|---|")
    for eps, closed, h, tc, th in rows:
        if closed is None:
            print(f"| {eps} | — | — | — | {type(h).__name__}: {str(h)[:60]} | | | | |")
            continue
        ds = abs(closed.squeeze[-1] - fine[1].squeeze[-1]) / fine[1].squeeze[-1]
        dh = abs(h.force - fine[2].force) / fine[2].force
        print(f"| {eps} | {1e3 * tc:.0f} | {len(closed)} | {closed.solution.n_iterations} | {closed.squeeze[-1]:.4f} | "
              f"{ds:.1e} | {1e3 * th:.0f} | {h.force:.4f} ± {h.error:.1e} | {dh:.1e} |")
    if len(ok) >= 3:
        # the rule `finray grasp` applies (docs/grasp.md): the finest three meshes
        est = three_mesh_error([r[2].force for r in ok[-3:]])
        state = "contracting" if est.contracting else "not contracting at second order: refused, marked !"
        print(f"\nhold force, three-mesh estimate ({'/'.join(str(r[0]) for r in ok[-3:])} el/seg): "
              f"{est.value:.4f} ± {est.error:.1e} N (ratio {est.ratio:.2f}, {state})")


if __name__ == "__main__":
    main()
