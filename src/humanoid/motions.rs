//! The reference motions and disturbances of TMSR Sec. V-D: a push on the torso, fast and slow
//! arm swings, and a hip rock-and-roll. A motion gives joint references `q_ref(t)` (offsets
//! from the standing pose on named joints) and external forces. Rates and accelerations of the
//! references are the profiles' analytic derivatives. Every profile is built from the quintic
//! minimum-jerk step `s^3 (10 - 15 s + 6 s^2)`, so references start and end with zero rate and
//! zero acceleration and their jerk is bounded (docs/conventions.md).

use super::HumanoidError;
use super::robot::{Robot, closest};
use super::sim::ExternalForce;
use super::tasks::glob_match;
use crate::serde_checks as checks;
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
        #[serde(deserialize_with = "checks::finite")]
        force: f64,
        #[serde(default = "default_push_start", deserialize_with = "checks::seconds")]
        start: f64,
        #[serde(
            default = "default_push_duration",
            deserialize_with = "checks::duration"
        )]
        duration: f64,
        #[serde(default = "default_push_frame")]
        frame: String,
        #[serde(
            default = "default_push_direction",
            deserialize_with = "checks::finite_pair"
        )]
        direction: [f64; 2],
    },
    /// Joints matching `joints` go `0 -> amplitude -> 0` (rad) in `duration` s: out in the
    /// first half and back in the second, each half a quintic minimum-jerk step, so rate and
    /// acceleration are zero at the start, at the turn and at the end, and the jerk is bounded
    /// by `60 |amplitude| / (duration / 2)^3`.
    ArmSwing {
        #[serde(default = "default_arm_joints")]
        joints: Vec<String>,
        #[serde(deserialize_with = "checks::finite")]
        amplitude: f64,
        #[serde(deserialize_with = "checks::duration")]
        duration: f64,
        #[serde(default = "default_motion_start", deserialize_with = "checks::seconds")]
        start: f64,
    },
    /// Hip circling with the feet flat: the legs tilt as parallel links, sideways by
    /// `roll(t) = roll_amplitude e(t) sin(w t)` and fore-aft by
    /// `pitch(t) = pitch_amplitude e(t) cos(w t)`, `w = 2 pi / period`, `e` a smoothstep ramp
    /// up over `ramp` s and down over the last `ramp` s of `duration`. A tilt `phi` adds
    /// `+phi` to the hip joint and `-phi` to the ankle joint of the same axis on both legs, so
    /// pelvis and soles stay level and the pelvis moves about `leg length x phi`.
    HipRock {
        #[serde(
            default = "default_rock_duration",
            deserialize_with = "checks::duration"
        )]
        duration: f64,
        #[serde(default = "default_rock_period", deserialize_with = "checks::duration")]
        period: f64,
        #[serde(deserialize_with = "checks::finite")]
        roll_amplitude: f64,
        #[serde(deserialize_with = "checks::finite")]
        pitch_amplitude: f64,
        #[serde(default = "default_rock_ramp", deserialize_with = "checks::seconds")]
        ramp: f64,
        #[serde(default = "default_motion_start", deserialize_with = "checks::seconds")]
        start: f64,
        #[serde(
            default = "default_roll_joints",
            deserialize_with = "checks::finite_gains"
        )]
        roll_joints: Vec<(String, f64)>,
        #[serde(
            default = "default_pitch_joints",
            deserialize_with = "checks::finite_gains"
        )]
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

impl MotionSpec {
    /// The default arm swing (shoulder pitches) of `amplitude` rad in `duration` s.
    pub fn arm_swing(amplitude: f64, duration: f64) -> Self {
        MotionSpec::ArmSwing {
            joints: default_arm_joints(),
            amplitude,
            duration,
            start: default_motion_start(),
        }
    }

