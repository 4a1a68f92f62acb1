//! The matrix sign function by the scaled Newton iteration (the kernel behind `care`'s
//! Hamiltonian), and the stable part of a system from the spectral projector it gives.
//!
//! `A_{k+1} = (A_k / c_k + c_k A_k^{-1}) / 2` converges quadratically to `sign(A)` when no
//! eigenvalue of `A` lies on the imaginary axis (Roberts 1971). Determinant scaling
//! `c_k = |det A_k|^{1/n}` (Byers 1987) shortens the slow initial phase; it is switched off once
//! a step is small, where it would only perturb the quadratic phase. The iteration stops one
//! step after the relative step first falls below [`STEP_TOL`]: with quadratic convergence that
//! extra step reaches rounding level. It stops at once when Newton's error recursion already
//! puts the iterate at rounding level, and when unscaled steps below [`STAGNATION_TOL`] stop
//! shrinking (an ill-conditioned sign function's rounding floor). A matrix that a permutation
//! turns into `[[0, X], [Y, 0]]` (the Hamiltonians of undamped mechanical systems, as every
//! humanoid here) is iterated on `X` and `Y` alone.

use super::error::LtiError;
use super::statespace::StateSpace;
use super::util::fro;
use crate::linalg::Mat;
use faer::MatRef;
use std::sync::atomic::{AtomicU8, Ordering as AtomicOrdering};
use std::sync::{Mutex, MutexGuard};

/// Steps before the iteration gives up.
pub(crate) const MAX_ITER: usize = 100;
/// Relative step size below which the iteration is considered converged.
const STEP_TOL: f64 = 1e-10;
/// Relative step size below which determinant scaling is switched off.
const SCALING_OFF: f64 = 1e-3;
/// Below this relative step, an unscaled step that does not at least halve the one before ends
/// the iteration: the iterate sits at its rounding floor. Why: when eigenvalues of opposite
/// sign nearly mirror each other across the imaginary axis (a lightly damped closed loop in a
/// Hamiltonian: `-d +- i w` and `d +- i w`), the sign function's condition is about `|w| / d`
/// and the steps stall at `cond u`, above [`STEP_TOL`]. On a 16-state Riccati test with
/// `d = 1/256`, `w` up to 64, the iteration then ran 203 steps before a step fell below the
/// tolerance by chance. `care` refines the result by Newton-Kleinman steps and proves `A - G X`
/// Hurwitz, so it needs no more than the floor.
const STAGNATION_TOL: f64 = 1e-6;

/// The limit of the iteration and the number of steps it took.
#[derive(Debug, Clone)]
pub(crate) struct Sign {
    /// `sign(A)`.
    pub value: Mat,
    /// Only the tests look (quadratic convergence takes a handful).
    #[cfg_attr(not(test), allow(dead_code))]
    pub steps: usize,
    /// Steps whose second block a helper thread inverted (two blocks and two threads); only
    /// the tests look.
    #[cfg_attr(not(test), allow(dead_code))]
    pub helped: usize,
}

/// Why the iteration found no sign. Callers word it for their problem (a Lyapunov operator, a
/// Hamiltonian), so this carries no text.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum SignFailure {
    /// An iterate is singular: an eigenvalue on the imaginary axis.
    Singular,
    /// No convergence in [`MAX_ITER`] steps: eigenvalues on or very near the axis.
    NoConvergence,
}

/// `sign(A)` of a square `A` by the scaled Newton iteration.
pub(crate) fn sign(a: MatRef<'_, f64>) -> Result<Sign, SignFailure> {
    sign_within(a, MAX_ITER)
}

