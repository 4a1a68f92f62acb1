//! Nonlinear simulation of the free-floating humanoid on compliant ground (TMSR Sec. V): full
//! rigid-body dynamics `M(q) vdot + h(q, v) = S^T tau + sum_i J_i^T f_i + J_ext^T f_ext`,
//! solved by Cholesky of the CRBA mass matrix each step, and at least four contact points per
//! sole (the corners of a rectangle around each foot frame).
//!
//! Contact model, per point: a unilateral spring-damper normal force `fn = max(0, k d - c zdot)`
//! for penetration `d = -z > 0` (never pulls), and a tangential spring-damper anchored where the
//! point touched down, `ft = -kt (p - p_anchor) - ct pdot`, capped at `mu fn`; while capped the
//! anchor follows the point (the point slides), so static friction holds exactly until the
//! Coulomb cone is reached. Two integrators on the configuration manifold, `q+ = q (+) dt v+`:
//! - `explicit`: semi-implicit (symplectic) Euler, `v+ = v + dt vdot(q, v)`, every force taken
//!   at the step's start; stable only for steps well below the period of the stiffest mode
//!   (the 1 kg feet on their contact springs against the LQR's ankle gains: 0.1 ms).
//! - `implicit`: linearly implicit Euler for the stiff forces. The contact spring-dampers, the
//!   joint damping and a controller's feedback (given as its Jacobian `dtau/dv+`) are taken at
//!   the step's end through their first-order expansion, `(M - dt dF/dv+) (v+ - v) = dt F(q, v)`,
//!   as MuJoCo's implicit damping and Tan, Liu and Turk's stable PD do. The rigid-body terms stay
//!   explicit. The two clippings, a contact that only pushes and an actuator's effort limit, are
//!   decided by the forces at the step's end (active sets). Stable for millisecond steps; first
//!   order, like the explicit step.

use super::HumanoidError;
use super::robot::Robot;
use crate::rbd::{self, Data, JointKind, Motion, SE3};
use nalgebra::{DMatrix, DVector, Matrix3, Matrix3x6, Matrix6, Vector3};
use serde::{Deserialize, Serialize};

/// One penetrating contact point in the implicit step (LOCAL coordinates of its foot frame).
struct ContactTerm {
    foot: usize,
    /// Its force at the step's start with the springs' `dt`-ahead part.
    force: Vector3<f64>,
    /// `d force / d (point velocity)`, negated: the dampers and `dt` times the springs.
    damping: Matrix3<f64>,
    /// The world's vertical.
    up: Vector3<f64>,
    /// The foot's twist to the point's velocity, `[I  -[offset]x]`.
    map: Matrix3x6<f64>,
    /// Whether it takes part in the step (its normal force at the step's end pushes).
    active: bool,
}

/// A joint's place in the implicit step's torque-limit active set.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Limit {
    Free,
    Lower,
    Upper,
}

impl Limit {
    fn of(torque: f64, limit: f64) -> Self {
        if torque > limit {
            Limit::Upper
        } else if torque < -limit {
            Limit::Lower
        } else {
            Limit::Free
        }
    }

    /// The torque on the step's right-hand side: the limit when held, else the command at
    /// `dv = 0` (its feedback part goes into the matrix).
    fn torque(self, command: f64, limit: f64) -> f64 {
        match self {
            Limit::Free => command,
            Limit::Lower => -limit,
            Limit::Upper => limit,
        }
    }
}

/// Ground contact settings. The default sole suits `studies/models/humanoid34.urdf`, whose
/// sole frame lies under the ankle and whose foot (CoM 6.4 cm ahead of the ankle) reaches
/// forward: a 22 cm x 10 cm rectangle from 6 cm behind to 16 cm ahead of the frame.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ContactSettings {
    /// Sole extent along the foot frame's x axis (m): toe at `sole_front`, heel at `sole_back`.
    #[serde(deserialize_with = "crate::serde_checks::finite")]
    pub sole_front: f64,
    #[serde(deserialize_with = "crate::serde_checks::finite")]
    pub sole_back: f64,
    /// Half width of the sole along the foot frame's y axis (m).
    #[serde(deserialize_with = "crate::serde_checks::positive")]
    pub sole_half_width: f64,
    /// Points per sole edge along x (>= 2; 2 gives the four corners).
    #[serde(deserialize_with = "crate::serde_checks::count_in_usize::<_, 2, 100>")]
    pub points_along: usize,
    /// Normal spring (N/m) and damper (N s/m) per contact point.
    #[serde(deserialize_with = "crate::serde_checks::positive")]
    pub normal_stiffness: f64,
    #[serde(deserialize_with = "crate::serde_checks::finite_nonneg")]
    pub normal_damping: f64,
    /// Tangential spring (N/m) and damper (N s/m) per contact point.
    #[serde(deserialize_with = "crate::serde_checks::finite_nonneg")]
    pub tangential_stiffness: f64,
    #[serde(deserialize_with = "crate::serde_checks::finite_nonneg")]
    pub tangential_damping: f64,
    /// Coulomb friction coefficient.
    #[serde(deserialize_with = "crate::serde_checks::finite_nonneg")]
    pub friction: f64,
}

