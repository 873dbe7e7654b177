"""The continuum's collapse load under a push at Ci: the first force at which its tangent stops
being positive definite (the continuum counterpart of ``max_allowable_force``).

Load control with step halving, in force steps from the unloaded state; at every converged
state the eigenvalue of the (symmetric) free tangent nearest zero is computed by shift-invert
(``scipy.sparse.linalg.eigsh``, σ = 0). Near a limit point that eigenvalue goes as
√(F_c − F), so F is linear in λ_min² there: the last three states give F_c by extrapolation to
λ_min = 0, and the bracket [largest force with a positive-definite equilibrium, first force
without one (Newton fails or λ_min < 0)] bounds it. The step is halved until it is below
``rtol`` times the force. Needs gmsh and scipy (``pip install .[validation]``).
"""

from __future__ import annotations

import math
import time

import numpy as np

__all__ = ["continuum_collapse"]


def _newton(solver, ff, F, U0, *, tol=1e-7, tol_disp=1e-6, max_iter=25):
    import scipy.sparse.linalg as spla

    U = U0.copy()
    for _ in range(max_iter):
        K, fint = solver.tangent_free(U)
        R = F * ff - fint[solver.free]
        du = spla.spsolve(K, R)
        if not np.all(np.isfinite(du)):
            return None
        U[solver.free] += du
        if np.linalg.norm(R) <= tol * np.linalg.norm(F * ff) and np.linalg.norm(du) <= tol_disp * max(
                float(np.linalg.norm(U)), 1e-30):
            return U
    return None


def _lambda_min(solver, U) -> float:
    import scipy.sparse.linalg as spla

    K, _ = solver.tangent_free(U)
    K = 0.5 * (K + K.T)
    return float(spla.eigsh(K.tocsc(), k=1, sigma=0.0, which="LM", return_eigenvectors=False)[0])


def continuum_collapse(params: dict, node: int, *, size: float, nu: float = 0.3, plane: str = "stress",
                       first_step: float = 0.4, rtol: float = 2e-3, max_force: float = 50.0,
                       progress=None) -> dict:
    """Collapse load [N] of the continuum finger ``params`` under a dead push (F, 0) spread over
    a patch of length h at Ci (as :func:`finray_rs.validation.continuum.solve_scene`).

    Returns a JSON-ready dict: ``lower`` (largest force with a converged positive-definite
    equilibrium) and ``upper`` (first force without: Newton failed or λ_min < 0) [N],
    ``extrapolated`` (F at λ_min = 0 from the last three states) [N], ``how`` ("newton" |
    "eigenvalue"), the path ``forces`` [N] and ``lambda_min`` (tangent units), mesh data and
    the time [s]. ``progress``: an optional text stream for one line per accepted state."""
    from .continuum import clamped_solver, finger_for, outer_edges
    from .fem import clipped_edge_load

    t0 = time.perf_counter()
    finger = finger_for(params)
    solver, h_c, _ = clamped_solver(finger, size, nu=nu, plane=plane)
    mesh = solver.mesh
    outer = outer_edges(finger, mesh, h_c)
    yi = float(finger.nodes[finger.node(node), 1])
    f_unit = clipped_edge_load(mesh, outer, lambda x: np.tile([1.0 / h_c, 0.0], (len(x), 1)),
                               (1, yi - h_c / 2, yi + h_c / 2))
    ff = f_unit[solver.free]
    U = np.zeros(mesh.n_dofs)
    F, dF = 0.0, float(first_step)
    forces, lams, states = [0.0], [_lambda_min(solver, U)], [U]
    how = "newton"
    upper = math.inf
    while F < max_force:
        trial = U.copy()
        if len(states) >= 2 and forces[-1] > forces[-2]:  # secant predictor
            trial += (dF / (forces[-1] - forces[-2])) * (states[-1] - states[-2])
        V = _newton(solver, ff, F + dF, trial)
        lam = _lambda_min(solver, V) if V is not None else math.nan
        if V is None or lam <= 0:
            upper = min(upper, F + dF)
            how = "newton" if V is None else "eigenvalue"
            dF /= 2
            if dF < rtol * max(F, 1e-12):
                break
            continue
        F += dF
        U = V
        forces.append(F)
        lams.append(lam)
        states.append(V)
        if progress is not None:
            print(f"  F = {F:.5f} N, lambda_min = {lam:.4e}", file=progress, flush=True)
    extrap = math.nan
    if len(forces) >= 4:
        l2 = np.array(lams[-3:]) ** 2
        fit = np.polyfit(l2, np.array(forces[-3:]), 1)
        extrap = float(fit[1])
    return {"node": node, "size": size, "plane": plane, "lower": F, "upper": upper, "extrapolated": extrap,
            "how": how, "forces": forces, "lambda_min": lams,
            "mesh": {**mesh.info, "n_dofs": mesh.n_dofs}, "seconds": round(time.perf_counter() - t0, 1)}
