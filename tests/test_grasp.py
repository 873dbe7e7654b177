"""Frictional contact, free bodies and grasping (finray_rs.grasp, finray_rs.contact).

References are computed another way than the contact solve: global force and moment balance
of every finger from its internal forces (numpy), Coulomb's law checked point by point, the
mirror symmetry of the gripper, a solve continued from its midpoint against one in a single
run, and μ → 0 against the frictionless solve.
"""

import numpy as np
import pytest

import finray_rs as fr
from finray_rs.contact import Circle, solve_contact
from finray_rs.errors import ModelError
from finray_rs.errors import ContactError
from finray_rs.grasp import Gripper, grasp, hold_force, required_friction

Y_C2 = 0.0288  # height of C2 of the default finger [m]


@pytest.fixture(scope="module")
def gripper():
    return Gripper(fr.FinRay(elems_per_segment=4), opening=0.025)


@pytest.fixture(scope="module")
def hold(closed):
    return hold_force(closed, max_force=2.0)


@pytest.fixture(scope="module")
def closed(gripper):
    cyl = Circle(0.010, y=Y_C2, friction=0.5, free=True)
    return grasp(gripper, cyl, travel=0.020, steps=20)


def test_every_state_balances_each_finger_and_the_object(gripper, closed):
    sol = closed.solution
    model = gripper.model
    free = ~model.description()["supports"]
    n_r = gripper.n_right
    assert len(sol) > 20 and closed.jaw_force[-1] > 0.3 and closed.squeeze[-1] > 0.3
    for k in range(len(sol)):
        u = sol.displacements[k]
        fint = model.internal_force(u)
        # the free dofs balance (consistent contact loads are internal to the solve, so each
        # finger is checked through its resultant: supports + contact forces on it cancel)
        support = np.where(free, 0.0, fint)
        x = sol.positions[k]
        f_obj = np.zeros(2)
        for finger, nodes in ((0, slice(0, n_r)), (1, slice(n_r, None))):
            pts = [p for p in sol.points(k) if gripper.finger_of(p.element) == finger]
            fc = sum((p.force_vector for p in pts), np.zeros(2))
            f_obj -= fc
            r = support[nodes]
            xs = x[nodes]
            scale = max(1e-3, np.abs(fc).max())
            assert np.allclose(r[:, :2].sum(axis=0) + fc, 0.0, atol=1e-7 * scale)
            m_sup = r[:, 2].sum() + np.sum(xs[:, 0] * r[:, 1] - xs[:, 1] * r[:, 0])
            m_con = sum(p.position[0] * p.force_vector[1] - p.position[1] * p.force_vector[0] for p in pts)
            assert abs(m_sup + m_con) <= 1e-7 * scale * 0.1
        # the free object carries no load while closing: the fingers' forces on it cancel
        assert np.allclose(f_obj, 0.0, atol=1e-7 * max(1e-3, closed.squeeze[k]))
        assert np.allclose(sol.wrenches[k, 0, :2], f_obj, atol=1e-12 + 1e-9 * np.abs(f_obj).max())
        assert sol.residuals[k] <= 1e-8


def test_coulomb_law_holds_at_every_contact_point(closed):
    sol = closed.solution
    mu = closed.obj.friction
    gap_tol = 1e-9 * np.ptp(sol.nodes, axis=0).max() * 2
    for k in range(len(sol)):
        for p in sol.points(k):
            assert p.force >= 0.0
            assert abs(p.gap) <= gap_tol
            assert abs(p.tangential_force) <= mu * p.force * (1 + 1e-9) + 1e-12
            if p.sticking:
                assert abs(p.slip) <= gap_tol
            else:
                # sliding: the force sits on the cone and opposes the slip
                assert abs(abs(p.tangential_force) - mu * p.force) <= 1e-9 * p.force
                assert p.tangential_force * p.slip <= 0.0


def test_the_mirrored_gripper_grasps_symmetrically(gripper, closed):
    sol = closed.solution
    n_r = gripper.n_right
    left = sol.reactions[:, n_r:, 0].sum(axis=1)
    assert np.allclose(left, closed.jaw_force, rtol=1e-7, atol=1e-9)
    left_normal = [sum(p.force for p in sol.points(k) if gripper.finger_of(p.element) == 1) for k in range(len(sol))]
    assert np.allclose(left_normal, closed.squeeze, rtol=1e-7, atol=1e-12)
    assert np.all(np.abs(closed.pose[:, 0]) <= 1e-9)
    assert np.all(np.abs(closed.pose[:, 2]) <= 1e-9)
    # the Fin-Ray wraps: the object is drawn toward the base as the jaws close
    assert closed.pose[-1, 1] < Y_C2 - 5e-4
    assert np.all(np.diff(closed.jaw_force[closed.travel > 0.0045]) > 0)