/// Why the structure: the Hamiltonian of an undamped mechanical system linearised at rest
/// (`A = [[0, I], [K, 0]]`, inputs acting on velocities, no position-velocity weight) is, after a
/// permutation, `[[0, X], [Y, 0]]`. Every Newton iterate keeps that form (`Z^-1` is
/// `[[0, Y^-1], [X^-1, 0]]`), so the iteration runs on `X` and `Y`: two half-size inversions, a
/// quarter of the arithmetic, and the same iterates in exact arithmetic.
fn sign_within(a: MatRef<'_, f64>, max_iter: usize) -> Result<Sign, SignFailure> {
    let n = a.nrows();
    if n == 0 {
        return Ok(Sign {
            value: a.to_owned(),
            steps: 0,
            helped: 0,
        });
    }
    let Some(split) = Bipartition::of(a) else {
        let (mut blocks, steps, helped) = newton(vec![a.to_owned()], &[0], max_iter)?;
        return Ok(Sign {
            value: blocks.pop().expect("one block"),
            steps,
            helped,
        });
    };
    let (p, q) = (&split.first, &split.second);
    let x = Mat::from_fn(p.len(), q.len(), |i, j| a[(p[i], q[j])]);
    let y = Mat::from_fn(q.len(), p.len(), |i, j| a[(q[i], p[j])]);
    let (blocks, steps, helped) = newton(vec![x, y], &[1, 0], max_iter)?;
    let mut value = Mat::zeros(n, n);
    for (j, &qj) in q.iter().enumerate() {
        for (i, &pi) in p.iter().enumerate() {
            value[(pi, qj)] = blocks[0][(i, j)];
            value[(qj, pi)] = blocks[1][(j, i)];
        }
    }
    Ok(Sign {
        value,
        steps,
        helped,
    })
}

/// A split of the indices into two classes of equal size such that every nonzero entry of the
/// matrix (the diagonal included) links the two classes: after a permutation the matrix is
/// `[[0, X], [Y, 0]]` with `X`, `Y` square. Found by two-colouring the graph of its nonzero
/// pattern, one connected component at a time.
#[derive(Debug, PartialEq)]
struct Bipartition {
    first: Vec<usize>,
    second: Vec<usize>,
}

impl Bipartition {
    fn of(a: MatRef<'_, f64>) -> Option<Bipartition> {
        let n = a.nrows();
        if n < 2 || (0..n).any(|i| a[(i, i)] != 0.0) {
            return None;
        }
        const NONE: u8 = u8::MAX;
        let mut colour = vec![NONE; n];
        let mut stack = Vec::new();
        for start in 0..n {
            if colour[start] != NONE {
                continue;
            }
            colour[start] = 0;
            stack.push(start);
            while let Some(i) = stack.pop() {
                for j in 0..n {
                    if j == i || (a[(i, j)] == 0.0 && a[(j, i)] == 0.0) {
                        continue;
                    }
                    if colour[j] == NONE {
                        colour[j] = 1 - colour[i];
                        stack.push(j);
                    } else if colour[j] == colour[i] {
                        return None;
                    }
                }
            }
        }
        // A component with unequal classes would make the matrix singular; the dense
        // iteration then reports it.
        let first: Vec<usize> = (0..n).filter(|&i| colour[i] == 0).collect();
        let second: Vec<usize> = (0..n).filter(|&i| colour[i] == 1).collect();
        (first.len() == second.len()).then_some(Bipartition { first, second })
    }
}

/// The scaled Newton iteration on a matrix `Z` held as square blocks, block `i` of `Z^-1` being
/// the inverse of block `partner[i]` (one block, its own partner: a dense `Z`; the two blocks
/// of a [`Bipartition`], each the other's). Returns the blocks of the limit, the steps, and
/// how many steps a helper thread took part in.
fn newton(
    blocks: Vec<Mat>,
    partner: &[usize],
    max_iter: usize,
) -> Result<(Vec<Mat>, usize, usize), SignFailure> {
    if blocks.len() != 2 || rayon::current_num_threads() < 2 {
        let (blocks, steps) = newton_with(blocks, partner, max_iter, None)?;
        return Ok((blocks, steps, 0));
    }
    // Two blocks and a second thread: the second block's inversion can run beside the first's
    // on a helper (see [`Helper`]). The helper is one rayon task for the whole iteration, not
    // one per step: a step's inversions take tens of microseconds, about what rayon takes to
    // wake a sleeping thread, so a join per step cost more than it saved.
    let helper = Helper::default();
    let (result, helped) = rayon::join(
        || {
            let result = newton_with(blocks, partner, max_iter, Some(&helper));
            helper.stop();
            result
        },
        || helper.serve(),
    );
    let (blocks, steps) = result?;
    Ok((blocks, steps, helped))
}

