//! Continuous Lyapunov equations `A X + X A^T + Q = 0` by the Bartels-Stewart method.
//!
//! `A = Z T Z^T` in real Schur form ([`super::schur`]); then `A^T X + X A + Q = 0` becomes
//! `T^T Y + Y T = -Z^T Q Z` with `X = Z Y Z^T`, solved block by block (1 x 1 and 2 x 2 diagonal
//! blocks of `T`, each a Kronecker system of order at most 4, as LAPACK's `dtrsyl`/`dlasy2`
//! and SLICOT's `sb03my`). The other form `A X + X A^T + Q = 0` is the same equation for
//! `A^T = (Z P) (P T^T P) (Z P)^T`, `P` the reversal permutation, which keeps `P T^T P` upper
//! quasi-triangular. [`LyapSolver`] keeps both factorisations, so any number of right-hand
//! sides (both gramians of balanced truncation, Newton-Kleinman steps, the refinement
//! steps) cost two matrix products and an `O(n^3)` triangular sweep each.
//!
//! Why not the sign function any more: it was the method while faer kept its Schur form
//! private; each right-hand side then cost two products per sign step (12-20 steps), four
//! times a Schur solve on TALOS's 52-state gramians. The Hamiltonian of `care` still goes
//! through the sign function ([`super::sign`]), which needs no eigenvalue ordering.

use super::error::LtiError;
use super::schur::{RealSchur, real_schur};
use super::util::{check_shape, check_square, fro, symmetrise};
use crate::linalg::Mat;
use faer::MatRef;

/// One quasi-triangular factor: `M = Z T Z^T` with `T` upper quasi-triangular, and the
/// diagonal blocks of `T` as `(first row, size)`.
#[derive(Debug, Clone)]
struct Factor {
    /// `T` and `T^T`, column-major.
    t: Vec<f64>,
    tt: Vec<f64>,
    z: Mat,
    blocks: Vec<(usize, usize)>,
}

/// A factored Lyapunov operator of a Hurwitz (or anti-Hurwitz) matrix `A`.
#[derive(Debug, Clone)]
pub struct LyapSolver {
    a: Mat,
    /// `A = Z T Z^T`: the equations `A^T X + X A + Q = 0`.
    transposed: Factor,
    /// `A^T = Z' T' Z'^T`: the equations `A X + X A^T + Q = 0`.
    normal: Factor,
    /// -1 when A is Hurwitz, +1 when anti-Hurwitz.
    sign: f64,
}

impl LyapSolver {
    /// The real Schur form of `A`. Errors if `A` has eigenvalues on both sides of (or on) the
    /// imaginary axis.
    pub fn new(a: MatRef<'_, f64>) -> Result<Self, LtiError> {
        check_square("lyap: A", a)?;
        let schur = real_schur(a, true).map_err(|_| LtiError::NoConvergence {
            what: "lyap: the real Schur form of A".to_string(),
        })?;
        Self::from_schur(a.to_owned(), schur)
    }

    /// The solver of a square `a` whose real Schur form (with `Z`) is already known.
    pub(crate) fn from_schur(a: Mat, schur: RealSchur) -> Result<Self, LtiError> {
        let n = a.nrows();
        let (left, right) = schur.values.iter().fold((0usize, 0usize), |(l, r), v| {
            (l + usize::from(v.re < 0.0), r + usize::from(v.re > 0.0))
        });
        let sign = if left == n {
            -1.0
        } else if right == n && n > 0 {
            1.0
        } else {
            let on_axis = n - left - right;
            return Err(LtiError::NotStable {
                detail: format!(
                    "A has {left} eigenvalue(s) left of the imaginary axis, {right} right of it                      and {on_axis} on it; the Lyapunov operator needs all on one side"
                ),
            });
        };
        let mut blocks = Vec::new();
        let mut k = 0;
        while k < n {
            let size = if schur.values[k].im != 0.0 && k + 1 < n {
                2
            } else {
                1
            };
            blocks.push((k, size));
            k += size;
        }
        let t = schur.t;
        let Some(z) = schur.z else {
            return Err(LtiError::InvalidArgument {
                what: "lyap: Schur form".to_string(),
                detail: "Z was not computed".to_string(),
            });
        };
        // P T^T P and Z P: reversed order, so T' is upper quasi-triangular again.
        let col_major = |f: &dyn Fn(usize, usize) -> f64| -> Vec<f64> {
            (0..n * n).map(|k| f(k % n, k / n)).collect()
        };
        let normal = Factor {
            t: col_major(&|i, j| t[(n - 1 - j, n - 1 - i)]),
            tt: col_major(&|i, j| t[(n - 1 - i, n - 1 - j)]),
            z: Mat::from_fn(n, n, |i, j| z[(i, n - 1 - j)]),
            blocks: blocks
                .iter()
                .rev()
                .map(|&(first, size)| (n - first - size, size))
                .collect(),
        };
        Ok(LyapSolver {
            a,
            transposed: Factor {
                t: col_major(&|i, j| t[(i, j)]),
                tt: col_major(&|i, j| t[(j, i)]),
                z,
                blocks,
            },
            normal,
            sign,
        })
    }

