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

With Coulomb friction (:class:`RigidCircleFriction`, :func:`press_cylinder_friction`) each node
is open, sticking (held at the body point it touched at the step's start) or slipping (on the
circle, its tangential force μ times its pressure, against its slip over the step), incremental
along the travel; Newton with those states fixed inside a state loop, like the frictionless one.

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

__all__ = ["RigidCircleContact", "RigidCircleFriction", "press_cylinder", "press_cylinder_friction"]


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


_J = np.array([[0.0, -1.0], [1.0, 0.0]])  # turns a vector by +90°: the circle's tangent τ = J n


class RigidCircleFriction(RigidCircleContact):
    """Coulomb friction (coefficient ``friction`` = μ ≥ 0) of ``candidates`` against a rigid
    circle that translates: node-to-surface, incremental (backward Euler along the travel).

    Each candidate is open, sticking or slipping; the force of the circle on a node is f (2,):

    - open: f = 0 (and g ≥ 0);
    - sticking: the node stays at the body point it touched at the step's start,
      x = c + R n₀ (n₀ the node's normal at the last converged state: its projection on the
      circle, so a node joining sticks at the foot of its last position); f free, and
      p = f·n ≥ 0, |t| = |f·τ| ≤ μ p (τ = J n, the normal turned by +90°);
    - slipping: g = 0 and f = p (n + μ d τ), d = ±1 fixed, and the slip over the step
      s = R·asin(n₀ × n) (along τ, relative to the body) opposes the friction: d·s ≤ 0.

    Newton on the (unsymmetric) KKT system with the states fixed, the contact force's
    rotation with the node included (d f/dx = p (I + μ d J)(I − n nᵀ)/r on a slipping node),
    inside a state loop like :meth:`RigidCircleContact.solve`: deep open nodes join sticking,
    p < 0 opens, |t| > μ p slips (d = sign t), a slip along the friction sticks."""

    OPEN, STICK, SLIP = 0, 1, 2

    def __init__(self, solver: ContinuumSolver, candidates, radius: float, friction: float):
        super().__init__(solver, candidates, radius)
        if not (np.isfinite(friction) and friction >= 0):
            raise ValueError(f"friction must be >= 0, got {friction}")
        self.mu = float(friction)

    def tangential(self, n: np.ndarray) -> np.ndarray:
        """(c, 2) tangents τ = J n of the normals ``n`` (c, 2)."""
        return n @ _J.T

    def _newton_states(self, U: np.ndarray, f: np.ndarray, state: np.ndarray, d: np.ndarray, centre,
                anchor: np.ndarray, tol: float, max_iter: int) -> tuple[np.ndarray, np.ndarray, int]:
        """Newton with the states fixed: (U, f (c, 2), iterations)."""
        s, mu = self.solver, self.mu
        U = U.copy()
        st, sl = np.flatnonzero(state == self.STICK), np.flatnonzero(state == self.SLIP)
        n_st, n_sl = len(st), len(sl)
        g, n, _ = self.gaps(U, centre)
        p = np.einsum("ij,ij->i", f[sl], n[sl])  # slip pressures
        F = f[st].copy()  # stick force vectors
        nf = len(s.free)
        eye = np.eye(2)
        for it in range(1, max_iter + 1):
            K, fint = s.tangent_free(U)
            g, n, r = self.gaps(U, centre)
            tau = self.tangential(n)
            fn = np.zeros((len(self.nodes), 2))
            w = n[sl] + mu * d[sl, None] * tau[sl]  # slip force direction
            fn[sl] = p[:, None] * w
            fn[st] = F
            R = fint[s.free].copy()
            np.subtract.at(R, self.free_dofs.ravel(), fn.ravel())  # f_int − Σ f
            # d f/dx on slipping nodes: p (I + μ d J) (I − n nᵀ)/r
            Hn = (eye[None] - n[sl, :, None] * n[sl, None, :]) / r[sl, None, None]
            Hv = p[:, None, None] * np.matmul(eye[None] + mu * d[sl, None, None] * _J[None], Hn)
            fd = self.free_dofs[sl]
            rows = np.repeat(fd, 2, axis=1).ravel()
            cols = np.tile(fd, (1, 2)).ravel()
            Kt = K - sp.csc_matrix((Hv.ravel(), (rows, cols)), shape=(nf, nf))
            # columns: ∂R/∂p = −w (slip), ∂R/∂F = −I (stick); rows: −∂g/∂x = −nᵀ, −∂x/∂x = −I
            W = sp.csc_matrix((w.ravel(), (fd.ravel(), np.repeat(np.arange(n_sl), 2))), shape=(nf, n_sl))
            Nl = sp.csc_matrix((n[sl].ravel(), (fd.ravel(), np.repeat(np.arange(n_sl), 2))), shape=(nf, n_sl))
            E = sp.csc_matrix((np.ones(2 * n_st), (self.free_dofs[st].ravel(), np.arange(2 * n_st))),
                              shape=(nf, 2 * n_st))
            x = s.mesh.points[self.nodes] + U.reshape(-1, 2)[self.nodes]
            e_st = (x[st] - anchor[st]).ravel()
            if n_sl + n_st:
                M = sp.bmat([[Kt, -W, -E], [-Nl.T, None, None], [-E.T, None, None]], format="csc")
            else:
                M = Kt
            sol = spla.spsolve(M, np.concatenate([-R, g[sl], e_st]))
            if not np.all(np.isfinite(sol)):
                raise NewtonError("the friction KKT system is singular")
            U[s.free] += sol[:nf]
            p += sol[nf:nf + n_sl]
            F += sol[nf + n_sl:].reshape(-1, 2)
            scale = max(float(np.linalg.norm(fint[s.free])), float(np.abs(p).sum() + np.abs(F).sum()), 1e-30)
            viol = max(np.abs(g[sl]).max(initial=0.0), np.abs(e_st).max(initial=0.0))
            if (np.linalg.norm(R) <= tol * scale + self._roundoff(K, U) and viol <= 1e-3 * self.tol_gap
                    and np.linalg.norm(sol[:nf]) <= 1e-9 * max(float(np.linalg.norm(U)), 1e-30)):
                _, n, _ = self.gaps(U, centre)
                out = np.zeros((len(self.nodes), 2))
                out[sl] = p[:, None] * (n[sl] + mu * d[sl, None] * self.tangential(n[sl]))
                out[st] = F
                return U, out, it
        raise NewtonError(f"friction Newton (states fixed) did not converge in {max_iter} iterations")

    def solve_step(self, U: np.ndarray, f: np.ndarray, state: np.ndarray, d: np.ndarray, centre, n0: np.ndarray,
                   *, tol: float = 1e-9, max_iter: int = 30, max_rounds: int = 400):
        """One step of the travel: equilibrium with the circle at ``centre``, from the guess U
        and the last converged state's forces ``f`` (c, 2), states and slip signs ``d`` (c,),
        ``n0`` (c, 2) the candidates' normals there (the body points a sticking node keeps).

        Returns (U, f, state, d, Newton iterations). Converged: the residual and constraints
        as in :meth:`RigidCircleContact.solve`; every contact node p ≥ 0; sticking |t| ≤ μ p;
        slipping |t| = μ p with the slip against the friction; no open node deeper than
        ``tol_gap``. With μ = 0 every contact node slips (frictionless)."""
        anchor = np.asarray(centre, dtype=float) + self.radius * n0
        state, d = state.copy(), d.copy()
        if self.mu == 0.0:
            state[state == self.STICK] = self.SLIP
        seen: set[bytes] = set()
        iters = 0
        last = None  # the violations of the last states whose Newton converged
        for _ in range(max_rounds):
            seen.add(state.tobytes() + d.tobytes())
            try:
                U1, f1, it = self._newton_states(U, f, state, d, centre, anchor, tol, max_iter)
            except NewtonError:
                # a set far from equilibrium (many nodes changed at once, or a frictionless
                # node between slipping ones) can diverge: back to the last converged set,
                # one change at a time, each set tried once
                nxt = None if last is None else self._next_single(last, seen)
                if nxt is None:
                    raise
                state, d = nxt
                continue
            iters += it
            g, n, _ = self.gaps(U1, centre)
            tau = self.tangential(n)
            p, t = np.einsum("ij,ij->i", f1, n), np.einsum("ij,ij->i", f1, tau)
            scale = max(float(np.abs(p).sum()), 1e-30)
            on = state != self.OPEN
            slip = self.radius * np.arcsin(np.clip(n0[:, 0] * n[:, 1] - n0[:, 1] * n[:, 0], -1.0, 1.0))
            neg = on & (p < -tol * scale)
            deep = ~on & (g < -self.tol_gap)
            over = (state == self.STICK) & ~neg & (np.abs(t) > self.mu * p + tol * scale)
            back = (state == self.SLIP) & ~neg & (d != 0) & (d * slip > 1e-3 * self.tol_gap)
            fresh = (state == self.SLIP) & ~neg & (d == 0) & (self.mu > 0)
            if not (neg.any() or deep.any() or over.any() or back.any() or fresh.any()):
                return U1, f1, state, d, iters
            last = (state, d, g, p, t, slip, neg, deep, fresh, over, back)
            new, dn = state.copy(), d.copy()
            new[neg] = self.OPEN
            new[deep], dn[deep] = self.SLIP, 0.0
            # a node that joined frictionless slips against its slip since the step's start (or sticks)
            new[fresh], dn[fresh] = np.where(slip[fresh] == 0.0, self.STICK, self.SLIP), -np.sign(slip[fresh])
            new[over], dn[over] = self.SLIP, np.sign(t[over])
            new[back] = self.STICK
            if new.tobytes() + dn.tobytes() in seen:  # one node at a time, the worst first
                nxt = self._next_single(last, seen)
                if nxt is None:
                    break
                new, dn = nxt
            state, d = new, dn
        raise NewtonError(f"the stick/slip states did not settle ({len(seen)} sets tried)")

    def _next_single(self, viol, seen: set):
        """The states of ``viol`` with one violation cured, the first not in ``seen``, the
        worst first: the deepest open node joins (frictionless), the most negative pressure
        opens, the frictionless node of largest pressure takes its friction (slipping against
        its slip, or sticking), the largest excess over μ p slips, the largest slip along the
        friction sticks; then any other state of a violating node. None if every one was tried."""
        state, d, g, p, t, slip, neg, deep, fresh, over, back = viol
        order = [(np.flatnonzero(deep)[np.argsort(g[deep])], "deep"),
                 (np.flatnonzero(neg)[np.argsort(p[neg])], "neg"),
                 (np.flatnonzero(fresh)[np.argsort(-p[fresh])], "fresh"),
                 (np.flatnonzero(over)[np.argsort(-(np.abs(t) - self.mu * p)[over])], "over"),
                 (np.flatnonzero(back)[np.argsort(-(d * slip)[back])], "back")]
        for idx, kind in order:
            for i in idx:
                new, dn = state.copy(), d.copy()
                if kind == "deep":
                    new[i], dn[i] = self.SLIP, 0.0
                elif kind == "neg":
                    new[i] = self.OPEN
                elif kind == "fresh":
                    new[i], dn[i] = (self.STICK, 0.0) if slip[i] == 0.0 else (self.SLIP, -np.sign(slip[i]))
                elif kind == "over":
                    new[i], dn[i] = self.SLIP, np.sign(t[i])
                else:
                    new[i] = self.STICK
                if new.tobytes() + dn.tobytes() not in seen:
                    return new, dn
        # every cure was tried (a node flipping between states): any other state of a
        # violating node (only a set that meets every condition is returned)
        alternatives = [(self.OPEN, 0.0), (self.STICK, 0.0), (self.SLIP, 1.0), (self.SLIP, -1.0)]
        for i in np.flatnonzero(neg | deep | fresh | over | back):
            for st_i, d_i in alternatives:
                new, dn = state.copy(), d.copy()
                new[i], dn[i] = st_i, d_i
                if new.tobytes() + dn.tobytes() not in seen:
                    return new, dn
        return None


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


