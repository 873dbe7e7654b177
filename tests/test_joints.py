"""JointFinRay (finite joints, Timoshenko, modulus) and the Model's shear option."""

from __future__ import annotations

import math

import numpy as np
import pytest

import finray_rs as fr
from finray_rs.errors import ModelError
from finray_rs.joints import JointFinRay


def _cantilever(n, shear=None, P=1e-6):
    nodes = np.column_stack([np.linspace(0, 1, n + 1), np.zeros(n + 1)])
    el = np.column_stack([np.arange(n), np.arange(1, n + 1)])
    m = fr.Model(nodes, el, E=1.0, A=1e6, I=1.0, supports={0: "clamped"}, shear=shear)
    loads = np.zeros((n + 1, 3))
    loads[-1, 1] = P
    return m.solve(loads, increments=1).displacements[-1]


def test_timoshenko_cantilever_adds_the_shear_deflection_PL_over_kGA():
    # linear limit (P -> 0): w = PL³/(3EI) + PL/(κGA), exact for the Timoshenko element
    P, gas = 1e-6, 4.0
    for n in (1, 5):
        w = _cantilever(n, shear=gas, P=P)[1]
        assert w / P == pytest.approx(1.0 / 3.0 + 1.0 / gas, rel=1e-5)


def test_infinite_shear_rigidity_is_euler_bernoulli():
    a = _cantilever(4, shear=None)
    b = _cantilever(4, shear=np.inf)
    assert np.array_equal(a, b)


@pytest.mark.parametrize("bad", [-1.0, 0.0, np.nan])
def test_bad_shear_rigidity_raises_model_error(bad):
    with pytest.raises(ModelError, match="shear"):
        _cantilever(3, shear=bad)
    with pytest.raises(ModelError, match="shear"):
        _cantilever(3, shear=np.ones(2))


def test_joint_model_node_is_the_contact_junction():
    J = JointFinRay(elems_per_segment=3)
    f = fr.FinRay()
    for i in range(J.n_crossbeams + 2):
        assert np.allclose(J.nodes[J.node(i)], f.nodes[f.node(i)])


def test_joint_model_without_options_equals_plain_finray():
    plain = fr.FinRay(elems_per_segment=8)
    joint = JointFinRay(rigid_zones=0.0, timoshenko=False, load_at="centerline", elems_per_segment=8)
    for i in (1, 3):
        a = plain.solve(i, 0.6).displacements[plain.node(i)]
        b = joint.solve(i, 0.6).displacements[joint.node(i)]
        assert np.allclose(a, b, rtol=1e-9, atol=1e-15)


def test_rigid_zone_lengths_follow_the_overlap_geometry():
    z = 0.5
    J = JointFinRay(rigid_zones=z, elems_per_segment=2)
    h = 1e-3
    # contact side segment 1 (C1 -> C2) meets the horizontal ribs at right angles: ζ·h/2
    assert J.zones[(1, 0)] == pytest.approx(z * h / 2)
    # rib 1 (segment 2(k+1)) at the back side, an angle γ off it: its far edge leaves the back
    # side's strip at h/(2 sin γ) + (h/2) cot γ
    k = J.n_crossbeams
    gamma = math.atan2(fr.FinRay().height, fr.FinRay().width)  # back side vs horizontal
    assert J.zones[(2 * (k + 1), 1)] == pytest.approx(z * (h / (2 * math.sin(gamma)) + h / (2 * math.tan(gamma))))
    # the back side at B1 (the rib at γ on its upper side, π − γ on its lower): the rib's footprint
    # on the back side's inner face, h/sin γ long, centred (h/2) cot γ above B1
    up, down = (k + 1) + 1, (k + 1) + 0  # back segments B1-B2 (starts at B1), B0-B1 (ends at B1)
    assert J.zones[(up, 0)] == pytest.approx(z * (h / (2 * math.sin(gamma)) + h / (2 * math.tan(gamma))))
    assert J.zones[(down, 1)] == pytest.approx(z * (h / (2 * math.sin(gamma)) - h / (2 * math.tan(gamma))))
    # no zone at the clamped base
    assert J.zones[(0, 0)] == 0.0


