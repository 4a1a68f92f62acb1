//! The one conversion layer between faer (dense factorisations, large products) and nalgebra
//! (small fixed-size geometry), plus the handful of helpers every module needs.

use nalgebra::DMatrix;

/// The dense matrix type of the project's linear algebra.
pub type Mat = faer::Mat<f64>;
/// Complex scalar used for poles.
pub type C64 = faer::c64;

/// Defines `fn $name(args) -> ret` running the `#[inline(always)]` function `$any` (same
/// signature) compiled for AVX2 when the CPU has it, and as the baseline x86-64 build
/// otherwise. Both builds round alike, bit for bit: Rust neither contracts `a - b * c` into an
/// FMA nor reorders a sum, so the wider build only runs the same operations more lanes at a
/// time (each use has a test comparing the two).
///
/// The wider build is also immune to a stall that cost more than lanes. Some of faer's products
/// (one with a 4-wide operand, and those inside its SVD with vectors) run private-gemm-x86's
/// AVX-512 assembly, which has no `vzeroupper`, and baseline (legacy SSE) code run after them
/// with the upper register halves dirty was 3-5x slower on the project's Zen 4 VM (the same
/// instructions; `cargo run --release --example simd_state` measures it). A VEX-encoded
/// function does not wait on the upper halves, and LLVM clears them when it returns.
///
/// `avx2_dispatch! { fma: ... }` also enables (and checks for) FMA, for kernels whose
/// `f64::mul_add` must be one instruction. Rust never contracts a separate multiply and add, so
/// FMA changes nothing else.
macro_rules! avx2_dispatch {
    (fma: $(#[$attr:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? => $any:ident;) => {
        $crate::linalg::avx2_dispatch! {
            @features "avx2,fma", ["avx2", "fma"];
            $(#[$attr])* $vis fn $name($($arg: $ty),*) $(-> $ret)? => $any;
        }
    };
    (@features $enable:literal, [$($detect:tt),+]; $(#[$attr:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? => $any:ident;) => {
        $(#[$attr])*
        $vis fn $name($($arg: $ty),*) $(-> $ret)? {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = $enable)]
                fn wide($($arg: $ty),*) $(-> $ret)? {
                    $any($($arg),*)
                }
                if $(std::is_x86_feature_detected!($detect))&&+ {
                    // SAFETY: the CPU has these features, checked just above.
                    return unsafe { wide($($arg),*) };
                }
            }
            $any($($arg),*)
        }
    };
    ($(#[$attr:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? => $any:ident;) => {
        $crate::linalg::avx2_dispatch! {
            @features "avx2", ["avx2"];
            $(#[$attr])* $vis fn $name($($arg: $ty),*) $(-> $ret)? => $any;
        }
    };
}
pub(crate) use avx2_dispatch;

/// nalgebra -> faer.
pub fn from_na(m: &DMatrix<f64>) -> Mat {
    Mat::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)])
}

/// faer -> nalgebra.
pub fn to_na(m: faer::MatRef<'_, f64>) -> DMatrix<f64> {
    DMatrix::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)])
}

/// A matrix from row slices (all rows must have the same length).
pub fn from_rows(rows: &[&[f64]]) -> Mat {
    let ncols = rows.first().map_or(0, |r| r.len());
    assert!(rows.iter().all(|r| r.len() == ncols), "ragged rows");
    Mat::from_fn(rows.len(), ncols, |i, j| rows[i][j])
}

/// Largest absolute entry (0 for an empty matrix).
pub fn max_abs(m: faer::MatRef<'_, f64>) -> f64 {
    let mut v: f64 = 0.0;
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            v = v.max(m[(i, j)].abs());
        }
    }
    v
}

/// The inverse from a partial-pivoting LU, as `LU \ I`. faer's own `inverse()` forms the
/// triangular inverses explicitly; at the sizes the sign iterations use (44..100, their hot
/// path) solving against the identity takes about half the time.
pub fn lu_inverse(lu: &faer::linalg::solvers::PartialPivLu<f64>) -> Mat {
    use faer::linalg::solvers::Solve;
    let n = lu.U().nrows();
    lu.solve(Mat::identity(n, n))
}

avx2_dispatch! {
    /// Solves `A x = b` in place for a small dense square `A` (column-major, `n x n`, overwritten
    /// by its LU factors) by Gaussian elimination with partial pivoting. For the simulator's
    /// 40 x 40 implicit step, where faer's recursive blocked LU spends more time in its set-up
    /// than in the 21 000 multiply-adds: here the inner loop is one contiguous axpy. Returns
    /// `false` when a pivot is exactly zero or the result is not finite.
    pub fn lu_solve_in_place(a: &mut [f64], n: usize, b: &mut [f64]) -> bool => lu_solve_any;
}

