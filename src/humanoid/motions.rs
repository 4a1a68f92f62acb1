//! The reference motions and disturbances of TMSR Sec. V-D: a push on the torso, fast and slow
//! arm swings, and a hip rock-and-roll. A motion gives joint references `q_ref(t)` (offsets
//! from the standing pose on named joints) and external forces; rates and accelerations of the
//! references come from central differences of the (smooth) profiles.

use super::HumanoidError;
use super::robot::{Robot, closest};
use super::sim::ExternalForce;
use super::tasks::glob_match;
use nalgebra::{DVector, Vector3};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// One experiment's motion, as written in a study file (`kind = "push" | ...`).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum MotionSpec {
    /// Stand still.
    Stand,
    /// A constant world force (N) on a body frame's origin from `start` for `duration` s,
    /// along the horizontal direction `direction` (normalised; default +x, forward).
    Push {
        force: f64,
        #[serde(default = "default_push_start")]
        start: f64,
        #[serde(default = "default_push_duration")]
        duration: f64,
        #[serde(default = "default_push_frame")]
        frame: String,
        #[serde(default = "default_push_direction")]
        direction: [f64; 2],
    },
    /// Joints matching `joints` go `0 -> amplitude -> 0` (rad) in `duration` s with a cosine
    /// profile `amplitude (1 - cos(2 pi s)) / 2`, `s = (t - start) / duration`: half the
    /// duration out, half back, zero rate and finite jerk at both ends.
    ArmSwing {
        #[serde(default = "default_arm_joints")]
        joints: Vec<String>,
        amplitude: f64,
        duration: f64,
        #[serde(default = "default_motion_start")]
        start: f64,
    },
    /// Hip circling with the feet flat: the legs tilt as parallel links, sideways by
    /// `roll(t) = roll_amplitude e(t) sin(w t)` and fore-aft by
    /// `pitch(t) = pitch_amplitude e(t) cos(w t)`, `w = 2 pi / period`, `e` a smoothstep ramp
    /// up over `ramp` s and down over the last `ramp` s of `duration`. A tilt `phi` adds
    /// `+phi` to the hip joint and `-phi` to the ankle joint of the same axis on both legs, so
    /// pelvis and soles stay level and the pelvis moves about `leg length x phi`.
    HipRock {
        #[serde(default = "default_rock_duration")]
        duration: f64,
        #[serde(default = "default_rock_period")]
        period: f64,
        roll_amplitude: f64,
        pitch_amplitude: f64,
        #[serde(default = "default_rock_ramp")]
        ramp: f64,
        #[serde(default = "default_motion_start")]
        start: f64,
        #[serde(default = "default_roll_joints")]
        roll_joints: Vec<(String, f64)>,
        #[serde(default = "default_pitch_joints")]
        pitch_joints: Vec<(String, f64)>,
    },
}

impl MotionSpec {
    /// A push of `force` N with every other setting at its study-file default.
    pub fn push(force: f64) -> Self {
        MotionSpec::Push {
            force,
            start: default_push_start(),
            duration: default_push_duration(),
            frame: default_push_frame(),
            direction: default_push_direction(),
        }
    }
}

fn default_push_start() -> f64 {
    0.1
}
fn default_push_duration() -> f64 {
    0.1
}
fn default_push_frame() -> String {
    "chest".into()
}
fn default_push_direction() -> [f64; 2] {
    [1.0, 0.0]
}
fn default_arm_joints() -> Vec<String> {
    vec!["*shoulder_pitch".into()]
}
fn default_motion_start() -> f64 {
    0.1
}
fn default_rock_duration() -> f64 {
    4.0
}
fn default_rock_period() -> f64 {
    2.0
}
fn default_rock_ramp() -> f64 {
    0.5
}
fn default_roll_joints() -> Vec<(String, f64)> {
    vec![("*hip_roll".into(), 1.0), ("*ankle_roll".into(), -1.0)]
}
fn default_pitch_joints() -> Vec<(String, f64)> {
    vec![("*hip_pitch".into(), 1.0), ("*ankle_pitch".into(), -1.0)]
}

/// Scalar profile of a motion channel.
#[derive(Clone, Debug)]
enum Profile {
    Cosine {
        amplitude: f64,
        start: f64,
        duration: f64,
    },
    Rock {
        amplitude: f64,
        start: f64,
        duration: f64,
        period: f64,
        ramp: f64,
        phase: f64,
    },
}

fn smoothstep(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * x * (10.0 - 15.0 * x + 6.0 * x * x)
}

impl Profile {
    fn value(&self, t: f64) -> f64 {
        match *self {
            Profile::Cosine {
                amplitude,
                start,
                duration,
            } => {
                let s = (t - start) / duration;
                if (0.0..=1.0).contains(&s) {
                    amplitude * (1.0 - (2.0 * PI * s).cos()) / 2.0
                } else {
                    0.0
                }
            }
            Profile::Rock {
                amplitude,
                start,
                duration,
                period,
                ramp,
                phase,
            } => {
                let tau = t - start;
                if !(0.0..=duration).contains(&tau) {
                    return 0.0;
                }
                let e = smoothstep(tau / ramp) * smoothstep((duration - tau) / ramp);
                amplitude * e * (2.0 * PI * tau / period + phase).sin()
            }
        }
    }
}

