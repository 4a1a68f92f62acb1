//! Spatial algebra (Featherstone / pinocchio conventions): twists and wrenches with the linear
//! part first, rigid transforms acting on them, and rigid-body spatial inertias.
//!
//! `SE3 { rotation: R, translation: p }` written `aMb` maps coordinates in frame `b` to frame `a`:
//! `x_a = R x_b + p`.

use nalgebra::{Matrix3, Matrix6, Rotation3, UnitQuaternion, Vector3, Vector6};
use std::ops::{Add, AddAssign, Mul, Neg, Sub};

/// Skew-symmetric matrix `[v]x` with `[v]x w = v x w`.
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// A spatial motion vector (twist or spatial acceleration): `[linear; angular]`.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Motion {
    pub linear: Vector3<f64>,
    pub angular: Vector3<f64>,
}

/// A spatial force vector (wrench): `[force; moment]`.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Force {
    pub linear: Vector3<f64>,
    pub angular: Vector3<f64>,
}

impl Motion {
    pub const ZERO: Motion = Motion {
        linear: Vector3::new(0.0, 0.0, 0.0),
        angular: Vector3::new(0.0, 0.0, 0.0),
    };

    pub fn new(linear: Vector3<f64>, angular: Vector3<f64>) -> Self {
        Motion { linear, angular }
    }

    pub fn from_vector(v: &Vector6<f64>) -> Self {
        Motion::new(v.fixed_rows::<3>(0).into(), v.fixed_rows::<3>(3).into())
    }

    pub fn to_vector(&self) -> Vector6<f64> {
        let l = &self.linear;
        let a = &self.angular;
        Vector6::new(l.x, l.y, l.z, a.x, a.y, a.z)
    }

    /// Motion cross product `self x m` (the derivative of `m` in a frame moving with `self`).
    pub fn cross(&self, m: &Motion) -> Motion {
        Motion::new(
            self.angular.cross(&m.linear) + self.linear.cross(&m.angular),
            self.angular.cross(&m.angular),
        )
    }

    /// Force cross product `self x* f`.
    pub fn cross_force(&self, f: &Force) -> Force {
        Force::new(
            self.angular.cross(&f.linear),
            self.angular.cross(&f.angular) + self.linear.cross(&f.linear),
        )
    }

    /// Power `f . self`.
    pub fn dot(&self, f: &Force) -> f64 {
        self.linear.dot(&f.linear) + self.angular.dot(&f.angular)
    }
}

impl Force {
    pub const ZERO: Force = Force {
        linear: Vector3::new(0.0, 0.0, 0.0),
        angular: Vector3::new(0.0, 0.0, 0.0),
    };

    pub fn new(linear: Vector3<f64>, angular: Vector3<f64>) -> Self {
        Force { linear, angular }
    }

    pub fn to_vector(&self) -> Vector6<f64> {
        let l = &self.linear;
        let a = &self.angular;
        Vector6::new(l.x, l.y, l.z, a.x, a.y, a.z)
    }
}

macro_rules! vector_ops {
    ($t:ident) => {
        impl Add for $t {
            type Output = $t;
            fn add(self, o: $t) -> $t {
                $t::new(self.linear + o.linear, self.angular + o.angular)
            }
        }
        impl Sub for $t {
            type Output = $t;
            fn sub(self, o: $t) -> $t {
                $t::new(self.linear - o.linear, self.angular - o.angular)
            }
        }
        impl AddAssign for $t {
            fn add_assign(&mut self, o: $t) {
                self.linear += o.linear;
                self.angular += o.angular;
            }
        }
        impl Neg for $t {
            type Output = $t;
            fn neg(self) -> $t {
                $t::new(-self.linear, -self.angular)
            }
        }
        impl Mul<f64> for $t {
            type Output = $t;
            fn mul(self, s: f64) -> $t {
                $t::new(self.linear * s, self.angular * s)
            }
        }
    };
}
vector_ops!(Motion);
vector_ops!(Force);

