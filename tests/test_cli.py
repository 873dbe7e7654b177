"""Tests of the text tables (finray_rs.tables) and the `finray` command line.

The table tests need neither the compiled core nor matplotlib: if the package cannot be
imported (extension not built), tables.py is loaded from its file.  The command-line
tests run the real library end to end and are skipped only when it is not built.
"""

from __future__ import annotations

import csv
import importlib.util
import io
import math
import pathlib
import re
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]

try:
    import finray_rs
    from finray_rs import tables

    HAVE_LIB = hasattr(finray_rs, "FinRay")
except ImportError:  # extension not built: test the pure-Python tables on their own
    HAVE_LIB = False
    _spec = importlib.util.spec_from_file_location(
        "_finray_tables_standalone", ROOT / "python" / "finray_rs" / "tables.py")
    tables = importlib.util.module_from_spec(_spec)
    _spec.loader.exec_module(tables)

needs_lib = pytest.mark.skipif(not HAVE_LIB, reason="finray_rs extension is not built")

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

# The paper's Table "numbers of crossbeams", 2-crossbeam block (values used as mm here),
# with its N.A. cell; the paper's Ave/SD columns are 11.4/1.5, 4.0/1.0, 5.0/1.7 and the
# per-force Ave row 5.3, 6.1, 7.8, 9.35 (magnitudes of the signed entries).
PAPER_K2_MM = {
    1: {0.2: 9.0, 0.4: 11.5, 0.6: 12.0, 0.8: 13.2},
    2: {0.2: 3.0, 0.4: 3.3, 0.6: 4.1, 0.8: 5.5},
    3: {0.2: 3.9, 0.4: 3.6, 0.6: 7.3, 0.8: None},
}


def _metres(rows_mm):
    return {i: {f: (None if v is None else v / 1000.0) for f, v in cells.items()}
            for i, cells in rows_mm.items()}


def _table_rows(text: str) -> dict[str, list[str]]:
    """Label ("node 1", "mean", ...) -> cell strings, from a rendered table."""
    out = {}
    for line in text.splitlines():
        m = re.match(r"^(node \d+|mean)\s{2,}(.*)$", line)
        if m:
            out[m.group(1)] = m.group(2).split()
    return out


# ---------------------------------------------------------------- tables.py

def test_displacement_table_has_the_paper_layout():
    text = tables.displacement_table(_metres(PAPER_K2_MM), finger="k = 2 crossbeams")
    lines = text.splitlines()
    assert lines[0].startswith("k = 2 crossbeams")
    assert "[mm]" in lines[0]
    assert re.split(r"\s{2,}", lines[1].strip()) == [
        "node", "0.2 N", "0.4 N", "0.6 N", "0.8 N", "mean", "SD"]
    assert set(lines[2]) == {"-"}
    labels = [ln.split("  ")[0] for ln in lines[3:7]]
    assert labels == ["node 1", "node 2", "node 3", "mean"]


def test_row_mean_and_population_sd_match_the_paper():
    rows = _table_rows(tables.displacement_table(_metres(PAPER_K2_MM)))
    # node 1: mean of 9.0, 11.5, 12.0, 13.2 = 11.425; population SD = 1.530 (paper: 11.4, 1.5)
    assert rows["node 1"] == ["9.000", "11.500", "12.000", "13.200", "11.425", "1.530"]
    # node 2: 3.975, 0.968 (paper: 4.0, 1.0)
    assert rows["node 2"][-2:] == ["3.975", "0.968"]
    # node 3 without its N.A. cell: mean of 3.9, 3.6, 7.3, SD over those three (paper: 1.7)
    assert rows["node 3"] == ["3.900", "3.600", "7.300", "N.A.", "4.933", "1.678"]
    # bottom row: per-force means over the nodes with a value (paper: 5.3 6.1 7.8 9.35)
    assert rows["mean"][:4] == ["5.300", "6.133", "7.800", "9.350"]
    overall = [v for cells in PAPER_K2_MM.values() for v in cells.values() if v is not None]
    assert rows["mean"][4] == f"{sum(overall) / len(overall):.3f}"


def test_row_stats_hand_numbers():
    mean, sd = tables.row_stats([1.0, 2.0, 3.0, 4.0])
    assert mean == pytest.approx(2.5)
    assert sd == pytest.approx(math.sqrt(1.25))  # ddof = 0
    assert tables.row_stats([5.0]) == (5.0, 0.0)
    assert tables.row_stats([None, float("nan"), 2.0, float("inf")]) == (2.0, 0.0)
    assert tables.row_stats([None, float("nan")]) == (None, None)
    assert tables.row_stats([]) == (None, None)


