//! Frictionless contact against closed forms of the small-deflection beam, and the contact
//! conditions at every converged state.

mod common;

use common::{model, polyline, CLAMP};
use finray_rs::contact::{
    Body, ContactControl, ContactPath, ContactProblem, Motion, MovingBody, Pose, Shape,
    SkinElement, Surface,
};
use finray_rs::Model;

fn surface(m: &Model, side: f64, offset: f64) -> Surface {
    let els = (0..m.n_elements())
        .map(|element| SkinElement {
            element,
            side,
            offset,
        })
        .collect();
    Surface::new(m, els).unwrap()
}

/// One body of `shape` at pose (x, y, angle) moving by (dx, dy) per metre of travel against
/// the whole model's skin on `side` at `offset`.
fn one_body(
    m: &Model,
    shape: Shape,
    pose: [f64; 3],
    motion: [f64; 2],
    side: f64,
    offset: f64,
) -> ContactProblem<'_> {
    let pose = Pose {
        x: pose[0],
        y: pose[1],
        angle: pose[2],
    };
    let body = Body::new(shape, pose, 0.0).unwrap();
    let motion = Motion {
        dx: motion[0],
        dy: motion[1],
        dangle: 0.0,
    };
    ContactProblem::new(
        m,
        surface(m, side, offset),
        vec![MovingBody {
            body,
            motion,
            free: None,
        }],
    )
    .unwrap()
}

/// Total force the bodies exert on the structure, (Fx, Fy) [N], at state k.
fn total_force(p: &ContactPath, k: usize) -> [f64; 2] {
    p.contacts[k].iter().fold([0.0, 0.0], |f, c| {
        [f[0] + c.force * c.normal[0], f[1] + c.force * c.normal[1]]
    })
}

/// Every converged state satisfies the contact conditions it reports: the gap at each contact
/// point within `gap_tol`, the overlap anywhere within `overlap_tol`.
fn check_conditions(p: &ContactPath, gap_tol: f64, overlap_tol: f64) {
    for k in 0..p.states.len() {
        assert!(
            p.penetrations[k] <= overlap_tol,
            "state {k}: penetration {}",
            p.penetrations[k]
        );
        for c in &p.contacts[k] {
            assert!(
                c.force >= 0.0,
                "state {k}: negative contact force {}",
                c.force
            );
            assert!(c.gap.abs() <= gap_tol, "state {k}: active gap {}", c.gap);
        }
    }
}

/// A cantilever (L = 1, EI = 1) pushed down by a cylinder whose lowest point is at x = a,
/// between two nodes: P = 3 EI δ / a³ in the small-deflection limit.
#[test]
fn cylinder_between_nodes_gives_the_cantilever_stiffness_at_the_contact_point() {
    let f = polyline(&[[0.0, 0.0], [1.0, 0.0]], &[10]);
    let m = model(&f, 1.0, 1e7, 1.0, &[(0, CLAMP)]);
    let (a, r, h2, delta) = (0.75, 0.05, 0.005, 1e-5);
    let problem = one_body(
        &m,
        Shape::Circle { radius: r },
        [a, h2 + r, 0.0],
        [0.0, -1.0],
        1.0,
        h2,
    );
    let ctl = ContactControl {
        travel: delta,
        steps: 4,
        skin_tol: 1e-12,
        ..Default::default()
    };
    let p = problem.solve(&ctl).map_err(|f| f.error).unwrap();
    check_conditions(&p, 1e-9 * m.size(), 1e-12);
    let k = p.states.len() - 1;
    assert_eq!(p.contacts[k].len(), 1, "{:?}", p.contacts[k]);
    let c = p.contacts[k][0];
    assert!(c.node.is_none(), "contact between nodes expected: {c:?}");
    let want = 3.0 * delta / a.powi(3);
    let fy = -total_force(&p, k)[1];
    assert!((fy / want - 1.0).abs() < 2e-3, "P = {fy}, linear {want}");
    assert!(
        (c.position[0] - a).abs() < 1e-3,
        "contact at x = {}",
        c.position[0]
    );
    assert_eq!(p.negative_eigenvalues[k], 0);
}

/// A cantilever sloping down at β onto a table that rises under its tip: the tip carries the
/// whole table force P = 3 EI δ / L³ (δ = rise since first touch) until its slope reaches the
/// table's, at δ = 2βL/3 (small-deflection closed form). The regime after that, the beam
/// lying flat on the table, is a known limitation (see the contact docs).
#[test]
fn sloping_cantilever_on_a_rising_table_touches_with_its_tip() {
    let (beta, l) = (0.01f64, 1.0f64);
    let n = 16;
    let end = [l * beta.cos(), 0.02 - l * beta.sin()];
    let f = polyline(&[[0.0, 0.02], end], &[n]);
    let m = model(&f, 1.0, 1e9, 1.0, &[(0, CLAMP)]);
    let problem = one_body(
        &m,
        Shape::HalfPlane,
        [0.0, end[1], 0.0],
        [0.0, 1.0],
        -1.0,
        0.0,
    );
    let delta = 0.8 * 2.0 * beta * l / 3.0;
    let ctl = ContactControl {
        travel: delta,
        steps: 8,
        ..Default::default()
    };
    let p = problem.solve(&ctl).map_err(|f| f.error).unwrap();
    check_conditions(&p, 1e-9 * m.size(), 1e-9 * m.size());
    for k in 1..p.states.len() {
        let t = p.travel[k];
        let force = total_force(&p, k)[1];
        let want = 3.0 * t / l.powi(3);
        assert!(
            (force / want - 1.0).abs() < 1e-3,
            "δ = {t}: P = {force}, linear {want}"
        );
        // the tip node alone carries it
        assert!(
            p.contacts[k].iter().all(|c| c.node == Some(n)),
            "{:?}",
            p.contacts[k]
        );
    }
}

#[test]
fn an_object_overlapping_the_finger_at_the_start_is_a_named_error() {
    let f = polyline(&[[0.0, 0.0], [1.0, 0.0]], &[4]);
    let m = model(&f, 1.0, 1e7, 1.0, &[(0, CLAMP)]);
    let problem = one_body(
        &m,
        Shape::Circle { radius: 0.1 },
        [0.5, 0.05, 0.0],
        [0.0, 0.0],
        1.0,
        0.0,
    );
    let err = problem
        .solve(&ContactControl {
            travel: 0.01,
            ..Default::default()
        })
        .unwrap_err();
    let msg = err.error.to_string();
    assert!(msg.contains("overlaps the skin of element"), "{msg}");
}

#[test]
fn an_object_that_never_touches_gives_zero_force() {
    let f = polyline(&[[0.0, 0.0], [1.0, 0.0]], &[4]);
    let m = model(&f, 1.0, 1e7, 1.0, &[(0, CLAMP)]);
    let problem = one_body(
        &m,
        Shape::rounded_box(0.2, 0.1, 0.02).unwrap(),
        [0.5, 1.0, 0.3],
        [1.0, 0.0],
        1.0,
        0.0,
    );
    let p = problem
        .solve(&ContactControl {
            travel: 0.5,
            steps: 5,
            ..Default::default()
        })
        .unwrap();
    assert_eq!(p.states.len(), 6);
    assert!(p.contacts.iter().all(|c| c.is_empty()));
    assert!(p.states.iter().all(|s| s.iter().all(|&v| v == 0.0)));
}
