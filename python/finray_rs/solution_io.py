"""Save and load full results: every state of a :class:`Solution`, its reactions, iteration
counts, critical points and (optionally) the :class:`Model` it belongs to.

Two formats, chosen by the file suffix: ``.npz`` (numpy, compressed; exact) and ``.json``
(plain text; floats written with ``repr`` so they round-trip exactly). Both carry
``format = "finray_rs.Solution"`` and a ``schema_version`` (:data:`SCHEMA_VERSION`); a file of
a newer schema is refused with a clear error instead of being misread.
"""

from __future__ import annotations

from .errors import ResultFileError

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["SCHEMA_VERSION", "save_solution", "load_solution"]

SCHEMA_VERSION = 1
"""Version of the saved layout; raised when a field changes meaning or is removed."""

FORMAT = "finray_rs.Solution"

_ARRAYS = ("load_factors", "states", "iterations", "residuals", "negative_eigenvalues", "reactions", "nodes")
_INTS = ("n_iterations", "n_factorizations", "n_cuts")
_CP_ARRAYS = ("state", "mode")
_CP_SCALARS = ("kind", "load_factor", "eigenvalue", "load_alignment", "negative_before", "negative_after", "step")
_MODEL_KEYS = ("nodes", "elements", "E", "A", "I", "shear", "supports", "releases")


def _to_fields(sol, model=None) -> dict:
    """Flat ``{name: array or scalar}`` of a solution (and model)."""
    d: dict = {"format": FORMAT, "schema_version": SCHEMA_VERSION}
    for k in _ARRAYS:
        d[k] = np.asarray(getattr(sol, k))
    for k in _INTS:
        d[k] = int(getattr(sol, k))
    d["converged"] = bool(sol.converged)
    d["stop_reason"] = "" if sol.stop_reason is None else str(sol.stop_reason)
    if sol.path_length is not None:
        d["path_length"] = np.asarray(sol.path_length)
    d["n_critical_points"] = len(sol.critical_points)
    for j, cp in enumerate(sol.critical_points):
        for k in _CP_ARRAYS:
            d[f"cp{j}_{k}"] = np.asarray(getattr(cp, k))
        for k in _CP_SCALARS:
            d[f"cp{j}_{k}"] = getattr(cp, k)
        if cp.loads is not None:
            d[f"cp{j}_loads"] = np.asarray(cp.loads)
    if model is not None:
        m = model.model if hasattr(model, "model") and not hasattr(model, "description") else model
        for k, v in m.description().items():
            if v is not None:
                d[f"model_{k}"] = np.asarray(v)
    return d


def _from_fields(d: dict, path) -> tuple:
    from .model import Model
    from .solution import Solution
    from .stability import CriticalPoint

    fmt = str(d.get("format", ""))
    if fmt != FORMAT:
        raise ResultFileError(f"{path}: not a saved finray_rs Solution (format {fmt!r})")
    version = int(d["schema_version"])
    if version > SCHEMA_VERSION:
        raise ResultFileError(f"{path}: schema version {version} is newer than this finray_rs reads "
                         f"({SCHEMA_VERSION}); upgrade finray_rs")
    cps = []
    for j in range(int(d["n_critical_points"])):
        cps.append(CriticalPoint(
            kind=str(d[f"cp{j}_kind"]), load_factor=float(d[f"cp{j}_load_factor"]),
            state=np.asarray(d[f"cp{j}_state"], dtype=float), mode=np.asarray(d[f"cp{j}_mode"], dtype=float),
            eigenvalue=float(d[f"cp{j}_eigenvalue"]), load_alignment=float(d[f"cp{j}_load_alignment"]),
            negative_before=int(d[f"cp{j}_negative_before"]), negative_after=int(d[f"cp{j}_negative_after"]),
            step=int(d[f"cp{j}_step"]),
            loads=np.asarray(d[f"cp{j}_loads"], dtype=float) if f"cp{j}_loads" in d else None))
    stop = str(d["stop_reason"])
    arrays: dict[str, Any] = {k: np.asarray(d[k]) for k in _ARRAYS}
    counts: dict[str, Any] = {k: int(d[k]) for k in _INTS}
    sol = Solution(
        **arrays,
        **counts,
        converged=bool(d["converged"]),
        critical_points=tuple(cps),
        path_length=np.asarray(d["path_length"], dtype=float) if "path_length" in d else None,
        stop_reason=stop or None,
    )
    model = None
    if "model_nodes" in d:
        kw = {k: (np.asarray(d[f"model_{k}"]) if f"model_{k}" in d else None) for k in _MODEL_KEYS}
        model = Model(**kw)
    return sol, model


def _json_value(v):
    if isinstance(v, np.ndarray):
        return {"dtype": str(v.dtype), "shape": list(v.shape), "data": v.ravel().tolist()}
    if isinstance(v, np.generic):
        return v.item()
    return v


def _from_json_value(v):
    if isinstance(v, dict) and set(v) == {"dtype", "shape", "data"}:
        return np.asarray(v["data"], dtype=v["dtype"]).reshape(v["shape"])
    return v


def save_solution(solution, path, model=None) -> Path:
    """Write ``solution`` (every state, reactions, counts, critical points) to ``path``.

    Args:
        solution: a :class:`finray_rs.Solution`.
        path: ``*.npz`` (numpy) or ``*.json`` (text).
        model: optional :class:`finray_rs.Model` (or a finger: its ``.model``) stored with it.

    Returns the path written.
    """
    path = Path(os.fspath(path))
    fields = _to_fields(solution, model)
    if path.suffix == ".json":
        path.write_text(json.dumps({k: _json_value(v) for k, v in fields.items()}))
    elif path.suffix == ".npz":
        arrays: dict[str, Any] = {k: np.asarray(v) for k, v in fields.items()}
        np.savez_compressed(path, **arrays)
    else:
        raise ResultFileError(f"{path}: use a .npz or .json file name")
    return path


def load_solution(path, *, with_model: bool = False):
    """Read a file of :func:`save_solution`: the :class:`Solution`, or ``(Solution, Model or
    None)`` with ``with_model=True``. Raises ValueError for a file of another format or a
    newer schema."""
    path = Path(os.fspath(path))
    if path.suffix == ".json":
        d = {k: _from_json_value(v) for k, v in json.loads(path.read_text()).items()}
    else:
        with np.load(path, allow_pickle=False) as z:
            d = {k: (z[k].item() if z[k].ndim == 0 else z[k]) for k in z.files}
    sol, model = _from_fields(d, path)
    return (sol, model) if with_model else sol