/// A rigid transform `aMb`.
#[derive(Clone, Copy, Debug, PartialEq)]
#[allow(clippy::upper_case_acronyms)]
pub struct SE3 {
    pub rotation: Matrix3<f64>,
    pub translation: Vector3<f64>,
}

impl Default for SE3 {
    fn default() -> Self {
        SE3::identity()
    }
}

impl SE3 {
    pub fn identity() -> Self {
        SE3 {
            rotation: Matrix3::identity(),
            translation: Vector3::zeros(),
        }
    }

    pub fn new(rotation: Matrix3<f64>, translation: Vector3<f64>) -> Self {
        SE3 {
            rotation,
            translation,
        }
    }

    /// URDF `<origin xyz rpy>`: `R = Rz(yaw) Ry(pitch) Rx(roll)`.
    pub fn from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Self {
        let r = Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]);
        SE3::new(*r.matrix(), Vector3::new(xyz[0], xyz[1], xyz[2]))
    }

    /// Rotation by `angle` about the unit `axis`, no translation.
    pub fn from_axis_angle(axis: &Vector3<f64>, angle: f64) -> Self {
        SE3::new(rotation_about(axis, angle), Vector3::zeros())
    }

    pub fn from_quaternion_translation(q: &UnitQuaternion<f64>, p: Vector3<f64>) -> Self {
        SE3::new(*q.to_rotation_matrix().matrix(), p)
    }

    pub fn inverse(&self) -> SE3 {
        let rt = self.rotation.transpose();
        SE3::new(rt, -(rt * self.translation))
    }

    /// `self * other` (compose `aMb * bMc = aMc`).
    pub fn compose(&self, other: &SE3) -> SE3 {
        SE3::new(
            self.rotation * other.rotation,
            self.rotation * other.translation + self.translation,
        )
    }

    pub fn act_point(&self, x: &Vector3<f64>) -> Vector3<f64> {
        self.rotation * x + self.translation
    }

    /// Twist in `b` -> twist in `a`.
    pub fn act_motion(&self, m: &Motion) -> Motion {
        let w = self.rotation * m.angular;
        Motion::new(self.rotation * m.linear + self.translation.cross(&w), w)
    }

    /// Twist in `a` -> twist in `b`.
    pub fn act_inv_motion(&self, m: &Motion) -> Motion {
        let rt = self.rotation.transpose();
        Motion::new(
            rt * (m.linear - self.translation.cross(&m.angular)),
            rt * m.angular,
        )
    }

    /// Wrench in `b` -> wrench in `a`.
    pub fn act_force(&self, f: &Force) -> Force {
        let lin = self.rotation * f.linear;
        Force::new(
            lin,
            self.rotation * f.angular + self.translation.cross(&lin),
        )
    }

    /// Wrench in `a` -> wrench in `b`.
    pub fn act_inv_force(&self, f: &Force) -> Force {
        let rt = self.rotation.transpose();
        Force::new(
            rt * f.linear,
            rt * (f.angular - self.translation.cross(&f.linear)),
        )
    }

    /// The 6x6 matrix of `act_motion` (the adjoint `Ad(aMb)`).
    pub fn action_matrix(&self) -> Matrix6<f64> {
        let mut x = Matrix6::zeros();
        x.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.rotation);
        x.fixed_view_mut::<3, 3>(3, 3).copy_from(&self.rotation);
        x.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&(skew(&self.translation) * self.rotation));
        x
    }
}

/// Rodrigues' rotation matrix for a unit axis.
pub fn rotation_about(axis: &Vector3<f64>, angle: f64) -> Matrix3<f64> {
    let (s, c) = angle.sin_cos();
    let k = skew(axis);
    Matrix3::identity() + k * s + k * k * (1.0 - c)
}

/// `exp` on SO(3): the rotation matrix of the rotation vector `w`.
pub fn exp3(w: &Vector3<f64>) -> Matrix3<f64> {
    *Rotation3::new(*w).matrix()
}

