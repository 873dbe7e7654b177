"""`FinRay`: the Fin-Ray finger of docs/scenes.md §1 (the paper's Section III)."""

from __future__ import annotations

import math
import warnings
from typing import Mapping, Union

import numpy as np

from . import _core
from ._validate import MAX_MESH_ELEMENTS, integer, number
from .errors import ModelError, UnitsWarning
from .model import Model
from .solution import Solution

__all__ = ["FinRay"]

MemberValue = Union[float, Mapping[str, float]]
_MEMBER_KEYS = ("contact", "back", "ribs")


def force_vector(force) -> np.ndarray:
    """(2,) force (fx, fy) [N] from a magnitude F (-> (F, 0), along +x) or a 2-vector."""
    if isinstance(force, (list, tuple, np.ndarray)):
        arr = np.asarray(force, dtype=object)
        if arr.shape != (2,):
            raise ModelError(f"force must be a magnitude in N (along +x) or a vector (fx, fy) in N, got {force!r}")
        return np.array([number("force fx [N]", arr[0], error=ModelError),
                         number("force fy [N]", arr[1], error=ModelError)])
    return np.array([number("force [N]", force, error=ModelError), 0.0])


def _member_params(name: str, value: MemberValue, default: float) -> dict:
    if isinstance(value, Mapping):
        unknown = set(value) - set(_MEMBER_KEYS)
        if unknown:
            raise ModelError(f"{name}: unknown member(s) {sorted(unknown)}; use {list(_MEMBER_KEYS)}")
        return {f"{name}_{k}": number(f"{name}[{k!r}]", value.get(k, default), error=ModelError) for k in _MEMBER_KEYS}
    v = number(name, value, error=ModelError)
    return {f"{name}_{k}": v for k in _MEMBER_KEYS}


#: A finger taller or wider than this [m] draws a :class:`UnitsWarning`.
LARGEST_FINGER = 2.0


def warn_if_not_metres(height: float, width: float) -> None:
    """Warn (:class:`UnitsWarning`) when a finger of ``height`` x ``width`` [m] is larger
    than :data:`LARGEST_FINGER`: most likely given in millimetres."""
    if max(abs(height), abs(width)) > LARGEST_FINGER:
        warnings.warn(
            f"the finger is {height:.4g} m tall and {width:.4g} m wide: finray_rs works in SI "
            "units (m, N, Pa); a geometry given in millimetres is 1000 times too large",
            UnitsWarning, stacklevel=3)


