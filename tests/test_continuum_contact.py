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


# ---------------------------------------------------------------- Coulomb friction (continuum)


def _frictional_path(contact, centres, U=None):
    """States of :class:`RigidCircleFriction` along the circle's ``centres``: per step
    (U, f (c, 2), states, d), starting undeformed at ``centres[0]``."""
    c = len(contact.nodes)
    U = np.zeros(contact.solver.mesh.n_dofs) if U is None else U
    f, st, d = np.zeros((c, 2)), np.zeros(c, dtype=np.int8), np.zeros(c)
    out = []
    for prev, centre in zip(centres[:-1], centres[1:]):
        n0 = contact.gaps(U, prev)[1]
        U, f, st, d, _ = contact.solve_step(U, f, st, d, centre, n0)
        out.append((U, f, st, d))
    return out


def test_a_block_pressed_then_pushed_on_a_flat_circle_sticks_then_slides_at_exactly_mu():
    """A block (10 × 5 mm, ν = 0, top face clamped) on a rigid circle of radius 10 km (flat to
    1e-9 m over the block), pressed by δ = 1 % of its height, then pushed sideways.

    Closed forms: pressed, the block is in uniaxial SVK compression (ν = 0: no lateral strain),
    N = W b λ E (1 − λ²)/2 with λ = 1 − δ/H, and no tangential traction anywhere; pushed, the slip
    zone spreads in from the edges and the whole face slides when the push reaches μ N, every
    slipping node at |t| = μ p exactly; sliding, the state no longer changes."""
    from finray_rs.validation.contact import RigidCircleFriction

    W, Hb, Eb, b, mu, r_big, delta = 0.01, 0.005, 1e6, 1.0, 0.3, 1e4, 5e-5
    mesh = strip_mesh(W, Hb, 10, 5)
    P = mesh.points
    top = np.abs(P[:, 1] - Hb / 2) < 1e-12
    bottom = np.flatnonzero(np.abs(P[:, 1] + Hb / 2) < 1e-12)
    solver = ContinuumSolver(mesh, E=Eb, nu=0.0, b=b, fixed=np.repeat(top, 2))
    contact = RigidCircleFriction(solver, bottom, r_big, mu)
    c0 = np.array([W / 2, -Hb / 2 - r_big])
    centres = [c0, c0 + [0, delta / 2], c0 + [0, delta]] + [c0 + [2e-6 * k, delta] for k in range(1, 31)]
    path = _frictional_path(contact, centres)
    lam = 1 - delta / Hb
    n_exact = W * b * lam * Eb * (1 - lam**2) / 2

    U, f, st, _ = path[1]  # pressed
    assert f[:, 1].sum() == pytest.approx(n_exact, rel=5e-5)  # measured −8e-6 (the circle's sag)
    g, n, _ = contact.gaps(U, centres[2])
    p, t = np.einsum("ij,ij->i", f, n), np.einsum("ij,ij->i", f, contact.tangential(n))
    # no shear but that of the circle's sag (2.5e-5 of δ): measured |t| ≤ 9.5e-6 p
    assert np.all(st == contact.STICK) and np.all(np.abs(t) <= 2e-5 * p)
    n_stick, slid = [], 0
    for k, (U, f, st, d) in enumerate(path[2:], start=2):
        g, n, _ = contact.gaps(U, centres[k + 1])
        p, t = np.einsum("ij,ij->i", f, n), np.einsum("ij,ij->i", f, contact.tangential(n))
        on, stick, slip = st != contact.OPEN, st == contact.STICK, st == contact.SLIP
        assert np.all(p[on] >= 0) and np.all(np.abs(g[on]) <= contact.tol_gap)
        assert np.all(np.abs(t[stick]) <= mu * p[stick] * (1 + 1e-9))
        np.testing.assert_allclose(np.abs(t[slip]), mu * p[slip], rtol=1e-12)
        # the friction opposes the slip: the face slides along +x, behind the circle
        assert np.all(t[slip] * d[slip] > 0) and np.all(f[slip, 0] > 0)
        n_stick.append(stick.sum())
        if stick.any():
            assert abs(t.sum()) < mu * p.sum()
        else:
            slid += 1
            assert abs(t.sum()) / p.sum() == pytest.approx(mu, rel=1e-12)
            # the closed-form limit: μ N (N drifts by −0.3 % under the shear)
            assert f[:, 0].sum() == pytest.approx(mu * n_exact, rel=5e-3)
            if slid > 1:  # sliding: nothing moves (but the slip)
                assert np.abs(U - path[k - 1][0]).max() <= 1e-6 * np.abs(U).max()
    assert n_stick[0] == len(bottom) and np.all(np.diff(n_stick) <= 0) and slid >= 4


