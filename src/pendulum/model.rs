//! The planar n-link chain standing on its ankle: mass matrix, Coriolis/centrifugal and gravity
//! terms, CoM and its Jacobian, stick-figure points, and the joint-locked one-link lumping.
//!
//! The Lagrangian is written in absolute link angles `phi = L theta`, where it has the classic
//! chain form `M_phi[i][k] = A_ik cos(phi_i - phi_k)`, and mapped to `theta` by `M = L^T M_phi L`,
//! `H = L^T C_phi`, `Phi = L^T G_phi` (torques conjugate to `theta`).

// Index loops mirror the textbook formulas over links and stages.
#![allow(clippy::needless_range_loop)]

use nalgebra::{DMatrix, DVector, Vector2};
use serde::{Deserialize, Serialize};

use super::{PendulumError, Result};

/// Runs `$body` with `$n` bound to a literal for the common link counts (1 to 4) and to the
/// runtime value otherwise: the `#[inline(always)]` kernels then see a constant and unroll.
/// Same arithmetic in the same order either way, so results are bit-identical.
macro_rules! with_const_n {
    ($value:expr, |$n:ident| $body:expr) => {
        match $value {
            1 => {
                let $n = 1;
                $body
            }
            2 => {
                let $n = 2;
                $body
            }
            3 => {
                let $n = 3;
                $body
            }
            4 => {
                let $n = 4;
                $body
            }
            other => {
                let $n = other;
                $body
            }
        }
    };
}
pub(crate) use with_const_n;

/// One rigid link: mass (kg), inertia about its own CoM (kg m^2), length from its lower joint to
/// the next joint (m), and distance `lc` from its lower joint to its CoM (m).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Link {
    pub mass: f64,
    pub inertia: f64,
    pub length: f64,
    pub lc: f64,
}

/// An n-link planar chain from the ankle up (any n >= 1).
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    links: Vec<Link>,
    g: f64,
    /// `s_j`: sign of joint j in `L` (alternating +1, -1, +1, ...).
    signs: Vec<f64>,
    /// `h_k = m_k lc_k + l_k sum_{j>k} m_j`: first mass moment carried along link k.
    h: Vec<f64>,
    /// `A` of `M_phi`, row-major n x n (diagonal = inertia about the lower joint plus the mass
    /// carried above).
    a: Vec<f64>,
    total_mass: f64,
}

