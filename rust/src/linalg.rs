//! The only module that touches faer: a sparse LDLᵀ of the symmetric free-dof tangent.
//!
//! The symbolic analysis (AMD fill-reducing ordering, elimination tree, pattern of L) is done
//! once per model ([`Symbolic`], shared read-only); each Newton iteration refactorizes the
//! numbers only ([`Factorization::factorize`]). The permuted matrix P A Pᵀ is laid out once
//! too, in the exact layout faer would build on every call: a refactorization gathers the
//! values into it (one pass) and factorizes with the identity ordering, which gives bit for
//! bit faer's own permuted factorization without its per-call permutation step. The factorization is simplicial LDLᵀ without
//! pivoting, so the signs of D give the inertia of the tangent (Sylvester's law): the number of
//! negative pivots is the number of negative eigenvalues, zero while the tangent is positive
//! definite. A pivot that is zero relative to its column's diagonal entry means the tangent is
//! singular; the free dof it belongs to is reported.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::ldlt::factor::{LdltParams, LdltRegularization};
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LdltRef, SymbolicCholesky,
    SymbolicCholeskyRaw, SymmetricOrdering,
};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::utils::{permute_self_adjoint_scratch, permute_self_adjoint_to_unsorted};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{fx128, Conj, MatMut, Par, Side, Spec};

use crate::assembly::Pattern;
use crate::error::{Error, Result};

/// A pivot whose magnitude is below this fraction of its column's diagonal entry counts as
/// zero. Legitimately small ratios (slender members: EI/(EA·L²) down to 1e-10) stay far above.
const SINGULAR_PIVOT_RATIO: f64 = 1e-13;

/// The singular ratio of a double-double factorization is the float64 one times this: its
/// pivots carry ~32 digits, so a pivot ratio of 1e-16 (a cantilever at EA·L²/EI = 1e16,
/// whose bending pivots are EI/(EA·L²) of the axial ones) is resolved, not noise.
const EXTENDED_SINGULAR_SCALE: f64 = 1e-14;

/// The symbolic part, computed once per model.
#[derive(Debug)]
pub struct Symbolic {
    n: usize,
    /// pattern of P A Pᵀ (upper triangle, faer's unsorted layout)
    permuted: SymbolicSparseColMat<usize>,
    /// value `q` of the permuted matrix is value `gather[q]` of the caller's upper triangle
    gather: Vec<usize>,
    /// symbolic factorization of the permuted matrix (identity ordering)
    cholesky: SymbolicCholesky<usize>,
    /// position of D_k (the diagonal of L's column k) in the factor's values
    d_pos: Vec<usize>,
    /// fill-reducing permutation: original index of permuted position k
    perm_fwd: Vec<usize>,
    diag: Vec<usize>,
    scratch: StackReq,
    scratch_extended: StackReq,
}

/// Inertia of a factorized symmetric matrix.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Inertia {
    pub negative: usize,
    pub positive: usize,
}

impl Inertia {
    pub fn is_positive_definite(&self) -> bool {
        self.negative == 0
    }
}

/// Why a numeric factorization failed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FactorError {
    /// the matrix is singular; `free_dof` is the free dof whose pivot vanished
    Singular { free_dof: usize, ratio: f64 },
    /// the matrix has non-finite entries
    NotFinite,
}

