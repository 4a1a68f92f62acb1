//! Continuous algebraic Riccati equation `A^T X + X A - X B R^-1 B^T X + Q = 0`, stabilising
//! solution, by the Hamiltonian's matrix sign function followed by Newton-Kleinman refinement.
//!
//! `W = sign(H)`, `H = [[A, -G], [-Q, -A^T]]`, `G = B R^-1 B^T`: the stable invariant subspace
//! `[I; X]` of `H` is the null space of `W + I`, so `[W12; W22 + I] X = -[W11 + I; W21]`
//! (least squares, Roberts 1971 / Byers 1987). The sign iteration needs no eigenvalue ordering
//! and fails loudly (no convergence or a singular iterate) when `H` has eigenvalues on the
//! imaginary axis. Newton-Kleinman steps (each a Lyapunov solve with the closed loop
//! `A - G X`, Kleinman 1968) then bring the residual to rounding level. The result is accepted
//! only if `A - G X` is Hurwitz, which is what "stabilising" means.

use super::eig::{eig_bounded_from, expand};
use super::error::LtiError;
use super::lyap::LyapSolver;
use super::schur::{RealSchur, real_schur};
use super::sign::{MAX_ITER, SignFailure, sign};
use super::util::{check_psd, check_shape, check_spd, check_square, fro, symmetrise};
use crate::linalg::{C64, Mat};
use faer::MatRef;
use faer::linalg::solvers::{Solve, SolveLstsq};

/// `Light` refinement (one Newton-Kleinman step) is skipped when the relative residual is
/// already below this.
const RESIDUAL_GOAL: f64 = 1e-14;
/// `Full` refinement ends when a Newton-Kleinman step would change X by at most this times
/// `|X|_F`: the residual is in double-double, so such a step is X's own rounding, and skipping
/// it keeps the closed loop already factored for the step, for the Hurwitz test and FBR's
/// gramians (one 52 x 52 Schur form with Z fewer per MSR on TALOS).
const CONVERGED_CHANGE: f64 = 2.0 * f64::EPSILON;
/// Above this relative residual, a step that failed with a stale (chord) operator is tried
/// once more with a fresh one; below it no operator would gain.
const STAGNATION_LEVEL: f64 = 1e-10;
/// Relative change of X above which the next Newton-Kleinman step factors the new closed loop
/// rather than reusing the previous one's Lyapunov operator (a chord step). At 1e-6 the stale
/// operator is off by about that much relative, so a chord step cuts the error by about a
/// million, as good as Newton at the residuals where refinement starts.
const CHORD_CHANGE: f64 = 1e-6;
/// A solution whose relative residual stays above this is rejected. Not tighter: on badly
/// conditioned problems (|X| ~ 1e11) scipy's Schur method also stops near 1e-6.
const RESIDUAL_ACCEPT: f64 = 1e-5;

/// How hard to work on the residual: `Full` (the public `care`) or a single Newton step
/// (MSR's many small reduced problems, where only a stabilising gain matters).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Refine {
    Full,
    Light,
}

/// Stabilising solution of `A^T X + X A - X B R^-1 B^T X + Q = 0` (python-control `care`).
/// Q must be symmetric positive semidefinite, R symmetric positive definite.
pub fn care(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    q: MatRef<'_, f64>,
    r: MatRef<'_, f64>,
) -> Result<Mat, LtiError> {
    let g = check_and_gain_matrix(a, b, q, r)?;
    Ok(care_g(a, g.as_ref(), q, Refine::Full)?.x)
}

