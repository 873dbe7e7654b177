//! Self-contact detection: members of one model that touch each other, or nodes that pass
//! below the base plane. Until member-to-member contact is a constraint of its own, every
//! path that reaches such a state stops there and says so.
//!
//! Two elements touch when the distance between their deformed chords is below the sum of
//! their half thicknesses. Pairs that share a node are not checked, nor pairs that are near
//! each other in the undeformed model (within that sum plus half their lengths: elements
//! around a junction, where the members merge into one joint).

use crate::model::Model;

/// The first self-contact found in a state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SelfContact {
    /// elements `a` and `b` touch: their chords are `distance` apart, closer than `allowed`
    Members {
        a: usize,
        b: usize,
        distance: f64,
        allowed: f64,
    },
    /// node `node` lies `depth` below the base plane
    BelowBase { node: usize, depth: f64 },
}

/// Distance between the segments pq and rs in the plane.
pub fn segment_distance(p: [f64; 2], q: [f64; 2], r: [f64; 2], s: [f64; 2]) -> f64 {
    let cross = |a: [f64; 2], b: [f64; 2]| a[0] * b[1] - a[1] * b[0];
    let sub = |a: [f64; 2], b: [f64; 2]| [a[0] - b[0], a[1] - b[1]];
    let d1 = cross(sub(q, p), sub(r, p));
    let d2 = cross(sub(q, p), sub(s, p));
    let d3 = cross(sub(s, r), sub(p, r));
    let d4 = cross(sub(s, r), sub(q, r));
    if ((d1 > 0.0) != (d2 > 0.0)) && ((d3 > 0.0) != (d4 > 0.0)) && d1 != 0.0 && d2 != 0.0 {
        return 0.0; // proper crossing
    }
    let point_seg = |x: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        let e = sub(b, a);
        let l2 = e[0] * e[0] + e[1] * e[1];
        let t = if l2 > 0.0 {
            (((x[0] - a[0]) * e[0] + (x[1] - a[1]) * e[1]) / l2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (x[0] - a[0] - t * e[0]).hypot(x[1] - a[1] - t * e[1])
    };
    point_seg(p, r, s)
        .min(point_seg(q, r, s))
        .min(point_seg(r, p, q))
        .min(point_seg(s, p, q))
}

/// The self-contact checker of one model: thickness per element [m] and the optional base
/// plane y = `base` below which no free node may go.
/// The element pairs (a < b) that may touch each other: no shared node, and not near each
/// other in the undeformed model (closer than the sum of their half thicknesses `half` plus
/// half their lengths: neighbours at a junction overlap by construction).
pub fn candidate_pairs(model: &Model, half: &[f64]) -> Vec<(usize, usize)> {
    let els = model.elements();
    let x = model.nodes();
    let mut pairs = Vec::new();
    for a in 0..els.len() {
        let [a0, a1] = els[a].nodes;
        for b in a + 1..els.len() {
            let [b0, b1] = els[b].nodes;
            if a0 == b0 || a0 == b1 || a1 == b0 || a1 == b1 {
                continue;
            }
            let d = segment_distance(x[a0], x[a1], x[b0], x[b1]);
            let near = half[a] + half[b] + 0.5 * (els[a].geometry.l0 + els[b].geometry.l0);
            if d >= near {
                pairs.push((a, b));
            }
        }
    }
    pairs
}

pub struct SelfContactCheck {
    /// element pairs to check (a < b)
    pairs: Vec<(usize, usize)>,
    half: Vec<f64>,
    base: Option<f64>,
}

impl SelfContactCheck {
    pub fn new(model: &Model, thickness: &[f64], base: Option<f64>) -> Self {
        let half: Vec<f64> = thickness.iter().map(|h| 0.5 * h).collect();
        let pairs = candidate_pairs(model, &half);
        Self { pairs, half, base }
    }

    /// The closest touching pair (or the deepest node below the base) at `state` (3n).
    pub fn check(&self, model: &Model, state: &[f64]) -> Option<SelfContact> {
        let x0 = model.nodes();
        let pos = |n: usize| [x0[n][0] + state[3 * n], x0[n][1] + state[3 * n + 1]];
        if let Some(base) = self.base {
            let fixed = model.fixed();
            let mut worst: Option<SelfContact> = None;
            for n in 0..model.n_nodes() {
                if fixed[3 * n] && fixed[3 * n + 1] {
                    continue;
                }
                let depth = base - pos(n)[1];
                if depth > 0.0 {
                    match worst {
                        Some(SelfContact::BelowBase { depth: d, .. }) if d >= depth => {}
                        _ => worst = Some(SelfContact::BelowBase { node: n, depth }),
                    }
                }
            }
            if worst.is_some() {
                return worst;
            }
        }
        let els = model.elements();
        let mut worst: Option<(f64, SelfContact)> = None;
        for &(a, b) in &self.pairs {
            let [a0, a1] = els[a].nodes;
            let [b0, b1] = els[b].nodes;
            let allowed = self.half[a] + self.half[b];
            let d = segment_distance(pos(a0), pos(a1), pos(b0), pos(b1));
            if d < allowed {
                let depth = allowed - d;
                if worst.is_none_or_deeper(depth) {
                    worst = Some((
                        depth,
                        SelfContact::Members {
                            a,
                            b,
                            distance: d,
                            allowed,
                        },
                    ));
                }
            }
        }
        worst.map(|w| w.1)
    }
}

trait Deeper {
    fn is_none_or_deeper(&self, depth: f64) -> bool;
}

impl Deeper for Option<(f64, SelfContact)> {
    fn is_none_or_deeper(&self, depth: f64) -> bool {
        match self {
            None => true,
            Some((d, _)) => depth > *d,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segment_distances() {
        assert_eq!(
            segment_distance([0., 0.], [1., 1.], [0., 1.], [1., 0.]),
            0.0
        );
        assert!((segment_distance([0., 0.], [1., 0.], [0.5, 0.3], [0.5, 2.0]) - 0.3).abs() < 1e-15);
        assert!(
            (segment_distance([0., 0.], [1., 0.], [2., 1.], [3., 1.]) - 2f64.sqrt()).abs() < 1e-15
        );
        assert!((segment_distance([0., 0.], [1., 0.], [0.2, 0.0], [0.8, 0.0])).abs() < 1e-15);
    }
}
