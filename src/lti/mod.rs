//! Linear time-invariant systems: state space, eigenvalues, Lyapunov and Riccati equations,
//! LQR, pole placement, balanced truncation (BT), fractional balanced reduction (FBR), the
//! minimum stable reduction (MSR/TMSR), minimal realisation and matrix CSV files.
//!
//! Vocabulary and argument order follow python-control (`lyap`, `care`, `lqr`, `place`,
//! `hsvd`, `balred`, `minreal`, `ctrb`, `obsv`).

mod bt;
mod care;
mod eig;
mod error;
mod fbr;
mod io;
mod lyap;
mod minreal;
mod msr;
mod place;
mod statefbk;
mod statespace;
mod util;

pub use bt::{Balred, HSV_ZERO_RTOL, balred, hsvd};
pub use care::{care, care_residual, care_residual_g};
pub use eig::{
    CLUSTER_RTOL, PoleCounts, abscissa_of, eigvals, eigvals_unrefined, pole_counts,
    spectral_abscissa,
};
pub use error::LtiError;
pub use fbr::{Fbr, fbr};
pub use io::{MatrixFileError, parse_matrix_csv, read_matrix_csv, write_matrix_csv};
pub use lyap::{LyapSolver, lyap, lyap_residual};
pub use minreal::{krylov_basis, minreal};
pub use msr::{MsrOptions, MsrResult, msr};
pub use place::place;
pub use statefbk::{Lqr, ctrb, ctrb_rank, lqr, obsv, obsv_rank};
pub use statespace::StateSpace;
