"""Coulomb friction against independent references: a hanging column whose tip rests on a
table that is first raised (normal force) and then moved sideways (friction).

While the tip sticks it moves with the table and the friction force bends the column; once
|T| reaches μN it slides, the ratio exactly μ, and the column's state freezes. The reference
for the sticking states is a plain load-control solve of the same column under the contact
forces as point loads: its tip must land where the table carried it.
"""

import numpy as np
import pytest

import finray_rs as fr
from finray_rs.contact import HalfPlane, Surface, solve_contact

N_EL, L, E, B, H = 20, 0.1, 2e9, 0.01, 0.002
MU = 0.3


@pytest.fixture(scope="module")
def column():
    nodes = np.c_[np.zeros(N_EL + 1), np.linspace(L, 0.0, N_EL + 1)]
    elems = np.c_[np.arange(N_EL), np.arange(1, N_EL + 1)]
    model = fr.Model(nodes, elems, E=E, A=B * H, I=B * H**3 / 12, supports={0: "clamped"})
    surface = Surface(np.array([N_EL - 1]), np.array([1.0]), np.array([0.0]))
    raise_by = 2e-6
    up = solve_contact(model, [HalfPlane(y=-1e-12, friction=MU, motion=(0, 1))], surface=surface,
                       travel=raise_by, steps=2)
    n0 = up.points(len(up) - 1)[0].force
    k_bend = 3 * E * (B * H**3 / 12) / L**3
    table = HalfPlane(y=-1e-12 + raise_by, friction=MU, motion=(1, 0))
    slide = solve_contact(model, [table], surface=surface, travel=3 * MU * n0 / k_bend, steps=30, start=up)
    return model, up, slide


def test_raising_the_table_compresses_the_column_axially(column):
    _, up, _ = column
    n = up.points(len(up) - 1)[0].force
    assert n == pytest.approx(E * B * H / L * 2e-6, rel=1e-5)


def test_the_tip_sticks_then_slides_at_exactly_mu(column):
    model, _, slide = column
    stuck = slid = 0
    for k in range(1, len(slide)):
        (p,) = slide.points(k)
        tip = slide.displacements[k][N_EL]
        ratio = abs(p.tangential_force) / p.force
        if p.sticking:
            stuck += 1
            assert ratio <= MU * (1 + 1e-12)
            assert tip[0] == pytest.approx(slide.travel[k], abs=1e-12)
        else:
            slid += 1
            assert ratio == pytest.approx(MU, rel=1e-10)
            # the friction force opposes the slip (the table runs ahead along +x)
            assert p.force_vector[0] > 0 and p.slip * p.tangential_force <= 0
    assert stuck >= 3 and slid >= 10
    # once sliding, nothing changes but the table's position
    first = next(k for k in range(1, len(slide)) if not slide.points(k)[0].sticking)
    assert np.allclose(slide.displacements[-1], slide.displacements[first], atol=1e-12)


def test_sticking_states_match_a_load_control_solve_under_the_contact_forces(column):
    model, _, slide = column
    for k in range(1, len(slide)):
        (p,) = slide.points(k)
        if not p.sticking:
            break
        fx, fy = p.force_vector
        loads = np.zeros((N_EL + 1, 3))
        loads[N_EL] = (fx, fy, 0.0)
        ref = model.solve(loads, increments=20)
        assert np.allclose(ref.displacements, slide.displacements[k], atol=1e-9 * L)


def test_large_friction_steps_reach_the_travel_with_the_fine_step_answer():
    """The default finger pressed at C3 by a 20 mm cylinder with μ = 0.5 to 10 mm: 5 steps
    used to stop at 9.6 mm (the friction states cycled); now the sliding points follow the
    foot of the skin on the cylinder, and 5 steps land within the friction path's first-order
    step dependence (|F| of 5 and 20 steps differ from 40 steps by 1.1e-5 and 2.7e-6)."""
    from finray_rs.contact import Circle

    finger = fr.FinRay(elems_per_segment=4)
    y = finger.nodes[finger.node(3), 1]

    def press(steps):
        cyl = Circle(0.020, x=-0.0005 - 0.020, y=y, motion=(1.0, 0.0), friction=0.5)
        return solve_contact(finger, [cyl], travel=0.010, steps=steps)

    coarse, fine, finer = press(5), press(20), press(40)
    assert coarse.travel[-1] == pytest.approx(0.010, abs=1e-15)
    f5, f20, f40 = (np.linalg.norm(s.force()[-1]) for s in (coarse, fine, finer))
    # the step dependence shrinks with the step (first order), and 5 steps are within it
    assert abs(f20 - f40) < abs(f5 - f40) <= 5e-5 * f40
    for s in (coarse, fine):
        for k in range(1, len(s)):
            for p in s.points(k):
                assert p.force >= 0.0 and abs(p.tangential_force) <= 0.5 * p.force * (1 + 1e-9) + 1e-12
