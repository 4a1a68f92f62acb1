//! The continuous-time state-space model `xdot = A x + B u, y = C x` (no feedthrough).

use super::eig::{Pole, PoleCounts, eig_bounded, eigvals, pole_counts};
use super::error::LtiError;
use super::util::{check_finite, shape};
use crate::linalg::{C64, Mat};

/// `{A, B, C}` with checked, consistent dimensions: A is n x n, B n x m, C p x n.
#[derive(Debug, Clone)]
pub struct StateSpace {
    pub a: Mat,
    pub b: Mat,
    pub c: Mat,
}

impl StateSpace {
    /// Checks shapes (A square, B with n rows, C with n columns) and finiteness.
    pub fn new(a: Mat, b: Mat, c: Mat) -> Result<Self, LtiError> {
        if a.nrows() != a.ncols() {
            return Err(LtiError::dims(
                "StateSpace A",
                "a square matrix",
                shape(a.as_ref()),
            ));
        }
        let n = a.nrows();
        if b.nrows() != n {
            return Err(LtiError::dims(
                "StateSpace B",
                format!("{n} rows (A is {n}x{n})"),
                shape(b.as_ref()),
            ));
        }
        if c.ncols() != n {
            return Err(LtiError::dims(
                "StateSpace C",
                format!("{n} columns (A is {n}x{n})"),
                shape(c.as_ref()),
            ));
        }
        check_finite("StateSpace A", a.as_ref())?;
        check_finite("StateSpace B", b.as_ref())?;
        check_finite("StateSpace C", c.as_ref())?;
        Ok(StateSpace { a, b, c })
    }

    /// Number of states.
    pub fn n(&self) -> usize {
        self.a.nrows()
    }

    /// Number of inputs.
    pub fn m(&self) -> usize {
        self.b.ncols()
    }

    /// Number of outputs.
    pub fn p(&self) -> usize {
        self.c.nrows()
    }

    /// Eigenvalues of A (see [`eigvals`] for the treatment of defective eigenvalues).
    pub fn poles(&self) -> Result<Vec<C64>, LtiError> {
        eigvals(self.a.as_ref())
    }

    /// Eigenvalues of A with their error bounds (see [`eig_bounded`]).
    pub fn spectrum(&self) -> Result<Vec<Pole>, LtiError> {
        eig_bounded(self.a.as_ref())
    }

    /// Open-loop poles classified with `tol` (unstable Re - bound > tol, ...).
    pub fn pole_counts(&self, tol: f64) -> Result<PoleCounts, LtiError> {
        Ok(pole_counts(&self.spectrum()?, tol))
    }

    /// The same system with a different output matrix (TMSR's task outputs).
    pub fn with_output(&self, c: Mat) -> Result<Self, LtiError> {
        StateSpace::new(self.a.clone(), self.b.clone(), c)
    }
}