def test_a_grasp_continued_from_its_midpoint_equals_one_run(gripper, closed):
    cyl = closed.obj
    half = grasp(gripper, cyl, travel=0.010, steps=10)
    x, y, a = half.pose[-1]
    rest = solve_contact(gripper.model, [cyl.moved(x=x, y=y, angle=a)], surface=gripper.surface,
                         travel=0.010, steps=10, base_motion=gripper.base_motion(), start=half.solution,
                         skin_tol=gripper.skin_tol)
    k = int(np.argmin(np.abs(closed.travel - 0.020)))
    assert np.allclose(rest.displacements[-1], closed.solution.displacements[k], atol=1e-9)
    assert abs(rest.poses[-1, 0, 1] - closed.pose[k, 1]) <= 1e-9


def test_hold_force_is_where_every_contact_slides(closed, hold):
    h = hold
    assert h.limit == "slip"
    mu = closed.obj.friction
    # at the onset every contact point slides; the state before it still has a sticking point,
    # and the hold force lies between their pulls
    for p in h.solution.points(h.onset):
        assert abs(p.tangential_force) == pytest.approx(mu * p.force, rel=1e-3)
    before = h.solution.points(h.onset - 1)
    assert any(abs(p.tangential_force) < mu * p.force * (1 - 1e-3) for p in before)
    assert h.solution.travel[h.onset - 1] <= h.force <= h.solution.travel[h.onset]
    # the object balances the pull at every state of the pull path
    assert np.allclose(h.solution.wrenches[:, 0, 1], -h.solution.travel, atol=1e-8)
    assert h.bracket[0] <= h.force <= h.bracket[1] and h.error < 0.01 * h.force
    assert 0.2 < h.force < 2.0
    # less friction holds less
    weaker = grasp(closed.gripper, closed.obj.moved(friction=0.25), travel=0.020, steps=20)
    assert hold_force(weaker, max_force=2.0).force < h.force


def test_vanishing_friction_is_the_frictionless_press():
    finger = fr.FinRay(elems_per_segment=4)
    y = finger.nodes[finger.node(3), 1]

    def press(mu, steps=20):
        cyl = Circle(0.020, x=-0.0005 - 0.020, y=y, motion=(1.0, 0.0), friction=mu)
        return solve_contact(finger, [cyl], travel=0.010, steps=steps)

    a, b = press(0.0), press(1e-9)
    # The frictionless press itself differs by 1.3e-4 between 5 and 20 steps: the skin's
    # contact points are placed to skin_tol (1e-3 of the skin thickness) along a path that
    # depends on the sub-steps, and the tiny friction takes other sub-steps (it cuts steps
    # where a point's friction state changes). That bounds the agreement here.
    f0 = np.linalg.norm(a.force()[-1])
    drift = np.linalg.norm(press(0.0, steps=5).force()[-1] - a.force()[-1]) / f0
    assert drift < 5e-4
    assert np.linalg.norm(a.force()[-1] - b.force()[-1]) <= 5e-4 * f0
    c = press(0.5)
    # friction drags the skin along the cylinder: the force turns toward the fingertip
    assert c.force()[-1][1] > a.force()[-1][1] + 0.1


def test_bad_grasp_input_is_named():
    finger = fr.FinRay(elems_per_segment=2)
    with pytest.raises(ModelError, match="opening"):
        Gripper(finger, opening=0.0)
    with pytest.raises(ModelError, match="free=True"):
        Circle(0.01, load=(0.0, -1.0))
    g = Gripper(finger, opening=0.025)
    fixed = grasp(g, Circle(0.010, y=Y_C2, x=0.0), travel=0.002, steps=2)
    with pytest.raises(ModelError, match="free object"):
        hold_force(fixed)
    with pytest.raises(ModelError, match="base_motion"):
        solve_contact(g.model, [Circle(0.01, y=Y_C2)], surface=g.surface, travel=0.001,
                      base_motion=[(10_000, 0, 1.0)])
    with pytest.raises(ModelError, match="not a supported dof"):
        solve_contact(g.model, [Circle(0.01, y=Y_C2)], surface=g.surface, travel=0.001,
                      base_motion=[(5, 0, 1.0)])
    with pytest.raises(ModelError, match="start"):
        solve_contact(g.model, [Circle(0.01, y=Y_C2)], surface=g.surface, travel=0.001,
                      start=np.zeros((3, 3)))


