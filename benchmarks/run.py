"""Speed against error: finray_rs and its peers on the scenes of docs/scenes.md, same run.

Usage (from the repository root, after ``make build`` or ``maturin develop --release``)::

    python -m benchmarks                 # full run, results in results/benchmarks/
    python -m benchmarks --quick         # a small subset (a minute)
    python -m benchmarks --help

Writes to ``--out`` (default ``results/benchmarks``): ``bench.md`` (Markdown tables: targets,
speed against error per scene, scaling, batch throughput), ``bench.csv`` (one row per scene x
mesh x tolerance x increments x method), ``scaling.csv``, ``bench.png`` (log-log time against
error per method, and time per Newton iteration against elements) and ``bench.log``.

Every method solves the same arrays (mesh, supports, releases, loads) with the same relative
tolerance and number of load increments, timed in this process, interleaved repeat by repeat
(median of the repeats; models and OpenSees domains built once, outside the timing). Ratios
are ours / peer from the same process. Peers that are not installed are skipped, and said so.
"""

from __future__ import annotations

import argparse
import csv
import datetime as _dt
import logging
import math
import os
import platform
import sys
import time
import traceback

import numpy as np

import finray_rs as fr
from finray_rs import _core

from . import scenes
from .peers import numpy_alg3
from .peers import opensees as ops_peer

log = logging.getLogger("benchmarks")

METHODS = ("finray_rs", "opensees", "scipy-sparse", "numpy-dense")
LABELS = {
    "finray_rs": "finray_rs",
    "opensees": "OpenSees (OpenSeesPy)",
    "scipy-sparse": "NumPy + scipy.sparse (Alg. 3)",
    "numpy-dense": "NumPy dense loop (Alg. 3)",
}


# --------------------------------------------------------------------------------------
# methods: each returns a zero-argument callable doing one full solve from a built model,
# returning dict(states (n, 3), iterations, factorizations)
# --------------------------------------------------------------------------------------
def _ours(case, increments, tol):
    model = case.model()

    def run():
        s = model.solve(case.loads, increments=increments, tol=tol, tol_disp=tol)
        return {"states": s.displacements, "iterations": s.n_iterations,
                "factorizations": s.n_factorizations, "solution": s}

    run.model = model
    return run


OPENSEES_AUTO = ("BandSPD", "ProfileSPD", "SparseSYM")


def _opensees(case, increments, tol, system):
    def build(sys_name):
        return ops_peer.OpenSeesModel(case.nodes, case.elements, case.E, case.A, case.I,
                                      case.fixed, case.releases, case.loads,
                                      increments=increments, tol=tol, system=sys_name)

    if system == "auto":
        # Give OpenSees its fastest linear solver for this model: one trial run each.
        best = None
        for cand in OPENSEES_AUTO:
            om = build(cand)
            t = time.perf_counter()
            try:
                om.run()
            except ops_peer.PeerFailed:
                continue
            dt = time.perf_counter() - t
            if best is None or dt < best[1]:
                best = (cand, dt)
        system = best[0] if best else OPENSEES_AUTO[0]
    om = build(system)

    def run():
        return om.run()

    run.note = f"system {system}"
    return run


def _numpy(case, increments, tol, dense):
    frame = numpy_alg3.Frame(case.nodes, case.elements, case.E, case.A, case.I, case.fixed,
                             case.releases, case.loads)
    fn = numpy_alg3.solve_dense if dense else numpy_alg3.solve_sparse
    return lambda: fn(frame, increments=increments, tol=tol)


def make_method(name, case, increments, tol, opts):
    if name == "finray_rs":
        return _ours(case, increments, tol)
    if name == "opensees":
        return _opensees(case, increments, tol, opts.opensees_system)
    if name == "scipy-sparse":
        return _numpy(case, increments, tol, dense=False)
    if name == "numpy-dense":
        return _numpy(case, increments, tol, dense=True)
    raise ValueError(name)


def available_methods(requested):
    out, notes = [], []
    for m in requested:
        if m == "opensees" and not ops_peer.available():
            notes.append(f"OpenSees skipped: openseespy not importable ({ops_peer.why_unavailable()}); "
                         "install with `apt-get install libblas3 liblapack3 && pip install openseespy`")
            continue
        if m in ("scipy-sparse",):
            try:
                import scipy.sparse  # noqa: F401
            except ImportError:
                notes.append("scipy-sparse skipped: scipy is not installed")
                continue
        out.append(m)
    return out, notes