def test_vanishing_friction_is_the_frictionless_contact():
    """The strip pressed by the cylinder: μ = 0 gives the frictionless solve's path to round-off,
    μ = 1e-3 differs from it by O(μ) (measured ≈ 1.05 μ on the force)."""
    from finray_rs.validation.contact import RigidCircleFriction

    mesh = strip_mesh(L, H, 30, 2)
    P = mesh.points
    clamp = P[:, 0] <= 1e-12
    solver = ContinuumSolver(mesh, E=E, nu=0.3, b=1.0, fixed=np.repeat(clamp, 2))
    top = np.flatnonzero((np.abs(P[:, 1] - H / 2) <= 1e-12) & ~clamp)
    centres = [np.array([X_C, H / 2 + R - t]) for t in np.linspace(0.0, 0.06, 3)]
    frictionless = RigidCircleContact(solver, top, R)
    U, lam = np.zeros(mesh.n_dofs), np.zeros(len(top))
    ref = []
    for centre in centres[1:]:
        U, lam, _ = frictionless.solve(U, lam, centre)
        ref.append((lam[:, None] * frictionless.gaps(U, centre)[1]).sum(axis=0))
    for mu, lo, hi in ((0.0, 0.0, 1e-10), (1e-3, 0.5e-3, 1.5e-3)):
        path = _frictional_path(RigidCircleFriction(solver, top, R, mu), centres)
        for (_, f, _, _), f0 in zip(path, ref):
            rel = np.linalg.norm(f.sum(axis=0) - f0) / np.linalg.norm(f0)
            assert lo <= rel <= hi, (mu, rel)


def test_the_beam_press_with_friction_against_the_stored_continuum_reference():
    """μ = 0.5, R = 10 mm at C2 and C3 (docs/validation_contact.md, "Friction"): the stored
    continuum states meet the Coulomb conditions, friction makes the press stiffer than the
    frictionless one, and the paper model (8 el/seg) is 3.5–6 % softer on the push (as without
    friction), 2–8 % low on the friction-tilted Fy, its contact region within 1 mm. A drift of
    either model beyond that fails here."""
    import json
    from importlib import resources

    import finray_rs as fr
    from finray_rs.validation.contact import compare

    ref = json.loads((resources.files("finray_rs.validation") / "contact_reference.json").read_text())
    block = ref["friction"]
    assert block["mu"] == 0.5 and set(block["scenes"]) == {"R10-C2", "R10-C3"}
    for name, by_size in block["scenes"].items():
        frictionless = ref["scenes"][name]["0.0005"]["results"]
        for res in by_size.values():
            for r in res["results"]:
                assert r["slip_ratio_error"] is None or r["slip_ratio_error"] <= 1e-9, r
                assert r["stick_ratio_max"] is None or r["stick_ratio_max"] <= 1 + 1e-9, r
                assert r["min_pressure"] >= 0 and r["min_gap"] >= -1e-9 * 0.1, r
                f0 = next(x for x in frictionless if abs(x["travel"] - r["travel"]) < 1e-12)
                assert r["push"] > 1.05 * f0["push"], (name, r["travel"])
    rows = compare(ref, lambda: fr.FinRay(elems_per_segment=8), travels=(0.005, 0.010, 0.015), friction=True)
    stored = {(n, r["travel"]) for n, by_size in block["scenes"].items() for res in by_size.values()
              for r in res["results"] if r["travel"] <= 0.015 + 1e-12}
    assert len(rows) == len(stored) >= 5 and not any(r.get("stopped") for r in rows)
    for r in rows:
        assert -0.065 < r["rel_error"] < -0.03, r
        assert -0.09 < r["fy_beam"] / r["fy_continuum"] - 1 < 0.0, r
        (a, b), (c, d) = r["region_continuum"], r["region_beam"]
        assert abs(a - c) < 1e-3 and abs(b - d) < 1e-3, r
