"""The self-contact load (the force at which members of a finger first touch) converges with
the mesh, for the simple (pinned) and the rigid connection (rust/src/contact/selfcheck.rs: the
zone left out around a junction is fixed by thickness, not by element count).

References: the finest mesh of each sequence, and the Richardson limit of its two finest
meshes at the observed first order (docs/accuracy.md), not the check under test at one mesh.
Before the fix the pinned finger's load fell without converging (1.05, 0.65, 0.39, 0.30,
0.16 N on 4..64 elements per segment at C3)."""

from __future__ import annotations

import math

import pytest

from finray_rs.joints import build_finger
from finray_rs.selfcontact import first_self_contact


def _loads(model, params, node, meshes):
    out = []
    for n in meshes:
        f = build_finger(model, params, elems_per_segment=n)
        r = f.max_allowable_force(node)
        assert r.kind == "self-contact", (n, r.kind)
        out.append((f, r))
    return out


def test_the_pinned_fingers_self_contact_load_converges():
    runs = _loads("paper", {"connection": "simple"}, 3, (16, 32, 64))
    F = [r.force for _, r in runs]
    d1, d2 = F[1] - F[0], F[2] - F[1]
    assert abs(d2) <= 0.5 * abs(d1), F  # at least first order
    limit = F[2] + d2  # Richardson at p = 1 from the two finest meshes
    assert abs(F[2] - limit) <= 5e-3 * limit, F
    assert 0.25 < limit < 0.4, F  # the old rule fell to 0.16 N at 64 and kept falling
    # the touching pair is a rib and the side beside the pin, outside the junction's zone:
    # their skins were at least one thickness apart in the undeformed finger
    f, r = runs[-1]
    a, b = r.self_contact.elements
    X = f.nodes
    d0 = min(math.dist(p, q) for p in X[f.elements[a]] for q in X[f.elements[b]])
    assert d0 >= 2 * 1e-3 - 1e-9
    # just below the load the state is free of self-contact (checked independently of the bisection)
    below = f.model.solve(f.point_load(3, r.force * (1 - 1e-6))).displacements
    assert first_self_contact(f, below[None]) is None


def test_a_rigid_fingers_self_contact_load_converges_at_least_at_first_order():
    """The grid optimum of the optimizer (k = 2, 40°, −10°, 0.8 mm): its members touch at
    about 1.73 N (1.78 N on the screening mesh of 8 elements per segment)."""
    import math as m

    params = dict(n_crossbeams=2, top_angle=m.radians(40), inclination=m.radians(-10), h=0.0008)
    F = [r.force for _, r in _loads("paper", params, 2, (8, 16, 32))]
    d1, d2 = F[1] - F[0], F[2] - F[1]
    assert abs(d2) <= 0.5 * abs(d1), F
    assert F[2] == pytest.approx(1.727, abs=0.01)