    /// Order of `A`.
    pub fn n(&self) -> usize {
        self.a.nrows()
    }

    /// `A`.
    pub fn a(&self) -> MatRef<'_, f64> {
        self.a.as_ref()
    }

    /// True when `A` is Hurwitz (all eigenvalues in the open left half plane).
    pub fn is_hurwitz(&self) -> bool {
        self.sign < 0.0
    }

    /// `X` of `A^T X + X A + Q = 0` (`transposed`) or of `A X + X A^T + Q = 0`; `symmetric`:
    /// Q is symmetric (then only its lower triangle is read, after the transformation).
    fn apply(&self, q: MatRef<'_, f64>, transposed: bool, symmetric: bool) -> Mat {
        let f = if transposed {
            &self.transposed
        } else {
            &self.normal
        };
        let n = self.n();
        let c = f.z.transpose() * q * &f.z;
        let mut y: Vec<f64> = (0..n * n).map(|k| -c[(k % n, k / n)]).collect();
        solve_quasi_triangular(&f.t, &f.tt, n, &f.blocks, &mut y, symmetric);
        let y = faer::MatRef::from_column_major_slice(&y, n, n);
        &f.z * y * f.z.transpose()
    }

    fn solve_imp(&self, q: MatRef<'_, f64>, transposed: bool) -> Result<Mat, LtiError> {
        let n = self.n();
        check_shape("lyap: Q", q, n, n)?;
        let symmetric = nearly_symmetric(q);
        // The residual formula A X + (A X)^T assumes a symmetric X, i.e. a symmetric Q; a
        // non-symmetric Q is solved without refinement.
        let mut x = self.apply(q, transposed, symmetric);
        if symmetric {
            x = self.refine(symmetrise(x.as_ref()), q, transposed);
        }
        if !super::util::all_finite(x.as_ref()) {
            return Err(LtiError::NonFinite {
                what: "Lyapunov solution".to_string(),
            });
        }
        Ok(x)
    }

    /// Iterative refinement of a symmetric solution with the residual in double-double
    /// ([`super::dd`]): `X += E`, `A E + E A^T + R(X) = 0`. Stops when the correction is at
    /// rounding level, and drops a step that does not at least halve the previous correction
    /// (the operator is then too ill-conditioned for refinement to converge, Higham 2002,
    /// sec. 12.1). Why not a residual in double: it is as large as the residual of the
    /// exactly rounded solution, so its correction is noise amplified by the operator's
    /// conditioning (on TALOS's FBR gramians such a step lowered the residual and moved the
    /// Hankel singular values 32-33 by 1.7e-3 relative).
    fn refine(&self, mut x: Mat, q: MatRef<'_, f64>, transposed: bool) -> Mat {
        let mut previous = f64::INFINITY;
        for _ in 0..REFINE_STEPS {
            let r = super::dd::lyap_residual_dd(self.a.as_ref(), x.as_ref(), q, transposed);
            let e = self.apply(r.as_ref(), transposed, true);
            let size = fro(e.as_ref());
            // NaN included: a non-finite correction is no improvement.
            let contracting = size <= 0.5 * previous;
            if !contracting {
                break;
            }
            x = symmetrise((&x + &e).as_ref());
            previous = size;
            if size <= f64::EPSILON * fro(x.as_ref()) {
                break;
            }
        }
        x
    }

    /// `A^T X + X A + Q = 0` without refinement: for callers that correct
    /// the result themselves (Newton-Kleinman steps).
    pub(crate) fn solve_transposed_uncorrected(&self, q: MatRef<'_, f64>) -> Result<Mat, LtiError> {
        check_shape("lyap: Q", q, self.n(), self.n())?;
        let x = self.apply(q, true, nearly_symmetric(q));
        if !super::util::all_finite(x.as_ref()) {
            return Err(LtiError::NonFinite {
                what: "Lyapunov solution".to_string(),
            });
        }
        Ok(x)
    }

    /// `A X + X A^T + Q = 0`.
    pub fn solve(&self, q: MatRef<'_, f64>) -> Result<Mat, LtiError> {
        self.solve_imp(q, false)
    }

    /// `A^T X + X A + Q = 0` (observability gramian form), from the same factorisation.
    pub fn solve_transposed(&self, q: MatRef<'_, f64>) -> Result<Mat, LtiError> {
        self.solve_imp(q, true)
    }
}

