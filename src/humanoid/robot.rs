//! A humanoid: a free-flyer model, its foot frames and its standing configuration.

use super::HumanoidError;
use crate::rbd::{self, Data, JointKind, Model, RootJoint};
use nalgebra::{DMatrix, DVector};
use std::collections::BTreeMap;
use std::path::Path;

/// A free-flyer robot standing on its foot frames.
#[derive(Clone, Debug)]
pub struct Robot {
    pub model: Model,
    /// Frame indices of the feet (welded to the ground by the linear model).
    pub feet: Vec<usize>,
    pub foot_names: Vec<String>,
    /// Standing configuration: the pose's joint angles, root placed so that the lower foot
    /// frame touches `z = 0`.
    pub q0: DVector<f64>,
    /// Velocity indices of the actuated joints (every joint but the free-flyer root).
    pub actuated: Vec<usize>,
    pub actuated_names: Vec<String>,
    /// Effort limit of each actuated joint (URDF `<limit effort>`; `INFINITY` where the model
    /// states none): the simulator's actuators saturate there.
    pub effort_limits: Vec<f64>,
}

impl Robot {
    /// Loads a URDF (a free-flyer root is added) and stands it on `feet` in `pose`
    /// (joint name -> angle in rad; missing joints at zero).
    pub fn from_urdf(
        path: &Path,
        feet: &[String],
        pose: &BTreeMap<String, f64>,
    ) -> Result<Self, HumanoidError> {
        let model = rbd::load_urdf(path, RootJoint::FreeFlyer)?;
        Robot::new(model, feet, pose)
    }

    pub fn new(
        model: Model,
        feet: &[String],
        pose: &BTreeMap<String, f64>,
    ) -> Result<Self, HumanoidError> {
        match model.joints.first() {
            Some(j) if j.kind == JointKind::FreeFlyer && j.parent.is_none() => {}
            _ => {
                return Err(HumanoidError::Robot(format!(
                    "model '{}' must have a free-flyer root joint first",
                    model.name
                )));
            }
        }
        if feet.is_empty() {
            return Err(HumanoidError::Robot("no foot frames given".into()));
        }
        let mut actuated = Vec::new();
        let mut actuated_names = Vec::new();
        let mut effort_limits = Vec::new();
        for j in &model.joints[1..] {
            if j.nv() != 1 {
                return Err(HumanoidError::Robot(format!(
                    "joint '{}' is a second free-flyer; only the root may float",
                    j.name
                )));
            }
            actuated.push(j.idx_v);
            actuated_names.push(j.name.clone());
            effort_limits.push(j.effort_limit);
        }
        let frame_names: Vec<&str> = model.frames.iter().map(|f| f.name.as_str()).collect();
        let mut foot_ids = Vec::new();
        for f in feet {
            let id = model.frame_id(f).ok_or_else(|| HumanoidError::Unknown {
                what: "foot frame",
                name: f.clone(),
                close: closest(f, &frame_names),
            })?;
            if model.frames[id].parent_joint.is_none() {
                return Err(HumanoidError::Robot(format!(
                    "foot frame '{f}' is attached to the world, not to the robot"
                )));
            }
            foot_ids.push(id);
        }
        let mut q0 = model.neutral();
        let joint_names: Vec<&str> = model.joints.iter().map(|j| j.name.as_str()).collect();
        for (name, &angle) in pose {
            let id = model.joint_id(name).filter(|&id| id > 0).ok_or_else(|| {
                HumanoidError::Unknown {
                    what: "pose joint",
                    name: name.clone(),
                    close: closest(name, &joint_names[1..]),
                }
            })?;
            if !angle.is_finite() {
                return Err(HumanoidError::Robot(format!(
                    "pose angle of '{name}' is not a finite number"
                )));
            }
            q0[model.joints[id].idx_q] = angle;
        }
        let mut data = Data::new(&model);
        rbd::forward_kinematics(&model, &mut data, &q0);
        let lowest = foot_ids
            .iter()
            .map(|&f| rbd::frame_placement(&model, &data, f).translation.z)
            .fold(f64::INFINITY, f64::min);
        q0[2] -= lowest;
        Ok(Robot {
            model,
            feet: foot_ids,
            foot_names: feet.to_vec(),
            q0,
            actuated,
            actuated_names,
            effort_limits,
        })
    }

    pub fn nv(&self) -> usize {
        self.model.nv
    }

    /// Number of actuated joints.
    pub fn na(&self) -> usize {
        self.actuated.len()
    }

    /// Selection matrix `S` (na x nv): `S^T tau` are the generalised actuator forces.
    pub fn selection(&self) -> DMatrix<f64> {
        let mut s = DMatrix::zeros(self.na(), self.nv());
        for (i, &iv) in self.actuated.iter().enumerate() {
            s[(i, iv)] = 1.0;
        }
        s
    }
}

/// Up to five names closest to `name` (edit distance, then substring matches first).
pub fn closest(name: &str, candidates: &[&str]) -> Vec<String> {
    let lower = name.to_lowercase();
    let mut scored: Vec<(usize, &str)> = candidates
        .iter()
        .map(|c| {
            let cl = c.to_lowercase();
            let d = levenshtein(&lower, &cl);
            let bonus = if cl.contains(&lower) || lower.contains(&cl) {
                0
            } else {
                1
            };
            (d * 2 + bonus, *c)
        })
        .collect();
    scored.sort();
    scored
        .into_iter()
        .take(5)
        .map(|(_, c)| c.to_string())
        .collect()
}

fn levenshtein(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, &cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != cb);
            cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}