/// Checks the CARE arguments and returns `G = B R^-1 B^T`.
pub(crate) fn check_and_gain_matrix(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    q: MatRef<'_, f64>,
    r: MatRef<'_, f64>,
) -> Result<Mat, LtiError> {
    let n = check_square("care: A", a)?;
    if b.nrows() != n {
        return Err(LtiError::dims(
            "care: B",
            format!("{n} rows (A is {n}x{n})"),
            super::util::shape(b),
        ));
    }
    let m = b.ncols();
    check_shape("care: B", b, n, m)?;
    check_shape("care: Q", q, n, n)?;
    check_shape("care: R", r, m, m)?;
    check_psd("care: Q", q)?;
    check_spd("care: R", r)?;
    let rinv_bt = symmetrise(r)
        .llt(faer::Side::Lower)
        .map_err(|_| LtiError::NotPositiveDefinite {
            what: "care: R".to_string(),
        })?
        .solve(b.transpose());
    Ok(symmetrise((b * &rinv_bt).as_ref()))
}

/// Relative residual `|A^T X + X A - X G X + Q|_F / (2|A^T X|_F + |X G X|_F + |Q|_F)`.
pub fn care_residual_g(
    a: MatRef<'_, f64>,
    g: MatRef<'_, f64>,
    q: MatRef<'_, f64>,
    x: MatRef<'_, f64>,
) -> f64 {
    let (r, scale) = residual(a, g, q, x);
    fro(r.as_ref()) / scale
}

/// Relative CARE residual for `B, R` (see [`care_residual_g`]).
pub fn care_residual(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    q: MatRef<'_, f64>,
    r: MatRef<'_, f64>,
    x: MatRef<'_, f64>,
) -> Result<f64, LtiError> {
    let g = check_and_gain_matrix(a, b, q, r)?;
    Ok(care_residual_g(a, g.as_ref(), q, x))
}

/// `R(X) = A^T X + X A - X G X + Q` in double-double ([`super::dd`]), rounded once, and the
/// scale of the relative residual. Why double-double: in double, `R` carries an error of about
/// `u |A| |X|`, as large as the residual of the exactly rounded solution; Newton-Kleinman steps
/// from it stagnate one `cond` above working precision (1.5e-6 relative on TALOS's FBR
/// Riccati, where steps with this residual reach scipy's solution refined in long double).
fn residual(
    a: MatRef<'_, f64>,
    g: MatRef<'_, f64>,
    q: MatRef<'_, f64>,
    x: MatRef<'_, f64>,
) -> (Mat, f64) {
    let (r, scale) = super::dd::care_residual_dd(a, g, q, x);
    (symmetrise(r.as_ref()), scale)
}

/// The stabilising solution of [`care_g`] and the closed-loop poles its Hurwitz test computed
/// (eigenvalues of `A - G X`).
pub(crate) struct CareSolution {
    pub x: Mat,
    pub poles: Vec<C64>,
}

/// The CARE with `G = B R^-1 B^T` given: `X` and the poles of the closed loop `A - G X`.
pub(crate) fn care_g(
    a: MatRef<'_, f64>,
    g: MatRef<'_, f64>,
    q: MatRef<'_, f64>,
    refine: Refine,
) -> Result<CareSolution, LtiError> {
    let Unchecked {
        x,
        closed_loop,
        schur,
    } = care_g_unchecked(a, g, q, refine, false)?;
    Ok(CareSolution {
        poles: stabilising_poles(closed_loop.as_ref(), &schur)?,
        x,
    })
}

/// [`care_g`]'s solution before its acceptance test, with the closed loop `A - G X` and its
/// real Schur form (with `Z` when asked for: FBR balances exactly this matrix). The caller must
/// pass the closed loop through [`stabilising_poles`] before it trusts X (FBR runs that test
/// beside its balancing).
pub(crate) struct Unchecked {
    pub x: Mat,
    pub closed_loop: Mat,
    pub schur: RealSchur,
}

/// The acceptance test of a Riccati solution: the poles of the closed loop `A - G X` from its
/// Schur form, an error unless every pole's error disc lies in the open left half-plane.
pub(crate) fn stabilising_poles(
    ac: MatRef<'_, f64>,
    schur: &RealSchur,
) -> Result<Vec<C64>, LtiError> {
    let bounded = eig_bounded_from(ac, schur);
    if let Some(p) = bounded.iter().find(|p| p.value.re + p.bound >= 0.0) {
        return Err(LtiError::NoStabilisingSolution {
            detail: format!(
                "the closed loop A - G X has an eigenvalue with Re = {:.3e} (error bound {:.1e}), not provably < 0",
                p.value.re, p.bound
            ),
        });
    }
    Ok(expand(&bounded))
}

