//! Sparse direct solve of the reduced SPD system with faer's supernodal Cholesky LL^T:
//! one symbolic factorization (fill-reducing ordering, elimination tree, supernodes) per
//! pattern,
//! reused for every set of values with that pattern (the contrast sweep). Everything runs
//! with `Par::Seq`, which is faster than faer's rayon parallelism on 2 cores (STACK.md)
//! and leaves the cores to the sweep's own parallelism; no global setting is changed.

use std::sync::Arc;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::perm::PermRef;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, SymbolicCholesky, SymbolicCholeskyRaw,
    SymmetricOrdering,
};
pub use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, Mat, Par, Side};

use super::assembly::Pattern;
use crate::core::error::{Error, Result};

/// A symbolic Cholesky factorization of a [`Pattern`], shareable between threads.
#[derive(Clone)]
pub struct Symbolic {
    inner: Arc<SymbolicCholesky<usize>>,
    n: usize,
}

impl std::fmt::Debug for Symbolic {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "Symbolic {{ n: {}, factor_values: {} }}",
            self.n,
            self.inner.len_val()
        )
    }
}

impl Symbolic {
    /// Analyses the lower-triangle pattern with faer's AMD ordering.
    pub fn analyse(pattern: &Pattern) -> Result<Symbolic> {
        Symbolic::analyse_with(pattern, None, SupernodalThreshold::AUTO)
    }

    /// Analyses the lower-triangle pattern with the given fill-reducing permutation
    /// `(forward, inverse)`, `forward[new] = old` (AMD when `None`), and faer's choice
    /// between the supernodal and simplicial factorizations (`AUTO`: by flops per entry).
    pub fn analyse_with(
        pattern: &Pattern,
        permutation: Option<(&[usize], &[usize])>,
        supernodal: SupernodalThreshold,
    ) -> Result<Symbolic> {
        if let Some((fwd, inv)) = permutation {
            let valid = fwd.len() == pattern.n
                && inv.len() == pattern.n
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
            Some((fwd, inv)) => {
                SymmetricOrdering::Custom(PermRef::new_checked(fwd, inv, pattern.n))
            }
            None => SymmetricOrdering::Amd,
        };
        let params = CholeskySymbolicParams {
            supernodal_flop_ratio_threshold: supernodal,
            ..Default::default()
        };
        let sym = SymbolicSparseColMatRef::new_checked(
            pattern.n,
            pattern.n,
            &pattern.col_ptr,
            None,
            &pattern.row_idx,
        );
        let inner = factorize_symbolic_cholesky(sym, Side::Lower, ordering, params)
            .map_err(|e| Error::numerical(format!("symbolic Cholesky failed: {e:?}")))?;
        Ok(Symbolic {
            inner: Arc::new(inner),
            n: pattern.n,
        })
    }

    /// True when faer chose (or was told to use) the supernodal factorization.
    pub fn is_supernodal(&self) -> bool {
        matches!(self.inner.raw(), SymbolicCholeskyRaw::Supernodal(_))
    }

    /// Number of stored values of the factor L (its memory is 8 bytes each).
    pub fn factor_len(&self) -> usize {
        self.inner.len_val()
    }

    /// Numeric factorization of the matrix with `pattern` and `values`.
    pub fn factorize(&self, pattern: &Pattern, values: &[f64]) -> Result<Factor> {
        let a = SparseColMatRef::new(
            SymbolicSparseColMatRef::new_checked(
                pattern.n,
                pattern.n,
                &pattern.col_ptr,
                None,
                &pattern.row_idx,
            ),
            values,
        );
        let mut l_values = Vec::new();
        l_values
            .try_reserve_exact(self.inner.len_val())
            .map_err(|_| Error::numerical("out of memory for the Cholesky factor"))?;
        l_values.resize(self.inner.len_val(), 0.0);
        let par = Par::Seq;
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
                    "Cholesky factorization failed (matrix not SPD?): {e:?}"
                ))
            })?;
        Ok(Factor {
            symbolic: self.clone(),
            l_values,
        })
    }
}

/// A numeric Cholesky factor.
pub struct Factor {
    symbolic: Symbolic,
    l_values: Vec<f64>,
}

impl Factor {
    /// Solves A X = B in place for the columns of `rhs` (each of length n).
    pub fn solve(&self, rhs: &mut [Vec<f64>]) -> Result<()> {
        let n = self.symbolic.n;
        if rhs.iter().any(|c| c.len() != n) {
            return Err(Error::invalid(
                "right-hand side length does not match the system",
            ));
        }
        let mut b = Mat::<f64>::from_fn(n, rhs.len(), |i, j| rhs[j][i]);
        let par = Par::Seq;
        let inner = &self.symbolic.inner;
        let llt = faer::sparse::linalg::cholesky::LltRef::new(inner, &self.l_values);
        let mut mem = MemBuffer::try_new(inner.solve_in_place_scratch::<f64>(rhs.len(), par))
            .map_err(|_| Error::numerical("out of memory for the solve workspace"))?;
        llt.solve_in_place_with_conj(Conj::No, b.as_mut(), par, MemStack::new(&mut mem));
        for (j, col) in rhs.iter_mut().enumerate() {
            for (i, v) in col.iter_mut().enumerate() {
                *v = b[(i, j)];
                if !v.is_finite() {
                    return Err(Error::numerical("non-finite value in the FE solution"));
                }
            }
        }
        Ok(())
    }
}
