//! Nelder-Mead simplex minimisation (standard coefficients 1, 2, 1/2, 1/2).
//!
//! Why not argmin's: argmin 0.11 builds `argmin-math` without its `vec` backend and its nalgebra
//! backend stops at 0.34, so no parameter type of this crate implements its vector traits.
//! Adding `argmin-math = { version = "0.5", features = ["vec"] }` to Cargo.toml would allow it.

/// Minimises `f` from the simplex `x0 + step e_j`; returns the best point and value after at
/// most `max_iters` iterations or once the simplex's value spread drops below `f_tol`.
pub fn minimize<F: FnMut(&[f64]) -> f64>(
    mut f: F,
    x0: &[f64],
    step: f64,
    max_iters: u64,
    f_tol: f64,
) -> (Vec<f64>, f64) {
    let d = x0.len();
    let mut pts: Vec<(Vec<f64>, f64)> = Vec::with_capacity(d + 1);
    pts.push((x0.to_vec(), f(x0)));
    if d == 0 {
        return pts.remove(0);
    }
    for j in 0..d {
        let mut v = x0.to_vec();
        v[j] += step;
        let fv = f(&v);
        pts.push((v, fv));
    }
    for _ in 0..max_iters {
        pts.sort_by(|a, b| a.1.total_cmp(&b.1));
        if (pts[d].1 - pts[0].1).abs() <= f_tol {
            break;
        }
        let centroid: Vec<f64> = (0..d)
            .map(|j| pts[..d].iter().map(|p| p.0[j]).sum::<f64>() / d as f64)
            .collect();
        let along = |t: f64| -> Vec<f64> {
            (0..d)
                .map(|j| centroid[j] + t * (pts[d].0[j] - centroid[j]))
                .collect()
        };
        let xr = along(-1.0);
        let fr = f(&xr);
        if fr < pts[0].1 {
            let xe = along(-2.0);
            let fe = f(&xe);
            pts[d] = if fe < fr { (xe, fe) } else { (xr, fr) };
        } else if fr < pts[d - 1].1 {
            pts[d] = (xr, fr);
        } else {
            let (xc, fc) = if fr < pts[d].1 {
                let xc = along(-0.5);
                let fc = f(&xc);
                (xc, fc)
            } else {
                let xc = along(0.5);
                let fc = f(&xc);
                (xc, fc)
            };
            if fc < pts[d].1.min(fr) {
                pts[d] = (xc, fc);
            } else {
                let best = pts[0].0.clone();
                for p in pts.iter_mut().skip(1) {
                    let v: Vec<f64> = (0..d).map(|j| best[j] + 0.5 * (p.0[j] - best[j])).collect();
                    let fv = f(&v);
                    *p = (v, fv);
                }
            }
        }
    }
    pts.sort_by(|a, b| a.1.total_cmp(&b.1));
    pts.remove(0)
}

#[cfg(test)]
mod tests {
    #[test]
    fn finds_the_rosenbrock_minimum() {
        let rosen = |x: &[f64]| (1.0 - x[0]).powi(2) + 100.0 * (x[1] - x[0] * x[0]).powi(2);
        let (x, fx) = super::minimize(rosen, &[-1.2, 1.0], 0.5, 2000, 1e-16);
        assert!(fx < 1e-8, "f = {fx}");
        assert!(
            (x[0] - 1.0).abs() < 1e-3 && (x[1] - 1.0).abs() < 1e-3,
            "x = {x:?}"
        );
    }
}
