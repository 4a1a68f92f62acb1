//! Eigenvalues of a real matrix with first-order error bounds, and the unstable / stable /
//! marginal / undecided classification of poles.
//!
//! Each eigenvalue `l` gets the condition number `kappa = |x| |y| / |y^H x|` of its right and
//! left eigenvectors (LAPACK's `trsna`, MATLAB's `condeig`) and the first-order bound
//! `kappa sqrt(n) u |A|_F` (u = f64::EPSILON) on how far the backward error of the QR
//! algorithm can have moved it: LAPACK's `EPS * ANORM / RCONDE` with the backward error taken
//! as `sqrt(n) u |A|_F` rather than `u |A|_F`, because scipy's and faer's eigenvalues of one
//! 46-state matrix were measured 1.2x further apart than the two `u |A|_F` bounds together. A pole is classified only when its whole disc
//! lies on one side of the tolerance; otherwise it is **undecided**.
//!
//! Why: a defective eigenvalue (a Jordan block of size k, e.g. the double zero eigenvalues of a
//! humanoid's unactuated, unstiffened directions) comes back as a ring of radius about
//! `(u |A|)^(1/k)`, far above any pole tolerance, while a well-conditioned eigenvalue is exact
//! to `u |A|` however close its neighbours are. The ring's members are recognised by their
//! nearly parallel eigenvectors (condition numbers above [`DEFECTIVE_COND`]) and by lying in
//! one connected piece of the pseudospectrum `{z : sigma_min(A - z I) <= eps}`, `eps = n u
//! |A|_F`, checked at points between them: no perturbation that small can tell them apart.
//! Only such a ring is replaced by its mean (a trace, well conditioned), with the bound from
//! the norm of the ring's spectral projector. A well-conditioned eigenvalue is never moved.

use super::error::LtiError;
use super::util::{check_square, fro};
use crate::linalg::{C64, Mat};
use faer::MatRef;
use faer::linalg::evd::{ComputeEigenvectors, evd_real, evd_scratch};
use faer::linalg::solvers::Solve;

/// Only eigenvalues at least this ill-conditioned can belong to a defective eigenvalue's ring.
/// A computed member of a k x k Jordan block split to radius `rho` by rounding has
/// `cond ~ |N| / (k rho)` (N the block's coupling): above 1e3 for every split below 1e-3 |N|.
/// 100 leaves a factor 10; the pseudospectral test ([`ring_connected`]) decides the rest.
pub const DEFECTIVE_COND: f64 = 100.0;

/// Backward error, in units of `u |A|_F`, of the rings the merge recognises: Wilkinson's
/// `p(n) = n` for the QR algorithm and the rounding of the matrix's own assembly (a
/// 46-state closed loop's double zeros were measured split by about 35 u |A|_F).
fn merge_backward_error(n: usize) -> f64 {
    n as f64
}

/// The backward error the bounds assume: `sqrt(n) u |A|_F`.
fn backward_error(a: MatRef<'_, f64>) -> f64 {
    (a.nrows() as f64).sqrt() * f64::EPSILON * fro(a)
}

/// One eigenvalue (or the mean of a defective eigenvalue's ring) with its error bound.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pole {
    pub value: C64,
    /// First-order bound on `|computed - exact|`: `cond * sqrt(n) * u * |A|_F`.
    pub bound: f64,
    /// Condition number (for a ring: the norm of its spectral projector).
    pub cond: f64,
    /// How many computed eigenvalues this stands for (1 unless a defective ring was merged).
    pub multiplicity: usize,
}

/// The class of a pole against a tolerance (docs/conventions.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PoleClass {
    /// `Re - bound > tol`.
    Unstable,
    /// `Re + bound < -tol`.
    Stable,
    /// `|Re| + bound <= tol`.
    Marginal,
    /// The error disc straddles `tol` or `-tol`.
    Undecided,
}

impl Pole {
    pub fn class(&self, tol: f64) -> PoleClass {
        let (re, b) = (self.value.re, self.bound);
        if re - b > tol {
            PoleClass::Unstable
        } else if re + b < -tol {
            PoleClass::Stable
        } else if re.abs() + b <= tol {
            PoleClass::Marginal
        } else {
            PoleClass::Undecided
        }
    }
}

