"""Design studies: many Fin-Ray designs, each loaded at every contact junction with a set of
forces, evaluated serially or on any ``concurrent.futures.Executor`` (a process pool, or a
``dask.distributed`` client's ``get_executor()`` to spread a sweep over a cluster).

The paper's Section III studies vary one parameter at a time around the default finger
(docs/scenes.md §1): crossbeams k ∈ {2, 3, 4, 5}, top angle ∈ {20°, 30°, 40°}, inclination
∈ {−10°, 0°, +10°}, connection ∈ {rigid, simple}; forces 0.2–0.8 N at each node i = 1..k.

Every evaluation returns plain Python data (picklable, JSON-able), so results from a cluster
equal the serial ones exactly.
"""

from __future__ import annotations

import math
import sys
import time
from concurrent.futures import Executor
from typing import Callable, Iterable, Sequence

import numpy as np

from .accuracy import DISPLACEMENT_TARGET, FORCE_TARGET, Convergence, Estimate, converge
from .errors import ConvergenceError, MechanismError
from .selfcontact import SelfContactError
from .joints import build_finger

__all__ = ["PAPER_FORCES", "paper_studies", "evaluate_design", "evaluate_design_accurate", "sweep", "Progress"]

#: Forces of the paper's tables [N].
PAPER_FORCES = (0.2, 0.4, 0.6, 0.8)


def paper_studies() -> dict[str, list[tuple[str, dict]]]:
    """The paper's four one-parameter studies: {study: [(label, FinRay kwargs), ...]}."""
    return {
        "crossbeams": [(f"k = {k}", {"n_crossbeams": k}) for k in (2, 3, 4, 5)],
        "top angle": [(f"{a} deg", {"top_angle": math.radians(a)}) for a in (20, 30, 40)],
        "inclination": [(f"{a:+d} deg", {"inclination": math.radians(a)}) for a in (-10, 0, 10)],
        "connection": [(c, {"connection": c}) for c in ("rigid", "simple")],
    }


def evaluate_design(
    params: dict,
    forces: Sequence[float] = PAPER_FORCES,
    elems_per_segment: int = 4,
    solve_options: dict | None = None,
    shape_node: int = 2,
    allowable: bool = True,
    model: str = "paper",
) -> dict:
    """Load a finger at every contact junction i = 1..k with each force (dead, +x).

    Args:
        params: FinRay keyword arguments (radians), without ``elems_per_segment``.
        forces: forces [N].
        elems_per_segment: mesh (a fixed mesh, no error estimate: see
            :func:`evaluate_design_accurate`).
        model: "paper" (:class:`FinRay`) or "joint" (:class:`JointFinRay`).
        solve_options: passed to ``Model.solve``.
        shape_node: the junction whose loaded shapes are kept for figures.

    Returns a dict (plain lists and floats):
        ``params``, ``n_crossbeams``, ``forces``;
        ``displacement[i][f]`` |d| [m] of the loaded junction i under forces[f] (None: failed);
        ``uw[i][f]`` its (u, w) [m];
        ``stiffness[i]`` secant stiffness forces[0] / |d| [N/m] at the smallest force;
        ``curve[i]`` (force [N], |d| [m]) along the converged load path at the largest force;
        ``shapes`` deformed node positions [m] for the loads at ``shape_node``, one per force;
        ``nodes``, ``elements`` (undeformed mesh); ``failures`` {"i,f": message};
        ``iterations`` (total Newton iterations) and ``seconds`` (solve time);
        with ``allowable``: ``allowable[i]`` = {force [N] (None: no critical point before the
        node moved one finger height), kind ("limit"/"bifurcation"), displacement [m] there}
        from :meth:`FinRay.max_allowable_force`, and ``design_allowable`` = the smallest of
        them with its node (the finger's maximum allowable force); ``path[i]`` (force [N],
        |d| [m]) along the arc-length path of that search, up to the critical point.
    """
    opts = dict(solve_options or {})
    finger = build_finger(model, params, elems_per_segment=elems_per_segment)
    k = finger.n_crossbeams
    out = {
        "model": model,
        "elems_per_segment": int(elems_per_segment),
        "params": dict(params),
        "n_crossbeams": k,
        "forces": [float(f) for f in forces],
        "displacement": {},
        "uw": {},
        "stiffness": {},
        "curve": {},
        "shapes": [],
        "nodes": finger.nodes.tolist(),
        "elements": finger.elements.tolist(),
        "failures": {},
        "iterations": 0,
    }
    t0 = time.perf_counter()
    for i in range(1, k + 1):
        node = finger.node(i)
        disp: list = []
        uw: list = []
        for fi, force in enumerate(forces):
            try:
                sol = finger.solve(i, force, **opts)
            except (ConvergenceError, MechanismError, SelfContactError) as exc:
                disp.append(None)
                uw.append(None)
                out["failures"][f"{i},{fi}"] = str(exc)
                if i == shape_node:
                    out["shapes"].append(None)
                continue
            out["iterations"] += sol.n_iterations
            disp.append(sol.displacement(node))
            uw.append([float(v) for v in sol.displacements[node, :2]])
            if i == shape_node:
                out["shapes"].append(sol.positions.tolist())
            if fi == len(forces) - 1:
                d_path = np.hypot(sol.states[:, node, 0], sol.states[:, node, 1])
                out["curve"][i] = [(float(lam * force), float(d)) for lam, d in zip(sol.load_factors, d_path)]
        out["displacement"][i] = disp
        out["uw"][i] = uw
        out["stiffness"][i] = None if disp[0] is None else float(forces[0] / disp[0])
    if allowable:
        out["allowable"] = {}
        out["path"] = {}
        node_of = {i: finger.node(i) for i in range(1, k + 1)}
        for i in range(1, k + 1):
            a = finger.max_allowable_force(i, reference_force=1.0)
            out["allowable"][i] = (
                {"force": float(a.force), "kind": a.kind, "displacement": float(a.magnitude)}
                if a.found else {"force": None, "kind": None, "displacement": None, "searched_to": finger.height}
            )
            path = a.solution
            d_path = np.hypot(path.states[:, node_of[i], 0], path.states[:, node_of[i], 1])
            out["path"][i] = [(float(lam), float(d)) for lam, d in zip(path.load_factors, d_path)]
        found = [(v["force"], i) for i, v in out["allowable"].items() if v["force"] is not None]
        out["design_allowable"] = None if not found else {"force": min(found)[0], "node": min(found)[1]}
    out["seconds"] = time.perf_counter() - t0
    return out


