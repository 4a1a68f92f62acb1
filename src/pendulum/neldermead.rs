//! Nelder-Mead simplex minimisation through argmin (standard coefficients 1, 2, 1/2, 1/2).

use argmin::core::{CostFunction, Error, Executor, State};
use argmin::solver::neldermead::NelderMead;
use std::cell::RefCell;
use std::rc::Rc;

/// The objective as argmin sees it; `RefCell` because pose costs memoise (`FnMut`).
struct Objective<F>(Rc<RefCell<F>>);

impl<F: FnMut(&[f64]) -> f64> CostFunction for Objective<F> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, p: &Vec<f64>) -> Result<f64, Error> {
        Ok((self.0.borrow_mut())(p))
    }
}

/// Minimises `f` from the simplex `x0 + step e_j`; returns the best point and value after at
/// most `max_iters` iterations or once the standard deviation of the simplex's values drops
/// below `f_tol` (0: run all iterations).
pub fn minimize<F: FnMut(&[f64]) -> f64>(
    f: F,
    x0: &[f64],
    step: f64,
    max_iters: u64,
    f_tol: f64,
) -> (Vec<f64>, f64) {
    let d = x0.len();
    let f = Rc::new(RefCell::new(f));
    let eval = |x: &[f64]| (f.borrow_mut())(x);
    if d == 0 || max_iters == 0 {
        return (x0.to_vec(), eval(x0));
    }
    let mut simplex = vec![x0.to_vec()];
    for j in 0..d {
        let mut v = x0.to_vec();
        v[j] += step;
        simplex.push(v);
    }
    let solver = match NelderMead::new(simplex).with_sd_tolerance(f_tol.max(0.0)) {
        Ok(s) => s,
        Err(_) => unreachable!("a non-negative tolerance is accepted"),
    };
    let result = Executor::new(Objective(Rc::clone(&f)), solver)
        .configure(|state| state.max_iters(max_iters))
        .run();
    match result {
        Ok(res) => {
            let state = res.state();
            let best = state
                .get_best_param()
                .cloned()
                .unwrap_or_else(|| x0.to_vec());
            (best, state.get_best_cost())
        }
        // The objective never fails; argmin can only refuse a degenerate set-up, and then the
        // starting point is the honest answer.
        Err(_) => (x0.to_vec(), eval(x0)),
    }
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
