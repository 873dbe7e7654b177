"""Type stubs of the Rust extension finray_rs._core (thin bindings; see finray_rs.Model)."""

from typing import Any, Optional, TypedDict, final

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

__all__ = [
    "Model",
    "build_finray",
    "solve_arclength",
    "solve_displacement",
    "switch_branch",
    "solve_load_cases",
    "solve_models",
    "profile_iteration",
    "__version__",
    "ForceEstimator",
    "ContactEstimator",
    "solve_prescribed",
    "solve_contact",
    "self_contact",
    "finray_design_evaluate",
    "model_design_evaluate",
    "finray_press_evaluate",
    "model_press_evaluate",
]

__version__: str

@final
class Model:
    """A validated frame: pattern and symbolic factorization built once (rust/src/model.rs)."""

    def __new__(
        cls,
        nodes: npt.NDArray[np.float64],  # (n, 2) [m]
        elements: npt.NDArray[np.int64],  # (m, 2)
        e: npt.NDArray[np.float64],  # (m,) [Pa]
        area: npt.NDArray[np.float64],  # (m,) [m^2]
        inertia: npt.NDArray[np.float64],  # (m,) [m^4]
        fixed: npt.NDArray[np.bool_],  # (n, 3)
        releases: npt.NDArray[np.bool_],  # (m, 2)
        shear: Optional[npt.NDArray[np.float64]] = None,  # (m,) kappa G A [N], None = Euler-Bernoulli
    ) -> "Model": ...
    @property
    def n_nodes(self) -> int: ...
    @property
    def n_elements(self) -> int: ...
    @property
    def n_dofs(self) -> int: ...
    @property
    def n_free_dofs(self) -> int: ...
    @property
    def nnz(self) -> tuple[int, int]:
        """(entries of the tangent's upper triangle, entries of its LDLᵀ factor)."""
    @property
    def size(self) -> float:
        """Bounding-box diagonal of the nodes [m]."""
    def solve_load(
        self,
        loads: npt.NDArray[np.float64],  # (n, 3)
        distributed: npt.NDArray[np.float64],  # (m, 2) or (0, 2)
        increments: Optional[int],
        adaptive: bool,
        tol: float,
        tol_disp: float,
        max_iter: int,
        min_step: float,
        max_jump: float,
    ) -> dict[str, Any]:
        """Load control; a dict with states (k, n, 3), nodes (n, 2), load_factors (k,),
        iterations (k,), residuals (k,), negative_eigenvalues (k,), reactions (n, 3),
        n_iterations, n_factorizations, n_cuts."""
    def internal_force(self, state: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]: ...
    def tangent_dense(self, state: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]: ...
    def element_energy(self, state: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]: ...
    def local_forces(self, state: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]: ...

def build_finray(params: dict[str, Any]) -> dict[str, Any]:
    """Fin-Ray mesh (rust/src/finray.rs): nodes, elements, releases, member, E, A, I,
    contact_junctions, back_junctions, clamped, tip, width, top_angle."""

# -- deformation -> force (rust/src/python/sensing.rs; documented API: finray_rs.sensing) --

def solve_prescribed(
    model: Model,
    dofs: list[int],  # global dofs 3*node + (0 u, 1 w, 2 theta)
    values: list[float],  # [m or rad], one per dof
    loads: npt.NDArray[np.float64],  # (n, 3), scaled with the prescribed values
    increments: Optional[int],
    adaptive: bool,
    tol: float,
    tol_disp: float,
    max_iter: int,
    min_step: float,
    max_jump: float,
) -> dict[str, Any]:
    """Prescribed-displacement solve: the solve_load dict plus forces (k, p) [N or N m], the
    force each prescribed dof's constraint exerts per converged state."""