impl Symbolic {
    /// Analyse the pattern of an `n × n` upper-triangular CSC matrix.
    pub fn new(n: usize, pattern: &Pattern) -> Result<Self> {
        let matrix = SymbolicSparseColMat::new_checked(
            n,
            n,
            pattern.col_ptr.clone(),
            None,
            pattern.row_idx.clone(),
        );
        let params = CholeskySymbolicParams {
            supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SIMPLICIAL,
            ..Default::default()
        };
        let failed = |e| Error::InvalidInput(format!("symbolic factorization failed: {e:?}"));
        let ordered = factorize_symbolic_cholesky(
            matrix.as_ref(),
            Side::Upper,
            SymmetricOrdering::Amd,
            params,
        )
        .map_err(failed)?;
        let perm_fwd = match ordered.perm() {
            Some(p) => p.arrays().0.to_vec(),
            None => (0..n).collect(),
        };
        // P A Pᵀ by faer's own routine, applied once to the entries' positions: the result's
        // values say where each permuted entry comes from (positions are exact in f64).
        let nnz = pattern.row_idx.len();
        let positions: Vec<f64> = (0..nnz).map(|p| p as f64).collect();
        let mut new_val = vec![0.0; nnz];
        let mut new_col_ptr = vec![0usize; n + 1];
        let mut new_row_idx = vec![0usize; nnz];
        let (permuted, gather) = match ordered.perm() {
            Some(perm) => {
                let mut mem = MemBuffer::new(permute_self_adjoint_scratch::<usize>(n));
                let view = permute_self_adjoint_to_unsorted(
                    &mut new_val,
                    &mut new_col_ptr,
                    &mut new_row_idx,
                    SparseColMatRef::new(matrix.as_ref(), &positions),
                    perm,
                    Side::Upper,
                    Side::Upper,
                    MemStack::new(&mut mem),
                );
                let sym = view.symbolic();
                let col_ptr = sym.col_ptr().to_vec();
                let row_idx = sym.row_idx()[..col_ptr[n]].to_vec();
                let gather: Vec<usize> = view.val()[..col_ptr[n]]
                    .iter()
                    .map(|&v| v as usize)
                    .collect();
                (
                    SymbolicSparseColMat::new_unsorted_checked(n, n, col_ptr, None, row_idx),
                    gather,
                )
            }
            None => (matrix, (0..nnz).collect()),
        };
        let cholesky = factorize_symbolic_cholesky(
            permuted.as_ref(),
            Side::Upper,
            SymmetricOrdering::Identity,
            params,
        )
        .map_err(failed)?;
        if cholesky.len_val() != ordered.len_val() || gather.len() != nnz {
            return Err(Error::InvalidInput(
                "internal: the pre-permuted pattern does not match the symbolic factorization"
                    .into(),
            ));
        }
        let d_pos = match cholesky.raw() {
            SymbolicCholeskyRaw::Simplicial(s) => s.col_ptr()[..n].to_vec(),
            SymbolicCholeskyRaw::Supernodal(_) => {
                return Err(Error::InvalidInput(
                    "internal: expected a simplicial factorization".into(),
                ))
            }
        };
        let scratch = StackReq::any_of(&[
            cholesky.factorize_numeric_ldlt_scratch::<f64>(
                Par::Seq,
                Spec::<LdltParams, f64>::default(),
            ),
            cholesky.solve_in_place_scratch::<f64>(1, Par::Seq),
        ]);
        let scratch_extended = StackReq::any_of(&[
            cholesky.factorize_numeric_ldlt_scratch::<fx128>(
                Par::Seq,
                Spec::<LdltParams, fx128>::default(),
            ),
            cholesky.solve_in_place_scratch::<fx128>(1, Par::Seq),
        ]);
        Ok(Self {
            n,
            permuted,
            gather,
            cholesky,
            d_pos,
            perm_fwd,
            diag: pattern.diag.clone(),
            scratch,
            scratch_extended,
        })
    }

    pub fn n(&self) -> usize {
        self.n
    }

    /// Number of stored entries of the factor L (fill-in included).
    pub fn factor_nnz(&self) -> usize {
        self.cholesky.len_val()
    }
}

/// Numeric factorization workspace: one per solve (or per thread), all buffers sized once.
pub struct Factorization<'s> {
    symbolic: &'s Symbolic,
    /// values of P A Pᵀ (gathered) and a permuted right-hand side
    permuted_values: Vec<f64>,
    permuted_rhs: Vec<f64>,
    l_values: Vec<f64>,
    mem: MemBuffer,
    valid: bool,
    /// pivots below this fraction of their diagonal entry count as zero
    singular_ratio: f64,
    /// double-double buffers, allocated on the first [`Factorization::factorize_extended`]
    extended: Option<Extended>,
    /// the valid factorization is the double-double one
    extended_valid: bool,
}

/// Buffers of a double-double (faer's `fx128`, ≈ 32 digits) factorization.
struct Extended {
    permuted_values: Vec<fx128>,
    l_values: Vec<fx128>,
    rhs: Vec<fx128>,
    mem: MemBuffer,
}