def test_fingers_that_close_on_each_other_are_named():
    from finray_rs.selfcontact import SelfContactError

    g = Gripper(fr.FinRay(elems_per_segment=2), opening=0.025)
    with pytest.raises(SelfContactError, match="fingers close on each other") as e:
        grasp(g, Circle(0.002, y=Y_C2, friction=0.5, free=True), travel=0.030, steps=10)
    # the path stops before the contact sides' skins meet: 25 mm less their two half-thicknesses
    assert e.value.solution.travel[-1] <= 0.024 + 1e-9


def test_an_object_out_of_reach_gives_zero_squeeze():
    g = Gripper(fr.FinRay(elems_per_segment=2), opening=0.060)
    out = grasp(g, Circle(0.005, y=Y_C2, friction=0.5, free=True), travel=0.010, steps=5)
    assert np.all(np.abs(out.jaw_force) <= 1e-12) and np.all(out.squeeze == 0.0)
    assert np.all(out.contact_length == 0.0)
    assert np.all(out.pose[:, 1] == Y_C2)


def test_grasp_study_ranks_the_designs_as_their_stiffness_does():
    from finray_rs.grasp_study import grasp_study, grasp_study_table

    cases = grasp_study("crossbeams", radii=(0.010,), heights=(0.0288,), quiet=True)
    assert [c.status for c in cases] == ["ok"] * 4
    squeeze = [c.squeeze for c in cases]
    # more ribs, a stiffer finger: a larger squeeze force at the same closing travel
    assert all(b > a for a, b in zip(squeeze, squeeze[1:]))
    for c in cases:
        assert 0 < c.hold < 10 and c.hold_error < 0.01 * c.hold
        assert 0 < c.drawn_in < 0.005
    table = grasp_study_table(cases)
    assert table.count("| ok |") == 4


@pytest.mark.parametrize("weight", [0.2, -0.2])
def test_a_weight_on_the_object_shifts_the_hold_force_by_itself(closed, hold, weight):
    # The grasp slips when the net pull on the object reaches the hold force, so a constant load
    # W toward the fingertips (+y) leaves F − W to pull, and one away from them needs F + W. Not
    # exact: the partial slip before the limit has another history (measured ≈ 0.3 %).
    h = hold_force(closed, max_force=2.0, preload=(0.0, weight))
    assert h.limit == "slip"
    assert h.force == pytest.approx(hold.force - weight, rel=0.01)
    # the object balances weight + pull at every state of the pull path
    assert np.allclose(h.solution.wrenches[:, 0, 1], -(h.solution.travel + weight), atol=1e-8)


def test_a_weight_the_grasp_cannot_carry_holds_nothing(closed, hold):
    h = hold_force(closed, max_force=2.0, preload=(0.0, 1.5 * hold.force))
    assert (h.force, h.limit) == (0.0, "slip")
    with pytest.raises(ModelError, match="preload"):
        hold_force(closed, preload=(0.0, np.nan))


def test_required_friction_brackets_the_friction_of_a_measured_hold(gripper, closed, hold):
    # the hold force measured at μ = 0.5 needs μ = 0.5 to be held: the bisection (each trial a
    # whole grasp at its own μ) must find it to its bracket plus the hold's own step error
    # (dF/dμ ≈ 1.3 N here, so the hold's ± 6e-4 N is ± 5e-4 in μ)
    r = required_friction(gripper, closed.obj, travel=0.020, pull=hold.force, atol=4e-3)
    assert r.bracket[0] <= r.mu <= r.bracket[1] and r.error <= 2e-3
    assert r.mu == pytest.approx(0.5, abs=r.error + 2e-3)
    assert all(held for mu, held in r.trials if mu >= r.bracket[1])
    assert not any(held for mu, held in r.trials if mu <= r.bracket[0])
    with pytest.raises(ContactError, match="not held even"):
        required_friction(gripper, closed.obj, travel=0.020, pull=50.0, mu_max=0.6, atol=0.1)


