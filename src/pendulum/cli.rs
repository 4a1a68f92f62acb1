//! Library side of `stance pendulum bounds|pose`: JSON-ready results and clear input errors.

use serde_json::{Value, json};

use super::bounds::bounds;
use super::model::Model;
use super::pose::{Criterion, effort_pose, robust_pose};
use super::settings::Settings;
use super::strategy::Strategy;
use super::{PendulumError, Result};

/// Parses `"lqr,atr,utr"` (case-insensitive; empty entries ignored).
pub fn parse_strategies(list: &str) -> Result<Vec<Strategy>> {
    list.split(',')
        .filter(|s| !s.trim().is_empty())
        .map(str::parse)
        .collect()
}

/// One JSON object per strategy: `{"strategy", "p_plus", "p_minus"}` (kg m/s, `p_minus <= 0`).
pub fn bounds_json(
    pose: &[f64],
    strategies: &[Strategy],
    links: &str,
    settings: &Settings,
) -> Result<Vec<Value>> {
    settings.validate()?;
    let model = Model::from_name(links, settings.g)?;
    model.check_len(pose)?;
    if pose.iter().any(|v| !v.is_finite()) {
        return Err(PendulumError::Settings(format!(
            "pose angles must be finite, got {pose:?}"
        )));
    }
    strategies
        .iter()
        .map(|&s| {
            let b = bounds(&model, pose, s, settings)?;
            Ok(json!({"strategy": s.name(), "p_plus": b.p_plus, "p_minus": b.p_minus}))
        })
        .collect()
}

/// The optimal pose at CoM height `y_com` for `criterion` (`sse|lqr|atr|utr`), with its CoM,
/// effort and (for robust criteria) bounds.
pub fn pose_json(y_com: f64, criterion: &str, links: &str, settings: &Settings) -> Result<Value> {
    let criterion: Criterion = criterion.parse()?;
    let model = Model::from_name(links, settings.g)?;
    let y_max = super::pose::max_com_height(&model);
    if !(y_com.is_finite() && y_com > 0.0 && y_com <= y_max) {
        return Err(PendulumError::Unreachable { y_com, y_max });
    }
    Ok(match criterion {
        Criterion::Sse => {
            let p = effort_pose(&model, y_com, settings)?;
            json!({"criterion": "sse", "theta": p.theta, "x_com": p.x_com, "y_com": p.y_com, "effort": p.effort})
        }
        Criterion::Robust(s) => {
            let r = robust_pose(&model, y_com, s, settings)?;
            json!({"criterion": s.name(), "theta": r.pose.theta, "x_com": r.pose.x_com, "y_com": r.pose.y_com,
                   "effort": r.pose.effort, "p_plus": r.bounds.p_plus, "p_minus": r.bounds.p_minus, "cost": r.cost})
        }
    })
}
