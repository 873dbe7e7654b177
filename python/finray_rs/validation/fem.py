"""A compact 2-D large-deformation continuum solver: P2 triangles, total Lagrangian,
St Venant–Kirchhoff plane stress, incremental Newton on scipy.sparse.

Pure numpy/scipy (no gmsh): the mesh comes in as arrays, from :mod:`.geometry` (gmsh) or
from :func:`strip_mesh` (a structured mesh of a rectangle, used by the CI smoke tests).

Conventions (SI units): ``points`` (n, 2) reference coordinates [m]; ``triangles`` (m, 6)
int, 6-node triangles in gmsh order (vertices 0, 1, 2, then the mid-side nodes of edges
0-1, 1-2, 2-0); the displacement vector ``U`` (2n,) is node-major (u_x, u_y per node) [m].
The out-of-plane width ``b`` [m] multiplies every integral, so forces are total forces [N].

Material: St Venant–Kirchhoff, S = C : E with the plane-stress matrix
C = E/(1-ν²) [[1, ν, 0], [ν, 1, 0], [0, 0, (1-ν)/2]] in Voigt form (E11, E22, 2E12);
strains in the Fin-Ray finger stay below 1 %, where SVK and any hyperelastic law agree.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

__all__ = [
    "Mesh",
    "strip_mesh",
    "ContinuumSolver",
    "NewtonError",
    "plane_stress_matrix",
    "plane_strain_matrix",
    "clipped_edge_load",
    "p2_shape",
    "p2_shape_grad",
]


class NewtonError(RuntimeError):
    """Newton iteration of the continuum solver did not converge (after step cuts)."""


def plane_stress_matrix(E: float, nu: float) -> np.ndarray:
    """(3, 3) plane-stress elasticity matrix [Pa] in Voigt order (11, 22, 12 engineering)."""
    c = E / (1.0 - nu * nu)
    return c * np.array([[1.0, nu, 0.0], [nu, 1.0, 0.0], [0.0, 0.0, 0.5 * (1.0 - nu)]])


def plane_strain_matrix(E: float, nu: float) -> np.ndarray:
    """(3, 3) plane-strain elasticity matrix [Pa] in Voigt order (11, 22, 12 engineering)."""
    c = E / ((1.0 + nu) * (1.0 - 2.0 * nu))
    return c * np.array([[1.0 - nu, nu, 0.0], [nu, 1.0 - nu, 0.0], [0.0, 0.0, 0.5 - nu]])


# 6-point, degree-4 rule on the reference triangle (Dunavant); weights sum to 1/2.
_A1, _B1, _W1 = 0.445948490915965, 0.108103018168070, 0.223381589678011
_A2, _B2, _W2 = 0.091576213509771, 0.816847572980459, 0.109951743655322
_QP = np.array([[_A1, _A1], [_A1, _B1], [_B1, _A1], [_A2, _A2], [_A2, _B2], [_B2, _A2]])
_QW = 0.5 * np.array([_W1, _W1, _W1, _W2, _W2, _W2])

# 3-point Gauss–Legendre on [0, 1].
_G1 = 0.5 + 0.5 * np.array([-np.sqrt(0.6), 0.0, np.sqrt(0.6)])
_GW1 = 0.5 * np.array([5.0, 8.0, 5.0]) / 9.0


def p2_shape(xi: np.ndarray, eta: np.ndarray) -> np.ndarray:
    """P2 shape functions (…, 6) at reference coordinates (ξ, η) (gmsh node order)."""
    l1, l2, l3 = 1.0 - xi - eta, xi, eta
    return np.stack(
        [l1 * (2 * l1 - 1), l2 * (2 * l2 - 1), l3 * (2 * l3 - 1), 4 * l1 * l2, 4 * l2 * l3, 4 * l3 * l1],
        axis=-1,
    )


def p2_shape_grad(xi: np.ndarray, eta: np.ndarray) -> np.ndarray:
    """Reference gradients (…, 6, 2) of the P2 shape functions, d/dξ and d/dη."""
    l1 = 1.0 - xi - eta
    z = np.zeros_like(xi)
    dxi = [-(4 * l1 - 1), 4 * xi - 1, z, 4 * (l1 - xi), 4 * eta, -4 * eta]
    deta = [-(4 * l1 - 1), z, 4 * eta - 1, -4 * xi, 4 * xi, 4 * (l1 - eta)]
    return np.stack([np.stack(dxi, axis=-1), np.stack(deta, axis=-1)], axis=-1)


@dataclass
class Mesh:
    """A P2 triangle mesh: ``points`` (n, 2) [m], ``triangles`` (m, 6) int (gmsh order)."""

    points: np.ndarray
    triangles: np.ndarray
    info: dict = field(default_factory=dict)

    def __post_init__(self):
        self.points = np.ascontiguousarray(self.points, dtype=float)[:, :2]
        self.triangles = np.ascontiguousarray(self.triangles, dtype=np.int64)
        if self.triangles.ndim != 2 or self.triangles.shape[1] != 6:
            raise ValueError(f"triangles must be (m, 6), got {self.triangles.shape}")
        # orient every triangle counter-clockwise (positive Jacobian)
        p = self.points[self.triangles[:, :3]]
        det = (p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1]) - (p[:, 2, 0] - p[:, 0, 0]) * (
            p[:, 1, 1] - p[:, 0, 1]
        )
        flip = det < 0
        if np.any(flip):
            t = self.triangles[flip]
            self.triangles[flip] = t[:, [0, 2, 1, 5, 4, 3]]

    @property
    def n_dofs(self) -> int:
        return 2 * len(self.points)

    def boundary_edges(self) -> np.ndarray:
        """(e, 3) boundary edges (end, end, middle node) — edges used by one triangle only."""
        t = self.triangles
        e = np.concatenate([t[:, [0, 1, 3]], t[:, [1, 2, 4]], t[:, [2, 0, 5]]])
        key = np.sort(e[:, :2], axis=1)
        _, inv, cnt = np.unique(key, axis=0, return_inverse=True, return_counts=True)
        return e[cnt[inv.ravel()] == 1]


def strip_mesh(length: float, h: float, nx: int, ny: int) -> Mesh:
    """Structured P2 mesh of the rectangle [0, length] × [-h/2, h/2] (2·nx·ny triangles)."""
    if nx < 1 or ny < 1:
        raise ValueError("nx and ny must be >= 1")
    xs = np.linspace(0.0, length, 2 * nx + 1)
    ys = np.linspace(-h / 2, h / 2, 2 * ny + 1)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    pts = np.column_stack([X.ravel(), Y.ravel()])

    def idx(i, j):
        return i * (2 * ny + 1) + j

    tris = []
    for i in range(nx):
        for j in range(ny):
            i0, j0 = 2 * i, 2 * j
            a, b_, c, d = idx(i0, j0), idx(i0 + 2, j0), idx(i0 + 2, j0 + 2), idx(i0, j0 + 2)
            # triangle a-b-c and a-c-d
            tris.append([a, b_, c, idx(i0 + 1, j0), idx(i0 + 2, j0 + 1), idx(i0 + 1, j0 + 1)])
            tris.append([a, c, d, idx(i0 + 1, j0 + 1), idx(i0 + 1, j0 + 2), idx(i0, j0 + 1)])
    return Mesh(pts, np.array(tris), info={"kind": "structured strip", "nx": nx, "ny": ny})


class ContinuumSolver:
    """Total-Lagrangian SVK plane-stress P2 solver on a fixed mesh.

    Args:
        mesh: the :class:`Mesh`.
        E: Young's modulus [Pa]; nu: Poisson's ratio; b: out-of-plane width [m].
        fixed: (2n,) bool mask of dofs held at zero displacement.
        plane: "stress" (default; the thin-strip assumption) or "strain" (b ≫ h, no
            out-of-plane strain; SVK with the plane-strain matrix).
    """

    def __init__(self, mesh: Mesh, *, E: float, nu: float, b: float, fixed: np.ndarray, plane: str = "stress"):
        self.mesh = mesh
        self.E, self.nu, self.b = float(E), float(nu), float(b)
        if plane not in ("stress", "strain"):
            raise ValueError(f'plane must be "stress" or "strain", got {plane!r}')
        self.plane = plane
        self.C = plane_stress_matrix(E, nu) if plane == "stress" else plane_strain_matrix(E, nu)
        t = mesh.triangles
        X = mesh.points[t]  # (m, 6, 2)
        dN = p2_shape_grad(_QP[:, 0], _QP[:, 1])  # (q, 6, 2)
        J = np.einsum("eaj,qak->eqjk", X, dN)  # dX_j/dξ_k, (m, q, 2, 2)
        detJ = J[..., 0, 0] * J[..., 1, 1] - J[..., 0, 1] * J[..., 1, 0]
        if np.any(detJ <= 0):
            raise ValueError("mesh has inverted or degenerate elements")
        Jinv = np.linalg.inv(J)  # dξ_k/dX_j
        self.G = np.einsum("qak,eqkj->eqaj", dN, Jinv)  # dN_a/dX_j, (m, q, 6, 2)
        self.wdet = detJ * _QW[None, :] * self.b  # (m, q)
        self.area = float(np.sum(detJ * _QW[None, :]))
        dofs = np.stack([2 * t, 2 * t + 1], axis=-1).reshape(len(t), 12)  # (m, 12)
        self.dofs = dofs
        fixed = np.asarray(fixed, dtype=bool)
        if fixed.shape != (mesh.n_dofs,):
            raise ValueError(f"fixed must have shape ({mesh.n_dofs},)")
        self.fixed = fixed
        self.free = np.flatnonzero(~fixed)
        rmap = -np.ones(mesh.n_dofs, dtype=np.int64)
        rmap[self.free] = np.arange(len(self.free))
        r = rmap[dofs][:, :, None].repeat(12, axis=2)
        c = rmap[dofs][:, None, :].repeat(12, axis=1)
        keep = (r >= 0) & (c >= 0)
        self._keep = keep.ravel()
        nf = len(self.free)
        key = (r.ravel()[self._keep] * nf + c.ravel()[self._keep]).astype(np.int64)
        ukey, self._inv = np.unique(key, return_inverse=True)
        self._rows = ukey // nf
        self._cols = ukey % nf
        self._nnz = len(ukey)
        self._nf = nf

    # ------------------------------------------------------------------ physics
    def _kinematics(self, U: np.ndarray):
        ue = U[self.dofs].reshape(-1, 6, 2)  # (m, 6, 2)
        H = np.einsum("eai,eqaj->eqij", ue, self.G)  # displacement gradient, (m, q, 2, 2)
        F = np.eye(2) + H
        # Green–Lagrange strain without the cancellation of F^T F - I
        Eg = 0.5 * (H + np.swapaxes(H, -1, -2) + np.einsum("eqki,eqkj->eqij", H, H))
        ev = np.stack([Eg[..., 0, 0], Eg[..., 1, 1], 2 * Eg[..., 0, 1]], axis=-1)
        sv = ev @ self.C  # C symmetric
        S = np.stack([np.stack([sv[..., 0], sv[..., 2]], -1), np.stack([sv[..., 2], sv[..., 1]], -1)], -2)
        return F, S

    def internal_force(self, U: np.ndarray) -> np.ndarray:
        """(2n,) internal nodal forces [N] at displacement ``U`` (2n,)."""
        F, S = self._kinematics(U)
        P = F @ S  # first Piola–Kirchhoff, (m, q, 2, 2)
        fe = np.einsum("eq,eqij,eqaj->eai", self.wdet, P, self.G).reshape(-1, 12)
        f = np.zeros(self.mesh.n_dofs)
        np.add.at(f, self.dofs.ravel(), fe.ravel())
        return f

    def tangent_free(self, U: np.ndarray) -> tuple[sp.csc_matrix, np.ndarray]:
        """Tangent on the free dofs (sparse, csc) and the full internal force (2n,)."""
        F, S = self._kinematics(U)
        G = self.G
        m, q = self.wdet.shape
        # B (m, q, 3, 6, 2): dE_voigt / du_{a i}
        B = np.empty((m, q, 3, 6, 2))
        B[:, :, 0] = np.einsum("eqi,eqa->eqai", F[..., :, 0], G[..., 0])
        B[:, :, 1] = np.einsum("eqi,eqa->eqai", F[..., :, 1], G[..., 1])
        B[:, :, 2] = np.einsum("eqi,eqa->eqai", F[..., :, 0], G[..., 1]) + np.einsum(
            "eqi,eqa->eqai", F[..., :, 1], G[..., 0]
        )
        B = B.reshape(m, q, 3, 12)
        CB = (self.C @ B).reshape(m, 3 * q, 12)  # batched matmuls, not multi-operand einsum
        Bw = (B * self.wdet[:, :, None, None]).reshape(m, 3 * q, 12)
        Ke = np.matmul(np.swapaxes(Bw, 1, 2), CB)  # material part, (m, 12, 12)
        GS = (G @ S) * self.wdet[:, :, None, None]  # (m, q, 6, 2)
        A1 = np.swapaxes(GS, 1, 2).reshape(m, 6, 2 * q)
        A2 = np.swapaxes(G, 1, 2).reshape(m, 6, 2 * q)
        gsg = np.matmul(A1, np.swapaxes(A2, 1, 2))  # geometric part ∇N·S·∇N, (m, 6, 6)
        Kg = np.zeros((m, 6, 2, 6, 2))
        Kg[:, :, 0, :, 0] = gsg
        Kg[:, :, 1, :, 1] = gsg
        Ke += Kg.reshape(m, 12, 12)
        vals = np.bincount(self._inv, weights=Ke.ravel()[self._keep], minlength=self._nnz)
        K = sp.csc_matrix(sp.coo_matrix((vals, (self._rows, self._cols)), shape=(self._nf, self._nf)))
        P = F @ S
        fe = np.einsum("eq,eqij,eqaj->eai", self.wdet, P, G).reshape(-1, 12)
        f = np.zeros(self.mesh.n_dofs)
        np.add.at(f, self.dofs.ravel(), fe.ravel())
        return K, f

    # ------------------------------------------------------------------ solve
    def solve(
        self,
        f_unit: np.ndarray,
        levels,
        *,
        substeps: int = 2,
        tol: float = 1e-7,
        tol_disp: float = 1e-6,
        max_iter: int = 25,
        U0: np.ndarray | None = None,
    ) -> list[np.ndarray]:
        """Incremental Newton: equilibrium at load λ·f_unit for each λ in ``levels`` (increasing).

        Each interval is split into ``substeps`` increments; a failed increment is halved
        (down to 1/64 of the interval). Convergence: ‖R_free‖ ≤ tol·‖λ f_free‖ and
        ‖ΔU‖ ≤ tol_disp·‖U‖ (Newton converges quadratically, so the last update is far smaller
        than ``tol_disp``; the residual floor of round-off is about 1e-9·‖f‖ on thin strips). Returns the displacement (2n,) at each level.
        """
        U = np.zeros(self.mesh.n_dofs) if U0 is None else U0.copy()
        lam = 0.0
        out = []
        ff = f_unit[self.free]
        self.iterations = 0
        dU_prev, step_prev = None, None
        for target in levels:
            dlam = (target - lam) / substeps
            while lam < target - 1e-14 * abs(target):
                step = min(dlam, target - lam)
                trial = U.copy()
                if dU_prev is not None:  # secant predictor from the last increment
                    trial += (step / step_prev) * dU_prev
                ok = False
                for _ in range(max_iter):
                    K, fint = self.tangent_free(trial)
                    R = (lam + step) * ff - fint[self.free]
                    rn = np.linalg.norm(R)
                    du = spla.spsolve(K, R)
                    self.iterations += 1
                    if not np.all(np.isfinite(du)):
                        break
                    trial[self.free] += du
                    if rn <= tol * np.linalg.norm((lam + step) * ff) and np.linalg.norm(du) <= tol_disp * max(
                        float(np.linalg.norm(trial)), 1e-30
                    ):
                        ok = True
                        break
                if ok:
                    dU_prev, step_prev = trial - U, step
                    U = trial
                    lam += step
                else:
                    dlam = step / 2
                    dU_prev = None
                    if dlam < (target / substeps) / 64:
                        raise NewtonError(f"Newton failed at load factor {lam + step:.6g}")
            out.append(U.copy())
        return out

    # ------------------------------------------------------------------ evaluation
    def locate(self, point) -> tuple[int, np.ndarray]:
        """Element index and (6,) P2 shape values at the reference point ``point`` (2,)."""
        p = np.asarray(point, dtype=float)
        t = self.mesh.triangles
        x = self.mesh.points[t[:, :3]]
        v0, v1, v2 = x[:, 0], x[:, 1], x[:, 2]
        d = (v1[:, 0] - v0[:, 0]) * (v2[:, 1] - v0[:, 1]) - (v2[:, 0] - v0[:, 0]) * (v1[:, 1] - v0[:, 1])
        xi = ((p[0] - v0[:, 0]) * (v2[:, 1] - v0[:, 1]) - (v2[:, 0] - v0[:, 0]) * (p[1] - v0[:, 1])) / d
        eta = ((v1[:, 0] - v0[:, 0]) * (p[1] - v0[:, 1]) - (p[0] - v0[:, 0]) * (v1[:, 1] - v0[:, 1])) / d
        inside = np.minimum(np.minimum(xi, eta), 1 - xi - eta)
        e = int(np.argmax(inside))
        if inside[e] < -1e-9:
            raise ValueError(f"point {p} is outside the mesh")
        return e, p2_shape(np.array(xi[e]), np.array(eta[e]))

    def displacement_at(self, U: np.ndarray, point) -> np.ndarray:
        """(2,) displacement [m] of the material point at reference ``point`` (interpolated)."""
        e, N = self.locate(point)
        ue = U.reshape(-1, 2)[self.mesh.triangles[e]]
        return N @ ue


def clipped_edge_load(mesh: Mesh, edges: np.ndarray, traction, interval=None) -> np.ndarray:
    """(2n,) consistent nodal forces of a dead line load [N/m] on boundary ``edges`` (e, 3).

    ``traction(points (k, 2)) -> (k, 2)`` gives the load per unit length of edge [N/m] (total
    over the width b). ``interval`` = (axis, lo, hi) restricts the load to the part of each
    (straight) edge whose coordinate ``axis`` lies in [lo, hi]; the sub-interval is
    integrated exactly (3-point Gauss on the clipped parameter range), so the patch ends
    need not be mesh nodes.
    """
    f = np.zeros(mesh.n_dofs)
    P = mesh.points
    for a, c, m in edges:
        pa, pc = P[a], P[c]
        s0, s1 = 0.0, 1.0
        if interval is not None:
            ax, lo, hi = interval
            da = pc[ax] - pa[ax]
            if abs(da) < 1e-15:
                if not (lo <= pa[ax] <= hi):
                    continue
            else:
                t_lo, t_hi = (lo - pa[ax]) / da, (hi - pa[ax]) / da
                if t_lo > t_hi:
                    t_lo, t_hi = t_hi, t_lo
                s0, s1 = max(0.0, t_lo), min(1.0, t_hi)
                if s1 <= s0:
                    continue
        s = s0 + (s1 - s0) * _G1
        w = (s1 - s0) * _GW1 * np.linalg.norm(pc - pa)
        N = np.column_stack([(1 - s) * (1 - 2 * s), s * (2 * s - 1), 4 * s * (1 - s)])  # a, c, m
        x = pa[None, :] * (1 - s)[:, None] + pc[None, :] * s[:, None]
        t = np.asarray(traction(x), dtype=float).reshape(-1, 2)
        for k, node in enumerate((a, c, m)):
            f[2 * node : 2 * node + 2] += np.sum((w * N[:, k])[:, None] * t, axis=0)
    return f