@final
class ForceEstimator:
    """Force estimator (rust/src/inverse.rs); keeps the last estimate as the warm start."""

    def __new__(
        cls,
        model: Model,
        observed: list[int],  # nodes whose (u, w) are observed
        load_nodes: Optional[list[int]],  # known load nodes, or
        candidates: Optional[list[int]],  # candidate nodes of one load (location unknown)
        direction: Optional[tuple[float, float]],  # known force direction, or None: (fx, fy)
        moment: bool,
        tol: float,
        rcond: float,
        max_iter: int,
        locate_iter: int,
        newton_tol: float,
    ) -> "ForceEstimator": ...
    @property
    def n_params(self) -> int: ...
    def reset(self) -> None: ...
    def estimate(self, observed: npt.NDArray[np.float64]) -> dict[str, Any]:
        """observed (n_obs, 2) [m] -> params (np,), param_dofs (np,), unit_covariance (np, np)
        = (JᵀJ)⁻¹ [N²/m²], jacobian (2 n_obs, np) [m/N], residuals (n_obs, 2) [m], state (n, 3),
        candidate, candidate_costs (n_c,) [m²], iterations, newton_iterations, factorizations,
        negative_eigenvalues, rcond."""
    def estimate_sequence(self, frames: npt.NDArray[np.float64]) -> dict[str, Any]:
        """frames (k, n_obs, 2) [m] -> the estimate fields stacked over frames (states (k, n, 3))
        plus times (k,) [s] per frame, measured in Rust."""
@final
class ContactEstimator:
    """Force sensing through contact (rust/src/contact/sensing.rs); keeps the last estimate as
    the warm start and the cold path for cold starts."""

    def __new__(
        cls,
        model: Model,
        elements: list[int],  # surface elements, in order along the skin
        sides: npt.NDArray[np.float64],
        offsets: npt.NDArray[np.float64],
        body: tuple[str, list[float], npt.NDArray[np.float64], list[float], list[float], float],
        markers: list[int],  # nodes whose (u, w) are observed
        estimate_radius: bool,
        thickness: Optional[npt.NDArray[np.float64]],  # per element: self-contact check, or None
        base: Optional[float],
        max_travel: float,
        cold_steps: int,
        max_iter: int,
        tol: float,
        noise_tol: float,
        rcond: float,
        newton_tol: float,
        tol_gap: float,
        skin_tol: float,
        max_jump: float,
    ) -> "ContactEstimator": ...
    @property
    def n_params(self) -> int: ...
    def reset(self) -> None: ...
    def warm_state(self) -> Optional[npt.NDArray[np.float64]]: ...
    def estimate(self, observed: npt.NDArray[np.float64]) -> dict[str, Any]:
        """observed (n_markers, 2) [m] -> params (np,), unit_covariance (np, np), jacobian
        (2 n_markers, np), residuals (n_markers, 2) [m], state (n, 3), force (2,) [N],
        force_jacobian (2, np), n_contacts, iterations, newton_iterations, forward_solves,
        factorizations, negative_eigenvalues, equilibrium_residual, penetration, rcond,
        cold_start, polished."""
    def estimate_sequence(self, frames: npt.NDArray[np.float64]) -> dict[str, Any]:
        """frames (k, n_markers, 2) [m] -> the estimate fields stacked over the frames done,
        times (k,) [s] per frame (measured in Rust) and failed: None or (frame, exception)."""
    def forward(self, params: list[float]) -> dict[str, Any]:
        """params (travel[, radius]) [m] -> params, state (n, 3), force (2,), dstate (np, n, 3),
        dforce (np, 2), n_contacts, polished, penetration."""
class _ArcOptions(TypedDict):
    """Arc-length options (finray_rs.stability._arc_options builds them); a typing-only name."""
    arc_length: float | None
    initial_load_step: float
    psi: float
    max_steps: int
    max_load_factor: float
    min_load_factor: float
    max_path_length: float
    watch: tuple[int, float] | None
    max_critical: int | None
    detect: bool
    locate: bool
    bifurcation_tol: float
    target_iterations: int
    min_arc_ratio: float
    max_arc_ratio: float
    max_arc_length: float
    tol: float
    tol_disp: float
    max_iter: int

