"""Benchmark: sensor-free force sensing on the default Fin-Ray finger (not a test).

Scene (docs/scenes.md §1 defaults): a hidden dead force F at contact junction C2, observed
through markers on the back side (their (u, w) displacements), each component with Gaussian
noise sigma. Reported:

1. force error vs noise level and number of markers, force location known (C2): median and
   95th percentile of |F_est - F| / |F| over the trials, the median reported standard error
   of |F|-direction, and the coverage of the reported 95 % intervals;
2. the same with the location unknown (candidates: the contact junctions C1..C4 and the tip):
   the fraction of trials that pick the right node;
3. time per estimate: cold (from the undeformed state) and warm-started (a stream of frames
   of a slowly varying force, each started from the previous estimate), median over repeats
   in one process, release build; measured in Rust per frame and around the Python call.

Run: ``python benchmarks/sensing.py [--trials N] [--seed S]`` (after ``maturin develop --release``).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import finray_rs as fr
from finray_rs.sensing import ForceEstimator, back_side_nodes


def markers(finger, count):
    """`count` back-side nodes evenly spaced from just above B0 to the tip (all if None)."""
    b = back_side_nodes(finger)[1:]
    if count is None or count >= len(b):
        return b
    return b[np.linspace(0, len(b) - 1, count).round().astype(int)]


class Frames:
    """Per-frame estimates of a stream (warm-started from frame to frame by the estimator);
    a frame whose estimate raises is counted, not fatal (the next frame then starts cold)."""

    def __init__(self, est, frames):
        self.params, self.forces, self.se, self.cov, self.nodes, self.rcond = [], [], [], [], [], []
        self.failed = {}
        for f in frames:
            try:
                e = est.estimate(f)
            except fr.FinrayError as err:
                name = type(err).__name__
                self.failed[name] = self.failed.get(name, 0) + 1
                continue
            self.params.append(e.params[0])
            self.forces.append(e.force[0, :2])
            self.se.append(None if e.std_errors is None else e.std_errors[0])
            self.cov.append(e.covariance)
            self.nodes.append(e.node)
            self.rcond.append(e.rcond)
        self.params, self.forces, self.nodes = map(np.array, (self.params, self.forces, self.nodes))

    def failures(self):
        return ", ".join(f"{v} {k}" for k, v in self.failed.items()) or "0"


def forward(finger, node, f):
    loads = np.zeros((len(finger.nodes), 3))
    loads[node, :2] = f
    return finger.model.solve(loads, tol=1e-12, tol_disp=1e-12).displacements


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--trials", type=int, default=200)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--fx", type=float, default=0.6, help="hidden force, x [N]")
    ap.add_argument("--fy", type=float, default=0.0, help="hidden force, y [N]")
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    finger = fr.FinRay()
    node = finger.node(2)
    F = np.array([args.fx, args.fy])
    state = forward(finger, node, F)
    print(f"# default Fin-Ray ({len(finger.nodes)} nodes, {finger.model.n_free_dofs} free dofs), "
          f"hidden F = ({F[0]}, {F[1]}) N at C2 (node {node}); |u(C2)| = "
          f"{1e3 * np.hypot(*state[node, :2]):.2f} mm; {args.trials} trials per row, seed {args.seed}")

    print("\n## 1. Force error vs marker noise and number of markers (location known)\n")
    print("unknowns: (fx, fy) = the full force vector, or |F| along the known direction (1, 0)")
    print("(a push normal to the contact side); err = |F_est - F| / |F|\n")
    print("| unknowns | markers | sigma [mm] | median err | 95th pct err | median se(|F|) / |F| | 95 % coverage | rcond | failed frames |")
    print("|---|---|---|---|---|---|---|---|---|")
    for direction, count in [(None, 3), (None, 6), (None, None), ((1, 0), 3), ((1, 0), 6), ((1, 0), None)]:
        label = "(fx, fy)" if direction is None else "|F| along (1, 0)"
        obs = markers(finger, count)
        y = state[obs, :2]
        for sigma_mm in (0.0, 0.01, 0.1, 0.5):
            sigma = sigma_mm * 1e-3
            trials = 1 if sigma == 0 else args.trials
            frames = y + sigma * rng.standard_normal((trials,) + y.shape)
            est = ForceEstimator(finger, obs, load_nodes=[node], direction=direction,
                                 sigma=sigma if sigma > 0 else None)
            run = Frames(est, frames)
            if len(run.forces) == 0:
                print(f"| {label} | {len(obs)} | {sigma_mm} | - | - | - | - | - | {run.failures()} |")
                continue
            err = np.linalg.norm(run.forces - F, axis=1) / np.linalg.norm(F)
            if sigma > 0:
                se = np.array(run.se)
                if direction is None:
                    d = F / np.linalg.norm(F)
                    se_f = np.sqrt(np.einsum("i,kij,j->k", d, np.array(run.cov), d)) / np.linalg.norm(F)
                    truth = F
                else:
                    se_f = se[:, 0] / np.linalg.norm(F)
                    truth = np.array([np.linalg.norm(F)])
                z = np.abs(run.params - truth) / se
                cov = (z <= 1.959964).mean(axis=0)
                se_txt, cov_txt = f"{np.median(se_f):.2%}", ", ".join(f"{c:.1%}" for c in cov)
            else:
                se_txt, cov_txt = "-", "-"
            print(f"| {label} | {len(obs)} | {sigma_mm} | {np.median(err):.2e} | {np.percentile(err, 95):.2e} | "
                  f"{se_txt} | {cov_txt} | {np.median(run.rcond):.1e} | {run.failures()} |")

    print("\n## 2. Unknown location (candidates C1..C4 and the tip): right node picked\n")
    print("| unknowns | markers | sigma [mm] | right node | median err (right node) | time / frame | failed frames |")
    print("|---|---|---|---|---|---|---|")
    cands = finger.contact_junctions[1:]
    ltrials = max(1, args.trials // 4)
    for direction, count in [(None, 6), (None, None), ((1, 0), 6), ((1, 0), None)]:
        label = "(fx, fy)" if direction is None else "|F| along (1, 0)"
        obs = markers(finger, count)
        y = state[obs, :2]
        for sigma_mm in (0.0, 0.1, 0.5):
            sigma = sigma_mm * 1e-3
            trials = 1 if sigma == 0 else ltrials
            frames = y + sigma * rng.standard_normal((trials,) + y.shape)
            est = ForceEstimator(finger, obs, candidate_nodes=cands, direction=direction,
                                 sigma=sigma if sigma > 0 else None)
            t0 = time.perf_counter()
            run = Frames(est, frames)
            dt = (time.perf_counter() - t0) / trials
            right = run.nodes == node if len(run.nodes) else np.zeros(0, bool)
            err = np.linalg.norm(run.forces[right] - F, axis=1) / np.linalg.norm(F) if right.any() else []
            med = f"{np.median(err):.2e}" if right.any() else "-"
            print(f"| {label} | {len(obs)} | {sigma_mm} | {right.sum() / trials:.0%} ({right.sum()}/{trials}) | {med} | "
                  f"{1e3 * dt:.2f} ms (mean) | {run.failures()} |")

    print("\n## 3. Time per estimate (location known, 6 markers, sigma = 0.1 mm)\n")
    print("| unknowns | mode | median time | rate | Gauss-Newton its (median) | Newton its (median) | median err |")
    print("|---|---|---|---|---|---|---|")
    for direction in (None, (1, 0)):
        timing(finger, node, F, state, direction, rng)


def timing(finger, node, F, state, direction, rng):
    label = "(fx, fy)" if direction is None else "|F| along (1, 0)"
    obs = markers(finger, 6)
    est = ForceEstimator(finger, obs, load_nodes=[node], direction=direction, sigma=1e-4)
    y = state[obs, :2]
    cold = []
    for _ in range(30):
        est.reset()
        t0 = time.perf_counter()
        est.estimate(y + 1e-4 * rng.standard_normal(y.shape))
        cold.append(time.perf_counter() - t0)
    # A stream: the force ramps 0.3 -> 0.6 N over 200 frames (0.5 % per frame), new noise
    # each frame; warm-started from the previous frame.
    ramp = np.linspace(0.5, 1.0, 200)
    clean = np.array([forward(finger, node, s * F)[obs, :2] for s in ramp])
    frames = clean + 1e-4 * rng.standard_normal(clean.shape)
    est.reset()
    est.estimate(frames[0])
    seq = est.estimate_sequence(frames[1:])
    err = np.linalg.norm(seq.forces[:, 0, :2] - ramp[1:, None] * F, axis=1) / np.linalg.norm(ramp[1:, None] * F, axis=1)
    py_t = []
    est.reset()
    est.estimate(frames[0])
    for f in frames[1:]:
        t0 = time.perf_counter()
        est.estimate(f)
        py_t.append(time.perf_counter() - t0)
    print(f"| {label} | cold (reset, Python call) | {1e3 * np.median(cold):.3f} ms | {1 / np.median(cold):.0f} Hz | - | - | - |")
    print(f"| {label} | warm, estimate_sequence (Rust timer) | {1e3 * np.median(seq.times):.3f} ms | "
          f"{1 / np.median(seq.times):.0f} Hz | {np.median(seq.iterations):.0f} | "
          f"{np.median(seq.newton_iterations):.0f} | {np.median(err):.2%} |")
    print(f"| {label} | warm, one estimate() call per frame | {1e3 * np.median(py_t):.3f} ms | {1 / np.median(py_t):.0f} Hz | - | - | - |")


if __name__ == "__main__":
    main()
