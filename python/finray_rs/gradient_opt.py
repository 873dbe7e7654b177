"""Gradient-based design optimization of the Fin-Ray finger with exact sensitivities.

For each discrete choice (number of ribs k, connection) the continuous variables are
optimized by ``scipy.optimize.minimize`` (SLSQP) from several starts, with the exact
gradients of the Rust sensitivity subsystem (``rust/src/sensitivity``, docs/optimization.md):
adjoint gradients of the compliance, limit-point / bifurcation gradients of each junction's
critical load, and the gradient of the material volume.

Vocabulary (SI units):

* objective (:data:`OBJECTIVES`): ``"compliance"`` — maximize |d|/F [m/N] at contact
  junction ``node`` under a dead force ``force`` [N] along +x (the grid's objective,
  :mod:`finray_rs.optimize`); the grasp objectives on the press scene (a frictionless rigid
  cylinder of radius ``radius`` at height ``object_height``, fixed in space, touching the
  contact side's skin at travel 0 and pushed along +x by ``travel``): ``"press-force-max"``
  (the largest push force at the travel: a firm grasp), ``"press-force-min"`` (the smallest:
  a gentle finger) and ``"peak-force-min"`` (the smallest peak point force, through the
  smooth aggregate (Σ λᵢ^q)^{1/q} of the contact point forces, ``press_q``); exact gradients
  by the adjoint of the converged contact system (``rust/src/sensitivity/contact.rs``),
  piecewise smooth: where the set of contact points changes the gradient jumps;
* constraints: the first critical load at every rib junction 1..k ≥ ``min_allowable`` [N]
  (the maximum allowable force); the node's displacement ≤ ``max_displacement`` [m]; the
  mass ρ·b·h·L summed ≤ ``max_mass`` [kg]; printability (:class:`Printability`: minimum wall,
  rib gap, bounding box, rib angle range);
* no self-contact: every traced path is screened for members touching (or a node below the
  base) before its critical point; where they touch first, that junction's allowable force
  is the self-contact load, with its exact gradient (``rust/src/sensitivity/selfcontact.rs``),
  as ``FinRay.max_allowable_force`` reports it with kind "self-contact".

Variables (names of :data:`VARIABLES`): ``h_sides`` (contact and back side together),
``h_contact``, ``h_back``, ``h_ribs`` (all ribs together), ``h_rib<j>``, ``y_rib<j>`` (rib j's
height on the contact side), ``top_angle``, ``inclination`` (rad). A grouped variable sets
all its members; its derivative is the sum of theirs.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

from . import _core
from ._validate import integer, number
from .errors import (ContactError, ConvergenceError, FinRayError, GeometryError, MissingDependencyError, ModelError,
                     OptionsError)

__all__ = [
    "OBJECTIVES",
    "Printability",
    "DesignProblem",
    "DesignEvaluator",
    "RunResult",
    "GradientOptimizeResult",
    "optimize_design",
    "optimize_gradient",
    "pareto_front_eps",
    "grid_bounds",
    "describe",
]

#: default density of the printed material (TPU) [kg/m³]
TPU_DENSITY = 1210.0

#: objectives of the gradient optimizer: name -> (quantity, sense +1 maximize / -1 minimize)
OBJECTIVES = {
    "compliance": ("compliance", 1.0),
    "press-force-max": ("press", 1.0),
    "press-force-min": ("press", -1.0),
    "peak-force-min": ("peak", -1.0),
}

#: height of the press scene's cylinder [m]: C2 of the default finger (2·H/(k + 1), H = 72 mm,
#: k = 4), fixed in space for every design
PRESS_HEIGHT = 2 * 0.072 / 5

#: solve errors that make a trial design unsolvable (the run steps back or stops)
_UNSOLVABLE = (GeometryError, ConvergenceError, ModelError, ContactError)


@dataclass(frozen=True)
class Printability:
    """Constraints of a printed finger (SI units).

    min_wall: smallest member thickness h [m] (2 × a 0.4 mm nozzle).
    min_rib_gap: smallest clear gap between neighbouring ribs, and between the outer ribs and
        the base / tip, measured perpendicular to the ribs [m] (used when rib heights vary).
    max_width: largest base width W = H·tan(top_angle) [m] (the bounding box; the height is
        fixed), None: no limit.
    rib_angle: (lowest, highest) printable rib inclination [rad].
    """

    min_wall: float = 0.8e-3
    min_rib_gap: float = 2e-3
    max_width: float | None = None
    rib_angle: tuple[float, float] = (math.radians(-45.0), math.radians(45.0))


def grid_bounds() -> dict[str, tuple[float, float]]:
    """The continuous ranges of the grid search (:func:`finray_rs.optimize.default_grid`):
    thickness 0.8–1.2 mm, top angle 20–40°, inclination −10–10°."""
    return {
        "h_sides": (0.8e-3, 1.2e-3),
        "h_contact": (0.8e-3, 1.2e-3),
        "h_back": (0.8e-3, 1.2e-3),
        "h_ribs": (0.8e-3, 1.2e-3),
        "h_rib": (0.8e-3, 1.2e-3),
        "top_angle": (math.radians(20.0), math.radians(40.0)),
        "inclination": (math.radians(-10.0), math.radians(10.0)),
    }


VARIABLES = ("h_sides", "h_contact", "h_back", "h_ribs", "h_rib<j>", "y_rib<j>", "top_angle", "inclination")


@dataclass
class DesignProblem:
    """One discrete choice (k ribs, connection) and everything fixed about the problem.

    variables: names (see the module); bounds: name -> (low, high) (defaults
    :func:`grid_bounds`; ``h_rib<j>`` use "h_rib", ``y_rib<j>`` ±40 % of the rib spacing
    around j·H/(k+1)); node, force [N]: the compliance's junction and force; min_allowable
    [N]; max_displacement [m] and max_mass [kg]: optional bounds; density [kg/m³]; height,
    E [Pa], b [m]: fixed; elems_per_segment; max_force [N]: traces stop there.
    objective: one of :data:`OBJECTIVES`; travel [m], radius [m], object_height [m] (default
    :data:`PRESS_HEIGHT`), press_q: the press scene of the grasp objectives (see the module).
    """

    n_crossbeams: int
    connection: str = "rigid"
    variables: Sequence[str] = ("h_sides", "h_ribs", "top_angle", "inclination")
    bounds: dict[str, tuple[float, float]] = field(default_factory=dict)
    node: int = 2
    force: float = 0.4
    min_allowable: float = 1.5
    max_displacement: float | None = None
    max_mass: float | None = None
    density: float = TPU_DENSITY
    height: float = 0.072
    E: float = 2e7
    b: float = 0.020
    elems_per_segment: int = 8
    max_force: float = 100.0
    printability: Printability = field(default_factory=Printability)
    objective: str = "compliance"
    travel: float = 0.012
    radius: float = 0.010
    object_height: float = PRESS_HEIGHT
    press_q: float = 8.0

    def __post_init__(self):
        if self.objective not in OBJECTIVES:
            raise OptionsError(f"objective must be one of {tuple(OBJECTIVES)}, got {self.objective!r}")
        self.travel = number("travel [m]", self.travel, positive=True)
        self.radius = number("radius [m]", self.radius, positive=True)
        self.object_height = number("object_height [m]", self.object_height, positive=True)
        if not (self.object_height < self.height):
            raise OptionsError(f"object_height {self.object_height} m must lie below the finger's height {self.height} m")
        self.press_q = number("press_q", self.press_q)
        if self.press_q < 2.0:
            raise OptionsError(f"press_q must be >= 2, got {self.press_q}")
        self.n_crossbeams = integer("n_crossbeams", self.n_crossbeams, minimum=1, maximum=50, error=OptionsError)
        if self.connection not in ("rigid", "simple"):
            raise OptionsError(f'connection must be "rigid" or "simple", got {self.connection!r}')
        self.node = integer("node", self.node, minimum=1, maximum=self.n_crossbeams + 1, error=OptionsError)
        self.force = number("force [N]", self.force, positive=True)
        self.min_allowable = number("min_allowable [N]", self.min_allowable, positive=True)
        if not self.variables:
            raise OptionsError("give at least one design variable")
        k = self.n_crossbeams
        names = []
        for v in self.variables:
            base = v.rstrip("0123456789")
            if v in ("h_sides", "h_contact", "h_back", "h_ribs", "top_angle", "inclination"):
                names.append(v)
            elif base in ("h_rib", "y_rib") and v != base and 1 <= int(v[len(base):]) <= k:
                names.append(v)
            else:
                raise OptionsError(f"unknown design variable {v!r} for k = {k}: use one of {VARIABLES}")
        if len(set(names)) != len(names):
            raise OptionsError(f"design variables repeat: {names}")
        self.variables = tuple(names)


class DesignEvaluator:
    """Evaluations of one :class:`DesignProblem` at scaled points z ∈ [0, 1]^nv (x = lo +
    (hi − lo) z), cached by point; counts the forward solves (one load-controlled solve and k
    arc-length traces per new design) and keeps every evaluation."""

    def __init__(self, problem: DesignProblem):
        self.p = problem
        k = problem.n_crossbeams
        self.params = {"height": problem.height, "n_crossbeams": k, "connection": problem.connection,
                       "E_contact": problem.E, "E_back": problem.E, "E_ribs": problem.E,
                       "b_contact": problem.b, "b_back": problem.b, "b_ribs": problem.b,
                       "elems_per_segment": problem.elems_per_segment}
        # Rust variables and the map from the problem's variables to them.
        self.rust_vars = (["h_contact", "h_back"] + [f"h_rib{j}" for j in range(1, k + 1)]
                          + [f"y_rib{j}" for j in range(1, k + 1)] + ["top_angle", "inclination"])
        idx = {n: i for i, n in enumerate(self.rust_vars)}
        self.M = np.zeros((len(self.rust_vars), len(problem.variables)))
        groups = {"h_sides": ["h_contact", "h_back"], "h_ribs": [f"h_rib{j}" for j in range(1, k + 1)]}
        for c, v in enumerate(problem.variables):
            for r in groups.get(v, [v]):
                self.M[idx[r], c] = 1.0
        self.lo, self.hi = self._bounds()
        self.cache: dict[tuple, dict] = {}
        self.forward_solves = 0
        self.traces = 0
        #: press-scene contact paths solved (one per new design with a grasp objective) and
        #: their contact Newton iterations
        self.contact_solves = 0
        self.contact_newton = 0
        self.wall = 0.0

    def _bounds(self):
        p, pr = self.p, self.p.printability
        gb = {**grid_bounds(), **p.bounds}
        gap = p.height / (p.n_crossbeams + 1)
        lo, hi = [], []
        for v in p.variables:
            if v.startswith("y_rib"):
                j = int(v[5:])
                a, b = gb.get(v, (j * gap - 0.4 * gap, j * gap + 0.4 * gap))
            else:
                a, b = gb.get(v, gb.get(v.rstrip("0123456789"), (math.nan, math.nan)))
            if v.startswith("h_"):
                a = max(a, pr.min_wall)
            if v == "inclination":
                a, b = max(a, pr.rib_angle[0]), min(b, pr.rib_angle[1])
            if v == "top_angle" and pr.max_width is not None:
                b = min(b, math.atan(pr.max_width / p.height))
            if not (math.isfinite(a) and math.isfinite(b) and a < b):
                raise OptionsError(f"design variable {v}: empty or missing bounds ({a}, {b})")
            lo.append(a)
            hi.append(b)
        return np.array(lo), np.array(hi)

    def x_of(self, z) -> np.ndarray:
        """Variables (SI) at scaled point z."""
        return self.lo + (self.hi - self.lo) * np.asarray(z, float)

    def values(self, x) -> dict:
        """The Rust design values of variables x (unset ones at the generator's defaults)."""
        k, p = self.p.n_crossbeams, self.p
        vals: dict[str, Any] = {"h_contact": 1e-3, "h_back": 1e-3, "h_ribs": [1e-3] * k,
                "rib_heights": [j * p.height / (k + 1) for j in range(1, k + 1)],
                "top_angle": math.radians(30.0), "inclination": 0.0}
        for v, xv in zip(p.variables, x):
            xv = float(xv)
            if v == "h_sides":
                vals["h_contact"] = vals["h_back"] = xv
            elif v == "h_ribs":
                vals["h_ribs"] = [xv] * k
            elif v.startswith("h_rib"):
                vals["h_ribs"][int(v[5:]) - 1] = xv
            elif v.startswith("y_rib"):
                vals["rib_heights"][int(v[5:]) - 1] = xv
            else:
                vals[v] = xv
        return vals

    def evaluate(self, z) -> dict:
        """Objective and constraint values with gradients (in z) at scaled point z; raises
        :class:`GeometryError` / :class:`ConvergenceError` for a design that cannot be solved."""
        z = np.clip(np.asarray(z, float), 0.0, 1.0)
        key = tuple(np.round(z, 15))
        if key in self.cache:
            return self.cache[key]
        x = self.x_of(z)
        t = time.perf_counter()
        k = self.p.n_crossbeams
        r = _core.finray_design_evaluate(self.params, self.values(x), self.rust_vars, self.p.node, self.p.force,
                                         list(range(1, k + 1)), self.p.max_force, full_jacobian=False)
        self.wall += time.perf_counter() - t
        self.forward_solves += 1
        self.traces += k
        S = self.M * (self.hi - self.lo)[None, :]  # d(rust vars)/dz
        crit = []
        for c in r["critical"]:
            sc = c["self_contact"]
            if sc is not None:  # members touch first: the allowable force is the self-contact load
                crit.append({"node": c["node"], "force": float(sc["force"]), "kind": "self-contact",
                             "grad": np.asarray(sc["gradient"]) @ S, "critical_force": float(c["force"])})
            else:
                crit.append({"node": c["node"], "force": float(c["force"]), "kind": c["kind"],
                             "grad": np.asarray(c["gradient"]) @ S if c["found"] else np.zeros(len(z)),
                             "critical_force": float(c["force"])})
        out = {"z": z, "x": x, "compliance": float(r["compliance"]),
               "compliance_grad": np.asarray(r["compliance_gradient"]) @ S,
               "displacement": float(np.hypot(*r["displacement"][:2])),
               "displacement_grad": (np.asarray(r["compliance_gradient"]) @ S) * self.p.force,
               "mass": self.p.density * self.p.b * float(r["volume"]),
               "mass_grad": self.p.density * self.p.b * (np.asarray(r["volume_gradient"]) @ S),
               "critical": crit, "width": float(r["width"]),
               "time_solve": float(r["time_solve"]), "time_adjoint": float(r["time_adjoint"]),
               "time_critical": float(r["time_critical"])}
        if OBJECTIVES[self.p.objective][0] in ("press", "peak"):
            t = time.perf_counter()
            c = _core.finray_press_evaluate(self.params, self.values(x), self.rust_vars, self.p.travel,
                                            radius=self.p.radius, height=self.p.object_height, q=self.p.press_q)
            self.wall += time.perf_counter() - t
            self.contact_solves += 1
            self.contact_newton += int(c["newton_iterations"])
            out.update({"press": float(c["push"]), "press_grad": np.asarray(c["push_gradient"]) @ S,
                        "peak": float(c["peak"]), "peak_grad": np.asarray(c["peak_gradient"]) @ S,
                        "max_point_force": float(c["max_point_force"]), "n_contacts": int(c["n_contacts"]),
                        "press_polished": bool(c["polished"]),
                        "press_active": tuple(int(a) for a in c["active_elements"]),
                        "time_press": float(c["time_solve"]), "time_press_adjoint": float(c["time_adjoint"])})
        self.cache[key] = out
        return out

    def objective(self, e: dict) -> tuple[float, np.ndarray]:
        """The objective's value (its own unit: m/N or N) and its gradient in z."""
        q = OBJECTIVES[self.p.objective][0]
        return e[q], e[q + "_grad"]

    def score(self, e: dict) -> tuple[float, np.ndarray]:
        """The objective signed so that larger is better, and its gradient in z."""
        v, g = self.objective(e)
        sense = OBJECTIVES[self.p.objective][1]
        return sense * v, sense * g

    def allowable(self, e: dict) -> tuple[float, int | None, str | None]:
        """The maximum allowable force [N] of an evaluation: the smallest over the junctions of
        the first critical load, or of the self-contact load where members touch first."""
        best = (math.inf, None, None)
        for c in e["critical"]:
            if c["force"] < best[0]:
                best = (c["force"], c["node"], c["kind"])
        return best

    def constraints(self, z) -> tuple[np.ndarray, np.ndarray, list[str]]:
        """SLSQP inequality constraints g(z) ≥ 0 (scaled to order 1), their Jacobian and names."""
        e = self.evaluate(z)
        p, pr = self.p, self.p.printability
        g, jac, names = [], [], []
        bound = p.min_allowable
        for c in e["critical"]:
            f = c["force"] if math.isfinite(c["force"]) else p.max_force
            g.append((f - bound) / bound)
            jac.append(c["grad"] / bound)
            names.append(f"allowable force at node {c['node']} >= {bound:g} N")
        if p.max_displacement is not None:
            g.append((p.max_displacement - e["displacement"]) / p.max_displacement)
            jac.append(-e["displacement_grad"] / p.max_displacement)
            names.append(f"displacement at node {p.node} <= {p.max_displacement * 1e3:g} mm")
        if p.max_mass is not None:
            g.append((p.max_mass - e["mass"]) / p.max_mass)
            jac.append(-e["mass_grad"] / p.max_mass)
            names.append(f"mass <= {p.max_mass * 1e3:g} g")
        # rib gaps (perpendicular to the ribs): only when rib heights are variables
        if any(v.startswith("y_rib") for v in p.variables):
            vals = self.values(e["x"])
            ys = [0.0] + vals["rib_heights"] + [p.height]
            hs = [0.0] + vals["h_ribs"] + [0.0]
            cphi = math.cos(vals["inclination"])
            dz = self.hi - self.lo
            for j in range(len(ys) - 1):
                val = (ys[j + 1] - ys[j]) * cphi - 0.5 * (hs[j] + hs[j + 1]) - pr.min_rib_gap
                gr = np.zeros(len(z))
                for c, v in enumerate(p.variables):
                    if v == f"y_rib{j + 1}":
                        gr[c] += cphi * dz[c]
                    if v == f"y_rib{j}":
                        gr[c] -= cphi * dz[c]
                    if v == "inclination":
                        gr[c] -= (ys[j + 1] - ys[j]) * math.sin(vals["inclination"]) * dz[c]
                    if v == "h_ribs":
                        gr[c] -= 0.5 * ((j > 0) + (j + 1 <= p.n_crossbeams)) * dz[c]
                    if v in (f"h_rib{j}", f"h_rib{j + 1}"):
                        gr[c] -= 0.5 * dz[c]
                g.append(val / p.height)
                jac.append(gr / p.height)
                names.append(f"rib gap {j}-{j + 1} >= {pr.min_rib_gap * 1e3:g} mm")
        return np.array(g), np.array(jac), names


@dataclass
class RunResult:
    """One SLSQP run: start and end points (variables, SI; the end is SLSQP's final point, or
    the best feasible iterate when that one violates a constraint), success and message, the
    compliance [m/N], the allowable force [N] (node, kind), the active constraints (names,
    |g| ≤ 1e-4 scaled), feasibility (all constraints ≥ −1e-6 and no self-contact below the
    bound), the history (per iteration: compliance [m/N], max violation, allowable [N]) and
    counts (iterations, evaluations)."""

    n_crossbeams: int
    connection: str
    variables: tuple
    start: np.ndarray
    x: np.ndarray
    success: bool
    message: str
    compliance: float
    allowable: float
    allowable_node: int | None
    allowable_kind: str | None
    active: list[str]
    feasible: bool
    history: list[dict]
    iterations: int
    evaluations: int
    mass: float = math.nan
    #: the objective (:data:`OBJECTIVES`) and its value at the end point (m/N or N)
    objective: str = "compliance"
    value: float = math.nan
    #: press scene at the end point (grasp objectives): push force [N], the point-force norm
    #: [N], contact points, and whether the state's points sit at their gap minima
    press: float = math.nan
    peak: float = math.nan
    n_contacts: int = 0
    polished: bool = True

    @property
    def score(self) -> float:
        """The objective signed so that larger is better (NaN for a failed run)."""
        return OBJECTIVES[self.objective][1] * self.value

    def design(self) -> dict:
        """The optimum as a dict variable -> value (SI; angles in rad)."""
        return dict(zip(self.variables, (float(v) for v in self.x)))


@dataclass
class GradientOptimizeResult:
    """best: the most compliant feasible run (None if none); runs: every run; forward_solves:
    designs solved (each one load-controlled solve plus k arc-length traces); traces: the
    arc-length traces; time: wall time [s]; min_allowable [N]."""

    best: RunResult | None
    runs: list[RunResult]
    forward_solves: int
    traces: int
    time: float
    min_allowable: float


def _scipy_minimize():
    try:
        from scipy.optimize import minimize
    except ImportError as exc:  # pragma: no cover - scipy is a test dependency
        raise MissingDependencyError("the gradient optimizer needs scipy (pip install scipy)") from exc
    return minimize


def optimize_design(problem: DesignProblem, *, starts: int = 3, seed: int = 0, maxiter: int = 30,
                    ftol: float = 1e-7, evaluator: DesignEvaluator | None = None,
                    first_start: int = 0, z0=None) -> list[RunResult]:
    """SLSQP from ``starts`` points (the centre of the box, then seeded uniform random points;
    ``first_start`` skips the first ones; ``z0``: one given scaled start instead) for one
    discrete choice; returns one :class:`RunResult` per start."""
    minimize = _scipy_minimize()
    starts = integer("starts", starts, minimum=1, maximum=100)
    ev = evaluator or DesignEvaluator(problem)
    nv = len(problem.variables)
    rng = np.random.default_rng(seed)
    z0s = [np.full(nv, 0.5)] + [rng.uniform(0.05, 0.95, nv) for _ in range(starts - 1)]
    if z0 is not None:
        z0s = [np.clip(np.asarray(z0, float), 0.0, 1.0)]
        first_start = 0
    runs = []
    for z in z0s[first_start:]:
        runs.append(_run(ev, z, minimize, maxiter, ftol))
    return runs


class _Failed(FinRayError):
    """A trial design of an SLSQP run could not be solved (internal: ends the run)."""


def _run(ev: DesignEvaluator, z0, minimize, maxiter, ftol) -> RunResult:
    p = ev.p
    n_eval0 = ev.forward_solves
    history: list[dict] = []
    try:
        c0 = abs(ev.score(ev.evaluate(z0))[0])
    except _UNSOLVABLE as exc:
        return _failed_run(ev, z0, f"start cannot be solved: {exc}", None, n_eval0)
    if not c0 > 0.0:  # e.g. the object does not touch the start design: scale by 1
        c0 = 1.0

    def safe(z):
        try:
            return ev.evaluate(z)
        except _UNSOLVABLE as exc:
            raise _Failed(str(exc)) from exc  # pragma: no cover - internal control flow, always caught in _run

    def f(z):
        return -ev.score(safe(z))[0] / c0

    def fg(z):
        return -ev.score(safe(z))[1] / c0

    best_feasible: list = []  # [score, z] of the best feasible iterate

    def record(z):
        e = safe(z)
        g = ev.constraints(z)[0]
        viol = float(max(0.0, -g.min())) if len(g) else 0.0
        history.append({"compliance": e["compliance"], "objective": ev.objective(e)[0], "violation": viol,
                        "allowable": ev.allowable(e)[0]})
        sc = ev.score(e)[0]
        if viol <= 1e-6 and (not best_feasible or sc > best_feasible[0]):
            best_feasible[:] = [sc, np.array(z, float)]

    record(z0)
    cons = [{"type": "ineq", "fun": lambda z: ev.constraints(z)[0], "jac": lambda z: ev.constraints(z)[1]}]
    try:
        res = minimize(f, z0, jac=fg, method="SLSQP", bounds=[(0.0, 1.0)] * len(z0), constraints=cons,
                       callback=record, options={"maxiter": maxiter, "ftol": ftol})
    except _Failed as exc:
        if not best_feasible:
            return _failed_run(ev, z0, f"a trial design could not be solved: {exc}", history, n_eval0)
        res = None
        message = f"stopped: a trial design could not be solved ({exc}); the best feasible iterate is reported"
        z = best_feasible[1]
    if res is not None:
        z = np.clip(res.x, 0.0, 1.0)
        message = str(res.message)
        try:
            record(z)
        except _Failed as exc:
            if not best_feasible:
                return _failed_run(ev, z0, f"the final design could not be solved: {exc}", history, n_eval0)
            message += f" (the final design could not be solved: {exc})"
            z = best_feasible[1]
    if history[-1]["violation"] > 1e-6 and best_feasible:
        # the first critical load can jump where a fold appears or vanishes, and SLSQP may end
        # on an infeasible point: report the best feasible iterate met on the way
        z = best_feasible[1]
        message += " (final iterate infeasible: the best feasible iterate is reported)"
    e = ev.evaluate(z)
    g, _, names = ev.constraints(z)
    allow, node, kind = ev.allowable(e)
    feasible = bool(np.all(g >= -1e-6)) and allow >= p.min_allowable * (1 - 1e-6)
    active = [n for n, v in zip(names, g) if abs(v) <= 1e-4]
    active += [f"{v} at its {'lower' if zi <= 1e-9 else 'upper'} bound" for v, zi in zip(p.variables, z)
               if zi <= 1e-9 or zi >= 1 - 1e-9]
    return RunResult(p.n_crossbeams, p.connection, tuple(p.variables), ev.x_of(z0), ev.x_of(z),
                     bool(res is not None and res.success),
                     message, e["compliance"], allow, node, kind, active, feasible, history,
                     int(res.nit) if res is not None else len(history) - 1, ev.forward_solves - n_eval0, e["mass"],
                     p.objective, ev.objective(e)[0], e.get("press", math.nan), e.get("peak", math.nan),
                     e.get("n_contacts", 0), e.get("press_polished", True))


def _failed_run(ev, z0, msg, history=None, n_eval0=None) -> RunResult:
    p = ev.p
    x = ev.x_of(z0)
    n = 0 if n_eval0 is None else ev.forward_solves - n_eval0
    return RunResult(p.n_crossbeams, p.connection, tuple(p.variables), x, x, False, msg, math.nan, math.nan, None,
                     None, [], False, history or [], max(0, len(history or []) - 1), n, objective=p.objective)


def optimize_gradient(
    min_allowable: float,
    *,
    node: int = 2,
    force: float = 0.4,
    ks: Sequence[int] = (2, 3, 4, 5, 6),
    connections: Sequence[str] = ("rigid", "simple"),
    variables: Sequence[str] = ("h_sides", "h_ribs", "top_angle", "inclination"),
    bounds: dict | None = None,
    starts: int = 3,
    elems_per_segment: int = 8,
    printability: Printability | None = None,
    max_displacement: float | None = None,
    max_mass: float | None = None,
    maxiter: int = 30,
    seed: int = 0,
    refine_within: float | None = 0.25,
    screen_iter: int | None = 6,
    executor=None,
    progress: Callable[[int], None] | None = None,
    objective: str = "compliance",
    travel: float = 0.012,
    radius: float = 0.010,
    object_height: float = PRESS_HEIGHT,
    press_q: float = 8.0,
) -> GradientOptimizeResult:
    """The most compliant finger at ``node`` (|d|/F under ``force`` [N]) — or the best finger
    for another ``objective`` of :data:`OBJECTIVES` on the press scene (``travel``,
    ``radius``, ``object_height`` [m], ``press_q``) — whose maximum allowable force is ≥
    ``min_allowable`` [N], by SLSQP with exact gradients over the continuous ``variables``
    for every (k, connection) of ``ks`` × ``connections`` (see the module for the
    vocabulary).

    The designs solved go where they can change the answer (a race of the discrete choices):

    1. every discrete choice is run from the centre of its box for ``screen_iter``
       iterations (None: the whole ``maxiter``);
    2. a choice that has not converged continues from where it stopped, for the rest of
       ``maxiter``, only if its best feasible objective is within ``refine_within`` (relative)
       of the best of all (None: every choice continues);
    3. the other ``starts`` − 1 starts are run for the choices within ``refine_within`` of
       the best.

    A choice dropped in 2. is reported with its screening run (its message says "Iteration
    limit"). ``executor``: an optional ``concurrent.futures.Executor`` running the discrete
    choices in parallel."""
    min_allowable = number("min_allowable [N]", min_allowable, positive=True)
    ks = [integer("k", k, minimum=1, maximum=50) for k in ks]
    if not ks or not connections:
        raise OptionsError("give at least one number of ribs and one connection")
    if node > min(ks):
        raise OptionsError(f"node {node} does not exist on a finger with {min(ks)} ribs (junctions 1..k)")
    jobs: list[dict[str, Any]] = [dict(n_crossbeams=k, connection=c, variables=tuple(variables), bounds=dict(bounds or {}), node=node,
                 force=force, min_allowable=min_allowable, elems_per_segment=elems_per_segment,
                 printability=printability or Printability(), max_displacement=max_displacement,
                 max_mass=max_mass, objective=objective, travel=travel, radius=radius,
                 object_height=object_height, press_q=press_q) for k in ks for c in connections]
    for j in jobs:  # validate every problem before any work
        DesignProblem(**j)
    t = time.perf_counter()
    count = [0]

    def run_all(items):
        outs = []
        if executor is None:
            for it in items:
                outs.append(_job(it))
                count[0] += 1
                if progress:
                    progress(count[0])
        else:
            for fut in [executor.submit(_job, it) for it in items]:
                outs.append(fut.result())
                count[0] += 1
                if progress:
                    progress(count[0])
        return outs

    def best_of(runs):
        ok = [r.score for r in runs if r.feasible]
        return max(ok) if ok else -math.inf

    def promising(runs, incumbent):
        return refine_within is None or best_of(runs) >= incumbent - refine_within * abs(incumbent)

    # 1. every choice from the centre of its box for `screen_iter` iterations
    screen = maxiter if screen_iter is None else min(screen_iter, maxiter)
    outs = run_all([(j, 1, seed, screen, 0, None) for j in jobs])
    # 2. the choices that did not converge and are within `refine_within` of the best go on
    #    from where they stopped (the rest of the iteration budget)
    if screen < maxiter:
        incumbent = max(best_of(o[0]) for o in outs)
        go = [i for i, o in enumerate(outs)
              if promising(o[0], incumbent) and not o[0][0].success and o[0][0].message.startswith("Iteration limit")]
        cont = run_all([(jobs[i], 1, seed, maxiter - screen, 0, outs[i][3]) for i in go])
        for i, o in zip(go, cont):
            outs[i] = ([_merge(outs[i][0][0], o[0][0])], outs[i][1] + o[1], outs[i][2] + o[2], o[3])
    # 3. more starts for the choices within `refine_within` of the best
    if starts > 1:
        incumbent = max(best_of(o[0]) for o in outs)
        more = [j for j, o in zip(jobs, outs) if promising(o[0], incumbent)]
        outs += run_all([(j, starts, seed, maxiter, 1, None) for j in more])
    runs = [r for o in outs for r in o[0]]
    feasible = [r for r in runs if r.feasible]
    best = max(feasible, key=lambda r: r.score) if feasible else None
    return GradientOptimizeResult(best, runs, sum(o[1] for o in outs), sum(o[2] for o in outs),
                                  time.perf_counter() - t, min_allowable)


def _job(item):
    kwargs, starts, seed, maxiter, first, z0 = item
    ev = DesignEvaluator(DesignProblem(**kwargs))
    runs = optimize_design(ev.p, starts=starts, seed=seed, maxiter=maxiter, evaluator=ev, first_start=first, z0=z0)
    z_end = (runs[-1].x - ev.lo) / (ev.hi - ev.lo)
    return runs, ev.forward_solves, ev.traces, z_end


def _merge(first: RunResult, then: RunResult) -> RunResult:
    """One run continued from where ``first`` stopped (``then`` started at its end point):
    ``then``'s result with the whole history, iterations and evaluations."""
    import dataclasses

    return dataclasses.replace(then, start=first.start, history=first.history + then.history[1:],
                               iterations=first.iterations + then.iterations,
                               evaluations=first.evaluations + then.evaluations)


def pareto_front_eps(problem: DesignProblem, bounds: Sequence[float], *, starts: int = 2,
                     seed: int = 0, maxiter: int = 30) -> list[tuple[float, RunResult | None]]:
    """The compliance / allowable-force trade-off by the ε-constraint method: for each bound
    ε of ``bounds`` [N], the most compliant feasible run with allowable force ≥ ε (None if
    none); returns [(ε, run)]. One evaluator is shared, so repeated designs are not solved
    again."""
    out = []
    base = DesignEvaluator(problem)
    for eps in bounds:
        p = DesignProblem(**{**problem.__dict__, "min_allowable": float(eps)})
        ev = DesignEvaluator(p)
        ev.cache = base.cache  # evaluations do not depend on the bound
        runs = optimize_design(p, starts=starts, seed=seed, maxiter=maxiter, evaluator=ev)
        ok = [r for r in runs if r.feasible]
        out.append((float(eps), max(ok, key=lambda r: r.score) if ok else None))
    return out


def describe(run: RunResult) -> str:
    """One line: k, connection and the variables (mm, deg)."""
    parts = [f"k={run.n_crossbeams}", run.connection]
    for v, x in zip(run.variables, run.x):
        if v.startswith("h_") or v.startswith("y_"):
            parts.append(f"{v}={x * 1e3:.3f} mm")
        else:
            parts.append(f"{v}={math.degrees(x):.2f} deg")
    return ", ".join(parts)


def _value_text(objective: str, v: float) -> str:
    """An objective's value with its unit (compliance in mm/N, forces in N)."""
    return f"{v * 1e3:.2f} mm/N" if objective == "compliance" else f"{v:.4f} N"


def gradient_command(args) -> int:
    """``finray optimize --method gradient``: the report of :func:`optimize_gradient` on the
    command's problem (same node, force, bound and elements as the grid; the grid's ranges as
    bounds) in ``args.out``/optimize.md."""
    import os

    from ._cli_commands import error
    from .errors import FinRayError
    from .study import Progress

    ks, conns = ((2, 3), ("rigid",)) if args.quick else ((2, 3, 4, 5, 6), ("rigid", "simple"))
    if args.node > min(ks):
        return error(f"--node {args.node}: the search has fingers with only {min(ks)} crossbeams; "
                     f"use a contact junction in 1..{min(ks)}")
    starts = getattr(args, "starts", 3)
    objective = getattr(args, "objective", "compliance")
    travel = getattr(args, "travel", 0.012)
    radius = getattr(args, "radius", 0.010)
    object_height = getattr(args, "object_height", None) or PRESS_HEIGHT
    press: dict[str, Any] = dict(objective=objective, travel=travel, radius=radius, object_height=object_height)
    progress = Progress(len(ks) * len(conns) * max(1, starts), "runs", enabled=not args.quiet)
    try:
        if args.workers > 1:
            from concurrent.futures import ProcessPoolExecutor

            with ProcessPoolExecutor(args.workers) as ex:
                res = optimize_gradient(args.min_allowable, node=args.node, force=args.force, ks=ks,
                                        connections=conns, starts=starts, elems_per_segment=args.elems,
                                        executor=ex, progress=progress, **press)
        else:
            res = optimize_gradient(args.min_allowable, node=args.node, force=args.force, ks=ks,
                                    connections=conns, starts=starts, elems_per_segment=args.elems,
                                    progress=progress, **press)
        front: list[tuple[float, RunResult | None]] = []
        n_pareto = int(getattr(args, "pareto", 0) or 0)
        if res.best is not None and n_pareto > 0:
            b = res.best
            prob = DesignProblem(n_crossbeams=b.n_crossbeams, connection=b.connection, node=args.node,
                                 force=args.force, min_allowable=args.min_allowable, elems_per_segment=args.elems,
                                 **press)
            levels = [float(x) for x in np.linspace(0.5 * args.min_allowable, 2.0 * args.min_allowable, n_pareto)]
            front = pareto_front_eps(prob, levels, starts=max(1, starts - 1))
    except FinRayError as exc:
        return error(str(exc))
    try:
        os.makedirs(args.out, exist_ok=True)
    except OSError as exc:
        return error(f"cannot write the report to {args.out}: {exc}")
    what = {"compliance": "Most compliant finger",
            "press-force-max": f"Firmest grasp (largest press force at {travel * 1e3:g} mm of travel)",
            "press-force-min": f"Gentlest finger (smallest press force at {travel * 1e3:g} mm of travel)",
            "peak-force-min": f"Lowest peak contact force at {travel * 1e3:g} mm of travel"}[objective]
    lines = [f"# {what} with maximum allowable force >= {args.min_allowable:g} N (gradient)", "",
             f"SLSQP with exact gradients for each of k in {list(ks)} x {list(conns)}: 6 iterations from the centre "
             f"of the box, then the choices within 25 % of the best go on, with {starts - 1} more starts; "
             + (f"compliance |d|/F [mm/N] at node {args.node} under {args.force:g} N; " if objective == "compliance" else
                f"press scene: frictionless rigid cylinder R = {radius * 1e3:g} mm at height {object_height * 1e3:g} mm "
                f"touching the contact side at travel 0, pushed {travel * 1e3:g} mm along +x (push force by the adjoint "
                f"of the converged contact system; piecewise smooth where the contact set changes); ")
             + f"{args.elems} elements per segment; {res.forward_solves} designs solved ({res.traces} arc-length traces) "
             f"in {res.time:.1f} s.", ""]
    if res.best is None:
        lines.append("No run reached a feasible design.")
    else:
        b = res.best
        extra = "" if objective == "compliance" else (
            f" (push force {b.press:.4f} N, point-force norm {b.peak:.4f} N, {b.n_contacts} contact points"
            + ("" if b.polished else ", contact points frozen: gradient not exact") + ")")
        lines += [f"**Optimum**: {describe(b)}: {objective} {_value_text(objective, b.value)}{extra}, compliance "
                  f"{b.compliance * 1e3:.2f} mm/N, maximum allowable force "
                  f"{b.allowable:.3f} N (node {b.allowable_node}, {b.allowable_kind}).", "",
                  "Active constraints: " + ("; ".join(b.active) if b.active else "none") + ".", "",
                  "## Convergence of the best run", "", f"| iteration | {objective} | max. violation | allowable [N] |",
                  "|---|---|---|---|"]
        lines += [f"| {i} | {_value_text(objective, h['objective'])} | {h['violation']:.2e} | {h['allowable']:.3f} |"
                  for i, h in enumerate(b.history)]
    lines += ["", "## Runs", "", f"| k | connection | {objective} | allowable [N] | kind | feasible | iterations | "
              "designs solved | message |", "|---|---|---|---|---|---|---|---|---|"]
    for r in res.runs:
        lines.append(f"| {r.n_crossbeams} | {r.connection} | {_value_text(objective, r.value)} | {r.allowable:.3f} | "
                     f"{r.allowable_kind} | {r.feasible} | {r.iterations} | {r.evaluations} | "
                     f"{r.message.splitlines()[0][:120]} |")
    if front:
        lines += ["", f"## Pareto front (epsilon-constraint: best {objective} with allowable force >= epsilon)", "",
                  f"| epsilon [N] | {objective} | allowable [N] | design |", "|---|---|---|---|"]
        for eps, fr in front:
            lines.append(f"| {eps:.3f} | " + ("no feasible run | | |" if fr is None else
                         f"{_value_text(objective, fr.value)} | {fr.allowable:.3f} | {describe(fr)} |"))
    path = os.path.join(args.out, "optimize.md")
    with open(path, "w") as fh:
        fh.write("\n".join(lines) + "\n")
    print("\n".join(lines[:7]))
    print(f"\nwrote {os.path.abspath(path)}")
    return 0