/// Eigenvalues with error bounds, defective rings merged (see the module doc). Complex
/// eigenvalues come in exactly conjugate pairs. Sorted by real part, then imaginary part.
pub fn eig_bounded(a: MatRef<'_, f64>) -> Result<Vec<Pole>, LtiError> {
    check_square("eigvals: A", a)?;
    let n = a.nrows();
    if n == 0 {
        return Ok(Vec::new());
    }
    let unit = backward_error(a);
    let (values, right, left) = evd_with_vectors(a)?;
    let cond: Vec<f64> = (0..n)
        .map(|j| condition(right.col(j), left.col(j)))
        .collect();
    let rings = defective_rings(a, &values, &cond);
    let mut poles = Vec::with_capacity(n);
    for ring in rings {
        if ring.len() == 1 {
            let j = ring[0];
            poles.push(Pole {
                value: values[j],
                bound: cond[j] * unit,
                cond: cond[j],
                multiplicity: 1,
            });
        } else {
            let k = ring.len();
            let mut mean = ring.iter().map(|&j| values[j]).sum::<C64>() / k as f64;
            // A ring that straddles the real axis has a real mean up to rounding; make it
            // exact so that conjugate symmetry survives.
            if ring
                .iter()
                .any(|&j| values[j].im * values[ring[0]].im < 0.0)
                || ring.iter().all(|&j| values[j].im == 0.0)
            {
                mean.im = 0.0;
            }
            let sep = (0..n)
                .filter(|j| !ring.contains(j))
                .map(|j| (values[j] - mean).norm())
                .fold(f64::INFINITY, f64::min);
            let pnorm = cluster_projector_norm(a, mean, k, sep);
            poles.push(Pole {
                value: mean,
                bound: pnorm * unit,
                cond: pnorm,
                multiplicity: k,
            });
        }
    }
    sort_poles(&mut poles);
    Ok(poles)
}

/// The eigenvalues of [`eig_bounded`], one per computed eigenvalue (a merged ring's mean
/// repeated `multiplicity` times).
pub fn eigvals(a: MatRef<'_, f64>) -> Result<Vec<C64>, LtiError> {
    Ok(expand(&eig_bounded(a)?))
}

/// One value per computed eigenvalue: a merged ring's mean repeated `multiplicity` times.
pub(super) fn expand(poles: &[Pole]) -> Vec<C64> {
    poles
        .iter()
        .flat_map(|p| std::iter::repeat_n(p.value, p.multiplicity))
        .collect()
}

/// faer's eigenvalues, unrefined and without bounds, sorted by real part then imaginary part.
pub fn eigvals_unrefined(a: MatRef<'_, f64>) -> Result<Vec<C64>, LtiError> {
    check_square("eigvals: A", a)?;
    if a.nrows() == 0 {
        return Ok(Vec::new());
    }
    let mut ev = a.eigenvalues().map_err(|_| no_convergence())?;
    ev.sort_by(|x, y| x.re.total_cmp(&y.re).then(x.im.total_cmp(&y.im)));
    Ok(ev)
}

fn no_convergence() -> LtiError {
    LtiError::NoConvergence {
        what: "eigenvalue QR iteration".to_string(),
    }
}

fn sort_poles(p: &mut [Pole]) {
    p.sort_by(|x, y| {
        x.value
            .re
            .total_cmp(&y.value.re)
            .then(x.value.im.total_cmp(&y.value.im))
    });
}

