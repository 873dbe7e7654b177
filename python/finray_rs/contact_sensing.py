"""Force sensing through contact: where does a known object press the finger, and how hard?

An object of known shape (e.g. a :class:`~finray_rs.contact.Circle`) moves along its motion
by an unknown travel t and deforms the finger; markers on the back side are observed (their
displacements (u, w), e.g. tracked by a camera). :class:`ContactForceEstimator` finds the
travel (and, with ``estimate_radius=True``, the radius of a circular object) whose contact
solve reproduces the markers best, and reports the total contact force with its covariance.

The forward model is the frictionless contact solve of :mod:`finray_rs.contact` (exact
contact conditions), with the skin points placed at the minima of their gaps. The fit is
Gauss-Newton / Levenberg-Marquardt in Rust; the sensitivities of the markers and of the force
are exact (implicit differentiation of the converged contact system, active set fixed, on the
model's sparse LDLᵀ). A stream of frames starts each frame from the previous estimate (state
and contact forces). See ``docs/contact_sensing.md``.

    >>> import finray_rs as fr
    >>> from finray_rs.contact import Circle
    >>> from finray_rs.contact_sensing import ContactForceEstimator
    >>> from finray_rs.sensing import back_side_nodes
    >>> finger = fr.FinRay()
    >>> y = finger.nodes[finger.node(2), 1]
    >>> cyl = Circle(0.010, x=-0.0005 - 0.010, y=y, motion=(1.0, 0.0))
    >>> markers = back_side_nodes(finger)[1:][[0, 2, 4, 6, 8, 10]]
    >>> est = ContactForceEstimator(finger, cyl, markers, max_travel=0.025, sigma=1e-4)
    >>> obs = est.forward(0.012).markers            # synthetic markers (n, 2) [m]
    >>> e = est.estimate(obs)
    >>> round(e.travel * 1e3, 6)
    12.0

Units: SI (m, N).
"""

from __future__ import annotations

import threading
import warnings
from dataclasses import dataclass
from statistics import NormalDist
from typing import Optional

import numpy as np

from . import _core
from ._stats import chi2_sf
from ._validate import integer, number, real_array
from .contact import Circle, Surface, _Body, contact_surface
from .errors import ConvergenceError, ModelError, OptionsError, PoorFitError, PoorFitWarning
from .model import Model
from .selfcontact import member_thickness
from .sensing import _node_list, _start_solution

__all__ = [
    "ContactForceEstimator",
    "ContactForceEstimate",
    "ContactForceEstimateSequence",
    "ContactForward",
]


@dataclass(frozen=True)
class ContactForward:
    """The forward model at given unknowns (synthetic observations, checks).

    Attributes:
        params: (np,) travel [m] (and radius [m]).
        state: (n, 3) the converged contact state (u, w, theta).
        markers: (n_markers, 2) displacements (u, w) [m] of the markers.
        force: (2,) total contact force on the finger (Fx, Fy) [N].
        dmarkers: (np, n_markers, 2) d(markers)/d(params), exact.
        dforce: (np, 2) d(force)/d(params) [N/m], exact.
        n_contacts: active contact points.
        polished: the skin points sit at the minima of their gaps (see the docs).
    """

    params: np.ndarray
    state: np.ndarray
    markers: np.ndarray
    force: np.ndarray
    dmarkers: np.ndarray
    dforce: np.ndarray
    n_contacts: int
    polished: bool


