"""Grasping: two fingers closing on an object, grasp metrics, and the hold force.

A :class:`Gripper` places two fingers face to face: the *right* finger is the given finger
moved by +opening/2 along x (its contact side, the line x = 0 of the finger, then faces -x at
x = +opening/2); the *left* finger is its mirror image (or another finger, mirrored) at
x = -opening/2. Both are clamped at their bases (y = 0) to jaws that close symmetrically:
a closing travel d moves each base by d/2 toward x = 0 (a parallel-jaw gripper).

:func:`grasp` closes the jaws on an object. The object is either *free* (its pose is an
unknown, in equilibrium under the contact forces and its ``load``) or held on a prescribed
path. :func:`hold_force` then holds the jaws and pulls the object (by default along +y, out
of the grasp toward the fingertips) with a growing force until it slips: the largest pull with
an equilibrium is the hold force. Friction is Coulomb's law with true stick (see
``docs/contact.md``); μ = 0 holds nothing (hold force 0, not an error).

Units: SI (m, N, rad). Sign conventions: the squeeze force is the normal contact force on one
finger, summed (≥ 0); pull forces act on the object.

    >>> import finray_rs as fr
    >>> from finray_rs.contact import Circle
    >>> from finray_rs.grasp import Gripper, grasp, hold_force
    >>> g = Gripper(fr.FinRay(elems_per_segment=4), opening=0.025)
    >>> cyl = Circle(0.010, y=0.0288, friction=0.5, free=True)
    >>> closed = grasp(g, cyl, travel=0.020, steps=20)
    >>> round(float(closed.squeeze[-1]), 3)       # N on one finger at 20 mm of closing
    0.556
    >>> h = hold_force(closed, max_force=2.0)
    >>> round(h.force, 3)                         # N: the pull the grasp resists
    0.478
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from .contact import ContactSolution, Surface, _Body, contact_surface, solve_contact
from .errors import ConvergenceError, ModelError
from .model import Model
from .selfcontact import SelfContactError

__all__ = ["Gripper", "GraspSolution", "HoldForce", "MeshEstimate", "RequiredFriction", "RigidJaw", "grasp",
           "hold_force", "required_friction", "three_mesh_error"]


def _finger_model(finger) -> Model:
    model = getattr(finger, "model", None)
    if not isinstance(model, Model):
        raise ModelError(f"a gripper finger must be a FinRay or JointFinRay, got {type(finger).__name__}")
    return model


class RigidJaw:
    """A flat rigid jaw, for one side of a :class:`Gripper` (``Gripper(finger, opening,
    other=RigidJaw(...))``): a straight plate on the contact side's line (x = 0 before the
    gripper places it) from y = 0 to ``height`` [m], ``thickness`` [m] thick (its skin lies
    thickness/2 from the line, as a finger's contact side does), in ``elements`` segments whose
    every node is supported, so it moves only with its jaw and its supports' reactions are the
    jaw force. (The segments carry the contact points; their stiffness never enters.)

    An unloaded free object that the jaw reaches before the finger is pushed with zero force,
    which the contact solve cannot settle (it stops with ``ConvergenceError``): place the object
    so that the finger touches it first, e.g. nearer the finger than the jaw."""

    def __init__(self, height: float = 0.1, thickness: float = 0.002, elements: int = 40):
        height, thickness = float(height), float(thickness)
        if not (np.isfinite(height) and height > 0 and np.isfinite(thickness) and thickness > 0):
            raise ModelError(f"RigidJaw needs a finite height > 0 and thickness > 0, got {height}, {thickness}")
        if isinstance(elements, bool) or not isinstance(elements, (int, np.integer)) or not 1 <= elements <= 10_000:
            raise ModelError(f"RigidJaw elements must be an int in 1..10000, got {elements!r}")
        self.height, self.thickness, self.n_elements = height, thickness, int(elements)
        self.nodes = np.column_stack([np.zeros(elements + 1), np.linspace(0.0, height, elements + 1)])
        self.elements = np.column_stack([np.arange(elements), np.arange(1, elements + 1)])
        self.model = self._model(shear=False)

    def _model(self, shear: bool) -> Model:
        """The jaw as a model (every dof supported); ``shear``: with a shear rigidity, to sit in
        one model with a Timoshenko finger."""
        n = len(self.nodes)
        width = 0.01  # out of plane; any value: only the skin offset √(12 I/A)/2 is used
        A, I = width * self.thickness, width * self.thickness ** 3 / 12
        return Model(self.nodes, self.elements, E=1e9, A=A, I=I, shear=1e9 * A if shear else None,
                     supports=np.ones((n, 3), dtype=bool))

    def __repr__(self) -> str:
        return f"RigidJaw(height={self.height:.6g} m, thickness={self.thickness:.6g} m, {self.n_elements} elements)"


class Gripper:
    """Two fingers face to face, their contact sides ``opening`` [m] apart (skin to skin
    minus the skins' offsets: the distance between the two contact-side centerlines).

    Args:
        finger: the right finger (:class:`finray_rs.FinRay` or :class:`finray_rs.JointFinRay`).
        opening: distance [m] between the two contact-side centerlines at zero travel, > 0.
        other: the left finger (default: the same design), mirrored about x = 0, or a
            :class:`RigidJaw`.

    Attributes:
        model: one :class:`finray_rs.Model` holding both fingers (right finger's nodes
            first); ``surface``: both contact sides' outer skins; ``n_right``: the right
            finger's node count (its nodes are ``0..n_right``); ``m_right`` its element count.
    """

    def __init__(self, finger, opening: float, other=None):
        opening = float(opening)
        if not (np.isfinite(opening) and opening > 0):
            raise ModelError(f"opening must be finite and > 0, got {opening}")
        other = finger if other is None else other
        if isinstance(finger, RigidJaw):
            raise ModelError("the right finger must be a finger; a RigidJaw goes in other=")
        timoshenko = _finger_model(finger).description()["shear"] is not None
        parts = []
        for f, sign in ((finger, 1.0), (other, -1.0)):
            # a rigid jaw takes the finger's beam theory, so both sit in one model
            d = (f._model(shear=timoshenko) if isinstance(f, RigidJaw) else _finger_model(f)).description()
            nodes = d["nodes"].copy()
            nodes[:, 0] = sign * nodes[:, 0] + sign * 0.5 * opening
            s = contact_surface(f)
            parts.append((d, nodes, s, sign))
        (da, na, sa, _), (db, nb, sb, _) = parts
        self.n_right, self.m_right = len(na), len(da["elements"])

        def cat(key):
            if da[key] is None and db[key] is None:
                return None
            if (da[key] is None) != (db[key] is None):
                raise ModelError("both fingers must use the same beam theory (shear rigidity or not)")
            return np.concatenate([da[key], db[key]])

        self.model = Model(
            np.vstack([na, nb]),
            np.vstack([da["elements"], db["elements"] + self.n_right]),
            E=cat("E"), A=cat("A"), I=cat("I"), shear=cat("shear"),
            supports=np.vstack([da["supports"], db["supports"]]),
            releases=np.vstack([da["releases"], db["releases"]]),
        )
        # mirroring turns the skin's side: the left finger's contact skin faces +x
        self.surface = Surface(
            np.concatenate([sa.elements, sb.elements + self.m_right]),
            np.concatenate([sa.side, -sb.side]),
            np.concatenate([sa.offset, sb.offset]),
        )
        self.opening = opening
        self.fingers = (finger, other)
        # Skin points closer to the gap's minimum than the contact default (1e-3 of the skin
        # thickness): a sticking point that the settle iteration moves along the skin sticks
        # as another material point, and at 1e-3 the hold force depended on the closing steps
        # by ±2.5 %; at 1e-5 by 0.3 % (docs/grasp.md). (A sliding press fails at 1e-5: the
        # settle iteration cannot follow the point that tightly; the contact default stays.)
        self.skin_tol = 1e-5 * 2.0 * float(np.min(self.surface.offset))
        fixed = self.model.description()["supports"]
        base = np.flatnonzero(fixed.any(axis=1))
        self._base_right = base[base < self.n_right]
        self._base_left = base[base >= self.n_right]

    def base_motion(self) -> list[tuple[int, int, float]]:
        """(node, dof, rate): each jaw closes by half the travel."""
        return [(int(i), 0, -0.5) for i in self._base_right] + [(int(i), 0, 0.5) for i in self._base_left]

    def finger_of(self, element: np.ndarray) -> np.ndarray:
        """0 for an element of the right finger, 1 for the left one."""
        return (np.asarray(element) >= self.m_right).astype(int)

    def __repr__(self) -> str:
        return f"Gripper(opening={self.opening:.6g} m, {self.model.n_nodes} nodes, {self.model.n_elements} elements)"


@dataclass
class GraspSolution:
    """The closing of a gripper on an object: per converged state k,

    ``travel`` (k,) closing travel [m]; ``squeeze`` (k,) the squeeze force [N]: the normal
    contact forces on the right finger, summed (``docs/scenes.md`` §4); ``jaw_force`` (k,) the
    x force the right jaw exerts on its finger's base, toward the object positive; ``pose`` (k, 3) the object's
    (x, y, angle); ``contact_length`` (k, 2) [m] and ``wrap_angle`` (k, 2) [rad] per finger
    (right, left); ``n_regions`` (k, 2); ``peak_pressure`` (k,) [N/m] (largest line pressure:
    it grows at the edges of a contact region as the mesh is refined, see
    :meth:`ContactSolution.pressure`); ``stiffness`` (k,) d squeeze / d travel [N/m];
    ``sliding`` (k,) number of sliding contact points; ``solution`` the full
    :class:`ContactSolution` (stick/slip, forces and gaps per point); ``skin_tol`` [m] the
    skin-point placement used.
    """

    gripper: Gripper
    obj: _Body
    solution: ContactSolution
    travel: np.ndarray
    squeeze: np.ndarray
    jaw_force: np.ndarray
    pose: np.ndarray
    contact_length: np.ndarray
    wrap_angle: np.ndarray
    n_regions: np.ndarray
    peak_pressure: np.ndarray
    stiffness: np.ndarray
    sliding: np.ndarray
    #: the overlap [m] to which skin points were placed (``solve_contact``'s ``skin_tol``):
    #: the gripper's (``Gripper.skin_tol``) or, where the closing failed with it, 10× or 100×
    #: that; the hold-force search continues with the same
    skin_tol: float = float("nan")

    def __len__(self) -> int:
        return len(self.travel)

    def __repr__(self) -> str:
        if len(self) == 0:
            return "GraspSolution(no converged state)"
        return (f"GraspSolution({len(self)} states, travel 0..{1e3 * self.travel[-1]:.4g} mm, "
                f"squeeze {self.squeeze[-1]:.4g} N, contact {1e3 * self.contact_length[-1].sum():.3g} mm)")


def _metrics(g: Gripper, obj: _Body, sol: ContactSolution) -> GraspSolution:
    k = len(sol)
    right = np.arange(g.n_right)
    jaw = -sol.reactions[:, right, 0].sum(axis=1) if k else np.zeros(0)
    squeeze = np.zeros(k)
    length = np.zeros((k, 2))
    wrap = np.zeros((k, 2))
    regions = np.zeros((k, 2), dtype=int)
    peak = np.zeros(k)
    sliding = np.zeros(k, dtype=int)
    for i in range(k):
        pts = sol.points(i)
        sliding[i] = sum(not p.sticking for p in pts) if obj.friction > 0 else len(pts)
        if not pts:
            continue
        fingers = g.finger_of(np.array([p.element for p in pts]))
        squeeze[i] = sum(p.force for p, f in zip(pts, fingers) if f == 0)
        centre = sol.poses[i, 0, :2]
        for f in (0, 1):
            mine = [p for p, ff in zip(pts, fingers) if ff == f]
            if not mine:
                continue
            regs = [r for r in sol.regions(i) if any(r[0] <= p.s <= r[1] for p in mine)]
            regions[i, f] = len(regs)
            length[i, f] = sum(b - a for a, b in regs)
            ang = np.unwrap(sorted(np.arctan2(p.position[1] - centre[1], p.position[0] - centre[0]) for p in mine))
            wrap[i, f] = float(ang.max() - ang.min())
        _, p = sol.pressure(i)
        peak[i] = float(p.max()) if p.size else 0.0
    stiffness = np.gradient(squeeze, sol.travel) if k > 1 else np.zeros(k)
    return GraspSolution(g, obj, sol, sol.travel.copy(), squeeze, jaw, sol.poses[:, 0, :].copy(),
                         length, wrap, regions, peak, stiffness, sliding)


def grasp(gripper: Gripper, obj: _Body, *, travel: float, steps: int = 20, **options: Any) -> GraspSolution:
    """Close ``gripper`` by ``travel`` [m] on ``obj`` (a free body, or one on a prescribed
    path), in ``steps`` equal steps; ``options`` go to :func:`finray_rs.contact.solve_contact`
    (tolerances, ``max_jump``, ...). Skin points are placed to ``Gripper.skin_tol`` unless
    ``skin_tol`` is given; a closing that fails to converge with it is run again with 10× and
    then 100× that (``GraspSolution.skin_tol`` says which; the hold force then depends more
    on the closing steps, docs/grasp.md).

    Raises the errors of :func:`~finray_rs.contact.solve_contact` (each with the converged
    path in ``.solution``): ``ContactError`` for an object that starts inside a finger, or a
    loaded free object that nothing holds; ``SelfContactError`` when the fingers touch each
    other or themselves; ``ConvergenceError``.
    """
    if not isinstance(gripper, Gripper):
        raise ModelError(f"grasp needs a Gripper, got {type(gripper).__name__}")
    # the gripper's tight skin-point placement first; where the settle iteration cannot
    # follow the points that tightly (a large object's contact sliding along the skin), 10×
    # and 100× looser (the contact default), the one used kept in the result
    tols = [options.pop("skin_tol")] if "skin_tol" in options else [gripper.skin_tol * f for f in (1, 10, 100)]
    error: ConvergenceError | None = None
    for tol in tols:
        try:
            sol = solve_contact(gripper.model, [obj], surface=gripper.surface, travel=travel, steps=steps,
                                base_motion=gripper.base_motion(), skin_tol=tol, **options)
        except SelfContactError as e:
            err = _name_the_fingers(gripper, e)
            raise err from e
        except ConvergenceError as e:
            error = error or e
            continue
        out = _metrics(gripper, obj, sol)
        out.skin_tol = tol
        return out
    assert error is not None
    raise error


def _name_the_fingers(gripper: Gripper, e: SelfContactError) -> SelfContactError:
    """The solver's self-contact message names two elements of the gripper's one model: say
    when they are on different fingers (the fingers close on each other: the object is
    smaller than the gap the travel leaves)."""
    import re

    m = re.search(r"elements (\d+) and (\d+)", str(e))
    if m is None:
        return e
    a, b = (int(v) for v in m.groups())
    fa, fb = gripper.finger_of(np.array([a, b]))
    if fa == fb:
        return e
    msg = (f"{e} — element {a} is on the right finger and element {b} on the left one: the fingers close on "
           "each other (less travel, or a larger object)")
    return SelfContactError(msg, e.contact, e.solution)


@dataclass
class HoldForce:
    """The largest pull a grasp resists: ``force`` [N] along ``direction``, the pull at which
    every contact point first slides (|λt| = μλn: the onset of gross slip; the path may go on
    a little with every point sliding while the object wedges, but the object then moves).
    ``error`` [N]: its estimated error, the larger of the resolution (``bracket``: the last
    state of the pull path with a sticking point and the first with none; the onset is
    interpolated between them on the sticking points' friction reserve) and the step error of
    the friction path (the change of the hold force when the pull steps are doubled: Coulomb's
    slip is integrated step by step, so the history of partial slip converges to first order in
    the step). ``limit``: "slip"; "limit point" (the grasp became unstable before every point
    slid — the object rolls or levers out, say — and ``force`` is the pull of the last stable
    state, ``error`` the whole bracket and the step change); or "max_force" (the grasp held
    the largest pull tried);
    ``solution``: the pull path of the finest pass (travel = pull force [N]); ``onset`` the
    index of its first state with every point sliding, or its first unstable one (-1 with
    "max_force")."""

    force: float
    bracket: tuple[float, float]
    error: float
    limit: str
    direction: np.ndarray
    solution: ContactSolution
    onset: int = -1

    def __repr__(self) -> str:
        return f"HoldForce({self.force:.6g} ± {self.error:.2g} N, limit={self.limit!r})"


#: a contact point slides when |λt| >= (1 - SLIDE_RTOL) μ λn
SLIDE_RTOL = 1e-3


def _reserve(points, mu: float) -> float:
    """The largest friction reserve 1 − |λt| / (μ λn) over the loaded contact points of a state
    (0 when every point slides; 1 with no loaded point: nothing holds the object)."""
    r = [1.0 - abs(p.tangential_force) / (mu * p.force) for p in points if p.force > 0]
    return max(max(r), 0.0) if r else 1.0


def _onset(path: ContactSolution, mu: float):
    """(k, F, lo, hi, limit): the first state k > 0 of a pull path where the grasp lets go,
    the pull F there, and the bracket [pull_{k−1}, pull_k]; None when it never does.

    ``limit`` "slip": every contact point slides at state k; F is interpolated linearly in the
    friction reserve between states k − 1 and k. ``limit`` "limit point": state k is unstable
    (a negative eigenvalue of the tangent: the pull path passed a maximum of the pull and
    jumped); F is the pull of the last stable state k − 1. (State 0, the closed grasp, is not
    tested for slip: points that slid while the object was drawn in stick again when the pull
    reverses their sliding.)"""
    prev = _reserve(path.points(0), mu) if len(path) else 1.0
    for k in range(1, len(path)):
        lo, hi = float(path.travel[k - 1]), float(path.travel[k])
        if path.negative_eigenvalues[k] > path.negative_eigenvalues[0]:
            return k, lo, lo, hi, "limit point"
        r = _reserve(path.points(k), mu)
        if r <= SLIDE_RTOL:
            # the largest reserve falls to (about) zero between the two states
            frac = min(prev / (prev - r), 1.0) if prev > r else 1.0
            return k, lo + frac * (hi - lo), lo, hi, "slip"
        prev = r
    return None


def _pull(closed: GraspSolution, start: ContactSolution, pulled: _Body, max_force: float, steps: int,
          min_step: float, options: dict) -> tuple[ContactSolution, bool]:
    """One pull path from the last state of ``start`` up to ``max_force`` in ``steps`` equal
    steps, ended early at the first state where the grasp lets go (``solve_contact``'s
    ``stop_at_slip``, the test of :func:`_onset`: nothing beyond it is needed, and the steps
    past it, where no equilibrium exists, would be cut down to ``min_step`` in vain): (the
    path, whether it ended without error, at ``max_force`` or where the grasp let go). A path
    that stops (no equilibrium found down to ``min_step`` of a step) is returned as far as
    it converged."""
    try:
        path = solve_contact(closed.gripper.model, [pulled], surface=closed.gripper.surface, travel=max_force,
                             steps=steps, start=start, min_step=min_step, stop_at_slip=SLIDE_RTOL, **options)
    except ConvergenceError as e:
        path = e.solution
        if path is None or len(path) == 0:
            raise
        return path, False
    return path, True


def _all_sliding(points, mu: float) -> bool:
    """Every contact point at the friction limit |λt| = μλn (to SLIDE_RTOL of it)."""
    return all(abs(p.tangential_force) >= mu * p.force * (1 - SLIDE_RTOL) - 1e-12 for p in points)


def _preloaded(closed: GraspSolution, preload: np.ndarray, steps: int, options: dict):
    """The last closed state with the constant object load ``preload`` (fx, fy, mz) ramped on
    in ``steps`` steps, jaws held: (the loaded path, or None when the grasp slips under it)."""
    x, y, a = (float(v) for v in closed.solution.poses[-1, 0])
    ramp = closed.obj.moved(x=x, y=y, angle=a, load=closed.obj.load, load_rate=tuple(preload))
    try:
        return solve_contact(closed.gripper.model, [ramp], surface=closed.gripper.surface, travel=1.0,
                             steps=steps, start=closed.solution, **options)
    except ConvergenceError as e:
        path = e.solution
        if path is None or len(path) == 0 or not _all_sliding(path.points(len(path) - 1), closed.obj.friction):
            raise
        return None


def _pull_start(closed: GraspSolution, d: np.ndarray, pre: np.ndarray, preload_steps: int, options: dict):
    """(the state a pull starts from, the object with the pull as its load rate), or None when
    the grasp already slips under the preload."""
    start = closed.solution
    if np.any(pre):
        loaded = _preloaded(closed, pre, preload_steps, dict(options))
        if loaded is None:
            return None
        start = loaded
    x, y, a = (float(v) for v in start.poses[-1, 0])
    obj = closed.obj
    return start, obj.moved(x=x, y=y, angle=a, load=tuple(np.asarray(obj.load) + pre), load_rate=(d[0], d[1], 0.0))


def _wrench3(v, name: str) -> np.ndarray:
    w = np.asarray(v, dtype=float).ravel()
    if w.shape == (2,):
        w = np.append(w, 0.0)
    if w.shape != (3,) or not np.all(np.isfinite(w)):
        raise ModelError(f"{name} must be a finite (fx, fy) or (fx, fy, mz), got {v!r}")
    return w


def _unit(direction) -> np.ndarray:
    d = np.asarray(direction, dtype=float).ravel()
    if d.shape != (2,) or not np.all(np.isfinite(d)) or np.linalg.norm(d) == 0:
        raise ModelError(f"direction must be a finite nonzero (dx, dy), got {direction!r}")
    return d / np.linalg.norm(d)


def hold_force(closed: GraspSolution, *, direction: Sequence[float] = (0.0, 1.0), max_force: float = 10.0,
               steps: int = 40, rel_step: float = 0.01, rtol: float = 1e-3,
               preload: Sequence[float] = (0.0, 0.0, 0.0), preload_steps: int = 10, **options: Any) -> HoldForce:
    """Hold the jaws at the last state of ``closed`` and pull the object along
    ``direction`` (unit vector, default +y: out of the grasp toward the fingertips) with a
    growing force until no equilibrium exists.

    ``preload`` (fx, fy[, mz]) [N, N·m] is a constant load on the object besides the pull (its
    weight, say ``(0, -m g)`` for fingertips pointing up): it is ramped on first, in
    ``preload_steps`` steps with the jaws held, and the pull then starts from that state. A grasp
    that slips under the preload alone holds nothing: hold force 0, ``limit="slip"``.

    The hold force is the onset of gross slip: the pull at which every contact point first
    slides (see :class:`HoldForce`). A coarse pass (``steps`` equal steps up to ``max_force``
    [N]) brackets it; two fine passes from the same closed state then take steps of
    ``rel_step`` × F and twice that, up to 1.2 F: the fine one is the answer (the onset
    interpolated in the friction reserve between its last state with a sticking point and its
    first without), their difference its step error. Where a pass finds no equilibrium it cuts
    its step, down to ``rtol`` of a step in the fine passes. ``options`` go to
    :func:`finray_rs.contact.solve_contact`; skin points are placed as in the closing
    (``closed.skin_tol``), and a search whose pull path stops while a point still sticks is
    run again with them 10× and 100× looser.

    Raises:
        ModelError: the object is not free, or ``direction``/``max_force``/``preload`` are invalid.
        ConvergenceError: a pull path stopped while some contact point still sticks (not a
            slip of the whole grasp): its ``solution`` holds the path.
    """
    obj = closed.obj
    if not obj.free:
        raise ModelError("hold_force needs a free object (free=True)")
    d = _unit(direction)
    max_force = float(max_force)
    if not (np.isfinite(max_force) and max_force > 0):
        raise ModelError(f"max_force must be finite and > 0, got {max_force}")
    if not (0 < rel_step <= 0.25):
        raise ModelError(f"rel_step must be in (0, 0.25], got {rel_step}")
    pre = _wrench3(preload, "preload")
    if len(closed.solution) == 0:
        raise ModelError("the grasp has no converged state to pull from")
    options.setdefault("max_jump", np.inf)
    # the closing's skin-point placement, then 10× and 100× looser where a pull path stops
    # while a point still sticks (the settle iteration failing to follow the points)
    tols = [options.pop("skin_tol")] if "skin_tol" in options else [closed.skin_tol * f for f in (1, 10, 100)]
    error: ConvergenceError | None = None
    for tol in tols:
        try:
            return _hold_search(closed, d, pre, max_force, steps, rel_step, rtol, preload_steps,
                                dict(options, skin_tol=tol))
        except ConvergenceError as e:
            error = error or e
    assert error is not None
    raise error


def _hold_search(closed: GraspSolution, d: np.ndarray, pre: np.ndarray, max_force: float, steps: int,
                 rel_step: float, rtol: float, preload_steps: int, options: dict) -> HoldForce:
    """:func:`hold_force` at one skin-point placement."""
    loaded = _pull_start(closed, d, pre, preload_steps, options)
    if loaded is None:
        return HoldForce(0.0, (0.0, 0.0), 0.0, "slip", d, closed.solution, 0)
    start, pulled = loaded
    mu = closed.obj.friction
    # the coarse pass brackets the onset; where it stops before every point slides (Newton
    # cannot follow the last stick-slip changes in its large steps), one step beyond its end
    path, reached = _pull(closed, start, pulled, max_force, steps, 0.1, options)
    hit = _onset(path, mu)
    if hit is None:
        if reached:
            return HoldForce(max_force, (max_force, np.inf), 0.0, "max_force", d, path)
        hi = float(path.travel[-1]) + max_force / steps
    else:
        hi = hit[3]
    n_fine = int(np.ceil(1.2 / rel_step))
    top = min(1.2 * hi, max_force)
    while True:
        found = []
        for n in (n_fine, max(1, n_fine // 2)):
            p, reached = _pull(closed, start, pulled, top, n, rtol, options)
            h = _onset(p, mu)
            if h is None and not reached:
                e = ConvergenceError(
                    f"the pull path stopped at {p.travel[-1]:.6g} N while a contact point still sticks (no "
                    f"equilibrium found in steps of {rtol:g} × {top / n:.3g} N): not a slip of the whole grasp")
                e.solution = p
                raise e
            found.append((p, h))
        fine_hit, half_hit = found[0][1], found[1][1]
        if fine_hit is not None and half_hit is not None:
            break
        if top < max_force:
            # the coarse pass stopped early (its steps too large to get through), or the onset
            # lies just beyond its bracket: the same number of fine steps up to a larger pull
            top = min(1.5 * top, max_force)
            continue
        if fine_hit is None and half_hit is None:
            return HoldForce(max_force, (max_force, np.inf), 0.0, "max_force", d, found[0][0])
        raise ConvergenceError(
            f"the hold force search is inconsistent: of a pass of {n_fine} steps up to {top:.6g} N and one of half "
            "as many, one lets go and the other holds")
    (path_f, (k_f, f_f, lo_f, hi_f, limit)), (_, (_, f_h, _, _, _)) = (found[0][0], fine_hit), (found[1][0], half_hit)
    error = max(0.5 * (hi_f - lo_f) if limit == "slip" else hi_f - lo_f, abs(f_f - f_h))
    return HoldForce(f_f, (lo_f, hi_f), error, limit, d, path_f, k_f)


@dataclass
class MeshEstimate:
    """The mesh error of a number computed on three meshes (see :func:`three_mesh_error`):
    ``value`` on the finest; ``error`` its estimated distance from the mesh limit (same unit;
    inf where a mesh is missing or failed); ``contracting``: did the successive differences
    shrink at the expected order (False: ``error`` is only the largest successive difference,
    no convergence is shown, and the number is reported with ``!``); ``ratio`` the ratio of the
    successive differences (finest pair over the coarser pair; NaN without three values)."""

    value: float
    error: float
    contracting: bool
    ratio: float = float("nan")

    def met(self, target: float) -> bool:
        """Within the relative ``target`` and shown to converge."""
        return self.contracting and self.error <= target * abs(self.value)


def three_mesh_error(values: Sequence[float], order: float = 2.0) -> MeshEstimate:
    """The mesh error of a number from its values on three meshes, coarse to fine, each with
    half the element size of the one before: (F_4h, F_2h, F_h).

    The successive differences d₁ = F_2h − F_4h and d₂ = F_h − F_2h of a sequence converging at
    ``order`` p have the ratio ρ = d₂ / d₁ ≈ 2^−p (0.25 for p = 2). The sequence *contracts at
    the expected order* when 0 < ρ ≤ 2^(1−p) (the same sign, and an observed order of at least
    p − 1); then the error of F_h is the geometric tail of the remaining differences,
    |d₂| ρ̂ / (1 − ρ̂) with ρ̂ = max(ρ, 2^−p) (never below the two-mesh Richardson estimate
    |d₂| / (2^p − 1)). Otherwise (a non-monotone or slowly converging sequence, e.g. 0.4919 /
    0.4950 / 0.4932 N) the two-mesh estimate would understate the error: the estimate is
    refused (``contracting`` False) and the error is the largest successive difference. With
    fewer than three finite values nothing is shown: ``contracting`` False, error |d₂| from
    two values (inf from one)."""
    v = [float(x) for x in values]
    if len(v) < 1 or not math.isfinite(v[-1]):
        return MeshEstimate(v[-1] if v else math.nan, math.inf, False)
    if len(v) < 3 or not all(math.isfinite(x) for x in v[-3:]):
        two = len(v) >= 2 and math.isfinite(v[-2])
        return MeshEstimate(v[-1], abs(v[-1] - v[-2]) if two else math.inf, False)
    f4, f2, f1 = v[-3:]
    d1, d2 = f2 - f4, f1 - f2
    if d1 == 0.0 and d2 == 0.0:
        return MeshEstimate(f1, 0.0, True, 0.0)
    rho0 = 2.0 ** -order
    rho = d2 / d1 if d1 != 0.0 else math.inf
    if 0.0 < rho <= 2.0 * rho0:
        r = max(rho, rho0)
        return MeshEstimate(f1, abs(d2) * r / (1.0 - r), True, rho)
    return MeshEstimate(f1, max(abs(d1), abs(d2)), False, rho)


@dataclass
class RequiredFriction:
    """The smallest friction coefficient that holds a given pull: ``mu`` (the midpoint of
    ``bracket``), ``bracket`` (μ that slipped, μ that held), ``error`` (half the bracket);
    ``pull`` [N] and ``direction`` as asked; ``trials`` the (μ, held) pairs tried, in order."""

    mu: float
    bracket: tuple[float, float]
    error: float
    pull: float
    direction: np.ndarray
    trials: list

    def __repr__(self) -> str:
        return f"RequiredFriction(μ = {self.mu:.4g} ± {self.error:.1g} for {self.pull:.6g} N)"


def required_friction(gripper: Gripper, obj: _Body, *, travel: float, pull: float, steps: int = 20,
                      direction: Sequence[float] = (0.0, 1.0), preload: Sequence[float] = (0.0, 0.0, 0.0),
                      pull_steps: int = 20, mu_max: float = 2.0, atol: float = 1e-3,
                      **options: Any) -> RequiredFriction:
    """The friction coefficient needed to hold ``pull`` [N] along ``direction`` after closing
    ``gripper`` by ``travel`` [m] (``steps`` steps) on the free object ``obj``, with the object
    also carrying ``preload`` (see :func:`hold_force`).

    μ enters the closing and the pull, so each trial μ is a whole grasp: close with that μ,
    ramp on the preload, then pull to ``pull`` in ``pull_steps`` steps; it *holds* when every
    step has an equilibrium with a sticking contact point (the hold force's onset of gross slip,
    :class:`HoldForce`, is not reached). Bisection on μ in [0, ``mu_max``] to ``atol``: it assumes that a
    grasp that holds at μ holds at every larger μ (Coulomb's cone only grows), which the trials
    check (a held μ below a slipped one raises ``ConvergenceError``). About
    log2(``mu_max``/``atol``) grasps: ~11 at the defaults.

    Raises:
        ModelError: bad ``pull``/``mu_max``/``atol``/``direction``, or ``obj`` not free.
        ContactError: the pull is not held even at ``mu_max``.
        ConvergenceError: a trial stopped for another reason than slip (``.solution`` its path),
            or the trials contradict the monotonicity above.
    """
    from .errors import ContactError

    pull = float(pull)
    if not (np.isfinite(pull) and pull > 0):
        raise ModelError(f"pull must be finite and > 0, got {pull}")
    if not (np.isfinite(mu_max) and mu_max > 0) or not (np.isfinite(atol) and 0 < atol < mu_max):
        raise ModelError(f"need 0 < atol < mu_max, got atol={atol}, mu_max={mu_max}")
    if not obj.free:
        raise ModelError("required_friction needs a free object (free=True)")
    d = _unit(direction)
    pre = _wrench3(preload, "preload")
    options.setdefault("max_jump", np.inf)
    trials: list[tuple[float, bool]] = []

    def holds(mu: float) -> bool:
        closed = grasp(gripper, obj.moved(friction=mu), travel=travel, steps=steps, **options)
        pulling = dict(options, skin_tol=options.get("skin_tol", closed.skin_tol))
        loaded = _pull_start(closed, d, pre, pull_steps, pulling)
        ok = False
        if loaded is not None:
            path, reached = _pull(closed, loaded[0], loaded[1], pull, pull_steps, 1e-5, pulling)
            # held: the whole pull has equilibria, and at none of them does every point slide
            ok = reached and _onset(path, mu) is None
        if any(m < mu and held for m, held in trials if not ok) or any(m > mu and not held for m, held in trials if ok):
            raise ConvergenceError(f"the grasp held at a smaller μ than one it slipped at ({trials + [(mu, ok)]}): "
                                   "the hold is not monotone in μ here; no required friction is defined")
        trials.append((mu, ok))
        return ok

    if not holds(mu_max):
        raise ContactError(f"a pull of {pull:.6g} N is not held even at μ = {mu_max:g} (raise mu_max?)")
    lo, hi = 0.0, float(mu_max)
    while hi - lo > atol:
        mid = 0.5 * (lo + hi)
        if holds(mid):
            hi = mid
        else:
            lo = mid
    return RequiredFriction(0.5 * (lo + hi), (lo, hi), 0.5 * (hi - lo), pull, d, trials)
