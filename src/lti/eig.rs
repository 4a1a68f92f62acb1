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
use super::schur::{RealSchur, Triangular, no_convergence, real_schur};
use super::util::{check_square, fro};
use crate::linalg::C64;
use faer::MatRef;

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

/// The backward error the bounds assume, `sqrt(n) u |A|_F`, from `n` and `|A|_F`.
fn backward_error(n: usize, fro_a: f64) -> f64 {
    (n as f64).sqrt() * f64::EPSILON * fro_a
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
    if a.nrows() == 0 {
        return Ok(Vec::new());
    }
    Ok(Spectrum::new(a)?.bounded())
}

/// [`eig_bounded`] from a real Schur form of `a` already computed.
pub(crate) fn eig_bounded_from(a: MatRef<'_, f64>, schur: &RealSchur) -> Vec<Pole> {
    if a.nrows() == 0 {
        return Vec::new();
    }
    Spectrum::from_schur(a, schur).bounded()
}

/// One QR iteration's worth of spectral information about `A`: its complex triangular Schur
/// form (eigenvalues on the diagonal) and the scales of its error bounds.
struct Spectrum {
    tri: Triangular,
    /// The bounds' backward error `sqrt(n) u |A|_F`.
    unit: f64,
    /// Pivot floor of the triangular solves: `u |A|_F`.
    floor: f64,
    /// `|A|_F`.
    scale: f64,
}

impl Spectrum {
    fn new(a: MatRef<'_, f64>) -> Result<Spectrum, LtiError> {
        Ok(Spectrum::from_schur(a, &real_schur(a, false)?))
    }

    fn from_schur(a: MatRef<'_, f64>, schur: &RealSchur) -> Spectrum {
        let scale = fro(a);
        Spectrum {
            tri: Triangular::from_real_schur(schur),
            unit: backward_error(a.nrows(), scale),
            floor: (f64::EPSILON * scale).max(f64::MIN_POSITIVE),
            scale,
        }
    }

    fn n(&self) -> usize {
        self.tri.n
    }

    fn value(&self, k: usize) -> C64 {
        self.tri.eigenvalue(k)
    }

    fn condition(&self, k: usize) -> f64 {
        self.tri.condition(k, self.floor)
    }

