//! Sparse linear solves through faer (sparse LU with partial pivoting), with
//! the symbolic work (fill-reducing ordering, elimination structure, triplet
//! sort) kept across solves of matrices of the same pattern ([`LuCache`]).

use faer::prelude::Solve;
use faer::sparse::linalg::solvers::{Lu, SymbolicLu};
use faer::sparse::{Argsort, Pair, SparseColMat, SymbolicSparseColMat, Triplet};

/// Why a sparse solve failed.
#[derive(Debug, thiserror::Error)]
pub enum LinearError {
    #[error("cannot build the sparse matrix: {0}")]
    Build(String),
    #[error("sparse LU failed (singular matrix): {0}")]
    Factor(String),
    #[error("the linear solve produced non-finite values")]
    NonFinite,
}

/// A square sparse matrix under assembly, as (row, col, value) triplets;
/// duplicate entries are summed.
#[derive(Clone, Debug, Default)]
pub struct Assembly {
    n: usize,
    entries: Vec<Triplet<usize, usize, f64>>,
}

impl Assembly {
    pub fn new(n: usize) -> Self {
        Self {
            n,
            entries: Vec::with_capacity(5 * n),
        }
    }
    pub fn size(&self) -> usize {
        self.n
    }
    /// Add `value` to entry (row, col).
    pub fn add(&mut self, row: usize, col: usize, value: f64) {
        self.entries.push(Triplet::new(row, col, value));
    }
    /// Forget the entries, keep the capacity (no allocation per Newton step).
    pub fn clear(&mut self) {
        self.entries.clear();
    }

    /// Solve A x = b by sparse LU.
    pub fn solve(&self, b: &[f64]) -> Result<Vec<f64>, LinearError> {
        let a = SparseColMat::<usize, f64>::try_new_from_triplets(self.n, self.n, &self.entries)
            .map_err(|e| LinearError::Build(format!("{e:?}")))?;
        let lu = a
            .sp_lu()
            .map_err(|e| LinearError::Factor(format!("{e:?}")))?;
        let rhs = faer::col::Col::from_fn(self.n, |i| b[i]);
        let x = lu.solve(&rhs);
        let out: Vec<f64> = (0..self.n).map(|i| x[i]).collect();
        if out.iter().all(|v| v.is_finite()) {
            Ok(out)
        } else {
            Err(LinearError::NonFinite)
        }
    }

    /// Factor A once for repeated solves (the pressure operator on a fixed mesh).
    pub fn factor(&self) -> Result<Factored, LinearError> {
        let a = SparseColMat::<usize, f64>::try_new_from_triplets(self.n, self.n, &self.entries)
            .map_err(|e| LinearError::Build(format!("{e:?}")))?;
        let lu = a
            .sp_lu()
            .map_err(|e| LinearError::Factor(format!("{e:?}")))?;
        Ok(Factored { n: self.n, lu })
    }

    /// Solve A x = b by sparse LU, reusing the symbolic analysis in `cache` when
    /// A has the pattern (the same (row, col) sequence) of the matrix that built it.
    pub fn solve_cached(
        &self,
        b: &[f64],
        cache: &mut Option<LuCache>,
    ) -> Result<Vec<f64>, LinearError> {
        let same = cache.as_ref().is_some_and(|c| {
            c.pattern.len() == self.entries.len()
                && c.pattern
                    .iter()
                    .zip(&self.entries)
                    .all(|(p, t)| p.row == t.row && p.col == t.col)
        });
        if !same {
            let pattern: Vec<Pair<usize, usize>> = self
                .entries
                .iter()
                .map(|t| Pair::new(t.row, t.col))
                .collect();
            let (symbolic, argsort) =
                SymbolicSparseColMat::try_new_from_indices(self.n, self.n, &pattern)
                    .map_err(|e| LinearError::Build(format!("{e:?}")))?;
            let lu = SymbolicLu::try_new(symbolic.as_ref())
                .map_err(|e| LinearError::Factor(format!("{e:?}")))?;
            *cache = Some(LuCache {
                pattern,
                symbolic,
                argsort,
                lu,
                values: Vec::with_capacity(self.entries.len()),
            });
        }
        let c = cache.as_mut().expect("built above");
        c.values.clear();
        c.values.extend(self.entries.iter().map(|t| t.val));
        let a = SparseColMat::new_from_argsort(c.symbolic.clone(), &c.argsort, &c.values)
            .map_err(|e| LinearError::Build(format!("{e:?}")))?;
        let lu = Lu::try_new_with_symbolic(c.lu.clone(), a.as_ref())
            .map_err(|e| LinearError::Factor(format!("{e:?}")))?;
        let rhs = faer::col::Col::from_fn(self.n, |i| b[i]);
        let x = lu.solve(&rhs);
        let out: Vec<f64> = (0..self.n).map(|i| x[i]).collect();
        if out.iter().all(|v| v.is_finite()) {
            Ok(out)
        } else {
            Err(LinearError::NonFinite)
        }
    }

