"""Deformation -> force: prescribed displacements, and force sensing from observed markers.

* :func:`solve_prescribed` drives chosen dofs (e.g. a contact node's u and w) to given values
  through large deformation and returns the forces needed to hold them (the contact force).
* :class:`ForceEstimator` estimates unknown point loads from the observed displacements
  (u, w) of some nodes (markers tracked by a camera, say): force vectors at known nodes, or one
  contact force whose node is unknown too. Nonlinear least squares (Gauss-Newton, damped
  Levenberg-Marquardt style) in Rust; every forward evaluation is a warm-started equilibrium
  solve and the sensitivities are exact (one solve with the factorized tangent per unknown).
  A sequence of frames is estimated in one call, each frame warm-started from the previous.

Units: SI (m, N, N m). Observations are displacements from the undeformed configuration.
"""

from __future__ import annotations

import threading
import warnings
from dataclasses import dataclass
from typing import Mapping, Optional, Sequence, Union

import numpy as np

from . import _core
from ._validate import boolean, index_array, integer, number, path_budget, real_array
from ._stats import chi2_sf
from .errors import ConvergenceError, ModelError, OptionsError, PoorFitError, PoorFitWarning
from .model import Model, load_control_options
from .solution import Solution

__all__ = [
    "ForceEstimator",
    "ForceEstimate",
    "ForceEstimateSequence",
    "PrescribedSolution",
    "solve_prescribed",
    "contact_side_nodes",
    "back_side_nodes",
]

_DOF = {"u": 0, "w": 1, "theta": 2}


def _model_of(obj) -> Model:
    """A Model from a Model or anything with a ``.model`` (a FinRay)."""
    if isinstance(obj, Model):
        return obj
    m = getattr(obj, "model", None)
    if isinstance(m, Model):
        return m
    raise ModelError(f"expected a finray_rs.Model or FinRay, got {type(obj).__name__}")


def _node_list(name: str, nodes, n: int) -> list:
    arr = np.atleast_1d(index_array(name, nodes, n))
    if arr.ndim != 1 or arr.size == 0:
        raise ModelError(f"{name} must be a non-empty 1-D sequence of node indices, got shape {arr.shape}")
    return [int(v) for v in arr]


def _side_nodes(finger, on_side) -> np.ndarray:
    nodes = np.asarray(finger.nodes)
    idx = np.flatnonzero(on_side(nodes))
    return idx[np.argsort(nodes[idx, 1], kind="stable")]


def contact_side_nodes(finger) -> np.ndarray:
    """(k,) int: the nodes on a FinRay's contact side, from C0 (base, clamped) up to the tip."""
    tol = 1e-9 * finger.height
    return _side_nodes(finger, lambda p: np.abs(p[:, 0]) <= tol)


def back_side_nodes(finger) -> np.ndarray:
    """(k,) int: the nodes on a FinRay's back side, from B0 (base, clamped) up to the tip."""
    W, H = finger.width, finger.height
    return _side_nodes(finger, lambda p: np.abs(p[:, 0] / W + p[:, 1] / H - 1.0) <= 1e-9)


def _start_solution(model: Model, state: np.ndarray) -> Solution:
    """A one-state :class:`Solution` holding ``state`` (n, 3): the start of a failed fit."""
    n = model.n_nodes
    return Solution(
        load_factors=np.zeros(1), states=np.array(state, dtype=float).reshape(1, n, 3),
        iterations=np.zeros(1, dtype=np.int64), residuals=np.zeros(1),
        negative_eigenvalues=np.full(1, -1, dtype=np.int64), reactions=np.zeros((n, 3)),
        nodes=model.nodes, n_iterations=0, n_factorizations=0, n_cuts=0, converged=False,
    )


