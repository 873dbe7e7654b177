"""Calibration benchmark: the moduli of the three member groups of the default finger from a
push test (a 10 mm cylinder at the height of C2 pushed 4 / 8 / 12 mm; the push force at σ = 2 mN
and 7 back-side markers at σ = 0.1 mm), over many noise draws: the coverage of the stated 95 %
intervals, the spread of the estimates, and the time per calibration.

    python benchmarks/calibration.py              # 40 draws (a few minutes)
    python benchmarks/calibration.py --draws 10
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import finray_rs as fr
from finray_rs.calibration import Frame, PushTest, calibrate, simulate
from finray_rs.contact import Circle
from finray_rs.sensing import back_side_nodes

MESH = {"elems_per_segment": 4}
TRUTH = {"contact": 2.4e7, "back": 1.8e7, "ribs": 2.2e7}
GROUPS = ["E_contact", "E_back", "E_ribs"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--draws", type=int, default=40)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    test = PushTest(Circle(0.010, x=-0.0105, y=0.0288, motion=(1.0, 0.0)),
                    marker_nodes=back_side_nodes(fr.FinRay(**MESH))[::3], sigma_force=2e-3, sigma_marker=1e-4)
    frames = simulate(fr.FinRay(E=TRUTH, **MESH), test, [0.004, 0.008, 0.012])
    rng = np.random.default_rng(args.seed)
    inside = {g: 0 for g in GROUPS}
    err = {g: [] for g in GROUPS}
    std = {g: [] for g in GROUPS}
    times, solves = [], []
    for _ in range(args.draws):
        noisy = [Frame(f.travel, f.force + rng.normal(0, test.sigma_force),
                       f.markers + rng.normal(0, test.sigma_marker, f.markers.shape)) for f in frames]
        t0 = time.perf_counter()
        fit = calibrate(noisy, test, GROUPS, guess=dict.fromkeys(GROUPS, 2e7), finger=MESH)
        times.append(time.perf_counter() - t0)
        solves.append(fit.n_solves)
        for g in GROUPS:
            true = TRUTH[g[2:]]
            lo, hi = fit.intervals[g]
            inside[g] += lo <= true <= hi
            err[g].append(fit.values[g] / true - 1)
            std[g].append(fit.std_log[g])
    n = args.draws
    print(f"{n} noise draws; {np.median(times):.2f} s and {np.median(solves):.0f} forward solves per calibration "
          f"(median), 4 elements per segment, this machine\n")
    print("| unknown | truth [MPa] | coverage of the 95 % interval | rms relative error | mean stated σ (log) |")
    print("|---|---|---|---|---|")
    for g in GROUPS:
        cov = inside[g] / n
        # binomial standard error of the coverage
        se = np.sqrt(0.95 * 0.05 / n)
        print(f"| {g} | {TRUTH[g[2:]] / 1e6:g} | {cov:.3f} (± {se:.3f}) | {np.sqrt(np.mean(np.square(err[g]))):.4f} | "
              f"{np.mean(std[g]):.4f} |")


if __name__ == "__main__":
    main()
