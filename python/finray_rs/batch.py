"""Batch solves: many load cases or many models in one call, in parallel across cores.

Rust runs the solves on a rayon thread pool with the GIL released; each solve is exactly the
serial ``Model.solve`` (own buffers and numeric factorization, shared read-only pattern and
symbolic factorization, no threading inside a solve), so the results are bit-for-bit those of
one-by-one solves, whatever the thread count.
"""

from __future__ import annotations

from typing import Iterable, Sequence

import numpy as np

from . import _core
from ._validate import integer, load_array, load_scale, path_budget
from .errors import ModelError
from .model import LoadControlOptions, load_control_options
from .solution import Solution

__all__ = ["solve_batch", "solve_load_cases", "solve_designs"]


def _options(increments, adaptive, tol, tol_disp, max_iter, min_step, max_jump,
             threads) -> tuple[LoadControlOptions, int | None]:
    opts = load_control_options(
        increments=increments, adaptive=adaptive, tol=tol, tol_disp=tol_disp,
        max_iter=max_iter, min_step=min_step, max_jump=max_jump,
    )
    return opts, integer("threads", threads, maximum=4096, allow_none=True)


def _loads_array(loads, n: int, k: int) -> np.ndarray:
    arr = load_array(f"load case {k}", loads)
    if arr.shape != (n, 3):
        raise ModelError(f"load case {k} must have shape ({n}, 3), got {arr.shape}")
    load_scale(f"load case {k}", arr)
    return arr


def _collect(results, return_exceptions: bool) -> list:
    out = []
    for r in results:
        if isinstance(r, BaseException):
            if not return_exceptions:
                raise r
            out.append(r)
        else:
            out.append(Solution._from_dict(r, converged=True))
    return out


def solve_load_cases(model, loads_list: Iterable, *, increments: int | None = 10,
                     adaptive: bool = True, tol: float = 1e-8, tol_disp: float = 1e-8,
                     max_iter: int = 30, min_step: float = 1e-6, max_jump: float = 3.0,
                     threads: int | None = None, return_exceptions: bool = False) -> list:
    """Solve one :class:`~finray_rs.Model` under many nodal load cases, in parallel.

    Args:
        model: a :class:`finray_rs.Model`.
        loads_list: iterable of (n, 3) nodal loads (fx [N], fy [N], M [N m]), one per case.
        increments, adaptive, tol, tol_disp, max_iter, min_step, max_jump: as ``Model.solve``.
        threads: worker threads (None: all cores, or ``RAYON_NUM_THREADS``).
        return_exceptions: False: raise the first failed case's exception (after all cases
            ran); True: put the exception object in that case's place.

    Returns:
        list of :class:`Solution` (k cases), equal bit for bit to ``model.solve(loads)`` each.
    """
    opts, threads = _options(increments, adaptive, tol, tol_disp, max_iter, min_step, max_jump, threads)
    arrs = [_loads_array(l, model.n_nodes, k) for k, l in enumerate(loads_list)]
    if not arrs:
        return []
    path_budget("increments", opts[0], model.n_dofs * len(arrs))
    return _collect(_core.solve_load_cases(model._core, arrs, *opts, threads), return_exceptions)


def solve_batch(models: Sequence, loads_list: Sequence, *, increments: int | None = 10,
                adaptive: bool = True, tol: float = 1e-8, tol_disp: float = 1e-8,
                max_iter: int = 30, min_step: float = 1e-6, max_jump: float = 3.0,
                threads: int | None = None, return_exceptions: bool = False) -> list:
    """Solve many (model, loads) pairs in parallel (e.g. a design study).

    Args:
        models: k :class:`finray_rs.Model` (or :class:`finray_rs.FinRay`, its ``.model`` is used).
        loads_list: k arrays (n_i, 3), the nodal loads of each model.
        Other arguments as :func:`solve_load_cases`.

    Returns:
        list of k :class:`Solution`, each equal bit for bit to ``models[i].solve(loads_list[i])``.
    """
    models = [getattr(m, "model", m) for m in models]
    loads_list = list(loads_list)
    if len(models) != len(loads_list):
        raise ModelError(f"{len(models)} models but {len(loads_list)} load arrays: give one per model")
    opts, threads = _options(increments, adaptive, tol, tol_disp, max_iter, min_step, max_jump, threads)
    arrs = [_loads_array(l, m.n_nodes, k) for k, (m, l) in enumerate(zip(models, loads_list))]
    if not arrs:
        return []
    path_budget("increments", opts[0], sum(m.n_dofs for m in models))
    return _collect(_core.solve_models([m._core for m in models], arrs, *opts, threads),
                    return_exceptions)


def solve_designs(fingers: Sequence, node: int, force: float, **options) -> list:
    """Solve each :class:`finray_rs.FinRay` design with ``force`` [N] at contact junction
    ``node``, in parallel. Options as :func:`solve_batch`. Returns a list of :class:`Solution`."""
    return solve_batch([f.model for f in fingers], [f.point_load(node, force) for f in fingers],
                       **options)