# --------------------------------------------------------------------------------------
# timing
# --------------------------------------------------------------------------------------
def measure(runners: dict, repeats: int, budget: float):
    """Interleaved timing: repeat by repeat, each runner once. A runner whose first run takes
    longer than budget/repeats gets fewer repeats (at least 1). Returns per runner
    dict(time (median s), repeats, result | error)."""
    out = {}
    live = {}
    for name, fn in runners.items():
        try:
            t = time.perf_counter()
            res = fn()
            first = time.perf_counter() - t
            n = int(max(1, min(repeats, budget / max(first, 1e-9))))
            out[name] = {"result": res, "times": [], "target": n, "first": first}
            live[name] = fn
        except Exception as exc:  # a peer's failure is a result, not a crash
            out[name] = {"error": f"{type(exc).__name__}: {str(exc).splitlines()[0][:160]}"}
    for r in range(repeats):
        for name, fn in live.items():
            o = out[name]
            if len(o["times"]) >= o["target"]:
                continue
            if o["target"] == 1 and o["first"] * 1.0 > budget:
                o["times"].append(o["first"])  # too slow to repeat: the first run counts
                continue
            t = time.perf_counter()
            fn()
            o["times"].append(time.perf_counter() - t)
    for o in out.values():
        if "times" in o:
            o["time"] = float(np.median(o["times"]))
            o["time_min"] = float(np.min(o["times"]))
            o["repeats"] = len(o["times"])
    return out


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return (f"{cpu}, {os.cpu_count()} logical cores, {platform.system()} {platform.release()}, "
            f"Python {platform.python_version()}, load average {load:.1f} at start")


def versions() -> str:
    parts = [f"finray_rs {fr.__version__}", f"numpy {np.__version__}"]
    try:
        import scipy

        parts.append(f"scipy {scipy.__version__}")
    except ImportError:
        pass
    if ops_peer.available():
        try:
            from importlib.metadata import version

            parts.append(f"openseespy {version('openseespy')}")
        except Exception:
            parts.append("openseespy")
    return ", ".join(parts)


# --------------------------------------------------------------------------------------
# the benchmark
# --------------------------------------------------------------------------------------
def run_grid(opts, methods, rows_out):
    refs = {}
    cache = os.path.join(opts.out, "reference.json")
    for scene in opts.scenes:
        if scene.startswith("finray"):
            ref, info = scenes.converged_reference(scene, cache=cache)
            refs[scene] = (ref, info)
            log.info("reference %s: converged mesh %s", scene, info)
        for mesh in opts.meshes:
            for tol in opts.tols:
                for inc in opts.increments:
                    case = scenes.build(scene, mesh)
                    if scene in refs:
                        case.reference = refs[scene][0]
                    runners = {}
                    for m in methods:
                        if m == "numpy-dense" and case.n_elements > opts.dense_max:
                            continue
                        try:
                            runners[m] = make_method(m, case, inc, tol, opts)
                        except Exception as exc:
                            log.warning("%s could not be set up for %s: %s", m, scene, exc)
                    res = measure(runners, opts.repeats, opts.budget)
                    ours = res.get("finray_rs", {})
                    prof = {}
                    if "time" in ours:
                        sol = ours["result"]["solution"]
                        prof = _core.profile_iteration(runners["finray_rs"].model._core,
                                                       sol.displacements, case.loads, 30)
                    for m, o in res.items():
                        row = {"scene": scene, "mesh": mesh, "elements": case.n_elements,
                               "dofs": 3 * len(case.nodes), "tol": tol, "increments": inc,
                               "method": m}
                        if m in runners and hasattr(runners[m], "note"):
                            row["note"] = runners[m].note
                        if "time" in o:
                            r = o["result"]
                            row.update(status="ok", time_s=o["time"], time_min_s=o["time_min"],
                                       repeats=o["repeats"],
                                       iterations=r["iterations"],
                                       factorizations=r["factorizations"],
                                       error=case.error(r["states"]))
                            row["time_per_iter_s"] = o["time"] / max(r["factorizations"], 1)
                            if "time" in ours:
                                row["ratio_ours_over_this"] = ours["time"] / o["time"]
                                row["ratio_min_ours_over_this"] = ours["time_min"] / o["time_min"]
                            if m == "finray_rs" and prof:
                                row["sweep_s"] = prof["sweep"]
                                row["refactor_s"] = prof["refactor"]
                                row["per_iter_over_floor"] = row["time_per_iter_s"] / (
                                    prof["sweep"] + prof["refactor"])
                                row["min_per_iter_over_floor"] = (
                                    o["time_min"] / max(r["factorizations"], 1)
                                    / (prof["sweep_min"] + prof["refactor_min"]))
                        else:
                            row.update(status="failed: " + o["error"])
                        rows_out.append(row)
                        log.info("%-14s el/seg %-3d tol %.0e inc %-2d %-13s %s", scene, mesh, tol,
                                 inc, m, _fmt_row_log(row))
    return refs


