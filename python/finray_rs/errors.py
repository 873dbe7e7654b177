"""Exceptions of finray_rs. The Rust core raises these by name (see rust/src/python).

Every error the library raises on purpose derives from :class:`FinRayError` (as ``requests``
has ``RequestException``), so ``except finray_rs.FinRayError`` catches the library's errors
and nothing else::

    FinRayError
    ├── ModelError (also ValueError)      bad model / load data
    │   ├── GeometryError                 an impossible generated geometry
    │   └── SceneError                    a bad scene file field (finray_rs.scene)
    ├── OptionsError (also ValueError)    a solver option of the wrong type or out of range
    ├── MechanismError                    the constrained structure is singular
    ├── ConvergenceError                  a step / fit did not converge (``.solution``)
    ├── ObservabilityError                the observations cannot determine the unknowns
    ├── NumericalRangeError (also ArithmeticError)  a finite input whose result overflows
    └── PoorFitError                      a force estimate far outside the noise (chi-square)

``FinrayError`` is the old spelling of :class:`FinRayError` (the same class).
"""

from __future__ import annotations

__all__ = [
    "FinRayError",
    "FinrayError",
    "FinRayWarning",
    "ModelError",
    "GeometryError",
    "SceneError",
    "OptionsError",
    "MechanismError",
    "ConvergenceError",
    "CriticalPointError",
    "WorkLimitError",
    "ObservabilityError",
    "ContactError",
    "MissingDependencyError",
    "ResultFileError",
    "NumericalRangeError",
    "PoorFitError",
    "PoorFitWarning",
]


class FinRayError(Exception):
    """Base class of every finray_rs error."""


#: The old spelling, kept so ``except finray_rs.FinrayError`` keeps working.
FinrayError = FinRayError


class FinRayWarning(UserWarning):
    """Base class of the warnings finray_rs issues."""


class UnitsWarning(FinRayWarning):
    """A geometry far larger than a gripper finger (metres expected: a finger given in
    millimetres is 1000 times too large and bends like a 72 m tower)."""


class ModelError(FinRayError, ValueError):
    """Invalid model or load data: NaN/inf, zero-length element, E/A/I <= 0, an index out of
    range, a repeated element, an array of the wrong shape, a value of the wrong type. The
    message names the item."""


class GeometryError(ModelError):
    """An impossible generated geometry (e.g. a Fin-Ray rib that misses the back side)."""


class SceneError(ModelError):
    """A scene file is unreadable (not UTF-8, invalid TOML/JSON, nested too deep) or a field
    is missing, of the wrong type, out of range or unknown. The message names the field."""


class OptionsError(FinRayError, ValueError):
    """A solver option of the wrong type or out of range (the message names the option)."""


class MechanismError(FinRayError):
    """The constrained structure is singular: part of it can move without resistance.

    Attributes: ``node`` (int) and ``dof`` ("u", "w" or "theta"), a degree of freedom that is
    free to move.
    """

    def __init__(self, message: str, node: int = -1, dof: str = ""):
        super().__init__(message)
        self.node = node
        self.dof = dof


class ConvergenceError(FinRayError):
    """A load step (or a force-estimate fit) could not converge even after cutting it down.

    Attribute ``solution``: a :class:`finray_rs.Solution` with every converged increment (at
    least the initial state), so nothing computed is lost. For
    :class:`finray_rs.ForceEstimator` it holds the state the fit started from (the previous
    estimate's equilibrium, or the undeformed state after a reset) as its one state.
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


class ObservabilityError(FinRayError):
    """The observations cannot determine the unknown loads: fewer observed components than
    unknowns, an unknown the observed displacements do not depend on, or a rank-deficient /
    ill-conditioned least-squares problem (JᵀJ). The message names the unresolved unknowns."""


class ContactError(FinRayError):
    """A contact scene that cannot be solved as given: a body overlapping the finger at the
    start (the message names the element and the depth), or a body pressing on a supported
    point. Attribute ``solution``: the :class:`finray_rs.contact.ContactSolution` converged so
    far (None when nothing was solved)."""

    def __init__(self, message: str, solution=None):
        super().__init__(message)
        self.solution = solution


class NumericalRangeError(FinRayError, ArithmeticError):
    """Finite input whose result is not representable in float64 (inf/NaN): e.g. an
    element-level evaluation at a state of magnitude 1e300. The message names the quantity
    and the first offending item."""


class PoorFitError(FinRayError):
    """A force estimate whose misfit is far above the stated observation noise.

    Raised by :class:`finray_rs.ForceEstimator` (with a known ``sigma``) when the chi-square
    test of the residuals, chi2 = SSR / sigma² with 2·n_obs − n_params degrees of freedom,
    gives a p-value below the estimator's ``min_p_value`` (default 1e-6): the model cannot
    explain the observations at that noise level (wrong units, wrong load location, a
    contact the model does not have, or a sigma far too small).

    Attribute ``estimate``: the :class:`finray_rs.sensing.ForceEstimate` (or
    ``ForceEstimateSequence``) that failed the test, with its ``chi2`` and ``p_value``.
    """

    def __init__(self, message: str, estimate=None):
        super().__init__(message)
        self.estimate = estimate


class PoorFitWarning(FinRayWarning):
    """Issued instead of :class:`PoorFitError` by a ForceEstimator with ``poor_fit="warn"``."""


class MissingDependencyError(FinRayError, ImportError):
    """An optional dependency is not installed (e.g. matplotlib for figures: install
    ``finray_rs[plot]``). The message says what to install."""


class ResultFileError(FinRayError, ValueError):
    """A saved-results file that cannot be read or written: not a finray_rs file, a newer
    schema version, or an unknown file extension."""
