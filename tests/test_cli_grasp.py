"""``finray grasp``: the report folder and its numbers against the grasp API."""

import csv

import numpy as np
import pytest

import finray_rs as fr
from finray_rs.cli import main
from finray_rs.contact import Circle
from finray_rs.grasp import Gripper, grasp, hold_force


def test_grasp_report_matches_the_api(tmp_path, capsys):
    out = tmp_path / "g"
    code = main(["grasp", "--travel", "12", "--steps", "12", "--elems", "4", "--max-elems", "4", "--weight", "0.1",
                 "--no-plot", "--out", str(out)])
    assert code == 0
    text = (out / "grasp.md").read_text()
    assert "hold force [N]" in text and "| slip |" in text
    rows = list(csv.DictReader(open(out / "grasp.csv")))
    finger = fr.FinRay(elems_per_segment=4)
    y = float(finger.nodes[finger.node(2), 1])
    g = Gripper(finger, opening=0.024)
    closed = grasp(g, Circle(0.010, y=y, friction=0.5, free=True), travel=0.012, steps=12)
    assert len(rows) == len(closed)
    assert float(rows[-1]["squeeze_N"]) == pytest.approx(closed.squeeze[-1], rel=1e-5)
    assert float(rows[-1]["object_y_mm"]) == pytest.approx(1e3 * closed.pose[-1, 1], rel=1e-5)
    h = hold_force(closed, max_force=10.0, preload=(0.0, 0.1))
    assert f"| 12 | {h.force:.5f} |" in text


@pytest.mark.parametrize("argv, message", [
    (["grasp", "--at", "7", "--no-plot"], "junctions C1..C4"),
    (["grasp", "--mu", "-0.1", "--no-plot"], "--mu must be >= 0"),
    (["grasp", "--weight", "-1", "--no-plot"], "--weight must be >= 0"),
])
def test_grasp_bad_options_are_named(tmp_path, capsys, argv, message):
    assert main(argv + ["--out", str(tmp_path / "x")]) == 1
    assert message in capsys.readouterr().err


def test_grasp_draws_its_figures(tmp_path):
    pytest.importorskip("matplotlib")
    out = tmp_path / "f"
    assert main(["grasp", "--travel", "8", "--steps", "4", "--elems", "2", "--out", str(out)]) == 0
    assert (out / "grasp.png").stat().st_size > 10_000


def test_grasp_study_command_writes_its_tables(tmp_path):
    out = tmp_path / "s"
    assert main(["grasp", "--study", "--only", "connection", "--travel", "10", "--steps", "10", "--elems", "4",
                 "--max-elems", "4", "--out", str(out)]) == 0
    rows = list(csv.DictReader(open(out / "grasp_study.csv")))
    assert len(rows) == 8 and {r["design"] for r in rows} == {"rigid", "simple"}
    # the printed mesh error is the Richardson estimate from the same grasp on half the mesh
    row = next(r for r in rows if r["design"] == "rigid" and r["radius_mm"] == "10" and r["height_mm"] == "28.8")
    f4, f2 = (grasp(Gripper(fr.FinRay(elems_per_segment=e), opening=0.024),
                    Circle(0.010, y=0.0288, friction=0.5, free=True), travel=0.010, steps=10).squeeze[-1]
              for e in (4, 2))
    assert float(row["squeeze_N"]) == pytest.approx(f4, rel=1e-5)
    assert float(row["squeeze_mesh_error_N"]) == pytest.approx(abs(f4 - f2) / 3, rel=1e-2)
    assert main(["grasp", "--study", "--only", "nonsense", "--out", str(out)]) == 1


def test_a_grasp_scene_file_drives_the_command(tmp_path):
    from finray_rs.errors import SceneError
    from finray_rs.scene import parse_scene

    text = """
title = "small grasp"
[finger]
elems_per_segment = 4
n_crossbeams = 3
[grasp]
radius = 0.008
at_node = 1
friction = 0.4
travel = 0.006
steps = 6
opening = 0.020
"""
    scene_file = tmp_path / "g.toml"
    scene_file.write_text(text)
    out = tmp_path / "out"
    assert main(["grasp", "--scene", str(scene_file), "--max-elems", "4", "--no-plot", "--out", str(out)]) == 0
    rows = list(csv.DictReader(open(out / "grasp.csv")))
    finger = fr.FinRay(n_crossbeams=3, elems_per_segment=4)
    y = float(finger.nodes[finger.node(1), 1])
    closed = grasp(Gripper(finger, opening=0.020), Circle(0.008, y=y, friction=0.4, free=True), travel=0.006, steps=6)
    assert float(rows[-1]["squeeze_N"]) == pytest.approx(closed.squeeze[-1], rel=1e-5)
    assert "μ = 0.4" in (out / "grasp.md").read_text()
    # bad [grasp] fields are named; a grasp-only scene is not a `finray solve` scene
    with pytest.raises(SceneError, match=r"grasp\.friction: must be >= 0"):
        parse_scene({"grasp": {"friction": -0.1}})
    with pytest.raises(SceneError, match=r"grasp\.radius_mm: unknown field"):
        parse_scene({"grasp": {"radius_mm": 10}})
    assert main(["solve", str(scene_file), "--out", str(tmp_path / "s")]) == 1
