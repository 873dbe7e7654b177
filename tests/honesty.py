"""Independent honesty checks of returned solver states (issue 14), shared by
tests/test_honesty.py and tests/fuzz/fuzz_api.py.

Everything here is recomputed with numpy from the element-level calls (``Model.internal_force``
and ``Model.tangent_dense``), never read back from the solver's own bookkeeping:

* **equilibrium** — R = F_int(u_k) − λ_k F on the free dofs; ‖R‖ / scale_k must be at most
  ``RESIDUAL_SLACK`` × max(tol, reported residual_k), with the documented scales:
  load control max(‖F‖, |λ_k|‖F‖, ‖reactions_k‖) (:meth:`finray_rs.Model.solve`), arc
  length max(|λ_k|, max_{j<=k} |λ_j|) ‖F‖ ∨ ‖reactions_k‖ (:meth:`Model.solve_arclength`);
  and the reported residual itself at most ``REPORTED_CAP`` × tol or the round-off floor
  ``ROUNDOFF_EPS`` × eps × ‖ |K| |u| ‖_free / scale_k (the size of the elastic forces that
  cancel in F_int, a componentwise backward-error bound; ``ROUNDOFF_EPS`` = 64 is the
  multiple of eps the README's round-off rule names): a residual far above both is never
  returned silently;
* **stability count** — the reported negative-eigenvalue count of state k lies between the
  number of eigenvalues of the constrained dense tangent (free dofs) below −δ and below +δ,
  δ = ``EIG_REL`` × max |eigenvalue| (numpy ``eigvalsh``); −1 ("not computed") is reported
  as a failure for the last state, which ``Solution.stable`` reads;
* **connected path** — load control: the count never changes along the path (the README:
  load control does not pass critical points), and each step's weighted max-norm change
  is at most ``max_jump`` × its tangent predictor's, the documented path-jump test, with
  the predictor K(u_{k−1})⁻¹ (λ_k F − F_int(u_{k−1})) recomputed here; arc length: a change
  of the count between two states has a critical point reported between them, and a
  ``stop_reason`` of "max_load_factor" lands on it.

``check_solution`` returns a list of failure strings (empty: honest).
"""

from __future__ import annotations

import numpy as np

import finray_rs as fr

RESIDUAL_SLACK = 10.0  # computed vs reported residual: summation order, not tolerance
REPORTED_CAP = 100.0  # reported residual may exceed tol by this factor (round-off rule) ...
ROUNDOFF_EPS = 64.0  # ... or be below ROUNDOFF_EPS * eps * || |K| |u| || / scale
EIG_REL = 1e-9  # eigenvalues within this relative band of zero may count either way
JUMP_SLACK = 1.0 + 1e-6


def free_mask(model: fr.Model) -> np.ndarray:
    """(3n,) bool: the dofs not fixed by supports (the models here have no released
    rotations, so this is the solver's free set; checked against ``n_free_dofs``)."""
    free = ~model.fixed.ravel()
    assert free.sum() == model.n_free_dofs, "a model with dropped rotations: not supported here"
    return free


def weights(model: fr.Model, free: np.ndarray) -> np.ndarray:
    """Weights of the solver's displacement norm: 1/size for translations, 1 for rotations."""
    size = max(float(model._core.size), np.finfo(float).tiny)
    w = np.where(np.arange(3 * model.n_nodes) % 3 == 2, 1.0, 1.0 / size)
    return w[free]


def relative_residual(model, state, lam, fref, free, scale_lambda) -> tuple[float, float]:
    """(‖R_free‖ / scale, round-off floor) with R = F_int(state) − lam·fref; scale as
    documented (see module); floor = ROUNDOFF_EPS·eps·‖ |K| |u| ‖_free / scale."""
    fint = model.internal_force(state).ravel()
    r = fint - lam * fref
    fnorm = float(np.linalg.norm(fref))
    scale = max(abs(scale_lambda) * fnorm, float(np.linalg.norm(r[~free])))
    scale = scale if scale > 0 else 1.0
    terms = (np.abs(model.tangent_dense(state)) @ np.abs(np.asarray(state, dtype=float).ravel()))[free]
    floor = ROUNDOFF_EPS * np.finfo(float).eps * float(np.linalg.norm(terms)) / scale
    return float(np.linalg.norm(r[free])) / scale, floor


def negative_band(model, state, free) -> tuple[int, int, float]:
    """(#eig < −δ, #eig < +δ, condition number) of the constrained tangent at ``state``."""
    k = model.tangent_dense(state)[np.ix_(free, free)]
    ev = np.linalg.eigvalsh(0.5 * (k + k.T))
    big = max(float(np.max(np.abs(ev))), np.finfo(float).tiny)
    d = EIG_REL * big
    small = float(np.min(np.abs(ev)))
    return int(np.sum(ev < -d)), int(np.sum(ev < d)), (big / small if small > 0 else np.inf)


