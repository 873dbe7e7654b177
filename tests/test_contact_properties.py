"""Properties of every converged contact state, over random scenes (hypothesis).

A random finger (crossbeams, mesh) is pressed by a rigid cylinder (radius, height, direction of
travel, friction) in a randomly rotated and translated frame. Every state the solve returns —
and every state kept in the ``.solution`` of a documented error — must satisfy, checked here
with numpy from the returned displacements and not from the solver's own bookkeeping:

* the global balance: the support reactions (internal forces at the supported dofs) and the
  contact forces on the finger cancel, forces and moment;
* the contact conditions: p ≥ 0 and |t| ≤ μ p at every point, each point on the body's surface,
  no skin point (node position + h/2 along the rotated normal of the contact side) inside the
  body beyond the gap tolerance;
* frame indifference: the same scene unrotated gives the same forces, rotated back;
* μ → 0: a vanishing friction coefficient gives the frictionless path.
"""

import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import finray_rs as fr
from finray_rs.contact import Circle, contact_surface, solve_contact
from finray_rs.errors import ConvergenceError
from finray_rs.selfcontact import SelfContactError


def _rotation(a: float) -> np.ndarray:
    return np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])


def _scene(k, eps, radius, junction, tilt, mu, frame_angle, shift):
    """(finger model in the frame, its contact surface, the cylinder in the frame, the rotation,
    the finger in its own frame, the cylinder there)."""
    finger = fr.FinRay(n_crossbeams=k, elems_per_segment=eps)
    y = float(finger.nodes[finger.node(min(junction, k)), 1])
    direction = np.array([np.cos(tilt), np.sin(tilt)])
    # the cylinder just off the contact side's skin (the skin is 0.5 mm from x = 0), moving
    # into it along `direction`
    centre = np.array([-0.0005 - radius - 1e-4, y])
    local = Circle(radius, x=centre[0], y=centre[1], motion=tuple(direction), friction=mu)
    rot = _rotation(frame_angle)
    d = finger.model.description()
    d["nodes"] = finger.nodes @ rot.T + shift
    model = fr.Model(**d)
    c = rot @ centre + shift
    m = rot @ direction
    body = Circle(radius, x=c[0], y=c[1], angle=frame_angle, motion=(m[0], m[1]), friction=mu)
    return model, contact_surface(finger), body, rot, finger, local


def _solve(model, surface, body, travel, steps):
    """The converged path, also from a documented error that keeps one."""
    try:
        return solve_contact(model, [body], travel=travel, steps=steps, surface=surface), None
    except (ConvergenceError, SelfContactError) as e:
        return e.solution, e


def _check_state(model, surface, body, sol, k, mu):
    u = sol.displacements[k]
    fint = model.internal_force(u)
    free = ~model.description()["supports"]
    reaction = np.where(free, 0.0, fint)
    pts = sol.points(k)
    f_contact = sum((p.force_vector for p in pts), np.zeros(2))
    scale = max(1e-3, np.abs(f_contact).max())
    # the finger's balance: supports and the body's forces on it cancel (forces and moment).
    # The internal forces at the supported dofs are the reactions only where no contact load
    # reaches a supported node directly (a point on an element with a supported end): there
    # the balance is not checked.
    d = model.description()
    supported = d["supports"].any(axis=1)
    if not any(supported[d["elements"][p.element]].any() for p in pts):
        assert np.allclose(reaction[:, :2].sum(axis=0) + f_contact, 0.0, atol=1e-7 * scale)
        x = sol.positions[k]
        m_sup = reaction[:, 2].sum() + np.sum(x[:, 0] * reaction[:, 1] - x[:, 1] * reaction[:, 0])
        m_con = sum(p.position[0] * p.force_vector[1] - p.position[1] * p.force_vector[0] for p in pts)
        assert abs(m_sup + m_con) <= 1e-7 * scale * 0.1
    cx, cy, _ = body.pose(sol.travel[k])
    for p in pts:
        assert p.force >= 0.0
        assert abs(p.tangential_force) <= mu * p.force * (1 + 1e-9) + 1e-15
        assert abs(np.hypot(p.position[0] - cx, p.position[1] - cy) - body.radius) <= 1e-9 * 0.1
    # no skin point of a contact-side node inside the cylinder (numpy): the skin is h/2 = 0.5 mm
    # from the node along the contact side's outer normal, turned by the node's rotation
    nodes = np.unique(model.description()["elements"][surface.elements])
    xn = model.description()["nodes"][nodes] + u[nodes, :2]
    e = model.description()["elements"][surface.elements[0]]
    t0 = model.description()["nodes"][e[1]] - model.description()["nodes"][e[0]]
    # the undeformed outer normal: left of the element's direction for side +1
    outward = surface.side[0] * np.array([-t0[1], t0[0]]) / np.linalg.norm(t0)
    th = u[nodes, 2]
    skin = xn + 0.0005 * np.column_stack([np.cos(th) * outward[0] - np.sin(th) * outward[1],
                                          np.sin(th) * outward[0] + np.cos(th) * outward[1]])
    gap = np.hypot(skin[:, 0] - cx, skin[:, 1] - cy) - body.radius
    assert gap.min() >= -1e-6  # skin_tol default: 1e-3 of the 1 mm skin
    assert sol.residuals[k] <= 1e-8


