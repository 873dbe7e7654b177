"""Plain-text tables of numbers with their estimated errors (``11.120 ± 3e-05``), for the main
job (``finray run``): two beam models side by side. Input: the results of
:func:`finray_rs.study.evaluate_design_accurate` (plain data, SI units); the tables show mm
and N and say so in every header. A number whose estimated error exceeds its target is marked
``!`` (:func:`finray_rs.accuracy.format_estimate`)."""

from __future__ import annotations

import csv
import math
from typing import Sequence

from .accuracy import Estimate, format_estimate

__all__ = ["side_by_side_displacements", "components_with_errors", "allowable_side_by_side", "results_csv",
           "cell"]

_MM = 1e3


def _render(header: Sequence[str], body: Sequence[Sequence[str]]) -> list[str]:
    widths = [max(len(r[j]) for r in [header, *body]) for j in range(len(header))]

    def line(cells):
        return "  ".join(c.ljust(widths[0]) if j == 0 else c.rjust(widths[j]) for j, c in enumerate(cells)).rstrip()

    return [line(header), "-" * len(line(["x" * w for w in widths])), *[line(r) for r in body]]


def cell(value, error, tolerance, *, scale: float = _MM, decimals: int = 3) -> str:
    """One table cell: ``N.A.`` for no result, else value ± error (times ``scale``)."""
    if value is None:
        return "N.A."
    return format_estimate(Estimate(float(value), float(error), float(tolerance)), scale=scale, decimals=decimals)


def _d_cell(res: dict, i, f: int) -> str:
    d = res["displacement"][i][f]
    return cell(d, res["errors"]["displacement"][i][f], math.inf if d is None else res["targets"][0] * d)


def side_by_side_displacements(results: dict, forces: Sequence[float]) -> str:
    """|d| [mm] of the loaded node per node and force, one column per (force, model);
    ``results`` = {model name: evaluate_design_accurate result}, in column order."""
    names = list(results)
    first = results[names[0]]
    header = ["node"] + [f"{f:g} N {m}" for f in forces for m in names]
    body = []
    for i in sorted(first["displacement"], key=int):
        body.append([f"node {i}"] + [_d_cell(results[m], i, fj) for fj in range(len(forces)) for m in names])
    return "\n".join(_render(header, body))


def components_with_errors(res: dict, forces: Sequence[float]) -> str:
    """(u, w) [mm] of the loaded node per node and force, each ± its estimated error."""
    header = ["node"] + [f"{c}@{f:g} N" for f in forces for c in ("u", "w")]
    body = []
    t_d = res["targets"][0]
    for i in sorted(res["uw"], key=int):
        row = [f"node {i}"]
        for fj in range(len(forces)):
            uw, d = res["uw"][i][fj], res["displacement"][i][fj]
            for c in range(2):
                row.append("N.A." if uw is None else cell(uw[c], res["errors"]["uw"][i][fj][c], t_d * d))
        body.append(row)
    return "\n".join(_render(header, body))


def _allow_cell(res: dict, i) -> tuple[str, str]:
    a = res["allowable"][i]
    if a["force"] is None:
        return "none found", ""
    return (cell(a["force"], res["errors"]["allowable"][i], res["targets"][1] * a["force"], scale=1.0),
            str(a["kind"]))


def allowable_side_by_side(results: dict) -> str:
    """Maximum allowable force [N] per node (kind beside it) and of the finger, per model."""
    names = list(results)
    first = results[names[0]]
    header = ["node"] + [h for m in names for h in (f"{m} F [N]", f"{m} kind")]
    body = []
    for i in sorted(first["allowable"], key=int):
        body.append([f"node {i}"] + [c for m in names for c in _allow_cell(results[m], i)])
    row = ["finger"]
    for m in names:
        r = results[m]
        d = r["design_allowable"]
        if d is None:
            row += ["none found", ""]
        else:
            row += [cell(d["force"], r["errors"]["design_allowable"], r["targets"][1] * d["force"], scale=1.0),
                    f"node {d['node']}"]
    body.append(row)
    return "\n".join(_render(header, body))


def results_csv(results: dict, forces: Sequence[float], path) -> None:
    """Long-format CSV: model, node, force [N], |d|, u, w [mm] each with its estimated error
    [mm], and the node's maximum allowable force [N] with its error and kind."""
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(["model", "node", "force_N", "d_mm", "d_err_mm", "u_mm", "u_err_mm", "w_mm", "w_err_mm",
                    "allowable_N", "allowable_err_N", "allowable_kind", "status"])
        for m, res in results.items():
            for i in sorted(res["displacement"], key=int):
                a = res.get("allowable", {}).get(i, {"force": None, "kind": None})
                a_err = res["errors"].get("allowable", {}).get(i)
                for fj, f in enumerate(forces):
                    d, uw = res["displacement"][i][fj], res["uw"][i][fj]
                    e_d, (e_u, e_w) = res["errors"]["displacement"][i][fj], res["errors"]["uw"][i][fj]
                    if d is None:
                        w.writerow([m, i, f"{f:g}"] + [""] * 9 + ["failed"])
                        continue
                    w.writerow([m, i, f"{f:g}", f"{d * _MM:.10g}", f"{e_d * _MM:.3g}", f"{uw[0] * _MM:.10g}",
                                f"{e_u * _MM:.3g}", f"{uw[1] * _MM:.10g}", f"{e_w * _MM:.3g}",
                                "" if a["force"] is None else f"{a['force']:.10g}",
                                "" if a_err is None else f"{a_err:.3g}", a["kind"] or "", "ok"])
