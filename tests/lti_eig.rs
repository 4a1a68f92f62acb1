//! Eigenvalues with error bounds: classification that rounding cannot move (issue 8).

#[path = "common/rng.rs"]
mod rng;
use faer::linalg::solvers::DenseSolveCore;
use rng::Rng;
use stance::linalg::{C64, Mat};
use stance::lti::{
    PoleCounts, StabilityVerdict, eig_bounded, eigvals_unrefined, pole_counts, stability,
};

fn diag(d: &[f64]) -> Mat {
    Mat::from_fn(d.len(), d.len(), |i, j| if i == j { d[i] } else { 0.0 })
}

/// A well-conditioned +1e-3 pole among 49 others of a 50-state matrix with |A|_F = 1e7 is
/// unstable: the old merge radius (1e-7 |A|_F = 1) would have averaged it away.
#[test]
fn a_well_conditioned_slow_pole_in_a_huge_matrix_is_unstable() {
    let mut rng = Rng(5);
    let n = 50;
    let mut d: Vec<f64> = (0..n).map(|i| -1e-4 * (1.0 + i as f64)).collect();
    d[0] = 1e-3;
    d[n - 1] = -1.0e7;
    let q = rng.orthogonal(n);
    let a = &q * diag(&d) * q.transpose();
    let fro = a.norm_l2();
    assert!((fro / 1e7 - 1.0).abs() < 1e-3, "|A|_F = {fro:e}");
    let poles = eig_bounded(a.as_ref()).unwrap();
    let top = poles.last().unwrap();
    assert!((top.value.re - 1e-3).abs() < 1e-7, "{top:?}");
    assert!(top.bound < 1e-7, "{top:?}");
    let counts = pole_counts(&poles, 1e-9);
    assert_eq!(counts.unstable, 1, "{counts:?}");
    assert_eq!(counts.undecided, 0, "{counts:?}");
    // Close well-conditioned neighbours are never moved: every pole is faer's eigenvalue (a
    // second QR implementation) within the two computations' bounds.
    let raw = eigvals_unrefined(a.as_ref()).unwrap();
    for (p, r) in poles.iter().zip(&raw) {
        assert_eq!(p.multiplicity, 1);
        assert!((p.value - r).norm() <= 2.0 * p.bound, "{p:?} vs {r}");
    }
    let s = stability(a.as_ref(), 1e-9).unwrap();
    assert_eq!(s.verdict, StabilityVerdict::Unstable);
    assert!((s.abscissa - 1e-3).abs() < 1e-7);
}

/// 2x2 and 3x3 Jordan blocks at 0 and at +-i w, hidden by a random (non-orthogonal)
/// similarity in a 44-state matrix, are marginal; the rest is classified as built.
#[test]
fn jordan_blocks_hidden_by_a_similarity_are_marginal() {
    let mut rng = Rng(11);
    let n = 44;
    let mut j = Mat::zeros(n, n);
    // 2x2 at 0 (rows 0-1), 3x3 at 0 (2-4), real 4x4 block [[C, I], [0, C]] at +-2i (5-8),
    // real 6x6 (three-fold) at +-0.5i (9-14), then 29 simple poles: 14 stable, 15 unstable.
    j[(0, 1)] = 1.0;
    j[(2, 3)] = 1.0;
    j[(3, 4)] = 1.0;
    let rot = |j: &mut Mat, at: usize, w: f64| {
        j[(at, at + 1)] = w;
        j[(at + 1, at)] = -w;
    };
    rot(&mut j, 5, 2.0);
    rot(&mut j, 7, 2.0);
    j[(5, 7)] = 1.0;
    j[(6, 8)] = 1.0;
    for b in 0..3 {
        rot(&mut j, 9 + 2 * b, 0.5);
    }
    for b in 0..2 {
        j[(9 + 2 * b, 11 + 2 * b)] = 1.0;
        j[(10 + 2 * b, 12 + 2 * b)] = 1.0;
    }
    for (k, i) in (15..n).enumerate() {
        j[(i, i)] = if k < 14 {
            -0.5 - k as f64
        } else {
            0.3 + k as f64
        };
    }
    let t = Mat::identity(n, n) + rng.mat(n, n) * faer::Scale(0.3 / (n as f64).sqrt());
    let tinv = t.partial_piv_lu().inverse();
    let a = &t * &j * &tinv;
    let poles = eig_bounded(a.as_ref()).unwrap();
    let counts = pole_counts(&poles, 1e-9);
    assert_eq!(
        counts,
        PoleCounts {
            unstable: 15,
            stable: 14,
            marginal: 15,
            undecided: 0
        },
        "{:?}",
        poles
            .iter()
            .filter(|p| p.value.re.abs() < 1e-3)
            .collect::<Vec<_>>()
    );
    // The rings really were spread by rounding (otherwise the test proves nothing).
    let raw = eigvals_unrefined(a.as_ref()).unwrap();
    let spread = raw
        .iter()
        .filter(|p| p.norm() < 1e-2)
        .map(|p| p.norm())
        .fold(0.0, f64::max);
    assert!(spread > 1e-9, "rings should be perturbed: {spread:e}");
    // Merged means stay on the imaginary axis and in conjugate pairs.
    for p in poles.iter().filter(|p| p.multiplicity > 1) {
        assert!(p.value.re.abs() < 1e-9, "{p:?}");
        let w = p.value.im.abs();
        assert!(
            w < 1e-9 || (w - 2.0).abs() < 1e-8 || (w - 0.5).abs() < 1e-8,
            "{p:?}"
        );
    }
}

