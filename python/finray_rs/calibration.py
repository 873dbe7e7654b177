"""Calibration: the material moduli (and the joint model's rigid-zone factor) of a finger
from measured push tests, by Levenberg–Marquardt, with confidence intervals.

The experiment (:class:`PushTest`): a rigid body (an indenter, a cylinder) is pushed into the
finger along its prescribed motion; at a few travels a load cell reads the push force and a
camera the displacements (u, w) of some marker nodes (:class:`Frame`). The forward model is
the contact solve (:func:`finray_rs.contact.solve_contact`), one path through the frames'
travels. :func:`calibrate` finds the unknowns that fit the frames in the weighted least-squares
sense (weights 1/σ of each measurement), by MINPACK's Levenberg–Marquardt
(``scipy.optimize.least_squares(method="lm")``) on the logarithms of the unknowns (all are
positive), with the Jacobian by central differences of the forward solve (two solves per
unknown and iteration; the contact solve is converged far below the difference step's
truncation error).

Unknowns (names of :data:`UNKNOWNS`): ``"E"`` (one modulus for every member), ``"E_contact"``,
``"E_back"``, ``"E_ribs"`` (a modulus per member group), ``"rigid_zones"`` (the joint model's
rigid-zone factor ζ; needs ``model="joint"``).

What the data can tell: under a prescribed travel the displacements of a finger of one
material do not depend on its modulus (every force scales with E), so markers alone cannot
give E; the push force can. Such a case raises :class:`~finray_rs.errors.ObservabilityError`
naming the combination of unknowns the data cannot see.

The confidence intervals are those of the linearized model at the optimum, with the given
σ (``scale_by_fit=False``, the default) or with σ rescaled by the fit (χ²/dof); a fit whose χ²
is improbable for the given σ (p < 1e-6) raises :class:`~finray_rs.errors.PoorFitError`.

    >>> import finray_rs as fr
    >>> from finray_rs.calibration import PushTest, calibrate, simulate
    >>> from finray_rs.contact import Circle
    >>> test = PushTest(Circle(0.010, x=-0.0105, y=0.0288, motion=(1.0, 0.0)), marker_nodes=[],
    ...                 sigma_force=1e-3, sigma_marker=1e-4)
    >>> truth = fr.FinRay(E=2.6e7, elems_per_segment=4)
    >>> frames = simulate(truth, test, [0.004, 0.008])          # noise-free synthetic frames
    >>> fit = calibrate(frames, test, ["E"], guess={"E": 2e7}, finger={"elems_per_segment": 4})
    >>> round(fit.values["E"] / 1e7, 6)
    2.6
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np

from .contact import _Body, solve_contact
from .errors import ConvergenceError, ModelError, ObservabilityError, PoorFitError, PoorFitWarning

__all__ = ["UNKNOWNS", "Frame", "PushTest", "Calibration", "simulate", "calibrate"]

#: the unknowns :func:`calibrate` can identify, with what each is
UNKNOWNS = {
    "E": "Young's modulus of every member [Pa]",
    "E_contact": "Young's modulus of the contact side [Pa]",
    "E_back": "Young's modulus of the back side [Pa]",
    "E_ribs": "Young's modulus of the crossbeams [Pa]",
    "rigid_zones": "the joint model's rigid-zone factor ζ (joint length / member thickness) [-]",
}


@dataclass
class Frame:
    """One measurement: at ``travel`` [m] of the indenter, the push ``force`` [N] (the force
    the indenter needs, along its motion; None if not measured) and ``markers`` (m, 2) [m],
    the (u, w) displacements of the test's marker nodes (None if not measured)."""

    travel: float
    force: float | None = None
    markers: np.ndarray | None = None


