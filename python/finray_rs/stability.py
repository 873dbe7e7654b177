"""Path following past limit points: arc-length and displacement control, critical points and
the maximum allowable force of a Fin-Ray finger (docs/scenes.md section 1).

The numerics run in Rust (rust/src/control/{arclength,displacement,critical,branch}.rs); this
module normalises arguments and wraps the results. Use it through :meth:`Model.solve_arclength`,
:meth:`Model.solve_displacement`, :meth:`Model.switch_branch` and
:meth:`FinRay.max_allowable_force`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import _core
from ._validate import MAX_LOAD, boolean, integer, number, path_budget
from .errors import ConvergenceError, ModelError, OptionsError
from .solution import Solution

__all__ = ["CriticalPoint", "MaxAllowableForce", "DOF_NAMES"]

#: names of a node's dofs, in order
DOF_NAMES = ("u", "w", "theta")


@dataclass(frozen=True)
class CriticalPoint:
    """A located critical point of an equilibrium path (the tangent is singular there).

    Attributes (n nodes; SI units):
        kind: "limit" (the load factor has an extremum on the path: snap-through follows
            under load control) or "bifurcation" (the path crosses another branch; the
            buckling mode is orthogonal to the load).
        load_factor: the load factor there; times the reference load = the critical load.
        state: (n, 3) (u [m], w [m], theta [rad]) there.
        mode: (n, 3) buckling mode (null vector of the constrained tangent, zero at fixed
            dofs), scaled so its largest component (translations divided by the model size,
            rotations) is +1.
        eigenvalue: eigenvalue of the tangent closest to zero at the located point (the
            location tolerance; tangent units).
        load_alignment: |mode . F| / (|mode| |F|), about 0 at a bifurcation.
        negative_before, negative_after: negative tangent eigenvalues either side.
        step: index of the path state just before the critical point.
        loads, distributed: the reference loads ((n, 3) nodal, (m, 2) or None distributed) of
            the trace that found the point: :meth:`Model.switch_branch` uses them by default.
    """

    kind: str
    load_factor: float
    state: np.ndarray
    mode: np.ndarray
    eigenvalue: float
    load_alignment: float
    negative_before: int
    negative_after: int
    step: int
    loads: np.ndarray | None = field(default=None, repr=False, compare=False)
    distributed: np.ndarray | None = field(default=None, repr=False, compare=False)

    @classmethod
    def _from_dict(cls, d: dict) -> "CriticalPoint":
        return cls(
            kind=str(d["kind"]),
            load_factor=float(d["load_factor"]),
            state=d["state"],
            mode=d["mode"],
            eigenvalue=float(d["eigenvalue"]),
            load_alignment=float(d["load_alignment"]),
            negative_before=int(d["negative_before"]),
            negative_after=int(d["negative_after"]),
            step=int(d["step"]),
            loads=d.get("loads"),
            distributed=d.get("distributed"),
        )


@dataclass(frozen=True)
class MaxAllowableForce:
    """The maximum allowable force of a loaded node (docs/scenes.md section 1): the smallest force
    on the path at which the constrained tangent stops being positive definite.

    Attributes:
        force: the force [N] (``math.inf`` when no critical point was met up to ``max_force``
            or the displacement limit).
        kind: "limit" or "bifurcation"; "self-contact" when two members of the finger touch
            (or a node passes below the base) before any critical point, the force then being
            the largest force without it (to 1e-8 relative); None when none was found.
        node: the loaded node index.
        displacement: (2,) (u, w) [m] of the loaded node at the critical point (NaN if none).
        magnitude: sqrt(u² + w²) [m] there.
        critical_point: the :class:`CriticalPoint` (None if none, or for "self-contact").
        solution: the traced path (force = load factor times ``reference_force``).
        self_contact: the :class:`finray_rs.selfcontact.SelfContact` met first (its state
            index is on ``solution``), or None.
    """

    force: float
    kind: str | None
    node: int
    displacement: np.ndarray
    magnitude: float
    critical_point: CriticalPoint | None
    solution: Solution
    self_contact: Any = None

    @property
    def found(self) -> bool:
        """True when a critical point (or a self-contact) was found."""
        return self.critical_point is not None or self.kind == "self-contact"


def _record_loads(d: dict, loads, distributed) -> dict:
    """Attach the reference loads to the trace dict's critical points (read-only copies)."""
    for c in d.get("critical_points", ()):
        c["loads"] = _frozen(loads)
        c["distributed"] = None if distributed is None or len(distributed) == 0 else _frozen(distributed)
    return d


