//! `stance::lti` against scipy / python-control references in
//! `tests/fixtures/lti/reference.json` (regenerate with
//! `python3 tests/fixtures/lti/make_fixtures.py`; see the script for what each reference is).

use serde_json::Value;
use stance::linalg::{C64, Mat};
use stance::lti::*;

fn fixtures() -> Value {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/lti/reference.json"
    );
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn mat(v: &Value) -> Mat {
    let rows = v.as_array().unwrap();
    let ncols = rows.first().map_or(0, |r| r.as_array().unwrap().len());
    Mat::from_fn(rows.len(), ncols, |i, j| rows[i][j].as_f64().unwrap())
}

fn cplx(v: &Value) -> Vec<C64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|p| C64::new(p[0].as_f64().unwrap(), p[1].as_f64().unwrap()))
        .collect()
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn rel(a: &Mat, b: &Mat) -> f64 {
    (a - b).norm_l2() / b.norm_l2().max(f64::MIN_POSITIVE)
}

/// Largest distance between two pole sets under greedy nearest matching.
fn pole_distance(want: &[C64], got: &[C64]) -> f64 {
    assert_eq!(want.len(), got.len());
    let mut free = got.to_vec();
    let mut worst: f64 = 0.0;
    for w in want {
        let (i, d) = free
            .iter()
            .enumerate()
            .map(|(i, g)| (i, (g - w).norm()))
            .min_by(|x, y| x.1.total_cmp(&y.1))
            .unwrap();
        worst = worst.max(d);
        free.swap_remove(i);
    }
    worst
}

#[test]
fn lyap_matches_scipy() {
    for case in fixtures()["lyap"].as_array().unwrap() {
        let x = lyap(mat(&case["a"]).as_ref(), mat(&case["q"]).as_ref()).unwrap();
        let e = rel(&x, &mat(&case["x"]));
        assert!(e < 1e-10, "seed {}: {e:e}", case["seed"]);
    }
}

#[test]
fn care_and_lqr_match_scipy_and_python_control() {
    let f = fixtures();
    for case in f["care"].as_array().unwrap() {
        let (a, b, q, r) = (
            mat(&case["a"]),
            mat(&case["b"]),
            mat(&case["q"]),
            mat(&case["r"]),
        );
        let x = care(a.as_ref(), b.as_ref(), q.as_ref(), r.as_ref()).unwrap();
        let e = rel(&x, &mat(&case["x"]));
        assert!(e < 1e-9, "care seed {}: {e:e}", case["seed"]);
    }
    for case in f["lqr"].as_array().unwrap() {
        let (a, b, q, r) = (
            mat(&case["a"]),
            mat(&case["b"]),
            mat(&case["q"]),
            mat(&case["r"]),
        );
        let l = lqr(a.as_ref(), b.as_ref(), q.as_ref(), r.as_ref()).unwrap();
        assert!(
            rel(&l.k, &mat(&case["k"])) < 1e-9,
            "lqr K seed {}",
            case["seed"]
        );
        assert!(
            rel(&l.s, &mat(&case["s"])) < 1e-9,
            "lqr S seed {}",
            case["seed"]
        );
        let d = pole_distance(&cplx(&case["poles"]), &l.poles);
        assert!(d < 1e-9, "lqr poles seed {}: {d:e}", case["seed"]);
    }
}

#[test]
fn hsvd_matches_sqrt_eig_pq() {
    for case in fixtures()["hsvd"].as_array().unwrap() {
        let sys = StateSpace::new(mat(&case["a"]), mat(&case["b"]), mat(&case["c"])).unwrap();
        let ours = hsvd(&sys).unwrap();
        let want = floats(&case["hsv"]);
        for (o, w) in ours.iter().zip(&want) {
            assert!(
                (o - w).abs() < 1e-9 * want[0],
                "seed {}: {o:e} vs {w:e}",
                case["seed"]
            );
        }
    }
}

