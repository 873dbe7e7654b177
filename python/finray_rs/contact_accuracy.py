"""Contact forces of a scene with objects on a mesh meeting the force target, each with its
estimated discretization error.

``finray solve`` of a scene with ``[[objects]]`` presses the objects into the finger
(:func:`finray_rs.scene._solve_contact`). The force an object exerts is a global quantity of
the finger's equilibrium and converges as h² like a displacement (measured for the pressed
cantilever against the elastica: 3.9e-3, 1.2e-3, 3.1e-4, 9.6e-5 at 8 to 64 elements,
tests/test_contact_elastica.py). :func:`accurate_contact` therefore solves the same press on
4, 8, 16, ... elements per segment (:func:`finray_rs.accuracy.converge`) until every printed
number — the magnitude and both components of every object's force at every reported travel —
meets :data:`finray_rs.accuracy.FORCE_TARGET` (0.5 %) of the force's magnitude, and returns the
finest mesh's result with the Richardson error of each. A force that is zero on the three finest
meshes (an object not yet touching) is exact.

Measured (``finray solve examples/press_cylinder.toml``, a 10 mm cylinder pressed 10 mm into
the default finger at C2 in 4 steps): the paper model (the default of a scene with objects)
meets the target on 16 elements per segment, every |F|, Fx and Fy. Contact on the joint model
(``--model joint``) meets it on every |F| and Fx; Fy at 7.5 mm scatters (docs/accuracy.md: a
point force kinks a shear-flexible centerline by F/κGA, a contact region of F·R/κGA that no
practical mesh resolves).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .accuracy import FORCE_TARGET, converge

__all__ = ["accurate_contact", "contact_cells", "CONTACT_MAX_ELEMS"]

#: The finest mesh tried for a contact press (elements per segment).
CONTACT_MAX_ELEMS = 32


def accurate_contact(spec, scene, model: str, *, target: float = FORCE_TARGET,
                     max_elems: int = CONTACT_MAX_ELEMS) -> dict:
    """The scene's press (``scene.objects``, ``scene.travel``, ``scene.steps``) against the
    finger of ``spec`` (a :class:`finray_rs.scene.FingerSpec`) in ``model``, on the uniform mesh
    meeting ``target`` (relative to each force's magnitude, on the magnitude and on both
    components).

    Returns the dict of :func:`finray_rs.scene._solve_contact` on the finest mesh evaluated,
    plus ``force_error_N`` (per station, per object: the error of (Fx, Fy, |F|) [N]),
    ``force_target`` (relative), ``elems_per_segment``, ``meshes`` (levels evaluated), ``met``
    (every force within its target) and ``seconds`` (cost of all meshes)."""
    from .joints import build_finger
    from .scene import _solve_contact

    def evaluate(n):
        finger = build_finger(model, spec.params, elems_per_segment=n)
        res = _solve_contact(finger, scene)
        vals = {}
        for s, forces in enumerate(res["force_N"]):
            for b, f in enumerate(forces):
                vals[(s, b, "x")] = float(f[0])
                vals[(s, b, "y")] = float(f[1])
                vals[(s, b, "abs")] = float(math.hypot(f[0], f[1]))
        return vals, res

    def tolerance(key: Any, vals: Any) -> float:
        s, b, _ = key  # (station, object, component)
        return target * vals[(s, b, "abs")]

    # every printed number (|F|, Fx, Fy) drives the mesh, each against target·|F|
    conv = converge(evaluate, tolerance, max_elems=max_elems)
    out = dict(conv.result)
    est = conv.estimates
    out["force_error_N"] = [[[est[(s, b, c)].error for c in ("x", "y", "abs")] for b in range(len(forces))]
                            for s, forces in enumerate(out["force_N"])]
    out["force_target"] = float(target)
    out["elems_per_segment"] = conv.elems_per_segment
    out["meshes"] = list(conv.levels)
    out["met"] = bool(conv.met)
    out["seconds"] = conv.seconds
    return out


def contact_cells(res: dict) -> list[list[str]]:
    """Per station, per object, the printed text ``|F| = 0.6681 ± 0.0003 N`` with its
    components, each ± its estimated error (``!`` above the target)."""
    from .accuracy import Estimate, format_estimate

    rows = []
    t = res["force_target"]
    for forces, errors in zip(res["force_N"], res["force_error_N"]):
        row = []
        for f, (ex, ey, ea) in zip(forces, errors):
            mag = float(np.hypot(*f))
            tol = t * mag
            fx, fy, fa = (format_estimate(Estimate(v, e, tol), decimals=4, unit="N")
                          for v, e in ((f[0], ex), (f[1], ey), (mag, ea)))
            row.append(f"|F| = {fa}, Fx = {fx}, Fy = {fy}")
        rows.append(row)
    return rows
