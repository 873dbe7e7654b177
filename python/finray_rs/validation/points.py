"""Beam models against the stored continuum at every stored point: C1..Ck and the tip T, for
every loaded node and force (not only the loaded junction).

Error of a point = (|d_beam(p)| − |d_cont(p)|) / |d_cont(p)|, signed, in % (+ = the beam is too
compliant there), the paper's measure applied at every point. The beam side is solved on 8,
16 and 32 elements per segment and its own discretization error is estimated from the three
(:func:`finray_rs.accuracy.richardson_error`) and printed, so the tables show the model's error
and not the mesh's. The continuum's own error is known where
``python -m finray_rs.validation convergence`` was run (see :func:`continuum_error_note`).

Regenerate every table: ``python -m finray_rs.validation points > docs/validation_points.md``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ..accuracy import richardson_error
from ..joints import build_finger

__all__ = ["beam_points", "point_errors", "scene_tables", "CONVERGENCE_PATH", "continuum_error_note",
           "converged_point_table", "reference_error_bound", "reference_shift", "FITTED_ON", "role",
           "load_convergence"]

#: The continuum's own mesh convergence (default scene), made by ``validation convergence``.
CONVERGENCE_PATH = Path(__file__).with_name("continuum_convergence.json")

#: The scenes the joint model's rigid-zone factor ζ (joints.DEFAULT_RIGID_ZONES = 0.38) was fitted
#: on: the default finger against its mesh-converged continuum (loads at C1..C4, every point
#: C1..C4, T, B1..B4, four forces; ζ ∈ {0.36, 0.37, 0.38, 0.39, 0.40}, least mean |error|),
#: docs/validation.md. Every other scene is held out. The paper model has no fitted factor.
FITTED_ON = ("default",)

MESHES = (8, 16, 32)


def role(name: str, model: str) -> str:
    """"fitted on" / "held out" (the joint model's ζ) or "no fit" (the paper model)."""
    if model != "joint":
        return "no fit"
    return "fitted on" if name in FITTED_ON else "held out"


def beam_points(params: dict, forces, model: str, elems_per_segment: int, plane: str = "stress") -> dict:
    """{i: (n_forces, k + 1, 2) (u, w) [m] at C1..Ck, T} of ``model`` under F at Ci; the
    joint model takes the continuum's ``plane`` (its plane-strain modulus for "strain")."""
    if model == "joint" and plane == "strain":
        from ..joints import JointFinRay

        finger = JointFinRay(**params, modulus="plane_strain", elems_per_segment=elems_per_segment)
    else:
        finger = build_finger(model, params, elems_per_segment=elems_per_segment)
    k = finger.n_crossbeams
    pts = [finger.node(j) for j in range(1, k + 1)] + [int(finger.tip)]
    out = {}
    for i in range(1, k + 1):
        out[i] = np.array([finger.solve(i, float(F)).displacements[pts, :2] for F in forces])
    return out


def point_errors(scene: dict, model: str) -> tuple[dict, float]:
    """({i: (n_forces, k + 1) signed relative errors of |d| at C1..Ck, T}, the largest
    estimated relative discretization error of the beam's |d| over all points [-])."""
    params, forces = scene["params"], scene["forces"]
    levels = [beam_points(params, forces, model, n, scene.get("plane", "stress")) for n in MESHES]
    errs, worst = {}, 0.0
    for i in levels[-1]:
        cont = np.linalg.norm(np.asarray(scene["cases"][str(i)], dtype=float), axis=-1)
        d = [np.linalg.norm(lv[i], axis=-1) for lv in levels]
        errs[i] = (d[-1] - cont) / cont
        # a sequence whose total change is below 1e-4 of |d| counts as settled (converged)
        est = np.vectorize(lambda a, b, t: richardson_error(a, b, tolerance=t))(d[1] - d[0], d[2] - d[1], 1e-3 * d[-1])
        worst = max(worst, float(np.max(est / d[-1])))
    return errs, worst


def load_convergence(path: Path = CONVERGENCE_PATH) -> list[dict]:
    """The convergence runs stored at ``path``, one dict per scene (the first scene, then its
    ``more_scenes``); [] without the file."""
    if not path.exists():
        return []
    with open(path, encoding="utf-8") as fh:
        conv = json.load(fh)
    return [conv] + list(conv.get("more_scenes", []))


def continuum_error_note(path: Path = CONVERGENCE_PATH) -> str:
    """One paragraph on the continuum's own error at every point, from the convergence runs."""
    convs = load_convergence(path)
    if not convs:
        return ("The continuum's own discretization error at every point has not been measured "
                "(run `python -m finray_rs.validation convergence`).")
    parts = []
    for conv in convs:
        cells = [c for rows in conv["points_error"].values() for row in rows for c in row]
        rel = [c["relative"] for c in cells if c["relative"] is not None and math.isfinite(c["relative"])]
        nonconv = len(cells) - len(rel)
        sizes = ", ".join(f"h/{round(0.001 / s)}" for s in conv["sizes"])
        nodes = ", ".join(f"C{i}" for i in sorted(conv["points_error"], key=int))
        parts.append(f"scene {conv['scene']!r} loaded at {nodes} (sizes {sizes}, points {', '.join(conv['points'])}): "
                     f"median {100 * float(np.median(rel)):.3f} %, max {100 * max(rel):.3f} % of |d| over "
                     f"{len(rel)} point-cases ({nonconv} without an estimate: no contraction)")
    return ("Continuum's own error, the estimated remaining error of the finest mesh (Richardson with the "
            "observed order): " + "; ".join(parts) + ". The stored reference is the h/4 mesh; its own error "
            "is the h/4 → finest change plus this.")


def scene_tables(name: str, scene: dict, model: str) -> tuple[list[str], dict]:
    """Markdown lines of one scene (rows: loaded node; columns: points; cell: mean over the
    forces, and the largest |error| in brackets) and its summary numbers."""
    errs, beam_err = point_errors(scene, model)
    k = int(scene["n_crossbeams"])
    labels = [f"C{j}" for j in range(1, k + 1)] + ["T"]
    lines = [f"**{name}** ({model}, ζ {role(name, model)}; beam mesh error at most {100 * beam_err:.3f} % of |d|)", "",
             "| loaded node | " + " | ".join(labels) + " |", "|" + "---|" * (k + 2)]
    loaded: list[float] = []
    other: list[float] = []
    tip: list[float] = []
    for i in sorted(errs):
        e = 100 * errs[i]
        cells = []
        for p in range(k + 1):
            col = e[:, p]
            cells.append(f"{col.mean():+.2f} ({np.abs(col).max():.2f})")
            (loaded if p == i - 1 else tip if p == k else other).extend(np.abs(col).tolist())
        lines.append(f"| {i} | " + " | ".join(cells) + " |")
    summary = {"loaded": (np.mean(loaded), np.max(loaded)), "other": (np.mean(other), np.max(other)) if other
               else (math.nan, math.nan), "tip": (np.mean(tip), np.max(tip)), "beam_error": 100 * beam_err}
    return lines, summary


def reference_error_bound(path: Path = CONVERGENCE_PATH) -> float:
    """The stored h/4 reference's own error, relative [-]: the largest (|d(h/4) − d∞| + the
    limit's remaining error) / |d∞| over every point-case of the convergence run (d∞ the
    Richardson limit of h/2, h/4, h/8); nan without the run. Measured on its scene and load
    nodes only and carried to the other scenes as a bound (docs/validation.md)."""
    from .convergence import richardson_vector

    convs = load_convergence(path)
    if not convs:
        return math.nan
    worst = 0.0
    for conv in convs:
        runs = conv["runs"]
        for i, cases in runs[-1]["cases"].items():
            for j in range(len(conv["forces"])):
                for p in range(len(conv["points"])):
                    vs = [r["cases"][i][j][p] for r in runs[-3:]]
                    ext, _, err = richardson_vector(*vs)
                    dc = float(np.linalg.norm(ext))
                    worst = max(worst, (abs(float(np.linalg.norm(vs[1])) - dc) + err) / dc)
    return worst


def converged_point_table(model: str, path: Path = CONVERGENCE_PATH, scene: str = "default",
                          options: dict | None = None) -> list[str]:
    """Markdown: ``model`` against the mesh-converged continuum of the convergence run, at every
    point C1..Ck, T, B1..Bk: signed error of |d| (%) against the Richardson-extrapolated
    continuum, ± the continuum's remaining error (its estimate for the finest mesh, %), and the
    error against the stored h/4 mesh for comparison. ``scene``: which of the stored scenes
    (:func:`load_convergence`); ``options``: JointFinRay keywords other than the defaults (model
    "joint" only). Empty without that scene's run."""
    from .convergence import richardson_vector

    convs = [c for c in load_convergence(path) if c["scene"] == scene]
    if not convs:
        return []
    conv = convs[0]
    runs, labels, forces = conv["runs"], conv["points"], conv["forces"]
    params = runs[-1]["params"]
    k = int(runs[-1]["n_crossbeams"])
    if options:
        from ..joints import JointFinRay

        if model != "joint":
            raise ValueError("options are JointFinRay keywords: model must be 'joint'")
        finger = JointFinRay(**params, **options, elems_per_segment=32)
    else:
        finger = build_finger(model, params, elems_per_segment=32)
    pts = [finger.node(j) for j in range(1, k + 1)] + [int(finger.tip)] + [int(finger.back_junctions[j])
                                                                          for j in range(1, k + 1)]
    lines = [f"**{conv['scene']}, {model} model (ζ {role(conv['scene'], model)}), against the mesh-converged "
             f"continuum, loads at {', '.join('C' + i for i in sorted(runs[-1]['cases'], key=int))}** (Richardson over "
             f"h/2, h/4, h/8 with the observed order; cell: error % ± the continuum's remaining error %, "
             f"then [error against the h/4 mesh])", "",
             "| loaded node, force | " + " | ".join(labels) + " |", "|" + "---|" * (len(labels) + 1)]
    groups: dict = {"loaded junction": [], "other junctions": [], "tip": [], "back junctions": []}
    for i in sorted(runs[-1]["cases"], key=int):
        for j, F in enumerate(forces):
            sol = finger.solve(int(i), float(F))
            cells = []
            for p, node in enumerate(pts):
                vs = [r["cases"][i][j][p] for r in runs[-3:]]
                ext, _, err = richardson_vector(*vs)
                dc, d4 = float(np.linalg.norm(ext)), float(np.linalg.norm(vs[1]))
                db = float(np.linalg.norm(sol.displacements[node, :2]))
                e, r = 100 * (db - dc) / dc, 100 * err / dc
                cells.append(f"{e:+.2f} ± {r:.2f} [{100 * (db - d4) / d4:+.2f}]")
                label = labels[p]
                g = ("loaded junction" if label == f"C{i}" else "tip" if label == "T" else
                     "back junctions" if label.startswith("B") else "other junctions")
                groups[g].append((abs(e), r))
            lines.append(f"| {i}, {F:g} N | " + " | ".join(cells) + " |")
    lines += ["", f"Summary ({model} model against the extrapolated continuum; \"worst + its error\" is the "
              "largest |error| plus the continuum's remaining error there, the bound the target must meet):", "",
              "| points | mean abs. error % | max abs. error % | worst + its error % | target (mean / max) | met |",
              "|---|---|---|---|---|---|"]
    for g, vals in groups.items():
        if not vals:
            continue
        table = np.array(vals)  # (n, 2): |error|, remaining error [%]
        worst = table[np.argmax(table[:, 0])]
        met = table[:, 0].mean() <= 1.0 and worst[0] + worst[1] <= 2.0
        lines.append(f"| {g} | {table[:, 0].mean():.2f} | {worst[0]:.2f} | {worst[0] + worst[1]:.2f} | 1 / 2 | "
                     f"{'yes' if met else '**no**'} |")
    return lines


def reference_shift(path: Path = CONVERGENCE_PATH) -> tuple[float, float]:
    """(smallest, largest) signed (|d(h/4)| − |d∞|) / |d∞| [-] over the convergence run's
    point-cases (d∞ the Richardson limit): negative = the stored h/4 mesh is stiffer; (nan, nan)
    without the run."""
    from .convergence import richardson_vector

    convs = load_convergence(path)
    if not convs:
        return math.nan, math.nan
    shifts = []
    for conv in convs:
        runs = conv["runs"]
        for i in runs[-1]["cases"]:
            for j in range(len(conv["forces"])):
                for p in range(len(conv["points"])):
                    vs = [r["cases"][i][j][p] for r in runs[-3:]]
                    dc = float(np.linalg.norm(richardson_vector(*vs)[0]))
                    shifts.append((float(np.linalg.norm(vs[1])) - dc) / dc)
    return min(shifts), max(shifts)