impl Model {
    /// A chain from links (ankle first). Masses and lengths must be positive, `0 <= lc <= length`
    /// is not required (a CoM may lie off the joint segment), inertias non-negative.
    pub fn new(links: Vec<Link>, g: f64) -> Result<Self> {
        if links.is_empty() {
            return Err(PendulumError::InvalidLink {
                index: 0,
                what: "need at least one link".into(),
            });
        }
        for (i, l) in links.iter().enumerate() {
            let ok = l.mass > 0.0 && l.inertia >= 0.0 && l.length > 0.0 && l.lc.is_finite();
            if !ok || !l.mass.is_finite() || !l.inertia.is_finite() || !l.length.is_finite() {
                return Err(PendulumError::InvalidLink {
                    index: i,
                    what: format!("need mass > 0, inertia >= 0, length > 0, finite lc; got {l:?}"),
                });
            }
        }
        if !(g > 0.0 && g.is_finite()) {
            return Err(PendulumError::Settings(format!(
                "g must be positive, got {g}"
            )));
        }
        let n = links.len();
        let signs = (0..n)
            .map(|j| if j % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        let above = |k: usize| links[k + 1..].iter().map(|l| l.mass).sum::<f64>();
        let h: Vec<f64> = (0..n)
            .map(|k| links[k].mass * links[k].lc + links[k].length * above(k))
            .collect();
        let mut a = vec![0.0; n * n];
        for i in 0..n {
            for k in 0..n {
                a[i * n + k] = if i == k {
                    let l = &links[i];
                    l.inertia + l.mass * l.lc * l.lc + l.length * l.length * above(i)
                } else {
                    let (lo, hi) = (i.min(k), i.max(k));
                    links[lo].length * h[hi]
                };
            }
        }
        let total_mass = links.iter().map(|l| l.mass).sum();
        Ok(Self {
            links,
            g,
            signs,
            h,
            a,
            total_mass,
        })
    }

    /// The Atlas three-link model of the paper's Table I (shank, thigh, torso).
    pub fn atlas3(g: f64) -> Result<Self> {
        let link = |mass, inertia, length, lc| Link {
            mass,
            inertia,
            length,
            lc,
        };
        Self::new(
            vec![
                link(8.934, 0.163, 0.422, 0.230),
                link(17.093, 0.311, 0.424, 0.199),
                link(61.990, 3.420, 0.752, 0.322),
            ],
            g,
        )
    }

    /// A named link set (`"atlas3"`).
    pub fn from_name(name: &str, g: f64) -> Result<Self> {
        match name {
            "atlas3" => Self::atlas3(g),
            other => Err(PendulumError::UnknownLinks(other.to_string())),
        }
    }

    pub fn n(&self) -> usize {
        self.links.len()
    }
    pub fn links(&self) -> &[Link] {
        &self.links
    }
    pub fn g(&self) -> f64 {
        self.g
    }
    pub fn total_mass(&self) -> f64 {
        self.total_mass
    }
    /// Signs `s_j` of the joints in `L`.
    pub fn signs(&self) -> &[f64] {
        &self.signs
    }
    /// First mass moments `h_k` (kg m): `m x_com = sum h_k sin phi_k`, `m y_com = sum h_k cos phi_k`.
    pub fn mass_moments(&self) -> &[f64] {
        &self.h
    }
    /// Coefficients `A_ik` of `M_phi = [A_ik cos(phi_i - phi_k)]`, row-major.
    pub(crate) fn a_coeffs(&self) -> &[f64] {
        &self.a
    }

    /// Checks a configuration vector's length.
    pub fn check_len(&self, v: &[f64]) -> Result<()> {
        if v.len() != self.n() {
            return Err(PendulumError::WrongLength {
                expected: self.n(),
                got: v.len(),
            });
        }
        Ok(())
    }

    /// The constant map `L` from `theta` to absolute link angles.
    pub fn l_matrix(&self) -> DMatrix<f64> {
        let n = self.n();
        DMatrix::from_fn(n, n, |i, j| if j <= i { self.signs[j] } else { 0.0 })
    }

    /// `phi = L theta` (prefix sums with joint signs); also maps rates.
    #[inline(always)]
    pub fn absolute(&self, theta: &[f64], phi: &mut [f64]) {
        let mut acc = 0.0;
        for j in 0..theta.len() {
            acc += self.signs[j] * theta[j];
            phi[j] = acc;
        }
    }
    /// `theta = L^-1 phi`.
    #[inline(always)]
    pub fn relative(&self, phi: &[f64], theta: &mut [f64]) {
        let mut prev = 0.0;
        for j in 0..phi.len() {
            theta[j] = self.signs[j] * (phi[j] - prev);
            prev = phi[j];
        }
    }
    /// `L^T v` (suffix sums with joint signs): maps absolute-angle forces to joint torques.
    pub fn l_transpose(&self, v: &[f64], out: &mut [f64]) {
        let mut acc = 0.0;
        for j in (0..v.len()).rev() {
            acc += v[j];
            out[j] = self.signs[j] * acc;
        }
    }
    /// `L^-T tau`: joint torques to generalised forces on absolute angles.
    #[inline(always)]
    pub fn l_inv_transpose(&self, tau: &[f64], out: &mut [f64]) {
        let n = tau.len();
        for j in 0..n {
            let next = if j + 1 < n {
                self.signs[j + 1] * tau[j + 1]
            } else {
                0.0
            };
            out[j] = self.signs[j] * tau[j] - next;
        }
    }

    /// Absolute link angles as a vector.
    pub fn absolute_angles(&self, theta: &[f64]) -> Result<Vec<f64>> {
        self.check_len(theta)?;
        let mut phi = vec![0.0; self.n()];
        self.absolute(theta, &mut phi);
        Ok(phi)
    }

    /// `M_phi` in absolute angles.
    fn mass_matrix_phi(&self, phi: &[f64]) -> DMatrix<f64> {
        let n = self.n();
        DMatrix::from_fn(n, n, |i, k| self.a[i * n + k] * (phi[i] - phi[k]).cos())
    }

    /// Inertia matrix `M(theta) = L^T M_phi L` (symmetric positive definite).
    pub fn mass_matrix(&self, theta: &[f64]) -> Result<DMatrix<f64>> {
        let phi = self.absolute_angles(theta)?;
        let l = self.l_matrix();
        Ok(l.transpose() * self.mass_matrix_phi(&phi) * l)
    }

    /// Coriolis and centrifugal terms `H(theta, thetadot)`.
    pub fn coriolis(&self, theta: &[f64], thetadot: &[f64]) -> Result<DVector<f64>> {
        self.check_len(thetadot)?;
        let phi = self.absolute_angles(theta)?;
        let phid = self.absolute_angles(thetadot)?;
        let n = self.n();
        let c: Vec<f64> = (0..n)
            .map(|i| {
                (0..n)
                    .map(|k| self.a[i * n + k] * (phi[i] - phi[k]).sin() * phid[k] * phid[k])
                    .sum()
            })
            .collect();
        let mut out = vec![0.0; n];
        self.l_transpose(&c, &mut out);
        Ok(DVector::from_vec(out))
    }

    /// Gravity terms `Phi(theta) = dV/dtheta`; at rest `tau = Phi` holds the pose.
    pub fn gravity(&self, theta: &[f64]) -> Result<DVector<f64>> {
        let phi = self.absolute_angles(theta)?;
        let gp: Vec<f64> = (0..self.n())
            .map(|k| -self.g * self.h[k] * phi[k].sin())
            .collect();
        let mut out = vec![0.0; self.n()];
        self.l_transpose(&gp, &mut out);
        Ok(DVector::from_vec(out))
    }

    /// `dPhi/dtheta = L^T diag(-g h_k cos phi_k) L` (the gravity stiffness used by the LQR design).
    pub fn gravity_jacobian(&self, theta: &[f64]) -> Result<DMatrix<f64>> {
        let phi = self.absolute_angles(theta)?;
        let l = self.l_matrix();
        let d = DMatrix::from_diagonal(&DVector::from_iterator(
            self.n(),
            (0..self.n()).map(|k| -self.g * self.h[k] * phi[k].cos()),
        ));
        Ok(l.transpose() * d * l)
    }

    /// Potential energy `V = g sum m_i y_ci` (J).
    pub fn potential_energy(&self, theta: &[f64]) -> Result<f64> {
        Ok(self.g * self.total_mass * self.com(theta)?.y)
    }

    /// Kinetic energy `thetadot^T M thetadot / 2` (J).
    pub fn kinetic_energy(&self, theta: &[f64], thetadot: &[f64]) -> Result<f64> {
        self.check_len(thetadot)?;
        let m = self.mass_matrix(theta)?;
        let v = DVector::from_column_slice(thetadot);
        Ok(0.5 * v.dot(&(m * &v)))
    }

    /// Whole-body CoM `(x, y)` (m).
    pub fn com(&self, theta: &[f64]) -> Result<Vector2<f64>> {
        let phi = self.absolute_angles(theta)?;
        Ok(self.com_phi(&phi))
    }
    pub(crate) fn com_phi(&self, phi: &[f64]) -> Vector2<f64> {
        let (mut x, mut y) = (0.0, 0.0);
        for k in 0..phi.len() {
            x += self.h[k] * phi[k].sin();
            y += self.h[k] * phi[k].cos();
        }
        Vector2::new(x, y) / self.total_mass
    }

    /// CoM Jacobian `d(x_com, y_com)/dtheta` (2 x n).
    pub fn com_jacobian(&self, theta: &[f64]) -> Result<DMatrix<f64>> {
        let phi = self.absolute_angles(theta)?;
        let n = self.n();
        let jphi = DMatrix::from_fn(2, n, |r, k| {
            let v = if r == 0 { phi[k].cos() } else { -phi[k].sin() };
            self.h[k] * v / self.total_mass
        });
        Ok(jphi * self.l_matrix())
    }

    /// x-row of the CoM Jacobian (1 x n as a vector).
    pub fn com_jacobian_x(&self, theta: &[f64]) -> Result<DVector<f64>> {
        Ok(self.com_jacobian(theta)?.row(0).transpose())
    }

    /// Joint positions from the ankle (index 0, the origin) to the tip of the last link (n + 1).
    pub fn joint_positions(&self, theta: &[f64]) -> Result<Vec<Vector2<f64>>> {
        let phi = self.absolute_angles(theta)?;
        let mut p = Vector2::zeros();
        let mut out = vec![p];
        for (k, l) in self.links.iter().enumerate() {
            p += l.length * Vector2::new(phi[k].sin(), phi[k].cos());
            out.push(p);
        }
        Ok(out)
    }

    /// Link CoM positions.
    pub fn link_coms(&self, theta: &[f64]) -> Result<Vec<Vector2<f64>>> {
        let joints = self.joint_positions(theta)?;
        let phi = self.absolute_angles(theta)?;
        Ok((0..self.n())
            .map(|k| joints[k] + self.links[k].lc * Vector2::new(phi[k].sin(), phi[k].cos()))
            .collect())
    }

    /// Composite inertia of the whole chain about the ankle in a given pose (kg m^2).
    pub fn inertia_about_ankle(&self, theta: &[f64]) -> Result<f64> {
        let coms = self.link_coms(theta)?;
        Ok(self
            .links
            .iter()
            .zip(&coms)
            .map(|(l, c)| l.inertia + l.mass * c.norm_squared())
            .sum())
    }

    /// The joint-locked lumping: one rigid link with the whole mass, its CoM at the chain's CoM
    /// (so `lc = |c|`) and the composite inertia about the ankle. Returns the model and its angle
    /// `theta = atan2(x_com, y_com)`. The link length is the ankle-to-tip distance (for drawing).
    pub fn locked(&self, theta: &[f64]) -> Result<(Model, f64)> {
        let c = self.com(theta)?;
        let lc = c.norm();
        let i_ankle = self.inertia_about_ankle(theta)?;
        let tip = *self.joint_positions(theta)?.last().unwrap_or(&c);
        let link = Link {
            mass: self.total_mass,
            inertia: (i_ankle - self.total_mass * lc * lc).max(0.0),
            length: tip.norm().max(lc).max(1e-9),
            lc,
        };
        Ok((Model::new(vec![link], self.g)?, c.x.atan2(c.y)))
    }
}

/// `(sin x, cos x)` in one libm call where the C library has `sincos` (glibc computes both
/// with the same routines as its `sin` and `cos`, so the bits are theirs: a unit test checks);
/// `f64::sin_cos` (two calls) elsewhere. A quarter of a bisection's time was these two calls.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        unsafe extern "C" {
            fn sincos(x: f64, s: *mut f64, c: *mut f64);
        }
        let (mut s, mut c) = (0.0, 0.0);
        // SAFETY: glibc's sincos writes one f64 through each valid, exclusive pointer.
        unsafe { sincos(x, &mut s, &mut c) };
        (s, c)
    }
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    {
        x.sin_cos()
    }
}