impl Default for ContactSettings {
    fn default() -> Self {
        ContactSettings {
            sole_front: 0.16,
            sole_back: -0.06,
            sole_half_width: 0.05,
            points_along: 2,
            normal_stiffness: 1.0e5,
            normal_damping: 400.0,
            tangential_stiffness: 1.0e5,
            tangential_damping: 400.0,
            friction: 0.8,
        }
    }
}

/// How a step treats the stiff forces (module docs).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq, Hash)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// Semi-implicit Euler, every force at the step's start; a controller holds its torque
    /// over its period.
    #[default]
    Explicit,
    /// Contact spring-dampers, joint damping and the controller's feedback at the step's end
    /// (linearly implicit); the controller runs at every step.
    Implicit,
}

impl Integrator {
    pub fn name(self) -> &'static str {
        match self {
            Integrator::Explicit => "explicit",
            Integrator::Implicit => "implicit",
        }
    }
}

/// Solver settings: one step size and one contact model for every experiment.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SimSettings {
    /// Integration step (s).
    #[serde(deserialize_with = "crate::serde_checks::positive")]
    pub dt: f64,
    pub integrator: Integrator,
    /// Viscous friction in every actuated joint (N m s/rad); 0 = ideal joints.
    #[serde(deserialize_with = "crate::serde_checks::finite_nonneg")]
    pub joint_damping: f64,
    pub contact: ContactSettings,
}

impl Default for SimSettings {
    fn default() -> Self {
        SimSettings {
            dt: 1e-4,
            integrator: Integrator::Explicit,
            joint_damping: 0.0,
            contact: ContactSettings::default(),
        }
    }
}

/// A horizontal (or any) force on a body frame's origin, in world coordinates.
#[derive(Clone, Debug)]
pub struct ExternalForce {
    pub frame: usize,
    pub force: Vector3<f64>,
}

/// One contact point: where it sits on which foot, and its friction anchor.
#[derive(Clone, Debug)]
pub struct ContactPoint {
    /// Index into `Robot::feet`.
    pub foot: usize,
    /// Position in the foot frame.
    pub offset: Vector3<f64>,
    /// World position of the friction anchor while in contact.
    pub anchor: Option<Vector3<f64>>,
    /// Last computed world position, velocity and force.
    pub position: Vector3<f64>,
    pub velocity: Vector3<f64>,
    pub force: Vector3<f64>,
}

/// A straight edge of a sole, by the paper's words for a foot that rolls: "loses heel contact".
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Edge {
    Heel,
    Toe,
    /// The long side facing the other foot.
    Inner,
    /// The long side facing away from it.
    Outer,
}

impl Edge {
    pub fn name(self) -> &'static str {
        match self {
            Edge::Heel => "heel",
            Edge::Toe => "toe",
            Edge::Inner => "inner",
            Edge::Outer => "outer",
        }
    }

    pub fn from_name(s: &str) -> Option<Edge> {
        [Edge::Heel, Edge::Toe, Edge::Inner, Edge::Outer]
            .into_iter()
            .find(|e| e.name() == s)
    }
}

/// The contact points along one edge of one sole (indices into `Simulator::points`).
#[derive(Clone, Debug)]
pub struct SoleEdge {
    pub foot: usize,
    pub edge: Edge,
    pub points: Vec<usize>,
}

/// The simulated robot: state, contact points and work buffers.
pub struct Simulator {
    pub robot: Robot,
    pub settings: SimSettings,
    pub q: DVector<f64>,
    pub v: DVector<f64>,
    pub t: f64,
    pub points: Vec<ContactPoint>,
    /// The four edges of every sole.
    pub edges: Vec<SoleEdge>,
    /// Actuated joints whose commanded torque the last step clipped at the effort limit.
    pub saturated: usize,
    /// The torques the actuators delivered in the last step (na).
    pub applied: DVector<f64>,
    data: Data,
    jac: DMatrix<f64>,
    generalized: DVector<f64>,
    start: StepStart,
    /// Per contact point, from the last force evaluation: whether the normal spring pushes
    /// (its force is not clipped at zero) and whether the point sticks (inside the cone).
    pressing: Vec<bool>,
    sticking: Vec<bool>,
    /// Per foot, the velocity columns its Jacobian can have nonzero: the joints that support
    /// its frame (root and leg, 12 of 40 on humanoid34).
    foot_cols: Vec<Vec<usize>>,
}

