"""Independent reference solutions for the finray_rs test suite.

Everything here is written from textbook theory with numpy/scipy only; it must
never import finray_rs (it is the yardstick the library is measured against).

Contents
--------
linear_frame_stiffness   dense K0 of a 2-D Euler-Bernoulli frame (with hinges)
linear_solution          small-displacement solution K0^-1 F on the free dofs
elastica_cantilever_tip  exact large-deflection cantilever under a dead tip force
elastica_cantilever_tip_quadrature  the same by an independent quadrature route
end_moment_arc           exact circular arc of a cantilever under a tip moment
end_moment_polygon       exact equilibrium of an n-element co-rotational chain
                         under a tip moment (a regular polygon)
ShootingFrame            exact extensible (or inextensible) rod through a frame of
                         straight members: shooting, path tracing, limit points

Conventions (docs/scenes.md, README.md): dofs per node (u, w, theta), x/y
displacement and counter-clockwise rotation; global dof index 3*node + k.
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy import integrate, optimize

__all__ = [
    "local_frame_stiffness",
    "linear_frame_stiffness",
    "linear_solution",
    "elastica_cantilever_tip",
    "elastica_cantilever_tip_quadrature",
    "end_moment_arc",
    "end_moment_polygon",
    "ShootingFrame",
]


# ---------------------------------------------------------------------------
# Linear frame
# ---------------------------------------------------------------------------

def _per_element(value, m, name):
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        return np.full(m, float(arr))
    if arr.shape != (m,):
        raise ValueError(f"{name} must be scalar or shape ({m},), got {arr.shape}")
    return arr


def local_frame_stiffness(L, E, A, I, release1=False, release2=False):
    """6x6 local stiffness of a 2-D Euler-Bernoulli frame element.

    Local dofs (u1, v1, phi1, u2, v2, phi2): u along the element axis, v
    perpendicular (90 deg counter-clockwise from the axis), phi rotation.
    A moment release (hinge) at an end is handled by static condensation of
    that end's rotation; the condensed rotation row/column is left zero.
    """
    EA = E * A / L
    EI = E * I
    k = np.zeros((6, 6))
    # axial bar
    k[0, 0] = k[3, 3] = EA
    k[0, 3] = k[3, 0] = -EA
    # bending (Hermite cubic, exact for Euler-Bernoulli without span loads)
    b = np.array(
        [
            [12.0, 6.0 * L, -12.0, 6.0 * L],
            [6.0 * L, 4.0 * L * L, -6.0 * L, 2.0 * L * L],
            [-12.0, -6.0 * L, 12.0, -6.0 * L],
            [6.0 * L, 2.0 * L * L, -6.0 * L, 4.0 * L * L],
        ]
    ) * (EI / L**3)
    idx = [1, 2, 4, 5]
    k[np.ix_(idx, idx)] = b

    cond = [d for d, rel in ((2, release1), (5, release2)) if rel]
    if cond:
        keep = [d for d in range(6) if d not in cond]
        kcc = k[np.ix_(cond, cond)]
        kkc = k[np.ix_(keep, cond)]
        kk = k[np.ix_(keep, keep)] - kkc @ np.linalg.solve(kcc, kkc.T)
        out = np.zeros((6, 6))
        out[np.ix_(keep, keep)] = kk
        k = out
    return k


def _rotation(c, s):
    """T with p_local = T p_global for one element (two nodes)."""
    r = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
    t = np.zeros((6, 6))
    t[:3, :3] = r
    t[3:, 3:] = r
    return t


def _check_frame(nodes, elements, releases):
    nodes = np.asarray(nodes, dtype=float)
    elements = np.asarray(elements, dtype=int)
    if nodes.ndim != 2 or nodes.shape[1] != 2:
        raise ValueError("nodes must be (n,2)")
    if elements.ndim != 2 or elements.shape[1] != 2:
        raise ValueError("elements must be (m,2)")
    m = elements.shape[0]
    if releases is None:
        releases = np.zeros((m, 2), dtype=bool)
    else:
        releases = np.asarray(releases, dtype=bool)
        if releases.shape != (m, 2):
            raise ValueError("releases must be (m,2)")
    return nodes, elements, releases


def linear_frame_stiffness(nodes, elements, E, A, I, releases=None):
    """Dense (3n,3n) small-displacement stiffness K0 of a 2-D frame."""
    nodes, elements, releases = _check_frame(nodes, elements, releases)
    n = nodes.shape[0]
    m = elements.shape[0]
    E = _per_element(E, m, "E")
    A = _per_element(A, m, "A")
    I = _per_element(I, m, "I")
    K = np.zeros((3 * n, 3 * n))
    for e, (i, j) in enumerate(elements):
        d = nodes[j] - nodes[i]
        L = float(np.hypot(d[0], d[1]))
        c, s = d / L
        kl = local_frame_stiffness(L, E[e], A[e], I[e], releases[e, 0], releases[e, 1])
        t = _rotation(c, s)
        kg = t.T @ kl @ t
        dofs = [3 * i, 3 * i + 1, 3 * i + 2, 3 * j, 3 * j + 1, 3 * j + 2]
        K[np.ix_(dofs, dofs)] += kg
    return K


def _hinge_nodes(n, elements, releases):
    """Boolean (n,): True where every incident element end is released."""
    incident = np.zeros(n, dtype=int)
    released = np.zeros(n, dtype=int)
    for e, (i, j) in enumerate(elements):
        for end, node in enumerate((i, j)):
            incident[node] += 1
            released[node] += int(releases[e, end])
    return (incident > 0) & (incident == released)


def linear_solution(nodes, elements, E, A, I, fixed_mask, loads, releases=None):
    """Small-displacement solution (n,3) of K0 u = F with the fixed dofs zero.

    Rotation dofs that have no stiffness (every incident element end released
    and the rotation not fixed) are dropped from the system; the rotation
    reported there is the linear (condensed) end rotation of the first
    incident element, mirroring the convention of the README.
    Raises numpy.linalg.LinAlgError if the remaining system is singular.
    """
    nodes, elements, releases = _check_frame(nodes, elements, releases)
    n = nodes.shape[0]
    m = elements.shape[0]
    fixed = np.asarray(fixed_mask, dtype=bool).reshape(n, 3)
    F = np.asarray(loads, dtype=float).reshape(n, 3)
    K = linear_frame_stiffness(nodes, elements, E, A, I, releases)
    hinge = _hinge_nodes(n, elements, releases)
    dropped = np.zeros((n, 3), dtype=bool)
    dropped[:, 2] = hinge & ~fixed[:, 2]
    free = (~fixed & ~dropped).reshape(-1)
    u = np.zeros(3 * n)
    Kff = K[np.ix_(free, free)]
    # a singular system is an error of the caller's model, not something to hide
    cond = np.linalg.cond(Kff)
    if not np.isfinite(cond) or cond > 1e14:
        raise np.linalg.LinAlgError(f"singular linear frame (cond={cond:.3g})")
    u[free] = np.linalg.solve(Kff, F.reshape(-1)[free])
    U = u.reshape(n, 3)

    # recover the rotations of dropped (hinge) nodes from the first incident element
    if dropped[:, 2].any():
        E_ = _per_element(E, m, "E")
        A_ = _per_element(A, m, "A")
        I_ = _per_element(I, m, "I")
        for node in np.nonzero(dropped[:, 2])[0]:
            for e, (i, j) in enumerate(elements):
                if node not in (i, j):
                    continue
                d = nodes[j] - nodes[i]
                L = float(np.hypot(d[0], d[1]))
                c, s = d / L
                t = _rotation(c, s)
                pl = t @ np.concatenate([U[i], U[j]])
                kl = local_frame_stiffness(L, E_[e], A_[e], I_[e])  # unreleased
                # released end(s): zero end moment(s) -> solve for the end rotation(s)
                rel = [d_ for d_, r in ((2, releases[e, 0]), (5, releases[e, 1])) if r]
                keep = [d_ for d_ in range(6) if d_ not in rel]
                phi = -np.linalg.solve(kl[np.ix_(rel, rel)], kl[np.ix_(rel, keep)] @ pl[keep])
                pl[rel] = phi
                U[node, 2] = pl[2] if node == i else pl[5]
                break
    return U


# ---------------------------------------------------------------------------
# Elastica: cantilever with a dead tip force perpendicular to the undeformed axis
# ---------------------------------------------------------------------------
#
# Beam along +x, clamped at s = 0 with theta(0) = 0, tip force (0, -P).
# Bending moment at arc length s (EI = 1, L = 1): theta'(s) = M(s) =
#   (r_tip - r(s)) x (0, -P) = -P (x_tip - x(s)),
# hence theta'' = P cos(theta), with theta(0) = 0 and theta'(1) = 0 (free tip).
# First integral: theta'^2 / 2 = P (sin theta - sin theta_tip).

def _elastica_rhs(P):
    def rhs(s, y):
        th, k, x, w = y
        return [k, P * np.cos(th), np.cos(th), np.sin(th)]

    return rhs


def _elastica_from_tip(P, th_tip):
    """Integrate from the free tip (theta = th_tip, theta' = 0) back to the root."""
    sol = integrate.solve_ivp(
        _elastica_rhs(P),
        (1.0, 0.0),
        [th_tip, 0.0, 0.0, 0.0],
        method="DOP853",
        rtol=1e-12,
        atol=1e-14,
    )
    if not sol.success:  # pragma: no cover - diagnostic
        raise RuntimeError(sol.message)
    return sol.y[:, -1]


def elastica_cantilever_tip(load_param):
    """Exact tip (u/L, w/L, theta_tip) of an inextensible cantilever, PL^2/EI = load_param.

    Shooting on the tip angle: integrate theta'' = P cos(theta) from the free tip
    (theta'(1) = 0) to the root and require theta(0) = 0.  The root position
    then gives the tip displacement.  w and theta are negative (load in -y).
    """
    P = float(load_param)
    if P == 0.0:
        return 0.0, 0.0, 0.0

    def root_angle(th_tip):
        return _elastica_from_tip(P, th_tip)[0]

    # theta_tip lies in (-pi/2, 0) for any finite P > 0
    th_tip = optimize.brentq(root_angle, -np.pi / 2 + 1e-12, -1e-14, xtol=1e-15, rtol=1e-15)
    th0, k0, x0, w0 = _elastica_from_tip(P, th_tip)
    # positions were integrated relative to the tip; the root is at (x0, w0)
    x_tip_rel = -x0  # x_tip - x_root
    w_tip_rel = -w0
    return x_tip_rel - 1.0, w_tip_rel, th_tip


def elastica_cantilever_tip_quadrature(load_param):
    """Independent route: closed-form integrals of the first integral.

    With a = -sin(theta_tip) > 0:
      length 1 = int_{theta_tip}^0 dtheta / sqrt(2P (sin theta + a))
      x_tip    = sqrt(2 a / P)                         (exact antiderivative)
      w_tip    = int_{theta_tip}^0 sin theta dtheta / sqrt(2P (sin theta + a))
    The 1/sqrt singularity at theta_tip is removed by sin theta + a = t^2 ... done
    here with theta = theta_tip + v^2 (dtheta = 2 v dv), which leaves a smooth
    integrand 2 v / sqrt(2P (sin(theta_tip + v^2) - sin theta_tip)).
    """
    P = float(load_param)
    if P == 0.0:
        return 0.0, 0.0, 0.0

    def integrand(v, th_t, g):
        # sin(th_t + v^2) - sin(th_t) = 2 cos(th_t + v^2/2) sin(v^2/2): no cancellation
        th = th_t + v * v
        if v < 1e-6:
            ratio = np.sqrt(2.0)  # v / sqrt(sin(v^2/2)) -> sqrt(2)
        else:
            ratio = v / np.sqrt(np.sin(0.5 * v * v))
        return 2.0 * ratio * g(th) / np.sqrt(4.0 * P * np.cos(th_t + 0.5 * v * v))

    def integral(th_t, g):
        vmax = np.sqrt(-th_t)
        with warnings.catch_warnings():
            # near the bracket ends of the root search the integrand is nearly
            # singular; quad may warn there, the root itself is far from them
            warnings.simplefilter("ignore", integrate.IntegrationWarning)
            val, _ = integrate.quad(integrand, 0.0, vmax, args=(th_t, g), epsabs=1e-14, epsrel=1e-13, limit=200)
        return val

    one = lambda th: 1.0  # noqa: E731
    th_tip = optimize.brentq(lambda t: integral(t, one) - 1.0, -np.pi / 2 + 1e-6, -1e-9, xtol=1e-15, rtol=1e-15)
    a = -np.sin(th_tip)
    x_tip = np.sqrt(2.0 * a / P)
    w_tip = integral(th_tip, np.sin)
    return x_tip - 1.0, w_tip, th_tip


# ---------------------------------------------------------------------------
# End moment
# ---------------------------------------------------------------------------

def end_moment_arc(f, L=1.0, EI=1.0):
    """Exact inextensible cantilever (clamped at x=0, along +x) under a tip moment.

    M = f * 2 pi EI / L.  The beam bends into a circular arc of radius EI/M.
    Returns tip (u, w, theta).
    """
    M = f * 2.0 * np.pi * EI / L
    if M == 0.0:
        return 0.0, 0.0, 0.0
    th = M * L / EI
    R = EI / M
    return R * np.sin(th) - L, R * (1.0 - np.cos(th)), th


def end_moment_polygon(f, n, L=1.0, EI=1.0):
    """Exact equilibrium of n equal co-rotational elements under a tip moment.

    Derivation (element of eqs. 1-19 of the paper): with node rotations
    theta_i = i m/n (m = ML/EI) and every chord at the mean angle of its end
    rotations, alpha_i = (i + 1/2) m/n, each element has local rotations
    theta_1l = -m/(2n), theta_2l = +m/(2n), hence M1 = -M, M2 = +M and
    M1 + M2 = 0: no shear; with the chord length equal to L0 also N = 0.
    Interior nodes are in moment balance, the tip carries +M: equilibrium holds
    exactly, for any EA (no axial strain at all).  The tip position is
      L0 * sum_i exp(i alpha_i) = arc chord * (m/2n) / sin(m/2n),
    i.e. the exact arc's root->tip chord vector scaled by that factor, and the
    tip rotation is exactly m.  Returns tip (u, w, theta) (displacement =
    scaled chord - (L, 0)).
    """
    M = f * 2.0 * np.pi * EI / L
    if M == 0.0:
        return 0.0, 0.0, 0.0
    m = M * L / EI
    u_arc, w_arc, th = end_moment_arc(f, L, EI)
    chord = np.array([u_arc + L, w_arc])
    x = m / (2.0 * n)
    pos = chord * (x / np.sin(x))
    return pos[0] - L, pos[1], m


def end_moment_polygon_nodes(f, n, L=1.0, EI=1.0):
    """Node positions (n+1,2) and rotations (n+1,) of the exact polygon (direct sum)."""
    M = f * 2.0 * np.pi * EI / L
    m = M * L / EI
    L0 = L / n
    alpha = (np.arange(n) + 0.5) * m / n
    steps = L0 * np.column_stack([np.cos(alpha), np.sin(alpha)])
    pos = np.vstack([[0.0, 0.0], np.cumsum(steps, axis=0)])
    return pos, np.arange(n + 1) * m / n


# ---------------------------------------------------------------------------
# Exact planar rod through a frame of straight or circular members (shooting)
# ---------------------------------------------------------------------------
#
# The continuum limit of the co-rotational beam: an extensible, shear-rigid rod
# (Kirchhoff's rod with axial strain; Antman, "Nonlinear Problems of
# Elasticity", ch. 4). Along the reference arc length s of a chain of straight
# or circular members joined rigidly (kinks keep their angle), with
#   phi = phi0(s) + theta           tangent angle (phi0: the reference angle,
#                                   phi0 + kappa0 s on a member of curvature kappa0)
#   n                               force the part ahead of s exerts on the part
#                                   behind (constant between point loads; it
#                                   drops by F_j where a dead load F_j acts)
#   N = n . (cos phi, sin phi),   eps = N / EA          axial force and strain
#   x' = (1 + eps) cos phi,  y' = (1 + eps) sin phi
#   theta' = m / EI,  m' = -(x' n_y - y' n_x)            moment balance
# the boundary value problem between two supports is solved by shooting: three
# unknowns at the first support (theta or m, and n), three conditions at the
# second (its position, and m = 0 for a hinge or theta = 0 for a clamp).
# EA = inf is the inextensible elastica. Critical points are where the
# shooting Jacobian d(end conditions)/dz at fixed load is singular (a nontrivial
# solution of the linearised problem): found by pseudo-arc-length continuation
# of the shooting equations, refined along a one-parameter cut (Brent) as an
# extremum of the load (limit point) or a root of that determinant while the
# load keeps rising (bifurcation).

class ShootingFrame:
    """Exact rod solution of a polyline frame under one dead point load P * direction.

    vertices : (k+1, 2) member end points, supports at the first and last vertex
    supports : (start, end), each "pinned" or "clamped"
    load_at  : index of the vertex that carries the load (0 < load_at < k)
    direction: unit load direction, e.g. (0, -1)
    """

    def __init__(self, vertices, supports, EI, EA, load_at, direction=(0.0, -1.0)):
        v = np.asarray(vertices, float)
        d = np.diff(v, axis=0)
        members = [(L, phi, 0.0) for L, phi in zip(np.hypot(d[:, 0], d[:, 1]),
                                                   np.arctan2(d[:, 1], d[:, 0]))]
        self._setup(members, v[0], v[-1], supports, EI, EA, load_at, direction)

    @classmethod
    def circular_arch(cls, R, half_angle, supports, EI, EA, direction=(0.0, -1.0)):
        """Circular arch of radius R about the origin, crown (0, R), spanning the angles
        pi/2 +- half_angle [rad], loaded at the crown; supports (left, right)."""
        a = float(half_angle)
        ends = R * np.array([[np.cos(np.pi / 2 + a), np.sin(np.pi / 2 + a)],
                             [np.cos(np.pi / 2 - a), np.sin(np.pi / 2 - a)]])
        # left to right over the crown: the tangent angle falls from +a to -a
        members = [(R * a, a, -1.0 / R), (R * a, 0.0, -1.0 / R)]
        self = cls.__new__(cls)
        self._setup(members, ends[0], ends[1], supports, EI, EA, 1, direction)
        return self

    def _setup(self, members, start, end, supports, EI, EA, load_at, direction):
        self.lengths = np.array([m[0] for m in members])
        self.phi0 = np.array([m[1] for m in members])
        self.kappa0 = np.array([m[2] for m in members])
        self.start, self.end = supports
        for s in supports:
            if s not in ("pinned", "clamped"):
                raise ValueError(f"support must be pinned or clamped, got {s!r}")
        self.x0, self.xend = np.asarray(start, float), np.asarray(end, float)
        self.EI, self.EA = float(EI), float(EA)
        self.load_at = int(load_at)
        self.direction = np.asarray(direction, float)
        self.rtol = 1e-12

    def _rhs(self, phi0, kappa0, n, dn):
        """State (x, y, theta, m) and its sensitivities S = d state / d(z, P), 4 x 4.

        dn (2 x 4) is d n / d(z, P) on this member; S' = f_y S + f_n dn.
        """
        EI = self.EI
        inv_ea = 0.0 if np.isinf(self.EA) else 1.0 / self.EA

        def rhs(s, y):
            th, m = y[2], y[3]
            S = y[4:].reshape(4, 4)
            c, sn = np.cos(phi0 + kappa0 * s + th), np.sin(phi0 + kappa0 * s + th)
            stretch = 1.0 + (n[0] * c + n[1] * sn) * inv_ea
            dx, dy = stretch * c, stretch * sn
            # derivatives of (dx, dy) by theta and by n
            dN_dth = -n[0] * sn + n[1] * c
            dx_dth = dN_dth * inv_ea * c - stretch * sn
            dy_dth = dN_dth * inv_ea * sn + stretch * c
            dx_dn = inv_ea * c * np.array([c, sn])
            dy_dn = inv_ea * sn * np.array([c, sn])
            fy = np.zeros((4, 4))
            fy[0, 2], fy[1, 2] = dx_dth, dy_dth
            fy[2, 3] = 1.0 / EI
            fy[3, 2] = -(dx_dth * n[1] - dy_dth * n[0])
            fn = np.zeros((4, 2))
            fn[0], fn[1] = dx_dn, dy_dn
            fn[3, 0] = -dx_dn[0] * n[1] + dy_dn[0] * n[0] + dy
            fn[3, 1] = -dx_dn[1] * n[1] - dx + dy_dn[1] * n[0]
            dS = fy @ S + fn @ dn
            return np.r_[dx, dy, m / EI, -(dx * n[1] - dy * n[0]), dS.ravel()]

        return rhs

    def integrate(self, z, P, record=False):
        """Shoot from the first support. z = (theta_0 or m_0, n0x, n0y).

        Returns the end state (x, y, theta, m) and its sensitivity d/d(z, P)
        (4 x 4), or with ``record`` the vertex states (k+1, 4).
        """
        first = float(z[0])
        k0 = 2 if self.start == "pinned" else 3
        y = np.zeros(20)
        y[:2] = self.x0
        y[k0] = first
        y[4 + 4 * k0 + 0] = 1.0  # d(theta_0 or m_0)/dz0
        n = np.array([z[1], z[2]], float)
        dn = np.array([[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]])
        states = [y[:4].copy()]
        total = float(np.sum(self.lengths))
        for j, (L, phi0, kappa0) in enumerate(zip(self.lengths, self.phi0, self.kappa0)):
            if j == self.load_at:
                n = n - P * self.direction  # the load acts on the part behind
                dn = dn.copy()
                dn[:, 3] = -self.direction
            # a Newton iterate far off (|n| L^2/EI > 1e4: > 30 buckling half-waves) would
            # make the integrator crawl; it is a failed iterate, not a state to integrate
            if np.hypot(*n) * total**2 / self.EI > 1e4 or not np.all(np.isfinite(y)):
                raise RuntimeError("shooting iterate far off the path")
            sol = integrate.solve_ivp(self._rhs(phi0, kappa0, n, dn), (0.0, L), y, method="DOP853",
                                      rtol=self.rtol, atol=self.rtol * max(1.0, L))
            if not sol.success:  # pragma: no cover - diagnostic
                raise RuntimeError(sol.message)
            y = sol.y[:, -1]
            states.append(y[:4].copy())
        return np.array(states) if record else (y[:4], y[4:].reshape(4, 4))

    def residual(self, z, P, jacobian=False):
        """End conditions (position, and m = 0 at a hinge or theta = 0 at a clamp);
        with ``jacobian`` also their derivative by (z, P), 3 x 4."""
        (x, y, th, m), S = self.integrate(z, P)
        k = 3 if self.end == "pinned" else 2
        r = np.array([x - self.xend[0], y - self.xend[1], (m, th)[k == 2]])
        return (r, S[[0, 1, k]]) if jacobian else r

    def _jacobian(self, w):
        return self.residual(w[:3], w[3], jacobian=True)[1]

    def solve(self, P, z=None):
        """Shooting unknowns z (3,) of the equilibrium at load P (Newton from ``z``,
        default the unloaded state)."""
        z0 = np.zeros(3) if z is None else np.asarray(z, float)
        return self._newton(np.r_[z0, P], 3, P)[:3]

    def _newton(self, w, fixed, value, tol=1e-9, max_iter=30):
        """Solve residual = 0 with component ``fixed`` of w = (z, P) held at ``value``."""
        w = np.array(w, float)
        w[fixed] = value
        free = [i for i in range(4) if i != fixed]
        scale = 1.0 + np.abs(w)
        for _ in range(max_iter):
            r, J = self.residual(w[:3], w[3], jacobian=True)
            if self._relative(r) < 1e-12:  # at the integrator's floor already
                return w
            dw = np.linalg.solve(J[:, free], -r)
            w[free] += dw
            if np.max(np.abs(dw) / scale[free]) < tol:
                return w
        raise RuntimeError("shooting Newton did not converge")

    def _relative(self, r):
        """Size of the end-condition residual: positions per rod length, the last
        condition per EI/length (moment at a hinge) or in radians (clamp)."""
        total = float(np.sum(self.lengths))
        last = self.EI / total if self.end == "pinned" else 1.0
        return max(abs(r[0]) / total, abs(r[1]) / total, abs(r[2]) / last)

    def trace(self, z0, dP, P_stop, P_min=-np.inf, max_steps=400, rtol=1e-9):
        """Pseudo-arc-length path from the unloaded state (z0 solves P = 0).

        The path is traced with ODE tolerance ``rtol`` (its points only bracket
        the limit points; :meth:`limit_points` refines them at 1e-12), chord
        Newton (one Jacobian per step) and a step that grows while the corrector
        converges fast. Returns the path points (steps, 4): (z, P). Stops when P
        leaves [P_min, P_stop] or after max_steps.
        """
        fine, self.rtol = self.rtol, rtol
        try:
            w = self._newton(np.r_[z0, 0.0], 3, 0.0)
            path = [w.copy()]
            # scale of each unknown: its change over the first load step
            w1 = self._newton(w, 3, dP)
            scale = np.maximum(np.abs(w1 - w), 1e-300)
            t = (w1 - w) / scale
            t /= np.linalg.norm(t)
            ds = 1.0
            while len(path) < max_steps:
                try:
                    wn, its = self._corrector(w + ds * t * scale, w, t, scale, ds)
                except (RuntimeError, np.linalg.LinAlgError):
                    ds *= 0.5
                    if ds < 1e-4:
                        raise
                    continue
                tn = (wn - w) / scale
                tn /= np.linalg.norm(tn)
                if tn @ t < 0.5:  # too sharp a turn: the step was too long
                    ds *= 0.5
                    if ds < 1e-4:
                        raise RuntimeError("the traced path turns too sharply")
                    continue
                w, t = wn, tn
                path.append(w.copy())
                if its <= 3:
                    ds = min(2.0 * ds, 8.0)
                if not (P_min <= w[3] <= P_stop):
                    break
            return np.array(path)
        finally:
            self.rtol = fine

    def _corrector(self, w, w_prev, t, scale, ds):
        """Chord Newton on (residual, (w - w_prev)/scale . t = ds); returns (w, iterations)."""
        w = np.array(w, float)
        J = np.vstack([self._jacobian(w), t / scale])
        for it in range(1, 16):
            r = np.r_[self.residual(w[:3], w[3]), t @ ((w - w_prev) / scale) - ds]
            dw = np.linalg.solve(J, -r)
            w += dw
            if np.max(np.abs(dw) / scale) < 1e-7:
                return w, it
        raise RuntimeError("arc-length corrector did not converge")

    def limit_points(self, path):
        """The load's extrema along a traced path, refined: list of (P, w)."""
        return [(P, w) for kind, P, w in self.critical_points(path) if kind == "limit"]

    def critical_points(self, path):
        """Critical points along a traced path, refined: list of (kind, P, w), kind
        "limit" (the load has an extremum) or "bifurcation" (the shooting Jacobian is
        singular while the load keeps rising)."""
        out = []
        P = path[:, 3]
        det = [np.linalg.det(self._jacobian(w)[:, :3]) for w in path]

        def extremum(i):
            return 0 < i < len(P) - 1 and (P[i] - P[i - 1]) * (P[i + 1] - P[i]) < 0

        for i in range(1, len(path) - 1):
            if extremum(i):
                P_c, w = self._refine(path[i - 1:i + 2], maximum=P[i] > P[i - 1])
                out.append(("limit", P_c, w))
            elif det[i] * det[i + 1] < 0 and not extremum(i + 1):
                P_c, w = self._bifurcation(path[i], path[i + 1])
                out.append(("bifurcation", P_c, w))
        return out

    def _bifurcation(self, a, b):
        """Root of det(d r / d z) between path points a and b, the load rising through it.

        On the primary path the determinant is a smooth function of the load; near
        its root the fixed-load Newton is singular along the mode (round-off is
        amplified onto the secondary branch), so the determinant is sampled at 9
        Chebyshev points of [P_a, P_b], skipping any where Newton fails, and the
        root is that of the interpolating polynomial (its change from 7 points is
        the reported error estimate ``self.last_bifurcation_error``). The state
        returned is interpolated between the samples."""
        def on_primary(P):
            # start from the chord between a and b: O(step^2) from the primary path
            t = (P - a[3]) / (b[3] - a[3])
            return self._newton(a + t * (b - a), 3, P)

        k = np.arange(9)
        nodes = 0.5 * (a[3] + b[3]) - 0.5 * (b[3] - a[3]) * np.cos((2 * k + 1) * np.pi / 18)
        Ps, dets, states = [], [], []
        for P in nodes:
            try:
                w = on_primary(P)
                dets.append(np.linalg.det(self._jacobian(w)[:, :3]))
                Ps.append(P)
                states.append(w)
            except (RuntimeError, np.linalg.LinAlgError):
                continue
        if len(Ps) < 6:
            raise RuntimeError("bifurcation: too few primary-path samples")

        def root(n):
            idx = np.linspace(0, len(Ps) - 1, n).round().astype(int)
            fit = np.polynomial.Polynomial.fit(np.take(Ps, idx), np.take(dets, idx), n - 1)
            r = [x.real for x in fit.roots() if abs(x.imag) < 1e-12
                 and min(a[3], b[3]) <= x.real <= max(a[3], b[3])]
            if len(r) != 1:
                raise RuntimeError("bifurcation: no single root of the determinant")
            return r[0]

        P = root(len(Ps))
        self.last_bifurcation_error = abs(P - root(len(Ps) - 2))
        # the state there (singular: not solvable at P itself), interpolated
        states = np.array(states)
        return P, np.array([np.interp(P, Ps, states[:, j]) for j in range(4)])

    def _refine(self, three, maximum):
        """Extremum of P along the cut w[k] = c, k the unknown that moves most there."""
        span = three[2] - three[0]
        scale = 1.0 + np.abs(three[1])
        k = int(np.argmax(np.abs(span[:3]) / scale[:3]))
        guess = {"w": three[1].copy()}

        def load(c):
            w = self._newton(guess["w"], k, c)
            guess["w"] = w
            return -w[3] if maximum else w[3]

        a, b = sorted((three[0][k], three[2][k]))
        res = optimize.minimize_scalar(load, bounds=(a, b), method="bounded",
                                       options={"xatol": 1e-10 * max(1.0, abs(b))})
        w = self._newton(guess["w"], k, res.x)
        return w[3], w
