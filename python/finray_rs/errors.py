"""Exceptions of finray_rs. The Rust core raises these by name (see rust/src/python)."""

from __future__ import annotations

__all__ = [
    "FinrayError",
    "ModelError",
    "GeometryError",
    "OptionsError",
    "MechanismError",
    "ConvergenceError",
    "CriticalPointError",
    "WorkLimitError",
    "ObservabilityError",
]


class FinrayError(Exception):
    """Base class of every finray_rs error."""


class ModelError(FinrayError, ValueError):
    """Invalid model or load data: NaN/inf, zero-length element, E/A/I <= 0, an index out of
    range, a repeated element, an array of the wrong shape. The message names the item."""


class GeometryError(ModelError):
    """An impossible generated geometry (e.g. a Fin-Ray rib that misses the back side)."""


class OptionsError(FinrayError, ValueError):
    """A solver option out of range."""


class MechanismError(FinrayError):
    """The constrained structure is singular: part of it can move without resistance.

    Attributes: ``node`` (int) and ``dof`` ("u", "w" or "theta"), a degree of freedom that is
    free to move.
    """

    def __init__(self, message: str, node: int = -1, dof: str = ""):
        super().__init__(message)
        self.node = node
        self.dof = dof


class ConvergenceError(FinrayError):
    """A load step could not converge even after cutting it down.

    Attribute ``solution``: a :class:`finray_rs.Solution` with every converged increment (at
    least the initial state), so nothing computed is lost.
    """

    def __init__(self, message: str, partial=None):
        super().__init__(message)
        from .solution import Solution

        self.solution = Solution._from_dict(partial) if isinstance(partial, dict) else partial


class CriticalPointError(ConvergenceError):
    """Load (or displacement) control crossed a critical point: the step that reached the
    requested load changed the number of negative tangent eigenvalues (a limit point or a
    bifurcation) or jumped off the path, even after cutting it down. The state past it is
    not returned; ``.solution`` keeps the converged path up to it. Use
    ``solve_arclength`` (and ``switch_branch``) to go on."""


class WorkLimitError(ConvergenceError):
    """A work limit was reached (stored states, total Newton iterations); ``.solution``
    keeps what converged."""


class ObservabilityError(FinrayError):
    """The observations cannot determine the unknown loads: fewer observed components than
    unknowns, an unknown the observed displacements do not depend on, or a rank-deficient /
    ill-conditioned least-squares problem (JᵀJ). The message names the unresolved unknowns."""