    /// Every eigenvalue with its bound, defective rings merged, sorted.
    fn bounded(&self) -> Vec<Pole> {
        let n = self.n();
        let values: Vec<C64> = (0..n).map(|k| self.value(k)).collect();
        let cond: Vec<f64> = (0..n).map(|k| self.condition(k)).collect();
        let rings = self.defective_rings(&values, &cond);
        let mut poles = Vec::with_capacity(n);
        for ring in rings {
            if ring.len() == 1 {
                let j = ring[0];
                poles.push(Pole {
                    value: values[j],
                    bound: cond[j] * self.unit,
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
                let pnorm = self.cluster_projector_norm(mean, k, sep);
                poles.push(Pole {
                    value: mean,
                    bound: pnorm * self.unit,
                    cond: pnorm,
                    multiplicity: k,
                });
            }
        }
        sort_poles(&mut poles);
        poles
    }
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

fn sort_poles(p: &mut [Pole]) {
    p.sort_by(|x, y| {
        x.value
            .re
            .total_cmp(&y.value.re)
            .then(x.value.im.total_cmp(&y.value.im))
    });
}

type Mat64c = faer::Mat<C64>;

impl Spectrum {
    /// Connected groups of ill-conditioned eigenvalues that one pseudospectral component
    /// holds (each other eigenvalue is its own group), indices into the Schur order. Linking
    /// a pair links its conjugate pair too, so the merged means keep conjugate symmetry.
    fn defective_rings(&self, values: &[C64], cond: &[f64]) -> Vec<Vec<usize>> {
        let n = values.len();
        let scale = self.scale;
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
                // First-order discs of radius cond * eps reach about half-way across a Jordan
                // ring split by eps (a third for k = 3): a factor 4 keeps every ring and
                // spares the pseudospectral test for pairs that cannot be one.
                let d = (values[i] - values[j]).norm();
                if d <= reach
                    && d <= 4.0 * (cond[i] + cond[j]) * eps
                    && self.ring_connected(values[i], values[j], eps)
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

    /// Whether the segment between two eigenvalues lies in the eps-pseudospectrum, tested at
    /// its quarter points: then a perturbation of size eps can join them.
    fn ring_connected(&self, x: C64, y: C64, eps: f64) -> bool {
        [0.25, 0.5, 0.75]
            .iter()
            .all(|&t| self.sigma_min_estimate(x + (y - x) * t) <= eps)
    }

    /// `sigma_min(A - z I) = sigma_min(T - z I)` by inverse iteration on `(T - z I)^H (T - z
    /// I)` (two triangular solves a step): within a small factor, which is all a threshold
    /// test needs.
    fn sigma_min_estimate(&self, z: C64) -> f64 {
        let n = self.n();
        let mut v: Vec<C64> = (0..n)
            .map(|i| C64::new(1.0 + 0.37 * (i as f64).sin(), 0.1))
            .collect();
        let mut est = f64::INFINITY;
        for _ in 0..4 {
            let nv = v.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt();
            for x in v.iter_mut() {
                *x /= nv;
            }
            if !(self.tri.solve_shifted(z, &mut v, false, self.floor)
                && self.tri.solve_shifted(z, &mut v, true, self.floor))
            {
                return 0.0;
            }
            let nw = v.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt();
            if !(nw.is_finite() && nw > 0.0) {
                return 0.0;
            }
            // |(M^H M)^-1 v| -> 1 / sigma_min^2 for the dominant direction.
            est = (1.0 / nw).sqrt();
        }
        est
    }

    /// `|P|_2 = 1 / sigma_min(Yq^H Xq)` of the spectral projector onto the invariant subspace
    /// of the `k` eigenvalues nearest `mu`: the condition number of their mean (the
    /// perturbation of a trace over a subspace is bounded by `|P| |E|`). Xq and Yq are
    /// orthonormal bases of the right and left subspaces from subspace inverse iteration,
    /// because the members' own eigenvectors are nearly parallel and span the subspace only
    /// badly. The shift stands `sep / 100` off the ring (sep: distance to the nearest other
    /// eigenvalue): on the ring's centre one solve would amplify a Jordan block's eigenvector
    /// `1/u` times more than its generalised vectors and lose them; off it, each solve damps
    /// the other eigenvalues' part by 1/100 and scales the block's parts by at most 100
    /// against each other.
    fn cluster_projector_norm(&self, mu: C64, k: usize, sep: f64) -> f64 {
        let n = self.n();
        let offset = if sep.is_finite() { sep / 100.0 } else { 1.0 };
        let shift = mu + C64::new(offset, 0.0);
        let start = Mat64c::from_fn(n, k, |i, j| {
            C64::new(
                (1.0 + (i * 7 + j * 13) as f64).sin(),
                (0.5 + (i * 3 + j * 5) as f64).cos(),
            )
        });
        // One step of subspace inverse iteration (`adjoint`: the left subspace).
        let step = |v: &mut Mat64c, adjoint: bool| -> bool {
            let mut col = vec![C64::new(0.0, 0.0); n];
            for j in 0..k {
                for (i, c) in col.iter_mut().enumerate() {
                    *c = v[(i, j)];
                }
                if !self.tri.solve_shifted(shift, &mut col, adjoint, self.floor) {
                    return false;
                }
                for (i, c) in col.iter().enumerate() {
                    v[(i, j)] = *c;
                }
            }
            *v = v.qr().compute_thin_Q();
            true
        };
        let norm_of = |xq: &Mat64c, yq: &Mat64c| {
            let m = yq.adjoint() * xq;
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
        };
        // Iterated until the norm settles: within a Jordan ring the solves scale the block's
        // directions by up to 100 against each other, so how fast the subspaces converge
        // depends on the start (four steps left a 44-state test's two conjugate rings 2 %
        // apart, and a derogatory five-fold zero at 1e5 instead of 1.13).
        let (mut xq, mut yq) = (start.clone(), start);
        let mut last = f64::NAN;
        for it in 0..PROJECTOR_MAX_STEPS {
            if !(step(&mut xq, false) && step(&mut yq, true)) {
                return f64::INFINITY;
            }
            if it >= 2 {
                let p = norm_of(&xq, &yq);
                if (p - last).abs() <= PROJECTOR_SETTLED * p {
                    return p;
                }
                last = p;
            }
        }
        last
    }
}

/// Steps of subspace inverse iteration at most for a ring's spectral projector.
const PROJECTOR_MAX_STEPS: usize = 30;
/// The projector norm counts as settled when a step changes it by less than this, relative.
const PROJECTOR_SETTLED: f64 = 1e-6;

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
/// Speed: one Schur form serves the whole test. A loop with a pole far right of the threshold
/// is decided by the condition number of that one pole, a loop whose near-threshold poles
/// settle it by theirs (triangular solves, `O(n^2)` each); every condition number and the
/// defective rings are computed only when those do not settle it.
pub fn stability(a: MatRef<'_, f64>, threshold: f64) -> Result<Stability, LtiError> {
    Ok(stability_with_poles(a, threshold)?.0)
}

/// [`stability`], with the bounded poles when they were computed (always when the verdict is
/// `Stable`), so that a caller who needs them does not solve the eigenproblem again.
pub(crate) fn stability_with_poles(
    a: MatRef<'_, f64>,
    threshold: f64,
) -> Result<(Stability, Option<Vec<Pole>>), LtiError> {
    Ok(ClosedLoopSpectrum::new(a)?.stability_with_poles(threshold))
}

/// A matrix's spectral information, computed once, for [`stability_with_poles`] at any number
/// of thresholds: MSR's sweeps over tolerances and margins test each closed loop several
/// times. Each test gives what a fresh [`stability_with_poles`] gives, bit for bit.
pub(crate) struct ClosedLoopSpectrum(Option<Spectrum>);

impl ClosedLoopSpectrum {
    pub(crate) fn new(a: MatRef<'_, f64>) -> Result<ClosedLoopSpectrum, LtiError> {
        check_square("eigvals: A", a)?;
        if a.nrows() == 0 {
            return Ok(ClosedLoopSpectrum(None));
        }
        Ok(ClosedLoopSpectrum(Some(Spectrum::new(a)?)))
    }

    /// [`stability_with_poles`] of the matrix at `threshold`.
    pub(crate) fn stability_with_poles(&self, threshold: f64) -> (Stability, Option<Vec<Pole>>) {
        let Some(spec) = &self.0 else {
            return (stability_of(&[], threshold), Some(Vec::new()));
        };
        let order = spec.sorted();
        if let Some(&top) = order.last()
            && spec.value(top).re > threshold
        {
            let z = spec.value(top);
            let b = spec.condition(top) * spec.unit;
            if z.re - b > threshold && b.is_finite() {
                let s = Stability {
                    verdict: StabilityVerdict::Unstable,
                    abscissa: z.re,
                    abscissa_bound: b,
                };
                return (s, None);
            }
        }
        if let Some(s) = undecided_near(spec, &order, threshold) {
            return (s, None);
        }
        let poles = spec.bounded();
        (stability_of(&poles, threshold), Some(poles))
    }
}

impl Spectrum {
    /// Schur positions sorted by real part, then imaginary part.
    fn sorted(&self) -> Vec<usize> {
        let mut order: Vec<usize> = (0..self.n()).collect();
        order.sort_by(|&x, &y| {
            let (x, y) = (self.value(x), self.value(y));
            x.re.total_cmp(&y.re).then(x.im.total_cmp(&y.im))
        });
        order
    }
}

/// An `Undecided` verdict settled by the poles near the threshold alone, or `None` when they
/// do not settle it. Only a pole (or ring mean) with `Re > threshold` can be unstable, and a
/// pole with `cond <= DEFECTIVE_COND` is never merged into a ring and can reach the threshold
/// only from within `DEFECTIVE_COND` bounds of it. So when every pole right of the threshold,
/// and the rightmost pole, is that well conditioned, none of them is unstable, and one pole
/// within `DEFECTIVE_COND` bounds straddles the threshold, [`eig_bounded`] would find the same:
/// no pole or ring unstable (ill-conditioned poles all lie left of the threshold, and so do
/// their rings' means), one undecided, and the same rightmost pole. The other condition
/// numbers and the ring tests are skipped. Undecided loops are what a tolerance below rounding
/// makes MSR scan through (humanoid34 at 1e-9).
fn undecided_near(spec: &Spectrum, order: &[usize], threshold: f64) -> Option<Stability> {
    let top = *order.last()?;
    let window = threshold - DEFECTIVE_COND * spec.unit;
    let mut straddles = false;
    let mut top_bound = f64::NAN;
    // `order` is sorted by real part: the near poles are its tail.
    for &k in order
        .iter()
        .rev()
        .take_while(|&&k| spec.value(k).re > window)
    {
        let z = spec.value(k);
        let cond = spec.condition(k);
        if cond.is_nan() || cond > DEFECTIVE_COND {
            // A possible ring member. Left of the threshold it cannot make the loop unstable:
            // every member of its ring is as ill conditioned, so none lies right of the
            // threshold (that would have ended the search), and the ring's mean lies left too.
            if z.re > threshold || k == top {
                return None;
            }
            continue;
        }
        let b = cond * spec.unit;
        if z.re - b > threshold {
            return None;
        }
        straddles |= z.re + b > threshold;
        if k == top {
            top_bound = b;
        }
    }
    (straddles && top_bound.is_finite()).then_some(Stability {
        verdict: StabilityVerdict::Undecided,
        abscissa: spec.value(top).re,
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
        }
    }

    /// The condition numbers from the triangular Schur form equal `|x_k| |y_k|` computed from
    /// faer's right eigenvectors `X` and the rows of `X^-1` (the left ones with `y_k^H x_k =
    /// 1`): a second algorithm, on a non-normal matrix with real and complex eigenvalues.
    #[test]
    fn condition_numbers_match_faers_eigenvectors() {
        let n = 40;
        let mut rnd = crate::lti::util::uniform_stream(21);
        let a = Mat::from_fn(n, n, |i, j| rnd() * if j > i { 3.0 } else { 1.0 });
        let spec = Spectrum::new(a.as_ref()).unwrap();
        let evd = a.eigen().unwrap();
        let x = evd.U();
        let xinv = faer::linalg::solvers::Solve::solve(&x.partial_piv_lu(), Mat64c::identity(n, n));
        let values = evd.S();
        let mut complex = 0;
        for k in 0..n {
            let l = values[k];
            complex += usize::from(l.im != 0.0);
            let nx = (0..n).map(|i| x[(i, k)].norm_sqr()).sum::<f64>().sqrt();
            let ny = (0..n).map(|j| xinv[(k, j)].norm_sqr()).sum::<f64>().sqrt();
            let want = nx * ny;
            let j = (0..n)
                .min_by(|&p, &q| {
                    (spec.value(p) - l)
                        .norm()
                        .total_cmp(&(spec.value(q) - l).norm())
                })
                .unwrap();
            assert!((spec.value(j) - l).norm() < 1e-10);
            let got = spec.condition(j);
            assert!((got - want).abs() < 1e-7 * want, "{l}: {got} vs {want}");
        }
        assert!(complex >= 4, "{complex} complex eigenvalues");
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

    fn near_path(a: MatRef<'_, f64>, tol: f64) -> Option<Stability> {
        let spec = Spectrum::new(a).unwrap();
        undecided_near(&spec, &spec.sorted(), tol)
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
            let fast = near_path(a.as_ref(), tol);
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
        assert!(near_path(j.as_ref(), tol).is_none());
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
        let window = tol - DEFECTIVE_COND * backward_error(k.nrows(), fro(k.as_ref()));
        let near_block = raw
            .iter()
            .filter(|z| z.re > window && z.im.abs() < 1.0)
            .count();
        assert_eq!(
            near_block, 2,
            "the block's two eigenvalues lie in the window: {raw:?}"
        );
        let fast = near_path(k.as_ref(), tol).expect("the pair settles it");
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