@dataclass
class PushTest:
    """The experiment: ``body`` (a rigid body with a prescribed ``motion``, the indenter)
    pushed into the finger; ``marker_nodes`` the nodes whose (u, w) the camera sees;
    ``sigma_force`` [N] and ``sigma_marker`` [m] the measurement noise (standard deviations);
    ``max_step`` [m] the largest travel step of the forward solve."""

    body: _Body
    marker_nodes: Sequence[int] = ()
    sigma_force: float = 1e-3
    sigma_marker: float = 1e-4
    max_step: float = 0.002

    def __post_init__(self):
        if not isinstance(self.body, _Body) or self.body.free or not any(self.body.motion[:2]):
            raise ModelError("the indenter must be a rigid body with a prescribed motion (not free)")
        for name in ("sigma_force", "sigma_marker", "max_step"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ModelError(f"{name} must be finite and > 0, got {v!r}")
        self.marker_nodes = [int(i) for i in self.marker_nodes]

    def direction(self) -> np.ndarray:
        d = np.asarray(self.body.motion[:2], dtype=float)
        return d / np.linalg.norm(d)


def simulate(finger, test: PushTest, travels: Sequence[float], **options: Any) -> list[Frame]:
    """The frames the forward model predicts at ``travels`` [m] (any order, > 0): force and
    markers (noise-free). One contact path through the sorted travels, each frame a state of
    it (steps of at most ``test.max_step``). ``options`` go to
    :func:`~finray_rs.contact.solve_contact`."""
    t = np.asarray(travels, dtype=float)
    if t.ndim != 1 or t.size == 0 or not np.all(np.isfinite(t)) or np.any(t <= 0):
        raise ModelError(f"travels must be a non-empty list of finite travels > 0, got {travels!r}")
    n = finger.model.n_nodes if hasattr(finger, "model") else finger.n_nodes
    bad = [i for i in test.marker_nodes if not 0 <= i < n]
    if bad:
        raise ModelError(f"marker nodes {bad} are not nodes of the finger (0..{n - 1})")
    order = np.argsort(t)
    d = test.direction()
    out: list[Frame | None] = [None] * len(t)
    sol, done = None, 0.0
    for i in order:
        seg = float(t[i]) - done
        if seg > 0:
            body = test.body.moved(x=test.body.x + done * test.body.motion[0],
                                   y=test.body.y + done * test.body.motion[1],
                                   angle=test.body.angle + done * test.body.motion[2])
            sol = solve_contact(finger, [body], travel=seg, steps=max(1, math.ceil(seg / test.max_step - 1e-9)),
                                start=sol, **options)
            done = float(t[i])
        if sol is None:  # pragma: no cover - travels are > 0
            raise ModelError("no travel to simulate")
        push = -float(sol.wrenches[-1, 0, :2] @ d)
        markers = sol.displacements[-1, test.marker_nodes, :2].copy()
        out[i] = Frame(float(t[i]), push, markers)
    return [f for f in out if f is not None]


@dataclass
class Calibration:
    """The result of :func:`calibrate`.

    ``values``: the estimate of each unknown; ``intervals``: its confidence interval at
    ``level`` (from the linearized model in the log of the unknown, so the interval is
    asymmetric); ``std_log``: standard deviation of log(value) (≈ the relative standard
    deviation); ``correlation`` (p, p) of the log-unknowns; ``chi2`` the weighted residual sum
    of squares, ``dof`` its degrees of freedom, ``p_value`` the probability of a χ² that large
    for the given σ; ``rms_force`` [N] and ``rms_marker`` [m] the fit's residuals;
    ``n_solves`` forward solves; ``history`` the cost per evaluation."""

    values: dict
    intervals: dict
    std_log: dict
    correlation: np.ndarray
    chi2: float
    dof: int
    p_value: float
    rms_force: float
    rms_marker: float
    level: float
    n_solves: int
    history: list = field(default_factory=list)

    def __repr__(self) -> str:
        parts = [f"{k} = {v:.6g} [{self.intervals[k][0]:.4g}, {self.intervals[k][1]:.4g}]" for k, v in self.values.items()]
        return f"Calibration({'; '.join(parts)}; χ² = {self.chi2:.3g} on {self.dof} dof)"


def _finger_factory(model: str, finger: Mapping[str, Any] | None, unknowns: Sequence[str]):
    from . import FinRay, JointFinRay

    base = dict(finger or {})
    if model not in ("paper", "joint"):
        raise ModelError(f'model must be "paper" or "joint", got {model!r}')
    if "rigid_zones" in unknowns and model != "joint":
        raise ModelError('"rigid_zones" is a parameter of the joint model: use model="joint"')
    cls = JointFinRay if model == "joint" else FinRay
    groups = [u for u in unknowns if u.startswith("E_")]
    given_e = base.pop("E", 2e7)

    def make(values: Mapping[str, float]):
        kw = dict(base)
        if "E" in values:
            kw["E"] = values["E"]
        elif groups:
            e = dict(given_e) if isinstance(given_e, Mapping) else {k: given_e for k in ("contact", "back", "ribs")}
            for g in groups:
                e[g[2:]] = values[g]
            kw["E"] = e
        else:
            kw["E"] = given_e
        if "rigid_zones" in values:
            kw["rigid_zones"] = values["rigid_zones"]
        return cls(**kw)

    return make


def _measurements(frames: Sequence[Frame], test: PushTest) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(travels, observed vector, σ vector) of the frames: forces first, then markers."""
    if not frames:
        raise ModelError("calibrate needs at least one frame")
    m = len(test.marker_nodes)
    obs, sig = [], []
    for f in frames:
        if not isinstance(f, Frame):
            raise ModelError(f"frames must be Frame objects, got {type(f).__name__}")
        if f.force is not None:
            if not math.isfinite(f.force):
                raise ModelError(f"frame at {f.travel:g} m: force must be finite, got {f.force!r}")
            obs.append(float(f.force))
            sig.append(test.sigma_force)
        if f.markers is not None:
            mk = np.asarray(f.markers, dtype=float)
            if mk.shape != (m, 2) or not np.all(np.isfinite(mk)):
                raise ModelError(f"frame at {f.travel:g} m: markers must be finite ({m}, 2) [m], got shape {mk.shape}")
            obs.extend(mk.ravel())
            sig.extend([test.sigma_marker] * mk.size)
    return np.array([f.travel for f in frames], dtype=float), np.array(obs), np.array(sig)


def _predicted(frames: Sequence[Frame], sim: list[Frame]) -> np.ndarray:
    out: list[float] = []
    for f, s in zip(frames, sim):
        if f.force is not None:
            out.append(float(s.force))  # type: ignore[arg-type]
        if f.markers is not None:
            out.extend(np.asarray(s.markers).ravel())
    return np.array(out)


def calibrate(frames: Sequence[Frame], test: PushTest, unknowns: Sequence[str], *, guess: Mapping[str, float],
              model: str = "paper", finger: Mapping[str, Any] | None = None, level: float = 0.95,
              scale_by_fit: bool = False, poor_fit: str = "raise", min_p_value: float = 1e-6,
              max_log_std: float = 1.0, diff_step: float = 1e-4, max_evaluations: int = 60,
              **options: Any) -> Calibration:
    """Identify ``unknowns`` (names of :data:`UNKNOWNS`) from measured ``frames`` of ``test``.

    Args:
        frames: the measurements (:class:`Frame`), each with a force, markers or both.
        test: the experiment (indenter, marker nodes, σ of force and markers).
        unknowns: what to identify, e.g. ``["E"]`` or ``["E_contact", "E_back", "E_ribs"]``.
        guess: a starting value (> 0) per unknown.
        model: ``"paper"`` (:class:`finray_rs.FinRay`) or ``"joint"``
            (:class:`finray_rs.JointFinRay`); ``finger`` its other keyword arguments (the
            known geometry, mesh; an ``E`` there gives the moduli not identified).
        level: confidence level of the intervals.
        scale_by_fit: rescale σ by the fit (χ²/dof) for the intervals, when σ is not known
            (no χ² test then).
        poor_fit, min_p_value: a fit whose χ² has a p-value below ``min_p_value`` for the given
            σ raises :class:`~finray_rs.errors.PoorFitError` (``"raise"``) or warns
            (``"warn"``, :class:`~finray_rs.errors.PoorFitWarning`).
        max_log_std: the largest standard deviation of the log of a combination of unknowns
            the frames may leave (1: a factor e); above it they "cannot tell" it.
        diff_step: step of the central differences, in log(unknown).
        max_evaluations: bound on the Levenberg–Marquardt residual evaluations.
        options: go to :func:`~finray_rs.contact.solve_contact`.

    Returns:
        :class:`Calibration`.

    Raises:
        ModelError: unknown names, bad guesses, frames or options.
        ObservabilityError: the frames cannot tell some combination of the unknowns (the
            message names it).
        PoorFitError: the model cannot explain the frames at the given σ (its ``estimate``
            is the :class:`Calibration`).
        ConvergenceError: a forward solve failed (its ``solution`` keeps the path), or the
            fit did not converge in ``max_evaluations``.
    """
    from scipy.optimize import least_squares
    from scipy.stats import chi2 as chi2_dist
    from scipy.stats import norm

    names = list(unknowns)
    if not names or len(set(names)) != len(names) or any(u not in UNKNOWNS for u in names):
        raise ModelError(f"unknowns must be distinct names of {sorted(UNKNOWNS)}, got {unknowns!r}")
    if "E" in names and any(u.startswith("E_") for u in names):
        raise ModelError('give "E" or per-group moduli ("E_contact", ...), not both')
    try:
        g0 = np.array([float(guess[u]) for u in names])
    except KeyError as e:
        raise ModelError(f"guess has no value for {e.args[0]!r}") from None
    except (TypeError, ValueError):
        raise ModelError(f"guesses must be numbers > 0, got {guess!r}") from None
    if not np.all(np.isfinite(g0) & (g0 > 0)):
        raise ModelError(f"guesses must be finite and > 0, got {guess!r}")
    x0 = np.log(g0)
    if poor_fit not in ("raise", "warn"):
        raise ModelError(f'poor_fit must be "raise" or "warn", got {poor_fit!r}')
    if not 0 < level < 1:
        raise ModelError(f"level must be in (0, 1), got {level}")
    travels, obs, sig = _measurements(frames, test)
    if obs.size < len(names):
        raise ObservabilityError(f"{obs.size} measurements cannot determine {len(names)} unknowns")
    make = _finger_factory(model, finger, names)
    n_solves = 0
    history: list[float] = []

    def predict(x: np.ndarray) -> np.ndarray:
        nonlocal n_solves
        n_solves += 1
        f = make(dict(zip(names, np.exp(x))))
        return _predicted(frames, simulate(f, test, list(travels), **options))

    def residual(x: np.ndarray) -> np.ndarray:
        r = (predict(x) - obs) / sig
        history.append(float(r @ r))
        return r

    cache: dict[bytes, np.ndarray] = {}

    def jacobian(x: np.ndarray) -> np.ndarray:
        if x.tobytes() in cache:
            return cache[x.tobytes()]
        cols = []
        for j in range(len(x)):
            e = np.zeros_like(x)
            e[j] = diff_step
            cols.append((predict(x + e) - predict(x - e)) / (2 * diff_step * sig))
        cache[x.tobytes()] = np.column_stack(cols)
        return cache[x.tobytes()]

    def observable(J: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(singular values, right singular vectors) of the weighted sensitivity, or raise."""
        _, s, vt = np.linalg.svd(J, full_matrices=False)
        # a direction is blind when its sensitivity is round-off next to the others', or when
        # the frames leave its log uncertain by more than max_log_std (1: a factor e)
        if s[-1] <= 1e-8 * s[0] or 1.0 / s[-1] > max_log_std:
            combo = " + ".join(f"{c:+.3f}·log {n}" for c, n in zip(vt[-1], names) if abs(c) > 1e-3)
            raise ObservabilityError(
                f"the frames cannot tell {combo} (singular values of the weighted sensitivity "
                f"{', '.join(f'{v:.3g}' for v in s)}; σ of the log {1 / s[-1]:.3g}): measure other quantities (e.g. the push force for a "
                "modulus) or fix some unknowns")
        return s, vt

    observable(jacobian(x0))  # before the fit: a blind direction would send LM off to inf
    try:
        fit = least_squares(residual, x0, jac=jacobian, method="lm", xtol=1e-12, ftol=1e-12, gtol=1e-12,
                            max_nfev=max_evaluations)
    except ConvergenceError as e:
        raise ConvergenceError(f"a forward solve of the calibration failed: {e}", getattr(e, "solution", None)) from e
    if fit.status <= 0:
        raise ConvergenceError(f"the calibration did not converge in {max_evaluations} evaluations "
                               f"(cost {fit.cost:.3g}): {fit.message}")
    if not np.all(np.abs(fit.x) < 700):
        raise ConvergenceError(f"the calibration ran off to unknowns of {np.exp(np.clip(fit.x, -700, 700))}")
    s, vt = observable(jacobian(fit.x))
    cov = (vt.T / s**2) @ vt
    r = fit.fun
    chi2 = float(r @ r)
    dof = obs.size - len(names)
    p_value = float(chi2_dist.sf(chi2, dof)) if dof > 0 else 1.0
    if scale_by_fit and dof > 0:
        cov = cov * chi2 / dof
    std = np.sqrt(np.diag(cov))
    z = float(norm.ppf(0.5 + 0.5 * level))
    values = {n: float(math.exp(v)) for n, v in zip(names, fit.x)}
    intervals = {n: (float(math.exp(v - z * sd)), float(math.exp(v + z * sd))) for n, v, sd in zip(names, fit.x, std)}
    res = r * sig
    is_force = np.concatenate([([True] if f.force is not None else [])
                               + ([False] * (2 * len(test.marker_nodes)) if f.markers is not None else [])
                               for f in frames]).astype(bool)
    rms = lambda v: float(np.sqrt(np.mean(v**2))) if v.size else 0.0  # noqa: E731
    out = Calibration(values, intervals, dict(zip(names, map(float, std))), cov / np.outer(std, std), chi2, dof,
                      p_value, rms(res[is_force]), rms(res[~is_force]), level, n_solves, history)
    if not scale_by_fit and dof > 0 and p_value < min_p_value:
        msg = (f"poor fit: χ² = {chi2:.4g} on {dof} dof (p = {p_value:.2g}) for σ = {test.sigma_force:g} N / "
               f"{test.sigma_marker:g} m (rms misfit {out.rms_force:.3g} N, {out.rms_marker:.3g} m): the model "
               "cannot explain the frames at that noise (units? the indenter's pose? scale_by_fit=True if σ is "
               "unknown)")
        if poor_fit == "raise":
            raise PoorFitError(msg, out)
        warnings.warn(msg, PoorFitWarning, stacklevel=2)
    return out
