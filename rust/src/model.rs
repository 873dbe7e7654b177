//! A validated, immutable planar frame: nodes, elements with their sections and releases,
//! supports, and the numbering of the free degrees of freedom.
//!
//! Each node has three dofs `(u, w, θ)`, global dof `3·node + k`. A dof is *fixed* (a support;
//! eliminated from the system), *dropped* (a rotation no element end is attached to: every
//! incident end is released; eliminated and recovered afterwards) or *free* (numbered
//! `0..n_free`). The sparse pattern and the symbolic factorization are built once, here.

use std::collections::HashSet;
use std::sync::Arc;

use crate::assembly::Pattern;
use crate::element::{self, Geometry, LocalState, Releases, Section};
use crate::error::{dof_name, invalid, Error, Result};
use crate::linalg::Symbolic;

/// Marker for a dof that is not free.
pub const NOT_FREE: usize = usize::MAX;

/// One element: its two nodes, undeformed geometry, section and end releases.
#[derive(Clone, Debug)]
pub struct Element {
    pub nodes: [usize; 2],
    pub geometry: Geometry,
    pub section: Section,
    pub releases: Releases,
}

/// The raw description a `Model` is built from (SI units).
#[derive(Clone, Debug, Default)]
pub struct ModelSpec {
    /// node coordinates (X, Y) [m]
    pub nodes: Vec<[f64; 2]>,
    /// element connectivity (node indices)
    pub elements: Vec<[usize; 2]>,
    /// per element: Young's modulus [Pa], area [m²], second moment of area [m⁴]
    pub e: Vec<f64>,
    pub area: Vec<f64>,
    pub inertia: Vec<f64>,
    /// per node: (u, w, θ) fixed?
    pub fixed: Vec<[bool; 3]>,
    /// per element: moment release at (first, second) node; empty = none
    pub releases: Vec<Releases>,
}

/// A validated frame with its dof numbering, sparse pattern and symbolic factorization.
#[derive(Debug)]
pub struct Model {
    nodes: Vec<[f64; 2]>,
    elements: Vec<Element>,
    /// per global dof: index among the free dofs, or `NOT_FREE`
    free_index: Vec<usize>,
    /// per global dof: fixed by a support
    fixed: Vec<bool>,
    /// nodes whose rotation is dropped, with the (element, end) their rotation is read from
    dropped_rotations: Vec<(usize, usize, usize)>,
    n_free: usize,
    /// bounding-box diagonal of the nodes [m]: the length scale of displacement tests
    size: f64,
    pattern: Pattern,
    symbolic: Arc<Symbolic>,
}

fn check_finite_positive(name: &str, values: &[f64], m: usize) -> Result<()> {
    if values.len() != m {
        return Err(invalid(format!(
            "{name} has {} values, expected one per element ({m})",
            values.len()
        )));
    }
    for (k, &v) in values.iter().enumerate() {
        if !v.is_finite() || v <= 0.0 {
            return Err(invalid(format!(
                "{name} of element {k} must be finite and > 0, got {v}"
            )));
        }
    }
    Ok(())
}