/// [`care_g`] without the final Hurwitz test.
pub(crate) fn care_g_unchecked(
    a: MatRef<'_, f64>,
    g: MatRef<'_, f64>,
    q: MatRef<'_, f64>,
    refine: Refine,
    want_z: bool,
) -> Result<Unchecked, LtiError> {
    let n = a.nrows();
    if n == 0 {
        let empty = Mat::zeros(0, 0);
        return Ok(Unchecked {
            schur: real_schur(empty.as_ref(), want_z)?,
            x: empty.clone(),
            closed_loop: empty,
        });
    }
    let w = hamiltonian_sign(a, g, q)?;
    // [W12; W22 + I] X = -[W11 + I; W21]
    let lhs = Mat::from_fn(2 * n, n, |i, j| {
        if i < n {
            w[(i, n + j)]
        } else {
            w[(i, n + j)] + if i - n == j { 1.0 } else { 0.0 }
        }
    });
    let rhs = Mat::from_fn(2 * n, n, |i, j| {
        -(w[(i, j)] + if i == j { 1.0 } else { 0.0 })
    });
    let qr = lhs.col_piv_qr();
    let rdiag = qr.R();
    let (mut dmax, mut dmin) = (0.0f64, f64::INFINITY);
    for i in 0..n {
        let d = rdiag[(i, i)].abs();
        dmax = dmax.max(d);
        dmin = dmin.min(d);
    }
    if dmin.is_nan() || dmin <= 1e-12 * dmax {
        return Err(LtiError::NoStabilisingSolution {
            detail: format!(
                "the stable invariant subspace of the Hamiltonian is not the graph of a matrix (rank test {:.2e})",
                dmin / dmax
            ),
        });
    }
    let mut x = symmetrise(qr.solve_lstsq(&rhs).as_ref());
    if !super::util::all_finite(x.as_ref()) {
        return Err(LtiError::NoStabilisingSolution {
            detail: "non-finite solution".to_string(),
        });
    }
    let steps = match refine {
        Refine::Full => 6,
        Refine::Light => 1,
    };
    // With a second thread and a caller that wants Z (FBR), each X's closed loop is factored
    // beside its residual: the next Newton step or the Hurwitz test reads that form, and only
    // an accepted chord step (rare; it moves X again) leaves it unread. One thread factors
    // only when a step or the test needs it. The forms are the same either way, bit for bit.
    // When the operator is kept for a chord step, that step (a Lyapunov solve and the line
    // search, from the new residual alone) runs in the residual's arm too.
    let speculate = want_z && refine == Refine::Full && rayon::current_num_threads() > 1;
    let evaluate = |x: &Mat, chord: Option<&LyapSolver>| {
        if speculate {
            let at_residual = || {
                let rs = residual(a, g, q, x.as_ref());
                let step = chord.and_then(|lyap| newton_step(lyap, g, &rs.0));
                (rs, step)
            };
            let at_form = || factor(a, g, x);
            // The calling thread takes the longer arm: a thread that waits for the other's
            // arm may be put to sleep, and waking it costs tens of microseconds.
            let (((res, scale), step), form) = if chord.is_some() {
                rayon::join(at_residual, at_form)
            } else {
                let (form, rs) = rayon::join(at_form, at_residual);
                (rs, form)
            };
            AtX {
                res,
                scale,
                form,
                step,
            }
        } else {
            let (res, scale) = residual(a, g, q, x.as_ref());
            AtX {
                res,
                scale,
                form: None,
                step: None,
            }
        }
    };
    let AtX {
        mut res,
        mut scale,
        form: mut current,
        ..
    } = evaluate(&x, None);
    // `current`: the closed loop of the current X and its Schur form (with Z), once computed:
    // when refinement ends without moving X, the Hurwitz test takes this form instead of
    // computing it again. `ahead`: the next step, computed with the operator it will use (a
    // solve that failed there is simply computed again, and fails again).
    let mut ahead: Option<(Mat, f64, f64)> = None;
    // The factored Lyapunov operator of the closed loop, kept while X moves by less than
    // CHORD_CHANGE: then Ac moves as little, and a step with the old operator gains as much
    // as an exact Newton step, without another closed-loop Schur form.
    let mut solver: Option<LyapSolver> = None;
    // t |E|_F of the last accepted step: refinement converges while it at least halves.
    let mut previous_change = f64::INFINITY;
    for _ in 0..steps {
        let rel = fro(res.as_ref()) / scale;
        if refine == Refine::Light && rel < RESIDUAL_GOAL {
            break;
        }
        let reused = solver.is_some();
        if !reused {
            if current.is_none() {
                current = factor(a, g, &x);
            }
            let Some((ac, schur)) = &current else {
                break;
            };
            solver = match LyapSolver::from_schur(ac.clone(), schur.clone()) {
                Ok(s) => Some(s),
                Err(_) => break,
            };
        }
        let Some(lyap) = &solver else { break };
        let Some((e, t, change)) = ahead.take().or_else(|| newton_step(lyap, g, &res)) else {
            break;
        };
        if refine == Refine::Full && change <= CONVERGED_CHANGE * fro(x.as_ref()) {
            // X is the solution to working precision: the step would move it by rounding
            // alone, and X's closed loop is already factored (when this step factored it).
            break;
        }
        let x1 = symmetrise(Mat::from_fn(n, n, |i, j| x[(i, j)] + t * e[(i, j)]).as_ref());
        let keep_operator = change <= CHORD_CHANGE * fro(x1.as_ref());
        let at1 = evaluate(&x1, solver.as_ref().filter(|_| keep_operator));
        let rel1 = fro(at1.res.as_ref()) / at1.scale;
        // A step that neither lowers the residual nor halves the previous change is not
        // converging; near working precision the residual alone cannot tell (an ill-conditioned
        // operator maps a real error to a residual at the rounding floor), so both must fail.
        // The first step has no previous change: it must lower the residual.
        let contracting = previous_change.is_finite() && change <= 0.5 * previous_change;
        if rel1 >= rel && !contracting {
            if reused && rel > STAGNATION_LEVEL {
                // The stale operator may be what failed: one more try with a fresh one. Not at
                // the accuracy floor, where no operator would gain.
                solver = None;
                continue;
            }
            break;
        }
        if !keep_operator {
            solver = None;
        }
        x = x1;
        res = at1.res;
        scale = at1.scale;
        current = at1.form;
        ahead = at1.step;
        previous_change = change;
    }
    let rel = fro(res.as_ref()) / scale;
    if rel > RESIDUAL_ACCEPT {
        return Err(LtiError::NoStabilisingSolution {
            detail: format!(
                "relative residual {rel:.2e} after refinement, |X|_F = {:.1e}; a large |X| \
                 means the stabilising solution, if one exists, is too ill-conditioned for \
                 double precision (e.g. few inputs for many unstable modes)",
                fro(x.as_ref())
            ),
        });
    }
    // The Hurwitz test needs T alone; Z for FBR, whose balancing then solves its gramians
    // with this same matrix (Z is cheaper than a second QR iteration).
    let (ac, schur) = match current {
        Some(factored) => factored,
        None => {
            let ac = a - g * &x;
            let schur = real_schur(ac.as_ref(), want_z)?;
            (ac, schur)
        }
    };
    Ok(Unchecked {
        x,
        closed_loop: ac,
        schur,
    })
}