    /// The default hip rock-and-roll with equal roll and pitch amplitudes (rad) and `period` s.
    pub fn hip_rock(amplitude: f64, period: f64) -> Self {
        MotionSpec::HipRock {
            duration: default_rock_duration(),
            period,
            roll_amplitude: amplitude,
            pitch_amplitude: amplitude,
            ramp: default_rock_ramp(),
            start: default_motion_start(),
            roll_joints: default_roll_joints(),
            pitch_joints: default_pitch_joints(),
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
    OutAndBack {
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

/// The quintic minimum-jerk step on `[0, 1]` and its first two derivatives (clamped outside).
fn smoothstep(x: f64) -> [f64; 3] {
    if x <= 0.0 {
        return [0.0; 3];
    }
    if x >= 1.0 {
        return [1.0, 0.0, 0.0];
    }
    let x2 = x * x;
    [
        x2 * x * (10.0 - 15.0 * x + 6.0 * x2),
        30.0 * x2 * (1.0 - x) * (1.0 - x),
        60.0 * x * (1.0 - x) * (1.0 - 2.0 * x),
    ]
}

impl Profile {
    /// Value, rate and acceleration at `t`.
    fn eval(&self, t: f64) -> [f64; 3] {
        match *self {
            Profile::OutAndBack {
                amplitude,
                start,
                duration,
            } => {
                let half = duration / 2.0;
                let tau = t - start;
                if !(0.0..=duration).contains(&tau) {
                    return [0.0; 3];
                }
                let (s, sign) = if tau <= half {
                    (tau / half, 1.0)
                } else {
                    ((duration - tau) / half, -1.0)
                };
                let [f, f1, f2] = smoothstep(s);
                [
                    amplitude * f,
                    amplitude * sign * f1 / half,
                    amplitude * f2 / (half * half),
                ]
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
                    return [0.0; 3];
                }
                // Envelope e = up(tau / ramp) * down((duration - tau) / ramp).
                let [u, u1, u2] = smoothstep(tau / ramp);
                let [d, d1, d2] = smoothstep((duration - tau) / ramp);
                let (u1, u2) = (u1 / ramp, u2 / (ramp * ramp));
                let (d1, d2) = (-d1 / ramp, d2 / (ramp * ramp));
                let e = u * d;
                let e1 = u1 * d + u * d1;
                let e2 = u2 * d + 2.0 * u1 * d1 + u * d2;
                let w = 2.0 * PI / period;
                let (sn, cs) = (w * tau + phase).sin_cos();
                [
                    amplitude * e * sn,
                    amplitude * (e1 * sn + e * w * cs),
                    amplitude * (e2 * sn + 2.0 * e1 * w * cs - e * w * w * sn),
                ]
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
                m.profiles.push(Profile::OutAndBack {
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

    /// `(offset, rate, acceleration)` of the actuated joints at `t`, into `out` (na each).
    pub fn reference_into(&self, t: f64, out: &mut [DVector<f64>; 3]) {
        for o in out.iter_mut() {
            o.fill(0.0);
        }
        for &(i, c, p) in &self.channels {
            let v = self.profiles[p].eval(t);
            for k in 0..3 {
                out[k][i] += c * v[k];
            }
        }
    }

    /// `(offset, rate, acceleration)` of the actuated joints at `t`.
    pub fn reference(&self, t: f64) -> (DVector<f64>, DVector<f64>, DVector<f64>) {
        let mut out = [
            DVector::zeros(self.na),
            DVector::zeros(self.na),
            DVector::zeros(self.na),
        ];
        self.reference_into(t, &mut out);
        let [q, qd, qdd] = out;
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

#[cfg(test)]
mod tests {
    use super::*;

    fn swing() -> Profile {
        Profile::OutAndBack {
            amplitude: -1.25,
            start: 0.1,
            duration: 1.0,
        }
    }

    fn rock() -> Profile {
        Profile::Rock {
            amplitude: 0.04,
            start: 0.1,
            duration: 4.0,
            period: 2.0,
            ramp: 0.5,
            phase: 0.3,
        }
    }

    #[test]
    fn profiles_start_turn_and_end_at_rest() {
        let p = swing();
        for t in [0.0, 0.1, 0.6, 1.1, 1.5] {
            let [_, v, a] = p.eval(t);
            assert!(
                v.abs() < 1e-12 && a.abs() < 1e-9,
                "t = {t}: rate {v}, acc {a}"
            );
        }
        assert!(
            (p.eval(0.6)[0] + 1.25).abs() < 1e-12,
            "the turn reaches the amplitude"
        );
        let r = rock();
        for t in [0.1, 4.1] {
            let [x, v, a] = r.eval(t);
            assert!(
                x.abs() < 1e-12 && v.abs() < 1e-12 && a.abs() < 1e-9,
                "t = {t}"
            );
        }
    }

    #[test]
    fn analytic_rates_match_differences_of_the_value() {
        let h = 1e-5;
        for p in [swing(), rock()] {
            for k in 1..200 {
                let t = 0.1 + k as f64 * 0.0213;
                let [_, v, a] = p.eval(t);
                let fd_v = (p.eval(t + h)[0] - p.eval(t - h)[0]) / (2.0 * h);
                let fd_a = (p.eval(t + h)[1] - p.eval(t - h)[1]) / (2.0 * h);
                assert!((v - fd_v).abs() < 1e-6 * (1.0 + v.abs()), "{p:?} t = {t}");
                assert!((a - fd_a).abs() < 1e-5 * (1.0 + a.abs()), "{p:?} t = {t}");
            }
        }
    }

    /// Jerk as the difference quotient of the analytic acceleration over the whole swing,
    /// across its start, turn and end: a profile whose acceleration jumps (the cosine it
    /// replaced jumps by 2 pi^2 |A| / T^2 at both ends) fails this by orders of magnitude.
    #[test]
    fn the_swing_jerk_stays_within_the_quintic_bound() {
        let p = swing();
        let half: f64 = 0.5;
        let bound = 60.0 * 1.25 / half.powi(3);
        let h = 1e-6;
        let mut worst: f64 = 0.0;
        let mut t = 0.0;
        while t < 1.3 {
            let jerk = (p.eval(t + h)[2] - p.eval(t)[2]) / h;
            worst = worst.max(jerk.abs());
            t += 1e-4;
        }
        assert!(worst <= bound * 1.001, "jerk {worst} above {bound}");
        assert!(
            worst > 0.5 * bound,
            "jerk {worst}: the profile barely moves"
        );
    }
}