def press_cylinder_friction(params: dict, *, size: float, radius: float, junction: int, friction: float, travels,
                            step: float = 1e-3, nu: float = 0.3, plane: str = "stress", progress=None) -> dict:
    """:func:`press_cylinder` with Coulomb friction μ = ``friction`` (:class:`RigidCircleFriction`),
    incremental in steps of ``step`` [m] (the path depends on it at first order).

    Per travel also: the number of sticking and slipping nodes, the sticking region (min, max
    reference height), and the largest |t|/(μ p) on the sticking nodes and |(|t|/p − μ)| on
    the slipping ones (the Coulomb conditions at the returned state)."""
    from .continuum import clamped_solver, finger_for, outer_edges

    finger = finger_for(params)
    solver, h_c, t_mesh = clamped_solver(finger, size, nu=nu, plane=plane)
    mesh, P = solver.mesh, solver.mesh.points
    cand = np.unique(outer_edges(finger, mesh, h_c))
    cand = cand[~solver.fixed[2 * cand]]
    contact = RigidCircleFriction(solver, cand, radius, friction)
    k = finger.n_crossbeams
    y = float(finger.nodes[finger.node(junction), 1])
    ys = [float(finger.nodes[finger.node(i), 1]) for i in range(1, k + 1)]
    read_pts = [(0.0, yy) for yy in ys] + [(0.0, finger.height)]
    start = np.array([-h_c / 2 - radius, y])
    c = len(cand)
    U, f = np.zeros(mesh.n_dofs), np.zeros((c, 2))
    state, d = np.zeros(c, dtype=np.int8), np.zeros(c)
    done, iters, cuts, out = 0.0, 0, 0, []
    t_prev, dU = 0.0, None
    t0 = time.perf_counter()
    t_last = 0.0
    for target in travels:
        n_steps = max(1, math.ceil((target - done) / step - 1e-9))
        h0 = (target - done) / n_steps
        h_step = h0
        while t_last < target - 1e-12 * target:
            grid = done + h0 * math.ceil((t_last - done) / h0 + 1e-9)  # the next full step's end
            t = min(t_last + h_step, grid)
            n0 = contact.gaps(U, start + [t_last, 0.0])[1]  # the body points touched at the step's start
            guess = U if dU is None else U + dU * ((t - t_last) / (t_last - t_prev))
            try:
                U_new, f, state, d, it = contact.solve_step(guess, f, state, d, start + [t, 0.0], n0)
            except NewtonError:
                # cut the step (the friction path changes at first order in the step: counted)
                if h_step < step / 16:
                    raise
                h_step, cuts = h_step / 2, cuts + 1
                continue
            iters += it
            dU, t_prev, t_last, U = U_new - U, t_last, t, U_new
            if abs(t - grid) <= 1e-12 * target:
                h_step = h0  # back to the full step on the grid
        done = float(target)
        g, n, _ = contact.gaps(U, start + [done, 0.0])
        p, tt = np.einsum("ij,ij->i", f, n), np.einsum("ij,ij->i", f, contact.tangential(n))
        F = f.sum(axis=0)
        act, stick, slip = state != contact.OPEN, state == contact.STICK, state == contact.SLIP
        ys_act, ys_st = P[cand[act], 1], P[cand[stick], 1]
        out.append({
            "travel": done,
            "push": float(F[0]),
            "force": F.tolist(),
            "region": [float(ys_act.min()), float(ys_act.max())] if act.any() else None,
            "stick_region": [float(ys_st.min()), float(ys_st.max())] if stick.any() else None,
            "n_contact_nodes": int(act.sum()), "n_stick": int(stick.sum()), "n_slip": int(slip.sum()),
            "stick_ratio_max": float((np.abs(tt[stick]) / (friction * p[stick])).max()) if stick.any() and friction else None,
            "slip_ratio_error": float(np.abs(np.abs(tt[slip]) / p[slip] - friction).max()) if slip.any() else None,
            "min_pressure": float(p[act].min()) if act.any() else None,
            "min_gap": float(g.min()),
            "junctions": [solver.displacement_at(U, q).tolist() for q in read_pts],
        })
        if progress is not None:  # the travels done so far, e.g. to store them
            progress(out)
        print(f"  travel {1e3 * done:g} mm: push {F[0]:.5f} N, Fy {F[1]:+.5f} N, stick/slip {stick.sum()}/{slip.sum()}, "
              f"{time.perf_counter() - t0:.0f} s", flush=True)
    return {
        "params": dict(params), "radius": radius, "junction": junction, "height": y, "E": solver.E, "b": solver.b,
        "h": h_c, "nu": nu, "plane": plane, "friction": friction, "steps_per_m": 1.0 / step, "step_cuts": cuts,
        "results": out, "mesh": {**mesh.info, "n_dofs": mesh.n_dofs, "n_contact_candidates": c},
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


#: μ of the frictional press scenes (issue 11) and the scenes solved with it
FRICTION = 0.5
FRICTION_SCENES = [(0.010, 2), (0.010, 3)]


def make_friction_reference(path: str, sizes=(0.0005, 0.00025), scenes=FRICTION_SCENES, travels=PRESS_TRAVELS,
                            friction: float = FRICTION) -> dict:
    """:func:`press_cylinder_friction` of each scene on each mesh size, stored under the key
    ``"friction"`` of the JSON at ``path`` (the frictionless keys are kept as they are):
    ``["friction"]["scenes"]["R10-C2"]["0.00025"]``. Tens of minutes per scene on h/4."""
    import json
    import os

    from .continuum import versions

    out = {}
    if os.path.exists(path):
        with open(path) as fh:
            out = json.load(fh)
    solved: dict[str, dict] = {}
    out["friction"] = {"command": "python -m finray_rs.validation.contact friction", "mu": friction,
                       "contact": "Coulomb friction on a rigid cylinder, node-to-surface, exact (stick/slip/open "
                                  "states, Newton with the states fixed), backward Euler in 1 mm steps",
                       "versions": versions(), "sizes": list(sizes), "scenes": solved}
    for radius, junction in scenes:
        name = f"R{round(1e3 * radius)}-C{junction}"
        solved[name] = {}
        for size in sizes:
            res = press_cylinder_friction({}, size=size, radius=radius, junction=junction, friction=friction,
                                          travels=travels)
            solved[name][repr(size)] = res
            with open(path, "w") as fh:
                json.dump(out, fh, indent=1)
            print(f"{name} size {size:g}: {res['time_solve_s']} s", flush=True)
    return out


def beam_press(finger, radius: float, junction: int, travels=PRESS_TRAVELS, step: float = 1e-3,
               friction: float = 0.0, **options) -> list:
    """The beam model's press of the same scene (:func:`finray_rs.contact.solve_contact`), with
    Coulomb ``friction``: per travel (push force [N], contact regions as arc-length intervals
    [m], the force's y component on the finger [N]), or None past the travel where the beam
    model's path stopped (a :class:`finray_rs.ConvergenceError`; ``stopped`` in :func:`compare`)."""
    from ..contact import Circle, solve_contact

    y = float(finger.nodes[finger.node(junction), 1])
    h = float(np.sqrt(12.0 * finger.model.description()["I"][0] / finger.model.description()["A"][0]))
    body = Circle(radius, x=-h / 2 - radius, y=y, motion=(1.0, 0.0), friction=friction)
    from ..errors import ConvergenceError

    top = max(travels)
    try:
        sol = solve_contact(finger, [body], travel=top, steps=max(1, math.ceil(top / step - 1e-9)), **options)
    except ConvergenceError as e:  # the path stops: the travels it reached
        if e.solution is None:
            raise
        sol = e.solution
    out: list = []
    for t in travels:
        if t > sol.travel[-1] + 1e-9 * top:
            out.append(None)
            continue
        k = int(np.argmin(np.abs(sol.travel - t)))
        if abs(sol.travel[k] - t) > 1e-9 * top:
            raise RuntimeError(f"travel {t} is not a state of the path")
        out.append((-float(sol.wrenches[k, 0, 0]), sol.regions(k), -float(sol.wrenches[k, 0, 1])))
    return out


def compare(reference: dict, finger_factory, *, travels=PRESS_TRAVELS, friction: bool = False) -> list[dict]:
    """Rows of the beam model (``finger_factory()`` → a finger) against the stored continuum
    ``reference`` (:func:`make_reference`; with ``friction``, its frictional scenes,
    :func:`make_friction_reference`, at their μ): per scene and travel the push force of the
    finest continuum mesh that reached the travel, its mesh error estimate (the change from
    the next coarser mesh; NaN if none), the beam model's force and relative error, the
    contact region's ends of both, and the force's y components (Fy). Travels no mesh
    reached are left out."""
    block = reference["friction"] if friction else reference
    mu = float(block["mu"]) if friction else 0.0
    rows = []

    def at(res, t):
        return next((x for x in res["results"] if abs(x["travel"] - t) <= 1e-12), None)

    for name, by_size in block["scenes"].items():
        sizes = sorted(by_size, key=float)
        any_res = by_size[sizes[0]]
        beam = beam_press(finger_factory(), any_res["radius"], any_res["junction"], travels=travels, friction=mu)
        for j, t in enumerate(travels):
            have = [sz for sz in sizes if at(by_size[sz], t) is not None]
            if not have:  # no mesh reached this travel
                continue
            c = at(by_size[have[0]], t)
            err = abs(c["push"] - at(by_size[have[1]], t)["push"]) if len(have) > 1 else float("nan")
            if beam[j] is None:  # the beam model's path stopped before this travel
                rows.append({"scene": name, "travel": t, "continuum": c["push"], "continuum_error": err,
                             "beam": None, "rel_error": None, "stopped": True})
                continue
            f, regions, fy = beam[j]
            ends = (min(a for a, _ in regions), max(b for _, b in regions)) if regions else None
            rows.append({"scene": name, "travel": t, "continuum": c["push"], "continuum_error": err,
                         "beam": f, "rel_error": f / c["push"] - 1, "region_continuum": c["region"],
                         "region_beam": ends, "sizes": have, "fy_continuum": c["force"][1], "fy_beam": fy,
                         "stick_continuum": c.get("n_stick"), "n_contact_continuum": c["n_contact_nodes"]})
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


if __name__ == "__main__":  # pragma: no cover - the reference runs
    import os
    import sys

    _args = sys.argv[1:]
    _run = make_reference
    if _args and _args[0] == "friction":
        _run, _args = make_friction_reference, _args[1:]
    _run(_args[0] if _args else os.path.join(os.path.dirname(__file__), "contact_reference.json"))


def friction_table(rows: list[dict], model: str = "paper 8") -> str:
    """Markdown of :func:`compare` rows with ``friction``: per scene and travel the continuum's
    push force (± its mesh change; "h/2 only" where the finer mesh did not reach the travel),
    its Fy, its sticking / slipping node counts and contact region, and the beam model's push,
    relative error, Fy and region [mm]."""
    lines = [f"| scene | travel [mm] | continuum push [N] | continuum Fy [N] | stick/slip nodes | region [mm] "
             f"| {model} push [N] | error | {model} Fy [N] | {model} region [mm] |",
             "|" + "---|" * 10]
    for r in rows:
        if r.get("stopped"):
            continue
        reg, rb = r["region_continuum"], r["region_beam"]
        err = "h/2 only" if not np.isfinite(r["continuum_error"]) else f"± {r['continuum_error']:.1e}"
        lines.append("| " + " | ".join([
            r["scene"], f"{1e3 * r['travel']:g}", f"{r['continuum']:.4f} {err}", f"{r['fy_continuum']:+.4f}",
            f"{r['stick_continuum']}/{r['n_contact_continuum'] - r['stick_continuum']}",
            "—" if reg is None else f"{1e3 * reg[0]:.2f}–{1e3 * reg[1]:.2f}",
            f"{r['beam']:.4f}", f"{100 * r['rel_error']:+.2f} %", f"{r['fy_beam']:+.4f}",
            "—" if rb is None else f"{1e3 * rb[0]:.2f}–{1e3 * rb[1]:.2f}"]) + " |")
    return "\n".join(lines)
