//! Global internal force (eq. 16) and tangent stiffness (eq. 20) on a sparse pattern that is
//! computed once per model.
//!
//! The tangent is stored as the upper triangle of the free-dof block, compressed by columns
//! (CSC, rows sorted). Each element carries the 36 value slots its 6×6 tangent adds into
//! (`NO_SLOT` for fixed/dropped dofs and the lower triangle), so assembly writes in place
//! with no search and no allocation.

use crate::element;
use crate::model::Element;
use crate::model::{Model, NOT_FREE};

/// Marker for an element-matrix entry that is not stored.
pub const NO_SLOT: u32 = u32::MAX;

/// Upper-triangular CSC pattern of the free-dof tangent plus per-element slot maps.
#[derive(Clone, Debug)]
pub struct Pattern {
    pub col_ptr: Vec<usize>,
    pub row_idx: Vec<usize>,
    /// per element, row-major 6×6: index into the values array, or `NO_SLOT`
    pub slots: Vec<[u32; 36]>,
    /// per free dof: index of its diagonal entry
    pub diag: Vec<usize>,
}

impl Pattern {
    /// Build the pattern from the elements' dofs (`free_index` per global dof).
    pub fn new(elements: &[Element], free_index: &[usize], n_free: usize) -> Self {
        // Column lists of row indices (upper triangle: row <= col), diagonal always present.
        let mut cols: Vec<Vec<usize>> = (0..n_free).map(|j| vec![j]).collect();
        let element_free = |el: &Element| -> [usize; 6] {
            let [a, b] = el.nodes;
            let mut f = [NOT_FREE; 6];
            for d in 0..3 {
                f[d] = free_index[3 * a + d];
                f[3 + d] = free_index[3 * b + d];
            }
            f
        };
        for el in elements {
            let f = element_free(el);
            for &i in &f {
                for &j in &f {
                    if i != NOT_FREE && j != NOT_FREE && i <= j {
                        cols[j].push(i);
                    }
                }
            }
        }
        let mut col_ptr = Vec::with_capacity(n_free + 1);
        let mut row_idx = Vec::new();
        col_ptr.push(0);
        for c in cols.iter_mut() {
            c.sort_unstable();
            c.dedup();
            row_idx.extend_from_slice(c);
            col_ptr.push(row_idx.len());
        }
        let find = |i: usize, j: usize| -> usize {
            let rows = &row_idx[col_ptr[j]..col_ptr[j + 1]];
            col_ptr[j]
                + rows
                    .binary_search(&i)
                    .expect("entry is in the pattern by construction")
        };
        let slots = elements
            .iter()
            .map(|el| {
                let f = element_free(el);
                let mut s = [NO_SLOT; 36];
                for a in 0..6 {
                    for b in 0..6 {
                        let (i, j) = (f[a], f[b]);
                        if i != NOT_FREE && j != NOT_FREE && i <= j {
                            s[6 * a + b] = find(i, j) as u32;
                        }
                    }
                }
                s
            })
            .collect();
        let diag = (0..n_free).map(|j| find(j, j)).collect();
        Self {
            col_ptr,
            row_idx,
            slots,
            diag,
        }
    }

    /// Number of stored (upper-triangle) entries.
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }
}

/// Assemble the global internal force `fint` (length 3n, all dofs, so reactions can be read at
/// the fixed ones) and, if `values` is given, the free-dof tangent into the pattern's values.
pub fn assemble(model: &Model, state: &[f64], fint: &mut [f64], values: Option<&mut [f64]>) {
    match values {
        Some(values) => {
            assemble_with_floor(model, state, fint, values);
        }
        None => assemble_force(model, state, fint),
    }
}

/// Internal force only.
fn assemble_force(model: &Model, state: &[f64], fint: &mut [f64]) {
    fint.fill(0.0);
    for (k, el) in model.elements().iter().enumerate() {
        let p = model.element_dofs(k, state);
        let q = element::internal_force(&el.geometry, &el.section, el.releases, &p);
        let [a, b] = el.nodes;
        for d in 0..3 {
            fint[3 * a + d] += q[d];
            fint[3 * b + d] += q[3 + d];
        }
    }
}

/// [`assemble`] with the tangent, returning the round-off scale of the internal force,
/// `(Σ_e f_e²)^½` over the elements' [`element::roundoff_scale`] [N]: float64 evaluation of
/// the residual at a state cannot be trusted below a small multiple of `ε` times this.
pub fn assemble_with_floor(
    model: &Model,
    state: &[f64],
    fint: &mut [f64],
    values: &mut [f64],
) -> f64 {
    fint.fill(0.0);
    let scatter_force = |fint: &mut [f64], nodes: [usize; 2], q: &element::Vec6| {
        for (e, &node) in nodes.iter().enumerate() {
            for d in 0..3 {
                fint[3 * node + d] += q[3 * e + d];
            }
        }
    };
    values.fill(0.0);
    let slots = &model.pattern().slots;
    let mut floor2 = 0.0;
    for (k, el) in model.elements().iter().enumerate() {
        let p = model.element_dofs(k, state);
        let (q, kt, f) = element::force_tangent_floor(&el.geometry, &el.section, el.releases, &p);
        floor2 += f * f;
        scatter_force(fint, el.nodes, &q);
        let s = &slots[k];
        for a in 0..6 {
            for b in 0..6 {
                let slot = s[6 * a + b];
                if slot != NO_SLOT {
                    values[slot as usize] += kt[(a, b)];
                }
            }
        }
    }
    floor2.sqrt()
}

/// The Rayleigh quotient `φᵀKφ / φᵀφ` of the tangent at `state` for a mode `phi` given at
/// the free dofs (`free_dofs[i]` the global dof of free dof i), summed element by element in
/// the factored form of [`element::mode_energy`]: accurate where the tangent's entries are
/// dominated by axial stiffness far above the eigenvalue (nearly inextensible members).
pub fn rayleigh_quotient(model: &Model, state: &[f64], phi: &[f64], free_dofs: &[usize]) -> f64 {
    let mut global = vec![0.0; model.n_dofs()];
    for (&g, &v) in free_dofs.iter().zip(phi) {
        global[g] = v;
    }
    let norm2: f64 = phi.iter().map(|v| v * v).sum();
    let mut e = 0.0;
    for (k, el) in model.elements().iter().enumerate() {
        let p = model.element_dofs(k, state);
        let f = model.element_dofs(k, &global);
        e += element::mode_energy(&el.geometry, &el.section, el.releases, &p, &f);
    }
    e / norm2
}

/// The full (unconstrained, 3n×3n) tangent as a dense row-major array. For tests and small
/// models only: the solvers never form it.
pub fn tangent_dense(model: &Model, state: &[f64]) -> Vec<f64> {
    let nd = model.n_dofs();
    let mut k = vec![0.0; nd * nd];
    for (e, el) in model.elements().iter().enumerate() {
        let p = model.element_dofs(e, state);
        let (_, kt) = element::force_and_tangent(&el.geometry, &el.section, el.releases, &p);
        let [a, b] = el.nodes;
        let dofs = [3 * a, 3 * a + 1, 3 * a + 2, 3 * b, 3 * b + 1, 3 * b + 2];
        for i in 0..6 {
            for j in 0..6 {
                k[dofs[i] * nd + dofs[j]] += kt[(i, j)];
            }
        }
    }
    k
}
