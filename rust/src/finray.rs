//! The Fin-Ray finger generator: parameters -> a beam mesh (nodes, elements, sections,
//! releases, supports), following the definition in `docs/scenes.md` §1 (the paper's
//! Section III).
//!
//! Frame (docs/scenes.md §1): X to the right, Y up, the finger standing on its base at Y = 0.
//! The contact side runs from C0 = (0, 0) to the tip T = (0, H); the back side from
//! B0 = (W, 0) to T. Rib j (j = 1..k, from the base) starts at Cj = (0, j·H/(k+1)) on the
//! contact side and runs in direction (cos φ, sin φ) until it meets the back side at Bj.
//! All quantities are SI: lengths in m, Young's moduli in Pa, angles in rad.

use crate::error::{Error, Result};

/// How a rib is joined to the two sides (docs/scenes.md §1, `connection`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Connection {
    /// Rib ends share the side's rotation (a welded / monolithic joint).
    Rigid,
    /// Rib ends are pinned: moment-free, the rib end has its own rotation. In the mesh the
    /// rib's end elements carry a moment release at the junction end.
    Simple,
}

/// A per-member value (Young's modulus E in Pa, section width b in m, or thickness h in m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MemberValues {
    /// Value for the contact side (member [`MEMBER_CONTACT`]).
    pub contact: f64,
    /// Value for the back side (member [`MEMBER_BACK`]).
    pub back: f64,
    /// Value for every rib (members `1 + j`, j = 1..k).
    pub ribs: f64,
}

impl MemberValues {
    /// The same value `v` for the contact side, the back side and all ribs.
    pub fn uniform(v: f64) -> Self {
        Self {
            contact: v,
            back: v,
            ribs: v,
        }
    }

    /// The value of member `member` (0 = contact side, 1 = back side, >= 2 = a rib).
    fn of_member(&self, member: usize) -> f64 {
        match member {
            MEMBER_CONTACT => self.contact,
            MEMBER_BACK => self.back,
            _ => self.ribs,
        }
    }
}

/// Parameters of a Fin-Ray finger (docs/scenes.md §1). SI units: m, Pa, rad.
#[derive(Clone, Debug, PartialEq)]
pub struct FinRayParams {
    /// Tip height H above the base, m (finite, > 0).
    pub height: f64,
    /// Base width W, m (finite, > 0). Give at most one of `width` and `top_angle`;
    /// with neither, W = 0.040 m.
    pub width: Option<f64>,
    /// Angle at the tip between contact side and back side, rad, in (0, π/2);
    /// gives W = H·tan(top_angle). Give at most one of `width` and `top_angle`.
    pub top_angle: Option<f64>,
    /// Number k of ribs (cross beams) joining contact and back side, 0..=1000.
    pub n_crossbeams: usize,
    /// Rib inclination φ from horizontal, rad, |φ| < π/2; positive = the rib rises from the
    /// contact side toward the back side.
    pub inclination: f64,
    /// How the rib ends are joined to the sides.
    pub connection: Connection,
    /// Young's modulus E per member, Pa (finite, > 0).
    pub e: MemberValues,
    /// Out-of-plane section width b per member, m (finite, > 0).
    pub b: MemberValues,
    /// In-plane section thickness h per member, m (finite, > 0).
    pub h: MemberValues,
    /// Number of equal beam elements between two neighbouring junctions (>= 1).
    pub elems_per_segment: usize,
    /// Optional per-segment element counts overriding `elems_per_segment`, in the order
    /// contact segments 0..=k (C_s to C_{s+1}), back segments 0..=k, ribs 1..=k
    /// (3k + 2 entries, each >= 1); empty = uniform.
    pub segment_elems: Vec<usize>,
}

/// Default base width W (m) used when neither `width` nor `top_angle` is given (docs/scenes.md §1).
const DEFAULT_WIDTH: f64 = 0.040;

/// Largest accepted number of ribs.
const MAX_CROSSBEAMS: usize = 1000;

/// Largest accepted total number of elements (guards against absurd allocations).
const MAX_ELEMENTS: usize = 10_000_000;

/// Relative margin (times H) below which a segment counts as degenerate (zero length).
const REL_MARGIN: f64 = 1e-9;

impl Default for FinRayParams {
    /// The paper's defaults (docs/scenes.md §1): H = 0.072 m, W = 0.040 m (width and top_angle
    /// unset), k = 4, φ = 0, rigid ribs, E = 2e7 Pa, b = 0.020 m, h = 0.001 m,
    /// 4 elements per segment.
    fn default() -> Self {
        Self {
            height: 0.072,
            width: None,
            top_angle: None,
            n_crossbeams: 4,
            inclination: 0.0,
            connection: Connection::Rigid,
            e: MemberValues::uniform(2e7),
            b: MemberValues::uniform(0.020),
            h: MemberValues::uniform(0.001),
            elems_per_segment: 4,
            segment_elems: Vec::new(),
        }
    }
}

/// Member id of the contact side. Member ids: 0 = contact side, 1 = back side,
/// 1 + j = rib j (j = 1..k).
pub const MEMBER_CONTACT: usize = 0;
/// Member id of the back side (see [`MEMBER_CONTACT`] for the numbering).
pub const MEMBER_BACK: usize = 1;

