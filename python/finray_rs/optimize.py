"""Design optimization: the most compliant Fin-Ray finger whose maximum allowable force stays
above a bound, searched over a grid of designs (the paper's four parameters plus rib and side
thickness), on any ``concurrent.futures.Executor``.

Objective (default): compliance at a loaded node, |d| / F [m/N] under a reference force F at
contact junction ``node`` (the softer the finger, the better it wraps an object).
Constraint: the finger's maximum allowable force — the smallest over its nodes of the first
critical load on the path (:meth:`finray_rs.FinRay.max_allowable_force`) — at least
``min_allowable``. The trade-off curve is the Pareto front of (compliance, allowable force).
"""

from __future__ import annotations

import itertools
import math
from concurrent.futures import Executor
from dataclasses import dataclass
from typing import Callable, Sequence

from ._validate import integer, number
from .errors import ConvergenceError, GeometryError, OptionsError
from .selfcontact import SelfContactError
from .joints import build_finger

__all__ = ["default_grid", "evaluate_tradeoff", "optimize_grid", "OptimizeResult", "pareto_front"]


def default_grid() -> dict[str, list]:
    """Design grid: crossbeams, top angle, inclination (radians), connection, rib and side
    thickness h [m]."""
    return {
        "n_crossbeams": [2, 3, 4, 5, 6],
        "top_angle": [math.radians(a) for a in (20, 25, 30, 35, 40)],
        "inclination": [math.radians(a) for a in (-10, -5, 0, 5, 10)],
        "connection": ["rigid", "simple"],
        "h_ribs": [0.0008, 0.001, 0.0012],
        "h_sides": [0.0008, 0.001, 0.0012],
    }


def _finger_kwargs(design: dict) -> dict:
    d = dict(design)
    h_ribs = d.pop("h_ribs", None)
    h_sides = d.pop("h_sides", None)
    if h_ribs is not None or h_sides is not None:
        hs = 0.001 if h_sides is None else h_sides
        d["h"] = {"contact": hs, "back": hs, "ribs": 0.001 if h_ribs is None else h_ribs}
    return d


def evaluate_tradeoff(design: dict, node: int = 2, force: float = 0.4, elems_per_segment: int = 8,
                      model: str = "paper") -> dict:
    """Compliance |d|/F [m/N] at contact junction ``node`` under ``force`` [N], and the
    finger's maximum allowable force [N] (smallest over its nodes; inf if none was found
    before a node moved one finger height). ``valid`` is False for impossible geometry.
    ``model``: "paper" (FinRay) or "joint" (JointFinRay)."""
    out = {"design": dict(design), "valid": True, "compliance": math.nan, "allowable": math.nan,
           "allowable_node": None, "kind": None}
    try:
        finger = build_finger(model, _finger_kwargs(design), elems_per_segment=elems_per_segment)
    except GeometryError as exc:
        out.update(valid=False, reason=str(exc))
        return out
    if node > finger.n_crossbeams:
        out.update(valid=False, reason=f"node {node} does not exist with {finger.n_crossbeams} ribs")
        return out
    try:
        sol = finger.solve(node, force)
        out["compliance"] = sol.displacement(finger.node(node)) / force
    except (ConvergenceError, SelfContactError) as exc:  # past collapse, or folded, at the reference force
        out.update(compliance=math.inf, reason=str(exc).splitlines()[0])
    best: tuple = (math.inf, None, None)
    for i in range(1, finger.n_crossbeams + 1):
        try:
            a = finger.max_allowable_force(i)
        except ConvergenceError as exc:  # the path could not be traced: no allowable force known
            out.update(valid=False, reason=f"maximum allowable force at node {i}: {str(exc).splitlines()[0]}")
            return out
        if a.found and a.force < best[0]:
            best = (float(a.force), i, a.kind)
    out["allowable"], out["allowable_node"], out["kind"] = best
    return out


def _evaluate(item):
    design, node, force, eps, model = item
    return evaluate_tradeoff(design, node, force, eps, model)


def pareto_front(results: Sequence[dict]) -> list[dict]:
    """Designs not dominated in (higher compliance, higher allowable force), by compliance."""
    pts = [r for r in results if r["valid"] and math.isfinite(r["compliance"])]
    pts.sort(key=lambda r: (-r["compliance"], -r["allowable"]))
    front, best_allow = [], -math.inf
    for r in pts:
        if r["allowable"] > best_allow:
            front.append(r)
            best_allow = r["allowable"]
    return front


@dataclass
class OptimizeResult:
    """best: the most compliant feasible design (None if none is feasible); evaluated: every
    design's evaluation; front: the Pareto front (trade-off curve)."""

    best: dict | None
    evaluated: list[dict]
    front: list[dict]
    min_allowable: float


def optimize_grid(
    min_allowable: float,
    grid: dict[str, list] | None = None,
    *,
    node: int = 2,
    force: float = 0.4,
    elems_per_segment: int = 8,
    executor: Executor | None = None,
    progress: Callable[[int], None] | None = None,
    model: str = "paper",
) -> OptimizeResult:
    """Exhaustive search of ``grid`` (every combination of its values) for the most compliant
    design with allowable force >= ``min_allowable`` [N]; ``model`` "paper" or "joint"."""
    min_allowable = number("min_allowable [N]", min_allowable, positive=True)
    node = integer("node", node, minimum=1)
    force = number("force [N]", force, positive=True)
    grid = default_grid() if grid is None else grid
    keys = list(grid)
    designs = [dict(zip(keys, values)) for values in itertools.product(*(grid[k] for k in keys))]
    ks = [d.get("n_crossbeams", 4) for d in designs]
    if designs and all(isinstance(k, int) and node > k for k in ks):
        raise OptionsError(
            f"node {node} does not exist on any design of the grid (contact junctions 1..k, "
            f"k = n_crossbeams <= {max(ks)})"
        )
    items = [(d, node, force, elems_per_segment, model) for d in designs]
    results = []
    if executor is None:
        for n, it in enumerate(items, 1):
            results.append(_evaluate(it))
            if progress:
                progress(n)
    else:
        futures = [executor.submit(_evaluate, it) for it in items]
        for n, fut in enumerate(futures, 1):
            results.append(fut.result())
            if progress:
                progress(n)
    feasible = [r for r in results if r["valid"] and math.isfinite(r["compliance"]) and r["allowable"] >= min_allowable]
    best = max(feasible, key=lambda r: r["compliance"]) if feasible else None
    return OptimizeResult(best, results, pareto_front(results), min_allowable)
