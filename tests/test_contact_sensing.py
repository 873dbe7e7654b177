"""Force sensing through contact (issue 12, item 5): a cylinder of known shape pushes the
finger by an unknown travel; back-side markers are observed.

* round trip (hypothesis over designs, travels and radii): markers from the forward contact
  solve -> estimate -> the same travel and total force to 1e-6 without noise;
* the exact sensitivities of the markers and of the force (as seen from Python) against
  central differences of independent forward solves from travel 0;
* the forward model against the plain contact solve (finray_rs.contact.solve_contact);
* noisy markers: the estimates' z-scores (travel and force) have unit spread and the 95 %
  intervals cover the truth at their rate (binomial bounds);
* a stream equals frame-by-frame estimates; warm frames start from the previous one;
* ObservabilityError (a marker that never moves; an object that never touches; travel and
  radius alike to one marker), ConvergenceError with ``.solution``, PoorFitError, and named
  errors for bad input.
"""

from __future__ import annotations

from statistics import NormalDist

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import finray_rs as fr
from finray_rs.contact import Box, Circle, solve_contact
from finray_rs.contact_sensing import ContactForceEstimator
from finray_rs.sensing import back_side_nodes

SIGMA = 1e-4  # m


def markers(finger, count=6):
    b = back_side_nodes(finger)
    return b[np.linspace(1, len(b) - 1, count).round().astype(int)]


def cylinder(finger, radius=0.010, k=2, **kw):
    y = finger.nodes[finger.node(k), 1]
    return Circle(radius, x=-0.0005 - radius, y=y, motion=(1.0, 0.0), **kw)


_ESTIMATORS: dict = {}


def estimator(design: str, radius_unknown: bool = False) -> ContactForceEstimator:
    """One estimator per (design, unknowns), kept for the module: its cold path is solved once."""
    key = (design, radius_unknown)
    if key not in _ESTIMATORS:
        finger = fr.FinRay() if design == "default" else fr.FinRay(n_crossbeams=3, top_angle_deg=25.0)
        _ESTIMATORS[key] = ContactForceEstimator(
            finger, cylinder(finger), markers(finger), max_travel=0.014, cold_steps=14,
            estimate_radius=radius_unknown,
        )
    return _ESTIMATORS[key]


@settings(max_examples=8, deadline=None)
@given(
    design=st.sampled_from(["default", "k3"]),
    travel=st.floats(0.002, 0.0135),
    radius_unknown=st.booleans(),
    radius=st.floats(0.008, 0.012),
)
def test_round_trip_recovers_travel_and_force(design, travel, radius_unknown, radius):
    if radius_unknown:
        # at small travel a single contact point cannot tell more travel from a larger radius
        # (both move the contact normal alike): the radius is observable once the skin wraps
        travel = 0.008 + (travel - 0.002) * (0.0135 - 0.008) / (0.0135 - 0.002)
    est = estimator(design, radius_unknown)
    truth = est.forward(travel, radius if radius_unknown else None)
    assert truth.n_contacts >= 1 and truth.polished
    est.reset()
    e = est.estimate(truth.markers)
    assert e.cold_start and e.polished
    np.testing.assert_allclose(e.params, truth.params, rtol=1e-6)
    F = np.linalg.norm(truth.force)
    assert np.linalg.norm(e.force - truth.force) <= 1e-6 * F, (e.force, truth.force)
    assert e.negative_eigenvalues == 0 and e.rms < 1e-9
    # the same frame again: warm (from the last estimate), and the same answer
    e2 = est.estimate(truth.markers)
    assert not e2.cold_start and e2.forward_solves <= e2.iterations
    np.testing.assert_allclose(e2.params, e.params, rtol=1e-12)


def test_sensitivities_match_central_differences_of_independent_forward_solves():
    finger = fr.FinRay()
    est = ContactForceEstimator(finger, cylinder(finger), markers(finger), max_travel=0.014,
                                estimate_radius=True, newton_tol=1e-12)
    p0 = np.array([0.0093, 0.0105])
    base = est.forward(*p0)
    h = 1e-6
    for j in range(2):
        dp = np.zeros(2)
        dp[j] = h
        plus, minus = est.forward(*(p0 + dp)), est.forward(*(p0 - dp))
        fd = (plus.markers - minus.markers) / (2 * h)
        scale = np.abs(base.dmarkers[j]).max()
        assert scale > 0.05
        np.testing.assert_allclose(base.dmarkers[j], fd, rtol=0, atol=1e-6 * scale)
        fdf = (plus.force - minus.force) / (2 * h)
        np.testing.assert_allclose(base.dforce[j], fdf, rtol=0, atol=1e-6 * np.linalg.norm(base.dforce[j]))


def test_forward_model_is_the_contact_solve():
    """The estimator's forward model is the contact solve with its skin points at the minima
    of their gaps. solve_contact places a frictionless body's points at the closest points of
    the skin as well (docs/contact.md), so the two agree whatever skin_tol (before that, it
    left a point where the overlap beside it stayed below skin_tol: 5.5e-6 m / 0.3 % apart at
    the default)."""
    finger = fr.FinRay()
    est = estimator("default")
    fw = est.forward(0.012)
    for skin_tol in (None, 1e-9):
        sol = solve_contact(finger, [cylinder(finger)], travel=0.012, steps=12, skin_tol=skin_tol,
                            tol=1e-10, tol_disp=1e-10)
        ref = sol.displacements[-1][est.markers, :2]
        assert np.abs(fw.markers - ref).max() < 1e-10
        assert np.linalg.norm(fw.force - sol.force()[-1]) < 1e-8 * np.linalg.norm(fw.force)


