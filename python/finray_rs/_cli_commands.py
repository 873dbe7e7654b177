"""The ``finray study``, ``finray solve`` and ``finray optimize`` commands (parsed arguments in,
exit code out: 0 success, 1 a model, geometry, solver or output error)."""

from __future__ import annotations

import json
import math
import os
import sys
import time
from argparse import Namespace

__all__ = ["error", "study_command", "solve_command", "optimize_command"]


def error(msg: str) -> int:
    """Print ``finray: error: msg`` to stderr; returns exit code 1."""
    print(f"finray: error: {msg}", file=sys.stderr)
    return 1


def _plot_check(no_plot: bool) -> str | None:
    """None when figures can be drawn (or are not wanted), else the install hint."""
    if no_plot:
        return None
    from ._mpl import PLOT_HINT, have_matplotlib

    return None if have_matplotlib() else PLOT_HINT


def solve_command(args: Namespace) -> int:
    """``finray solve SCENE [--out FILE]``: solve a scene file, print and write its results."""
    from .errors import FinrayError
    from .scene import load_scene, solve_scene

    if args.figure is not None:
        hint = _plot_check(False)
        if hint:
            return error(hint.replace("--no-plot", "leave out --figure"))
    from .contact_accuracy import accurate_contact, contact_cells

    try:
        scene = load_scene(args.scene)
        results = solve_scene(scene, model=args.model)
        if scene.objects:  # the contact forces on the mesh meeting their target (contact_accuracy)
            for spec, res in zip(scene.fingers, results):
                res["contact"] = accurate_contact(spec, scene, res["model"])
    except FinrayError as exc:
        return error(str(exc))
    except OSError as exc:
        return error(f"cannot read {args.scene}: {exc}")
    from .accuracy_tables import cell

    print(scene.title)
    for res in results:
        rel, target = res["estimated_error"], res["target"]
        print(f"\n{res['name']} ({res['model']} model): {res['finger']}")
        if rel is not None:
            flag = "" if rel <= target else " ! above the target"
            c = res["mesh_cost"]
            print(f"  estimated error {rel:.1e} of the largest reported |d| per case (target {target:g}{flag}); "
                  f"± = that bound in mm; mesh chosen in {c['seconds']:.1f} s ({c['evaluations']} evaluations), "
                  "one mesh for every load case")
        for case in res["cases"]:
            scale = max(case["displacement_m"])
            tol = target * scale
            e = rel * scale
            print(f"  load {case['load']} ({case['iterations']} Newton iterations)")
            for node, (u, w), d in zip(case["nodes"], case["uw_m"], case["displacement_m"]):
                print(f"    node {node}: u = {cell(u, e, tol, decimals=4):>17} mm  w = {cell(w, e, tol, decimals=4):>17} mm"
                      f"  |d| = {cell(d, e, tol, decimals=4):>17} mm")
        if "contact" in res:
            c = res["contact"]
            print(f"  objects pressed (frictionless): force each object exerts on the finger, ± its estimated "
                  f"discretization error (Richardson, h²; target {100 * c['force_target']:g} % of |F|"
                  f"{'' if c['met'] else ', ! = above it'}); mesh {c['elems_per_segment']} elements per segment "
                  f"(chosen from {', '.join(map(str, c['meshes']))} in {c['seconds']:.1f} s)")
            for t, row, regions in zip(c["travel_m"], contact_cells(c), c["regions_m"]):
                cells = "  ".join(f"object {b}: {text}, {len(r)} region(s)"
                                  for b, (text, r) in enumerate(zip(row, regions)))
                print(f"    travel {t * 1e3:6.2f} mm  {cells}")
    if args.out:
        try:
            with open(args.out, "w") as fh:
                json.dump({"title": scene.title, "results": results}, fh, indent=2)
        except OSError as exc:
            return error(f"cannot write {args.out}: {exc}")
        print(f"\nwrote {os.path.abspath(args.out)}")
    if args.figure:
        from .figures import scene_figure

        try:
            scene_figure(results).savefig(args.figure, dpi=120)
        except OSError as exc:
            return error(f"cannot write {args.figure}: {exc}")
        print(f"wrote {os.path.abspath(args.figure)}")
    return 0


