//! Sparse LU of the augmented Newton system (faer): the symbolic factorisation (fill-reducing
//! ordering, elimination structure) is computed once per problem, the numeric factorisation with
//! partial pivoting once per Newton step, into buffers that are reused.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::reborrow::Reborrow;
use faer::sparse::linalg::lu::{NumericLu, SymbolicLu, factorize_symbolic_lu};
use faer::sparse::{Argsort, Pair, SparseColMat, SymbolicSparseColMat};
use faer::{Conj, MatMut, Par};

use crate::error::{InclineError, Result};

/// A square sparse matrix of fixed pattern and its LU factors.
pub(crate) struct SparseLu {
    n: usize,
    symbolic: SymbolicSparseColMat<usize>,
    argsort: Argsort<usize>,
    lu_symbolic: SymbolicLu<usize>,
    numeric: NumericLu<usize, f64>,
    factor_buf: MemBuffer,
    solve_buf: MemBuffer,
    factored: bool,
}

fn lin_err(reason: impl std::fmt::Debug) -> InclineError {
    InclineError::LinearSolve { reason: format!("{reason:?}") }
}

impl SparseLu {
    /// Symbolic factorisation of an n × n matrix with entries at `pattern` (duplicates are summed).
    pub fn new(n: usize, pattern: &[(usize, usize)]) -> Result<Self> {
        let pairs: Vec<Pair<usize, usize>> = pattern.iter().map(|&(r, c)| Pair::new(r, c)).collect();
        let (symbolic, argsort) =
            SymbolicSparseColMat::try_new_from_indices(n, n, &pairs).map_err(lin_err)?;
        let lu_symbolic = factorize_symbolic_lu(symbolic.rb(), Default::default()).map_err(lin_err)?;
        let par = Par::Seq;
        let factor_buf =
            MemBuffer::try_new(lu_symbolic.factorize_numeric_lu_scratch::<f64>(par, Default::default()))
                .map_err(lin_err)?;
        let solve_buf =
            MemBuffer::try_new(lu_symbolic.solve_in_place_scratch::<f64>(1, par)).map_err(lin_err)?;
        Ok(Self {
            n,
            symbolic,
            argsort,
            lu_symbolic,
            numeric: NumericLu::new(),
            factor_buf,
            solve_buf,
            factored: false,
        })
    }

    /// Numeric factorisation with the values in pattern order.
    pub fn factorize(&mut self, values: &[f64]) -> Result<()> {
        self.factored = false;
        if values.iter().any(|v| !v.is_finite()) {
            return Err(InclineError::LinearSolve { reason: "non-finite Jacobian entry".into() });
        }
        let mat =
            SparseColMat::new_from_argsort(self.symbolic.clone(), &self.argsort, values).map_err(lin_err)?;
        self.lu_symbolic
            .factorize_numeric_lu(
                &mut self.numeric,
                mat.rb(),
                Par::Seq,
                MemStack::new(&mut self.factor_buf),
                Default::default(),
            )
            .map_err(lin_err)?;
        self.factored = true;
        Ok(())
    }

    /// Solves A x = b in place (after [`SparseLu::factorize`]); errors if the result is not finite
    /// (a numerically singular matrix).
    pub fn solve(&mut self, rhs: &mut [f64]) -> Result<()> {
        assert!(self.factored && rhs.len() == self.n);
        // `numeric` is the output of `factorize_numeric_lu` on a matrix with the symbolic
        // structure used to create `lu_symbolic` (checked by `factored`), as `new_unchecked` requires.
        let lu = faer::sparse::linalg::lu::LuRef::new_unchecked(&self.lu_symbolic, &self.numeric);
        let mat = MatMut::from_column_major_slice_mut(rhs, self.n, 1);
        lu.solve_in_place_with_conj(Conj::No, mat, Par::Seq, MemStack::new(&mut self.solve_buf));
        if rhs.iter().any(|x| !x.is_finite()) {
            return Err(InclineError::LinearSolve {
                reason: "singular Jacobian (non-finite Newton step)".into(),
            });
        }
        Ok(())
    }
}
