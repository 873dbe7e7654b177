"""finray_rs: co-rotational beam models of compliant (Fin-Ray) grippers, computed in Rust.

Force -> deformation: build a :class:`Model` (any planar frame) or a :class:`FinRay` finger,
then ``solve`` it under loads to get the large-deformation equilibrium path as numpy arrays.
"""

from ._version import __version__
from .errors import (
    ContactError,
    MissingDependencyError,
    ResultFileError,
    ConvergenceError,
    FinRayError,
    FinRayWarning,
    CriticalPointError,
    FinrayError,
    GeometryError,
    MechanismError,
    ModelError,
    NumericalRangeError,
    ObservabilityError,
    OptionsError,
    PoorFitError,
    PoorFitWarning,
    UnitsWarning,
    SceneError,
    WorkLimitError,
)
from .batch import solve_batch, solve_designs, solve_load_cases
from .finray import FinRay
from .joints import JointFinRay
from .model import SUPPORT_TYPES, Model
from .solution import Solution
from .solution_io import load_solution
from .plot_frame import plot
from .sensing import ForceEstimator, solve_prescribed
from .contact_sensing import ContactForceEstimator
from .cli import main
from .stability import CriticalPoint, MaxAllowableForce
from . import contact
from .selfcontact import SelfContactError

__all__ = [
    "__version__",
    "Model",
    "Solution",
    "load_solution",
    "plot",
    "CriticalPoint",
    "MaxAllowableForce",
    "FinRay",
    "JointFinRay",
    "solve_batch",
    "solve_load_cases",
    "solve_designs",
    "SUPPORT_TYPES",
    "FinRayError",
    "FinrayError",
    "FinRayWarning",
    "ModelError",
    "SceneError",
    "NumericalRangeError",
    "PoorFitError",
    "PoorFitWarning",
    "UnitsWarning",
    "GeometryError",
    "OptionsError",
    "MechanismError",
    "ConvergenceError",
    "CriticalPointError",
    "WorkLimitError",
    "ObservabilityError",
    "ContactError",
    "MissingDependencyError",
    "ResultFileError",
    "SelfContactError",
    "contact",
    "ForceEstimator",
    "ContactForceEstimator",
    "solve_prescribed",
    "main",
]