class FinRay:
    """A Fin-Ray finger: contact side, back side and crossbeams (ribs), meshed with beams.

    Frame: X right, Y up, base at Y = 0. Contact side from C0 = (0, 0) to the tip
    T = (0, height); back side from B0 = (width, 0) to T; rib j (1..k) starts at
    Cj = (0, j·height/(k+1)) and runs at ``inclination`` from horizontal to the back side.
    C0 and B0 are clamped.

    Args (SI units; angles in radians):
        height: tip height H [m] (0.072).
        width: base width W [m]; or give ``top_angle`` (W = H tan(top_angle)); neither: 0.040.
        top_angle: angle at the tip between the sides [rad].
        n_crossbeams: number of ribs k (4).
        inclination: rib angle from horizontal [rad], positive = rising toward the back (0).
        connection: "rigid" (ribs share the sides' rotation) or "simple" (pinned rib ends).
        E: Young's modulus [Pa] (2e7); b: out-of-plane width [m] (0.020); h: in-plane
            thickness [m] (0.001). Each a scalar or a dict with keys "contact", "back", "ribs".
        elems_per_segment: beam elements between neighbouring junctions (4).
        top_angle_deg, inclination_deg: the same angles in degrees, instead of radians.
        segment_elems: optional per-segment element counts overriding elems_per_segment:
            3k + 2 ints, in the order contact segments C0-C1 .. Ck-T, back segments B0-B1 ..
            Bk-T, ribs 1..k (see :mod:`finray_rs.adaptive` to choose them for a target).

    Raises :class:`GeometryError` for an impossible finger (a rib that misses the back side
    strictly between B0 and T), :class:`ModelError` for bad numbers.
    """

    def __init__(
        self,
        *,
        height: float = 0.072,
        width: float | None = None,
        top_angle: float | None = None,
        n_crossbeams: int = 4,
        inclination: float = 0.0,
        connection: str = "rigid",
        E: MemberValue = 2e7,
        b: MemberValue = 0.020,
        h: MemberValue = 0.001,
        elems_per_segment: int = 4,
        segment_elems=None,
        top_angle_deg: float | None = None,
        inclination_deg: float | None = None,
    ):
        if top_angle_deg is not None:
            if top_angle is not None:
                raise ModelError("give either top_angle [rad] or top_angle_deg [deg], not both")
            top_angle = math.radians(float(top_angle_deg))
        if inclination_deg is not None:
            if inclination != 0.0:
                raise ModelError("give either inclination [rad] or inclination_deg [deg], not both")
            inclination = math.radians(float(inclination_deg))
        if width is not None and top_angle is not None:
            raise ModelError("give either width or top_angle, not both")
        n_crossbeams = integer("n_crossbeams", n_crossbeams, minimum=0, maximum=MAX_MESH_ELEMENTS, error=ModelError)
        elems_per_segment = integer(
            "elems_per_segment", elems_per_segment, minimum=0, maximum=MAX_MESH_ELEMENTS, error=ModelError
        )
        if segment_elems is not None:
            try:
                seg = list(segment_elems)
            except TypeError:
                raise ModelError(f"segment_elems must be a sequence of ints >= 1, got {segment_elems!r}") from None
            seg = [integer(f"segment_elems[{j}]", c, maximum=MAX_MESH_ELEMENTS, error=ModelError) for j, c in enumerate(seg)]
            segment_elems = seg
        if not isinstance(connection, str) or connection not in ("rigid", "simple"):
            raise ModelError(f'connection must be "rigid" or "simple", got {connection!r}')
        params = {
            "height": number("height", height, error=ModelError),
            "width": number("width", width, allow_none=True, error=ModelError),
            "top_angle": number("top_angle", top_angle, allow_none=True, error=ModelError),
            "n_crossbeams": int(n_crossbeams),
            "inclination": number("inclination", inclination, error=ModelError),
            "connection": connection,
            "elems_per_segment": int(elems_per_segment),
            "segment_elems": None if segment_elems is None else [int(c) for c in segment_elems],
            **_member_params("E", E, 2e7),
            **_member_params("b", b, 0.020),
            **_member_params("h", h, 0.001),
        }
        mesh = _core.build_finray(params)
        warn_if_not_metres(params["height"], float(mesh["width"]))
        self.height = float(height)
        self.width = float(mesh["width"])
        self.top_angle = float(mesh["top_angle"])
        self.n_crossbeams = int(n_crossbeams)
        self.inclination = float(inclination)
        self.connection = connection
        self.elems_per_segment = int(elems_per_segment)
        self.segment_elems = None if segment_elems is None else tuple(int(c) for c in segment_elems)
        self.nodes: np.ndarray = mesh["nodes"]
        self.elements: np.ndarray = mesh["elements"]
        self.releases: np.ndarray = mesh["releases"]
        self.member: np.ndarray = mesh["member"]
        self.E: np.ndarray = mesh["E"]
        self.A: np.ndarray = mesh["A"]
        self.I: np.ndarray = mesh["I"]
        self.contact_junctions: np.ndarray = mesh["contact_junctions"]
        self.back_junctions: np.ndarray = mesh["back_junctions"]
        self.tip: int = int(mesh["tip"])
        self.clamped: np.ndarray = mesh["clamped"]
        self.model = Model(
            self.nodes,
            self.elements,
            E=self.E,
            A=self.A,
            I=self.I,
            supports={int(c): "clamped" for c in self.clamped},
            releases=self.releases,
        )

    def node(self, i: int) -> int:
        """Node index of contact-side junction Ci ("node i" of the paper; 0 = C0, k+1 = T)."""
        k = self.n_crossbeams
        if isinstance(i, bool) or not isinstance(i, (int, np.integer)) or not 0 <= i <= k + 1:
            raise ModelError(f"node i must be an int in 0..{k + 1} (1..{k} are the rib junctions), got {i!r}")
        return int(self.contact_junctions[i])

    def point_load(self, i: int, force) -> np.ndarray:
        """(n, 3) loads: a dead force at contact junction Ci (``i`` = 0..k+1, see :meth:`node`).

        ``force``: a magnitude F [N] = the force (F, 0) along +x, pushing the contact side
        toward the back side (the paper's load); or a vector (fx, fy) [N] in the finger's
        frame (x right, y up)."""
        loads = np.zeros((len(self.nodes), 3))
        loads[self.node(i), :2] = force_vector(force)
        return loads

    def solve(self, node: int, force, **options) -> Solution:
        """Equilibrium under a dead force at contact junction C_node (see Model.solve).

        ``node`` is the paper's "node i": 1..k the rib junctions C1..Ck counted from the base,
        0 the clamped C0, k + 1 the tip T (mesh index: :meth:`node`). ``force``: a magnitude
        F [N] applied along +x (toward the back side), or a vector (fx, fy) [N].

        Raises :class:`~finray_rs.selfcontact.SelfContactError` (``.solution``: the states
        before it) when the path reaches a self-contact: two members touching, or a skin
        below the base."""
        from .selfcontact import stop_at_self_contact

        loads = self.point_load(node, force)
        return stop_at_self_contact(self, self.model.solve(loads, **options), loads)

    def plot(self, solution=None, **options):
        """Draw the finger (and a solution's deformed state): :func:`finray_rs.plot_frame.plot`."""
        from .plot_frame import plot

        return plot(self, solution, **options)

    def max_allowable_force(self, i: int, **options):
        """Maximum allowable force at contact junction Ci (docs/scenes.md §1).

        The smallest force F on the path of a dead load (F, 0) at Ci at which the tangent of
        the constrained finger stops being positive definite (a limit point: collapse, or a
        bifurcation), found by arc-length path following.

        Args:
            i: contact junction (1..k ribs, k + 1 = tip).
            reference_force: force [N] of load factor 1 (1.0); the result does not depend on
                it beyond the path's step sizes. Its default first step (0.1 of it) must not
                exceed ``max_force`` (:class:`OptionsError`): a reference force far above the
                forces of interest (1e200 N, say) is a mistake, not a request.
            max_force: give up beyond this force [N] (100).
            max_displacement: give up when |u| of the node exceeds this [m] (the height).
            continue_past: keep following the path past the first critical point up to
                ``max_force`` / ``max_displacement`` / ``max_steps`` (the full
                force-displacement curve, in ``.solution``) instead of stopping there.
            initial_force_step: first force step [N] (0.1 reference_force), <= ``max_force``.
            max_steps: step limit (500).
            other options: as :meth:`Model.solve_arclength`.

        Returns:
            :class:`finray_rs.MaxAllowableForce` (force [N], kind, displacement (u, w) [m]
            and its magnitude at the critical point, the located point and the path);
            ``force`` is inf and ``kind`` None when no critical point was met.
        """
        from .stability import max_allowable_force

        return max_allowable_force(self, i, **options)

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

    def __repr__(self) -> str:
        return (
            f"FinRay(height={self.height}, width={self.width:.6g}, n_crossbeams={self.n_crossbeams}, "
            f"inclination={math.degrees(self.inclination):.3g} deg, connection={self.connection!r}, "
            + (f"segment_elems={list(self.segment_elems)})" if self.segment_elems
               else f"elems_per_segment={self.elems_per_segment})")
        )