def test_rigid_zones_stiffen_and_plane_strain_stiffens_by_1_minus_nu2():
    i, F = 2, 0.2
    J0 = JointFinRay(rigid_zones=0.0, elems_per_segment=8)
    d0 = J0.solve(i, F)
    d1 = JointFinRay(rigid_zones=0.5, elems_per_segment=8).solve(i, F)
    node = J0.node(i)  # the same index in every JointFinRay of this geometry
    assert d1.displacement(node) < d0.displacement(node)
    # small load: nearly linear, so displacement scales with 1/E
    nu = 0.3
    dps = JointFinRay(modulus="plane_strain", nu=nu, timoshenko=False, elems_per_segment=8).solve(i, 0.002)
    dlin = JointFinRay(timoshenko=False, elems_per_segment=8).solve(i, 0.002)
    ratio = dps.displacement(node) / dlin.displacement(node)
    assert ratio == pytest.approx(1 - nu * nu, rel=1e-3)


@pytest.mark.parametrize(
    "kw",
    [{"rigid_zones": -0.1}, {"rigid_zones": math.nan}, {"modulus": "plane"}, {"nu": 0.5}, {"elems_per_segment": 0}],
)
def test_bad_joint_options_raise_model_error(kw):
    with pytest.raises(ModelError):
        JointFinRay(**kw)


def test_rigid_zones_too_long_for_a_segment_raise_model_error():
    with pytest.raises(ModelError, match="rigid zones"):
        JointFinRay(rigid_zones=20.0)


def test_timoshenko_makes_the_finger_more_compliant():
    J = JointFinRay(rigid_zones=0.0, timoshenko=False, elems_per_segment=8)
    node = J.node(2)
    eb = J.solve(2, 0.4)
    ti = JointFinRay(rigid_zones=0.0, timoshenko=True, elems_per_segment=8).solve(2, 0.4)
    assert ti.displacement(node) > eb.displacement(node)


def test_joint_model_defaults_meet_the_targets_on_every_stored_continuum_scene():
    # issue 7's targets: mean |error| <= 1 %, max <= 2 % against the continuum reference
    # (docs/validation.md, "report --joints --modulus auto"); 16 elements per segment
    from finray_rs.validation.report import beam_displacements, error_table, load_reference

    ref = load_reference()
    for name, sc in ref["scenes"].items():
        modulus = "plane_strain" if sc.get("plane") == "strain" else "plane_stress"
        beam = beam_displacements(
            sc["params"], sc["forces"], elems_per_segment=16, joints={"modulus": modulus, "nu": ref["nu"]}
        )
        e = np.abs(100 * error_table(sc, beam))
        assert e.mean() <= 1.0 and e.max() <= 2.0, (name, e.mean(), e.max())


def test_surface_load_is_the_centerline_load_plus_the_moment_of_its_arm():
    # load_at="surface": the force acts h/2 outside the centerline, on a rigid arm. A dead load's
    # equilibrium depends on the final state only, so the same state must balance the force at
    # the centerline plus the arm's moment r(θ) × F at that state (θ the junction's rotation),
    # solved as an ordinary dead load on the centerline model (another code path: no arm).
    h, F = 1e-3, 0.8
    surf = JointFinRay(elems_per_segment=8)
    cent = JointFinRay(load_at="centerline", elems_per_segment=8)
    k = surf.n_crossbeams
    assert len(surf.nodes) == len(cent.nodes) + k and len(surf.elements) == len(cent.elements) + k
    for i in (1, 4):
        c = surf.node(i)
        arm = surf.nodes[surf.load_nodes[i]] - surf.nodes[c]
        assert np.allclose(arm, [-h / 2, 0.0], atol=1e-15)  # the outer face x = -h/2
        a = surf.solve(i, F)
        th = a.displacements[c, 2]
        r = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]]) @ arm
        loads = cent.point_load(i, F)
        loads[c, 2] = r[0] * 0.0 - r[1] * F  # z of r × (F, 0)
        b = cent.model.solve(loads)
        n = len(cent.nodes)
        d = np.abs(a.displacements[:n, :2] - b.displacements[:, :2]).max()
        assert d <= 1e-5 * np.abs(b.displacements[:, :2]).max(), (i, d)
        # and the moment matters: the centerline load alone is off by more than 100x that
        e = np.abs(a.displacements[:n, :2] - cent.solve(i, F).displacements[:, :2]).max()
        assert e > 1e-3 * np.abs(b.displacements[:, :2]).max(), (i, e)


def test_bad_load_at_raises_model_error():
    with pytest.raises(ModelError, match="load_at"):
        JointFinRay(load_at="skin")