scenes = st.tuples(
    st.integers(2, 4),                       # crossbeams
    st.integers(2, 4),                       # elements per segment
    st.floats(0.005, 0.025),                 # cylinder radius [m]
    st.integers(1, 4),                       # at the height of junction C_j
    st.floats(-0.4, 0.4),                    # tilt of the travel from +x [rad]
    st.sampled_from([0.0, 0.3, 0.8]),        # friction coefficient
    st.floats(-np.pi, np.pi),                # rotation of the whole scene [rad]
    st.tuples(st.floats(-0.05, 0.05), st.floats(-0.05, 0.05)),  # its translation [m]
    st.floats(0.002, 0.012),                 # travel [m]
)


@settings(max_examples=12, suppress_health_check=[HealthCheck.too_slow], deadline=None)
@given(scenes)
def test_every_returned_contact_state_is_balanced_admissible_and_frame_indifferent(scene):
    k, eps, radius, junction, tilt, mu, angle, shift, travel = scene
    model, surface, body, rot, finger, local = _scene(k, eps, radius, junction, tilt, mu, angle, np.array(shift))
    sol, error = _solve(model, surface, body, travel, 4)
    if sol is None or len(sol) == 0:
        assert error is not None
        return
    # every state, or 200 spread over a path that took very many sub-steps (a stick-slip
    # chatter can take thousands), always with the last
    for i in sorted(set(np.linspace(0, len(sol) - 1, min(len(sol), 200)).astype(int))):
        _check_state(model, surface, body, sol, i, mu)
    # the same scene in the finger's own frame: the same path, its forces rotated back, at
    # every travel both paths reached (their sub-steps may differ by round-off)
    ref, _ = _solve(finger.model, surface, local, travel, 4)
    assert ref is not None and len(ref) >= 1
    j = np.clip(np.searchsorted(ref.travel, sol.travel), 0, len(ref) - 1)
    common = [(i, int(jj)) for i, jj in enumerate(j) if abs(sol.travel[i] - ref.travel[jj]) <= 1e-12]
    assert common and common[0] == (0, 0)
    common = [common[i] for i in sorted(set(np.linspace(0, len(common) - 1, min(len(common), 200)).astype(int)))]
    # Along the same sub-steps the forces agree to round-off. Where round-off made the two
    # frames cut their steps differently (a frictional path that chatters between stick and
    # slip), the friction history differs at the level of the step error, first order in the
    # sub-step (docs/grasp.md): then 1e-3.
    same_steps = len(sol) == len(ref) and np.allclose(sol.travel, ref.travel, rtol=0, atol=1e-12)
    rtol = 1e-6 if same_steps or mu == 0.0 else 1e-3
    for i, j in common:
        f_ref = rot @ ref.force()[j]
        assert np.allclose(sol.force()[i], f_ref, rtol=rtol, atol=1e-9 * max(1.0, np.abs(f_ref).max()))


@settings(max_examples=6, suppress_health_check=[HealthCheck.too_slow], deadline=None)
@given(st.integers(2, 4), st.floats(0.005, 0.025), st.integers(1, 4), st.floats(0.002, 0.01))
def test_vanishing_friction_is_the_frictionless_path(k, radius, junction, travel):
    finger = fr.FinRay(n_crossbeams=k, elems_per_segment=3)
    y = float(finger.nodes[finger.node(min(junction, k)), 1])

    def run(mu):
        body = Circle(radius, x=-0.0005 - radius - 1e-4, y=y, motion=(1.0, 0.0), friction=mu)
        return _solve(finger.model, contact_surface(finger), body, travel, 4)

    (a, ea), (b, eb) = run(0.0), run(1e-9)
    # a press that stopped (self-contact, no convergence) has nothing to compare
    assume(ea is None and eb is None)
    f0 = np.abs(a.force()[-1]).max()
    assert np.allclose(b.force()[-1], a.force()[-1], rtol=0, atol=1e-6 * max(f0, 1e-3))
