"""Beam-model options that account for the finite size of the Fin-Ray finger's joints.

Plain beam theory treats every junction as a point; the real finger is a solid whose
strips overlap at every junction and merge into a wedge at the tip. :class:`JointFinRay`
builds the beam model of a :class:`finray_rs.FinRay` (same geometry, loads, node numbering
of junctions) with these options:

* ``rigid_zones`` (factor ζ ≥ 0; 0 = the plain model's point joints; default 0.38): near each
  junction, a member is rigid over ζ times the length on which the other member's strip overlaps
  it (:func:`overlap_length`). On member m (thickness h_m, direction d away from the junction)
  meeting member n (thickness h_n, direction d₂) at the angle γ between d and d₂, that length
  is h_n / (2 sin γ) + (h_m / 2) cot γ: where n's footprint on m's inner face ends (for a side
  member, the footprint of the rib is shifted toward the rib's acute side by (h_m / 2) cot γ),
  or, for a rib, where its far edge leaves the side's strip (the larger of the two sides'
  values). At right angles it is h_n / 2 either way. The tip uses the same rule with the top
  angle. A rigid zone is one beam element with E·A and E·I times ``rigid_factor`` (1e3), so
  the model stays a plain co-rotational frame.
* ``timoshenko``: shear-deformable elements (κ = 5/6, G = E/(2(1+ν))).
* ``modulus``: "plane_stress" (E, the default) or "plane_strain" (E / (1 − ν²), the modulus of a
  strip whose width b ≫ h keeps its cross-section from contracting sideways).
* ``load_at``: where a force "at Ci" acts. "surface" (the default): on the contact side's outer
  face, h/2 from the centerline — where a contact force acts, and where the continuum reference
  applies it. The face point is a node joined to Ci by a rigid arm (one element of length h/2
  normal to the contact side, E·A, E·I and κGA times ``rigid_factor``; it lies inside the contact
  strip and is not part of its skin). So when the junction turns by θ the dead force F has the
  moment F·(h/2)·sin θ about the centerline, which a centerline load lacks (0.23 rad at C1 under
  0.8 N on the default finger: the C1 load's error then no longer grows with the force).
  "centerline": at the junction node itself (the paper's point load).

SI units; angles in radians. Needs only the compiled core.
"""

from __future__ import annotations

import numpy as np

from ._validate import MAX_MESH_ELEMENTS, boolean, integer, number
from .errors import ModelError
from .finray import FinRay
from .model import Model
from .solution import Solution

__all__ = ["JointFinRay", "DEFAULT_RIGID_ZONES", "MIN_ZONE", "MODELS", "build_finger", "overlap_length"]

#: The beam models a command can use: "joint" (:class:`JointFinRay`, the validated model,
#: the default of every command) and "paper" (:class:`finray_rs.FinRay`, the paper's plain
#: model: point joints, Euler–Bernoulli).
MODELS = ("joint", "paper")

#: The rigid-zone factor ζ of :class:`JointFinRay` (module docstring; fitted, docs/validation.md).
DEFAULT_RIGID_ZONES = 0.38

#: Rigid zones shorter than this fraction of their segment are dropped (a point joint).
MIN_ZONE = 1e-6


def _unit(v):
    return v / np.linalg.norm(v)


def overlap_length(h_other: float, h_self: float, sin_g: float, cos_g: float) -> float:
    """Length [m] along a member (thickness ``h_self``) from a junction over which the other
    member's strip (thickness ``h_other``) overlaps it: h_other / (2 sin γ) + (h_self / 2) cot γ,
    γ the angle between the two centerlines' directions away from the junction (``sin_g`` > 0,
    ``cos_g`` signed). The other member's strip crosses this member's face on the other's side
    (offset h_self / 2 from the centerline) over h_other / sin γ, centred (h_self / 2) cot γ
    from the junction toward the acute side: the overlap ends there. For a member that ends at
    the junction (a rib) the larger of the two sides' values is where its far edge leaves the
    side's strip. Never negative (0 when the overlap lies wholly behind the junction)."""
    return max(h_other / (2.0 * sin_g) + 0.5 * h_self * cos_g / sin_g, 0.0)


