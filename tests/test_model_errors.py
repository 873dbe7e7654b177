"""Validation, singular structures and solver failures (README.md, "Errors").

Every invalid input must raise the named exception, and its message must name the
offending item (its index, or the parameter), so that a user can find it.
The offending items sit at distinctive indices (node 5, element 5, ...) in an
8-node chain so that "names the item" can be checked by the number.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

import reference

fr = pytest.importorskip("finray_rs")

N_NODES = 8


def chain_data():
    n = N_NODES
    nodes = np.column_stack([np.arange(n, dtype=float), np.zeros(n)])
    elems = np.column_stack([np.arange(n - 1), np.arange(1, n)])
    return nodes, elems


def build(nodes=None, elems=None, E=1.0, A=1.0, I=1.0, supports=None, releases=None):
    n0, e0 = chain_data()
    nodes = n0 if nodes is None else nodes
    elems = e0 if elems is None else elems
    supports = {0: "clamped"} if supports is None else supports
    return fr.Model(nodes, elems, E=E, A=A, I=I, supports=supports, releases=releases)


def assert_names(excinfo, pattern):
    msg = str(excinfo.value)
    assert re.search(pattern, msg), f"message {msg!r} does not name the item ({pattern})"


# ---------------------------------------------------------------------------
# exception classes
# ---------------------------------------------------------------------------

def test_exception_hierarchy_is_as_specified():
    assert issubclass(fr.FinrayError, Exception)
    assert issubclass(fr.ModelError, fr.FinrayError) and issubclass(fr.ModelError, ValueError)
    assert issubclass(fr.GeometryError, fr.ModelError)
    assert issubclass(fr.OptionsError, fr.FinrayError) and issubclass(fr.OptionsError, ValueError)
    assert issubclass(fr.MechanismError, fr.FinrayError)
    assert issubclass(fr.ConvergenceError, fr.FinrayError)
    assert not issubclass(fr.MechanismError, ValueError)
    assert not issubclass(fr.ConvergenceError, ValueError)


def test_valid_chain_builds():
    # the base data of every case below is valid: each failure is due to the one change
    m = build()
    assert m.n_nodes == N_NODES and m.n_elements == N_NODES - 1


# ---------------------------------------------------------------------------
# ModelError: nodes
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("col", [0, 1])
def test_non_finite_node_coordinate_is_rejected_naming_the_node(bad, col):
    nodes, elems = chain_data()
    nodes[5, col] = bad
    with pytest.raises(fr.ModelError) as ei:
        build(nodes=nodes)
    assert_names(ei, r"\b5\b")
    assert_names(ei, r"(?i)node")


def test_zero_length_element_is_rejected_naming_the_element():
    nodes, elems = chain_data()
    nodes[6] = nodes[5]          # element 5 = (5, 6) has zero length
    with pytest.raises(fr.ModelError) as ei:
        build(nodes=nodes, elems=elems)
    assert_names(ei, r"\b5\b")
    assert_names(ei, r"(?i)element")


def test_element_joining_a_node_to_itself_is_rejected():
    nodes, elems = chain_data()
    elems = np.vstack([elems, [[4, 4]]])
    with pytest.raises(fr.ModelError) as ei:
        build(elems=elems)
    assert_names(ei, r"\b7\b|\b4\b")


# ---------------------------------------------------------------------------
# ModelError: sections
# ---------------------------------------------------------------------------

SECTION_PATTERNS = {"E": r"\bE\b|(?i:young|modulus)", "A": r"\bA\b|(?i:area)", "I": r"\bI\b|(?i:inertia)"}


@pytest.mark.parametrize("name", ["E", "A", "I"])
@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf])
def test_non_positive_or_non_finite_scalar_section_is_rejected(name, bad):
    kw = {name: bad}
    with pytest.raises(fr.ModelError) as ei:
        build(**kw)
    assert_names(ei, SECTION_PATTERNS[name])


@pytest.mark.parametrize("name", ["E", "A", "I"])
@pytest.mark.parametrize("bad", [0.0, -2.0, math.nan])
def test_bad_entry_of_per_element_section_is_rejected_naming_the_element(name, bad):
    v = np.ones(N_NODES - 1)
    v[5] = bad
    with pytest.raises(fr.ModelError) as ei:
        build(**{name: v})
    assert_names(ei, SECTION_PATTERNS[name])
    assert_names(ei, r"\b5\b")


@pytest.mark.parametrize("name", ["E", "A", "I"])
def test_per_element_section_of_wrong_length_is_rejected(name):
    with pytest.raises(fr.ModelError) as ei:
        build(**{name: np.ones(N_NODES)})
    assert_names(ei, SECTION_PATTERNS[name])


# ---------------------------------------------------------------------------
# ModelError: connectivity
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("bad", [N_NODES, 99, -1, -9])
def test_node_index_out_of_range_is_rejected(bad):
    nodes, elems = chain_data()
    elems = elems.copy()
    elems[3, 1] = bad
    with pytest.raises(fr.ModelError) as ei:
        build(elems=elems)
    # either the bad index or the element holding it must be named
    assert_names(ei, rf"(?<![\d.]){re.escape(str(bad))}(?!\d)|(?i:element)\D{{0,3}}3\b")


@pytest.mark.parametrize("dup", [[2, 3], [3, 2]], ids=["same", "reversed"])
def test_repeated_element_is_rejected(dup):
    nodes, elems = chain_data()
    elems = np.vstack([elems, [dup]])  # element 7 repeats element 2
    with pytest.raises(fr.ModelError) as ei:
        build(elems=elems)
    assert_names(ei, r"\b7\b|\b2\b")
    assert_names(ei, r"(?i)element|repeat|duplicate")


# ---------------------------------------------------------------------------
# ModelError: shapes
# ---------------------------------------------------------------------------

@pytest.mark.parametrize(
    "what, kwargs, pattern",
    [
        ("nodes (n,3)", dict(nodes=np.zeros((N_NODES, 3))), r"(?i)node"),
        ("nodes (n,)", dict(nodes=np.zeros(N_NODES)), r"(?i)node"),
        ("elements (m,3)", dict(elems=np.zeros((N_NODES - 1, 3), dtype=int)), r"(?i)element"),
        ("elements (m,)", dict(elems=np.arange(N_NODES - 1)), r"(?i)element"),
        ("releases (m,3)", dict(releases=np.zeros((N_NODES - 1, 3), dtype=bool)), r"(?i)release"),
        ("releases (m+1,2)", dict(releases=np.zeros((N_NODES, 2), dtype=bool)), r"(?i)release"),
        ("supports array (n,2)", dict(supports=np.zeros((N_NODES, 2), dtype=bool)), r"(?i)support"),
        ("supports array (n-1,3)", dict(supports=np.zeros((N_NODES - 1, 3), dtype=bool)), r"(?i)support"),
    ],
    ids=lambda x: x if isinstance(x, str) else "",
)
def test_wrong_array_shape_is_rejected_naming_the_array(what, kwargs, pattern):
    with pytest.raises(fr.ModelError) as ei:
        build(**kwargs)
    assert_names(ei, pattern)


def test_loads_of_wrong_shape_are_rejected():
    m = build()
    with pytest.raises(fr.ModelError) as ei:
        m.solve(np.zeros((N_NODES, 2)))
    assert_names(ei, r"(?i)load")
    with pytest.raises(fr.ModelError):
        m.solve(np.zeros((N_NODES + 1, 3)))


def test_non_finite_loads_are_rejected():
    m = build()
    F = np.zeros((N_NODES, 3))
    F[5, 1] = math.nan
    with pytest.raises(fr.ModelError) as ei:
        m.solve(F)
    assert_names(ei, r"(?i)load")


def test_distributed_load_of_wrong_shape_is_rejected():
    m = build()
    with pytest.raises(fr.ModelError) as ei:
        m.solve(distributed=np.zeros((N_NODES - 1, 3)))
    assert_names(ei, r"(?i)distributed|load")
    with pytest.raises(fr.ModelError):
        m.solve(distributed=np.zeros((N_NODES, 2)))


def test_state_of_wrong_shape_is_rejected_by_internal_force_and_tangent():
    m = build()
    with pytest.raises(fr.ModelError):
        m.internal_force(np.zeros((N_NODES, 2)))
    with pytest.raises(fr.ModelError):
        m.tangent_dense(np.zeros((N_NODES + 1, 3)))


# ---------------------------------------------------------------------------
# ModelError: supports
# ---------------------------------------------------------------------------

def test_unknown_support_string_is_rejected_naming_it():
    with pytest.raises(fr.ModelError) as ei:
        build(supports={0: "clamped", 5: "fixed_hinge"})
    assert_names(ei, r"fixed_hinge|\b5\b")


@pytest.mark.parametrize("bad", [N_NODES, 42, -1])
def test_support_on_nonexistent_node_is_rejected(bad):
    with pytest.raises(fr.ModelError) as ei:
        build(supports={0: "clamped", bad: "pinned"})
    assert_names(ei, rf"(?<!\d){re.escape(str(bad))}(?!\d)")


def test_support_tuple_of_wrong_length_is_rejected():
    with pytest.raises(fr.ModelError):
        build(supports={0: (True, True)})
    with pytest.raises(fr.ModelError):
        build(supports={0: (True, True, True, True)})


# ---------------------------------------------------------------------------
# MechanismError
# ---------------------------------------------------------------------------

def tip_load(n, fy=-1e-3):
    F = np.zeros((n, 3))
    F[-1, 1] = fy
    return F


def _check_mechanism_attrs(err, n):
    assert isinstance(err.node, int) and 0 <= err.node < n
    assert err.dof in ("u", "w", "theta")


def test_beam_on_a_single_roller_is_a_mechanism():
    m = build(supports={0: "roller_x"})
    with pytest.raises(fr.MechanismError) as ei:
        m.solve(tip_load(N_NODES))
    _check_mechanism_attrs(ei.value, N_NODES)


def test_free_floating_frame_is_a_mechanism():
    nodes = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 0.8]])
    elems = [[0, 1], [1, 2], [2, 0]]
    m = fr.Model(nodes, elems, E=1.0, A=1.0, I=1.0, supports={})
    with pytest.raises(fr.MechanismError) as ei:
        m.solve(tip_load(3))
    _check_mechanism_attrs(ei.value, 3)


def test_pinned_only_beam_is_a_mechanism():
    # one pin: the beam can swing about it as a rigid body
    m = build(supports={0: "pinned"})
    with pytest.raises(fr.MechanismError) as ei:
        m.solve(tip_load(N_NODES))
    _check_mechanism_attrs(ei.value, N_NODES)


def test_collinear_truss_node_is_a_mechanism_at_that_node_w():
    # two collinear pin-jointed bars between two pins: the middle node has no
    # transverse stiffness at the undeformed state; the null space is exactly
    # that node's w (all rotations are dropped: every end is released)
    nodes = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    m = fr.Model(nodes, [[0, 1], [1, 2]], E=1.0, A=1.0, I=1.0,
                 supports={0: "pinned", 2: "pinned"}, releases=np.ones((2, 2), dtype=bool))
    with pytest.raises(fr.MechanismError) as ei:
        m.solve(np.array([[0.0, 0.0, 0.0], [0.0, -1e-3, 0.0], [0.0, 0.0, 0.0]]))
    assert ei.value.node == 1
    assert ei.value.dof == "w"


def test_moment_on_a_hinge_node_is_a_mechanism_at_that_rotation():
    # clamped at 0, pinned at 7, hinge at node 4 (both incident ends released):
    # node 4 has no rotational stiffness, so a moment there cannot be carried
    rel = np.zeros((N_NODES - 1, 2), dtype=bool)
    rel[3, 1] = True
    rel[4, 0] = True
    m = build(supports={0: "clamped", N_NODES - 1: "pinned"}, releases=rel)
    F = np.zeros((N_NODES, 3))
    F[4, 2] = 1e-3
    with pytest.raises(fr.MechanismError) as ei:
        m.solve(F)
    assert ei.value.node == 4
    assert ei.value.dof == "theta"


# ---------------------------------------------------------------------------
# released members that are NOT mechanisms
# ---------------------------------------------------------------------------

def _linear_check(nodes, elems, E, A, I, supports, releases, F, rel_tol=1e-6):
    n = len(nodes)
    m = fr.Model(nodes, elems, E=E, A=A, I=I, supports=supports, releases=releases)
    fixed = m.fixed
    u_lin = reference.linear_solution(nodes, elems, E, A, I, fixed, F, releases)
    s = 1e-6
    sol = m.solve(s * F, increments=1, tol=1e-6, tol_disp=1e-14)
    u = sol.displacements / s
    size = np.linalg.norm(nodes.max(0) - nodes.min(0))
    scale = np.array([1.0, 1.0, size])
    # linear limit (s = 1e-6: nonlinear error ~1e-6 relative, see test_properties)
    err = np.abs((u - u_lin) * scale).max() / np.abs(u_lin * scale).max()
    assert err <= 1e-4, (u, u_lin)
    return m, sol


def test_triangle_truss_of_released_bars_is_stable_and_linear():
    nodes = np.array([[0.0, 0.0], [2.0, 0.0], [0.8, 1.2]])
    elems = np.array([[0, 1], [1, 2], [2, 0]])
    rel = np.ones((3, 2), dtype=bool)
    F = np.zeros((3, 3))
    F[2] = [0.3, -1.0, 0.0]
    m, sol = _linear_check(nodes, elems, 1e3, 1.0, 1e-2, {0: "pinned", 1: "roller_x"}, rel, F)
    # all three rotations are dropped: 2 + 1 ... free translations only
    assert m.n_free_dofs == 3


def test_strut_pinned_at_both_ends_supports_a_cantilever():
    # cantilever 0-1-2 clamped at 0; strut from ground pin 3 to node 1, released at
    # both ends (a truss bar). Node 3's rotation is dropped, node 1's is the beam's.
    nodes = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [1.0, -1.0]])
    elems = np.array([[0, 1], [1, 2], [3, 1]])
    rel = np.array([[False, False], [False, False], [True, True]])
    F = np.zeros((4, 3))
    F[2, 1] = -1.0
    m, sol = _linear_check(nodes, elems, 1.0, 100.0, 1.0, {0: "clamped", 3: "pinned"}, rel, F)
    assert m.n_free_dofs == 6


def test_single_bar_pinned_and_released_at_both_ends_has_no_free_dofs_and_solves():
    nodes = np.array([[0.0, 0.0], [1.0, 0.5]])
    m = fr.Model(nodes, [[0, 1]], E=1.0, A=1.0, I=1.0,
                 supports={0: "pinned", 1: "pinned"}, releases=[[True, True]])
    assert m.n_free_dofs == 0
    F = np.zeros((2, 3))
    F[1, :2] = [0.2, -0.3]   # a load on a fixed dof goes straight into the support
    sol = m.solve(F)
    assert sol.converged
    assert np.all(sol.displacements == 0.0)
    assert np.allclose(sol.reactions[1, :2], [-0.2, 0.3], rtol=0, atol=1e-15)


# ---------------------------------------------------------------------------
# OptionsError
# ---------------------------------------------------------------------------

@pytest.mark.parametrize(
    "opts, pattern",
    [
        (dict(increments=0), r"(?i)increment"),
        (dict(increments=-3), r"(?i)increment"),
        (dict(tol=0.0), r"(?i)\btol\b|toleran"),
        (dict(tol=-1e-8), r"(?i)\btol\b|toleran"),
        (dict(tol=math.nan), r"(?i)\btol\b|toleran"),
        (dict(tol_disp=0.0), r"(?i)tol_disp|toleran"),
        (dict(tol_disp=-1.0), r"(?i)tol_disp|toleran"),
        (dict(max_iter=0), r"(?i)max_iter|iteration"),
        (dict(max_iter=-1), r"(?i)max_iter|iteration"),
    ],
    ids=lambda x: repr(x) if isinstance(x, dict) else "",
)
def test_out_of_range_solver_option_raises_options_error(opts, pattern):
    m = build()
    with pytest.raises(fr.OptionsError) as ei:
        m.solve(tip_load(N_NODES), **opts)
    assert_names(ei, pattern)


# ---------------------------------------------------------------------------
# ConvergenceError
# ---------------------------------------------------------------------------

def _check_partial_solution(model, sol, F, tol=1e-8):
    n = model.n_nodes
    k = len(sol.load_factors)
    assert k >= 1
    assert sol.load_factors[0] == 0.0
    assert np.all(np.diff(sol.load_factors) > 0)
    assert sol.load_factors[-1] < 1.0
    assert sol.states.shape == (k, n, 3)
    assert sol.iterations.shape == (k,)
    assert sol.residuals.shape == (k,)
    assert np.array_equal(sol.displacements, sol.states[-1])
    assert not sol.converged
    assert np.all(sol.states[0] == 0.0)
    free = ~model.fixed
    for lam, s in zip(sol.load_factors, sol.states):
        R = model.internal_force(s) - lam * F
        react = np.where(free, 0.0, R)
        scale = max(np.linalg.norm(F[free]), np.linalg.norm(react))
        # each kept state is a converged equilibrium: residual within the solve's
        # tol (x10 slack for a differently normed check)
        assert np.linalg.norm(R[free]) <= 10 * tol * scale + 1e-300


def test_convergence_error_with_one_iteration_keeps_the_initial_state():
    n_el = 16
    n = n_el + 1
    nodes = np.column_stack([np.linspace(0, 1, n), np.zeros(n)])
    elems = np.column_stack([np.arange(n_el), np.arange(1, n)])
    m = fr.Model(nodes, elems, E=1.0, A=1e7, I=1.0, supports={0: "clamped"})
    F = tip_load(n, fy=-10.0)   # PL^2/EI = 10: one Newton iteration cannot converge
    with pytest.raises(fr.ConvergenceError) as ei:
        m.solve(F, increments=1, adaptive=False, max_iter=1)
    sol = ei.value.solution
    _check_partial_solution(m, sol, F)
    assert len(sol.load_factors) == 1


def shallow_arch(n_el=20, rise=0.1, EA=1e4, EI=1.0):
    """Pinned-pinned circular arch, span 2, rise 0.1 (shallow: snaps through)."""
    R = (1.0 + rise**2) / (2.0 * rise)
    a = math.asin(1.0 / R)
    t = np.linspace(-a, a, n_el + 1)
    nodes = np.column_stack([R * np.sin(t), R * np.cos(t) - (R - rise)])
    elems = np.column_stack([np.arange(n_el), np.arange(1, n_el + 1)])
    return fr.Model(nodes, elems, E=1.0, A=EA, I=EI, supports={0: "pinned", n_el: "pinned"})


def test_convergence_error_beyond_limit_point_keeps_the_converged_increments():
    # Apex load P = 5 on a shallow arch whose limit load is ~2.41 (found by this
    # very load control). Under load control no equilibrium near the path exists
    # beyond the limit point: the step must snap to the inverted shape, which
    # takes many Newton iterations (9+ in a reference implementation). With
    # max_iter = 6 the adaptive cutting approaches the limit point and then gives
    # up (steps down to 1e-6 of the total fail).
    m = shallow_arch()
    n = m.n_nodes
    F = np.zeros((n, 3))
    F[n // 2, 1] = -5.0
    with pytest.raises(fr.ConvergenceError) as ei:
        m.solve(F, increments=20, adaptive=True, max_iter=6, tol=1e-6, tol_disp=1e-6)
    sol = ei.value.solution
    _check_partial_solution(m, sol, F, tol=1e-6)
    assert len(sol.load_factors) >= 5, sol.load_factors
    assert 0.3 < sol.load_factors[-1] < 1.0
    # the last kept state is (close to) the limit point: the constrained tangent
    # has (nearly) lost its positive definiteness there
    free = (~m.fixed).reshape(-1)
    ev0 = np.linalg.eigvalsh(m.tangent_dense(sol.states[0])[np.ix_(free, free)])
    ev1 = np.linalg.eigvalsh(m.tangent_dense(sol.states[-1])[np.ix_(free, free)])
    assert ev1.min() < 0.1 * ev0.min(), (ev0.min(), ev1.min())