def _flat_values(res: dict) -> dict:
    """{key: value or (value, label)} of every reported number of an evaluate_design result:
    ("d", i, f) |d| [m], ("u"|"w", i, f) [m], ("k", i) stiffness [N/m], ("F", i) (allowable
    force [N] or inf, kind), ("Fmin",) (the finger's allowable force, "node:kind")."""
    vals: dict = {}
    for i, row in res["displacement"].items():
        for f, d in enumerate(row):
            vals[("d", i, f)] = d
            uw = res["uw"][i][f]
            vals[("u", i, f)] = None if uw is None else uw[0]
            vals[("w", i, f)] = None if uw is None else uw[1]
        vals[("k", i)] = res["stiffness"][i]
    if "allowable" in res:
        for i, a in res["allowable"].items():
            vals[("F", i)] = (math.inf if a["force"] is None else a["force"], a["kind"])
        d = res["design_allowable"]
        kind = None if d is None else res["allowable"][d["node"]]["kind"]
        vals[("Fmin",)] = (math.inf, None) if d is None else (d["force"], f"{d['node']}:{kind}")
    return vals


def _tolerance(targets):
    t_d, t_f = targets

    def tol(key, vals):
        kind = key[0]
        if kind in ("d", "k"):
            return t_d * abs(vals[key])
        if kind in ("u", "w"):
            d = vals.get(("d",) + key[1:])
            return math.inf if d is None else t_d * abs(d)
        return t_f * abs(vals[key]) if math.isfinite(vals[key]) else math.inf

    return tol


def _order(key, label) -> int:
    """Expected order: 2, or 1 for a self-contact force (module accuracy)."""
    return 1 if _self_contact(label) else 2


def _self_contact(label) -> bool:
    return label is not None and str(label).endswith("self-contact")


def _required(key, label) -> bool:
    """Every number drives the mesh except a node's self-contact force (first order and
    noisy: docs/accuracy.md); the finger's allowable force always does."""
    return not (key[0] == "F" and _self_contact(label))


