//! Minimal realisation of the welded robot (docs/conventions.md): `N` an orthonormal basis of the
//! null space of `Jc` (nv x (nv - k)), `Um = blkdiag(N^T, N^T)`, `{Um A Um^T, Um B}`. The
//! subspace `[N z; N w]` is invariant under `A` because `Jc qdd(q, 0) = 0` for all `q` gives
//! `Jc A_qq = 0` at equilibrium, so nothing is lost: the other `2k` eigenvalues of `A` are 0.

use super::HumanoidError;
use super::linearize::LinearModel;
use crate::linalg::Mat;

#[derive(Clone, Debug)]
pub struct MinimalModel {
    /// 2(nv-k) x 2(nv-k).
    pub a: Mat,
    /// 2(nv-k) x na.
    pub b: Mat,
    /// `x_m = Um x` (2(nv-k) x 2nv, orthonormal rows); outputs map as `C_m = C Um^T`.
    pub um: Mat,
    /// Null-space basis of `Jc` (nv x (nv-k)).
    pub null_basis: Mat,
    /// Numerical rank of `Jc`.
    pub constraint_rank: usize,
}

impl MinimalModel {
    pub fn n(&self) -> usize {
        self.a.nrows()
    }

    /// `C Um^T` for an output matrix on the full state.
    pub fn output(&self, c: &Mat) -> Mat {
        c * self.um.transpose()
    }
}

/// Relative singular-value threshold below which `Jc` is rank deficient.
pub const CONSTRAINT_RANK_RTOL: f64 = 1e-10;

pub fn minimal_realization(lin: &LinearModel) -> Result<MinimalModel, HumanoidError> {
    let nv = lin.nv;
    let svd = lin
        .jc
        .svd()
        .map_err(|_| HumanoidError::Numerics("SVD of the contact Jacobian failed".into()))?;
    let s = svd.S().column_vector();
    let smax = if s.nrows() > 0 { s[0] } else { 0.0 };
    let rank = (0..s.nrows())
        .filter(|&i| s[i] > CONSTRAINT_RANK_RTOL * smax)
        .count();
    let v = svd.V();
    let nn = nv - rank;
    let null_basis = Mat::from_fn(nv, nn, |i, j| v[(i, rank + j)]);
    let mut um = Mat::zeros(2 * nn, 2 * nv);
    for i in 0..nn {
        for j in 0..nv {
            um[(i, j)] = null_basis[(j, i)];
            um[(nn + i, nv + j)] = null_basis[(j, i)];
        }
    }
    let a = &um * &lin.a * um.transpose();
    let b = &um * &lin.b;
    Ok(MinimalModel {
        a,
        b,
        um,
        null_basis,
        constraint_rank: rank,
    })
}
