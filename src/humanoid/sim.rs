//! Nonlinear simulation of the free-floating humanoid on compliant ground (TMSR Sec. V): full
//! rigid-body dynamics `M(q) vdot + h(q, v) = S^T tau + sum_i J_i^T f_i + J_ext^T f_ext`,
//! solved by Cholesky of the CRBA mass matrix each step, and at least four contact points per
//! sole (the corners of a rectangle around each foot frame).
//!
//! Contact model, per point: a unilateral spring-damper normal force `fn = max(0, k d - c zdot)`
//! for penetration `d = -z > 0` (never pulls), and a tangential spring-damper anchored where the
//! point touched down, `ft = -kt (p - p_anchor) - ct pdot`, capped at `mu fn`; while capped the
//! anchor follows the point (the point slides), so static friction holds exactly until the
//! Coulomb cone is reached. The step is semi-implicit (symplectic) Euler on the configuration
//! manifold: `v+ = v + dt vdot(q, v)`, `q+ = q (+) dt v+`.

use super::HumanoidError;
use super::robot::Robot;
use crate::rbd::{self, Data, JointKind, Motion, SE3};
use nalgebra::{DMatrix, DVector, Vector3};
use serde::{Deserialize, Serialize};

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

/// Solver settings: one step size and one contact model for every experiment.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SimSettings {
    /// Integration step (s).
    #[serde(deserialize_with = "crate::serde_checks::positive")]
    pub dt: f64,
    /// Viscous friction in every actuated joint (N m s/rad); 0 = ideal joints.
    #[serde(deserialize_with = "crate::serde_checks::finite_nonneg")]
    pub joint_damping: f64,
    pub contact: ContactSettings,
}

impl Default for SimSettings {
    fn default() -> Self {
        SimSettings {
            dt: 1e-4,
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
    data: Data,
    jac: DMatrix<f64>,
    generalized: DVector<f64>,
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
            data: Data::new(model),
            jac: DMatrix::zeros(6, nv),
            generalized: DVector::zeros(nv),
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
        for p in &mut self.points {
            let depth = -p.position.z;
            if depth <= 0.0 {
                p.anchor = None;
                p.force = Vector3::zeros();
                continue;
            }
            let fz = (c.normal_stiffness * depth - c.normal_damping * p.velocity.z).max(0.0);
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

    /// Adds `J^T f` of a wrench at a frame's origin (LOCAL Jacobian).
    /// `f` carries a LOCAL force (linear) and LOCAL moment about the frame origin (angular).
    fn add_frame_force(&mut self, frame: usize, f: &Motion) {
        let model = &self.robot.model;
        rbd::frame_jacobian(model, &self.data, frame, &mut self.jac);
        for col in 0..model.nv {
            let mut s = 0.0;
            for r in 0..3 {
                s += self.jac[(r, col)] * f.linear[r] + self.jac[(r + 3, col)] * f.angular[r];
            }
            self.generalized[col] += s;
        }
    }

    /// One semi-implicit Euler step with commanded actuator torques `tau` (na) and external
    /// forces. The actuators deliver `tau` clipped to the robot's effort limits (the paper's
    /// QP leaves torque limits out; a real motor does not), and `saturated` counts the clipped
    /// joints.
    pub fn step(
        &mut self,
        tau: &DVector<f64>,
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
        let dt = self.settings.dt;
        // The bias pass leaves placements and twists at (q, v) in `data`.
        let h = rbd::bias(&self.robot.model, &mut self.data, &self.q, &self.v);
        self.point_kinematics();
        self.contact_forces();
        self.generalized.fill(0.0);
        self.saturated = 0;
        for (i, &iv) in self.robot.actuated.iter().enumerate() {
            let limit = self.robot.effort_limits[i];
            let applied = tau[i].clamp(-limit, limit);
            if applied != tau[i] {
                self.saturated += 1;
            }
            self.generalized[iv] = applied - self.settings.joint_damping * self.v[iv];
        }
        for foot in 0..self.robot.feet.len() {
            let frame = self.robot.feet[foot];
            let rot = rbd::frame_placement(&self.robot.model, &self.data, frame).rotation;
            let mut wrench = Motion::ZERO;
            let mut any = false;
            for p in self.points.iter().filter(|p| p.foot == foot) {
                if p.force == Vector3::zeros() {
                    continue;
                }
                any = true;
                let fl = rot.transpose() * p.force;
                wrench.linear += fl;
                wrench.angular += p.offset.cross(&fl);
            }
            if any {
                self.add_frame_force(frame, &wrench);
            }
        }
        for e in external {
            let rot = rbd::frame_placement(&self.robot.model, &self.data, e.frame).rotation;
            let w = Motion::new(rot.transpose() * e.force, Vector3::zeros());
            self.add_frame_force(e.frame, &w);
        }
        // The bias pass above left the placements at q in `data`.
        let m = rbd::crba_at_placements(&self.robot.model, &mut self.data);
        let chol = m.clone().cholesky().ok_or_else(|| {
            HumanoidError::Numerics("mass matrix is not positive definite".to_string())
        })?;
        let mut rhs = &self.generalized - h;
        chol.solve_mut(&mut rhs);
        for i in 0..nv {
            self.v[i] += dt * rhs[i];
        }
        let step = &self.v * dt;
        self.q = self.robot.model.integrate(&self.q, &step);
        self.t += dt;
        if !self.q.iter().chain(self.v.iter()).all(|x| x.is_finite()) {
            return Err(HumanoidError::Numerics(format!(
                "simulation diverged at t = {:.4} s (non-finite state)",
                self.t
            )));
        }
        Ok(())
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
