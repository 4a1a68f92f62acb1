//! Minimum stable balanced reduction, TMSR Algorithm 3 (TMSR = MSR with a task output C).
//!
//! Efficiency: the FBR Riccati, the two gramians and the balancing of the stabilised system do
//! not depend on r, so they are computed once; each order r then costs one truncation (leading
//! blocks of the balanced realisation), the r x r reduced LQR and the n x n closed-loop
//! eigenvalues.

use super::care::Refine;
use super::eig::{PoleCounts, Stability, StabilityVerdict, eigvals, pole_counts, stability};
use super::error::LtiError;
use super::fbr::stabilise_and_balance;
use super::statefbk::lqr_imp;
use super::statespace::StateSpace;
use super::util::{check_psd, check_shape, check_spd};
use crate::linalg::{C64, Mat};

/// Settings of [`msr`]; the defaults are CONVENTIONS.md's.
#[derive(Debug, Clone)]
pub struct MsrOptions {
    /// State weight on the states of the system handed in (default I, n x n).
    pub q: Option<Mat>,
    /// Input weight (default I, m x m).
    pub r: Option<Mat>,
    /// Pole classification tolerance: unstable when Re > pole_tol (default 1e-9).
    pub pole_tol: f64,
    /// eps of the FBR Riccati `... + C^T C + eps I = 0` (default 1e-8).
    pub fbr_regularization: f64,
    /// When > 0, the closed loop must have every pole with Re < -stability_margin (default 0:
    /// no pole with Re > pole_tol).
    pub stability_margin: f64,
    /// Also evaluate every order after r_min up to n (for abscissa-vs-r plots).
    pub scan_all: bool,
}

impl Default for MsrOptions {
    fn default() -> Self {
        MsrOptions {
            q: None,
            r: None,
            pole_tol: 1e-9,
            fbr_regularization: 1e-8,
            stability_margin: 0.0,
            scan_all: false,
        }
    }
}

/// Result of [`msr`].
#[derive(Debug, Clone)]
pub struct MsrResult {
    /// The minimum stable reduced order.
    pub r_min: usize,
    /// Order of the system handed in.
    pub n: usize,
    /// Open-loop pole classes (with `pole_tol`).
    pub open_loop: PoleCounts,
    /// FBR reduced system at r_min and its state map `x_r = Tr x` (r_min x n).
    pub ar: Mat,
    pub br: Mat,
    pub cr: Mat,
    pub tr: Mat,
    /// m x r_min reduced LQR gain: `u = -Kr Tr x` stabilises the full system.
    pub kr: Mat,
    /// Hankel singular values of the stabilised system, descending.
    pub hsv: Vec<f64>,
    /// Eigenvalues of `A - B Kr Tr` at r_min.
    pub closed_loop_poles: Vec<C64>,
    /// `(r, max Re eig(A - B Kr Tr))` for every r tried; NaN where the reduced Riccati
    /// equation had no stabilising solution.
    pub abscissa: Vec<(usize, f64)>,
    /// The stability test of every order tried (None where the reduced Riccati equation had no
    /// stabilising solution).
    pub checks: Vec<(usize, Option<Stability>)>,
    /// True when the numbers, not rounding, decided `r_min`: its closed loop is proven stable
    /// and every lower order tried was proven unstable (or had no reduced LQR).
    pub decided: bool,
}

impl MsrResult {
    /// The stability test at `r` (None when r was not tried or had no reduced LQR).
    pub fn check_at(&self, r: usize) -> Option<Stability> {
        self.checks
            .iter()
            .find(|(k, _)| *k == r)
            .and_then(|(_, s)| *s)
    }
}

