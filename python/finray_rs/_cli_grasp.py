"""``finray grasp``: two fingers closing on a free cylinder, written as a report folder.

Options in the CLI's units (mm, N, deg); the report (``grasp.md``, ``grasp.csv``, figures)
states its units in every header.
"""

from __future__ import annotations

import csv
import math
import os
import sys
import time
from argparse import Namespace
from typing import Any

from .accuracy import FORCE_TARGET, Estimate, format_estimate

__all__ = ["add_grasp", "grasp_command"]

_EXAMPLES = """\
examples:
  finray grasp                              R = 10 mm cylinder at C2, mu = 0.5, 20 mm closing
  finray grasp --radius 20 --at 3 --mu 0.3 --hold-at 10,20
  finray grasp --no-plot --out grasp_report
  finray grasp --animate                    also grasp.gif (the closing)
  finray grasp --weight 0.2 --friction-for 1   hold beyond a 0.2 N weight; mu needed for 1 N
  finray grasp --study --only crossbeams    the paper's design study on the grasp
  finray grasp --scene examples/grasp_cylinder.toml   finger and grasp from a scene file
"""


def add_grasp(sub) -> None:
    """Register the ``grasp`` subcommand on an argparse subparsers object."""
    from argparse import RawDescriptionHelpFormatter

    from ._cli_args import MAX_CROSSBEAMS, MAX_ELEMS, bounded_int, finite_float, force_list, positive_float

    p = sub.add_parser(
        "grasp", help="two fingers closing on a free cylinder: squeeze and hold force",
        description="Close a parallel-jaw gripper of two mirrored fingers on a free rigid cylinder with "
        "Coulomb friction: squeeze force, contact, the object's pose against travel, and the hold force "
        "(the largest pull along +y the grasp resists) at chosen travels. Writes a report folder. "
        "Units: mm, N, deg.", epilog=_EXAMPLES, formatter_class=RawDescriptionHelpFormatter)
    p.add_argument("--radius", type=positive_float, default=10.0, metavar="MM", help="cylinder radius [mm] (default 10)")
    p.add_argument("--at", type=bounded_int(1, MAX_CROSSBEAMS), default=2, metavar="K",
                   help="the cylinder's centre at the height of junction C_K (default 2)")
    p.add_argument("--mu", type=finite_float, default=0.5, help="friction coefficient (default 0.5)")
    p.add_argument("--travel", type=positive_float, default=20.0, metavar="MM",
                   help="closing travel of the two jaws together [mm] (default 20)")
    p.add_argument("--steps", type=bounded_int(1, 10_000), default=20, help="closing steps (default 20)")
    p.add_argument("--opening", type=positive_float, default=None, metavar="MM",
                   help="distance between the contact sides at zero travel [mm] (default 2R + 4)")
    p.add_argument("--hold-at", type=force_list, default=None, metavar="MM1,MM2",
                   help="travels [mm] at which to measure the hold force (default: the final travel)")
    p.add_argument("--max-pull", type=positive_float, default=10.0, metavar="N",
                   help="largest pull tried by the hold-force search [N] (default 10)")
    p.add_argument("--weight", type=finite_float, default=0.0, metavar="N",
                   help="a constant load on the object toward the fingertips [N] (its weight with the gripper "
                        "pointing down), on during the hold-force search: the hold force is the pull beyond it "
                        "(default 0)")
    p.add_argument("--friction-for", type=positive_float, default=None, metavar="N",
                   help="also find the friction coefficient needed to hold this pull [N] at the final travel "
                        "(bisection on mu, each trial a whole grasp; with --weight as well)")
    p.add_argument("--scene", default=None, metavar="FILE",
                   help="take the finger ([finger]) and the grasp ([grasp]: radius, at_node, friction, travel, "
                        "steps, opening, hold_at, max_pull, weight, friction_for; SI units) from a scene file "
                        "instead of the options above")
    p.add_argument("--crossbeams", "-k", type=bounded_int(1, MAX_CROSSBEAMS), default=4, metavar="K",
                   help="crossbeams of both fingers (default 4)")
    p.add_argument("--elems", type=bounded_int(2, MAX_ELEMS), default=8, metavar="N",
                   help="elements per segment (default 8; the mesh error is estimated from a second "
                        "grasp at half as many, Richardson for second-order elements)")
    p.add_argument("--out", default="finray_grasp", metavar="DIR", help="report folder (default finray_grasp)")
    p.add_argument("--no-plot", action="store_true", help="tables and CSV only (no matplotlib needed)")
    p.add_argument("--animate", action="store_true", help="also write grasp.gif, the closing")
    p.add_argument("--study", action="store_true",
                   help="instead: the paper's four design studies on the grasp (R = 10 and 20 mm at the heights "
                        "of C2 and C3, mu = 0.5): grasp_study.md and grasp_study.csv")
    p.add_argument("--only", default=None, metavar="STUDY",
                   help="with --study: one study (crossbeams, top-angle, inclination or connection)")
    p.add_argument("--max-elems", type=bounded_int(2, MAX_ELEMS), default=32, metavar="N",
                   help="a grasp (with --study: a case) whose squeeze or hold force misses the 0.5 %% target on "
                        "--elems is run again with twice the elements per segment, up to N (default 32)")


