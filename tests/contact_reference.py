"""An exact reference for frictionless contact: a cantilever elastica pressed by a rigid
cylinder, by shooting (independent of the finite elements and of the contact solver).

The rod (length L, bending stiffness EI, inextensible, clamped at the origin along +x) touches
a cylinder of radius R centred at c at one point, arc length a from the clamp, where the rod's
tangent is tangent to the circle (frictionless: the force is along the common normal). Beyond
a the rod is unloaded and straight. From the contact point back to the clamp the internal
force is the contact force F = P·n(θ_a), n = (sin θ_a, −cos θ_a) the rod's lower normal, and
the moment M(s) = EI θ'(s) obeys M' = −(t × F), M(a) = 0. Unknowns (a, θ_a, P) satisfy:
θ(0) = 0 (clamp), and the contact point r(a) = −r_back(0) lies at c + R n(θ_a).
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import fsolve


def _back(a: float, theta_a: float, p: float, ei: float):
    """Integrate from s = a back to 0 with r(a) = 0: returns (θ(0), r(0))."""
    fx, fy = p * np.sin(theta_a), -p * np.cos(theta_a)

    def rhs(_s, y):
        x, yy, th, m = y
        c, s = np.cos(th), np.sin(th)
        return [c, s, m / ei, -(c * fy - s * fx)]

    sol = solve_ivp(rhs, (a, 0.0), [0.0, 0.0, theta_a, 0.0], method="DOP853", rtol=1e-12, atol=1e-14)
    x, y, th, _ = sol.y[:, -1]
    return th, np.array([x, y])


def pressed_cantilever(center, radius: float, length: float = 1.0, ei: float = 1.0, guess=None):
    """(P [N], a [m], θ_a [rad], contact point (2,)) for a cylinder centred at ``center``
    pressing the cantilever from above."""
    c = np.asarray(center, float)

    def eqs(z):
        a, theta_a, p = z
        th0, r0 = _back(a, theta_a, p, ei)
        ra = -r0
        n = np.array([np.sin(theta_a), -np.cos(theta_a)])
        want = c + radius * n
        return [th0, ra[0] - want[0], ra[1] - want[1]]

    if guess is None:
        delta = radius - c[1]
        a0 = c[0]
        guess = (a0, -1.5 * delta / a0, 3 * ei * delta / a0**3)
    z, info, ok, msg = fsolve(eqs, guess, full_output=True, xtol=1e-13)
    if ok != 1 or np.max(np.abs(eqs(z))) > 1e-10:
        raise RuntimeError(f"shooting did not converge: {msg}")
    a, theta_a, p = z
    if not 0.0 < a < length:
        raise RuntimeError(f"contact point a = {a} is off the rod")
    n = np.array([np.sin(theta_a), -np.cos(theta_a)])
    return p, a, theta_a, c + radius * n
