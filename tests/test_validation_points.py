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
    """docs/validation_points.md (default scene, against the h/4 continuum): every junction and
    the tip within 2 %, mean within 1 %, for loads at C1..C4."""
    scene = load_reference()["scenes"]["default"]
    _, s = scene_tables("default", scene, "joint")
    for group in ("loaded", "other", "tip"):
        assert s[group][0] < 1.0 and s[group][1] < 2.0, (group, s[group])
    assert s["beam_error"] < 0.1  # the beam side's own mesh error (8, 16, 32), in %


def _converged_rows(lines, node):
    rows = [ln for ln in lines if ln.startswith(f"| {node}, ")]
    out = []
    for row in rows:
        cells = row.strip("|").split("|")[1:]
        assert len(cells) == 9, row  # C1..C4, T, B1..B4
        out.append([tuple(float(x) for x in c.split("[")[0].split("±")) for c in cells])
    return np.array(out)  # (forces, points, 2): error %, the continuum's remaining error %


def test_joint_model_meets_the_target_at_every_point_of_the_mesh_converged_continuum():
    """Default finger, loads at C1..C4, four forces, every point C1..C4, T, B1..B4, against the
    Richardson limit of h/2, h/4, h/8: |error| + the limit's remaining error <= 2 %, and the mean
    |error| of each group (loaded junction, other junctions, tip, back junctions) <= 1 %."""
    assert CONVERGENCE_PATH.exists()
    lines = converged_point_table("joint")
    for node in (1, 2, 3, 4):
        t = _converged_rows(lines, node)
        assert t.shape == (4, 9, 2), node
        assert np.all(np.abs(t[..., 0]) + t[..., 1] <= 2.0), (node, t[..., 0])
        assert np.all(t[..., 1] < 0.35), node  # the continuum's own remaining error, in %
    summary = {ln.split("|")[1].strip(): ln for ln in lines if ln.startswith("| ") and "junction" in ln or
               ln.startswith("| tip |")}
    assert len(summary) == 4, summary
    for g, ln in summary.items():
        mean, worst, bound = (float(x) for x in ln.split("|")[2:5])
        assert mean <= 1.0 and bound <= 2.0, ln


def test_loaded_at_c1_the_error_no_longer_grows_with_the_force():
    """The force on the outer face (load_at="surface", as the continuum applies it): loaded at C1,
    the joint model's errors at C1 and at the tip change over 0.2–0.8 N by less than half as much
    as with the force at the centerline (there C1 went from -0.75 to -1.24 % and T from -1.4 to
    -2.8 % with the earlier zone rule), and the tip stays within 1.5 %."""
    surface = _converged_rows(converged_point_table("joint"), 1)[..., 0]
    center = _converged_rows(converged_point_table("joint", options={"load_at": "centerline"}), 1)[..., 0]
    for p in (0, 4):  # C1, T
        assert np.ptp(surface[:, p]) < 0.5 * np.ptp(center[:, p]), (p, surface[:, p], center[:, p])
    assert np.all(np.abs(surface[:, 4]) < 1.5) and np.min(center[:, 4]) < -1.5, (surface[:, 4], center[:, 4])
