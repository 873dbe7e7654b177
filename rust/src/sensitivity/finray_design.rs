//! The Fin-Ray finger as a function of continuous design variables, with the exact
//! derivatives of its mesh ([`DesignField`]) for each.
//!
//! Variables (SI): thickness of the contact side `h_contact`, of the back side `h_back` and of
//! each rib `h_rib{j}` [m]; the height of each rib's contact-side junction `y_rib{j}` [m]
//! (Cj = (0, y_j); [`crate::finray`] puts them at j·H/(k+1)); the top angle `top_angle`
//! [rad] (W = H tan a); the rib inclination `inclination` [rad]. The rest (H, E, b per member,
//! k, connection, elements per segment) is fixed by the [`FinRayParams`] the design starts
//! from. The mesh topology (node order, connectivity, releases) is that of
//! [`crate::finray::build`]; every node is a fixed fraction of the way between two junctions,
//! so dX/dp is the same interpolation of the junctions' derivatives, which come from the
//! junction formulas (docs/scenes.md §1) over dual numbers.

use super::dual::HD;
use super::DesignField;
use crate::error::{Error, Result};
use crate::finray::{self, FinRayMesh, FinRayParams, MEMBER_BACK, MEMBER_CONTACT};
use crate::model::Model;

/// One continuous design variable of a Fin-Ray finger (rib index j = 1..k).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variable {
    HContact,
    HBack,
    HRib(usize),
    RibHeight(usize),
    TopAngle,
    Inclination,
}

impl Variable {
    /// The variable's name: h_contact, h_back, h_rib{j}, y_rib{j}, top_angle, inclination.
    pub fn name(&self) -> String {
        match self {
            Self::HContact => "h_contact".into(),
            Self::HBack => "h_back".into(),
            Self::HRib(j) => format!("h_rib{j}"),
            Self::RibHeight(j) => format!("y_rib{j}"),
            Self::TopAngle => "top_angle".into(),
            Self::Inclination => "inclination".into(),
        }
    }

    /// Parse a name (see [`Variable::name`]) for a finger with `k` ribs.
    pub fn parse(name: &str, k: usize) -> Result<Self> {
        let rib = |s: &str| -> Result<usize> {
            match s.parse::<usize>() {
                Ok(j) if (1..=k).contains(&j) => Ok(j),
                _ => Err(Error::InvalidInput(format!(
                    "design variable {name:?}: rib index must be 1..{k}"
                ))),
            }
        };
        Ok(match name {
            "h_contact" => Self::HContact,
            "h_back" => Self::HBack,
            "top_angle" => Self::TopAngle,
            "inclination" => Self::Inclination,
            _ if name.starts_with("h_rib") => Self::HRib(rib(&name[5..])?),
            _ if name.starts_with("y_rib") => Self::RibHeight(rib(&name[5..])?),
            _ => {
                return Err(Error::InvalidInput(format!(
                    "unknown design variable {name:?}: use h_contact, h_back, h_rib<j>, y_rib<j>, \
                     top_angle, inclination"
                )))
            }
        })
    }
}

/// Values of all continuous variables of a finger with k ribs (SI: m, rad).
#[derive(Clone, Debug, PartialEq)]
pub struct DesignValues {
    pub h_contact: f64,
    pub h_back: f64,
    /// per rib j = 1..k
    pub h_ribs: Vec<f64>,
    /// contact-side junction height y_j of rib j = 1..k [m]
    pub rib_heights: Vec<f64>,
    pub top_angle: f64,
    pub inclination: f64,
}

impl DesignValues {
    pub fn get(&self, v: Variable) -> f64 {
        match v {
            Variable::HContact => self.h_contact,
            Variable::HBack => self.h_back,
            Variable::HRib(j) => self.h_ribs[j - 1],
            Variable::RibHeight(j) => self.rib_heights[j - 1],
            Variable::TopAngle => self.top_angle,
            Variable::Inclination => self.inclination,
        }
    }

    pub fn set(&mut self, v: Variable, x: f64) {
        match v {
            Variable::HContact => self.h_contact = x,
            Variable::HBack => self.h_back = x,
            Variable::HRib(j) => self.h_ribs[j - 1] = x,
            Variable::RibHeight(j) => self.rib_heights[j - 1] = x,
            Variable::TopAngle => self.top_angle = x,
            Variable::Inclination => self.inclination = x,
        }
    }
}

/// Which junction a node interpolates: contact junction Cj (j = 0..k+1, C_{k+1} = T) or back
/// junction Bj (j = 0..k+1, B_{k+1} = T).
#[derive(Clone, Copy, Debug)]
enum Junction {
    C(usize),
    B(usize),
}