def solve_arclength(
    model: Model, loads: NDArray[np.float64], distributed: NDArray[np.float64],
    options: _ArcOptions,
) -> dict[str, Any]:
    """Arc-length trace; the dict of Model.solve_load plus "critical_points" (list of dicts:
    kind, load_factor, state (n, 3), mode (n, 3), eigenvalue, load_alignment,
    negative_before, negative_after, step), "path_length" (k,) and "stop" (str)."""

def switch_branch(
    model: Model, loads: NDArray[np.float64], distributed: NDArray[np.float64],
    kind: str, load_factor: float, state: NDArray[np.float64], mode: NDArray[np.float64],
    direction: float, amplitude: float, options: _ArcOptions,
) -> dict[str, Any]:
    """Branch switching at a bifurcation (rust/src/control/branch.rs): the critical point's
    kind ("bifurcation"), load factor, state (n, 3) and mode (n, 3); direction +1/-1; the
    first step's mode amplitude. Dict as solve_arclength, state 0 the bifurcation state."""

def solve_displacement(
    model: Model, loads: NDArray[np.float64], distributed: NDArray[np.float64],
    dof: int, target: float, increments: int, adaptive: bool, min_step: float,
    max_load_factor: float | None, max_critical: int | None, detect: bool, locate: bool,
    bifurcation_tol: float, tol: float, tol_disp: float, max_iter: int,
) -> dict[str, Any]:
    """Displacement-controlled trace of global dof `dof` (3 node + 0/1/2); dict as
    solve_arclength."""

def solve_load_cases(
    model: Model, loads: list[NDArray[np.float64]], increments: int | None, adaptive: bool,
    tol: float, tol_disp: float, max_iter: int, min_step: float, max_jump: float,
    threads: int | None = None,
) -> list[Any]:
    """Load-control solves of one model under many (n, 3) load cases, in parallel with the
    GIL released (rust/src/batch.rs); per case the dict of Model.solve_load or the error."""

def solve_models(
    models: list[Model], loads: list[NDArray[np.float64]], increments: int | None,
    adaptive: bool, tol: float, tol_disp: float, max_iter: int, min_step: float,
    max_jump: float, threads: int | None = None,
) -> list[Any]:
    """As solve_load_cases, one load case per model (design sweeps)."""

def profile_iteration(
    model: Model, state: NDArray[np.float64], loads: NDArray[np.float64], repeats: int = 50,
) -> dict[str, float]:
    """Median and minimum times [s] of one element sweep, one numeric refactorization, one
    triangular solve and one residual at a state ("sweep", "refactor", "trisolve",
    "residual", each also "_min"; "regular": the tangent factorized) for benchmarks."""

def solve_contact(
    model: Model, elements: list[int], sides: NDArray[np.float64], offsets: NDArray[np.float64],
    bodies: list[tuple[str, list[float], NDArray[np.float64], list[float], list[float], float,
                       tuple[list[float], list[float]] | None]],
    travel: float, steps: int, tol: float, tol_disp: float, max_iter: int, tol_gap: float,
    skin_tol: float, min_step: float, max_states: int,
    thickness: NDArray[np.float64] | None = None, base: float | None = None,
    max_jump: float = 20.0, prescribed: list[tuple[int, float]] = ...,
    start: NDArray[np.float64] | None = None, start_nodes: NDArray[np.float64] | None = None,
    start_points: NDArray[np.float64] | None = None, stop_at_slip: float = 0.0,
) -> tuple[dict[str, Any], tuple[str, str] | None]:
    """Contact solve with friction, free bodies and moving supports (rust/src/contact): the
    path dict and, for a failed solve, (kind, message) with kind "contact", "self-contact",
    "convergence", "input" or "options"; see finray_rs.contact.solve_contact."""

def self_contact(
    model: Model, states: NDArray[np.float64], thickness: NDArray[np.float64],
    base: float | None = None,
) -> tuple[int, str, int, int, int, float, float] | None:
    """The first of states (k, n, 3) in self-contact: (state, kind, element a, element b,
    node, distance [m], allowed [m]), or None."""