/// Allocation-free evaluation of the dynamics at one state, for the RK4 inner loop.
///
/// After [`Dynamics::eval`]: `phi`, `phid`, the `L D L^T` factors of `M_phi`, the drift
/// `b = C_phi + G_phi`, and the affine map of the vertical GRF in the joint torques,
/// `fy = f0 + c^T tau` (see `grf.rs`).
#[derive(Debug, Clone)]
pub struct Dynamics {
    n: usize,
    pub phi: Vec<f64>,
    pub phid: Vec<f64>,
    sin: Vec<f64>,
    cos: Vec<f64>,
    ldlt: Vec<f64>,
    ldlt_inv_diag: Vec<f64>,
    pub drift: Vec<f64>,
    /// `fy = f0 + c . tau`
    pub f0: f64,
    pub c: Vec<f64>,
    tmp: Vec<f64>,
    tmp2: Vec<f64>,
}

impl Dynamics {
    pub fn new(n: usize) -> Self {
        Self {
            n,
            phi: vec![0.0; n],
            phid: vec![0.0; n],
            sin: vec![0.0; n],
            cos: vec![0.0; n],
            ldlt: vec![0.0; n * n],
            ldlt_inv_diag: vec![0.0; n],
            drift: vec![0.0; n],
            f0: 0.0,
            c: vec![0.0; n],
            tmp: vec![0.0; n],
            tmp2: vec![0.0; n],
        }
    }