    /// y_i = Σ_j |A_ij x_j| (the scale of a residual row).
    pub fn apply_abs(&self, x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; self.n];
        for t in &self.entries {
            y[t.row] += (t.val * x[t.col]).abs();
        }
        y
    }

    /// y = A x (for residual checks).
    pub fn apply(&self, x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; self.n];
        for t in &self.entries {
            y[t.row] += t.val * x[t.col];
        }
        y
    }
}

/// The symbolic part of a sparse LU, for matrices of one pattern.
#[derive(Debug)]
pub struct LuCache {
    pattern: Vec<Pair<usize, usize>>,
    symbolic: SymbolicSparseColMat<usize>,
    argsort: Argsort<usize>,
    lu: SymbolicLu<usize>,
    values: Vec<f64>,
}

/// A sparse LU factorisation kept for repeated solves.
#[derive(Debug)]
pub struct Factored {
    n: usize,
    lu: faer::sparse::linalg::solvers::Lu<usize, f64>,
}

impl Factored {
    /// Solve A x = b with the stored factors.
    pub fn solve(&self, b: &[f64]) -> Result<Vec<f64>, LinearError> {
        let rhs = faer::col::Col::from_fn(self.n, |i| b[i]);
        let x = self.lu.solve(&rhs);
        let out: Vec<f64> = (0..self.n).map(|i| x[i]).collect();
        if out.iter().all(|v| v.is_finite()) {
            Ok(out)
        } else {
            Err(LinearError::NonFinite)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_tridiagonal_system_exactly() {
        // −x_{i−1} + 2x_i − x_{i+1} = b with x = i² has b = −2 inside (exact second difference).
        let n = 6;
        let mut a = Assembly::new(n);
        let x: Vec<f64> = (0..n).map(|i| (i * i) as f64).collect();
        for i in 0..n {
            a.add(i, i, 2.0);
            if i > 0 {
                a.add(i, i - 1, -1.0);
            }
            if i + 1 < n {
                a.add(i, i + 1, -1.0);
            }
        }
        let b = a.apply(&x);
        let y = a.solve(&b).unwrap();
        for i in 0..n {
            approx::assert_abs_diff_eq!(y[i], x[i], epsilon = 1e-12);
        }
    }

    #[test]
    fn a_cached_symbolic_factorisation_solves_a_new_matrix_of_the_same_pattern() {
        let build = |scale: f64| {
            let mut a = Assembly::new(3);
            for (r, c, v) in [
                (0, 0, 4.0),
                (0, 1, 1.0),
                (1, 1, 3.0),
                (2, 0, 1.0),
                (2, 2, 2.0),
            ] {
                a.add(r, c, v * if r == c { scale } else { 1.0 });
            }
            a
        };
        let mut cache = None;
        for scale in [1.0, 2.5, 7.0] {
            let a = build(scale);
            let x = [1.0, -2.0, 0.5];
            let y = a.solve_cached(&a.apply(&x), &mut cache).unwrap();
            for i in 0..3 {
                approx::assert_abs_diff_eq!(y[i], x[i], epsilon = 1e-13);
            }
        }
        // A different pattern rebuilds the analysis instead of misreading values.
        let mut b = build(1.0);
        b.add(1, 2, 1.0);
        let x = [0.3, 0.2, 0.1];
        let y = b.solve_cached(&b.apply(&x), &mut cache).unwrap();
        approx::assert_abs_diff_eq!(y[2], 0.1, epsilon = 1e-13);
    }

    #[test]
    fn singular_matrix_is_an_error_not_a_panic() {
        let mut a = Assembly::new(2);
        a.add(0, 0, 1.0);
        a.add(1, 0, 1.0);
        assert!(a.solve(&[1.0, 2.0]).is_err());
    }
}
