"""Frictionless contact of a finger with rigid bodies (finray_rs.contact).

References are computed another way than the contact solve: global force and moment balance
from the internal forces (numpy), the circle's distance in numpy, the linear compliance of a
plain load-control solve, the strain energy against the work of the moving body, and a rigid
rotation of the whole scene.
"""

import numpy as np
import pytest

import finray_rs as fr
from finray_rs.contact import (
    Box,
    Circle,
    Ellipse,
    HalfPlane,
    Polygon,
    Surface,
    contact_surface,
    solve_contact,
)
from finray_rs.errors import ContactError, FinrayError, ModelError
from finray_rs.selfcontact import SelfContactError, first_self_contact


def press(finger, radius, k, travel, steps=5, **options):
    """SCENES §4 press-cylinder: a cylinder touching the contact side's skin at the height of
    Ck, moving along +x."""
    y = finger.nodes[finger.node(k), 1]
    cyl = Circle(radius, x=-0.0005 - radius, y=y, motion=(1.0, 0.0))
    return cyl, solve_contact(finger, [cyl], travel=travel, steps=steps, **options)


@pytest.fixture(scope="module")
def pressed():
    finger = fr.FinRay(elems_per_segment=4)
    cyl, sol = press(finger, 0.020, 3, 0.020, steps=4)
    return finger, cyl, sol


def test_every_state_balances_the_contact_forces_against_the_reactions(pressed):
    finger, cyl, sol = pressed
    model = finger.model
    free = ~model.description()["supports"]
    for k in range(len(sol)):
        u = sol.displacements[k]
        fint = model.internal_force(u)
        # consistent nodal contact loads are internal to the solve; the free-dof residual is
        # checked through the global resultant: supports + body forces must cancel
        reaction = np.where(free, 0.0, fint)
        f_body = sol.force()[k]
        assert np.allclose(reaction[:, :2].sum(axis=0) + f_body, 0.0, atol=1e-7 * max(1.0, np.abs(f_body).max()))
        # moment about the origin: support moments and forces plus contact forces at their points
        x = sol.positions[k]
        m_support = reaction[:, 2].sum() + np.sum(x[:, 0] * reaction[:, 1] - x[:, 1] * reaction[:, 0])
        m_contact = sum(p.force * (p.position[0] * p.normal[1] - p.position[1] * p.normal[0]) for p in sol.points(k))
        assert abs(m_support + m_contact) <= 1e-7 * max(1.0, abs(m_contact)) + 1e-12
        assert sol.residuals[k] <= 1e-8


def test_contact_points_lie_on_the_cylinder_with_its_normal(pressed):
    finger, cyl, sol = pressed
    for k in range(1, len(sol)):
        cx, cy, _ = cyl.pose(sol.travel[k])
        pts = sol.points(k)
        assert pts, f"no contact at travel {sol.travel[k]}"
        for p in pts:
            d = np.asarray(p.position) - (cx, cy)
            assert abs(np.linalg.norm(d) - cyl.radius) <= 1e-9 * 0.1
            assert np.allclose(p.normal, d / np.linalg.norm(d), atol=1e-12)
            assert p.force >= 0.0
        # no surface node's skin point inside the cylinder (numpy: node position + h/2 along
        # the node's rotated outer normal, the contact side faces -x)
        surf = contact_surface(finger)
        nodes = np.unique(finger.elements[surf.elements])
        u = sol.displacements[k]
        x = finger.nodes[nodes] + u[nodes, :2]
        th = u[nodes, 2]
        skin = x + 0.0005 * np.column_stack([-np.cos(th), -np.sin(th)])
        gap = np.linalg.norm(skin - (cx, cy), axis=1) - cyl.radius
        assert gap.min() >= -1e-9 * 0.1
        assert sol.penetrations[k] <= 1e-6  # skin_tol: 1e-3 of the 1 mm skin


def test_small_travel_force_is_the_linear_compliance_of_the_junction():
    """A cylinder centred at C2's height touches C2's skin point: for a small travel the force
    is travel / compliance, the compliance from a plain load-control solve."""
    finger = fr.FinRay(elems_per_segment=4)
    _, sol = press(finger, 0.010, 2, 1e-5, steps=2)
    f = 1e-4
    ux = finger.solve(2, f).displacements[finger.node(2), 0]
    want = 1e-5 * f / ux
    fx, fy = sol.force()[-1]
    assert fx == pytest.approx(want, rel=2e-3)
    assert abs(fy) < 1e-2 * fx
    # one contact point, at the foot of the skin on the cylinder: beside C2 by about
    # (R + h/2) θ, θ the rotation of C2 (the skin turns under the load)
    (p,) = sol.points(len(sol) - 1)
    theta = sol.displacements[-1][finger.node(2), 2]
    assert abs(p.s - finger.nodes[finger.node(2), 1]) <= 2 * (0.010 + 0.0005) * abs(theta) + 1e-12