/// A Fin-Ray finger's fixed data and mesh topology; [`FinRayDesign::mesh`] gives the mesh of
/// any [`DesignValues`], [`FinRayDesign::fields`] its derivatives.
#[derive(Clone, Debug)]
pub struct FinRayDesign {
    params: FinRayParams,
    topology: FinRayMesh,
    /// per node: (from, to, fraction)
    node_map: Vec<(Junction, Junction, f64)>,
}

/// Contact junctions C0..C_{k+1} and back junctions B0..B_{k+1}, with derivative parts.
type Junctions = (Vec<[HD; 2]>, Vec<[HD; 2]>);

/// Relative margin (times H) of the geometry checks, as in [`crate::finray`].
const REL_MARGIN: f64 = 1e-9;

impl FinRayDesign {
    /// The design space around `params` (its k, connection, H, E, b and mesh counts).
    pub fn new(params: &FinRayParams) -> Result<Self> {
        // Topology only: horizontal ribs always meet the back side.
        let mut p = params.clone();
        p.inclination = 0.0;
        let topology = finray::build(&p)?;
        let k = p.n_crossbeams;
        let counts: Vec<usize> = if p.segment_elems.is_empty() {
            vec![p.elems_per_segment; 3 * k + 2]
        } else {
            p.segment_elems.clone()
        };
        let mut node_map = Vec::with_capacity(topology.nodes.len());
        for s in 0..=k {
            for i in 0..counts[s] {
                node_map.push((
                    Junction::C(s),
                    Junction::C(s + 1),
                    i as f64 / counts[s] as f64,
                ));
            }
        }
        node_map.push((Junction::C(k + 1), Junction::C(k + 1), 0.0));
        for s in 0..=k {
            let n = counts[k + 1 + s];
            for i in 0..n {
                node_map.push((Junction::B(s), Junction::B(s + 1), i as f64 / n as f64));
            }
        }
        for j in 1..=k {
            let nr = counts[2 * k + 1 + j];
            for i in 1..nr {
                node_map.push((Junction::C(j), Junction::B(j), i as f64 / nr as f64));
            }
        }
        if node_map.len() != topology.nodes.len() {
            return Err(Error::InvalidInput(format!(
                "internal: design node map has {} nodes, the mesh {}",
                node_map.len(),
                topology.nodes.len()
            )));
        }
        Ok(Self {
            params: params.clone(),
            topology,
            node_map,
        })
    }

    pub fn params(&self) -> &FinRayParams {
        &self.params
    }

    pub fn n_crossbeams(&self) -> usize {
        self.params.n_crossbeams
    }

    /// The values of `params` (rib heights j·H/(k+1), the ribs' common thickness, the top
    /// angle from the width when only the width is given).
    pub fn initial_values(&self) -> DesignValues {
        let p = &self.params;
        let k = p.n_crossbeams;
        DesignValues {
            h_contact: p.h.contact,
            h_back: p.h.back,
            h_ribs: vec![p.h.ribs; k],
            rib_heights: (1..=k)
                .map(|j| j as f64 * p.height / (k as f64 + 1.0))
                .collect(),
            top_angle: self.topology.top_angle,
            inclination: p.inclination,
        }
    }

    /// All variables of the design, in the order h_contact, h_back, h_rib1..k, y_rib1..k,
    /// top_angle, inclination.
    pub fn all_variables(&self) -> Vec<Variable> {
        let k = self.n_crossbeams();
        let mut v = vec![Variable::HContact, Variable::HBack];
        v.extend((1..=k).map(Variable::HRib));
        v.extend((1..=k).map(Variable::RibHeight));
        v.extend([Variable::TopAngle, Variable::Inclination]);
        v
    }

    fn check(&self, v: &DesignValues) -> Result<()> {
        let k = self.n_crossbeams();
        if v.h_ribs.len() != k || v.rib_heights.len() != k {
            return Err(Error::InvalidInput(format!(
                "a design with {k} ribs needs {k} rib thicknesses and {k} rib heights, got {} and {}",
                v.h_ribs.len(),
                v.rib_heights.len()
            )));
        }
        let hs = [("h_contact", v.h_contact), ("h_back", v.h_back)]
            .into_iter()
            .chain(v.h_ribs.iter().map(|&h| ("h_rib", h)));
        for (name, h) in hs {
            if !(h.is_finite() && h > 0.0) {
                return Err(Error::InvalidInput(format!(
                    "thickness {name} = {h} m must be finite and > 0"
                )));
            }
        }
        for (name, x) in [("top_angle", v.top_angle), ("inclination", v.inclination)]
            .into_iter()
            .chain(v.rib_heights.iter().map(|&y| ("y_rib", y)))
        {
            if !x.is_finite() {
                return Err(Error::InvalidInput(format!("{name} = {x} must be finite")));
            }
        }
        if !(v.top_angle > 0.0 && v.top_angle < std::f64::consts::FRAC_PI_2) {
            return Err(Error::Geometry(format!(
                "top_angle = {} rad must be in (0, pi/2)",
                v.top_angle
            )));
        }
        if v.inclination.abs() >= std::f64::consts::FRAC_PI_2 {
            return Err(Error::Geometry(format!(
                "inclination = {} rad: ribs need |inclination| < 90 deg",
                v.inclination
            )));
        }
        let h = self.params.height;
        let margin = REL_MARGIN * h;
        let mut prev = 0.0;
        for (j, &y) in v.rib_heights.iter().enumerate() {
            if !(y > prev + margin && y < h - margin) {
                return Err(Error::Geometry(format!(
                    "rib {} starts at y = {y} m: rib heights must rise strictly inside (0, H = {h} m)",
                    j + 1
                )));
            }
            prev = y;
        }
        Ok(())
    }

