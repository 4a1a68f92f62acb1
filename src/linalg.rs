//! The one conversion layer between faer (dense factorisations, large products) and nalgebra
//! (small fixed-size geometry), plus the handful of helpers every module needs.

use nalgebra::DMatrix;

/// The dense matrix type of the project's linear algebra.
pub type Mat = faer::Mat<f64>;
/// Complex scalar used for poles.
pub type C64 = faer::c64;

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
}
