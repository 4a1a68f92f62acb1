//! Minimum stable balanced reduction, TMSR Algorithm 3 (TMSR = MSR with a task output C).
//!
//! Efficiency: the FBR Riccati, the two gramians and the balancing of the stabilised system do
//! not depend on r, so they are computed once; each order r then costs one truncation (leading
//! blocks of the balanced realisation), the r x r reduced LQR and the n x n closed-loop
//! eigenvalues. None of that depends on the criterion (pole tolerance, stability margin), so
//! [`MsrSweep`] keeps it, and the rounding check's reruns, for every criterion of a sweep.

use super::care::Refine;
use super::eig::{
    ClosedLoopSpectrum, Pole, PoleCounts, Stability, StabilityVerdict, eigvals, expand,
    pole_counts, stability_with_poles,
};
use super::error::LtiError;
use super::fbr::{FbrBalanced, stabilise_and_balance};
use super::statefbk::lqr_checked;
use super::statespace::StateSpace;
use super::util::{check_psd, check_shape, check_spd};
use crate::linalg::{C64, Mat};
use faer::MatRef;
use faer::linalg::solvers::Llt;
use rayon::prelude::*;
use std::sync::OnceLock;

/// Settings of [`msr`]; the defaults are docs/conventions.md's.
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
    /// The rounding check: how many reruns on rounding-level perturbations of `A` must reach
    /// the same decided r_min before MSR calls its answer decided (default 8; 0 turns the
    /// check off, and `decided` then rests on the eigenvalue bounds alone). An answer that
    /// rounding moves with probability p passes all K reruns with probability (1 - p)^K.
    pub rounding_runs: usize,
    /// Relative size of those perturbations: rerun k replaces each `a_ij` by
    /// `a_ij (1 + rho xi_ij)`, `xi_ij` uniform in `[-1, 1)` from a fixed seed (default 1e-14).
    pub rounding_perturbation: f64,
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
            rounding_runs: 8,
            rounding_perturbation: 1e-14,
        }
    }
}

/// Result of [`msr`] and [`msr_at_order`].
#[derive(Debug, Clone)]
pub struct MsrResult {
    /// The minimum stable reduced order ([`msr_at_order`]: the order asked for).
    pub r_min: usize,
    /// Order of the system handed in.
    pub n: usize,
    /// Open-loop pole classes (with `pole_tol`).
    pub open_loop: PoleCounts,
    /// The open-loop poles with their error bounds, which the classes count.
    pub open_loop_poles: Vec<Pole>,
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
    /// True when the numbers, not rounding, decided `r_min`: `decided_by_bounds`, and every
    /// rerun of the rounding check reached the same r_min, decided by its own bounds.
    pub decided: bool,
    /// True when the eigenvalue bounds decided `r_min`: its closed loop is proven stable and
    /// every lower order tried was proven unstable (or had no reduced LQR).
    pub decided_by_bounds: bool,
    /// The reruns of the rounding check, in seed order, up to the first that disagrees; empty
    /// when it did not run (turned off, or the bounds had not decided the answer).
    pub rounding_reruns: Vec<Rerun>,
}

/// One rerun of MSR's rounding check, on a rounding-level perturbation of `A`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Rerun {
    /// Its r_min (None when no order stabilised the perturbed system, or MSR failed on it).
    pub r_min: Option<usize>,
    /// Whether its own eigenvalue bounds decided that r_min.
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
/// Error [`LtiError::MsrNotStabilised`] when no r <= n does. An answer the eigenvalue bounds
/// decide is then rerun [`MsrOptions::rounding_runs`] times on perturbed data (the rounding
/// check), which costs that many more MSR runs.
pub fn msr(sys: &StateSpace, opts: &MsrOptions) -> Result<MsrResult, LtiError> {
    MsrSweep::prepare(sys, opts, false)?.run(opts.pole_tol, opts.stability_margin, opts.scan_all)
}

/// [`msr`] of one system under several criteria: pole tolerances, stability margins, with or
/// without `scan_all`. What no criterion changes is computed once and kept: the open-loop
/// spectrum, the FBR balancing, and per order the reduced LQR gain and the closed loop's
/// spectrum, for the system and for each perturbed system of the rounding check. So a sweep of
/// k criteria costs one MSR's FBR instead of k, and every result is bit for bit what [`msr`]
/// gives with those settings. Its caches fill as criteria reach them, from any thread.
pub struct MsrSweep {
    q: Mat,
    rw: Mat,
    opts: MsrOptions,
    base: Prepared,
    /// The rounding check's perturbed systems, prepared when a criterion first reruns them
    /// (None: MSR failed on that system before any order).
    reruns: Vec<OnceLock<Option<Prepared>>>,
}