/// A motion bound to a robot: joint channels and pushes.
#[derive(Clone, Debug)]
pub struct Motion {
    /// (actuated index, coefficient, profile index).
    channels: Vec<(usize, f64, usize)>,
    profiles: Vec<Profile>,
    push: Option<(usize, Vector3<f64>, f64, f64)>,
    /// When the motion is over (s).
    pub end: f64,
    na: usize,
}

fn positive(x: f64, what: &str) -> Result<(), HumanoidError> {
    if x > 0.0 && x.is_finite() {
        Ok(())
    } else {
        Err(HumanoidError::Robot(format!(
            "motion: {what} must be a positive number, got {x}"
        )))
    }
}

fn joints_matching(robot: &Robot, pattern: &str) -> Result<Vec<usize>, HumanoidError> {
    let ids: Vec<usize> = (0..robot.na())
        .filter(|&i| glob_match(pattern, &robot.actuated_names[i]))
        .collect();
    if ids.is_empty() {
        let names: Vec<&str> = robot.actuated_names.iter().map(|s| s.as_str()).collect();
        return Err(HumanoidError::Unknown {
            what: "motion joint pattern",
            name: pattern.to_string(),
            close: closest(pattern, &names),
        });
    }
    Ok(ids)
}

impl Motion {
    pub fn new(robot: &Robot, spec: &MotionSpec) -> Result<Self, HumanoidError> {
        let mut m = Motion {
            channels: Vec::new(),
            profiles: Vec::new(),
            push: None,
            end: 0.0,
            na: robot.na(),
        };
        match spec {
            MotionSpec::Stand => {}
            MotionSpec::Push {
                force,
                start,
                duration,
                frame,
                direction,
            } => {
                positive(*duration, "push duration")?;
                let id = robot.model.frame_id(frame).ok_or_else(|| {
                    let names: Vec<&str> =
                        robot.model.frames.iter().map(|f| f.name.as_str()).collect();
                    HumanoidError::Unknown {
                        what: "push frame",
                        name: frame.clone(),
                        close: closest(frame, &names),
                    }
                })?;
                let d = Vector3::new(direction[0], direction[1], 0.0);
                if d.norm() <= 0.0 || !d.norm().is_finite() || !force.is_finite() {
                    return Err(HumanoidError::Robot(
                        "push: direction must be a non-zero horizontal vector, force finite".into(),
                    ));
                }
                m.push = Some((id, d.normalize() * *force, *start, start + duration));
                m.end = start + duration;
            }
            MotionSpec::ArmSwing {
                joints,
                amplitude,
                duration,
                start,
            } => {
                positive(*duration, "arm swing duration")?;
                m.profiles.push(Profile::Cosine {
                    amplitude: *amplitude,
                    start: *start,
                    duration: *duration,
                });
                for p in joints {
                    for i in joints_matching(robot, p)? {
                        m.channels.push((i, 1.0, 0));
                    }
                }
                m.end = start + duration;
            }
            MotionSpec::HipRock {
                duration,
                period,
                roll_amplitude,
                pitch_amplitude,
                ramp,
                start,
                roll_joints,
                pitch_joints,
            } => {
                positive(*duration, "hip rock duration")?;
                positive(*period, "hip rock period")?;
                positive(*ramp, "hip rock ramp")?;
                for (k, (amp, phase, joints)) in [
                    (*roll_amplitude, 0.0, roll_joints),
                    (*pitch_amplitude, PI / 2.0, pitch_joints),
                ]
                .into_iter()
                .enumerate()
                {
                    m.profiles.push(Profile::Rock {
                        amplitude: amp,
                        start: *start,
                        duration: *duration,
                        period: *period,
                        ramp: *ramp,
                        phase,
                    });
                    for (p, c) in joints {
                        for i in joints_matching(robot, p)? {
                            m.channels.push((i, *c, k));
                        }
                    }
                }
                m.end = start + duration;
            }
        }
        Ok(m)
    }

    /// Offsets of the actuated joints from the standing pose at `t` (na).
    pub fn joint_offsets(&self, t: f64, out: &mut DVector<f64>) {
        out.fill(0.0);
        for &(i, c, p) in &self.channels {
            out[i] += c * self.profiles[p].value(t);
        }
    }

    /// `(offset, rate, acceleration)` of the actuated joints at `t` (central differences).
    pub fn reference(&self, t: f64) -> (DVector<f64>, DVector<f64>, DVector<f64>) {
        let h = 1e-4;
        let size = self.na;
        let (mut q, mut qp, mut qm) = (
            DVector::zeros(size),
            DVector::zeros(size),
            DVector::zeros(size),
        );
        self.joint_offsets(t, &mut q);
        self.joint_offsets(t + h, &mut qp);
        self.joint_offsets(t - h, &mut qm);
        let qd = (&qp - &qm) / (2.0 * h);
        let qdd = (&qp - &q * 2.0 + &qm) / (h * h);
        (q, qd, qdd)
    }

    /// External forces acting at `t`.
    pub fn external(&self, t: f64) -> Vec<ExternalForce> {
        match self.push {
            Some((frame, force, t0, t1)) if t >= t0 && t < t1 => {
                vec![ExternalForce { frame, force }]
            }
            _ => Vec::new(),
        }
    }

    /// Whether any joint reference moves.
    pub fn moves_joints(&self) -> bool {
        !self.channels.is_empty()
    }
}
