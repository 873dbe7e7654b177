"""Command line ``finray`` (also ``python -m finray_rs``): subcommands run, study, solve, optimize.

``finray`` with no subcommand is ``finray run``: it builds the default finger of
docs/scenes.md §1, applies a dead point force F = 0.2, 0.4, 0.6, 0.8 N along +x at each
contact-side node i = 1..k in turn, prints the displacement tables [mm] and the maximum
allowable forces [N] of the joint and the paper beam model side by side (every number on a mesh
meeting its accuracy target, with its estimated error: docs/accuracy.md) and writes
``finray_deformed.png``. ``finray study`` runs the paper's design studies into a
report folder, ``finray solve SCENE`` solves a scene file, ``finray optimize`` searches a grid
of designs. Units on the command line: mm, N, N/mm, deg.

Exit codes: 0 success; 1 invalid model or geometry (the library's ModelError /
GeometryError / OptionsError), a failed solve, missing matplotlib for a figure, or an output
that cannot be written; 2 bad command-line values or an unknown command (argparse).
"""

from __future__ import annotations

import math
import os
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ._cli_args import COMMANDS, DEFAULT_FORCES, PNG_NAME, build_parser, suggest_command
from ._cli_commands import error as _error
from ._cli_commands import optimize_command, solve_command, study_command
from .tables import force_label

__all__ = ["main", "build_parser", "run_study", "Study", "DEFAULT_FORCES"]


# ---------------------------------------------------------------- the study

@dataclass
class Study:
    """Results of a design study on one finger.

    Attributes
    ----------
    finray : FinRay
        The finger solved.
    forces : tuple of float
        Applied forces [N], in column order.
    solutions : dict ``{node_i: {force_N: Solution or None}}``
        The converged Solution; for a failed solve the partial ``.solution`` of the
        ConvergenceError (``converged == False``) or None.
    failures : dict ``{(node_i, force_N): str}``
        Why a cell has no converged result (short, one line each).
    messages : dict ``{(node_i, force_N): str}``
        The library's full error message of each failure.
    solve_time : float
        Wall time [s] summed over the ``finray.solve`` calls only.
    """

    finray: Any
    forces: tuple
    solutions: dict = field(default_factory=dict)
    failures: dict = field(default_factory=dict)
    messages: dict = field(default_factory=dict)
    solve_time: float = 0.0

    def _converged(self, node: int, force: float):
        if (node, force) in self.failures:
            return None
        sol = self.solutions.get(node, {}).get(force)
        if sol is None or not bool(getattr(sol, "converged", True)):
            return None
        return sol

    def loaded_displacement(self, node: int, force: float):
        """(u, w) [m] of the loaded node Ci, shape (2,), or None without a converged result."""
        sol = self._converged(node, force)
        if sol is None:
            return None
        return np.asarray(sol.displacements, dtype=float)[self.finray.node(node), :2].copy()

    def magnitudes(self) -> dict:
        """``{node_i: {force_N: |d| [m] or None}}``, |d| = sqrt(u^2 + w^2) at Ci."""
        out: dict = {}
        for i in self.solutions:
            out[i] = {}
            for f in self.forces:
                d = self.loaded_displacement(i, f)
                out[i][f] = None if d is None else float(math.hypot(d[0], d[1]))
        return out

    def components(self) -> dict:
        """``{node_i: {force_N: (u, w) [m] or None}}`` at the loaded node Ci."""
        out: dict = {}
        for i in self.solutions:
            out[i] = {}
            for f in self.forces:
                d = self.loaded_displacement(i, f)
                out[i][f] = None if d is None else (float(d[0]), float(d[1]))
        return out

    def totals(self) -> tuple[int, int, int]:
        """(number of solves, Newton iterations, factorizations) over all stored solutions."""
        n = it = fac = 0
        for cells in self.solutions.values():
            for sol in cells.values():
                n += 1
                if sol is not None:
                    it += int(getattr(sol, "n_iterations", 0))
                    fac += int(getattr(sol, "n_factorizations", 0))
        return n, it, fac