def test_work_of_the_body_equals_the_strain_energy():
    finger = fr.FinRay(elems_per_segment=4)
    _, sol = press(finger, 0.020, 2, 0.008, steps=40)
    fx = sol.force()[:, 0]
    work = np.trapezoid(fx, sol.travel) if hasattr(np, "trapezoid") else np.trapz(fx, sol.travel)
    energy = finger.model.element_energy(sol.displacements[-1]).sum()
    assert work == pytest.approx(energy, rel=2e-3)


def test_rotating_the_whole_scene_rotates_the_forces():
    finger = fr.FinRay(elems_per_segment=3)
    y = finger.nodes[finger.node(2), 1]
    base = Circle(0.015, x=-0.0005 - 0.015, y=y, motion=(1.0, 0.0))
    sol = solve_contact(finger, [base], travel=0.006, steps=3)
    a = 0.7
    rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    d = finger.model.description()
    d["nodes"] = finger.nodes @ rot.T
    turned = fr.Model(**d)
    c = rot @ (base.x, base.y)
    m = rot @ (1.0, 0.0)
    body = Circle(0.015, x=c[0], y=c[1], angle=a, motion=(m[0], m[1]))
    sol_r = solve_contact(turned, [body], travel=0.006, steps=3, surface=contact_surface(finger))
    assert np.allclose(sol_r.force(), sol.force() @ rot.T, atol=1e-9)
    assert np.allclose(sol_r.displacements[-1][:, 2], sol.displacements[-1][:, 2], atol=1e-9)


def test_a_body_overlapping_the_finger_at_the_start_is_a_contact_error():
    finger = fr.FinRay(elems_per_segment=2)
    y = finger.nodes[finger.node(2), 1]
    with pytest.raises(ContactError, match="overlaps the skin of element") as e:
        solve_contact(finger, [Circle(0.01, x=-0.005, y=y)], travel=0.001)
    assert isinstance(e.value, FinrayError)


def test_a_body_that_never_touches_gives_zero_force_and_no_error():
    finger = fr.FinRay(elems_per_segment=2)
    sol = solve_contact(finger, [Box(0.01, 0.01, 0.002, x=-0.05, y=0.03, motion=(0.0, 1.0))], travel=0.02, steps=4)
    assert np.all(sol.force() == 0.0)
    assert np.all(sol.displacements == 0.0)
    assert all(not sol.points(k) for k in range(len(sol)))


@pytest.mark.parametrize(
    "body, message",
    [
        (Circle(0.0, x=-1.0), "radius"),
        (Circle(float("nan"), x=-1.0), "radius"),
        (Ellipse(0.01, -1.0, x=-1.0), "semi-axis"),
        (Box(0.01, 0.01, 0.006, x=-1.0), "fillet"),
        (Polygon([[0, 0], [1, 1], [1, 0], [0, 1]], x=-3.0), "intersects itself"),
        (Circle(0.01, x=float("nan")), "pose"),
        (Circle(0.01, x=-1.0, friction=-0.1), "friction"),
    ],
)
def test_bad_bodies_are_model_errors(body, message):
    finger = fr.FinRay(elems_per_segment=2)
    with pytest.raises(ModelError, match=message):
        solve_contact(finger, [body], travel=0.001)


def test_a_plain_model_needs_a_surface():
    finger = fr.FinRay(elems_per_segment=2)
    with pytest.raises(ModelError, match="surface"):
        solve_contact(finger.model, [HalfPlane(y=-1.0)], travel=0.001)
    s = contact_surface(finger)
    sol = solve_contact(finger.model, [HalfPlane(y=-1.0)], travel=0.001, surface=Surface(s.elements, s.side, s.offset))
    assert len(sol) == 11


def test_a_coarse_step_that_jumps_onto_a_folded_state_is_cut_not_returned():
    """The default finger at 8 elements per segment pressed at C3 by a 10 mm cylinder: with
    5 mm steps a converged step lands on a state whose contact side has passed through a rib
    (found so before the check existed); the check cuts that step, and the path agrees with
    the one taken in 1 mm steps."""
    finger = fr.FinRay(elems_per_segment=8)
    _, coarse = press(finger, 0.010, 3, 0.025, steps=5)
    _, fine = press(finger, 0.010, 3, 0.025, steps=25)
    assert first_self_contact(finger, coarse.displacements) is None
    # the same path: the skin points sit where the steps put them, within skin_tol (1 µm)
    assert np.allclose(coarse.force()[-1], fine.force()[-1], rtol=0, atol=1e-4)


