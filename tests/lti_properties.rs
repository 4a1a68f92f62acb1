//! Property tests of `stance::lti` on random and ill-conditioned systems: residuals of the
//! matrix equations, stabilisation by LQR / MSR, the balanced-truncation error bound, and
//! minimal realisations that preserve the transfer function.

use faer::linalg::solvers::Solve;
use stance::linalg::{C64, Mat};
use stance::lti::*;

#[path = "common/rng.rs"]
mod rng;
use rng::Rng;

fn fro(m: &Mat) -> f64 {
    m.norm_l2()
}

fn shift(a: &Mat, s: f64) -> Mat {
    Mat::from_fn(a.nrows(), a.ncols(), |i, j| {
        a[(i, j)] + if i == j { s } else { 0.0 }
    })
}

/// Random Hurwitz matrix with spectral abscissa exactly `-margin`.
fn hurwitz(rng: &mut Rng, n: usize, margin: f64) -> Mat {
    let a = rng.mat(n, n);
    let abscissa = spectral_abscissa(a.as_ref()).unwrap();
    shift(&a, -abscissa - margin)
}

fn min_sym_eig(x: &Mat) -> f64 {
    x.self_adjoint_eigenvalues(faer::Side::Lower).unwrap()[0]
}

fn asym(x: &Mat) -> f64 {
    fro(&(x - x.transpose()))
}

#[test]
fn lyap_residuals_random_ill_conditioned_and_n200() {
    let mut rng = Rng(7);
    for (n, margin) in [(5, 1.0), (30, 0.5), (30, 1e-4), (60, 1e-3)] {
        let a = hurwitz(&mut rng, n, margin);
        let b = rng.mat(n, 3);
        let q = &b * b.transpose();
        let x = lyap(a.as_ref(), q.as_ref()).unwrap();
        let res = lyap_residual(a.as_ref(), x.as_ref(), q.as_ref());
        assert!(res < 1e-12, "n={n} margin={margin}: residual {res:e}");
        assert_eq!(asym(&x), 0.0);
        assert!(min_sym_eig(&x) > -1e-10 * fro(&x), "gramian must be PSD");
    }
    let n = 200;
    let a = hurwitz(&mut rng, n, 0.1);
    let q = Mat::identity(n, n);
    let x = lyap(a.as_ref(), q.as_ref()).unwrap();
    let res = lyap_residual(a.as_ref(), x.as_ref(), q.as_ref());
    assert!(res < 1e-12, "n=200 residual {res:e}");
    // The transposed solve of the same factorisation: A^T Y + Y A + Q = 0.
    let s = LyapSolver::new(a.as_ref()).unwrap();
    let y = s.solve_transposed(q.as_ref()).unwrap();
    assert!(lyap_residual(a.transpose(), y.as_ref(), q.as_ref()) < 1e-12);
}