impl<'s> Factorization<'s> {
    pub fn new(symbolic: &'s Symbolic) -> Self {
        Self {
            symbolic,
            permuted_values: vec![0.0; symbolic.gather.len()],
            permuted_rhs: vec![0.0; symbolic.n],
            l_values: vec![0.0; symbolic.cholesky.len_val()],
            mem: MemBuffer::new(symbolic.scratch),
            valid: false,
            singular_ratio: SINGULAR_PIVOT_RATIO,
            extended: None,
            extended_valid: false,
        }
    }

    /// Set the fraction of its diagonal entry below which a pivot counts as zero (default
    /// 1e-13); returns the previous one. Locating a critical point lowers it to 0 (only an
    /// exactly zero or non-finite pivot fails): there a tiny pivot is what is sought, and its
    /// sign is not trusted on its own (see [`crate::control::critical`]).
    pub fn set_singular_ratio(&mut self, ratio: f64) -> f64 {
        std::mem::replace(&mut self.singular_ratio, ratio)
    }

    /// Factorize the matrix with the given upper-triangle values (pattern of the symbolic).
    pub fn factorize(&mut self, values: &[f64]) -> std::result::Result<Inertia, FactorError> {
        self.valid = false;
        self.extended_valid = false;
        if values.iter().any(|v| !v.is_finite()) {
            return Err(FactorError::NotFinite);
        }
        let sym = self.symbolic;
        for (v, &p) in self.permuted_values.iter_mut().zip(&sym.gather) {
            *v = values[p];
        }
        let a = SparseColMatRef::new(sym.permuted.as_ref(), &self.permuted_values);
        let stack = MemStack::new(&mut self.mem);
        let reg = LdltRegularization {
            dynamic_regularization_signs: None,
            dynamic_regularization_delta: 0.0,
            dynamic_regularization_epsilon: 0.0,
        };
        let res = sym.cholesky.factorize_numeric_ldlt(
            &mut self.l_values,
            a,
            Side::Upper,
            reg,
            Par::Seq,
            stack,
            Spec::<LdltParams, f64>::default(),
        );
        if let Err(faer::linalg::cholesky::ldlt::factor::LdltError::ZeroPivot { index }) = res {
            let k = index.saturating_sub(1).min(sym.n - 1);
            return Err(FactorError::Singular {
                free_dof: sym.perm_fwd[k],
                ratio: 0.0,
            });
        }
        let l_values = &self.l_values;
        let inertia = self.inertia(values, self.singular_ratio, |pos| l_values[pos])?;
        self.valid = true;
        Ok(inertia)
    }

    /// Inertia from the pivots `pivot(position in L)`; a pivot below the singular ratio of
    /// its diagonal entry `values[diag]` is a singular tangent.
    fn inertia(
        &self,
        values: &[f64],
        singular_ratio: f64,
        pivot: impl Fn(usize) -> f64,
    ) -> std::result::Result<Inertia, FactorError> {
        let sym = self.symbolic;
        let mut inertia = Inertia::default();
        for k in 0..sym.n {
            let d = pivot(sym.d_pos[k]);
            let orig = sym.perm_fwd[k];
            let a_kk = values[sym.diag[orig]].abs();
            let ratio = d.abs() / a_kk.max(f64::MIN_POSITIVE);
            if !d.is_finite() || d == 0.0 || ratio < singular_ratio {
                return Err(FactorError::Singular {
                    free_dof: orig,
                    ratio,
                });
            }
            if d < 0.0 {
                inertia.negative += 1;
            } else {
                inertia.positive += 1;
            }
        }
        Ok(inertia)
    }