def evaluate_design_accurate(
    params: dict,
    forces: Sequence[float] = PAPER_FORCES,
    *,
    model: str = "joint",
    targets: tuple[float, float] = (DISPLACEMENT_TARGET, FORCE_TARGET),
    solve_options: dict | None = None,
    shape_node: int = 2,
    allowable: bool = True,
    max_elems: int = 64,
    elems_per_segment: int | None = None,
) -> dict:
    """:func:`evaluate_design` on the mesh that meets the accuracy targets, with every number's
    estimated error (:func:`finray_rs.accuracy.converge`: 4, 8, 16, ... elements per segment).

    Args:
        targets: (displacement, force) relative targets (0.1 %, 0.5 %); a displacement's
            error is relative to |d| of its node and load case, a force's to the force.
        model: "joint" (the validated :class:`JointFinRay`, default) or "paper".
        max_elems: the finest mesh tried.
        elems_per_segment: a fixed mesh N instead of the converged one: the numbers are from
            N, their errors estimated from N/4, N/2, N (N a multiple of 4; otherwise the
            errors are inf, "not estimated").

    Returns the result of the finest mesh evaluated, plus ``errors`` (the same layout as the
    values: ``displacement[i][f]``, ``uw[i][f]`` (eu, ew), ``stiffness[i]`` [m, N/m],
    ``allowable[i]`` [N], ``design_allowable`` [N]; inf = not estimated / not converged),
    ``targets_met`` (every number within its target, except a node's self-contact force:
    first order and noisy, it does not drive the mesh), ``all_met`` (those too), ``missed``
    (the keys of the numbers that miss their target, as strings) and ``mesh`` = {model, elems_per_segment, levels, seconds}.
    """
    opts = dict(solve_options or {})

    def evaluate(n):
        res = evaluate_design(params, forces, n, opts, shape_node, allowable, model=model)
        return _flat_values(res), res

    if elems_per_segment is not None and (elems_per_segment < 4 or elems_per_segment % 4):
        vals, res = evaluate(int(elems_per_segment))
        conv = Convergence(int(elems_per_segment), {}, [int(elems_per_segment)], [vals], [res])
        tol = _tolerance(targets)
        for key, v in vals.items():
            x = v[0] if isinstance(v, tuple) else v
            if x is not None:
                conv.estimates[key] = Estimate(x, math.inf, tol(key, {k: (w[0] if isinstance(w, tuple) else w)
                                                                      for k, w in vals.items()}))
    elif elems_per_segment is not None:
        n = int(elems_per_segment)
        conv = converge(evaluate, _tolerance(targets), order=_order, start=n // 4, max_elems=n,
                        required=lambda key, label: True)
    else:
        conv = converge(evaluate, _tolerance(targets), order=_order, max_elems=max_elems, required=_required)
    out = dict(conv.result)
    est = conv.estimates
    inf = math.inf

    def err(key):
        e = est.get(key)
        return inf if e is None else e.error

    errors: dict = {"displacement": {}, "uw": {}, "stiffness": {}}
    for i, row in out["displacement"].items():
        errors["displacement"][i] = [err(("d", i, f)) for f in range(len(row))]
        errors["uw"][i] = [[err(("u", i, f)), err(("w", i, f))] for f in range(len(row))]
        errors["stiffness"][i] = err(("k", i))
    if allowable:
        errors["allowable"] = {i: err(("F", i)) for i in out["allowable"]}
        errors["design_allowable"] = err(("Fmin",))
    out["errors"] = errors
    out["targets"] = list(targets)
    out["targets_met"] = bool(conv.met)  # every number except per-node self-contact forces
    out["all_met"] = bool(conv.all_met)
    out["missed"] = [",".join(map(str, k)) for k, e in est.items() if not e.met]
    out["mesh"] = {"model": model, "elems_per_segment": conv.elems_per_segment, "levels": list(conv.levels),
                   "seconds": conv.seconds}
    return out


class Progress:
    """A minimal progress bar on stderr (no dependency): ``Progress(total)(done)``.

    Drawn only when the stream is a terminal (``isatty()``), so a log file or a pipe never
    receives ``\\r`` frames; ``enabled=False`` turns it off on a terminal too.
    """

    def __init__(self, total: int, label: str = "", stream=None, enabled: bool = True):
        self.total, self.label, self.stream = total, label, stream or sys.stderr
        isatty = getattr(self.stream, "isatty", None)
        self.enabled = bool(enabled and isatty is not None and isatty())
        self.t0 = time.perf_counter()

    def __call__(self, done: int) -> None:
        if not self.enabled:
            return
        width = 30
        filled = int(width * done / max(self.total, 1))
        el = time.perf_counter() - self.t0
        self.stream.write(f"\r{self.label} [{'#' * filled}{'.' * (width - filled)}] {done}/{self.total} {el:5.1f} s")
        if done >= self.total:
            self.stream.write("\n")
        self.stream.flush()


def _evaluate_item(item):
    params, forces, eps, opts, allowable, model, targets = item
    if targets is not None:
        return evaluate_design_accurate(params, forces, model=model, targets=targets, solve_options=opts,
                                        allowable=allowable, elems_per_segment=eps)
    return evaluate_design(params, forces, eps, opts, allowable=allowable, model=model)


def sweep(
    designs: Iterable[dict],
    forces: Sequence[float] = PAPER_FORCES,
    *,
    elems_per_segment: int | None = None,
    solve_options: dict | None = None,
    executor: Executor | None = None,
    progress: Callable[[int], None] | None = None,
    allowable: bool = True,
    model: str = "paper",
    targets: tuple[float, float] | None = None,
) -> list[dict]:
    """Evaluate many designs (FinRay kwargs each) with :func:`evaluate_design` on
    ``elems_per_segment`` (default 4), or with ``targets`` (displacement, force) with
    :func:`evaluate_design_accurate` (each design on its own converged mesh, or on
    ``elems_per_segment`` if that is not None, with error estimates); ``model`` "paper" or
    "joint".

    ``executor``: any ``concurrent.futures.Executor`` (``ProcessPoolExecutor``, a Dask
    client's ``get_executor()``, ...); None runs serially in this process. Results come back
    in the order of ``designs`` and equal the serial ones.
    """
    if elems_per_segment is None and targets is None:
        elems_per_segment = 4
    items = [(dict(d), tuple(forces), elems_per_segment, solve_options, allowable, model,
              None if targets is None else tuple(targets)) for d in designs]
    results: list[dict] = []
    if executor is None:
        for n, item in enumerate(items, 1):
            results.append(_evaluate_item(item))
            if progress:
                progress(n)
        return results
    futures = [executor.submit(_evaluate_item, item) for item in items]
    done = 0
    for fut in futures:
        results.append(fut.result())
        done += 1
        if progress:
            progress(done)
    return results
