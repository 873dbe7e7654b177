"""Continuum reference solutions of the Fin-Ray scenes (docs/scenes.md §1), stored as JSON.

A scene is a :class:`finray_rs.FinRay` parameter set. Its solid (the union of the member
strips, :mod:`.geometry`) is meshed with P2 triangles and solved by :mod:`.fem`: plane
stress, total Lagrangian St Venant–Kirchhoff, incremental Newton. The base edge y = 0 is
clamped. "F at node i" is a dead force (F, 0) spread uniformly over a patch of length h on
the contact side's outer edge (x = −h/2), centred at the height of Ci; the displacement of
a junction is the FE displacement interpolated at its centerline point (Ci = (0, yi)).

For each node i = 1..k one load path is followed through the forces (0.2, 0.4, 0.6, 0.8 N);
at each force the displacements (u, w) of all contact junctions C1..Ck and of the tip T
are recorded.
"""

from __future__ import annotations

import math
import platform
import time

import numpy as np

from .fem import ContinuumSolver, clipped_edge_load

__all__ = ["SCENES", "PLANE_STRAIN_SCENES", "FORCES", "finger_for", "solve_scene"]

FORCES = (0.2, 0.4, 0.6, 0.8)
"""Forces [N] of the paper's tables (docs/scenes.md §1)."""

SCENES: dict[str, dict] = {
    "default": {},
    "k2": {"n_crossbeams": 2},
    "k3": {"n_crossbeams": 3},
    "k5": {"n_crossbeams": 5},
    "top20": {"top_angle": math.radians(20.0)},
    "top30": {"top_angle": math.radians(30.0)},
    "top40": {"top_angle": math.radians(40.0)},
    "incl-10": {"inclination": math.radians(-10.0)},
    "incl+10": {"inclination": math.radians(10.0)},
}
"""The paper's design studies (docs/scenes.md §1), one parameter off the default each; the
default finger is k = 4, top angle 29.05° (W = 40 mm), inclination 0°. The "simple"
(pinned) connection has no solid counterpart — a pin is not a union of strips — and is not
a continuum scene."""

PLANE_STRAIN_SCENES: dict[str, dict] = {"default-plane-strain": {}}
"""Scenes solved in plane strain (b ≫ h) instead of plane stress, to measure the beam
model's modulus option against the matching continuum."""


def finger_for(params: dict, **extra):
    """The :class:`finray_rs.FinRay` of a scene's parameters (rigid connection)."""
    from .. import FinRay

    return FinRay(**params, **extra)


def clamped_solver(finger, size: float, *, nu: float = 0.3, plane: str = "stress", mesher=None):
    """The finger's solid meshed at element size ``size`` [m] (``mesher``, default
    :func:`.geometry.mesh_finger`), its base edge y = 0 clamped: (solver, contact side's
    thickness h [m], meshing time [s]). One Young's modulus for all members."""
    from .geometry import mesh_finger

    E = float(finger.E[0])
    if not np.allclose(finger.E, E):
        raise ValueError("the continuum reference supports one Young's modulus for all members")
    h_c = float(np.sqrt(12.0 * finger.I[0] / finger.A[0]))  # contact side thickness
    b = float(finger.A[0] / h_c)
    t0 = time.perf_counter()
    mesh = (mesh_finger if mesher is None else mesher)(finger, size)
    t_mesh = time.perf_counter() - t0
    base = np.abs(mesh.points[:, 1]) <= 1e-9 * finger.height
    return ContinuumSolver(mesh, E=E, nu=nu, b=b, fixed=np.repeat(base, 2), plane=plane), h_c, t_mesh


def outer_edges(finger, mesh, h_c: float) -> np.ndarray:
    """(e, 3) boundary edges on the contact side's outer face x = −h/2."""
    edges = mesh.boundary_edges()
    return edges[np.all(np.abs(mesh.points[edges, 0] + h_c / 2) <= 1e-9 * finger.height, axis=1)]


def solve_scene(
    params: dict,
    *,
    size: float,
    nu: float = 0.3,
    forces=FORCES,
    substeps: int = 1,
    nodes=None,
    plane: str = "stress",
    back: bool = False,
    mesher=None,
) -> dict:
    """Continuum displacements of one scene.

    Args:
        params: FinRay keyword arguments (SI, radians); E, b, h scalar.
        size: target element size [m]; nu: Poisson's ratio.
        forces: increasing forces [N]; substeps: Newton increments per force interval.
        nodes: the loaded nodes i (default 1..k).
        plane: "stress" (default) or "strain" (see :class:`.fem.ContinuumSolver`).
        back: also read the back junctions B1..Bk (centerline points), after T.
        mesher: (finger, size) -> :class:`.fem.Mesh` of the solid (default
            :func:`.geometry.mesh_finger`; :mod:`.hinge` passes the finger with necks).

    Returns a JSON-ready dict: ``cases[str(i)][j]`` is the list of (u, w) [m] at
    C1..Ck, T (and B1..Bk with ``back``) under ``forces[j]`` at node i, plus mesh and timing
    data.
    """
    finger = finger_for(params)
    solver, h_c, t_mesh = clamped_solver(finger, size, nu=nu, plane=plane, mesher=mesher)
    mesh = solver.mesh
    outer = outer_edges(finger, mesh, h_c)
    k = finger.n_crossbeams
    ys = [float(finger.nodes[finger.node(i), 1]) for i in range(1, k + 2)]
    read_pts = [(0.0, y) for y in ys[:-1]] + [(0.0, finger.height)]
    if back:
        read_pts += [tuple(float(c) for c in finger.nodes[finger.back_junctions[j]]) for j in range(1, k + 1)]
    cases = {}
    iters = 0
    t0 = time.perf_counter()
    for i in range(1, k + 1) if nodes is None else nodes:
        yi = ys[i - 1]
        f_unit = clipped_edge_load(
            mesh, outer, lambda x: np.tile([1.0 / h_c, 0.0], (len(x), 1)), (1, yi - h_c / 2, yi + h_c / 2)
        )
        if not math.isclose(f_unit.sum(), 1.0, rel_tol=1e-9):
            raise RuntimeError(f"load patch at node {i} integrates to {f_unit.sum()} N, not 1 N")
        Us = solver.solve(f_unit, list(forces), substeps=substeps)
        iters += solver.iterations
        cases[str(i)] = [[solver.displacement_at(U, p).tolist() for p in read_pts] for U in Us]
    t_solve = time.perf_counter() - t0
    return {
        "params": {k_: v for k_, v in params.items()},
        "plane": plane,
        "E": solver.E,
        "b": solver.b,
        "h": h_c,
        "width": finger.width,
        "n_crossbeams": k,
        "read_points": [list(p) for p in read_pts],
        "forces": list(forces),
        "cases": cases,
        "mesh": {**mesh.info, "n_dofs": mesh.n_dofs},
        "newton_iterations": iters,
        "time_mesh_s": round(t_mesh, 2),
        "time_solve_s": round(t_solve, 2),
    }


def versions() -> dict:
    """Versions of the tools that made a reference (for the JSON header)."""
    import scipy

    out = {"python": platform.python_version(), "numpy": np.__version__, "scipy": scipy.__version__}
    try:
        import gmsh

        out["gmsh"] = gmsh.__version__
    except ImportError:  # pragma: no cover
        pass
    from .. import __version__ as v

    out["finray_rs"] = v
    return out
