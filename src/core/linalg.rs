//! The sparse symmetric positive definite (SPD) direct solve shared by every stage: faer's
//! Cholesky LL^T on the lower triangle of a matrix in compressed columns.
//!
//! A solve has two steps. [`SpdSymbolic::analyse`] orders the unknowns (faer's AMD or a
//! fill-reducing permutation given by the caller) and builds the elimination tree and
//! supernodes of one nonzero pattern; [`SpdSymbolic::factorize`] then computes the numeric
//! factor of any matrix with exactly that pattern (a contrast sweep changes the values
//! only). The symbolic factorization keeps a copy of the pattern it analysed, and
//! factorizing a matrix of another dimension or another nonzero structure is an
//! [`Error::InvalidInput`], never a wrong factor.
//!
//! Parallelism is an explicit parameter of the numeric factorization and of the solve
//! (no global setting is read or changed). On 2 cores `Par::Seq` is faster than faer's
//! rayon parallelism, and it leaves the cores to the harness, which already runs cases in
//! parallel with rayon; `Par::rayon(0)` (faer's default, all rayon threads) suits one
//! large system on an otherwise idle machine. A parallel factorization may sum in
//! another order than a sequential one, so the choice can change the last bits of a
//! solution: each caller keeps one fixed choice.

use std::sync::Arc;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::perm::PermRef;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LltRef, SymbolicCholesky,
    SymbolicCholeskyRaw, SymmetricOrdering,
};
pub use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{SparseColMat, SparseColMatRef, SymbolicSparseColMatRef, Triplet};
pub use faer::Par;
use faer::{Conj, Mat, MatMut, Side};

use crate::core::error::{Error, Result};

/// A fill-reducing permutation `(forward, inverse)` of the unknowns: `forward[new] = old`
/// and `inverse[old] = new`.
pub type Permutation<'a> = (&'a [usize], &'a [usize]);

/// The lower-triangle pattern a symbolic factorization was built for: dimension, column
/// pointers and the row indices of each column (compact: no slack between columns).
#[derive(Debug, PartialEq, Eq)]
struct StoredPattern {
    n: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
}

impl StoredPattern {
    fn of(a: SymbolicSparseColMatRef<'_, usize>) -> StoredPattern {
        let n = a.ncols();
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::with_capacity(a.compute_nnz());
        col_ptr.push(0);
        for j in 0..n {
            row_idx.extend_from_slice(a.row_idx_of_col_raw(j));
            col_ptr.push(row_idx.len());
        }
        StoredPattern {
            n,
            col_ptr,
            row_idx,
        }
    }

    /// True when `a` has this dimension and exactly these stored entries.
    fn matches(&self, a: SymbolicSparseColMatRef<'_, usize>) -> bool {
        a.nrows() == self.n
            && a.ncols() == self.n
            && (0..self.n).all(|j| {
                a.row_idx_of_col_raw(j) == &self.row_idx[self.col_ptr[j]..self.col_ptr[j + 1]]
            })
    }
}

/// A symbolic Cholesky factorization of one lower-triangle pattern, cheap to clone and
/// shareable between threads.
#[derive(Clone)]
pub struct SpdSymbolic {
    inner: Arc<SymbolicCholesky<usize>>,
    pattern: Arc<StoredPattern>,
}

impl std::fmt::Debug for SpdSymbolic {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "SpdSymbolic {{ n: {}, nnz: {}, factor_values: {} }}",
            self.pattern.n,
            self.pattern.row_idx.len(),
            self.inner.len_val()
        )
    }
}

/// The lower triangle (row >= column) of a square matrix of dimension `n` from triplets,
/// duplicates summed. Entries above the diagonal or out of range are an error.
pub fn lower_from_triplets(
    n: usize,
    triplets: &[Triplet<usize, usize, f64>],
) -> Result<SparseColMat<usize, f64>> {
    if let Some(t) = triplets
        .iter()
        .find(|t| t.row >= n || t.col >= n || t.row < t.col)
    {
        return Err(Error::invalid(format!(
            "entry ({}, {}) is not in the lower triangle of a {n} x {n} matrix",
            t.row, t.col
        )));
    }
    SparseColMat::<usize, f64>::try_new_from_triplets(n, n, triplets)
        .map_err(|e| Error::numerical(format!("assembling a sparse matrix: {e:?}")))
}

