"""Contact: a finger (or any planar frame) pressed by rigid bodies, with Coulomb friction.

Rigid bodies (:class:`Circle`, :class:`Ellipse`, :class:`Box`, :class:`HalfPlane`,
:class:`RoundedPolygon`, :class:`Polygon`) each have a pose (x, y, angle), a Coulomb
``friction`` coefficient and either a ``motion`` (the change of the pose per unit of travel,
(dx, dy) or (dx, dy, dangle)) or ``free=True``: a free body's pose is unknown, in equilibrium
under the contact forces and its ``load`` (+ travel × ``load_rate``). Supported dofs of the
finger may move with the travel too (``base_motion``: a gripper's jaw carrying the finger).
:func:`solve_contact` follows the travel from 0 to ``travel`` and returns the equilibrium path
with the contact forces: exact contact and friction conditions (no penalty), solved inside the
sparse Newton of the core (see ``docs/contact.md``).

Units: SI (m, N, rad). Forces are those the bodies exert on the finger, in the global frame.

    >>> import finray_rs as fr
    >>> from finray_rs.contact import Circle, solve_contact
    >>> finger = fr.FinRay()
    >>> y = finger.nodes[finger.node(2), 1]              # height of C2
    >>> cyl = Circle(0.010, x=-0.0005 - 0.010, y=y, motion=(1.0, 0.0))
    >>> sol = solve_contact(finger, [cyl], travel=0.010, steps=10)
    >>> fx, fy = sol.force()[-1]                          # N, at 10 mm of travel
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple, Sequence

import numpy as np

from . import _core
from .errors import ContactError, ConvergenceError, ModelError, OptionsError
from .model import Model
from .selfcontact import SelfContactError, member_thickness

__all__ = [
    "Circle",
    "Ellipse",
    "Box",
    "HalfPlane",
    "RoundedPolygon",
    "Polygon",
    "Surface",
    "ContactPoint",
    "ContactSolution",
    "contact_surface",
    "solve_contact",
]


def _motion(m) -> tuple[float, float, float]:
    m = tuple(float(v) for v in m)
    if len(m) == 2:
        m = (m[0], m[1], 0.0)
    if len(m) != 3:
        raise ModelError(f"motion must be (dx, dy) or (dx, dy, dangle), got {m}")
    return m  # type: ignore[return-value]


def _wrench(v, name: str) -> tuple[float, float, float]:
    w = tuple(float(x) for x in v)
    if len(w) == 2:
        w = (w[0], w[1], 0.0)
    if len(w) != 3 or not all(np.isfinite(w)):
        raise ModelError(f"{name} must be finite (Fx, Fy) or (Fx, Fy, M), got {v}")
    return w  # type: ignore[return-value]


class _Body:
    """A rigid body: pose (x [m], y [m], angle [rad]), Coulomb ``friction`` coefficient μ ≥ 0,
    and either ``motion`` (the pose change per unit of travel) or ``free=True`` with ``load``
    (Fx [N], Fy [N], M [N·m] about the body frame's origin, world axes) plus travel ×
    ``load_rate``: the body's pose is then an unknown, in equilibrium under that load and the
    contact forces."""

    _kind = ""

    def __init__(self, *, x: float = 0.0, y: float = 0.0, angle: float = 0.0,
                 friction: float = 0.0, motion: Sequence[float] = (0.0, 0.0, 0.0),
                 free: bool = False, load: Sequence[float] = (0.0, 0.0, 0.0),
                 load_rate: Sequence[float] = (0.0, 0.0, 0.0)):
        self.x, self.y, self.angle = float(x), float(y), float(angle)
        self.friction = float(friction)
        self.motion = _motion(motion)
        self.free = bool(free)
        self.load = _wrench(load, "load")
        self.load_rate = _wrench(load_rate, "load_rate")
        if not self.free and (any(self.load) or any(self.load_rate)):
            raise ModelError("a load acts only on a free body: pass free=True")

    def _params(self) -> list[float]:
        return []

    def _vertices(self) -> np.ndarray:
        return np.zeros((0, 2))

    def _tuple(self):
        return (
            self._kind,
            [float(v) for v in self._params()],
            np.ascontiguousarray(self._vertices(), dtype=float).reshape(-1, 2),
            [self.x, self.y, self.angle],
            list(self.motion),
            self.friction,
            (list(self.load), list(self.load_rate)) if self.free else None,
        )

    def moved(self, **changes) -> "_Body":
        """A copy with some attributes changed (e.g. ``x=...``, ``free=True``)."""
        import copy

        out = copy.copy(self)
        for k, v in changes.items():
            if not hasattr(out, k):
                raise ModelError(f"{type(self).__name__} has no attribute {k!r}")
            setattr(out, k, v)
        out.motion = _motion(out.motion)
        out.load = _wrench(out.load, "load")
        out.load_rate = _wrench(out.load_rate, "load_rate")
        return out

    def pose(self, travel: float) -> tuple[float, float, float]:
        """Pose (x, y, angle) at ``travel`` [m]."""
        dx, dy, da = self.motion
        return (self.x + travel * dx, self.y + travel * dy, self.angle + travel * da)

    def __repr__(self) -> str:
        size = ", ".join(f"{v:.6g}" for v in self._params())
        drive = f"free, load={self.load}" if self.free else f"motion={self.motion}"
        return (f"{type(self).__name__}({size}{', ' if size else ''}x={self.x:.6g}, y={self.y:.6g}, "
                f"angle={self.angle:.6g}, friction={self.friction:.6g}, {drive})")


class Circle(_Body):
    """A disc (a cylinder seen end-on) of ``radius`` [m] centred at (x, y)."""

    _kind = "circle"

    def __init__(self, radius: float, **pose):
        super().__init__(**pose)
        self.radius = float(radius)

    def _params(self):
        return [self.radius]


class Ellipse(_Body):
    """An ellipse with semi-axes ``a`` (along the body's x) and ``b`` [m], centred at (x, y)."""

    _kind = "ellipse"

    def __init__(self, a: float, b: float, **pose):
        super().__init__(**pose)
        self.a, self.b = float(a), float(b)

    def _params(self):
        return [self.a, self.b]


class Box(_Body):
    """A box of ``width`` × ``height`` [m] (body x, y) centred at (x, y), corners rounded by
    ``fillet`` [m] (0: sharp)."""

    _kind = "box"

    def __init__(self, width: float, height: float, fillet: float = 0.0, **pose):
        super().__init__(**pose)
        self.width, self.height, self.fillet = float(width), float(height), float(fillet)

    def _params(self):
        return [self.width, self.height, self.fillet]


class HalfPlane(_Body):
    """The solid half-plane below the body frame's x axis (a palm, a table): with the default
    pose, y ≤ 0."""

    _kind = "half_plane"


class RoundedPolygon(_Body):
    """A convex polygon (``vertices`` (v, 2) [m], counter-clockwise, in the body frame)
    rounded by ``radius`` [m] ≥ 0."""

    _kind = "rounded_convex"

    def __init__(self, vertices, radius: float = 0.0, **pose):
        super().__init__(**pose)
        self.vertices = np.asarray(vertices, dtype=float)
        self.radius = float(radius)

    def _params(self):
        return [self.radius]

    def _vertices(self):
        return self.vertices


class Polygon(_Body):
    """Any simple closed polyline (``vertices`` (v, 2) [m] in the body frame; the last joins
    the first), convex or not."""

    _kind = "polygon"

    def __init__(self, vertices, **pose):
        super().__init__(**pose)
        self.vertices = np.asarray(vertices, dtype=float)

    def _vertices(self):
        return self.vertices


@dataclass(frozen=True)
class Surface:
    """The skin that may touch: ``elements`` (in order along the surface), the ``side`` of
    each (+1: left of the element's first-to-second-node direction, -1: right) and the skin's
    ``offset`` from the centerline [m] (h/2 for a member of thickness h)."""

    elements: np.ndarray
    side: np.ndarray
    offset: np.ndarray


def contact_surface(finger) -> Surface:
    """The outer skin of a finger's contact side (the line x = 0 from C0 to the tip), from the
    base up: the elements whose two undeformed nodes lie on it, the skin facing -x, offset h/2
    of each element (h = √(12 I/A), exact for the rectangular members of a finger)."""
    nodes = np.asarray(finger.nodes, float)
    els = np.asarray(finger.elements)
    scale = float(np.ptp(nodes[:, 1])) or 1.0
    on = np.all(np.abs(nodes[els][:, :, 0]) <= 1e-9 * scale, axis=1)
    idx = np.flatnonzero(on)
    if idx.size == 0:
        raise ModelError("the finger has no elements on its contact side (x = 0)")
    mid = nodes[els[idx]].mean(axis=1)[:, 1]
    idx = idx[np.argsort(mid)]
    dy = nodes[els[idx, 1], 1] - nodes[els[idx, 0], 1]
    side = np.where(dy > 0, 1.0, -1.0)
    h = member_thickness(finger)
    return Surface(idx.astype(np.int64), side, 0.5 * h[idx])


class ContactPoint(NamedTuple):
    """One active contact point of a state."""

    body: int
    element: int
    node: int  # surface node, or -1 between nodes
    xi: float  # position along the element, 0..1 from its first node
    s: float  # arc length along the surface's undeformed centerline [m]
    position: np.ndarray  # (2,) skin point [m]
    normal: np.ndarray  # (2,) body normal at the point, from the body toward the finger
    force: float  # normal contact force [N], >= 0
    gap: float  # [m], |gap| <= tolerance
    tangent: np.ndarray  # (2,) body tangent at the point (the normal turned +90°)
    tangential_force: float  # friction force [N] along ``tangent`` (|.| <= μ·force)
    force_vector: np.ndarray  # (2,) total contact force on the finger [N]
    slip: float  # slip along the body in the step that ended at this state [m]
    sticking: bool  # friction below its bound, no slip


class ContactSolution:
    """The equilibrium path of a contact solve.

    Per converged state k (``travel[k]`` [m], the first is 0):
    ``displacements`` (k, n, 3) (u, w, θ); ``positions`` (k, n, 2); ``reactions`` (k, n, 3)
    [N, N·m] (force the supports exert); ``iterations``; ``residuals`` (relative equilibrium
    residual); ``penetrations`` (largest overlap of skin and body [m], within the gap
    tolerance); ``negative_eigenvalues`` of the tangent on the active constraints' tangent
    space and ``stable`` (none negative; sliding points counted as frictionless);
    ``min_gaps`` (k, bodies) [m]; ``poses`` (k, bodies, 3) (x, y, angle) of each body;
    ``wrenches`` (k, bodies, 3): force and moment (Fx, Fy [N], M [N·m] about the body
    frame's origin) the finger exerts on each body.
    Contact points: ``points(k)``; totals: ``force()``; regions, line pressure and shear:
    ``regions(k)``, ``pressure(k)``, ``shear(k)``; stick/slip per point in ``points(k)``.
    """

    def __init__(self, d: dict, n_bodies: int):
        self.travel: np.ndarray = d["travel"]
        self.displacements: np.ndarray = d["states"]
        self.nodes: np.ndarray = d["nodes"]
        self.positions: np.ndarray = self.nodes[None, :, :] + self.displacements[:, :, :2]
        self.reactions: np.ndarray = d["reactions"]
        self.iterations: np.ndarray = d["iterations"]
        self.residuals: np.ndarray = d["residuals"]
        self.penetrations: np.ndarray = d["penetrations"]
        self.negative_eigenvalues: np.ndarray = d["negative_eigenvalues"]
        self.stable: np.ndarray = self.negative_eigenvalues == 0
        self.min_gaps: np.ndarray = d["min_gaps"]
        self.poses: np.ndarray = d["poses"]
        # the last state's multipliers, for a solve that continues from it (start=)
        self._final = (d["final_nodes"], d["final_points"])
        self.wrenches: np.ndarray = d["wrenches"]
        self.table: dict = d["contacts"]
        self.surface_nodes: np.ndarray = d["surface_nodes"]
        self.surface_s: np.ndarray = d["surface_s"]
        self.n_bodies = n_bodies
        self.n_iterations = int(d["n_iterations"])
        self.n_factorizations = int(d["n_factorizations"])
        self.n_cuts = int(d["n_cuts"])

    def __len__(self) -> int:
        return len(self.travel)

    def _head(self, n: int) -> "ContactSolution":
        """The first ``n`` states (a copy sharing nothing with this one)."""
        import copy

        out = copy.copy(self)
        for name in ("travel", "displacements", "positions", "reactions", "iterations", "residuals",
                     "penetrations", "negative_eigenvalues", "stable", "min_gaps", "poses", "wrenches"):
            setattr(out, name, getattr(self, name)[:n].copy())
        keep = self.table["state"] < n
        out.table = {key: v[keep].copy() for key, v in self.table.items()}
        return out

    def __repr__(self) -> str:
        if len(self) == 0:
            return "ContactSolution(no converged state)"
        f = np.linalg.norm(self.force()[-1])
        return (
            f"ContactSolution({len(self)} states, travel 0..{1e3 * self.travel[-1]:.4g} mm, "
            f"final |F| = {f:.4g} N, {len(self.points(len(self) - 1))} contact points)"
        )

    def _rows(self, k: int, body: int | None = None) -> np.ndarray:
        t = self.table
        sel = t["state"] == k
        if body is not None:
            sel &= t["body"] == body
        return np.flatnonzero(sel)

    def points(self, k: int, body: int | None = None) -> list[ContactPoint]:
        """The active contact points of state ``k`` (of one body, or all), ordered by arc
        length along the surface."""
        t = self.table
        rows = self._rows(k, body)
        rows = rows[np.argsort(t["s"][rows], kind="stable")]
        return [
            ContactPoint(
                int(t["body"][r]), int(t["element"][r]), int(t["node"][r]), float(t["xi"][r]),
                float(t["s"][r]), t["position"][r], t["normal"][r], float(t["force"][r]),
                float(t["gap"][r]), t["tangent"][r], float(t["tangential_force"][r]),
                t["force_vector"][r], float(t["slip"][r]), bool(t["sticking"][r]),
            )
            for r in rows
        ]

    def force(self, body: int = 0) -> np.ndarray:
        """(k, 2) total force [N] that ``body`` exerts on the finger at each state (normal
        and friction)."""
        t = self.table
        out = np.zeros((len(self), 2))
        sel = t["body"] == body
        np.add.at(out, t["state"][sel], t["force_vector"][sel])
        return out

    def regions(self, k: int, body: int = 0) -> list[tuple[float, float]]:
        """Contact regions of state ``k`` as arc-length intervals (s_start, s_end) [m] along
        the surface's undeformed centerline: runs of contact points with no free surface node
        between them."""
        pts = self.points(k, body)
        if not pts:
            return []
        touching = {p.node for p in pts if p.node >= 0}
        free_s = np.array([s for n, s in zip(self.surface_nodes, self.surface_s) if n not in touching])
        out: list[tuple[float, float]] = []
        start = prev = pts[0].s
        for p in pts[1:]:
            if np.any((free_s > prev) & (free_s < p.s)):
                out.append((start, prev))
                start = p.s
            prev = p.s
        out.append((start, prev))
        return out

    def _tributary(self, pts: list[ContactPoint]) -> np.ndarray:
        s = np.array([p.s for p in pts])
        ss = np.asarray(self.surface_s)
        trib = np.empty(len(pts))
        for i, p in enumerate(pts):
            lo = s[i - 1] if i > 0 else ss[ss < p.s].max(initial=p.s)
            hi = s[i + 1] if i + 1 < len(pts) else ss[ss > p.s].min(initial=p.s)
            trib[i] = 0.5 * (hi - lo) if hi > lo else 1.0
        return trib

    def shear(self, k: int, body: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """Friction per unit length along the skin at state ``k``: (s [m], q [N/m]) at each
        contact point, its tangential force (along the body's tangent) over its tributary
        length, as :meth:`pressure`."""
        return self._per_length(k, body, "tangential_force")

    def pressure(self, k: int, body: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """Line pressure along the skin at state ``k``: (s [m], p [N/m]) at each contact point,
        its force over its tributary length (half the distance to its neighbours in the same
        region; an isolated point: half the distance to the neighbouring surface nodes).
        Beam theory concentrates force at the edges of a contact region, so the pressure
        there grows as the mesh is refined; the force per region converges."""
        return self._per_length(k, body, "force")

    def _per_length(self, k: int, body: int, field: str) -> tuple[np.ndarray, np.ndarray]:
        """(s, field / tributary length) of the contact points of state ``k``."""
        pts = self.points(k, body)
        s = np.array([p.s for p in pts])
        v = np.array([getattr(p, field) for p in pts])
        if len(pts) == 0:
            return s, v
        return s, v / self._tributary(pts)


def solve_contact(
    model_or_finger,
    bodies: Sequence[_Body],
    *,
    travel: float,
    steps: int = 10,
    surface: Surface | None = None,
    tol: float = 1e-8,
    tol_disp: float = 1e-8,
    max_iter: int = 40,
    tol_gap: float = 1e-9,
    skin_tol: float | None = None,
    min_step: float = 1e-6,
    max_states: int = 100_000,
    max_jump: float = 20.0,
    base_motion: Sequence[tuple[int, int, float]] = (),
    start: "ContactSolution | np.ndarray | None" = None,
    stop_at_slip: float | None = None,
) -> ContactSolution:
    """Follow the travel from 0 to ``travel``: bodies move along their motions, free bodies
    take their loads, supported dofs in ``base_motion`` move with the travel.

    Args:
        model_or_finger: a :class:`finray_rs.Model`, :class:`finray_rs.FinRay` or
            :class:`finray_rs.JointFinRay`.
        bodies: rigid bodies; each moves by ``travel × motion`` (or, if free, takes the load
            ``load + travel × load_rate``).
        travel: total travel, >= 0 (m when it drives motions; any unit that ``motion``,
            ``load_rate`` and ``base_motion`` are given per).
        steps: equal travel steps whose ends are states of the path (sub-steps are taken
            where Newton needs them).
        surface: the skin that may touch (default for a finger: its contact side's outer
            skin, :func:`contact_surface`; a plain Model needs one).
        tol, tol_disp, max_iter: Newton tolerances (relative residual; correction in
            translation / model size and rad) and iteration limit.
        tol_gap: gap tolerance at the contact points, as a fraction of the model size
            (bounding-box diagonal): |gap| below it where a point carries force, no node or
            contact point deeper inside a body.
        skin_tol: largest overlap [m] allowed between contact points, where the element's
            cubic skin may dip into a curved body (a discretization error, reported per state
            in ``penetrations``); a deeper dip gets a contact point of its own. Default: 1e-3
            of the skin's thickness (a grasp uses 1e-5: see docs/grasp.md).
        min_step: smallest sub-step, as a fraction of one step.
        max_states: bound on the stored states.
        max_jump: largest node displacement per unit travel in one step; a step that moves
            a node farther (Newton carried the skin across the body, or the finger snapped)
            is cut, and at the smallest step the solve raises ConvergenceError.
        base_motion: (node, dof, rate) triples: supported dof ``dof`` (0 = u, 1 = w, 2 = θ)
            of ``node`` takes the value start + travel × rate.
        start: start from the last state of an earlier solution (or a state (n, 3)) instead
            of the undeformed finger; bodies start at their given poses (for a free body:
            ``sol.poses[-1]``), the slip is measured from there.
        stop_at_slip: end the path early, without an error, at the first state after the
            start where the object is let go: every loaded contact point slides
            (|λt| ≥ (1 − stop_at_slip) μ λn; a frictionless point counts as sliding) or the
            tangent has more negative eigenvalues than at the start. In [0, 1); None or 0: off.
            The hold-force search (:func:`finray_rs.grasp.hold_force`) follows its pull paths
            only up to there.

    Returns:
        :class:`ContactSolution`.

    Raises:
        ContactError: a body overlaps the skin at travel 0 (the message names the element
            and the depth), or presses on a supported point.
        ConvergenceError: a step did not converge even when cut to ``min_step``; its
            ``solution`` holds the converged states.
        SelfContactError: the finger touches itself (two members, or a node below its
            base): its ``solution`` holds the states before.
        ModelError, OptionsError: bad bodies, surface or options.
    """
    model = model_or_finger if isinstance(model_or_finger, Model) else getattr(model_or_finger, "model", None)
    if not isinstance(model, Model):
        raise ModelError(f"solve_contact needs a Model, FinRay or JointFinRay, got {type(model_or_finger).__name__}")
    if surface is None:
        if model_or_finger is model:
            raise ModelError("a plain Model needs surface=Surface(elements, side, offset)")
        surface = contact_surface(model_or_finger)
    bodies = list(bodies)
    for b in bodies:
        if not isinstance(b, _Body):
            raise ModelError(f"bodies must be Circle, Ellipse, Box, HalfPlane, RoundedPolygon or Polygon, got {type(b).__name__}")
    els = np.asarray(surface.elements, dtype=np.int64).ravel()
    side = np.broadcast_to(np.asarray(surface.side, dtype=float), els.shape).copy()
    offset = np.broadcast_to(np.asarray(surface.offset, dtype=float), els.shape).copy()
    for name, v in (("steps", steps), ("max_iter", max_iter), ("max_states", max_states)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
            raise OptionsError(f"{name} must be a positive int, got {v!r}")
    prescribed = []
    for item in base_motion:
        try:
            node, dof, rate = item
            node, dof = int(node), int(dof)
        except (TypeError, ValueError):
            raise ModelError(f"base_motion entries must be (node, dof, rate), got {item!r}") from None
        if not (0 <= node < model.n_nodes and dof in (0, 1, 2)):
            raise ModelError(f"base_motion: no dof {dof} of node {node} (the model has {model.n_nodes} nodes)")
        prescribed.append((3 * node + dof, float(rate)))
    start_state = None
    start_nodes = start_points = None
    if isinstance(start, ContactSolution):
        if len(start) == 0:
            raise ModelError("start: the solution has no converged state")
        start_nodes, start_points = (np.ascontiguousarray(a, dtype=float) for a in start._final)
    if start is not None:
        st = start.displacements[-1] if isinstance(start, ContactSolution) else np.asarray(start, float)
        if st.shape != (model.n_nodes, 3):
            raise ModelError(f"start must be a ContactSolution or a state ({model.n_nodes}, 3), got shape {st.shape}")
        start_state = np.ascontiguousarray(st, dtype=float).ravel()
    d, err = _core.solve_contact(
        model._core, [int(e) for e in els], side, offset, [b._tuple() for b in bodies],
        float(travel), int(steps), float(tol), float(tol_disp), int(max_iter), float(tol_gap),
        0.0 if skin_tol is None else float(skin_tol), float(min_step), int(max_states),
        member_thickness(model), None if model_or_finger is model else 0.0, float(max_jump),
        prescribed, start_state, start_nodes, start_points, 0.0 if stop_at_slip is None else float(stop_at_slip),
    )
    sol = ContactSolution(d, len(bodies)) if "travel" in d else None
    if err is None:
        return sol  # type: ignore[return-value]
    kind, msg = err
    if kind == "contact":
        raise ContactError(msg, sol)
    if kind == "self-contact":
        raise SelfContactError(msg, None, sol)
    if kind == "convergence":
        e = ConvergenceError(msg)
        e.solution = sol
        raise e
    if kind == "options":
        raise OptionsError(msg)
    raise ModelError(msg)