impl MsrSweep {
    /// Checks `opts` and prepares `sys` with its weights and FBR regularisation; `pole_tol`,
    /// `stability_margin` and `scan_all` are only the defaults of [`MsrSweep::run`]'s callers.
    pub fn new(sys: &StateSpace, opts: &MsrOptions) -> Result<MsrSweep, LtiError> {
        MsrSweep::prepare(sys, opts, true)
    }

    /// `keep`: whether to keep what a criterion computes for the next (a sweep), or drop it
    /// after use (one [`msr`] run, which asks for nothing twice).
    fn prepare(sys: &StateSpace, opts: &MsrOptions, keep: bool) -> Result<MsrSweep, LtiError> {
        let (q, rw) = checked_weights(sys, opts)?;
        let base = Prepared::new(sys.clone(), &q, &rw, opts.fbr_regularization, keep)?;
        Ok(MsrSweep {
            reruns: (0..opts.rounding_runs).map(|_| OnceLock::new()).collect(),
            q,
            rw,
            opts: opts.clone(),
            base,
        })
    }

    /// [`msr`] with these three settings and the rest of the options given to
    /// [`MsrSweep::new`].
    pub fn run(
        &self,
        pole_tol: f64,
        stability_margin: f64,
        scan_all: bool,
    ) -> Result<MsrResult, LtiError> {
        check_criterion(pole_tol, stability_margin)?;
        let threshold = stable_threshold(pole_tol, stability_margin);
        let mut res = self.base.scan(pole_tol, threshold, scan_all)?;
        if res.decided_by_bounds && self.opts.rounding_runs > 0 {
            // Rounding inside the FBR Riccati equation and the balancing can move what rests on
            // near-equal Hankel singular values (the truncated subspace) by far more than the
            // closed loop's eigenvalue bounds, which take Kr and Tr as exact. Rerunning on data
            // perturbed at rounding level samples that spread: an answer that moves is
            // rounding's. The reruns run in batches of rayon's thread count, so that an answer
            // the first rerun moves costs no more wall time than one rerun.
            let batch = rayon::current_num_threads().max(1);
            'batches: for (b, slots) in self.reruns.chunks(batch).enumerate() {
                let reruns: Vec<Rerun> = slots
                    .par_iter()
                    .enumerate()
                    .map(|(i, slot)| self.rerun(b * batch + i, slot, pole_tol, threshold))
                    .collect();
                for rerun in reruns {
                    res.rounding_reruns.push(rerun);
                    // An answer that one rerun moves is undecided already; the rest would not
                    // change that.
                    if !(rerun.decided && rerun.r_min == Some(res.r_min)) {
                        res.decided = false;
                        break 'batches;
                    }
                }
            }
        }
        Ok(res)
    }

    /// Rerun `k` (seed `k + 1`) of the rounding check at one criterion, its system prepared on
    /// first use.
    fn rerun(
        &self,
        k: usize,
        slot: &OnceLock<Option<Prepared>>,
        pole_tol: f64,
        threshold: f64,
    ) -> Rerun {
        let prepare = || {
            perturbed(
                &self.base.sys,
                self.opts.rounding_perturbation,
                k as u64 + 1,
            )
            .and_then(|p| {
                Prepared::new(
                    p,
                    &self.q,
                    &self.rw,
                    self.opts.fbr_regularization,
                    self.base.keeps(),
                )
            })
            .ok()
        };
        let fresh;
        let prepared = if self.base.keeps() {
            // Prepared outside the cell's initialisation: preparing joins rayon tasks, and a
            // thread that steals work while it holds a cell's initialisation could meet that
            // cell again (two criteria run at once) and deadlock. Two threads may then both
            // prepare the same system, with the same result; the first to finish fills the cell.
            match slot.get() {
                Some(p) => p,
                None => {
                    let p = prepare();
                    slot.get_or_init(|| p)
                }
            }
        } else {
            fresh = prepare();
            &fresh
        };
        match prepared
            .as_ref()
            .map(|p| p.scan(pole_tol, threshold, false))
        {
            Some(Ok(r)) => Rerun {
                r_min: Some(r.r_min),
                decided: r.decided_by_bounds,
            },
            _ => Rerun {
                r_min: None,
                decided: false,
            },
        }
    }
}

