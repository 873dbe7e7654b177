"""Issue 14, public-API honesty: one base class for every documented error (item "one base
class"), wrong types and sizes named at the boundary (item 23), element-level overflow
(item 19), unbounded reference loads (item 17, Python side), JointFinRay limits (item 22)."""

from __future__ import annotations

import ast
import inspect
import json
import math
import pathlib
import time

import numpy as np
import pytest

import finray_rs as fr
from finray_rs import errors as fr_errors
from finray_rs import scene as fr_scene

PKG = pathlib.Path(fr.__file__).parent

# ---------------------------------------------------------------------------------------
# one base class
# ---------------------------------------------------------------------------------------


def test_every_exception_class_of_the_package_derives_from_finrayerror():
    classes = [
        v for m in (fr, fr_errors, fr_scene) for v in vars(m).values()
        if inspect.isclass(v) and issubclass(v, BaseException) and not issubclass(v, Warning)
    ]
    assert len({c.__name__ for c in classes}) >= 10
    for c in classes:
        assert issubclass(c, fr.FinRayError), c
    assert fr.FinrayError is fr.FinRayError  # the old spelling still works
    for c in (fr.ModelError, fr.OptionsError, fr.GeometryError, fr.SceneError):
        assert issubclass(c, ValueError), c  # `except ValueError` keeps working
    assert fr.SceneError is fr_scene.SceneError
    assert issubclass(fr.PoorFitWarning, fr.FinRayWarning) and issubclass(fr.FinRayWarning, UserWarning)


def _raised_names(path: pathlib.Path) -> list[tuple[int, str]]:
    """(line, exception name) of every `raise Name(...)` / `raise name` in a module."""
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Raise) and node.exc is not None:
            e = node.exc.func if isinstance(node.exc, ast.Call) else node.exc
            if isinstance(e, ast.Name):
                out.append((node.lineno, e.id))
    return out


# modules of other owners (the CLI, the contact subsystem) and private helpers whose raise is
# guarded by their caller are not part of this check
_SKIP = {"cli.py", "_stats.py"}


def test_every_raise_in_the_package_raises_a_finrayerror():
    # the errors module's classes and those the package exports (e.g. SelfContactError)
    known = {n: c for n, c in {**vars(fr_errors), **vars(fr)}.items() if inspect.isclass(c)}
    bad = []
    for path in sorted(PKG.glob("*.py")):
        if path.name in _SKIP or path.name.startswith("contact"):
            continue
        for line, name in _raised_names(path):
            if name in ("error", "err", "e", "exc", "r"):  # re-raise of a core error / the checker's parameter
                continue
            src = path.read_text().splitlines()[line - 1]
            if name in known and issubclass(known[name], fr.FinRayError):
                continue
            if "pragma: no cover" in src:  # an internal invariant, never a user error
                continue
            bad.append(f"{path.name}:{line}: raise {name}")
    assert not bad, bad


def test_rust_errors_map_onto_the_hierarchy():
    # Every Error variant of the core is raised as a finray_rs.errors class by name.
    src = (PKG.parents[1] / "rust" / "src" / "python" / "mod.rs").read_text()
    body = src[src.index("fn to_py_err"): src.index("fn failure_to_py")]
    import re

    # the classes named in getattr("...") calls and in the match arms that choose one
    names = set(re.findall(r'"(\w+Error)"', body))
    assert names == {
        "ModelError", "GeometryError", "OptionsError", "MechanismError", "ConvergenceError",
        "CriticalPointError", "WorkLimitError", "ObservabilityError", "ContactError",
    }
    for n in names:
        assert issubclass(getattr(fr, n), fr.FinRayError)


# ---------------------------------------------------------------------------------------
# item 23: wrong types and sizes named at the boundary
# ---------------------------------------------------------------------------------------


def cantilever(n=4, **kw):
    nodes = np.c_[np.linspace(0, 1, n + 1), np.zeros(n + 1)]
    elements = np.c_[np.arange(n), np.arange(1, n + 1)]
    args = dict(E=1e3, A=1.0, I=1.0, supports={0: "clamped"})
    args.update(kw)
    return fr.Model(nodes, elements, **args)


def tip_load(m, p=1e-2):
    loads = np.zeros((m.n_nodes, 3))
    loads[-1, 1] = p
    return loads


BAD_MODELS = [
    (dict(E="abc"), fr.ModelError, "E"),
    (dict(E=1 + 1j), fr.ModelError, "E"),
    (dict(E=None), fr.ModelError, "E"),
    (dict(A=[1.0, "x", 1.0, 1.0]), fr.ModelError, "A"),
    (dict(supports={0: 3}), fr.ModelError, "support at node 0"),
    (dict(supports={0: None}), fr.ModelError, "support at node 0"),
    (dict(supports={"0": "clamped"}), fr.ModelError, "support node"),
    (dict(shear="stiff"), fr.ModelError, "shear"),
]