def test_a_finger_against_a_rigid_jaw():
    # A Fin-Ray closing on a free cylinder against a flat rigid jaw: the jaw does not deform
    # (every node moves with it), the object rests on the jaw's skin, and the whole force
    # path closes: the finger's base and the jaw take equal and opposite x forces.
    from finray_rs.grasp import RigidJaw

    jaw = RigidJaw(height=0.1, thickness=0.002, elements=40)
    g = Gripper(fr.FinRay(elems_per_segment=4), opening=0.024, other=jaw)
    cyl = Circle(0.010, x=0.0015, y=Y_C2, friction=0.5, free=True)  # nearer the finger: it touches first
    closed = grasp(g, cyl, travel=0.016, steps=16)
    sol = closed.solution
    n_r = g.n_right
    jaw_nodes = slice(n_r, None)
    for k in range(len(sol)):
        # rigid: each jaw node moved by travel / 2 toward the object, nothing else
        assert np.allclose(sol.displacements[k, jaw_nodes, 0], 0.5 * sol.travel[k], atol=1e-12)
        assert np.allclose(sol.displacements[k, jaw_nodes, 1:], 0.0, atol=1e-12)
        # the finger's supports and the jaw's balance through the object (it carries no load);
        # the jaw's supports take exactly its contact forces
        r_finger, r_jaw = sol.reactions[k, :n_r, :2].sum(axis=0), sol.reactions[k, jaw_nodes, :2].sum(axis=0)
        scale = max(1e-3, closed.squeeze[k])
        assert np.allclose(r_finger + r_jaw, 0.0, atol=1e-7 * scale)
        on_jaw = [p for p in sol.points(k) if g.finger_of(p.element) == 1]
        assert np.allclose(r_jaw + sum((p.force_vector for p in on_jaw), np.zeros(2)), 0.0, atol=1e-7 * scale)
    last = sol.points(len(sol) - 1)
    on_jaw = [p for p in last if g.finger_of(p.element) == 1]
    assert on_jaw and closed.squeeze[-1] > 0.5
    # the object rests on the jaw's skin: its centre is R + thickness/2 from the jaw's line
    jaw_x = -0.012 + 0.5 * sol.travel[-1]
    assert sol.poses[-1, 0, 0] - jaw_x == pytest.approx(0.010 + 0.001, abs=1e-7)
    for p in last:
        assert abs(p.tangential_force) <= 0.5 * p.force * (1 + 1e-9) + 1e-12
    # the finger alone takes the whole closing: it squeezes harder than one of a mirrored pair
    pair = grasp(Gripper(fr.FinRay(elems_per_segment=4), opening=0.024), Circle(0.010, y=Y_C2, friction=0.5, free=True),
                 travel=0.016, steps=16)
    assert closed.squeeze[-1] > 1.5 * pair.squeeze[-1]
    with pytest.raises(ModelError, match="RigidJaw"):
        Gripper(jaw, opening=0.024)
    with pytest.raises(ModelError, match="thickness"):
        RigidJaw(thickness=-1.0)


def test_a_grasp_study_case_refines_its_mesh_until_its_forces_meet_the_target():
    # the default finger on R = 10 mm at C2, 10 mm of closing, against a target (1e-5) that 2
    # elements per segment misses: refined up to 4, the case reports the 4-element grasp with
    # the Richardson error of the (4, 2) pair, each number as a direct grasp on that mesh gives it
    from finray_rs.grasp_study import grasp_case

    kw = dict(travel=0.010, steps=10)
    plain = grasp_case("crossbeams", "k = 4", {}, 0.010, Y_C2, elems_per_segment=2, target=1e-5, **kw)
    refined = grasp_case("crossbeams", "k = 4", {}, 0.010, Y_C2, elems_per_segment=2, max_elems=4, target=1e-5, **kw)
    f = {e: grasp(Gripper(fr.FinRay(elems_per_segment=e), opening=0.024),
                  Circle(0.010, y=Y_C2, friction=0.5, free=True), **kw).squeeze[-1] for e in (1, 2, 4)}
    assert plain.elems_per_segment == 2
    assert plain.squeeze == pytest.approx(f[2], rel=1e-9)
    assert plain.squeeze_mesh_error == pytest.approx(abs(f[2] - f[1]) / 3, rel=1e-6)
    assert plain.squeeze_mesh_error > 1e-5 * plain.squeeze  # the premise: 2 el/seg misses the target
    assert refined.elems_per_segment == 4 and refined.status == "ok"
    assert refined.squeeze == pytest.approx(f[4], rel=1e-9)
    assert refined.squeeze_mesh_error == pytest.approx(abs(f[4] - f[2]) / 3, rel=1e-6)
    # at the default target (0.5 %) the 2-element squeeze already meets it, but the hold force's
    # error needs three meshes to show convergence (1 and 2 el/seg are only two): the case is
    # refined to 4, its hold error from the holds of direct grasps on 1 / 2 / 4 el/seg
    from finray_rs.grasp import three_mesh_error

    assert plain.squeeze_mesh_error <= 0.005 * plain.squeeze and not plain.hold_mesh_contracting
    default = grasp_case("crossbeams", "k = 4", {}, 0.010, Y_C2, elems_per_segment=2, max_elems=4, **kw)
    assert default.elems_per_segment == 4
    holds = [hold_force(grasp(Gripper(fr.FinRay(elems_per_segment=e), opening=0.024),
                              Circle(0.010, y=Y_C2, friction=0.5, free=True), **kw), rel_step=0.02).force
             for e in (1, 2, 4)]
    est = three_mesh_error(holds)
    assert default.hold == pytest.approx(holds[2], rel=1e-9)
    assert default.hold_mesh_error == pytest.approx(est.error, rel=1e-6)
    assert default.hold_mesh_contracting == est.contracting