/// `sys` with each entry of `A` multiplied by `1 + rho xi`, `xi` uniform in `[-1, 1)` from the
/// seeded stream: zeros stay zero, so the structure the solvers exploit stays too.
fn perturbed(sys: &StateSpace, rho: f64, seed: u64) -> Result<StateSpace, LtiError> {
    let mut xi = super::util::uniform_stream(splitmix64(seed));
    let n = sys.n();
    let a = Mat::from_fn(n, n, |i, j| sys.a[(i, j)] * (1.0 + 2.0 * rho * xi()));
    StateSpace::new(a, sys.b.clone(), sys.c.clone())
}

/// One step of splitmix64: well-separated starting states for the LCG of neighbouring seeds.
fn splitmix64(seed: u64) -> u64 {
    let mut z = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// What MSR computes for a system and its weights before any criterion: the open-loop poles,
/// the FBR balancing, `Tb Q Tb^T`, the factor of R, and per order (filled on first use) the
/// reduced gain and the closed loop's spectrum.
struct Prepared {
    sys: StateSpace,
    open_loop_poles: Vec<Pole>,
    fb: FbrBalanced,
    qb: Mat,
    r_llt: Llt<f64>,
    /// Per order, when kept (a sweep): filled on first use.
    orders: Option<Vec<OnceLock<Order>>>,
}

/// One order's reduced LQR gain (None: its reduced Riccati equation had no stabilising
/// solution) and, with a gain, the closed loop's spectrum.
struct Order {
    gain: Option<Mat>,
    spectrum: Option<Result<ClosedLoopSpectrum, LtiError>>,
}

/// An [`Order`] kept in a sweep's cache or computed for one use.
enum OrderRef<'a> {
    Kept(&'a Order),
    Fresh(Order),
}

impl std::ops::Deref for OrderRef<'_> {
    type Target = Order;
    fn deref(&self) -> &Order {
        match self {
            OrderRef::Kept(o) => o,
            OrderRef::Fresh(o) => o,
        }
    }
}

impl Prepared {
    fn new(sys: StateSpace, q: &Mat, rw: &Mat, eps: f64, keep: bool) -> Result<Prepared, LtiError> {
        // Independent: side by side when rayon has a second thread. The calling thread takes
        // the longer arm, since a thread left waiting for the other's arm may be put to sleep,
        // and waking it costs tens of microseconds.
        let (fb, open_loop_poles) =
            rayon::join(|| stabilise_and_balance(&sys, eps), || sys.spectrum());
        let (open_loop_poles, fb) = (open_loop_poles?, fb?);
        let tb = &fb.bal.tb;
        // Tr Q Tr^T for every r is the leading block of Tb Q Tb^T.
        let qb = super::util::symmetrise((tb * q * tb.transpose()).as_ref());
        let r_llt = weight_factor(rw)?;
        Ok(Prepared {
            orders: keep.then(|| (0..=sys.n()).map(|_| OnceLock::new()).collect()),
            sys,
            open_loop_poles,
            fb,
            qb,
            r_llt,
        })
    }

    /// Whether it keeps what its orders compute (a sweep) or drops it after use (one MSR run).
    fn keeps(&self) -> bool {
        self.orders.is_some()
    }