def test_noisy_markers_are_covered_by_the_reported_covariance():
    finger = fr.FinRay()
    truth_t = 0.011
    est = ContactForceEstimator(finger, cylinder(finger), markers(finger), max_travel=0.014,
                                cold_steps=14, sigma=SIGMA)
    truth = est.forward(truth_t)
    rng = np.random.default_rng(12)
    n = 120
    frames = truth.markers + SIGMA * rng.standard_normal((n, *truth.markers.shape))
    seq = est.stream(frames)
    assert seq.cold_start[0] and not seq.cold_start[1:].any()
    z_t = (seq.travel - truth_t) / seq.std_errors[:, 0]
    F = np.linalg.norm(truth.force)
    z_f = (seq.force_magnitude - F) / seq.force_std
    for z in (z_t, z_f):
        assert abs(z.mean()) < 4.0 / np.sqrt(n)
        assert 0.78 < z.std() < 1.22, z.std()
    zc = NormalDist().inv_cdf(0.975)
    covered = np.mean(np.abs(z_t) <= zc)
    # 95 % intervals over 120 frames: below 0.89 has probability about 2e-3
    assert 0.89 <= covered <= 1.0, covered
    # the chi-square test does not flag honest noise
    assert seq.p_values.min() > 1e-6
    # frame by frame gives the same estimates as the stream
    est.reset()
    one = [est.estimate(f) for f in frames[:5]]
    np.testing.assert_allclose([e.travel for e in one], seq.travel[:5], rtol=0, atol=1e-12)


def test_unobservable_cases_raise_observability_error():
    finger = fr.FinRay()
    base = [int(i) for i in np.flatnonzero(np.all(finger.model.fixed[:, :2], axis=1))][:1]
    est = ContactForceEstimator(finger, cylinder(finger), base, max_travel=0.01, cold_steps=5)
    with pytest.raises(fr.ObservabilityError, match="do not depend on the travel"):
        est.estimate(np.zeros((1, 2)))
    # an object that never reaches the finger within max_travel
    far = Circle(0.01, x=-0.05, y=finger.nodes[finger.node(2), 1], motion=(1.0, 0.0))
    est = ContactForceEstimator(finger, far, markers(finger), max_travel=0.01, cold_steps=5)
    with pytest.raises(fr.ObservabilityError, match="never touches"):
        est.estimate(np.zeros((6, 2)))


def test_failures_are_named_and_keep_the_start():
    finger = fr.FinRay()
    est = ContactForceEstimator(finger, cylinder(finger), markers(finger), max_travel=0.014,
                                cold_steps=14, max_iter=1, sigma=SIGMA)
    obs = est.forward(0.0103).markers
    with pytest.raises(fr.ConvergenceError) as info:
        est.estimate(obs)
    assert info.value.solution is not None
    assert info.value.solution.displacements.shape == (finger.model.n_nodes, 3)
    # markers 30 % larger than any travel makes them (wrong units or a wrong object): a poor
    # fit, raised with the estimate, or warned
    est = ContactForceEstimator(finger, cylinder(finger), markers(finger), max_travel=0.014,
                                cold_steps=14, sigma=SIGMA)
    with pytest.raises(fr.PoorFitError) as info:
        est.estimate(1.3 * obs)
    assert info.value.estimate.p_value < 1e-6
    est.poor_fit = "warn"
    with pytest.warns(fr.PoorFitWarning):
        est.estimate(1.3 * obs)


def test_bad_input_raises_named_errors():
    finger = fr.FinRay()
    m = markers(finger)
    cyl = cylinder(finger)
    ok = dict(max_travel=0.01, cold_steps=5)
    with pytest.raises(fr.ModelError):
        ContactForceEstimator(finger, cyl, [10**6], **ok)
    with pytest.raises(fr.ModelError):
        ContactForceEstimator(finger, cyl, [int(m[0]), int(m[0])], **ok)
    with pytest.raises(fr.ModelError, match="frictionless"):
        ContactForceEstimator(finger, cylinder(finger, friction=0.5), m, **ok)
    with pytest.raises(fr.ModelError, match="free"):
        ContactForceEstimator(finger, cyl.moved(free=True, motion=(0, 0, 0)), m, **ok)
    with pytest.raises(fr.ModelError, match="Circle"):
        ContactForceEstimator(finger, Box(0.01, 0.01, x=-0.01, y=0.05, motion=(1, 0)), m,
                              estimate_radius=True, **ok)
    with pytest.raises(fr.ModelError, match="no motion"):
        ContactForceEstimator(finger, cyl.moved(motion=(0, 0, 0)), m, **ok)
    with pytest.raises(fr.OptionsError):
        ContactForceEstimator(finger, cyl, m, max_travel=-1.0)
    with pytest.raises(fr.OptionsError):
        ContactForceEstimator(finger, cyl, m, poor_fit="maybe", **ok)
    with pytest.raises(fr.ModelError):
        ContactForceEstimator(finger, "cylinder", m, **ok)
    est = ContactForceEstimator(finger, cyl, m, **ok)
    with pytest.raises(fr.ModelError):
        est.estimate(np.zeros((5, 2)))
    bad = np.zeros((6, 2))
    bad[2, 1] = np.nan
    with pytest.raises(fr.ModelError):
        est.estimate(bad)
    with pytest.raises(fr.ModelError):
        est.stream(np.zeros((3, 6, 3)))
    # an object overlapping the finger at travel 0
    inside = Circle(0.01, x=-0.005, y=finger.nodes[finger.node(2), 1], motion=(1.0, 0.0))
    with pytest.raises(fr.ContactError, match="travel 0"):
        ContactForceEstimator(finger, inside, m, **ok).estimate(np.zeros((6, 2)))