def test_the_three_mesh_hold_error_refuses_a_sequence_that_does_not_contract():
    from finray_rs.grasp import three_mesh_error

    # the documented hold forces on 4 / 8 / 16 el/seg: not monotone, so the two-mesh
    # Richardson estimate |F16 − F8| / 3 = 0.12 % would understate the error
    est = three_mesh_error([0.4919, 0.4950, 0.4932])
    assert not est.contracting
    assert est.error == pytest.approx(0.0031)  # the largest successive difference
    assert not est.met(1.0)  # never printed as converged, whatever the target
    # slow (first-order) convergence is refused too: ratio 0.7 > 0.5
    assert not three_mesh_error([1.0, 1.1, 1.17]).contracting
    # second-order convergence, F_h = F* + c h²: ratio 1/4, error exactly |d2| / 3
    f = [2.0 + 0.3 * h ** 2 for h in (4.0, 2.0, 1.0)]
    est = three_mesh_error(f)
    assert est.contracting and est.ratio == pytest.approx(0.25)
    assert est.error == pytest.approx(abs(f[2] - 2.0), rel=1e-9)
    assert est.met(0.5)
    # faster than second order: never less than the two-mesh Richardson estimate
    est = three_mesh_error([1.0, 1.1, 1.101])
    assert est.contracting and est.error == pytest.approx(0.001 / 3)
    # fewer than three meshes (a coarse one failed) show no convergence
    assert not three_mesh_error([float("nan"), 1.1, 1.101]).contracting
    assert not three_mesh_error([1.1, 1.101]).met(0.5)


def test_a_hold_force_whose_meshes_do_not_contract_is_marked_in_the_reports():
    from finray_rs._cli_grasp import _hold_mesh_text
    from finray_rs.grasp import three_mesh_error
    from finray_rs.grasp_study import GraspCase, _hold

    holds = {2: 0.4919, 4: 0.4950, 8: 0.4932}
    text = _hold_mesh_text(three_mesh_error([holds[e] for e in (2, 4, 8)]), holds, 8)
    assert " !" in text and "do not contract" in text and "3.1e-03" in text
    ok = {2: 2.0 + 1e-4 * 16, 4: 2.0 + 1e-4 * 4, 8: 2.0 + 1e-4}  # F* + c h², error 5e-5 relative
    assert " !" not in _hold_mesh_text(three_mesh_error([ok[e] for e in (2, 4, 8)]), ok, 8)
    # a study case: tiny errors, but no convergence shown -> "!"
    case = GraspCase("s", "d", 0.01, 0.0288, "ok", hold=0.4932, hold_error=1e-5, hold_mesh_error=1e-5,
                     hold_mesh_contracting=False)
    assert _hold(case).endswith("!")
    case.hold_mesh_contracting = True
    assert not _hold(case).endswith("!")


def test_a_pull_path_stopped_where_the_grasp_lets_go_is_the_same_path(closed, hold):
    from finray_rs.errors import ConvergenceError
    from finray_rs.grasp import SLIDE_RTOL, _onset

    x, y, a = (float(v) for v in closed.solution.poses[-1, 0])
    pulled = closed.obj.moved(x=x, y=y, angle=a, load=closed.obj.load, load_rate=(0.0, 1.0, 0.0))
    kw = dict(surface=closed.gripper.surface, travel=1.3 * hold.force, steps=26, start=closed.solution,
              max_jump=np.inf, skin_tol=closed.skin_tol)
    try:
        full = solve_contact(closed.gripper.model, [pulled], **kw)
    except ConvergenceError as e:  # beyond the onset there is no equilibrium
        full = e.solution
    stopped = solve_contact(closed.gripper.model, [pulled], stop_at_slip=SLIDE_RTOL, **kw)
    k = _onset(full, closed.obj.friction)[0]
    assert len(stopped) == k + 1 < len(full) or len(stopped) == k + 1 == len(full)
    np.testing.assert_array_equal(stopped.travel, full.travel[: k + 1])
    np.testing.assert_array_equal(stopped.displacements, full.displacements[: k + 1])
    assert _onset(stopped, closed.obj.friction)[:2] == _onset(full, closed.obj.friction)[:2]