    /// Order r's gain and spectrum: kept in a sweep, computed afresh (and dropped after use)
    /// in a single MSR run, which never asks twice and so keeps its memory warm instead.
    fn order(&self, r: usize) -> OrderRef<'_> {
        match &self.orders {
            Some(orders) => OrderRef::Kept(orders[r].get_or_init(|| self.compute_order(r))),
            None => OrderRef::Fresh(self.compute_order(r)),
        }
    }

    /// Runs inside its cell's initialisation in a sweep, so it must not join rayon tasks (a
    /// thread that steals work there could meet the same cell again; see `MsrSweep::rerun`).
    fn compute_order(&self, r: usize) -> Order {
        let (ar, br, _, _, tr) = self.fb.truncate(r);
        let qr = self.qb.as_ref().submatrix(0, 0, r, r);
        // Only a stabilising gain matters while searching, so the reduced Riccati equations get
        // a single refinement step.
        match reduced_gain(&ar, &br, qr, &self.r_llt, self.sys.m(), Refine::Light) {
            Ok(kr) => Order {
                spectrum: Some(ClosedLoopSpectrum::new(
                    closed_loop(&self.sys, &kr, &tr).as_ref(),
                )),
                gain: Some(kr),
            },
            Err(_) => Order {
                gain: None,
                spectrum: None,
            },
        }
    }

    /// [`msr`] without the rounding check, at one criterion.
    fn scan(&self, pole_tol: f64, threshold: f64, scan_all: bool) -> Result<MsrResult, LtiError> {
        let n = self.sys.n();
        let open_loop = pole_counts(&self.open_loop_poles, pole_tol);
        let mut abscissa = Vec::new();
        let mut checks = Vec::new();
        let mut decided = true;
        let mut found: Option<(usize, Mat, Option<Vec<Pole>>)> = None;
        // Orders are tried in batches of rayon's thread count, each batch side by side and then
        // read in order, so the answer and the orders reported are those of one at a time; at
        // most one batch's orders past r_min are computed for nothing.
        let orders: Vec<usize> = (open_loop.unstable..=n).collect();
        let batch = rayon::current_num_threads().max(1);
        'scan: for chunk in orders.chunks(batch) {
            let computed: Vec<OrderRef<'_>> = if chunk.len() == 1 {
                vec![self.order(chunk[0])]
            } else {
                chunk.par_iter().map(|&r| self.order(r)).collect()
            };
            for (&r, order) in chunk.iter().zip(&computed) {
                let (Some(kr), Some(spectrum)) = (&order.gain, &order.spectrum) else {
                    abscissa.push((r, f64::NAN));
                    checks.push((r, None));
                    continue;
                };
                let (test, poles) = spectrum
                    .as_ref()
                    .map_err(Clone::clone)?
                    .stability_with_poles(threshold);
                abscissa.push((r, test.abscissa));
                checks.push((r, Some(test)));
                if found.is_none() {
                    match test.verdict {
                        StabilityVerdict::Stable => {
                            found = Some((r, kr.clone(), poles));
                            if !scan_all {
                                break 'scan;
                            }
                        }
                        StabilityVerdict::Undecided => decided = false,
                        StabilityVerdict::Unstable => {}
                    }
                }
            }
        }
        let Some((r_min, kr, poles)) = found else {
            let best = abscissa
                .iter()
                .map(|&(_, a)| a)
                .filter(|a| !a.is_nan())
                .fold(f64::INFINITY, f64::min);
            if best.is_infinite() {
                return Err(LtiError::MsrNoReducedLqr {
                    first: open_loop.unstable,
                    n,
                });
            }
            return Err(LtiError::MsrNotStabilised {
                n,
                best_abscissa: best,
            });
        };
        let tried = Tried {
            abscissa,
            checks,
            decided,
        };
        result_at(
            &self.sys,
            &self.fb,
            r_min,
            kr,
            poles,
            (open_loop, self.open_loop_poles.clone()),
            tried,
        )
    }
}

/// MSR's reduced controller at a fixed order `r` (e.g. a paper's r) instead of the smallest
/// stabilising one: FBR truncation and the reduced LQR exactly as [`msr`] builds them
/// (`Qr = Tr Q Tr^T`), with the Riccati equation fully refined since this gain is the one used.
/// Error [`LtiError::OrderNotStabilised`] unless the closed loop `A - B Kr Tr` is proven stable
/// (the threshold of [`msr`]). In the result `r_min` is `r`, and only `r` was tried.
pub fn msr_at_order(sys: &StateSpace, r: usize, opts: &MsrOptions) -> Result<MsrResult, LtiError> {
    let (n, m) = (sys.n(), sys.m());
    let (q, rw) = checked_weights(sys, opts)?;
    if r == 0 || r > n {
        return Err(LtiError::InvalidArgument {
            what: "order".to_string(),
            detail: format!("r = {r} must lie in 1..={n}"),
        });
    }
    let open_loop_poles = sys.spectrum()?;
    let open_loop = pole_counts(&open_loop_poles, opts.pole_tol);
    let fb = stabilise_and_balance(sys, opts.fbr_regularization)?;
    let (ar, br, _, _, tr) = fb.truncate(r);
    let qr = &tr * &q * tr.transpose();
    let kr = reduced_gain(&ar, &br, qr.as_ref(), &weight_factor(&rw)?, m, Refine::Full).map_err(
        |e| LtiError::OrderNotStabilised {
            r,
            detail: format!("no reduced LQR: {e}"),
        },
    )?;
    let threshold = stable_threshold(opts.pole_tol, opts.stability_margin);
    let (test, poles) = closed_loop_test(sys, &kr, &tr, threshold)?;
    if test.verdict != StabilityVerdict::Stable {
        return Err(LtiError::OrderNotStabilised {
            r,
            detail: format!(
                "the reduced LQR is not proven to stabilise the full system, every pole at or \
                 left of {threshold:e} ({:?}: abscissa {:.3e} +- {:.1e})",
                test.verdict, test.abscissa, test.abscissa_bound
            ),
        });
    }
    let tried = Tried {
        abscissa: vec![(r, test.abscissa)],
        checks: vec![(r, Some(test))],
        decided: true,
    };
    result_at(sys, &fb, r, kr, poles, (open_loop, open_loop_poles), tried)
}