def study_command(args: Namespace) -> int:
    """``finray study``: the paper's four design studies, written as a report folder."""
    from concurrent.futures import ProcessPoolExecutor

    from .errors import FinrayError
    from .report import write_report
    from .study import Progress, paper_studies, sweep

    hint = _plot_check(args.no_plot)
    if hint:
        return error(hint)
    studies = paper_studies()
    if args.only is not None:
        if args.only not in studies:
            names = ", ".join(s.replace(" ", "-") for s in studies)
            return error(f"unknown study {args.only!r}; use one of {names}")
        studies = {args.only: studies[args.only]}
    designs = [params for variants in studies.values() for _, params in variants]
    progress = Progress(len(designs), "designs", enabled=not args.quiet)
    targets = (args.target_disp, args.target_force)
    opts = dict(elems_per_segment=args.elems, progress=progress, allowable=not args.no_allowable,
                model=args.model, targets=targets)
    t0 = time.perf_counter()
    try:
        if args.workers > 1:
            with ProcessPoolExecutor(args.workers) as ex:
                flat = sweep(designs, args.forces, executor=ex, **opts)
        else:
            flat = sweep(designs, args.forces, **opts)
    except FinrayError as exc:
        return error(str(exc))
    elapsed = time.perf_counter() - t0
    results, k = {}, 0
    for study, variants in studies.items():
        results[study] = flat[k:k + len(variants)]
        k += len(variants)
    meshes = sorted({r["mesh"]["elems_per_segment"] for r in flat})
    mesh_cost = sum(r["mesh"]["seconds"] for r in flat)
    mesh_text = (f"a fixed mesh of {args.elems} elements per segment (errors from {args.elems // 4 or '?'}, "
                 f"{args.elems // 2 or '?'}, {args.elems})" if args.elems is not None else
                 f"per design the mesh meeting the targets ({', '.join(map(str, meshes))} elements per segment)")
    settings = (f"Default finger of docs/scenes.md §1 (H = 72 mm, W = 40 mm, k = 4, E = 20 MPa, "
                f"b × h = 20 × 1 mm), {args.model} beam model, forces {', '.join(f'{f:g}' for f in args.forces)} N; "
                f"{mesh_text}. Accuracy targets: displacements {100 * targets[0]:g} % of |d|, allowable forces "
                f"{100 * targets[1]:g} %; every number ± its estimated discretization error (Richardson, h²), "
                f"! = above its target (a node's self-contact force converges at first order and does not drive "
                f"the mesh: docs/accuracy.md). Choosing the meshes and solving: {mesh_cost:.1f} s.")
    try:
        path = write_report(studies, results, args.out, settings=settings, figures=not args.no_plot)
    except OSError as exc:
        return error(f"cannot write the report to {args.out}: {exc}")
    from .accuracy_tables import cell

    print(f"{args.model} model: |d| [mm] at the loaded node 2 for F = {', '.join(f'{f:g}' for f in args.forces)} N; "
          f"maximum allowable force [N]; mesh [elements per segment] ({elapsed:.1f} s):")
    for study, variants in studies.items():
        for (label, _), res in zip(variants, results[study]):
            row = res["displacement"].get(2, [])
            errs = res["errors"]["displacement"].get(2, [])
            cells = "  ".join(f"{cell(d, e, math.inf if d is None else targets[0] * d):>14}" for d, e in zip(row, errs))
            a = res.get("design_allowable")
            allow = "" if "allowable" not in res else (
                "   max. allowable: none found" if a is None else
                f"   max. allowable {cell(a['force'], res['errors']['design_allowable'], targets[1] * a['force'], scale=1.0)}"
                f" N (node {a['node']})")
            print(f"  {study:>11}: {label:<8} {cells}{allow}   mesh {res['mesh']['elems_per_segment']}")
    print(f"\nwrote {os.path.abspath(path)} (tables, CSVs and figures in that folder)")
    return 0


def _describe_design(d: dict) -> str:
    parts = []
    for key, v in d.items():
        if key == "inclination":
            parts.append(f"{key} {math.degrees(v):+.0f} deg")
        elif key == "top_angle":
            parts.append(f"{key} {math.degrees(v):.0f} deg")
        elif key.startswith("h_"):
            parts.append(f"{key} {v * 1e3:.1f} mm")
        else:
            parts.append(f"{key} {v}")
    return ", ".join(parts)


QUICK_GRID: dict[str, list] = {"n_crossbeams": [3, 4], "inclination": [math.radians(a) for a in (-10, 0, 10)],
              "h_ribs": [0.0008, 0.001]}