/// The beam mesh of a Fin-Ray finger.
///
/// Node order: contact-side nodes from C0 up to T (T included), then back-side nodes from
/// B0 up to just below T (T is shared), then the interior nodes of each rib (rib 1 first,
/// each from the contact side to the back side). Sides' elements run upward (first node
/// lower); rib elements run from the contact side to the back side. Elements are listed
/// contact side first, then back side, then rib 1..k.
#[derive(Clone, Debug)]
pub struct FinRayMesh {
    /// Node coordinates (x, y), m.
    pub nodes: Vec<[f64; 2]>,
    /// Element connectivity: indices of the first and second node.
    pub elements: Vec<[usize; 2]>,
    /// Member id of each element (0 = contact, 1 = back, 1 + j = rib j).
    pub member: Vec<usize>,
    /// Moment release at the element's first / second node (only the rib end elements of a
    /// [`Connection::Simple`] finger, at the junction end).
    pub releases: Vec<[bool; 2]>,
    /// Young's modulus per element, Pa.
    pub e: Vec<f64>,
    /// Cross-section area A = b·h per element, m².
    pub area: Vec<f64>,
    /// Second moment of area I = b·h³/12 per element, m⁴.
    pub inertia: Vec<f64>,
    /// Node indices of the contact-side junctions C0, C1..Ck, T (length k + 2).
    pub contact_junctions: Vec<usize>,
    /// Node indices of the back-side junctions B0, B1..Bk, T (length k + 2).
    pub back_junctions: Vec<usize>,
    /// Node index of the tip T.
    pub tip: usize,
    /// Clamped nodes (u = w = θ = 0): [C0, B0].
    pub clamped: Vec<usize>,
    /// The resolved base width W, m.
    pub width: f64,
    /// The resolved top angle atan(W/H), rad.
    pub top_angle: f64,
}

/// Checks that `v` is finite and strictly positive; `name` names the parameter.
fn check_positive(name: &str, v: f64) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(Error::InvalidInput(format!(
            "{name} = {v} must be finite and > 0"
        )))
    }
}

/// Checks a finger dimension: non-finite is bad input, non-positive an impossible geometry.
fn check_dimension(name: &str, v: f64) -> Result<()> {
    if !v.is_finite() {
        return Err(Error::InvalidInput(format!("{name} = {v} must be finite")));
    }
    if v <= 0.0 {
        return Err(Error::Geometry(format!("{name} = {v} m must be > 0")));
    }
    Ok(())
}

/// Checks all three entries of a per-member value.
fn check_member_values(name: &str, v: &MemberValues) -> Result<()> {
    check_positive(&format!("{name}.contact"), v.contact)?;
    check_positive(&format!("{name}.back"), v.back)?;
    check_positive(&format!("{name}.ribs"), v.ribs)
}

/// Validates the numbers of `p` and resolves the base width W (docs/scenes.md §1:
/// W = width, or H·tan(top_angle), or the default 0.040 m).
fn validate(p: &FinRayParams) -> Result<f64> {
    check_dimension("height", p.height)?;
    let width = match (p.width, p.top_angle) {
        (Some(w), Some(a)) => {
            return Err(Error::InvalidInput(format!(
                "give either width ({w}) or top_angle ({a}), not both"
            )))
        }
        (Some(w), None) => {
            check_dimension("width", w)?;
            w
        }
        (None, Some(a)) => {
            if !a.is_finite() {
                return Err(Error::InvalidInput(format!(
                    "top_angle = {a} rad must be finite"
                )));
            }
            if !(a > 0.0 && a < std::f64::consts::FRAC_PI_2) {
                return Err(Error::Geometry(format!(
                    "top_angle = {a} rad must be in (0, pi/2): the sides must meet above the base"
                )));
            }
            let w = p.height * a.tan();
            // tan of an angle just below pi/2 is huge but finite; still guard.
            check_positive("width (= height * tan(top_angle))", w)?;
            w
        }
        (None, None) => DEFAULT_WIDTH,
    };
    if p.n_crossbeams > MAX_CROSSBEAMS {
        return Err(Error::InvalidInput(format!(
            "n_crossbeams = {} must be at most {MAX_CROSSBEAMS}",
            p.n_crossbeams
        )));
    }
    let phi = p.inclination;
    if !phi.is_finite() {
        return Err(Error::InvalidInput(format!(
            "inclination = {phi} rad must be finite"
        )));
    }
    if phi.abs() >= std::f64::consts::FRAC_PI_2 {
        // A vertical (or overturned) rib cannot run from the contact side to the back side.
        return Err(Error::Geometry(format!(
            "inclination = {phi} rad ({:.3} deg): ribs must satisfy |inclination| < 90 deg to reach the back side",
            phi.to_degrees()
        )));
    }
    if p.elems_per_segment == 0 {
        return Err(Error::InvalidInput(
            "elems_per_segment = 0 must be at least 1".to_string(),
        ));
    }
    // Segments: k + 1 per side plus k ribs.
    let segments = 3 * p.n_crossbeams + 2;
    let total = segments.checked_mul(p.elems_per_segment);
    if !matches!(total, Some(m) if m <= MAX_ELEMENTS) {
        return Err(Error::InvalidInput(format!(
            "elems_per_segment = {} with n_crossbeams = {} gives more than \
             {MAX_ELEMENTS} elements",
            p.elems_per_segment, p.n_crossbeams
        )));
    }
    if !p.segment_elems.is_empty() {
        if p.segment_elems.len() != segments {
            return Err(Error::InvalidInput(format!(
                "segment_elems has {} entries, expected 3k + 2 = {segments} (contact segments, \
                 back segments, ribs)",
                p.segment_elems.len()
            )));
        }
        if let Some(s) = p.segment_elems.iter().position(|&c| c == 0) {
            return Err(Error::InvalidInput(format!(
                "segment_elems[{s}] = 0 must be at least 1"
            )));
        }
        let total = p
            .segment_elems
            .iter()
            .try_fold(0usize, |acc, &c| acc.checked_add(c));
        if !matches!(total, Some(m) if m <= MAX_ELEMENTS) {
            return Err(Error::InvalidInput(format!(
                "segment_elems gives more than {MAX_ELEMENTS} elements"
            )));
        }
    }
    check_member_values("e", &p.e)?;
    check_member_values("b", &p.b)?;
    check_member_values("h", &p.h)?;
    Ok(width)
}