impl SpdSymbolic {
    /// Analyses the lower-triangle pattern `a` (square; entries above the diagonal are
    /// an error) with the fill-reducing `permutation` (faer's AMD when `None`) and faer's
    /// choice between the supernodal and simplicial factorizations (`AUTO`: by flops per
    /// entry of the factor).
    pub fn analyse(
        a: SymbolicSparseColMatRef<'_, usize>,
        permutation: Option<Permutation<'_>>,
        supernodal: SupernodalThreshold,
    ) -> Result<SpdSymbolic> {
        let n = a.ncols();
        if a.nrows() != n {
            return Err(Error::invalid(format!(
                "a symmetric matrix must be square, got {} x {n}",
                a.nrows()
            )));
        }
        if (0..n).any(|j| a.row_idx_of_col_raw(j).iter().any(|&i| i < j)) {
            return Err(Error::invalid(
                "the pattern has entries above the diagonal: give the lower triangle only",
            ));
        }
        if let Some((fwd, inv)) = permutation {
            let valid = fwd.len() == n
                && inv.len() == n
                && fwd
                    .iter()
                    .enumerate()
                    .all(|(new, &old)| inv.get(old) == Some(&new));
            if !valid {
                return Err(Error::invalid(
                    "fill-reducing permutation does not match the system",
                ));
            }
        }
        let ordering = match permutation {
            Some((fwd, inv)) => SymmetricOrdering::Custom(PermRef::new_checked(fwd, inv, n)),
            None => SymmetricOrdering::Amd,
        };
        let params = CholeskySymbolicParams {
            supernodal_flop_ratio_threshold: supernodal,
            ..Default::default()
        };
        let inner = factorize_symbolic_cholesky(a, Side::Lower, ordering, params)
            .map_err(|e| Error::numerical(format!("symbolic Cholesky failed: {e:?}")))?;
        Ok(SpdSymbolic {
            inner: Arc::new(inner),
            pattern: Arc::new(StoredPattern::of(a)),
        })
    }

    /// Dimension of the system.
    pub fn dim(&self) -> usize {
        self.pattern.n
    }

    /// True when faer chose (or was told to use) the supernodal factorization.
    pub fn is_supernodal(&self) -> bool {
        matches!(self.inner.raw(), SymbolicCholeskyRaw::Supernodal(_))
    }

    /// Number of stored values of the factor L (its memory is 8 bytes each).
    pub fn factor_len(&self) -> usize {
        self.inner.len_val()
    }

    /// Numeric factorization of `a`, which must have exactly the analysed pattern (same
    /// dimension, same stored entries: an [`Error::InvalidInput`] otherwise). A matrix
    /// that is not symmetric positive definite is an [`Error::Numerical`].
    pub fn factorize(&self, a: SparseColMatRef<'_, usize, f64>, par: Par) -> Result<SpdFactor> {
        self.factorize_reusing(a, par, Vec::new())
    }

    /// [`SpdSymbolic::factorize`] with the factor's values stored in `storage` (the
    /// storage of an earlier factor, see [`SpdFactor::into_storage`]): a sweep of
    /// factorizations on one pattern then allocates the factor once.
    pub fn factorize_reusing(
        &self,
        a: SparseColMatRef<'_, usize, f64>,
        par: Par,
        storage: Vec<f64>,
    ) -> Result<SpdFactor> {
        if !self.pattern.matches(a.symbolic()) {
            return Err(Error::invalid(format!(
                "matrix pattern ({} x {}, {} stored entries) differs from the analysed one \
                 ({n} x {n}, {} entries): a symbolic factorization is reusable only with \
                 new values on the same nonzero structure",
                a.nrows(),
                a.ncols(),
                a.compute_nnz(),
                self.pattern.row_idx.len(),
                n = self.pattern.n,
            )));
        }
        let mut l_values = storage;
        l_values.clear();
        l_values
            .try_reserve_exact(self.inner.len_val())
            .map_err(|_| Error::numerical("out of memory for the Cholesky factor"))?;
        l_values.resize(self.inner.len_val(), 0.0);
        let mut mem = MemBuffer::try_new(
            self.inner
                .factorize_numeric_llt_scratch::<f64>(par, Default::default()),
        )
        .map_err(|_| Error::numerical("out of memory for the Cholesky workspace"))?;
        self.inner
            .factorize_numeric_llt::<f64>(
                &mut l_values,
                a,
                Side::Lower,
                Default::default(),
                par,
                MemStack::new(&mut mem),
                Default::default(),
            )
            .map_err(|e| {
                Error::numerical(format!(
                    "Cholesky factorization failed: the matrix is not symmetric positive \
                     definite ({e:?})"
                ))
            })?;
        Ok(SpdFactor {
            symbolic: self.clone(),
            l_values,
        })
    }
}