def optimize_command(args: Namespace) -> int:
    """``finray optimize``: the most compliant finger whose maximum allowable force >= a bound."""
    if getattr(args, "method", "grid") == "gradient":
        from .gradient_opt import gradient_command

        return gradient_command(args)
    from concurrent.futures import ProcessPoolExecutor

    from .errors import FinrayError
    from .optimize import default_grid, optimize_grid
    from .study import Progress

    hint = _plot_check(args.no_plot)
    if hint:
        return error(hint)
    grid = dict(QUICK_GRID) if args.quick else default_grid()
    k_min = min(grid.get("n_crossbeams", [4]))
    if args.node > k_min:
        return error(f"--node {args.node}: the grid has fingers with only {k_min} crossbeams; "
                     f"use a contact junction in 1..{k_min}")
    n = 1
    for v in grid.values():
        n *= len(v)
    progress = Progress(n, "designs", enabled=not args.quiet)
    try:
        if args.workers > 1:
            with ProcessPoolExecutor(args.workers) as ex:
                res = optimize_grid(args.min_allowable, grid, node=args.node, force=args.force,
                                    elems_per_segment=args.elems, executor=ex, progress=progress, model=args.model)
        else:
            res = optimize_grid(args.min_allowable, grid, node=args.node, force=args.force,
                                elems_per_segment=args.elems, progress=progress, model=args.model)
        from .optimize_accuracy import refine_result

        targets = (args.target_disp, args.target_force)
        fine = refine_result(res, node=args.node, force=args.force, model=args.model, targets=targets)
    except FinrayError as exc:
        return error(str(exc))
    from .accuracy_tables import cell

    def compliance(r):
        return cell(r["compliance"], r["compliance_error"], targets[0] * r["compliance"], scale=1e3, decimals=2)

    def allowable(r):
        if math.isinf(r["allowable"]):
            return "none found"
        return cell(r["allowable"], r["allowable_error"], targets[1] * r["allowable"], scale=1.0)
    try:
        os.makedirs(args.out, exist_ok=True)
    except OSError as exc:
        return error(f"cannot write the report to {args.out}: {exc}")
    lines = [f"# Most compliant finger with maximum allowable force >= {args.min_allowable:g} N", "",
             f"Grid of {n} designs ({sum(r['valid'] for r in res.evaluated)} valid geometries), {args.model} beam "
             f"model; compliance |d|/F [mm/N] at node {args.node} under {args.force:g} N. Screened on {args.elems} "
             f"elements per segment; every number below re-evaluated on a mesh meeting the targets "
             f"({100 * targets[0]:g} % compliance, {100 * targets[1]:g} % allowable force; ± = estimated "
             f"discretization error, Richardson) — {fine['tried']} designs, {fine['seconds']:.1f} s.", ""]
    if fine["best"] is None:
        lines.append("No design of the grid meets the bound (re-evaluated allowable force minus its error).")
    else:
        b = fine["best"]
        lines += [f"**Optimum**: {_describe_design(b['design'])}: compliance {compliance(b)} mm/N, "
                  f"maximum allowable force {allowable(b)} N (node {b['allowable_node']}, {b['kind']}; "
                  f"{b['elems_per_segment']} elements per segment).", ""]
    lines += ["## Trade-off (Pareto front: no design is both more compliant and stronger)", "",
              "| compliance [mm/N] | max. allowable force [N] | design (angles in deg, thickness in mm) |",
              "|---|---|---|"]
    for r in fine["front"]:
        lines.append(f"| {compliance(r)} | {allowable(r)} | {_describe_design(r['design'])} |")
    if not args.no_plot:
        from .figures import tradeoff_figure

        tradeoff_figure(res, args.min_allowable, args.node, fine=fine, screen_elems=args.elems).savefig(
            os.path.join(args.out, "tradeoff.png"), dpi=120)
        lines += ["", "![trade-off](tradeoff.png)", "",
                  f"The figure's grey points are the screening values ({args.elems} elements per segment) and carry "
                  "that mesh's error, which is not estimated (a few %: docs/accuracy.md); the front and the optimum "
                  "are drawn at their re-evaluated values with ± their estimated errors, as in the table."]
    path = os.path.join(args.out, "optimize.md")
    with open(path, "w") as fh:
        fh.write("\n".join(lines) + "\n")
    print("\n".join(lines[:8]))
    print(f"\nwrote {os.path.abspath(path)}")
    return 0
