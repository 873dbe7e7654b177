"""Scene files (finray_rs.scene): parsing, field-naming validation, solving, accuracy target."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

import finray_rs as fr
import finray_rs.scene as scene_mod
from finray_rs.cli import main
from finray_rs.scene import SceneError, load_scene, parse_scene, solve_scene

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def base_scene(**over):
    d = {
        "title": "t",
        "finger": {"n_crossbeams": 4, "elems_per_segment": 4, "model": "paper"},
        "loads": [{"node": 2, "force": [0.8, 0.0]}],
    }
    d.update(over)
    return d


def test_example_scenes_parse_and_name_their_fingers():
    s = load_scene(EXAMPLES / "default_finger.toml")
    assert s.accuracy == 1e-3 and len(s.cases) == 2 and s.cases[1].loads[0].node == "tip"
    assert all(len(c.loads) == 1 for c in s.cases) and s.fingers[0].elems_per_segment is None
    v = load_scene(EXAMPLES / "design_variants.toml")
    assert [f.name for f in v.fingers][0] == "inclination -10 deg"
    assert v.fingers[0].params["inclination"] == pytest.approx(math.radians(-10.0))
    assert v.fingers[2].params["E"] == {"contact": 2e7, "back": 2e7, "ribs": 1e7}


def test_scene_solution_equals_the_direct_api():
    res = solve_scene(parse_scene(base_scene()))
    finger = fr.FinRay(elems_per_segment=4)
    sol = finger.solve(2, 0.8)
    direct = [sol.displacements[finger.node(i), :2] for i in range(1, 5)]
    np.testing.assert_array_equal(np.array(res[0]["cases"][0]["uw_m"]), np.array(direct))


@pytest.mark.parametrize(
    "over, field",
    [
        ({"finger": {"n_crossbeams": 4, "elems_per_segment": 4, "inclinaton_deg": 3}}, "finger.inclinaton_deg"),
        ({"finger": {"n_crossbeams": "four", "elems_per_segment": 4}}, "finger.n_crossbeams"),
        ({"finger": {"height": -1.0, "elems_per_segment": 4}}, "finger.height"),
        ({"finger": {"E": {"ribz": 1e7}, "elems_per_segment": 4}}, "finger.E.ribz"),
        ({"finger": {"width": 0.04, "top_angle_deg": 30, "elems_per_segment": 4}}, "finger.top_angle_deg"),
        ({"finger": {"connection": "glued", "elems_per_segment": 4}}, "finger.connection"),
        ({"finger": {"n_crossbeams": 4, "elems_per_segment": 0}}, "finger.elems_per_segment"),
        ({"cases": [{"loads": []}]}, "cases[0].loads"),
        ({"cases": {"loads": []}}, "scene.cases"),
        ({"cases": [{"loads": [{"node": 2, "force": [1.0, 0.0]}], "nam": "x"}]}, "cases[0].nam"),
        ({"cases": [{"loads": [{"node": 2}, {"force": [1.0, 0.0]}]}]}, "cases[0].loads[1].node"),
        ({"cases": [{"name": 3, "loads": [{"node": 2}]}]}, "cases[0].name"),
        ({"loads": []}, "scene.loads"),
        ({"loads": [{"force": [1.0, 0.0]}]}, "loads[0].node"),
        ({"loads": [{"node": 2, "force": [1.0]}]}, "loads[0].force"),
        ({"loads": [{"node": 2, "force": [1.0, float("nan")]}]}, "loads[0].force[1]"),
        ({"solver": {"tol": 0.0}}, "solver.tol"),
        ({"solver": {"increments": 0}}, "solver.increments"),
        ({"solver": {"newton": 3}}, "solver.newton"),
        ({"output": {"nodes": []}}, "output.nodes"),
        ({"accuracy": {"target": 0.7}}, "accuracy.target"),
        ({"extra": 1}, "scene.extra"),
    ],
)
def test_each_bad_field_is_named_in_the_error(over, field):
    with pytest.raises(SceneError) as info:
        parse_scene(base_scene(**over))
    assert field in str(info.value)
    assert isinstance(info.value, fr.ModelError)


def test_a_load_at_a_junction_the_finger_lacks_is_an_error():
    with pytest.raises(SceneError, match="node must be in 0..5"):
        solve_scene(parse_scene(base_scene(loads=[{"node": 9, "force": [0.1, 0.0]}])))
    combo = [{"loads": [{"node": 2, "force": [0.1, 0.0]}, {"node": 7, "force": [0.1, 0.0]}]}]
    with pytest.raises(SceneError, match="node must be in 0..5"):
        solve_scene(parse_scene(base_scene(loads=[], cases=combo)))
    with pytest.raises(SceneError, match="node must be in 0..5"):  # also before an adaptive mesh
        solve_scene(parse_scene(base_scene(finger={}, loads=[], cases=combo, accuracy={"target": 1e-2})))


def test_left_out_keys_take_their_documented_defaults():
    """No [finger], [solver], [output] or [accuracy]: the paper's finger geometry on the
    validated joint model with its default mesh and Model.solve's defaults, all junctions 1..k
    reported, and the fixed mesh's error estimated (Richardson on doubling it)."""
    scene = parse_scene({"loads": [{"node": 3, "force": [0.5, 0.0]}]}, source="bare.toml")
    assert scene.title == "bare" and scene.accuracy is None
    res = solve_scene(scene)[0]
    finger = fr.JointFinRay(elems_per_segment=scene_mod.DEFAULT_ELEMS_PER_SEGMENT)
    assert res["model"] == "joint"
    assert res["elems_per_segment"] == finger.elems_per_segment == 4
    assert 0 < res["estimated_error"] < 0.05
    sol = finger.solve(3, 0.5)
    direct = np.array([sol.displacements[finger.node(i), :2] for i in range(1, 5)])
    assert res["cases"][0]["nodes"] == [1, 2, 3, 4]
    np.testing.assert_array_equal(np.array(res["cases"][0]["uw_m"]), direct)
    np.testing.assert_array_equal(np.array(res["cases"][0]["state"]), sol.displacements)


