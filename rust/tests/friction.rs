//! Coulomb friction and moving supports against closed forms: a hanging column whose tip
//! rests on a table raised by δ (axial force EAδ/L), then moved sideways (the tip sticks,
//! then slides with |λt| = μλn exactly).

mod common;

use common::{model, polyline, CLAMP};
use finray_rs::contact::{
    Body, ContactControl, ContactProblem, Motion, MovingBody, Pose, Shape, SkinElement, Surface,
};

const L: f64 = 0.1;
const EA: f64 = 2e9 * 0.01 * 0.002;
const EI: f64 = 2e9 * 0.01 * 0.002 * 0.002 * 0.002 / 12.0;
const MU: f64 = 0.3;

fn table(y: f64, motion: Motion) -> MovingBody {
    let pose = Pose {
        x: 0.0,
        y,
        angle: 0.0,
    };
    MovingBody {
        body: Body::new(Shape::HalfPlane, pose, MU).unwrap(),
        motion,
        free: None,
    }
}

#[test]
fn a_column_on_a_table_sticks_then_slides_at_mu() {
    let f = polyline(&[[0.0, L], [0.0, 0.0]], &[20]);
    let m = model(&f, 2e9, 0.01 * 0.002, EI / 2e9, &[(0, CLAMP)]);
    let surface = || {
        Surface::new(
            &m,
            vec![SkinElement {
                element: 19,
                side: 1.0,
                offset: 0.0,
            }],
        )
        .unwrap()
    };
    let raise = 2e-6;
    let up = ContactProblem::new(
        &m,
        surface(),
        vec![table(
            -1e-12,
            Motion {
                dx: 0.0,
                dy: 1.0,
                dangle: 0.0,
            },
        )],
    )
    .unwrap()
    .solve(&ContactControl {
        travel: raise,
        steps: 2,
        ..Default::default()
    })
    .unwrap();
    let n0 = up.contacts.last().unwrap()[0].force;
    assert!((n0 - EA / L * raise).abs() <= 1e-5 * n0, "N = {n0}");
    let (nodes, points) = up.final_multipliers.clone();
    let k_bend = 3.0 * EI / L.powi(3);
    let slide = ContactProblem::new(
        &m,
        surface(),
        vec![table(
            -1e-12 + raise,
            Motion {
                dx: 1.0,
                dy: 0.0,
                dangle: 0.0,
            },
        )],
    )
    .unwrap()
    .with_start(up.states.last().unwrap().clone(), Some((nodes, points)))
    .unwrap()
    .solve(&ContactControl {
        travel: 3.0 * MU * n0 / k_bend,
        steps: 30,
        ..Default::default()
    })
    .unwrap();
    let (mut stuck, mut slid) = (0, 0);
    for k in 1..slide.states.len() {
        let c = &slide.contacts[k][0];
        let tip_u = slide.states[k][3 * 20];
        let ratio = c.tangential_force.abs() / c.force;
        if c.sticking {
            stuck += 1;
            assert!(
                ratio <= MU * (1.0 + 1e-12),
                "state {k}: stick beyond the cone"
            );
            assert!(
                (tip_u - slide.travel[k]).abs() <= 1e-12,
                "state {k}: the tip slid"
            );
        } else {
            slid += 1;
            assert!(
                (ratio - MU).abs() <= 1e-10 * MU,
                "state {k}: slide off the cone {ratio}"
            );
            assert!(
                c.slip * c.tangential_force <= 0.0,
                "friction along the slip"
            );
        }
    }
    assert!(stuck >= 3 && slid >= 10, "stuck {stuck}, slid {slid}");
}