# ---------------------------------------------------------------------------------------
# prescribed displacements
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class PrescribedSolution(Solution):
    """A :class:`Solution` of a prescribed-displacement solve, plus the holding forces.

    Extra attributes:
        prescribed: (p, 2) int rows (node, dof) with dof 0 = u, 1 = w, 2 = theta, in order.
        values: (p,) the prescribed values [m or rad] (reached at load factor 1).
        forces: (k, p) per converged state, the force [N] (moment [N m] for theta) the
            constraint exerts on the structure at each prescribed dof: the contact force
            needed to hold the displacement. ``reactions`` holds them too, with the supports'.
    """

    prescribed: np.ndarray = None  # type: ignore[assignment]
    values: np.ndarray = None  # type: ignore[assignment]
    forces: np.ndarray = None  # type: ignore[assignment]

    def force(self, node: int) -> np.ndarray:
        """(3,) (fx [N], fy [N], m [N m]) the constraints exert at ``node`` in the last state
        (zero for its dofs that are not prescribed)."""
        out = np.zeros(3)
        for (nd, d), f in zip(self.prescribed, self.forces[-1]):
            if nd == node:
                out[d] = f
        return out


def _prescribed_dofs(prescribed, n: int):
    if not isinstance(prescribed, Mapping) or not prescribed:
        raise ModelError("prescribed must be a non-empty dict {node: (u, w) or (u, w, theta)}")
    rows, values = [], []
    for node, spec in prescribed.items():
        if isinstance(node, bool) or not isinstance(node, (int, np.integer)) or not 0 <= node < n:
            raise ModelError(f"prescribed node must be an int in 0..{n - 1}, got {node!r}")
        if isinstance(spec, Mapping):
            unknown = set(spec) - set(_DOF)
            if unknown:
                raise ModelError(f"prescribed node {node}: unknown dof(s) {sorted(unknown)}; use u, w, theta")
            items = [(_DOF[k], v) for k, v in spec.items()]
        else:
            try:
                vals = list(spec)
            except TypeError:
                raise ModelError(f"prescribed node {node}: give (u, w) or (u, w, theta), got {spec!r}") from None
            if len(vals) not in (2, 3):
                raise ModelError(f"prescribed node {node}: give (u, w) or (u, w, theta), got {spec!r}")
            items = list(enumerate(vals))
        for d, v in items:
            if v is None:
                continue
            fv = number(f"prescribed node {node} {('u', 'w', 'theta')[d]}", v, error=ModelError)
            rows.append((int(node), d))
            values.append(fv)
    if not rows:
        raise ModelError("no dof is prescribed (every value is None)")
    return np.array(rows, dtype=np.int64), np.array(values)


def solve_prescribed(
    model,
    prescribed,
    loads=None,
    *,
    increments: Optional[int] = 10,
    adaptive: bool = True,
    tol: float = 1e-8,
    tol_disp: float = 1e-8,
    max_iter: int = 30,
    min_step: float = 1e-6,
    max_jump: float = 3.0,
) -> PrescribedSolution:
    """Drive dofs to prescribed displacements; return the equilibrium and the holding forces.

    The prescribed dofs are treated as supports with non-zero values: the structure is solved
    with them eliminated, from the undeformed state, the prescribed values (and ``loads``)
    scaled by a factor going 0 -> 1 in steps (tangent predictor, Newton, steps cut on failure
    and regrown, as in :meth:`Model.solve`). It can pass maxima of the load (limit points in
    load control), as long as the structure with the prescribed dofs held stays stable.

    Args:
        model: a :class:`Model` or :class:`FinRay`.
        prescribed: {node: (u, w) or (u, w, theta)} [m, m, rad], ``None`` for a dof left free;
            or {node: {"u": ..., "w": ...}}.
        loads: optional (n, 3) other nodal loads (fx, fy, m) [N, N, N m], scaled with the
            prescribed values; a load at a prescribed dof is taken by the constraint.
        increments, adaptive, tol, tol_disp, max_iter, min_step, max_jump: as in
            :meth:`Model.solve`.

    Returns:
        :class:`PrescribedSolution`; ``.forces[-1]`` (p,) are the forces [N] (moments [N m])
        the constraints exert at the prescribed dofs, ``.force(node)`` the (3,) vector at a
        node.

    Raises:
        ModelError: a node out of range, a dof fixed by a support or given twice, NaN.
        MechanismError: the structure with the prescribed dofs held is singular.
        ConvergenceError: a step failed even after cutting (``.solution`` keeps the path).
    """
    m = _model_of(model)
    n = m.n_nodes
    rows, values = _prescribed_dofs(prescribed, n)
    loads_arr, _ = m._load_arrays(loads, None)
    opts = load_control_options(
        increments=increments, adaptive=adaptive, tol=tol, tol_disp=tol_disp,
        max_iter=max_iter, min_step=min_step, max_jump=max_jump,
    )
    path_budget("increments", opts[0], m.n_dofs)
    dofs = [3 * int(nd) + int(d) for nd, d in rows]
    d = _core.solve_prescribed(m._core, dofs, [float(v) for v in values], loads_arr, *opts)
    base = Solution._from_dict(d, converged=True)
    fields = {f: getattr(base, f) for f in base.__dataclass_fields__}
    return PrescribedSolution(**fields, prescribed=rows, values=values, forces=d["forces"])