/// What a step computes at the state it starts from, `(q, v)`: the quantities a controller
/// evaluated at the same state needs too (the QP), so that one dynamics pass (bias, contact
/// Jacobians and drifts, the mass matrix) serves both.
pub struct StepStart {
    /// Whether the fields below are those of the current state.
    fresh: bool,
    /// `h(q, v)`.
    pub bias: DVector<f64>,
    /// Stacked LOCAL Jacobians of the feet (6 per foot x nv), as `constraints::contact_jacobian`.
    pub jc: DMatrix<f64>,
    /// The feet's spatial accelerations at zero joint acceleration, `Jc_dot v`.
    pub drift: DVector<f64>,
}

fn check(cond: bool, what: &str) -> Result<(), HumanoidError> {
    if cond {
        Ok(())
    } else {
        Err(HumanoidError::Robot(format!("simulation settings: {what}")))
    }
}

impl Simulator {
    /// A simulator at the robot's standing configuration, at rest, sunk into the ground by the
    /// static penetration of its share of the weight so that it starts near equilibrium.
    pub fn new(robot: &Robot, settings: &SimSettings) -> Result<Self, HumanoidError> {
        let c = &settings.contact;
        check(
            settings.dt > 0.0 && settings.dt.is_finite(),
            "dt must be a positive number of seconds",
        )?;
        check(
            c.sole_front > c.sole_back,
            "sole_front must lie ahead of sole_back",
        )?;
        check(c.sole_half_width > 0.0, "sole_half_width must be > 0")?;
        check(c.points_along >= 2, "points_along must be at least 2")?;
        check(
            c.normal_stiffness > 0.0
                && c.normal_damping >= 0.0
                && c.tangential_stiffness > 0.0
                && c.tangential_damping >= 0.0,
            "contact stiffnesses must be > 0 and dampings >= 0",
        )?;
        check(c.friction >= 0.0, "friction must be >= 0")?;
        let mut points = Vec::new();
        for foot in 0..robot.feet.len() {
            for i in 0..c.points_along {
                let s = i as f64 / (c.points_along - 1) as f64;
                // The ends exactly at the heel and toe, which name the edges.
                let x = if i + 1 == c.points_along {
                    c.sole_front
                } else {
                    c.sole_back + s * (c.sole_front - c.sole_back)
                };
                for y in [-c.sole_half_width, c.sole_half_width] {
                    points.push(ContactPoint {
                        foot,
                        offset: Vector3::new(x, y, 0.0),
                        anchor: None,
                        position: Vector3::zeros(),
                        velocity: Vector3::zeros(),
                        force: Vector3::zeros(),
                    });
                }
            }
        }
        let model = &robot.model;
        let edges = sole_edges(robot, &points, c);
        let mut q = robot.q0.clone();
        let weight = model.mass() * model.gravity.norm();
        q[2] -= weight / (points.len() as f64 * c.normal_stiffness);
        let nv = model.nv;
        let mut sim = Simulator {
            robot: robot.clone(),
            settings: settings.clone(),
            q,
            v: DVector::zeros(nv),
            t: 0.0,
            points,
            edges,
            saturated: 0,
            applied: DVector::zeros(robot.na()),
            data: Data::new(model),
            jac: DMatrix::zeros(6, nv),
            generalized: DVector::zeros(nv),
            start: StepStart {
                fresh: false,
                bias: DVector::zeros(nv),
                jc: DMatrix::zeros(6 * robot.feet.len(), nv),
                drift: DVector::zeros(6 * robot.feet.len()),
            },
            pressing: Vec::new(),
            sticking: Vec::new(),
            foot_cols: robot
                .feet
                .iter()
                .map(|&f| {
                    let mut cols: Vec<usize> = model.frames[f]
                        .parent_joint
                        .map(|j| model.support(j))
                        .unwrap_or_default()
                        .into_iter()
                        .flat_map(|j| {
                            let joint = &model.joints[j];
                            joint.idx_v..joint.idx_v + joint.nv()
                        })
                        .collect();
                    cols.sort_unstable();
                    cols
                })
                .collect(),
        };
        sim.update_contacts_kinematics();
        Ok(sim)
    }

