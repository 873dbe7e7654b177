"""`Model`: a planar frame of co-rotational beams, validated once, solved many times."""

from __future__ import annotations

from typing import Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _core
from ._validate import boolean, finite_result, index_array, integer, load_array, load_scale, number, path_budget, real_array
from .errors import ModelError
from .solution import Solution

__all__ = ["Model", "SUPPORT_TYPES"]

#: Named supports: which of (u, w, theta) they fix.
SUPPORT_TYPES = {
    "clamped": (True, True, True),
    "fixed": (True, True, True),
    "pinned": (True, True, False),
    "roller_x": (False, True, False),  # rolls along x: w fixed
    "roller_y": (True, False, False),  # rolls along y: u fixed
    "free": (False, False, False),
}

SupportSpec = Union[str, Sequence[bool]]


def _per_element(name: str, value, m: int) -> np.ndarray:
    arr = real_array(name, value)
    if arr.ndim == 0:
        return np.full(m, float(arr))
    if arr.shape != (m,):
        raise ModelError(f"{name} must be a scalar or have shape ({m},), got {arr.shape}")
    return np.ascontiguousarray(arr)


def _support_mask(supports, n: int) -> np.ndarray:
    if isinstance(supports, np.ndarray) and supports.dtype == bool:
        if supports.shape != (n, 3):
            raise ModelError(f"supports mask must have shape ({n}, 3), got {supports.shape}")
        return np.ascontiguousarray(supports)
    if not isinstance(supports, Mapping):
        raise ModelError("supports must be a dict {node: spec} or an (n, 3) bool array")
    mask = np.zeros((n, 3), dtype=bool)
    for node, spec in supports.items():
        if not isinstance(node, (int, np.integer)) or isinstance(node, bool):
            raise ModelError(f"support node must be an int, got {node!r}")
        if not 0 <= node < n:
            raise ModelError(f"support at node {node}, but there are only {n} nodes")
        if isinstance(spec, str):
            if spec not in SUPPORT_TYPES:
                raise ModelError(
                    f"unknown support {spec!r} at node {node}; use one of {sorted(SUPPORT_TYPES)}"
                    " or a tuple of 3 bools (u, w, theta fixed)"
                )
            mask[node] = SUPPORT_TYPES[spec]
        else:
            try:
                dofs = tuple(spec)
            except TypeError:
                raise ModelError(
                    f"support at node {node} must be a name or 3 bools (u, w, theta), got {spec!r}"
                ) from None
            if len(dofs) != 3 or not all(isinstance(d, (bool, np.bool_)) for d in dofs):
                raise ModelError(
                    f"support at node {node} must be a name or 3 bools (u, w, theta), got {spec!r}"
                )
            mask[node] = dofs
    return mask


LoadControlOptions = Tuple[Optional[int], bool, float, float, int, float, float]


def load_control_options(*, increments, adaptive, tol, tol_disp, max_iter, min_step,
                         max_jump) -> LoadControlOptions:
    """The load-control options of :meth:`Model.solve` checked for type (ranges are checked
    in Rust), as the positional tuple the core's solve bindings take after the loads:
    (increments, adaptive, tol, tol_disp, max_iter, min_step, max_jump)."""
    return (
        integer("increments", increments, allow_none=True),
        boolean("adaptive", adaptive),
        number("tol", tol, positive=True),
        number("tol_disp", tol_disp, positive=True),
        integer("max_iter", max_iter),
        number("min_step", min_step, positive=True),
        number("max_jump", max_jump, positive=True, allow_inf=True),
    )