def test_self_contact_is_found_independently_of_the_solver():
    """first_self_contact on a hand-made state: the contact side pushed 30 mm into the finger
    crosses the ribs."""
    finger = fr.FinRay(elems_per_segment=2)
    u = np.zeros((len(finger.nodes), 3))
    on_side = np.abs(finger.nodes[:, 0]) < 1e-12
    u[on_side & (finger.nodes[:, 1] > 0.01) & (finger.nodes[:, 1] < 0.06), 0] = 0.030
    hit = first_self_contact(finger, u[None])
    assert hit is not None and hit.kind == "members"
    assert first_self_contact(finger, np.zeros_like(u)[None]) is None
    below = np.zeros_like(u)
    below[finger.node(1), 1] = -0.02
    assert first_self_contact(finger, below[None]).kind == "below-base"


def test_a_frictionless_free_object_slides_to_the_fingers_most_compliant_height():
    """Two default fingers (8 el/seg, opening 25 mm) close 20 mm on a free frictionless
    10 mm cylinder placed at C2's height. Frictionless, the object is in neutral equilibrium
    along the parallel skins until it carries force; then it slides to where the skin's foot
    is most compliant (Maxwell: the horizontal force on the object is ½λ²·dc/dy, c the
    horizontal compliance of the skin at the contact height), ~9.7 mm above C2, and stays
    there (a maximum of c is stable), not expelled. References: c(y) from plain load-control
    solves of one finger (its vertex by a parabola through the three largest nodal values),
    the object's force and moment balance from the returned contact forces (numpy), and the
    same closing in twice as many steps."""
    from finray_rs.grasp import Gripper, grasp

    finger = fr.FinRay(elems_per_segment=8)
    g = Gripper(finger, opening=0.025)
    obj = Circle(0.010, y=0.0288, free=True)
    closed = grasp(g, obj, travel=0.020, steps=20)
    sol = closed.solution
    assert closed.travel[-1] == pytest.approx(0.020, abs=1e-15)
    # the object's balance: no load, so the contact forces on it cancel, and each passes
    # through its centre (frictionless circle)
    for k in range(len(sol)):
        pts = sol.points(k)
        f = sum((p.force_vector for p in pts), np.zeros(2))
        scale = max(1e-6, closed.squeeze[k])
        assert np.allclose(f, 0.0, atol=1e-8 * scale)
        c = sol.poses[k, 0, :2]
        m = sum((p.position[0] - c[0]) * p.force_vector[1] - (p.position[1] - c[1]) * p.force_vector[0] for p in pts)
        assert abs(m) <= 1e-9 * scale * 0.01
        assert sol.residuals[k] <= 1e-8
    # each finger: supports and contact forces cancel (internal forces in numpy)
    free = ~g.model.description()["supports"]
    for k in (len(sol) // 2, len(sol) - 1):
        support = np.where(free, 0.0, g.model.internal_force(sol.displacements[k]))
        for finger_id, nodes in ((0, slice(0, g.n_right)), (1, slice(g.n_right, None))):
            fc = sum((p.force_vector for p in sol.points(k) if g.finger_of(p.element) == finger_id), np.zeros(2))
            assert np.allclose(support[nodes, :2].sum(axis=0) + fc, 0.0, atol=1e-7 * np.abs(fc).max())
    # the compliance maximum of the contact side from plain load-control solves
    n = len(finger.nodes)
    side = np.flatnonzero(np.abs(finger.nodes[:, 0]) < 1e-12)
    side = side[np.argsort(finger.nodes[side, 1])]
    comp = []
    for j in side:
        loads = np.zeros((n, 3))
        loads[j, 0] = 1e-4
        u = finger.model.solve(loads, increments=1).displacements
        comp.append((u[-1] if u.ndim == 3 else u)[j, 0] / 1e-4)
    i = int(np.argmax(comp))
    a, b, _ = np.polyfit(finger.nodes[side[i - 1:i + 2], 1], comp[i - 1:i + 2], 2)
    y_max = -b / (2 * a)
    first = int(np.flatnonzero(closed.squeeze > 0)[0])
    assert closed.squeeze[first] < 0.05 * closed.squeeze[-1]
    assert abs(closed.pose[first, 1] - y_max) <= 2e-4
    assert np.all(np.abs(closed.pose[first:, 1] - y_max) <= 1e-3)
    assert np.all(np.diff(closed.squeeze[first:]) > 0)
    # the same squeeze and pose with twice the steps (closest-point contact: no path
    # dependence from skin-point placement)
    # (compared at the travels that are states of both paths: every station of the coarse
    # one is a station of the fine one; a sub-step of a cut step need not be)
    fine = grasp(g, obj, travel=0.020, steps=40)
    common = 0
    for k, t in enumerate(closed.travel):
        j = int(np.argmin(np.abs(fine.travel - t)))
        if abs(fine.travel[j] - t) > 1e-15:
            assert abs(t / 0.001 - round(t / 0.001)) > 1e-9, t  # a coarse station is a fine one
            continue
        common += 1
        assert abs(fine.squeeze[j] - closed.squeeze[k]) <= 1e-9 * max(1.0, closed.squeeze[k])
        assert abs(fine.pose[j, 1] - closed.pose[k, 1]) <= 1e-9
    assert common >= 21