def test_with_an_accuracy_target_a_finger_that_gives_its_mesh_keeps_it():
    data = base_scene(fingers=[{"name": "fixed", "elems_per_segment": 3}, {"name": "adapted"}],
                      accuracy={"target": 1e-2})
    del data["finger"]
    scene = parse_scene(data)
    fixed, adapted = solve_scene(scene)
    assert fixed["elems_per_segment"] == 3 and fixed["estimated_error"] > 0
    assert adapted["elems_per_segment"] is None and adapted["segment_elems"] is not None
    assert adapted["estimated_error"] < 1e-2


def test_a_load_combination_is_one_case_with_all_its_loads():
    """[[cases]]: the loads act together, equal to one direct solve of their sum (which the
    two single-load solves do not add up to: the model is nonlinear)."""
    combo = {"name": "pinch", "loads": [{"node": 2, "force": [0.8, 0.0]}, {"node": "tip", "force": [0.3, 0.1]},
                                        {"node": 2, "force": [0.0, -0.2], "moment": 1e-3}]}
    scene = parse_scene(base_scene(loads=[], cases=[combo]))
    assert [c.label for c in scene.cases] == ["pinch"]
    res = solve_scene(scene)[0]
    assert len(res["cases"]) == 1 and res["cases"][0]["load"] == "pinch"
    assert res["cases"][0]["loads"] == ["(0.8, 0) N at node 2", "(0.3, 0.1) N at tip",
                                        "(0, -0.2) N, 0.001 N m at node 2"]
    finger = fr.FinRay(elems_per_segment=4)
    loads = np.zeros((len(finger.nodes), 3))
    loads[finger.node(2)] = (0.8, -0.2, 1e-3)
    loads[finger.tip] = (0.3, 0.1, 0.0)
    sol = finger.model.solve(loads)
    np.testing.assert_array_equal(np.array(res["cases"][0]["state"]), sol.displacements)
    apart = finger.solve(2, (0.8, -0.2)).displacements + finger.solve(finger.n_crossbeams + 1, (0.3, 0.1)).displacements
    assert np.max(np.abs(apart - sol.displacements)) > 1e-4  # [m]: superposition is not the answer


def test_an_unnamed_combination_is_labelled_by_its_loads_and_follows_the_single_loads():
    scene = parse_scene(base_scene(cases=[{"loads": [{"node": 1, "force": [0.2, 0.0]}, {"node": 3}]}]))
    assert [c.label for c in scene.cases] == ["(0.8, 0) N at node 2", "(0.2, 0) N at node 1 + (0, 0) N at node 3"]


def test_every_example_says_what_it_does_and_parses():
    files = sorted(EXAMPLES.glob("*.toml"))
    assert len(files) >= 4
    for path in files:
        text = path.read_text()
        assert text.startswith("# "), f"{path.name}: no leading comment saying what it does"
        scene = load_scene(path)
        assert scene.title and scene.title != path.stem, path.name
        assert scene.cases or scene.objects or scene.grasp, path.name


