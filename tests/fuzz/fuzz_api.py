"""Fuzz target of the finray_rs public API (issue 14).

Hypothesis generates calls of every public entry point (Model, FinRay, JointFinRay,
Model.solve, solve_arclength, solve_displacement, max_allowable_force, ForceEstimator,
solve_prescribed, the element-level calls, the scene parser and loader) with arguments that
are mostly sensible and sometimes hostile (NaN, inf, 10**30, strings, None, complex, bools,
ragged lists, non-UTF-8 bytes, deep nesting). A **watchdog** (this process) runs the
generator in a worker subprocess and reads one line per input before and after it runs:

* **hang** — an input still running after ``--timeout`` seconds (10): the worker is killed,
  the input reported, a new worker started (with another seed);
* **crash** — the worker died (a Rust abort, a segfault, an out-of-memory kill);
* **undocumented** — an exception that is not a :class:`finray_rs.FinRayError`;
* **honesty** — a returned Solution (or an exception's ``.solution``) failing the checks of
  tests/honesty.py (equilibrium, negative-eigenvalue count, connected path).

Usage::

    python tests/fuzz/fuzz_api.py --examples 100000            # at length, on demand
    python tests/fuzz/fuzz_api.py --examples 300 --ci          # the CI smoke run

``--ci`` keeps the generators out of the regions of known core bugs (issue 14 items 4 and
15, see tests/test_honesty.py) so the smoke run can demand zero of everything; the full run
explores them and reports what it finds. Prints a JSON summary (counts and up to
``--show`` reproducers per kind) and exits 1 when anything was found.
"""

from __future__ import annotations

import argparse
import base64
import json
import math
import os
import pickle
import selectors
import subprocess
import sys
import tempfile
import time
import traceback

HERE = os.path.dirname(os.path.abspath(__file__))
TESTS = os.path.dirname(HERE)

# ---------------------------------------------------------------------------------------
# worker: the generators and the per-input checks
# ---------------------------------------------------------------------------------------