/// `log` on SO(3): the rotation vector of `r` (angle in `[0, pi]`).
pub fn log3(r: &Matrix3<f64>) -> Vector3<f64> {
    // atan2 of (sin, cos) keeps full precision for small angles, where acos of the trace
    // (nalgebra's route) loses half the digits; near pi the antisymmetric part vanishes and
    // nalgebra's eigen-axis route is the accurate one.
    let vee = Vector3::new(
        r[(2, 1)] - r[(1, 2)],
        r[(0, 2)] - r[(2, 0)],
        r[(1, 0)] - r[(0, 1)],
    ) * 0.5;
    let c = 0.5 * (r.trace() - 1.0);
    if c < -0.9 {
        return Rotation3::from_matrix_unchecked(*r).scaled_axis();
    }
    let s = vee.norm();
    let t = s.atan2(c);
    let k = if s < 1e-12 { 1.0 + t * t / 6.0 } else { t / s };
    vee * k
}

/// `exp` on SE(3) of the twist `[v; w]` (pinocchio's `exp6`): the transform reached after one
/// unit of time at a constant body twist.
pub fn exp6(m: &Motion) -> SE3 {
    let w = m.angular;
    let t = w.norm();
    let k = skew(&w);
    let (a, b) = if t < 1e-6 {
        // Taylor series keep full precision where the closed forms cancel.
        (0.5 - t * t / 24.0, 1.0 / 6.0 - t * t / 120.0)
    } else {
        ((1.0 - t.cos()) / (t * t), (t - t.sin()) / (t * t * t))
    };
    let v = Matrix3::identity() + k * a + k * k * b;
    SE3::new(exp3(&w), v * m.linear)
}

/// `log` on SE(3): the twist `m` with `exp6(m) = x`.
pub fn log6(x: &SE3) -> Motion {
    let w = log3(&x.rotation);
    let t = w.norm();
    let k = skew(&w);
    let c = if t < 1e-6 {
        1.0 / 12.0 + t * t / 720.0
    } else {
        (1.0 - t * (t / 2.0).cos() / (2.0 * (t / 2.0).sin())) / (t * t)
    };
    let vinv = Matrix3::identity() - k * 0.5 + k * k * c;
    Motion::new(vinv * x.translation, w)
}

/// A rigid body's spatial inertia: mass, centre of mass `lever` and rotational inertia about the
/// centre of mass, all in the body's frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inertia {
    pub mass: f64,
    pub lever: Vector3<f64>,
    pub inertia: Matrix3<f64>,
}

impl Default for Inertia {
    fn default() -> Self {
        Inertia::zero()
    }
}

impl Inertia {
    pub fn zero() -> Self {
        Inertia {
            mass: 0.0,
            lever: Vector3::zeros(),
            inertia: Matrix3::zeros(),
        }
    }

    pub fn new(mass: f64, lever: Vector3<f64>, inertia: Matrix3<f64>) -> Self {
        Inertia {
            mass,
            lever,
            inertia,
        }
    }

    /// `f = I v` (momentum of a body moving with twist `v`).
    pub fn mul_motion(&self, v: &Motion) -> Force {
        let f = (v.linear - self.lever.cross(&v.angular)) * self.mass;
        Force::new(f, self.inertia * v.angular + self.lever.cross(&f))
    }

    /// The same body described in frame `a`, given `aMb` and `self` in `b`.
    pub fn transformed(&self, amb: &SE3) -> Inertia {
        Inertia::new(
            self.mass,
            amb.act_point(&self.lever),
            amb.rotation * self.inertia * amb.rotation.transpose(),
        )
    }

    /// Kinetic energy `v^T I v / 2`.
    pub fn kinetic_energy(&self, v: &Motion) -> f64 {
        0.5 * v.dot(&self.mul_motion(v))
    }