    /// Junction coordinates (contact C0..C_{k+1}, back B0..B_{k+1}) with ε₁ parts the
    /// derivatives along `seed` (None: values only); checks that each rib meets the back side
    /// strictly between B0 and T and that the back junctions rise.
    fn junctions(&self, v: &DesignValues, seed: Option<Variable>) -> Result<Junctions> {
        let var = |x: f64, me: Variable| HD::new(x, if seed == Some(me) { 1.0 } else { 0.0 }, 0.0);
        let k = self.n_crossbeams();
        let h = HD::c(self.params.height);
        let a = var(v.top_angle, Variable::TopAngle);
        let phi = var(v.inclination, Variable::Inclination);
        let w = h * a.tan();
        let (s, c) = (phi.sin(), phi.cos());
        let denom = c / w + s / h;
        let tip = [HD::c(0.0), h];
        let mut contact = vec![[HD::c(0.0), HD::c(0.0)]];
        let mut back = vec![[w, HD::c(0.0)]];
        let margin = REL_MARGIN * h.re;
        let mut prev = 0.0;
        for j in 1..=k {
            let y = var(v.rib_heights[j - 1], Variable::RibHeight(j));
            let t = (HD::c(1.0) - y / h) / denom;
            let xb = t * c;
            let yb = y + t * s;
            if !(denom.re > 0.0 && t.re > margin && yb.re > margin && yb.re < h.re - margin) {
                return Err(Error::Geometry(format!(
                    "rib {j} (from (0, {} m) at inclination {:.3} deg) does not meet the back side \
                     strictly between B0 and T",
                    y.re,
                    v.inclination.to_degrees()
                )));
            }
            if yb.re <= prev + margin {
                return Err(Error::Geometry(format!(
                    "rib {j} meets the back side at y = {} m, not above rib {}'s end: the ribs \
                     would cross",
                    yb.re,
                    j - 1
                )));
            }
            prev = yb.re;
            contact.push([HD::c(0.0), y]);
            back.push([xb, yb]);
        }
        contact.push(tip);
        back.push(tip);
        Ok((contact, back))
    }

    fn node_coordinates(&self, contact: &[[HD; 2]], back: &[[HD; 2]]) -> Vec<[HD; 2]> {
        let at = |j: Junction| match j {
            Junction::C(i) => contact[i],
            Junction::B(i) => back[i],
        };
        self.node_map
            .iter()
            .map(|&(a, b, f)| {
                let (pa, pb) = (at(a), at(b));
                [pa[0] + (pb[0] - pa[0]) * f, pa[1] + (pb[1] - pa[1]) * f]
            })
            .collect()
    }

    /// Thickness h [m] of member `member` (0 contact, 1 back, 1 + j rib j).
    fn thickness(v: &DesignValues, member: usize) -> f64 {
        match member {
            MEMBER_CONTACT => v.h_contact,
            MEMBER_BACK => v.h_back,
            m => v.h_ribs[m - 2],
        }
    }

    fn member_e_b(&self, member: usize) -> (f64, f64) {
        let p = &self.params;
        match member {
            MEMBER_CONTACT => (p.e.contact, p.b.contact),
            MEMBER_BACK => (p.e.back, p.b.back),
            _ => (p.e.ribs, p.b.ribs),
        }
    }

    /// The finger's mesh for values `v` (validated: thicknesses > 0, rib heights rising
    /// inside (0, H), every rib meeting the back side strictly between B0 and T).
    pub fn mesh(&self, v: &DesignValues) -> Result<FinRayMesh> {
        self.check(v)?;
        let (contact, back) = self.junctions(v, None)?;
        let mut mesh = self.topology.clone();
        mesh.nodes = self
            .node_coordinates(&contact, &back)
            .iter()
            .map(|p| [p[0].re, p[1].re])
            .collect();
        for (k, &m) in mesh.member.iter().enumerate() {
            let h = Self::thickness(v, m);
            let (_, b) = self.member_e_b(m);
            mesh.area[k] = b * h;
            mesh.inertia[k] = b * h * h * h / 12.0;
        }
        mesh.width = back[0][0].re;
        mesh.top_angle = v.top_angle;
        Ok(mesh)
    }

