"""Model only what a scene needs: choose the mesh per segment for an accuracy target.

A structure is split into segments (a Fin-Ray: contact side C0–C1 … Ck–T, back side, ribs), each
meshed with its own number of equal elements. The co-rotational element converges as h², so
doubling segment s's elements removes about 3/4 of that segment's share of the error: the change
Δ_s it causes in the requested outputs estimates the share as (4/3)·Δ_s. Starting from four
elements per segment (coarser meshes are not yet in the h² regime), the segments with the largest shares are doubled (the smallest set that
carries 70 % of the shares, Dörfler marking) until the error estimate — 4/3 of the change when
every segment is doubled at once (Richardson) — is below half the target (a safety factor of 2). Straight-ish members stay coarse; members that bend hard get refined.

Error measure: for each load case, max over the output nodes of |d − d_ref| divided by the
largest output displacement of that case (so a node that barely moves does not dominate).

Critical loads: :func:`adapt_finray` with ``allowable=[i, ...]`` adds the maximum allowable
force at each Ci as an output (a (1, 2) array (F, 0), so its error is relative to F) with its
own target (0.5 % by default). A critical load converges as h² too, and doubling a segment
changes it by about 3/4 of that segment's share, so the same marking refines the segments
that carry the buckling mode (the ribs and side segments that bend in it), not the ones that
only carry the load. Each case may have its own target (``targets``); the estimate is then
the largest ratio error / target (a number <= 1 / safety on return).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from .errors import OptionsError

__all__ = ["AdaptiveMesh", "adapt_segments", "adapt_finray", "output_error", "output_errors"]


def output_errors(outputs: Sequence[np.ndarray], reference: Sequence[np.ndarray]) -> list[float]:
    """Per case: the relative error of an output array (each (n_out, 2) [m], or (1, 2) (F, 0)
    [N] for a critical load) against a reference: max |o − r| over its rows / max |r|. Two
    infinite critical loads (none found on either mesh) agree: error 0."""
    errs = []
    for o, r in zip(outputs, reference):
        o, r = np.asarray(o, dtype=float), np.asarray(r, dtype=float)
        if np.array_equal(o, r):
            errs.append(0.0)
            continue
        if not (np.all(np.isfinite(o)) and np.all(np.isfinite(r))):
            errs.append(float("inf"))
            continue
        scale = float(np.max(np.linalg.norm(r, axis=1)))
        errs.append(float(np.max(np.linalg.norm(o - r, axis=1))) / max(scale, 1e-300))
    return errs


def output_error(outputs: Sequence[np.ndarray], reference: Sequence[np.ndarray]) -> float:
    """Relative error of per-case output arrays (each (n_out, 2) [m]) against a reference:
    the largest of :func:`output_errors`."""
    return max(output_errors(outputs, reference))


@dataclass
class AdaptiveMesh:
    """Result of an adaptive refinement.

    counts: elements per segment; estimated_error: see the field;
    outputs: per load case the (n_out, 2) outputs [m] at the final mesh; history: per round
    (counts, estimated error); n_evaluations: calls of ``evaluate`` (each solves every load case).
    """

    counts: list[int]
    #: Richardson estimate of the error of the final mesh (4/3 of the change on doubling it)
    estimated_error: float
    outputs: list[np.ndarray]
    history: list[tuple[list[int], float]] = field(default_factory=list)
    n_evaluations: int = 0
    seconds: float = 0.0


def adapt_segments(
    evaluate: Callable[[list[int]], list[np.ndarray]],
    n_segments: int,
    target: float,
    *,
    start: int = 4,
    max_per_segment: int = 256,
    max_rounds: int = 60,
    safety: float = 2.0,
    marking: float = 0.7,
    targets: Sequence[float] | None = None,
) -> AdaptiveMesh:
    """Refine per-segment element counts until the estimated output error is below ``target``.

    Args:
        evaluate: counts (n_segments ints) -> per load case an (n_out, 2) array of outputs [m].
        n_segments: number of segments.
        target: relative error target (see the module docstring), in (0, 0.5).
        safety: stop when the estimate is below target / safety (the sum of per-segment
            shares misses their interaction and coarse meshes are not yet in the h² regime).
        marking: refine the smallest set of segments carrying this fraction of the estimate.
        start: initial elements per segment. One or two elements are not yet in the h² regime
            (doubling them can change the outputs far less than the true error), so the
            estimates are trusted only from 4 on.
        targets: optional per-case targets (one per array ``evaluate`` returns), e.g. 1e-3 for
            displacements and 5e-3 for critical loads; ``target`` is then the common scale of
            the returned estimate (estimated_error = target times the largest ratio of a
            case's error to its target).
    """
    if not (0 < target < 0.5):
        raise OptionsError(f"target must be in (0, 0.5), got {target}")
    if targets is not None:
        tl = [float(t) for t in targets]
        if not all(0 < t < 0.5 for t in tl):
            raise OptionsError(f"every target must be in (0, 0.5), got {tl}")

        def measure(a, b):
            errs = output_errors(a, b)
            if len(errs) != len(tl):
                raise OptionsError(f"{len(tl)} targets for {len(errs)} output cases")
            return target * max(e / t for e, t in zip(errs, tl))
    else:
        measure = output_error
    t0 = time.perf_counter()
    counts = [int(start)] * n_segments
    base = evaluate(counts)
    n_eval = 1
    history = []
    for _ in range(max_rounds):
        shares = []
        for s in range(n_segments):
            trial = list(counts)
            trial[s] *= 2
            shares.append(4.0 / 3.0 * measure(base, evaluate(trial)))
            n_eval += 1
        # The stopping test uses the change from doubling every segment at once (Richardson:
        # the current error is about 4/3 of it), which does not assume the shares add up.
        total = 4.0 / 3.0 * measure(base, evaluate([2 * c for c in counts]))
        n_eval += 1
        history.append((list(counts), total))
        if total * safety < target:
            return AdaptiveMesh(counts, total, base, history, n_eval, time.perf_counter() - t0)
        order = np.argsort(shares)[::-1]
        marked, acc = [], 0.0
        for s in order:
            marked.append(int(s))
            acc += shares[s]
            if acc >= marking * total:
                break
        for s in marked:
            if counts[s] * 2 > max_per_segment:
                raise OptionsError(
                    f"target {target} not reached: segment {s} would need more than {max_per_segment} elements")
            counts[s] *= 2
        base = evaluate(counts)
        n_eval += 1
    raise OptionsError(f"target {target} not reached in {max_rounds} refinement rounds (estimate {total:.2e})")


def adapt_finray(
    params: dict,
    loads,
    target: float,
    *,
    outputs: Sequence[int] | None = None,
    solve_options: dict | None = None,
    model: str = "paper",
    allowable: Sequence[int] | None = None,
    force_target: float = 5e-3,
    **kw,
) -> AdaptiveMesh:
    """Adaptive per-segment mesh of a Fin-Ray finger for the given load cases.

    Args:
        params: FinRay keyword arguments (no mesh keywords).
        loads: load cases as a list of (contact junction i, force [N] along +x), or a callable
            ``finger -> list of (n, 3) load arrays`` (any loads, e.g. at the tip).
        target: relative error of the junction displacements (module docstring).
        outputs: junction indices whose (u, w) are the outputs (default 1..k).
        model: "paper" (:class:`FinRay`) or "joint" (:class:`finray_rs.JointFinRay`, whose
            counts are the flexible elements between the rigid zones).
        allowable: contact junctions whose maximum allowable force [N] is an output too
            (one (1, 2) case (F, 0) each, after the load cases), with ``force_target``.
    Returns an :class:`AdaptiveMesh`; build the finger with
    ``finray_rs.joints.build_finger(model, params, segment_elems=result.counts)``.
    """
    k = int(params.get("n_crossbeams", 4))
    outs = list(outputs) if outputs is not None else list(range(1, k + 1))
    opts = dict(solve_options or {})

    def load_arrays(finger):
        if callable(loads):
            return loads(finger)
        return [finger.point_load(i, force) for i, force in loads]

    from .joints import build_finger

    crit = list(allowable or [])

    def evaluate(counts):
        finger = build_finger(model, params, segment_elems=counts)
        res = []
        for arr in load_arrays(finger):
            sol = finger.model.solve(arr, **opts)
            res.append(np.array([sol.displacements[finger.node(j), :2] for j in outs]))
        for i in crit:
            res.append(np.array([[finger.max_allowable_force(i).force, 0.0]]))
        return res

    if crit:
        n_cases = len(loads(build_finger(model, params, elems_per_segment=1))) if callable(loads) else len(loads)
        kw.setdefault("targets", [target] * n_cases + [float(force_target)] * len(crit))
    return adapt_segments(evaluate, 3 * k + 2, target, **kw)
