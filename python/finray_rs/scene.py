"""Scene files: a finger (or several), its loads, solver settings, wanted outputs and an
accuracy target, in TOML (or JSON), solved by ``finray solve scene.toml``.

Format (SI units; angles in degrees, keys ending in ``_deg``)::

    title = "default finger, 0.8 N at node 2"

    [finger]                    # or [[fingers]] with a `name` each; may be left out
    n_crossbeams = 4            # every key optional; defaults are docs/scenes.md §1
    height = 0.072
    width = 0.040               # or top_angle_deg (not both)
    inclination_deg = 0.0
    connection = "rigid"        # or "simple"
    elems_per_segment = 4       # default 4 (FinRay's); left out with an [accuracy] target,
                                # the mesh is chosen per segment to meet the target
    model = "joint"             # beam model: "joint" (validated; default without [[objects]]) or "paper"
    E = 2e7                     # scalar, or a table {contact = , back = , ribs = }
    b = 0.020
    h = 0.001

    [[loads]]                   # one load case each (solved on its own), applied to every finger
    node = 2                    # contact junction i (0..k+1; k+1 = the tip), or "tip"
    force = [0.8, 0.0]          # (fx, fy) [N], dead; default [0, 0]
    moment = 0.0                # [N m], optional

    [[cases]]                   # a load combination: its loads act together, as ONE case
    name = "C2 and tip"         # optional; default: the loads' labels joined by " + "
    loads = [ { node = 2, force = [0.8, 0.0] },
              { node = "tip", force = [0.3, 0.0] } ]   # (or [[cases.loads]] tables)

    [solver]                    # Model.solve options (defaults: Model.solve's)
    increments = 10
    tol = 1e-8

    [output]
    nodes = [1, 2, 3, 4]        # junctions whose displacement is reported (default: all 1..k)

    [accuracy]                  # optional
    target = 1e-3               # relative error of the reported displacements

    [[objects]]                 # rigid bodies pressed against the contact side (optional;
    shape = "circle"            # with objects, [[loads]] may be left out): circle (radius),
    radius = 0.010              # ellipse (a, b), box (width, height, fillet), half_plane,
    at_node = 2                 # polygon (vertices); pose: x, y [m] or at_node = i (touching
    motion = [1.0, 0.0]         # the skin at the height of Ci), angle_deg; motion per metre
    friction = 0.0              # of travel (default [1, 0]: into the finger)

    [contact]
    travel = 0.025              # [m], in `steps` equal steps (default 5)
    steps = 5

    [grasp]                     # a two-finger grasp of a free cylinder, for `finray grasp --scene`
    radius = 0.010              # [m] (default 0.010); the gripper: the finger and its mirror image
    at_node = 2                 # centred at the height of C_i (default 2)
    friction = 0.5              # Coulomb's μ (default 0.5)
    travel = 0.020              # closing travel of the jaws together [m] (default 0.020)
    steps = 20                  # closing steps (default 20)
    opening = 0.024             # contact sides apart at zero travel [m] (default 2 radius + 0.004)
    hold_at = [0.010, 0.020]    # travels [m] of the hold-force search (default: the final one)
    max_pull = 10.0             # largest pull tried [N] (default 10)
    weight = 0.0                # load on the object toward the fingertips [N] (default 0)
    friction_for = 1.0          # also the μ needed to hold this pull [N] (optional)

Required: at least one case, i.e. a ``[[loads]]`` or ``[[cases]]`` table (or ``[[objects]]``
with ``[contact] travel``, or a ``[grasp]`` table); each load's ``node``. Everything else has the default shown.
The cases solved are the ``[[loads]]`` entries (one load each) followed by the ``[[cases]]``
combinations, each kind in file order; loads of a combination at the same node add up.

Every field is validated; an error names the field (:class:`SceneError`).
"""

from __future__ import annotations

import inspect
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NoReturn, Union

import numpy as np

from ._validate import MAX_COUNT
from .errors import SceneError
from .finray import FinRay

