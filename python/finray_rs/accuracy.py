"""Accuracy targets: choose a finger's mesh so that every reported number meets its target, and
estimate each number's discretization error (Richardson extrapolation).

The co-rotational element converges as h² (order p = 2): halving every element changes a
displacement or a critical load by about 3/4 of its error, so with values v₁, v₂, v₃ on meshes
of n/4, n/2 and n elements per segment, Δ₂ = v₂ − v₁ and Δ₃ = v₃ − v₂, the error of v₃ is about
Δ₃ / (2ᵖ − 1) = Δ₃ / 3. A single difference can be accidentally small (two error sources that
cancel at one mesh), so the estimate uses both differences (:func:`richardson_error`):

* Δ₃ ≤ Δ₂ / 4 (h² or faster): error ≈ Δ₂ / 12 — the previous difference propagated at the
  h² rate, never less than Δ₃ / 3;
* Δ₂ / 4 < Δ₃ < Δ₂ (slower than h², observed ratio r = Δ₂ / Δ₃): the geometric tail
  Δ₃ / (r − 1);
* Δ₃ ≥ Δ₂ (no contraction): not converged (inf), unless the whole wander Δ₂ + Δ₃ is below
  :data:`SETTLED` times the tolerance (a sequence settled at its solver floor), when the
  estimate is Δ₂ + Δ₃.

A self-contact force (members of the finger touching, or a skin reaching the base) converges
at first order only: the zone left out of the check around a junction (fixed by thickness,
rust/src/contact/selfcheck.rs) ends at a whole element, and the check samples chords and nodes
rather than the curved skin (docs/accuracy.md). It is estimated with p = 1.

Targets are relative: a displacement's error against the magnitude |d| of its node's
displacement in that load case (so the small w component of a push along x does not need more
digits than |d|), a force's error against the force. Defaults :data:`DISPLACEMENT_TARGET`
(0.1 %) and :data:`FORCE_TARGET` (0.5 %).

:func:`converge` doubles a uniform mesh (4, 8, 16, ... elements per segment) until every
quantity meets its tolerance; one mesh per design serves every load case. Uniform doubling
costs about 1.3 times the final mesh's evaluation (the levels form a geometric series); the
per-segment refinement of :mod:`finray_rs.adaptive` needs 3k + 4 evaluations per round and pays
off only where one evaluation is expensive.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable, Hashable, Mapping

from .errors import OptionsError

__all__ = [
    "DISPLACEMENT_TARGET", "FORCE_TARGET", "SETTLED", "Estimate", "Convergence", "richardson_error",
    "converge", "format_estimate", "check_target",
]

#: Default relative target on displacements (0.1 %).
DISPLACEMENT_TARGET = 1e-3
#: Default relative target on allowable (critical) forces (0.5 %).
FORCE_TARGET = 5e-3
#: A sequence whose total change is below this fraction of the tolerance counts as settled.
SETTLED = 0.1


def richardson_error(d_prev: float, d_last: float, *, order: int = 2, tolerance: float = 0.0) -> float:
    """Estimated error of the finest of three values from their two differences (module
    docstring): ``d_prev`` = v₂ − v₁, ``d_last`` = v₃ − v₂ (same unit as the values); ``order``
    p of the expected convergence; ``tolerance`` (absolute, same unit) decides when a
    non-contracting sequence counts as settled. Returns an absolute error (>= 0, inf when the
    sequence does not converge)."""
    a, b = abs(float(d_prev)), abs(float(d_last))
    if not (math.isfinite(a) and math.isfinite(b)):
        return math.inf
    R = 2.0 ** order
    if b <= a / R:
        return a / (R * (R - 1.0))
    if b < a:
        r = a / b
        return b / (r - 1.0)
    if a + b <= SETTLED * tolerance:
        return a + b
    return math.inf


@dataclass(frozen=True)
class Estimate:
    """A reported number with its estimated discretization error.

    value: on the finest mesh; error: estimated |value − mesh limit| (same unit, >= 0, inf when
    the mesh sequence did not converge); tolerance: the absolute target (same unit; inf = no
    target). ``met`` is error <= tolerance."""

    value: float
    error: float
    tolerance: float = math.inf

    @property
    def met(self) -> bool:
        """True when the estimated error is within the tolerance."""
        return bool(self.error <= self.tolerance)

    def relative(self) -> float:
        """error / |value| (inf for a zero value with an error)."""
        if self.value == 0:
            return 0.0 if self.error == 0 else math.inf
        return self.error / abs(self.value)

    def format(self, scale: float = 1.0, decimals: int = 3, unit: str = "") -> str:
        """``"1.624 ± 0.002 N"``: value and error times ``scale``, see :func:`format_estimate`."""
        return format_estimate(self, scale=scale, decimals=decimals, unit=unit)


def format_estimate(est: Estimate, *, scale: float = 1.0, decimals: int = 3, unit: str = "") -> str:
    """Text of an estimate: the value with ``decimals`` decimals, then ``± error``; an error that
    would print as 0 at those decimals is shown in scientific notation (``± 4e-05``); a target
    not met is marked ``!`` (see :func:`check_target`). inf/NaN values print as ``none``."""
    v = est.value * scale
    if not math.isfinite(v):
        return "none"
    e = est.error * abs(scale)
    if not math.isfinite(e):
        err = "± ?"
    elif e >= 0.5 * 10.0 ** (-decimals):
        err = f"± {e:.{decimals}f}"
    else:
        err = f"± {e:.0e}"
    text = f"{v:.{decimals}f} {err}"
    if unit:
        text += f" {unit}"
    return text if est.met else text + " !"


def check_target(estimates, what: str = "value") -> None:
    """Raise :class:`OptionsError` naming the first estimate whose error exceeds its tolerance
    (for callers that must not report such a number)."""
    for key, est in (estimates.items() if isinstance(estimates, Mapping) else enumerate(estimates)):
        if not est.met:
            raise OptionsError(f"{what} {key}: estimated error {est.error:.3g} above its target {est.tolerance:.3g}")


@dataclass
class Convergence:
    """The mesh chosen by :func:`converge`.

    elems_per_segment: the finest mesh evaluated (every reported number is from it);
    estimates: {key: :class:`Estimate`}; levels: the meshes evaluated, coarse to fine;
    values: per level {key: value}; extras: per level whatever ``evaluate`` returned besides
    the values (e.g. the full result of that mesh); met: every required estimate within its
    tolerance (see :func:`converge`);
    seconds: wall time of all evaluations [s]."""

    elems_per_segment: int
    estimates: dict
    levels: list = field(default_factory=list)
    values: list = field(default_factory=list)
    extras: list = field(default_factory=list)
    met: bool = False
    seconds: float = 0.0

    @property
    def all_met(self) -> bool:
        """Every estimate (required or not) within its tolerance."""
        return all(e.met for e in self.estimates.values())

    @property
    def result(self):
        """What ``evaluate`` returned besides the values at the reported (finest) mesh."""
        return self.extras[-1]


def _split(value):
    """(number or None, label or None) of an evaluated value."""
    if isinstance(value, tuple):
        return value[0], value[1]
    return value, None


def _estimates(values: list, tolerance: Callable, order: Callable) -> dict:
    levels = [{k: _split(v) for k, v in vals.items()} for vals in values[-3:]]
    numbers = [{k: v[0] for k, v in lv.items()} for lv in levels]
    v1, v2, v3 = numbers
    out = {}
    for key, x in v3.items():
        if x is None:
            continue
        tol = tolerance(key, v3)
        a, b = v1.get(key), v2.get(key)
        labels = {lv.get(key, (None, None))[1] for lv in levels}
        if len(labels) > 1:  # e.g. a limit point on one mesh, a self-contact on another
            out[key] = Estimate(x, math.inf, tol)
            continue
        if a is None or b is None or not all(math.isfinite(t) for t in (a, b, x)):
            same_inf = a is not None and b is not None and a == b == x and math.isinf(x)
            out[key] = Estimate(x, 0.0 if same_inf else math.inf, tol)
            continue
        label = levels[-1][key][1]
        out[key] = Estimate(x, richardson_error(b - a, x - b, order=order(key, label), tolerance=tol), tol)
    return out


def converge(
    evaluate: Callable[[int], tuple[Mapping[Hashable, float | None], object]],
    tolerance: Callable[[Hashable, Mapping], float],
    *,
    order: Callable[[Hashable, object], int] = lambda key, label: 2,
    start: int = 4,
    max_elems: int = 64,
    min_levels: int = 3,
    required: Callable[[Hashable, object], bool] = lambda key, label: True,
) -> Convergence:
    """Evaluate on 4, 8, 16, ... elements per segment until every quantity meets its tolerance.

    Args:
        evaluate: n -> ({key: value or None}, extra); None = no result on that mesh (a failed
            solve); inf = none found (e.g. no critical point) — an inf on the three finest
            meshes has error 0. A value may be a pair (number, label), e.g. (force, kind):
            when the labels differ between the three finest meshes the error is inf.
        tolerance: (key, values of the finest mesh) -> absolute tolerance (same unit as the
            value; see :data:`DISPLACEMENT_TARGET`).
        order: (key, label) -> expected order of convergence (2; 1 for a self-contact force).
        start: the coarsest mesh (4: coarser meshes are not in the h² regime yet).
        max_elems: the finest mesh tried; when it does not meet every tolerance the result has
            ``met`` False and the estimates say which numbers miss.
        min_levels: meshes needed before an estimate (3: two differences).
        required: (key, label) -> whether the refinement must reach that key's tolerance
            (every key by default); the others are estimated too and ``met`` only on them
            tells whether they meet theirs (:attr:`Convergence.all_met`).

    Raises :class:`OptionsError` for start < 1, max_elems < start or min_levels < 3.
    """
    if start < 1 or max_elems < start or min_levels < 3:
        raise OptionsError(f"need 1 <= start <= max_elems and min_levels >= 3, got {start}, {max_elems}, {min_levels}")
    t0 = time.perf_counter()
    res = Convergence(start, {})
    n = start
    while n <= max_elems:
        vals, extra = evaluate(n)
        res.levels.append(n)
        res.values.append(dict(vals))
        res.extras.append(extra)
        res.elems_per_segment = n
        if len(res.levels) >= min_levels:
            res.estimates = _estimates(res.values, tolerance, order)
            labels = {k: _split(v)[1] for k, v in vals.items()}
            res.met = all(e.met for k, e in res.estimates.items() if required(k, labels.get(k)))
            if res.met:
                break
        n *= 2
    res.seconds = time.perf_counter() - t0
    return res
