"""Time to accuracy: for each scene, the wall time and mesh that :func:`finray_rs.accuracy.converge`
needs to reach 1 %, 0.1 % and 0.01 % on the displacements and on the allowable force.

Displacements: |d| of the loaded junction Ci under 0.8 N at each Ci = 1..k (k numbers); force:
the maximum allowable force at Ck (the governing node of the rigid designs).
Each target is a separate run from the coarsest mesh, so a time includes every mesh of its
sequence. ``python -m finray_rs.time_to_accuracy [--model joint]`` prints the Markdown table.
"""

from __future__ import annotations

import argparse
import sys
import time

from .accuracy import converge
from .joints import build_finger

__all__ = ["time_to_accuracy", "main"]

TARGETS = (1e-2, 1e-3, 1e-4)


def time_to_accuracy(params: dict, model: str, quantity: str, target: float, *, max_elems: int = 256):
    """(seconds, elems_per_segment, met) for ``quantity`` "displacement" or "force" to reach the
    relative ``target`` on ``params`` (FinRay keyword arguments) in ``model``."""
    k = int(params.get("n_crossbeams", 4))

    def evaluate(n):
        f = build_finger(model, params, elems_per_segment=n)
        if quantity == "displacement":
            return {i: f.solve(i, 0.8).displacement(f.node(i)) for i in range(1, k + 1)}, None
        a = f.max_allowable_force(k)
        return {"F": (a.force, a.kind)}, None

    def tol(key, vals):
        return target * abs(vals[key])

    t0 = time.perf_counter()
    conv = converge(evaluate, tol, max_elems=max_elems)
    return time.perf_counter() - t0, conv.elems_per_segment, conv.met


def main(argv=None) -> int:
    """Print the table for the stored continuum scenes (plane stress)."""
    from .validation.continuum import SCENES

    p = argparse.ArgumentParser(prog="python -m finray_rs.time_to_accuracy", description=__doc__.splitlines()[0])
    p.add_argument("--model", choices=("joint", "paper"), default="joint")
    p.add_argument("--scenes", nargs="*", default=None)
    args = p.parse_args(argv)
    names = args.scenes or list(SCENES)
    head = [f"{q} {100 * t:g} %" for q in ("displacement", "force") for t in TARGETS]
    print(f"{args.model} model: seconds (elements per segment) to reach each target; ! = not reached by 256")
    print("| scene | " + " | ".join(head) + " |")
    print("|" + "---|" * (len(head) + 1))
    for name in names:
        cells = []
        for q in ("displacement", "force"):
            for t in TARGETS:
                s, n, met = time_to_accuracy(SCENES[name], args.model, q, t)
                cells.append(f"{s:.2f} ({n}){'' if met else ' !'}")
        print(f"| {name} | " + " | ".join(cells) + " |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