    /// Replaces the state (anchors are reset: points touching the ground anchor where they are).
    pub fn set_state(&mut self, q: DVector<f64>, v: DVector<f64>) -> Result<(), HumanoidError> {
        self.robot.model.check_sizes(&q, Some(&v))?;
        self.q = q;
        self.v = v;
        for p in &mut self.points {
            p.anchor = None;
        }
        self.start.fresh = false;
        self.update_contacts_kinematics();
        Ok(())
    }

    /// Removes every contact point (free flight, e.g. for energy tests).
    pub fn clear_contacts(&mut self) {
        self.points.clear();
        self.edges.clear();
    }

    fn update_contacts_kinematics(&mut self) {
        let model = &self.robot.model;
        let z = DVector::zeros(model.nv);
        rbd::forward_kinematics_second_order(model, &mut self.data, &self.q, &self.v, &z);
        self.point_kinematics();
    }

    /// Positions and velocities of the contact points from `data` (after a second-order pass).
    fn point_kinematics(&mut self) {
        let model = &self.robot.model;
        for p in &mut self.points {
            let frame = self.robot.feet[p.foot];
            let placement = rbd::frame_placement(model, &self.data, frame);
            let twist = rbd::kinematics::frame_velocity(model, &self.data, frame);
            p.position = placement.act_point(&p.offset);
            p.velocity = placement.rotation * (twist.linear + twist.angular.cross(&p.offset));
        }
    }

    /// Contact forces from the current point kinematics (updates the friction anchors).
    fn contact_forces(&mut self) {
        let c = &self.settings.contact;
        self.pressing.clear();
        self.sticking.clear();
        for p in &mut self.points {
            let depth = -p.position.z;
            if depth <= 0.0 {
                p.anchor = None;
                p.force = Vector3::zeros();
                self.pressing.push(false);
                self.sticking.push(false);
                continue;
            }
            let push = c.normal_stiffness * depth - c.normal_damping * p.velocity.z;
            self.pressing.push(push > 0.0);
            let fz = push.max(0.0);
            let anchor = *p.anchor.get_or_insert(p.position);
            let mut ft = Vector3::new(
                -c.tangential_stiffness * (p.position.x - anchor.x)
                    - c.tangential_damping * p.velocity.x,
                -c.tangential_stiffness * (p.position.y - anchor.y)
                    - c.tangential_damping * p.velocity.y,
                0.0,
            );
            let cap = c.friction * fz;
            let norm = ft.norm();
            self.sticking.push(norm <= cap && push > 0.0);
            if norm > cap {
                ft *= if norm > 0.0 { cap / norm } else { 0.0 };
                // Sliding: move the anchor so that the spring alone would give the capped force.
                p.anchor = Some(Vector3::new(
                    p.position.x + ft.x / c.tangential_stiffness,
                    p.position.y + ft.y / c.tangential_stiffness,
                    0.0,
                ));
            }
            p.force = Vector3::new(ft.x, ft.y, fz);
        }
    }

    /// Adds `J^T f` of a wrench at a frame's origin to `generalized`, `J` the frame's LOCAL
    /// Jacobian (6 x nv, in `jac`). `f` carries a LOCAL force (linear) and LOCAL moment about
    /// the frame origin (angular).
    fn add_wrench(generalized: &mut DVector<f64>, jac: nalgebra::DMatrixView<'_, f64>, f: &Motion) {
        for col in 0..jac.ncols() {
            let mut s = 0.0;
            for r in 0..3 {
                s += jac[(r, col)] * f.linear[r] + jac[(r + 3, col)] * f.angular[r];
            }
            generalized[col] += s;
        }
    }

    /// Computes everything the step needs at the current state: the bias, the contact forces
    /// (moving the friction anchors), the feet's Jacobians and drifts, and the mass matrix
    /// ([`Simulator::mass_matrix`]). Idempotent until the state changes; [`Simulator::step`] calls it,
    /// and a controller that wants the shared dynamics pass calls it first (see
    /// [`Simulator::start`]).
    pub fn prepare(&mut self) -> Result<(), HumanoidError> {
        if self.start.fresh {
            return Ok(());
        }
        let model = &self.robot.model;
        // The bias pass leaves placements, twists and the accelerations at zero joint
        // acceleration of (q, v) in `data`.
        self.start.bias = rbd::bias(model, &mut self.data, &self.q, &self.v);
        self.point_kinematics();
        self.contact_forces();
        let model = &self.robot.model;
        for (k, &frame) in self.robot.feet.iter().enumerate() {
            rbd::frame_jacobian(model, &self.data, frame, &mut self.jac);
            self.start.jc.rows_mut(6 * k, 6).copy_from(&self.jac);
            let a = rbd::kinematics::frame_acceleration(model, &self.data, frame).to_vector();
            self.start.drift.rows_mut(6 * k, 6).copy_from(&a);
        }
        rbd::crba_at_placements(model, &mut self.data);
        self.start.fresh = true;
        Ok(())
    }