    /// [`Factorization::factorize`] of the matrix with values `hi + lo` (double-double, as
    /// [`crate::assembly::assemble_with_floor_extended`] gives them), in double-double: the
    /// pivots and the later solves carry ~32 digits. About 5× the time of the f64 one.
    pub fn factorize_extended(
        &mut self,
        hi: &[f64],
        lo: &[f64],
    ) -> std::result::Result<Inertia, FactorError> {
        self.valid = false;
        self.extended_valid = false;
        if hi.iter().chain(lo).any(|v| !v.is_finite()) {
            return Err(FactorError::NotFinite);
        }
        let sym = self.symbolic;
        let ext = self.extended.get_or_insert_with(|| Extended {
            permuted_values: vec![fx128::from(0.0); sym.gather.len()],
            l_values: vec![fx128::from(0.0); sym.cholesky.len_val()],
            rhs: vec![fx128::from(0.0); sym.n],
            mem: MemBuffer::new(sym.scratch_extended),
        });
        for (v, &p) in ext.permuted_values.iter_mut().zip(&sym.gather) {
            *v = fx128 { 0: hi[p], 1: lo[p] };
        }
        let a = SparseColMatRef::new(sym.permuted.as_ref(), &ext.permuted_values);
        let zero = fx128::from(0.0);
        let reg = LdltRegularization {
            dynamic_regularization_signs: None,
            dynamic_regularization_delta: zero,
            dynamic_regularization_epsilon: zero,
        };
        let res = sym.cholesky.factorize_numeric_ldlt(
            &mut ext.l_values,
            a,
            Side::Upper,
            reg,
            Par::Seq,
            MemStack::new(&mut ext.mem),
            Spec::<LdltParams, fx128>::default(),
        );
        if let Err(faer::linalg::cholesky::ldlt::factor::LdltError::ZeroPivot { index }) = res {
            let k = index.saturating_sub(1).min(sym.n - 1);
            return Err(FactorError::Singular {
                free_dof: sym.perm_fwd[k],
                ratio: 0.0,
            });
        }
        let ext = self.extended.as_ref().expect("allocated above");
        let ratio = self.singular_ratio * EXTENDED_SINGULAR_SCALE;
        let inertia = self.inertia(hi, ratio, |pos| ext.l_values[pos].0)?;
        self.valid = true;
        self.extended_valid = true;
        Ok(inertia)
    }

    /// Is the valid factorization the double-double one?
    pub fn is_extended(&self) -> bool {
        self.valid && self.extended_valid
    }

    /// Solve `A x = rhs` in place with the last successful factorization.
    pub fn solve_in_place(&mut self, rhs: &mut [f64]) {
        assert!(self.valid, "solve without a valid factorization");
        let sym = self.symbolic;
        let n = rhs.len();
        if self.extended_valid {
            let ext = self
                .extended
                .as_mut()
                .expect("extended factorization is valid");
            for (xk, &orig) in ext.rhs.iter_mut().zip(&sym.perm_fwd) {
                *xk = fx128::from(rhs[orig]);
            }
            LdltRef::new(&sym.cholesky, &ext.l_values).solve_in_place_with_conj(
                Conj::No,
                MatMut::from_column_major_slice_mut(&mut ext.rhs, n, 1),
                Par::Seq,
                MemStack::new(&mut ext.mem),
            );
            for (xk, &orig) in ext.rhs.iter().zip(&sym.perm_fwd) {
                rhs[orig] = xk.0 + xk.1;
            }
            return;
        }
        let ldlt = LdltRef::new(&sym.cholesky, &self.l_values);
        let stack = MemStack::new(&mut self.mem);
        let x = &mut self.permuted_rhs;
        for (xk, &orig) in x.iter_mut().zip(&sym.perm_fwd) {
            *xk = rhs[orig];
        }
        ldlt.solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(x, n, 1),
            Par::Seq,
            stack,
        );
        for (xk, &orig) in x.iter().zip(&sym.perm_fwd) {
            rhs[orig] = *xk;
        }
    }
}

