//! Task outputs of TMSR (docs/conventions.md): `com` (CoM position and velocity), the angle and rate
//! of joints chosen by glob patterns, or all states, as an output matrix on the full state
//! `x = [dq; v]`.

use super::HumanoidError;
use super::linearize::LinearModel;
use crate::linalg::Mat;
use serde::{Deserialize, Serialize};

/// One task of a study file (`[tasks.<name>]`).
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TaskSpec {
    /// CoM position and velocity rows `[Jcom 0; 0 Jcom]`.
    #[serde(default)]
    pub com: bool,
    /// Glob patterns (`*`, `?`) on actuated joint names: angle and rate rows of each match.
    #[serde(default)]
    pub joints: Vec<String>,
    /// Patterns removed from the `joints` matches.
    #[serde(default)]
    pub exclude: Vec<String>,
    /// `C = I` (every state an output); overrides the others.
    #[serde(default)]
    pub all_states: bool,
}

/// A task's output matrix and what each row is.
#[derive(Clone, Debug)]
pub struct TaskOutput {
    /// p x 2nv on the full state.
    pub c: Mat,
    pub labels: Vec<String>,
    /// The actuated joints whose angle and rate are outputs.
    pub joints: Vec<String>,
}

/// `*` matches any run of characters, `?` exactly one; everything else literally.
pub fn glob_match(pattern: &str, name: &str) -> bool {
    let p: Vec<char> = pattern.chars().collect();
    let s: Vec<char> = name.chars().collect();
    let (mut pi, mut si) = (0, 0);
    let (mut star, mut mark) = (None, 0);
    while si < s.len() {
        if pi < p.len() && (p[pi] == '?' || p[pi] == s[si]) {
            pi += 1;
            si += 1;
        } else if pi < p.len() && p[pi] == '*' {
            star = Some(pi);
            mark = si;
            pi += 1;
        } else if let Some(st) = star {
            pi = st + 1;
            mark += 1;
            si = mark;
        } else {
            return false;
        }
    }
    while pi < p.len() && p[pi] == '*' {
        pi += 1;
    }
    pi == p.len()
}

pub fn task_output(
    lin: &LinearModel,
    task: &str,
    spec: &TaskSpec,
) -> Result<TaskOutput, HumanoidError> {
    let nv = lin.nv;
    let err = |message: String| HumanoidError::Task {
        task: task.to_string(),
        message,
    };
    if spec.all_states {
        let mut labels: Vec<String> = (0..nv).map(|i| format!("dq{i}")).collect();
        labels.extend((0..nv).map(|i| format!("v{i}")));
        return Ok(TaskOutput {
            c: Mat::identity(2 * nv, 2 * nv),
            labels,
            joints: lin.joint_names.clone(),
        });
    }
    for p in spec.joints.iter().chain(&spec.exclude) {
        if !lin.joint_names.iter().any(|n| glob_match(p, n)) {
            return Err(err(format!(
                "pattern '{p}' matches no actuated joint (joints are: {})",
                lin.joint_names.join(", ")
            )));
        }
    }
    let chosen: Vec<usize> = (0..lin.joint_names.len())
        .filter(|&i| {
            let n = &lin.joint_names[i];
            spec.joints.iter().any(|p| glob_match(p, n))
                && !spec.exclude.iter().any(|p| glob_match(p, n))
        })
        .collect();
    if !spec.com && chosen.is_empty() {
        return Err(err(
            "no outputs: set com = true, all_states = true, or joints patterns that match \
             something after exclude"
                .to_string(),
        ));
    }
    let p = if spec.com { 6 } else { 0 } + 2 * chosen.len();
    let mut c = Mat::zeros(p, 2 * nv);
    let mut labels = Vec::new();
    let mut row = 0;
    if spec.com {
        for axis in 0..3 {
            for j in 0..nv {
                c[(row + axis, j)] = lin.jcom[(axis, j)];
                c[(row + 3 + axis, nv + j)] = lin.jcom[(axis, j)];
            }
        }
        for s in ["com_x", "com_y", "com_z", "com_vx", "com_vy", "com_vz"] {
            labels.push(s.to_string());
        }
        row += 6;
    }
    for &i in &chosen {
        let iv = lin.actuated[i];
        c[(row, iv)] = 1.0;
        c[(row + 1, nv + iv)] = 1.0;
        labels.push(format!("{}_angle", lin.joint_names[i]));
        labels.push(format!("{}_rate", lin.joint_names[i]));
        row += 2;
    }
    Ok(TaskOutput {
        c,
        labels,
        joints: chosen.iter().map(|&i| lin.joint_names[i].clone()).collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::glob_match;

    #[test]
    fn glob_patterns() {
        assert!(glob_match("*hip*", "l_hip_yaw"));
        assert!(glob_match("?_knee_pitch", "r_knee_pitch"));
        assert!(!glob_match("?_knee", "r_knee_pitch"));
        assert!(glob_match("*", ""));
        assert!(glob_match("a*b*c", "axxbyyc"));
        assert!(!glob_match("a*b*c", "axxbyy"));
        assert!(glob_match("l_*_pitch", "l_hip_pitch"));
    }
}
