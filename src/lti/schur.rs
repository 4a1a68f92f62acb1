//! Real Schur form `A = Z T Z^T` (Householder Hessenberg reduction, then the Francis
//! double-shift QR iteration of LAPACK's `dlahqr` with its Ahues-Tisseur deflation test and
//! `dlanv2` standardisation of 2 x 2 blocks), and the complex upper triangular form of `T` on
//! which [`super::eig`] computes condition numbers, pseudospectra and spectral projectors.
//!
//! Why our own: the bounded eigenvalue test needs the Schur form itself, and faer keeps its
//! Schur routine private. With `T` in hand, one QR iteration serves the eigenvalues, every
//! condition number (triangular solves, `O(n^2)` per eigenvalue; they are invariant under the
//! unitary similarity) and the ring tests, where before a closed loop cost faer's
//! eigenvalue-only QR, then its QR again with both eigenvector sets, plus complex LU
//! factorisations for each pseudospectral point.

use super::error::LtiError;
use crate::linalg::{C64, Mat};
use faer::MatRef;

/// The real Schur form: `t` quasi-upper triangular with standardised 2 x 2 blocks (equal
/// diagonal, off-diagonal entries of opposite sign) for complex pairs, `z` orthogonal when it
/// was asked for, `values[k]` the eigenvalue at diagonal position k (a pair as `re + i im`,
/// then `re - i im`).
#[derive(Clone)]
pub(crate) struct RealSchur {
    pub t: Mat,
    /// The Lyapunov solver needs it; the eigenvalue bounds need `T` alone.
    pub z: Option<Mat>,
    pub values: Vec<C64>,
}

/// Iterations before giving up on the trailing eigenvalue(s): LAPACK's `30 max(10, n)`.
const ITER_PER_EIGENVALUE: usize = 30;
/// Exceptional shifts every this many iterations without a deflation (LAPACK's KEXSH).
const EXCEPTIONAL_EVERY: usize = 10;

/// The real Schur form of a square `a` (`want_z`: also the orthogonal `Z`).
pub(crate) fn real_schur(a: MatRef<'_, f64>, want_z: bool) -> Result<RealSchur, LtiError> {
    let n = a.nrows();
    if !super::util::all_finite(a) {
        return Err(no_convergence());
    }
    let mut h: Vec<f64> = (0..n * n).map(|k| a[(k % n, k / n)]).collect();
    let mut z = want_z.then(|| {
        let mut z = vec![0.0; n * n];
        for i in 0..n {
            z[i + i * n] = 1.0;
        }
        z
    });
    let mut values = vec![C64::new(0.0, 0.0); n];
    if !schur_in_place(&mut h, n, z.as_deref_mut(), &mut values) {
        return Err(no_convergence());
    }
    let t = Mat::from_fn(n, n, |i, j| if i > j + 1 { 0.0 } else { h[i + j * n] });
    let z = z.map(|z| Mat::from_fn(n, n, |i, j| z[i + j * n]));
    Ok(RealSchur { t, z, values })
}

crate::linalg::avx2_dispatch! {
    /// Hessenberg reduction then the QR iteration on the column-major `h` (and `z`); false
    /// when the iteration did not converge.
    fn schur_in_place(h: &mut [f64], n: usize, z: Option<&mut [f64]>, values: &mut [C64]) -> bool
        => schur_in_place_any;
}

#[inline(always)]
fn schur_in_place_any(
    h: &mut [f64],
    n: usize,
    mut z: Option<&mut [f64]>,
    values: &mut [C64],
) -> bool {
    hessenberg(h, n, z.as_deref_mut());
    lahqr(h, n, z, values)
}

pub(super) fn no_convergence() -> LtiError {
    LtiError::NoConvergence {
        what: "eigenvalue QR iteration".to_string(),
    }
}

/// LAPACK's `dlarfg` on `(alpha, x)`: returns `(beta, tau)` and overwrites `x` with `v[1..]`
/// so that `(I - tau v v^T) (alpha; x) = (beta; 0)`, `v = (1; x)`.
#[inline(always)]
fn householder(alpha: f64, x: &mut [f64]) -> (f64, f64) {
    let xnorm = x.iter().map(|v| v * v).sum::<f64>().sqrt();
    if xnorm == 0.0 {
        return (alpha, 0.0);
    }
    let beta = -norm2(alpha, xnorm).copysign(alpha);
    let tau = (beta - alpha) / beta;
    let s = 1.0 / (alpha - beta);
    for v in x.iter_mut() {
        *v *= s;
    }
    (beta, tau)
}

/// `sqrt(a^2 + b^2)` without `hypot` where squaring can neither overflow nor underflow: glibc's
/// `hypot` (correctly rounded, slow) took 8 % of an MSR run in the QR sweeps' 3-element
/// reflectors.
#[inline(always)]
fn norm2(a: f64, b: f64) -> f64 {
    let m = a.abs().max(b.abs());
    if (1e-150..1e150).contains(&m) {
        (a * a + b * b).sqrt()
    } else {
        a.hypot(b)
    }
}