    /// The model (C0, B0 clamped) of the finger for values `v`.
    pub fn model(&self, v: &DesignValues) -> Result<Model> {
        Model::new(self.mesh(v)?.model_spec())
    }

    /// The derivative fields of the mesh at `v` for `vars` (in that order).
    pub fn fields(&self, v: &DesignValues, vars: &[Variable]) -> Result<Vec<DesignField>> {
        self.check(v)?;
        let mesh = &self.topology;
        vars.iter()
            .map(|&var| {
                let mut f = DesignField::zero(&var.name(), mesh.nodes.len(), mesh.elements.len());
                match var {
                    Variable::HContact | Variable::HBack | Variable::HRib(_) => {
                        for (k, &m) in mesh.member.iter().enumerate() {
                            let mine = match var {
                                Variable::HContact => m == MEMBER_CONTACT,
                                Variable::HBack => m == MEMBER_BACK,
                                Variable::HRib(j) => m == 1 + j,
                                _ => false,
                            };
                            if mine {
                                let h = Self::thickness(v, m);
                                let (e, b) = self.member_e_b(m);
                                f.dea[k] = e * b;
                                f.dei[k] = e * b * h * h / 4.0;
                            }
                        }
                    }
                    _ => {
                        let (c, b) = self.junctions(v, Some(var))?;
                        for (d, p) in f.dx.iter_mut().zip(self.node_coordinates(&c, &b)) {
                            *d = [p[0].e1, p[1].e1];
                        }
                    }
                }
                Ok(f)
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::finray::Connection;

    #[test]
    fn initial_values_reproduce_the_generator_mesh() {
        for (k, phi, conn) in [
            (4, 0.0, Connection::Rigid),
            (2, -0.17, Connection::Simple),
            (3, 0.3, Connection::Rigid),
        ] {
            let p = FinRayParams {
                n_crossbeams: k,
                inclination: phi,
                top_angle: Some(0.6),
                connection: conn,
                elems_per_segment: 3,
                ..FinRayParams::default()
            };
            let reference = finray::build(&p).unwrap();
            let d = FinRayDesign::new(&p).unwrap();
            let m = d.mesh(&d.initial_values()).unwrap();
            assert_eq!(m.elements, reference.elements);
            assert_eq!(m.releases, reference.releases);
            for (a, b) in m.nodes.iter().zip(&reference.nodes) {
                assert!((a[0] - b[0]).abs() < 1e-15 && (a[1] - b[1]).abs() < 1e-15);
            }
            for (a, b) in m.inertia.iter().zip(&reference.inertia) {
                assert!((a - b).abs() <= 1e-15 * b);
            }
        }
    }

    #[test]
    fn node_fields_equal_central_differences_of_the_mesh() {
        let p = FinRayParams {
            n_crossbeams: 3,
            inclination: 0.1,
            top_angle: Some(0.5),
            ..FinRayParams::default()
        };
        let d = FinRayDesign::new(&p).unwrap();
        let v0 = d.initial_values();
        let vars = d.all_variables();
        let fields = d.fields(&v0, &vars).unwrap();
        for (var, f) in vars.iter().zip(&fields) {
            let h = 1e-6 * v0.get(*var).abs().max(1e-3);
            let (mut vp, mut vm) = (v0.clone(), v0.clone());
            vp.set(*var, v0.get(*var) + h);
            vm.set(*var, v0.get(*var) - h);
            let (mp, mm) = (d.mesh(&vp).unwrap(), d.mesh(&vm).unwrap());
            for n in 0..mp.nodes.len() {
                for c in 0..2 {
                    let fd = (mp.nodes[n][c] - mm.nodes[n][c]) / (2.0 * h);
                    assert!(
                        (fd - f.dx[n][c]).abs() < 1e-7,
                        "{} node {n}: {fd} vs {}",
                        var.name(),
                        f.dx[n][c]
                    );
                }
            }
        }
    }

    #[test]
    fn bad_values_are_named_errors() {
        let d = FinRayDesign::new(&FinRayParams::default()).unwrap();
        let mut v = d.initial_values();
        v.rib_heights[2] = v.rib_heights[1];
        assert!(matches!(d.mesh(&v), Err(Error::Geometry(m)) if m.contains("rib 3")));
        let mut v = d.initial_values();
        v.h_ribs[0] = -1.0;
        assert!(matches!(d.mesh(&v), Err(Error::InvalidInput(m)) if m.contains("h_rib")));
        assert!(matches!(
            Variable::parse("h_rib9", 4),
            Err(Error::InvalidInput(_))
        ));
        assert_eq!(
            Variable::parse("y_rib2", 4).unwrap(),
            Variable::RibHeight(2)
        );
    }
}