def _strategies(ci: bool):
    import numpy as np
    from hypothesis import strategies as st

    hostile = st.one_of(
        st.just(math.nan), st.just(math.inf), st.just(-math.inf), st.just(10**30), st.just(-(10**30)),
        st.just(1e300), st.just(-1e-300), st.just(0), st.just(-1), st.just(True), st.just(None),
        st.just("1e-3"), st.just("abc"), st.just(1 + 1j), st.just([1.0, "x"]), st.just([[1.0], [2.0, 3.0]]),
        st.just(10**400), st.just(b"\xff"), st.just({}), st.just(()),
    )

    one_in = 30 if ci else 12  # each argument is hostile with probability 1/one_in

    def maybe(good):
        return st.integers(0, one_in - 1).flatmap(lambda k: hostile if k == 0 else good)

    pos = st.floats(1e-3, 1e3)

    @st.composite
    def frame_model(draw):
        """A cantilever or a portal frame, sensible (returns ('spec', kwargs, model-or-None))."""
        import finray_rs as fr

        n_el = draw(st.integers(1, 5))
        L = draw(st.floats(0.05, 5.0))
        portal = draw(st.booleans())
        if portal:
            h, w = L, L * draw(st.floats(0.5, 2.0))
            pts = [(0.0, h * t) for t in np.linspace(0, 1, n_el + 1)]
            pts += [(w * t, h) for t in np.linspace(0, 1, n_el + 1)[1:]]
            pts += [(w, h * t) for t in np.linspace(1, 0, n_el + 1)[1:]]
        else:
            pts = [(x, 0.0) for x in np.linspace(0, L, n_el + 1)]
        nodes = np.array(pts)
        n = len(nodes)
        elements = np.c_[np.arange(n - 1), np.arange(1, n)]
        E = 10 ** draw(st.floats(6.0, 11.0))
        hh = L * 10 ** draw(st.floats(-2.5, -1.0))
        supports = {0: "clamped", n - 1: draw(st.sampled_from(["clamped", "pinned"]))} if portal else {0: "clamped"}
        shear = draw(st.one_of(st.none(), st.just(5.0 / 6.0 * E / 2.6 * hh)))
        spec = dict(nodes=nodes.tolist(), elements=elements.tolist(), E=E, A=hh, I=hh**3 / 12, supports=supports,
                    shear=shear)
        m = fr.Model(nodes, elements, E=E, A=hh, I=hh**3 / 12, supports=supports, shear=shear)
        return spec, m, E * hh**3 / 12 / L**2

    @st.composite
    def model_ctor(draw):
        n = draw(st.integers(0, 5))
        nodes = draw(maybe(st.lists(st.tuples(st.floats(-2, 2), st.floats(-2, 2)), min_size=n, max_size=n,
                                    unique_by=lambda p: (round(p[0], 3), round(p[1], 3)))))
        if draw(st.booleans()) and n >= 2:  # a chain: a valid frame unless a value is hostile
            elements = [(j, draw(maybe(st.just(j + 1)))) for j in range(n - 1)]
        else:
            elements = draw(maybe(st.lists(st.tuples(st.integers(-1, 6), maybe(st.integers(-1, 6))), max_size=6)))
        kw = dict(E=draw(maybe(pos)), A=draw(maybe(pos)), I=draw(maybe(pos)),
                  supports=draw(maybe(st.dictionaries(maybe(st.integers(-1, 6)),
                                                      maybe(st.sampled_from(["clamped", "pinned", "roller_x", "free"])),
                                                      max_size=3))))
        if draw(st.booleans()):
            kw["shear"] = draw(maybe(pos))
        if draw(st.booleans()):
            kw["releases"] = draw(maybe(st.just(None)))
        return ("Model", dict(nodes=nodes, elements=elements, **kw))

    finray_kw = st.fixed_dictionaries({}, optional={
        "n_crossbeams": maybe(st.integers(1, 5)),
        "elems_per_segment": maybe(st.integers(1, 3)),
        "inclination": maybe(st.floats(-1.0, 1.0)),
        "height": maybe(st.floats(0.01, 0.2)),
        "connection": maybe(st.sampled_from(["rigid", "simple"])),
        "E": maybe(st.one_of(pos.map(lambda v: v * 1e5), st.fixed_dictionaries({"ribs": pos.map(lambda v: v * 1e5)}))),
    })

    joint_kw = st.fixed_dictionaries({}, optional={
        "rigid_zones": maybe(st.one_of(st.floats(0, 1.0), st.just(1e-12))),
        "elems_per_segment": maybe(st.integers(1, 3)),
        "timoshenko": maybe(st.booleans()),
        "modulus": maybe(st.sampled_from(["plane_stress", "plane_strain"])),
        "n_crossbeams": maybe(st.integers(1, 4)),
    })

    inc = st.integers(5, 10) if ci else st.one_of(st.none(), st.integers(1, 12))
    solve_opts = st.fixed_dictionaries({}, optional={
        "increments": maybe(inc),
        "adaptive": maybe(st.booleans()),
        "tol": maybe(st.sampled_from([1e-6, 1e-8, 1e-10])),
        "max_iter": maybe(st.integers(5, 40)),
        "max_jump": maybe(st.floats(1.5, 10.0)),
    })
    arc_opts = st.fixed_dictionaries({}, optional={
        # known core bug: issue 14 item 1 (max_load_factor overshot past a critical point)
        "max_load_factor": maybe(st.floats(0.2, 1.0 if ci else 4.0)),
        "initial_load_step": maybe(st.floats(0.02, 0.5)),
        "max_steps": maybe(st.integers(1, 150)),
        "tol": maybe(st.sampled_from([1e-6, 1e-8])),
        "psi": maybe(st.floats(0, 1)),
        "detect_critical": maybe(st.booleans()),
    })
    # known core bug regions (issue 14 items 4 and 15) kept out of the CI run
    factor = st.floats(0.05, 1.5) if ci else st.one_of(st.floats(-20, 20), st.floats(-1e-6, 1e-6))

    @st.composite
    def frame_solve(draw):
        spec, m, P = draw(frame_model())
        what = draw(st.sampled_from(["solve", "solve_arclength", "solve_displacement", "solve_prescribed",
                                     "element", "solve_many"]))
        node = m.n_nodes - 1 if draw(st.booleans()) else m.n_nodes // 2
        loads = np.zeros((m.n_nodes, 3))
        loads[node, 1] = draw(factor) * P * draw(st.sampled_from([1.0, -1.0]))
        loads[node, 0] = draw(st.floats(-1, 1)) * P
        if draw(st.integers(0, 9)) == 0 and not ci:
            loads = draw(hostile)
        if what == "solve":
            return ("solve", dict(model=spec, loads=_tolist(loads), opts=draw(solve_opts)))
        if what == "solve_many":
            return ("solve_many", dict(model=spec, loads=_tolist(loads), opts=draw(solve_opts)))
        if what == "solve_arclength":
            return ("solve_arclength", dict(model=spec, loads=_tolist(loads), opts=draw(arc_opts)))
        if what == "solve_displacement":
            return ("solve_displacement", dict(model=spec, loads=_tolist(loads), node=draw(maybe(st.just(node))),
                                               dof=draw(maybe(st.sampled_from(["u", "w", "theta", 1]))),
                                               target=draw(maybe(st.floats(-0.3, 0.3).map(lambda v: v * float(m._core.size)))),
                                               opts={"increments": draw(maybe(st.integers(2, 12)))}))
        if what == "solve_prescribed":
            return ("solve_prescribed", dict(model=spec, node=draw(maybe(st.just(node))),
                                             value=(None, draw(maybe(st.floats(-0.2, 0.2).map(lambda v: v * float(m._core.size))))),
                                             opts=draw(solve_opts)))
        return ("element", dict(model=spec, call=draw(st.sampled_from(["internal_force", "tangent_dense",
                                                                       "local_forces", "element_energy"])),
                                scale=draw(st.sampled_from([0.0, 1e-3, 1.0, 1e100, 1e300])),
                                state=draw(maybe(st.just("random")))))

    @st.composite
    def finray_call(draw):
        what = draw(st.sampled_from(["FinRay", "JointFinRay", "finray_solve", "max_allowable_force", "estimator"]))
        if what == "FinRay":
            return ("FinRay", draw(finray_kw))
        if what == "JointFinRay":
            return ("JointFinRay", draw(joint_kw))
        base = {"elems_per_segment": draw(st.integers(1, 3)), "n_crossbeams": draw(st.integers(2, 4))}
        if what == "finray_solve":
            f = draw(st.floats(0.05, 1.0) if ci else st.floats(-5, 5))
            return ("finray_solve", dict(finger=base, node=draw(maybe(st.integers(1, 5))), force=draw(maybe(st.just(f))),
                                         opts=draw(solve_opts)))
        if what == "max_allowable_force":
            return ("max_allowable_force", dict(finger=base, node=draw(maybe(st.integers(1, 5))), opts=draw(
                st.fixed_dictionaries({}, optional={
                    "reference_force": maybe(st.floats(0.01, 100.0)),
                    "max_force": maybe(st.floats(0.1, 50.0)),
                    "max_steps": maybe(st.integers(1, 100)),
                    "continue_past": maybe(st.booleans()),
                }))))
        return ("estimator", dict(
            finger=base, force=draw(st.floats(0.01, 0.8)), scale=draw(st.sampled_from([1.0, 1.0, 1.0, 3.0, 1000.0])),
            noise=draw(st.sampled_from([0.0, 1e-5])), opts=draw(st.fixed_dictionaries({}, optional={
                "sigma": maybe(st.sampled_from([1e-5, 1e-4])),
                "max_iter": maybe(st.integers(1, 60)),
                "direction": maybe(st.sampled_from([(1.0, 0.0), (0.0, 0.0)])),
                "moment": maybe(st.booleans()),
                "poor_fit": maybe(st.sampled_from(["raise", "warn", "ignore"])),
            })),
            candidates=draw(st.booleans()), threads=draw(st.booleans())))

    scene_value = st.recursive(
        st.one_of(st.integers(-10, 10), st.floats(allow_nan=False), st.text(max_size=5), st.booleans()),
        lambda c: st.one_of(st.lists(c, max_size=3), st.dictionaries(st.text(max_size=4), c, max_size=3)),
        max_leaves=8,
    )

    @st.composite
    def scene_call(draw):
        good = {"finger": {"elems_per_segment": draw(st.integers(1, 3)), "n_crossbeams": draw(maybe(st.integers(1, 5)))},
                "loads": [{"node": draw(maybe(st.one_of(st.integers(0, 6), st.just("tip")))),
                           "force": draw(maybe(st.lists(st.floats(-1, 1), min_size=2, max_size=2)))}],
                "solver": draw(st.fixed_dictionaries({}, optional={"increments": maybe(st.integers(5, 10)),
                                                                   "tol": maybe(st.just(1e-8))}))}
        kind = draw(st.sampled_from(["dict", "bytes", "deep", "digits", "junk"]))
        if kind == "dict":
            if draw(st.booleans()):
                good[draw(st.sampled_from(["finger", "loads", "solver", "output", "title"]))] = draw(scene_value)
            return ("scene", dict(mode="dict", data=_tolist(good)))
        if kind == "bytes":
            return ("scene", dict(mode="file", ext=draw(st.sampled_from([".json", ".toml"])),
                                  data=json.dumps(good).encode().hex()))
        if kind == "deep":
            d = draw(st.integers(10, 5000))
            return ("scene", dict(mode="file", ext=".json", data=(b"[" * d + b"]" * d).hex()))
        if kind == "digits":
            return ("scene", dict(mode="file", ext=draw(st.sampled_from([".json", ".toml"])),
                                  data=(b'{"loads": [{"node": ' + b"9" * draw(st.integers(10, 6000)) + b"}]}").hex()))
        return ("scene", dict(mode="file", ext=draw(st.sampled_from([".json", ".toml"])),
                              data=draw(st.binary(max_size=64)).hex()))

    return st.one_of(model_ctor(), frame_solve(), frame_solve(), finray_call(), scene_call())