# ---------------------------------------------------------------------------------------
# force estimation
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ForceEstimate:
    """One force estimate (SI units).

    Attributes (L load nodes; c unknowns per node: (fx, fy) [N], or the magnitude [N] along
    a known ``direction``, then the moment [N m] if estimated; np = L·c; n_obs observed
    nodes, n model nodes):
        params: (L, c) the estimated unknowns per load node.
        force: (L, 2) or (L, 3) the estimated load vector (fx [N], fy [N][, m [N m]]) per
            load node (equal to ``params`` without a known direction).
        nodes: (L,) int, the load node(s); with an unknown location the chosen node.
        std_errors: (L, c) standard errors of ``params``, sqrt(diag(covariance)), or None
            when no sigma is known (see ``sigma``).
        covariance: (np, np) sigma² (JᵀJ)⁻¹ [N², N² m, ...] of ``params.ravel()``, or None.
        sigma: the observation noise [m] the covariance uses: the given one, or estimated as
            sqrt(SSR / (2 n_obs - np)) when none was given (None if 2 n_obs == np).
        sigma_estimated: True when ``sigma`` was estimated from the residuals.
        residuals: (n_obs, 2) model minus observed displacement [m] at the estimate.
        rms: root mean square of the residuals [m].
        state: (n, 3) the equilibrium (u, w, theta) under the estimated loads.
        jacobian: (2 n_obs, np) d(observations)/d(force) at the estimate [m/N].
        candidate_costs: (n_candidates,) sum of squared residuals [m²] per candidate node (the
            chosen one is the smallest; inf: the fit failed); (1,) with known nodes.
        candidate_nodes: (n_candidates,) the candidate nodes (the load nodes' first with known
            nodes).
        iterations: Gauss-Newton iterations of the chosen fit.
        newton_iterations, factorizations: spent on this frame (all candidates).
        negative_eigenvalues: of the tangent at the estimate (0: a stable equilibrium).
        rcond: reciprocal condition number of the column-scaled JᵀJ (1 = perfectly observed).
        chi2: SSR / sigma² with the known ``sigma`` (None when sigma was estimated or no
            degree of freedom is left): ~``dof`` for a fit that explains the data.
        dof: degrees of freedom of the chi-square test, 2 n_obs − np.
        p_value: P(chi-square with ``dof`` >= chi2): the probability of a misfit at least
            this large if the model and sigma were right (None without chi2). Below the
            estimator's ``min_p_value`` the estimate is a poor fit (:class:`PoorFitError`).
    """

    params: np.ndarray
    force: np.ndarray
    nodes: np.ndarray
    std_errors: Optional[np.ndarray]
    covariance: Optional[np.ndarray]
    sigma: Optional[float]
    sigma_estimated: bool
    residuals: np.ndarray
    rms: float
    state: np.ndarray
    jacobian: np.ndarray
    candidate_costs: np.ndarray
    candidate_nodes: np.ndarray
    iterations: int
    newton_iterations: int
    factorizations: int
    negative_eigenvalues: int
    rcond: float
    chi2: Optional[float] = None
    dof: int = 0
    p_value: Optional[float] = None

    @property
    def node(self) -> int:
        """The (first) load node."""
        return int(self.nodes[0])

    def interval(self, level: float = 0.95) -> tuple:
        """(lower, upper) arrays (L, c): the two-sided normal confidence interval of
        ``params`` at ``level``."""
        if self.std_errors is None:
            raise OptionsError("no noise level: give sigma (or more observations than unknowns)")
        from statistics import NormalDist

        z = NormalDist().inv_cdf(0.5 + level / 2.0)
        return self.params - z * self.std_errors, self.params + z * self.std_errors