def _frozen(a):
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def _solution(d: dict, loads, distributed) -> Solution:
    return Solution._from_dict(_record_loads(d, loads, distributed), converged=True)


def _raise_with_trace(err: ConvergenceError, loads, distributed):
    partial = getattr(err, "_partial_trace", None)
    if isinstance(partial, dict):
        err.solution = Solution._from_dict(_record_loads(partial, loads, distributed), converged=False)
    raise err


def _opt_int(name, v, minimum=1, allow_none=False):
    return integer(name, v, minimum=minimum, allow_none=allow_none)


def _float(name, v):
    """A number (inf allowed: some options are limits that default to inf; ranges in Rust)."""
    return number(name, v, allow_inf=True)


def _dof_index(model, node, dof) -> int:
    n = model.n_nodes
    if isinstance(node, bool) or not isinstance(node, (int, np.integer)) or not 0 <= node < n:
        raise ModelError(f"node must be an int in 0..{n - 1}, got {node!r}")
    if isinstance(dof, str):
        if dof not in DOF_NAMES:
            raise ModelError(f"dof must be one of {DOF_NAMES} or 0, 1, 2, got {dof!r}")
        k = DOF_NAMES.index(dof)
    elif isinstance(dof, (int, np.integer)) and not isinstance(dof, bool) and 0 <= dof <= 2:
        k = int(dof)
    else:
        raise ModelError(f"dof must be one of {DOF_NAMES} or 0, 1, 2, got {dof!r}")
    return 3 * int(node) + k


def _arc_options(
    model,
    *,
    arc_length=None,
    initial_load_step=0.1,
    psi=0.0,
    max_steps=500,
    max_load_factor=1.0,
    min_load_factor=-math.inf,
    max_path_length=math.inf,
    max_displacement=None,
    max_critical_points=None,
    detect_critical=True,
    locate_critical=True,
    bifurcation_tol=1e-5,
    target_iterations=6,
    min_arc_ratio=1e-6,
    max_arc_ratio=100.0,
    max_arc_length=0.05,
    tol=1e-8,
    tol_disp=1e-8,
    max_iter=30,
) -> Any:  # the _core._ArcOptions dict
    """The arc-length options (documented at :meth:`finray_rs.Model.solve_arclength`) as the
    dict the Rust core takes; types checked here, ranges in Rust."""
    watch = None
    if max_displacement is not None:
        try:
            node, dof, limit = max_displacement
        except (TypeError, ValueError):
            raise OptionsError("max_displacement must be (node, dof, limit)") from None
        watch = (_dof_index(model, node, dof), _float("max_displacement limit", limit))
    return dict(
        arc_length=None if arc_length is None else _float("arc_length", arc_length),
        initial_load_step=_float("initial_load_step", initial_load_step),
        psi=number("psi", psi, nonnegative=True, maximum=MAX_LOAD),  # psi² overflows beyond ~1e154
        max_steps=path_budget("max_steps", _opt_int("max_steps", max_steps), model.n_dofs),
        max_load_factor=_float("max_load_factor", max_load_factor),
        min_load_factor=_float("min_load_factor", min_load_factor),
        max_path_length=_float("max_path_length", max_path_length),
        watch=watch,
        max_critical=_opt_int("max_critical_points", max_critical_points, allow_none=True),
        detect=boolean("detect_critical", detect_critical),
        locate=boolean("locate_critical", locate_critical),
        bifurcation_tol=_float("bifurcation_tol", bifurcation_tol),
        target_iterations=_opt_int("target_iterations", target_iterations),
        min_arc_ratio=_float("min_arc_ratio", min_arc_ratio),
        max_arc_ratio=_float("max_arc_ratio", max_arc_ratio),
        max_arc_length=_float("max_arc_length", max_arc_length),
        tol=_float("tol", tol),
        tol_disp=_float("tol_disp", tol_disp),
        max_iter=_opt_int("max_iter", max_iter),
    )