def test_the_combined_example_solves_as_its_comment_says(capsys):
    assert main(["solve", str(EXAMPLES / "combined_loads.toml")]) == 0
    out = capsys.readouterr().out
    assert "load 0.8 N at C2 + 0.3 N at the tip" in out and "load (0.8, 0) N at node 2" in out
    res = solve_scene(load_scene(EXAMPLES / "combined_loads.toml"))[0]
    assert res["model"] == "joint"
    finger = fr.JointFinRay(elems_per_segment=res["elems_per_segment"])
    loads = finger.point_load(2, 0.8) + finger.point_load(finger.n_crossbeams + 1, 0.3)
    np.testing.assert_array_equal(np.array(res["cases"][0]["state"]), finger.solve(2, 0.8).displacements)
    np.testing.assert_array_equal(np.array(res["cases"][1]["state"]), finger.model.solve(loads).displacements)


def test_accuracy_target_is_met_against_a_converged_mesh():
    target = 2e-3
    scene = parse_scene(base_scene(finger={"n_crossbeams": 3, "model": "paper"}, accuracy={"target": target}))
    res = solve_scene(scene)[0]
    assert res["estimated_error"] < target
    # Converged reference: 64 elements per segment (change per doubling ~1e-6 there).
    ref_finger = fr.FinRay(n_crossbeams=3, elems_per_segment=64)
    sol = ref_finger.solve(2, 0.8)
    ref = np.array([sol.displacements[ref_finger.node(i), :2] for i in range(1, 4)])
    got = np.array(res["cases"][0]["uw_m"])
    err = np.max(np.linalg.norm(got - ref, axis=1) / np.linalg.norm(ref, axis=1))
    assert err < target, (err, res["elems_per_segment"])
    # ... and the estimate is an honest one: not wildly pessimistic either.
    assert err > res["estimated_error"] / 10


def test_finray_solve_command_writes_json(tmp_path, capsys):
    out = tmp_path / "r.json"
    assert main(["solve", str(EXAMPLES / "design_variants.toml"), "--out", str(out)]) == 0
    data = json.loads(out.read_text())
    assert [r["name"] for r in data["results"]] == [
        "inclination -10 deg", "inclination 0 deg", "inclination +10 deg, soft ribs"]
    assert "node 2" in capsys.readouterr().out


def test_finray_solve_reports_a_bad_scene_with_exit_code_1(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('[finger]\nelems_per_segment = 4\nconection = "rigid"\n[[loads]]\nnode = 1\nforce = [0.1, 0.0]\n')
    assert main(["solve", str(bad)]) == 1
    assert "finger.conection" in capsys.readouterr().err
    assert main(["solve", str(tmp_path / "missing.toml")]) == 1


def test_a_scene_with_an_object_presses_the_finger(tmp_path):
    """[[objects]] + [contact]: the force at each travel station equals a direct solve_contact."""
    from finray_rs.contact import Circle, solve_contact
    from finray_rs.scene import load_scene, solve_scene

    path = tmp_path / "press.toml"
    path.write_text(
        'title = "press"\n[finger]\nelems_per_segment = 2\n'
        '[[objects]]\nshape = "circle"\nradius = 0.01\nat_node = 2\n[contact]\ntravel = 0.004\nsteps = 2\n'
    )
    res = solve_scene(load_scene(path))[0]["contact"]
    finger = fr.FinRay(elems_per_segment=2)
    y = finger.nodes[finger.node(2), 1]
    direct = solve_contact(finger, [Circle(0.01, x=-0.0005 - 0.01, y=y, motion=(1, 0))], travel=0.004, steps=2)
    assert res["travel_m"] == pytest.approx([0.0, 0.002, 0.004])
    at = [int(np.flatnonzero(np.isclose(direct.travel, t, rtol=0, atol=1e-15))[0]) for t in (0.0, 0.002, 0.004)]
    assert np.allclose(np.array(res["force_N"])[:, 0], direct.force()[at], atol=1e-12)
    assert np.all(np.array(res["force_N"])[1:, 0, 0] > 0)


@pytest.mark.parametrize(
    "objects, message",
    [
        ('[[objects]]\nshape = "blob"\n', "shape"),
        ('[[objects]]\nshape = "circle"\nat_node = 2\n', "radius"),
        ('[[objects]]\nshape = "circle"\nradius = 0.01\n', "position"),
        ('[[objects]]\nshape = "circle"\nradius = 0.01\nat_node = 2\nx = 0.0\n', "not both"),
    ],
)
def test_bad_objects_are_scene_errors(tmp_path, objects, message):
    from finray_rs.scene import SceneError, load_scene

    path = tmp_path / "bad.toml"
    path.write_text('[finger]\nelems_per_segment = 2\n' + objects + '[contact]\ntravel = 0.001\n')
    with pytest.raises(SceneError, match=message):
        load_scene(path)