/// MSR / TMSR (Algorithm 3): the smallest r, starting at the number of unstable open-loop
/// poles, whose reduced LQR (`Qr = Tr Q Tr^T`, `Rr = R`) stabilises the full system.
/// Error [`LtiError::MsrNotStabilised`] when no r <= n does.
pub fn msr(sys: &StateSpace, opts: &MsrOptions) -> Result<MsrResult, LtiError> {
    let (n, m) = (sys.n(), sys.m());
    let q = match &opts.q {
        Some(q) => {
            check_shape("msr: Q", q.as_ref(), n, n)?;
            check_psd("msr: Q", q.as_ref())?;
            q.clone()
        }
        None => Mat::identity(n, n),
    };
    let rw = match &opts.r {
        Some(r) => {
            check_shape("msr: R", r.as_ref(), m, m)?;
            check_spd("msr: R", r.as_ref())?;
            r.clone()
        }
        None => Mat::identity(m, m),
    };
    for (what, v) in [
        ("pole_tol", opts.pole_tol),
        ("stability_margin", opts.stability_margin),
    ] {
        if !(v >= 0.0 && v.is_finite()) {
            return Err(LtiError::InvalidArgument {
                what: what.to_string(),
                detail: format!("must be finite and >= 0, got {v}"),
            });
        }
    }
    let open_loop = pole_counts(&sys.spectrum()?, opts.pole_tol);
    let fb = stabilise_and_balance(sys, opts.fbr_regularization)?;
    let tb = &fb.bal.tb;
    // Tr Q Tr^T for every r is the leading block of Tb Q Tb^T.
    let qb = super::util::symmetrise((tb * &q * tb.transpose()).as_ref());
    // Stable: every pole's error disc at or left of the threshold.
    let threshold = if opts.stability_margin > 0.0 {
        -opts.stability_margin
    } else {
        opts.pole_tol
    };

    let mut abscissa = Vec::new();
    let mut checks = Vec::new();
    let mut decided = true;
    let mut found: Option<(usize, Mat)> = None;
    for r in open_loop.unstable..=n {
        let (ar, br, _, _, tr) = fb.truncate(r);
        let kr = if r == 0 {
            Mat::zeros(m, 0)
        } else {
            let qr = qb.as_ref().submatrix(0, 0, r, r);
            match lqr_imp(ar.as_ref(), br.as_ref(), qr, rw.as_ref(), Refine::Light) {
                Ok(l) => l.k,
                Err(_) => {
                    abscissa.push((r, f64::NAN));
                    checks.push((r, None));
                    continue;
                }
            }
        };
        let acl = &sys.a - (&sys.b * &kr) * &tr;
        let test = stability(acl.as_ref(), threshold)?;
        abscissa.push((r, test.abscissa));
        checks.push((r, Some(test)));
        if found.is_none() {
            match test.verdict {
                StabilityVerdict::Stable => {
                    found = Some((r, kr));
                    if !opts.scan_all {
                        break;
                    }
                }
                StabilityVerdict::Undecided => decided = false,
                StabilityVerdict::Unstable => {}
            }
        }
    }
    let Some((r_min, kr)) = found else {
        let best = abscissa
            .iter()
            .map(|&(_, a)| a)
            .filter(|a| !a.is_nan())
            .fold(f64::INFINITY, f64::min);
        return Err(LtiError::MsrNotStabilised {
            n,
            best_abscissa: best,
        });
    };
    let (ar, br, cr, _, tr) = fb.truncate(r_min);
    let closed_loop_poles = eigvals((&sys.a - (&sys.b * &kr) * &tr).as_ref())?;
    Ok(MsrResult {
        r_min,
        n,
        open_loop,
        ar,
        br,
        cr,
        tr,
        kr,
        hsv: fb.bal.hsv.clone(),
        closed_loop_poles,
        abscissa,
        checks,
        decided,
    })
}

/// TMSR: [`msr`] of `{A, B, C_task}`, the system with its output replaced by a task output.
pub fn tmsr(sys: &StateSpace, c_task: Mat, opts: &MsrOptions) -> Result<MsrResult, LtiError> {
    msr(&sys.with_output(c_task)?, opts)
}