/// Eigenvalues and complex right and left eigenvectors (columns; `A x = l x`, `y^H A = l y^H`)
/// from faer's real Schur form.
fn evd_with_vectors(a: MatRef<'_, f64>) -> Result<(Vec<C64>, Mat64c, Mat64c), LtiError> {
    let n = a.nrows();
    let par = faer::get_global_parallelism();
    let mut ur = Mat::zeros(n, n);
    let mut ul = Mat::zeros(n, n);
    let mut s_re = faer::diag::Diag::<f64>::zeros(n);
    let mut s_im = faer::diag::Diag::<f64>::zeros(n);
    let mut mem = faer::dyn_stack::MemBuffer::new(evd_scratch::<f64>(
        n,
        ComputeEigenvectors::Yes,
        ComputeEigenvectors::Yes,
        par,
        Default::default(),
    ));
    evd_real(
        a,
        s_re.as_mut(),
        s_im.as_mut(),
        Some(ul.as_mut()),
        Some(ur.as_mut()),
        par,
        faer::dyn_stack::MemStack::new(&mut mem),
        Default::default(),
    )
    .map_err(|_| no_convergence())?;
    let mut values = vec![C64::new(0.0, 0.0); n];
    let mut right = Mat64c::zeros(n, n);
    let mut left = Mat64c::zeros(n, n);
    let mut j = 0;
    while j < n {
        let (re, im) = (s_re[j], s_im[j]);
        if im == 0.0 || j + 1 == n {
            values[j] = C64::new(re, 0.0);
            for i in 0..n {
                right[(i, j)] = C64::new(ur[(i, j)], 0.0);
                left[(i, j)] = C64::new(ul[(i, j)], 0.0);
            }
            j += 1;
        } else {
            // LAPACK's packing: columns j, j+1 hold the real and imaginary parts of the
            // vectors of `re + i im`; its conjugate's vectors are their conjugates.
            values[j] = C64::new(re, im);
            values[j + 1] = C64::new(re, -im);
            for i in 0..n {
                let r = C64::new(ur[(i, j)], ur[(i, j + 1)]);
                let l = C64::new(ul[(i, j)], ul[(i, j + 1)]);
                right[(i, j)] = r;
                right[(i, j + 1)] = r.conj();
                left[(i, j)] = l;
                left[(i, j + 1)] = l.conj();
            }
            j += 2;
        }
    }
    fix_left_convention(a, &values, &mut left);
    Ok((values, right, left))
}

type Mat64c = faer::Mat<C64>;

/// Makes every left vector satisfy `y^H A = l y^H` (rather than `y^T A = l y^T`) whichever of
/// the two packings the solver used: the condition number needs the adjoint one.
fn fix_left_convention(a: MatRef<'_, f64>, values: &[C64], left: &mut Mat64c) {
    let n = a.nrows();
    if values.iter().all(|l| l.im == 0.0) {
        return;
    }
    // Row j of Y^H A is y_j^H A, of Y^T A is y_j^T A: two products instead of 2 n^3 scalar
    // steps with checked indexing.
    let ac = Mat64c::from_fn(n, n, |i, k| C64::new(a[(i, k)], 0.0));
    let yh_a = left.adjoint() * &ac;
    let yt_a = left.transpose() * &ac;
    for j in 0..n {
        if values[j].im == 0.0 {
            continue;
        }
        // r = A^T conj(y) - conj(l) conj(y) is small when y^H A = l y^H.
        let (mut res, mut res_t) = (0.0f64, 0.0f64);
        for k in 0..n {
            let y = left[(k, j)];
            res += (yh_a[(j, k)] - values[j] * y.conj()).norm();
            res_t += (yt_a[(j, k)] - values[j] * y).norm();
        }
        if res_t < res {
            for i in 0..n {
                left[(i, j)] = left[(i, j)].conj();
            }
        }
    }
}

fn condition(x: faer::ColRef<'_, C64>, y: faer::ColRef<'_, C64>) -> f64 {
    let (mut nx, mut ny, mut dot) = (0.0, 0.0, C64::new(0.0, 0.0));
    for i in 0..x.nrows() {
        nx += x[i].norm_sqr();
        ny += y[i].norm_sqr();
        dot += y[i].conj() * x[i];
    }
    let d = dot.norm();
    if d == 0.0 {
        f64::INFINITY
    } else {
        (nx * ny).sqrt() / d
    }
}