    /// The 6x6 matrix (linear rows/cols first).
    pub fn matrix(&self) -> Matrix6<f64> {
        let c = skew(&self.lever);
        let mut m = Matrix6::zeros();
        m.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(Matrix3::identity() * self.mass));
        m.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-c * self.mass));
        m.fixed_view_mut::<3, 3>(3, 0).copy_from(&(c * self.mass));
        m.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&(self.inertia - c * c * self.mass));
        m
    }
}

impl Add for Inertia {
    type Output = Inertia;
    /// Two bodies rigidly joined (both in the same frame): parallel-axis theorem.
    fn add(self, o: Inertia) -> Inertia {
        let m = self.mass + o.mass;
        if m <= 0.0 {
            return Inertia::new(0.0, Vector3::zeros(), self.inertia + o.inertia);
        }
        let c = (self.lever * self.mass + o.lever * o.mass) / m;
        let d1 = skew(&(self.lever - c));
        let d2 = skew(&(o.lever - c));
        let i = self.inertia + o.inertia - d1 * d1 * self.mass - d2 * d2 * o.mass;
        Inertia::new(m, c, i)
    }
}

impl AddAssign for Inertia {
    fn add_assign(&mut self, o: Inertia) {
        *self = *self + o;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample_se3() -> SE3 {
        SE3::from_xyz_rpy([0.3, -0.2, 0.5], [0.4, -0.7, 1.1])
    }

    #[test]
    fn action_matrix_matches_act_motion_and_inverse() {
        let x = sample_se3();
        let m = Motion::new(Vector3::new(1.0, 2.0, 3.0), Vector3::new(-0.5, 0.2, 0.9));
        let a = x.action_matrix() * m.to_vector();
        assert!((a - x.act_motion(&m).to_vector()).norm() < 1e-14);
        let back = x.act_inv_motion(&x.act_motion(&m));
        assert!((back.to_vector() - m.to_vector()).norm() < 1e-14);
        let y = x.inverse().compose(&x);
        assert!((y.rotation - Matrix3::identity()).norm() < 1e-14);
    }

    #[test]
    fn power_is_frame_invariant() {
        let x = sample_se3();
        let m = Motion::new(Vector3::new(1.0, 2.0, 3.0), Vector3::new(-0.5, 0.2, 0.9));
        let f = Force::new(Vector3::new(0.1, -2.0, 0.3), Vector3::new(0.7, 0.2, -0.4));
        let p_b = m.dot(&f);
        let p_a = x.act_motion(&m).dot(&x.act_force(&f));
        assert!((p_a - p_b).abs() < 1e-13);
    }

    #[test]
    fn exp6_log6_round_trip() {
        let m = Motion::new(Vector3::new(0.3, -0.1, 0.8), Vector3::new(0.4, 1.2, -0.6));
        let back = log6(&exp6(&m));
        assert!((back.to_vector() - m.to_vector()).norm() < 1e-12);
        let small = Motion::new(Vector3::new(0.3, -0.1, 0.8), Vector3::new(1e-8, 0.0, 2e-8));
        assert!((log6(&exp6(&small)).to_vector() - small.to_vector()).norm() < 1e-14);
    }

    #[test]
    fn inertia_transform_matches_matrix_congruence() {
        let i = Inertia::new(
            2.5,
            Vector3::new(0.1, 0.02, -0.3),
            Matrix3::new(0.3, 0.01, 0.0, 0.01, 0.2, 0.02, 0.0, 0.02, 0.1),
        );
        let x = sample_se3();
        let xinv = x.inverse().action_matrix();
        let expected = xinv.transpose() * i.matrix() * xinv;
        assert!((i.transformed(&x).matrix() - expected).norm() < 1e-12);
        // Joining two bodies adds their 6x6 matrices.
        let j = i.transformed(&x);
        assert!(((i + j).matrix() - (i.matrix() + j.matrix())).norm() < 1e-12);
    }
}