    /// The quantities of the current state's step, after [`Simulator::prepare`].
    pub fn start(&self) -> Option<&StepStart> {
        self.start.fresh.then_some(&self.start)
    }

    /// The mass matrix `M(q)` of the current state, after [`Simulator::prepare`].
    pub fn mass_matrix(&self) -> &DMatrix<f64> {
        &self.data.m
    }

    /// One step with commanded actuator torques `tau` (na) and external forces, by the
    /// settings' integrator (for the implicit one without controller feedback: see
    /// [`Simulator::advance`]).
    pub fn step(
        &mut self,
        tau: &DVector<f64>,
        external: &[ExternalForce],
    ) -> Result<(), HumanoidError> {
        self.prepare()?;
        self.advance(tau, None, external)
    }

    /// Finishes the step that [`Simulator::prepare`] began. The actuators deliver the
    /// commanded torque clipped to the robot's effort limits (the paper's QP leaves torque
    /// limits out; a real motor does not), and `saturated` counts the clipped joints.
    ///
    /// With the implicit integrator the commanded torque is `tau + feedback (v+ - v)`:
    /// `feedback` (na x nv) is the controller's Jacobian with respect to the step's new
    /// velocity (through `q+ = q (+) dt v+` as well), so that its stiff gains are taken at the
    /// step's end. The explicit integrator holds `tau` and ignores `feedback`.
    pub fn advance(
        &mut self,
        tau: &DVector<f64>,
        feedback: Option<&DMatrix<f64>>,
        external: &[ExternalForce],
    ) -> Result<(), HumanoidError> {
        let na = self.robot.na();
        if tau.len() != na {
            return Err(HumanoidError::Robot(format!(
                "torque vector has {} entries, the robot has {na} actuated joints",
                tau.len()
            )));
        }
        let nv = self.robot.model.nv;
        if let Some(x) = feedback
            && (x.nrows() != na || x.ncols() != nv)
        {
            return Err(HumanoidError::Robot(format!(
                "feedback Jacobian is {} x {}, the robot needs {na} x {nv}",
                x.nrows(),
                x.ncols()
            )));
        }
        self.prepare()?;
        let implicit = self.settings.integrator == Integrator::Implicit;
        let dt = self.settings.dt;
        self.generalized.fill(0.0);
        self.saturated = 0;
        for (i, &iv) in self.robot.actuated.iter().enumerate() {
            let limit = self.robot.effort_limits[i];
            let applied = tau[i].clamp(-limit, limit);
            if applied != tau[i] {
                self.saturated += 1;
            }
            self.applied[i] = applied;
            self.generalized[iv] = applied - self.settings.joint_damping * self.v[iv];
        }
        let c = &self.settings.contact;
        // The implicit step's contact terms, one per penetrating point; the explicit step
        // applies the forces of the step's start.
        let mut terms = Vec::new();
        for foot in 0..self.robot.feet.len() {
            let frame = self.robot.feet[foot];
            let rot = rbd::frame_placement(&self.robot.model, &self.data, frame).rotation;
            let mut wrench = Motion::ZERO;
            let mut any = false;
            for (k, p) in self.points.iter().enumerate() {
                if p.foot != foot {
                    continue;
                }
                if !implicit {
                    if p.force != Vector3::zeros() {
                        any = true;
                        let fl = rot.transpose() * p.force;
                        wrench.linear += fl;
                        wrench.angular += p.offset.cross(&fl);
                    }
                    continue;
                }
                let depth = -p.position.z;
                if depth <= 0.0 {
                    continue;
                }
                // The springs at the step's end position p + dt pdot+: the part of it that the
                // current velocity gives goes to the right-hand side, the rest into the matrix
                // with the dampers. A sliding point's tangential force is the capped one, not
                // a spring's; a point that does not press at the step's start (its damper pulls
                // harder than its spring pushes) starts from its unclipped normal force and no
                // tangential one, and joins the step only if its force at the step's end
                // pushes (`solve_implicit`).
                let (kt, ct) = if self.sticking[k] {
                    (c.tangential_stiffness, c.tangential_damping)
                } else {
                    (0.0, 0.0)
                };
                let kn = c.normal_stiffness;
                let start = if self.pressing[k] {
                    p.force
                } else {
                    Vector3::new(0.0, 0.0, kn * depth - c.normal_damping * p.velocity.z)
                };
                let f = start
                    - dt * Vector3::new(kt * p.velocity.x, kt * p.velocity.y, kn * p.velocity.z);
                let cw = Matrix3::from_diagonal(&Vector3::new(
                    dt * kt + ct,
                    dt * kt + ct,
                    dt * kn + c.normal_damping,
                ));
                let o = p.offset;
                terms.push(ContactTerm {
                    foot,
                    force: rot.transpose() * f,
                    damping: rot.transpose() * cw * rot,
                    up: rot.transpose() * Vector3::z(),
                    map: Matrix3x6::new(
                        1.0, 0.0, 0.0, 0.0, o.z, -o.y, //
                        0.0, 1.0, 0.0, -o.z, 0.0, o.x, //
                        0.0, 0.0, 1.0, o.y, -o.x, 0.0,
                    ),
                    active: self.pressing[k],
                });
            }
            if any {
                Self::add_wrench(
                    &mut self.generalized,
                    self.start.jc.rows(6 * foot, 6),
                    &wrench,
                );
            }
        }
        for e in external {
            let rot = rbd::frame_placement(&self.robot.model, &self.data, e.frame).rotation;
            let w = Motion::new(rot.transpose() * e.force, Vector3::zeros());
            rbd::frame_jacobian(&self.robot.model, &self.data, e.frame, &mut self.jac);
            Self::add_wrench(&mut self.generalized, self.jac.as_view(), &w);
        }
        let mut rhs = &self.generalized - &self.start.bias;
        if implicit {
            self.solve_implicit(tau, feedback, &mut terms, &mut rhs)?;
            self.v += rhs;
        } else {
            let chol = self.data.m.clone().cholesky().ok_or_else(|| {
                HumanoidError::Numerics("mass matrix is not positive definite".to_string())
            })?;
            chol.solve_mut(&mut rhs);
            for i in 0..nv {
                self.v[i] += dt * rhs[i];
            }
        }
        let step = &self.v * dt;
        self.q = self.robot.model.integrate(&self.q, &step);
        self.t += dt;
        self.start.fresh = false;
        if !self.q.iter().chain(self.v.iter()).all(|x| x.is_finite()) {
            return Err(HumanoidError::Numerics(format!(
                "simulation diverged at t = {:.4} s (non-finite state)",
                self.t
            )));
        }
        Ok(())
    }

