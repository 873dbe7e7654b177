"""Beam model against the stored continuum reference: the paper's error tables.

Pure numpy + the compiled core (no gmsh, no scipy): usable in CI from the stored JSON.

Error ratio of a cell (node i, force F) = (|d_beam(Ci)| − |d_cont(Ci)|) / |d_cont(Ci)|, the
signed relative error of the displacement magnitude at the loaded junction Ci (positive =
the beam model is too compliant). Per node: mean and population SD over the forces, as in
the paper's tables (see :mod:`finray_rs.tables`).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

__all__ = [
    "REFERENCE_PATH",
    "load_reference",
    "dump_reference",
    "check_reference",
    "beam_displacements",
    "error_table",
    "markdown_table",
    "timed_beam",
]

REFERENCE_PATH = Path(__file__).with_name("continuum_reference.json")
"""The stored continuum reference (made by ``python -m finray_rs.validation continuum``)."""

BEAM_ELEMS_PER_SEGMENT = 64
"""Beam mesh of the comparison. The co-rotational beam converges as (elements)^-2 here: on
the default finger, 0.8 N at node 1, |d| = 4.6823, 4.7292, 4.7412, 4.7442, 4.7450 mm with
4, 8, 16, 32, 64 elements per segment, so 64 is within 2e-4 of the limit (Richardson)."""


def load_reference(path: str | Path = REFERENCE_PATH) -> dict:
    """The stored continuum reference as a dict (schema: :func:`check_reference`)."""
    with open(path, encoding="utf-8") as fh:
        ref = json.load(fh)
    check_reference(ref)
    return ref


def _round(x, digits: int = 10):
    if isinstance(x, float):
        return float(f"{x:.{digits}g}")
    if isinstance(x, list):
        return [_round(v, digits) for v in x]
    if isinstance(x, dict):
        return {k: _round(v, digits) for k, v in x.items()}
    return x


def dump_reference(ref: dict, path: str | Path) -> None:
    """Write a reference compactly: floats to 10 significant digits, one line per load case."""
    check_reference(ref)
    ref = _round(ref)
    head = {k: v for k, v in ref.items() if k != "scenes"}
    out = ["{"]
    for k, v in head.items():
        out.append(f" {json.dumps(k)}: {json.dumps(v)},")
    out.append(' "scenes": {')
    names = list(ref["scenes"])
    for n_i, name in enumerate(names):
        sc = ref["scenes"][name]
        out.append(f"  {json.dumps(name)}: {{")
        items = [(k, v) for k, v in sc.items() if k != "cases"]
        for k, v in items:
            out.append(f"   {json.dumps(k)}: {json.dumps(v)},")
        out.append('   "cases": {')
        keys = list(sc["cases"])
        for c_i, i in enumerate(keys):
            out.append(f"    {json.dumps(i)}: {json.dumps(sc['cases'][i])}" + ("," if c_i < len(keys) - 1 else ""))
        out.append("   }")
        out.append("  }" + ("," if n_i < len(names) - 1 else ""))
    out.append(" }")
    out.append("}")
    with open(path, "w", encoding="utf-8") as fh:
        fh.write("\n".join(out) + "\n")


def check_reference(ref: dict) -> None:
    """Raise ``ValueError`` unless ``ref`` has the reference schema.

    Top level: ``command`` (str), ``element``, ``nu``, ``size`` (element size [m]),
    ``versions`` (dict), ``scenes`` (dict name -> scene). A scene: ``params`` (FinRay
    keyword arguments), ``n_crossbeams`` k, ``forces`` (list), ``cases`` {"1".."k": one entry
    per force, each k + 1 points (C1..Ck, T) of finite (u, w) [m]}.
    """
    for key in ("command", "element", "nu", "size", "versions", "scenes"):
        if key not in ref:
            raise ValueError(f"continuum reference: missing key {key!r}")
    if not ref["scenes"]:
        raise ValueError("continuum reference: no scenes")
    for name, sc in ref["scenes"].items():
        for key in ("params", "n_crossbeams", "forces", "cases"):
            if key not in sc:
                raise ValueError(f"scene {name!r}: missing key {key!r}")
        k = int(sc["n_crossbeams"])
        if sorted(sc["cases"], key=int) != [str(i) for i in range(1, k + 1)]:
            raise ValueError(f"scene {name!r}: cases must be nodes 1..{k}")
        for i, rows in sc["cases"].items():
            a = np.asarray(rows, dtype=float)
            if a.shape != (len(sc["forces"]), k + 1, 2) or not np.all(np.isfinite(a)):
                raise ValueError(f"scene {name!r} node {i}: expected finite {(len(sc['forces']), k + 1, 2)} (u, w)")


def beam_displacements(
    params: dict, forces, *, elems_per_segment: int = BEAM_ELEMS_PER_SEGMENT, joints: dict | None = None, **options
):
    """Beam (u, w) [m] of the loaded junction: dict i -> (len(forces), 2), for i = 1..k.

    ``joints``: None for the plain :class:`finray_rs.FinRay`, else keyword arguments of
    :class:`finray_rs.joints.JointFinRay` (rigid_zones, modulus, nu, ...).
    """
    from .. import FinRay
    from ..joints import JointFinRay

    finger: FinRay | JointFinRay
    if joints is None:
        finger = FinRay(**params, elems_per_segment=elems_per_segment)
    else:
        finger = JointFinRay(**params, **joints, elems_per_segment=elems_per_segment)
    out = {}
    for i in range(1, finger.n_crossbeams + 1):
        rows = []
        for F in forces:
            sol = finger.solve(i, float(F), **options)
            rows.append(sol.displacements[finger.node(i), :2])
        out[i] = np.array(rows)
    return out


def error_table(scene: dict, beam: dict) -> np.ndarray:
    """(k, n_forces) signed error ratios of |d| at the loaded node, beam vs continuum."""
    k = int(scene["n_crossbeams"])
    err = np.empty((k, len(scene["forces"])))
    for i in range(1, k + 1):
        cont = np.asarray(scene["cases"][str(i)], dtype=float)[:, i - 1, :]  # loaded node Ci
        dc = np.hypot(cont[:, 0], cont[:, 1])
        db = np.hypot(beam[i][:, 0], beam[i][:, 1])
        err[i - 1] = (db - dc) / dc
    return err


def markdown_table(scene: dict, beam: dict, title: str) -> str:
    """The paper's error table as Markdown: node rows, force columns, mean and SD (%)."""
    err = 100.0 * error_table(scene, beam)
    forces = scene["forces"]
    head = "| node | " + " | ".join(f"{f:g} N" for f in forces) + " | mean | SD | cont. \\|d\\| at 0.8 N [mm] |"
    lines = [f"**{title}**", "", head, "|" + "---|" * (len(forces) + 4)]
    for i, row in enumerate(err, start=1):
        cont = np.asarray(scene["cases"][str(i)], dtype=float)[-1, i - 1]
        cells = " | ".join(f"{x:+.2f}" for x in row)
        lines.append(
            f"| {i} | {cells} | {row.mean():+.2f} | {row.std():.2f} | {1e3 * math.hypot(*cont):.3f} |"
        )
    a = np.abs(err)
    lines.append("")
    lines.append(f"mean \\|error\\| {a.mean():.2f} %, max \\|error\\| {a.max():.2f} %, mean signed {err.mean():+.2f} %")
    return "\n".join(lines)


def timed_beam(params: dict, forces, *, repeats: int = 3, **kw) -> tuple[dict, float]:
    """:func:`beam_displacements` and its median wall time [s] over ``repeats`` runs
    (model build included: the joint model's mesh is built in Python)."""
    import time

    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = beam_displacements(params, forces, **kw)
        times.append(time.perf_counter() - t0)
    return out, float(np.median(times))