#[test]
fn balred_matches_a_numpy_transcription_of_algorithm_1() {
    for case in fixtures()["balred"].as_array().unwrap() {
        let sys = StateSpace::new(mat(&case["a"]), mat(&case["b"]), mat(&case["c"])).unwrap();
        let r = case["r"].as_u64().unwrap() as usize;
        let red = balred(&sys, r).unwrap();
        let want = floats(&case["hsv"]);
        for (o, w) in red.hsv.iter().zip(&want) {
            assert!((o - w).abs() < 1e-9 * want[0]);
        }
        let d = pole_distance(
            &cplx(&case["reduced_poles"]),
            &eigvals(red.ar.as_ref()).unwrap(),
        );
        assert!(d < 1e-8, "seed {}: reduced poles {d:e}", case["seed"]);
        // Transfer function of the reduced model (basis independent).
        for (k, w) in floats(&case["freqs"]).iter().enumerate() {
            let n = r;
            let s = C64::new(0.0, *w);
            let m = faer::Mat::<C64>::from_fn(n, n, |i, j| {
                (if i == j { s } else { C64::new(0.0, 0.0) }) - C64::new(red.ar[(i, j)], 0.0)
            });
            let bc =
                faer::Mat::<C64>::from_fn(n, red.br.ncols(), |i, j| C64::new(red.br[(i, j)], 0.0));
            let cc =
                faer::Mat::<C64>::from_fn(red.cr.nrows(), n, |i, j| C64::new(red.cr[(i, j)], 0.0));
            use faer::linalg::solvers::Solve;
            let g = &cc * m.partial_piv_lu().solve(&bc);
            let (gre, gim) = (mat(&case["g_re"][k]), mat(&case["g_im"][k]));
            for i in 0..g.nrows() {
                for j in 0..g.ncols() {
                    let diff = (g[(i, j)] - C64::new(gre[(i, j)], gim[(i, j)])).norm();
                    assert!(
                        diff < 1e-9 * (1.0 + gre.norm_l2() + gim.norm_l2()),
                        "G({w}) [{i},{j}]"
                    );
                }
            }
        }
        // Tr is the first r rows of Tb.
        assert!(rel(&red.tr, &red.tb.as_ref().subrows(0, r).to_owned()) == 0.0);
    }
}

#[test]
fn place_matches_scipy() {
    for case in fixtures()["place"].as_array().unwrap() {
        let (a, b) = (mat(&case["a"]), mat(&case["b"]));
        let want = cplx(&case["poles"]);
        let k = place(a.as_ref(), b.as_ref(), &want).unwrap();
        let got = eigvals((&a - &b * &k).as_ref()).unwrap();
        let d = pole_distance(&want, &got);
        assert!(d < 1e-8, "seed {}: {d:e}", case["seed"]);
        assert!(pole_distance(&cplx(&case["computed_poles"]), &got) < 1e-7);
        if b.ncols() == 1 {
            // Single input: the gain is unique.
            assert!(rel(&k, &mat(&case["k"])) < 1e-8, "seed {}", case["seed"]);
        }
    }
}

#[test]
fn msr_matches_a_numpy_transcription_of_algorithms_2_and_3() {
    for case in fixtures()["msr"].as_array().unwrap() {
        let sys = StateSpace::new(mat(&case["a"]), mat(&case["b"]), mat(&case["c"])).unwrap();
        let res = msr(&sys, &MsrOptions::default()).unwrap();
        let seed = &case["seed"];
        assert_eq!(
            res.open_loop.unstable as u64,
            case["n_unstable"].as_u64().unwrap()
        );
        assert_eq!(
            res.r_min as u64,
            case["r_min"].as_u64().unwrap(),
            "seed {seed}"
        );
        let want = case["abscissa"].as_array().unwrap();
        assert_eq!(res.abscissa.len(), want.len());
        for ((r, ab), w) in res.abscissa.iter().zip(want) {
            assert_eq!(*r as u64, w[0].as_u64().unwrap());
            let wa = w[1].as_f64().unwrap();
            assert!(
                (ab - wa).abs() < 1e-6 * (1.0 + wa.abs()),
                "seed {seed} r {r}: {ab} vs {wa}"
            );
        }
        let hsv = floats(&case["hsv"]);
        for (o, w) in res.hsv.iter().zip(&hsv) {
            assert!(
                (o - w).abs() < 1e-7 * hsv[0],
                "seed {seed}: hsv {o:e} vs {w:e}"
            );
        }
        let d = pole_distance(
            &cplx(&case["fbr_reduced_poles"]),
            &eigvals(res.ar.as_ref()).unwrap(),
        );
        assert!(d < 1e-6, "seed {seed}: FBR reduced poles {d:e}");
    }
}