/// The weights `Q` (n x n, default I) and `R` (m x m, default I) of the options, checked with
/// the options' tolerances.
fn checked_weights(sys: &StateSpace, opts: &MsrOptions) -> Result<(Mat, Mat), LtiError> {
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
    check_criterion(opts.pole_tol, opts.stability_margin)?;
    check_non_negative("rounding_perturbation", opts.rounding_perturbation)?;
    if opts.rounding_runs > 0 && opts.rounding_perturbation == 0.0 {
        return Err(LtiError::InvalidArgument {
            what: "rounding_perturbation".to_string(),
            detail: format!(
                "must be > 0 when rounding_runs > 0 (got {}; set rounding_runs = 0 to turn the \
                 rounding check off)",
                opts.rounding_perturbation
            ),
        });
    }
    Ok((q, rw))
}

fn check_criterion(pole_tol: f64, stability_margin: f64) -> Result<(), LtiError> {
    check_non_negative("pole_tol", pole_tol)?;
    check_non_negative("stability_margin", stability_margin)
}

fn check_non_negative(what: &str, v: f64) -> Result<(), LtiError> {
    if v >= 0.0 && v.is_finite() {
        return Ok(());
    }
    Err(LtiError::InvalidArgument {
        what: what.to_string(),
        detail: format!("must be finite and >= 0, got {v}"),
    })
}

/// Stable: every pole's error disc at or left of this.
fn stable_threshold(pole_tol: f64, stability_margin: f64) -> f64 {
    if stability_margin > 0.0 {
        -stability_margin
    } else {
        pole_tol
    }
}

/// The m x r reduced LQR gain of `{Ar, Br}` with weights `Qr`, `R` (`r_llt` its Cholesky
/// factor; none to compute at r = 0).
fn reduced_gain(
    ar: &Mat,
    br: &Mat,
    qr: MatRef<'_, f64>,
    r_llt: &Llt<f64>,
    m: usize,
    refine: Refine,
) -> Result<Mat, LtiError> {
    if ar.nrows() == 0 {
        return Ok(Mat::zeros(m, 0));
    }
    Ok(lqr_checked(ar.as_ref(), br.as_ref(), qr, r_llt, refine)?.k)
}

/// The Cholesky factor of the input weight (checked positive definite by [`checked_weights`]).
fn weight_factor(rw: &Mat) -> Result<Llt<f64>, LtiError> {
    super::util::symmetrise(rw.as_ref())
        .llt(faer::Side::Lower)
        .map_err(|_| LtiError::NotPositiveDefinite {
            what: "msr: R".to_string(),
        })
}

/// The stability test of the full closed loop `A - B Kr Tr`, with its bounded poles when the
/// test computed them.
fn closed_loop_test(
    sys: &StateSpace,
    kr: &Mat,
    tr: &Mat,
    threshold: f64,
) -> Result<(Stability, Option<Vec<Pole>>), LtiError> {
    stability_with_poles(closed_loop(sys, kr, tr).as_ref(), threshold)
}

fn closed_loop(sys: &StateSpace, kr: &Mat, tr: &Mat) -> Mat {
    &sys.a - (&sys.b * kr) * tr
}

/// The orders an MSR run tried (see [`MsrResult`]).
struct Tried {
    abscissa: Vec<(usize, f64)>,
    checks: Vec<(usize, Option<Stability>)>,
    decided: bool,
}