@dataclass(frozen=True)
class ForceEstimateSequence:
    """Estimates of a sequence of k frames (see :class:`ForceEstimate` for the meaning).

    Attributes: params (k, L, c); forces (k, L, 2 or 3) [N, N m]; nodes (k, L) int; std_errors (k, L, c) or None;
    covariances (k, np, np) or None; sigmas (k,) or None; residuals (k, n_obs, 2) [m];
    rms (k,) [m]; states (k, n, 3); iterations, newton_iterations, factorizations,
    negative_eigenvalues (k,) int; rcond (k,); times (k,) wall time of each estimate [s],
    measured in Rust; chi2, p_values (k,) or None and dof (see :class:`ForceEstimate`).
    """

    params: np.ndarray
    forces: np.ndarray
    nodes: np.ndarray
    std_errors: Optional[np.ndarray]
    covariances: Optional[np.ndarray]
    sigmas: Optional[np.ndarray]
    residuals: np.ndarray
    rms: np.ndarray
    states: np.ndarray
    iterations: np.ndarray
    newton_iterations: np.ndarray
    factorizations: np.ndarray
    negative_eigenvalues: np.ndarray
    rcond: np.ndarray
    times: np.ndarray
    chi2: Optional[np.ndarray] = None
    dof: int = 0
    p_values: Optional[np.ndarray] = None


