"""Design studies (finray_rs.study, finray_rs.report, `finray study`): values, executors, report."""

import math
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

import numpy as np
import pytest

import finray_rs as fr
from finray_rs.cli import main
from finray_rs.report import write_report
from finray_rs.study import evaluate_design, paper_studies, sweep

FORCES = (0.2, 0.4)
DESIGNS = [{"n_crossbeams": 2}, {"n_crossbeams": 3, "inclination": math.radians(10)}, {"connection": "simple"}]


def test_paper_studies_are_the_papers_section_iii():
    s = paper_studies()
    assert [p["n_crossbeams"] for _, p in s["crossbeams"]] == [2, 3, 4, 5]
    assert [round(math.degrees(p["top_angle"])) for _, p in s["top angle"]] == [20, 30, 40]
    assert [round(math.degrees(p["inclination"])) for _, p in s["inclination"]] == [-10, 0, 10]
    assert [p["connection"] for _, p in s["connection"]] == ["rigid", "simple"]


def test_evaluate_design_equals_direct_solves():
    res = evaluate_design({"n_crossbeams": 3}, FORCES, elems_per_segment=2)
    finger = fr.FinRay(n_crossbeams=3, elems_per_segment=2)
    for i in (1, 2, 3):
        for f, d in zip(FORCES, res["displacement"][i]):
            assert d == finger.solve(i, f).displacement(finger.node(i))
        assert res["stiffness"][i] == pytest.approx(FORCES[0] / res["displacement"][i][0], rel=1e-15)
    # The force-displacement curve ends at the largest force's displacement.
    f_end, d_end = res["curve"][2][-1]
    assert f_end == pytest.approx(FORCES[-1]) and d_end == res["displacement"][2][-1]


def test_sweep_on_executors_equals_the_serial_sweep():
    serial = sweep(DESIGNS, FORCES, elems_per_segment=2)
    with ThreadPoolExecutor(2) as ex:
        threaded = sweep(DESIGNS, FORCES, elems_per_segment=2, executor=ex)
    with ProcessPoolExecutor(2) as ex:
        procs = sweep(DESIGNS, FORCES, elems_per_segment=2, executor=ex)
    for a, b, c in zip(serial, threaded, procs):
        assert a["displacement"] == b["displacement"] == c["displacement"]
        assert a["shapes"] == c["shapes"]


def test_sweep_on_a_local_dask_cluster_equals_the_serial_sweep():
    distributed = pytest.importorskip("distributed", reason="dask.distributed is an optional extra")
    serial = sweep(DESIGNS, FORCES, elems_per_segment=2)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0") as cluster, distributed.Client(cluster) as client:
        on_dask = sweep(DESIGNS, FORCES, elems_per_segment=2, executor=client.get_executor())
    assert [r["displacement"] for r in on_dask] == [r["displacement"] for r in serial]


def test_softer_designs_are_more_compliant_in_the_study():
    rigid, simple = sweep([{}, {"connection": "simple"}], FORCES, elems_per_segment=2)
    for i in (1, 2, 3, 4):
        assert simple["displacement"][i][-1] > rigid["displacement"][i][-1]
        assert simple["stiffness"][i] < rigid["stiffness"][i]


def test_report_has_the_papers_table_layout_and_every_file(tmp_path):
    studies = {"crossbeams": paper_studies()["crossbeams"][:2]}
    results = {"crossbeams": sweep([p for _, p in studies["crossbeams"]], FORCES, elems_per_segment=2)}
    path = write_report(studies, results, tmp_path)
    text = path.read_text()
    assert "| node | |d| [mm] at 0.2 N | |d| [mm] at 0.4 N | mean [mm] | SD [mm] |" in text
    d = results["crossbeams"][0]["displacement"][1]
    mean_mm = np.mean([v * 1e3 for v in d])
    sd_mm = np.std([v * 1e3 for v in d])
    assert f"| 1 | {d[0]*1e3:.3f} | {d[1]*1e3:.3f} | {mean_mm:.3f} | {sd_mm:.3f} |" in text
    for name in ("displacements.csv", "stiffness.csv", "shapes_crossbeams.png", "force_displacement.png", "summary.png"):
        assert (tmp_path / name).stat().st_size > 100, name
    rows = (tmp_path / "displacements.csv").read_text().splitlines()
    assert len(rows) == 1 + (2 + 3) * len(FORCES)  # k = 2 and k = 3, every node and force


def test_finray_study_command_writes_a_report(tmp_path, capsys):
    out = tmp_path / "rep"
    assert main(["study", "--only", "connection", "--elems", "2", "--forces", "0.2,0.4", "--out", str(out), "--quiet"]) == 0
    assert (out / "report.md").exists() and (out / "shapes_connection.png").exists()
    printed = capsys.readouterr().out
    assert "connection: simple" in printed or "simple" in printed
    assert main(["study", "--only", "colour", "--out", str(out)]) == 1