def _tolist(v):
    import numpy as np

    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, dict):
        return {k: _tolist(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return type(v)(_tolist(x) for x in v)
    return v


def _build_model(spec):
    import finray_rs as fr

    return fr.Model(spec["nodes"], spec["elements"], E=spec["E"], A=spec["A"], I=spec["I"],
                    supports=spec["supports"], shear=spec.get("shear"))


def run_case(case, ci: bool) -> tuple[str, str]:
    """Run one generated call; (outcome, detail): "ok", "documented" (a FinRayError),
    "undocumented", "honesty"."""
    import numpy as np

    import finray_rs as fr
    from honesty import check_exception, check_solution

    kind, a = case
    checked = None  # (model, loads, kind, tol, max_jump, max_load_factor) for the honesty checks
    try:
        if kind == "Model":
            fr.Model(a["nodes"], a["elements"], **{k: v for k, v in a.items() if k not in ("nodes", "elements")})
            return "ok", ""
        if kind == "FinRay":
            fr.FinRay(**a)
            return "ok", ""
        if kind == "JointFinRay":
            fr.JointFinRay(**a).solve(1, 0.1)
            return "ok", ""
        if kind in ("solve", "solve_many", "solve_arclength", "solve_displacement", "solve_prescribed", "element"):
            m = _build_model(a["model"])
            loads = a.get("loads")
            opts = a.get("opts", {})
            if kind == "solve":
                checked = (m, loads, "load", opts.get("tol", 1e-8), opts.get("max_jump", 3.0), None)
                sol = m.solve(loads, **opts)
            elif kind == "solve_many":
                checked = (m, loads, "load", opts.get("tol", 1e-8), opts.get("max_jump", 3.0), None)
                sol = m.solve_many([loads, loads], **opts)[1]
            elif kind == "solve_arclength":
                checked = (m, loads, "arclength", opts.get("tol", 1e-8), 3.0, opts.get("max_load_factor", 1.0))
                sol = m.solve_arclength(loads, **opts)
            elif kind == "solve_displacement":
                m.solve_displacement(a["node"], a["dof"], a["target"], loads, **opts)
                return "ok", ""
            elif kind == "solve_prescribed":
                node = a["node"]
                node = tuple(map(str, node)) if isinstance(node, (list, dict)) else node  # a dict key
                fr.solve_prescribed(m, {node: a["value"]}, **opts)
                return "ok", ""
            else:
                rng = np.random.default_rng(0)
                state = rng.standard_normal((m.n_nodes, 3)) * a["scale"] if a["state"] == "random" else a["state"]
                out = getattr(m, a["call"])(state)
                if not np.all(np.isfinite(out)):
                    return "honesty", f"{a['call']} returned non-finite values"
                return "ok", ""
            if isinstance(checked[1], list) and isinstance(checked[3], float) and isinstance(checked[4], float):
                fails = check_solution(m, sol, np.asarray(loads), kind=checked[2], tol=checked[3],
                                       max_jump=checked[4], max_load_factor=checked[5],
                                       detect_critical=opts.get("detect_critical", True) is not False)
                if fails:
                    return "honesty", "; ".join(fails[:3])
            return "ok", ""
        if kind == "finray_solve":
            f = fr.FinRay(**a["finger"])
            opts = a["opts"]
            sol = f.solve(a["node"], a["force"], **opts)
            tol, mj = opts.get("tol", 1e-8), opts.get("max_jump", 3.0)
            if isinstance(tol, float) and isinstance(mj, float):
                loads = f.point_load(a["node"], a["force"])
                checked = (f.model, loads, "load", tol, mj, None)
                fails = check_solution(f.model, sol, loads, kind="load", tol=tol, max_jump=mj)
                if fails:
                    return "honesty", "; ".join(fails[:3])
            return "ok", ""
        if kind == "max_allowable_force":
            fr.FinRay(**a["finger"]).max_allowable_force(a["node"], **a["opts"])
            return "ok", ""
        if kind == "estimator":
            return _run_estimator(a)
        if kind == "scene":
            from finray_rs import scene

            if a["mode"] == "dict":
                scene.parse_scene(a["data"])
            else:
                with tempfile.TemporaryDirectory() as d:
                    p = os.path.join(d, "scene" + a["ext"])
                    with open(p, "wb") as fh:
                        fh.write(bytes.fromhex(a["data"]))
                    scene.load_scene(p)
            return "ok", ""
        raise AssertionError(f"unknown case kind {kind}")
    except Exception as exc:  # noqa: BLE001 - classified, never swallowed silently
        if not isinstance(exc, fr.FinRayError):
            return "undocumented", f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=4)}"
        if checked is not None and isinstance(checked[3], float) and getattr(exc, "solution", None) is not None:
            # a .solution exists only after the loads were accepted: they are a valid array
            fails = check_exception(checked[0], exc, np.asarray(checked[1], dtype=float), kind=checked[2],
                                    tol=checked[3], max_jump=checked[4] if isinstance(checked[4], float) else 3.0,
                                    detect_critical=checked[0] is not None and a.get("opts", {}).get(
                                        "detect_critical", True) is not False)
            if fails:
                return "honesty", "; ".join(fails[:3])
        return "documented", f"{type(exc).__name__}: {str(exc)[:300]}"