def run_study(finray, forces: Sequence[float] = DEFAULT_FORCES, nodes=None, **solve_opts) -> Study:
    """Solve ``finray.solve(i, F)`` for every node i and force F.

    Parameters
    ----------
    finray : FinRay
        The finger.
    forces : sequence of float
        Forces F [N] (dead, along +x, at the contact-side junction Ci).
    nodes : iterable of int, optional
        Loaded nodes (paper numbering); default 1..k.
    **solve_opts
        Passed to ``FinRay.solve`` (increments, tol, ...).

    Returns
    -------
    Study
        A ConvergenceError, SelfContactError (the finger folds through itself) or
        MechanismError of one solve is recorded as a failure (an N.A. cell), not raised; any
        other library error propagates.
    """
    from . import ConvergenceError, MechanismError, SelfContactError

    forces = tuple(float(f) for f in forces)
    if nodes is None:
        nodes = range(1, int(finray.n_crossbeams) + 1)
    study = Study(finray=finray, forces=forces)
    for i in nodes:
        study.solutions[i] = {}
        for f in forces:
            t0 = time.perf_counter()
            try:
                sol = finray.solve(i, f, **solve_opts)
            except (ConvergenceError, SelfContactError) as exc:
                study.solve_time += time.perf_counter() - t0
                part = getattr(exc, "solution", None)
                study.solutions[i][f] = part
                reached = ""
                lf = getattr(part, "load_factors", None)
                if lf is not None and len(lf):
                    lam = float(lf[-1])
                    reached = f", converged up to load factor {lam:.3f} (F = {lam * f:.3g} N)"
                study.failures[(i, f)] = f"{type(exc).__name__}{reached}"
                study.messages[(i, f)] = str(exc)
                continue
            except MechanismError as exc:
                study.solve_time += time.perf_counter() - t0
                study.solutions[i][f] = None
                where = ""
                if getattr(exc, "node", None) is not None:
                    where = f" at mesh node {exc.node} ({getattr(exc, 'dof', '?')})"
                study.failures[(i, f)] = f"MechanismError (singular tangent{where})"
                study.messages[(i, f)] = str(exc)
                continue
            study.solve_time += time.perf_counter() - t0
            study.solutions[i][f] = sol
    return study


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code (0 ok, 1 model/solver/output error, 2 usage).

    ``finray [options]`` and ``finray run [options]`` run the design study of one finger;
    ``finray study``, ``finray solve SCENE`` and ``finray optimize`` are the other commands
    (``finray COMMAND --help``).

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name; default ``sys.argv[1:]``.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and not argv[0].startswith("-") and argv[0] not in COMMANDS:
        print(f"usage: finray [COMMAND] [options]\nfinray: error: {suggest_command(argv[0])}", file=sys.stderr)
        return 2
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: --help/--version (0) or a usage error (2)
        return int(exc.code) if isinstance(exc.code, int) else 2
    from ._cli_export import export_command
    from ._cli_grasp import grasp_command

    command = {"study": study_command, "solve": solve_command, "optimize": optimize_command,
               "grasp": grasp_command, "export": export_command}.get(args.command)
    if command is not None:
        return command(args)
    return run_command(args)


def _describe_mesh(res: dict) -> str:
    m = res["mesh"]
    levels = "/".join(str(n) for n in m["levels"])
    return (f"{m['model']}: {m['elems_per_segment']} elements/segment ({len(res['elements'])} elements; "
            f"meshes {levels} evaluated, {m['seconds']:.1f} s)")