@dataclass(frozen=True)
class ContactForceEstimate:
    """One estimate (SI units; np unknowns: travel, and radius if estimated).

    Attributes:
        travel: estimated travel of the object along its motion [m].
        radius: estimated radius [m] (None when the radius is known).
        params: (np,) (travel[, radius]).
        force: (2,) total contact force on the finger (Fx, Fy) [N].
        force_magnitude: abs(force) [N].
        std_errors: (np,) standard errors of ``params`` (None without a noise level).
        covariance: (np, np) sigma² (JᵀJ)⁻¹ of ``params`` (or None).
        force_covariance: (2, 2) covariance of ``force`` [N²], J_F cov J_Fᵀ (or None).
        force_std: standard error of ``force_magnitude`` [N] (or None).
        sigma: the noise level used [m], given or estimated from the residuals.
        sigma_estimated: True when ``sigma`` was estimated.
        residuals: (n_markers, 2) model minus observed [m]; rms: their rms [m].
        state: (n, 3) the contact state at the estimate.
        jacobian: (2 n_markers, np) d(markers)/d(params); force_jacobian: (2, np) [N/m].
        n_contacts: active contact points at the estimate.
        iterations: Gauss-Newton iterations; newton_iterations, forward_solves,
            factorizations: work of the frame (the first frame includes the cold path).
        negative_eigenvalues: of the constrained tangent (0: a stable state).
        equilibrium_residual, penetration: of the contact state (relative; [m]).
        rcond: reciprocal condition number of the column-scaled JᵀJ.
        cold_start: the frame started from the cold path, not from the previous frame.
        polished: the skin points sit at the minima of their gaps (else the state carries
            the contact solve's path dependence, see the docs).
        damped_stop: the plain Gauss-Newton step was rejected and the fit stopped on a
            negligible damped step: the estimate sits on a kink of the forward model (where
            the contact set changes) or at the resolution of an unpolished state.
        chi2, dof, p_value: chi-square misfit test with a known sigma (else None).
    """

    travel: float
    radius: Optional[float]
    params: np.ndarray
    force: np.ndarray
    force_magnitude: float
    std_errors: Optional[np.ndarray]
    covariance: Optional[np.ndarray]
    force_covariance: Optional[np.ndarray]
    force_std: Optional[float]
    sigma: Optional[float]
    sigma_estimated: bool
    residuals: np.ndarray
    rms: float
    state: np.ndarray
    jacobian: np.ndarray
    force_jacobian: np.ndarray
    n_contacts: int
    iterations: int
    newton_iterations: int
    forward_solves: int
    factorizations: int
    negative_eigenvalues: int
    equilibrium_residual: float
    penetration: float
    rcond: float
    cold_start: bool
    polished: bool
    damped_stop: bool = False
    chi2: Optional[float] = None
    dof: int = 0
    p_value: Optional[float] = None

    def interval(self, level: float = 0.95) -> tuple:
        """(lower, upper) (np,) arrays: the two-sided normal confidence interval of
        ``params`` at ``level``."""
        if self.std_errors is None:
            raise OptionsError("no noise level: give sigma (or more observed components than unknowns)")
        z = NormalDist().inv_cdf(0.5 + level / 2.0)
        return self.params - z * self.std_errors, self.params + z * self.std_errors


@dataclass(frozen=True)
class ContactForceEstimateSequence:
    """Estimates of a stream of k frames (see :class:`ContactForceEstimate`).

    Attributes: travel (k,); radius (k,) or None; params (k, np); force (k, 2) [N];
    force_magnitude (k,); std_errors (k, np), covariance (k, np, np), force_covariance
    (k, 2, 2), force_std (k,) or None; sigma (k,) or None; residuals (k, n_markers, 2); rms
    (k,); states (k, n, 3); n_contacts, iterations, newton_iterations, forward_solves,
    factorizations, negative_eigenvalues (k,) int; equilibrium_residual, penetration, rcond
    (k,); cold_start, polished, damped_stop (k,) bool; times (k,) wall time per frame [s] measured in
    Rust; chi2, p_values (k,) or None, dof.
    """

    travel: np.ndarray
    radius: Optional[np.ndarray]
    params: np.ndarray
    force: np.ndarray
    force_magnitude: np.ndarray
    std_errors: Optional[np.ndarray]
    covariance: Optional[np.ndarray]
    force_covariance: Optional[np.ndarray]
    force_std: Optional[np.ndarray]
    sigma: Optional[np.ndarray]
    residuals: np.ndarray
    rms: np.ndarray
    states: np.ndarray
    n_contacts: np.ndarray
    iterations: np.ndarray
    newton_iterations: np.ndarray
    forward_solves: np.ndarray
    factorizations: np.ndarray
    negative_eigenvalues: np.ndarray
    equilibrium_residual: np.ndarray
    penetration: np.ndarray
    rcond: np.ndarray
    cold_start: np.ndarray
    polished: np.ndarray
    damped_stop: np.ndarray
    times: np.ndarray
    chi2: Optional[np.ndarray] = None
    dof: int = 0
    p_values: Optional[np.ndarray] = None

    def __len__(self) -> int:
        return len(self.travel)