/// Householder reduction of `h` (column-major, n x n) to upper Hessenberg form in place,
/// accumulating the reflectors into `z` when given. Entries below the subdiagonal are left as
/// exact zeros.
#[inline(always)]
fn hessenberg(h: &mut [f64], n: usize, mut z: Option<&mut [f64]>) {
    if n < 3 {
        return;
    }
    let mut v = vec![0.0; n];
    let mut w = vec![0.0; n];
    for k in 0..n - 2 {
        let m = n - k - 1;
        let alpha = h[(k + 1) + k * n];
        let tail = &mut v[..m - 1];
        for (i, t) in tail.iter_mut().enumerate() {
            *t = h[(k + 2 + i) + k * n];
        }
        let (beta, tau) = householder(alpha, tail);
        h[(k + 1) + k * n] = beta;
        for i in k + 2..n {
            h[i + k * n] = 0.0;
        }
        if tau == 0.0 {
            continue;
        }
        // From the left on columns k+1..n (v = (1; tail) acting on rows k+1..n).
        for j in k + 1..n {
            let col = &mut h[j * n + k + 1..(j + 1) * n];
            let s = tau
                * col[1..]
                    .iter()
                    .zip(&v[..m - 1])
                    .fold(col[0], |s, (c, vi)| s + vi * c);
            col[0] -= s;
            for (c, vi) in col[1..].iter_mut().zip(&v[..m - 1]) {
                *c -= s * vi;
            }
        }
        // From the right on every row (and on Z): columns k+1..n.
        reflect_right(h, n, k + 1, &v[..m - 1], tau, &mut w);
        if let Some(z) = z.as_deref_mut() {
            reflect_right(z, n, k + 1, &v[..m - 1], tau, &mut w);
        }
    }
}

/// Every row of the column-major `m` (n x n) times `I - tau v v^T` from the right, `v = (1;
/// tail)` acting on columns `first..`; `w` (length n) is workspace.
#[inline(always)]
fn reflect_right(m: &mut [f64], n: usize, first: usize, tail: &[f64], tau: f64, w: &mut [f64]) {
    let coef = |i: usize| if i == 0 { 1.0 } else { tail[i - 1] };
    let cols = &mut m[first * n..(first + tail.len() + 1) * n];
    w.fill(0.0);
    for (i, col) in cols.chunks_exact(n).enumerate() {
        let c = coef(i);
        for (wr, x) in w.iter_mut().zip(col) {
            *wr += c * x;
        }
    }
    for (i, col) in cols.chunks_exact_mut(n).enumerate() {
        let c = tau * coef(i);
        for (x, wr) in col.iter_mut().zip(w.iter()) {
            *x -= c * wr;
        }
    }
}

/// LAPACK's `dlanv2`: the Schur factorisation of a real 2 x 2 block,
/// `[a b; c d] = [cs -sn; sn cs] [aa bb; cc dd] [cs sn; -sn cs]`, with `cc = 0` (real
/// eigenvalues) or `aa = dd`, `bb cc < 0` (a complex pair). Returns `(aa, bb, cc, dd, cs,
/// sn)` and the eigenvalues.
#[allow(clippy::type_complexity)]
fn standardise_2x2(
    mut a: f64,
    mut b: f64,
    mut c: f64,
    mut d: f64,
) -> ((f64, f64, f64, f64), (f64, f64), (C64, C64)) {
    let eps = f64::EPSILON;
    let (mut cs, mut sn);
    if c == 0.0 {
        cs = 1.0;
        sn = 0.0;
    } else if b == 0.0 {
        cs = 0.0;
        sn = 1.0;
        std::mem::swap(&mut a, &mut d);
        b = -c;
        c = 0.0;
    } else if a - d == 0.0 && b.signum() != c.signum() {
        cs = 1.0;
        sn = 0.0;
    } else {
        let temp = a - d;
        let p = 0.5 * temp;
        let bcmax = b.abs().max(c.abs());
        let bcmis = b.abs().min(c.abs()) * b.signum() * c.signum();
        let scale = p.abs().max(bcmax);
        let zz = (p / scale) * p + (bcmax / scale) * bcmis;
        if zz >= 4.0 * eps {
            // Real eigenvalues.
            let zz = p + (scale.sqrt() * zz.sqrt()).copysign(p);
            a = d + zz;
            d -= (bcmax / zz) * bcmis;
            let tau = c.hypot(zz);
            cs = zz / tau;
            sn = c / tau;
            b -= c;
            c = 0.0;
        } else {
            // Complex or nearly equal real eigenvalues: make the diagonal equal.
            let sigma = b + c;
            let tau = sigma.hypot(temp);
            cs = (0.5 * (1.0 + sigma.abs() / tau)).sqrt();
            sn = -(p / (tau * cs)) * if sigma >= 0.0 { 1.0 } else { -1.0 };
            let aa = a * cs + b * sn;
            let bb = -a * sn + b * cs;
            let cc = c * cs + d * sn;
            let dd = -c * sn + d * cs;
            a = aa * cs + cc * sn;
            b = bb * cs + dd * sn;
            c = -aa * sn + cc * cs;
            d = -bb * sn + dd * cs;
            let temp = 0.5 * (a + d);
            a = temp;
            d = temp;
            if c != 0.0 {
                if b != 0.0 {
                    if b.signum() == c.signum() {
                        // Real eigenvalues after all: reduce to upper triangular.
                        let sab = b.abs().sqrt();
                        let sac = c.abs().sqrt();
                        let p = (sab * sac).copysign(c);
                        let tau = 1.0 / (b + c).abs().sqrt();
                        a = temp + p;
                        d = temp - p;
                        b -= c;
                        c = 0.0;
                        let cs1 = sab * tau;
                        let sn1 = sac * tau;
                        let t = cs * cs1 - sn * sn1;
                        sn = cs * sn1 + sn * cs1;
                        cs = t;
                    }
                } else {
                    b = -c;
                    c = 0.0;
                    let t = cs;
                    cs = -sn;
                    sn = t;
                }
            }
        }
    }
    let (l1, l2) = if c == 0.0 {
        (C64::new(a, 0.0), C64::new(d, 0.0))
    } else {
        let im = b.abs().sqrt() * c.abs().sqrt();
        (C64::new(a, im), C64::new(d, -im))
    };
    ((a, b, c, d), (cs, sn), (l1, l2))
}