@pytest.mark.parametrize("kw, exc, name", BAD_MODELS)
def test_bad_model_values_are_named(kw, exc, name):
    with pytest.raises(exc, match=name):
        cantilever(**kw)


@pytest.mark.parametrize(
    "elements, match",
    [
        ([[0, "a"]], r"elements\[0, 1\]|elements"),
        ([[0, None]], r"elements\[0, 1\] must be an integer node index"),
        ([[0, 1e30]], r"elements\[0, 1\]: node 1e\+30 does not exist"),
        ([[0, 1.5]], r"elements\[0, 1\] must be an integer node index, got 1.5"),
        ([[0, float("nan")]], r"elements\[0, 1\] must be an integer node index, got nan"),
        ([[0, -1]], r"elements\[0, 1\]: node -1 does not exist"),
        ([[0, 2**70]], r"elements"),
        ([[True, False]], "bools"),
    ],
)
def test_bad_element_indices_are_named(elements, match):
    with pytest.raises(fr.ModelError, match=match) as ei:
        fr.Model([[0, 0], [1, 0]], elements, E=1.0, A=1.0, I=1.0, supports={0: "clamped"})
    assert "-9223372036854775808" not in str(ei.value)


@pytest.mark.parametrize(
    "opts, match",
    [
        (dict(increments=math.inf), "increments must be an int in .* got inf"),
        (dict(increments=math.nan), "increments must be an int in .* got nan"),
        (dict(increments=10**30), "increments must be an int in"),
        (dict(increments=2.5), "increments"),
        (dict(increments="10"), "increments"),
        (dict(max_iter=None), "max_iter must be an int"),
        (dict(max_iter=True), r"max_iter must be an int .* \(a bool\)"),
        (dict(adaptive="no"), "adaptive must be True or False, got 'no'"),
        (dict(adaptive=1), "adaptive must be True or False"),
        (dict(tol="1e-3"), r"tol must be a finite number > 0, got '1e-3' \(str\)"),
        (dict(tol=math.nan), "tol must be"),
        (dict(tol_disp=1 + 0j), "tol_disp"),
        (dict(min_step=None), "min_step"),
        (dict(max_jump=10**400), "max_jump.*digits"),
    ],
)
def test_bad_solve_options_are_named(opts, match):
    m = cantilever()
    with pytest.raises(fr.OptionsError, match=match):
        m.solve(tip_load(m), **opts)
    with pytest.raises(fr.OptionsError, match=match):
        fr.solve_prescribed(m, {m.n_nodes - 1: (None, 1e-3)}, **opts)
    with pytest.raises(fr.OptionsError, match=match):
        m.solve_many([tip_load(m)], **opts)


def test_path_memory_is_budgeted():
    f = fr.FinRay(elems_per_segment=8)
    n = f.model.n_dofs
    t0 = time.perf_counter()
    with pytest.raises(fr.OptionsError, match="increments = 10000000 would store"):
        f.solve(2, 0.1, increments=10**7)
    with pytest.raises(fr.OptionsError, match="max_steps"):
        f.model.solve_arclength(f.point_load(2, 0.1), max_steps=10**7)
    with pytest.raises(fr.OptionsError, match="increments"):
        f.solve_many([(2, 0.1)] * 3, increments=2 * 10**8 // (3 * n) + 1)
    assert time.perf_counter() - t0 < 1.0


def test_integral_floats_and_numpy_scalars_are_accepted():
    m = cantilever()
    a = m.solve(tip_load(m), increments=np.int64(4), max_iter=30.0, tol=np.float32(1e-8), adaptive=np.bool_(True))
    b = m.solve(tip_load(m), increments=4)
    np.testing.assert_array_equal(a.states, b.states)


@pytest.mark.parametrize(
    "opts, match",
    [
        (dict(max_steps=True), "max_steps"),
        (dict(max_steps=10**30), "max_steps"),
        (dict(tol="1e-3"), "tol"),
        (dict(detect_critical="yes"), "detect_critical"),
        (dict(max_load_factor=math.nan), "max_load_factor"),
        (dict(psi=None), "psi"),
    ],
)
def test_bad_arclength_options_are_named(opts, match):
    m = cantilever()
    with pytest.raises(fr.OptionsError, match=match):
        m.solve_arclength(tip_load(m), **opts)


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(n_crossbeams=10**30), "n_crossbeams"),
        (dict(n_crossbeams=True), "n_crossbeams"),
        (dict(elems_per_segment=10**30), "elems_per_segment"),
        (dict(height="0.07"), "height"),
        (dict(E={"ribs": "soft"}), r"E\['ribs'\]"),
        (dict(b=None), "b must be"),
        (dict(segment_elems=3), "segment_elems"),
        (dict(connection=None), "connection"),
    ],
)
def test_bad_finray_arguments_are_named(kw, match):
    with pytest.raises(fr.ModelError, match=match):
        fr.FinRay(**kw)