/// The numeric Cholesky factor of one matrix.
pub struct SpdFactor {
    symbolic: SpdSymbolic,
    l_values: Vec<f64>,
}

impl SpdFactor {
    /// The memory of the factor's values, for the next [`SpdSymbolic::factorize_reusing`].
    pub fn into_storage(self) -> Vec<f64> {
        self.l_values
    }

    /// Dimension of the system.
    pub fn dim(&self) -> usize {
        self.symbolic.dim()
    }

    /// Solves A X = B in place for the columns of `b` (n rows). A non-finite entry of the
    /// solution is an [`Error::Numerical`].
    pub fn solve_in_place(&self, mut b: MatMut<'_, f64>, par: Par) -> Result<()> {
        if b.nrows() != self.dim() {
            return Err(Error::invalid(format!(
                "right-hand side has {} rows, the system {}",
                b.nrows(),
                self.dim()
            )));
        }
        let inner = &self.symbolic.inner;
        let llt = LltRef::new(inner, &self.l_values);
        let mut mem = MemBuffer::try_new(inner.solve_in_place_scratch::<f64>(b.ncols(), par))
            .map_err(|_| Error::numerical("out of memory for the solve workspace"))?;
        llt.solve_in_place_with_conj(Conj::No, b.as_mut(), par, MemStack::new(&mut mem));
        for j in 0..b.ncols() {
            for i in 0..b.nrows() {
                if !b[(i, j)].is_finite() {
                    return Err(Error::numerical(
                        "non-finite value in the solution of the SPD system",
                    ));
                }
            }
        }
        Ok(())
    }