#[test]
fn care_and_lqr_on_random_unstable_systems() {
    let mut rng = Rng(11);
    for (n, m, qscale) in [(4, 1, 1.0), (20, 3, 1.0), (40, 5, 1e-6), (40, 2, 1e3)] {
        let a = rng.mat(n, n);
        let b = rng.mat(n, m);
        let c = rng.mat(n, n);
        let q = Mat::from_fn(n, n, |i, j| {
            qscale * (c.transpose() * &c)[(i, j)] / n as f64
        });
        let r = Mat::identity(m, m);
        let x = care(a.as_ref(), b.as_ref(), q.as_ref(), r.as_ref()).unwrap();
        let res =
            care_residual(a.as_ref(), b.as_ref(), q.as_ref(), r.as_ref(), x.as_ref()).unwrap();
        // The last case is badly conditioned (two inputs for 40 random states, |X| = 2.2e11):
        // scipy.linalg.solve_continuous_are reaches a relative residual of 7.0e-7 on it.
        let goal = if m == 2 { 1e-6 } else { 1e-12 };
        assert!(res < goal, "n={n} m={m} q={qscale}: residual {res:e}");
        assert_eq!(asym(&x), 0.0);
        assert!(min_sym_eig(&x) > -1e-9 * fro(&x), "X must be PSD");
        let l = lqr(a.as_ref(), b.as_ref(), q.as_ref(), r.as_ref()).unwrap();
        let acl = &a - &b * &l.k;
        assert!(spectral_abscissa(acl.as_ref()).unwrap() < 0.0);
        assert!(abscissa_of(&l.poles) < 0.0);
        // K = R^-1 B^T S with R = I.
        assert!(fro(&(&l.k - b.transpose() * &l.s)) < 1e-12 * fro(&l.k));
    }
    // One 200-state case (R not identity).
    let (n, m) = (200, 20);
    let a = rng.mat(n, n);
    let b = rng.mat(n, m);
    let q = Mat::identity(n, n);
    let r = Mat::from_fn(m, m, |i, j| if i == j { 2.0 } else { 0.0 });
    let x = care(a.as_ref(), b.as_ref(), q.as_ref(), r.as_ref()).unwrap();
    let res = care_residual(a.as_ref(), b.as_ref(), q.as_ref(), r.as_ref(), x.as_ref()).unwrap();
    // Rounding level grows with n: the bound is n * 1e-14. Measured 1.1e-12 (0.9e-12 before the
    // sign iterations' inverses became LU solves: the last digits move with the inverse).
    assert!(res < n as f64 * 1e-14, "n=200 residual {res:e}");
    let k = r.as_ref().partial_piv_lu().solve(b.transpose() * &x);
    assert!(spectral_abscissa((&a - &b * &k).as_ref()).unwrap() < 0.0);
}

/// G(s) = C (sI - A)^-1 B.
fn tf(a: &Mat, b: &Mat, c: &Mat, s: C64) -> faer::Mat<C64> {
    let n = a.nrows();
    let z = C64::new(0.0, 0.0);
    let m = faer::Mat::<C64>::from_fn(n, n, |i, j| {
        (if i == j { s } else { z }) - C64::new(a[(i, j)], 0.0)
    });
    let bc = faer::Mat::<C64>::from_fn(n, b.ncols(), |i, j| C64::new(b[(i, j)], 0.0));
    let cc = faer::Mat::<C64>::from_fn(c.nrows(), n, |i, j| C64::new(c[(i, j)], 0.0));
    let x = m.partial_piv_lu().solve(&bc);
    &cc * &x
}

fn sigma_max(m: &faer::Mat<C64>) -> f64 {
    m.singular_values().unwrap()[0]
}

#[test]
fn balanced_truncation_obeys_the_twice_the_tail_bound() {
    let mut rng = Rng(3);
    let (n, m, p) = (12, 2, 2);
    let a = hurwitz(&mut rng, n, 0.2);
    let sys = StateSpace::new(a.clone(), rng.mat(n, m), rng.mat(p, n)).unwrap();
    let hsv = hsvd(&sys).unwrap();
    assert!(hsv.windows(2).all(|w| w[0] >= w[1]));
    for r in [2, 5, 8] {
        let red = balred(&sys, r).unwrap();
        let bound = 2.0 * hsv[r..].iter().sum::<f64>();
        let mut worst: f64 = 0.0;
        for k in 0..40 {
            let w = 10f64.powf(-2.0 + 4.0 * k as f64 / 39.0);
            let s = C64::new(0.0, w);
            let d = &tf(&sys.a, &sys.b, &sys.c, s) - &tf(&red.ar, &red.br, &red.cr, s);
            worst = worst.max(sigma_max(&d));
        }
        assert!(
            worst <= bound * (1.0 + 1e-8),
            "r={r}: {worst:e} > {bound:e}"
        );
        // Tr is the first r rows of Tb, and Tr maps the state to the reduced state: Tr T2 = I.
        assert_eq!((red.tr.nrows(), red.tr.ncols()), (r, n));
    }
}