/// What refinement computes at a new X: its residual and the residual's scale; with a second
/// thread also its closed loop's form, and the chord step from it when the operator is kept.
struct AtX {
    res: Mat,
    scale: f64,
    form: Option<(Mat, RealSchur)>,
    step: Option<(Mat, f64, f64)>,
}

/// The Newton-Kleinman step from the residual `R(X)` with the closed loop's Lyapunov operator:
/// the correction E, its line-search length t and `t |E|_F` (None: the solve failed).
/// `Ac^T E + E Ac + R(X) = 0` is the exact Newton step for the Riccati operator; its own
/// refinement would double the cost for nothing, since the next Newton step corrects X.
fn newton_step(lyap: &LyapSolver, g: MatRef<'_, f64>, res: &Mat) -> Option<(Mat, f64, f64)> {
    let e = lyap.solve_transposed_uncorrected(res.as_ref()).ok()?;
    // Exact line search (Benner & Byers 1998): R(X + t E) = (1 - t) R(X) - t^2 E G E, so on
    // ill-conditioned problems a shortened step keeps the residual decreasing where the full
    // Newton step would not.
    let v = &e * g * &e;
    let t = line_search(res.as_ref(), v.as_ref());
    let change = t * fro(e.as_ref());
    Some((e, t, change))
}