class JointFinRay:
    """A Fin-Ray finger beam model with finite-size joints (see the module docstring).

    Args:
        rigid_zones: ζ, the fraction of the geometric overlap length made rigid at the rib
            junctions (0 = point joints, the plain model). Default 0.38, the one fitted factor:
            with ``timoshenko=True`` and ``load_at="surface"``, the ζ of least mean |error| of
            |d| against the mesh-converged continuum of the default finger (loads at C1..C4,
            every junction and the tip); every other scene is held out (docs/validation.md). A zone shorter than :data:`MIN_ZONE` (1e-6) of its
            segment is dropped: the joint is a point joint there.
        tip_zone: ζ at the tip (default: ``rigid_zones``).
        load_at: "surface" (default) or "centerline": where :meth:`point_load` puts a force at
            Ci, i = 1..k (module docstring); C0 and the tip T are always loaded at their node.
        modulus: "plane_stress" or "plane_strain"; nu: Poisson's ratio (plane strain, shear
            modulus G = E/(2(1+ν))).
        timoshenko: shear-deformable elements with κGA, κ = ``shear_factor`` (5/6, a
            rectangle), default True; False = Euler–Bernoulli (the plain model). With
            ``rigid_zones=0, timoshenko=False`` (and the plane-stress modulus) the model
            is the plain :class:`FinRay`.
        elems_per_segment: flexible beam elements per segment (between the rigid zones);
            the mesh is capped at 1e7 elements like :class:`FinRay` (:class:`ModelError`).
        segment_elems: optional per-segment counts of flexible elements overriding
            ``elems_per_segment``: 3k + 2 ints >= 1 in :class:`FinRay`'s segment order
            (contact segments C0-C1 .. Ck-T, back segments B0-B1 .. Bk-T, ribs 1..k); see
            :mod:`finray_rs.adaptive`.
        rigid_factor: stiffness multiplier of a rigid zone element.
        **finray: FinRay parameters (height, width | top_angle, n_crossbeams, inclination,
            connection, E, b, h), scalars or member dicts as for FinRay.

    Attributes: ``model`` (the :class:`Model`), ``nodes`` (n, 2), ``elements`` (m, 2),
    ``contact_junctions`` / ``back_junctions`` (k + 2,) node indices, ``finger`` (the FinRay
    that fixed the geometry), ``zones`` (dict (segment, end) -> zone length [m]),
    ``load_nodes`` (dict i -> node index where a force at Ci acts; the surface nodes are the
    last k nodes, their arms the last k elements, with ``load_at="surface"``).
    """

    def __init__(
        self,
        *,
        rigid_zones: float = DEFAULT_RIGID_ZONES,
        tip_zone: float | None = None,
        load_at: str = "surface",
        modulus: str = "plane_stress",
        nu: float = 0.3,
        timoshenko: bool = True,
        shear_factor: float = 5.0 / 6.0,
        elems_per_segment: int = 8,
        segment_elems=None,
        rigid_factor: float = 1e3,
        **finray,
    ):
        for key in ("elems_per_segment", "segment_elems"):
            if key in finray:  # pragma: no cover - the signature takes them
                raise ModelError(f"{key} is given twice")
        rigid_zones = number("rigid_zones", rigid_zones, nonnegative=True, error=ModelError)
        tip_zone = rigid_zones if tip_zone is None else number("tip_zone", tip_zone, nonnegative=True, error=ModelError)
        if not isinstance(load_at, str) or load_at not in ("surface", "centerline"):
            raise ModelError(f'load_at must be "surface" or "centerline", got {load_at!r}')
        if not isinstance(modulus, str) or modulus not in ("plane_stress", "plane_strain"):
            raise ModelError(f'modulus must be "plane_stress" or "plane_strain", got {modulus!r}')
        nu = number("nu", nu, error=ModelError)
        if not -1 < nu < 0.5:
            raise ModelError(f"nu must be in (-1, 0.5), got {nu!r}")
        timoshenko = boolean("timoshenko", timoshenko, error=ModelError)
        shear_factor = number("shear_factor", shear_factor, positive=True, error=ModelError)
        rigid_factor = number("rigid_factor", rigid_factor, positive=True, error=ModelError)
        elems_per_segment = integer("elems_per_segment", elems_per_segment, maximum=MAX_MESH_ELEMENTS, error=ModelError)
        f = FinRay(**finray, elems_per_segment=1)
        n_segments = 3 * f.n_crossbeams + 2
        if segment_elems is not None:
            try:
                seg = list(segment_elems)
            except TypeError:
                raise ModelError(f"segment_elems must be a sequence of ints >= 1, got {segment_elems!r}") from None
            if len(seg) != n_segments:
                raise ModelError(f"segment_elems has {len(seg)} entries, expected 3k + 2 = {n_segments}")
            counts = [integer(f"segment_elems[{j}]", c, maximum=MAX_MESH_ELEMENTS, error=ModelError)
                      for j, c in enumerate(seg)]
        else:
            counts = [elems_per_segment] * n_segments
        if sum(c + 2 for c in counts) > MAX_MESH_ELEMENTS:
            raise ModelError(
                f"{'segment_elems' if segment_elems is not None else f'elems_per_segment = {elems_per_segment}'} "
                f"with n_crossbeams = {f.n_crossbeams} gives "
                f"more than {MAX_MESH_ELEMENTS} elements (as FinRay, the mesh size is capped)"
            )
        self.finger = f
        k = f.n_crossbeams
        X = f.nodes
        cj, bj = f.contact_junctions, f.back_junctions
        # member properties from the one-element-per-segment finger: element order is
        # contact segments (k+1), back segments (k+1), ribs (k)
        E, A, I = f.E.copy(), f.A.copy(), f.I.copy()
        G = E / (2.0 * (1.0 + nu))  # the material's shear modulus, either plane
        if modulus == "plane_strain":
            E = E / (1.0 - nu * nu)
        h = np.sqrt(12.0 * I / A)
        segs = []  # (node a, node b, element index in f)
        segs += [(cj[j], cj[j + 1], j) for j in range(k + 1)]
        segs += [(bj[j], bj[j + 1], k + 1 + j) for j in range(k + 1)]
        segs += [(cj[j], bj[j], 2 * (k + 1) + j - 1) for j in range(1, k + 1)]
        for a, b_, e in segs:
            if set(f.elements[e]) != {a, b_}:
                raise RuntimeError("unexpected FinRay element order")  # pragma: no cover
        # every junction's members: node -> list of (segment index, direction away from node)
        at: dict = {}
        for s, (a, b_, _) in enumerate(segs):
            d = _unit(X[b_] - X[a])
            at.setdefault(int(a), []).append((s, d))
            at.setdefault(int(b_), []).append((s, -d))
        zones = {}
        base = {int(cj[0]), int(bj[0])}
        for node, members in at.items():
            for s, d in members:
                a_len = 0.0
                if node not in base:
                    for s2, d2 in members:
                        if s2 == s or abs(abs(d @ d2) - 1.0) < 1e-9:
                            continue  # itself, or the collinear continuation of the same side
                        sin_g = abs(d[0] * d2[1] - d[1] * d2[0])
                        a_len = max(a_len, overlap_length(h[segs[s2][2]], h[segs[s][2]], sin_g, float(d @ d2)))
                factor = tip_zone if node == int(f.tip) else rigid_zones
                zone = factor * a_len
                # A zone shorter than MIN_ZONE of its segment is a point joint (its effect is
                # below that relative size; as an element it would be degenerate).
                seg_len = float(np.linalg.norm(X[segs[s][1]] - X[segs[s][0]]))
                zones[(s, 0 if segs[s][0] == node else 1)] = zone if zone >= MIN_ZONE * seg_len else 0.0
        # build the mesh
        nodes = [p for p in X]
        elements, eE, eA, eI, eGA = [], [], [], [], []
        releases = []
        rel_src = f.releases
        for s, (a, b_, e) in enumerate(segs):
            L = float(np.linalg.norm(X[b_] - X[a]))
            za, zb = zones[(s, 0)], zones[(s, 1)]
            if za + zb >= 0.9 * L:
                raise ModelError(f"rigid zones ({za:.3g} + {zb:.3g} m) leave no flexible part of a {L:.3g} m segment")
            ts = [0.0] + ([za / L] if za > 0 else [])
            ts += list(np.linspace(za / L, 1 - zb / L, counts[s] + 1)[1:-1])
            ts += ([1 - zb / L] if zb > 0 else []) + [1.0]
            ids = [int(a)]
            for t in ts[1:-1]:
                nodes.append(X[a] + t * (X[b_] - X[a]))
                ids.append(len(nodes) - 1)
            ids.append(int(b_))
            n_el = len(ids) - 1
            for j in range(n_el):
                rigid = (j == 0 and za > 0) or (j == n_el - 1 and zb > 0)
                c = rigid_factor if rigid else 1.0
                elements.append((ids[j], ids[j + 1]))
                eE.append(E[e] * c)
                eA.append(A[e])
                eI.append(I[e])
                eGA.append(shear_factor * G[e] * A[e] * c)
                releases.append((bool(rel_src[e, 0]) and j == 0, bool(rel_src[e, 1]) and j == n_el - 1))
        # the load points on the contact side's outer face (load_at="surface"), after every
        # segment's nodes and elements so that those keep their indices
        load_nodes = {i: int(cj[i]) for i in range(k + 2)}
        if load_at == "surface":
            for i in range(1, k + 1):
                c = int(cj[i])
                d = _unit(X[cj[i + 1]] - X[cj[i - 1]])  # the contact side's direction at Ci
                n_out = np.array([-d[1], d[0]])
                if n_out @ (X[bj[i]] - X[c]) > 0:
                    n_out = -n_out  # the outer face is the one away from the back side
                e = i - 1  # the contact segment C(i-1)-Ci: the contact side's section at Ci
                nodes.append(X[c] + 0.5 * h[e] * n_out)
                load_nodes[i] = len(nodes) - 1
                elements.append((c, load_nodes[i]))
                eE.append(E[e] * rigid_factor)
                eA.append(A[e])
                eI.append(I[e])
                eGA.append(shear_factor * G[e] * A[e] * rigid_factor)
                releases.append((False, False))
        self.load_nodes = load_nodes
        self.nodes = np.array(nodes)
        self.elements = np.array(elements, dtype=np.int64)
        self.height, self.width, self.top_angle = f.height, f.width, f.top_angle
        self.inclination, self.connection, self.tip = f.inclination, f.connection, f.tip
        self.elems_per_segment = int(elems_per_segment)
        self.segment_elems = None if segment_elems is None else tuple(counts)
        self.options = {"rigid_zones": rigid_zones, "tip_zone": tip_zone, "load_at": load_at, "modulus": modulus, "nu": nu,
                        "timoshenko": timoshenko, "shear_factor": shear_factor, "rigid_factor": rigid_factor}
        self.contact_junctions = np.asarray(cj)
        self.back_junctions = np.asarray(bj)
        self.n_crossbeams = k
        self.zones = zones
        self.model = Model(
            self.nodes,
            self.elements,
            E=np.array(eE),
            A=np.array(eA),
            I=np.array(eI),
            supports={int(cj[0]): "clamped", int(bj[0]): "clamped"},
            releases=np.array(releases, dtype=bool),
            shear=np.array(eGA) if timoshenko else None,
        )

    def node(self, i: int) -> int:
        """Node index of contact-side junction Ci (0 = C0, k + 1 = T)."""
        return self.finger.node(i)

    def point_load(self, i: int, force) -> np.ndarray:
        """(n, 3) loads: the dead force at Ci: a magnitude F [N] = (F, 0), or (fx, fy) [N], on
        the node ``load_nodes[i]`` (the outer face's point with ``load_at="surface"``)."""
        from .finray import force_vector

        loads = np.zeros((len(self.nodes), 3))
        node = self.node(i)  # checks i
        loads[self.load_nodes.get(int(i), node), :2] = force_vector(force)
        return loads

    def solve(self, node: int, force, **options) -> Solution:
        """Equilibrium under ``force`` [N] at contact junction ``node`` (see Model.solve)."""
        from .selfcontact import stop_at_self_contact

        loads = self.point_load(node, force)
        return stop_at_self_contact(self, self.model.solve(loads, **options), loads)

    def solve_displacement(self, node: int, target: float, dof="u", **options) -> Solution:
        """Displacement control of junction ``node``: its ``dof`` ("u" or "w") goes to
        ``target`` [m], the push [N] is the unknown (``load_factors``); raises
        SelfContactError at a self-contact (:func:`finray_rs.selfcontact.solve_displacement`)."""
        from .selfcontact import solve_displacement

        return solve_displacement(self, node, target, dof, **options)

    def solve_many(self, cases, **options) -> list:
        """Solve many ``(node, force)`` cases (force [N] at contact junction Ci) in parallel;
        each result equals ``self.solve(node, force)`` bit for bit. Options as
        :func:`finray_rs.batch.solve_load_cases`. Returns [Solution]."""
        from .batch import solve_load_cases
        from .selfcontact import stop_many_at_self_contact

        loads = [self.point_load(i, f) for i, f in cases]
        keep = bool(options.get("return_exceptions", False))
        results = solve_load_cases(self.model, loads, **{**options, "return_exceptions": True})
        return stop_many_at_self_contact(self, results, loads, keep)

    def max_allowable_force(self, i: int, **options):
        """Maximum allowable force [N] at contact junction Ci: the first critical point (or
        self-contact) on the path of a dead load (F, 0) there, by arc-length path following.
        Options and result as :meth:`finray_rs.FinRay.max_allowable_force`."""
        from .stability import max_allowable_force

        return max_allowable_force(self, i, **options)

    def plot(self, solution=None, **options):
        """Draw the finger (and a solution's deformed state): :func:`finray_rs.plot_frame.plot`."""
        from .plot_frame import plot

        return plot(self, solution, **options)

    def __repr__(self) -> str:
        o = self.options
        mesh = (f"segment_elems={list(self.segment_elems)}" if self.segment_elems
                else f"elems_per_segment={self.elems_per_segment}")
        return (
            f"JointFinRay(height={self.height}, width={self.width:.6g}, n_crossbeams={self.n_crossbeams}, "
            f"inclination={np.degrees(self.inclination):.3g} deg, connection={self.connection!r}, "
            f"rigid_zones={o['rigid_zones']:g}, load_at={o['load_at']!r}, timoshenko={o['timoshenko']}, modulus={o['modulus']!r}, {mesh})"
        )


def build_finger(model: str, params: dict, *, elems_per_segment: int | None = None, segment_elems=None):
    """The finger of ``params`` (FinRay keyword arguments, radians, no mesh keywords) in the
    beam model ``model`` ("joint": :class:`JointFinRay` with its defaults; "paper":
    :class:`finray_rs.FinRay`), meshed with ``elems_per_segment`` or ``segment_elems``.
    Raises :class:`ModelError` for an unknown model."""
    if not isinstance(model, str) or model not in MODELS:
        raise ModelError(f"model must be one of {', '.join(map(repr, MODELS))}, got {model!r}")
    mesh: dict = {}
    if segment_elems is not None:
        mesh["segment_elems"] = list(segment_elems)
    if elems_per_segment is not None:
        mesh["elems_per_segment"] = int(elems_per_segment)
    if model == "paper":
        return FinRay(**params, **mesh)
    return JointFinRay(**params, **mesh)