def test_not_available_cells_are_marked_and_footnoted():
    rows = {1: {0.2: 1e-3, 0.4: None, 0.6: float("nan")},  # 0.8 missing altogether
            2: {0.2: None, 0.4: None, 0.6: None, 0.8: None}}
    text = tables.displacement_table(rows, forces=(0.2, 0.4, 0.6, 0.8),
                                     notes=["node 1, 0.4 N: ConvergenceError"])
    cells = _table_rows(text)
    assert cells["node 1"] == ["1.000", "N.A.", "N.A.", "N.A.", "1.000", "0.000"]
    assert cells["node 2"] == ["N.A."] * 6  # nothing converged: no mean, no SD
    assert cells["mean"] == ["1.000", "N.A.", "N.A.", "N.A.", "1.000"]
    foot = text.split("\n\n", 1)[1]
    assert foot.startswith("N.A.:") and "excluded from mean and SD" in foot
    assert "node 1, 0.4 N: ConvergenceError" in foot


def test_no_footnote_when_everything_converged():
    text = tables.displacement_table({1: {0.2: 1e-3, 0.4: 2e-3}})
    assert "N.A." not in text
    assert _table_rows(text)["node 1"] == ["1.000", "2.000", "1.500", "0.500"]


def test_forces_argument_orders_columns_and_float_keys_match():
    rows = {1: {0.1 + 0.2: 3e-3, 0.1: 1e-3}}  # 0.30000000000000004 must match 0.3
    text = tables.displacement_table(rows, forces=(0.3, 0.1))
    assert re.split(r"\s{2,}", text.splitlines()[1].strip())[1:3] == ["0.3 N", "0.1 N"]
    assert _table_rows(text)["node 1"][:2] == ["3.000", "1.000"]


def test_components_table_signed_mm_and_not_available():
    rows = {1: {0.2: (1.5e-3, -2.5e-4), 0.4: None}, 2: {0.2: (-1e-3, 3e-3), 0.4: (0.0, 0.0)}}
    text = tables.components_table(rows, finger="F")
    lines = text.splitlines()
    assert lines[0] == "F: displacement (u, w) of the loaded node [mm]"
    assert lines[1].split() == ["node", "u@0.2", "N", "w@0.2", "N", "u@0.4", "N", "w@0.4", "N"]
    cells = _table_rows(text)
    assert cells["node 1"] == ["+1.500", "-0.250", "N.A.", "N.A."]
    assert cells["node 2"] == ["-1.000", "+3.000", "+0.000", "+0.000"]
    assert "mean" not in cells
    assert "N.A.:" in text


def test_to_csv_long_format(tmp_path):
    comps = {1: {0.2: (3e-3, -4e-3), 0.4: None}, 2: {0.2: (0.0, 1e-3), 0.4: (0.0, 2e-3)}}
    mags = {1: {0.2: 5e-3, 0.4: None}, 2: {0.2: 1e-3, 0.4: 2e-3}}
    path = tmp_path / "study.csv"
    text = tables.to_csv(mags, comps, path=path)
    assert path.read_text(encoding="utf-8") == text
    rec = list(csv.DictReader(io.StringIO(text)))
    assert list(rec[0]) == ["node", "force_N", "d_mm", "u_mm", "w_mm", "status"]
    assert [(r["node"], r["force_N"], r["status"]) for r in rec] == [
        ("1", "0.2", "ok"), ("1", "0.4", "N.A."), ("2", "0.2", "ok"), ("2", "0.4", "ok")]
    assert float(rec[0]["d_mm"]) == pytest.approx(5.0)
    assert float(rec[0]["u_mm"]) == pytest.approx(3.0)
    assert float(rec[0]["w_mm"]) == pytest.approx(-4.0)
    assert rec[1]["d_mm"] == rec[1]["u_mm"] == ""
    plain = tables.to_csv(mags)
    assert plain.splitlines()[0] == "node,force_N,d_mm,status"


def test_finger_description_units():
    text = tables.finger_description(height=0.072, width=0.040, n_crossbeams=4,
                                     inclination=math.radians(-10), connection="simple",
                                     elems_per_segment=3)
    assert "H = 72.0 mm" in text and "W = 40.0 mm" in text
    assert "top angle 29.05 deg" in text
    assert "k = 4 crossbeams" in text and "inclination -10.0 deg" in text
    assert "simple connection" in text and "3 elements/segment" in text


# ---------------------------------------------------------------- the command line

SMALL = ["--crossbeams", "2", "--elems", "2", "--forces", "0.2,0.4", "--no-allowable"]


def _cells(text: str) -> dict[str, list[str]]:
    """Label -> cell strings of a table whose cells are "value ± error" (split on 2+ spaces)."""
    out = {}
    for line in text.splitlines():
        m = re.match(r"^(node \d+|finger)\s{2,}(.*)$", line)
        if m:
            out[m.group(1)] = re.split(r"\s{2,}", m.group(2).strip())
    return out