def _run_estimator(a):
    import threading

    import numpy as np

    import finray_rs as fr
    from finray_rs.sensing import ForceEstimator, back_side_nodes

    f = fr.FinRay(**a["finger"])
    b = back_side_nodes(f)
    mk = b[np.linspace(1, len(b) - 1, 6).round().astype(int)]
    y = f.solve(2, a["force"]).displacements[mk, :2] * a["scale"]
    y = y + np.random.default_rng(0).normal(0.0, a["noise"], y.shape) if a["noise"] else y
    where = {"candidate_nodes": [f.node(i) for i in range(1, f.n_crossbeams + 1)]} if a["candidates"] else {
        "load_nodes": [f.node(2)]}
    est = ForceEstimator(f, mk, **where, **a["opts"])
    if not a["threads"]:
        e = est.estimate(y)
        if not np.all(np.isfinite(e.force)):
            return "honesty", "non-finite force estimate"
        return "ok", ""
    errs = []

    def go():
        try:
            est.estimate(y)
        except Exception as exc:  # noqa: BLE001
            errs.append(exc)

    th = [threading.Thread(target=go) for _ in range(2)]
    for t in th:
        t.start()
    for t in th:
        t.join()
    for exc in errs:
        if not isinstance(exc, fr.FinRayError):
            return "undocumented", f"{type(exc).__name__} (2 threads): {exc}"
    return ("documented", f"{type(errs[0]).__name__}: {errs[0]}") if errs else ("ok", "")