/// Computes the back-side junctions B1..Bk (docs/scenes.md §1): rib j starts at
/// Cj = (0, yj), yj = j·H/(k+1), and runs along (cos φ, sin φ). The point
/// (t cos φ, yj + t sin φ) lies on the back line x/W + y/H = 1 for
/// t = (1 − yj/H) / (cos φ/W + sin φ/H). The rib must meet the back side strictly between
/// B0 and T, and successive Bj must rise strictly (ribs must not cross or coincide);
/// otherwise the geometry is impossible and an `Error::Geometry` names the rib.
fn rib_ends(height: f64, width: f64, k: usize, phi: f64) -> Result<Vec<[f64; 2]>> {
    let (s, c) = phi.sin_cos();
    let denom = c / width + s / height;
    let margin = REL_MARGIN * height;
    let phi_deg = phi.to_degrees();
    let mut ends = Vec::with_capacity(k);
    let mut prev_y = 0.0_f64;
    for j in 1..=k {
        let yj = j as f64 * height / (k as f64 + 1.0);
        if !(denom.is_finite() && denom > 0.0) {
            return Err(Error::Geometry(format!(
                "rib {j} (from C{j} = (0, {yj}) at inclination {phi_deg} deg) runs away from \
                 the back side and never meets it; it would leave the finger through the base"
            )));
        }
        let t = (1.0 - yj / height) / denom;
        let xb = t * c;
        let yb = yj + t * s;
        if !(t.is_finite() && t > margin && xb.is_finite() && yb.is_finite()) {
            return Err(Error::Geometry(format!(
                "rib {j} (from C{j} = (0, {yj}) at inclination {phi_deg} deg) has no positive \
                 length to the back side (t = {t} m)"
            )));
        }
        if yb <= margin {
            return Err(Error::Geometry(format!(
                "rib {j} (from C{j} = (0, {yj}) at inclination {phi_deg} deg) meets the back \
                 line at y = {yb} m, at or below B0 (y = 0): it leaves the finger through the \
                 base; ribs must meet the back side strictly between B0 and T"
            )));
        }
        if yb >= height - margin {
            return Err(Error::Geometry(format!(
                "rib {j} (from C{j} = (0, {yj}) at inclination {phi_deg} deg) meets the back \
                 line at y = {yb} m, at or above the tip T (y = {height} m); ribs must meet the \
                 back side strictly between B0 and T"
            )));
        }
        if j > 1 && yb <= prev_y + margin {
            return Err(Error::Geometry(format!(
                "rib {j} meets the back side at y = {yb} m, not above rib {}'s end at \
                 y = {prev_y} m: the ribs would cross or coincide",
                j - 1
            )));
        }
        prev_y = yb;
        ends.push([xb, yb]);
    }
    Ok(ends)
}

impl FinRayMesh {
    /// The model description of this finger: its mesh, sections and releases, with C0 and B0
    /// clamped (docs/scenes.md §1).
    pub fn model_spec(&self) -> crate::model::ModelSpec {
        let mut fixed = vec![[false; 3]; self.nodes.len()];
        for &c in &self.clamped {
            fixed[c] = [true; 3];
        }
        crate::model::ModelSpec {
            nodes: self.nodes.clone(),
            elements: self.elements.clone(),
            e: self.e.clone(),
            area: self.area.clone(),
            inertia: self.inertia.clone(),
            fixed,
            releases: self.releases.clone(),
        }
    }
}

/// Point at fraction `f` (0..=1) on the straight segment from `a` to `b`.
fn lerp(a: [f64; 2], b: [f64; 2], f: f64) -> [f64; 2] {
    [a[0] + (b[0] - a[0]) * f, a[1] + (b[1] - a[1]) * f]
}