/// Inverts the second of two blocks beside the first, for [`newton`]. Each step the iteration
/// posts the second block, inverts the first itself, and takes the second back: inverted, if
/// the helper has done it; still posted, and then it inverts it itself (so it never waits for a
/// helper that has not started, e.g. while the other thread finishes other work); or in the
/// helper's hands, and then it waits, for less than one inversion. Between steps the helper
/// spins, then yields its thread to the OS (on a machine with more threads than cores it must
/// not hold a core the iteration needs). Each inversion is the same arithmetic on either
/// thread, so the iterates are the same bits as on one.
#[derive(Default)]
struct Helper {
    slot: Mutex<Slot>,
    /// `slot`'s state ([`Slot::state`]), read without the lock while waiting.
    state: AtomicU8,
}

const EMPTY: u8 = 0;
const POSTED: u8 = 1;
const TAKEN: u8 = 2;
const DONE: u8 = 3;
const STOP: u8 = 4;

#[derive(Default)]
enum Slot {
    #[default]
    Empty,
    Posted(Job),
    Taken,
    Done(Job),
    Stop,
}

impl Slot {
    fn state(&self) -> u8 {
        match self {
            Slot::Empty => EMPTY,
            Slot::Posted(_) => POSTED,
            Slot::Taken => TAKEN,
            Slot::Done(_) => DONE,
            Slot::Stop => STOP,
        }
    }
}

/// A block, the buffer for its inverse, the LU's scratch, and `ln |det|` once inverted.
struct Job {
    block: Mat,
    inv: Vec<f64>,
    pivots: Vec<usize>,
    log_det: Option<f64>,
}

impl Job {
    fn run(&mut self) {
        self.log_det =
            crate::linalg::inverse_log_det(self.block.as_ref(), &mut self.inv, &mut self.pivots);
    }
}

/// Busy-waits a little, then yields the thread.
struct Backoff(u32);

impl Backoff {
    fn wait(&mut self) {
        if self.0 < 64 {
            self.0 += 1;
            std::hint::spin_loop();
        } else {
            std::thread::yield_now();
        }
    }
}

impl Helper {
    fn lock(&self) -> MutexGuard<'_, Slot> {
        // Nothing panics while holding the lock, and a panic elsewhere propagates through
        // rayon's join anyway.
        self.slot.lock().unwrap_or_else(|p| p.into_inner())
    }

    fn put(&self, slot: &mut Slot, to: Slot) {
        self.state.store(to.state(), AtomicOrdering::Release);
        *slot = to;
    }

    /// `ln |det|` of both blocks (None: singular), with their inverses in `invs`; `pivots`
    /// are the two inversions' scratch.
    fn invert_pair(
        &self,
        blocks: &mut [Mat],
        invs: &mut [Vec<f64>],
        pivots: &mut [Vec<usize>; 2],
    ) -> [Option<f64>; 2] {
        let job = Job {
            block: std::mem::replace(&mut blocks[1], Mat::new()),
            inv: std::mem::take(&mut invs[1]),
            pivots: std::mem::take(&mut pivots[1]),
            log_det: None,
        };
        self.put(&mut self.lock(), Slot::Posted(job));
        let first =
            crate::linalg::inverse_log_det(blocks[0].as_ref(), &mut invs[0], &mut pivots[0]);
        let mut backoff = Backoff(0);
        let job = loop {
            let mut slot = self.lock();
            match std::mem::take(&mut *slot) {
                Slot::Posted(mut job) => {
                    self.put(&mut slot, Slot::Empty);
                    drop(slot);
                    job.run();
                    break job;
                }
                Slot::Done(job) => {
                    self.put(&mut slot, Slot::Empty);
                    break job;
                }
                taken => {
                    // Once posted, the slot only moves to Taken (the helper) or back to Empty (here).
                    debug_assert!(matches!(taken, Slot::Taken));
                    *slot = taken;
                    drop(slot);
                    while self.state.load(AtomicOrdering::Acquire) == TAKEN {
                        backoff.wait();
                    }
                }
            }
        };
        blocks[1] = job.block;
        invs[1] = job.inv;
        pivots[1] = job.pivots;
        [first, job.log_det]
    }

    /// The helper's side: inverts what is posted, until [`Helper::stop`]. Returns how many
    /// blocks it inverted.
    fn serve(&self) -> usize {
        let mut backoff = Backoff(0);
        let mut served = 0;
        loop {
            match self.state.load(AtomicOrdering::Acquire) {
                POSTED => {
                    let mut slot = self.lock();
                    let mut job = match std::mem::take(&mut *slot) {
                        Slot::Posted(job) => job,
                        other => {
                            // Taken back by the iteration in the meantime.
                            *slot = other;
                            continue;
                        }
                    };
                    self.put(&mut slot, Slot::Taken);
                    drop(slot);
                    job.run();
                    self.put(&mut self.lock(), Slot::Done(job));
                    served += 1;
                    backoff = Backoff(0);
                }
                STOP => return served,
                _ => backoff.wait(),
            }
        }
    }

    fn stop(&self) {
        self.put(&mut self.lock(), Slot::Stop);
    }
}