__all__ = ["SceneError", "Scene", "FingerSpec", "GraspSpec", "LoadCase", "LoadCombination", "load_scene", "parse_scene",
           "solve_scene", "DEFAULT_ELEMS_PER_SEGMENT"]

#: Elements per segment of a finger that gives neither ``elems_per_segment`` nor an
#: ``[accuracy]`` target: FinRay's own default.
DEFAULT_ELEMS_PER_SEGMENT: int = inspect.signature(FinRay).parameters["elems_per_segment"].default


_FINGER_KEYS = {
    "name", "height", "width", "top_angle_deg", "n_crossbeams", "inclination_deg", "connection",
    "elems_per_segment", "E", "b", "h", "model",
}
_MEMBER_KEYS = {"contact", "back", "ribs"}
_SOLVER_KEYS = {"increments", "adaptive", "tol", "tol_disp", "max_iter", "min_step", "max_jump"}
_TOP_KEYS = {"title", "finger", "fingers", "loads", "cases", "solver", "output", "accuracy", "objects", "contact",
             "grasp"}
_GRASP_KEYS = {"radius", "at_node", "friction", "travel", "steps", "opening", "hold_at", "max_pull", "weight",
               "friction_for"}
_OBJECT_KEYS = {
    "shape", "radius", "a", "b", "width", "height", "fillet", "vertices", "x", "y", "at_node",
    "angle_deg", "motion", "friction",
}
_SHAPE_SIZES = {
    "circle": ("radius",), "ellipse": ("a", "b"), "box": ("width", "height"), "half_plane": (),
    "polygon": (),
}


@dataclass(frozen=True)
class FingerSpec:
    """One finger of a scene: FinRay keyword arguments (radians) and its name;
    ``elems_per_segment`` None when the file leaves it out (then the scene's accuracy target
    chooses the mesh, or :data:`DEFAULT_ELEMS_PER_SEGMENT` without one)."""

    name: str
    params: dict
    elems_per_segment: int | None
    model: str | None = None


@dataclass(frozen=True)
class LoadCase:
    """A dead point load at a contact junction (``node`` = i) or the tip (``node`` = "tip")."""

    node: Union[int, str]
    force: tuple[float, float]
    moment: float = 0.0

    @property
    def label(self) -> str:
        where = "tip" if self.node == "tip" else f"node {self.node}"
        extra = f", {self.moment:g} N m" if self.moment else ""
        return f"({self.force[0]:g}, {self.force[1]:g}) N{extra} at {where}"


@dataclass(frozen=True)
class LoadCombination:
    """One solved case: ``loads`` that act together (a ``[[loads]]`` entry is a combination
    of one load), with an optional ``name``."""

    loads: tuple[LoadCase, ...]
    name: str | None = None

    @property
    def label(self) -> str:
        return self.name if self.name is not None else " + ".join(c.label for c in self.loads)


@dataclass(frozen=True)
class ObjectSpec:
    """A rigid body of a scene: its shape and sizes [m], pose (x, y [m] or touching the skin
    at junction ``at_node``), angle [rad], motion per metre of travel and friction."""

    shape: str
    sizes: dict
    x: float | None
    y: float | None
    at_node: int | None
    angle: float
    motion: tuple[float, float]
    friction: float

    def body(self, finger: FinRay):
        """The :mod:`finray_rs.contact` body, placed for ``finger``."""
        from . import contact

        x, y = self.x, self.y
        if self.at_node is not None:
            from .selfcontact import member_thickness

            half = 0.5 * float(member_thickness(finger)[0])
            y = float(finger.nodes[finger.node(self.at_node), 1])
            reach = {"circle": self.sizes.get("radius", 0.0), "ellipse": self.sizes.get("a", 0.0),
                     "box": 0.5 * self.sizes.get("width", 0.0)}.get(self.shape, 0.0)
            x = -half - reach
        px, py = float(x or 0.0), float(y or 0.0)
        a, m, mu = self.angle, self.motion, self.friction
        z = self.sizes
        if self.shape == "circle":
            return contact.Circle(z["radius"], x=px, y=py, angle=a, motion=m, friction=mu)
        if self.shape == "ellipse":
            return contact.Ellipse(z["a"], z["b"], x=px, y=py, angle=a, motion=m, friction=mu)
        if self.shape == "box":
            return contact.Box(z["width"], z["height"], z.get("fillet", 0.0), x=px, y=py, angle=a, motion=m,
                               friction=mu)
        if self.shape == "half_plane":
            return contact.HalfPlane(x=px, y=py, angle=a, motion=m, friction=mu)
        return contact.Polygon(z["vertices"], x=px, y=py, angle=a, motion=m, friction=mu)