/// `dlahqr` with `wantt`: the Schur form of the upper Hessenberg `h` (column-major) in place,
/// its eigenvalues in `values`, the transformations accumulated into `z` when given. False
/// when the iteration did not converge.
#[inline(always)]
fn lahqr(h: &mut [f64], n: usize, mut z: Option<&mut [f64]>, values: &mut [C64]) -> bool {
    if n == 0 {
        return true;
    }
    let ulp = f64::EPSILON;
    let smlnum = f64::MIN_POSITIVE * (n as f64 / ulp);
    let idx = |i: usize, j: usize| i + j * n;
    let itmax = ITER_PER_EIGENVALUE * n.max(10);
    let mut kdefl = 0usize;
    // The active block is rows/columns l..=i; everything below i has converged.
    let mut i = n as isize - 1;
    while i >= 0 {
        let iu = i as usize;
        let mut l = 0usize;
        let mut converged = false;
        for _ in 0..=itmax {
            // Look for a small subdiagonal entry (Ahues & Tisseur's test).
            let mut k = iu;
            while k > l {
                let hkk1 = h[idx(k, k - 1)].abs();
                if hkk1 <= smlnum {
                    break;
                }
                let mut tst = h[idx(k - 1, k - 1)].abs() + h[idx(k, k)].abs();
                if tst == 0.0 {
                    if k >= 2 {
                        tst += h[idx(k - 1, k - 2)].abs();
                    }
                    if k + 1 < n {
                        tst += h[idx(k + 1, k)].abs();
                    }
                }
                if hkk1 <= ulp * tst {
                    let ab = hkk1.max(h[idx(k - 1, k)].abs());
                    let ba = hkk1.min(h[idx(k - 1, k)].abs());
                    let diff = (h[idx(k - 1, k - 1)] - h[idx(k, k)]).abs();
                    let aa = h[idx(k, k)].abs().max(diff);
                    let bb = h[idx(k, k)].abs().min(diff);
                    let s = aa + ab;
                    if ba * (ab / s) <= smlnum.max(ulp * (bb * (aa / s))) {
                        break;
                    }
                }
                k -= 1;
            }
            l = k;
            if l > 0 {
                h[idx(l, l - 1)] = 0.0;
            }
            if l + 1 >= iu {
                converged = true;
                break;
            }
            kdefl += 1;
            // Shifts: the trailing 2 x 2 block's eigenvalues, or exceptional ones.
            let (h11, h12, h21, h22);
            if kdefl.is_multiple_of(2 * EXCEPTIONAL_EVERY) {
                let s = h[idx(iu, iu - 1)].abs() + h[idx(iu - 1, iu - 2)].abs();
                h11 = 0.75 * s + h[idx(iu, iu)];
                h12 = -0.4375 * s;
                h21 = s;
                h22 = h11;
            } else if kdefl.is_multiple_of(EXCEPTIONAL_EVERY) {
                let s = h[idx(l + 1, l)].abs() + h[idx(l + 2, l + 1)].abs();
                h11 = 0.75 * s + h[idx(l, l)];
                h12 = -0.4375 * s;
                h21 = s;
                h22 = h11;
            } else {
                h11 = h[idx(iu - 1, iu - 1)];
                h21 = h[idx(iu, iu - 1)];
                h12 = h[idx(iu - 1, iu)];
                h22 = h[idx(iu, iu)];
            }
            let s = h11.abs() + h12.abs() + h21.abs() + h22.abs();
            let (rt1r, rt1i, rt2r, rt2i);
            if s == 0.0 {
                (rt1r, rt1i, rt2r, rt2i) = (0.0, 0.0, 0.0, 0.0);
            } else {
                let (h11, h12, h21, h22) = (h11 / s, h12 / s, h21 / s, h22 / s);
                let tr = (h11 + h22) / 2.0;
                let det = (h11 - tr) * (h22 - tr) - h12 * h21;
                let rtdisc = det.abs().sqrt();
                if det >= 0.0 {
                    rt1r = tr * s;
                    rt2r = rt1r;
                    rt1i = rtdisc * s;
                    rt2i = -rt1i;
                } else {
                    // Real shifts: use the one nearer h22 twice.
                    let (a, b) = (tr + rtdisc, tr - rtdisc);
                    let pick = if (a - h22).abs() <= (b - h22).abs() {
                        a
                    } else {
                        b
                    };
                    rt1r = pick * s;
                    rt2r = rt1r;
                    rt1i = 0.0;
                    rt2i = 0.0;
                }
            }
            // Look for two consecutive small subdiagonal entries to start the bulge.
            let mut m = iu - 2;
            let mut v = [0.0f64; 3];
            loop {
                let h21s = h[idx(m + 1, m)];
                let s = (h[idx(m, m)] - rt2r).abs() + rt2i.abs() + h21s.abs();
                let h21s = h21s / s;
                v[0] = h21s * h[idx(m, m + 1)]
                    + (h[idx(m, m)] - rt1r) * ((h[idx(m, m)] - rt2r) / s)
                    - rt1i * (rt2i / s);
                v[1] = h21s * (h[idx(m, m)] + h[idx(m + 1, m + 1)] - rt1r - rt2r);
                v[2] = h21s * h[idx(m + 2, m + 1)];
                let s = v[0].abs() + v[1].abs() + v[2].abs();
                v[0] /= s;
                v[1] /= s;
                v[2] /= s;
                if m == l {
                    break;
                }
                let h00 = h[idx(m, m - 1)].abs() * (v[1].abs() + v[2].abs());
                let h01 = v[0].abs()
                    * (h[idx(m - 1, m - 1)].abs()
                        + h[idx(m, m)].abs()
                        + h[idx(m + 1, m + 1)].abs());
                if h00 <= ulp * h01 {
                    break;
                }
                m -= 1;
            }
            // The double-shift QR sweep.
            for k in m..iu {
                let nr = 3.min(iu - k + 1);
                if k > m {
                    for (r, vr) in v.iter_mut().enumerate().take(nr) {
                        *vr = h[idx(k + r, k - 1)];
                    }
                }
                let (beta, t1) = householder(v[0], &mut v[1..nr]);
                v[0] = beta;
                if k > m {
                    h[idx(k, k - 1)] = beta;
                    h[idx(k + 1, k - 1)] = 0.0;
                    if k + 1 < iu {
                        h[idx(k + 2, k - 1)] = 0.0;
                    }
                } else if m > l {
                    // LAPACK: not H(k, k-1) = -H(k, k-1), which fails when v(2), v(3) underflow.
                    h[idx(k, k - 1)] *= 1.0 - t1;
                }
                let v2 = v[1];
                let t2 = t1 * v2;
                if nr == 3 {
                    let v3 = v[2];
                    let t3 = t1 * v3;
                    // Rows k..k+3 of columns k..n (one bounds check per column).
                    for col in h[k * n..].chunks_exact_mut(n) {
                        let c = &mut col[k..k + 3];
                        let sum = c[0] + v2 * c[1] + v3 * c[2];
                        c[0] -= sum * t1;
                        c[1] -= sum * t2;
                        c[2] -= sum * t3;
                    }
                    let rows = (k + 3).min(iu) + 1;
                    reflect_columns3(h, n, k, rows, (v2, v3), (t1, t2, t3));
                    if let Some(z) = z.as_deref_mut() {
                        reflect_columns3(z, n, k, n, (v2, v3), (t1, t2, t3));
                    }
                } else {
                    for col in h[k * n..].chunks_exact_mut(n) {
                        let c = &mut col[k..k + 2];
                        let sum = c[0] + v2 * c[1];
                        c[0] -= sum * t1;
                        c[1] -= sum * t2;
                    }
                    reflect_columns2(h, n, k, iu + 1, v2, (t1, t2));
                    if let Some(z) = z.as_deref_mut() {
                        reflect_columns2(z, n, k, n, v2, (t1, t2));
                    }
                }
            }
        }
        if !converged {
            return false;
        }
        if l == iu {
            // One real eigenvalue converged.
            values[iu] = C64::new(h[idx(iu, iu)], 0.0);
        } else {
            // A 2 x 2 block at rows l, l+1 = iu: standardise it and rotate the rest.
            let (p, q) = (iu - 1, iu);
            let ((a, b, c, d), (cs, sn), (l1, l2)) =
                standardise_2x2(h[idx(p, p)], h[idx(p, q)], h[idx(q, p)], h[idx(q, q)]);
            h[idx(p, p)] = a;
            h[idx(p, q)] = b;
            h[idx(q, p)] = c;
            h[idx(q, q)] = d;
            values[p] = l1;
            values[q] = l2;
            // Rows p, q right of the block, columns p, q above it (drot: x' = c x + s y,
            // y' = c y - s x).
            for j in q + 1..n {
                let (x, y) = (h[idx(p, j)], h[idx(q, j)]);
                h[idx(p, j)] = cs * x + sn * y;
                h[idx(q, j)] = cs * y - sn * x;
            }
            rotate_columns(h, n, p, p, (cs, sn));
            if let Some(z) = z.as_deref_mut() {
                rotate_columns(z, n, p, n, (cs, sn));
            }
        }
        kdefl = 0;
        i = l as isize - 1;
    }
    true
}