def test_bad_loads_are_named():
    m = cantilever()
    with pytest.raises(fr.ModelError, match="loads"):
        m.solve("heavy")
    with pytest.raises(fr.ModelError, match="loads"):
        m.solve(np.full((m.n_nodes, 3), 1j))
    with pytest.raises(fr.ModelError, match="shape"):
        m.internal_force(np.zeros((2, 3)))
    with pytest.raises(fr.ModelError, match="state"):
        m.internal_force("zero")


def test_bad_estimator_options_are_named():
    f = fr.FinRay(elems_per_segment=2)
    obs = [f.node(1), f.node(3), f.node(5)]
    with pytest.raises(fr.OptionsError, match="max_iter"):
        fr.ForceEstimator(f, obs, load_nodes=[f.node(2)], max_iter=True)
    with pytest.raises(fr.OptionsError, match="sigma"):
        fr.ForceEstimator(f, obs, load_nodes=[f.node(2)], sigma="1e-4")
    with pytest.raises(fr.OptionsError, match="sigma"):
        fr.ForceEstimator(f, obs, load_nodes=[f.node(2)], sigma=1e300)  # sigma² overflowed
    with pytest.raises(fr.OptionsError, match="moment"):
        fr.ForceEstimator(f, obs, load_nodes=[f.node(2)], moment="no")
    with pytest.raises(fr.OptionsError, match="poor_fit"):
        fr.ForceEstimator(f, obs, load_nodes=[f.node(2)], poor_fit="never")
    with pytest.raises(fr.ModelError, match="load_nodes"):
        fr.ForceEstimator(f, obs, load_nodes=["2"])
    with pytest.raises(fr.ModelError, match="observed_nodes"):
        fr.ForceEstimator(f, [None], load_nodes=[f.node(2)])
    with pytest.raises(fr.ModelError, match="does not exist"):
        fr.ForceEstimator(f, obs, load_nodes=[1e30])


# -- scene files ------------------------------------------------------------------------


def _write(tmp_path, name, data: bytes) -> pathlib.Path:
    p = tmp_path / name
    p.write_bytes(data)
    return p


@pytest.mark.parametrize(
    "name, data, match",
    [
        ("s.toml", b"title = \"\xff\xfe\"\n", "not UTF-8"),
        ("s.json", b"\x80\x81", "not UTF-8"),
        ("s.json", b"[" * 100_000 + b"]" * 100_000, "nested"),
        ("s.toml", b"a = " + b"[" * 5000 + b"]" * 5000, "nested"),
        ("s.json", b'{"loads": [{"node": ' + b"9" * 5000 + b"}]}", "digits|invalid JSON"),
        ("s.toml", b"[[loads]]\nnode = " + b"9" * 5000 + b"\n", "digits|invalid TOML"),
        ("s.json", b'{"finger": {"height": 1' + b"0" * 400 + b'.0}, "loads": [{"node": 1}]}', "finite"),
        ("s.toml", b"[finger]\nn_crossbeams = 100000000000000000000\nelems_per_segment = 2\n"
                   b"[[loads]]\nnode = 1\n", "n_crossbeams"),
    ],
)
def test_bad_scene_files_raise_scene_error(tmp_path, name, data, match):
    p = _write(tmp_path, name, data)
    t0 = time.perf_counter()
    with pytest.raises(fr.SceneError, match=match):
        fr_scene.load_scene(p)
    assert time.perf_counter() - t0 < 5.0


def test_a_normal_scene_still_loads(tmp_path):
    p = _write(tmp_path, "s.json", json.dumps(
        {"finger": {"elems_per_segment": 2, "name": "a # [not a comment] {"}, "loads": [{"node": 2, "force": [0.1, 0]}]}
    ).encode())
    sc = fr_scene.load_scene(p)
    assert sc.fingers[0].elems_per_segment == 2