#[inline(always)]
fn lu_solve_any(a: &mut [f64], n: usize, b: &mut [f64]) -> bool {
    assert_eq!(a.len(), n * n, "lu_solve_in_place: a is not n x n");
    assert_eq!(b.len(), n, "lu_solve_in_place: b has not n entries");
    for k in 0..n {
        let Some(p) = pivot_row(&a[k * n..(k + 1) * n], k) else {
            return false;
        };
        if p != k {
            for j in 0..n {
                a.swap(j * n + k, j * n + p);
            }
            b.swap(k, p);
        }
        let pivot = a[k * n + k];
        for i in k + 1..n {
            a[k * n + i] /= pivot;
        }
        let (left, right) = a.split_at_mut((k + 1) * n);
        let l = &left[k * n + k + 1..k * n + n];
        for j in 0..n - k - 1 {
            let cj = &mut right[j * n..(j + 1) * n];
            let u = cj[k];
            if u != 0.0 {
                for (x, &li) in cj[k + 1..].iter_mut().zip(l) {
                    *x -= li * u;
                }
            }
        }
        let bk = b[k];
        for (x, &li) in b[k + 1..].iter_mut().zip(l) {
            *x -= li * bk;
        }
    }
    for k in (0..n).rev() {
        b[k] /= a[k * n + k];
        let bk = b[k];
        for i in 0..k {
            b[i] -= a[k * n + i] * bk;
        }
    }
    b.iter().all(|x| x.is_finite())
}

/// From this order on [`inverse_log_det`] inverts by [`inverse_in_place`], below it by faer's
/// LU. Measured on the 2-core VM (one inversion, fastest of five, faer time / own
/// time): 1.0-1.1 at n = 24..28, 0.75-0.89 for n = 32..56 (faer's small-matrix kernels win
/// there), 1.15-1.4 at 58..64, 1.5 at 88 and 104 (the FBR Hamiltonians of humanoid34 and TALOS).
/// Whole MSR runs: Table I at 1e-9 50.0 -> 45.7 ms, TALOS 7.1 -> 6.9 ms.
const OWN_INVERSE_FROM: usize = 58;

/// The inverse of a square `a` into `inv` (column-major `n x n`) and `ln |det a|`, by faer's LU
/// or [`inverse_in_place`], whichever is faster at this order (the sign iteration's one
/// inversion per step). `pivots` is scratch. `None` when `a` is singular or the inverse is not
/// finite.
pub fn inverse_log_det(
    a: faer::MatRef<'_, f64>,
    inv: &mut Vec<f64>,
    pivots: &mut Vec<usize>,
) -> Option<f64> {
    let n = a.nrows();
    assert_eq!(a.ncols(), n, "inverse_log_det: a is not square");
    inv.clear();
    if n >= OWN_INVERSE_FROM {
        for j in 0..n {
            inv.extend(a.col(j).iter());
        }
        return inverse_in_place(inv, n, pivots);
    }
    let lu = a.partial_piv_lu();
    let u = lu.U();
    let log_det: f64 = (0..n).map(|i| u[(i, i)].abs().ln()).sum();
    if !log_det.is_finite() {
        return None;
    }
    let x = lu_inverse(&lu);
    for j in 0..n {
        inv.extend_from_slice(x.col_as_slice(j));
    }
    inv.iter().all(|v| v.is_finite()).then_some(log_det)
}

/// Partial pivoting: the row at or below `k` with the largest `|col[i]|` (the first of equal
/// ones), or `None` when that entry is exactly zero.
#[inline(always)]
fn pivot_row(col: &[f64], k: usize) -> Option<usize> {
    let mut p = k;
    for i in k + 1..col.len() {
        if col[i].abs() > col[p].abs() {
            p = i;
        }
    }
    (col[p] != 0.0).then_some(p)
}

avx2_dispatch! {
    /// Inverts a small dense square matrix in place (column-major `n x n`) and returns
    /// `ln |det A|`: LU with partial pivoting, then LAPACK `getri`'s two steps (invert `U`, solve
    /// `X L = U^-1`, undo the row interchanges as column interchanges), `2 n^3` flops in all, each
    /// inner loop a contiguous column axpy. Why not faer: below about 64 states its recursive
    /// blocked LU and the solve against the identity (`8/3 n^3` flops) cost several times the
    /// arithmetic in set-up; the sign iterations of MSR's reduced Riccati equations invert
    /// thousands of 28 x 28 to 60 x 60 Hamiltonians. `pivots` is scratch (resized to `n`).
    /// Returns `None` when a pivot is exactly zero or the inverse is not finite.
    pub fn inverse_in_place(a: &mut [f64], n: usize, pivots: &mut Vec<usize>) -> Option<f64>
        => inverse_in_place_any;
}