def run_command(args) -> int:
    """``finray run`` (and ``finray`` alone): one finger, both beam models side by side, every
    number on a mesh meeting its accuracy target and printed with its estimated error."""
    from . import FinrayError, GeometryError, ModelError, OptionsError
    from ._mpl import PLOT_HINT, have_matplotlib
    from .accuracy_tables import (allowable_side_by_side, components_with_errors, results_csv,
                                  side_by_side_displacements)
    from .joints import build_finger
    from .plotting import describe_finger
    from .study import evaluate_design_accurate

    if not args.no_plot and not have_matplotlib():
        return _error(PLOT_HINT)

    params = dict(n_crossbeams=args.crossbeams, inclination=math.radians(args.inclination),
                  connection=args.connection)
    if args.top_angle is not None:
        params["top_angle"] = math.radians(args.top_angle)
    models = [args.model] + [m for m in ("joint", "paper") if m != args.model]
    try:
        finger = build_finger(args.model, params, elems_per_segment=4)
    except (ModelError, OptionsError) as exc:  # GeometryError is a ModelError
        kind = "invalid finger geometry" if isinstance(exc, GeometryError) else "invalid finger"
        text = str(exc)
        return _error(text if text.lower().startswith("invalid") else f"{kind}: {text}")

    targets = (args.target_disp, args.target_force)
    print(describe_finger(finger).rsplit(",", 1)[0])
    print("Design study: dead point force F along +x at contact-side node i = 1.."
          f"{finger.n_crossbeams}, F = {', '.join(force_label(f) for f in args.forces)}")
    print(f"Models: {models[0]} (the design numbers) beside {models[1]}; joint = finite joints + Timoshenko "
          "(validated against the continuum, docs/validation.md), paper = the paper's plain beam model")
    print(f"Accuracy targets: displacements {100 * targets[0]:g} % of |d|, allowable forces {100 * targets[1]:g} %; "
          "each number ± its estimated discretization error (Richardson, h²); ! = above its target")
    t0 = time.perf_counter()
    results = {}
    try:
        for m in models:
            results[m] = evaluate_design_accurate(params, args.forces, model=m, targets=targets,
                                                  allowable=not args.no_allowable, max_elems=args.max_elems,
                                                  elems_per_segment=args.elems)
    except (ModelError, OptionsError) as exc:
        return _error(f"invalid model: {exc}")
    except FinrayError as exc:
        return _error(f"solver failed: {exc}")
    elapsed = time.perf_counter() - t0
    for m in models:
        print(f"Mesh {_describe_mesh(results[m])}")
    print(f"(one mesh per model, reused for every load case; choosing and solving took {elapsed:.1f} s)")
    print()
    short = f"k = {finger.n_crossbeams}, {finger.connection}, inclination {args.inclination:+g} deg"
    if args.top_angle is not None:
        short += f", top angle {args.top_angle:g} deg"
    print(f"{short}: displacement magnitude |d| at the loaded node [mm], {' | '.join(models)}")
    print(side_by_side_displacements(results, args.forces))
    for m in models:
        for key, msg in sorted(results[m]["failures"].items()):
            i, fj = key.split(",")
            if str(msg).startswith("self-contact"):  # SelfContactError: its first clause says where
                why = "the finger folds through itself, " + str(msg).split(";")[0]
            else:
                why = "no converged solution (the solver stopped before the full force)"
            print(f"N.A. ({m}): node {i}, {force_label(args.forces[int(fj)])}: {why}")
    print()
    primary = results[models[0]]
    print(f"{short}: displacement (u, w) of the loaded node [mm], {models[0]} model")
    print(components_with_errors(primary, args.forces))
    print()
    if not args.no_allowable:
        print(f"{short}: maximum allowable force [N] (first critical point or self-contact of a dead push at "
              "node i; finger = the smallest)")
        print(allowable_side_by_side(results))
        if any(r["missed"] for r in results.values()):
            print("! = estimated error above the target: a node's self-contact force (members touching) converges at "
                  "first order only and does not drive the mesh (docs/accuracy.md)." if all(
                      k.startswith("F,") for r in results.values() for k in r["missed"]) else
                  "! = estimated error above the target (a fixed --elems mesh, or --max-elems too small).")
        print()

    if args.csv is not None:
        try:
            results_csv(results, args.forces, args.csv)
        except OSError as exc:
            return _error(f"cannot write {args.csv}: {exc}")
        print(f"wrote {os.path.abspath(args.csv)}")

    if not args.no_plot:
        from .plotting import plot_study

        shown = build_finger(models[0], params, elems_per_segment=primary["mesh"]["elems_per_segment"])
        try:
            study = run_study(shown, args.forces)
            os.makedirs(args.out, exist_ok=True)
            path = os.path.join(args.out, PNG_NAME)
            plot_study(shown, study.solutions, path)
        except OSError as exc:
            return _error(f"cannot write the plot to {args.out}: {exc}")
        except FinrayError as exc:
            return _error(f"solver failed: {exc}")
        print(f"wrote {os.path.abspath(path)}")

    iters = sum(r["iterations"] for r in results.values())
    print(f"total time: {elapsed:.1f} s on the chosen meshes and the coarser ones of the error estimates "
          f"({iters} Newton iterations on the chosen meshes, load control)")
    return 0
