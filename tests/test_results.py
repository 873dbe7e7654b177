"""Using results: vector forces on a finger, the short repr, pickling, save/load, plots of any model."""

from __future__ import annotations

import json
import pickle

import numpy as np
import pytest

import finray_rs as fr
from finray_rs.solution_io import SCHEMA_VERSION


@pytest.fixture(scope="module")
def finger():
    return fr.FinRay(elems_per_segment=2)


def _cantilever(n=9):
    nodes = np.column_stack([np.linspace(0, 1, n), np.zeros(n)])
    elements = np.column_stack([np.arange(n - 1), np.arange(1, n)])
    model = fr.Model(nodes, elements, E=1.0, A=1e7, I=1.0, supports={0: "clamped"})
    loads = np.zeros((n, 3))
    loads[-1, 1] = -1.0
    return model, loads


def test_a_magnitude_is_a_push_along_plus_x(finger):
    a = finger.solve(2, 0.5)
    b = finger.solve(2, (0.5, 0.0))
    assert np.array_equal(a.states, b.states)
    assert np.array_equal(finger.point_load(2, 0.5)[finger.node(2)], [0.5, 0.0, 0.0])


def test_a_vector_force_is_applied_as_given(finger):
    loads = finger.point_load(3, (0.4, -0.2))
    assert np.array_equal(loads[finger.node(3)], [0.4, -0.2, 0.0])
    assert np.count_nonzero(loads) == 2
    sol = finger.solve(3, (0.4, -0.2))
    # the supports balance the applied force
    assert np.allclose(sol.reactions[:, :2].sum(axis=0), [-0.4, 0.2], atol=1e-9)


@pytest.mark.parametrize("bad", [(1.0, 2.0, 3.0), "0.8", (np.nan, 0.0), [[0.1, 0.2]]])
def test_a_bad_force_is_a_model_error(finger, bad):
    with pytest.raises(fr.ModelError, match="force"):
        finger.point_load(2, bad)


def test_the_repr_is_short_and_says_what_matters(finger):
    sol = finger.solve(2, 0.8)
    text = repr(sol)
    assert len(text) < 300 and "\n" not in text
    assert "converged" in text and "stable" in text and "mm at node" in text
    html = sol._repr_html_()
    assert html.startswith("<table>") and "newton iterations" in html and len(html) < 2000


def test_models_and_fingers_pickle_to_identical_solves(finger):
    model, loads = _cantilever()
    m2 = pickle.loads(pickle.dumps(model))
    assert np.array_equal(m2.solve(loads).states, model.solve(loads).states)
    f2 = pickle.loads(pickle.dumps(finger))
    assert np.array_equal(f2.solve(2, 0.6).states, finger.solve(2, 0.6).states)
    j = fr.JointFinRay(elems_per_segment=2)
    j2 = pickle.loads(pickle.dumps(j))
    assert np.array_equal(j2.solve(2, 0.3).states, j.solve(2, 0.3).states)


def test_a_pickled_model_keeps_supports_releases_and_shear():
    nodes = np.array([[0.0, 0.0], [0.5, 0.0], [1.0, 0.0]])
    elements = np.array([[0, 1], [1, 2]])
    rel = np.array([[False, True], [False, False]])
    m = fr.Model(nodes, elements, E=[1.0, 2.0], A=1e3, I=[1.0, 0.5], supports={0: "pinned", 2: "roller_x"},
                 releases=rel, shear=1e4)
    m2 = pickle.loads(pickle.dumps(m))
    for k, v in m.description().items():
        assert np.array_equal(v, m2.description()[k]), k


@pytest.mark.parametrize("suffix", [".npz", ".json"])
def test_save_and_load_give_back_every_field(finger, tmp_path, suffix):
    finger = fr.FinRay()
    sol = finger.max_allowable_force(4).solution  # an arc-length path to the collapse at C4
    assert sol.critical_points
    path = sol.save(tmp_path / f"run{suffix}", finger)
    back, model = fr.load_solution(path, with_model=True)
    for name in ("load_factors", "states", "iterations", "residuals", "negative_eigenvalues", "reactions",
                 "nodes", "path_length"):
        assert np.array_equal(getattr(back, name), getattr(sol, name)), name
    for name in ("n_iterations", "n_factorizations", "n_cuts", "converged", "stop_reason"):
        assert getattr(back, name) == getattr(sol, name), name
    assert len(back.critical_points) == len(sol.critical_points)
    a, b = sol.critical_points[0], back.critical_points[0]
    assert (a.kind, a.load_factor, a.step) == (b.kind, b.load_factor, b.step)
    assert np.array_equal(a.state, b.state) and np.array_equal(a.mode, b.mode)
    assert np.array_equal(model.solve(finger.point_load(2, 0.4)).states, finger.solve(2, 0.4).states)
    assert isinstance(fr.load_solution(path), fr.Solution)


def test_a_load_control_solution_without_model_round_trips(tmp_path):
    model, loads = _cantilever()
    sol = model.solve(loads)
    back, m = fr.load_solution(sol.save(tmp_path / "c.npz"), with_model=True)
    assert m is None and back.path_length is None and back.critical_points == ()
    assert np.array_equal(back.states, sol.states)