/// A saddle +-1e-6 with orthogonal eigenvectors is one unstable and one stable pole, even in a
/// matrix of norm 1e3 (the old merge radius was 1e-4 there).
#[test]
fn an_orthogonal_saddle_at_1e_minus_6_is_not_merged() {
    let mut rng = Rng(3);
    let n = 10;
    let mut d = vec![1e-6, -1e-6];
    d.extend((0..n - 2).map(|i| -1e3 / (1.0 + i as f64)));
    let q = rng.orthogonal(n);
    let a = &q * diag(&d) * q.transpose();
    let poles = eig_bounded(a.as_ref()).unwrap();
    let counts = pole_counts(&poles, 1e-9);
    assert_eq!(counts.unstable, 1, "{counts:?}");
    assert_eq!(counts.stable, n - 1, "{counts:?}");
    let near: Vec<C64> = poles
        .iter()
        .map(|p| p.value)
        .filter(|v| v.norm() < 1e-3)
        .collect();
    assert_eq!(near.len(), 2);
    assert!(
        near.iter().all(|v| (v.re.abs() - 1e-6).abs() < 1e-11),
        "{near:?}"
    );
}

/// A pole whose disc straddles the tolerance is undecided, and so is the loop's stability.
#[test]
fn a_pole_on_the_tolerance_is_undecided() {
    // [[t, 1e5], [0, -1]] has kappa(t) ~ 1e5; at |A| ~ 1e5 its bound is ~3e-6.
    let a = stance::linalg::from_rows(&[&[1e-9, 1e5], &[0.0, -1.0]]);
    let poles = eig_bounded(a.as_ref()).unwrap();
    let counts = pole_counts(&poles, 1e-9);
    assert_eq!(counts.undecided, 1, "{poles:?}");
    assert_eq!(
        stability(a.as_ref(), 1e-9).unwrap().verdict,
        StabilityVerdict::Undecided
    );
    assert_eq!(
        stability(a.as_ref(), 1e-3).unwrap().verdict,
        StabilityVerdict::Stable
    );
}

/// scipy's eigenvalues and condition numbers (tests/fixtures/eig/make_eig_fixture.py) of two
/// TALOS-sized (46-state) closed loops with |A|_F = 2e5 and 1.8e7: a well-separated real pole
/// at +2.45e-3 that no input reaches, and three double zeros split by rounding.
#[test]
fn talos_sized_closed_loops_agree_with_scipy() {
    let text = std::fs::read_to_string("tests/fixtures/eig/closed_loops.json").unwrap();
    let fx: serde_json::Value = serde_json::from_str(&text).unwrap();
    for (name, case) in fx["cases"].as_object().unwrap() {
        let rows = case["a"].as_array().unwrap();
        let n = rows.len();
        let a = Mat::from_fn(n, n, |i, j| rows[i][j].as_f64().unwrap());
        let poles = eig_bounded(a.as_ref()).unwrap();
        let scipy: Vec<(C64, f64)> = case["eigenvalues"]
            .as_array()
            .unwrap()
            .iter()
            .zip(case["condition"].as_array().unwrap())
            .map(|(e, k)| {
                (
                    C64::new(e[0].as_f64().unwrap(), e[1].as_f64().unwrap()),
                    k.as_f64().unwrap(),
                )
            })
            .collect();
        let unit = (n as f64).sqrt() * f64::EPSILON * case["fro"].as_f64().unwrap();
        // Every simple pole of ours is one of scipy's within both bounds, with the same
        // condition number to 10 %.
        for p in poles.iter().filter(|p| p.multiplicity == 1) {
            let (v, k) = scipy
                .iter()
                .min_by(|x, y| (x.0 - p.value).norm().total_cmp(&(y.0 - p.value).norm()))
                .unwrap();
            let gap = (v - p.value).norm();
            assert!(
                gap <= p.bound + k * unit + 1e-15,
                "{name}: {p:?} vs scipy {v} (cond {k:e})"
            );
            // A (nearly) multiple eigenvalue's vectors are not unique, nor its condition.
            let isolated = scipy
                .iter()
                .filter(|(w, _)| (w - v).norm() > 0.0)
                .all(|(w, _)| (w - v).norm() > 1e-6 * v.norm().max(1.0));
            if isolated {
                assert!(
                    (p.cond / k - 1.0).abs() < 0.1,
                    "{name}: {p:?} vs cond {k:e}"
                );
            }
        }
        let counts = pole_counts(&poles, 1e-9);
        let weak = case["weak_pole"].as_f64().unwrap();
        let top = poles.last().unwrap();
        assert!((top.value.re - weak).abs() < 1e-4 * weak, "{name}: {top:?}");
        assert_eq!(counts.unstable, 1, "{name}: {counts:?}");
        // The six split zeros are one ring; at |A| = 1.8e7 its mean is known only to about
        // |P| u |A| = 4e-9 |P|, so it may be undecided at 1e-9 but is marginal at 1e-6.
        let ring = poles
            .iter()
            .find(|p| p.multiplicity > 1)
            .expect("a merged ring");
        assert_eq!(ring.multiplicity, 6, "{name}: {ring:?}");
        assert!(
            ring.value.re.abs() < 1e-8 && ring.value.im == 0.0,
            "{name}: {ring:?}"
        );
        let loose = pole_counts(&poles, 1e-6);
        assert_eq!(
            (loose.unstable, loose.marginal, loose.undecided),
            (1, 6, 0),
            "{name}"
        );
        // The unstable pole decides the loop at any tolerance below it.
        assert_eq!(
            stability(a.as_ref(), 1e-9).unwrap().verdict,
            StabilityVerdict::Unstable
        );
    }
}
