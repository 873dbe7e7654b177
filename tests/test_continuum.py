"""The continuum reference (finray_rs.validation): solver verification and the stored JSON.

Three groups:
* numpy/scipy only (run in CI): the P2 total-Lagrangian solver on structured strip meshes,
  its tangent, rigid motions, the independent elastica, the stored reference's schema and
  the beam model against the stored continuum numbers of the default finger;
* gmsh (the ``validation`` extra; skipped when gmsh is not installed): a gmsh-meshed strip
  against PL³/3EI and the elastica, and mesh convergence of the finger's solid.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

scipy = pytest.importorskip("scipy")

from finray_rs.validation.elastica import cantilever_tip  # noqa: E402
from finray_rs.validation.fem import ContinuumSolver, clipped_edge_load, strip_mesh  # noqa: E402
from finray_rs.validation.report import (  # noqa: E402
    beam_displacements,
    check_reference,
    error_table,
    load_reference,
)

try:  # the optional extra
    import gmsh  # noqa: F401

    HAVE_GMSH = True
except (ImportError, OSError):
    HAVE_GMSH = False
needs_gmsh = pytest.mark.skipif(not HAVE_GMSH, reason="gmsh not installed (pip install .[validation])")

E, NU, B = 2e7, 0.3, 0.02  # the finger's material and width (docs/scenes.md §1)


def _cantilever(mesh, length, h):
    """Solver with the edge x = 0 clamped, and the unit tip force (0, -1 N) on x = length."""
    P = mesh.points
    root = np.abs(P[:, 0]) <= 1e-12 * length
    fixed = np.zeros(mesh.n_dofs, dtype=bool)
    fixed[0::2] = root
    fixed[1::2] = root
    solver = ContinuumSolver(mesh, E=E, nu=NU, b=B, fixed=fixed)
    edges = mesh.boundary_edges()
    tip = edges[np.all(np.abs(P[edges, 0] - length) <= 1e-12 * length, axis=1)]
    f = clipped_edge_load(mesh, tip, lambda x: np.tile([0.0, -1.0 / h], (len(x), 1)))
    return solver, f


# ---------------------------------------------------------------- numpy/scipy only (CI)


def test_tangent_equals_finite_differences_of_internal_force():
    mesh = strip_mesh(0.01, 0.002, 3, 1)
    fixed = np.zeros(mesh.n_dofs, dtype=bool)
    fixed[:2] = True
    s = ContinuumSolver(mesh, E=1.0, nu=0.3, b=1.0, fixed=fixed)
    rng = np.random.default_rng(1)
    U = rng.normal(scale=2e-3, size=mesh.n_dofs)
    U[fixed] = 0.0
    K, f = s.tangent_free(U)
    K = K.toarray()
    assert np.allclose(f, s.internal_force(U), rtol=0, atol=1e-14)
    fd = np.empty_like(K)
    for j, d in enumerate(s.free):
        e = np.zeros(mesh.n_dofs)
        e[d] = 1e-7
        fd[:, j] = (s.internal_force(U + e) - s.internal_force(U - e))[s.free] / 2e-7
    assert np.max(np.abs(K - fd)) <= 1e-6 * np.max(np.abs(K))
    assert np.allclose(K, K.T, atol=1e-12 * np.max(np.abs(K)))


@pytest.mark.parametrize("angle", [0.3, 2.0, -3.0])
def test_rigid_rotation_gives_zero_internal_force(angle):
    mesh = strip_mesh(0.02, 0.002, 4, 2)
    s = ContinuumSolver(mesh, E=E, nu=NU, b=B, fixed=np.zeros(mesh.n_dofs, dtype=bool))
    c, sn = math.cos(angle), math.sin(angle)
    X = mesh.points
    x = X @ np.array([[c, sn], [-sn, c]]) + np.array([0.3, -0.1])
    f = s.internal_force((x - X).ravel())
    # scale: the force of a 1e-9 strain over the section, E·b·h·1e-9
    assert np.max(np.abs(f)) <= 1e-9 * E * B * 0.002


def test_own_elastica_matches_published_tip_displacements():
    # Bisshopp & Drucker (1945), via docs/scenes.md §2: PL²/EI = 1 -> u/L = -0.05643,
    # w/L = -0.30172, θ = -0.46135; the PL²/EI = 2 -> w/L = 0.49346 (downward).
    u, w, th = cantilever_tip(1.0)
    assert abs(u + 0.05643) < 1e-5 and abs(w + 0.30172) < 1e-5 and abs(th + 0.46135) < 1e-5
    _, w2, _ = cantilever_tip(2.0)
    assert abs(w2 + 0.49346) < 1e-5


def test_structured_strip_tip_force_matches_beam_theory_smoke():
    # small load: linear; slender strip L/h = 20: PL³/3EI, plus the shear deflection
    # PL/(κGA) (κ = 5/6) that a plane-stress solid has and Euler–Bernoulli lacks (0.16 %)
    L, h = 0.02, 0.001
    mesh = strip_mesh(L, h, 20, 2)
    s, f = _cantilever(mesh, L, h)
    EI = E * B * h**3 / 12
    P = 1e-4 * EI / L**2
    (U,) = s.solve(f, [P])
    w = -s.displacement_at(U, (L, 0.0))[1]
    G = E / (2 * (1 + NU))
    w_timo = P * L**3 / (3 * EI) + P * L / (5 / 6 * G * B * h)
    assert abs(w / w_timo - 1) < 5e-3
    assert abs(w / (P * L**3 / (3 * EI)) - 1) < 1e-2


def test_structured_strip_reproduces_elastica_at_PL2_EI_2_smoke():
    L, h = 0.05, 0.001
    mesh = strip_mesh(L, h, 50, 2)
    s, f = _cantilever(mesh, L, h)
    EI = E * B * h**3 / 12
    (U,) = s.solve(f, [2.0 * EI / L**2], substeps=2)
    u, w = s.displacement_at(U, (L, 0.0)) / L
    u_ref, w_ref, _ = cantilever_tip(2.0)
    assert abs(w / w_ref - 1) < 5e-3
    assert abs(u / u_ref - 1) < 1e-2


def test_stored_reference_has_the_documented_schema():
    ref = load_reference()
    check_reference(ref)
    assert ref["nu"] == 0.3
    assert "default" in ref["scenes"]
    sc = ref["scenes"]["default"]
    assert sc["forces"] == [0.2, 0.4, 0.6, 0.8]
    # physically sane: the loaded node moves toward the back side (+x), more with more force
    for i, rows in sc["cases"].items():
        d = np.asarray(rows)[:, int(i) - 1]
        assert np.all(d[:, 0] > 0) and np.all(np.diff(np.hypot(d[:, 0], d[:, 1])) > 0)


def test_check_reference_rejects_a_broken_reference():
    ref = load_reference()
    sc = dict(ref["scenes"]["default"])
    sc["cases"] = {k: v for k, v in sc["cases"].items() if k != "2"}
    with pytest.raises(ValueError, match="cases"):
        check_reference({**ref, "scenes": {"default": sc}})
    with pytest.raises(ValueError, match="missing key"):
        check_reference({k: v for k, v in ref.items() if k != "nu"})


# Plain beam model (FinRay, 64 elements per segment) vs the stored continuum, default finger:
# per node, the smallest and largest signed error ratio [%] over the four forces, from the
# table "default" of docs/validation.md (made by `python -m finray_rs.validation report`).
DEFAULT_ERROR_BAND = {1: (0.72, 1.60), 2: (3.28, 3.80), 3: (4.66, 5.19), 4: (6.06, 6.45)}
BAND_SLACK = 0.05  # percentage points: the table's rounding plus beam-solver tolerance


def test_beam_model_matches_stored_continuum_within_reported_error():
    ref = load_reference()
    sc = ref["scenes"]["default"]
    beam = beam_displacements(sc["params"], sc["forces"])
    err = 100 * error_table(sc, beam)
    for i, (lo, hi) in DEFAULT_ERROR_BAND.items():
        assert np.all(err[i - 1] >= lo - BAND_SLACK) and np.all(err[i - 1] <= hi + BAND_SLACK), (i, err[i - 1])


# ---------------------------------------------------------------- gmsh (validation extra)


@needs_gmsh
def test_gmsh_strip_matches_PL3_over_3EI_within_1_percent():
    from finray_rs.validation.geometry import mesh_strip

    L, h = 0.05, 0.001
    mesh = mesh_strip(L, h, h / 3)
    s, f = _cantilever(mesh, L, h)
    EI = E * B * h**3 / 12
    P = 1e-4 * EI / L**2
    (U,) = s.solve(f, [P])
    w = -s.displacement_at(U, (L, 0.0))[1]
    assert abs(w / (P * L**3 / (3 * EI)) - 1) < 1e-2


@needs_gmsh
def test_gmsh_strip_reproduces_elastica_at_PL2_EI_2():
    from finray_rs.validation.geometry import mesh_strip

    L, h = 0.05, 0.001
    mesh = mesh_strip(L, h, h / 3)
    s, f = _cantilever(mesh, L, h)
    EI = E * B * h**3 / 12
    (U,) = s.solve(f, [2.0 * EI / L**2], substeps=2)
    u, w = s.displacement_at(U, (L, 0.0)) / L
    assert abs(w / 0.49346 + 1) < 2e-3  # Bisshopp & Drucker; own elastica: -0.493457
    assert abs(u / cantilever_tip(2.0)[0] - 1) < 5e-3


@needs_gmsh
def test_finger_continuum_mesh_converged_within_half_percent():
    # default finger, 0.8 N at node 2: |d(C2)| on element sizes h/3 and h/4 (the reference's)
    from finray_rs.validation.continuum import solve_scene

    out = []
    for size in (1e-3 / 3, 2.5e-4):
        r = solve_scene({}, size=size, forces=(0.8,), nodes=(2,))
        out.append(math.hypot(*r["cases"]["2"][0][1]))
    assert abs(out[1] / out[0] - 1) < 5e-3