/// At most this many refinement steps per solve: with the residual in double-double each step
/// multiplies the error by about `cond u`, so two reach working precision up to `cond ~ 1e8`.
const REFINE_STEPS: usize = 3;

/// Symmetric up to `1e-14` relative (in the Frobenius norm).
fn nearly_symmetric(q: MatRef<'_, f64>) -> bool {
    fro((q - q.transpose()).as_ref()) <= 1e-14 * fro(q)
}

crate::linalg::avx2_dispatch! {
    /// Overwrites `y` (column-major `n x n`, holding `C`) with the solution `Y` of
    /// `T^T Y + Y T = C`, `T` upper quasi-triangular with diagonal blocks `blocks` (`tt = T^T`,
    /// both column-major). Column block `l` of `Y` solves `T^T Y_l + Y_l T_ll = C_l - sum_{j<l}
    /// Y_j T_jl`, a block lower triangular system solved by forward substitution over the row
    /// blocks `k`: `T_kk^T Y_kl + Y_kl T_ll = rhs_k`, then `rhs_i -= T_ki^T Y_kl` below. Both
    /// updates run down contiguous columns (of `Y` and of `T^T`). `symmetric` (a symmetric `C`, so
    /// a symmetric `Y`): only the rows from block `l` down are solved; the rows above are the
    /// transposes of blocks already known, and `C`'s strict upper triangle is not read.
    fn solve_quasi_triangular(
        t: &[f64],
        tt: &[f64],
        n: usize,
        blocks: &[(usize, usize)],
        y: &mut [f64],
        symmetric: bool,
    ) => solve_quasi_triangular_any;
}

#[inline(always)]
fn solve_quasi_triangular_any(
    t: &[f64],
    tt: &[f64],
    n: usize,
    blocks: &[(usize, usize)],
    y: &mut [f64],
    symmetric: bool,
) {
    let smin = (f64::EPSILON * t.iter().fold(0.0f64, |m, v| m.max(v.abs()))).max(f64::MIN_POSITIVE);
    let axpy = |y: &mut [f64], a: f64, x: &[f64]| {
        for (y, x) in y.iter_mut().zip(x) {
            *y -= a * x;
        }
    };
    for (bl, &(cl, q)) in blocks.iter().enumerate() {
        let (first_block, top) = if symmetric { (bl, cl) } else { (0, 0) };
        let (done, rest) = y.split_at_mut(cl * n);
        for b in 0..q {
            let col = &mut rest[b * n..(b + 1) * n];
            let tcol = &t[(cl + b) * n..(cl + b) * n + cl];
            if symmetric {
                // Y[i, l] = Y[l, i] above block l, known from earlier columns; they enter the
                // rows below through T^T's lower part.
                for i in 0..cl {
                    col[i] = done[cl + b + i * n];
                }
                for i in 0..cl {
                    let f = col[i];
                    if f != 0.0 {
                        axpy(&mut col[cl..], f, &tt[i * n + cl..(i + 1) * n]);
                    }
                }
            }
            for (j, &f) in tcol.iter().enumerate() {
                if f != 0.0 {
                    axpy(&mut col[top..], f, &done[j * n + top..(j + 1) * n]);
                }
            }
        }
        for &(rk, p) in &blocks[first_block..] {
            let at = |r: usize, c: usize| t[r + c * n];
            let sol = if p == 1 && q == 1 {
                let d = at(rk, rk) + at(cl, cl);
                let d = if d.abs() < smin { smin.copysign(d) } else { d };
                [rest[rk] / d, 0.0, 0.0, 0.0]
            } else {
                let mut rhs = [0.0; 4];
                for b in 0..q {
                    for a in 0..p {
                        rhs[a + p * b] = rest[rk + a + b * n];
                    }
                }
                solve_block(&at, (rk, p), (cl, q), rhs, smin)
            };
            for b in 0..q {
                let col = &mut rest[b * n..(b + 1) * n];
                for a in 0..p {
                    let f = sol[a + p * b];
                    col[rk + a] = f;
                    if f != 0.0 {
                        let x = &tt[(rk + a) * n + rk + p..(rk + a + 1) * n];
                        axpy(&mut col[rk + p..], f, x);
                    }
                }
            }
        }
    }
}

