"""The paper's four design studies repeated on a grasp (docs/grasp.md).

Each design of :func:`finray_rs.study.paper_studies` (crossbeams, top angle, inclination,
connection) is made into a mirrored gripper that closes by ``travel`` on a free cylinder of
radius R (10 and 20 mm) centred at one of two heights (those of C2 and C3 of the default finger,
28.8 and 43.2 mm, the same for every design so the designs meet the same object), with
friction μ = 0.5. Per case: the squeeze force at the final travel, the hold force (largest
pull along +y before the object slips), the contact length and wrap angle on one finger, the
peak line pressure, and how far the object was drawn toward the base.

A case that cannot be completed says why (``status``: the named error, e.g. the fingers
touching each other) instead of reporting a number from a wrong state.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Sequence

from .accuracy import FORCE_TARGET, Estimate, format_estimate
from .study import Progress, paper_studies

__all__ = ["GraspCase", "grasp_case", "grasp_study", "grasp_study_table", "HEIGHTS", "RADII"]

#: Object heights [m]: C2 and C3 of the default finger.
HEIGHTS = (0.0288, 0.0432)
#: Cylinder radii [m].
RADII = (0.010, 0.020)


@dataclass
class GraspCase:
    """One design on one object: lengths in m, forces in N, angles in rad, pressure N/m."""

    study: str
    label: str
    radius: float
    height: float
    status: str
    squeeze: float = math.nan
    hold: float = math.nan
    hold_error: float = math.nan
    contact_length: float = math.nan
    wrap_angle: float = math.nan
    peak_pressure: float = math.nan
    drawn_in: float = math.nan
    seconds: float = 0.0
    #: mesh error estimates (Richardson from the same case on half the elements per segment,
    #: |F_h − F_2h| / 3; NaN when the coarse case failed): squeeze, drawn-in; the hold force's
    #: from three meshes (a quarter as many elements too, :func:`finray_rs.grasp.three_mesh_error`)
    squeeze_mesh_error: float = math.nan
    hold_mesh_error: float = math.nan
    drawn_in_mesh_error: float = math.nan
    #: did the hold force's three meshes contract at second order? (False: ``hold_mesh_error``
    #: is the largest successive difference and the hold force is reported with ``!``)
    hold_mesh_contracting: bool = False
    #: the mesh the numbers come from (elements per segment)
    elems_per_segment: int = 0


def grasp_case(study: str, label: str, params: dict, radius: float, height: float, *, travel: float = 0.020,
               steps: int = 20, mu: float = 0.5, elems_per_segment: int = 4, max_elems: int | None = None,
               target: float = FORCE_TARGET, max_pull: float = 10.0) -> GraspCase:
    """Close a mirrored gripper of ``FinRay(**params)`` on the cylinder and measure it.

    The case runs on ``elems_per_segment``, on half and on a quarter as many: the mesh error
    of the squeeze and the drawn-in distance is Richardson's for second-order elements from the
    finest two, |F_h − F_2h| / 3; the hold force's comes from all three
    (:func:`finray_rs.grasp.three_mesh_error`: where its successive differences do not contract
    at second order, the largest of them, and the hold force misses its target). Where the
    squeeze's or the hold force's estimated error is above ``target`` (relative; the hold
    force's search and step error counted too), the mesh is doubled, up to ``max_elems``
    (default: no refinement), and the finest meshes are reported; ``GraspCase.elems_per_segment``
    says which mesh the numbers come from."""
    from . import FinRay
    from .contact import Circle
    from .errors import FinRayError
    from .grasp import Gripper, grasp, hold_force, three_mesh_error

    t0 = time.perf_counter()
    case = GraspCase(study, label, radius, height, "ok")
    top = elems_per_segment if max_elems is None else max(int(max_elems), elems_per_segment)

    def run(eps: int):
        g = Gripper(FinRay(elems_per_segment=eps, **params), opening=2 * radius + 0.004)
        closed = grasp(g, Circle(radius, y=height, friction=mu, free=True), travel=travel, steps=steps)
        return closed, hold_force(closed, max_force=max_pull, rel_step=0.02)

    def fill(eps: int, closed, h) -> None:
        case.elems_per_segment = eps
        case.squeeze = float(closed.squeeze[-1])
        case.hold, case.hold_error = h.force, h.error
        case.contact_length = float(closed.contact_length[-1, 0])
        case.wrap_angle = float(closed.wrap_angle[-1, 0])
        case.peak_pressure = float(closed.peak_pressure[-1])
        case.drawn_in = float(height - closed.pose[-1, 1])

    #: the hold force per mesh (NaN: the case failed there), for its three-mesh error
    holds: dict[int, float] = {}
    runs: dict[int, tuple | None] = {}

    def run_at(eps: int):
        """The case on ``eps`` elements per segment (None where it fails), computed once."""
        if eps not in runs:
            try:
                done = run(eps)
            except FinRayError:
                runs[eps], holds[eps] = None, math.nan
            else:
                runs[eps], holds[eps] = done, done[1].force
        return runs[eps]

    def mesh_errors(eps: int) -> None:
        coarse = run_at(eps // 2) if eps >= 2 else None
        if eps >= 4:
            run_at(eps // 4)
        if coarse is not None:
            case.squeeze_mesh_error = abs(case.squeeze - float(coarse[0].squeeze[-1])) / 3
            case.drawn_in_mesh_error = abs(case.drawn_in - float(height - coarse[0].pose[-1, 1])) / 3
        else:
            case.squeeze_mesh_error = case.drawn_in_mesh_error = math.nan
        est = three_mesh_error([holds.get(e, math.nan) for e in (eps // 4, eps // 2, eps)])
        case.hold_mesh_error, case.hold_mesh_contracting = est.error, est.contracting

    def meets_target() -> bool:
        return (case.squeeze_mesh_error <= target * abs(case.squeeze)
                and case.hold_mesh_contracting
                and max(case.hold_error, case.hold_mesh_error) <= target * abs(case.hold))

    eps = elems_per_segment
    try:
        fine = run(eps)
    except FinRayError as e:
        case.status = f"{type(e).__name__}: {e}"
        case.seconds = time.perf_counter() - t0
        return case
    runs[eps], holds[eps] = fine, fine[1].force
    fill(eps, *fine)
    mesh_errors(eps)
    # refine while a force misses its target (a NaN estimate, a coarse case failed, or a hold
    # force whose meshes do not contract, refines too)
    while 2 * eps <= top and not meets_target():
        try:
            finer = run(2 * eps)
        except FinRayError as e:
            case.status = f"ok on {eps} elements per segment; {2 * eps} failed: {type(e).__name__}: {e}"
            break
        fine, eps = finer, 2 * eps
        runs[eps], holds[eps] = fine, fine[1].force
        fill(eps, *fine)
        mesh_errors(eps)
    case.seconds = time.perf_counter() - t0
    return case


def grasp_study(only: str | None = None, *, radii: Sequence[float] = RADII, heights: Sequence[float] = HEIGHTS,
                quiet: bool = False, workers: int | None = None, **options) -> list[GraspCase]:
    """Every design of the paper's studies (or of ``only``) on every cylinder and height, in
    ``workers`` threads (default: one per core; the contact solve releases the GIL). The
    result is in the order of the cases, whatever the threads' order."""
    import os
    from concurrent.futures import ThreadPoolExecutor

    studies = paper_studies()
    if only is not None:
        studies = {only: studies[only]}
    items = [(s, lab, p, r, y) for s, designs in studies.items() for lab, p in designs for r in radii for y in heights]
    progress = Progress(len(items)) if not quiet else None
    n = max(1, int(workers if workers is not None else (os.cpu_count() or 1)))
    with ThreadPoolExecutor(max_workers=n) as pool:
        futures = [pool.submit(grasp_case, s, lab, p, r, y, **options) for s, lab, p, r, y in items]
        out = []
        for i, f in enumerate(futures):
            out.append(f.result())
            if progress is not None:
                progress(i + 1)
    return out


def grasp_study_table(cases: Sequence[GraspCase]) -> str:
    """The cases as a Markdown table (mm, N, deg, N/mm)."""
    lines = [
        "| study | design | R [mm] | y [mm] | el/seg | squeeze [N] | hold force μ = 0.5 [N] | contact [mm] | "
        "wrap [deg] | peak pressure [N/mm] | drawn in [mm] | status |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for c in cases:
        if not c.status.startswith("ok"):
            lines.append(f"| {c.study} | {c.label} | {1e3 * c.radius:g} | {1e3 * c.height:g} | — | — | — | — | — | — | — | "
                         f"{_short(c.status)} |")
            continue
        lines.append(
            f"| {c.study} | {c.label} | {1e3 * c.radius:g} | {1e3 * c.height:g} | {c.elems_per_segment} | "
            f"{_force(c.squeeze, c.squeeze_mesh_error)} | "
            f"{_hold(c)} | "
            f"{1e3 * c.contact_length:.2f} | {math.degrees(c.wrap_angle):.1f} | "
            f"{1e-3 * c.peak_pressure:.3f} | {1e3 * c.drawn_in:.2f} ± {_err(1e3 * c.drawn_in_mesh_error)} | "
            f"{_short(c.status)} |")
    lines += ["", "el/seg: the mesh of the numbers (a case is refined, doubling the elements per segment up to "
              "`--max-elems`, while its squeeze or hold force misses the target). "
              "± : the mesh error (Richardson from half the elements per segment, |F_h − F_2h| / 3; for the hold "
              "force from three meshes, a quarter of the elements too, the larger of it and the search/step error); "
              "? where a coarse case failed; ! where it is above "
              f"the {100 * FORCE_TARGET:g} % target of a contact force (a larger `--max-elems`), and on a hold force "
              "whose three meshes do not contract at second order (its ± is then the largest successive difference, "
              "no convergence is shown). Contact length, "
              "wrap and peak pressure are shown without an error: the contact is often a point (length and wrap 0), "
              "and a line pressure's peak at a region's edge grows as the mesh is refined (docs/grasp.md)."]
    return "\n".join(lines)


def _short(status: str, n: int = 160) -> str:
    """A status for a table cell (the CSV keeps it whole)."""
    return status if len(status) <= n else status[: n - 1] + "…"


def _err(v: float) -> str:
    return "?" if not math.isfinite(v) else f"{v:.0e}"


def _hold(c: GraspCase) -> str:
    """The hold force's cell: ``!`` above the target or where its meshes do not contract."""
    err = max(c.hold_error, c.hold_mesh_error) if math.isfinite(c.hold_mesh_error) else math.inf
    text = _force(c.hold, err)
    return text if text.endswith("!") or c.hold_mesh_contracting else text + " !"


def _force(value: float, error: float) -> str:
    """``0.5924 ± 6e-04``, marked ``!`` above the contact-force target (docs/accuracy.md)."""
    err = error if math.isfinite(error) else math.inf
    return format_estimate(Estimate(value, err, FORCE_TARGET * abs(value)), decimals=4)