impl Model {
    /// Validate a description and build the model (pattern and symbolic factorization once).
    pub fn new(spec: ModelSpec) -> Result<Self> {
        let n = spec.nodes.len();
        let m = spec.elements.len();
        if n < 2 {
            return Err(invalid(format!("a model needs at least 2 nodes, got {n}")));
        }
        if m == 0 {
            return Err(invalid("a model needs at least 1 element"));
        }
        for (k, p) in spec.nodes.iter().enumerate() {
            if !p[0].is_finite() || !p[1].is_finite() {
                return Err(invalid(format!(
                    "node {k} has a non-finite coordinate ({}, {})",
                    p[0], p[1]
                )));
            }
        }
        check_finite_positive("E", &spec.e, m)?;
        check_finite_positive("A", &spec.area, m)?;
        check_finite_positive("I", &spec.inertia, m)?;
        if spec.fixed.len() != n {
            return Err(invalid(format!(
                "supports give {} nodes, expected {n}",
                spec.fixed.len()
            )));
        }
        let releases = if spec.releases.is_empty() {
            vec![[false, false]; m]
        } else if spec.releases.len() == m {
            spec.releases.clone()
        } else {
            return Err(invalid(format!(
                "releases have {} rows, expected one per element ({m})",
                spec.releases.len()
            )));
        };

        let (lo, hi) = spec.nodes.iter().fold(
            ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]),
            |(lo, hi), p| {
                (
                    [lo[0].min(p[0]), lo[1].min(p[1])],
                    [hi[0].max(p[0]), hi[1].max(p[1])],
                )
            },
        );
        let size = (hi[0] - lo[0]).hypot(hi[1] - lo[1]);

        let mut seen = HashSet::with_capacity(m);
        let mut elements = Vec::with_capacity(m);
        for (k, &[a, b]) in spec.elements.iter().enumerate() {
            if a >= n || b >= n {
                return Err(invalid(format!(
                    "element {k} refers to node {}, but there are only {n} nodes",
                    a.max(b)
                )));
            }
            if a == b {
                return Err(invalid(format!(
                    "element {k} joins node {a} to itself (zero length)"
                )));
            }
            if !seen.insert((a.min(b), a.max(b))) {
                return Err(invalid(format!(
                    "element {k} ({a}, {b}) repeats an earlier element between the same nodes"
                )));
            }
            let geometry = Geometry::new(spec.nodes[a], spec.nodes[b]);
            if !(geometry.l0 > 1e-12 * size) {
                return Err(invalid(format!(
                    "element {k} ({a}, {b}) has zero length (nodes {a} and {b} coincide)"
                )));
            }
            let e = spec.e[k];
            elements.push(Element {
                nodes: [a, b],
                geometry,
                section: Section::euler_bernoulli(e * spec.area[k], e * spec.inertia[k]),
                releases: releases[k],
            });
        }

        // Which nodes are used, and which rotations have an element end attached.
        let mut used = vec![false; n];
        let mut rotation_attached = vec![false; n];
        let mut first_end = vec![None; n];
        for (k, el) in elements.iter().enumerate() {
            for end in 0..2 {
                let node = el.nodes[end];
                used[node] = true;
                if !el.releases[end] {
                    rotation_attached[node] = true;
                }
                first_end[node].get_or_insert((k, end));
            }
        }
        if let Some(k) = used.iter().position(|&u| !u) {
            return Err(invalid(format!("node {k} is not connected to any element")));
        }

        let mut fixed = vec![false; 3 * n];
        for (node, f) in spec.fixed.iter().enumerate() {
            for d in 0..3 {
                fixed[3 * node + d] = f[d];
            }
        }
        let mut free_index = vec![NOT_FREE; 3 * n];
        let mut dropped_rotations = Vec::new();
        let mut n_free = 0;
        for node in 0..n {
            for d in 0..3 {
                let dof = 3 * node + d;
                if fixed[dof] {
                    continue;
                }
                if d == 2 && !rotation_attached[node] {
                    if let Some((k, end)) = first_end[node] {
                        dropped_rotations.push((node, k, end));
                    }
                    continue;
                }
                free_index[dof] = n_free;
                n_free += 1;
            }
        }

        let pattern = Pattern::new(&elements, &free_index, n_free);
        let symbolic = Arc::new(Symbolic::new(n_free, &pattern)?);
        Ok(Self {
            nodes: spec.nodes,
            elements,
            free_index,
            fixed,
            dropped_rotations,
            n_free,
            size,
            pattern,
            symbolic,
        })
    }

    pub fn n_nodes(&self) -> usize {
        self.nodes.len()
    }
    pub fn n_elements(&self) -> usize {
        self.elements.len()
    }
    /// Number of global dofs, 3 per node.
    pub fn n_dofs(&self) -> usize {
        3 * self.nodes.len()
    }
    pub fn n_free(&self) -> usize {
        self.n_free
    }
    pub fn nodes(&self) -> &[[f64; 2]] {
        &self.nodes
    }
    pub fn elements(&self) -> &[Element] {
        &self.elements
    }
    /// Per global dof: index among the free dofs or `NOT_FREE`.
    pub fn free_index(&self) -> &[usize] {
        &self.free_index
    }
    /// Per global dof: fixed by a support.
    pub fn fixed(&self) -> &[bool] {
        &self.fixed
    }
    /// Bounding-box diagonal of the nodes [m].
    pub fn size(&self) -> f64 {
        self.size
    }
    /// Make the elements shear-deformable (Timoshenko local bending law): `gas[k]` = κ·G·A
    /// of element k [N], finite and > 0, or `f64::INFINITY` for Euler–Bernoulli (the
    /// default of every element). The sparse pattern does not change.
    pub fn set_shear_rigidity(&mut self, gas: &[f64]) -> Result<()> {
        let m = self.elements.len();
        if gas.len() != m {
            return Err(invalid(format!(
                "shear rigidity has {} values, expected one per element ({m})",
                gas.len()
            )));
        }
        for (k, &v) in gas.iter().enumerate() {
            if v.is_nan() || v <= 0.0 {
                return Err(invalid(format!(
                    "shear rigidity of element {k} must be > 0 (inf = no shear deformation), got {v}"
                )));
            }
        }
        for (el, &v) in self.elements.iter_mut().zip(gas) {
            el.section.gas = v;
        }
        Ok(())
    }
    pub fn pattern(&self) -> &Pattern {
        &self.pattern
    }
    pub fn symbolic(&self) -> &Arc<Symbolic> {
        &self.symbolic
    }

    /// The six global dofs of element `k` gathered from a global state (length 3n).
    #[inline]
    pub fn element_dofs(&self, k: usize, state: &[f64]) -> [f64; 6] {
        let [a, b] = self.elements[k].nodes;
        [
            state[3 * a],
            state[3 * a + 1],
            state[3 * a + 2],
            state[3 * b],
            state[3 * b + 1],
            state[3 * b + 2],
        ]
    }

    /// The free index (or `NOT_FREE`) of each of element `k`'s six dofs.
    pub fn element_free_index(&self, k: usize) -> [usize; 6] {
        let [a, b] = self.elements[k].nodes;
        let fi = &self.free_index;
        [
            fi[3 * a],
            fi[3 * a + 1],
            fi[3 * a + 2],
            fi[3 * b],
            fi[3 * b + 1],
            fi[3 * b + 2],
        ]
    }

    /// Local state (chord, local rotations, N, M1, M2) of element `k`.
    pub fn local_state(&self, k: usize, state: &[f64]) -> LocalState {
        let el = &self.elements[k];
        element::local_state(
            &el.geometry,
            &el.section,
            el.releases,
            &self.element_dofs(k, state),
        )
    }

    /// Fill the rotations of dropped rotation dofs (nodes with only released ends) from the
    /// first incident element's end: the rotation at which that end carries no moment.
    pub fn complete_state(&self, state: &mut [f64]) {
        for &(node, k, end) in &self.dropped_rotations {
            let ls = self.local_state(k, state);
            state[3 * node + 2] = element::end_rotation(&ls, end, state[3 * node + 2]);
        }
    }

    /// Check a global state vector (length 3n, finite).
    pub fn check_state(&self, state: &[f64]) -> Result<()> {
        if state.len() != self.n_dofs() {
            return Err(invalid(format!(
                "state has {} values, expected 3 per node ({})",
                state.len(),
                self.n_dofs()
            )));
        }
        if let Some(k) = state.iter().position(|v| !v.is_finite()) {
            return Err(invalid(format!(
                "state is not finite at node {} dof {}",
                k / 3,
                dof_name(k % 3)
            )));
        }
        Ok(())
    }

    /// Build the global reference load vector (length 3n) from nodal loads `(fx, fy, m)` per
    /// node [N, N, N·m] and dead distributed loads `(qx, qy)` per element [N/m of undeformed
    /// length], the latter lumped as `q·L0/2` to each end node.
    pub fn load_vector(&self, nodal: &[[f64; 3]], distributed: &[[f64; 2]]) -> Result<Vec<f64>> {
        let n = self.n_nodes();
        if nodal.len() != n {
            return Err(invalid(format!(
                "loads have {} rows, expected one per node ({n})",
                nodal.len()
            )));
        }
        if !distributed.is_empty() && distributed.len() != self.n_elements() {
            return Err(invalid(format!(
                "distributed loads have {} rows, expected one per element ({})",
                distributed.len(),
                self.n_elements()
            )));
        }
        let mut f = vec![0.0; 3 * n];
        for (node, l) in nodal.iter().enumerate() {
            for d in 0..3 {
                if !l[d].is_finite() {
                    return Err(invalid(format!(
                        "load at node {node} ({}) is not finite",
                        ["fx", "fy", "moment"][d]
                    )));
                }
                f[3 * node + d] = l[d];
            }
        }
        for (k, q) in distributed.iter().enumerate() {
            if !q[0].is_finite() || !q[1].is_finite() {
                return Err(invalid(format!(
                    "distributed load on element {k} is not finite"
                )));
            }
            let half = 0.5 * self.elements[k].geometry.l0;
            for &node in &self.elements[k].nodes {
                f[3 * node] += q[0] * half;
                f[3 * node + 1] += q[1] * half;
            }
        }
        for &(node, _, _) in &self.dropped_rotations {
            let moment = f[3 * node + 2];
            if moment != 0.0 {
                return Err(Error::Mechanism {
                    node,
                    dof: "theta",
                    detail: format!(
                        "a moment of {moment} N·m is applied at a node whose every element end is released"
                    ),
                });
            }
        }
        Ok(f)
    }
}
