"""Validation at every point (finray_rs.validation.points, .convergence, .collapse) against the
stored continuum: the joint model at every junction and the tip, the continuum's own error."""

from __future__ import annotations

import math

import numpy as np
import pytest

from finray_rs.validation.convergence import richardson_vector
from finray_rs.validation.points import CONVERGENCE_PATH, converged_point_table, scene_tables
from finray_rs.validation.report import load_reference


def test_richardson_vector_recovers_the_limit_and_order_of_a_synthetic_sequence():
    limit, c, p = np.array([1.0, -0.5]), np.array([0.3, 0.1]), 1.5
    d = [limit + c * s**p for s in (4.0, 2.0, 1.0)]
    ext, order, err = richardson_vector(*d)
    assert order == pytest.approx(p, rel=1e-9)
    np.testing.assert_allclose(ext, limit, rtol=1e-12, atol=1e-12)
    assert err == pytest.approx(np.linalg.norm(d[2] - limit), rel=1e-9)
    assert math.isinf(richardson_vector([0, 0], [1, 0], [0, 0])[2])  # no contraction: no estimate


def test_joint_model_at_every_stored_point_of_the_default_scene():
    """Regression bands of docs/validation_points.md (default scene, against the h/4 continuum):
    every junction within 2 %; the tip is the known worst point (2.58 %)."""
    scene = load_reference()["scenes"]["default"]
    _, s = scene_tables("default", scene, "joint")
    assert s["loaded"][0] < 1.0 and s["loaded"][1] < 2.0
    assert s["other"][0] < 1.0 and s["other"][1] < 2.0
    assert s["tip"][1] < 2.7
    assert s["beam_error"] < 0.1  # the beam side's own mesh error (8, 16, 32), in %


def test_joint_model_within_one_percent_of_the_mesh_converged_continuum_at_every_point():
    assert CONVERGENCE_PATH.exists()
    lines = converged_point_table("joint")
    rows = [ln for ln in lines if ln.startswith("| 2, ")]
    assert len(rows) == 4  # four forces at C2
    for row in rows:
        cells = row.strip("|").split("|")[1:]
        assert len(cells) == 9  # C1..C4, T, B1..B4
        for cell in cells:
            err, cont_err = (float(x) for x in cell.split("[")[0].split("±"))
            assert abs(err) < 1.0 and cont_err < 0.25, row


def test_continuum_collapse_brackets_the_beam_limit_load_on_a_coarse_mesh():
    pytest.importorskip("gmsh")
    pytest.importorskip("scipy")
    import finray_rs as fr
    from finray_rs.validation.collapse import continuum_collapse

    c = continuum_collapse({}, 4, size=0.001, rtol=1e-2)
    assert c["how"] in ("newton", "eigenvalue") and c["lower"] < c["upper"]
    assert all(lam > 0 for lam in c["lambda_min"])  # every accepted state positive definite
    beam = fr.JointFinRay(elems_per_segment=32).max_allowable_force(4).force
    assert abs(beam / c["lower"] - 1) < 0.03  # item 4's target, even on this coarse mesh


def test_loaded_at_c1_the_joint_models_tip_misses_two_percent_of_the_converged_continuum():
    """Known miss, kept as a band (docs/validation.md): loaded at C1 the tip barely moves and the
    joint model's |d(T)| is 1.4–2.8 % short of the extrapolated continuum (h/2, h/4, h/8);
    every junction, C1..C4 and B1..B4, stays within 1.3 %."""
    lines = converged_point_table("joint")
    rows = [ln for ln in lines if ln.startswith("| 1, ")]
    assert len(rows) == 4
    tips = []
    for row in rows:
        cells = row.strip("|").split("|")[1:]
        errs = [float(c.split("[")[0].split("±")[0]) for c in cells]
        tips.append(errs[4])
        assert max(abs(e) for i, e in enumerate(errs) if i != 4) < 1.3, row
    assert -3.0 < min(tips) < -2.0 and max(tips) < -1.3, tips
    summary = [ln for ln in lines if ln.startswith("| tip |")]
    assert summary and float(summary[0].split("|")[4]) > 2.0  # "worst + its error" says the target is missed
