//! Fractional balanced reduction of a possibly unstable system (TMSR Algorithm 2) with the
//! Riccati regularisation of docs/conventions.md:
//! `A^T N + N A - N B B^T N + C^T C + eps I = 0`, `K = -B^T N`, balanced truncation of the
//! stabilised `{A + B K, B, [C; K]}`, then `Ar = Abar_r - Br Kr`.

use super::bt::{Balancing, balance_from_factors, check_order, gramian_factors};
use super::care::{Refine, Unchecked, care_g_unchecked, stabilising_poles};
use super::error::LtiError;
use super::lyap::LyapSolver;
use super::statespace::StateSpace;
use crate::linalg::Mat;

/// Result of [`fbr`].
#[derive(Debug, Clone)]
pub struct Fbr {
    pub ar: Mat,
    pub br: Mat,
    pub cr: Mat,
    /// m x r: the truncated stabilising gain, `Cbar_r(p+1:p+m, :)`.
    pub kr: Mat,
    /// r x n: `x_r = Tr x`.
    pub tr: Mat,
    /// Hankel singular values of the stabilised system, descending.
    pub hsv: Vec<f64>,
    /// m x n: the full stabilising gain `K = -B^T N` (u = K x stabilises).
    pub k: Mat,
}

/// The order-independent part of FBR: Riccati, stabilised system, its balancing. MSR computes
/// this once and truncates it for every order it tries.
#[derive(Debug, Clone)]
pub(crate) struct FbrBalanced {
    pub k: Mat,
    pub bal: Balancing,
    pub p: usize,
}

pub(crate) fn check_regularization(eps: f64) -> Result<(), LtiError> {
    if !(eps >= 0.0 && eps.is_finite()) {
        return Err(LtiError::InvalidArgument {
            what: "fbr_regularization".to_string(),
            detail: format!("must be finite and >= 0, got {eps}"),
        });
    }
    Ok(())
}

pub(crate) fn stabilise_and_balance(sys: &StateSpace, eps: f64) -> Result<FbrBalanced, LtiError> {
    check_regularization(eps)?;
    let (n, p) = (sys.n(), sys.p());
    let mut q = sys.c.transpose() * &sys.c;
    for i in 0..n {
        q[(i, i)] += eps;
    }
    let g = &sys.b * sys.b.transpose();
    let Unchecked {
        x: nric,
        closed_loop: abar,
        schur,
    } = care_g_unchecked(sys.a.as_ref(), g.as_ref(), q.as_ref(), Refine::Full, true)?;
    let k = -(sys.b.transpose() * &nric);
    // abar = A + B K = A - G N, the matrix whose Schur form the Riccati solver computed: the
    // gramians reuse it.
    let mut cbar = Mat::zeros(p + sys.m(), n);
    cbar.as_mut().subrows_mut(0, p).copy_from(&sys.c);
    cbar.as_mut().subrows_mut(p, sys.m()).copy_from(&k);
    // The Riccati solver's acceptance test (is abar Hurwitz, by bounds?) is independent of the
    // gramians: it runs beside the SVD that ends the balancing, where a second thread has
    // nothing else to do. Its error comes first, as if it had run before the balancing.
    let accepted = || stabilising_poles(abar.as_ref(), &schur).map(|_| ());
    let factored = LyapSolver::from_schur(abar.clone(), schur.clone()).and_then(|solver| {
        let (lp, lq) = gramian_factors(&solver, sys.b.as_ref(), cbar.as_ref())?;
        Ok((solver, lp, lq))
    });
    let bal = match factored {
        Err(e) => {
            accepted()?;
            return Err(e);
        }
        Ok((solver, lp, lq)) => {
            let (bal, test) = rayon::join(
                || balance_from_factors(solver.a(), sys.b.as_ref(), cbar.as_ref(), &lp, &lq),
                accepted,
            );
            test?;
            bal?
        }
    };
    Ok(FbrBalanced { k, bal, p })
}

