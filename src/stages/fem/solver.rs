//! Sparse direct solve of the reduced SPD system: the core Cholesky LL^T
//! ([`crate::core::linalg`]) on the FE [`Pattern`], with one symbolic factorization
//! (fill-reducing ordering, elimination tree, supernodes) per pattern, reused for every
//! set of values with that pattern (the contrast sweep). Everything runs with `Par::Seq`,
//! which is faster than faer's rayon parallelism on 2 cores and leaves the cores to the
//! sweep's own parallelism.

use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};

use super::assembly::Pattern;
use crate::core::error::{Error, Result};
pub use crate::core::linalg::SupernodalThreshold;
use crate::core::linalg::{Par, SpdFactor, SpdSymbolic};

/// Parallelism of every FE factorization and solve.
const PAR: Par = Par::Seq;

/// The compressed-column structure of `pattern` (faer checks it: sorted, in range).
fn structure(pattern: &Pattern) -> SymbolicSparseColMatRef<'_, usize> {
    SymbolicSparseColMatRef::new_checked(
        pattern.n,
        pattern.n,
        &pattern.col_ptr,
        None,
        &pattern.row_idx,
    )
}

/// A symbolic Cholesky factorization of a [`Pattern`], shareable between threads.
#[derive(Clone, Debug)]
pub struct Symbolic {
    inner: SpdSymbolic,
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
        Ok(Symbolic {
            inner: SpdSymbolic::analyse(structure(pattern), permutation, supernodal)?,
        })
    }

    /// True when faer chose (or was told to use) the supernodal factorization.
    pub fn is_supernodal(&self) -> bool {
        self.inner.is_supernodal()
    }

    /// Number of stored values of the factor L (its memory is 8 bytes each).
    pub fn factor_len(&self) -> usize {
        self.inner.factor_len()
    }

    /// Numeric factorization of the matrix with `pattern` (the analysed one) and `values`.
    pub fn factorize(&self, pattern: &Pattern, values: &[f64]) -> Result<Factor> {
        self.factorize_reusing(pattern, values, Vec::new())
    }

    /// [`Symbolic::factorize`] storing the factor in `storage` (from
    /// [`Factor::into_storage`]).
    pub fn factorize_reusing(
        &self,
        pattern: &Pattern,
        values: &[f64],
        storage: Vec<f64>,
    ) -> Result<Factor> {
        if values.len() != pattern.row_idx.len() {
            return Err(Error::invalid(
                "FE matrix values do not match the pattern's entries",
            ));
        }
        let a = SparseColMatRef::new(structure(pattern), values);
        Ok(Factor {
            inner: self.inner.factorize_reusing(a, PAR, storage)?,
        })
    }
}

/// A numeric Cholesky factor.
pub struct Factor {
    inner: SpdFactor,
}

impl Factor {
    /// The memory of the factor, for the next [`Symbolic::factorize_reusing`].
    pub fn into_storage(self) -> Vec<f64> {
        self.inner.into_storage()
    }

    /// Solves A X = B in place for the columns of `rhs` (each of length n).
    pub fn solve(&self, rhs: &mut [Vec<f64>]) -> Result<()> {
        self.inner.solve_columns(rhs, PAR)
    }
}