/// Connected groups of ill-conditioned eigenvalues that one pseudospectral component holds
/// (each other eigenvalue is its own group). Linking a pair links its conjugate pair too, so
/// the merged means keep conjugate symmetry.
fn defective_rings(a: MatRef<'_, f64>, values: &[C64], cond: &[f64]) -> Vec<Vec<usize>> {
    let n = values.len();
    let scale = fro(a);
    let eps = merge_backward_error(n) * f64::EPSILON * scale;
    // A k x k block under a perturbation eps spreads to (eps |N|^(k-1))^(1/k) <= this for
    // k <= 3 (|N| <= |A|).
    let reach = (eps / scale.max(f64::MIN_POSITIVE)).cbrt() * scale;
    let partner = |j: usize| -> usize {
        if values[j].im == 0.0 {
            return j;
        }
        let k = if values[j].im > 0.0 { j + 1 } else { j - 1 };
        if k < n && values[k] == values[j].conj() {
            k
        } else {
            j
        }
    };
    let mut parent: Vec<usize> = (0..n).collect();
    fn root(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    let link = |p: &mut Vec<usize>, i: usize, j: usize| {
        let (ri, rj) = (root(p, i), root(p, j));
        if ri != rj {
            p[rj] = ri;
        }
    };
    let weak: Vec<usize> = (0..n).filter(|&j| cond[j] > DEFECTIVE_COND).collect();
    for (x, &i) in weak.iter().enumerate() {
        for &j in &weak[x + 1..] {
            // Each conjugate pair of pairs is tested once, from its upper member.
            if values[i].im < 0.0 && values[j].im < 0.0 {
                continue;
            }
            if root(&mut parent, i) == root(&mut parent, j) {
                continue;
            }
            // First-order discs of radius cond * eps reach about half-way across a Jordan ring
            // split by eps (a third for k = 3): a factor 4 keeps every ring and spares the
            // pseudospectral test (three LU factorisations) for pairs that cannot be one.
            let d = (values[i] - values[j]).norm();
            if d <= reach
                && d <= 4.0 * (cond[i] + cond[j]) * eps
                && ring_connected(a, values[i], values[j], eps)
            {
                link(&mut parent, i, j);
                link(&mut parent, partner(i), partner(j));
            }
        }
    }
    let mut groups: Vec<Vec<usize>> = vec![Vec::new(); n];
    for j in 0..n {
        let r = root(&mut parent, j);
        groups[r].push(j);
    }
    groups.into_iter().filter(|g| !g.is_empty()).collect()
}

/// Whether the segment between two eigenvalues lies in the eps-pseudospectrum, tested at its
/// quarter points: then a perturbation of size eps can join them.
fn ring_connected(a: MatRef<'_, f64>, x: C64, y: C64, eps: f64) -> bool {
    [0.25, 0.5, 0.75]
        .iter()
        .all(|&t| sigma_min_estimate(a, x + (y - x) * t) <= eps)
}

/// `sigma_min(A - z I)` by inverse iteration on `(A - z I)^H (A - z I)` (one complex LU, a
/// few solves): within a small factor, which is all a threshold test needs.
fn sigma_min_estimate(a: MatRef<'_, f64>, z: C64) -> f64 {
    let n = a.nrows();
    let lu = shifted_lu(a, z);
    let mut v = Mat64c::from_fn(n, 1, |i, _| C64::new(1.0 + 0.37 * (i as f64).sin(), 0.1));
    let mut est = f64::INFINITY;
    for _ in 0..4 {
        let nv = v.norm_l2();
        v *= faer::Scale(C64::new(1.0 / nv, 0.0));
        let w = lu.solve_adjoint(lu.solve(&v));
        let nw = w.norm_l2();
        if !(nw.is_finite() && nw > 0.0) {
            return 0.0;
        }
        // |(M^H M)^-1 v| -> 1 / sigma_min^2 for the dominant direction.
        est = (1.0 / nw).sqrt();
        v = w;
    }
    est
}

/// `|P|_2 = 1 / sigma_min(Yq^H Xq)` of the spectral projector onto the invariant subspace of
/// the `k` eigenvalues nearest `mu`: the condition number of their mean (the perturbation of
/// a trace over a subspace is bounded by `|P| |E|`). Xq and Yq are orthonormal bases of the
/// right and left subspaces from subspace inverse iteration, because the members' own
/// eigenvectors are nearly parallel and span the subspace only badly. The shift stands
/// `sep / 100` off the ring (sep: distance to the nearest other eigenvalue): on the ring's
/// centre one solve would amplify a Jordan block's eigenvector `1/u` times more than its
/// generalised vectors and lose them; off it, each solve damps the other eigenvalues' part by
/// 1/100 and scales the block's parts by at most 100 against each other.
fn cluster_projector_norm(a: MatRef<'_, f64>, mu: C64, k: usize, sep: f64) -> f64 {
    let n = a.nrows();
    let offset = if sep.is_finite() { sep / 100.0 } else { 1.0 };
    let lu = shifted_lu(a, mu + C64::new(offset, 0.0));
    let start = Mat64c::from_fn(n, k, |i, j| {
        C64::new(
            (1.0 + (i * 7 + j * 13) as f64).sin(),
            (0.5 + (i * 3 + j * 5) as f64).cos(),
        )
    });
    let subspace = |adjoint: bool| {
        let mut v = start.clone();
        for _ in 0..4 {
            v = if adjoint {
                lu.solve_adjoint(&v)
            } else {
                lu.solve(&v)
            };
            if !v.as_ref().is_all_finite() {
                return None;
            }
            v = v.qr().compute_thin_Q();
        }
        Some(v)
    };
    let (Some(xq), Some(yq)) = (subspace(false), subspace(true)) else {
        return f64::INFINITY;
    };
    let m = yq.adjoint() * &xq;
    match m.singular_values() {
        Ok(s) => {
            let smin = s.iter().cloned().fold(f64::INFINITY, f64::min);
            if smin > 0.0 {
                1.0 / smin
            } else {
                f64::INFINITY
            }
        }
        Err(_) => f64::INFINITY,
    }
}

/// LU of `A - mu I`; a shift exactly on an eigenvalue can make it singular, and a further
/// shift of `u |A|` keeps the solves finite while changing converged directions by O(u).
fn shifted_lu(a: MatRef<'_, f64>, mu: C64) -> faer::linalg::solvers::PartialPivLu<C64> {
    let n = a.nrows();
    let shifted = |z: C64| {
        Mat64c::from_fn(n, n, |i, j| {
            C64::new(a[(i, j)], 0.0) - if i == j { z } else { C64::new(0.0, 0.0) }
        })
    };
    let lu = shifted(mu).partial_piv_lu();
    let singular = (0..n).any(|i| {
        let d = lu.U()[(i, i)];
        d.norm() == 0.0 || !d.is_finite()
    });
    if singular {
        shifted(mu + C64::new(f64::EPSILON * fro(a).max(f64::MIN_POSITIVE), 0.0)).partial_piv_lu()
    } else {
        lu
    }
}

/// Condition number of the single eigenvalue `l` of `a` by two steps of inverse iteration on
/// `A - l I` for its right and left eigenvectors: one complex LU instead of a full
/// eigendecomposition, for deciding one pole.
fn condition_of(a: MatRef<'_, f64>, l: C64) -> f64 {
    let n = a.nrows();
    let lu = shifted_lu(a, l);
    let start = Mat64c::from_fn(n, 1, |i, _| C64::new(1.0 + 0.37 * (i as f64).sin(), 0.0));
    let iterate = |adjoint: bool| {
        let mut v = start.clone();
        for _ in 0..3 {
            v = if adjoint {
                lu.solve_adjoint(&v)
            } else {
                lu.solve(&v)
            };
            let nrm = v.norm_l2();
            if !(nrm > 0.0 && nrm.is_finite()) {
                return None;
            }
            v *= faer::Scale(C64::new(1.0 / nrm, 0.0));
        }
        Some(v)
    };
    match (iterate(false), iterate(true)) {
        (Some(x), Some(y)) => condition(x.col(0), y.col(0)),
        _ => f64::INFINITY,
    }
}

/// Largest real part of a set of poles (-inf when empty).
pub fn abscissa_of(poles: &[C64]) -> f64 {
    poles.iter().map(|p| p.re).fold(f64::NEG_INFINITY, f64::max)
}

/// Largest real part of `a`'s eigenvalues (-inf for an empty matrix).
pub fn spectral_abscissa(a: MatRef<'_, f64>) -> Result<f64, LtiError> {
    Ok(abscissa_of(&eigvals(a)?))
}

/// How many poles lie right of `tol`, left of `-tol`, in between, or straddle either.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub struct PoleCounts {
    pub unstable: usize,
    pub stable: usize,
    pub marginal: usize,
    pub undecided: usize,
}