/// [`newton`], the second of two blocks inverted by `helper` when there is one.
fn newton_with(
    mut blocks: Vec<Mat>,
    partner: &[usize],
    max_iter: usize,
    helper: Option<&Helper>,
) -> Result<(Vec<Mat>, usize), SignFailure> {
    let n: usize = blocks.iter().map(|b| b.nrows()).sum();
    let mut steps = 0;
    let mut next: Vec<Mat> = blocks
        .iter()
        .map(|b| Mat::zeros(b.nrows(), b.ncols()))
        .collect();
    let mut scaling = true;
    let mut converged_once = false;
    let mut previous_step = f64::INFINITY;
    let mut invs = vec![Vec::new(); blocks.len()];
    let mut pivots = [Vec::new(), Vec::new()];
    for _ in 0..max_iter {
        // ln |det Z| is the sum over the blocks (a block permutation changes only the sign).
        let mut log_det = 0.0;
        if let Some(h) = helper {
            for d in h.invert_pair(&mut blocks, &mut invs, &mut pivots) {
                log_det += d.ok_or(SignFailure::Singular)?;
            }
        } else {
            for (b, inv) in blocks.iter().zip(&mut invs) {
                let d = crate::linalg::inverse_log_det(b.as_ref(), inv, &mut pivots[0]);
                log_det += d.ok_or(SignFailure::Singular)?;
            }
        }
        let c = if scaling {
            (log_det / n as f64).exp()
        } else {
            1.0
        };
        // The update, its step and its norm in one pass over contiguous columns: this loop
        // and the norms were as costly as the LU inverse on the 88 x 88 Hamiltonians.
        let (mut step2, mut next2) = (0.0f64, 0.0f64);
        for (k, (ak, next)) in blocks.iter().zip(&mut next).enumerate() {
            let (m, inv) = (ak.nrows(), &invs[partner[k]]);
            for j in 0..ak.ncols() {
                let (a, x, y) = (
                    ak.col_as_slice(j),
                    &inv[j * m..(j + 1) * m],
                    next.col_as_slice_mut(j),
                );
                for i in 0..m {
                    let v = 0.5 * (a[i] / c + c * x[i]);
                    let d = v - a[i];
                    step2 += d * d;
                    next2 += v * v;
                    y[i] = v;
                }
            }
        }
        let in_range = |s: f64| s.is_finite() && (1e-300..=1e300).contains(&s);
        let (step, norm2) = if in_range(step2) && in_range(next2) {
            ((step2 / next2).sqrt(), next2)
        } else {
            let norm = fro_blocks(next.iter().map(|b| fro(b.as_ref())));
            let diff = fro_blocks(next.iter().zip(&blocks).map(|(x, y)| fro((x - y).as_ref())));
            (diff / norm.max(f64::MIN_POSITIVE), norm * norm)
        };
        steps += 1;
        std::mem::swap(&mut blocks, &mut next);
        if step < SCALING_OFF {
            scaling = false;
        }
        if converged_once {
            return Ok((blocks, steps));
        }
        if !scaling && step < STAGNATION_TOL && step > 0.5 * previous_step {
            return Ok((blocks, steps));
        }
        previous_step = step;
        if step < STEP_TOL {
            // Newton's error recursion `E_{k+1} = X_k^{-1} E_k^2 / 2` with `|X_k^{-1}| ~ |S|`
            // puts the new iterate within `step^2 |S|_F^2 / 2` (relative) of the limit: when
            // that is below rounding the extra step would change nothing.
            if 0.5 * step * step * norm2 < f64::EPSILON {
                return Ok((blocks, steps));
            }
            converged_once = true;
        }
    }
    // Convergence seen on the very last step is accepted without its extra step: the iterate
    // is already within STEP_TOL of its limit.
    if converged_once {
        Ok((blocks, steps))
    } else {
        Err(SignFailure::NoConvergence)
    }
}