/// `T_kk^T Y + Y T_ll = R` for blocks of order `p, q <= 2`, in Kronecker form
/// `(I_q (x) T_kk^T + T_ll^T (x) I_p) vec Y = vec R` by Gaussian elimination with complete
/// pivoting. A pivot below `smin = eps max|T|` is replaced by that (LAPACK `dlasy2`'s perturbation):
/// `l_k + l_l = 0`, which a one-sided spectrum rules out, could otherwise divide by zero.
fn solve_block(
    t: &dyn Fn(usize, usize) -> f64,
    (rk, p): (usize, usize),
    (cl, q): (usize, usize),
    rhs: [f64; 4],
    smin: f64,
) -> [f64; 4] {
    let m = p * q;
    let mut k = [[0.0f64; 4]; 4];
    for b in 0..q {
        for a in 0..p {
            let row = a + p * b;
            for c in 0..p {
                k[row][c + p * b] += t(rk + c, rk + a);
            }
            for d in 0..q {
                k[row][a + p * d] += t(cl + d, cl + b);
            }
        }
    }
    let mut x = rhs;
    let mut perm = [0usize, 1, 2, 3];
    for s in 0..m {
        let (mut pi, mut pj, mut best) = (s, s, -1.0);
        for (i, row) in k.iter().enumerate().take(m).skip(s) {
            for (j, v) in row.iter().enumerate().take(m).skip(s) {
                if v.abs() > best {
                    (pi, pj, best) = (i, j, v.abs());
                }
            }
        }
        k.swap(s, pi);
        x.swap(s, pi);
        for row in k.iter_mut() {
            row.swap(s, pj);
        }
        perm.swap(s, pj);
        if k[s][s].abs() < smin {
            k[s][s] = smin;
        }
        let pivot_row = k[s];
        for i in s + 1..m {
            let f = k[i][s] / pivot_row[s];
            for (kij, ksj) in k[i][s..m].iter_mut().zip(&pivot_row[s..m]) {
                *kij -= f * ksj;
            }
            x[i] -= f * x[s];
        }
    }
    for s in (0..m).rev() {
        let mut v = x[s];
        for j in s + 1..m {
            v -= k[s][j] * x[j];
        }
        x[s] = v / k[s][s];
    }
    let mut y = [0.0; 4];
    for s in 0..m {
        y[perm[s]] = x[s];
    }
    y
}

/// Largest order for which [`lyap`] falls back to the Kronecker form when `A` has eigenvalues
/// on both sides of the imaginary axis (an n^2 x n^2 LU).
pub const KRONECKER_MAX_N: usize = 40;

/// Solves `A X + X A^T + Q = 0` (python-control's `lyap(A, Q)`). `A` with all eigenvalues
/// strictly on one side of the imaginary axis (every use here: gramians, Newton steps) goes
/// through the Schur form at any order; a mixed spectrum is solved in Kronecker form
/// `(I (x) A + A (x) I) vec X = -vec Q` up to order [`KRONECKER_MAX_N`]. A unique solution needs
/// `l_i + l_j != 0` for all eigenvalue pairs; otherwise the error says so.
pub fn lyap(a: MatRef<'_, f64>, q: MatRef<'_, f64>) -> Result<Mat, LtiError> {
    match LyapSolver::new(a) {
        Ok(s) => s.solve(q),
        Err(LtiError::NotStable { detail }) if a.nrows() <= KRONECKER_MAX_N => {
            kronecker(a, q).map_err(|e| match e {
                LtiError::SingularMatrix { .. } => LtiError::NotStable {
                    detail: format!(
                        "{detail}; the Kronecker form is singular too (two eigenvalues with l_i + l_j = 0)"
                    ),
                },
                e => e,
            })
        }
        Err(e) => Err(e),
    }
}