def _progress(text: str) -> None:
    if sys.stderr.isatty():
        print(f"\r{text}", end="", file=sys.stderr, flush=True)


def grasp_command(args: Namespace) -> int:
    """Run ``finray grasp``; returns the exit code (0 ok, 1 a model/solver/output error)."""
    from . import FinRay
    from ._cli_commands import _plot_check, error
    from .contact import Circle
    from .errors import FinRayError
    from .grasp import Gripper, MeshEstimate, grasp, hold_force, three_mesh_error

    if args.study:
        return _study_command(args)
    finger_kw: dict = {"n_crossbeams": args.crossbeams}
    if args.scene is not None:
        try:
            finger_kw = _from_scene(args)
        except FinRayError as e:
            return error(str(e))
    hint = _plot_check(args.no_plot or False)
    if hint and not args.no_plot:
        return error(hint)
    if args.mu < 0:
        return error(f"--mu must be >= 0, got {args.mu:g}")
    if args.weight < 0:
        return error(f"--weight must be >= 0 (it acts toward the fingertips), got {args.weight:g}")
    preload = (0.0, args.weight, 0.0)
    r = 1e-3 * args.radius
    probe = FinRay(**finger_kw, elems_per_segment=2)
    if args.at > probe.n_crossbeams:
        return error(f"--at {args.at}: the finger has junctions C1..C{probe.n_crossbeams}")
    y = float(probe.nodes[probe.node(args.at), 1])
    opening = 1e-3 * args.opening if args.opening is not None else 2 * r + 0.004
    cyl = Circle(r, y=y, friction=args.mu, free=True)

    def close_on(elems: int):
        """(finger, gripper, closing, its time, hold at the final travel or the error)."""
        finger = FinRay(**finger_kw, elems_per_segment=elems)
        gripper = Gripper(finger, opening=opening)
        t0 = time.perf_counter()
        closed = grasp(gripper, cyl, travel=1e-3 * args.travel, steps=args.steps)
        t_close = time.perf_counter() - t0
        _progress(f"hold force at {args.travel:g} mm on {elems} elements per segment")
        t0 = time.perf_counter()
        try:
            h: Any = hold_force(closed, max_force=args.max_pull, preload=preload)
        except FinRayError as e:
            h = e
        return finger, gripper, closed, t_close, (h, time.perf_counter() - t0)

    # the mesh: --elems; the squeeze's error from half as many (Richardson for second-order
    # elements, e ≈ |F_h − F_2h| / 3), the hold force's from a quarter as many as well (three
    # meshes: its sequence need not be monotone, see three_mesh_error); doubled up to
    # --max-elems while the squeeze or the hold force misses the 0.5 % target
    elems = args.elems
    try:
        finger, gripper, closed, t_close, final = close_on(elems)
    except FinRayError as e:
        return error(f"the grasp did not close: {e}")
    mesh_err: dict[str, float] = {"squeeze": math.nan, "path": math.nan}
    #: the hold force at the final travel per mesh (elements per segment; NaN: it failed)
    hold_at: dict[int, float] = {}
    squeeze_at: dict[int, float] = {}

    def record(e: int, run) -> None:
        squeeze_at[e] = float(run[2].squeeze[-1])
        h = run[4][0]
        hold_at[e] = math.nan if isinstance(h, Exception) else h.force

    def coarse_run(e: int) -> None:
        if e < 1 or e in hold_at:
            return
        try:
            record(e, close_on(e))
        except FinRayError:
            squeeze_at[e] = hold_at[e] = math.nan

    def estimate() -> MeshEstimate:
        mesh_err["squeeze"] = abs(squeeze_at[elems] - squeeze_at.get(elems // 2, math.nan)) / 3
        return three_mesh_error([hold_at.get(e, math.nan) for e in (elems // 4, elems // 2, elems)])

    record(elems, (finger, gripper, closed, t_close, final))
    _progress("mesh error estimate")
    coarse_run(elems // 2)
    coarse_run(elems // 4)
    hold_mesh = estimate()

    def misses() -> bool:
        h = final[0]
        hold_ok = isinstance(h, Exception) or (hold_mesh.met(FORCE_TARGET) and h.error <= FORCE_TARGET * abs(h.force))
        return not (mesh_err["squeeze"] <= FORCE_TARGET * abs(closed.squeeze[-1]) and hold_ok)

    while misses() and 2 * elems <= args.max_elems:
        _progress(f"refining: {2 * elems} elements per segment")
        try:
            finger, gripper, closed, t_close, final = close_on(2 * elems)
        except FinRayError:
            break
        elems *= 2
        record(elems, (finger, gripper, closed, t_close, final))
        hold_mesh = estimate()
    holds: list[tuple[float, Any, float]] = []
    travels = [args.travel] if args.hold_at is None else list(args.hold_at)
    for i, tr in enumerate(travels):
        if abs(tr - args.travel) < 1e-9:
            holds.append((tr, final[0], final[1]))
            continue
        _progress(f"hold force {i + 1}/{len(travels)} at {tr:g} mm")
        try:
            c = grasp(gripper, cyl, travel=1e-3 * tr, steps=max(1, round(args.steps * tr / args.travel)))
            t0 = time.perf_counter()
            h = hold_force(c, max_force=args.max_pull, preload=preload)
            holds.append((tr, h, time.perf_counter() - t0))
        except FinRayError as e:
            holds.append((tr, e, 0.0))
    if not isinstance(final[0], Exception):
        # the closing path: the same grasp in 1.5× and 2× as many steps (friction is history-
        # dependent, and contact points that migrate along the skin while they stick make the
        # closing state depend on the steps)
        _progress("closing-path error estimate")
        try:
            spread = 0.0
            for n in sorted({(3 * args.steps) // 2, 2 * args.steps}):
                other = grasp(gripper, cyl, travel=1e-3 * args.travel, steps=n)
                spread = max(spread, abs(final[0].force - hold_force(other, max_force=args.max_pull,
                                                                      preload=preload).force))
            mesh_err["path"] = spread
        except FinRayError:
            pass
    args.elems = elems  # the mesh of every number below
    needed = (_needed_friction(args, finger_kw, gripper, cyl, opening, preload) if args.friction_for is not None
              else None)
    if sys.stderr.isatty():
        print(file=sys.stderr)
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "grasp.csv"), "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["travel_mm", "squeeze_N", "jaw_force_N", "object_x_mm", "object_y_mm", "object_angle_deg",
                    "contact_length_right_mm", "contact_length_left_mm", "peak_pressure_N_per_mm", "sliding_points"])
        for k in range(len(closed)):
            w.writerow([f"{1e3 * closed.travel[k]:.6g}", f"{closed.squeeze[k]:.6g}", f"{closed.jaw_force[k]:.6g}",
                        f"{1e3 * closed.pose[k, 0]:.6g}", f"{1e3 * closed.pose[k, 1]:.6g}",
                        f"{math.degrees(closed.pose[k, 2]):.6g}", f"{1e3 * closed.contact_length[k, 0]:.6g}",
                        f"{1e3 * closed.contact_length[k, 1]:.6g}", f"{1e-3 * closed.peak_pressure[k]:.6g}",
                        int(closed.sliding[k])])
    lines = [
        f"# Grasp of a cylinder (R = {args.radius:g} mm, μ = {args.mu:g}) by two mirrored Fin-Ray fingers",
        "",
        f"k = {finger.n_crossbeams}, {args.elems} elements per segment; the cylinder free, centred at the height of "
        f"C{args.at} ({1e3 * y:.2f} mm); contact sides {1e3 * opening:g} mm apart at zero travel; each jaw closes "
        f"by half the travel. Closing: {len(closed)} states in {t_close:.2f} s. Scene and conventions: "
        "docs/grasp.md of finray_rs.",
        "",
        "| travel [mm] | squeeze [N] | jaw force [N] | object y [mm] | contact per finger [mm] | sliding points |",
        "|---|---|---|---|---|---|",
    ]
    stride = max(1, len(closed) // 10)
    for k in list(range(0, len(closed), stride)) + ([len(closed) - 1] if (len(closed) - 1) % stride else []):
        lines.append(f"| {1e3 * closed.travel[k]:.3f} | {closed.squeeze[k]:.4f} | {closed.jaw_force[k]:.4f} | "
                     f"{1e3 * closed.pose[k, 1]:.3f} | {1e3 * closed.contact_length[k, 0]:.2f} | {closed.sliding[k]} |")
    sq = format_estimate(Estimate(closed.squeeze[-1], mesh_err["squeeze"], FORCE_TARGET * abs(closed.squeeze[-1])),
                         decimals=4)
    lines += ["", f"Squeeze at {args.travel:g} mm: {sq} N (mesh error estimate: Richardson from {args.elems // 2} and "
              f"{args.elems} elements per segment; `!` where it misses the {100 * FORCE_TARGET:g} % target even on "
              f"--max-elems {args.max_elems})."]
    weight = f", the object loaded by {args.weight:g} N toward the fingertips" if args.weight else ""
    lines += ["", f"## Hold force (pull along +y, jaws held{weight})", "",
              "| travel [mm] | hold force [N] | ± (onset bracket, pull steps) [N] | limit | time [s] |", "|---|---|---|---|---|"]
    for tr, h, dt in holds:
        if isinstance(h, Exception):
            lines.append(f"| {tr:g} | — | — | {type(h).__name__}: {str(h)[:80]} | — |")
        else:
            flag = " !" if h.error > FORCE_TARGET * abs(h.force) else ""
            lines.append(f"| {tr:g} | {h.force:.5f} | {h.error:.1e}{flag} | {h.limit} | {dt:.2f} |")
    lines += ["", "The ± is the error of the hold-force search (half its onset bracket, or the change when the pull "
              f"steps are doubled). Mesh error of the hold force at {args.travel:g} mm: "
              f"{_hold_mesh_text(hold_mesh, hold_at, args.elems)}; of the closing path: ± {mesh_err['path']:.1e} N (the largest change with "
              f"{(3 * args.steps) // 2} or {2 * args.steps} closing steps instead of {args.steps}: friction keeps the history of the contact points, which "
              "migrate along the skin while they stick).", ""]
    if needed is not None:
        lines += [f"## Friction needed to hold {args.friction_for:g} N at {args.travel:g} mm", "", needed, ""]
    with open(os.path.join(args.out, "grasp.md"), "w") as fh:
        fh.write("\n".join(lines))
    print("\n".join(lines))
    if not args.no_plot:
        _figures(args, gripper, closed, holds)
    print(f"report written to {args.out}/")
    return 0


def _hold_mesh_text(est, hold_at: dict, elems: int) -> str:
    """The report's words on the hold force's mesh error ``est`` (a :class:`MeshEstimate` of the
    holds ``hold_at`` per mesh, finest ``elems``): ``± e N`` and, where the three meshes do not
    show convergence at second order or the error misses the target, ``!`` with the reason."""
    meshes = [e for e in (elems // 4, elems // 2, elems) if e >= 1]
    seq = " / ".join(f"{hold_at.get(e, math.nan):.4f}" for e in meshes)
    where = f"{' / '.join(str(e) for e in meshes)} elements per segment: {seq} N"
    flag = "" if est.met(FORCE_TARGET) else " !"
    if est.contracting:
        how = (f"the successive differences contract at second order (ratio {est.ratio:.2f}): the estimate "
               "is their geometric tail")
    elif math.isfinite(est.ratio):
        how = (f"the successive differences do not contract at second order (ratio {est.ratio:.2f}): no "
               "convergence is shown, the ± is the largest difference")
    else:
        how = "fewer than three meshes converged: no convergence is shown"
    return f"± {est.error:.1e} N{flag} (from {where}; {how})"


def _from_scene(args: Namespace) -> dict:
    """Set the grasp options of ``args`` from the scene file ``args.scene`` (its [grasp] and
    [finger] tables, SI → the command's mm); returns the finger's keyword arguments."""
    from .errors import SceneError
    from .scene import load_scene

    scene = load_scene(args.scene)
    if scene.grasp is None:
        raise SceneError(f"{args.scene}: no [grasp] table (see `finray grasp --help` and docs/grasp.md)")
    if len(scene.fingers) != 1:
        raise SceneError(f"{args.scene}: a grasp takes one [finger] (mirrored), got {len(scene.fingers)}")
    spec, g = scene.fingers[0], scene.grasp
    if spec.model == "joint":
        raise SceneError(f"{args.scene}: finger.model = \"joint\": `finray grasp` runs the paper model (the joint "
                         "model's grasp is not in the command yet: use finray_rs.grasp.Gripper(JointFinRay(...)) "
                         "from Python)")
    args.radius, args.at, args.mu = 1e3 * g.radius, g.at_node, g.friction
    args.travel, args.steps, args.max_pull, args.weight = 1e3 * g.travel, g.steps, g.max_pull, g.weight
    args.opening = None if g.opening is None else 1e3 * g.opening
    args.hold_at = None if g.hold_at is None else [1e3 * t for t in g.hold_at]
    args.friction_for = g.friction_for
    if spec.elems_per_segment is not None:
        args.elems = max(2, spec.elems_per_segment)
    return dict(spec.params)


def _needed_friction(args: Namespace, finger_kw: dict, gripper, cyl, opening: float, preload) -> str:
    """The report line of ``--friction-for``: μ ± its bisection bracket and its mesh error
    (the same search on half as many elements per segment, Richardson for second order)."""
    from . import FinRay
    from .errors import FinRayError
    from .grasp import Gripper, required_friction

    _progress(f"friction needed for {args.friction_for:g} N")
    kw = dict(travel=1e-3 * args.travel, pull=args.friction_for, steps=args.steps, preload=preload)
    try:
        fine = required_friction(gripper, cyl, **kw)
    except FinRayError as e:
        return f"Not found: {type(e).__name__}: {e}"
    try:
        coarse_f = FinRay(**finger_kw, elems_per_segment=args.elems // 2)
        coarse = required_friction(Gripper(coarse_f, opening=opening), cyl, **kw)
        mesh = f"{abs(fine.mu - coarse.mu) / 3:.1e}"
    except FinRayError as e:
        mesh = f"? ({type(e).__name__} on {args.elems // 2} elements per segment)"
    return (f"μ = {fine.mu:.4f} ± {fine.error:.1e} (bisection bracket {fine.bracket[0]:.4f}..{fine.bracket[1]:.4f}, "
            f"{len(fine.trials)} grasps; each trial closes with that μ and pulls in 20 steps), mesh error ± {mesh} "
            f"(Richardson from {args.elems // 2} and {args.elems} elements per segment).")


def _study_command(args: Namespace) -> int:
    """``finray grasp --study``: the design studies on the grasp, as tables."""
    from ._cli_args import normalize_study_name
    from ._cli_commands import error
    from .grasp_study import grasp_study, grasp_study_table
    from .study import paper_studies

    only = None
    if args.only is not None:
        only = normalize_study_name(args.only)
        if only not in paper_studies():
            return error(f"--only {args.only!r}: the studies are {', '.join(paper_studies())}")
    t0 = time.perf_counter()
    cases = grasp_study(only, mu=args.mu, travel=1e-3 * args.travel, steps=args.steps,
                        elems_per_segment=args.elems, max_elems=args.max_elems, quiet=not sys.stderr.isatty())
    dt = time.perf_counter() - t0
    os.makedirs(args.out, exist_ok=True)
    table = grasp_study_table(cases)
    text = (f"# The design studies on a grasp (μ = {args.mu:g}, {args.travel:g} mm of closing, "
            f"{args.elems} elements per segment, refined up to {args.max_elems} where a force misses its target)"
            f"\n\nEach design as a mirrored gripper on a free cylinder; "
            f"contact sides 2R + 4 mm apart at zero travel. {len(cases)} cases in {dt:.1f} s.\n\n{table}\n")
    with open(os.path.join(args.out, "grasp_study.md"), "w") as fh:
        fh.write(text)
    with open(os.path.join(args.out, "grasp_study.csv"), "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["study", "design", "radius_mm", "height_mm", "elems_per_segment", "squeeze_N", "squeeze_mesh_error_N", "hold_N",
                    "hold_error_N", "hold_mesh_error_N", "hold_mesh_contracting", "contact_length_mm", "wrap_deg", "peak_pressure_N_per_mm",
                    "drawn_in_mm", "drawn_in_mesh_error_mm", "status"])
        for c in cases:
            w.writerow([c.study, c.label, f"{1e3 * c.radius:g}", f"{1e3 * c.height:g}", c.elems_per_segment,
                        f"{c.squeeze:.6g}",
                        f"{c.squeeze_mesh_error:.3g}", f"{c.hold:.6g}", f"{c.hold_error:.3g}",
                        f"{c.hold_mesh_error:.3g}", int(c.hold_mesh_contracting), f"{1e3 * c.contact_length:.6g}",
                        f"{math.degrees(c.wrap_angle):.6g}", f"{1e-3 * c.peak_pressure:.6g}",
                        f"{1e3 * c.drawn_in:.6g}", f"{1e3 * c.drawn_in_mesh_error:.3g}", c.status])
    print(text)
    print(f"report written to {args.out}/")
    return 0


def _draw(ax, gripper, closed, k, color, alpha=1.0) -> None:
    import numpy as np
    from matplotlib.patches import Circle as Disc

    sol = closed.solution
    x = 1e3 * sol.positions[k]
    for a, b in gripper.model.description()["elements"]:
        ax.plot(x[[a, b], 0], x[[a, b], 1], color=color, lw=1.0, alpha=alpha)
    cx, cy = 1e3 * closed.pose[k, :2]
    ax.add_patch(Disc((cx, cy), 1e3 * closed.obj.radius, fill=False, color=color, alpha=alpha, lw=1.2))
    pts = sol.points(k)
    if pts:
        p = np.array([1e3 * q.position for q in pts])
        ax.plot(p[:, 0], p[:, 1], "o", ms=3, color="crimson", alpha=alpha)


def _figures(args, gripper, closed, holds) -> None:
    from ._mpl import require_matplotlib

    require_matplotlib()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4.8), constrained_layout=True)
    ax = axes[0]
    n = len(closed)
    for k, c in zip(sorted({0, n // 3, 2 * n // 3, n - 1}), ("0.75", "0.55", "0.35", "black")):
        _draw(ax, gripper, closed, k, c)
    ax.set_aspect("equal")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_title("fingers and object while closing (grey: earlier; red: contact points)", fontsize=9)
    ax = axes[1]
    ax.plot(1e3 * closed.travel, closed.squeeze, label="squeeze force (one finger)")
    ok = [(tr, h.force) for tr, h, _ in holds if not isinstance(h, Exception)]
    if ok:
        ax.plot([t for t, _ in ok], [f for _, f in ok], "s", label="hold force (pull along +y)")
    ax.set_xlabel("closing travel [mm]")
    ax.set_ylabel("force [N]")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.savefig(os.path.join(args.out, "grasp.png"), dpi=130)
    plt.close(fig)
    if args.animate:
        from matplotlib.animation import FuncAnimation, PillowWriter

        fig, ax = plt.subplots(figsize=(5, 5), constrained_layout=True)
        xs = 1e3 * closed.solution.positions
        lim = (xs[..., 0].min() - 5, xs[..., 0].max() + 5, xs[..., 1].min() - 5, xs[..., 1].max() + 5)

        def frame(k):
            ax.clear()
            _draw(ax, gripper, closed, k, "black")
            ax.set_xlim(lim[0], lim[1])
            ax.set_ylim(lim[2], lim[3])
            ax.set_aspect("equal")
            ax.set_title(f"travel {1e3 * closed.travel[k]:.2f} mm, squeeze {closed.squeeze[k]:.3f} N", fontsize=9)

        FuncAnimation(fig, frame, frames=len(closed)).save(os.path.join(args.out, "grasp.gif"), writer=PillowWriter(fps=8))
        plt.close(fig)
