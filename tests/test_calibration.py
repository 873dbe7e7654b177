"""Calibration of moduli from push tests (finray_rs.calibration).

The frames are synthesized by the forward contact solve of a finger with known ("true")
moduli; the calibration, an inverse problem solved by Levenberg–Marquardt from another start,
must recover them: exactly without noise, and within its stated intervals with noise. The
observability test rests on a fact of the model, not of the code: under a prescribed travel
a finger of one material deforms the same for every E (all forces scale with E).
"""

import numpy as np
import pytest

import finray_rs as fr
from finray_rs.calibration import Frame, PushTest, calibrate, simulate
from finray_rs.contact import Circle
from finray_rs.errors import ModelError, ObservabilityError, PoorFitError
from finray_rs.sensing import back_side_nodes

MESH = {"elems_per_segment": 4}
TRAVELS = [0.004, 0.008, 0.012]
GROUPS = ["E_contact", "E_back", "E_ribs"]


@pytest.fixture(scope="module")
def test_rig():
    markers = back_side_nodes(fr.FinRay(**MESH))[::3]  # 7 back-side nodes, base to tip
    return PushTest(Circle(0.010, x=-0.0105, y=0.0288, motion=(1.0, 0.0)), marker_nodes=markers,
                    sigma_force=2e-3, sigma_marker=1e-4)


@pytest.fixture(scope="module")
def group_frames(test_rig):
    truth = {"contact": 2.4e7, "back": 1.8e7, "ribs": 2.2e7}
    return truth, simulate(fr.FinRay(E=truth, **MESH), test_rig, TRAVELS)


def test_noise_free_frames_give_back_the_moduli_of_each_member_group(test_rig, group_frames):
    truth, frames = group_frames
    fit = calibrate(frames, test_rig, GROUPS, guess=dict.fromkeys(GROUPS, 2e7), finger=MESH)
    for g in GROUPS:
        assert fit.values[g] == pytest.approx(truth[g[2:]], rel=1e-6)
        lo, hi = fit.intervals[g]
        assert lo < fit.values[g] < hi
    assert fit.chi2 < 1e-10 and fit.dof == 3 * (1 + 2 * len(test_rig.marker_nodes)) - 3


def test_noisy_frames_put_the_truth_inside_the_stated_intervals(test_rig):
    # one modulus, six noise draws: the normalized errors z = (log E − log E_true) / σ_log must
    # look standard normal: mean z² within the 99.9 % range of χ²₆ / 6 (0.064 .. 3.7)
    frames = simulate(fr.FinRay(E=2.5e7, **MESH), test_rig, TRAVELS)
    rng = np.random.default_rng(1)
    z = []
    for _ in range(6):
        noisy = [Frame(f.travel, f.force + rng.normal(0, test_rig.sigma_force),
                       f.markers + rng.normal(0, test_rig.sigma_marker, f.markers.shape)) for f in frames]
        fit = calibrate(noisy, test_rig, ["E"], guess={"E": 2e7}, finger=MESH)
        z.append((np.log(fit.values["E"]) - np.log(2.5e7)) / fit.std_log["E"])
        assert fit.p_value > 1e-4
    assert 0.064 < np.mean(np.square(z)) < 3.7


def test_markers_alone_cannot_tell_the_modulus_of_one_material(test_rig):
    frames = simulate(fr.FinRay(E=2.5e7, **MESH), test_rig, TRAVELS)
    # the same displacements for another E: the model's own scaling, checked first
    other = simulate(fr.FinRay(E=5e7, **MESH), test_rig, TRAVELS)
    assert np.allclose(frames[-1].markers, other[-1].markers, atol=1e-10)
    assert other[-1].force == pytest.approx(2 * frames[-1].force, rel=1e-8)
    blind = [Frame(f.travel, None, f.markers) for f in frames]
    with pytest.raises(ObservabilityError, match="log E"):
        calibrate(blind, test_rig, ["E"], guess={"E": 2e7}, finger=MESH)


def test_frames_the_model_cannot_explain_are_a_poor_fit(test_rig):
    frames = simulate(fr.FinRay(E=2.5e7, **MESH), test_rig, TRAVELS)
    wrong = [Frame(f.travel, f.force, 1.5 * f.markers) for f in frames]  # markers off by 50 %
    with pytest.raises(PoorFitError, match="poor fit") as e:
        calibrate(wrong, test_rig, ["E"], guess={"E": 2e7}, finger=MESH)
    assert e.value.estimate.rms_marker > 1e-3


@pytest.mark.parametrize("kwargs, message", [
    ({"unknowns": ["G"]}, "unknowns must be"),
    ({"unknowns": ["E", "E_back"]}, "not both"),
    ({"unknowns": ["rigid_zones"], "guess": {"rigid_zones": 0.4}}, "joint model"),
    ({"guess": {}}, "no value for 'E'"),
    ({"guess": {"E": -1.0}}, "finite and > 0"),
    ({"level": 1.5}, "level"),
])
def test_bad_calibration_input_is_named(test_rig, kwargs, message):
    frames = [Frame(0.004, 0.3, None)]
    args = {"unknowns": ["E"], "guess": {"E": 2e7}} | kwargs
    with pytest.raises(ModelError, match=message):
        calibrate(frames, test_rig, args.pop("unknowns"), finger=MESH, **args)
    with pytest.raises(ModelError, match="prescribed motion"):
        PushTest(Circle(0.01, x=-0.0105, y=0.0288, free=True))


def test_the_joint_models_rigid_zones_are_calibrated_with_the_modulus(test_rig):
    # the joint model's contact converges: frames of a JointFinRay with zeta = 0.5 and
    # E = 22 MPa give both back from another start (zeta enters the stiffness in another way
    # than E: the markers see where the finger bends)
    frames = simulate(fr.JointFinRay(rigid_zones=0.5, E=2.2e7, **MESH), test_rig, TRAVELS)
    fit = calibrate(frames, test_rig, ["E", "rigid_zones"], guess={"E": 2e7, "rigid_zones": 0.3}, model="joint",
                    finger=MESH)
    assert fit.values["E"] == pytest.approx(2.2e7, rel=1e-6)
    assert fit.values["rigid_zones"] == pytest.approx(0.5, rel=1e-6)
    for name, truth in (("E", 2.2e7), ("rigid_zones", 0.5)):
        lo, hi = fit.intervals[name]
        assert lo < truth < hi
    assert fit.chi2 < 1e-10