def _fmt_row_log(row):
    if row["status"] != "ok":
        return row["status"]
    s = (f"{row['time_s'] * 1e3:9.3f} ms  it {row['iterations']:3d}  fact {row['factorizations']:3d}"
         f"  err {row['error']:.2e}")
    if "ratio_ours_over_this" in row and row["method"] != "finray_rs":
        s += f"  ours/this {row['ratio_ours_over_this']:.4f}"
    if "per_iter_over_floor" in row:
        s += f"  per-iter/(sweep+refactor) {row['per_iter_over_floor']:.2f}"
    return s


def run_scaling(opts, methods, rows_out):
    for copies in opts.scaling:
        case = scenes.finray_bank(copies)
        case.reference = None
        runners = {}
        for m in methods:
            if m == "numpy-dense" and case.n_elements > opts.dense_max:
                continue
            if m in ("scipy-sparse", "opensees") and case.n_elements > opts.scaling_peer_max:
                continue
            runners[m] = make_method(m, case, opts.scaling_increments, opts.scaling_tol, opts)
        res = measure(runners, max(3, opts.repeats // 2), opts.budget * 2)
        ours = res.get("finray_rs", {})
        prof = {}
        if "time" in ours:
            sol = ours["result"]["solution"]
            prof = _core.profile_iteration(runners["finray_rs"].model._core, sol.displacements,
                                           case.loads, 10)
            nnz = runners["finray_rs"].model._core.nnz
        for m, o in res.items():
            row = {"copies": copies, "elements": case.n_elements, "dofs": 3 * len(case.nodes),
                   "method": m, "note": getattr(runners.get(m), "note", "")}
            if "time" in o:
                r = o["result"]
                row.update(status="ok", time_s=o["time"], time_min_s=o["time_min"],
                           iterations=r["iterations"],
                           factorizations=r["factorizations"],
                           time_per_iter_s=o["time"] / max(r["factorizations"], 1))
                if "time" in ours:
                    row["ratio_ours_over_this"] = ours["time"] / o["time"]
                    d_ours = ours["result"]["states"][case.report, :2]
                    row["max_diff_vs_ours"] = float(np.max(np.abs(r["states"][case.report, :2] - d_ours)))
                if m == "finray_rs":
                    row.update(sweep_s=prof["sweep"], refactor_s=prof["refactor"],
                               trisolve_s=prof["trisolve"], nnz_K=nnz[0], nnz_L=nnz[1],
                               per_iter_over_floor=row["time_per_iter_s"] / (prof["sweep"] + prof["refactor"]))
            else:
                row.update(status="failed: " + o["error"])
            rows_out.append(row)
            log.info("bank x%-5d %7d el  %-13s %s", copies, case.n_elements, m,
                     row["status"] if row["status"] != "ok" else
                     f"{row['time_s'] * 1e3:10.2f} ms  fact {row['factorizations']}  "
                     f"per iter {row['time_per_iter_s'] * 1e6:10.1f} us")


def run_batch(opts):
    """Finger solves per second: serial loop against solve_many with 1 and all threads."""
    finger = fr.FinRay()
    cases = [(i, f) for i in (1, 2, 3, 4) for f in np.linspace(0.05, 0.8, opts.batch_size // 4)]
    out = []
    t = time.perf_counter()
    serial = [finger.solve(i, f) for i, f in cases]
    t_serial = time.perf_counter() - t
    out.append(("serial loop of FinRay.solve", 1, t_serial))
    for threads in sorted({1, os.cpu_count() or 1}):
        t = time.perf_counter()
        batch = finger.solve_many(cases, threads=threads)
        out.append((f"FinRay.solve_many, threads={threads}", threads, time.perf_counter() - t))
        same = all(np.array_equal(a.states, b.states) for a, b in zip(serial, batch))
        if not same:
            raise AssertionError("batch results differ from serial solves")
    return len(cases), out


# --------------------------------------------------------------------------------------
# reporting
# --------------------------------------------------------------------------------------
CSV_FIELDS = ["scene", "mesh", "elements", "dofs", "tol", "increments", "method", "status",
              "time_s", "repeats", "iterations", "factorizations", "time_per_iter_s", "error",
              "ratio_ours_over_this", "time_min_s", "ratio_min_ours_over_this", "sweep_s",
              "refactor_s", "per_iter_over_floor", "min_per_iter_over_floor", "note"]
SCALING_FIELDS = ["copies", "elements", "dofs", "method", "status", "time_s", "time_min_s", "iterations",
                  "factorizations", "time_per_iter_s", "ratio_ours_over_this", "max_diff_vs_ours",
                  "sweep_s", "refactor_s", "trisolve_s", "nnz_K", "nnz_L", "per_iter_over_floor", "note"]


def write_csv(path, rows, fields):
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=fields, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow(r)


def _e(x):
    return "—" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.1e}"


def _cell(rows, scene, mesh, tol, inc, method):
    for r in rows:
        if (r["scene"], r["mesh"], r["tol"], r["increments"], r["method"]) == (scene, mesh, tol, inc, method):
            return r
    return None


def _slope(x, y):
    x, y = np.log(np.asarray(x, float)), np.log(np.asarray(y, float))
    return float(np.polyfit(x, y, 1)[0]) if len(x) >= 2 else float("nan")


def write_markdown(path, opts, methods, notes, rows, scaling_rows, refs, batch, started, command):
    peers = [m for m in methods if m != "finray_rs"]
    L = []
    L.append("# finray_rs benchmark: speed against error\n")
    L.append(f"- date: {started:%Y-%m-%d %H:%M} UTC")
    L.append(f"- machine: {machine()}")
    L.append(f"- versions: {versions()}")
    L.append(f"- command: `{command}`")
    L.append(f"- timing: median of up to {opts.repeats} interleaved repeats per cell (fewer for "
             f"runs longer than {opts.budget:g} s / repeats), model built once, release build; "
             "ratios are finray_rs time / peer time measured in this process (< 1: finray_rs faster)")
    L.append("- error: max over the reported nodes of |d − d_ref| / max |d_ref|, d = (u, w); "
             "references: exact elastica (cantilever-tip), exact arc at every node (end-moment), "
             "converged mesh (Fin-Ray scenes, docs/scenes.md §3)")
    for s, (ref, info) in refs.items():
        L.append(f"  - {s}: reference mesh {info.get('mesh')} elements per segment, change from "
                 f"half that mesh {info.get('change_from_half_mesh', float('nan')):.1e}")
    L.append(f"- OpenSees linear system: `{opts.opensees_system}` with RCM numbering"
             + (f" (the fastest of {', '.join(OPENSEES_AUTO)} per case, chosen by a trial run; "
                "see the CSV's note column)" if opts.opensees_system == "auto" else ""))
    L.append(f"- threads: every method single-threaded (OPENBLAS_NUM_THREADS="
             f"{os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}; finray_rs solves sequentially)")
    for n in notes:
        L.append(f"- **{n}**")
    L.append("")

    # targets
    L.append("## Targets (default Fin-Ray, 0.8 N at node 2, tol 1e-8)\n")
    L.append("Medians; in brackets the same from the minima of the repeats (the least disturbed "
             "runs on a shared machine).\n")
    L.append("| el/seg | increments | finray_rs [ms] | it / fact | per iteration [µs] | sweep + refactor alone [µs] | per-iter / (sweep+refactor) | "
             + " | ".join(f"ours / {p}" for p in peers) + " |")
    L.append("|" + "---|" * (7 + len(peers)))
    for r in rows:
        if r["scene"] == "finray-default" and r["tol"] == 1e-8 and r["method"] == "finray_rs" and r["status"] == "ok":
            cells = []
            for p in peers:
                c = _cell(rows, r["scene"], r["mesh"], r["tol"], r["increments"], p)
                cells.append(f"1/{1 / c['ratio_ours_over_this']:.1f} [1/{1 / c['ratio_min_ours_over_this']:.1f}]"
                             if c and c["status"] == "ok" else ("failed" if c else "—"))
            L.append(f"| {r['mesh']} | {r['increments']} | {r['time_s'] * 1e3:.3f} [{r['time_min_s'] * 1e3:.3f}] | "
                     f"{r['iterations']} / {r['factorizations']} | "
                     f"{r['time_per_iter_s'] * 1e6:.1f} | {(r['sweep_s'] + r['refactor_s']) * 1e6:.1f} | "
                     f"{r['per_iter_over_floor']:.2f} [{r['min_per_iter_over_floor']:.2f}] | " + " | ".join(cells) + " |")
    L.append("")

    # full grid
    L.append("## Speed against error, every scene\n")
    L.append("Per row: finray_rs median time, iterations / factorizations and error; per peer: "
             "ratio finray_rs / peer of the median times [of the minimum times] and the peer's error. `failed`: the peer's fixed-step Newton "
             "did not converge (no step cutting in Algorithm 3 or in this OpenSees set-up).\n")
    head = "| scene | el/seg | elements | tol | inc | finray_rs [ms] | it / fact | error |"
    for p in peers:
        head += f" {p}: ratio | {p}: error |"
    L.append(head)
    L.append("|" + "---|" * (8 + 2 * len(peers)))
    for scene in opts.scenes:
        for mesh in opts.meshes:
            for tol in opts.tols:
                for inc in opts.increments:
                    o = _cell(rows, scene, mesh, tol, inc, "finray_rs")
                    if o is None:
                        continue
                    if o["status"] == "ok":
                        line = (f"| {scene} | {mesh} | {o['elements']} | {tol:.0e} | {inc} | {o['time_s'] * 1e3:.3f} | "
                                f"{o['iterations']} / {o['factorizations']} | {_e(o['error'])} |")
                    else:
                        line = f"| {scene} | {mesh} | {o['elements']} | {tol:.0e} | {inc} | failed | | |"
                    for p in peers:
                        c = _cell(rows, scene, mesh, tol, inc, p)
                        if c is None:
                            line += " — | — |"
                        elif c["status"] != "ok":
                            line += " failed | — |"
                        else:
                            ratio = c.get("ratio_ours_over_this")
                            rmin = c.get("ratio_min_ours_over_this")
                            line += (f" {ratio:.3f} [{rmin:.3f}] | {_e(c['error'])} |" if ratio
                                     else f" — | {_e(c['error'])} |")
                    L.append(line)
    L.append("")

    if scaling_rows:
        L.append(f"## Scaling: the finger bank (fingers side by side, tips tied), tol {opts.scaling_tol:g}, "
                 f"{opts.scaling_increments} increments\n")
        L.append("| elements | free+fixed dofs | nnz(L) | method | time [ms] | factorizations | per iteration [µs] | per iteration per element [ns] | sweep [µs] | refactor [µs] | per-iter / (sweep+refactor) | ours / this |")
        L.append("|---|---|---|---|---|---|---|---|---|---|---|---|")
        for r in scaling_rows:
            if r["status"] != "ok":
                L.append(f"| {r['elements']} | {r['dofs']} | | {r['method']} | {r['status']} | | | | | | | |")
                continue
            ours = r["method"] == "finray_rs"
            L.append(f"| {r['elements']} | {r['dofs']} | {r.get('nnz_L', '') if ours else ''} | {r['method']} | {r['time_s'] * 1e3:.2f} | "
                     f"{r['factorizations']} | {r['time_per_iter_s'] * 1e6:.1f} | {r['time_per_iter_s'] / r['elements'] * 1e9:.0f} | "
                     + (f"{r['sweep_s'] * 1e6:.1f} | {r['refactor_s'] * 1e6:.1f} | {r['per_iter_over_floor']:.2f} | "
                        if ours else "| | | ")
                     + ("" if ours else f"{r['ratio_ours_over_this']:.4f}") + " |")
        L.append("")
        for m in methods:
            pts = [(r["elements"], r["time_per_iter_s"]) for r in scaling_rows if r["method"] == m and r["status"] == "ok"]
            if len(pts) >= 2:
                x, y = zip(*pts)
                L.append(f"- {m}: log-log slope of time per iteration against elements, "
                         f"{min(x)}–{max(x)} elements: **{_slope(x, y):.2f}** (1 = linear)")
        ours_pts = [r for r in scaling_rows if r["method"] == "finray_rs" and r["status"] == "ok"]
        if len(ours_pts) >= 2:
            x = [r["elements"] for r in ours_pts]
            L.append(f"- finray_rs pieces alone: sweep slope {_slope(x, [r['sweep_s'] for r in ours_pts]):.2f}, "
                     f"refactorization slope {_slope(x, [r['refactor_s'] for r in ours_pts]):.2f}, "
                     f"nnz(L) slope {_slope(x, [r['nnz_L'] for r in ours_pts]):.2f}")
        L.append("")

    if batch:
        n, entries = batch
        L.append(f"## Batch throughput ({n} load cases on the default finger, 10 increments, tol 1e-8)\n")
        L.append("| call | threads | wall time [ms] | finger solves per second |")
        L.append("|---|---|---|---|")
        for name, threads, t in entries:
            L.append(f"| {name} | {threads} | {t * 1e3:.1f} | {n / t:.0f} |")
        L.append("\nBatch results equal the serial solves bit for bit (checked in this run). "
                 "Parallel speed-up depends on idle cores: see the load average above.\n")
    with open(path, "w") as fh:
        fh.write("\n".join(L) + "\n")


def write_png(path, opts, methods, rows, scaling_rows):
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        log.warning("matplotlib missing: no PNG")
        return
    tol = 1e-8 if 1e-8 in opts.tols else opts.tols[-1]
    inc = 10 if 10 in opts.increments else opts.increments[-1]
    n_pan = len(opts.scenes) + (1 if scaling_rows else 0)
    cols = 3 if n_pan > 4 else 2
    nrows = math.ceil(n_pan / cols)
    fig, axes = plt.subplots(nrows, cols, figsize=(5.2 * cols, 4.2 * nrows), squeeze=False)
    markers = {"finray_rs": "o-", "opensees": "s--", "scipy-sparse": "^-.", "numpy-dense": "v:"}
    for ax, scene in zip(axes.flat, opts.scenes):
        for m in methods:
            pts = [(r["error"], r["time_s"], r["mesh"]) for r in rows
                   if r["scene"] == scene and r["method"] == m and r["tol"] == tol
                   and r["increments"] == inc and r["status"] == "ok" and r["error"] > 0]
            if pts:
                e, t, mesh = zip(*pts)
                ax.loglog(e, t, markers[m], label=LABELS[m])
                if m == "finray_rs":
                    for ei, ti, mi in pts:
                        ax.annotate(str(mi), (ei, ti), textcoords="offset points", xytext=(3, -10), fontsize=7)
        ax.set_title(f"{scene} (tol {tol:g}, {inc} increments)", fontsize=9)
        ax.set_xlabel("error (relative displacement)")
        ax.set_ylabel("wall time per solve [s]")
        ax.grid(True, which="both", alpha=0.3)
    axes.flat[0].legend(fontsize=7)
    if scaling_rows:
        ax = axes.flat[len(opts.scenes)]
        for m in methods:
            pts = [(r["elements"], r["time_per_iter_s"]) for r in scaling_rows if r["method"] == m and r["status"] == "ok"]
            if pts:
                x, y = zip(*pts)
                ax.loglog(x, y, markers[m], label=LABELS[m])
        ours = [(r["elements"], r["time_per_iter_s"]) for r in scaling_rows if r["method"] == "finray_rs" and r["status"] == "ok"]
        if ours:
            x0, y0 = ours[0]
            xs = np.array([x0, max(x for x, _ in ours)])
            ax.loglog(xs, y0 * xs / x0, "k:", lw=0.8, label="linear")
        ax.set_title("scaling: finger bank, time per Newton iteration", fontsize=9)
        ax.set_xlabel("elements")
        ax.set_ylabel("time per iteration [s]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    for ax in list(axes.flat)[n_pan:]:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def parse_args(argv=None):
    p = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__.split("\n\n")[0])
    p.add_argument("--out", default="results/benchmarks", help="results folder")
    p.add_argument("--scenes", nargs="+", default=list(scenes.SCENES), choices=scenes.SCENES)
    p.add_argument("--meshes", nargs="+", type=int, default=[1, 2, 4, 8, 16, 32], help="elements per segment")
    p.add_argument("--tols", nargs="+", type=float, default=[1e-4, 1e-8])
    p.add_argument("--increments", nargs="+", type=int, default=[1, 10])
    p.add_argument("--methods", nargs="+", default=list(METHODS), choices=METHODS)
    p.add_argument("--repeats", type=int, default=7)
    p.add_argument("--budget", type=float, default=1.0, help="seconds of timed runs per method and cell")
    p.add_argument("--dense-max", type=int, default=500, help="largest model (elements) for numpy-dense")
    p.add_argument("--scaling", nargs="*", type=int, default=[2, 18, 180, 540, 1786],
                   help="finger-bank sizes (copies of the 56-element finger); none: skip")
    p.add_argument("--scaling-peer-max", type=int, default=20000, help="largest bank (elements) for peers")
    p.add_argument("--scaling-tol", type=float, default=1e-8)
    p.add_argument("--scaling-increments", type=int, default=1)
    p.add_argument("--batch-size", type=int, default=64, help="load cases in the batch-throughput run; 0: skip")
    p.add_argument("--opensees-system", default="auto",
                   help="OpenSees linear system, or auto: the fastest of BandSPD, ProfileSPD and "
                        "SparseSYM on a trial run of each case (BandGeneral, UmfPack and "
                        "FullGeneral were slower on every scene tried)")
    p.add_argument("--quick", action="store_true",
                   help="small run: Fin-Ray default and cantilever, meshes 1 4 16, tol 1e-8, 10 increments")
    opts = p.parse_args(argv)
    if opts.quick:
        opts.scenes = ["cantilever-tip", "finray-default"]
        opts.meshes = [1, 4, 16]
        opts.tols = [1e-8]
        opts.increments = [10]
        opts.repeats = 3
        opts.scaling = [2, 18, 180]
        opts.batch_size = 16
    return opts


def main(argv=None):
    opts = parse_args(argv)
    os.makedirs(opts.out, exist_ok=True)
    for h in list(log.handlers):
        log.removeHandler(h)
        h.close()
    fmt = logging.Formatter("%(asctime)s %(message)s")
    for h in (logging.StreamHandler(sys.stdout),
              logging.FileHandler(os.path.join(opts.out, "bench.log"), mode="w")):
        h.setFormatter(fmt)
        log.addHandler(h)
    log.setLevel(logging.INFO)
    log.propagate = False
    started = _dt.datetime.now(_dt.timezone.utc)
    command = "python -m benchmarks " + " ".join(sys.argv[1:] if argv is None else argv)
    methods, notes = available_methods(opts.methods)
    for n in notes:
        log.warning(n)
    log.info("machine: %s", machine())
    log.info("versions: %s", versions())
    rows, scaling_rows = [], []
    refs = run_grid(opts, methods, rows)
    if opts.scaling:
        run_scaling(opts, methods, scaling_rows)
    batch = None
    if opts.batch_size > 0:
        try:
            batch = run_batch(opts)
        except Exception:
            log.error("batch run failed:\n%s", traceback.format_exc())
    write_csv(os.path.join(opts.out, "bench.csv"), rows, CSV_FIELDS)
    if scaling_rows:
        write_csv(os.path.join(opts.out, "scaling.csv"), scaling_rows, SCALING_FIELDS)
    write_markdown(os.path.join(opts.out, "bench.md"), opts, methods, notes, rows, scaling_rows,
                   refs, batch, started, command)
    write_png(os.path.join(opts.out, "bench.png"), opts, methods, rows, scaling_rows)
    log.info("wrote %s/{bench.md, bench.csv, bench.png, bench.log}", opts.out)
    for h in list(log.handlers):
        h.flush()
        if isinstance(h, logging.FileHandler):
            log.removeHandler(h)
            h.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