#[test]
fn minreal_removes_hidden_modes_and_keeps_the_transfer_function() {
    let mut rng = Rng(5);
    // Modal form: 3 controllable+observable, 2 uncontrollable, 1 unobservable, then a dense
    // orthogonal similarity hides the structure.
    let n = 6;
    let mut a = Mat::zeros(n, n);
    for (i, l) in [-1.0, -2.0, 0.5, -3.0, 1.0, -4.0].iter().enumerate() {
        a[(i, i)] = *l;
    }
    a[(0, 1)] = 0.7;
    let mut b = rng.mat(n, 2);
    for j in 0..2 {
        b[(3, j)] = 0.0;
        b[(4, j)] = 0.0;
    }
    let mut c = rng.mat(2, n);
    for i in 0..2 {
        c[(i, 5)] = 0.0;
    }
    let t = rng.orthogonal(n);
    let sys = StateSpace::new(&t * &a * t.transpose(), &t * &b, &c * t.transpose()).unwrap();
    let (min, u) = minreal(&sys, 1e-9).unwrap();
    assert_eq!(min.n(), 3);
    assert!(fro(&(&u * u.transpose() - Mat::identity(3, 3))) < 1e-12);
    for w in [0.1, 1.0, 7.0] {
        let s = C64::new(0.3, w);
        let d = &tf(&sys.a, &sys.b, &sys.c, s) - &tf(&min.a, &min.b, &min.c, s);
        assert!(sigma_max(&d) < 1e-10, "w={w}");
    }
    let poles = min.spectrum().unwrap();
    assert_eq!(pole_counts(&poles, 1e-9).unstable, 1);
}

/// Block-diagonal system whose output sees only the unstable block: MSR keeps exactly the
/// unstable modes.
#[test]
fn msr_order_equals_unstable_count_when_c_sees_only_the_unstable_block() {
    let mut rng = Rng(17);
    let (ku, ks, m) = (3, 9, 3);
    let n = ku + ks;
    let mut a = Mat::zeros(n, n);
    let au = Mat::from_fn(ku, ku, |i, j| if i == j { 1.0 + i as f64 } else { 0.0 });
    let at = rng.orthogonal(ku);
    a.as_mut()
        .submatrix_mut(0, 0, ku, ku)
        .copy_from(&at * &au * at.transpose());
    a.as_mut()
        .submatrix_mut(ku, ku, ks, ks)
        .copy_from(hurwitz(&mut rng, ks, 2.0));
    let b = rng.mat(n, m);
    let c = Mat::from_fn(ku, n, |i, j| if i == j { 1.0 } else { 0.0 });
    let sys = StateSpace::new(a.clone(), b.clone(), c).unwrap();
    let res = msr(&sys, &MsrOptions::default()).unwrap();
    assert_eq!(res.open_loop.unstable, ku);
    assert_eq!(res.r_min, ku, "abscissa: {:?}", res.abscissa);
    let acl = &a - &b * &res.kr * &res.tr;
    assert!(spectral_abscissa(acl.as_ref()).unwrap() < 0.0);
}

/// A humanoid-like mechanical system `qdd = -G q + F u` with unstable, unstiffened (double
/// zero, Jordan) and stiff directions, hidden by a rotation of the configuration space.
fn mechanical(rng: &mut Rng, neg: usize, zero: usize, pos: usize, m: usize) -> StateSpace {
    let d = neg + zero + pos;
    let mut g = Mat::zeros(d, d);
    for i in 0..d {
        g[(i, i)] = if i < neg {
            -(1.0 + 3.0 * rng.uniform())
        } else if i < neg + zero {
            0.0
        } else {
            1.0 + 30.0 * rng.uniform()
        };
    }
    let v = rng.orthogonal(d);
    let g = &v * &g * v.transpose();
    let n = 2 * d;
    let mut a = Mat::zeros(n, n);
    for i in 0..d {
        a[(i, d + i)] = 1.0;
        for j in 0..d {
            a[(d + i, j)] = -g[(i, j)];
            // light joint damping on the stiff directions only would break the Jordan blocks
        }
    }
    let f = rng.mat(d, m);
    let mut b = Mat::zeros(n, m);
    b.as_mut().subrows_mut(d, d).copy_from(&f);
    StateSpace::new(a, b, Mat::identity(n, n)).unwrap()
}