/// The Frobenius norm of a matrix from its blocks' norms, without overflow. One block gives
/// its own norm exactly (`hypot(0, x) = |x|`), so the dense path rounds as before.
fn fro_blocks(norms: impl Iterator<Item = f64>) -> f64 {
    norms.fold(0.0, f64::hypot)
}

/// Singular values of the spectral projector above this count as its rank (a projector's
/// singular values are 0 or >= 1).
const PROJECTOR_RANK_TOL: f64 = 1e-8;

/// The stable part `{W_s A V_s, W_s B, C V_s}` of a system with no pole in `[-shift, 0]`, from
/// the spectral projector `P = (I - sign(A + shift I)) / 2` onto the stable invariant subspace:
/// `V_s` an orthonormal basis of its range, `W_s = V_s^T P`. Why a shift: marginal poles at 0
/// must count as unstable here (their Hankel singular values are infinite), and the sign of a
/// matrix with eigenvalues on the axis does not exist.
pub fn stable_part(sys: &StateSpace, shift: f64) -> Result<StateSpace, LtiError> {
    let n = sys.n();
    let shifted = Mat::from_fn(n, n, |i, j| {
        sys.a[(i, j)] + if i == j { shift } else { 0.0 }
    });
    let s = sign(shifted.as_ref())
        .map_err(|e| match e {
            SignFailure::Singular => LtiError::SingularMatrix {
                what: "stable part: a sign-function iterate of A + shift I (a pole at -shift?)"
                    .to_string(),
            },
            SignFailure::NoConvergence => LtiError::NoConvergence {
                what: format!(
                    "stable part: the sign iteration of A + shift I ({MAX_ITER} steps; poles near -shift?)"
                ),
            },
        })?
        .value;
    let p = Mat::from_fn(n, n, |i, j| {
        0.5 * (if i == j { 1.0 } else { 0.0 } - s[(i, j)])
    });
    let svd = p.thin_svd().map_err(|_| LtiError::NoConvergence {
        what: "SVD of the spectral projector".to_string(),
    })?;
    let sv = svd.S().column_vector();
    let k = (0..sv.nrows())
        .filter(|&i| sv[i] > PROJECTOR_RANK_TOL)
        .count();
    let vs = svd.U().subcols(0, k).to_owned();
    let ws = vs.transpose() * &p;
    StateSpace::new(&ws * &sys.a * &vs, &ws * &sys.b, &sys.c * &vs)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::{from_rows, max_abs};
    use faer::linalg::solvers::DenseSolveCore;

    #[test]
    fn sign_of_a_diagonalisable_matrix_is_v_sign_lambda_v_inverse() {
        let v = from_rows(&[
            &[1.0, 0.3, -0.2, 0.1],
            &[0.2, 1.0, 0.4, 0.0],
            &[-0.1, 0.5, 1.0, 0.3],
            &[0.0, 0.2, -0.3, 1.0],
        ]);
        let vinv = v.partial_piv_lu().inverse();
        let lambda = [-3.0, -0.5, 0.7, 20.0];
        let diag = |f: &dyn Fn(f64) -> f64| {
            Mat::from_fn(4, 4, |i, j| if i == j { f(lambda[i]) } else { 0.0 })
        };
        let a = &v * diag(&|l| l) * &vinv;
        let expect = &v * diag(&f64::signum) * &vinv;
        let s = sign(a.as_ref()).unwrap();
        let err = max_abs((&s.value - &expect).as_ref());
        assert!(err < 1e-13, "{err:e}");
        // Quadratic convergence: a handful of steps.
        assert!((3..20).contains(&s.steps), "{}", s.steps);
    }

    #[test]
    fn eigenvalues_on_the_axis_are_reported() {
        // A zero eigenvalue makes the first iterate singular.
        let singular = from_rows(&[&[0.0, 1.0], &[0.0, -1.0]]);
        assert_eq!(sign(singular.as_ref()).unwrap_err(), SignFailure::Singular);
        // +-i: the first step maps both eigenvalues to 0 exactly.
        let rotation = from_rows(&[&[0.0, 1.0], &[-1.0, 0.0]]);
        assert_eq!(sign(rotation.as_ref()).unwrap_err(), SignFailure::Singular);
        // Eigenvalues spread over sixteen decades, one of them 1e-8 from the axis: determinant
        // scaling cannot equalise three magnitudes at once, so three steps are too few.
        let near_axis = from_rows(&[&[1e-8, 1.0, 0.0], &[0.0, 1.0, 1.0], &[0.0, 0.0, 1e8]]);
        assert_eq!(
            sign_within(near_axis.as_ref(), 3).unwrap_err(),
            SignFailure::NoConvergence
        );
        assert!(sign(near_axis.as_ref()).is_ok());
    }

    /// `[[0, X], [Y, 0]]` with its rows and columns permuted: `X Y` has positive eigenvalues,
    /// so the eigenvalues of the whole are real, in `+-` pairs.
    fn permuted_two_block(h: usize, seed: u64) -> (Mat, Vec<usize>) {
        let mut next = crate::lti::util::uniform_stream(seed);
        let x = Mat::from_fn(
            h,
            h,
            |i, j| if i == j { 3.0 + i as f64 } else { 0.5 * next() },
        );
        let g = Mat::from_fn(h, h, |_, _| next() - 0.5);
        let y = &g * g.transpose() + Mat::identity(h, h);
        let mut perm: Vec<usize> = (0..2 * h).collect();
        for i in (1..2 * h).rev() {
            perm.swap(i, (next() * (i + 1) as f64) as usize % (i + 1));
        }
        let z = Mat::from_fn(2 * h, 2 * h, |i, j| match (i < h, j < h) {
            (true, false) => x[(i, j - h)],
            (false, true) => y[(i - h, j)],
            _ => 0.0,
        });
        (
            Mat::from_fn(2 * h, 2 * h, |i, j| z[(perm[i], perm[j])]),
            perm,
        )
    }

    /// With a second thread a helper inverts the second block beside the first: the same
    /// iterates, bit for bit, as on one thread, whether the helper takes part in every step, in
    /// some (the other thread busy at first) or in none.
    #[test]
    fn the_helper_changes_no_bit_of_the_two_block_iteration() {
        let pools = [1, 2].map(|t| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build()
                .unwrap()
        });
        let (z, _) = permuted_two_block(40, 5);
        let one = pools[0].install(|| sign(z.as_ref()).unwrap());
        assert_eq!(one.helped, 0);
        let mut helped = 0;
        for k in 0..30 {
            let two = pools[1]
                .install(|| {
                    if k % 3 == 0 {
                        // The other thread busy for the first steps.
                        let busy = || std::thread::sleep(std::time::Duration::from_micros(300));
                        rayon::join(busy, || sign(z.as_ref())).1
                    } else {
                        sign(z.as_ref())
                    }
                })
                .unwrap();
            assert_eq!(two.steps, one.steps);
            assert!(two.helped <= two.steps);
            let diff = max_abs((&two.value - &one.value).as_ref());
            assert_eq!(
                diff, 0.0,
                "run {k}: helped in {} of {} steps",
                two.helped, two.steps
            );
            helped += two.helped;
        }
        assert!(helped > 0, "the helper never took part");
    }

    /// A singular block is an error, whichever thread inverts it.
    #[test]
    fn a_singular_block_stops_the_helped_iteration() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let h = 6;
        for singular in [0, 1] {
            let mut next = crate::lti::util::uniform_stream(9);
            let x = Mat::from_fn(h, h, |i, j| {
                if singular == 0 && j == 2 {
                    0.0
                } else {
                    next() + if i == j { 2.0 } else { 0.0 }
                }
            });
            let y = Mat::from_fn(h, h, |i, j| {
                if singular == 1 && i == 3 {
                    0.0
                } else {
                    next() + if i == j { 2.0 } else { 0.0 }
                }
            });
            let z = Mat::from_fn(2 * h, 2 * h, |i, j| match (i < h, j < h) {
                (true, false) => x[(i, j - h)],
                (false, true) => y[(i - h, j)],
                _ => 0.0,
            });
            assert!(Bipartition::of(z.as_ref()).is_some());
            let e = pool.install(|| sign(z.as_ref())).unwrap_err();
            assert_eq!(e, SignFailure::Singular, "block {singular} singular");
        }
    }

    #[test]
    fn the_two_block_iteration_is_the_dense_one() {
        let h = 9;
        let (z, perm) = permuted_two_block(h, 3);
        let split = Bipartition::of(z.as_ref()).expect("two blocks");
        // The classes are the permuted images of the two halves.
        let mut first: Vec<usize> = (0..2 * h).filter(|&i| perm[i] < h).collect();
        let mut second: Vec<usize> = (0..2 * h).filter(|&i| perm[i] >= h).collect();
        if !first.contains(&split.first[0]) {
            std::mem::swap(&mut first, &mut second);
        }
        assert_eq!(split, Bipartition { first, second });
        let fast = sign(z.as_ref()).unwrap();
        let (mut dense, dense_steps, _) = newton(vec![z.clone()], &[0], MAX_ITER).unwrap();
        let dense = dense.pop().unwrap();
        let err = max_abs((&fast.value - &dense).as_ref()) / max_abs(dense.as_ref());
        assert!(err < 1e-13, "{err:e}");
        assert_eq!(fast.steps, dense_steps);
        // A sign: S^2 = I, commuting with Z, and zero wherever Z's pattern says so.
        let n = 2 * h;
        let s = &fast.value;
        assert!(max_abs((s * s - Mat::identity(n, n)).as_ref()) < 1e-12);
        assert!(max_abs((s * &z - &z * s).as_ref()) < 1e-11 * max_abs(z.as_ref()));
        let split = Bipartition::of(z.as_ref()).unwrap();
        for &i in &split.first {
            for &j in &split.first {
                assert_eq!(s[(i, j)], 0.0);
            }
        }
    }

    #[test]
    fn only_a_balanced_two_colouring_takes_the_two_block_path() {
        // A nonzero diagonal entry, an odd cycle, and unequal classes (a star).
        let (mut diag, _) = permuted_two_block(4, 5);
        diag[(2, 2)] = 1e-300;
        let cycle = from_rows(&[&[0.0, 1.0, 0.0], &[0.0, 0.0, 1.0], &[1.0, 0.0, 0.0]]);
        let star = from_rows(&[&[0.0, 1.0, 1.0], &[1.0, 0.0, 0.0], &[1.0, 0.0, 0.0]]);
        for m in [&diag, &cycle, &star] {
            assert_eq!(Bipartition::of(m.as_ref()), None);
        }
        // The star is singular: the dense iteration says so.
        assert_eq!(sign(star.as_ref()).unwrap_err(), SignFailure::Singular);
        // Two components, each balanced: one split for both.
        let two = from_rows(&[
            &[0.0, 2.0, 0.0, 0.0],
            &[1.0, 0.0, 0.0, 0.0],
            &[0.0, 0.0, 0.0, -3.0],
            &[0.0, 0.0, -1.0, 0.0],
        ]);
        let split = Bipartition::of(two.as_ref()).unwrap();
        assert_eq!((split.first.len(), split.second.len()), (2, 2));
        let s = sign(two.as_ref()).unwrap().value;
        // Eigenvalues +-sqrt(2) and +-sqrt(3): sign = A / sqrt(A^2) block by block.
        let expect = from_rows(&[
            &[0.0, 2.0 / 2f64.sqrt(), 0.0, 0.0],
            &[1.0 / 2f64.sqrt(), 0.0, 0.0, 0.0],
            &[0.0, 0.0, 0.0, -3.0 / 3f64.sqrt()],
            &[0.0, 0.0, -1.0 / 3f64.sqrt(), 0.0],
        ]);
        assert!(max_abs((&s - &expect).as_ref()) < 1e-14);
    }

    #[test]
    fn an_undamped_mechanical_hamiltonian_has_two_blocks_and_a_damped_one_not() {
        // A = [[0, I], [K, D]], B = [0; Bv], Q = diag: H = [[A, -B B^T], [-Q, -A^T]].
        let h = 3;
        let n = 2 * h;
        let mut next = crate::lti::util::uniform_stream(11);
        let k = Mat::from_fn(h, h, |_, _| next() - 0.5);
        let bv = Mat::from_fn(h, 2, |_, _| next());
        let hamiltonian = |damping: f64| {
            let a = Mat::from_fn(n, n, |i, j| match (i < h, j < h) {
                (true, false) => (i + h == j) as u8 as f64,
                (false, true) => k[(i - h, j)],
                (false, false) => damping * (i == j) as u8 as f64,
                _ => 0.0,
            });
            let b = Mat::from_fn(n, 2, |i, j| if i < h { 0.0 } else { bv[(i - h, j)] });
            let g = &b * b.transpose();
            Mat::from_fn(2 * n, 2 * n, |i, j| match (i < n, j < n) {
                (true, true) => a[(i, j)],
                (true, false) => -g[(i, j - n)],
                (false, true) => -((i - n == j) as u8 as f64) * (1.0 + j as f64),
                (false, false) => -a[(j - n, i - n)],
            })
        };
        assert!(Bipartition::of(hamiltonian(0.0).as_ref()).is_some());
        assert!(Bipartition::of(hamiltonian(-0.1).as_ref()).is_none());
    }

    #[test]
    fn block_norms_combine_without_overflow_and_one_block_is_exact() {
        for x in [3.0, 1e300, 7.3e-310] {
            assert_eq!(fro_blocks([x].into_iter()).to_bits(), f64::to_bits(x));
        }
        assert_eq!(fro_blocks([3.0, 4.0].into_iter()), 5.0);
        let big = fro_blocks([1e300, 1e300].into_iter());
        assert!((big / 1e300 - 2f64.sqrt()).abs() < 1e-15, "{big:e}");
    }

    #[test]
    fn stable_part_keeps_exactly_the_stable_modes() {
        // Modal blocks -1, -2 (stable), 0 (marginal), 3 (unstable), mixed by a similarity.
        let d = from_rows(&[
            &[-1.0, 0.0, 0.0, 0.0],
            &[0.0, -2.0, 0.0, 0.0],
            &[0.0, 0.0, 0.0, 0.0],
            &[0.0, 0.0, 0.0, 3.0],
        ]);
        let t = from_rows(&[
            &[1.0, 0.2, 0.0, 0.1],
            &[0.0, 1.0, 0.3, 0.0],
            &[0.1, 0.0, 1.0, 0.2],
            &[0.0, 0.4, 0.0, 1.0],
        ]);
        let tinv = t.partial_piv_lu().inverse();
        let b = from_rows(&[&[1.0], &[0.5], &[-1.0], &[2.0]]);
        let c = Mat::identity(4, 4);
        let sys = StateSpace::new(&t * &d * &tinv, &t * &b, c.clone()).unwrap();
        let part = stable_part(&sys, 0.5).unwrap();
        assert_eq!(part.n(), 2);
        let mut ev: Vec<f64> = crate::lti::eigvals(part.a.as_ref())
            .unwrap()
            .iter()
            .map(|p| p.re)
            .collect();
        ev.sort_by(f64::total_cmp);
        assert!(
            (ev[0] + 2.0).abs() < 1e-10 && (ev[1] + 1.0).abs() < 1e-10,
            "{ev:?}"
        );
        // Same HSVs as the stable modal subsystem written down directly.
        let vs = Mat::from_fn(4, 2, |i, j| t[(i, j)]);
        let ws = Mat::from_fn(2, 4, |i, j| tinv[(i, j)]);
        let direct = StateSpace::new(
            Mat::from_fn(2, 2, |i, j| d[(i, j)]),
            &ws * &t * &b,
            &c * &vs,
        )
        .unwrap();
        let (h1, h2) = (
            crate::lti::hsvd(&part).unwrap(),
            crate::lti::hsvd(&direct).unwrap(),
        );
        for (x, y) in h1.iter().zip(&h2) {
            assert!((x - y).abs() < 1e-9 * h2[0], "{h1:?} vs {h2:?}");
        }
        // A pole exactly at -shift makes A + shift I singular.
        let at_shift = StateSpace::new(
            from_rows(&[&[-1.0, 0.0], &[0.0, 2.0]]),
            from_rows(&[&[1.0], &[1.0]]),
            Mat::identity(2, 2),
        )
        .unwrap();
        assert!(matches!(
            stable_part(&at_shift, 1.0),
            Err(LtiError::SingularMatrix { .. })
        ));
    }
}