def worker(examples: int, seed: int, ci: bool, mem_gb: float) -> None:
    """Generate and run ``examples`` inputs, one JSON line before ("start") and after
    ("end") each on stdout."""
    import resource
    import warnings

    warnings.simplefilter("ignore")
    if mem_gb > 0:
        lim = int(mem_gb * 2**30)
        resource.setrlimit(resource.RLIMIT_AS, (lim, lim))
    sys.path.insert(0, TESTS)
    from hypothesis import HealthCheck, given, settings
    from hypothesis import seed as hseed

    out = sys.stdout
    strategy = _strategies(ci)
    counter = [0]

    @hseed(seed)
    @settings(max_examples=examples, database=None, deadline=None, derandomize=False,
              suppress_health_check=list(HealthCheck), phases=["generate"])
    @given(case=strategy)
    def run(case):
        counter[0] += 1
        out.write(json.dumps({"start": counter[0], "kind": case[0], "case": _short(case),
                              "replay": base64.b64encode(pickle.dumps(case)).decode()}) + "\n")
        out.flush()
        t0, c0 = time.perf_counter(), time.process_time()
        outcome, detail = run_case(case, ci)
        out.write(json.dumps({"end": counter[0], "outcome": outcome, "detail": detail[:1500],
                              "seconds": round(time.perf_counter() - t0, 4),
                              "cpu_seconds": round(time.process_time() - c0, 4)}) + "\n")
        out.flush()

    run()


