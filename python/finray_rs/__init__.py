"""finray_rs: co-rotational beam models of compliant (Fin-Ray) grippers, computed in Rust.

Force -> deformation: build a :class:`Model` (any planar frame) or a :class:`FinRay` finger,
then ``solve`` it under loads to get the large-deformation equilibrium path as numpy arrays.
"""

from ._core import __version__
from .errors import (
    ConvergenceError,
    CriticalPointError,
    FinrayError,
    GeometryError,
    MechanismError,
    ModelError,
    ObservabilityError,
    OptionsError,
    WorkLimitError,
)
from .batch import solve_batch, solve_designs, solve_load_cases
from .finray import FinRay
from .joints import JointFinRay
from .model import SUPPORT_TYPES, Model
from .solution import Solution
from .sensing import ForceEstimator, solve_prescribed
from .cli import main
from .stability import CriticalPoint, MaxAllowableForce

__all__ = [
    "__version__",
    "Model",
    "Solution",
    "CriticalPoint",
    "MaxAllowableForce",
    "FinRay",
    "JointFinRay",
    "solve_batch",
    "solve_load_cases",
    "solve_designs",
    "SUPPORT_TYPES",
    "FinrayError",
    "ModelError",
    "GeometryError",
    "OptionsError",
    "MechanismError",
    "ConvergenceError",
    "CriticalPointError",
    "WorkLimitError",
    "ObservabilityError",
    "ForceEstimator",
    "solve_prescribed",
    "main",
]