    /// Solves the implicit step for `dv = v+ - v` in place of `force` (the explicit forces
    /// `F` without the contacts): `(M + dt Dj + dt sum Jp^T Wp Jp - dt S^T X) dv = dt (F +
    /// sum Jp^T fp)`, `Jp` a contact point's Jacobian, `fp` its force with the springs'
    /// `dt`-ahead part and `Wp` its stiffness-damping matrix.
    ///
    /// Two active sets make the step's end consistent with the forces' clipping. A contact
    /// point takes part when its normal force at the step's end pushes: a point that pressed
    /// at the start but would pull at the end leaves the step, and a penetrating point that did
    /// not press but would at the end joins it. A joint is free (its feedback row `X` in the
    /// matrix) or held at one of its effort limits (a constant torque): a free joint whose
    /// torque `tau + X dv` passes a limit is held there, a held one whose torque came back
    /// inside (or crossed to the other limit) is released. Deciding either set at the step's
    /// start instead, and keeping it for the step, applies a force for the whole step that the
    /// state at its end no longer gives: a bang-bang force at the step's period, which at 1 ms
    /// rocks a foot held by saturated ankles off a soft contact (README, contact sweep).
    fn solve_implicit(
        &mut self,
        tau: &DVector<f64>,
        feedback: Option<&DMatrix<f64>>,
        terms: &mut [ContactTerm],
        force: &mut DVector<f64>,
    ) -> Result<(), HumanoidError> {
        let nv = self.robot.model.nv;
        let na = self.robot.na();
        let dt = self.settings.dt;
        // Column-major, as nalgebra stores `M`.
        let mut base: Vec<f64> = self.data.m.as_slice().to_vec();
        for &iv in &self.robot.actuated {
            base[iv * nv + iv] += dt * self.settings.joint_damping;
        }
        let limits = &self.robot.effort_limits;
        let mut state: Vec<Limit> = (0..na).map(|i| Limit::of(tau[i], limits[i])).collect();
        if feedback.is_some() {
            for (i, &iv) in self.robot.actuated.iter().enumerate() {
                // `advance` put the clamped command on the right-hand side; a free joint's is
                // the unclamped one, its feedback part in the matrix.
                let explicit = state[i].torque(tau[i], limits[i]);
                force[iv] += explicit - self.applied[i];
                self.applied[i] = explicit;
            }
        }
        let feet = self.robot.feet.len();
        let mut passes = 0;
        loop {
            passes += 1;
            let mut lhs = base.clone();
            let mut rhs = force.clone();
            let mut foot_w = vec![Matrix6::<f64>::zeros(); feet];
            let mut wrench = vec![Motion::ZERO; feet];
            for t in terms.iter().filter(|t| t.active) {
                foot_w[t.foot] += t.map.transpose() * t.damping * t.map;
                // `map^T f`: the force and its moment `offset x f` about the foot frame.
                let w = t.map.transpose() * t.force;
                wrench[t.foot].linear += w.fixed_rows::<3>(0);
                wrench[t.foot].angular += w.fixed_rows::<3>(3);
            }
            for foot in 0..feet {
                let jf = self.start.jc.rows(6 * foot, 6);
                Self::add_wrench(&mut rhs, jf, &wrench[foot]);
                let w = &foot_w[foot];
                if w.iter().all(|&x| x == 0.0) {
                    continue;
                }
                let cols = &self.foot_cols[foot];
                let wj: Vec<nalgebra::Vector6<f64>> = cols
                    .iter()
                    .map(|&j| w * nalgebra::Vector6::from_fn(|r, _| jf[(r, j)]))
                    .collect();
                for &ja in cols {
                    for (b, &jb) in cols.iter().enumerate() {
                        let mut s = 0.0;
                        for r in 0..6 {
                            s += jf[(r, ja)] * wj[b][r];
                        }
                        lhs[jb * nv + ja] += dt * s;
                    }
                }
            }
            if let Some(x) = feedback {
                let xs = x.as_slice();
                for j in 0..nv {
                    let (col, xcol) = (&mut lhs[j * nv..(j + 1) * nv], &xs[j * na..(j + 1) * na]);
                    for (i, &iv) in self.robot.actuated.iter().enumerate() {
                        if state[i] == Limit::Free {
                            col[iv] -= dt * xcol[i];
                        }
                    }
                }
            }
            let mut x_rhs: Vec<f64> = rhs.iter().map(|f| dt * f).collect();
            if !crate::linalg::lu_solve_in_place(&mut lhs, nv, &mut x_rhs) {
                return Err(HumanoidError::Numerics(
                    "implicit step matrix is singular".into(),
                ));
            }
            let dv = DVector::from_vec(x_rhs);
            // After `2 (na + points)` passes (a cycling set) the contacts stay as they are, a
            // held joint too, and only free joints are held: each pass then holds one more
            // joint or ends.
            let frozen = passes > 2 * (na + terms.len());
            let mut changed = false;
            if !frozen {
                for t in terms.iter_mut() {
                    let jf = self.start.jc.rows(6 * t.foot, 6);
                    let twist = nalgebra::Vector6::from_fn(|r, _| {
                        self.foot_cols[t.foot]
                            .iter()
                            .map(|&j| jf[(r, j)] * dv[j])
                            .sum()
                    });
                    let end = t.force - t.damping * (t.map * twist);
                    let pushes = t.up.dot(&end) > 0.0;
                    if pushes != t.active {
                        t.active = pushes;
                        changed = true;
                    }
                }
            }
            let torque = feedback.map(|x| tau + x * &dv);
            if let Some(torque) = &torque {
                for (i, &iv) in self.robot.actuated.iter().enumerate() {
                    // A held joint whose torque left its limit is released, never moved to
                    // the other limit in one pass: the feedback is stiff, and a joint thrown
                    // from one limit to the other would only be thrown back.
                    let want = match (state[i], Limit::of(torque[i], limits[i])) {
                        (Limit::Free, w) => w,
                        (held, w) if w == held => held,
                        _ => Limit::Free,
                    };
                    if want == state[i] || (frozen && state[i] != Limit::Free) {
                        continue;
                    }
                    changed = true;
                    state[i] = want;
                    let explicit = want.torque(tau[i], limits[i]);
                    force[iv] += explicit - self.applied[i];
                    self.applied[i] = explicit;
                }
            }
            if !changed {
                if let Some(torque) = &torque {
                    for i in 0..na {
                        if state[i] == Limit::Free {
                            self.applied[i] = torque[i];
                        }
                    }
                    self.saturated = state.iter().filter(|&&h| h != Limit::Free).count();
                }
                force.copy_from(&dv);
                return Ok(());
            }
        }
    }

