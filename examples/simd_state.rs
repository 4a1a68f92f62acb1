//! Whether baseline (legacy SSE) code slows down after a faer call leaves the upper halves of
//! the vector registers dirty, the reason for `linalg::avx2_dispatch!`.
//!
//! `cargo run --release --example simd_state`
//!
//! Times a fixed scalar kernel (column axpys and 2 x 2 rotations, as in a triangular solve)
//! right after each of several faer calls, with and without a `vzeroupper` in between. On the
//! project's Zen 4 VM (2026-12-19) the kernel took 43 us after a square 52 x 52 product, an LU,
//! a QR or the singular values alone, and 195-210 us after a product with a 4-wide operand or
//! an SVD with vectors, 43 us again once `vzeroupper` ran.

#[cfg(target_arch = "x86_64")]
fn main() {
    use faer::Mat;
    use std::hint::black_box;
    use std::time::Instant;

    #[inline(never)]
    fn scalar_kernel(y: &mut [f64], x: &[f64]) -> f64 {
        let mut s = 0.0;
        for r in 0..50 {
            let a = 1e-3 * r as f64;
            for (yi, xi) in y.iter_mut().zip(x) {
                *yi -= a * xi;
            }
            for k in (0..y.len()).step_by(2) {
                let (re, im) = (y[k], y[k + 1]);
                y[k] = re * 0.5 - im * 0.25;
                y[k + 1] = re * 0.25 + im * 0.5;
            }
            s += y[r];
        }
        s
    }

    #[target_feature(enable = "avx")]
    fn zero_upper() {
        core::arch::x86_64::_mm256_zeroupper()
    }

    if !std::is_x86_feature_detected!("avx") {
        println!("no AVX on this CPU: nothing to measure");
        return;
    }
    let n = 52;
    let a = Mat::<f64>::from_fn(n, n, |i, j| {
        ((i * 7 + j * 3) % 11) as f64 / 11.0 + if i == j { 3.0 } else { 0.0 }
    });
    let narrow = Mat::<f64>::from_fn(n, 4, |i, j| (i + j) as f64);
    let calls: [(&str, &dyn Fn()); 6] = [
        ("52 x 52 product", &|| drop(black_box(&a * &a))),
        ("52 x 52 times 52 x 4", &|| drop(black_box(&a * &narrow))),
        ("LU", &|| drop(black_box(a.partial_piv_lu()))),
        ("QR", &|| drop(black_box(a.qr()))),
        ("singular values", &|| drop(black_box(a.singular_values()))),
        ("SVD with vectors", &|| drop(black_box(a.svd()))),
    ];
    let (x, mut y) = (vec![0.5; 2048], vec![0.25; 2048]);
    let mut lines = Vec::new();
    for (name, call) in calls {
        for clear in [false, true] {
            let mut best = f64::INFINITY;
            for _ in 0..200 {
                call();
                if clear {
                    // SAFETY: the CPU has AVX, checked above.
                    unsafe { zero_upper() };
                }
                let t = Instant::now();
                black_box(scalar_kernel(&mut y, &x));
                best = best.min(t.elapsed().as_secs_f64());
            }
            let after = if clear { ", then vzeroupper" } else { "" };
            lines.push(format!("after {name}{after}: {:.1} us", best * 1e6));
        }
    }
    // Printed at the end: the formatting code between measurements stays out of the way.
    for l in lines {
        println!("{l}");
    }
}

#[cfg(not(target_arch = "x86_64"))]
fn main() {
    println!("x86-64 only");
}