impl FbrBalanced {
    /// Algorithm 2 step 4-5 at order r: `(Ar, Br, Cr, Kr, Tr)`.
    pub fn truncate(&self, r: usize) -> (Mat, Mat, Mat, Mat, Mat) {
        let bal = &self.bal;
        let m = bal.bb.ncols();
        let abar_r = bal.ab.as_ref().submatrix(0, 0, r, r);
        let br = bal.bb.as_ref().subrows(0, r).to_owned();
        let cbar_r = bal.cb.as_ref().subcols(0, r);
        let kr = cbar_r.subrows(self.p, m).to_owned();
        let cr = cbar_r.subrows(0, self.p).to_owned();
        let ar = abar_r - &br * &kr;
        let tr = bal.tb.as_ref().subrows(0, r).to_owned();
        (ar, br, cr, kr, tr)
    }
}

/// Fractional balanced reduction to order `r` (TMSR Algorithm 2, `eps = regularization`).
pub fn fbr(sys: &StateSpace, r: usize, regularization: f64) -> Result<Fbr, LtiError> {
    check_order(r, sys.n())?;
    let fb = stabilise_and_balance(sys, regularization)?;
    let (ar, br, cr, kr, tr) = fb.truncate(r);
    Ok(Fbr {
        ar,
        br,
        cr,
        kr,
        tr,
        hsv: fb.bal.hsv,
        k: fb.k,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::from_rows;
    use faer::linalg::solvers::DenseSolveCore;

    #[test]
    fn full_order_fbr_reproduces_the_system_in_balanced_coordinates() {
        // An inverted pendulum plus a stable mode: r = n gives a similarity of {A, B, C}.
        let a = from_rows(&[&[0.0, 1.0, 0.0], &[9.81, 0.0, 0.2], &[0.0, 0.0, -1.0]]);
        let b = from_rows(&[&[0.0], &[1.0], &[0.5]]);
        let c = from_rows(&[&[1.0, 0.0, 0.0]]);
        let sys = StateSpace::new(a.clone(), b.clone(), c.clone()).unwrap();
        let f = fbr(&sys, 3, 1e-8).unwrap();
        let tinv = f.tr.partial_piv_lu().inverse();
        let a_back = &tinv * &f.ar * &f.tr;
        let err = (&a_back - &a).norm_l2();
        assert!(err < 1e-9, "{err:e}");
        let b_back = &tinv * &f.br;
        assert!((&b_back - &b).norm_l2() < 1e-9);
        assert!((&f.cr * &f.tr - &c).norm_l2() < 1e-9);
        // K stabilises the full system.
        let acl = &a + &b * &f.k;
        assert!(crate::lti::spectral_abscissa(acl.as_ref()).unwrap() < 0.0);
        assert!(f.hsv.windows(2).all(|w| w[0] >= w[1]));
    }

    /// The Riccati solver's acceptance test runs beside the balancing's SVD, and its error
    /// still comes out, on one thread and on two. A mode that is neither controllable nor
    /// observed at Re = -1e-17 stays in the closed loop, inside rounding's reach of the axis:
    /// the Lyapunov solver accepts it (its Schur value is negative) and the bounds do not.
    #[test]
    fn a_closed_loop_not_provably_hurwitz_is_rejected_beside_the_balancing() {
        let a = from_rows(&[&[-1e-17, 0.0], &[0.0, 0.5]]);
        let b = from_rows(&[&[0.0], &[1.0]]);
        let c = from_rows(&[&[0.0, 1.0]]);
        let sys = StateSpace::new(a, b, c).unwrap();
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let e = pool
                .install(|| stabilise_and_balance(&sys, 0.0))
                .unwrap_err();
            assert!(
                matches!(&e, LtiError::NoStabilisingSolution { detail } if detail.contains("not provably")),
                "{threads} thread(s): {e}"
            );
        }
    }
}