    /// Solves A x = b in place for each column of `rhs` (each of length n).
    pub fn solve_columns(&self, rhs: &mut [Vec<f64>], par: Par) -> Result<()> {
        let n = self.dim();
        if rhs.iter().any(|c| c.len() != n) {
            return Err(Error::invalid(
                "right-hand side length does not match the system",
            ));
        }
        let mut b = Mat::<f64>::from_fn(n, rhs.len(), |i, j| rhs[j][i]);
        self.solve_in_place(b.as_mut(), par)?;
        for (j, col) in rhs.iter_mut().enumerate() {
            for (i, v) in col.iter_mut().enumerate() {
                *v = b[(i, j)];
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 1D Laplacian plus a shift, tridiagonal SPD: 3 on the diagonal, -1 beside it,
    /// with one long-range coupling (0, n-1) so that the ordering matters.
    fn triplets(n: usize, scale: f64) -> Vec<Triplet<usize, usize, f64>> {
        let mut t = Vec::new();
        for i in 0..n {
            t.push(Triplet::new(i, i, 3.0 * scale + 0.1 * i as f64));
            if i + 1 < n {
                t.push(Triplet::new(i + 1, i, -scale));
            }
        }
        t.push(Triplet::new(n - 1, 0, -0.5 * scale));
        t
    }

    fn dense(n: usize, t: &[Triplet<usize, usize, f64>]) -> nalgebra::DMatrix<f64> {
        let mut m = nalgebra::DMatrix::zeros(n, n);
        for e in t {
            m[(e.row, e.col)] += e.val;
            if e.row != e.col {
                m[(e.col, e.row)] += e.val;
            }
        }
        m
    }

    #[test]
    fn solve_matches_a_dense_solve() {
        let n = 12;
        let rhs: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).sin() + 0.3).collect();
        for scale in [1.0, 7.5] {
            let t = triplets(n, scale);
            let a = lower_from_triplets(n, &t).unwrap();
            let reference = dense(n, &t)
                .cholesky()
                .expect("SPD")
                .solve(&nalgebra::DVector::from_column_slice(&rhs));
            // AMD, a reversing permutation, both factorization kinds, both parallelisms.
            let rev: Vec<usize> = (0..n).rev().collect();
            for perm in [None, Some((&rev[..], &rev[..]))] {
                for threshold in [
                    SupernodalThreshold::AUTO,
                    SupernodalThreshold::FORCE_SIMPLICIAL,
                    SupernodalThreshold::FORCE_SUPERNODAL,
                ] {
                    let sym = SpdSymbolic::analyse(a.symbolic(), perm, threshold).unwrap();
                    for par in [Par::Seq, Par::rayon(2)] {
                        let f = sym.factorize(a.as_ref(), par).unwrap();
                        let mut x = vec![rhs.clone()];
                        f.solve_columns(&mut x, par).unwrap();
                        let err = x[0]
                            .iter()
                            .zip(reference.iter())
                            .map(|(a, b)| (a - b).abs())
                            .fold(0.0, f64::max);
                        let size = reference.amax();
                        // Condition number below 10 here: agreement to 1e-14 relative.
                        assert!(err <= 1e-14 * size, "error {err:e} (scale {scale})");
                    }
                }
            }
        }
    }

    #[test]
    fn reuse_on_another_pattern_is_refused() {
        let n = 8;
        let a = lower_from_triplets(n, &triplets(n, 1.0)).unwrap();
        let sym = SpdSymbolic::analyse(a.symbolic(), None, SupernodalThreshold::AUTO).unwrap();
        // New values on the same pattern: accepted.
        let b = lower_from_triplets(n, &triplets(n, 2.0)).unwrap();
        assert!(sym.factorize(b.as_ref(), Par::Seq).is_ok());
        // One entry more: refused.
        let mut t = triplets(n, 1.0);
        t.push(Triplet::new(5, 2, -0.1));
        let c = lower_from_triplets(n, &t).unwrap();
        let e = sym.factorize(c.as_ref(), Par::Seq).err().expect("refused");
        assert!(matches!(e, Error::InvalidInput(_)), "{e}");
        assert!(e.to_string().contains("differs from the analysed"), "{e}");
        // Another dimension: refused.
        let d = lower_from_triplets(n + 1, &triplets(n + 1, 1.0)).unwrap();
        let e = sym.factorize(d.as_ref(), Par::Seq).err().expect("refused");
        assert!(matches!(e, Error::InvalidInput(_)), "{e}");
    }

    #[test]
    fn a_matrix_that_is_not_positive_definite_is_an_error() {
        // [[1, 2], [2, 1]] has the eigenvalues 3 and -1.
        let t = [
            Triplet::new(0, 0, 1.0),
            Triplet::new(1, 0, 2.0),
            Triplet::new(1, 1, 1.0),
        ];
        let a = lower_from_triplets(2, &t).unwrap();
        let sym = SpdSymbolic::analyse(a.symbolic(), None, SupernodalThreshold::AUTO).unwrap();
        let e = sym.factorize(a.as_ref(), Par::Seq).err().expect("not SPD");
        assert!(matches!(e, Error::Numerical(_)), "{e}");
        assert!(
            e.to_string().contains("not symmetric positive definite"),
            "{e}"
        );
    }

    #[test]
    fn bad_inputs_are_errors() {
        let upper = [Triplet::new(0, 1, 1.0)];
        assert!(lower_from_triplets(2, &upper).is_err());
        let a = lower_from_triplets(4, &triplets(4, 1.0)).unwrap();
        let fwd = [0, 1, 2, 3];
        let bad_inv = [0, 2, 1, 3];
        let e = SpdSymbolic::analyse(
            a.symbolic(),
            Some((&fwd, &bad_inv)),
            SupernodalThreshold::AUTO,
        )
        .expect_err("inconsistent permutation");
        assert!(matches!(e, Error::InvalidInput(_)), "{e}");
        let sym = SpdSymbolic::analyse(a.symbolic(), None, SupernodalThreshold::AUTO).unwrap();
        let f = sym.factorize(a.as_ref(), Par::Seq).unwrap();
        assert!(f.solve_columns(&mut [vec![1.0; 3]], Par::Seq).is_err());
    }
}