@dataclass(frozen=True)
class GraspSpec:
    """The ``[grasp]`` table: a mirrored gripper of the scene's finger on a free cylinder
    (SI units; see the module's format and ``finray grasp``)."""

    radius: float = 0.010
    at_node: int = 2
    friction: float = 0.5
    travel: float = 0.020
    steps: int = 20
    opening: float | None = None
    hold_at: tuple[float, ...] | None = None
    max_pull: float = 10.0
    weight: float = 0.0
    friction_for: float | None = None


def _grasp(table: Any, where: str) -> GraspSpec:
    t = _check_keys(table, _GRASP_KEYS, where)
    kw: dict = {}
    for key in ("radius", "travel", "opening", "max_pull", "friction_for"):
        if key in t:
            kw[key] = _number(t[key], f"{where}.{key}", positive=True)
    for key in ("friction", "weight"):
        if key in t:
            kw[key] = _number(t[key], f"{where}.{key}")
            if kw[key] < 0:
                _fail(f"{where}.{key}", f"must be >= 0, got {kw[key]:g}")
    if "at_node" in t:
        kw["at_node"] = _integer(t["at_node"], f"{where}.at_node", minimum=1)
    if "steps" in t:
        kw["steps"] = _integer(t["steps"], f"{where}.steps", minimum=1, maximum=10_000)
    if "hold_at" in t:
        if not isinstance(t["hold_at"], list) or not t["hold_at"]:
            _fail(f"{where}.hold_at", "expected a non-empty array of travels [m]")
        kw["hold_at"] = tuple(_number(v, f"{where}.hold_at[{k}]", positive=True) for k, v in enumerate(t["hold_at"]))
    return GraspSpec(**kw)


@dataclass(frozen=True)
class Scene:
    """A validated scene: its fingers and the load ``cases`` solved on each (in order), the
    solver options, the reported junctions, the accuracy target and the contact objects."""

    title: str
    fingers: list[FingerSpec]
    cases: list[LoadCombination]
    solver: dict = field(default_factory=dict)
    output_nodes: list[int] | None = None
    accuracy: float | None = None
    objects: list[ObjectSpec] = field(default_factory=list)
    travel: float = 0.0
    steps: int = 5
    grasp: GraspSpec | None = None


def _fail(where: str, msg: str) -> NoReturn:
    raise SceneError(f"{where}: {msg}")


def _check_keys(table: Any, allowed: set, where: str) -> dict:
    if not isinstance(table, dict):
        _fail(where, f"expected a table, got {type(table).__name__}")
    unknown = sorted(set(table) - allowed)
    if unknown:
        _fail(f"{where}.{unknown[0]}", f"unknown field; allowed: {', '.join(sorted(allowed))}")
    return table


