"""Issue 14, items 18 and 21: the force estimator is honest about failure and poor fits, and
safe to share between threads.

* a failed fit's ConvergenceError holds the start state in ``.solution`` and says how far
  from converged it stopped (no "did not converge in 1 iterations (misfit 0.000e0)");
* zero observations are fitted by zero force in one iteration (the cold-start ridge does not
  eat the budget);
* the chi-square test with a known sigma: observations 1000x too large are a poor fit
  (PoorFitError, or PoorFitWarning with poor_fit="warn"), noisy data at the stated sigma
  are not; ``chi2_sf`` agrees with scipy;
* two threads sharing one estimator get the same answers as one thread, no "Already
  borrowed".
"""

from __future__ import annotations

import threading
import warnings

import numpy as np
import pytest

import finray_rs as fr
from finray_rs._stats import chi2_sf
from finray_rs.sensing import ForceEstimator, back_side_nodes

SIGMA = 1e-4  # m


@pytest.fixture(scope="module")
def finger():
    return fr.FinRay(elems_per_segment=2)


def markers(finger):
    b = back_side_nodes(finger)
    return b[np.linspace(1, len(b) - 1, 6).round().astype(int)]


def observed(finger, force, node=2):
    sol = finger.solve(node, force)
    return sol.displacements[markers(finger), :2]


def test_chi2_sf_matches_scipy():
    stats = pytest.importorskip("scipy.stats")
    for k in (1, 2, 3, 10, 57):
        for x in (0.0, 1e-3, 0.5, k - 0.5, k, k + 3.0, 5.0 * k, 200.0, 2000.0):
            ref = stats.chi2.sf(x, k)
            got = chi2_sf(x, k)
            assert got == pytest.approx(ref, rel=1e-10, abs=1e-300), (x, k)
    assert chi2_sf(1e12, 10) == 0.0 and chi2_sf(0.0, 3) == 1.0


def test_zero_observations_fit_zero_force_in_one_iteration(finger):
    est = ForceEstimator(finger, markers(finger), load_nodes=[finger.node(2)], max_iter=1)
    e = est.estimate(np.zeros((6, 2)))
    assert e.iterations == 1
    np.testing.assert_array_equal(e.params, 0.0)


def test_failed_fit_keeps_the_start_state_and_says_why(finger):
    y = observed(finger, 0.8)
    est = ForceEstimator(finger, markers(finger), load_nodes=[finger.node(2)], max_iter=1)
    with pytest.raises(fr.ConvergenceError) as ei:
        est.estimate(y)
    msg = str(ei.value)
    assert "max_iter = 1" in msg and "would still change the fitted displacements" in msg
    assert "misfit 0.000e0" not in msg
    sol = ei.value.solution
    assert isinstance(sol, fr.Solution) and sol.states.shape == (1, finger.model.n_nodes, 3)
    np.testing.assert_array_equal(sol.states[0], 0.0)  # a cold start: the undeformed state


def test_failed_fit_after_a_good_one_starts_from_its_equilibrium(finger):
    est = ForceEstimator(finger, markers(finger), load_nodes=[finger.node(2)])
    first = est.estimate(observed(finger, 0.05))
    far = observed(finger, 0.4) * 100.0  # no fit converges to this
    with pytest.raises(fr.ConvergenceError) as ei:
        est.estimate(far)
    np.testing.assert_array_equal(ei.value.solution.states[0], first.state)
    assert not ei.value.solution.converged


def test_observations_1000x_too_large_are_a_poor_fit(finger):
    y = observed(finger, 0.001)  # 1000x: displacements of ~1 N where a 1 mN push was seen
    est = ForceEstimator(finger, markers(finger), load_nodes=[finger.node(2)], sigma=SIGMA)
    good = est.estimate(y + np.random.default_rng(1).normal(0.0, SIGMA, y.shape))
    assert good.p_value > 1e-3 and good.dof == 12 - 2
    assert good.chi2 == pytest.approx(np.sum(good.residuals**2) / SIGMA**2)
    est.reset()
    with pytest.raises(fr.PoorFitError, match=r"poor fit .* chi2 = .* min_p_value") as ei:
        est.estimate(y * 1000.0)
    e = ei.value.estimate
    assert e.p_value < 1e-6 and e.rms > 10 * SIGMA
    warn = ForceEstimator(finger, markers(finger), load_nodes=[finger.node(2)], sigma=SIGMA, poor_fit="warn")
    with pytest.warns(fr.PoorFitWarning):
        w = warn.estimate(y * 1000.0)
    assert w.p_value < 1e-6
    # without a known sigma there is no test (sigma is estimated from the same residuals)
    free = ForceEstimator(finger, markers(finger), load_nodes=[finger.node(2)])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        f = free.estimate(y * 1000.0)
    assert f.chi2 is None and f.p_value is None


def test_sequence_reports_chi2_per_frame_and_names_the_poor_frame(finger):
    y = observed(finger, 0.001)
    rng = np.random.default_rng(2)
    frames = np.stack([y + rng.normal(0.0, SIGMA, y.shape) for _ in range(3)])
    est = ForceEstimator(finger, markers(finger), load_nodes=[finger.node(2)], sigma=SIGMA)
    seq = est.estimate_sequence(frames)
    assert seq.chi2.shape == (3,) and np.all(seq.p_values > 1e-6)
    frames[0] *= 1000.0
    est.reset()
    with pytest.raises(fr.PoorFitError, match="frame 0"):
        est.estimate_sequence(frames)


def test_one_estimator_shared_by_two_threads(finger):
    ys = [observed(finger, f) for f in (0.1, 0.2, 0.3, 0.4)]
    ref = [ForceEstimator(finger, markers(finger), load_nodes=[finger.node(2)]).estimate(y).force for y in ys]
    est = ForceEstimator(finger, markers(finger), load_nodes=[finger.node(2)])
    errors, results = [], {}

    def work(t):
        try:
            for r in range(3):
                for k, y in enumerate(ys):
                    results[(t, r, k)] = est.estimate(y).force
                    if k == 1:
                        est.reset()
        except Exception as exc:  # noqa: BLE001 - recorded and asserted below
            errors.append(exc)

    threads = [threading.Thread(target=work, args=(t,)) for t in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors
    assert len(results) == 2 * 3 * 4
    for (t, r, k), f in results.items():
        np.testing.assert_allclose(f, ref[k], rtol=1e-6, atol=1e-9)
    # the Rust object itself is shareable too (frozen pyclass with a mutex inside)
    core = est._core
    out = []
    th = [threading.Thread(target=lambda: out.append(core.estimate(ys[0]))) for _ in range(2)]
    for t in th:
        t.start()
    for t in th:
        t.join()
    assert len(out) == 2