/// The result at the chosen order `r` with its gain `kr` and, when the stability test computed
/// them, the closed loop's bounded poles (the test's matrix is the same, bit for bit).
fn result_at(
    sys: &StateSpace,
    fb: &FbrBalanced,
    r: usize,
    kr: Mat,
    poles: Option<Vec<Pole>>,
    (open_loop, open_loop_poles): (PoleCounts, Vec<Pole>),
    tried: Tried,
) -> Result<MsrResult, LtiError> {
    let (ar, br, cr, _, tr) = fb.truncate(r);
    let closed_loop_poles = match poles {
        Some(p) => expand(&p),
        None => eigvals(closed_loop(sys, &kr, &tr).as_ref())?,
    };
    Ok(MsrResult {
        r_min: r,
        n: sys.n(),
        open_loop,
        open_loop_poles,
        ar,
        br,
        cr,
        tr,
        kr,
        hsv: fb.bal.hsv.clone(),
        closed_loop_poles,
        abscissa: tried.abscissa,
        checks: tried.checks,
        decided: tried.decided,
        decided_by_bounds: tried.decided,
        rounding_reruns: Vec::new(),
    })
}

/// TMSR: [`msr`] of `{A, B, C_task}`, the system with its output replaced by a task output.
pub fn tmsr(sys: &StateSpace, c_task: Mat, opts: &MsrOptions) -> Result<MsrResult, LtiError> {
    msr(&sys.with_output(c_task)?, opts)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::max_abs;

    /// Six states, two unstable, two inputs, one output: seeded, so MSR's answer is fixed.
    fn system() -> StateSpace {
        let mut next = super::super::util::uniform_stream(7);
        let n = 6;
        let diag = [1.5, 0.7, -0.3, -1.0, -2.0, -4.0];
        let a = Mat::from_fn(n, n, |i, j| {
            if i == j {
                diag[i]
            } else if j > i {
                next()
            } else {
                0.0
            }
        });
        let b = Mat::from_fn(n, 2, |_, _| next());
        let c = Mat::from_fn(1, n, |_, j| if j < 2 { 1.0 } else { 0.2 });
        StateSpace::new(a, b, c).unwrap()
    }

    /// Orders and reruns run in batches of rayon's thread count; the answer, the orders tried
    /// and the reruns listed are the same on one thread as on three.
    #[test]
    fn the_answer_does_not_depend_on_the_thread_count() {
        let sys = system();
        let on = |threads: usize, opts: &MsrOptions| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| msr(&sys, opts).unwrap())
        };
        for opts in [
            MsrOptions::default(),
            MsrOptions {
                scan_all: true,
                ..Default::default()
            },
            MsrOptions {
                stability_margin: 0.2,
                ..Default::default()
            },
        ] {
            let (one, three) = (on(1, &opts), on(3, &opts));
            let bits = |r: &MsrResult| {
                r.abscissa
                    .iter()
                    .map(|(k, x)| (*k, x.to_bits()))
                    .collect::<Vec<_>>()
            };
            assert_eq!(bits(&one), bits(&three));
            assert_eq!(one.rounding_reruns, three.rounding_reruns);
            assert_eq!((one.r_min, one.decided), (three.r_min, three.decided));
            assert!(one.abscissa.len() > 1 || !opts.scan_all);
        }
    }

    /// Criteria of one sweep run from several threads at once, each reaching the rounding
    /// check: every answer is a fresh MSR's.
    #[test]
    fn criteria_run_at_once_from_several_threads_agree_with_fresh_runs() {
        let sys = system();
        let opts = MsrOptions::default();
        let sweep = MsrSweep::new(&sys, &opts).unwrap();
        let criteria = [(1e-9, 0.0), (1e-9, 1e-3), (1e-6, 0.0), (1e-9, 0.0)];
        let sweep = &sweep;
        let swept: Vec<_> = std::thread::scope(|scope| {
            let handles: Vec<_> = criteria
                .iter()
                .map(|&(tol, margin)| scope.spawn(move || sweep_run(sweep, tol, margin)))
                .collect();
            handles.into_iter().map(|h| h.join().unwrap()).collect()
        });
        for (&(tol, margin), got) in criteria.iter().zip(swept) {
            let fresh = msr(
                &sys,
                &MsrOptions {
                    pole_tol: tol,
                    stability_margin: margin,
                    ..opts.clone()
                },
            )
            .map(|r| (r.r_min, r.decided, r.rounding_reruns));
            assert_eq!(got, fresh, "{tol} {margin}");
        }
    }

    fn sweep_run(
        sweep: &MsrSweep,
        tol: f64,
        margin: f64,
    ) -> Result<(usize, bool, Vec<Rerun>), LtiError> {
        sweep
            .run(tol, margin, false)
            .map(|r| (r.r_min, r.decided, r.rounding_reruns))
    }

    /// A sweep's cached FBR, gains, spectra and reruns give, at every criterion and whatever
    /// the order the criteria come in, what a fresh MSR gives: the same bits.
    #[test]
    fn a_sweep_gives_what_a_fresh_msr_gives_at_every_criterion() {
        let sys = system();
        let opts = MsrOptions::default();
        let sweep = MsrSweep::new(&sys, &opts).unwrap();
        let bits =
            |v: &[(usize, f64)]| v.iter().map(|(r, x)| (*r, x.to_bits())).collect::<Vec<_>>();
        let mut reran = 0;
        for (tol, margin, all) in [
            (1e-9, 0.0, false),
            (1e-9, 0.0, true),
            (1e-3, 0.0, false),
            (1e-9, 1e-3, false),
            (1e-9, 0.2, false),
            (1e-9, 100.0, false),
            (1e-9, 0.0, false),
        ] {
            let fresh = msr(
                &sys,
                &MsrOptions {
                    pole_tol: tol,
                    stability_margin: margin,
                    scan_all: all,
                    ..opts.clone()
                },
            );
            let swept = sweep.run(tol, margin, all);
            match (fresh, swept) {
                (Ok(f), Ok(s)) => {
                    assert_eq!(
                        (f.r_min, f.decided, f.decided_by_bounds),
                        (s.r_min, s.decided, s.decided_by_bounds)
                    );
                    assert_eq!(bits(&f.abscissa), bits(&s.abscissa), "{tol} {margin}");
                    assert_eq!(f.rounding_reruns, s.rounding_reruns);
                    let mat_bits = |m: &Mat| {
                        (0..m.ncols())
                            .flat_map(|j| (0..m.nrows()).map(move |i| (i, j)))
                            .map(|(i, j)| m[(i, j)].to_bits())
                            .collect::<Vec<_>>()
                    };
                    assert_eq!(mat_bits(&f.kr), mat_bits(&s.kr));
                    reran += usize::from(!s.rounding_reruns.is_empty());
                }
                (Err(f), Err(s)) => assert_eq!(f, s),
                (f, s) => panic!(
                    "{tol} {margin}: fresh {:?}, swept {:?}",
                    f.map(|r| r.r_min),
                    s.map(|r| r.r_min)
                ),
            }
        }
        assert!(reran > 0, "no criterion reached the rounding check");
        let bad = sweep.run(f64::NAN, 0.0, false).unwrap_err();
        assert!(matches!(bad, LtiError::InvalidArgument { .. }), "{bad:?}");
    }

    #[test]
    fn fixed_order_at_r_min_is_msrs_controller() {
        let sys = system();
        let opts = MsrOptions::default();
        let found = msr(&sys, &opts).unwrap();
        let fixed = msr_at_order(&sys, found.r_min, &opts).unwrap();
        assert_eq!(fixed.r_min, found.r_min);
        // The same truncation, bit for bit.
        for (x, y) in [
            (&fixed.ar, &found.ar),
            (&fixed.br, &found.br),
            (&fixed.tr, &found.tr),
        ] {
            assert_eq!(max_abs((x - y).as_ref()), 0.0);
        }
        // MSR's gain comes from a once-refined Riccati solution, the fixed order's from a fully
        // refined one: equal to the refinement's accuracy.
        let dk = max_abs((&fixed.kr - &found.kr).as_ref()) / max_abs(found.kr.as_ref());
        assert!(dk < 1e-8, "{dk:e}");
        assert_eq!(fixed.checks.len(), 1);
        assert!(fixed.decided);
    }

    #[test]
    fn an_order_that_does_not_stabilise_is_an_error_naming_it() {
        let sys = system();
        let opts = MsrOptions::default();
        // One reduced state cannot carry the two unstable modes (MSR itself starts at r = 2).
        let res = msr(&sys, &opts).unwrap();
        assert_eq!(res.open_loop.unstable, 2);
        // The kept open-loop poles are the ones counted: all n of them, two unstable.
        assert_eq!(res.open_loop_poles.len(), sys.n());
        let kept = pole_counts(&res.open_loop_poles, opts.pole_tol);
        assert_eq!(kept.unstable, 2);
        let bad = 1;
        let e = msr_at_order(&sys, bad, &opts).unwrap_err();
        assert!(
            matches!(e, LtiError::OrderNotStabilised { r, .. } if r == bad),
            "{e}"
        );
        assert!(e.to_string().contains(&format!("r = {bad}")), "{e}");
        assert!(matches!(
            msr_at_order(&sys, 0, &opts),
            Err(LtiError::InvalidArgument { .. })
        ));
        assert!(matches!(
            msr_at_order(&sys, 7, &opts),
            Err(LtiError::InvalidArgument { .. })
        ));
    }

    #[test]
    fn a_robust_answer_passes_every_rerun_of_the_rounding_check() {
        let sys = system();
        let opts = MsrOptions::default();
        let res = msr(&sys, &opts).unwrap();
        assert!(res.decided_by_bounds && res.decided);
        assert_eq!(res.rounding_reruns.len(), opts.rounding_runs);
        assert!(
            res.rounding_reruns
                .iter()
                .all(|k| k.decided && k.r_min == Some(res.r_min))
        );
        // Turned off, the verdict is the bounds' alone and nothing is rerun.
        let off = msr(
            &sys,
            &MsrOptions {
                rounding_runs: 0,
                ..MsrOptions::default()
            },
        )
        .unwrap();
        assert!(off.decided && off.rounding_reruns.is_empty());
    }

    /// A margin placed two error bounds beyond the abscissa at r_min: the bounds prove the
    /// answer, but perturbations that move that pole by more than its bound flip it. This
    /// well-conditioned system moves its poles by less than their bounds (5.6e-14) at the
    /// default rho = 1e-14, so the test takes rho = 1e-11 (moves of about 5e-12).
    #[test]
    fn an_answer_on_a_knife_edge_is_undecided_by_the_rounding_check() {
        let sys = system();
        let plain = MsrOptions {
            rounding_runs: 0,
            ..MsrOptions::default()
        };
        let base = msr(&sys, &plain).unwrap();
        let at = base.check_at(base.r_min).unwrap();
        assert!(at.abscissa < 0.0 && at.abscissa_bound > 0.0, "{at:?}");
        let margin = -at.abscissa - 2.0 * at.abscissa_bound;
        let edge = MsrOptions {
            stability_margin: margin,
            ..plain.clone()
        };
        let by_bounds = msr(&sys, &edge).unwrap();
        assert_eq!(by_bounds.r_min, base.r_min);
        assert!(by_bounds.decided, "the bounds alone decide it");
        let checked = msr(
            &sys,
            &MsrOptions {
                rounding_runs: 8,
                rounding_perturbation: 1e-11,
                ..edge.clone()
            },
        )
        .unwrap();
        assert_eq!(checked.r_min, base.r_min);
        assert!(checked.decided_by_bounds && !checked.decided);
        // The check stops at the first rerun that disagrees.
        let last = checked.rounding_reruns.last().unwrap();
        assert!(
            !(last.decided && last.r_min == Some(base.r_min)),
            "{last:?}"
        );
        assert!(
            checked.rounding_reruns[..checked.rounding_reruns.len() - 1]
                .iter()
                .all(|k| k.decided && k.r_min == Some(base.r_min))
        );
        // At the default rho the same answer is decided: its bound covers rounding here.
        let default_rho = msr(
            &sys,
            &MsrOptions {
                rounding_runs: 8,
                ..edge
            },
        )
        .unwrap();
        assert!(default_rho.decided && default_rho.rounding_reruns.len() == 8);
    }

    #[test]
    fn the_perturbation_keeps_zeros_stays_within_rho_and_depends_on_the_seed() {
        let sys = system();
        let rho = 1e-14;
        let (p1, p1_again, p2) = (
            perturbed(&sys, rho, 1).unwrap(),
            perturbed(&sys, rho, 1).unwrap(),
            perturbed(&sys, rho, 2).unwrap(),
        );
        assert_eq!(max_abs((&p1.a - &p1_again.a).as_ref()), 0.0);
        assert!(max_abs((&p1.a - &p2.a).as_ref()) > 0.0);
        let mut moved = 0;
        for i in 0..sys.n() {
            for j in 0..sys.n() {
                let (a, b) = (sys.a[(i, j)], p1.a[(i, j)]);
                if a == 0.0 {
                    assert_eq!(b, 0.0);
                } else {
                    assert!((b - a).abs() <= rho * a.abs() * (1.0 + 1e-12), "{a} {b}");
                    moved += usize::from(a != b);
                }
            }
        }
        assert!(moved > 10, "{moved}");
        assert_eq!(max_abs((&p1.b - &sys.b).as_ref()), 0.0);
    }

    #[test]
    fn a_rounding_check_without_a_perturbation_is_refused() {
        let e = msr(
            &system(),
            &MsrOptions {
                rounding_perturbation: 0.0,
                ..MsrOptions::default()
            },
        )
        .unwrap_err();
        assert!(e.to_string().contains("rounding_runs = 0"), "{e}");
    }
}
