"""The numbers ``finray optimize`` prints, on meshes meeting the accuracy targets.

The grid is screened on one coarse mesh (:func:`finray_rs.optimize.optimize_grid`); every
design it then reports — the optimum and the Pareto front — is re-evaluated here with
:func:`finray_rs.accuracy.converge` (4, 8, 16, ... elements per segment) so that its
compliance [m/N] and allowable force [N] meet their targets and carry their estimated errors.
The optimum is the most compliant design whose *re-evaluated* allowable force meets the bound:
candidates are taken in order of screened compliance among those whose screened allowable force
is within :data:`SCREEN_MARGIN` of the bound (the screening mesh's own error).
"""

from __future__ import annotations

import math

from .accuracy import DISPLACEMENT_TARGET, FORCE_TARGET, converge
from .optimize import evaluate_tradeoff

__all__ = ["accurate_tradeoff", "refine_result", "SCREEN_MARGIN"]

#: Relative margin on the bound when picking candidates from the screening (its error at 8
#: elements per segment is a few percent).
SCREEN_MARGIN = 0.1


def accurate_tradeoff(design: dict, node: int = 2, force: float = 0.4, *, model: str = "joint",
                      targets: tuple[float, float] = (DISPLACEMENT_TARGET, FORCE_TARGET), max_elems: int = 64) -> dict:
    """:func:`finray_rs.optimize.evaluate_tradeoff` on the mesh meeting ``targets``
    (compliance relative to itself, allowable force relative to itself), plus
    ``compliance_error`` [m/N], ``allowable_error`` [N] (inf: not converged), ``met`` and
    ``elems_per_segment``."""
    t_d, t_f = targets

    def evaluate(n):
        r = evaluate_tradeoff(design, node, force, n, model)
        label = None if r["allowable_node"] is None else f"{r['allowable_node']}:{r['kind']}"
        return {"c": r["compliance"] if r["valid"] else None, "F": (r["allowable"], label)}, r

    def tol(key, vals):
        v = vals[key]
        return (t_d if key == "c" else t_f) * abs(v) if math.isfinite(v) else math.inf

    conv = converge(evaluate, tol, max_elems=max_elems)
    out = dict(conv.result)
    out["compliance_error"] = conv.estimates["c"].error if "c" in conv.estimates else math.inf
    out["allowable_error"] = conv.estimates["F"].error if "F" in conv.estimates else math.inf
    out["met"] = bool(conv.met)
    out["elems_per_segment"] = conv.elems_per_segment
    out["seconds"] = conv.seconds
    return out


def refine_result(res, *, node: int, force: float, model: str, targets: tuple[float, float],
                  max_elems: int = 64) -> dict:
    """Re-evaluate the screened optimum and front of ``res`` (an OptimizeResult).

    Returns {"best": the refined optimum or None, "front": the refined front designs (same
    order), "tried": designs re-evaluated while looking for the optimum, "seconds": cost}."""
    cache: dict = {}

    def refined(r):
        key = repr(sorted(r["design"].items()))
        if key not in cache:
            cache[key] = accurate_tradeoff(r["design"], node, force, model=model, targets=targets,
                                           max_elems=max_elems)
        return cache[key]

    bound = res.min_allowable
    candidates = [r for r in res.evaluated if r["valid"] and math.isfinite(r["compliance"])
                  and r["allowable"] >= bound * (1 - SCREEN_MARGIN)]
    candidates.sort(key=lambda r: -r["compliance"])
    best = None
    for r in candidates:
        a = refined(r)
        if a["allowable"] - a["allowable_error"] >= bound and math.isfinite(a["compliance"]):
            best = a
            break
    front = [refined(r) for r in res.front]
    return {"best": best, "front": front, "tried": len(cache),
            "seconds": sum(v["seconds"] for v in cache.values())}