fn kronecker(a: MatRef<'_, f64>, q: MatRef<'_, f64>) -> Result<Mat, LtiError> {
    use faer::linalg::solvers::Solve;
    let n = a.nrows();
    check_shape("lyap: Q", q, n, n)?;
    // vec is column-major: X[(i, j)] -> i + n j; (A X)[(i, j)] = sum_k A[i,k] X[k,j],
    // (X A^T)[(i, j)] = sum_k X[i,k] A[j,k].
    let mut k = Mat::zeros(n * n, n * n);
    for j in 0..n {
        for i in 0..n {
            let row = i + n * j;
            for l in 0..n {
                k[(row, l + n * j)] += a[(i, l)];
                k[(row, i + n * l)] += a[(j, l)];
            }
        }
    }
    let lu = k.full_piv_lu();
    let u = lu.U();
    let (mut umax, mut umin) = (0.0f64, f64::INFINITY);
    for i in 0..n * n {
        umax = umax.max(u[(i, i)].abs());
        umin = umin.min(u[(i, i)].abs());
    }
    if umin <= 1e-13 * umax {
        return Err(LtiError::SingularMatrix {
            what: "Kronecker Lyapunov operator".to_string(),
        });
    }
    let rhs = Mat::from_fn(n * n, 1, |r, _| -q[(r % n, r / n)]);
    let v = lu.solve(&rhs);
    let x = Mat::from_fn(n, n, |i, j| v[(i + n * j, 0)]);
    let symmetric = fro((q - q.transpose()).as_ref()) <= 1e-14 * fro(q);
    Ok(if symmetric { symmetrise(x.as_ref()) } else { x })
}

