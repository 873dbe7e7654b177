"""Type and size checks at the public API boundary, shared by every entry point.

Each checker takes the argument's public ``name`` and value and returns the value in the
form the Rust core takes (int, float, bool, contiguous numpy array), or raises the named
finray_rs error (:class:`OptionsError` for solver options, :class:`ModelError` for model and
load data by default) with a message of the form ``"<name> must be <what>, got <value>"``.

Strict on purpose: ``True`` is not an int, ``'1e-3'`` is not a number, ``'no'`` is not a
bool, a complex number is not a real one; an integral float (``10.0``) is an int. Counts
are bounded (:data:`MAX_COUNT`) so that an absurd count fails at once with a named error
instead of allocating until the process aborts.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from .errors import ModelError, OptionsError

__all__ = ["MAX_COUNT", "MAX_PATH_VALUES", "path_budget", "MAX_LOAD", "MIN_LOAD", "MAX_MESH_ELEMENTS", "integer", "number", "boolean", "real_array", "load_array", "load_scale", "index_array", "finite_result"]

#: Largest accepted count option (increments, max_iter, max_steps, ...): far above any
#: useful value, far below one that exhausts memory.
MAX_COUNT = 10**7

#: Largest number of stored path values (states × 3n dofs) a count option may ask for:
#: 2e8 float64 = 1.6 GB. ``increments`` / ``max_steps`` beyond this / (3n) are refused.
MAX_PATH_VALUES = 2 * 10**8

#: Largest accepted load magnitude [N, N m, N/m]: the solvers form squared norms of load
#: and internal-force vectors, which overflow float64 near 1e154; beyond 1e100 a load is a
#: units mistake, and arc length with a 1e160 N reference load ran for minutes.
MAX_LOAD = 1e100

#: Smallest accepted non-zero load magnitude [N, N m, N/m]: below it the solvers' scaling
#: with the load's norm breaks down (arc length ran to lambda = -4e90 at 1e-80 N and hung
#: at 1e-159 N, whose square underflows); a zero entry is always fine.
MIN_LOAD = 1e-50

#: Largest mesh a generated finger (FinRay, JointFinRay) may have, in elements (the Rust
#: core's cap of FinRay meshes).
MAX_MESH_ELEMENTS = 10**7


def _show(v) -> str:
    s = repr(v)
    return s if len(s) <= 60 else s[:57] + "..."


def integer(name: str, v, *, minimum: int = 1, maximum: int = MAX_COUNT, allow_none: bool = False, error=OptionsError):
    """``v`` as an int in [minimum, maximum] (or None when ``allow_none``).

    Accepts Python and numpy ints and integral finite floats; rejects bool, str, NaN, inf,
    non-integral numbers and anything else."""
    if v is None and allow_none:
        return None
    what = f"an int in [{minimum}, {maximum}]" + (" or None" if allow_none else "")
    if isinstance(v, (bool, np.bool_)):
        raise error(f"{name} must be {what}, got {v!r} (a bool)")
    if isinstance(v, (numbers.Integral, np.integer)):
        i = int(v)
    elif isinstance(v, (float, np.floating)) and math.isfinite(float(v)) and float(v).is_integer():
        i = int(v)
    else:
        raise error(f"{name} must be {what}, got {_show(v)}")
    if not minimum <= i <= maximum:
        raise error(f"{name} must be {what}, got {_show(v)}")
    return i


def number(
    name: str,
    v,
    *,
    allow_inf: bool = False,
    positive: bool = False,
    nonnegative: bool = False,
    allow_none: bool = False,
    maximum: float | None = None,
    error=OptionsError,
):
    """``v`` as a float: a real number (int or float, numpy ones too), never NaN; inf only
    with ``allow_inf``; > 0 with ``positive``, >= 0 with ``nonnegative``, |v| <= maximum."""
    if v is None and allow_none:
        return None
    kind = "a finite number" if not allow_inf else "a number"
    if positive:
        kind += " > 0"
    elif nonnegative:
        kind += " >= 0"
    if maximum is not None:
        kind += f" of magnitude <= {maximum:g}"
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, (numbers.Real, np.integer, np.floating)):
        raise error(f"{name} must be {kind}, got {_show(v)} ({type(v).__name__})")
    try:
        x = float(v)
    except OverflowError:
        digits = len(str(abs(int(v))))  # type: ignore[arg-type]  # an int too large for a float
        raise error(f"{name} must be {kind}, got an int of {digits} digits") from None
    if math.isnan(x) or (math.isinf(x) and not allow_inf):
        raise error(f"{name} must be {kind}, got {x}")
    if (positive and not x > 0) or (nonnegative and not x >= 0):
        raise error(f"{name} must be {kind}, got {x!r}")
    if maximum is not None and abs(x) > maximum:
        raise error(f"{name} must be {kind}, got {x!r}")
    return x


def boolean(name: str, v, *, error=OptionsError) -> bool:
    """``v`` as a bool: only True/False (numpy's too); 'no', 0, None are refused."""
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    raise error(f"{name} must be True or False, got {_show(v)}")


def real_array(name: str, v, *, error=ModelError) -> np.ndarray:
    """``v`` as a contiguous float64 array (any shape): refuses strings, None, complex and
    other non-real entries with a named error (NaN/inf and shapes are checked by the caller
    or the core, which name the item)."""
    if v is None:
        raise error(f"{name} must be a number or an array of numbers, got None")
    try:
        raw = np.asarray(v)
    except (TypeError, ValueError) as e:
        raise error(f"{name} must be a number or an array of numbers (not ragged), got {_show(v)}: {e}") from None
    if raw.dtype == object:
        bad = next((x for x in raw.ravel() if not isinstance(x, (numbers.Real, np.number)) or isinstance(x, complex)), None)
        if bad is not None or raw.size == 0:
            raise error(f"{name} must hold real numbers, got {_show(bad)} ({type(bad).__name__})")
    elif raw.dtype.kind not in "biuf":
        raise error(f"{name} must hold real numbers, got {_show(v)} (dtype {raw.dtype})")
    try:
        out = np.asarray(raw, dtype=float)
        return np.ascontiguousarray(out) if out.ndim else out
    except (TypeError, ValueError, OverflowError) as e:
        raise error(f"{name} must hold real numbers, got {_show(v)}: {e}") from None


def index_array(name: str, v, n: int, *, error=ModelError) -> np.ndarray:
    """``v`` as a contiguous int64 array of indices in 0..n-1 (any shape).

    Integral floats are accepted; the message names the first bad entry (its position and
    value) for a non-integer, non-finite, negative or too large index."""
    if v is None:
        raise error(f"{name} must be an array of node indices, got None")
    try:
        raw = np.asarray(v)
    except (TypeError, ValueError) as e:
        raise error(f"{name} must be an array of node indices (not ragged), got {_show(v)}: {e}") from None
    if raw.dtype.kind == "b":
        raise error(f"{name} must hold integer node indices, got bools")
    if raw.dtype.kind not in "iuf" and raw.dtype != object:
        raise error(f"{name} must hold integer node indices, got {_show(v)} (dtype {raw.dtype})")
    def where(pos) -> str:
        return f"{name}[{', '.join(map(str, pos))}]" if raw.ndim else name

    if raw.dtype == object:
        for pos in np.ndindex(raw.shape):
            x = raw[pos]
            if isinstance(x, (bool, np.bool_)) or not isinstance(x, (numbers.Real, np.number)):
                raise error(f"{where(pos)} must be an integer node index, got {_show(x)} ({type(x).__name__})")
        try:
            raw = raw.astype(float)
        except (TypeError, ValueError, OverflowError):
            raise error(f"{name} must hold integer node indices, got {_show(v)}") from None
    if raw.dtype.kind == "f":
        bad = ~(np.isfinite(raw) & (np.mod(raw, 1) == 0))
        if bad.any():
            pos = tuple(int(i) for i in np.argwhere(bad)[0]) if raw.ndim else ()
            raise error(f"{where(pos)} must be an integer node index, got {float(raw[pos])!r}")
    out_of_range = (raw < 0) | (raw >= n)
    if out_of_range.any():
        pos = tuple(int(i) for i in np.argwhere(out_of_range)[0]) if raw.ndim else ()
        x = raw[pos]
        shown = f"{int(x)}" if float(x).is_integer() and abs(float(x)) < 1e15 else f"{float(x):g}"
        raise error(f"{where(pos)}: node {shown} does not exist (the nodes are 0..{n - 1})")
    return np.ascontiguousarray(raw, dtype=np.int64) if raw.size else np.zeros(raw.shape, dtype=np.int64)


def finite_result(name: str, a: np.ndarray, *, hint: str = "") -> np.ndarray:
    """``a`` unchanged if every entry is finite, else :class:`NumericalRangeError` naming the
    first non-finite entry (element-level results at states too large for float64)."""
    from .errors import NumericalRangeError

    arr = np.asarray(a)
    if np.all(np.isfinite(arr)):
        return a
    pos = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
    raise NumericalRangeError(
        f"{name}[{', '.join(map(str, pos))}] = {arr[pos]} is not finite: the state is too large "
        f"for float64 arithmetic{hint}"
    )


def load_array(name: str, v, *, error=ModelError) -> np.ndarray:
    """:func:`real_array` for loads: also every finite entry of magnitude <= :data:`MAX_LOAD`
    (NaN/inf are left to the core, which names the node and dof)."""
    a = real_array(name, v, error=error)
    bad = np.isfinite(a) & (np.abs(a) > MAX_LOAD)
    if bad.any():
        pos = tuple(int(i) for i in np.argwhere(bad)[0]) if a.ndim else ()
        raise error(
            f"{name}[{', '.join(map(str, pos))}] = {a[pos]:g} is beyond the accepted load magnitude "
            f"{MAX_LOAD:g} in SI units: a units mistake?"
        )
    return a


def load_scale(name: str, *arrays, error=ModelError) -> None:
    """Refuse a load whose every entry (over ``arrays``, e.g. nodal and distributed) is
    zero or of magnitude below :data:`MIN_LOAD`, but not all zero: a load that small is a
    units mistake and breaks the solvers' scaling. Tiny entries next to normal ones are fine."""
    big = max((float(np.max(np.abs(a[np.isfinite(a)]), initial=0.0)) for a in arrays), default=0.0)
    if 0.0 < big < MIN_LOAD:
        raise error(
            f"{name}: the largest load entry is {big:g}, below the accepted magnitude {MIN_LOAD:g} "
            "in SI units (give 0 for no load): a units mistake?"
        )


def path_budget(name: str, count, n_dofs: int, *, error=OptionsError):
    """``count`` (an already checked int or None) unchanged if ``count`` states of ``n_dofs``
    values fit in :data:`MAX_PATH_VALUES`; else a named error (the path would not fit in
    memory: the process would abort in the allocator)."""
    if count is not None and count * max(n_dofs, 1) > MAX_PATH_VALUES:
        raise error(
            f"{name} = {count} would store {count} states of {n_dofs} dofs, more than "
            f"{MAX_PATH_VALUES:g} values: at most {MAX_PATH_VALUES // max(n_dofs, 1)} for this model"
        )
    return count
