"""Energy balance of a frictional press (issue 11, "How it is proved"): the work of the body's
prescribed motion equals the strain energy stored in the finger plus the energy friction
dissipated, over random scenes (hypothesis).

Each quantity is computed here from the returned arrays, not from the solver's bookkeeping:
the work W = ∫ F·dx by the trapezoid rule over the states (F the force the finger exerts on
the body, x its travel), the strain energy U of the last state from the element energies, and
the dissipation D = Σ_steps Σ_points |t·slip| with each point's friction force t at the end of
the step and its slip along the body in that step. The solver integrates Coulomb's law by
backward Euler, so D (and hence W − U − D) carries an error of about first order in the step
(observed orders 0.75–1: where skin points are re-created along the element the rate is a
little lower). The imbalance must shrink each time the steps are halved, and its Aitken
extrapolation to zero step from 40, 80 and 160 steps must vanish to 2e-4 of the work (the
dissipation itself is 7–14 % of the work in these scenes). A solver whose friction force or
slip were wrong (a sign, a missing dissipation, a stick state that slid) would leave an
imbalance that does not extrapolate to 0.
"""

import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import finray_rs as fr
from finray_rs.contact import Circle, solve_contact


def _trapezoid(y, x):
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(x)))


def imbalance(finger, radius, junction, mu, travel, steps):
    """(W − U − D) / W of a press by a cylinder moving along +x, and D / W."""
    y = float(finger.nodes[finger.node(junction), 1])
    # touching the skin (0.5 mm from the centerline) at travel 0: no kink in F(x) inside a step
    cyl = Circle(radius, x=-0.0005 - radius, y=y, motion=(1.0, 0.0), friction=mu)
    sol = solve_contact(finger, [cyl], travel=travel, steps=steps)
    # the force the finger exerts on the body along the travel, against the travel
    work = _trapezoid(-sol.wrenches[:, 0, 0], sol.travel)
    strain = float(finger.model.element_energy(sol.displacements[-1]).sum())
    dissipated = sum(abs(p.tangential_force * p.slip) for k in range(1, len(sol)) for p in sol.points(k))
    return (work - strain - dissipated) / work, dissipated / work


def test_frictionless_press_stores_all_the_work():
    finger = fr.FinRay(elems_per_segment=4)
    e, d = imbalance(finger, 0.008, 2, 0.0, 0.012, 40)
    assert d == 0.0
    assert abs(e) < 5e-5  # the trapezoid rule's error at 40 steps


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    radius=st.sampled_from([0.006, 0.010, 0.015]),
    junction=st.sampled_from([1, 2, 3]),
    mu=st.sampled_from([0.2, 0.5, 0.8]),
    travel=st.sampled_from([0.006, 0.010]),
)
def test_work_equals_strain_energy_plus_friction_dissipation(radius, junction, mu, travel):
    finger = fr.FinRay(elems_per_segment=4)
    try:
        (e1, _), (e2, _), (e3, d3) = (imbalance(finger, radius, junction, mu, travel, n)
                                      for n in (40, 80, 160))
    except fr.ConvergenceError:  # a documented stop of a friction path: not this property's case
        assume(False)
    # friction dissipates a visible share of the work where points slide
    assert d3 > 0.01
    # the imbalance shrinks with the step ...
    assert abs(e3) < abs(e2) < abs(e1), (e1, e2, e3)
    # ... and extrapolates to zero (Aitken's delta-squared on the three step counts)
    d21, d32 = e2 - e1, e3 - e2
    limit = e3 - d32 * d32 / (d32 - d21)
    assert abs(limit) <= 2e-4, (e1, e2, e3, limit)