/// Relative residual `|A X + X A^T + Q|_F / (2 |A|_F |X|_F + |Q|_F)`.
pub fn lyap_residual(a: MatRef<'_, f64>, x: MatRef<'_, f64>, q: MatRef<'_, f64>) -> f64 {
    let r = a * x + x * a.transpose() + q;
    fro(r.as_ref()) / (2.0 * fro(a) * fro(x) + fro(q)).max(f64::MIN_POSITIVE)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::from_rows;

    #[test]
    fn scalar_and_closed_form_2x2() {
        // a x + x a + q = 0 -> x = -q / (2a).
        let x = lyap(
            from_rows(&[&[-2.0]]).as_ref(),
            from_rows(&[&[3.0]]).as_ref(),
        )
        .unwrap();
        assert!((x[(0, 0)] - 0.75).abs() < 1e-15);
        // Controllability gramian of the damped oscillator xdd + 2 z w xd + w^2 x = u:
        // P = diag(1 / (4 z w^3), 1 / (4 z w)).
        let (w, z) = (3.0, 0.2);
        let a = from_rows(&[&[0.0, 1.0], &[-w * w, -2.0 * z * w]]);
        let q = from_rows(&[&[0.0, 0.0], &[0.0, 1.0]]);
        let p = lyap(a.as_ref(), q.as_ref()).unwrap();
        assert!((p[(0, 0)] - 1.0 / (4.0 * z * w * w * w)).abs() < 1e-14);
        assert!((p[(1, 1)] - 1.0 / (4.0 * z * w)).abs() < 1e-14);
        assert!(p[(0, 1)].abs() < 1e-14);
    }

    #[test]
    fn anti_stable_and_mixed_spectra() {
        let a = from_rows(&[&[1.0, 2.0], &[0.0, 3.0]]);
        let q = from_rows(&[&[1.0, 0.5], &[0.5, 2.0]]);
        let x = lyap(a.as_ref(), q.as_ref()).unwrap();
        assert!(lyap_residual(a.as_ref(), x.as_ref(), q.as_ref()) < 1e-15);
        // Mixed spectrum: the Kronecker fallback; the LyapSolver itself refuses.
        let mixed = from_rows(&[&[1.0, 0.3], &[0.0, -2.0]]);
        let x = lyap(mixed.as_ref(), q.as_ref()).unwrap();
        assert!(lyap_residual(mixed.as_ref(), x.as_ref(), q.as_ref()) < 1e-15);
        assert!(matches!(
            LyapSolver::new(mixed.as_ref()),
            Err(LtiError::NotStable { .. })
        ));
        // Eigenvalues 1 and -1: l_1 + l_2 = 0, no unique solution.
        let singular = from_rows(&[&[1.0, 0.0], &[0.0, -1.0]]);
        assert!(matches!(
            lyap(singular.as_ref(), q.as_ref()),
            Err(LtiError::NotStable { .. })
        ));
        let axis = from_rows(&[&[0.0, 1.0], &[-1.0, 0.0]]);
        assert!(matches!(
            lyap(axis.as_ref(), q.as_ref()),
            Err(LtiError::NotStable { .. })
        ));
    }

    /// A Hurwitz matrix with complex pairs (2 x 2 Schur blocks) and real poles: a rotation-
    /// and-decay block diagonal under a random similarity.
    fn hurwitz_with_pairs(n: usize, seed: u64) -> Mat {
        use faer::linalg::solvers::DenseSolveCore;
        let mut rand = super::super::util::uniform_stream(seed);
        let mut d = Mat::zeros(n, n);
        let mut k = 0;
        while k < n {
            let decay = -0.05 - (k as f64) * 0.3;
            if k + 1 < n && k % 3 != 2 {
                let w = 1.0 + k as f64;
                d[(k, k)] = decay;
                d[(k + 1, k + 1)] = decay;
                d[(k, k + 1)] = w;
                d[(k + 1, k)] = -w;
                k += 2;
            } else {
                d[(k, k)] = decay;
                k += 1;
            }
        }
        let v = Mat::from_fn(n, n, |i, j| rand() + if i == j { 2.0 } else { 0.0 });
        let vinv = v.partial_piv_lu().inverse();
        &v * d * vinv
    }

    #[test]
    fn bartels_stewart_agrees_with_the_kronecker_form() {
        for (n, seed) in [(1, 1), (2, 2), (7, 3), (12, 4), (25, 5)] {
            let a = hurwitz_with_pairs(n, seed);
            let s = LyapSolver::new(a.as_ref()).unwrap();
            assert!(s.is_hurwitz());
            // Symmetric and non-symmetric right-hand sides, both forms of the equation.
            let g = hurwitz_with_pairs(n, seed + 100);
            let sym = &g * g.transpose();
            for q in [sym, g] {
                let x = s.solve(q.as_ref()).unwrap();
                let xk = kronecker(a.as_ref(), q.as_ref()).unwrap();
                let err = fro((&x - &xk).as_ref()) / fro(xk.as_ref());
                assert!(err < 1e-11, "n = {n}: |X - X_kron| / |X| = {err:e}");
                assert!(lyap_residual(a.as_ref(), x.as_ref(), q.as_ref()) < 1e-14);
                let y = s.solve_transposed(q.as_ref()).unwrap();
                let yk = kronecker(a.transpose(), q.as_ref()).unwrap();
                let err = fro((&y - &yk).as_ref()) / fro(yk.as_ref());
                assert!(err < 1e-11, "n = {n}: transposed, {err:e}");
            }
        }
        // Anti-Hurwitz: -A, whose solution is -X.
        let a = hurwitz_with_pairs(9, 7);
        let minus = Mat::from_fn(9, 9, |i, j| -a[(i, j)]);
        let q = Mat::identity(9, 9);
        let s = LyapSolver::new(minus.as_ref()).unwrap();
        assert!(!s.is_hurwitz());
        let x = lyap(a.as_ref(), q.as_ref()).unwrap();
        let xm = s.solve(q.as_ref()).unwrap();
        assert!(fro((&x + &xm).as_ref()) < 1e-12 * fro(x.as_ref()));
    }

    /// The dispatched triangular solve (AVX2 where the CPU has it) gives the baseline build's
    /// solution bit for bit, symmetric and not.
    #[test]
    fn the_dispatched_triangular_solve_rounds_as_the_baseline_build() {
        for (n, seed) in [(5, 11), (31, 12), (52, 13)] {
            let s = LyapSolver::new(hurwitz_with_pairs(n, seed).as_ref()).unwrap();
            let f = &s.transposed;
            let g = hurwitz_with_pairs(n, seed + 100);
            for (q, symmetric) in [(&g * g.transpose(), true), (g.clone(), false)] {
                let c: Vec<f64> = (0..n * n).map(|k| q[(k % n, k / n)]).collect();
                let (mut y0, mut y1) = (c.clone(), c);
                solve_quasi_triangular(&f.t, &f.tt, n, &f.blocks, &mut y0, symmetric);
                solve_quasi_triangular_any(&f.t, &f.tt, n, &f.blocks, &mut y1, symmetric);
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert!(bits(&y0) == bits(&y1), "n = {n}, symmetric {symmetric}");
            }
        }
    }
}

