"""Model construction: properties, support specifications, releases (README.md, Model)."""

from __future__ import annotations

import numpy as np
import pytest

import reference

fr = pytest.importorskip("finray_rs")


def frame_data():
    #   2 ---- 3
    #   |      |
    #   0      1     (portal frame, 3 elements)
    nodes = np.array([[0.0, 0.0], [2.0, 0.0], [0.0, 1.5], [2.0, 1.5]])
    elems = np.array([[0, 2], [2, 3], [3, 1]])
    return nodes, elems


def test_properties_report_sizes_and_copies():
    nodes, elems = frame_data()
    m = fr.Model(nodes, elems, E=1.0, A=1.0, I=1.0, supports={0: "clamped", 1: "pinned"})
    assert (m.n_nodes, m.n_elements, m.n_dofs) == (4, 3, 12)
    assert m.n_free_dofs == 12 - 3 - 2
    assert np.array_equal(m.nodes, nodes) and m.nodes.dtype == np.float64
    assert np.array_equal(m.elements, elems)
    # the returned arrays are copies: changing them must not change the model
    a = m.nodes
    a[:] = 99.0
    e = m.elements
    e[:] = 0
    f = m.fixed
    f[:] = True
    assert np.array_equal(m.nodes, nodes)
    assert np.array_equal(m.elements, elems)
    assert m.fixed.sum() == 5


def test_model_does_not_alias_the_input_arrays():
    nodes, elems = frame_data()
    m = fr.Model(nodes, elems, E=1.0, A=1.0, I=1.0, supports={0: "clamped", 1: "clamped"})
    K_before = m.tangent_dense(np.zeros((4, 3)))
    nodes[3] = [5.0, 5.0]
    elems[0] = [0, 3]
    assert np.array_equal(m.tangent_dense(np.zeros((4, 3))), K_before)


@pytest.mark.parametrize(
    "spec, mask",
    [
        ("clamped", (True, True, True)),
        ("pinned", (True, True, False)),
        ("roller_x", (False, True, False)),
        ("roller_y", (True, False, False)),
        ((False, True, True), (False, True, True)),
        ((True, False, True), (True, False, True)),
    ],
    ids=repr,
)
def test_support_specs_fix_the_documented_dofs(spec, mask):
    nodes, elems = frame_data()
    m = fr.Model(nodes, elems, E=1.0, A=1.0, I=1.0, supports={0: "clamped", 1: spec})
    expected = np.zeros((4, 3), dtype=bool)
    expected[0] = True
    expected[1] = mask
    assert m.fixed.dtype == bool
    assert np.array_equal(m.fixed, expected)


def test_support_array_is_equivalent_to_dict():
    nodes, elems = frame_data()
    mask = np.zeros((4, 3), dtype=bool)
    mask[0] = True
    mask[1, :2] = True
    a = fr.Model(nodes, elems, E=1.0, A=1.0, I=1.0, supports=mask)
    b = fr.Model(nodes, elems, E=1.0, A=1.0, I=1.0, supports={0: "clamped", 1: "pinned"})
    assert np.array_equal(a.fixed, b.fixed)
    F = np.zeros((4, 3))
    F[2, 0] = 1e-3
    assert np.allclose(a.solve(F).displacements, b.solve(F).displacements, rtol=0, atol=1e-15)


def test_lists_are_accepted_as_well_as_arrays():
    m = fr.Model([[0, 0], [1, 0]], [[0, 1]], E=1.0, A=1.0, I=1.0, supports={0: "clamped"})
    assert m.n_nodes == 2 and m.n_free_dofs == 3


def test_per_element_sections_match_the_reference_stiffness():
    nodes, elems = frame_data()
    E = np.array([1.0, 2.0, 3.0])
    A = np.array([10.0, 20.0, 5.0])
    I = np.array([0.5, 0.1, 2.0])
    m = fr.Model(nodes, elems, E=E, A=A, I=I, supports={0: "clamped", 1: "pinned"})
    K = m.tangent_dense(np.zeros((4, 3)))
    K0 = reference.linear_frame_stiffness(nodes, elems, E, A, I)
    # per-element E, A, I go to the right element (a permutation would show)
    assert np.linalg.norm(K - K0) <= 1e-12 * np.linalg.norm(K0)


def test_hinge_node_rotation_is_dropped_from_the_free_dofs():
    nodes, elems = frame_data()
    rel = np.array([[False, True], [True, False], [False, False]])  # hinge at node 2
    m = fr.Model(nodes, elems, E=1.0, A=1.0, I=1.0, supports={0: "clamped", 1: "pinned"}, releases=rel)
    assert m.n_free_dofs == 12 - 5 - 1
    # one released end only: node 2 keeps its rotation (the other end is rigid)
    rel1 = np.array([[False, True], [False, False], [False, False]])
    m1 = fr.Model(nodes, elems, E=1.0, A=1.0, I=1.0, supports={0: "clamped", 1: "pinned"}, releases=rel1)
    assert m1.n_free_dofs == 12 - 5


def test_hinge_node_reports_the_rotation_of_its_first_element_end():
    # portal frame with a hinge at node 2 loaded sideways: linear limit compared
    # with the condensed end rotation of element 0 (the first incident element)
    nodes, elems = frame_data()
    rel = np.array([[False, True], [True, False], [False, False]])
    sup = {0: "clamped", 1: "pinned"}
    m = fr.Model(nodes, elems, E=1.0, A=100.0, I=1.0, supports=sup, releases=rel)
    F = np.zeros((4, 3))
    F[2, 0] = 1.0
    F[3, 1] = -0.5
    u_lin = reference.linear_solution(nodes, elems, 1.0, 100.0, 1.0, m.fixed, F, rel)
    s = 1e-6
    u = m.solve(s * F, increments=1, tol=1e-6, tol_disp=1e-14).displacements / s
    # nonlinear terms ~1e-6 relative at s = 1e-6; 1e-4 leaves margin. A different
    # choice of the reported rotation (element 1's end, or 0) differs at O(1).
    assert u[2, 2] == pytest.approx(u_lin[2, 2], rel=1e-4)
    assert np.abs(u - u_lin).max() <= 1e-4 * np.abs(u_lin).max()


def test_internal_force_vanishes_in_the_undeformed_state():
    nodes, elems = frame_data()
    m = fr.Model(nodes, elems, E=7.0, A=3.0, I=0.2, supports={})
    F = m.internal_force(np.zeros((4, 3)))
    assert F.shape == (4, 3)
    assert np.all(F == 0.0)


def test_internal_force_of_a_stretched_bar_is_EA_strain():
    m = fr.Model([[0, 0], [2, 0]], [[0, 1]], E=5.0, A=3.0, I=1.0, supports={})
    state = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0]])
    F = m.internal_force(state)
    N = 5.0 * 3.0 * 0.1 / 2.0   # eq. 5: EA (L - L0) / L0
    assert np.allclose(F, [[-N, 0, 0], [N, 0, 0]], rtol=1e-13, atol=1e-15)