#[inline(always)]
fn inverse_in_place_any(a: &mut [f64], n: usize, pivots: &mut Vec<usize>) -> Option<f64> {
    assert_eq!(a.len(), n * n, "inverse_in_place: a is not n x n");
    pivots.clear();
    pivots.resize(n, 0);
    let mut log_det = 0.0;
    // A = P L U, L unit lower and U upper stored in place.
    for k in 0..n {
        let p = pivot_row(&a[k * n..(k + 1) * n], k)?;
        pivots[k] = p;
        if p != k {
            for j in 0..n {
                a.swap(j * n + k, j * n + p);
            }
        }
        let pivot = a[k * n + k];
        log_det += pivot.abs().ln();
        let inv_pivot = 1.0 / pivot;
        for x in &mut a[k * n + k + 1..(k + 1) * n] {
            *x *= inv_pivot;
        }
        let (left, right) = a.split_at_mut((k + 1) * n);
        let l = &left[k * n + k + 1..(k + 1) * n];
        for cj in right.chunks_exact_mut(n) {
            let u = cj[k];
            if u != 0.0 {
                for (x, &li) in cj[k + 1..].iter_mut().zip(l) {
                    *x -= li * u;
                }
            }
        }
    }
    // U^-1 in place, column by column (LAPACK dtrti2): column j of U^-1 is
    // -U^-1[0..j, 0..j] U[0..j, j] / U[j, j], the leading block being already inverted.
    for j in 0..n {
        let (left, right) = a.split_at_mut(j * n);
        let cj = &mut right[..n];
        cj[j] = 1.0 / cj[j];
        let ajj = -cj[j];
        for k in 0..j {
            let t = cj[k];
            if t != 0.0 {
                let ck = &left[k * n..k * n + k + 1];
                for (x, &v) in cj[..k].iter_mut().zip(ck) {
                    *x += t * v;
                }
                cj[k] = t * ck[k];
            }
        }
        for x in &mut cj[..j] {
            *x *= ajj;
        }
    }
    // X L = U^-1, from the last column back (LAPACK dgetri): column j of X is column j of U^-1
    // minus the later columns of X weighted by L's column j below the diagonal.
    let mut l = vec![0.0; n];
    for j in (0..n).rev() {
        let (left, right) = a.split_at_mut((j + 1) * n);
        let cj = &mut left[j * n..];
        for i in j + 1..n {
            l[i] = cj[i];
            cj[i] = 0.0;
        }
        for (k, ck) in right.chunks_exact(n).enumerate() {
            let w = l[j + 1 + k];
            if w != 0.0 {
                for (x, &v) in cj.iter_mut().zip(ck) {
                    *x -= w * v;
                }
            }
        }
    }
    for j in (0..n).rev() {
        let p = pivots[j];
        if p != j {
            for i in 0..n {
                a.swap(j * n + i, p * n + i);
            }
        }
    }
    a.iter().all(|x| x.is_finite()).then_some(log_det)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_between_faer_and_nalgebra() {
        let a = from_rows(&[&[1.0, 2.0, 3.0], &[4.0, 5.0, 6.0]]);
        let n = to_na(a.as_ref());
        assert_eq!(n[(1, 2)], 6.0);
        let b = from_na(&n);
        assert_eq!(max_abs((&a - &b).as_ref()), 0.0);
    }

    #[test]
    fn lu_inverse_is_the_inverse() {
        let a = from_rows(&[&[4.0, 1.0, 0.5], &[2.0, -3.0, 1.0], &[0.0, 1.0, 2.0]]);
        let inv = lu_inverse(&a.partial_piv_lu());
        let e = max_abs((&a * &inv - Mat::identity(3, 3)).as_ref());
        assert!(e < 1e-15, "{e:e}");
    }

    #[test]
    fn in_place_inverse_matches_faer_and_the_determinant() {
        let mut rnd = crate::lti::util::uniform_stream(5);
        for n in [2, 3, 7, 40, 61] {
            let mut a = Mat::from_fn(n, n, |_, _| rnd() - 0.5);
            // A zero leading entry and a row that needs swapping far down.
            a[(0, 0)] = 0.0;
            let mut buf: Vec<f64> = (0..n * n).map(|k| a[(k % n, k / n)]).collect();
            let mut piv = Vec::new();
            let log_det = inverse_in_place(&mut buf, n, &mut piv).unwrap();
            let inv = Mat::from_fn(n, n, |i, j| buf[j * n + i]);
            let lu = a.partial_piv_lu();
            let reference = lu_inverse(&lu);
            let scale = max_abs(reference.as_ref());
            let diff = max_abs((&inv - &reference).as_ref()) / scale;
            assert!(diff < 1e-12, "n = {n}: {diff:e}");
            let residual = max_abs((&a * &inv - Mat::identity(n, n)).as_ref());
            assert!(residual < 1e-12, "n = {n}: {residual:e}");
            let u = lu.U();
            let expect: f64 = (0..n).map(|i| u[(i, i)].abs().ln()).sum();
            assert!(
                (log_det - expect).abs() < 1e-12 * expect.abs().max(1.0),
                "n = {n}"
            );
            // The dispatching form (faer below OWN_INVERSE_FROM, this one from there on) agrees.
            let mut out = Vec::new();
            let d = inverse_log_det(a.as_ref(), &mut out, &mut piv).unwrap();
            assert!(
                (d - expect).abs() < 1e-12 * expect.abs().max(1.0),
                "n = {n}"
            );
            let again = Mat::from_fn(n, n, |i, j| out[j * n + i]);
            assert!(
                max_abs((&again - &reference).as_ref()) / scale < 1e-12,
                "n = {n}"
            );
        }
        let mut singular = vec![1.0, 2.0, 2.0, 4.0];
        assert!(inverse_in_place(&mut singular, 2, &mut Vec::new()).is_none());
    }

    #[test]
    fn small_lu_solve_matches_faer_and_pivots() {
        // A random 40 x 40 system with a zero leading entry (needs the pivot search).
        let n = 40;
        let mut rnd = crate::lti::util::uniform_stream(7);
        let mut a = Mat::from_fn(n, n, |_, _| rnd());
        a[(0, 0)] = 0.0;
        let b = Mat::from_fn(n, 1, |_, _| rnd());
        let mut buf: Vec<f64> = (0..n * n).map(|k| a[(k % n, k / n)]).collect();
        let mut x: Vec<f64> = (0..n).map(|i| b[(i, 0)]).collect();
        assert!(lu_solve_in_place(&mut buf, n, &mut x));
        use faer::linalg::solvers::Solve;
        let reference = a.partial_piv_lu().solve(&b);
        let err = (0..n)
            .map(|i| (x[i] - reference[(i, 0)]).abs())
            .fold(0.0, f64::max);
        let residual = (0..n)
            .map(|i| ((0..n).map(|j| a[(i, j)] * x[j]).sum::<f64>() - b[(i, 0)]).abs())
            .fold(0.0, f64::max);
        assert!(err < 1e-11 && residual < 1e-12, "{err:e} {residual:e}");
        // A singular matrix is reported, not solved.
        let mut zero = vec![0.0; 4];
        let mut y = vec![1.0, 1.0];
        assert!(!lu_solve_in_place(&mut zero, 2, &mut y));
    }

    /// The dispatched inverse and LU solve (AVX2 where the CPU has it) give the baseline
    /// build's results bit for bit, so no result depends on the machine it ran on.
    #[test]
    fn the_dispatched_kernels_round_as_the_baseline_build() {
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let mut rnd = crate::lti::util::uniform_stream(9);
        for n in [3, 17, 40, 104] {
            let a: Vec<f64> = (0..n * n).map(|_| rnd() - 0.5).collect();
            let b: Vec<f64> = (0..n).map(|_| rnd()).collect();
            let (mut a0, mut a1, mut p0, mut p1) = (a.clone(), a.clone(), Vec::new(), Vec::new());
            let d0 = inverse_in_place(&mut a0, n, &mut p0).map(f64::to_bits);
            let d1 = inverse_in_place_any(&mut a1, n, &mut p1).map(f64::to_bits);
            assert!(
                d0.is_some() && d0 == d1 && bits(&a0) == bits(&a1),
                "inverse, n = {n}"
            );
            let (mut a0, mut a1, mut b0, mut b1) = (a.clone(), a, b.clone(), b);
            assert!(lu_solve_in_place(&mut a0, n, &mut b0) && lu_solve_any(&mut a1, n, &mut b1));
            assert!(
                bits(&a0) == bits(&a1) && bits(&b0) == bits(&b1),
                "LU solve, n = {n}"
            );
        }
    }
}