/// Builds the beam mesh of the Fin-Ray finger described by `p` (docs/scenes.md §1).
///
/// Errors: `Error::InvalidInput` for a bad number (non-finite, out of range, both width and
/// top_angle given, ...); `Error::Geometry` when a rib does not meet the back side strictly
/// between B0 and T, or ribs would cross or coincide.
pub fn build(p: &FinRayParams) -> Result<FinRayMesh> {
    let width = validate(p)?;
    let height = p.height;
    let k = p.n_crossbeams;
    let n = p.elems_per_segment;
    let back_ends = rib_ends(height, width, k, p.inclination)?;

    // Junction coordinates (docs/scenes.md §1): Cj = (0, j H/(k+1)), j = 0..k+1 (C_{k+1} = T);
    // B0 = (W, 0), B1..Bk from the rib ends, B_{k+1} = T.
    let tip_xy = [0.0, height];
    let contact_xy: Vec<[f64; 2]> = (0..=k + 1)
        .map(|j| {
            if j == k + 1 {
                tip_xy
            } else {
                [0.0, j as f64 * height / (k as f64 + 1.0)]
            }
        })
        .collect();
    let mut back_xy = Vec::with_capacity(k + 2);
    back_xy.push([width, 0.0]);
    back_xy.extend_from_slice(&back_ends);
    back_xy.push(tip_xy);

    // Elements per segment: contact segments 0..=k, back segments 0..=k, ribs 1..=k.
    let counts: Vec<usize> = if p.segment_elems.is_empty() {
        vec![n; 3 * k + 2]
    } else {
        p.segment_elems.clone()
    };
    let contact_n = &counts[..k + 1];
    let back_n = &counts[k + 1..2 * k + 2];
    let rib_n = &counts[2 * k + 2..];
    let n_elems: usize = counts.iter().sum();

    let mut nodes = Vec::with_capacity(n_elems + 1);
    let mut elements = Vec::with_capacity(n_elems);
    let mut member = Vec::with_capacity(n_elems);
    let mut releases = Vec::with_capacity(n_elems);

    // Contact side: segment s runs from C_s to C_{s+1}; T last.
    let mut contact_junctions = Vec::with_capacity(k + 2);
    for s in 0..=k {
        contact_junctions.push(nodes.len());
        for i in 0..contact_n[s] {
            nodes.push(lerp(
                contact_xy[s],
                contact_xy[s + 1],
                i as f64 / contact_n[s] as f64,
            ));
        }
    }
    let tip = nodes.len();
    contact_junctions.push(tip);
    nodes.push(tip_xy);
    for a in 0..tip {
        elements.push([a, a + 1]);
        member.push(MEMBER_CONTACT);
        releases.push([false, false]);
    }

    // Back side: nodes from B0 up to just below T; the tip T is shared with the contact side.
    let back_start = nodes.len();
    let mut back_junctions = Vec::with_capacity(k + 2);
    for s in 0..=k {
        back_junctions.push(nodes.len());
        for i in 0..back_n[s] {
            nodes.push(lerp(
                back_xy[s],
                back_xy[s + 1],
                i as f64 / back_n[s] as f64,
            ));
        }
    }
    back_junctions.push(tip);
    let back_end = nodes.len();
    for first in back_start..back_end {
        let second = if first + 1 == back_end {
            tip
        } else {
            first + 1
        };
        elements.push([first, second]);
        member.push(MEMBER_BACK);
        releases.push([false, false]);
    }

    // Ribs: from C_j (contact side) to B_j (back side), interior nodes appended; the end
    // elements reuse the sides' junction nodes. A simple connection releases the moment at
    // the rib's junction ends (docs/scenes.md §1, `connection`).
    let simple = p.connection == Connection::Simple;
    for j in 1..=k {
        let nr = rib_n[j - 1];
        let start = nodes.len();
        for i in 1..nr {
            nodes.push(lerp(contact_xy[j], back_xy[j], i as f64 / nr as f64));
        }
        let chain: Vec<usize> = std::iter::once(contact_junctions[j])
            .chain(start..start + (nr - 1))
            .chain(std::iter::once(back_junctions[j]))
            .collect();
        for (i, w) in chain.windows(2).enumerate() {
            elements.push([w[0], w[1]]);
            member.push(1 + j);
            releases.push([simple && i == 0, simple && i + 1 == nr]);
        }
    }

    // Sections per element: A = b h, I = b h^3 / 12 (docs/scenes.md §1).
    let e: Vec<f64> = member.iter().map(|&m| p.e.of_member(m)).collect();
    let area: Vec<f64> = member
        .iter()
        .map(|&m| p.b.of_member(m) * p.h.of_member(m))
        .collect();
    let inertia: Vec<f64> = member
        .iter()
        .map(|&m| {
            let h = p.h.of_member(m);
            p.b.of_member(m) * h * h * h / 12.0
        })
        .collect();

    let clamped = vec![contact_junctions[0], back_junctions[0]];
    Ok(FinRayMesh {
        nodes,
        elements,
        member,
        releases,
        e,
        area,
        inertia,
        contact_junctions,
        back_junctions,
        tip,
        clamped,
        width,
        top_angle: (width / height).atan(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const TOL: f64 = 1e-12;

    fn length(m: &FinRayMesh, el: usize) -> f64 {
        let [a, b] = m.elements[el];
        let (pa, pb) = (m.nodes[a], m.nodes[b]);
        ((pb[0] - pa[0]).powi(2) + (pb[1] - pa[1]).powi(2)).sqrt()
    }

    fn on_back_line(m: &FinRayMesh, h: f64, node: usize) -> bool {
        let [x, y] = m.nodes[node];
        (x / m.width + y / h - 1.0).abs() < 1e-12
    }

    fn params_with(f: impl FnOnce(&mut FinRayParams)) -> FinRayParams {
        let mut p = FinRayParams::default();
        f(&mut p);
        p
    }

    fn is_geometry(r: Result<FinRayMesh>) -> Option<String> {
        match r {
            Err(Error::Geometry(msg)) => Some(msg),
            _ => None,
        }
    }

    fn is_invalid_input(r: Result<FinRayMesh>) -> Option<String> {
        match r {
            Err(Error::InvalidInput(msg)) => Some(msg),
            _ => None,
        }
    }

    #[test]
    fn default_params_are_the_papers() {
        let p = FinRayParams::default();
        assert_eq!(p.height, 0.072);
        assert_eq!(p.width, None);
        assert_eq!(p.top_angle, None);
        assert_eq!(p.n_crossbeams, 4);
        assert_eq!(p.inclination, 0.0);
        assert_eq!(p.connection, Connection::Rigid);
        assert_eq!(p.e, MemberValues::uniform(2e7));
        assert_eq!(p.b, MemberValues::uniform(0.020));
        assert_eq!(p.h, MemberValues::uniform(0.001));
        assert_eq!(p.elems_per_segment, 4);
    }

    #[test]
    fn default_finger_junction_coordinates() {
        let p = FinRayParams::default();
        let m = build(&p).expect("default finger builds");
        let h = 0.072;
        assert!((m.width - 0.040).abs() < TOL);
        assert!((m.top_angle - (0.040f64 / 0.072).atan()).abs() < TOL);
        assert_eq!(m.contact_junctions.len(), 6);
        assert_eq!(m.back_junctions.len(), 6);
        for j in 0..=4 {
            let [x, y] = m.nodes[m.contact_junctions[j]];
            assert!(x.abs() < TOL);
            assert!((y - j as f64 * h / 5.0).abs() < TOL, "C{j} at y = {y}");
        }
        // phi = 0: the ribs are horizontal, Bj at the same height as Cj on the back line.
        for j in 1..=4 {
            let node = m.back_junctions[j];
            assert!(on_back_line(&m, h, node), "B{j} on the back line");
            let [x, y] = m.nodes[node];
            let yj = j as f64 * h / 5.0;
            assert!((y - yj).abs() < TOL);
            assert!((x - 0.040 * (1.0 - yj / h)).abs() < TOL);
        }
        assert_eq!(m.nodes[m.back_junctions[0]], [0.040, 0.0]);
        assert_eq!(m.nodes[m.tip], [0.0, h]);
        assert_eq!(m.contact_junctions[5], m.tip);
        assert_eq!(m.back_junctions[5], m.tip);
        assert_eq!(m.clamped, vec![m.contact_junctions[0], m.back_junctions[0]]);
        assert_eq!(m.nodes[m.clamped[0]], [0.0, 0.0]);
    }

    #[test]
    fn node_and_element_counts_for_k_ribs_and_n_elements_per_segment() {
        for k in [0usize, 1, 2, 4, 7] {
            for n in [1usize, 2, 3, 5] {
                let p = params_with(|p| {
                    p.n_crossbeams = k;
                    p.elems_per_segment = n;
                });
                let m = build(&p).expect("builds");
                let n_elems = n * (2 * (k + 1) + k);
                let n_nodes = ((k + 1) * n + 1) + (k + 1) * n + k * (n - 1);
                assert_eq!(m.elements.len(), n_elems, "k = {k}, n = {n}");
                assert_eq!(m.nodes.len(), n_nodes, "k = {k}, n = {n}");
                for v in [&m.member.len(), &m.releases.len(), &m.e.len()] {
                    assert_eq!(*v, n_elems);
                }
                assert_eq!(m.area.len(), n_elems);
                assert_eq!(m.inertia.len(), n_elems);
                assert_eq!(m.contact_junctions.len(), k + 2);
                assert_eq!(m.back_junctions.len(), k + 2);
                // Every node is used by some element and every index is in range.
                let mut used = vec![false; m.nodes.len()];
                for el in &m.elements {
                    for &a in el {
                        assert!(a < m.nodes.len());
                        used[a] = true;
                    }
                }
                assert!(used.iter().all(|&u| u));
            }
        }
    }

    #[test]
    fn zero_ribs_gives_two_sides_meeting_at_the_tip() {
        let p = params_with(|p| {
            p.n_crossbeams = 0;
            p.elems_per_segment = 3;
        });
        let m = build(&p).expect("builds");
        assert_eq!(m.elements.len(), 6);
        assert_eq!(m.nodes.len(), 7);
        assert_eq!(m.contact_junctions, vec![0, 3]);
        assert_eq!(m.back_junctions, vec![4, 3]);
        assert_eq!(m.tip, 3);
        assert_eq!(m.elements[5], [6, 3]);
        assert!(m.member.iter().all(|&g| g <= MEMBER_BACK));
    }

    #[test]
    fn node_order_and_element_orientation_follow_the_convention() {
        let p = params_with(|p| p.inclination = 10f64.to_radians());
        let m = build(&p).expect("builds");
        let (k, n) = (4usize, 4usize);
        let n_contact = (k + 1) * n + 1;
        // Contact nodes: x = 0, strictly rising, T last.
        for i in 0..n_contact {
            assert!(m.nodes[i][0].abs() < TOL);
            if i > 0 {
                assert!(m.nodes[i][1] > m.nodes[i - 1][1]);
            }
        }
        assert_eq!(m.tip, n_contact - 1);
        // Back nodes: on the back line, strictly rising, starting at B0.
        for i in n_contact..n_contact + (k + 1) * n {
            assert!(on_back_line(&m, p.height, i));
            if i > n_contact {
                assert!(m.nodes[i][1] > m.nodes[i - 1][1]);
            }
        }
        assert_eq!(m.back_junctions[0], n_contact);
        // Elements: sides run upward, ribs from the contact side to the back side.
        for (el, &[a, b]) in m.elements.iter().enumerate() {
            match m.member[el] {
                MEMBER_CONTACT | MEMBER_BACK => assert!(m.nodes[b][1] > m.nodes[a][1]),
                _ => assert!(m.nodes[b][0] > m.nodes[a][0]),
            }
        }
        // Rib j: the interior nodes follow in order, ends are the shared junction nodes.
        let mut next = n_contact + (k + 1) * n;
        for j in 1..=k {
            let els: Vec<usize> = (0..m.elements.len())
                .filter(|&e| m.member[e] == 1 + j)
                .collect();
            assert_eq!(els.len(), n);
            assert_eq!(m.elements[els[0]][0], m.contact_junctions[j]);
            assert_eq!(m.elements[els[n - 1]][1], m.back_junctions[j]);
            for w in els.windows(2) {
                assert_eq!(m.elements[w[0]][1], m.elements[w[1]][0]);
            }
            for &e in &els[1..] {
                assert_eq!(m.elements[e][0], next);
                next += 1;
            }
        }
        assert_eq!(next, m.nodes.len());
    }

    #[test]
    fn every_element_has_positive_length_and_segments_have_equal_elements() {
        for phi_deg in [-10.0f64, 0.0, 10.0, 45.0] {
            for conn in [Connection::Rigid, Connection::Simple] {
                let p = params_with(|p| {
                    p.inclination = phi_deg.to_radians();
                    p.connection = conn;
                    p.elems_per_segment = 5;
                });
                let m = build(&p).expect("builds");
                let n = 5;
                assert_eq!(m.elements.len() % n, 0);
                // Elements are grouped by segment: n consecutive elements each.
                for seg in 0..m.elements.len() / n {
                    let l0 = length(&m, seg * n);
                    assert!(l0 > 0.0);
                    for i in 1..n {
                        let l = length(&m, seg * n + i);
                        assert!((l - l0).abs() < 1e-12 * l0.max(1.0), "segment {seg}");
                        assert_eq!(m.member[seg * n + i], m.member[seg * n]);
                    }
                }
            }
        }
    }

    #[test]
    fn positive_inclination_makes_each_rib_rise_toward_the_back_side() {
        let phi = 10f64.to_radians();
        let p = params_with(|p| p.inclination = phi);
        let m = build(&p).expect("builds");
        for j in 1..=4 {
            let c = m.nodes[m.contact_junctions[j]];
            let b = m.nodes[m.back_junctions[j]];
            assert!(b[1] > c[1], "rib {j} rises");
            assert!(on_back_line(&m, p.height, m.back_junctions[j]));
            let angle = (b[1] - c[1]).atan2(b[0] - c[0]);
            assert!((angle - phi).abs() < 1e-12, "rib {j} angle {angle}");
        }
        // And a negative inclination makes them fall.
        let p = params_with(|p| p.inclination = -phi);
        let m = build(&p).expect("builds");
        for j in 1..=4 {
            let c = m.nodes[m.contact_junctions[j]];
            let b = m.nodes[m.back_junctions[j]];
            assert!(b[1] < c[1], "rib {j} falls");
        }
    }

    #[test]
    fn top_angle_30_degrees_gives_width_h_tan_30() {
        let a = 30f64.to_radians();
        let p = params_with(|p| p.top_angle = Some(a));
        let m = build(&p).expect("builds");
        assert!((m.width - 0.072 * a.tan()).abs() < TOL);
        assert!((m.top_angle - a).abs() < TOL);
        assert!((m.nodes[m.back_junctions[0]][0] - 0.072 * a.tan()).abs() < TOL);
    }

    #[test]
    fn explicit_width_is_used() {
        let p = params_with(|p| p.width = Some(0.05));
        let m = build(&p).expect("builds");
        assert_eq!(m.width, 0.05);
        assert_eq!(m.nodes[m.back_junctions[0]], [0.05, 0.0]);
    }

    #[test]
    fn simple_connection_releases_only_rib_end_elements_at_junction_ends() {
        let p = params_with(|p| p.connection = Connection::Simple);
        let m = build(&p).expect("builds");
        let n = p.elems_per_segment;
        for j in 1..=4 {
            let els: Vec<usize> = (0..m.elements.len())
                .filter(|&e| m.member[e] == 1 + j)
                .collect();
            for (i, &e) in els.iter().enumerate() {
                let expect = [i == 0, i + 1 == n];
                assert_eq!(m.releases[e], expect, "rib {j} element {i}");
            }
            // The released ends are exactly the junction nodes.
            assert_eq!(m.elements[els[0]][0], m.contact_junctions[j]);
            assert_eq!(m.elements[els[n - 1]][1], m.back_junctions[j]);
        }
        for (e, r) in m.releases.iter().enumerate() {
            if m.member[e] <= MEMBER_BACK {
                assert_eq!(*r, [false, false]);
            }
        }
        let count: usize = m
            .releases
            .iter()
            .map(|r| r.iter().filter(|&&b| b).count())
            .sum();
        assert_eq!(count, 2 * 4);
    }

    #[test]
    fn simple_connection_with_one_element_ribs_releases_both_ends() {
        let p = params_with(|p| {
            p.connection = Connection::Simple;
            p.elems_per_segment = 1;
        });
        let m = build(&p).expect("builds");
        for (e, r) in m.releases.iter().enumerate() {
            let expect = m.member[e] > MEMBER_BACK;
            assert_eq!(*r, [expect, expect]);
        }
    }

    #[test]
    fn rigid_connection_has_no_releases() {
        let m = build(&FinRayParams::default()).expect("builds");
        assert!(m.releases.iter().all(|r| *r == [false, false]));
    }

    #[test]
    fn rib_descending_into_the_base_is_a_geometry_error() {
        // phi = -30 deg: rib 1 (from y = H/5) would reach the back line below y = 0.
        let p = params_with(|p| p.inclination = (-30f64).to_radians());
        let msg = is_geometry(build(&p)).expect("geometry error");
        assert!(msg.contains("rib 1"), "{msg}");
        assert!(msg.contains("B0"), "{msg}");
    }

    #[test]
    fn steep_descending_rib_that_never_meets_the_back_side_is_a_geometry_error() {
        // phi = -80 deg with k = 4: the ray runs away from the back line.
        let p = params_with(|p| p.inclination = (-80f64).to_radians());
        let msg = is_geometry(build(&p)).expect("geometry error");
        assert!(msg.contains("rib 1"), "{msg}");
        assert!(msg.contains("never meets"), "{msg}");
    }

    #[test]
    fn nearly_vertical_rib_hitting_the_tip_is_a_geometry_error() {
        // phi just below 90 deg: every rib would end within 1e-9 H of the tip.
        let p = params_with(|p| p.inclination = std::f64::consts::FRAC_PI_2 - 1e-12);
        let msg = is_geometry(build(&p)).expect("geometry error");
        assert!(msg.contains("rib 1"), "{msg}");
        assert!(msg.contains("tip"), "{msg}");
    }

    #[test]
    fn steep_rising_ribs_still_meet_the_back_side_below_the_tip() {
        // A ray from Cj rising to the right can only leave the triangle through the back
        // side, so phi = +80 deg is valid geometry: all Bj strictly between B0 and T.
        let p = params_with(|p| p.inclination = 80f64.to_radians());
        let m = build(&p).expect("builds");
        let mut prev = 0.0;
        for j in 1..=4 {
            let [_, y] = m.nodes[m.back_junctions[j]];
            assert!(y > prev && y < p.height);
            prev = y;
        }
    }

    #[test]
    fn ribs_crossing_or_coinciding_is_a_geometry_error() {
        // Parallel ribs never cross, so exercise the ordering check directly.
        let ends = rib_ends(0.072, 0.040, 3, 0.0).expect("valid");
        assert!(ends.windows(2).all(|w| w[1][1] > w[0][1]));
        // Many ribs so steep their ends crowd within the margin of each other near T.
        let r = rib_ends(0.072, 0.040, 1000, std::f64::consts::FRAC_PI_2 - 1e-9);
        match r {
            Err(Error::Geometry(msg)) => assert!(msg.contains("rib"), "{msg}"),
            other => panic!("expected a geometry error, got {other:?}"),
        }
    }

    #[test]
    fn per_segment_counts_mesh_each_segment_and_keep_junctions() {
        let k = 2;
        let counts = vec![1, 3, 2, 2, 1, 4, 5, 1]; // contact 0..=2, back 0..=2, ribs 1..=2
        let p = params_with(|p| {
            p.n_crossbeams = k;
            p.segment_elems = counts.clone();
        });
        let mesh = build(&p).unwrap();
        assert_eq!(mesh.elements.len(), counts.iter().sum::<usize>());
        let uniform = build(&params_with(|p| {
            p.n_crossbeams = k;
            p.elems_per_segment = 1;
        }))
        .unwrap();
        // Junctions sit at the same coordinates as on the uniform mesh.
        for (a, b) in mesh
            .contact_junctions
            .iter()
            .zip(&uniform.contact_junctions)
        {
            assert_eq!(mesh.nodes[*a], uniform.nodes[*b]);
        }
        for (a, b) in mesh.back_junctions.iter().zip(&uniform.back_junctions) {
            assert_eq!(mesh.nodes[*a], uniform.nodes[*b]);
        }
        // Each rib has its own count of elements.
        for (j, &c) in counts[2 * k + 2..].iter().enumerate() {
            assert_eq!(mesh.member.iter().filter(|&&m| m == 2 + j).count(), c);
        }
        let bad = params_with(|p| {
            p.n_crossbeams = k;
            p.segment_elems = vec![1; 7];
        });
        assert!(matches!(build(&bad), Err(Error::InvalidInput(_))));
        let zero = params_with(|p| {
            p.n_crossbeams = k;
            p.segment_elems = vec![1, 1, 1, 0, 1, 1, 1, 1];
        });
        assert!(
            matches!(build(&zero), Err(Error::InvalidInput(m)) if m.contains("segment_elems[3]"))
        );
    }

    #[test]
    fn non_positive_dimensions_are_a_geometry_error() {
        let cases = [
            params_with(|p| p.height = 0.0),
            params_with(|p| p.height = -1.0),
            params_with(|p| p.width = Some(0.0)),
            params_with(|p| p.top_angle = Some(0.0)),
            params_with(|p| p.top_angle = Some(std::f64::consts::FRAC_PI_2)),
            params_with(|p| p.top_angle = Some(-0.1)),
        ];
        for p in cases {
            assert!(matches!(build(&p), Err(Error::Geometry(_))), "{p:?}");
        }
    }

    #[test]
    fn vertical_or_overturned_ribs_are_a_geometry_error() {
        for phi in [
            std::f64::consts::FRAC_PI_2,
            -std::f64::consts::FRAC_PI_2,
            -2.0,
            2.0,
        ] {
            let p = params_with(|p| p.inclination = phi);
            match build(&p) {
                Err(Error::Geometry(msg)) => assert!(msg.contains("inclination"), "{msg}"),
                other => panic!("phi = {phi}: expected a geometry error, got {other:?}"),
            }
        }
    }

    #[test]
    fn invalid_numbers_return_invalid_input_naming_the_parameter() {
        let cases: Vec<(FinRayParams, &str)> = vec![
            (params_with(|p| p.height = f64::NAN), "height"),
            (params_with(|p| p.height = f64::INFINITY), "height"),
            (params_with(|p| p.width = Some(f64::INFINITY)), "width"),
            (params_with(|p| p.width = Some(f64::NAN)), "width"),
            (params_with(|p| p.top_angle = Some(f64::NAN)), "top_angle"),
            (
                params_with(|p| {
                    p.width = Some(0.04);
                    p.top_angle = Some(0.5);
                }),
                "top_angle",
            ),
            (params_with(|p| p.inclination = f64::NAN), "inclination"),
            (
                params_with(|p| p.elems_per_segment = 0),
                "elems_per_segment",
            ),
            (
                params_with(|p| p.elems_per_segment = usize::MAX),
                "elems_per_segment",
            ),
            (params_with(|p| p.n_crossbeams = 1001), "n_crossbeams"),
            (params_with(|p| p.e.ribs = 0.0), "e.ribs"),
            (params_with(|p| p.e.contact = f64::NAN), "e.contact"),
            (params_with(|p| p.b.back = -0.02), "b.back"),
            (params_with(|p| p.b.ribs = f64::INFINITY), "b.ribs"),
            (params_with(|p| p.h.contact = -1.0), "h.contact"),
            (params_with(|p| p.h.back = 0.0), "h.back"),
        ];
        for (p, name) in cases {
            let msg = is_invalid_input(build(&p))
                .unwrap_or_else(|| panic!("expected InvalidInput for {name}: {p:?}"));
            assert!(msg.contains(name), "message {msg:?} should name {name}");
        }
        // The largest accepted number of ribs still builds.
        let p = params_with(|p| {
            p.n_crossbeams = 1000;
            p.elems_per_segment = 1;
        });
        assert!(build(&p).is_ok());
    }

    #[test]
    fn sections_are_b_h_and_b_h_cubed_over_12_per_member() {
        let m = build(&FinRayParams::default()).expect("builds");
        let (b, h) = (0.020, 0.001);
        for e in 0..m.elements.len() {
            assert_eq!(m.e[e], 2e7);
            assert!((m.area[e] - b * h).abs() < 1e-18);
            assert!((m.inertia[e] - b * h * h * h / 12.0).abs() < 1e-24);
        }
    }

    #[test]
    fn per_member_overrides_land_on_the_right_elements() {
        let p = params_with(|p| {
            p.e = MemberValues {
                contact: 1e7,
                back: 2e7,
                ribs: 3e7,
            };
            p.b = MemberValues {
                contact: 0.01,
                back: 0.02,
                ribs: 0.03,
            };
            p.h = MemberValues {
                contact: 0.001,
                back: 0.002,
                ribs: 0.003,
            };
        });
        let m = build(&p).expect("builds");
        let mut seen = [0usize; 3];
        for e in 0..m.elements.len() {
            let (ee, b, h, g) = match m.member[e] {
                MEMBER_CONTACT => (1e7, 0.01, 0.001, 0),
                MEMBER_BACK => (2e7, 0.02, 0.002, 1),
                _ => (3e7, 0.03, 0.003, 2),
            };
            seen[g] += 1;
            assert_eq!(m.e[e], ee);
            assert!((m.area[e] - b * h).abs() < 1e-15 * b * h);
            assert!((m.inertia[e] - b * h * h * h / 12.0).abs() < 1e-15 * b * h * h * h);
        }
        assert_eq!(seen, [20, 20, 16]);
    }

    #[test]
    fn member_values_uniform_sets_all_three() {
        let v = MemberValues::uniform(3.5);
        assert_eq!(
            v,
            MemberValues {
                contact: 3.5,
                back: 3.5,
                ribs: 3.5
            }
        );
    }
}
