"""Adaptive per-segment meshes (finray_rs.adaptive) meet their target against exact answers."""

import numpy as np
import pytest

import finray_rs as fr
import reference
from finray_rs.adaptive import adapt_finray, adapt_segments, output_error


def segmented_cantilever_tip(counts, P):
    """Cantilever L = 1, EI = 1, EA = 1e9, split into len(counts) equal segments meshed with
    counts[s] elements each; tip force P downward. Returns the tip (u, w) as a (1, 2) array."""
    xs = [0.0]
    for s, c in enumerate(counts):
        a, b = s / len(counts), (s + 1) / len(counts)
        xs.extend(np.linspace(a, b, c + 1)[1:])
    n = len(xs)
    nodes = np.column_stack([xs, np.zeros(n)])
    el = np.column_stack([np.arange(n - 1), np.arange(1, n)])
    m = fr.Model(nodes, el, E=1.0, A=1e9, I=1.0, supports={0: "clamped"})
    loads = np.zeros((n, 3))
    loads[-1, 1] = -P
    sol = m.solve(loads, increments=10)
    return sol.displacements[-1:, :2].copy()


@pytest.mark.parametrize("target", [1e-3, 1e-4])
def test_adaptive_cantilever_meets_its_target_against_the_elastica(target):
    P = 5.0  # PL²/EI = 5: the root quarter bends hardest
    res = adapt_segments(lambda c: [segmented_cantilever_tip(c, P)], 4, target)
    u, w, _ = reference.elastica_cantilever_tip(P)
    exact = np.array([[u, w]])
    err = output_error(res.outputs, [exact])
    assert err < target, (err, res.counts)
    # The estimate is close to the true error (h² regime), not just below the target.
    assert 0.3 < res.estimated_error / err < 3.0, (res.estimated_error, err)
    # Bending is strongest at the root: the root segment is never coarser than the tip one.
    assert res.counts[0] >= res.counts[-1]


def test_adaptive_finger_meets_its_target_with_fewer_elements_than_uniform():
    target = 1e-3
    res = adapt_finray({}, [(2, 0.8)], target)
    ref_f = fr.FinRay(elems_per_segment=128)  # converged: change per doubling ~1e-5 relative
    s = ref_f.solve(2, 0.8)
    ref = [np.array([s.displacements[ref_f.node(j), :2] for j in range(1, 5)])]
    err = output_error(res.outputs, ref)
    assert err < target
    # The uniform mesh of the same error needs more elements: find the coarsest uniform mesh at
    # least as accurate and compare element counts.
    for n in (4, 8, 16, 32, 64):
        f = fr.FinRay(elems_per_segment=n)
        sol = f.solve(2, 0.8)
        got = [np.array([sol.displacements[f.node(j), :2] for j in range(1, 5)])]
        if output_error(got, ref) <= err:
            break
    assert sum(res.counts) < len(f.elements), (res.counts, n)


def test_bad_targets_are_option_errors():
    with pytest.raises(fr.OptionsError):
        adapt_segments(lambda c: [np.zeros((1, 2))], 2, 0.0)
    with pytest.raises(fr.ModelError):
        fr.FinRay(segment_elems=[1, 2])  # needs 3k + 2 = 14 entries
    with pytest.raises(fr.ModelError):
        fr.FinRay(segment_elems=[0] * 14)


def test_adaptive_critical_load_meets_its_target_with_fewer_elements_than_uniform():
    """The maximum allowable force at C4 (a limit point) chosen per segment for 0.5 %, against
    a uniform mesh of 128 elements per segment (error there ~1e-5 relative)."""
    res = adapt_finray({}, [], 1e-3, allowable=[4], force_target=5e-3, outputs=[4])
    F = res.outputs[-1][0, 0]
    F_ref = fr.FinRay(elems_per_segment=128).max_allowable_force(4).force
    err = abs(F - F_ref) / F_ref
    assert err < 5e-3
    # estimated_error is on the scale of ``target`` (1e-3): the force's own estimate is 5x it
    est_F = res.estimated_error * 5e-3 / 1e-3
    assert 0.5 * err <= est_F <= 5e-3 / 2, (err, est_F)  # honest, and below target / safety
    # the coarsest uniform mesh as accurate (16: 0.6 % off, 32: 0.15 %) has far more elements
    for n in (4, 8, 16, 32, 64):
        if abs(fr.FinRay(elems_per_segment=n).max_allowable_force(4).force - F_ref) <= err * F_ref:
            break
    assert sum(res.counts) < 14 * n, (res.counts, n)
    # the refined segments are those the buckling mode bends, not the loaded contact side
    assert max(res.counts[:5]) < max(res.counts[5:])


def test_per_case_targets_are_checked():
    with pytest.raises(fr.OptionsError, match="targets"):
        adapt_segments(lambda c: [np.ones((1, 2)) * (1 + 1 / c[0] ** 2)], 1, 1e-3, targets=[1e-3, 1e-3])
    with pytest.raises(fr.OptionsError):
        adapt_segments(lambda c: [np.zeros((1, 2))], 1, 1e-3, targets=[0.7])