/// Classifies every computed eigenvalue (a merged ring counts `multiplicity` times).
pub fn pole_counts(poles: &[Pole], tol: f64) -> PoleCounts {
    let mut c = PoleCounts::default();
    for p in poles {
        let slot = match p.class(tol) {
            PoleClass::Unstable => &mut c.unstable,
            PoleClass::Stable => &mut c.stable,
            PoleClass::Marginal => &mut c.marginal,
            PoleClass::Undecided => &mut c.undecided,
        };
        *slot += p.multiplicity;
    }
    c
}

/// Whether every pole of a matrix lies left of a threshold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StabilityVerdict {
    /// Every pole's disc lies left of (or on) the threshold.
    Stable,
    /// Some pole's disc lies wholly right of it.
    Unstable,
    /// Neither: rounding decides.
    Undecided,
}

/// The answer of [`stability`]: the verdict, and the rightmost pole with its bound.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Stability {
    pub verdict: StabilityVerdict,
    /// Largest real part (refined).
    pub abscissa: f64,
    /// Error bound of the pole that attains it.
    pub abscissa_bound: f64,
}

/// Is every pole of `a` at or left of `threshold` (`Re <= threshold` for each disc)? Unstable
/// when some pole's disc lies wholly right of it, undecided when neither holds.
///
/// Speed: a loop with a pole far right of the threshold is decided by the condition number of
/// that one pole (inverse iteration); the full eigendecomposition with left and right vectors
/// is computed only when that does not settle it.
pub fn stability(a: MatRef<'_, f64>, threshold: f64) -> Result<Stability, LtiError> {
    Ok(stability_with_poles(a, threshold)?.0)
}