    /// Refreshes the contact points' positions, velocities and forces at the current state
    /// (for logging after a step; does not move the friction anchors).
    pub fn observe_contacts(&mut self) {
        let saved: Vec<_> = self.points.iter().map(|p| p.anchor).collect();
        self.update_contacts_kinematics();
        self.contact_forces();
        for (p, a) in self.points.iter_mut().zip(saved) {
            if p.position.z < 0.0 && a.is_some() {
                p.anchor = a;
            }
        }
    }

    /// World CoM.
    pub fn com(&mut self) -> Vector3<f64> {
        rbd::center_of_mass(&self.robot.model, &mut self.data, &self.q)
    }

    /// Kinetic plus potential energy.
    pub fn energy(&mut self) -> f64 {
        let model = &self.robot.model;
        rbd::kinetic_energy(model, &mut self.data, &self.q, &self.v)
            + rbd::potential_energy(model, &mut self.data, &self.q)
    }

    /// Total normal force on each foot.
    pub fn foot_normal_forces(&self) -> Vec<f64> {
        let mut out = vec![0.0; self.robot.feet.len()];
        for p in &self.points {
            out[p.foot] += p.force.z;
        }
        out
    }

    /// Lowest contact-point height of each foot (m, negative = penetration).
    pub fn foot_min_heights(&self) -> Vec<f64> {
        let mut out = vec![f64::INFINITY; self.robot.feet.len()];
        for p in &self.points {
            out[p.foot] = out[p.foot].min(p.position.z);
        }
        out
    }
}