def _force_stats(force, fjac, cov):
    """(force covariance, std of abs(force)) from the params' covariance (None: None)."""
    if cov is None:
        return None, None
    fc = fjac @ cov @ np.swapaxes(fjac, -1, -2)
    mag = np.linalg.norm(force, axis=-1)
    unit = force / np.where(mag > 0, mag, 1.0)[..., None]
    var = np.einsum("...i,...ij,...j->...", unit, fc, unit)
    return fc, np.sqrt(np.maximum(var, 0.0))


class ContactForceEstimator:
    """Estimate the contact force of an object of known shape from observed marker displacements.

    Args:
        finger: a :class:`finray_rs.FinRay` (or a :class:`Model` with ``surface=``).
        body: the object, a frictionless body from :mod:`finray_rs.contact` (not free) at its
            pose for travel 0, clear of the finger, with its ``motion`` per metre of travel.
        markers: (n_markers,) node indices whose displacements (u, w) are observed.
        max_travel: the largest travel the object may reach [m]: the first frame (and a frame
            whose warm fit fails) starts from the best station of a contact path solved once
            from 0 to ``max_travel`` in ``cold_steps`` steps.
        estimate_radius: also estimate the radius of a :class:`Circle` (its given radius is
            the start).
        sigma: noise standard deviation of each observed component [m]; None: estimated from
            the residuals (needs more observed components than unknowns).
        surface: the skin that may touch (default: the finger's contact side).
        cold_steps, max_iter: steps of the cold path; Gauss-Newton iterations per frame.
        tol: converged when the Gauss-Newton step changes the fitted markers by less than
            max(tol, newton_tol) x model size + 1e-3 x the misfit (+ 1e-3 sigma with a known
            sigma: a step of a thousandth of the standard error).
        rcond: a column-scaled JᵀJ with a smaller reciprocal condition number raises
            :class:`ObservabilityError`.
        newton_tol, tol_gap, skin_tol, max_jump: of every contact solve (see
            :func:`finray_rs.contact.solve_contact`).
        self_contact: a state whose members touch each other raises :class:`ContactError`.
        min_p_value, poor_fit: the chi-square poor-fit test with a known sigma, as
            :class:`finray_rs.sensing.ForceEstimator`: "raise" (:class:`PoorFitError` with
            the estimate in ``.estimate``), "warn" or "ignore".

    Raises (construction): ModelError (bad markers, body, surface), OptionsError,
    ObservabilityError (fewer observed components than unknowns).
    """

    def __init__(
        self,
        finger,
        body,
        markers,
        *,
        max_travel: float,
        estimate_radius: bool = False,
        sigma: Optional[float] = None,
        surface: Optional[Surface] = None,
        cold_steps: int = 25,
        max_iter: int = 30,
        tol: float = 1e-12,
        rcond: float = 1e-12,
        newton_tol: float = 1e-10,
        tol_gap: float = 1e-9,
        skin_tol: Optional[float] = None,
        max_jump: float = 20.0,
        self_contact: bool = True,
        min_p_value: float = 1e-6,
        poor_fit: str = "raise",
    ):
        model = finger if isinstance(finger, Model) else getattr(finger, "model", None)
        if not isinstance(model, Model):
            raise ModelError(f"expected a FinRay, JointFinRay or Model, got {type(finger).__name__}")
        self.model = model
        if surface is None:
            if finger is model:
                raise ModelError("a plain Model needs surface=Surface(elements, side, offset)")
            surface = contact_surface(finger)
        if not isinstance(body, _Body):
            raise ModelError(f"body must be a finray_rs.contact body (e.g. Circle), got {type(body).__name__}")
        if body.free:
            raise ModelError("the sensed body must move along its motion, not be free")
        if isinstance(estimate_radius, bool) is False:
            raise OptionsError(f"estimate_radius must be True or False, got {estimate_radius!r}")
        if estimate_radius and not isinstance(body, Circle):
            raise ModelError("estimate_radius needs a Circle body")
        n = model.n_nodes
        self.markers = np.array(_node_list("markers", markers, n), dtype=np.int64)
        self.body = body
        self.estimate_radius = estimate_radius
        self.sigma = number("sigma [m]", sigma, positive=True, allow_none=True, maximum=1e100)
        max_travel = number("max_travel [m]", max_travel, positive=True, maximum=1e100)
        self.min_p_value = number("min_p_value", min_p_value, nonnegative=True, maximum=1.0)
        if poor_fit not in ("raise", "warn", "ignore"):
            raise OptionsError(f'poor_fit must be "raise", "warn" or "ignore", got {poor_fit!r}')
        self.poor_fit = poor_fit
        els = np.asarray(surface.elements, dtype=np.int64).ravel()
        side = np.broadcast_to(np.asarray(surface.side, dtype=float), els.shape).copy()
        offset = np.broadcast_to(np.asarray(surface.offset, dtype=float), els.shape).copy()
        t = body._tuple()
        self._lock = threading.Lock()
        self._core = _core.ContactEstimator(
            model._core, [int(e) for e in els], side, offset, t[:6], [int(m) for m in self.markers],
            bool(estimate_radius), member_thickness(model) if self_contact else None,
            None if (finger is model or not self_contact) else 0.0,
            float(max_travel), integer("cold_steps", cold_steps), integer("max_iter", max_iter),
            number("tol", tol, positive=True), 1e-3 * self.sigma if self.sigma is not None else 0.0,
            number("rcond", rcond, positive=True), number("newton_tol", newton_tol, positive=True),
            number("tol_gap", tol_gap, positive=True),
            0.0 if skin_tol is None else number("skin_tol [m]", skin_tol, positive=True),
            number("max_jump", max_jump, positive=True),
        )

    @property
    def n_params(self) -> int:
        """Number of unknowns (1: the travel; 2: travel and radius)."""
        return self._core.n_params

    @property
    def dof(self) -> int:
        """Degrees of freedom of the misfit, 2 n_markers - n_params."""
        return 2 * len(self.markers) - self.n_params

    def reset(self) -> None:
        """Forget the warm start (the next frame starts from the cold path)."""
        with self._lock:
            self._core.reset()

    def _frame(self, observed, name="observed") -> np.ndarray:
        y = real_array(name, observed)
        k = len(self.markers)
        if y.shape != (k, 2):
            raise ModelError(f"{name} must have shape ({k}, 2) = (u, w) [m] per marker, got {y.shape}")
        return y

    def _call(self, method: str, arg) -> dict:
        """A core call under the lock; a ConvergenceError gets the state the fit started from
        as its ``.solution``."""
        with self._lock:
            start = self._core.warm_state()
            try:
                return getattr(self._core, method)(arg)
            except ConvergenceError as e:
                if e.solution is None:
                    st = start if start is not None else np.zeros((self.model.n_nodes, 3))
                    e.solution = _start_solution(self.model, st)
                raise

    def _sigma(self, ssr):
        if self.sigma is not None:
            return np.full(np.shape(ssr), self.sigma), False
        if self.dof <= 0:
            return None, True
        return np.sqrt(np.asarray(ssr) / self.dof), True

    def _chi2(self, ssr):
        if self.sigma is None or self.dof <= 0:
            return None, self.dof, None
        chi2 = np.asarray(ssr, dtype=float) / self.sigma**2
        p = np.vectorize(lambda c: chi2_sf(float(c), self.dof), otypes=[float])(chi2)
        if chi2.ndim == 0:
            return float(chi2), self.dof, float(p)
        return chi2, self.dof, p

    def _check_fit(self, p_values, chi2, estimate) -> None:
        if p_values is None or self.poor_fit == "ignore":
            return
        p = np.atleast_1d(p_values)
        bad = np.flatnonzero(p < self.min_p_value)
        if bad.size == 0:
            return
        k = int(bad[0])
        c = float(np.atleast_1d(chi2)[k])
        frame = f"frame {k}: " if np.ndim(p_values) else ""
        msg = (
            f"{frame}poor fit of the markers: chi2 = {c:.4g} for {self.dof} degrees of freedom at sigma = "
            f"{self.sigma:g} m (p = {p[k]:.3g} < min_p_value = {self.min_p_value:g}): the rms misfit is "
            f"{np.sqrt(c / max(self.dof, 1)):.3g} times the noise; check the units of the observations, "
            "the object's shape and path, and sigma"
        )
        if self.poor_fit == "raise":
            raise PoorFitError(msg, estimate)
        warnings.warn(msg, PoorFitWarning, stacklevel=3)

    def estimate(self, observed) -> ContactForceEstimate:
        """Estimate travel and contact force from one frame, warm-started from the last one.

        Args:
            observed: (n_markers, 2) marker displacements (u, w) [m], in the order of
                ``markers``.

        Returns:
            :class:`ContactForceEstimate`.

        Raises:
            ModelError: wrong shape or a non-finite value.
            ObservabilityError: the markers cannot tell the unknowns (they do not move with
                the travel, the object does not touch at the estimate, or travel and radius
                act alike on them).
            ConvergenceError: the fit did not converge (``.solution``: the state it started
                from).
            ContactError: the object touches at travel 0, or the estimated state has members
                touching each other.
            PoorFitError: with a known sigma, chi-square p-value below ``min_p_value``.
        """
        d = self._call("estimate", self._frame(observed))
        ssr = float(np.sum(d["residuals"] ** 2))
        sig, est = self._sigma(ssr)
        cov = se = None
        if sig is not None:
            sig = float(sig)
            cov = sig * sig * d["unit_covariance"]
            se = np.sqrt(np.diag(cov))
        fc, fstd = _force_stats(d["force"], d["force_jacobian"], cov)
        chi2, dof, p = self._chi2(ssr)
        params = d["params"]
        e = ContactForceEstimate(
            travel=float(params[0]), radius=float(params[1]) if len(params) > 1 else None,
            params=params, force=d["force"], force_magnitude=float(np.linalg.norm(d["force"])),
            std_errors=se, covariance=cov, force_covariance=fc,
            force_std=None if fstd is None else float(fstd), sigma=sig, sigma_estimated=est,
            residuals=d["residuals"], rms=float(np.sqrt(ssr / d["residuals"].size)), state=d["state"],
            jacobian=d["jacobian"], force_jacobian=d["force_jacobian"], n_contacts=int(d["n_contacts"]),
            iterations=int(d["iterations"]), newton_iterations=int(d["newton_iterations"]),
            forward_solves=int(d["forward_solves"]), factorizations=int(d["factorizations"]),
            negative_eigenvalues=int(d["negative_eigenvalues"]),
            equilibrium_residual=float(d["equilibrium_residual"]), penetration=float(d["penetration"]),
            rcond=float(d["rcond"]), cold_start=bool(d["cold_start"]), polished=bool(d["polished"]),
            damped_stop=bool(d["damped_stop"]), chi2=chi2, dof=dof, p_value=p,
        )
        self._check_fit(p, chi2, e)
        return e

    def stream(self, frames) -> ContactForceEstimateSequence:
        """Estimate a stream of frames in one call (all in Rust), each frame warm-started from
        the one before (the first from the estimator's warm start, if any).

        Args:
            frames: (k, n_markers, 2) marker displacements [m] per frame.

        Returns:
            :class:`ContactForceEstimateSequence` with ``times`` (k,) [s] per frame.

        Raises:
            FinRayError: the errors of :meth:`estimate`, the message naming the failing
                frame; the exception's ``.partial`` holds the sequence of the frames before it.
        """
        f = real_array("frames", frames)
        k = len(self.markers)
        if f.ndim != 3 or f.shape[1:] != (k, 2):
            raise ModelError(f"frames must have shape (n_frames, {k}, 2), got {f.shape}")
        d = self._call("estimate_sequence", f)
        ssr = np.sum(d["residuals"] ** 2, axis=(1, 2))
        sig, _ = self._sigma(ssr)
        cov = se = None
        if sig is not None:
            cov = (sig**2)[:, None, None] * d["unit_covariance"]
            se = np.sqrt(np.diagonal(cov, axis1=1, axis2=2))
        fc, fstd = _force_stats(d["force"], d["force_jacobian"], cov)
        chi2, dof, p = self._chi2(ssr)
        params = d["params"]
        seq = ContactForceEstimateSequence(
            travel=params[:, 0], radius=params[:, 1] if params.shape[1] > 1 else None, params=params,
            force=d["force"], force_magnitude=np.linalg.norm(d["force"], axis=1), std_errors=se,
            covariance=cov, force_covariance=fc, force_std=fstd, sigma=sig, residuals=d["residuals"],
            rms=np.sqrt(ssr / (2 * k)), states=d["states"], n_contacts=d["n_contacts"],
            iterations=d["iterations"], newton_iterations=d["newton_iterations"],
            forward_solves=d["forward_solves"], factorizations=d["factorizations"],
            negative_eigenvalues=d["negative_eigenvalues"], equilibrium_residual=d["equilibrium_residual"],
            penetration=d["penetration"], rcond=d["rcond"], cold_start=d["cold_start"],
            polished=d["polished"], damped_stop=d["damped_stop"], times=d["times"], chi2=chi2, dof=dof, p_values=p,
        )
        if d["failed"] is not None:
            i, exc = d["failed"]
            exc.args = (f"frame {i}: {exc.args[0]}",) + tuple(exc.args[1:])
            exc.partial = seq
            if isinstance(exc, ConvergenceError) and exc.solution is None:
                st = seq.states[-1] if len(seq) else np.zeros((self.model.n_nodes, 3))
                exc.solution = _start_solution(self.model, st)
            raise exc
        self._check_fit(p, chi2, seq)
        return seq

    def forward(self, travel: float, radius: Optional[float] = None) -> ContactForward:
        """The forward model: the contact state with the object at ``travel`` [m] (and
        ``radius`` [m] when it is estimated; default: the body's), solved from travel 0 in
        steps of at most max_travel / cold_steps (halved up to three times where a step
        fails), with the exact sensitivities there.

        Raises:
            ModelError: bad values; ConvergenceError, ContactError: as the contact solve.
        """
        p = [number("travel [m]", travel, maximum=1e100)]
        if self.estimate_radius:
            body = self.body
            assert isinstance(body, Circle)  # estimate_radius needs a Circle (checked in __init__)
            r = body.radius if radius is None else number("radius [m]", radius, positive=True)
            p.append(float(r))
        elif radius is not None:
            raise ModelError("radius is known to this estimator (estimate_radius=False)")
        with self._lock:
            d = self._core.forward(p)
        st = d["state"]
        mk = st[self.markers, :2]
        return ContactForward(
            params=d["params"], state=st, markers=mk, force=d["force"],
            dmarkers=d["dstate"][:, self.markers, :2], dforce=d["dforce"],
            n_contacts=int(d["n_contacts"]), polished=bool(d["polished"]),
        )

    def __repr__(self) -> str:
        return (f"ContactForceEstimator(body={self.body!r}, markers={self.markers.tolist()}, "
                f"estimate_radius={self.estimate_radius}, sigma={self.sigma})")