def _short(case) -> str:
    s = json.dumps(case, default=repr)
    return s if len(s) <= 4000 else s[:4000] + "...(truncated)"


# ---------------------------------------------------------------------------------------
# watchdog
# ---------------------------------------------------------------------------------------


def watchdog(examples: int, timeout: float, ci: bool, seed: int, time_limit: float, mem_gb: float, show: int,
             log_path: str | None) -> dict:
    counts = {"inputs": 0, "ok": 0, "documented": 0, "undocumented": 0, "honesty": 0, "crash": 0, "hang": 0}
    found = {"undocumented": [], "honesty": [], "crash": [], "hang": []}
    exc_types: dict[str, int] = {}
    by_kind: dict[str, int] = {}
    slowest = (0.0, None)
    slowest_cpu = (0.0, None)
    t_start = time.time()
    log = open(log_path, "a") if log_path else None
    restarts = 0
    while counts["inputs"] < examples and time.time() - t_start < time_limit:
        remaining = examples - counts["inputs"]
        cmd = [sys.executable, os.path.abspath(__file__), "--worker", "--examples", str(remaining),
               "--seed", str(seed + restarts), "--mem-gb", str(mem_gb)] + (["--ci"] if ci else [])
        err_path = os.path.join(tempfile.gettempdir(), f"fuzz_api_worker_{os.getpid()}.err")
        with open(err_path, "w") as err_fh:
            proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=err_fh, cwd=TESTS, text=True, bufsize=1)
        restarts += 1
        sel = selectors.DefaultSelector()
        sel.register(proc.stdout, selectors.EVENT_READ)
        current = None
        t_case = time.time()
        buf = ""
        while True:
            if time.time() - t_start > time_limit:
                proc.kill()
                proc.wait()
                break
            wait = timeout - (time.time() - t_case) if current is not None else timeout
            events = sel.select(timeout=max(0.05, wait))
            if not events:
                if current is not None and time.time() - t_case > timeout:
                    proc.kill()
                    proc.wait()
                    counts["hang"] += 1
                    counts["inputs"] += 1
                    found["hang"].append({"case": current, "replay": replay, "seconds": round(time.time() - t_case, 1)})
                    break
                continue
            line = proc.stdout.readline()
            if not line:  # the worker ended: finished, or crashed
                rc = proc.wait()
                if current is not None:
                    counts["crash"] += 1
                    counts["inputs"] += 1
                    found["crash"].append({"case": current, "replay": replay, "returncode": rc,
                                           "stderr_tail": _tail(err_path)})
                break
            try:
                msg = json.loads(line)
            except json.JSONDecodeError:
                continue  # stray output of the library under test
            if "start" in msg:
                current, kind, replay, t_case = msg["case"], msg["kind"], msg["replay"], time.time()
                continue
            counts["inputs"] += 1
            o = msg["outcome"]
            counts[o] += 1
            by_kind.setdefault(kind, {}).setdefault(o, 0)
            by_kind[kind][o] += 1
            if o == "documented":
                name = msg["detail"].split(":")[0]
                exc_types[name] = exc_types.get(name, 0) + 1
            if o in found:
                found[o].append({"case": current, "replay": replay, "detail": msg["detail"]})
            if msg["seconds"] > slowest[0]:
                slowest = (msg["seconds"], current[:300])
            if msg.get("cpu_seconds", 0.0) > slowest_cpu[0]:
                slowest_cpu = (msg["cpu_seconds"], current[:300])
            if log:
                log.write(json.dumps({"case": current, **msg}) + "\n")
            current = None
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        if counts["inputs"] >= examples:
            break
    summary = {
        "counts": counts,
        "documented_exception_types": exc_types,
        "inputs_by_entry_point": by_kind,
        "slowest_input_seconds": slowest[0],
        "slowest_input": slowest[1],
        # CPU time of the worker (all its threads) for that input: on a shared machine the
        # wall time of a starved input can exceed the hang limit while its work is tiny
        "slowest_input_cpu_seconds": slowest_cpu[0],
        "slowest_input_by_cpu": slowest_cpu[1],
        "wall_seconds": round(time.time() - t_start, 1),
        "workers_started": restarts,
        "ci_mode": ci,
        "examples": {k: v[:show] for k, v in found.items()},
    }
    if log:
        log.close()
    return summary


