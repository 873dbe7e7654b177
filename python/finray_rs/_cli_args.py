"""Argument types and the ``finray`` parser with its subcommands (run, study, solve, optimize).

Units on the command line: lengths in mm where a length is asked for, forces in N, angles in
degrees (the Python API takes SI units and radians).
"""

from __future__ import annotations

import argparse
import difflib
import math

__all__ = ["COMMANDS", "build_parser", "bounded_int", "finite_float", "force_list",
           "normalize_study_name", "suggest_command"]

COMMANDS = ("run", "study", "solve", "optimize", "grasp", "export")
"""The subcommands; ``finray`` without one runs ``run``."""

MAX_CROSSBEAMS = 50
MAX_ELEMS = 1000
MAX_WORKERS = 1024

DEFAULT_FORCES = (0.2, 0.4, 0.6, 0.8)
"""The paper's forces [N]."""

DEFAULT_MIN_ALLOWABLE = 1.5
"""``finray optimize``'s default lower bound on the maximum allowable force [N]."""

PNG_NAME = "finray_deformed.png"

MODEL_HELP = ("beam model of the design numbers: joint (finite joints, Timoshenko: the model validated "
              "against the continuum, docs/validation.md; default) or paper (the paper's plain model)")


def relative_target(text: str) -> float:
    """An argparse type: a relative accuracy target in (0, 0.5), e.g. 1e-3 = 0.1 %."""
    value = finite_float(text)
    if not 0 < value < 0.5:
        raise argparse.ArgumentTypeError(f"expected a relative target in (0, 0.5), e.g. 1e-3 for 0.1 %, got {text!r}")
    return value


def _add_accuracy(g, d=lambda v: v, *, elems_help: str) -> None:
    """--model, --target-disp, --target-force, --elems, --max-elems (shared by the commands)."""
    from .accuracy import DISPLACEMENT_TARGET, FORCE_TARGET

    g.add_argument("--model", choices=("joint", "paper"), default=d("joint"), help=MODEL_HELP)
    g.add_argument("--target-disp", type=relative_target, default=d(DISPLACEMENT_TARGET), metavar="REL",
                   help=f"accuracy target of every displacement, relative to |d| (default {DISPLACEMENT_TARGET:g} "
                        "= 0.1 %%)")
    g.add_argument("--target-force", type=relative_target, default=d(FORCE_TARGET), metavar="REL",
                   help=f"accuracy target of every allowable force, relative (default {FORCE_TARGET:g} = 0.5 %%)")
    g.add_argument("--elems", type=bounded_int(1, MAX_ELEMS), default=d(None), metavar="N", help=elems_help)
    g.add_argument("--max-elems", type=bounded_int(4, MAX_ELEMS), default=d(64), metavar="N",
                   help="finest mesh the accuracy targets may ask for (default 64 elements per segment)")


