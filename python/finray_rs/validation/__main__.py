"""``python -m finray_rs.validation``: continuum reference runs and the validation report.

Subcommands:
    continuum   solve the continuum scenes (needs ``pip install .[validation]``: gmsh, scipy)
                and write the JSON reference (default: the stored continuum_reference.json).
    report      the paper's error tables, beam model vs the stored continuum (Markdown).
    verify      verification numbers of the continuum solver (strip, elastica, mesh convergence).
    points      the beam models against the continuum at every stored point (C1..Ck, T), per
                scene, with the beam's and the continuum's own errors (Markdown).
    convergence the continuum's own mesh convergence at every point (h/2, h/4, h/8) as JSON.
    collapse    the continuum's collapse load (through loss of definiteness) against the beam
                models' maximum allowable force (Markdown).
    hinge       the simple (pinned) connection against a continuum whose ribs end in printed
                living hinges (necks) of a few thicknesses (Markdown).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path


def _continuum(args) -> int:
    try:
        import gmsh  # noqa: F401
    except (ImportError, OSError) as exc:
        print(
            f"the continuum reference needs gmsh ({exc}): pip install .[validation]; if the import "
            "fails on missing libraries: apt-get install -y libglu1-mesa libxcursor1 libxft2 libxinerama1",
            file=sys.stderr,
        )
        return 2
    from .continuum import PLANE_STRAIN_SCENES, SCENES, solve_scene, versions
    from .report import REFERENCE_PATH, dump_reference

    known = {**{n: (p, "stress") for n, p in SCENES.items()}, **{n: (p, "strain") for n, p in PLANE_STRAIN_SCENES.items()}}
    names = args.scenes or list(known)
    unknown = [n for n in names if n not in known]
    if unknown:
        print(f"unknown scene(s) {unknown}; known: {list(known)}", file=sys.stderr)
        return 2
    out_path = args.out or REFERENCE_PATH
    ref = {
        "command": "python -m finray_rs.validation continuum " + " ".join(sys.argv[2:]),
        "element": "P2 triangle (6-node), 6-point quadrature",
        "formulation": "2-D plane stress (plane strain where a scene says so), total Lagrangian, St Venant-Kirchhoff, incremental Newton",
        "load": "dead force (F, 0) uniform over a patch of length h of the contact side's outer edge at Ci",
        "read": "(u, w) interpolated at the centerline points C1..Ck, T",
        "nu": args.nu,
        "size": args.size,
        "versions": versions(),
        "date": time.strftime("%Y-%m-%d", time.gmtime()),
        "scenes": {},
    }
    if args.merge and Path(out_path).exists():
        with open(out_path, encoding="utf-8") as fh:
            old = json.load(fh)
        if old.get("size") != args.size or old.get("nu") != args.nu:
            print(f"--merge: {out_path} has size {old.get('size')}, nu {old.get('nu')}", file=sys.stderr)
            return 2
        ref["scenes"] = old.get("scenes", {})
        ref["command"] = old.get("command", "") + " ; " + ref["command"]
    for name in names:
        t0 = time.perf_counter()
        params, plane = known[name]
        ref["scenes"][name] = solve_scene(params, size=args.size, nu=args.nu, substeps=args.substeps, plane=plane)
        print(f"{name}: {ref['scenes'][name]['mesh']['n_dofs']} dofs, {time.perf_counter() - t0:.1f} s", flush=True)
        dump_reference(ref, out_path)  # written after every scene
    print(f"wrote {out_path}")
    return 0


def _report(args) -> int:
    import numpy as np

    from .report import error_table, load_reference, markdown_table, timed_beam

    ref = load_reference(args.reference) if args.reference else load_reference()
    summary = []
    for name, scene in ref["scenes"].items():
        joints = None
        modulus = args.modulus
        if modulus == "auto":
            modulus = "plane_strain" if scene.get("plane") == "strain" else "plane_stress"
        if args.joints:
            joints = {"modulus": modulus, "nu": ref["nu"]}
        elif args.rigid_zones is not None or modulus != "plane_stress" or args.timoshenko:
            joints = {
                "rigid_zones": args.rigid_zones or 0.0,
                "modulus": modulus,
                "nu": ref["nu"],
                "timoshenko": args.timoshenko,
            }
        beam, t = timed_beam(scene["params"], scene["forces"], joints=joints)
        _, t_plain = timed_beam(scene["params"], scene["forces"]) if joints else (None, t)
        if not args.summary_only:
            print(markdown_table(scene, beam, name))
            print()
        e = 100 * np.abs(error_table(scene, beam))
        summary.append(f"| {name} | {e.mean():.2f} | {e.max():.2f} | {t:.3f} | {t / t_plain:.2f} |")
    print("| scene | mean \\|error\\| % | max \\|error\\| % | beam time, 4k solves [s] | time / plain |")
    print("|---|---|---|---|---|")
    print("\n".join(summary))
    return 0


def _points(args) -> int:
    from ..joints import DEFAULT_RIGID_ZONES
    from .points import FITTED_ON, continuum_error_note, converged_point_table, load_convergence
    from .points import reference_error_bound, reference_shift, role, scene_tables
    from .report import load_reference

    ref = load_reference(args.reference) if args.reference else load_reference()
    print("<!-- made by: python -m finray_rs.validation points > docs/validation_points.md -->")
    print("# Validation at every point\n")
    print("Signed error of |d| (%, + = beam too compliant) at every stored point C1..Ck and the tip T, "
          "for each loaded node; a cell is the mean over the forces 0.2–0.8 N and, in brackets, the largest "
          "|error| over them. Beam on 32 elements per segment (its own error estimated from 8, 16, 32). "
          "Reference: the stored continuum (P2, h/4). The back junctions B1..Bk are not in the stored "
          f"reference. Models: joint = `JointFinRay` defaults (rigid zones ζ = {DEFAULT_RIGID_ZONES:g} of the overlap "
          "length h_n/(2 sin γ) + (h_m/2) cot γ, Timoshenko, the force on the contact side's outer face, "
          "`load_at=\"surface\"`, where the continuum applies it); paper = `FinRay` (point joints, "
          "Euler–Bernoulli, the force at the centerline). ζ, the one fitted factor, was chosen on "
          f"{', '.join(FITTED_ON)} against its mesh-converged continuum (\"fitted on\"); every other scene is "
          "held out.\n")
    print(continuum_error_note() + "\n")
    for conv in load_convergence():
        for model in args.models:
            lines = converged_point_table(model, scene=conv["scene"])
            if lines:
                print("\n".join(lines) + "\n")
    summary = []
    for model in args.models:
        print(f"## {model} model\n")
        for name, scene in ref["scenes"].items():
            lines, s = scene_tables(name, scene, model)
            print("\n".join(lines) + "\n")
            summary.append((model, name, s))
    bound = 100 * reference_error_bound()
    shift = reference_shift()
    print("## Summary\n")
    print(f"Against the stored h/4 continuum. That reference carries its own mesh error: at most {bound:.2f} % "
          "of |d| (|h/4 − limit| plus the limit's remaining error, the largest over the convergence run's "
          "point-cases; measured on the scenes and loads of the convergence runs only, carried here to every "
          "scene as a bound). The last "
          "column is the largest |error| over all points plus that bound: the error against the mesh-converged "
          f"continuum is at most this. The h/4 mesh is stiffer than the limit at every one of those point-cases "
          f"(|d| by {-100 * shift[1]:.2f}–{-100 * shift[0]:.2f} % smaller), so against the mesh-converged "
          "continuum an error moves toward −: a + error shrinks, a − error grows. Targets: mean ≤ 1 %, max ≤ 2 %.\n")
    print("| model | scene | ζ | loaded junction mean / max % | other junctions mean / max % | tip mean / max % | "
          "beam mesh error % | max + reference error % |")
    print("|---|---|---|---|---|---|---|---|")
    for model, name, s in summary:
        worst = max(s["loaded"][1], s["tip"][1], s["other"][1] if s["other"][1] == s["other"][1] else 0.0)
        print(f"| {model} | {name} | {role(name, model)} | {s['loaded'][0]:.2f} / {s['loaded'][1]:.2f} | {s['other'][0]:.2f} / "
              f"{s['other'][1]:.2f} | {s['tip'][0]:.2f} / {s['tip'][1]:.2f} | {s['beam_error']:.3f} | "
              f"{worst + bound + s['beam_error']:.2f} |")
    return 0


#: The collapse cases of docs/validation.md: (scene, loaded node, element sizes as h / factor).
COLLAPSE_CASES = (("default", 4, (2, 4)), ("default", 3, (2, 4)), ("k3", 3, (2,)), ("incl+10", 4, (2,)))


def _collapse(args) -> int:
    from ..joints import build_finger
    from .collapse import continuum_collapse
    from .continuum import SCENES

    print("| scene | node | continuum mesh | continuum collapse [N] (bracket; λ_min → 0) | joint [N] | paper [N] |"
          " joint / continuum − 1 | paper / continuum − 1 |")
    print("|---|---|---|---|---|---|---|---|")
    for name, node, factors in COLLAPSE_CASES:
        params = SCENES[name]
        beam = {m: build_finger(m, params, elems_per_segment=128).max_allowable_force(node) for m in ("joint", "paper")}
        for f in factors:
            c = continuum_collapse(params, node, size=0.001 / f, progress=sys.stderr)
            lo, hi = c["lower"], c["upper"]
            mid = 0.5 * (lo + hi)
            rel = {m: f"{100 * (beam[m].force / hi - 1):+.2f} .. {100 * (beam[m].force / lo - 1):+.2f} %" for m in beam}
            print(f"| {name} | C{node} | P2, h/{f}, {c['mesh']['n_dofs']} dofs | {mid:.4f} ([{lo:.4f}, {hi:.4f}]; "
                  f"{c['extrapolated']:.4f}) | {beam['joint'].force:.4f} ({beam['joint'].kind}) | "
                  f"{beam['paper'].force:.4f} ({beam['paper'].kind}) | {rel['joint']} | {rel['paper']} |", flush=True)
    return 0


def _convergence(args) -> int:
    import math

    from .convergence import continuum_convergence, merge_convergence

    res = continuum_convergence(args.scene, factors=tuple(args.factors), nodes=args.nodes)
    if args.merge and Path(args.out).exists():
        with open(args.out, encoding="utf-8") as fh:
            old = json.load(fh)
        try:
            res = merge_convergence(old, res)
        except ValueError as exc:
            print(f"--merge: {exc}", file=sys.stderr)
            return 2

    def clean(o):
        if isinstance(o, float) and not math.isfinite(o):
            return None
        if isinstance(o, dict):
            return {k: clean(v) for k, v in o.items()}
        if isinstance(o, list):
            return [clean(v) for v in o]
        return o

    with open(args.out, "w", encoding="utf-8") as fh:
        json.dump(clean(res), fh)
    print(f"wrote {args.out}")
    return 0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m finray_rs.validation", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("continuum", help="solve continuum scenes and write the JSON reference")
    c.add_argument("--scenes", nargs="*", help="scene names (default: all)")
    c.add_argument("--size", type=float, default=2.5e-4, help="element size [m] (default 2.5e-4 = h/4)")
    c.add_argument("--nu", type=float, default=0.3, help="Poisson's ratio (default 0.3)")
    c.add_argument("--substeps", type=int, default=1, help="Newton increments per 0.2 N (default 1)")
    c.add_argument("--out", help="output JSON (default: the stored reference in the package)")
    c.add_argument("--merge", action="store_true", help="keep the other scenes of an existing output JSON")
    r = sub.add_parser("report", help="error tables, beam vs stored continuum (Markdown)")
    r.add_argument("--reference", help="reference JSON (default: the stored one)")
    r.add_argument("--rigid-zones", type=float, help="JointFinRay rigid zone factor (default: plain FinRay)")
    r.add_argument(
        "--modulus",
        default="plane_stress",
        choices=["plane_stress", "plane_strain", "auto"],
        help="beam modulus E or E/(1-nu^2); auto: the scene's continuum plane (default plane_stress)",
    )
    r.add_argument("--timoshenko", action="store_true", help="JointFinRay with shear-deformable elements")
    r.add_argument("--joints", action="store_true", help="JointFinRay with its defaults (rigid zones 0.38, load on the surface, Timoshenko)")
    r.add_argument("--summary-only", action="store_true", help="print only the per-scene summary")
    sub.add_parser("verify", help="verification numbers of the continuum solver (needs gmsh, a few minutes)")
    pt = sub.add_parser("points", help="beam vs continuum at every stored point (Markdown)")
    pt.add_argument("--reference", help="reference JSON (default: the stored one)")
    pt.add_argument("--models", nargs="+", default=["joint", "paper"], choices=["joint", "paper"])
    cv = sub.add_parser("convergence", help="the continuum's own convergence at every point (needs gmsh; long)")
    cv.add_argument("--scene", default="default")
    cv.add_argument("--factors", type=int, nargs=3, default=[2, 4, 8], help="sizes h / factor (default 2 4 8)")
    cv.add_argument("--nodes", type=int, nargs="*", default=None, help="loaded nodes (default 1..k)")
    cv.add_argument("--out", default=str(Path(__file__).with_name("continuum_convergence.json")))
    cv.add_argument("--merge", action="store_true", help="add the loaded nodes to an existing output JSON of the "
                    "same scene, sizes and forces (the others are kept)")
    sub.add_parser("collapse", help="collapse loads, continuum vs beam models (needs gmsh; about 30 min)")
    hg = sub.add_parser("hinge", help="pinned rib ends vs a continuum with necks (needs gmsh; several minutes)")
    hg.add_argument("--necks", type=float, nargs="*", default=None, help="neck thicknesses [m] (default 0.5, 0.35, "
                    "0.25 mm)")
    hg.add_argument("--node", type=int, default=2, help="loaded contact junction (default 2)")
    args = p.parse_args(argv)
    if args.cmd == "hinge":
        from .hinge import NECKS, hinge_table

        print("\n".join(hinge_table(tuple(args.necks) if args.necks else NECKS, node=args.node,
                                    log=lambda m: print(m, file=sys.stderr, flush=True))))
        return 0
    if args.cmd == "collapse":
        return _collapse(args)
    if args.cmd == "points":
        return _points(args)
    if args.cmd == "convergence":
        return _convergence(args)
    if args.cmd == "verify":
        from .verify import main as verify_main

        verify_main()
        return 0
    return _continuum(args) if args.cmd == "continuum" else _report(args)


if __name__ == "__main__":
    sys.exit(main())
