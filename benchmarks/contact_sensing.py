"""Benchmark: force sensing through contact on the default Fin-Ray finger (not a test).

Scene (docs/scenes.md §4, press-cylinder-R-y): the default finger (4 elements per segment), a
frictionless cylinder of radius 10 mm at the height of C2 pushed along +x; 6 back-side
markers (their (u, w) displacements) observed with Gaussian noise sigma on every component.
The truth is the plain contact solve (``finray_rs.contact.solve_contact``, 0.1 mm steps),
not the estimator's own forward model, so the sigma = 0 row shows the difference between the
two (the skin-point placement, see docs/contact_sensing.md). A stream of 200 frames with the
travel going 5 -> 25 mm (0.1 mm per frame) is estimated in one call, each frame warm-started
from the previous estimate. Reported per noise level: the relative error of the total contact
force abs(F) (median and 95th percentile over the frames), the travel error, the median
reported standard error of abs(F), the coverage of the reported 95 % force intervals, frames
that raised, and the time per warm frame (median, measured in Rust; the first, cold frame
includes the cold path) beside a per-frame Python loop of ``estimate``.

Run: ``python benchmarks/contact_sensing.py [--frames N] [--seed S]`` (release build).
"""

from __future__ import annotations

import argparse
import time
from statistics import NormalDist

import numpy as np

import finray_rs as fr
from finray_rs.contact import Circle, solve_contact
from finray_rs.contact_sensing import ContactForceEstimator
from finray_rs.sensing import back_side_nodes


def markers(finger, count=6):
    b = back_side_nodes(finger)
    return b[np.linspace(1, len(b) - 1, count).round().astype(int)]


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=200)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--radius", type=float, default=0.010)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    finger = fr.FinRay()
    R = args.radius
    y = finger.nodes[finger.node(2), 1]
    cyl = Circle(R, x=-0.0005 - R, y=y, motion=(1.0, 0.0))
    mk = markers(finger)
    # the truth per frame: one contact solve from 0 to its travel in steps of at most 1 mm
    t0 = time.perf_counter()
    travel, clean, F_true, lost = [], [], [], 0
    for t in np.linspace(0.005, 0.025, args.frames):
        try:
            sol = solve_contact(finger, [cyl], travel=float(t), steps=int(np.ceil(t / 0.001 - 1e-9)),
                                tol=1e-10, tol_disp=1e-10)
        except fr.FinRayError:
            lost += 1
            continue
        travel.append(t)
        clean.append(sol.displacements[-1][mk, :2])
        F_true.append(np.linalg.norm(sol.force()[-1]))
    travel, clean, F_true = map(np.array, (travel, clean, F_true))
    t_truth = time.perf_counter() - t0
    print(f"truth: {len(travel)} contact solves (solve_contact, steps <= 1 mm; {lost} failed and are left out), "
          f"{t_truth:.1f} s; abs(F) {F_true[0]:.4f} N at 5 mm to {F_true[-1]:.4f} N at 25 mm; "
          f"markers {mk.tolist()}\n")
    print("| sigma [mm] | median abs(F) error | 95th pct | median travel error [mm] | median reported std abs(F) "
          "| 95 % coverage (force) | frames raised | warm frame [ms] (Rust, median) | first frame [ms] "
          "| warm frame [ms] (Python loop) | not polished |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    z = NormalDist().inv_cdf(0.975)
    work = []
    for sigma in (0.0, 1e-5, 1e-4):
        frames = clean + sigma * rng.standard_normal(clean.shape)
        est = ContactForceEstimator(finger, cyl, mk, max_travel=0.026, cold_steps=26,
                                    sigma=sigma if sigma > 0 else None, poor_fit="ignore")
        raised = 0
        try:
            seq = est.stream(frames)
            n_ok = len(seq)
        except fr.FinRayError as e:  # report, then go on frame by frame for the rest
            seq = getattr(e, "partial", None)
            n_ok = 0 if seq is None else len(seq)
            raised = 1
            print(f"<!-- stream stopped at frame {n_ok}: {type(e).__name__}: {e} -->")
        if seq is None or n_ok == 0:
            print(f"| {1e3 * sigma:g} | - | - | - | - | - | all | - | - | - | - |")
            continue
        err = np.abs(seq.force_magnitude / F_true[:n_ok] - 1)
        terr = np.abs(seq.travel - travel[:n_ok])
        if seq.force_std is not None and sigma > 0:
            se = np.median(seq.force_std)
            cover = np.mean(np.abs(seq.force_magnitude - F_true[:n_ok]) <= z * seq.force_std)
            se_s, cov_s = f"{se:.2e} N", f"{100 * cover:.0f} %"
        else:
            se_s, cov_s = "-", "-"
        warm = np.median(seq.times[1:]) if n_ok > 1 else float("nan")
        # the same frames one call each from Python (warm, after a reset and one cold frame)
        est.reset()
        est.estimate(frames[0])
        t_py = []
        for f in frames[1:min(n_ok, 51)]:
            s = time.perf_counter()
            try:
                est.estimate(f)
            except fr.FinRayError:
                est.reset()
                continue
            t_py.append(time.perf_counter() - s)
        w = seq.polished[1:]
        work.append((sigma, seq, w))
        print(f"| {1e3 * sigma:g} | {100 * np.median(err):.3g} % | {100 * np.percentile(err, 95):.3g} % "
              f"| {1e3 * np.median(terr):.2g} | {se_s} | {cov_s} | {raised} (of {len(travel)}; {n_ok} done) "
              f"| {1e3 * warm:.3f} | {1e3 * seq.times[0]:.0f} | {1e3 * np.median(t_py):.3f} "
              f"| {int(np.sum(~seq.polished))} |")

    print("\nWork per warm frame (medians) by the state of the skin points at the estimate:\n")
    print("| sigma [mm] | skin points | frames | time [ms] (Rust) | Gauss-Newton it. | forward solves | contact Newton it. |")
    print("|---|---|---|---|---|---|---|")
    for sigma, seq, w in work:
        for name, sel in (("placed (polished)", w), ("frozen (not polished)", ~w)):
            if not sel.any():
                continue
            med = lambda a: np.median(np.asarray(a)[1:][sel])  # noqa: E731
            print(f"| {1e3 * sigma:g} | {name} | {int(sel.sum())} | {1e3 * med(seq.times):.3f} | "
                  f"{med(seq.iterations):g} | {med(seq.forward_solves):g} | {med(seq.newton_iterations):g} |")


if __name__ == "__main__":
    main()