#[test]
fn humanoid_like_jordan_blocks_classification_and_msr() {
    let mut rng = Rng(23);
    let (neg, zero, pos) = (4, 3, 5);
    let sys = mechanical(&mut rng, neg, zero, pos, 6);
    let counts = sys.pole_counts(1e-9).unwrap();
    assert_eq!(
        counts,
        PoleCounts {
            unstable: neg,
            stable: neg,
            marginal: 2 * zero + 2 * pos,
            undecided: 0
        }
    );
    let res = msr(&sys, &MsrOptions::default()).unwrap();
    assert_eq!(res.open_loop.unstable, neg);
    assert!(res.r_min >= neg && res.r_min <= sys.n());
    let acl = &sys.a - &sys.b * &res.kr * &res.tr;
    let abscissa = spectral_abscissa(acl.as_ref()).unwrap();
    assert!(abscissa <= 1e-9, "{abscissa:e}");
    assert!(res.hsv.windows(2).all(|w| w[0] >= w[1]));
    assert_eq!(res.abscissa.last().unwrap().0, res.r_min);
    // FBR at r_min matches the MSR reduced model.
    let f = fbr(&sys, res.r_min, 1e-8).unwrap();
    assert!(fro(&(&f.ar - &res.ar)) <= 1e-12 * fro(&res.ar));
    // With scan_all every order up to n is evaluated, and the full-order LQR stabilises.
    let all = msr(
        &sys,
        &MsrOptions {
            scan_all: true,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(all.r_min, res.r_min);
    assert_eq!(all.abscissa.len(), sys.n() - neg + 1);
    assert!(all.abscissa.last().unwrap().1 < 0.0);
}

#[test]
fn msr_error_when_an_unstable_mode_is_uncontrollable() {
    let a = stance::linalg::from_rows(&[&[1.0, 0.0], &[0.0, -1.0]]);
    let b = stance::linalg::from_rows(&[&[0.0], &[1.0]]);
    let sys = StateSpace::new(a, b, Mat::identity(2, 2)).unwrap();
    let e = msr(&sys, &MsrOptions::default()).unwrap_err();
    assert!(matches!(e, LtiError::NoStabilisingSolution { .. }), "{e}");
}

#[test]
fn place_random_multi_input_systems() {
    let mut rng = Rng(29);
    for (n, m) in [(6, 2), (10, 3), (12, 4)] {
        let a = rng.mat(n, n);
        let b = rng.mat(n, m);
        let mut want = Vec::new();
        while want.len() + 2 <= n {
            let re = -1.0 - 3.0 * rng.uniform();
            let im = 2.0 * rng.uniform();
            want.push(C64::new(re, im));
            want.push(C64::new(re, -im));
        }
        while want.len() < n {
            want.push(C64::new(-0.5 - rng.uniform(), 0.0));
        }
        let k = place(a.as_ref(), b.as_ref(), &want).unwrap();
        let got = eigvals((&a - &b * &k).as_ref()).unwrap();
        for w in &want {
            let d = got
                .iter()
                .map(|g| (g - w).norm())
                .fold(f64::INFINITY, f64::min);
            assert!(d < 1e-7, "n={n}: pole {w} missed by {d:e}");
        }
    }
}

#[test]
fn statespace_rejects_inconsistent_shapes() {
    let e = StateSpace::new(Mat::zeros(3, 3), Mat::zeros(2, 1), Mat::zeros(1, 3)).unwrap_err();
    assert!(matches!(e, LtiError::DimensionMismatch { .. }));
    assert!(e.to_string().contains("StateSpace B"), "{e}");
    let e = StateSpace::new(Mat::zeros(3, 3), Mat::zeros(3, 1), Mat::zeros(1, 2)).unwrap_err();
    assert!(e.to_string().contains("3 columns"), "{e}");
    let mut a = Mat::zeros(2, 2);
    a[(0, 1)] = f64::NAN;
    assert!(matches!(
        StateSpace::new(a, Mat::zeros(2, 1), Mat::zeros(1, 2)),
        Err(LtiError::NonFinite { .. })
    ));
}

#[test]
fn empty_and_degenerate_systems_do_not_panic() {
    let sys = StateSpace::new(Mat::zeros(0, 0), Mat::zeros(0, 2), Mat::zeros(1, 0)).unwrap();
    assert!(hsvd(&sys).unwrap().is_empty());
    assert!(eigvals(sys.a.as_ref()).unwrap().is_empty());
    let (min, u) = minreal(&sys, 1e-9).unwrap();
    assert_eq!((min.n(), u.nrows()), (0, 0));
    let res = msr(&sys, &MsrOptions::default()).unwrap();
    assert_eq!(res.r_min, 0);
    assert_eq!(
        place(sys.a.as_ref(), sys.b.as_ref(), &[]).unwrap().nrows(),
        2
    );
    // A stable system needs no reduced controller: r_min = 0.
    let stable = StateSpace::new(
        stance::linalg::from_rows(&[&[-1.0, 0.0], &[0.0, -2.0]]),
        stance::linalg::from_rows(&[&[1.0], &[1.0]]),
        Mat::identity(2, 2),
    )
    .unwrap();
    let res = msr(&stable, &MsrOptions::default()).unwrap();
    assert_eq!(res.r_min, 0);
    assert_eq!((res.kr.nrows(), res.kr.ncols()), (1, 0));
    // ... unless a stability margin beyond the open-loop poles is asked for.
    let res = msr(
        &stable,
        &MsrOptions {
            stability_margin: 1.5,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(res.r_min >= 1);
    assert!(res.closed_loop_poles.iter().all(|p| p.re < -1.5));
    // No inputs: nothing can be placed.
    let no_input = Mat::zeros(2, 0);
    assert!(
        place(
            stable.a.as_ref(),
            no_input.as_ref(),
            &[C64::new(-1.0, 0.0); 2]
        )
        .is_err()
    );
    assert!(balred(&stable, 3).is_err());
}

/// TMSR on the humanoid-like system with a 6-row task output: the loop of Algorithm 3 runs
/// several orders, every order before r_min leaves an unstable closed-loop pole, r_min does not.
#[test]
fn tmsr_with_a_task_output_iterates_until_the_full_loop_is_stable() {
    let mut rng = Rng(31);
    let sys = mechanical(&mut rng, 5, 3, 2, 6);
    let c_task = rng.mat(3, sys.n());
    let opts = MsrOptions::default();
    let res = tmsr(&sys, c_task, &opts).unwrap();
    assert_eq!(res.open_loop.unstable, 5);
    let (last, before) = res.abscissa.split_last().unwrap();
    assert_eq!(last.0, res.r_min);
    assert!(last.1 <= opts.pole_tol);
    for (r, ab) in before {
        assert!(*ab > opts.pole_tol, "order {r} < r_min is stable: {ab}");
    }
    assert_eq!(res.abscissa[0].0, 5);
    assert_eq!((res.kr.nrows(), res.kr.ncols()), (6, res.r_min));
    assert_eq!((res.cr.nrows(), res.cr.ncols()), (3, res.r_min));
    let acl = &sys.a - &sys.b * &res.kr * &res.tr;
    let direct = abscissa_of(&eigvals(acl.as_ref()).unwrap());
    assert!((direct - last.1).abs() < 1e-12);
}

/// Issue 12, item 7: MSR on random stabilisable systems of 400 and 600 states, with a quarter
/// as many inputs as states and a tenth as many outputs (about half the poles unstable). In
/// release the two take about two minutes with the rounding check's reruns (106 s on
/// 2026-12-22), so it is not part of `make test`:
/// `cargo test --release --test lti_properties -- --ignored`.
#[test]
#[ignore = "minutes: run with --release -- --ignored"]
fn msr_decides_on_random_systems_of_400_and_600_states() {
    for n in [400, 600] {
        let mut rng = Rng(0xA5A5_0000 + n as u64);
        let a = Mat::from_fn(n, n, |_, _| rng.normal() / (n as f64).sqrt());
        let b = rng.mat(n, n / 4);
        let c = rng.mat(n / 10, n);
        let sys = StateSpace::new(a, b, c).unwrap();
        let res = msr(&sys, &MsrOptions::default()).expect("random systems are stabilisable");
        assert!(res.decided, "n = {n}: r_min {} undecided", res.r_min);
        assert!(res.r_min >= res.open_loop.unstable && res.r_min <= n);
        let s = res.check_at(res.r_min).unwrap();
        assert!(s.abscissa + s.abscissa_bound < 0.0, "n = {n}: {s:?}");
    }
}