/// The closed loop `A - G X` and its real Schur form with Z (None: the QR iteration failed).
fn factor(a: MatRef<'_, f64>, g: MatRef<'_, f64>, x: &Mat) -> Option<(Mat, RealSchur)> {
    let ac = a - g * x;
    let schur = real_schur(ac.as_ref(), true).ok()?;
    Some((ac, schur))
}

/// argmin over t in [0, 2] of |(1 - t) R - t^2 V|_F.
fn line_search(r: MatRef<'_, f64>, v: MatRef<'_, f64>) -> f64 {
    let dot = |x: MatRef<'_, f64>, y: MatRef<'_, f64>| {
        let mut s = 0.0;
        for j in 0..x.ncols() {
            for i in 0..x.nrows() {
                s += x[(i, j)] * y[(i, j)];
            }
        }
        s
    };
    let (al, be, ga) = (dot(r, r), dot(r, v), dot(v, v));
    let f = |t: f64| al * (1.0 - t).powi(2) - 2.0 * be * (1.0 - t) * t * t + ga * t.powi(4);
    let mut best = (1.0, f(1.0));
    for k in 0..=200 {
        let t = k as f64 / 100.0;
        let ft = f(t);
        if ft < best.1 {
            best = (t, ft);
        }
    }
    // Golden-section refinement around the best grid point.
    let (mut lo, mut hi) = ((best.0 - 0.01f64).max(0.0), (best.0 + 0.01f64).min(2.0));
    for _ in 0..40 {
        let m1 = lo + 0.382 * (hi - lo);
        let m2 = lo + 0.618 * (hi - lo);
        if f(m1) < f(m2) {
            hi = m2;
        } else {
            lo = m1;
        }
    }
    let t = 0.5 * (lo + hi);
    if f(t) < best.1 { t } else { best.0 }
}

