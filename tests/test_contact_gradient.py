"""Exact design gradients of the press force (rust/src/sensitivity/contact.rs) against central
finite differences of full contact solves.

The press scene (docs/scenes.md §4): a Fin-Ray finger (k = 3, 4 elements per segment) pressed by
a frictionless rigid cylinder of radius 10 mm at a fixed height, touching the contact side's
skin at travel 0 and moving along +x to a travel. The reference is the contact solve itself at
perturbed designs (x ± h per variable, each a full path from travel 0), so the adjoint's
equations (the sliding contact points, the skin and the body's start following the design) are
checked against what the forward model does. A finite difference whose step changes the set of
contact points (the press force is only piecewise smooth) is detected and not compared; the
counts are printed.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from finray_rs import _core
from finray_rs.errors import ModelError

K = 3
PARAMS = {"n_crossbeams": K, "elems_per_segment": 4}
VARS = ["h_contact", "h_back", "h_rib1", "h_rib2", "h_rib3", "y_rib1", "y_rib2", "y_rib3", "top_angle",
        "inclination"]
H = 0.072


def _set(values: dict, name: str, x: float) -> dict:
    v = {**values, "h_ribs": list(values["h_ribs"]), "rib_heights": list(values["rib_heights"])}
    if name.startswith("h_rib"):
        v["h_ribs"][int(name[5:]) - 1] = x
    elif name.startswith("y_rib"):
        v["rib_heights"][int(name[5:]) - 1] = x
    else:
        v[name] = x
    return v


def _get(values: dict, name: str) -> float:
    if name.startswith("h_rib"):
        return values["h_ribs"][int(name[5:]) - 1]
    if name.startswith("y_rib"):
        return values["rib_heights"][int(name[5:]) - 1]
    return values[name]


def _signature(r: dict) -> tuple:
    """The active set: (model element, is a node) per contact point."""
    return tuple(zip(np.asarray(r["active_elements"]).tolist(), np.asarray(r["active_nodes"]).tolist()))


def check_gradient(values: dict, travel: float, height: float, rel_step: float = 1e-5):
    """(checked, changed, worst relative error) over VARS for push and peak."""
    r = _core.finray_press_evaluate(PARAMS, values, VARS, travel, height=height)
    assert r["n_contacts"] >= 1 and r["push"] > 0
    assert r["polished"], "the contact points could not be placed at their gap minima"
    assert r["gap_residual"] < 1e-9 and r["equilibrium_residual"] < 1e-8
    base = _signature(r)
    checked = changed = 0
    worst = 0.0
    for j, name in enumerate(VARS):
        x0 = _get(values, name)
        h = rel_step * (abs(x0) if name.startswith(("h_", "y_")) else 1.0)
        rp = _core.finray_press_evaluate(PARAMS, _set(values, name, x0 + h), [], travel, height=height)
        rm = _core.finray_press_evaluate(PARAMS, _set(values, name, x0 - h), [], travel, height=height)
        if _signature(rp) != base or _signature(rm) != base or not (rp["polished"] and rm["polished"]):
            changed += 1  # the step crosses a change of the contact set: one-sided derivatives only
            continue
        checked += 1
        for key in ("push", "peak"):
            fd = (rp[key] - rm[key]) / (2 * h)
            ex = float(r[key + "_gradient"][j])
            # the solve's tolerance (1e-12 relative) over the step is the finite difference's noise
            floor = 1e-9 * abs(r[key]) / h * rel_step
            err = abs(fd - ex)
            assert err <= 1e-6 * abs(ex) + floor, f"{name}: d{key}: FD {fd:.9e} exact {ex:.9e} (travel {travel})"
            worst = max(worst, err / max(abs(ex), 1e-300))
    return checked, changed, worst


def _default_values(k: int = K) -> dict:
    return {"h_contact": 1e-3, "h_back": 1e-3, "h_ribs": [1e-3] * k,
            "rib_heights": [j * H / (k + 1) for j in range(1, k + 1)], "top_angle": math.radians(30.0),
            "inclination": 0.0}


def test_press_force_gradient_of_the_default_design():
    checked, changed, worst = check_gradient(_default_values(), 0.012, 0.0288)
    print(f"\ndefault design, 12 mm: {checked} variables checked, {changed} skipped (contact set changed), "
          f"worst relative error {worst:.1e}")
    assert checked == len(VARS)


STATS = {"examples": 0, "checked": 0, "changed": 0, "worst": 0.0}


@settings(max_examples=6, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(h=st.lists(st.floats(0.8e-3, 1.3e-3), min_size=5, max_size=5),
       dy=st.lists(st.floats(-0.15, 0.15), min_size=3, max_size=3),
       angle=st.floats(22.0, 38.0), incl=st.floats(-8.0, 8.0),
       travel=st.floats(0.003, 0.02), height=st.floats(0.02, 0.045))
def test_press_force_gradient_over_random_designs(h, dy, angle, incl, travel, height):
    gap = H / (K + 1)
    values = {"h_contact": h[0], "h_back": h[1], "h_ribs": h[2:],
              "rib_heights": [(j + 1 + dy[j]) * gap for j in range(K)],
              "top_angle": math.radians(angle), "inclination": math.radians(incl)}
    checked, changed, worst = check_gradient(values, travel, height)
    STATS["examples"] += 1
    STATS["checked"] += checked
    STATS["changed"] += changed
    STATS["worst"] = max(STATS["worst"], worst)
    print(f"\nrandom designs so far: {STATS}")
    # the contact set is stable for most variables at a generic design
    assert checked >= len(VARS) // 2, f"only {checked} of {len(VARS)} finite differences kept the contact set"


def test_press_force_detects_a_change_of_the_contact_set():
    """Along the travel the contact set changes (a point's minimum crosses a node, a second
    region appears): the signature the checks compare does change, so a finite difference across
    it is recognised instead of being compared with the one-sided gradient."""
    v = _default_values()
    sigs = [_signature(_core.finray_press_evaluate(PARAMS, v, [], t, height=0.0288)) for t in (0.004, 0.012, 0.024)]
    assert len(set(sigs)) > 1, sigs


def test_press_evaluate_bad_input():
    v = _default_values()
    with pytest.raises(ModelError):
        _core.finray_press_evaluate(PARAMS, v, VARS, -1e-3)
    with pytest.raises(ModelError):
        _core.finray_press_evaluate(PARAMS, v, ["h_rib9"], 0.01)
    with pytest.raises(ModelError):
        _core.finray_press_evaluate(PARAMS, v, VARS, 0.01, radius=0.0)
    # an object that never reaches the finger: zero force, zero gradient, said plainly
    r = _core.finray_press_evaluate(PARAMS, v, VARS, 0.01, clearance=0.05)
    assert r["n_contacts"] == 0 and r["push"] == 0.0 and np.all(np.asarray(r["push_gradient"]) == 0.0)


def test_joint_model_press_force_gradient():
    """The joint model (JointFinRay: rigid zones ζ, their stiffness factor, the shear factor κ
    of the Timoshenko elements) through ``model_press_evaluate`` and the fields of
    ``joint_fields``, against central differences of full contact solves on JointFinRay models
    built at the perturbed parameters."""
    from finray_rs import JointFinRay
    from finray_rs.joint_design import joint_fields

    names = ["rigid_zones", "rigid_factor", "shear_factor"]
    opts = dict(n_crossbeams=3, elems_per_segment=4, rigid_zones=0.4)
    x0 = {"rigid_zones": 0.4, "rigid_factor": 1e3, "shear_factor": 5.0 / 6.0}
    finger, (dx, dea, dei, dga) = joint_fields(names, **opts)
    height = 0.0288  # between C1 and C2 of the k = 3 finger
    # at 6 mm (past ~7 mm the joint model's contact point reaches the rigid zone of C2 and the
    # contact path needs hundreds of sub-steps: docs/optimization.md)
    travel = 0.006
    r = _core.model_press_evaluate(finger.model._core, names, dx, dea, dei, dga, travel, height)
    assert r["n_contacts"] >= 1 and r["polished"] and r["push"] > 0
    empty = (np.zeros((0, dx.shape[1], 2)), np.zeros((0, dea.shape[1])), np.zeros((0, dea.shape[1])),
             np.zeros((0, dea.shape[1])))
    for j, name in enumerate(names):
        h = 1e-5 * x0[name]
        out = []
        for x in (x0[name] + h, x0[name] - h):
            m = JointFinRay(**{**opts, name: x}).model._core
            out.append(_core.model_press_evaluate(m, [], *empty, travel, height))
        assert all(_signature(o) == _signature(r) for o in out), name
        fd = (out[0]["push"] - out[1]["push"]) / (2 * h)
        ex = float(r["push_gradient"][j])
        assert abs(fd - ex) <= 1e-6 * abs(ex) + 1e-9 * r["push"] / x0[name], (name, fd, ex)
