"""The contact skin of a shear-flexible (Timoshenko) element is the element's own field.

The skin point of a contact is recomputed here in numpy from the converged nodal
displacements, by the closed form of the Timoshenko element's interdependent interpolation
(shear parameter Φ = 12EI/(κGA L0²), the Φ of the element's bending law
EI/(L0(1+Φ)) [[4+Φ, 2−Φ], [2−Φ, 4+Φ]]): transverse deflection

    v/L = ξ(1−ξ)/(1+Φ) [θ₁(1 − ξ + Φ/2) − θ₂(ξ + Φ/2)]

and section rotation ψ = θ₁ − [(4+Φ)θ₁ + (2−Φ)θ₂] ξ/(1+Φ) + 3(θ₁+θ₂) ξ²/(1+Φ), the skin
offset along the section turned by ψ. (Derived from the unloaded Timoshenko beam: constant
shear force κGA(v′ − ψ) = −EIψ″, zero end deflections, end rotations θ₁, θ₂.)
"""

import numpy as np
import pytest

import finray_rs as fr
from finray_rs.contact import Circle, Surface, solve_contact

L, EI, R, XC = 1.0, 1.0, 0.2, 0.6


def timoshenko_skin(x1, x2, d1, d2, phi, xi, offset, side=1.0):
    """Skin point [m] of a co-rotational Timoshenko element from its node positions x1, x2,
    nodal dofs d = (u, w, θ) and ξ (independent numpy closed form)."""
    x1, x2, d1, d2 = (np.asarray(a, float) for a in (x1, x2, d1, d2))
    chord0 = x2 - x1
    chord = chord0 + d2[:2] - d1[:2]
    ln = np.linalg.norm(chord)
    c, s = chord / ln
    beta0 = np.arctan2(chord0[1], chord0[0])
    alpha = np.arctan2(s, c) - beta0
    wrap = lambda a: np.arctan2(np.sin(a), np.cos(a))  # noqa: E731
    t1, t2 = wrap(d1[2] - alpha), wrap(d2[2] - alpha)
    v = ln * xi * (1 - xi) / (1 + phi) * (t1 * (1 - xi + phi / 2) - t2 * (xi + phi / 2))
    psi = t1 - ((4 + phi) * t1 + (2 - phi) * t2) * xi / (1 + phi) + 3 * (t1 + t2) * xi**2 / (1 + phi)
    centre = x1 + d1[:2] + xi * chord + v * np.array([-s, c])
    beta = np.arctan2(s, c) + psi
    normal = np.array([-np.sin(beta), np.cos(beta)])
    return centre + side * offset * normal


def pressed(n: int, gas: float, offset: float, travel: float = 0.15):
    nodes = np.column_stack([np.linspace(0, L, n + 1), np.zeros(n + 1)])
    el = np.column_stack([np.arange(n), np.arange(1, n + 1)])
    model = fr.Model(nodes, el, E=1.0, A=1e9, I=EI, supports={0: "clamped"}, shear=gas)
    body = Circle(R, x=XC, y=R + offset, motion=(0.0, -1.0))
    sol = solve_contact(model, [body], travel=travel, steps=10, surface=Surface(np.arange(n), 1.0, offset),
                        skin_tol=1e-9)
    return nodes, el, sol, body


@pytest.mark.parametrize("gas", [3.0, 30.0])
def test_skin_point_is_the_timoshenko_field_in_closed_form(gas):
    n, offset = 8, 0.02
    nodes, el, sol, body = pressed(n, gas, offset)
    k = len(sol.travel) - 1
    pts = sol.points(k)
    assert pts and all(p.node == -1 for p in pts), "the test wants contacts between nodes"
    u = sol.displacements[k]
    for p in pts:
        a, b = el[p.element]
        phi = 12 * EI / (gas * L / n * L / n)
        want = timoshenko_skin(nodes[a], nodes[b], u[a], u[b], phi, p.xi, offset)
        assert np.linalg.norm(np.asarray(p.position) - want) < 1e-12, (p.position, want)
        # the Euler–Bernoulli cubic (Φ = 0) of the same dofs is a different point
        eb = timoshenko_skin(nodes[a], nodes[b], u[a], u[b], 0.0, p.xi, offset)
        assert np.linalg.norm(eb - want) > 1e-6
        # and the point lies on the cylinder (gap within the solve's tolerance)
        centre = np.array(body.pose(sol.travel[k])[:2])
        assert abs(np.linalg.norm(want - centre) - R) < 1e-8