#[cfg(test)]
mod refinement_tests {
    use super::*;

    /// A nonnormal Hurwitz `A` and a symmetric `X`, dyadic with short numerators, hidden by a
    /// unimodular similarity: `A X + X A^T` is exact in double, so `X` is the exact solution for
    /// `W = -(A X + X A^T)`.
    fn exact_problem(n: usize, seed: u64, coupling: f64) -> (Mat, Mat, Mat) {
        let mut next = crate::lti::util::uniform_stream(seed);
        let mut pick = |levels: f64| ((next() - 0.5) * levels).round();
        let t = Mat::from_fn(n, n, |i, j| match i.cmp(&j) {
            std::cmp::Ordering::Equal => -0.25 - (i % 4) as f64 * 0.125,
            std::cmp::Ordering::Less => pick(4.0) * coupling,
            std::cmp::Ordering::Greater => 0.0,
        });
        let s = Mat::from_fn(n, n, |i, j| match i.cmp(&j) {
            std::cmp::Ordering::Equal => 1.0,
            std::cmp::Ordering::Greater if i == j + 1 => pick(2.0),
            _ => 0.0,
        });
        use faer::linalg::solvers::DenseSolveCore;
        let sinv = s.partial_piv_lu().inverse();
        let sinv = Mat::from_fn(n, n, |i, j| sinv[(i, j)].round());
        assert_eq!(
            crate::linalg::max_abs((&s * &sinv - Mat::identity(n, n)).as_ref()),
            0.0
        );
        let a = &s * &t * &sinv;
        let f = Mat::from_fn(n, n, |_, _| pick(16.0) / 16.0);
        let x0 = &f * f.transpose();
        let x = &s * &x0 * s.transpose();
        let w = -(&a * &x + &x * a.transpose());
        (a, x, w)
    }

    /// The refinement reaches the exact solution where one Bartels-Stewart solve is off by
    /// 1e-6 to 1 relative (nonnormal `A`, operator condition about 1e10 to 1e16).
    #[test]
    fn refinement_reaches_the_exact_solution_of_an_ill_conditioned_equation() {
        for (coupling, plain_at_least, refined_at_most) in
            [(0.5, 1e-7, 4.0 * f64::EPSILON), (1.0, 1e-2, 1e-12)]
        {
            let (a, x, w) = exact_problem(16, 5, coupling);
            let wt = -(a.transpose() * &x + &x * &a);
            for (q, transposed) in [(&w, false), (&wt, true)] {
                // X is exact: its double-double residual vanishes.
                let r = super::super::dd::lyap_residual_dd(
                    a.as_ref(),
                    x.as_ref(),
                    q.as_ref(),
                    transposed,
                );
                assert_eq!(crate::linalg::max_abs(r.as_ref()), 0.0);
                let s = LyapSolver::new(a.as_ref()).unwrap();
                let err = |y: &Mat| fro((y - &x).as_ref()) / fro(x.as_ref());
                let plain = s.apply(q.as_ref(), transposed, true);
                let refined = if transposed {
                    s.solve_transposed(q.as_ref())
                } else {
                    s.solve(q.as_ref())
                }
                .unwrap();
                let what = format!("coupling {coupling}, transposed {transposed}");
                assert!(
                    err(&plain) > plain_at_least,
                    "{what}: the problem is easy, {:e}",
                    err(&plain)
                );
                assert!(
                    err(&refined) <= refined_at_most,
                    "{what}: refined {:e}",
                    err(&refined)
                );
            }
        }
    }
}