def finray_design_evaluate(
    params: dict[str, Any], values: dict[str, Any], variables: list[str], load_node: int,
    force: float, critical_nodes: list[int], max_force: float = 100.0,
    critical_tol: float = 1e-12, full_jacobian: bool = True,
) -> dict[str, Any]:
    """A Fin-Ray design (rust/src/sensitivity) with exact gradients over ``variables``
    (h_contact, h_back, h_rib<j>, y_rib<j>, top_angle, inclination; SI): "compliance" [m/N]
    at contact junction ``load_node`` under ``force`` [N] and its "compliance_gradient"
    (nv,), "displacement" (3,) and (with ``full_jacobian``: three adjoint solves instead of one)
    "displacement_jacobian" (3, nv), "volume" [m^3] and its
    gradient, "critical": per junction of ``critical_nodes`` a dict (found, force [N],
    kind, gradient (nv,), symmetry_breaking (nv,), self_contact: None or a dict (force [N],
    gradient (nv,), kind "members"/"below-base") when members touch before the critical point;
    at a bifurcation also located_force, refined, refinement_iterations), "nodes" (n, 2) [m],
    "width" [m], and the times [s] "time_solve", "time_adjoint" (of which
    "time_adjoint_factorization"), "time_critical"; see finray_rs.gradient_opt."""

def finray_press_evaluate(
    params: dict[str, Any], values: dict[str, Any], variables: list[str], travel: float,
    radius: float = 0.010, height: float | None = None, clearance: float = 0.0,
    max_step: float = 1e-3, q: float = 8.0, tol: float = 1e-12,
) -> dict[str, Any]:
    """The press force of a Fin-Ray design (rust/src/sensitivity/contact.rs) with exact
    gradients over ``variables``: a frictionless rigid cylinder of ``radius`` [m] at ``height``
    [m] (default C2), starting at x = -h_contact/2 - radius - ``clearance``, pushed by ``travel``
    [m] along +x. "force" (2,) on the finger [N] and "force_jacobian" (2, nv), "push" [N] and
    "push_gradient" (nv,), "peak" (the q-norm of the point forces [N], None for q = 0) and
    "peak_gradient", "max_point_force", "n_contacts", "active_elements"/"active_nodes"/
    "active_xi"/"active_lambda" (per contact point), "polished", "gap_residual",
    "equilibrium_residual", "penetration", "state" (3n,), "newton_iterations",
    "forward_solves", "time_solve", "time_adjoint" [s]."""

def model_press_evaluate(
    model: Model, names: list[str], dx: NDArray[np.float64], dea: NDArray[np.float64],
    dei: NDArray[np.float64], dga: NDArray[np.float64], travel: float, height: float,
    radius: float = 0.010, clearance: float = 0.0, max_step: float = 1e-3, q: float = 8.0,
    tol: float = 1e-12,
) -> dict[str, Any]:
    """:func:`finray_press_evaluate` on any finger model with the design fields dx (nv, n, 2),
    dea, dei, dga (nv, m) (e.g. finray_rs.joint_design.joint_fields of JointFinRay)."""

def model_design_evaluate(
    model: Model, names: list[str], dx: NDArray[np.float64], dea: NDArray[np.float64],
    dei: NDArray[np.float64], dga: NDArray[np.float64], load: NDArray[np.float64],
    node: int | None = None, critical: bool = False, max_load_factor: float = 100.0,
    watch: tuple[int, float] | None = None, critical_tol: float = 1e-12,
) -> dict[str, Any]:
    """Design sensitivities of any model for the design fields dx (nv, n, 2), dea, dei, dga
    (nv, m) under the dead ``load`` (n, 3): "displacement" (3,) of ``node`` and its
    "displacement_jacobian" (3, nv); with ``critical`` the first critical point's dict
    (found, force, located_force, kind, gradient (nv,), refined); see finray_rs.joint_design."""