/// Rows `0..rows` of columns p, p+1 of the column-major `m` rotated as LAPACK's `drot`:
/// `x' = c x + s y`, `y' = c y - s x`.
#[inline(always)]
fn rotate_columns(m: &mut [f64], n: usize, p: usize, rows: usize, (cs, sn): (f64, f64)) {
    let (c0, c1) = m[p * n..].split_at_mut(n);
    for (x, y) in c0[..rows].iter_mut().zip(&mut c1[..rows]) {
        let (a, b) = (*x, *y);
        *x = cs * a + sn * b;
        *y = cs * b - sn * a;
    }
}

/// Rows `0..rows` of columns k, k+1, k+2 of the column-major `m` times the reflector
/// `I - t1 (1, v2, v3) (1, v2, v3)^T` from the right (`t2 = t1 v2`, `t3 = t1 v3`).
#[inline(always)]
fn reflect_columns3(
    m: &mut [f64],
    n: usize,
    k: usize,
    rows: usize,
    (v2, v3): (f64, f64),
    (t1, t2, t3): (f64, f64, f64),
) {
    let (c0, rest) = m[k * n..].split_at_mut(n);
    let (c1, c2) = rest.split_at_mut(n);
    for ((a, b), c) in c0[..rows]
        .iter_mut()
        .zip(&mut c1[..rows])
        .zip(&mut c2[..rows])
    {
        let sum = *a + v2 * *b + v3 * *c;
        *a -= sum * t1;
        *b -= sum * t2;
        *c -= sum * t3;
    }
}

