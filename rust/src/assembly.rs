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

/// [`assemble_with_floor`] with the element tangents (float64) summed into the global
/// entries in double-double, `hi + lo` per stored entry (experiment: see
/// `benchmarks/rust/chain_tangent.rs`).
pub fn assemble_with_floor_summed(
    model: &Model,
    state: &[f64],
    fint: &mut [f64],
    hi: &mut [f64],
    lo: &mut [f64],
) -> f64 {
    fint.fill(0.0);
    hi.fill(0.0);
    lo.fill(0.0);
    let slots = &model.pattern().slots;
    let mut floor2 = 0.0;
    for (k, el) in model.elements().iter().enumerate() {
        let p = model.element_dofs(k, state);
        let (q, kt, f) = element::force_tangent_floor(&el.geometry, &el.section, el.releases, &p);
        floor2 += f * f;
        for (e, &node) in el.nodes.iter().enumerate() {
            for d in 0..3 {
                fint[3 * node + d] += q[3 * e + d];
            }
        }
        let s = &slots[k];
        for a in 0..6 {
            for b in 0..6 {
                let slot = s[6 * a + b];
                if slot != NO_SLOT {
                    let slot = slot as usize;
                    let sum = dd_add((hi[slot], lo[slot]), (kt[(a, b)], 0.0));
                    hi[slot] = sum.0;
                    lo[slot] = sum.1;
                }
            }
        }
    }
    floor2.sqrt()
}

/// Error-free product: `a·b = p + e` exactly (Dekker/Ogita–Rump–Oishi TwoProduct, via fma).
#[inline]
fn two_prod(a: f64, b: f64) -> (f64, f64) {
    let p = a * b;
    (p, a.mul_add(b, -p))
}

/// Double-double sum `(ah + al) + (bh + bl)` (Knuth's TwoSum on the high parts).
#[inline]
pub(crate) fn dd_add(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    let s = a.0 + b.0;
    let bb = s - a.0;
    let e = (a.0 - (s - bb)) + (b.0 - bb) + a.1 + b.1;
    let h = s + e;
    (h, e - (h - s))
}

/// `coef · u · v` in double-double: the product `u·v` of two f64 is exact, then scaled.
#[inline]
fn dd_triple(coef: f64, u: f64, v: f64) -> (f64, f64) {
    let (p, e) = two_prod(u, v);
    let (h, l) = two_prod(coef, p);
    let l = coef.mul_add(e, l);
    let hh = h + l;
    (hh, l - (hh - h))
}