/// `sign(H)` of the Hamiltonian `H = [[A, -G], [-Q, -A^T]]`.
fn hamiltonian_sign(
    a: MatRef<'_, f64>,
    g: MatRef<'_, f64>,
    q: MatRef<'_, f64>,
) -> Result<Mat, LtiError> {
    let n = a.nrows();
    let h = Mat::from_fn(2 * n, 2 * n, |i, j| match (i < n, j < n) {
        (true, true) => a[(i, j)],
        (true, false) => -g[(i, j - n)],
        (false, true) => -q[(i - n, j)],
        (false, false) => -a[(j - n, i - n)],
    });
    match sign(h.as_ref()) {
        Ok(s) => Ok(s.value),
        Err(SignFailure::Singular) => Err(LtiError::NoStabilisingSolution {
            detail: "a sign-function iterate of the Hamiltonian is singular".to_string(),
        }),
        Err(SignFailure::NoConvergence) => Err(LtiError::NoStabilisingSolution {
            detail: format!("the Hamiltonian sign iteration did not converge in {MAX_ITER} steps"),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::{from_rows, max_abs};

    #[test]
    fn scalar_care_closed_form() {
        // 2 a x - x^2 b^2 / r + q = 0 -> x = r (a + sqrt(a^2 + b^2 q / r)) / b^2.
        let (a, b, q, r) = (1.5, 2.0, 3.0, 0.5);
        let x = care(
            from_rows(&[&[a]]).as_ref(),
            from_rows(&[&[b]]).as_ref(),
            from_rows(&[&[q]]).as_ref(),
            from_rows(&[&[r]]).as_ref(),
        )
        .unwrap();
        let expect = r * (a + (a * a + b * b * q / r).sqrt()) / (b * b);
        assert!((x[(0, 0)] - expect).abs() < 1e-14 * expect);
    }

    #[test]
    fn double_integrator_closed_form() {
        // xdd = u, Q = I, R = 1: X = [[sqrt3, 1], [1, sqrt3]].
        let a = from_rows(&[&[0.0, 1.0], &[0.0, 0.0]]);
        let b = from_rows(&[&[0.0], &[1.0]]);
        let q = Mat::identity(2, 2);
        let r = Mat::identity(1, 1);
        let x = care(a.as_ref(), b.as_ref(), q.as_ref(), r.as_ref()).unwrap();
        let s3 = 3f64.sqrt();
        assert!((x[(0, 0)] - s3).abs() < 1e-13);
        assert!((x[(0, 1)] - 1.0).abs() < 1e-13);
        assert!((x[(1, 1)] - s3).abs() < 1e-13);
    }

    /// The stagnation stop must not end the refinement while the residual is still large: on a
    /// random stiff system (entries spanning six decades) the result is accurate and
    /// stabilising.
    #[test]
    fn refinement_with_the_stagnation_stop_reaches_a_small_residual() {
        let n = 30;
        let mut next = super::super::util::uniform_stream(12345);
        let a = Mat::from_fn(n, n, |i, j| {
            next() * 10f64.powi((i % 4) as i32 - (j % 3) as i32)
        });
        let b = Mat::from_fn(n, 4, |_, _| next());
        let q = Mat::from_fn(
            n,
            n,
            |i, j| if i == j { 1e-8 + (i % 2) as f64 } else { 0.0 },
        );
        let r = Mat::identity(4, 4);
        let x = care(a.as_ref(), b.as_ref(), q.as_ref(), r.as_ref()).unwrap();
        let res =
            care_residual(a.as_ref(), b.as_ref(), q.as_ref(), r.as_ref(), x.as_ref()).unwrap();
        assert!(res < 1e-10, "{res:e}");
        let ac = &a - &b * b.transpose() * &x;
        assert!(crate::lti::spectral_abscissa(ac.as_ref()).unwrap() < 0.0);
    }

    /// Whether refinement moved X or not (then the Schur form comes from its last step), the
    /// returned closed loop is `A - G X` for the returned X, bit for bit, and the returned
    /// Schur form is that closed loop's; on one thread and on two (which factors ahead).
    #[test]
    fn the_returned_schur_form_is_that_of_the_returned_closed_loop() {
        // An undamped mechanical system with stiffnesses over six decades, four inputs and a
        // weight of 1e-8 on some states: its first Newton-Kleinman step gains less than a
        // factor two at 2.8e-13 (checked when this test was written), so X stays and the
        // step's Schur form is returned. And a stiff dense system that refines normally.
        let mut next = super::super::util::uniform_stream(16);
        let h = 10;
        let n = 2 * h;
        let v = Mat::from_fn(h, h, |_, _| next() - 0.5);
        let v = v.qr().compute_Q();
        let d = Mat::from_fn(h, h, |i, j| {
            if i == j {
                10f64.powf(-2.0 + 6.0 * next()) * if next() < 0.4 { 1.0 } else { -1.0 }
            } else {
                0.0
            }
        });
        let k = &v * d * v.transpose();
        let mech = Mat::from_fn(n, n, |i, j| match (i < h, j < h) {
            (true, false) => (i + h == j) as u8 as f64,
            (false, true) => k[(i - h, j)],
            _ => 0.0,
        });
        let bm = Mat::from_fn(n, 4, |i, _| {
            if i < h {
                0.0
            } else {
                next() * 10f64.powf(3.0 * next() - 1.5)
            }
        });
        let wq = next();
        let qm = Mat::from_fn(n, n, |i, j| match i == j {
            true if next() < wq => 1.0,
            true => 1e-8,
            false => 0.0,
        });
        let stiff = Mat::from_fn(n, n, |i, j| {
            next() * 10f64.powi((i % 4) as i32 - (j % 3) as i32)
        });
        let bs = Mat::from_fn(n, 5, |_, _| next());
        let qs = Mat::from_fn(n, n, |i, j| if i == j { 1.0 + (i % 3) as f64 } else { 0.0 });
        // And a random 16-state system with one input (|X| ~ 1e9), whose refinement accepts
        // several chord steps after the first Newton step (checked when this test was
        // written): two threads compute each ahead, beside the next form.
        let mut next = super::super::util::uniform_stream(10);
        let ar = Mat::from_fn(16, 16, |_, _| 2.0 * next() - 1.0);
        let br = Mat::from_fn(16, 1, |_, _| 2.0 * next() - 1.0);
        let qr = Mat::identity(16, 16);
        let pools: Vec<rayon::ThreadPool> = [1, 2]
            .iter()
            .map(|&t| {
                rayon::ThreadPoolBuilder::new()
                    .num_threads(t)
                    .build()
                    .unwrap()
            })
            .collect();
        for (a, b, q) in [(mech, bm, qm), (stiff, bs, qs), (ar, br, qr)] {
            let g = &b * b.transpose();
            // One thread factors each closed loop when it is needed, two factor it beside its
            // residual: the same solution and form either way.
            let [sol, two] = [0, 1].map(|p| {
                pools[p].install(|| {
                    care_g_unchecked(a.as_ref(), g.as_ref(), q.as_ref(), Refine::Full, true)
                        .unwrap()
                })
            });
            stabilising_poles(sol.closed_loop.as_ref(), &sol.schur).unwrap();
            assert_eq!(max_abs((&sol.x - &two.x).as_ref()), 0.0);
            assert_eq!(max_abs((&sol.schur.t - &two.schur.t).as_ref()), 0.0);
            let z2 = two.schur.z.as_ref().unwrap();
            assert_eq!(max_abs((sol.schur.z.as_ref().unwrap() - z2).as_ref()), 0.0);
            let ac = &a - &g * &sol.x;
            assert_eq!(max_abs((&ac - &sol.closed_loop).as_ref()), 0.0);
            let z = sol.schur.z.as_ref().unwrap();
            let back = z * &sol.schur.t * z.transpose();
            let err = max_abs((&back - &ac).as_ref()) / max_abs(ac.as_ref());
            assert!(err < 1e-13, "{err:e}");
            let rel = care_residual_g(a.as_ref(), g.as_ref(), q.as_ref(), sol.x.as_ref());
            assert!(rel < 1e-10, "{rel:e}");
        }
    }

    #[test]
    fn uncontrollable_unstable_mode_is_an_explicit_error() {
        let a = from_rows(&[&[1.0, 0.0], &[0.0, -1.0]]);
        let b = from_rows(&[&[0.0], &[1.0]]);
        let q = Mat::identity(2, 2);
        let r = Mat::identity(1, 1);
        let e = care(a.as_ref(), b.as_ref(), q.as_ref(), r.as_ref()).unwrap_err();
        assert!(matches!(e, LtiError::NoStabilisingSolution { .. }), "{e}");
    }

    #[test]
    fn undetectable_mode_on_the_axis_is_an_explicit_error() {
        // An integrator that Q does not see: Hamiltonian eigenvalues 0, 0.
        let a = from_rows(&[&[0.0]]);
        let b = from_rows(&[&[1.0]]);
        let q = from_rows(&[&[0.0]]);
        let r = from_rows(&[&[1.0]]);
        assert!(matches!(
            care(a.as_ref(), b.as_ref(), q.as_ref(), r.as_ref()),
            Err(LtiError::NoStabilisingSolution { .. })
        ));
    }

    #[test]
    fn bad_weights_are_rejected() {
        let a = from_rows(&[&[0.0]]);
        let b = from_rows(&[&[1.0]]);
        let q = from_rows(&[&[1.0]]);
        let r = from_rows(&[&[-1.0]]);
        assert!(matches!(
            care(a.as_ref(), b.as_ref(), q.as_ref(), r.as_ref()),
            Err(LtiError::NotPositiveDefinite { .. })
        ));
        let q2 = from_rows(&[&[1.0, 0.0], &[0.0, 1.0]]);
        assert!(matches!(
            care(
                a.as_ref(),
                b.as_ref(),
                q2.as_ref(),
                from_rows(&[&[1.0]]).as_ref()
            ),
            Err(LtiError::DimensionMismatch { .. })
        ));
    }

    /// An exact Riccati problem: `A = Acl + G X` with `Acl` lightly damped rotations
    /// (`-delta +- 8k i`, k = 1..8) under an orthogonal similarity, `Q = -(A^T X + X A - X G X)`,
    /// all exact in double. Newton-Kleinman with the residual in double-double returns `X` to
    /// working precision; with the residual in double it stopped at 2.1e-13 relative
    /// (delta = 1/64). At delta = 1/1024 (damping ratio 1.2e-4 to 1.5e-5) the Hamiltonian's sign
    /// iteration stalls at its rounding floor above its step tolerance; before the stagnation
    /// stop of `lti::sign` it ran out of steps (already at 1/256, after 203 steps).
    #[test]
    fn refinement_reaches_the_exact_solution_of_an_ill_conditioned_riccati_equation() {
        for delta in [1.0 / 64.0, 1.0 / 1024.0] {
            exact_riccati(delta);
        }
    }

    fn exact_riccati(delta: f64) {
        let n = 16;
        let mut next = crate::lti::util::uniform_stream(21);
        let mut pick = || ((next() - 0.5) * 3.0).round() * 0.25;
        // Lightly damped rotations -delta +- i w_k, hidden by the orthogonal Hadamard matrix
        // H / 4 (exact in binary).
        let d = Mat::from_fn(n, n, |i, j| {
            let w = 8.0 * (i / 2 + 1) as f64;
            match (i / 2 == j / 2, i % 2, j % 2) {
                (true, a, b) if a == b => -delta,
                (true, 0, _) => w,
                (true, _, _) => -w,
                _ => 0.0,
            }
        });
        let hd = Mat::from_fn(n, n, |i, j| {
            if (i & j).count_ones() % 2 == 0 {
                0.25
            } else {
                -0.25
            }
        });
        let acl = &hd * &d * hd.transpose();
        let f = Mat::from_fn(n, n, |_, _| pick());
        let x = &f * f.transpose();
        let h = Mat::from_fn(n, 2, |_, _| pick());
        let g = &h * h.transpose();
        let a = &acl + &g * &x;
        let q = -(a.transpose() * &x + &x * &a - &x * &g * &x);
        let (r, _) =
            crate::lti::dd::care_residual_dd(a.as_ref(), g.as_ref(), q.as_ref(), x.as_ref());
        assert_eq!(crate::linalg::max_abs(r.as_ref()), 0.0, "X is exact");
        let sol = care_g(a.as_ref(), g.as_ref(), q.as_ref(), Refine::Full).unwrap();
        let err = fro((&sol.x - &x).as_ref()) / fro(x.as_ref());
        assert!(
            err <= 8.0 * f64::EPSILON,
            "delta {delta}: |X - X*| / |X*| = {err:e}"
        );
    }
}