    /// Evaluates everything that depends on the state only. Returns false if `M_phi` is not
    /// positive definite (cannot happen for valid links, but NaN states can produce it).
    pub fn eval(&mut self, model: &Model, theta: &[f64], thetadot: &[f64]) -> bool {
        with_const_n!(self.n, |n| self.eval_n(model, theta, thetadot, n))
    }

    /// [`Dynamics::eval`] for `n` links; inlined into each constant `n` of [`with_const_n`]
    /// so the small loops unroll, with the same operations in the same order.
    #[inline(always)]
    fn eval_n(&mut self, model: &Model, theta: &[f64], thetadot: &[f64], n: usize) -> bool {
        model.absolute(&theta[..n], &mut self.phi[..n]);
        model.absolute(&thetadot[..n], &mut self.phid[..n]);
        for k in 0..n {
            let (s, c) = sin_cos(self.phi[k]);
            self.sin[k] = s;
            self.cos[k] = c;
        }
        let a = model.a_coeffs();
        let h = model.mass_moments();
        // M_phi, lower triangle, then factored in place.
        for i in 0..n {
            for k in 0..=i {
                let cik = self.cos[i] * self.cos[k] + self.sin[i] * self.sin[k];
                self.ldlt[i * n + k] = a[i * n + k] * cik;
            }
        }
        if !ldlt_in_place(&mut self.ldlt, &mut self.ldlt_inv_diag, n) {
            return false;
        }
        // drift = C_phi + G_phi
        for i in 0..n {
            let mut acc = -model.g() * h[i] * self.sin[i];
            for k in 0..n {
                let sik = self.sin[i] * self.cos[k] - self.cos[i] * self.sin[k];
                acc += a[i * n + k] * sik * self.phid[k] * self.phid[k];
            }
            self.drift[i] = acc;
        }
        // fy = m g + sum_k h_k (-sin phi_k phidd_k - cos phi_k phid_k^2), phidd = M_phi^-1 (L^-T tau - drift)
        // With w_k = -h_k sin phi_k and d = M_phi^-1 w: fy = f0 + (L^-1 d) . tau.
        let mut f0 = model.total_mass() * model.g();
        for k in 0..n {
            f0 -= h[k] * self.cos[k] * self.phid[k] * self.phid[k];
            self.tmp[k] = -h[k] * self.sin[k];
        }
        ldlt_solve(&self.ldlt, &self.ldlt_inv_diag, n, &mut self.tmp);
        for k in 0..n {
            f0 -= self.tmp[k] * self.drift[k];
        }
        self.f0 = f0;
        model.relative(&self.tmp, &mut self.c);
        true
    }