/// [`assemble_with_floor`] with the tangent in double-double: `hi + lo` per stored entry.
///
/// Why: every entry of an element's tangent rounded to f64 on its own breaks the element's
/// rigid-body null space by ε·|K_e| — a spurious spring of ε·12EI/h³ at every node of a
/// long chain, and the assembled float64 tangent's solution is off by ~ε·n⁴ relative (a
/// 3·10⁴-element cantilever's linear tip deflection by 10 %, measured; factorizing that
/// f64 matrix in double-double does not help). Here each entry is the sum of products
/// `coef·u_a·v_b` of the element's f64 row vectors (B of eq. 13, r and z of eq. 20),
/// formed and summed to ~1e-32: a translation is annihilated exactly (the end entries of
/// each vector are exact negatives), a rotation to ε of the element's own stiffness.
/// Factorized in double-double ([`crate::linalg::Factorization::factorize_extended`]), the
/// corrections of a 10⁶-element cantilever are accurate to ~1e-10.
///
/// The rows of B are `b2 = −z/L + e₃`, `b3 = −z/L + e₆` (e₃, e₆ the rotation dofs, where
/// r and z vanish), so the bending part `Σ C_ij b_i b_jᵀ` is `(ΣC)·zl zlᵀ` on the translation
/// block, `(C_00 + C_10)·zl` etc. on the translation–rotation entries and `C` itself on the
/// rotation block (zl = −z/L): the same exact products, a third of the double-double
/// operations of summing the four terms entry by entry (checked against that in the tests).
pub fn assemble_with_floor_extended(
    model: &Model,
    state: &[f64],
    fint: &mut [f64],
    hi: &mut [f64],
    lo: &mut [f64],
) -> f64 {
    fint.fill(0.0);
    hi.fill(0.0);
    lo.fill(0.0);
    let slots = &model.pattern().slots;
    let mut floor2 = 0.0;
    // element dof k: 0, 1, 3, 4 translations (index into r, z, zl); 2, 5 rotations
    const ROT: [Option<usize>; 6] = [None, None, Some(0), None, None, Some(1)];
    for (k, el) in model.elements().iter().enumerate() {
        let p = model.element_dofs(k, state);
        let (g, sec) = (&el.geometry, &el.section);
        let ls = element::local_state(g, sec, el.releases, &p);
        let f = element::roundoff_scale(g, sec, &ls, &p);
        floor2 += f * f;
        let q = element::internal_force_from_local(&ls);
        for (e, &node) in el.nodes.iter().enumerate() {
            for d in 0..3 {
                fint[3 * node + d] += q[3 * e + d];
            }
        }
        let (c, s) = (ls.c, ls.s);
        let r = [-c, -s, 0.0, c, s, 0.0];
        let z = [s, -c, 0.0, -s, c, 0.0];
        let inv_l = 1.0 / ls.l;
        let zl: [f64; 6] = std::array::from_fn(|i| -z[i] * inv_l);
        let ka = sec.ea / g.l0;
        let cb = element::bending_matrix(sec.ei, g.l0, sec.shear_parameter(g.l0), el.releases);
        // exact sums of the bending coefficients: the translation block's, and per rotation
        // dof j the translation–rotation one (Σ_i C_ij, C symmetric up to rounding: kept as is)
        let col = [
            dd_add((cb[0][0], 0.0), (cb[1][0], 0.0)),
            dd_add((cb[0][1], 0.0), (cb[1][1], 0.0)),
        ];
        let row = [
            dd_add((cb[0][0], 0.0), (cb[0][1], 0.0)),
            dd_add((cb[1][0], 0.0), (cb[1][1], 0.0)),
        ];
        let c_tt = dd_add(col[0], col[1]);
        let kn = ls.n * inv_l;
        let km = (ls.m[0] + ls.m[1]) * inv_l * inv_l;
        let sl = &slots[k];
        for a in 0..6 {
            for b in 0..6 {
                let slot = sl[6 * a + b];
                if slot == NO_SLOT {
                    continue;
                }
                let v = match (ROT[a], ROT[b]) {
                    (Some(i), Some(j)) => (cb[i][j], 0.0),
                    (None, Some(j)) => dd_times(col[j], zl[a]),
                    (Some(i), None) => dd_times(row[i], zl[b]),
                    (None, None) => {
                        let mut v = dd_triple(ka, r[a], r[b]);
                        v = dd_add(v, dd_coef_triple(c_tt, zl[a], zl[b]));
                        v = dd_add(v, dd_triple(kn, z[a], z[b]));
                        v = dd_add(v, dd_triple(km, r[a], z[b]));
                        dd_add(v, dd_triple(km, z[a], r[b]))
                    }
                };
                let slot = slot as usize;
                let sum = dd_add((hi[slot], lo[slot]), v);
                hi[slot] = sum.0;
                lo[slot] = sum.1;
            }
        }
    }
    floor2.sqrt()
}

/// `(ch + cl) · u` in double-double.
#[inline]
fn dd_times(c: (f64, f64), u: f64) -> (f64, f64) {
    let (h, l) = two_prod(c.0, u);
    let l = c.1.mul_add(u, l);
    let hh = h + l;
    (hh, l - (hh - h))
}

