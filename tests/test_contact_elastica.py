"""The contact solve against the exact elastica of a cantilever pressed by a cylinder
(tests/contact_reference.py, shooting): contact force and contact point at large deflection,
with second-order convergence in the mesh."""

import numpy as np
import pytest

import finray_rs as fr
from finray_rs.contact import Circle, Surface, solve_contact

from contact_reference import pressed_cantilever

X_C, R = 0.6, 0.2
TRAVELS = (0.05, 0.15, 0.25)


def cantilever(n: int) -> fr.Model:
    nodes = np.column_stack([np.linspace(0, 1, n + 1), np.zeros(n + 1)])
    elements = np.column_stack([np.arange(n), np.arange(1, n + 1)])
    return fr.Model(nodes, elements, E=1.0, A=1e9, I=1.0, supports={0: "clamped"})


def fe_curve(n: int):
    model = cantilever(n)
    body = Circle(R, x=X_C, y=R, motion=(0.0, -1.0))
    surface = Surface(np.arange(n), 1.0, 0.0)
    sol = solve_contact(model, [body], travel=TRAVELS[-1], steps=10, surface=surface, skin_tol=1e-9)
    out = []
    for t in TRAVELS:
        k = int(np.flatnonzero(np.isclose(sol.travel, t, rtol=0, atol=1e-12))[0])
        pts = sol.points(k)
        f = np.linalg.norm(sol.force()[k])
        # the resultant's point: force-weighted mean position of the contact points
        x = sum(p.force * np.asarray(p.position) for p in pts) / sum(p.force for p in pts)
        out.append((f, x))
    return out


@pytest.fixture(scope="module")
def exact():
    out, guess = [], None
    for t in TRAVELS:
        p, a, th, x = pressed_cantilever((X_C, R - t), R, guess=guess)
        guess = (a, th, p)
        out.append((p, x))
    return out


def test_the_shooting_reference_has_the_small_deflection_limit():
    p, a, _, _ = pressed_cantilever((X_C, R - 1e-6), R)
    assert p == pytest.approx(3e-6 / X_C**3, rel=1e-4)
    assert a == pytest.approx(X_C, abs=1e-4)


def test_contact_force_and_point_converge_to_the_elastica_at_second_order(exact):
    errs = {}
    for n in (8, 16, 32):
        fe = fe_curve(n)
        errs[n] = [
            (abs(f / p - 1), np.linalg.norm(x - xe))
            for (f, x), (p, xe) in zip(fe, exact)
        ]
    for j, t in enumerate(TRAVELS):
        for n in (8, 16, 32):
            # within C/n² of the exact rod (measured: C = 0.25 at the largest travel)
            assert errs[n][j][0] < 0.4 / n**2, f"travel {t}, {n} elements: force error {errs[n][j][0]:.2e}"
            assert errs[n][j][1] < 1e-4, f"travel {t}, {n} elements: contact point off by {errs[n][j][1]:.2e}"
    # at the largest deflection the error falls by about 4 per halving (second order); at
    # small travel it is below 1e-4 and depends on where the contact falls between nodes
    e8, e16, e32 = (errs[n][-1][0] for n in (8, 16, 32))
    assert 2.5 < e8 / e16 < 6.0 and 2.5 < e16 / e32 < 6.0, (e8, e16, e32)