    /// Vertical GRF for joint torques `tau` at the evaluated state.
    pub fn fy(&self, tau: &[f64]) -> f64 {
        self.f0 + self.c.iter().zip(tau).map(|(c, t)| c * t).sum::<f64>()
    }

    /// Joint accelerations for torques `tau` at the evaluated state.
    pub fn accel(&mut self, model: &Model, tau: &[f64], thetadd: &mut [f64]) {
        with_const_n!(self.n, |n| self.accel_n(model, tau, thetadd, n))
    }

    #[inline(always)]
    fn accel_n(&mut self, model: &Model, tau: &[f64], thetadd: &mut [f64], n: usize) {
        model.l_inv_transpose(&tau[..n], &mut self.tmp2[..n]);
        for k in 0..n {
            self.tmp2[k] -= self.drift[k];
        }
        ldlt_solve(&self.ldlt, &self.ldlt_inv_diag, n, &mut self.tmp2);
        model.relative(&self.tmp2[..n], &mut thetadd[..n]);
    }

    /// Absolute link accelerations from the last [`Dynamics::accel`] call.
    pub fn last_phidd(&self) -> &[f64] {
        &self.tmp2
    }
    pub fn sin_cos(&self) -> (&[f64], &[f64]) {
        (&self.sin, &self.cos)
    }
}