def solve_arclength(model, loads=None, *, distributed=None, **options) -> Solution:
    """See :meth:`finray_rs.Model.solve_arclength`."""
    loads_arr, dist = model._load_arrays(loads, distributed)
    opts = _arc_options(model, **options)
    try:
        d = _core.solve_arclength(model._core, loads_arr, dist, opts)
    except ConvergenceError as e:
        _raise_with_trace(e, loads_arr, dist)
    return _solution(d, loads_arr, dist)


def switch_branch(
    model,
    critical_point,
    loads=None,
    *,
    distributed=None,
    direction=1,
    amplitude=0.01,
    max_load_factor=math.inf,
    **options,
) -> Solution:
    """See :meth:`finray_rs.Model.switch_branch`."""
    if not isinstance(critical_point, CriticalPoint):
        raise ModelError(
            "critical_point must be a CriticalPoint (from Solution.critical_points of "
            f"solve_arclength or solve_displacement), got {type(critical_point).__name__}"
        )
    if "initial_load_step" in options:
        raise OptionsError(
            "initial_load_step does not apply to switch_branch: the first step is set by "
            "amplitude (or arc_length)"
        )
    cp = critical_point
    n = model.n_nodes
    arrays = []
    for name in ("state", "mode"):
        a = np.ascontiguousarray(getattr(cp, name), dtype=float)
        if a.shape != (n, 3):
            raise ModelError(
                f"the critical point's {name} has shape {a.shape}, this model needs ({n}, 3): "
                "a point of another model?"
            )
        arrays.append(a)
    if loads is None and distributed is None:
        if cp.loads is None:
            raise ModelError("this critical point does not record its loads: pass loads (and distributed)")
        loads, distributed = cp.loads, cp.distributed
    loads_arr, dist = model._load_arrays(loads, distributed)
    opts = _arc_options(model, max_load_factor=max_load_factor, **options)
    try:
        d = _core.switch_branch(
            model._core, loads_arr, dist, str(cp.kind), _float("load_factor", cp.load_factor),
            arrays[0], arrays[1], _float("direction", direction), _float("amplitude", amplitude), opts,
        )
    except ConvergenceError as e:
        _raise_with_trace(e, loads_arr, dist)
    return _solution(d, loads_arr, dist)


def solve_displacement(
    model,
    node,
    dof,
    target,
    loads=None,
    *,
    distributed=None,
    increments=10,
    adaptive=True,
    min_step=1e-6,
    max_load_factor=None,
    max_critical_points=None,
    detect_critical=True,
    locate_critical=True,
    bifurcation_tol=1e-5,
    tol=1e-8,
    tol_disp=1e-8,
    max_iter=30,
) -> Solution:
    """See :meth:`finray_rs.Model.solve_displacement`."""
    loads_arr, dist = model._load_arrays(loads, distributed)
    g = _dof_index(model, node, dof)
    try:
        d = _core.solve_displacement(
            model._core, loads_arr, dist, g, _float("target", target),
            path_budget("increments", _opt_int("increments", increments), model.n_dofs),
            boolean("adaptive", adaptive), _float("min_step", min_step),
            None if max_load_factor is None else _float("max_load_factor", max_load_factor),
            _opt_int("max_critical_points", max_critical_points, allow_none=True),
            boolean("detect_critical", detect_critical), boolean("locate_critical", locate_critical),
            _float("bifurcation_tol", bifurcation_tol),
            _float("tol", tol), _float("tol_disp", tol_disp), _opt_int("max_iter", max_iter),
        )
    except ConvergenceError as e:
        _raise_with_trace(e, loads_arr, dist)
    return _solution(d, loads_arr, dist)