/// [`stability`], with the bounded poles when they were computed (always when the verdict is
/// `Stable`), so that a caller who needs them does not solve the eigenproblem again.
pub(crate) fn stability_with_poles(
    a: MatRef<'_, f64>,
    threshold: f64,
) -> Result<(Stability, Option<Vec<Pole>>), LtiError> {
    let raw = eigvals_unrefined(a)?;
    let unit = backward_error(a);
    if let Some(&top) = raw.last()
        && top.re > threshold
    {
        let b = condition_of(a, top) * unit;
        if top.re - b > threshold && b.is_finite() {
            let s = Stability {
                verdict: StabilityVerdict::Unstable,
                abscissa: top.re,
                abscissa_bound: b,
            };
            return Ok((s, None));
        }
    }
    if let Some(s) = undecided_near(a, &raw, unit, threshold) {
        return Ok((s, None));
    }
    let poles = eig_bounded(a)?;
    Ok((stability_of(&poles, threshold), Some(poles)))
}

/// An `Undecided` verdict settled by the poles near the threshold alone, or `None` when they
/// do not settle it. Only a pole (or ring mean) with `Re > threshold` can be unstable, and a
/// pole with `cond <= DEFECTIVE_COND` is never merged into a ring and can reach the threshold
/// only from within `DEFECTIVE_COND` bounds of it. So when every pole right of the threshold,
/// and the rightmost pole, is that well conditioned (inverse iteration, one complex LU each),
/// none of them is unstable, and one pole within `DEFECTIVE_COND` bounds straddles the
/// threshold, [`eig_bounded`] would find the same: no pole or ring unstable (ill-conditioned
/// poles all lie left of the threshold, and so do their rings' means), one undecided, and the
/// same rightmost pole. The full eigendecomposition with every left and right vector is
/// skipped. Undecided loops
/// are what a tolerance below rounding makes MSR scan through (humanoid34 at 1e-9).
fn undecided_near(a: MatRef<'_, f64>, raw: &[C64], unit: f64, threshold: f64) -> Option<Stability> {
    let top = *raw.last()?;
    let window = threshold - DEFECTIVE_COND * unit;
    let mut straddles = false;
    let mut top_bound = f64::NAN;
    // `raw` is sorted by real part: the near poles are its tail, conjugates side by side.
    for &z in raw.iter().rev().take_while(|z| z.re > window) {
        let cond = condition_of(a, z);
        if cond.is_nan() || cond > DEFECTIVE_COND {
            // A possible ring member. Left of the threshold it cannot make the loop unstable:
            // every member of its ring is as ill conditioned, so none lies right of the
            // threshold (that would have ended the search), and the ring's mean lies left too.
            if z.re > threshold || z == top {
                return None;
            }
            continue;
        }
        let b = cond * unit;
        if z.re - b > threshold {
            return None;
        }
        straddles |= z.re + b > threshold;
        if z == top {
            top_bound = b;
        }
    }
    (straddles && top_bound.is_finite()).then_some(Stability {
        verdict: StabilityVerdict::Undecided,
        abscissa: top.re,
        abscissa_bound: top_bound,
    })
}