/// `M^-1 b` for the mass matrix: Cholesky, which cannot fail for valid links; LU (or NaN) as a
/// panic-free fallback for states that made `M` lose definiteness.
pub fn solve_mass(m: DMatrix<f64>, b: &DVector<f64>) -> DVector<f64> {
    match m.clone().cholesky() {
        Some(c) => c.solve(b),
        None => m
            .lu()
            .solve(b)
            .unwrap_or_else(|| DVector::from_element(b.len(), f64::NAN)),
    }
}

/// `M = L D L^T` in place (row-major; unit lower `L` below the diagonal, `D` on it), with
/// `1 / D` in `inv_diag`. False if `M` is not positive definite. LDL^T rather than Cholesky:
/// no square roots on the RK4 inner loop's dependent chain.
#[inline(always)]
fn ldlt_in_place(a: &mut [f64], inv_diag: &mut [f64], n: usize) -> bool {
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k] * a[k * n + k];
        }
        if d.is_nan() || d <= 0.0 {
            return false;
        }
        a[j * n + j] = d;
        let inv = 1.0 / d;
        inv_diag[j] = inv;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k] * a[k * n + k];
            }
            a[i * n + j] = s * inv;
        }
    }
    true
}

/// Solves `L D L^T x = b` in place (factor from [`ldlt_in_place`]).
#[inline(always)]
fn ldlt_solve(l: &[f64], inv_diag: &[f64], n: usize, b: &mut [f64]) {
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i * n + k] * b[k];
        }
        b[i] = s;
    }
    for i in (0..n).rev() {
        let mut s = b[i] * inv_diag[i];
        for k in i + 1..n {
            s -= l[k * n + i] * b[k];
        }
        b[i] = s;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The unrolled kernels of [`with_const_n`] must do exactly what the runtime-`n` path does:
    /// a bit-for-bit comparison, at a state far from rest.
    #[test]
    fn constant_and_runtime_link_counts_give_the_same_bits() {
        let model = Model::atlas3(9.81).unwrap();
        let theta = [0.35, 1.25, 1.61];
        let thetadot = [0.7, -1.3, 2.1];
        let tau = [-120.0, 80.0, 35.0];
        let run = |n: usize| {
            let mut dy = Dynamics::new(3);
            assert!(dy.eval_n(&model, &theta, &thetadot, n));
            let mut qdd = [0.0; 3];
            dy.accel_n(&model, &tau, &mut qdd, n);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            (bits(&qdd), bits(&dy.c), dy.f0.to_bits(), bits(&dy.drift))
        };
        // black_box hides the 3 from the optimiser: the generic loop.
        let runtime = run(std::hint::black_box(3));
        let mut dy = Dynamics::new(3);
        assert!(dy.eval(&model, &theta, &thetadot));
        let mut qdd = [0.0; 3];
        dy.accel(&model, &tau, &mut qdd);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(
            runtime,
            (bits(&qdd), bits(&dy.c), dy.f0.to_bits(), bits(&dy.drift))
        );
        assert!(qdd.iter().all(|q| q.is_finite() && q.abs() > 1e-6));
    }

    #[test]
    fn one_call_sin_cos_has_the_bits_of_two() {
        let mut x: f64 = -40.0;
        let mut seen = 0;
        while x < 40.0 {
            for v in [x, x.next_up(), 1e-300 * x, 1e6 * x] {
                let (s, c) = sin_cos(v);
                assert_eq!(
                    (s.to_bits(), c.to_bits()),
                    (v.sin().to_bits(), v.cos().to_bits()),
                    "x = {v:e}"
                );
                seen += 1;
            }
            x += 0.001_234_567;
        }
        assert!(seen > 100_000);
    }
}