/// [`reflect_columns3`] for a reflector of length 2 on columns k, k+1.
#[inline(always)]
fn reflect_columns2(m: &mut [f64], n: usize, k: usize, rows: usize, v2: f64, (t1, t2): (f64, f64)) {
    let (c0, c1) = m[k * n..].split_at_mut(n);
    for (a, b) in c0[..rows].iter_mut().zip(&mut c1[..rows]) {
        let sum = *a + v2 * *b;
        *a -= sum * t1;
        *b -= sum * t2;
    }
}

/// The complex upper triangular Schur form `U^H T U` of a real Schur form (`U` block diagonal,
/// a 2 x 2 unitary rotation per complex pair), column-major, with its diagonal set exactly to
/// the eigenvalues (a pair exactly conjugate). Everything [`super::eig`] needs from `A` is
/// invariant under this unitary similarity.
pub(crate) struct Triangular {
    pub n: usize,
    /// Column-major n x n, zero below the diagonal.
    pub t: Vec<C64>,
}

impl Triangular {
    pub fn from_real_schur(s: &RealSchur) -> Triangular {
        let n = s.t.nrows();
        let mut t: Vec<C64> = (0..n * n)
            .map(|k| C64::new(s.t[(k % n, k / n)], 0.0))
            .collect();
        let idx = |i: usize, j: usize| i + j * n;
        let mut k = 0;
        while k < n {
            if s.values[k].im == 0.0 || k + 1 == n {
                t[idx(k, k)] = s.values[k];
                k += 1;
                continue;
            }
            // Block [a b; c a] (b c < 0), eigenvalue l = a + i sqrt(-b c) with eigenvector
            // (b, l - a) = (b, i sqrt(-bc)); U = [u, w] unitary with u that vector normalised.
            let (a, b) = (s.t[(k, k)], s.t[(k, k + 1)]);
            let l = s.values[k];
            let (u0, u1) = (C64::new(b, 0.0), l - C64::new(a, 0.0));
            let nu = (u0.norm_sqr() + u1.norm_sqr()).sqrt();
            let (u0, u1) = (u0 / nu, u1 / nu);
            let (w0, w1) = (-u1.conj(), u0.conj());
            // Rows k, k+1 from the left by U^H (columns k.. only: T is triangular left of k).
            for j in k..n {
                let (x, y) = (t[idx(k, j)], t[idx(k + 1, j)]);
                t[idx(k, j)] = u0.conj() * x + u1.conj() * y;
                t[idx(k + 1, j)] = w0.conj() * x + w1.conj() * y;
            }
            // Columns k, k+1 from the right by U (rows ..=k+1).
            for r in 0..k + 2 {
                let (x, y) = (t[idx(r, k)], t[idx(r, k + 1)]);
                t[idx(r, k)] = x * u0 + y * u1;
                t[idx(r, k + 1)] = x * w0 + y * w1;
            }
            t[idx(k + 1, k)] = C64::new(0.0, 0.0);
            t[idx(k, k)] = s.values[k];
            t[idx(k + 1, k + 1)] = s.values[k + 1];
            k += 2;
        }
        Triangular { n, t }
    }