/// [`stability`] of poles already computed by [`eig_bounded`].
pub fn stability_of(poles: &[Pole], threshold: f64) -> Stability {
    let Some(top) = poles
        .iter()
        .max_by(|x, y| x.value.re.total_cmp(&y.value.re))
    else {
        return Stability {
            verdict: StabilityVerdict::Stable,
            abscissa: f64::NEG_INFINITY,
            abscissa_bound: 0.0,
        };
    };
    let verdict = if poles.iter().any(|p| p.value.re - p.bound > threshold) {
        StabilityVerdict::Unstable
    } else if poles.iter().all(|p| p.value.re + p.bound <= threshold) {
        StabilityVerdict::Stable
    } else {
        StabilityVerdict::Undecided
    };
    Stability {
        verdict,
        abscissa: top.value.re,
        abscissa_bound: top.bound,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::{Mat, from_rows};

    #[test]
    fn eigenvalues_of_a_rotation_generator_and_a_diagonal_block() {
        let a = from_rows(&[&[0.0, -2.0, 0.0], &[2.0, 0.0, 0.0], &[0.0, 0.0, -3.0]]);
        let ev = eigvals(a.as_ref()).unwrap();
        assert_eq!(ev.len(), 3);
        assert!((ev[0].re + 3.0).abs() < 1e-12);
        assert!((ev[1] - C64::new(0.0, -2.0)).norm() < 1e-12);
        assert!((ev[2] - C64::new(0.0, 2.0)).norm() < 1e-12);
        let poles = eig_bounded(a.as_ref()).unwrap();
        assert_eq!(
            pole_counts(&poles, 1e-9),
            PoleCounts {
                unstable: 0,
                stable: 1,
                marginal: 2,
                undecided: 0
            }
        );
        // A normal matrix: every condition number is 1.
        assert!(
            poles.iter().all(|p| (p.cond - 1.0).abs() < 1e-12),
            "{poles:?}"
        );
    }

    #[test]
    fn condition_numbers_match_the_closed_form_of_a_2x2_triangle() {
        // [[1, t], [0, 2]]: x = (1, 0), y = (1, -t)/.. -> kappa = sqrt(1 + t^2) for both.
        let t = 30.0;
        let a = from_rows(&[&[1.0, t], &[0.0, 2.0]]);
        let poles = eig_bounded(a.as_ref()).unwrap();
        let want = (1.0f64 + t * t).sqrt();
        for p in &poles {
            assert!((p.cond - want).abs() < 1e-10 * want, "{p:?}");
            let one = condition_of(a.as_ref(), p.value);
            assert!((one - want).abs() < 1e-8 * want, "{one} {want}");
        }
    }

    /// `S D S^-1` for a mildly non-normal `S = I + 0.2 R`, `D` real and 2 x 2 rotation-scaling
    /// blocks for `(re, im)` pairs.
    fn similar(diag: &[(f64, f64)], seed: u64) -> Mat {
        let mut v = Vec::new();
        for &(re, im) in diag {
            v.push((re, im));
            if im != 0.0 {
                v.push((re, -im));
            }
        }
        let n = v.len();
        let mut d = Mat::zeros(n, n);
        let mut k = 0;
        while k < n {
            let (re, im) = v[k];
            d[(k, k)] = re;
            if im != 0.0 {
                d[(k + 1, k + 1)] = re;
                d[(k, k + 1)] = im;
                d[(k + 1, k)] = -im;
                k += 2;
            } else {
                k += 1;
            }
        }
        let mut rnd = crate::lti::util::uniform_stream(seed);
        let s = Mat::from_fn(n, n, |i, j| {
            let one = if i == j { 1.0 } else { 0.0 };
            one + 0.2 * rnd()
        });
        let inv = crate::linalg::lu_inverse(&s.partial_piv_lu());
        &s * &d * &inv
    }

    #[test]
    fn the_near_threshold_path_decides_undecided_loops_as_the_full_one_does() {
        let tol = 1e-9;
        // Fast modes make |A| ~ 1e6, so the bounds (~u |A|) are ~1e-9: a pole on the tolerance
        // straddles it, one well left or right of it does not.
        let mut far: Vec<(f64, f64)> = (1..20).map(|k| (-1e5 * k as f64, 0.0)).collect();
        far.push((-3.0, 40.0));
        let case = |near: (f64, f64)| {
            let mut d = far.clone();
            d.push(near);
            let a = similar(&d, 11);
            let raw = eigvals_unrefined(a.as_ref()).unwrap();
            let unit = backward_error(a.as_ref());
            let fast = undecided_near(a.as_ref(), &raw, unit, tol);
            let full = stability_of(&eig_bounded(a.as_ref()).unwrap(), tol);
            (fast, full, stability(a.as_ref(), tol).unwrap())
        };
        for near in [(tol, 0.0), (tol, 5.0), (0.0, 5.0)] {
            let (fast, full, s) = case(near);
            let fast = fast.unwrap_or_else(|| panic!("{near:?}: the near poles settle it"));
            assert_eq!(full.verdict, StabilityVerdict::Undecided, "{near:?}");
            assert_eq!(fast.verdict, StabilityVerdict::Undecided);
            assert_eq!(s.verdict, StabilityVerdict::Undecided);
            assert_eq!(fast.abscissa, full.abscissa, "{near:?}");
            let rel = (fast.abscissa_bound - full.abscissa_bound).abs() / full.abscissa_bound;
            assert!(rel < 1e-6, "{near:?}: bounds {fast:?} {full:?}");
        }
        // Decided loops are left to the full path: stable well left, unstable well right.
        for (near, want) in [
            ((-1e-3, 0.0), StabilityVerdict::Stable),
            ((1e-3, 2.0), StabilityVerdict::Unstable),
        ] {
            let (fast, full, s) = case(near);
            assert!(fast.is_none(), "{near:?}");
            assert_eq!(full.verdict, want);
            assert_eq!(s.verdict, want);
        }
        // A Jordan block on the tolerance is ill-conditioned: the full path merges its ring.
        let mut j = similar(&far, 5).to_owned();
        let n = j.nrows();
        let mut big = Mat::zeros(n + 2, n + 2);
        big.as_mut().submatrix_mut(0, 0, n, n).copy_from(&j);
        big[(n, n)] = tol;
        big[(n + 1, n + 1)] = tol;
        big[(n, n + 1)] = 1e3;
        j = big;
        let raw = eigvals_unrefined(j.as_ref()).unwrap();
        assert!(undecided_near(j.as_ref(), &raw, backward_error(j.as_ref()), tol).is_none());
        // A Jordan block just left of the tolerance beside a straddling pair on it (humanoid34's
        // closed loops at 1e-9: a double zero and an undamped pair): the pair settles it.
        let mut d = far.clone();
        d.push((tol, 5.0));
        let base = similar(&d, 5);
        let n = base.nrows();
        let mut k = Mat::zeros(n + 2, n + 2);
        k.as_mut().submatrix_mut(0, 0, n, n).copy_from(&base);
        k[(n, n)] = -1e-8;
        k[(n + 1, n + 1)] = -1e-8;
        k[(n, n + 1)] = 1.0;
        let raw = eigvals_unrefined(k.as_ref()).unwrap();
        let window = tol - DEFECTIVE_COND * backward_error(k.as_ref());
        let near_block = raw
            .iter()
            .filter(|z| z.re > window && z.im.abs() < 1.0)
            .count();
        assert_eq!(
            near_block, 2,
            "the block's two eigenvalues lie in the window: {raw:?}"
        );
        let fast = undecided_near(k.as_ref(), &raw, backward_error(k.as_ref()), tol)
            .expect("the pair settles it");
        let full = stability_of(&eig_bounded(k.as_ref()).unwrap(), tol);
        assert_eq!(full.verdict, StabilityVerdict::Undecided);
        assert_eq!((fast.verdict, fast.abscissa), (full.verdict, full.abscissa));
    }

    #[test]
    fn rejects_non_square() {
        let a = Mat::zeros(2, 3);
        assert!(matches!(
            eigvals(a.as_ref()),
            Err(LtiError::DimensionMismatch { .. })
        ));
    }
}