def check_solution(model, sol, fref_nodal, *, kind: str, tol: float, max_jump: float = 3.0,
                   max_load_factor: float | None = None, partial: bool = False,
                   detect_critical: bool = True) -> list[str]:
    """Failures of ``sol`` (a :class:`finray_rs.Solution`) as strings.

    ``fref_nodal`` (n, 3) the reference (load control: full) nodal loads; ``kind`` "load"
    or "arclength"; ``partial``: the ``.solution`` of an exception (its last state need not
    be the requested end); ``detect_critical``: the option of the trace (False: critical
    points are documented not to be reported, so a count change needs none)."""
    out = []
    free = free_mask(model)
    fref = np.asarray(fref_nodal, dtype=float).ravel()
    w = weights(model, free)
    lams = np.asarray(sol.load_factors, dtype=float)
    states = np.asarray(sol.states, dtype=float)
    k_all = len(lams)
    if states.shape != (k_all, model.n_nodes, 3):
        return [f"states shape {states.shape} for {k_all} load factors"]
    if not (np.all(np.isfinite(states)) and np.all(np.isfinite(lams))):
        return ["non-finite state or load factor returned"]
    negs = np.asarray(sol.negative_eigenvalues)
    lam_max_so_far = 0.0
    counts = []
    for k in range(k_all):
        lam = lams[k]
        try:
            lo, hi, cond = negative_band(model, states[k], free)
        except fr.FinRayError as e:  # a returned state the element calls cannot evaluate
            out.append(f"state {k} (lambda={lam:.6g}): tangent not computable ({type(e).__name__}: {e})")
            counts.append((0, 10**9))
            continue
        lam_max_so_far = max(lam_max_so_far, abs(lam))
        scale_lam = max(1.0, abs(lam)) if kind == "load" else lam_max_so_far
        if k > 0 or np.any(states[k] != 0):
            try:
                rel, floor = relative_residual(model, states[k], lam, fref, free, scale_lam)
            except fr.FinRayError as e:
                out.append(f"state {k}: residual not computable ({type(e).__name__}: {e})")
                continue
            rep = float(sol.residuals[k])
            bound = RESIDUAL_SLACK * max(tol, rep) + 1e-14
            if not rel <= bound:
                out.append(f"state {k} (lambda={lam:.6g}): residual {rel:.3e} > {bound:.3e} "
                           f"(reported {rep:.3e}, tol {tol:.1e})")
            if not rep <= max(REPORTED_CAP * tol, floor):
                out.append(f"state {k} (lambda={lam:.6g}): reported residual {rep:.3e} accepted at tol {tol:.1e} "
                           f"(round-off floor {floor:.1e}, cond {cond:.2e})")
        n_rep = int(negs[k])
        counts.append((lo, hi))
        if n_rep == -1:
            if k == k_all - 1 and not partial:
                out.append(f"state {k}: negative-eigenvalue count not computed at the last state "
                           f"(numpy: {lo}..{hi}); Solution.stable reads it")
        elif not lo <= n_rep <= hi:
            out.append(f"state {k} (lambda={lam:.6g}): reported {n_rep} negative eigenvalues, numpy {lo}..{hi}")
    # connected path
    if kind == "load":
        for k in range(1, k_all):
            if counts[k][0] > counts[0][1]:
                out.append(f"state {k} (lambda={lams[k]:.6g}): {counts[k][0]} negative eigenvalues "
                           f"(the unloaded state has {counts[0][1]}): load control passed a critical point")
            prev, cur = states[k - 1].ravel(), states[k].ravel()
            try:
                kt = model.tangent_dense(states[k - 1])[np.ix_(free, free)]
                r0 = (lams[k] * fref - model.internal_force(states[k - 1]).ravel())[free]
                pred = np.linalg.solve(kt, r0)
            except (np.linalg.LinAlgError, fr.FinRayError):
                continue
            pn = float(np.max(np.abs(pred * w))) if pred.size else 0.0
            change = float(np.max(np.abs((cur - prev)[free] * w))) if pred.size else 0.0
            if pn > 0 and change > JUMP_SLACK * max_jump * pn and change > 1e-12:
                out.append(f"step {k - 1}->{k} (lambda {lams[k - 1]:.6g}->{lams[k]:.6g}): moved "
                           f"{change / pn:.3g} x its tangent predictor (max_jump {max_jump})")
    else:
        cps = sorted(int(c.step) for c in sol.critical_points)
        for k in range(1, k_all):
            before, after = counts[k - 1], counts[k]
            changed = after[0] > before[1] or after[1] < before[0]
            if changed and detect_critical and not any(k - 1 <= s <= k for s in cps):
                out.append(f"step {k - 1}->{k} (lambda {lams[k - 1]:.6g}->{lams[k]:.6g}): negative count "
                           f"{before} -> {after} with no critical point reported")
        if (not partial and max_load_factor is not None and sol.stop_reason == "max_load_factor"
                and not abs(lams[-1] - max_load_factor) <= 1e-9 * max(1.0, abs(max_load_factor))):
            out.append(f"stop_reason max_load_factor but lambda = {lams[-1]:.9g} != {max_load_factor}")
    return out


def check_exception(model, exc, fref_nodal, *, kind, tol, max_jump=3.0, detect_critical=True) -> list[str]:
    """Failures of a raised exception: not a FinRayError, or a ``.solution`` whose states
    fail :func:`check_solution`."""
    if not isinstance(exc, fr.FinRayError):
        return [f"undocumented exception {type(exc).__name__}: {exc}"]
    sol = getattr(exc, "solution", None)
    if sol is None:
        return []
    return [f"in .solution of {type(exc).__name__}: {f}" for f in
            check_solution(model, sol, fref_nodal, kind=kind, tol=tol, max_jump=max_jump, partial=True,
                           detect_critical=detect_critical)]