def bounded_int(low: int, high: int):
    """An argparse type: an integer in ``low..high`` (inclusive), else a usage error."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer in {low}..{high}, got {text!r}") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"expected an integer in {low}..{high}, got {text}")
        return value

    parse.__name__ = "int"
    return parse


def finite_float(text: str) -> float:
    """An argparse type: a finite float."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def positive_float(text: str) -> float:
    """An argparse type: a finite float > 0."""
    value = finite_float(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


def force_list(text: str) -> tuple[float, ...]:
    """An argparse type: comma-separated, finite, non-zero, distinct forces [N]."""
    parts = [p.strip() for p in text.split(",") if p.strip()]
    if not parts:
        raise argparse.ArgumentTypeError("expected a comma-separated list of forces in N")
    forces = []
    for p in parts:
        try:
            f = float(p)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a force in N: {p!r}") from None
        if not math.isfinite(f) or f == 0.0:
            raise argparse.ArgumentTypeError(f"forces must be finite and non-zero, got {p!r}")
        forces.append(f)
    if len(set(forces)) != len(forces):
        raise argparse.ArgumentTypeError(f"repeated force in {text!r}")
    return tuple(forces)


def normalize_study_name(text: str) -> str:
    """``"top-angle"``, ``"top_angle"``, ``"Top Angle"`` -> ``"top angle"``."""
    return " ".join(text.replace("-", " ").replace("_", " ").lower().split())


def suggest_command(word: str) -> str:
    """The message for an unknown subcommand, with a "did you mean" when one is close."""
    close = difflib.get_close_matches(word, COMMANDS, n=1, cutoff=0.5)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    return f"unknown command {word!r}{hint}; commands: {', '.join(COMMANDS)} (see finray --help)"


_FMT = argparse.RawDescriptionHelpFormatter

_RUN_EXAMPLES = """\
examples:
  finray                                  the paper's default finger, F = 0.2..0.8 N at each node
  finray run -k 3 --top-angle 35 --no-plot
  finray --model paper --target-force 1e-3   the paper's plain model first, forces to 0.1 %
  finray run --forces 0.1,0.5 --csv results.csv --out figures/
"""

_STUDY_EXAMPLES = """\
examples:
  finray study                            all four studies into finray_study/
  finray study --only top-angle --model paper --out angle_study
  finray study --workers 2 --no-plot      tables and CSVs only
"""

_SOLVE_EXAMPLES = """\
examples:
  finray solve examples/default_finger.toml
  finray solve examples/default_finger.toml --out results.json --figure shapes.png
  finray solve examples/default_finger.toml --model paper
"""

_OPTIMIZE_EXAMPLES = f"""\
examples:
  finray optimize --quick                 a 12-design grid, bound {DEFAULT_MIN_ALLOWABLE:g} N
  finray optimize --min-allowable 1.5 --workers 2
  finray optimize --quick --node 3 --force 0.2 --no-plot
"""


def _run_options(suppress: bool = False) -> argparse.ArgumentParser:
    """The run options; with ``suppress`` (for the ``run`` subparser) an option left out keeps
    the value given before the subcommand (``finray -k 3 run`` = ``finray run -k 3``)."""
    p = argparse.ArgumentParser(add_help=False)

    def d(value):
        return argparse.SUPPRESS if suppress else value

    g = p.add_argument_group("finger and loads (run)")
    g.add_argument("--crossbeams", "-k", type=bounded_int(1, MAX_CROSSBEAMS), default=d(4), metavar="K",
                   help=f"number of crossbeams (ribs), 1..{MAX_CROSSBEAMS}, default 4")
    g.add_argument("--top-angle", type=finite_float, default=d(None), metavar="DEG",
                   help="angle at the tip between contact and back side [deg]; "
                        "W = H tan(angle) (default: W = 40 mm, i.e. 29.05 deg)")
    g.add_argument("--inclination", type=finite_float, default=d(0.0), metavar="DEG",
                   help="rib angle from horizontal [deg], positive rising toward the back side (default 0)")
    g.add_argument("--connection", choices=("rigid", "simple"), default=d("rigid"),
                   help="rib-to-side connection: rigid (default) or simple (pinned)")
    _add_accuracy(g, d, elems_help="a fixed mesh of N beam elements per segment instead of the one the targets "
                  "choose (errors estimated from N/4, N/2, N; marked ! where above the target)")
    g.add_argument("--forces", type=force_list, default=d(DEFAULT_FORCES), metavar="F1,F2,...",
                   help="forces [N], comma-separated (default 0.2,0.4,0.6,0.8)")
    g.add_argument("--no-allowable", action="store_true", default=d(False),
                   help="skip the maximum allowable forces")
    g.add_argument("--out", default=d("."), metavar="DIR",
                   help=f"directory for {PNG_NAME} (default: current directory)")
    g.add_argument("--no-plot", action="store_true", default=d(False),
                   help="do not write the PNG (no matplotlib needed)")
    g.add_argument("--csv", default=d(None), metavar="FILE",
                   help="also write the results as CSV (node, force [N], |d|, u, w [mm])")
    return p


def _add_study(sub) -> None:
    from .study import PAPER_FORCES

    p = sub.add_parser(
        "study", help="the paper's four design studies, written as a report folder",
        description="Run the paper's design studies (crossbeams, top angle, inclination, connection) "
        "and write a report folder (Markdown, CSV, PNG).", epilog=_STUDY_EXAMPLES, formatter_class=_FMT)
    p.add_argument("--out", default="finray_study", metavar="DIR", help="report folder (default: finray_study)")
    _add_accuracy(p, elems_help="a fixed mesh of N elements per segment instead of the one the targets choose "
                  "per design (errors estimated from N/4, N/2, N)")
    p.add_argument("--forces", type=force_list, default=PAPER_FORCES, metavar="F1,F2,...",
                   help="forces [N] (default 0.2,0.4,0.6,0.8)")
    p.add_argument("--no-allowable", action="store_true", help="skip the maximum allowable forces")
    p.add_argument("--only", type=normalize_study_name, default=None, metavar="STUDY",
                   help="run one study: crossbeams, top-angle, inclination or connection")
    p.add_argument("--workers", type=bounded_int(1, MAX_WORKERS), default=1, metavar="N",
                   help="parallel worker processes (default 1: serial)")
    p.add_argument("--no-plot", "--no-figures", dest="no_plot", action="store_true",
                   help="tables and CSVs only (no matplotlib needed)")
    p.add_argument("--quiet", action="store_true", help="no progress bar (it is drawn only on a terminal)")


def _add_solve(sub) -> None:
    p = sub.add_parser("solve", help="solve a scene file (TOML or JSON)",
                       description="Solve a scene file (TOML or JSON): print the junction displacements "
                       "[mm] of every case; optionally write the results as JSON and a figure.",
                       epilog=_SOLVE_EXAMPLES, formatter_class=_FMT)
    p.add_argument("scene", help="scene file (.toml or .json); see finray_rs.scene for the format")
    p.add_argument("--out", default=None, metavar="FILE",
                   help="write the results as JSON to FILE: reported junctions, and per case the full "
                        "final state (u, w [m], theta [rad]) of every node and the reactions")
    p.add_argument("--figure", default=None, metavar="PNG",
                   help="draw every finger undeformed and deformed under each load case")
    p.add_argument("--model", choices=("joint", "paper"), default=None,
                   help="beam model of every finger (default: the scene's `model`, else joint: the validated "
                        "model; paper: the paper's plain model)")


def _add_optimize(sub) -> None:
    p = sub.add_parser(
        "optimize", help="the most compliant finger above a bound on the maximum allowable force",
        description="Grid search over crossbeams, top angle, inclination, connection and rib/side thickness "
        "for the most compliant finger (|d|/F at a node) whose maximum allowable force stays above a bound.",
        epilog=_OPTIMIZE_EXAMPLES, formatter_class=_FMT)
    p.add_argument("--min-allowable", type=positive_float, default=DEFAULT_MIN_ALLOWABLE, metavar="N",
                   help=f"lower bound on the finger's maximum allowable force [N] (default {DEFAULT_MIN_ALLOWABLE:g})")
    p.add_argument("--node", type=bounded_int(1, MAX_CROSSBEAMS), default=2,
                   help="contact junction Ci of the compliance (default 2); at most the grid's smallest k")
    p.add_argument("--force", type=positive_float, default=0.4, help="reference force [N] (default 0.4)")
    p.add_argument("--elems", type=bounded_int(1, MAX_ELEMS), default=8, metavar="N",
                   help="elements per segment of the screening of the grid (default 8); the printed numbers "
                        "are re-evaluated on meshes meeting the targets")
    p.add_argument("--model", choices=("joint", "paper"), default="joint", help=MODEL_HELP)
    p.add_argument("--target-disp", type=relative_target, default=1e-3, metavar="REL",
                   help="accuracy target of the printed compliances (default 1e-3)")
    p.add_argument("--target-force", type=relative_target, default=5e-3, metavar="REL",
                   help="accuracy target of the printed allowable forces (default 5e-3)")
    p.add_argument("--quick", action="store_true", help="a small grid of 12 designs (for a first look)")
    p.add_argument("--workers", type=bounded_int(1, MAX_WORKERS), default=1, metavar="N",
                   help="worker processes (default 1)")
    p.add_argument("--out", default="finray_optimize", metavar="DIR", help="report folder (default finray_optimize)")
    p.add_argument("--no-plot", action="store_true", help="no tradeoff.png (no matplotlib needed)")
    p.add_argument("--quiet", action="store_true", help="no progress bar (it is drawn only on a terminal)")
    p.add_argument("--method", choices=("grid", "gradient"), default="grid",
                   help="grid search (default) or SLSQP with exact gradients (finray_rs.gradient_opt)")
    p.add_argument("--starts", type=bounded_int(1, 100), default=3, metavar="N",
                   help="--method gradient: starts per (k, connection) (default 3)")
    p.add_argument("--pareto", type=bounded_int(0, 50), default=0, metavar="N",
                   help="--method gradient: N bounds of an epsilon-constraint Pareto front (default 0: none)")
    p.add_argument("--objective", choices=("compliance", "press-force-max", "press-force-min", "peak-force-min"),
                   default="compliance", help="--method gradient: the objective (default compliance); the press-* and "
                   "peak-* ones on a frictionless cylinder pressed into the contact side (finray_rs.gradient_opt)")
    p.add_argument("--travel", type=positive_float, default=0.012, metavar="M",
                   help="--method gradient, grasp objectives: the cylinder's travel [m] (default 0.012)")
    p.add_argument("--radius", type=positive_float, default=0.010, metavar="M",
                   help="--method gradient, grasp objectives: the cylinder's radius [m] (default 0.010)")
    p.add_argument("--object-height", type=positive_float, default=None, metavar="M",
                   help="--method gradient, grasp objectives: the cylinder's height [m] (default 0.0288, C2 of the "
                   "default finger)")


def build_parser() -> argparse.ArgumentParser:
    """The ``finray`` parser: the run options at the top level (``finray`` alone runs the
    main job) and the subcommands run, study, solve, optimize, each with its own --help."""
    from ._version import __version__

    run_opts = _run_options()
    p = argparse.ArgumentParser(
        prog="finray", parents=[run_opts], formatter_class=_FMT,
        description=(
            "Co-rotational beam models of Fin-Ray fingers. Without a command: the design study of one "
            "finger (same as 'finray run'): a dead point force F along +x at each contact-side node "
            "i = 1..k in turn; prints the displacement of the loaded node [mm] and the maximum allowable "
            "force [N] of every node in the joint and the paper beam model side by side, each number on a "
            "mesh meeting its accuracy target and shown with its estimated error, and plots the deformed "
            "shapes. Defaults: the paper's finger (H = 72 mm, W = 40 mm, k = 4, rigid). Units: mm, N, N/mm, deg."),
        epilog=_RUN_EXAMPLES + "\ncommand help: finray COMMAND --help\n")
    p.add_argument("--version", action="version", version=f"finray {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", title="commands")
    sub.add_parser("run", parents=[_run_options(suppress=True)], help="the design study of one finger (the default)",
                   description="The design study of one finger: a dead point force F along +x at each "
                   "contact-side node in turn; displacement tables [mm] and a figure.",
                   epilog=_RUN_EXAMPLES, formatter_class=_FMT)
    _add_study(sub)
    _add_solve(sub)
    _add_optimize(sub)
    from ._cli_export import add_export
    from ._cli_grasp import add_grasp

    add_grasp(sub)
    add_export(sub)
    return p