    #[inline(always)]
    fn at(&self, i: usize, j: usize) -> C64 {
        self.t[i + j * self.n]
    }

    pub fn eigenvalue(&self, k: usize) -> C64 {
        self.at(k, k)
    }

    /// Frobenius norm (equal to `A`'s up to rounding).
    #[cfg(test)]
    pub fn fro(&self) -> f64 {
        self.t.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt()
    }

    /// Condition number `|x| |y| / |y^H x|` of the eigenvalue at diagonal position k, from
    /// the right eigenvector (back substitution, support 0..=k) and the left one (forward
    /// substitution, support k..n) of the triangle, both with unit k-th entry, so `y^H x = 1`.
    /// Near-zero pivots are raised to `floor` (LAPACK's `trevc` perturbation, here `u |T|`):
    /// a defective eigenvalue then comes out with a huge, finite condition number.
    pub fn condition(&self, k: usize, floor: f64) -> f64 {
        triangular_condition(self, k, floor)
    }

    /// Column j's entries above the diagonal.
    #[inline(always)]
    fn col(&self, j: usize) -> &[C64] {
        &self.t[j * self.n..j * self.n + j]
    }

    /// Solves `(T - z I) w = v` (or with the adjoint) in place; pivots below `floor` are
    /// raised to it. False when the result is not finite.
    pub fn solve_shifted(&self, z: C64, v: &mut [C64], adjoint: bool, floor: f64) -> bool {
        triangular_solve_shifted(self, z, v, adjoint, floor)
    }
}

crate::linalg::avx2_dispatch! {
    fn triangular_condition(tri: &Triangular, k: usize, floor: f64) -> f64 => condition_any;
}

#[inline(always)]
fn condition_any(tri: &Triangular, k: usize, floor: f64) -> f64 {
    let n = tri.n;
    let l = tri.at(k, k);
    // Rescaled when large (the ratio does not care); the scale is tracked as a log.
    const BIG: f64 = 1e100;
    let rescale = 100.0 * std::f64::consts::LN_10;
    // Right: (T - l I) x = 0 with x_k = 1, x_{>k} = 0, by columns: r holds the right-hand
    // side still to be divided out, x_j = r_j / (T_jj - l), then column j leaves r.
    let mut x = vec![C64::new(0.0, 0.0); k + 1];
    for (xi, tik) in x.iter_mut().zip(tri.col(k)) {
        *xi = -tik;
    }
    x[k] = C64::new(1.0, 0.0);
    let mut log_x = 0.0f64;
    for j in (0..k).rev() {
        let xj = x[j] / pivot(tri.at(j, j) - l, floor);
        x[j] = xj;
        for (xi, tij) in x[..j].iter_mut().zip(tri.col(j)) {
            *xi -= xj * tij;
        }
        if modulus_above(xj, BIG) {
            for v in x.iter_mut() {
                *v /= BIG;
            }
            log_x += rescale;
        }
    }
    // Left: T^H y = conj(l) y with y_k = 1, y_{<k} = 0; y_i needs column i's rows k..i.
    let mut y = vec![C64::new(0.0, 0.0); n - k];
    y[0] = C64::new(1.0, 0.0);
    let mut log_y = 0.0f64;
    for i in k + 1..n {
        let col = &tri.col(i)[k..i];
        let s: C64 = col.iter().zip(&y).map(|(t, yj)| t.conj() * yj).sum();
        let yi = -s / pivot((tri.at(i, i) - l).conj(), floor);
        y[i - k] = yi;
        if modulus_above(yi, BIG) {
            for v in y.iter_mut() {
                *v /= BIG;
            }
            log_y += rescale;
        }
    }
    // y^H x = conj(y_k) x_k = 1 before the rescaling, which divided x by exp(log_x) and
    // y by exp(log_y).
    let nx = x.iter().map(|v| v.norm_sqr()).sum::<f64>().sqrt();
    let ny = y.iter().map(|v| v.norm_sqr()).sum::<f64>().sqrt();
    if log_x + log_y == 0.0 {
        nx * ny
    } else {
        (nx.ln() + ny.ln() + log_x + log_y).exp()
    }
}

crate::linalg::avx2_dispatch! {
    fn triangular_solve_shifted(
        tri: &Triangular,
        z: C64,
        v: &mut [C64],
        adjoint: bool,
        floor: f64,
    ) -> bool => solve_shifted_any;
}

