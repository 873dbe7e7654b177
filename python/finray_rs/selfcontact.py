"""Self-contact: members of a finger that touch each other, or nodes that pass below its base.

Member-to-member contact is not a constraint of the solvers yet, so a state in which two
members touch (their deformed chords closer than the sum of their half thicknesses) or a free
node's skin (half its thickness below it) lies below the base plane (y = 0 for a finger) is not
physical: the paths that reach one stop there and raise :class:`SelfContactError`, whose
``solution`` keeps the states before it.

Around a junction the strips overlap by construction: element pairs whose skins are closer
than one thickness in the undeformed model are not checked against each other, nor nodes whose
skin is within one thickness of the base (a zone fixed in length, so that the self-contact
load converges with the mesh; rust/src/contact/selfcheck.rs, docs/accuracy.md).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from . import _core
from .errors import FinrayError, ModelError
from .model import Model

__all__ = ["SelfContact", "SelfContactError", "first_self_contact", "member_thickness", "stop_at_self_contact"]


class SelfContact(NamedTuple):
    """The first self-contact of a path: the index of its state, ``kind`` ("members" or
    "below-base"), the two elements that touch (or -1), the node below the base (or -1), and
    the chord distance [m] with the distance allowed (for "below-base": the depth [m], 0)."""

    state: int
    kind: str
    elements: tuple[int, int]
    node: int
    distance: float
    allowed: float

    def describe(self) -> str:
        if self.kind == "members":
            a, b = self.elements
            return (f"elements {a} and {b} touch ({1e3 * self.distance:.3f} mm apart, "
                    f"{1e3 * self.allowed:.3f} mm of skin between their centerlines)")
        return f"the skin of node {self.node} lies {1e3 * self.distance:.3f} mm below the base plane"


class SelfContactError(FinrayError):
    """A path reached a self-contact (see the module). Attributes: ``solution`` (the path up
    to the last state before it) and ``contact`` (:class:`SelfContact`, where the check ran in
    Python; None where the solver's own check stopped the path: the message names the
    members)."""

    def __init__(self, message: str, contact: SelfContact | None, solution=None):
        super().__init__(message)
        self.contact = contact
        self.solution = solution


def _model(model_or_finger) -> Model:
    model = model_or_finger if isinstance(model_or_finger, Model) else getattr(model_or_finger, "model", None)
    if not isinstance(model, Model):
        raise ModelError(f"expected a Model, FinRay or JointFinRay, got {type(model_or_finger).__name__}")
    return model


def member_thickness(model_or_finger) -> np.ndarray:
    """(m,) in-plane thickness h = √(12 I / A) of each element [m] (exact for rectangular
    members)."""
    d = _model(model_or_finger).description()
    return np.sqrt(12.0 * np.asarray(d["I"], float) / np.asarray(d["A"], float))


def first_self_contact(model_or_finger, states, *, thickness=None, base: float | None = None) -> SelfContact | None:
    """The first of ``states`` (k, n, 3) in self-contact, or None.

    ``thickness`` (m,) [m] defaults to :func:`member_thickness`; ``base`` is the y [m] of the
    base plane below which no free node may go (default: 0 for a finger, none for a Model).
    """
    model = _model(model_or_finger)
    if thickness is None:
        thickness = member_thickness(model)
    if base is None and model_or_finger is not model:
        base = 0.0
    states = np.ascontiguousarray(states, dtype=float)
    if states.ndim == 2:
        states = states[None]
    hit = _core.self_contact(model._core, states, np.ascontiguousarray(thickness, dtype=float), base)
    if hit is None:
        return None
    k, kind, a, b, node, dist, allowed = hit
    return SelfContact(int(k), kind, (int(a), int(b)), int(node), float(dist), float(allowed))


def _prefix(model: Model, sol, loads: np.ndarray, k: int):
    """``sol`` cut to its first ``k`` states, with the reactions of state k − 1 (internal
    force minus the applied load at the fixed dofs) and, for a traced path, its path
    lengths and the critical points located among the kept states."""
    import dataclasses

    state = sol.states[k - 1]
    fixed = model.fixed
    reactions = np.where(fixed, model.internal_force(state) - sol.load_factors[k - 1] * loads, 0.0)
    cut = {f: getattr(sol, f)[:k] for f in ("load_factors", "states", "iterations", "residuals",
                                             "negative_eigenvalues")}
    for f in ("residual_bounds", "path_length"):
        if getattr(sol, f) is not None:
            cut[f] = getattr(sol, f)[:k]
    kept = tuple(c for c in sol.critical_points if c.step + 1 <= k - 1)
    stop = sol.stop_reason if sol.stop_reason is None else "self-contact"
    return dataclasses.replace(sol, **cut, reactions=reactions, converged=False,
                               critical_points=kept, stop_reason=stop)


def stop_at_self_contact(finger, sol, loads):
    """Return ``sol`` (a load-control Solution of ``finger`` under ``loads`` (n, 3)) if none
    of its states is in self-contact; otherwise raise :class:`SelfContactError` whose
    ``solution`` keeps the states before the first one that touches (the loads beyond it
    would press two members, or a member and the base, into each other: not physical)."""
    hit = first_self_contact(finger, sol.states)
    if hit is None:
        return sol
    model = _model(finger)
    loads = np.asarray(loads, float)
    lam = float(sol.load_factors[hit.state])
    force = lam * float(np.hypot(loads[:, 0], loads[:, 1]).max())
    msg = (f"self-contact at load factor {lam:.4g} (largest nodal force {force:.4g} N, state "
           f"{hit.state}): {hit.describe()}; the "
           "finger would fold through itself, so the states from there on are not returned "
           "(member-to-member contact is not a constraint of load control: a contact solve "
           "with a body, or max_allowable_force, reports the self-contact load)")
    from .finray import LARGEST_FINGER

    size = float(np.ptp(model.nodes, axis=0).max())
    if size > LARGEST_FINGER:
        msg += (f". Note: the finger is {size:.3g} m across; finray_rs works in SI units (m, N, "
                "Pa): a geometry given in millimetres is 1000 times too large")
    prefix = _prefix(model, sol, loads, hit.state) if hit.state > 0 else None
    raise SelfContactError(msg, hit, prefix)


def solve_displacement(finger, node: int, target: float, dof="u", **options):
    """Displacement control of contact junction ``node`` of ``finger`` (FinRay or
    JointFinRay): its ``dof`` ("u" toward the back side, "w" up) goes from 0 to ``target``
    [m] and the load factor of a unit force along that dof at the node where the finger
    carries a force at Ci is the unknown (``load_factors``: the force [N]). Options as
    :meth:`finray_rs.Model.solve_displacement`; a path that reaches a self-contact raises
    :class:`SelfContactError` with the states before it."""
    if dof not in ("u", "w", 0, 1) or isinstance(dof, bool):
        raise ModelError(f'dof must be "u" or "w" (or 0, 1): a junction is pushed, got {dof!r}')
    d = 0 if dof in ("u", 0) else 1
    unit = finger.point_load(node, (1.0, 0.0) if d == 0 else (0.0, 1.0))
    at = int(np.flatnonzero(np.abs(unit).sum(axis=1))[0])
    sol = finger.model.solve_displacement(at, d, target, unit, **options)
    return stop_at_self_contact(finger, sol, unit)


def stop_many_at_self_contact(finger, results, loads_list, return_exceptions: bool):
    """:func:`stop_at_self_contact` on each result of a batch (exceptions stay as they are):
    the first failure raised, or put in its case's place with ``return_exceptions``."""
    out: list = []
    for res, loads in zip(results, loads_list):
        err = res if isinstance(res, BaseException) else None
        if err is None:
            try:
                res = stop_at_self_contact(finger, res, loads)
            except SelfContactError as hit:
                err = res = hit
        if err is not None and not return_exceptions:
            raise err
        out.append(res)
    return out