@needs_lib
def test_cli_small_case_prints_tables_and_writes_png(tmp_path, capsys):
    from finray_rs.cli import main
    from finray_rs.joints import build_finger

    assert main(SMALL + ["--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    mag_text = out.split("displacement magnitude", 1)[1].split("displacement (u, w)", 1)[0]
    rows = _cells(mag_text)
    assert sorted(rows) == ["node 1", "node 2"]
    header = next(ln for ln in mag_text.splitlines() if ln.startswith("node "))
    assert re.split(r"\s{2,}", header.strip()) == ["node", "0.2 N joint", "0.2 N paper", "0.4 N joint", "0.4 N paper"]
    assert "N.A." not in out
    # a fixed mesh of 2 elements per segment: no estimate (2 is not a multiple of 4), marked
    assert all(c.endswith("± ? !") for r in rows.values() for c in r)

    # the printed magnitudes are each model's |d| at the loaded node, in mm
    for col, model in ((0, "joint"), (1, "paper")):
        fr = build_finger(model, {"n_crossbeams": 2}, elems_per_segment=2)
        for i in (1, 2):
            for j, force in enumerate((0.2, 0.4)):
                d = fr.solve(i, force).displacements[fr.node(i), :2]
                assert rows[f"node {i}"][2 * j + col].split()[0] == f"{math.hypot(d[0], d[1]) * 1000:.3f}"

    png = tmp_path / "finray_deformed.png"
    assert str(png) in out
    data = png.read_bytes()
    assert data[:8] == PNG_MAGIC
    assert len(data) > 10_000


@needs_lib
def test_cli_no_plot_and_csv(tmp_path, capsys):
    from finray_rs.cli import main

    csv_path = tmp_path / "s.csv"
    assert main(SMALL + ["--out", str(tmp_path), "--no-plot", "--csv", str(csv_path)]) == 0
    assert not (tmp_path / "finray_deformed.png").exists()
    rec = list(csv.DictReader(csv_path.open(encoding="utf-8")))
    assert len(rec) == 8 and all(r["status"] == "ok" for r in rec)  # 2 models x 2 nodes x 2 forces
    assert {r["model"] for r in rec} == {"joint", "paper"}
    assert all(float(r["d_mm"]) > 0 for r in rec)


@needs_lib
def test_cli_degrees_are_converted_to_radians(tmp_path, capsys):
    from finray_rs.cli import main

    assert main(["--crossbeams", "2", "--elems", "1", "--forces", "0.2", "--no-plot",
                 "--top-angle", "40", "--inclination", "10", "--connection", "simple"]) == 0
    out = capsys.readouterr().out
    assert "top angle 40.00 deg" in out and "inclination +10.0 deg" in out
    assert "simple connection" in out


@needs_lib
def test_cli_bad_geometry_exits_1_naming_the_rib(tmp_path):
    # at -80 deg every rib heads into the base: it cannot meet the back side (SCENES 1)
    proc = subprocess.run(
        [sys.executable, "-m", "finray_rs", "--inclination", "-80", "--out", str(tmp_path)],
        capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1, proc.stderr
    assert "rib" in proc.stderr.lower()
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "finray_deformed.png").exists()


@needs_lib
@pytest.mark.parametrize("argv", [
    ["--crossbeams", "0"], ["--crossbeams", "two"], ["--elems", "0"],
    ["--forces", "0.2,abc"], ["--forces", "0.2,0.2"], ["--forces", "nan"],
    ["--connection", "glued"], ["--inclination", "inf"], ["--no-such-option"],
])
def test_cli_bad_values_are_usage_errors(argv, capsys):
    from finray_rs.cli import main

    assert main(argv + ["--no-plot"]) == 2
    assert "usage: finray" in capsys.readouterr().err


@needs_lib
def test_convergence_error_is_shown_as_not_available(tmp_path, capsys, monkeypatch):
    """A solve raising ConvergenceError becomes an N.A. cell with a footnote, not a crash."""
    import finray_rs.study as study
    from finray_rs.cli import main

    real = study.build_finger

    class OneCellFails:
        def __init__(self, finger):
            self._fr = finger

        def __getattr__(self, name):
            return getattr(self._fr, name)

        def solve(self, node, force, **opts):
            if node == 2 and force == 0.4:
                full = self._fr.solve(node, force, **opts)
                err = finray_rs.ConvergenceError("step could not converge (test)")
                err.solution = full  # stands in for the converged part
                raise err
            return self._fr.solve(node, force, **opts)

    monkeypatch.setattr(study, "build_finger", lambda *a, **k: OneCellFails(real(*a, **k)))
    assert main(SMALL + ["--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    rows = _cells(out.split("displacement (u, w)", 1)[0].split("displacement magnitude", 1)[1])
    assert rows["node 2"][2] == rows["node 2"][3] == "N.A."  # 0.4 N, both models
    assert rows["node 2"][0] != "N.A."
    assert "N.A. (joint): node 2, 0.4 N: no converged solution" in out
    assert (tmp_path / "finray_deformed.png").read_bytes()[:8] == PNG_MAGIC