#[inline(always)]
fn solve_shifted_any(tri: &Triangular, z: C64, v: &mut [C64], adjoint: bool, floor: f64) -> bool {
    let n = tri.n;
    if !adjoint {
        // Back substitution by columns.
        for j in (0..n).rev() {
            let wj = v[j] / pivot(tri.at(j, j) - z, floor);
            v[j] = wj;
            for (vi, tij) in v[..j].iter_mut().zip(tri.col(j)) {
                *vi -= wj * tij;
            }
        }
    } else {
        // (T - z I)^H is lower triangular with entries conj(T_ji): row i is column i.
        for i in 0..n {
            let s: C64 = tri
                .col(i)
                .iter()
                .zip(&v[..i])
                .map(|(t, vj)| t.conj() * vj)
                .sum();
            v[i] = (v[i] - s) / pivot((tri.at(i, i) - z).conj(), floor);
        }
    }
    v.iter().all(|z| z.is_finite())
}

/// A pivot of a shifted triangular solve, raised to `floor` in modulus when smaller.
#[inline(always)]
fn pivot(d: C64, floor: f64) -> C64 {
    if modulus_below(d, floor) {
        C64::new(floor, 0.0)
    } else {
        d
    }
}

/// `|d| < x`, deciding from `max(|re|, |im|) <= |d| <= sqrt 2 max(|re|, |im|)` and calling
/// `hypot` (slow: it was a twentieth of an MSR run in the triangular solves) only in between.
#[inline(always)]
fn modulus_below(d: C64, x: f64) -> bool {
    let m = d.re.abs().max(d.im.abs());
    if d.re.is_nan() || d.im.is_nan() || m >= x {
        false
    } else if m * std::f64::consts::SQRT_2 < x {
        true
    } else {
        d.norm() < x
    }
}

