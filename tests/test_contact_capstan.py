"""The capstan: a thin rod wrapped on a fixed rigid cylinder with Coulomb friction, pulled at one
end and held at the other. Once the whole wrap slides, the end tensions are in the ratio
e^{μθ} (θ the wrap angle; Euler–Eytelwein, a closed form for a membrane). A rod of thickness h
differs from the membrane at first order in h/R (its friction acts at the skin, h/2 inside its
centreline, and its tails bend where they leave the cylinder), so the ratio must converge to
e^{μθ} as the rod gets thinner.

The rod is built with the public API only: a plain :class:`finray_rs.Model` whose stress-free
shape is the wrap (an arc of straight elements whose mid-chords lie on the skin radius, so its
skin touches the cylinder at zero pressure) with two straight tangent tails pinned at their
ends, a :class:`finray_rs.contact.Surface` (the inner skin), and a fixed ``Circle(friction=μ)``.
First both ends are pulled apart along the tails with the cylinder frictionless (the rod is
tensioned symmetrically, T_A = T_B); then, from that state, the end B is held and the end A is
pulled on along its tail (``base_motion``): the slip zone spreads from A while the tension at B
stays put, until every contact point slides and T_A/T_B stays at its capstan value.

Measured (θ = π, μ = 0.3, e^{μθ} = 2.56633; 40 elements on the wrap; ratio at 2 mm of pull):

    h/R     T_A/T_B    error
    0.02    2.53954    -1.04 %
    0.01    2.55234    -0.55 %
    0.005   2.55867    -0.30 %

(first order in h/R; 80 wrap elements change the ratio by < 4e-4; the h → 0 Richardson
extrapolation 2 r(h/2) − r(h) is 2.56501, −0.05 %.)
"""

import numpy as np
import pytest

import finray_rs as fr
from finray_rs.contact import Circle, Surface, solve_contact

R, L_TAIL, E = 1.0, 1.0, 1e9


def capstan(h_over_r: float, mu: float, theta: float, *, n_wrap: int = 40, n_tail: int = 10,
            pre_pull: float = 1e-3, pull: float = 2e-3, steps: int = 20):
    """The wrapped rod (width b = 1 m): (second solve, T_A (k,), T_B (k,)) — the end tensions [N]
    along the tails at each state of the pull."""
    h = h_over_r * R
    dphi = theta / n_wrap
    rho = (R + h / 2) / np.cos(dphi / 2)  # the chords' midpoints on the skin radius R + h/2
    phis = np.pi / 2 + theta / 2 - dphi * np.arange(n_wrap + 1)  # over the top, B (left) to A (right)
    wrap = rho * np.c_[np.cos(phis), np.sin(phis)]
    t_b = np.array([-np.sin(phis[0]), np.cos(phis[0])])  # the tails, tangent at the wrap's ends
    t_a = np.array([np.sin(phis[-1]), -np.cos(phis[-1])])
    s = np.linspace(0.0, L_TAIL, n_tail + 1)[1:]
    nodes = np.vstack([wrap[0] + s[::-1, None] * t_b, wrap, wrap[-1] + s[:, None] * t_a])
    n = len(nodes)
    a, b = n - 1, 0
    model = fr.Model(nodes, np.c_[np.arange(n - 1), np.arange(1, n)], E=E, A=h, I=h**3 / 12,
                     supports={b: "pinned", a: "pinned"})
    # the skin facing the cylinder: right of the B-to-A direction
    surface = Surface(np.arange(n - 1), -np.ones(n - 1), np.full(n - 1, h / 2))
    pull_a = [(a, 0, t_a[0]), (a, 1, t_a[1])]
    pre = solve_contact(model, [Circle(R)], surface=surface, travel=pre_pull, steps=5,
                        base_motion=pull_a + [(b, 0, t_b[0]), (b, 1, t_b[1])])
    sol = solve_contact(model, [Circle(R, friction=mu)], surface=surface, travel=pull, steps=steps,
                        start=pre, base_motion=pull_a)
    # the supports pull on the rod's ends outward along the tails: the tensions
    t_end_a = sol.reactions[:, a, :2] @ t_a
    t_end_b = sol.reactions[:, b, :2] @ t_b
    return sol, t_end_a, t_end_b


@pytest.fixture(scope="module")
def thinning():
    mu, theta = 0.3, np.pi
    return mu, theta, {hr: capstan(hr, mu, theta) for hr in (0.02, 0.01, 0.005)}


def test_the_end_tensions_tend_to_the_capstan_ratio_as_the_rod_thins(thinning):
    mu, theta, runs = thinning
    exact = np.exp(mu * theta)
    errors = {}
    for hr, (sol, ta, tb) in runs.items():
        pts = sol.points(len(sol) - 1)
        assert len(pts) >= 30 and not any(p.sticking for p in pts)  # the whole wrap slides
        errors[hr] = ta[-1] / tb[-1] / exact - 1
        # a first-order error in h/R, from below (measured −0.52 … −0.60 h/R)
        assert -0.7 * hr < errors[hr] < 0, (hr, errors[hr])
    # it halves with h: converging to e^{μθ}, not to some other ratio
    assert 0.45 < errors[0.01] / errors[0.02] < 0.6 and 0.45 < errors[0.005] / errors[0.01] < 0.6, errors
    r1, r2 = (exact * (1 + errors[h]) for h in (0.01, 0.005))
    assert (2 * r2 - r1) / exact - 1 == pytest.approx(0.0, abs=1e-3)


def test_the_slip_spreads_from_the_pulled_end_and_the_held_end_feels_nothing_until_it_arrives(thinning):
    mu, _, runs = thinning
    sol, ta, tb = runs[0.005]
    sticking = [sum(p.sticking for p in sol.points(k)) for k in range(len(sol))]
    partial = [k for k in range(1, len(sol)) if sticking[k] > 0]
    assert len(partial) >= 10 and np.all(np.diff(sticking[:partial[-1] + 2]) <= 0) and sticking[-1] == 0
    # while the wrap sticks near B (≥ 5 points), the tension at B stays the pre-tension
    # (measured within 7e-7), and T_A grows throughout
    held = [k for k in partial if sticking[k] >= 5]
    assert len(held) >= 8 and np.allclose(tb[held], tb[0], rtol=1e-6) and np.all(np.diff(ta) > 0)
    assert tb[-1] > 1.1 * tb[0]  # then B is dragged along
    for k in range(1, len(sol)):
        for p in sol.points(k):
            assert p.force >= 0
            if p.sticking:
                assert abs(p.tangential_force) <= mu * p.force * (1 + 1e-9) + 1e-12
            else:  # slipping: exactly μ, against the slip
                assert abs(p.tangential_force) == pytest.approx(mu * p.force, rel=1e-8)
                assert p.slip * p.tangential_force <= 0


def test_a_quarter_wrap_has_its_own_capstan_ratio():
    mu, theta = 0.5, np.pi / 2
    sol, ta, tb = capstan(0.005, mu, theta, n_wrap=20)
    assert not any(p.sticking for p in sol.points(len(sol) - 1))
    # measured −0.31 % (−0.53 % at h/R = 0.01)
    assert ta[-1] / tb[-1] == pytest.approx(np.exp(mu * theta), rel=5e-3)
