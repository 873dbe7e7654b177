"""The continuum contact reference (finray_rs.validation.contact) against the exact elastica.

A slender strip (L/h = 100, P2 triangles, plane stress) clamped at x = 0 and pressed from above
by a rigid frictionless cylinder: its push force and contact point against the shooting
solution of an inextensible rod touching the cylinder (tests/contact_reference.py; the strip's
top face is h/2 above its centreline, so the rod touches a cylinder of radius R + h/2). The
strip differs from the rod by shear and stretch, O((h/L)²) ≈ 1e-4, and by its mesh. This checks
the continuum's contact code, which makes the stored reference the beam model's contact
solve is compared with (docs/validation.md), without gmsh.
"""

import numpy as np
import pytest

from finray_rs.validation.contact import RigidCircleContact
from finray_rs.validation.fem import ContinuumSolver, strip_mesh

from contact_reference import pressed_cantilever

L, H, X_C, R = 1.0, 0.01, 0.6, 0.2
EI = 1.0
E = 12 * EI / H**3  # b = 1


@pytest.mark.parametrize("nx", [100])
def test_the_continuum_pressed_by_a_cylinder_matches_the_elastica(nx):
    mesh = strip_mesh(L, H, nx, 2)
    P = mesh.points
    clamp = P[:, 0] <= 1e-12
    fixed = np.repeat(clamp, 2)
    solver = ContinuumSolver(mesh, E=E, nu=0.3, b=1.0, fixed=fixed)
    top = np.flatnonzero((np.abs(P[:, 1] - H / 2) <= 1e-12) & ~clamp)
    contact = RigidCircleContact(solver, top, R)
    U, lam = np.zeros(mesh.n_dofs), np.zeros(len(top))
    guess = None
    for t in np.linspace(0.01, 0.15, 15):
        centre = np.array([X_C, H / 2 + R - t])
        U, lam, _ = contact.solve(U, lam, centre)
        g, n, _ = contact.gaps(U, centre)
        # the contact conditions hold at the returned state
        assert np.all(lam >= 0) and np.all(g >= -contact.tol_gap)
        assert np.all(np.abs(g[lam > 0]) <= contact.tol_gap)
        if not np.isclose(t, [0.05, 0.10, 0.15]).any():
            continue
        p, a, th, x = pressed_cantilever(centre, R + H / 2, guess=guess)
        guess = (a, th, p)
        f = np.linalg.norm((lam[:, None] * n).sum(axis=0))
        # the contact node(s): force-weighted reference x against the rod's contact arc length
        xc = float(np.sum(lam * P[top, 0]) / lam.sum())
        # the contact sits on nodes (every L / 2nx): the point is within half that spacing of the
        # rod's, and the force within the error that offset makes, 3P/a · L/(4 nx) ≈ 1.25 %;
        # measured (nx = 100 / 200 / 400): 0.53 / 0.23 / 0.10 % at worst over the three travels
        assert abs(xc - a) <= L / (4 * nx) + 1e-4, (t, xc, a)
        assert f == pytest.approx(p, rel=0.01), (t, f, p)


def test_the_beam_press_against_the_stored_continuum_reference():
    """The paper model's press (8 el/seg) against the stored continuum (docs/validation_contact.md):
    before the finger collapses (travel ≤ 15 mm) it is 3–6 % softer, the model error it has at
    point loads too, and the contact region's ends agree to 2 mm. A drift of either model
    (or of the contact solve) beyond that fails here."""
    import json
    from importlib import resources

    import finray_rs as fr
    from finray_rs.validation.contact import compare

    ref = json.loads((resources.files("finray_rs.validation") / "contact_reference.json").read_text())
    rows = [r for r in compare(ref, lambda: fr.FinRay(elems_per_segment=8), travels=(0.005, 0.010, 0.015))]
    assert {r["scene"] for r in rows} == {"R10-C2", "R10-C3", "R20-C2", "R20-C3"}
    for r in rows:
        assert -0.075 < r["rel_error"] < -0.02, r
        assert r["continuum_error"] < 0.01 * r["continuum"], r
        (a, b), (c, d) = r["region_continuum"], r["region_beam"]
        assert abs(a - c) < 2e-3 and abs(b - d) < 2e-3, r