/// `|d| > x`, as [`modulus_below`].
#[inline(always)]
fn modulus_above(d: C64, x: f64) -> bool {
    let m = d.re.abs().max(d.im.abs());
    if d.re.is_nan() || d.im.is_nan() {
        false
    } else if m > x {
        true
    } else if m * std::f64::consts::SQRT_2 <= x {
        false
    } else {
        d.norm() > x
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::max_abs;

    fn random(n: usize, seed: u64) -> Mat {
        let mut next = super::super::util::uniform_stream(seed);
        Mat::from_fn(n, n, |_, _| next())
    }

    /// The dispatched form (AVX2 where the CPU has it) gives the baseline build's `T`, `Z` and
    /// eigenvalues bit for bit, so a result never depends on the machine it ran on.
    #[test]
    fn the_dispatched_schur_form_rounds_as_the_baseline_build() {
        for (n, seed) in [(3, 7), (17, 8), (52, 9), (90, 10)] {
            let a = random(n, seed);
            let run = |dispatch: bool| {
                let mut h: Vec<f64> = (0..n * n).map(|k| a[(k % n, k / n)]).collect();
                let mut z: Vec<f64> = (0..n * n).map(|k| f64::from(k % (n + 1) == 0)).collect();
                let mut values = vec![C64::new(0.0, 0.0); n];
                let ok = if dispatch {
                    schur_in_place(&mut h, n, Some(&mut z), &mut values)
                } else {
                    schur_in_place_any(&mut h, n, Some(&mut z), &mut values)
                };
                assert!(ok, "n = {n}");
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                let vals: Vec<f64> = values.iter().flat_map(|v| [v.re, v.im]).collect();
                (bits(&h), bits(&z), bits(&vals))
            };
            assert!(run(true) == run(false), "n = {n}");
        }
    }

    /// The dispatched condition numbers and shifted triangular solves equal the baseline
    /// build's bit for bit (complex arithmetic, both orientations, a shift on an eigenvalue so
    /// the pivot floor is taken).
    #[test]
    fn the_dispatched_triangular_kernels_round_as_the_baseline_build() {
        let bits = |v: &[C64]| {
            v.iter()
                .flat_map(|z| [z.re.to_bits(), z.im.to_bits()])
                .collect::<Vec<_>>()
        };
        for (n, seed) in [(4, 21), (23, 22), (52, 23)] {
            let tri =
                Triangular::from_real_schur(&real_schur(random(n, seed).as_ref(), false).unwrap());
            let floor = 1e-14 * tri.fro();
            for k in 0..n {
                let (a, b) = (
                    triangular_condition(&tri, k, floor),
                    condition_any(&tri, k, floor),
                );
                assert_eq!(a.to_bits(), b.to_bits(), "n = {n}, k = {k}");
            }
            for (z, adjoint) in [
                (C64::new(0.3, -1.7), false),
                (C64::new(0.3, -1.7), true),
                (tri.eigenvalue(n / 2), false),
            ] {
                let v: Vec<C64> = (0..n)
                    .map(|i| C64::new(1.0 / (1.0 + i as f64), (i % 3) as f64))
                    .collect();
                let (mut v0, mut v1) = (v.clone(), v);
                let ok0 = triangular_solve_shifted(&tri, z, &mut v0, adjoint, floor);
                let ok1 = solve_shifted_any(&tri, z, &mut v1, adjoint, floor);
                assert!(
                    ok0 == ok1 && bits(&v0) == bits(&v1),
                    "n = {n}, adjoint {adjoint}"
                );
            }
        }
    }

    /// `Z T Z^T = A`, `Z` orthogonal, `T` quasi-triangular with standardised blocks, and the
    /// eigenvalues equal to faer's (an independent QR implementation) on random matrices and
    /// on matrices with exactly repeated and zero eigenvalues.
    #[test]
    fn schur_form_is_a_backward_stable_factorisation_matching_faer() {
        let mut cases: Vec<Mat> = [1, 2, 3, 5, 17, 44, 90]
            .iter()
            .enumerate()
            .map(|(s, &n)| random(n, 100 + s as u64))
            .collect();
        // A permutation-like cyclic matrix (eigenvalues on the unit circle), a nilpotent shift
        // and a diagonal matrix with repeats.
        let n = 12;
        cases.push(Mat::from_fn(n, n, |i, j| f64::from((i + 1) % n == j)));
        cases.push(Mat::from_fn(n, n, |i, j| f64::from(i + 1 == j)));
        cases.push(Mat::from_fn(n, n, |i, j| {
            if i == j { (i % 3) as f64 } else { 0.0 }
        }));
        for a in &cases {
            let n = a.nrows();
            let s = real_schur(a.as_ref(), true).unwrap();
            let z = s.z.as_ref().unwrap();
            let scale = super::super::util::fro(a.as_ref()).max(1.0);
            let back = z * &s.t * z.transpose() - a;
            assert!(
                max_abs(back.as_ref()) < 50.0 * f64::EPSILON * scale * n as f64,
                "n = {n}"
            );
            let orth = z.transpose() * z - Mat::identity(n, n);
            assert!(max_abs(orth.as_ref()) < 50.0 * f64::EPSILON * n as f64);
            for j in 0..n {
                for i in j + 2..n {
                    assert_eq!(s.t[(i, j)], 0.0);
                }
                if j + 1 < n && s.t[(j + 1, j)] != 0.0 {
                    assert_eq!(s.t[(j, j)], s.t[(j + 1, j + 1)], "unstandardised block");
                    assert!(s.t[(j, j + 1)] * s.t[(j + 1, j)] < 0.0);
                    assert_eq!(s.values[j], s.values[j + 1].conj());
                    assert!(j + 2 >= n || s.t[(j + 2, j + 1)] == 0.0);
                }
            }
            let mut ours = s.values.clone();
            let mut theirs = a.eigenvalues().unwrap();
            let key = |x: &C64, y: &C64| x.re.total_cmp(&y.re).then(x.im.total_cmp(&y.im));
            ours.sort_by(key);
            theirs.sort_by(key);
            for (x, y) in ours.iter().zip(&theirs) {
                // Repeated eigenvalues of the nilpotent shift split like (u |A|)^(1/n).
                let tol = if n == 12 { 0.2 } else { 1e-10 * scale };
                assert!((x - y).norm() < tol, "n = {n}: {x} vs {y}");
            }
        }
    }

    #[test]
    fn complex_triangle_keeps_the_eigenvalues_and_the_norm() {
        let a = random(30, 7);
        let s = real_schur(a.as_ref(), false).unwrap();
        let tri = Triangular::from_real_schur(&s);
        for k in 0..30 {
            assert_eq!(tri.eigenvalue(k), s.values[k]);
            for i in k + 1..30 {
                assert_eq!(tri.at(i, k), C64::new(0.0, 0.0));
            }
        }
        let fa = super::super::util::fro(a.as_ref());
        assert!((tri.fro() - fa).abs() < 1e-13 * fa);
    }

    #[test]
    fn modulus_tests_agree_with_hypot() {
        let mut next = super::super::util::uniform_stream(3);
        for _ in 0..2000 {
            let d = C64::new(next(), next()) * 10f64.powf(8.0 * next());
            let r = d.norm();
            for x in [
                r,
                r * (1.0 + 1e-15),
                r * (1.0 - 1e-15),
                0.5 * r,
                1.3 * r,
                f64::NAN,
            ] {
                assert_eq!(modulus_below(d, x), d.norm() < x, "{d} {x}");
                assert_eq!(modulus_above(d, x), d.norm() > x, "{d} {x}");
            }
        }
        let nan = C64::new(f64::NAN, 1.0);
        assert!(!modulus_below(nan, 10.0) && !modulus_above(nan, 0.1));
    }

    #[test]
    fn non_finite_input_is_an_error() {
        let mut a = random(4, 1);
        a[(1, 2)] = f64::NAN;
        assert!(real_schur(a.as_ref(), false).is_err());
    }
}
