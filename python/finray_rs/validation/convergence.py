"""Mesh convergence of the continuum reference itself, at every reported point.

One scene solved on element sizes h/2, h/4, h/8 (h the strip thickness), read at C1..Ck, T and
B1..Bk; per point and load case the displacement vector on each mesh and, from the three, the
observed order p and the Richardson estimate of the remaining error of the finest mesh,
|Δ₃| / (2ᵖ − 1) with p clipped to [0.5, 3] (a sequence that does not contract gets no
estimate). Written as JSON by ``python -m finray_rs.validation convergence``.
"""

from __future__ import annotations

import math
import time

import numpy as np

__all__ = ["continuum_convergence", "merge_convergence", "richardson_vector"]


def richardson_vector(d1, d2, d3) -> tuple[np.ndarray, float, float]:
    """(extrapolated (2,) [m], observed order p, estimated |error| of d3 [m]) from three
    displacement vectors (2,) on meshes of size 2s, s, s/2. p from the norms of the two
    differences; inf error when the second difference is not smaller than the first."""
    d1, d2, d3 = (np.asarray(v, dtype=float) for v in (d1, d2, d3))
    a, b = float(np.linalg.norm(d2 - d1)), float(np.linalg.norm(d3 - d2))
    if b == 0.0:
        return d3, math.inf, 0.0
    if b >= a:
        return d3, math.nan, math.inf
    p = min(max(math.log2(a / b), 0.5), 3.0)
    err = b / (2.0**p - 1.0)
    return d3 + (d3 - d2) / (2.0**p - 1.0), p, err


def continuum_convergence(name: str = "default", *, factors=(2, 4, 8), forces=(0.2, 0.4, 0.6, 0.8), nodes=None) -> dict:
    """Solve scene ``name`` (finray_rs.validation.continuum.SCENES) at sizes h / factor.

    Returns a JSON-ready dict: ``sizes`` [m], ``points`` (labels C1..Ck, T, B1..Bk),
    ``runs`` (the :func:`solve_scene` result per size) and ``points_error``: per loaded node
    i, force j and point, {"d": |d| on the finest mesh [m], "p": observed order, "error":
    estimated error of the finest mesh [m], "relative": error / |d|}."""
    from .continuum import SCENES, solve_scene

    params = SCENES[name]
    h = float(params.get("h", 0.001))
    runs = []
    for f in factors:
        t0 = time.perf_counter()
        runs.append(solve_scene(params, size=h / f, forces=forces, nodes=nodes, back=True))
        print(f"{name} h/{f}: {runs[-1]['mesh']['n_dofs']} dofs, {time.perf_counter() - t0:.0f} s", flush=True)
    k = runs[0]["n_crossbeams"]
    labels = [f"C{i}" for i in range(1, k + 1)] + ["T"] + [f"B{i}" for i in range(1, k + 1)]
    table: dict = {}
    for i, cases in runs[-1]["cases"].items():
        table[i] = []
        for j in range(len(forces)):
            row = []
            for p in range(len(labels)):
                vs = [r["cases"][i][j][p] for r in runs[-3:]]
                _, order, err = richardson_vector(*vs)
                d = float(np.linalg.norm(vs[-1]))
                row.append({"d": d, "p": order, "error": err, "relative": err / d if d > 0 else math.inf})
            table[i].append(row)
    return {"scene": name, "sizes": [h / f for f in factors], "points": labels, "forces": list(forces),
            "runs": runs, "points_error": table}


def merge_convergence(old: dict, new: dict) -> dict:
    """``old`` with the loaded nodes of ``new`` added (both :func:`continuum_convergence`
    results of one scene, sizes and forces); a node in both takes ``new``'s runs. Each run's
    solve time becomes the sum, and ``time_solve_s_by_nodes`` keeps the parts. A result of
    another scene goes to ``old["more_scenes"]`` (a list of such results, one per scene).
    Raises ValueError when sizes, forces, points or meshes differ."""
    if old.get("scene") != new.get("scene"):
        # another scene: kept beside the first one, under "more_scenes" (merged with its own runs)
        out = dict(old)
        more = [dict(m) for m in old.get("more_scenes", [])]
        same = [j for j, m in enumerate(more) if m["scene"] == new["scene"]]
        if same:
            more[same[0]] = merge_convergence(more[same[0]], new)
        else:
            more.append(new)
        out["more_scenes"] = more
        return out
    for key in ("sizes", "forces", "points"):
        if old.get(key) != new.get(key):
            raise ValueError(f"{key} differs: {old.get(key)!r} (stored) against {new.get(key)!r}")
    out = dict(old)
    runs = []
    for r_old, r_new in zip(old["runs"], new["runs"]):
        if r_old["mesh"]["n_dofs"] != r_new["mesh"]["n_dofs"]:
            raise ValueError(f"mesh differs: {r_old['mesh']['n_dofs']} against {r_new['mesh']['n_dofs']} dofs")
        r = dict(r_old)
        r["cases"] = {**r_old["cases"], **r_new["cases"]}
        parts = dict(r_old.get("time_solve_s_by_nodes", {",".join(r_old["cases"]): r_old["time_solve_s"]}))
        parts[",".join(r_new["cases"])] = r_new["time_solve_s"]
        r["time_solve_s_by_nodes"] = parts
        r["time_solve_s"] = round(sum(parts.values()), 2)
        r["newton_iterations"] = r_old["newton_iterations"] + r_new["newton_iterations"]
        runs.append(r)
    out["runs"] = runs
    out["points_error"] = {**old["points_error"], **new["points_error"]}
    return out