class ForceEstimator:
    """Estimate unknown point loads from observed node displacements (sensor-free force sensing).

    Args:
        model: a :class:`Model` or :class:`FinRay` (its model is used, built once; every
            estimate reuses its sparse pattern and symbolic factorization).
        observed_nodes: (n_obs,) int, the nodes whose displacements (u, w) are observed.
        load_nodes: (L,) int, known nodes each carrying an unknown force (fx, fy) — and
            moment with ``moment=True``. Give this or ``candidate_nodes``.
        candidate_nodes: (n_c,) int: ONE unknown force acts at one of these nodes, which one
            is unknown too: every candidate is fitted (each warm-started from its own last
            fit) and the one with the smallest misfit wins.
        direction: a known force direction (dx, dy) (normalised), e.g. (1, 0) for a
            frictionless push normal to the Fin-Ray contact side: then the unknown per load
            node is the force magnitude [N] along it, not (fx, fy). Far better conditioned
            when one force component hardly shows in the displacements (a force along a
            stiff member).
        moment: also estimate a moment [N m] at each load node.
        sigma: observation noise [m], standard deviation of each observed component; None:
            estimated from the residuals (needs more observed components than unknowns).
        tol: converged when a Gauss-Newton step changes the fitted displacements by less
            than ``tol`` x model size (or 1e-6 x the misfit, for noisy data).
        rcond: an estimate whose column-scaled JᵀJ has a reciprocal condition number below
            this raises :class:`ObservabilityError` instead of returning a number.
        max_iter: Gauss-Newton iterations per frame.
        locate_iter: with candidate nodes, iterations every candidate gets before the
            promising ones are iterated to convergence.
        newton_tol: relative residual (and displacement-increment) tolerance of every forward
            equilibrium solve.
        min_p_value: with a known ``sigma``, an estimate whose chi-square p-value (see
            :class:`ForceEstimate`) is below this is a poor fit (default 1e-6: a misfit that
            noise of that sigma produces once in a million frames; e.g. observations in mm
            given as m, a wrong load node, or a sigma far too small).
        poor_fit: what a poor fit does: "raise" (default) :class:`PoorFitError` with the
            estimate in ``.estimate``, "warn" (a :class:`PoorFitWarning`, the estimate is
            returned), or "ignore".

    The estimator keeps the last estimate as the warm start of the next call (:meth:`reset`
    forgets it). It may be shared between threads: calls on one estimator run one at a time
    (a lock; the Rust work runs with the GIL released). Raises :class:`ModelError` (bad
    nodes, shapes, NaN), :class:`OptionsError` and :class:`ObservabilityError` (fewer
    observed components than unknowns; unknowns the observations cannot determine).
    """

    def __init__(
        self,
        model,
        observed_nodes: Sequence[int],
        *,
        load_nodes: Union[int, Sequence[int], None] = None,
        candidate_nodes: Optional[Sequence[int]] = None,
        direction: Optional[Sequence[float]] = None,
        moment: bool = False,
        sigma: Optional[float] = None,
        tol: float = 1e-12,
        rcond: float = 1e-12,
        max_iter: int = 50,
        locate_iter: int = 3,
        newton_tol: float = 1e-12,
        min_p_value: float = 1e-6,
        poor_fit: str = "raise",
    ):
        self.model = _model_of(model)
        n = self.model.n_nodes
        self.observed_nodes = np.array(_node_list("observed_nodes", observed_nodes, n), dtype=np.int64)
        if (load_nodes is None) == (candidate_nodes is None):
            raise ModelError("give exactly one of load_nodes (known location) and candidate_nodes (unknown location)")
        self.sigma = number("sigma [m]", sigma, positive=True, allow_none=True, maximum=1e100)
        max_iter = integer("max_iter", max_iter)
        locate_iter = integer("locate_iter", locate_iter)
        tol = number("tol", tol, positive=True)
        rcond = number("rcond", rcond, nonnegative=True)
        newton_tol = number("newton_tol", newton_tol, positive=True)
        self.min_p_value = number("min_p_value", min_p_value, nonnegative=True, maximum=1.0)
        if poor_fit not in ("raise", "warn", "ignore"):
            raise OptionsError(f'poor_fit must be "raise", "warn" or "ignore", got {poor_fit!r}')
        self.poor_fit = poor_fit
        self.moment = boolean("moment", moment)
        self._lock = threading.Lock()
        self._start = np.zeros((n, 3))  # the state the next fit starts from (its warm start)
        if direction is not None:
            dvec = real_array("direction", direction)
            if dvec.shape != (2,) or not np.all(np.isfinite(dvec)) or not np.any(dvec != 0):
                raise ModelError(f"direction must be 2 finite numbers, not both 0, got {direction!r}")
            self.direction = dvec / np.linalg.norm(dvec)
        else:
            self.direction = None
        self.load_nodes: np.ndarray | None
        self.candidate_nodes: np.ndarray | None
        if load_nodes is not None:
            self.load_nodes = np.array(_node_list("load_nodes", load_nodes, n), dtype=np.int64)
            self.candidate_nodes = None
            lo, ca = [int(v) for v in self.load_nodes], None
        else:
            self.candidate_nodes = np.array(_node_list("candidate_nodes", candidate_nodes, n), dtype=np.int64)
            self.load_nodes = None
            lo, ca = None, [int(v) for v in self.candidate_nodes]
        self._core = _core.ForceEstimator(
            self.model._core, [int(v) for v in self.observed_nodes], lo, ca,
            None if self.direction is None else (float(self.direction[0]), float(self.direction[1])),
            self.moment,
            float(tol), float(rcond), int(max_iter), int(locate_iter), float(newton_tol),
        )
        self._c = (1 if self.direction is not None else 2) + (1 if self.moment else 0)

    def _force(self, params: np.ndarray) -> np.ndarray:
        """(..., L, c) unknowns -> (..., L, 2 or 3) load vectors."""
        if self.direction is None:
            return params.copy()
        f = params[..., :1] * self.direction
        return np.concatenate([f, params[..., 1:]], axis=-1)

    @property
    def n_params(self) -> int:
        """Number of unknowns per estimate."""
        return self._core.n_params

    def reset(self) -> None:
        """Forget the warm start: the next estimate starts from the undeformed state."""
        with self._lock:
            self._core.reset()
            self._start = np.zeros_like(self._start)

    def _call(self, method: str, arg) -> dict:
        """One core call under the lock; a ConvergenceError gets the start state as its
        ``.solution`` (the docstring promise: at least the initial state)."""
        with self._lock:
            start = self._start
            try:
                d = getattr(self._core, method)(arg)
            except ConvergenceError as e:
                if e.solution is None:
                    e.solution = _start_solution(self.model, start)
                if self.candidate_nodes is None:
                    self._start = np.zeros_like(start)  # the core forgot the failed warm start
                raise
            self._start = d["state"] if "state" in d else d["states"][-1]
            return d

    def _check_fit(self, p_values, what: str, estimate) -> None:
        """Raise or warn (``poor_fit``) when a p-value is below ``min_p_value``."""
        if p_values is None or self.poor_fit == "ignore":
            return
        p = np.atleast_1d(p_values)
        bad = np.flatnonzero(p < self.min_p_value)
        if bad.size == 0:
            return
        k = int(bad[0])
        chi2 = float(np.atleast_1d(estimate.chi2)[k])
        dof = estimate.dof
        frame = f"frame {k}: " if np.ndim(p_values) else ""
        msg = (
            f"{frame}poor fit of {what}: chi2 = {chi2:.4g} for {dof} degrees of freedom at sigma = "
            f"{self.sigma:g} m (p = {p[k]:.3g} < min_p_value = {self.min_p_value:g}): the rms misfit is "
            f"{np.sqrt(chi2 / max(dof, 1)):.3g} times the noise; check the units of the "
            "observations, the load location and sigma"
        )
        if self.poor_fit == "raise":
            raise PoorFitError(msg, estimate)
        warnings.warn(msg, PoorFitWarning, stacklevel=3)

    def _chi2(self, ssr):
        """(chi2, dof, p-value) of sums of squared residuals with the known sigma, or
        (None, dof, None) when sigma is estimated or no degree of freedom is left."""
        dof = 2 * len(self.observed_nodes) - self.n_params
        if self.sigma is None or dof <= 0:
            return None, dof, None
        chi2 = np.asarray(ssr, dtype=float) / self.sigma / self.sigma
        p = np.vectorize(lambda c: chi2_sf(float(c), dof), otypes=[float])(chi2)
        if chi2.ndim == 0:
            return float(chi2), dof, float(p)
        return chi2, dof, p

    def _frame(self, observed, name="observed") -> np.ndarray:
        y = real_array(name, observed)
        k = len(self.observed_nodes)
        if y.shape != (k, 2):
            raise ModelError(f"{name} must have shape ({k}, 2) = (u, w) [m] per observed node, got {y.shape}")
        return y

    def _sigma(self, ssr):
        """(sigma, estimated?) per frame."""
        if self.sigma is not None:
            return np.full(np.shape(ssr), self.sigma), False
        dof = 2 * len(self.observed_nodes) - self.n_params
        if dof <= 0:
            return None, True
        return np.sqrt(np.asarray(ssr) / dof), True

    def estimate(self, observed) -> ForceEstimate:
        """Estimate the loads from one frame.

        Args:
            observed: (n_obs, 2) displacements (u, w) [m] of ``observed_nodes``, in order.

        Returns:
            :class:`ForceEstimate`.

        Raises:
            ModelError: wrong shape or a non-finite value.
            ObservabilityError: the observations cannot determine the unknowns.
            ConvergenceError: the fit did not converge (e.g. the best fit lies beyond the
                stable range of the structure); ``.solution`` holds the state the fit
                started from.
            PoorFitError: with a known sigma, the chi-square p-value is below
                ``min_p_value`` (``poor_fit="raise"``); ``.estimate`` holds the estimate.
        """
        d = self._call("estimate", self._frame(observed))
        L = len(d["params"]) // self._c
        params = d["params"].reshape(L, self._c)
        nodes = d["param_dofs"].reshape(L, self._c)[:, 0] // 3
        ssr = float(np.sum(d["residuals"] ** 2))
        sig, est = self._sigma(ssr)
        cov = se = None
        if sig is not None:
            s = float(sig)
            cov = s * s * d["unit_covariance"]
            se = np.sqrt(np.diag(cov)).reshape(L, self._c)
            sig = s
        cands = self.candidate_nodes if self.candidate_nodes is not None else self._given_nodes()[1][:1]
        chi2, dof, p_value = self._chi2(ssr)
        est = ForceEstimate(
            params=params, force=self._force(params), nodes=nodes, std_errors=se, covariance=cov, sigma=sig, sigma_estimated=est,
            residuals=d["residuals"], rms=float(np.sqrt(ssr / d["residuals"].size)),
            state=d["state"], jacobian=d["jacobian"], candidate_costs=d["candidate_costs"],
            candidate_nodes=np.array(cands), iterations=int(d["iterations"]),
            newton_iterations=int(d["newton_iterations"]), factorizations=int(d["factorizations"]),
            negative_eigenvalues=int(d["negative_eigenvalues"]), rcond=float(d["rcond"]),
            chi2=chi2, dof=dof, p_value=p_value,
        )
        self._check_fit(p_value, "the observations", est)
        return est

    def estimate_sequence(self, frames) -> ForceEstimateSequence:
        """Estimate a sequence of frames in one call (all in Rust), each warm-started from the
        previous one (the first from the estimator's current warm start).

        Args:
            frames: (k, n_obs, 2) displacements (u, w) [m] of ``observed_nodes`` per frame.

        Returns:
            :class:`ForceEstimateSequence` (with ``times`` (k,) [s] per frame).

        Raises:
            as :meth:`estimate`, the message naming the failing frame.
        """
        f = real_array("frames", frames)
        k = len(self.observed_nodes)
        if f.ndim != 3 or f.shape[1:] != (k, 2):
            raise ModelError(f"frames must have shape (n_frames, {k}, 2), got {f.shape}")
        d = self._call("estimate_sequence", f)
        nf = f.shape[0]
        L = self.n_params // self._c
        params = d["params"].reshape(nf, L, self._c)
        nodes = d["param_dofs"].reshape(nf, L, self._c)[:, :, 0] // 3
        ssr = np.sum(d["residuals"] ** 2, axis=(1, 2))
        sig, _ = self._sigma(ssr)
        cov = se = None
        if sig is not None:
            cov = (sig**2)[:, None, None] * d["unit_covariance"]
            se = np.sqrt(np.diagonal(cov, axis1=1, axis2=2)).reshape(nf, L, self._c)
        chi2, dof, p_values = self._chi2(ssr)
        seq = ForceEstimateSequence(
            params=params, forces=self._force(params), nodes=nodes, std_errors=se, covariances=cov, sigmas=sig,
            residuals=d["residuals"], rms=np.sqrt(ssr / (2 * k)), states=d["states"],
            iterations=d["iterations"], newton_iterations=d["newton_iterations"],
            factorizations=d["factorizations"], negative_eigenvalues=d["negative_eigenvalues"],
            rcond=d["rcond"], times=d["times"], chi2=chi2, dof=dof, p_values=p_values,
        )
        self._check_fit(p_values, "the frames", seq)
        return seq

    def _given_nodes(self) -> tuple[str, np.ndarray]:
        """("load_nodes", load_nodes) or ("candidate_nodes", candidate_nodes): whichever was
        given (exactly one of the two is set, in __init__)."""
        if self.load_nodes is not None:
            return "load_nodes", self.load_nodes
        assert self.candidate_nodes is not None
        return "candidate_nodes", self.candidate_nodes

    def __repr__(self) -> str:
        name, given = self._given_nodes()
        where = f"{name}={given.tolist()}"
        return (
            f"ForceEstimator(observed_nodes={self.observed_nodes.tolist()}, {where}, "
            f"direction={None if self.direction is None else self.direction.tolist()}, "
            f"moment={self.moment}, sigma={self.sigma})"
        )