def max_allowable_force(
    finray,
    i,
    *,
    reference_force=1.0,
    max_force=100.0,
    max_displacement=None,
    continue_past=False,
    initial_force_step=None,
    max_steps=500,
    **options,
) -> MaxAllowableForce:
    """See :meth:`finray_rs.FinRay.max_allowable_force`."""
    ref = number("reference_force", reference_force, positive=True, maximum=MAX_LOAD)
    fmax = number("max_force", max_force, positive=True, maximum=MAX_LOAD)
    node = finray.node(i)
    limit = finray.height if max_displacement is None else _float("max_displacement", max_displacement)
    step = 0.1 * ref if initial_force_step is None else number("initial_force_step", initial_force_step, positive=True)
    sol = solve_arclength(
        finray.model,
        finray.point_load(i, ref),
        initial_load_step=step / ref,
        max_load_factor=fmax / ref,
        max_displacement=(node, "u", limit),
        max_critical_points=None if continue_past else 1,
        max_steps=max_steps,
        **options,
    )
    hit, hi = _self_contact_before(finray, sol)
    if hit is not None:
        lam, state = _bisect_self_contact(finray, i, ref, sol, hit.state, hi)
        uw = np.array(state[node, :2])
        return MaxAllowableForce(lam * ref, "self-contact", node, uw, float(np.hypot(*uw)), None, sol, hit)
    if not sol.critical_points:
        return MaxAllowableForce(math.inf, None, node, np.full(2, np.nan), math.nan, None, sol)
    cp = sol.critical_points[0]
    uw = np.array(cp.state[node, :2])
    return MaxAllowableForce(cp.load_factor * ref, cp.kind, node, uw, float(np.hypot(*uw)), cp, sol)


def _self_contact_before(finray, sol):
    """The first self-contact on the traced path before its first critical point, or None;
    returned with the load factor that bounds it from above (the first touching state's, or
    the critical point's when both lie in the same step). Before the first critical point
    the load factor rises along the path."""
    from .selfcontact import first_self_contact

    hit = first_self_contact(finray, sol.states)
    if hit is None or hit.state == 0:
        return hit, None if hit is None else float(sol.load_factors[0])
    cp = sol.critical_points[0] if sol.critical_points else None
    if cp is not None and cp.step == hit.state - 1:
        # the step that reaches the first touching state also passes the critical point:
        # the members touch first if they already touch at the critical point (e.g. the
        # -10° design at C3: touching at ~4.9 N, limit 5.13 N in the same arc-length step)
        if first_self_contact(finray, cp.state[None]) is None:
            return None, None
        return hit, float(cp.load_factor)
    if cp is not None and sol.load_factors[hit.state] > cp.load_factor:
        return None, None
    if np.any(np.diff(sol.load_factors[: hit.state + 1]) <= 0):
        return None, None  # past a turning point already: the critical point comes first
    if np.any(np.asarray(sol.negative_eigenvalues[: hit.state + 1]) != 0):
        return None, None  # the tangent lost definiteness first
    return hit, float(sol.load_factors[hit.state])


def _bisect_self_contact(finray, i, ref, sol, k, hi, rtol=1e-8):
    """The largest load factor in (λ_{k-1}, hi] whose equilibrium (load control from the
    unloaded state) has no self-contact, by bisection; returns (λ, state)."""
    from .selfcontact import first_self_contact

    if k == 0:
        return 0.0, sol.states[0]  # the unloaded finger already touches itself
    lo = float(sol.load_factors[k - 1])
    state = sol.states[k - 1]
    loads = finray.point_load(i, ref)
    while hi - lo > rtol * hi:
        mid = 0.5 * (lo + hi)
        try:
            u = finray.model.solve(loads * mid).displacements
        except ConvergenceError:
            # load control cannot reach mid (a critical point it resolves finer than the
            # traced path): keep the bracket's lower end, a force verified on the path
            break
        if first_self_contact(finray, u[None]) is None:
            lo, state = mid, u
        else:
            hi = mid
    return lo, state
