"""Scene files (finray_rs.scene): parsing, field-naming validation, solving, accuracy target."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

import finray_rs as fr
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
    assert s.accuracy == 1e-3 and len(s.loads) == 2 and s.loads[1].node == "tip"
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
        ({"finger": {"n_crossbeams": 4}}, "elems_per_segment or an [accuracy]"),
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
