"""The continuum pressed by a rigid cylinder: an independent reference for the contact solve.

The finger's solid (P2 triangles, total-Lagrangian St Venant–Kirchhoff, :mod:`.fem`) touches a
rigid frictionless cylinder of radius R at the nodes of its boundary (node-to-rigid-surface:
the cylinder is smooth, so the gap of a node, g = |x − c| − R, is exact and the constraint
converges with the mesh). The contact conditions g ≥ 0, λ ≥ 0, g·λ = 0 are solved exactly by a
active-set method: Newton on the KKT system

    [ K − Σ λᵢ Hᵢ   −N ] [ΔU]   [ −(f_int − N λ) ]
    [ −Nᵀ            0 ] [Δλ] = [   g_A          ]

(N: the active nodes' normals nᵢ = (xᵢ − c)/|xᵢ − c|, Hᵢ = (I − nᵢnᵢᵀ)/|xᵢ − c| the normal's
rotation), Newton with the active set A fixed, and an active-set loop around it (nodes inside
the circle join, nodes pulling on it leave), with scipy's sparse LU. It shares nothing with the beam model's contact code but the scene.

The scene is SCENES §4 `press-cylinder-R-y` (docs/scenes.md): the cylinder starts touching the
contact side's outer face (x = −h/2) at height y and moves by the travel along +x.
Reported per travel: the push force (the force the cylinder needs, along +x) and the force
vector on the finger, the contact region as the (min, max) reference height of the active
nodes (the material points in contact; on the default finger's straight contact side this is
the arc length from C0), and the displacements of the junctions C1..Ck and the tip.
"""

from __future__ import annotations

import math
import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .fem import ContinuumSolver, NewtonError

__all__ = ["RigidCircleContact", "press_cylinder"]