/// Heel, toe, inner and outer edge of each sole. A foot's inner side is the one whose lateral
/// offset (in the world, at the standing pose) points towards the centre of the feet.
fn sole_edges(robot: &Robot, points: &[ContactPoint], c: &ContactSettings) -> Vec<SoleEdge> {
    let model = &robot.model;
    let mut data = Data::new(model);
    rbd::forward_kinematics(model, &mut data, &robot.q0);
    let placements: Vec<SE3> = robot
        .feet
        .iter()
        .map(|&f| rbd::frame_placement(model, &data, f))
        .collect();
    let centre = placements
        .iter()
        .map(|p| p.translation)
        .sum::<Vector3<f64>>()
        / placements.len().max(1) as f64;
    let mut edges = Vec::new();
    for (foot, pl) in placements.iter().enumerate() {
        let mine = |keep: &dyn Fn(&ContactPoint) -> bool| -> Vec<usize> {
            (0..points.len())
                .filter(|&i| points[i].foot == foot && keep(&points[i]))
                .collect()
        };
        // World-lateral direction from the foot towards the centre (a single foot: +y).
        let mut inward = centre - pl.translation;
        inward.z = 0.0;
        if inward.norm() < 1e-9 {
            inward = Vector3::y();
        }
        let plus_y_inward = (pl.rotation * Vector3::y()).dot(&inward) > 0.0;
        let (inner_y, outer_y) = if plus_y_inward {
            (c.sole_half_width, -c.sole_half_width)
        } else {
            (-c.sole_half_width, c.sole_half_width)
        };
        for (edge, pts) in [
            (Edge::Heel, mine(&|p| p.offset.x == c.sole_back)),
            (Edge::Toe, mine(&|p| p.offset.x == c.sole_front)),
            (Edge::Inner, mine(&|p| p.offset.y == inner_y)),
            (Edge::Outer, mine(&|p| p.offset.y == outer_y)),
        ] {
            edges.push(SoleEdge {
                foot,
                edge,
                points: pts,
            });
        }
    }
    edges
}

/// Tangent-space difference `dq` with `q = q0 (+) dq` (the linearisation's coordinates): joint
/// angles subtract, the free-flyer gives the body twist `log6(M0^-1 M)`.
pub fn tangent_difference(robot: &Robot, q0: &DVector<f64>, q: &DVector<f64>) -> DVector<f64> {
    let model = &robot.model;
    let mut dq = DVector::zeros(model.nv);
    for j in &model.joints {
        let (iq, iv) = (j.idx_q, j.idx_v);
        match j.kind {
            JointKind::FreeFlyer => {
                let m0: SE3 = j.kind.transform(&q0.as_slice()[iq..iq + 7]);
                let m1: SE3 = j.kind.transform(&q.as_slice()[iq..iq + 7]);
                let tw = rbd::spatial::log6(&m0.inverse().compose(&m1));
                for k in 0..3 {
                    dq[iv + k] = tw.linear[k];
                    dq[iv + 3 + k] = tw.angular[k];
                }
            }
            _ => dq[iv] = q[iq] - q0[iq],
        }
    }
    dq
}