def test_a_newer_schema_or_another_file_is_refused(tmp_path):
    model, loads = _cantilever()
    path = model.solve(loads).save(tmp_path / "c.json")
    data = json.loads(path.read_text())
    data["schema_version"] = SCHEMA_VERSION + 1
    path.write_text(json.dumps(data))
    with pytest.raises(fr.ResultFileError, match="newer"):
        fr.load_solution(path)
    other = tmp_path / "x.npz"
    np.savez(other, a=np.zeros(3))
    with pytest.raises(fr.ResultFileError):
        fr.load_solution(other)
    with pytest.raises(fr.ResultFileError, match=".npz or .json"):
        model.solve(loads).save(tmp_path / "c.txt")


def test_curve_of_any_dof(finger):
    sol = finger.solve(2, 0.8)
    lam, u = sol.curve(finger.node(2), "u")
    assert lam[0] == 0.0 and lam[-1] == 1.0 and u[0] == 0.0
    assert np.array_equal(u, sol.states[:, finger.node(2), 0])
    _, d = sol.curve(finger.node(2), "magnitude")
    assert np.allclose(d, np.hypot(sol.states[:, finger.node(2), 0], sol.states[:, finger.node(2), 1]))
    with pytest.raises(fr.OptionsError):
        sol.curve(0, "v")


def test_plot_any_model_with_supports_and_load_arrows():
    pytest.importorskip("matplotlib")
    model, loads = _cantilever()
    sol = model.solve(loads)
    fig = model.plot(sol, loads=loads, color_by="moment")
    ax = fig.axes[0]
    labels = ax.get_legend_handles_labels()[1]
    assert "undeformed" in labels and "deformed" in labels and "clamped support" in labels and "load" in labels
    assert len(fig.axes) == 2  # the colour bar
    # the deformed tip is drawn where the solution puts it [mm]
    deformed = next(c for c in ax.collections if c.get_label() == "deformed")
    tip = deformed.get_segments()[-1][-1]
    assert np.allclose(tip, sol.positions[-1] * 1e3)


def test_plot_deformed_works_on_a_model_too():
    pytest.importorskip("matplotlib")
    from finray_rs.plotting import plot_deformed

    model, loads = _cantilever()
    fig = plot_deformed(model, model.solve(loads), node=8, forces=[1.0])
    assert fig.axes[0].get_xlabel() == "x [mm]"


def test_plot_of_a_finger_and_of_a_solution(finger):
    pytest.importorskip("matplotlib")
    sol = finger.solve(2, 0.8)
    fig = sol.plot(finger, loads=finger.point_load(2, 0.8), color_by="axial")
    assert "pinned support" not in fig.axes[0].get_legend_handles_labels()[1]
    assert fr.plot(finger).axes


def test_angles_in_degrees_equal_angles_in_radians():
    import math

    a = fr.FinRay(top_angle_deg=35, inclination_deg=-5, elems_per_segment=1)
    b = fr.FinRay(top_angle=math.radians(35), inclination=math.radians(-5), elems_per_segment=1)
    assert np.array_equal(a.nodes, b.nodes)
    with pytest.raises(fr.ModelError, match="not both"):
        fr.FinRay(top_angle=0.5, top_angle_deg=30)


def test_finray_solve_writes_the_full_state_and_a_figure(tmp_path, capsys):
    from finray_rs.cli import main

    root = __import__("pathlib").Path(__file__).resolve().parents[1]
    out, png = tmp_path / "r.json", tmp_path / "s.png"
    assert main(["solve", str(root / "examples" / "default_finger.toml"), "--out", str(out),
                 "--figure", str(png)]) == 0
    res = json.loads(out.read_text())["results"][0]
    n = len(res["nodes_m"])
    case = res["cases"][0]
    state = np.array(case["state"])
    assert state.shape == (n, 3) and np.array(case["reactions"]).shape == (n, 3)
    # the reported junction displacements are rows of the full state
    from finray_rs.joints import build_finger

    finger = build_finger(res["model"], {}, segment_elems=res["segment_elems"]) if res["segment_elems"] else None
    if finger is not None:
        assert np.allclose(state[finger.node(2), :2], case["uw_m"][1])
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_force_displacement_curve_of_any_dof_marks_the_critical_point():
    pytest.importorskip("matplotlib")
    from finray_rs.plot_frame import plot_curve

    finger = fr.FinRay()
    a = finger.max_allowable_force(4)
    fig = plot_curve(a.solution, finger.node(4), "u", reference_force=1.0)
    ax = fig.axes[0]
    line, marker = ax.lines[0], ax.lines[1]
    assert np.allclose(line.get_ydata(), a.solution.load_factors)
    assert np.isclose(marker.get_ydata()[0], a.force)
    assert np.isclose(marker.get_xdata()[0], a.displacement[0] * 1e3)


def test_animation_of_the_path_has_one_frame_per_state(tmp_path):
    pytest.importorskip("matplotlib")
    from PIL import Image

    from finray_rs.plot_frame import animate

    model, loads = _cantilever()
    sol = model.solve(loads, increments=4)
    path = animate(model, sol, tmp_path / "path.gif", loads=loads)
    with Image.open(path) as im:
        assert im.n_frames == len(sol.states)