class RigidCircleContact:
    """Frictionless contact of ``candidates`` (node indices) of a :class:`.fem.ContinuumSolver`
    with a rigid circle of ``radius`` [m]."""

    def __init__(self, solver: ContinuumSolver, candidates, radius: float):
        self.solver = solver
        self.nodes = np.asarray(candidates, dtype=np.int64)
        dofs = np.stack([2 * self.nodes, 2 * self.nodes + 1], axis=1)
        if solver.fixed[dofs].any():
            raise ValueError("contact candidates must be free nodes")
        rmap = -np.ones(solver.mesh.n_dofs, dtype=np.int64)
        rmap[solver.free] = np.arange(len(solver.free))
        self.free_dofs = rmap[dofs]  # (c, 2) positions in the free dof vector
        self.radius = float(radius)
        # a node deeper than this inside the circle [m] is a violation (1e-9 of the model size)
        self.tol_gap = 1e-9 * float(np.ptp(solver.mesh.points, axis=0).max())

    def gaps(self, U: np.ndarray, centre) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(gap (c,), unit normal (c, 2) from the centre to the node, distance (c,))."""
        x = self.solver.mesh.points[self.nodes] + U.reshape(-1, 2)[self.nodes]
        d = x - np.asarray(centre, dtype=float)
        r = np.linalg.norm(d, axis=1)
        return r - self.radius, d / r[:, None], r

    @staticmethod
    def _roundoff(K, U: np.ndarray) -> float:
        """The float64 floor of the residual after a solve: 10 ε ‖K‖ ‖U‖ (‖K‖ by its largest
        diagonal entry). A slender wall's axial stiffness makes it far above ε × the net force:
        the strip of tests/test_continuum_contact.py stalls at 1.8e-9 N against a 0.14 N load."""
        return 10 * np.finfo(float).eps * float(np.abs(K.diagonal()).max()) * float(np.linalg.norm(U))

    def _newton(self, U: np.ndarray, lam: np.ndarray, centre, active: np.ndarray, tol: float,
                max_iter: int) -> tuple[np.ndarray, np.ndarray, int]:
        """Newton with the active set fixed (equality constraints g = 0 on it, λ = 0 off it)."""
        s = self.solver
        U, lam = U.copy(), np.where(active, lam, 0.0)
        A = np.flatnonzero(active)
        nf, na = len(s.free), len(A)
        for it in range(1, max_iter + 1):
            K, fint = s.tangent_free(U)
            g, n, r = self.gaps(U, centre)
            R = fint[s.free].copy()
            np.subtract.at(R, self.free_dofs[A].ravel(), (lam[A, None] * n[A]).ravel())  # f_int − Σ λ n
            # curvature of the constraint: d(λ n)/du = λ (I − n nᵀ)/r on the node's dofs
            Hv = lam[A, None, None] * (np.eye(2)[None] - n[A, :, None] * n[A, None, :]) / r[A, None, None]
            rows = np.repeat(self.free_dofs[A], 2, axis=1).ravel()
            cols = np.tile(self.free_dofs[A], (1, 2)).ravel()
            Kt = K - sp.csc_matrix((Hv.ravel(), (rows, cols)), shape=(nf, nf))
            Nm = sp.csc_matrix((n[A].ravel(), (self.free_dofs[A].ravel(), np.repeat(np.arange(na), 2))),
                               shape=(nf, na))
            M = sp.bmat([[Kt, -Nm], [-Nm.T, None]], format="csc") if na else Kt
            sol = spla.spsolve(M, np.concatenate([-R, g[A]]))
            if not np.all(np.isfinite(sol)):
                raise NewtonError("the contact KKT system is singular")
            U[s.free] += sol[:nf]
            lam[A] += sol[nf:]
            scale = max(float(np.linalg.norm(fint[s.free])), float(np.abs(lam).sum()), 1e-30)
            if (np.linalg.norm(R) <= tol * scale + self._roundoff(K, U) and np.abs(g[A]).max(initial=0.0) <= 1e-3 * self.tol_gap
                    and np.linalg.norm(sol[:nf]) <= 1e-9 * max(float(np.linalg.norm(U)), 1e-30)):
                return U, lam, it
        raise NewtonError(f"contact Newton (active set fixed) did not converge in {max_iter} iterations")

    def solve(self, U: np.ndarray, lam: np.ndarray, centre, *, tol: float = 1e-9, max_iter: int = 30,
              max_rounds: int = 400) -> tuple[np.ndarray, np.ndarray, int]:
        """Equilibrium with the circle at ``centre``, from (U, λ): (U, λ, Newton iterations).

        An active-set method: Newton to convergence with the active set fixed, then every
        node deeper than ``tol_gap`` inside the circle joins and every active node with λ < 0
        leaves; when a set repeats (the thin wall's multipliers oscillate if many nodes are
        forced onto the circle at once), one node at a time: the deepest, or the most negative.
        Converged: residual ≤ ``tol`` × the force scale, every λ ≥ 0 on the active set, no node
        deeper than ``tol_gap``."""
        active = lam > 0
        seen: set[bytes] = set()
        iters = 0
        for _ in range(max_rounds):
            U1, lam1, it = self._newton(U, lam, centre, active, tol, max_iter)
            iters += it
            g = self.gaps(U1, centre)[0]
            scale = max(float(np.abs(lam1).sum()), 1e-30)
            neg = active & (lam1 < -tol * scale)
            deep = ~active & (g < -self.tol_gap)
            if not neg.any() and not deep.any():
                return U1, np.where(active, np.maximum(lam1, 0.0), 0.0), iters
            seen.add(active.tobytes())
            new = active.copy()
            new[neg] = False
            new[deep] = True
            if new.tobytes() in seen:  # one node at a time
                new = active.copy()
                if deep.any():
                    new[np.flatnonzero(deep)[np.argmin(g[deep])]] = True
                else:
                    new[np.flatnonzero(neg)[np.argmin(lam1[neg])]] = False
            # the next round starts again from the step's start (a state conformed to a wrong
            # set of nodes is a poor start for a slender wall),
            # and the step's own λ (a round's λ on a wrong set can be 1e3× the true force)
            active = new
        raise NewtonError(f"the active set did not settle in {max_rounds} rounds")


def press_cylinder(params: dict, *, size: float, radius: float, junction: int, travels, step: float = 1e-3,
                   nu: float = 0.3, plane: str = "stress") -> dict:
    """The continuum of the finger ``params`` (FinRay keyword arguments, rigid connection)
    pressed by a rigid frictionless cylinder of ``radius`` [m] at the height of junction
    C``junction``, to each of ``travels`` [m] (increasing) in steps of at most ``step``.

    Returns a JSON-ready dict: per travel the push force [N], the force on the finger (Fx, Fy),
    the contact region (min, max reference height of the contact nodes) [m], the junction
    displacements (C1..Ck, T) [m], plus mesh, iteration and timing data."""
    from .continuum import clamped_solver, finger_for, outer_edges

    finger = finger_for(params)
    solver, h_c, t_mesh = clamped_solver(finger, size, nu=nu, plane=plane)
    mesh, P = solver.mesh, solver.mesh.points
    cand = np.unique(outer_edges(finger, mesh, h_c))
    cand = cand[~solver.fixed[2 * cand]]
    E, b = solver.E, solver.b
    contact = RigidCircleContact(solver, cand, radius)
    k = finger.n_crossbeams
    y = float(finger.nodes[finger.node(junction), 1])
    ys = [float(finger.nodes[finger.node(i), 1]) for i in range(1, k + 1)]
    read_pts = [(0.0, yy) for yy in ys] + [(0.0, finger.height)]
    start = np.array([-h_c / 2 - radius, y])
    U = np.zeros(mesh.n_dofs)
    lam = np.zeros(len(cand))
    done, iters, out = 0.0, 0, []
    t_prev, dU = 0.0, None
    t0 = time.perf_counter()
    for target in travels:
        n_steps = max(1, math.ceil((target - done) / step - 1e-9))
        t_last = done
        for j in range(1, n_steps + 1):
            t = done + (target - done) * j / n_steps
            # secant predictor from the last step (the active set starts as the last one's)
            guess = U if dU is None else U + dU * ((t - t_last) / (t_last - t_prev))
            U_new, lam, it = contact.solve(guess, lam, start + [t, 0.0])
            iters += it
            dU, t_prev, t_last, U = U_new - U, t_last, t, U_new
        done = float(target)
        g, n, _ = contact.gaps(U, start + [done, 0.0])
        f = (lam[:, None] * n).sum(axis=0)  # force of the cylinder on the finger
        act = lam > 0
        ys_act = P[cand[act], 1]
        out.append({
            "travel": done,
            "push": float(f[0]),
            "force": f.tolist(),
            "region": [float(ys_act.min()), float(ys_act.max())] if act.any() else None,
            "n_contact_nodes": int(act.sum()),
            "min_gap": float(g.min()),
            "junctions": [solver.displacement_at(U, p).tolist() for p in read_pts],
        })
    return {
        "params": dict(params), "radius": radius, "junction": junction, "height": y, "E": E, "b": b, "h": h_c,
        "nu": nu, "plane": plane, "steps_per_m": 1.0 / step, "results": out,
        "mesh": {**mesh.info, "n_dofs": mesh.n_dofs, "n_contact_candidates": len(cand)},
        "newton_iterations": iters, "time_mesh_s": round(t_mesh, 2), "time_solve_s": round(time.perf_counter() - t0, 2),
    }


#: SCENES §4 press-cylinder scenes: (radius [m], junction), travels 5..25 mm
PRESS_SCENES = [(0.010, 2), (0.010, 3), (0.020, 2), (0.020, 3)]
PRESS_TRAVELS = (0.005, 0.010, 0.015, 0.020, 0.025)


def make_reference(path: str, sizes=(0.0005, 0.00025), scenes=PRESS_SCENES, travels=PRESS_TRAVELS) -> dict:
    """Solve every press scene on each mesh size (h/2 and h/4 of the 1 mm members by default)
    and store them as JSON at ``path``: ``scenes["R10-C2"]["0.00025"]`` is a
    :func:`press_cylinder` result. Minutes per scene on the finest mesh."""
    import json

    from .continuum import versions

    solved: dict[str, dict] = {}
    out = {"command": "python -m finray_rs.validation.contact", "element": "P2 triangle, SVK plane stress",
           "contact": "frictionless rigid cylinder, node-to-surface, exact (active set)",
           "versions": versions(), "sizes": list(sizes), "scenes": solved}
    for radius, junction in scenes:
        name = f"R{round(1e3 * radius)}-C{junction}"
        solved[name] = {}
        for size in sizes:
            res = press_cylinder({}, size=size, radius=radius, junction=junction, travels=travels)
            solved[name][repr(size)] = res
            with open(path, "w") as fh:
                json.dump(out, fh, indent=1)
            print(f"{name} size {size:g}: {res['time_solve_s']} s", flush=True)
    return out


if __name__ == "__main__":  # pragma: no cover - the reference run
    import os
    import sys

    make_reference(sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__),
                                                                     "contact_reference.json"))


def beam_press(finger, radius: float, junction: int, travels=PRESS_TRAVELS, step: float = 1e-3, **options) -> list:
    """The beam model's press of the same scene (:func:`finray_rs.contact.solve_contact`):
    per travel (push force [N], contact regions as arc-length intervals [m])."""
    from ..contact import Circle, solve_contact

    y = float(finger.nodes[finger.node(junction), 1])
    h = float(np.sqrt(12.0 * finger.model.description()["I"][0] / finger.model.description()["A"][0]))
    body = Circle(radius, x=-h / 2 - radius, y=y, motion=(1.0, 0.0))
    top = max(travels)
    sol = solve_contact(finger, [body], travel=top, steps=max(1, math.ceil(top / step - 1e-9)), **options)
    out = []
    for t in travels:
        k = int(np.argmin(np.abs(sol.travel - t)))
        if abs(sol.travel[k] - t) > 1e-9 * top:
            raise RuntimeError(f"travel {t} is not a state of the path")
        out.append((-float(sol.wrenches[k, 0, 0]), sol.regions(k)))
    return out


def compare(reference: dict, finger_factory, *, travels=PRESS_TRAVELS) -> list[dict]:
    """Rows of the beam model (``finger_factory()`` → a finger) against the stored continuum
    ``reference`` (:func:`make_reference`): per scene and travel the push force of the finest
    continuum mesh, its mesh error estimate (the change from the coarser mesh), the beam
    model's force and relative error, and the contact region's ends of both."""
    rows = []
    for name, by_size in reference["scenes"].items():
        sizes = sorted(by_size, key=float)
        fine = by_size[sizes[0]]
        coarse = by_size[sizes[1]] if len(sizes) > 1 else None
        beam = beam_press(finger_factory(), fine["radius"], fine["junction"], travels=travels)
        def at(res, t):
            return next(x for x in res["results"] if abs(x["travel"] - t) <= 1e-12)

        for j, t in enumerate(travels):
            c = at(fine, t)
            err = abs(c["push"] - at(coarse, t)["push"]) if coarse else float("nan")
            f, regions = beam[j]
            ends = (min(a for a, _ in regions), max(b for _, b in regions)) if regions else None
            rows.append({"scene": name, "travel": t, "continuum": c["push"], "continuum_error": err,
                         "beam": f, "rel_error": f / c["push"] - 1, "region_continuum": c["region"],
                         "region_beam": ends, "sizes": sizes})
    return rows


def compare_table(rows_by_model: dict) -> str:
    """Markdown: per scene and travel the continuum's push force (± its mesh change) and each
    model's force, relative error and contact-region ends [mm]."""
    names = list(rows_by_model)
    first = rows_by_model[names[0]]
    head = "| scene | travel [mm] | continuum [N] | region [mm] | " + " | ".join(
        f"{n} [N] | {n} error | {n} region [mm]" for n in names) + " |"
    lines = [head, "|" + "---|" * (4 + 3 * len(names))]
    for j, r in enumerate(first):
        reg = r["region_continuum"]
        cells = [r["scene"], f"{1e3 * r['travel']:g}", f"{r['continuum']:.4f} ± {r['continuum_error']:.1e}",
                 "—" if reg is None else f"{1e3 * reg[0]:.2f}–{1e3 * reg[1]:.2f}"]
        for n in names:
            m = rows_by_model[n][j]
            rb = m["region_beam"]
            cells += [f"{m['beam']:.4f}", f"{100 * m['rel_error']:+.2f} %",
                      "—" if rb is None else f"{1e3 * rb[0]:.2f}–{1e3 * rb[1]:.2f}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
