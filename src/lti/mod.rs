//! Linear time-invariant systems: state space, eigenvalues, Lyapunov and Riccati equations,
//! LQR, pole placement, balanced truncation (BT), fractional balanced reduction (FBR), the
//! minimum stable reduction (MSR/TMSR), minimal realisation and matrix CSV files.
//!
//! Vocabulary and argument order follow python-control (`lyap`, `care`, `lqr`, `place`,
//! `hsvd`, `balred`, `minreal`, `ctrb`, `obsv`).
//!
//! Numerical methods (faer 0.24 exposes LU, QR, SVD and eigenvalues but not its Schur form):
//! - `schur`: our own real Schur form (Householder Hessenberg, LAPACK `dlahqr`'s Francis
//!   double-shift QR, `dlanv2` blocks) and its complex triangular form.
//! - `eig_bounded`: from that one Schur form, each eigenvalue carries the error bound
//!   `cond u |A|_F` (condition numbers by triangular solves); only the ring of a defective
//!   eigenvalue (ill-conditioned members whose error discs overlap) is replaced by its mean.
//!   Poles are unstable, stable, marginal or undecided; `stability` answers "is every pole
//!   left of t?".
//! - `sign`: the scaled Newton iteration for the matrix sign function, shared by `care` (the
//!   Hamiltonian) and `stable_part` (the stable subsystem by the spectral projector).
//! - `lyap`: Bartels-Stewart on the real Schur form + refinement with the residual in
//!   double-double (`dd`); Kronecker form for small mixed-spectrum matrices.
//! - `care`: sign function of the Hamiltonian + Newton-Kleinman steps with exact line search;
//!   the result must make `A - B R^-1 B^T X` Hurwitz or the call fails.
//! - `place`: Kautsky-Nichols-Van Dooren method 0 on complex eigenvectors.
//! - `balred`, `fbr`, `msr`: TMSR Algorithms 1-3 with docs/conventions.md's regularisation.
//! - `minreal`: orthogonal staircase (controllable part, then observable part).

mod bt;
mod care;
mod dd;
mod eig;
mod error;
mod fbr;
mod io;
mod lyap;
mod minreal;
mod msr;
mod place;
mod schur;
mod sign;
mod statefbk;
mod statespace;
pub(crate) mod util;

pub use bt::{Balred, HSV_ZERO_RTOL, balred, hsvd};
pub use care::{care, care_residual, care_residual_g};
pub use eig::{
    DEFECTIVE_COND, Pole, PoleClass, PoleCounts, Stability, StabilityVerdict, abscissa_of,
    eig_bounded, eigvals, eigvals_unrefined, pole_counts, spectral_abscissa, stability,
    stability_of,
};
pub use error::LtiError;
pub use fbr::{Fbr, fbr};
pub use io::{MatrixFileError, parse_matrix_csv, read_matrix_csv, write_matrix_csv};
pub use lyap::{KRONECKER_MAX_N, LyapSolver, lyap, lyap_residual};
pub use minreal::{krylov_basis, minreal, pbh_unobservable};
pub use msr::{MsrOptions, MsrResult, MsrSweep, Rerun, msr, msr_at_order, tmsr};
pub use place::place;
pub use sign::stable_part;
pub use statefbk::{Lqr, ctrb, ctrb_rank, lqr, obsv, obsv_rank};
pub use statespace::StateSpace;