# ---------------------------------------------------------------------------------------
# item 19: element-level calls at finite states of huge magnitude
# ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("call", ["internal_force", "tangent_dense", "local_forces", "element_energy"])
def test_element_level_overflow_raises_numerical_range_error(call):
    m = cantilever()
    s = np.zeros((m.n_nodes, 3))
    s[1:, 0] = 1e300
    with pytest.raises(fr.NumericalRangeError, match=f"{call}.*not finite"):
        getattr(m, call)(s)
    ok = getattr(m, call)(np.zeros((m.n_nodes, 3)))  # the normal path is unchanged
    assert np.all(np.isfinite(ok))


# ---------------------------------------------------------------------------------------
# item 17 (Python side): absurd reference forces
# ---------------------------------------------------------------------------------------


def test_absurd_load_magnitudes_are_refused_at_once():
    f = fr.FinRay(elems_per_segment=2)
    t0 = time.perf_counter()
    with pytest.raises(fr.OptionsError, match="reference_force"):
        f.max_allowable_force(4, reference_force=1e200)
    with pytest.raises(fr.OptionsError, match="reference_force"):
        f.max_allowable_force(4, reference_force="1")
    for call in (f.model.solve, f.model.solve_arclength, lambda l: f.model.solve_many([l])):
        with pytest.raises(fr.ModelError, match=r"loads|load case"):
            call(f.point_load(4, 1e200))
    with pytest.raises(fr.ModelError, match="distributed"):
        f.model.solve(distributed=np.full((f.model.n_elements, 2), 1e160))
    with pytest.raises(fr.ModelError, match="below the accepted magnitude"):
        f.model.solve_arclength(f.point_load(4, 1e-159))  # hung: its square underflows
    with pytest.raises(fr.ModelError, match="below the accepted magnitude"):
        f.solve_many([(4, 1e-80)])
    tiny_next_to_normal = f.point_load(4, 0.1)
    tiny_next_to_normal[f.node(2), 1] = 1e-300  # harmless
    assert f.model.solve(tiny_next_to_normal).load_factors[-1] == 1.0
    assert time.perf_counter() - t0 < 1.0


# ---------------------------------------------------------------------------------------
# item 22: JointFinRay limits
# ---------------------------------------------------------------------------------------


def test_joint_finray_tiny_rigid_zones_are_point_joints():
    plain = fr.JointFinRay(rigid_zones=0.0, elems_per_segment=2)
    tiny = fr.JointFinRay(rigid_zones=1e-12, elems_per_segment=2)
    assert tiny.model.n_elements == plain.model.n_elements
    a, b = plain.solve(2, 0.2), tiny.solve(2, 0.2)
    np.testing.assert_allclose(b.displacements, a.displacements, rtol=0, atol=1e-12)
    small = fr.JointFinRay(rigid_zones=1e-3, elems_per_segment=2)  # above MIN_ZONE: kept
    assert small.model.n_elements > plain.model.n_elements


def test_joint_finray_mesh_is_capped_quickly():
    t0 = time.perf_counter()
    with pytest.raises(fr.ModelError, match="elems_per_segment"):
        fr.JointFinRay(elems_per_segment=10**6)
    with pytest.raises(fr.ModelError, match="elems_per_segment"):
        fr.JointFinRay(elems_per_segment=10**30)
    with pytest.raises(fr.ModelError, match="rigid_zones"):
        fr.JointFinRay(rigid_zones="0.4")
    with pytest.raises(fr.ModelError, match="timoshenko"):
        fr.JointFinRay(timoshenko="no")
    assert time.perf_counter() - t0 < 2.0


def test_every_exception_the_test_suite_expects_is_a_finrayerror():
    # The exceptions the existing suite provokes through the public API (pytest.raises(X)):
    # each X is a FinRayError subclass; the only others are the validation subpackage's
    # reference-data checks (tests/test_continuum.py), which are not library API.
    import re

    tests = pathlib.Path(__file__).parent
    seen = set()
    for path in tests.glob("test_*.py"):
        for name in re.findall(r"pytest\.raises\(\(?\s*(?:fr\.|finray_rs\.)?([A-Z]\w+)", path.read_text()):
            seen.add((path.name, name))
    assert len(seen) > 20
    bad = []
    for file, name in sorted(seen):
        cls = getattr(fr, name, None) or getattr(fr_errors, name, None)
        if cls is None and file == "test_continuum.py":
            continue
        if cls is None or not issubclass(cls, fr.FinRayError):
            bad.append((file, name))
    assert not bad, bad


def test_optimize_grid_refuses_a_node_no_design_has():
    from finray_rs.optimize import optimize_grid

    t0 = time.perf_counter()
    with pytest.raises(fr.OptionsError, match="node 99 does not exist on any design"):
        optimize_grid(1.0, node=99)
    with pytest.raises(fr.OptionsError, match="min_allowable"):
        optimize_grid("1")
    assert time.perf_counter() - t0 < 1.0