/// `y = A x` for the symmetric matrix stored as its upper triangle in `pattern`/`values`.
pub fn sym_matvec(pattern: &Pattern, values: &[f64], x: &[f64], y: &mut [f64]) {
    y.fill(0.0);
    for j in 0..x.len() {
        for p in pattern.col_ptr[j]..pattern.col_ptr[j + 1] {
            let i = pattern.row_idx[p];
            let v = values[p];
            y[i] += v * x[j];
            if i != j {
                y[j] += v * x[i];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Pattern of a dense symmetric n×n matrix.
    fn dense_pattern(n: usize) -> Pattern {
        let mut col_ptr = vec![0];
        let mut row_idx = vec![];
        let mut diag = vec![];
        for j in 0..n {
            for i in 0..=j {
                if i == j {
                    diag.push(row_idx.len());
                }
                row_idx.push(i);
            }
            col_ptr.push(row_idx.len());
        }
        Pattern {
            col_ptr,
            row_idx,
            slots: vec![],
            diag,
        }
    }

    fn upper_values(a: &[[f64; 3]; 3]) -> Vec<f64> {
        let mut v = vec![];
        for j in 0..3 {
            for i in 0..=j {
                v.push(a[i][j]);
            }
        }
        v
    }

    #[test]
    fn ldlt_solves_and_counts_negative_eigenvalues() {
        let p = dense_pattern(3);
        let sym = Symbolic::new(3, &p).unwrap();
        let mut f = Factorization::new(&sym);
        // Eigenvalues of diag-dominant SPD matrix: all positive.
        let a = [[4.0, 1.0, 0.5], [1.0, 3.0, 0.2], [0.5, 0.2, 2.0]];
        let v = upper_values(&a);
        assert_eq!(f.factorize(&v).unwrap().negative, 0);
        let mut x = vec![1.0, 2.0, 3.0];
        f.solve_in_place(&mut x);
        let mut y = vec![0.0; 3];
        sym_matvec(&p, &v, &x, &mut y);
        for (yi, bi) in y.iter().zip([1.0, 2.0, 3.0]) {
            assert!((yi - bi).abs() < 1e-12);
        }
        // An indefinite matrix with eigenvalues {−1, 2, 5} in a rotated basis has one
        // negative pivot: A = Q diag(−1, 2, 5) Qᵀ with Q a rotation about z.
        let (s, c) = 0.3f64.sin_cos();
        let q = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]];
        let lam = [-1.0, 2.0, 5.0];
        let mut b = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                b[i][j] = (0..3).map(|k| q[i][k] * lam[k] * q[j][k]).sum();
            }
        }
        let inertia = f.factorize(&upper_values(&b)).unwrap();
        assert_eq!(
            inertia,
            Inertia {
                negative: 1,
                positive: 2
            }
        );
    }

    #[test]
    fn singular_matrix_is_reported() {
        let p = dense_pattern(3);
        let sym = Symbolic::new(3, &p).unwrap();
        let mut f = Factorization::new(&sym);
        // Rank 2: third row = first + second.
        let a = [[2.0, 1.0, 3.0], [1.0, 2.0, 3.0], [3.0, 3.0, 6.0]];
        assert!(matches!(
            f.factorize(&upper_values(&a)),
            Err(FactorError::Singular { .. })
        ));
        let a = [[f64::NAN, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        assert_eq!(f.factorize(&upper_values(&a)), Err(FactorError::NotFinite));
    }

    #[test]
    fn double_double_resolves_pivots_below_float64s_singular_ratio() {
        // [[1, 1], [1, 1 + δ]] ⊕ [1] with δ = ±1e-18 carried in the low part: its second
        // pivot is δ, 1e-18 of the diagonal. The float64 part alone is singular; the
        // double-double factorization resolves it and its sign (EA·L²/EI = 1e16 cantilevers
        // have bending pivots 1e-16 of the axial ones).
        let p = dense_pattern(3);
        let sym = Symbolic::new(3, &p).unwrap();
        let mut f = Factorization::new(&sym);
        let hi = upper_values(&[[1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);
        assert!(matches!(
            f.factorize(&hi),
            Err(FactorError::Singular { .. })
        ));
        for (delta, negative) in [(1e-18, 0), (-1e-18, 1)] {
            let lo = upper_values(&[[0.0; 3], [0.0, delta, 0.0], [0.0; 3]]);
            let inertia = f.factorize_extended(&hi, &lo).unwrap();
            assert_eq!(inertia.negative, negative);
            assert_eq!(inertia.positive, 3 - negative);
        }
        // an exactly singular one stays singular
        let lo = vec![0.0; hi.len()];
        assert!(f.factorize_extended(&hi, &lo).is_err());
    }
}
