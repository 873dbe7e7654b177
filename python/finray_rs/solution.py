"""The result of a solve: the converged equilibrium path as numpy arrays."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Solution"]


@dataclass(frozen=True)
class Solution:
    """A converged equilibrium path.

    Attributes (n nodes, k converged states; SI units):
        load_factors: (k,) load factor of each state, the first 0.0 (undeformed; for
            :meth:`Model.switch_branch` the bifurcation's); on success of load control the
            last is 1.0 (the full load).
        states: (k, n, 3) per state and node (u [m], w [m], theta [rad]).
        iterations: (k,) Newton iterations of each state (0 for the initial state).
        residuals: (k,) relative residual at convergence of each state (the achieved
            ``||R_free|| / scale``, scale as in :meth:`Model.solve`'s ``tol``).
        residual_bounds: (k,) the relative bound each state's residual was accepted under,
            ``residuals <= residual_bounds`` elementwise: ``tol``, or, for a state accepted at
            its float64 round-off floor, ``min(4 eps (f_ro + |lambda| ||F||) / scale, cap)``
            with ``cap = max(0.1, 4 eps cond_1(K))`` (docs/design.md "The round-off rule");
            0 for the unloaded initial state, NaN where not recorded.
        extended_precision: the tangent was assembled and factorized in double-double
            (very fine meshes, docs/design.md "Double-double tangents").
        negative_eigenvalues: (k,) number of negative eigenvalues of the constrained tangent
            at each state (0 = stable; -1 = not computed there).
        reactions: (n, 3) force/moment each support exerts on the structure at the last state
            (zero at free dofs): applied loads + reactions sum to zero.
        nodes: (n, 2) undeformed node coordinates [m].
        n_iterations, n_factorizations, n_cuts: totals of the solve.
        critical_points: tuple of :class:`finray_rs.stability.CriticalPoint` located on the
            path, in path order (arc-length and displacement control; empty for load control).
        path_length: (k,) cumulative path length at each state (arc length: weighted norm,
            translations / model size and rotations; displacement control: |controlled
            displacement| travelled [m or rad]); None for load control.
        stop_reason: why a traced path ended ("max_load_factor", "min_load_factor",
            "target", "max_displacement", "max_steps", "max_path_length",
            "critical_points"); None for load control.
    """

    load_factors: np.ndarray
    states: np.ndarray
    iterations: np.ndarray
    residuals: np.ndarray
    negative_eigenvalues: np.ndarray
    reactions: np.ndarray
    nodes: np.ndarray
    n_iterations: int
    n_factorizations: int
    n_cuts: int
    converged: bool = True
    critical_points: tuple = ()
    path_length: np.ndarray | None = None
    stop_reason: str | None = None
    residual_bounds: np.ndarray | None = None
    extended_precision: bool = False

    @classmethod
    def _from_dict(cls, d: dict, converged: bool = False):
        from .stability import CriticalPoint

        states = d["states"]
        return cls(
            load_factors=d["load_factors"],
            states=states,
            iterations=d["iterations"],
            residuals=d["residuals"],
            negative_eigenvalues=d["negative_eigenvalues"],
            reactions=d["reactions"],
            nodes=d["nodes"],
            n_iterations=int(d["n_iterations"]),
            n_factorizations=int(d["n_factorizations"]),
            n_cuts=int(d["n_cuts"]),
            converged=converged,
            critical_points=tuple(
                CriticalPoint._from_dict(c) for c in d.get("critical_points", ())
            ),
            path_length=d.get("path_length"),
            stop_reason=d.get("stop"),
            residual_bounds=d.get("residual_bounds"),
            extended_precision=bool(d.get("extended_precision", False)),
        )

    @property
    def displacements(self) -> np.ndarray:
        """(n, 3) the last converged state (u [m], w [m], theta [rad])."""
        return self.states[-1]

    @property
    def positions(self) -> np.ndarray:
        """(n, 2) deformed node coordinates [m] of the last state."""
        return self.nodes + self.states[-1][:, :2]

    @property
    def stable(self) -> bool:
        """True when the tangent at the last state is positive definite."""
        return int(self.negative_eigenvalues[-1]) == 0

    def displacement(self, node: int) -> float:
        """Displacement magnitude sqrt(u² + w²) [m] of a node in the last state."""
        u, w = self.states[-1][node, :2]
        return float(np.hypot(u, w))

    def curve(self, node: int, dof="u") -> tuple[np.ndarray, np.ndarray]:
        """Load factor (k,) and one displacement (k,) of ``node`` along the path.

        ``dof``: "u" or 0 [m], "w" or 1 [m], "theta" or 2 [rad], or "magnitude"
        (sqrt(u² + w²) [m]). Times the reference load, the load factor is the force."""
        states = np.asarray(self.states)
        if dof == "magnitude":
            values = np.hypot(states[:, node, 0], states[:, node, 1])
        else:
            j = {"u": 0, "w": 1, "theta": 2}.get(dof, dof)
            if j not in (0, 1, 2):
                from .errors import OptionsError

                raise OptionsError(f'dof must be "u", "w", "theta", 0, 1, 2 or "magnitude", got {dof!r}')
            values = states[:, node, j]
        return np.asarray(self.load_factors, dtype=float).copy(), np.array(values, dtype=float)

    def _summary(self) -> dict:
        states = np.asarray(self.states)
        d = np.hypot(states[-1, :, 0], states[-1, :, 1])
        i = int(np.argmax(d)) if d.size else 0
        lf = np.asarray(self.load_factors, dtype=float)
        return {
            "states": int(states.shape[0]),
            "nodes": int(states.shape[1]),
            "load_factor": f"{lf[0]:g} → {lf[-1]:g}" if lf.size else "none",
            "converged": bool(self.converged),
            "stable": self.stable if len(self.negative_eigenvalues) else None,
            "newton_iterations": int(self.n_iterations),
            "max_displacement": f"{d[i] * 1e3:.4g} mm at node {i}" if d.size else "-",
            "critical_points": ", ".join(f"{c.kind} at λ = {c.load_factor:.6g}" for c in self.critical_points)
            or "none",
            "stop_reason": self.stop_reason,
        }

    def __repr__(self) -> str:
        s = self._summary()
        stop = "" if s["stop_reason"] is None else f", stop {s['stop_reason']!r}"
        return (f"Solution({s['states']} states × {s['nodes']} nodes, load factor {s['load_factor']}, "
                f"{'converged' if s['converged'] else 'NOT converged'}, "
                f"{'stable' if s['stable'] else 'unstable'} at the end, {s['newton_iterations']} Newton iterations, "
                f"max |d| {s['max_displacement']}, critical points: {s['critical_points']}{stop})")

    def _repr_html_(self) -> str:
        import html

        rows = "".join(f"<tr><th style='text-align:left'>{html.escape(k.replace('_', ' '))}</th>"
                       f"<td style='text-align:left'>{html.escape(str(v))}</td></tr>"
                       for k, v in self._summary().items() if v is not None)
        return f"<table><caption>finray_rs.Solution</caption>{rows}</table>"

    def save(self, path, model=None):
        """Write every state, the reactions, counts and critical points (and ``model``, if
        given) to ``path`` (``.npz`` or ``.json``); read back with
        :func:`finray_rs.load_solution`. See :mod:`finray_rs.solution_io`."""
        from .solution_io import save_solution

        return save_solution(self, path, model)

    def plot(self, model, **options):
        """Draw ``model`` undeformed and deformed by this solution: :func:`finray_rs.plot_frame.plot`."""
        from .plot_frame import plot

        return plot(model, self, **options)
