//! Self-contact detection: members of one model that touch each other, or a node's skin
//! (the disc of half its thickness around it, as the members' capsules) that passes below
//! the base plane. Until member-to-member contact is a constraint of its own, every path
//! that reaches such a state stops there and says so.
//!
//! Two elements touch when the distance between their deformed chords is below the sum of
//! their half thicknesses (their capsules of radius h/2 overlap). Pairs that share a node are
//! not checked, nor pairs whose skins are closer than [`JUNCTION_MARGIN`] times their mean
//! thickness in the undeformed model: the parts of the members around a junction, where the
//! strips merge into one joint.
//!
//! The zone left out around a junction is fixed by length (thickness), not by element
//! count. An earlier rule left out pairs within the sum of half thicknesses plus half their
//! lengths: as the mesh was refined, the first pair checked beside a junction started with a
//! skin gap of only about half an element length, so a vanishing rotation at a pinned joint
//! closed it (the self-contact load of the simple connection fell from 1.05 N to 0.16 N
//! between 4 and 64 elements per segment at C3). With a gap of a thickness the first touch
//! needs a finite deformation and the load converges with the mesh; the rounding of the
//! zone's end to whole elements makes that convergence first order.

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
    /// the skin of node `node` (its centerline less its half thickness) lies `depth` below
    /// the base plane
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

/// Undeformed skin gap, in units of the pair's mean thickness (h_a + h_b)/2, below which a
/// pair of elements is not checked: around a junction the strips overlap (gap ≤ 0) and merge;
/// the margin keeps the first pair checked a finite gap away from touching at any mesh.
pub const JUNCTION_MARGIN: f64 = 1.0;

/// The element pairs (a < b) that may touch each other: no shared node, and an undeformed
/// skin gap d − (h_a + h_b)/2 of at least [`JUNCTION_MARGIN`] · (h_a + h_b)/2 (`half` = h/2
/// per element [m]; d the distance of the chords).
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
            let near = (1.0 + JUNCTION_MARGIN) * (half[a] + half[b]);
            if d >= near {
                pairs.push((a, b));
            }
        }
    }
    pairs
}

/// The self-contact checker of one model: thickness per element [m] and the optional base
/// plane y = `base` below which no free node may go.
pub struct SelfContactCheck {
    /// element pairs to check (a < b)
    pairs: Vec<(usize, usize)>,
    half: Vec<f64>,
    base: Option<f64>,
    /// the nodes checked against the base plane (see [`base_nodes`])
    base_nodes: Vec<BaseNode>,
}

/// A free node checked against the base plane: its skin lies `offset` below its centerline
/// (the largest half thickness of its elements, `element`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BaseNode {
    pub node: usize,
    pub element: usize,
    pub offset: f64,
}

/// The free nodes whose skin may reach the base plane y = `base`: not fixed in x and y, and
/// an undeformed skin gap y − h/2 − base of at least [`JUNCTION_MARGIN`] · h (h the node's
/// largest element thickness). Nodes closer to the base lie on the members next to a
/// support, whose skin meets the base there by construction (the zone is left out by
/// length, as around a junction, so the first node checked does not creep to the support as
/// the mesh is refined).
pub fn base_nodes(model: &Model, half: &[f64], base: f64) -> Vec<BaseNode> {
    let x = model.nodes();
    let fixed = model.fixed();
    let mut best: Vec<Option<(usize, f64)>> = vec![None; model.n_nodes()];
    for (e, el) in model.elements().iter().enumerate() {
        for &n in &el.nodes {
            if best[n].map_or(true, |(_, h)| half[e] > h) {
                best[n] = Some((e, half[e]));
            }
        }
    }
    (0..model.n_nodes())
        .filter(|&n| !(fixed[3 * n] && fixed[3 * n + 1]))
        .filter_map(|n| {
            let (element, offset) = best[n]?;
            let gap = x[n][1] - offset - base;
            (gap >= JUNCTION_MARGIN * 2.0 * offset).then_some(BaseNode {
                node: n,
                element,
                offset,
            })
        })
        .collect()
}

impl SelfContactCheck {
    pub fn new(model: &Model, thickness: &[f64], base: Option<f64>) -> Self {
        let half: Vec<f64> = thickness.iter().map(|h| 0.5 * h).collect();
        let pairs = candidate_pairs(model, &half);
        let base_nodes = base.map_or(vec![], |b| base_nodes(model, &half, b));
        Self {
            pairs,
            half,
            base,
            base_nodes,
        }
    }

    /// The closest touching pair (or the deepest node below the base) at `state` (3n).
    pub fn check(&self, model: &Model, state: &[f64]) -> Option<SelfContact> {
        let x0 = model.nodes();
        let pos = |n: usize| [x0[n][0] + state[3 * n], x0[n][1] + state[3 * n + 1]];
        if let Some(base) = self.base {
            let mut worst: Option<SelfContact> = None;
            for &BaseNode {
                node: n, offset, ..
            } in &self.base_nodes
            {
                let depth = base - (pos(n)[1] - offset);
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
        // each element's deformed chord's bounding box: two chords are at least as far apart
        // as their boxes (the larger of the gaps along x and along y), which rejects most
        // pairs without the segment distance
        let boxes: Vec<[f64; 4]> = els
            .iter()
            .map(|e| {
                let (p, q) = (pos(e.nodes[0]), pos(e.nodes[1]));
                [
                    p[0].min(q[0]),
                    p[0].max(q[0]),
                    p[1].min(q[1]),
                    p[1].max(q[1]),
                ]
            })
            .collect();
        let mut worst: Option<(f64, SelfContact)> = None;
        for &(a, b) in &self.pairs {
            let allowed = self.half[a] + self.half[b];
            let (ba, bb) = (&boxes[a], &boxes[b]);
            let apart = (bb[0] - ba[1])
                .max(ba[0] - bb[1])
                .max(bb[2] - ba[3])
                .max(ba[2] - bb[3]);
            if apart >= allowed {
                continue;
            }
            let [a0, a1] = els[a].nodes;
            let [b0, b1] = els[b].nodes;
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