class Model:
    """A planar frame of 2-D co-rotational Euler-Bernoulli beams (paper eqs. 1-19).

    Args:
        nodes: (n, 2) node coordinates [m].
        elements: (m, 2) int, the two node indices of each element.
        E: Young's modulus [Pa], scalar or (m,).
        A: cross-section area [m^2], scalar or (m,).
        I: second moment of area [m^4], scalar or (m,).
        supports: {node: spec}, spec one of "clamped" (u, w, theta fixed), "pinned" (u, w),
            "roller_x" (rolls along x: w fixed), "roller_y" (rolls along y: u fixed), or a
            tuple of 3 bools (u, w, theta fixed?); or an (n, 3) bool array.
        releases: optional (m, 2) bool, a moment release (hinge) at the element's first /
            second node. A node whose every element end is released has no rotational
            stiffness: its rotation is dropped from the system and reported as the first
            incident element end's.
        shear: optional shear rigidity κ·G·A [N], scalar or (m,): the elements become
            shear-deformable (Timoshenko local bending law, Φ = 12EI/(κGA·L0²)); None or
            inf = Euler-Bernoulli (the default).

    The sparse pattern and the symbolic factorization are computed once, here. Raises
    :class:`ModelError` naming the bad item (NaN, zero length, E/A/I <= 0, index out of
    range, repeated element, shape).
    """

    def __init__(self, nodes, elements, *, E, A, I, supports, releases=None, shear=None):
        nodes = real_array("nodes", nodes)
        if nodes.ndim != 2 or nodes.shape[1] != 2:
            raise ModelError(f"nodes must have shape (n, 2), got {nodes.shape}")
        elements_arr = index_array("elements", elements, len(nodes))
        if elements_arr.ndim != 2 or elements_arr.shape[1] != 2:
            raise ModelError(f"elements must have shape (m, 2), got {elements_arr.shape}")
        n, m = len(nodes), len(elements_arr)
        if releases is None:
            rel = np.zeros((m, 2), dtype=bool)
        else:
            try:
                rel = np.asarray(releases)
            except (TypeError, ValueError) as e:
                raise ModelError(f"releases must be a bool array of shape ({m}, 2), got {releases!r:.60}: {e}") from None
            if rel.shape != (m, 2) or rel.dtype != bool:
                raise ModelError(f"releases must be a bool array of shape ({m}, 2), got {rel.dtype} {rel.shape}")
            rel = np.ascontiguousarray(rel)
        self._sections = {
            "E": _per_element("E", E, m).copy(),
            "A": _per_element("A", A, m).copy(),
            "I": _per_element("I", I, m).copy(),
            "shear": None if shear is None else _per_element("shear", shear, m).copy(),
        }
        self._core = _core.Model(
            nodes,
            elements_arr,
            self._sections["E"],
            self._sections["A"],
            self._sections["I"],
            _support_mask(supports, n),
            rel,
            self._sections["shear"],
        )
        self._nodes = nodes
        self._elements = elements_arr
        self._fixed = _support_mask(supports, n)
        self._releases = rel

    # -- description -------------------------------------------------------------------
    @property
    def n_nodes(self) -> int:
        return self._core.n_nodes

    @property
    def n_elements(self) -> int:
        return self._core.n_elements

    @property
    def n_dofs(self) -> int:
        """3 per node."""
        return self._core.n_dofs

    @property
    def n_free_dofs(self) -> int:
        """Dofs left after supports and dropped rotations are eliminated."""
        return self._core.n_free_dofs

    @property
    def nodes(self) -> np.ndarray:
        """(n, 2) undeformed coordinates [m] (a copy)."""
        return self._nodes.copy()

    @property
    def elements(self) -> np.ndarray:
        """(m, 2) int connectivity (a copy)."""
        return self._elements.copy()

    @property
    def fixed(self) -> np.ndarray:
        """(n, 3) bool: which (u, w, theta) are fixed by supports (a copy)."""
        return self._fixed.copy()

    @property
    def releases(self) -> np.ndarray:
        """(m, 2) bool moment releases (a copy)."""
        return self._releases.copy()

    # -- solving -----------------------------------------------------------------------
    def solve(
        self,
        loads=None,
        *,
        distributed=None,
        increments: int | None = 10,
        adaptive: bool = True,
        tol: float = 1e-8,
        tol_disp: float = 1e-8,
        max_iter: int = 30,
        min_step: float = 1e-6,
        max_jump: float = 3.0,
    ) -> Solution:
        """Large-deformation equilibrium under dead loads, by load control (Algorithm 3).

        Args:
            loads: (n, 3) nodal (fx [N], fy [N], moment [N m]); default none.
            distributed: (m, 2) (qx, qy) [N/m] per unit undeformed length, dead, lumped
                q·L0/2 to each end node; default none.
            increments: the load goes 0 -> 1 in this many equal steps (the largest step and
                the output grid). None: adaptive, starting with the full load in one step.
            adaptive: cut a failed step in half (down to ``min_step`` of the total) and
                regrow steps after fast convergence (never beyond 1/increments).
            tol: relative residual, ||R|| <= tol * max(||lambda F||, ||reactions||) (the
                load at the current step, so a cut step is judged like a fresh solve). A
                residual at its float64 floor, ||R|| <= 4 eps (sum_e f_e^2)^(1/2) + 4 eps
                |lambda| ||F|| with f_e the element's round-off scale (its forces plus
                EA/L0·|u| and 6 EI/L0·(|theta| + |u|/L0)), is accepted even above ``tol``
                (very stiff members, fine meshes) once Newton stops improving it, never a
                relative residual above max(0.1, 4 eps cond_1(K)) (the conditioning cap,
                docs/design.md "The round-off rule"). The residual reached is in
                ``Solution.residuals``, the bound it was accepted under (``tol`` or its
                round-off bound) in ``Solution.residual_bounds``.
            tol_disp: the next Newton correction (translations / model size, rotations in
                rad) must be below this too.
            max_iter: Newton iterations per step before the step counts as failed.
            min_step: smallest step, fraction of the total load, or of the load that
                moves the undeformed structure by its own size in a linear analysis
                when that is smaller (so a huge load, e.g. PL²/EI = 1e6, is cut down to
                steps Newton can take instead of failing at 1e-6 of it).
            max_jump: a converged step that moved more than this multiple of its tangent
                predictor is rejected and cut (guards against jumping across a limit point).

        Returns:
            :class:`Solution` with every converged increment.

        Raises:
            ConvergenceError: a step failed even after cutting (``.solution`` keeps the
                converged increments); its message gives the residual history of the last
                attempt, the negative eigenvalue count and whether the tangent is nearly
                singular (a limit point) there.
            CriticalPointError: (a ConvergenceError) a step crossed a critical point: the
                tangent's negative eigenvalue count changed (also inside Newton's iterates,
                a snap), or the step jumped; cutting did not avoid it. No state beyond it is
                returned. A fixed step (``adaptive=False``) whose tangent predictor exceeds 1
                (translations / model size, or rad) raises ConvergenceError.
            WorkLimitError: (a ConvergenceError) more than 100,000 stored states
                (e.g. ``increments=10**9``) or 1,000,000 Newton iterations.
            KeyboardInterrupt: Ctrl-C is honoured within about 0.1 s.
            MechanismError: the undeformed structure is singular.
            ModelError, OptionsError: bad loads or options.
        """
        loads_arr, dist = self._load_arrays(loads, distributed)
        opts = load_control_options(
            increments=increments, adaptive=adaptive, tol=tol, tol_disp=tol_disp,
            max_iter=max_iter, min_step=min_step, max_jump=max_jump,
        )
        path_budget("increments", opts[0], self.n_dofs)
        d = self._core.solve_load(loads_arr, dist, *opts)
        return Solution._from_dict(d, converged=True)

    def _load_arrays(self, loads, distributed):
        """Validated (n, 3) nodal loads and (m, 2) or (0, 2) distributed loads."""
        n, m = self.n_nodes, self.n_elements
        loads_arr = np.zeros((n, 3)) if loads is None else load_array("loads", loads)
        if loads_arr.shape != (n, 3):
            raise ModelError(f"loads must have shape ({n}, 3), got {loads_arr.shape}")
        dist = np.zeros((0, 2)) if distributed is None else load_array("distributed", distributed)
        if distributed is not None and dist.shape != (m, 2):
            raise ModelError(f"distributed must have shape ({m}, 2), got {dist.shape}")
        load_scale("loads", loads_arr, dist)
        return loads_arr, dist

    def solve_arclength(self, loads=None, **options) -> Solution:
        """Trace the equilibrium path F_int(u) = lambda F by arc length (Crisfield).

        Passes limit points, snap-through and snap-back; the load factor is an unknown and
        may fall, go negative and rise again. Critical points (where the constrained tangent
        turns singular: its number of negative eigenvalues, counted from the LDL^T pivots,
        changes) are located and classified on the way.

        Args:
            loads: (n, 3) reference nodal loads (fx [N], fy [N], moment [N m]); the path is
                lambda times these.
            distributed: (m, 2) reference distributed loads [N/m] (see :meth:`solve`).
            arc_length: first arc length, in the weighted norm (translations / model size,
                rotations in rad; no units). None: the one whose first step is
                ``initial_load_step`` on the linear response.
            initial_load_step: first load-factor step when ``arc_length`` is None (0.1).
            psi: load weight of the constraint, 0 = cylindrical (default), 1 = spherical with
                the load as heavy as the initial linear response.
            max_steps: step limit (500).
            max_load_factor: stop on reaching it, landing exactly on it (1.0).
            min_load_factor: stop when the load factor falls below it (-inf).
            max_path_length: stop when the path length exceeds it (inf).
            max_displacement: (node, dof, limit): stop when |that dof| >= limit; dof is
                "u", "w", "theta" or 0, 1, 2.
            max_critical_points: stop after this many critical points (None: never).
            detect_critical, locate_critical: count negative pivots and report critical
                points / refine their location (both True).
            bifurcation_tol: mode-load alignment below which an inconclusive critical point
                counts as a bifurcation (1e-5).
            target_iterations: Newton iterations per step the arc length adapts to (6).
            min_arc_ratio, max_arc_ratio: arc-length bounds as multiples of the first
                (1e-6, 100).
            max_arc_length: the arc length may always grow to this, whatever the first
                (weighted norm; 0.05: steps of 5 % of the model size or 0.05 rad), so a
                structure whose first response is tiny (axial, before buckling) does not
                crawl along its post-buckling path; 0: only ``max_arc_ratio`` applies.
            tol, tol_disp, max_iter: Newton tolerances as in :meth:`solve`; the residual is
                relative to max(|lambda|, largest |lambda| so far) ||F|| and the reactions, so
                it does not collapse where lambda passes through zero.

        Returns:
            :class:`Solution` with every converged step, ``critical_points``,
            ``path_length`` and ``stop_reason``.

        Raises:
            ConvergenceError: a step failed even at the smallest arc length (``.solution``
                keeps the converged path and its critical points).
            MechanismError, ModelError, OptionsError: as :meth:`solve`; also a reference
                load that is zero at every free dof.
        """
        from .stability import solve_arclength

        return solve_arclength(self, loads, **options)

    def switch_branch(self, critical_point, loads=None, *, direction: int = 1, **options) -> Solution:
        """Switch to the secondary branch at a bifurcation and follow it by arc length.

        From the located bifurcation (state u_c, load factor lambda_c, buckling mode phi of a
        :class:`finray_rs.stability.CriticalPoint`), the first step goes along
        ``direction * phi`` with the mode's component, made orthogonal to the primary path's
        tangent, held fixed and the load factor free (eigenvector injection, Wagner &
        Wriggers 1988); then the ordinary arc-length loop continues along the new branch,
        detecting its critical points. Meant for symmetric (pitchfork) bifurcations, whose
        primary tangent is K^-1 F with the mode removed; an asymmetric bifurcation in a
        model with any compliance usually shows up as a limit point, which is refused.

        Args:
            critical_point: a point of kind "bifurcation" from ``Solution.critical_points``
                of :meth:`solve_arclength` or :meth:`solve_displacement` of this model.
            loads: (n, 3) reference nodal loads [N, N, N m]; default (with ``distributed``
                also None): the loads of the trace that found the point. Must be the loads
                the point is an equilibrium of.
            distributed: (m, 2) reference distributed loads [N/m], as in :meth:`solve`.
            direction: +1 or -1, which way along the mode (normalised with its largest
                weighted component positive); -1 gives the mirror branch of a symmetric
                structure.
            amplitude: the first step's mode amplitude when ``arc_length`` is None: the
                state moves by ``amplitude * mode`` (mode of weighted max-norm 1: rotations
                in rad, translations / model size), default 0.01.
            arc_length: the first step's length in the weighted norm instead (no units);
                ``min_arc_ratio``/``max_arc_ratio`` refer to the first step either way.
            max_load_factor: stop (landing exactly) when the load factor reaches it; default
                inf. The bifurcation's load factor must lie between ``min_load_factor`` and
                it.
            other options: ``psi``, ``max_steps``, ``min_load_factor``, ``max_path_length``,
                ``max_displacement``, ``max_critical_points``, ``detect_critical``,
                ``locate_critical``, ``bifurcation_tol``, ``target_iterations``,
                ``min_arc_ratio``, ``max_arc_ratio``, ``max_arc_length``, ``tol``,
                ``tol_disp``, ``max_iter`` as in :meth:`solve_arclength`
                (``initial_load_step`` does not apply). Give a stop: a secondary branch may
                be a closed loop (shallow arches).

        Returns:
            :class:`Solution` of the secondary branch: state 0 is the bifurcation state at
            lambda_c (its negative-eigenvalue count is that of the nearly singular tangent
            there), then every converged step; ``critical_points`` (found on the new branch;
            they record the loads, so one can switch again), ``path_length``,
            ``stop_reason``.

        Raises:
            ModelError: the point is a limit point, not a CriticalPoint, of another model
                (state/mode shape, a fixed dof moving, not an equilibrium of this model
                under these loads, a mode that is not the tangent's null vector there), or
                has NaN.
            OptionsError: direction not +1/-1, amplitude <= 0, bad arc-length options, the
                bifurcation load factor outside [min_load_factor, max_load_factor].
            ConvergenceError: the first step failed (or fell back onto the primary branch)
                down to the smallest length, or the continuation failed later;
                ``.solution`` keeps what converged (at least the bifurcation state).
        """
        from .stability import switch_branch

        return switch_branch(self, critical_point, loads, direction=direction, **options)

    def solve_displacement(self, node: int, dof, target: float, loads=None, **options) -> Solution:
        """Trace the path with one dof prescribed from 0 to ``target``; the load factor of
        the reference ``loads`` is the unknown.

        Passes limit points of the load (the load may fall and rise again); it cannot pass a
        point where the controlled displacement itself turns back (snap-back in that dof):
        use :meth:`solve_arclength` there.

        Args:
            node, dof: the controlled dof ("u", "w", "theta" or 0, 1, 2); must be free.
            target: its final value [m or rad], non-zero.
            loads, distributed: the reference load pattern, as in :meth:`solve_arclength`.
            increments: equal steps to the target (10), the largest step and output grid.
            adaptive, min_step: cut failed steps (down to ``min_step`` of the target) and
                regrow them.
            max_load_factor: stop when |lambda| reaches it (None: never).
            other options: ``max_critical_points``, ``detect_critical``, ``locate_critical``,
                ``bifurcation_tol``, ``tol``, ``tol_disp``, ``max_iter`` as in
                :meth:`solve_arclength`.

        Returns:
            :class:`Solution`; its ``load_factors`` are the reaction of the controlled
            motion in units of the reference load.
        """
        from .stability import solve_displacement

        return solve_displacement(self, node, dof, target, loads, **options)

    def solve_many(self, loads_list, **options) -> list:
        """Solve under many (n, 3) load cases in parallel (GIL released); each result equals
        ``self.solve(loads)`` bit for bit. Options as :func:`finray_rs.batch.solve_load_cases`
        (``Model.solve``'s plus ``threads`` and ``return_exceptions``). Returns [Solution]."""
        from .batch import solve_load_cases

        return solve_load_cases(self, loads_list, **options)

    def solve_prescribed(self, prescribed, loads=None, **options):
        """Drive dofs to prescribed displacements {node: (u, w[, theta])} [m, rad] (None = free)
        and return the equilibrium with the forces that hold them: a
        :class:`finray_rs.sensing.PrescribedSolution`. See
        :func:`finray_rs.sensing.solve_prescribed` for the options and errors."""
        from .sensing import solve_prescribed

        return solve_prescribed(self, prescribed, loads, **options)

    # -- element-level access (tests, post-processing) ----------------------------------
    # Each raises ModelError for a state of the wrong shape or with NaN/inf, and
    # NumericalRangeError when a finite state is so large (|u| ~ 1e300) that the result
    # overflows float64: never an inf/NaN array.
    def _state(self, state) -> np.ndarray:
        s = real_array("state", state)
        if s.shape != (self.n_nodes, 3):
            raise ModelError(f"state must have shape ({self.n_nodes}, 3), got {s.shape}")
        return s

    def internal_force(self, state) -> np.ndarray:
        """(n, 3) global internal force (eq. 16) at a state (n, 3) of (u, w, theta)."""
        return finite_result("internal_force", self._core.internal_force(self._state(state)))

    def tangent_dense(self, state) -> np.ndarray:
        """(3n, 3n) unconstrained tangent stiffness (eq. 20) at a state, as a dense array.

        For tests and small models only: the solvers never form a dense matrix."""
        return finite_result("tangent_dense", self._core.tangent_dense(self._state(state)))

    def element_energy(self, state) -> np.ndarray:
        """(m,) strain energy [J] of each element at a state."""
        return finite_result("element_energy", self._core.element_energy(self._state(state)))

    def local_forces(self, state) -> np.ndarray:
        """(m, 3) local forces (N [N], M1 [N m], M2 [N m]) of each element at a state."""
        return finite_result("local_forces", self._core.local_forces(self._state(state)))

    def __reduce__(self):
        """Pickle as the constructor's arguments: the copy is rebuilt (validated, pattern and
        symbolic factorization computed again) and solves exactly like the original."""
        return (_rebuild_model, (self.description(),))

    def description(self) -> dict:
        """The constructor's arguments as arrays: ``nodes`` (n, 2), ``elements`` (m, 2),
        ``E``, ``A``, ``I``, ``shear`` (m,) or None, ``supports`` (n, 3) bool, ``releases``
        (m, 2) bool; ``Model(**d)`` rebuilds the model."""
        sec = self._sections
        return {"nodes": self._nodes.copy(), "elements": self._elements.copy(),
                "E": sec["E"].copy(), "A": sec["A"].copy(), "I": sec["I"].copy(),
                "shear": None if sec["shear"] is None else sec["shear"].copy(),
                "supports": self._fixed.copy(), "releases": self._releases.copy()}

    def plot(self, solution=None, **options):
        """Draw the frame (and a solution's deformed state): see :func:`finray_rs.plot_frame.plot`."""
        from .plot_frame import plot

        return plot(self, solution, **options)

    def __repr__(self) -> str:
        return f"Model(n_nodes={self.n_nodes}, n_elements={self.n_elements}, n_free_dofs={self.n_free_dofs})"


def _rebuild_model(description: dict) -> "Model":
    """Unpickle a :class:`Model` from :meth:`Model.description`."""
    return Model(**description)