/// `(ch + cl) · u · v` in double-double: the product `u·v` of two f64 is exact, then scaled.
#[inline]
fn dd_coef_triple(c: (f64, f64), u: f64, v: f64) -> (f64, f64) {
    let (p, e) = two_prod(u, v);
    let (h, l) = two_prod(c.0, p);
    let l = c.0.mul_add(e, l) + c.1 * p;
    let hh = h + l;
    (hh, l - (hh - h))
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::ModelSpec;

    /// The double-double tangent summed term by term (`Σ coef·u_a·v_b` over the eight terms
    /// of eq. 19–20 per entry): the reference of the grouped sums above.
    #[allow(clippy::needless_range_loop)]
    fn assemble_extended_by_terms(
        model: &Model,
        state: &[f64],
        fint: &mut [f64],
        hi: &mut [f64],
        lo: &mut [f64],
    ) -> f64 {
        fint.fill(0.0);
        hi.fill(0.0);
        lo.fill(0.0);
        let slots = &model.pattern().slots;
        let mut floor2 = 0.0;
        for (k, el) in model.elements().iter().enumerate() {
            let p = model.element_dofs(k, state);
            let (g, sec) = (&el.geometry, &el.section);
            let ls = element::local_state(g, sec, el.releases, &p);
            let f = element::roundoff_scale(g, sec, &ls, &p);
            floor2 += f * f;
            let q = element::internal_force(g, sec, el.releases, &p);
            for (e, &node) in el.nodes.iter().enumerate() {
                for d in 0..3 {
                    fint[3 * node + d] += q[3 * e + d];
                }
            }
            let (c, s) = (ls.c, ls.s);
            let r = [-c, -s, 0.0, c, s, 0.0];
            let z = [s, -c, 0.0, -s, c, 0.0];
            let inv_l = 1.0 / ls.l;
            let zl: [f64; 6] = std::array::from_fn(|i| -z[i] * inv_l);
            let mut b2 = zl;
            b2[2] += 1.0;
            let mut b3 = zl;
            b3[5] += 1.0;
            let ka = sec.ea / g.l0;
            let cb = element::bending_matrix(sec.ei, g.l0, sec.shear_parameter(g.l0), el.releases);
            let kn = ls.n * inv_l;
            let km = (ls.m[0] + ls.m[1]) * inv_l * inv_l;
            let sl = &slots[k];
            for a in 0..6 {
                for b in 0..6 {
                    let slot = sl[6 * a + b];
                    if slot == NO_SLOT {
                        continue;
                    }
                    let mut v = dd_triple(ka, r[a], r[b]);
                    v = dd_add(v, dd_triple(cb[0][0], b2[a], b2[b]));
                    v = dd_add(v, dd_triple(cb[1][0], b3[a], b2[b]));
                    v = dd_add(v, dd_triple(cb[0][1], b2[a], b3[b]));
                    v = dd_add(v, dd_triple(cb[1][1], b3[a], b3[b]));
                    v = dd_add(v, dd_triple(kn, z[a], z[b]));
                    v = dd_add(v, dd_triple(km, r[a], z[b]));
                    v = dd_add(v, dd_triple(km, z[a], r[b]));
                    let slot = slot as usize;
                    let sum = dd_add((hi[slot], lo[slot]), v);
                    hi[slot] = sum.0;
                    lo[slot] = sum.1;
                }
            }
        }
        floor2.sqrt()
    }

    #[test]
    fn grouped_double_double_tangent_equals_the_term_by_term_sums() {
        // a bent, stretched and released frame: every kind of entry and both releases
        let n = 12;
        let nodes: Vec<[f64; 2]> = (0..=n)
            .map(|i| {
                let t = i as f64 / n as f64;
                [t, 0.3 * t * t]
            })
            .collect();
        let mut fixed = vec![[false; 3]; n + 1];
        fixed[0] = [true; 3];
        let model = Model::new(ModelSpec {
            nodes,
            elements: (0..n).map(|i| [i, i + 1]).collect(),
            e: vec![1.0; n],
            area: vec![1e6; n],
            inertia: vec![1.0; n],
            fixed,
            releases: (0..n).map(|i| [i == 5, i == 8]).collect(),
        })
        .unwrap();
        let state: Vec<f64> = (0..model.n_dofs())
            .map(|d| 0.01 * ((d * 7919 % 101) as f64 / 101.0 - 0.5))
            .collect();
        let nnz = model.pattern().nnz();
        let mut fint = vec![0.0; model.n_dofs()];
        let mut fint_ref = fint.clone();
        let (mut hi, mut lo) = (vec![0.0; nnz], vec![0.0; nnz]);
        let (mut hr, mut lr) = (hi.clone(), lo.clone());
        let floor = assemble_with_floor_extended(&model, &state, &mut fint, &mut hi, &mut lo);
        let floor_ref = assemble_extended_by_terms(&model, &state, &mut fint_ref, &mut hr, &mut lr);
        assert_eq!(floor, floor_ref);
        assert_eq!(fint, fint_ref);
        let scale = hr.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        for p in 0..nnz {
            let d = (hi[p] - hr[p]) + (lo[p] - lr[p]);
            assert!(
                d.abs() <= 1e-30 * scale,
                "entry {p}: {} + {} vs {} + {}",
                hi[p],
                lo[p],
                hr[p],
                lr[p]
            );
        }
        // and it is the float64 tangent to rounding
        let mut values = vec![0.0; nnz];
        assemble_with_floor(&model, &state, &mut fint, &mut values);
        for p in 0..nnz {
            assert!((hi[p] - values[p]).abs() <= 1e-14 * scale);
        }
    }
}
