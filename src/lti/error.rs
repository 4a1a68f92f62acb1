//! The error type of the linear-systems toolkit.

/// What went wrong in an `lti` computation, with enough context to act on it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LtiError {
    /// A matrix argument has the wrong shape.
    #[error("dimension mismatch in {what}: expected {expected}, got {got}")]
    DimensionMismatch {
        what: String,
        expected: String,
        got: String,
    },
    /// A matrix argument contains NaN or an infinity.
    #[error("{what} contains a non-finite entry (NaN or infinity)")]
    NonFinite { what: String },
    /// A matrix that must be invertible is (numerically) singular.
    #[error("{what} is singular to working precision")]
    SingularMatrix { what: String },
    /// A weight that must be symmetric positive definite is not.
    #[error("{what} must be symmetric positive definite")]
    NotPositiveDefinite { what: String },
    /// The Lyapunov solver needs a Hurwitz (or anti-Hurwitz) matrix.
    #[error(
        "Lyapunov equation A X + X A^T + Q = 0: A must have all eigenvalues in the open left half plane (or all in the right), {detail}"
    )]
    NotStable { detail: String },
    /// The Riccati equation has no stabilising solution.
    #[error(
        "the algebraic Riccati equation has no stabilising solution: {detail} (the Hamiltonian has eigenvalues on or near the imaginary axis, or (A, B) is not stabilisable)"
    )]
    NoStabilisingSolution { detail: String },
    /// (A, B) cannot be stabilised / poles cannot be placed.
    #[error("(A, B) is not stabilisable: {detail}")]
    NotStabilisable { detail: String },
    /// The requested poles cannot be assigned.
    #[error("pole placement failed: {detail}")]
    PolePlacement { detail: String },
    /// MSR reached r = n without a stabilising reduced controller.
    #[error(
        "MSR found no reduced order r <= n = {n} whose LQR stabilises the full system (best max Re of the closed loop: {best_abscissa:e})"
    )]
    MsrNotStabilised { n: usize, best_abscissa: f64 },
    /// MSR tried every order and none had a reduced LQR to test.
    #[error(
        "MSR: the reduced Riccati equation had no stabilising solution at any order r = {first}..{n}, so no reduced LQR could be tested (very unequal weights, e.g. an R/Q ratio of 1e14, leave the Hamiltonian too badly scaled for the solver; try weights closer to each other)"
    )]
    MsrNoReducedLqr { first: usize, n: usize },
    /// MSR at a fixed order: its reduced LQR does not exist or is not proven to stabilise the
    /// full system.
    #[error("MSR at the fixed order r = {r}: {detail}")]
    OrderNotStabilised { r: usize, detail: String },
    /// An iterative factorisation did not converge.
    #[error("{what} did not converge")]
    NoConvergence { what: String },
    /// A scalar argument is out of range.
    #[error("invalid argument {what}: {detail}")]
    InvalidArgument { what: String, detail: String },
}

impl LtiError {
    pub(crate) fn dims(what: &str, expected: impl ToString, got: impl ToString) -> Self {
        LtiError::DimensionMismatch {
            what: what.to_string(),
            expected: expected.to_string(),
            got: got.to_string(),
        }
    }
}