def _tail(path: str, n: int = 1500) -> str:
    try:
        with open(path, errors="replace") as fh:
            return fh.read()[-n:]
    except OSError:
        return ""


def replay(token: str):
    """Re-run one reported input in this process (``token``: the ``replay`` field of a
    report): ``python -c "import fuzz_api; print(fuzz_api.replay('...'))"`` from tests/fuzz."""
    sys.path.insert(0, TESTS)
    return run_case(pickle.loads(base64.b64decode(token)), ci=False)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--examples", type=int, default=1000)
    ap.add_argument("--timeout", type=float, default=10.0, help="seconds before an input counts as a hang")
    ap.add_argument("--time-limit", type=float, default=math.inf, help="stop after this many seconds")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--ci", action="store_true", help="keep out of the known core-bug regions")
    ap.add_argument("--mem-gb", type=float, default=4.0, help="address-space limit of the worker (0: none)")
    ap.add_argument("--show", type=int, default=5, help="reproducers shown per kind")
    ap.add_argument("--log", default=None, help="append every input and outcome to this JSON-lines file")
    ap.add_argument("--out", default=None, help="write the summary JSON here too")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        worker(args.examples, args.seed, args.ci, args.mem_gb)
        return 0
    summary = watchdog(args.examples, args.timeout, args.ci, args.seed, args.time_limit, args.mem_gb, args.show,
                       args.log)
    text = json.dumps(summary, indent=1, default=str)
    print(text)
    if args.out:
        with open(args.out, "w") as fh:
            fh.write(text)
    c = summary["counts"]
    return 1 if (c["crash"] or c["hang"] or c["undocumented"] or c["honesty"]) else 0


if __name__ == "__main__":
    sys.exit(main())