def _number(value: Any, where: str, *, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        _fail(where, f"expected a number, got {value!r}")
    try:
        v = float(value)
    except OverflowError:
        _fail(where, f"must be finite, got an integer of {len(str(abs(value)))} digits")
    if not math.isfinite(v):
        _fail(where, f"must be finite, got {v}")
    if positive and v <= 0:
        _fail(where, f"must be > 0, got {v}")
    return v


def _integer(value: Any, where: str, *, minimum: int, maximum: int = MAX_COUNT) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        _fail(where, f"expected an integer, got {value!r}")
    if value < minimum:
        _fail(where, f"must be >= {minimum}, got {value}")
    if value > maximum:
        shown = value if value < 10**30 else f"an integer of {len(str(value))} digits"
        _fail(where, f"must be <= {maximum}, got {shown}")
    return int(value)


def _member_value(value: Any, where: str):
    if isinstance(value, dict):
        _check_keys(value, _MEMBER_KEYS, where)
        return {k: _number(v, f"{where}.{k}", positive=True) for k, v in value.items()}
    return _number(value, where, positive=True)


def _finger(table: Any, where: str, index: int) -> FingerSpec:
    t = _check_keys(table, _FINGER_KEYS, where)
    params: dict = {}
    for key in ("height", "width"):
        if key in t:
            params[key] = _number(t[key], f"{where}.{key}", positive=True)
    if "top_angle_deg" in t:
        if "width" in t:
            _fail(f"{where}.top_angle_deg", "give either width or top_angle_deg, not both")
        params["top_angle"] = math.radians(_number(t["top_angle_deg"], f"{where}.top_angle_deg", positive=True))
    if "inclination_deg" in t:
        params["inclination"] = math.radians(_number(t["inclination_deg"], f"{where}.inclination_deg"))
    if "n_crossbeams" in t:
        params["n_crossbeams"] = _integer(t["n_crossbeams"], f"{where}.n_crossbeams", minimum=1)
    if "connection" in t:
        if t["connection"] not in ("rigid", "simple"):
            _fail(f"{where}.connection", f'must be "rigid" or "simple", got {t["connection"]!r}')
        params["connection"] = t["connection"]
    for key in ("E", "b", "h"):
        if key in t:
            params[key] = _member_value(t[key], f"{where}.{key}")
    eps = None
    if "elems_per_segment" in t:
        eps = _integer(t["elems_per_segment"], f"{where}.elems_per_segment", minimum=1)
    name = t.get("name", f"finger {index + 1}")
    if not isinstance(name, str):
        _fail(f"{where}.name", f"expected a string, got {name!r}")
    model = t.get("model")
    if model is not None and model not in ("joint", "paper"):
        _fail(f"{where}.model", f'must be "joint" or "paper", got {model!r}')
    return FingerSpec(name=name, params=params, elems_per_segment=eps, model=model)


def _load(table: Any, where: str) -> LoadCase:
    t = _check_keys(table, {"node", "force", "moment"}, where)
    if "node" not in t:
        _fail(f"{where}.node", "missing (a contact junction index or \"tip\")")
    node: Union[int, str] = t["node"]
    if node != "tip":
        node = _integer(node, f"{where}.node", minimum=0)
    force = t.get("force", [0.0, 0.0])
    if not isinstance(force, list) or len(force) != 2:
        _fail(f"{where}.force", f"expected [fx, fy] in N, got {force!r}")
    fx, fy = (_number(v, f"{where}.force[{k}]") for k, v in enumerate(force))
    moment = _number(t.get("moment", 0.0), f"{where}.moment")
    return LoadCase(node=node, force=(fx, fy), moment=moment)


def _combination(table: Any, where: str) -> LoadCombination:
    t = _check_keys(table, {"name", "loads"}, where)
    name = t.get("name")
    if name is not None and not isinstance(name, str):
        _fail(f"{where}.name", f"expected a string, got {name!r}")
    raw = t.get("loads")
    if not isinstance(raw, list) or not raw:
        _fail(f"{where}.loads", "expected a non-empty array of loads ({ node = , force = [fx, fy] })")
    return LoadCombination(tuple(_load(v, f"{where}.loads[{k}]") for k, v in enumerate(raw)), name)


def _object(table: Any, where: str) -> ObjectSpec:
    t = _check_keys(table, _OBJECT_KEYS, where)
    shape = t.get("shape")
    if not isinstance(shape, str) or shape not in _SHAPE_SIZES:
        _fail(f"{where}.shape", f"expected one of {', '.join(_SHAPE_SIZES)}, got {shape!r}")
    assert isinstance(shape, str)
    sizes: dict = {}
    for key in _SHAPE_SIZES[shape]:
        if key not in t:
            _fail(f"{where}.{key}", f"missing (a {shape} needs {', '.join(_SHAPE_SIZES[shape])})")
        sizes[key] = _number(t[key], f"{where}.{key}", positive=True)
    if shape == "box" and "fillet" in t:
        sizes["fillet"] = _number(t["fillet"], f"{where}.fillet")
    if shape == "polygon":
        v = t.get("vertices")
        if not isinstance(v, list) or len(v) < 3 or not all(isinstance(p, list) and len(p) == 2 for p in v):
            _fail(f"{where}.vertices", "expected at least 3 [x, y] pairs in m")
        assert isinstance(v, list)
        sizes["vertices"] = [[_number(c, f"{where}.vertices[{i}]") for c in p] for i, p in enumerate(v)]
    at_node = None
    if "at_node" in t:
        if "x" in t or "y" in t:
            _fail(f"{where}.at_node", "give either x and y or at_node, not both")
        at_node = _integer(t["at_node"], f"{where}.at_node", minimum=0)
    x = _number(t["x"], f"{where}.x") if "x" in t else None
    y = _number(t["y"], f"{where}.y") if "y" in t else None
    if at_node is None and (x is None or y is None) and shape != "half_plane":
        _fail(where, "give its position: x and y [m], or at_node = i")
    motion = t.get("motion", [1.0, 0.0])
    if not isinstance(motion, list) or len(motion) != 2:
        _fail(f"{where}.motion", f"expected [dx, dy] per metre of travel, got {motion!r}")
    mx, my = (_number(v, f"{where}.motion[{k}]") for k, v in enumerate(motion))
    friction = _number(t.get("friction", 0.0), f"{where}.friction")
    angle = math.radians(_number(t.get("angle_deg", 0.0), f"{where}.angle_deg"))
    return ObjectSpec(shape, sizes, x, y, at_node, angle, (mx, my), friction)


def parse_scene(data: dict, source: str = "scene") -> Scene:
    """Validate a scene given as a dict (the parsed TOML/JSON)."""
    _check_keys(data, _TOP_KEYS, source)
    if "finger" in data and "fingers" in data:
        _fail(f"{source}.fingers", "give either [finger] or [[fingers]], not both")
    if "fingers" in data:
        if not isinstance(data["fingers"], list) or not data["fingers"]:
            _fail(f"{source}.fingers", "expected a non-empty array of tables")
        fingers = [_finger(f, f"{source}.fingers[{k}]", k) for k, f in enumerate(data["fingers"])]
    else:
        fingers = [_finger(data.get("finger", {}), f"{source}.finger", 0)]
    objects_raw = data.get("objects", [])
    if not isinstance(objects_raw, list):
        _fail(f"{source}.objects", "expected an array of [[objects]] tables")
    assert isinstance(objects_raw, list)
    objects = [_object(t, f"{source}.objects[{k}]") for k, t in enumerate(objects_raw)]
    contact = _check_keys(data.get("contact", {}), {"travel", "steps"}, f"{source}.contact")
    if objects and "travel" not in contact:
        _fail(f"{source}.contact.travel", "missing: how far [m] the objects move")
    travel = _number(contact.get("travel", 0.0), f"{source}.contact.travel")
    steps = _integer(contact.get("steps", 5), f"{source}.contact.steps", minimum=1, maximum=100_000)
    loads_raw = data.get("loads", [])
    if not isinstance(loads_raw, list):
        _fail(f"{source}.loads", f"expected an array of [[loads]] tables, got {type(loads_raw).__name__}")
    cases = [LoadCombination((_load(t, f"{source}.loads[{k}]"),)) for k, t in enumerate(loads_raw)]
    cases_raw = data.get("cases", [])
    if not isinstance(cases_raw, list):
        _fail(f"{source}.cases", f"expected an array of [[cases]] tables, got {type(cases_raw).__name__}")
    cases += [_combination(t, f"{source}.cases[{k}]") for k, t in enumerate(cases_raw)]
    grasp = _grasp(data["grasp"], f"{source}.grasp") if "grasp" in data else None
    if not cases and not objects and grasp is None:
        _fail(f"{source}.loads", "expected at least one [[loads]] or [[cases]] table (or [[objects]], or [grasp])")
    solver = dict(_check_keys(data.get("solver", {}), _SOLVER_KEYS, f"{source}.solver"))
    if "increments" in solver:
        solver["increments"] = _integer(solver["increments"], f"{source}.solver.increments", minimum=1)
    if "max_iter" in solver:
        solver["max_iter"] = _integer(solver["max_iter"], f"{source}.solver.max_iter", minimum=1)
    for key in ("tol", "tol_disp", "min_step", "max_jump"):
        if key in solver:
            solver[key] = _number(solver[key], f"{source}.solver.{key}", positive=True)
    if "adaptive" in solver and not isinstance(solver["adaptive"], bool):
        _fail(f"{source}.solver.adaptive", f"expected true or false, got {solver['adaptive']!r}")
    output = _check_keys(data.get("output", {}), {"nodes"}, f"{source}.output")
    nodes = None
    if "nodes" in output:
        if not isinstance(output["nodes"], list) or not output["nodes"]:
            _fail(f"{source}.output.nodes", "expected a non-empty array of junction indices")
        nodes = [_integer(v, f"{source}.output.nodes[{k}]", minimum=0) for k, v in enumerate(output["nodes"])]
    accuracy = None
    if "accuracy" in data:
        acc = _check_keys(data["accuracy"], {"target"}, f"{source}.accuracy")
        if "target" not in acc:
            _fail(f"{source}.accuracy.target", "missing")
        accuracy = _number(acc["target"], f"{source}.accuracy.target", positive=True)
        if accuracy >= 0.5:
            _fail(f"{source}.accuracy.target", f"a relative error must be < 0.5, got {accuracy}")
    title = data.get("title", Path(source).stem)
    if not isinstance(title, str):
        _fail(f"{source}.title", f"expected a string, got {title!r}")
    return Scene(title=title, fingers=fingers, cases=cases, solver=solver, output_nodes=nodes, accuracy=accuracy,
                 objects=objects, travel=travel, steps=steps, grasp=grasp)


def load_scene(path: str | Path) -> Scene:
    """Read and validate a scene file (``.toml`` or ``.json``)."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as e:
        raise SceneError(f"{path}: cannot read ({e.strerror})") from None
    if len(raw) > MAX_SCENE_BYTES:
        raise SceneError(f"{path}: {len(raw)} bytes, a scene file may have at most {MAX_SCENE_BYTES}")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise SceneError(f"{path}: not UTF-8 text (byte {e.start}: {raw[e.start:e.start + 1]!r})") from None
    depth = _nesting_depth(text)
    if depth > MAX_SCENE_DEPTH:
        raise SceneError(f"{path}: nested {depth} levels deep, a scene may nest at most {MAX_SCENE_DEPTH}")
    if path.suffix == ".json":
        try:
            data = json.loads(text)
        except json.JSONDecodeError as e:
            raise SceneError(f"{path}: invalid JSON at line {e.lineno}: {e.msg}") from None
        except (ValueError, RecursionError) as e:  # e.g. an integer of more than 4300 digits
            raise SceneError(f"{path}: invalid JSON: {e}") from None
    else:
        try:
            import tomllib
        except ImportError:  # Python < 3.11
            import tomli as tomllib  # type: ignore[no-redef]

        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as e:
            raise SceneError(f"{path}: invalid TOML: {e}") from None
        except (ValueError, RecursionError) as e:  # e.g. an integer of more than 4300 digits
            raise SceneError(f"{path}: invalid TOML: {e}") from None
    return parse_scene(data, source=path.name)


#: Largest scene file read [bytes], and deepest nesting of arrays / tables (a real scene
#: nests 3 levels: a table of arrays of tables).
MAX_SCENE_BYTES = 10_000_000
MAX_SCENE_DEPTH = 32


def _nesting_depth(text: str) -> int:
    """Largest bracket depth ([ and { outside strings and comments, a cheap upper bound for
    TOML and JSON alike): refuses over-deep files before a recursive parser sees them."""
    depth = best = 0
    quote = None
    comment = False
    escaped = False
    for ch in text:
        if comment:
            comment = ch != "\n"
        elif quote:
            if escaped:
                escaped = False
            elif ch == "\\" and quote == '"':
                escaped = True
            elif ch == quote:
                quote = None
        elif ch in "\"'":
            quote = ch
        elif ch == "#":
            comment = True
        elif ch in "[{":
            depth += 1
            best = max(best, depth)
        elif ch in "]}":
            depth = max(0, depth - 1)
    return best


def _check_nodes(case: LoadCombination, k: int) -> None:
    for load in case.loads:
        if isinstance(load.node, int) and load.node > k + 1:
            raise SceneError(f"load {load.label}: node must be in 0..{k + 1} for a finger with {k} ribs")


def _load_array(finger: FinRay, case: LoadCombination) -> np.ndarray:
    """(n, 3) loads [N, N, N m] of one case: its loads summed at their nodes."""
    loads = np.zeros((len(finger.nodes), 3))
    _check_nodes(case, finger.n_crossbeams)
    for load in case.loads:
        node = finger.tip if isinstance(load.node, str) else finger.node(load.node)
        # JointFinRay(load_at="surface") carries a force at Ci on its outer face (load_nodes)
        node = getattr(finger, "load_nodes", {}).get(load.node, node)
        loads[node] += (load.force[0], load.force[1], load.moment)
    return loads


def _solve_finger(spec: FingerSpec, eps, scene: Scene, report_nodes: list[int], model: str):
    from .joints import build_finger
    from .selfcontact import stop_at_self_contact

    mesh = {"segment_elems": eps} if isinstance(eps, list) else {"elems_per_segment": eps}
    finger = build_finger(model, spec.params, **mesh)
    cases = []
    for case in scene.cases:
        loads = _load_array(finger, case)
        # a case whose load folds the finger through itself raises SelfContactError
        sol = stop_at_self_contact(finger, finger.model.solve(loads, **scene.solver), loads)
        uw = np.array([sol.displacements[finger.node(i), :2] for i in report_nodes])
        cases.append((case, sol, uw))
    return finger, cases


def solve_scene(scene: Scene, model: str | None = None) -> list[dict]:
    """Solve every finger of a scene under every load case.

    A finger with ``elems_per_segment`` keeps that mesh. One without it gets, with an accuracy
    target, a mesh chosen per segment by :func:`finray_rs.adaptive.adapt_finray` (coarse where
    members barely bend, fine where they bend hard) so that the estimated relative error of the
    reported junction displacements is below the target in every case; without a target,
    :data:`DEFAULT_ELEMS_PER_SEGMENT` elements per segment. On a fixed mesh the error is
    estimated by solving once more on twice the elements (4/3 of the change, Richardson).
    ``model`` ("joint" | "paper") overrides every finger's.

    Returns one dict per finger: name, model, elems_per_segment, estimated_error (relative to
    the largest reported displacement of each case; its target in ``target``), ``mesh_cost``
    (seconds and evaluations spent choosing the mesh or estimating its error), the mesh
    (``nodes_m`` (n, 2) [m], ``elements`` (m, 2)), and ``cases``: per load
    case the label (``load``) and its loads' labels (``loads``), the reported junctions, their (u, w) [m] and magnitudes, Newton iterations
    and factorizations, the full final ``state`` (n, 3) (u [m], w [m], theta [rad]) and the
    ``reactions`` (n, 3) [N, N m].
    """
    if scene.grasp is not None and not scene.cases and not scene.objects:
        raise SceneError(f"{scene.title}: a [grasp] scene has no load cases to solve: run `finray grasp --scene FILE`")
    results = []
    for spec in scene.fingers:
        k = spec.params.get("n_crossbeams", 4)
        report_nodes = scene.output_nodes or list(range(1, k + 1))
        for i in report_nodes:
            if i > k + 1:
                raise SceneError(f"output.nodes: junction {i} does not exist on {spec.name} ({k} ribs)")
        estimate = None
        # the validated joint model by default; with [[objects]] the plain one (contact is
        # developed on it, and its Newton does not converge on the joint model's rigid zones)
        use = model or spec.model or ("paper" if scene.objects else "joint")
        cost = {"seconds": 0.0, "evaluations": 0}  # mesh choice / error estimate
        eps: int | list[int]
        if spec.elems_per_segment is not None:
            eps = spec.elems_per_segment
        elif scene.accuracy is None or not scene.cases:
            eps = DEFAULT_ELEMS_PER_SEGMENT
        else:
            from .adaptive import adapt_finray

            for case in scene.cases:  # fail early, before the refinement loop
                _check_nodes(case, k)
            adapted = adapt_finray(
                spec.params,
                lambda finger: [_load_array(finger, case) for case in scene.cases],
                scene.accuracy,
                outputs=report_nodes,
                solve_options=scene.solver,
                model=use,
            )
            eps, estimate = adapted.counts, adapted.estimated_error  # type: ignore[assignment]
            cost = {"seconds": adapted.seconds, "evaluations": adapted.n_evaluations}
        finger, cases = _solve_finger(spec, eps, scene, report_nodes, use)
        if estimate is None and cases and isinstance(eps, int):  # a fixed mesh: 4/3 of the change on doubling it
            from .adaptive import output_error

            t0 = time.perf_counter()
            _, fine = _solve_finger(spec, 2 * eps, scene, report_nodes, use)
            cost = {"seconds": time.perf_counter() - t0, "evaluations": 1}
            estimate = 4.0 / 3.0 * output_error([c[2] for c in cases], [c[2] for c in fine])
        contact_result = _solve_contact(finger, scene) if scene.objects else None
        results.append(
            {
                "name": spec.name,
                "model": use,
                "finger": repr(finger),
                "elems_per_segment": eps if isinstance(eps, int) else None,
                "segment_elems": eps if isinstance(eps, list) else None,
                "estimated_error": estimate,
                "target": scene.accuracy if scene.accuracy is not None else _default_target(),
                "mesh_cost": cost,
                "nodes_m": finger.nodes.tolist(),
                "elements": finger.elements.tolist(),
                "cases": [
                    {
                        "load": case.label,
                        "loads": [load.label for load in case.loads],
                        "nodes": report_nodes,
                        "uw_m": uw.tolist(),
                        "displacement_m": np.linalg.norm(uw, axis=1).tolist(),
                        "iterations": sol.n_iterations,
                        "factorizations": sol.n_factorizations,
                        "state": sol.displacements.tolist(),
                        "reactions": sol.reactions.tolist(),
                    }
                    for case, sol, uw in cases
                ],
                **({"contact": contact_result} if contact_result is not None else {}),
            }
        )
    return results


def _default_target() -> float:
    from .accuracy import DISPLACEMENT_TARGET

    return DISPLACEMENT_TARGET


def _solve_contact(finger: FinRay, scene: Scene) -> dict:
    """The objects moved by the scene's travel against ``finger`` (finray_rs.contact)."""
    from .contact import solve_contact

    for obj in scene.objects:
        if obj.at_node is not None and obj.at_node > finger.n_crossbeams + 1:
            raise SceneError(f"objects: at_node {obj.at_node} does not exist ({finger.n_crossbeams} ribs)")
    bodies = [obj.body(finger) for obj in scene.objects]
    sol = solve_contact(finger, bodies, travel=scene.travel, steps=scene.steps)
    stations = [int(np.argmin(np.abs(sol.travel - t))) for t in np.linspace(0, scene.travel, scene.steps + 1)]
    return {
        "travel_m": [float(sol.travel[k]) for k in stations],
        "force_N": [[sol.force(b)[k].tolist() for b in range(len(bodies))] for k in stations],
        "regions_m": [[sol.regions(k, b) for b in range(len(bodies))] for k in stations],
        "penetration_m": [float(sol.penetrations[k]) for k in stations],
        "stable": [bool(sol.stable[k]) for k in stations],
        "state": sol.displacements[-1].tolist(),
    }
