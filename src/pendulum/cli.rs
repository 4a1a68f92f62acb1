//! Library side of `stance pendulum bounds|pose`: JSON-ready results and clear input errors.

use serde_json::{Value, json};

use super::bounds::bounds;
use super::model::Model;
use super::pose::{Criterion, effort_pose};
use super::robust::robust_pose_alone;
use super::settings::Settings;
use super::strategy::Strategy;
use super::{PendulumError, Result};

/// Parses `"lqr,atr,utr"` (case-insensitive; empty entries ignored, but at least one needed).
pub fn parse_strategies(list: &str) -> Result<Vec<Strategy>> {
    let v: Vec<Strategy> = list
        .split(',')
        .filter(|s| !s.trim().is_empty())
        .map(str::parse)
        .collect::<Result<_>>()?;
    if v.is_empty() {
        return Err(PendulumError::Settings(format!(
            "--strategies: expected at least one of lqr, atr, utr (comma-separated), got '{list}'"
        )));
    }
    Ok(v)
}

/// Refuses a pose outside the link limits of Eq. 15 (`theta1` in `[0, pi/2]`, the others in
/// `[0, pi]`) or one the simulation counts as failed from the start (`|phi| > max_link_angle`).
pub fn check_pose(model: &Model, pose: &[f64], settings: &Settings) -> Result<()> {
    use std::f64::consts::{FRAC_PI_2, PI};
    for (k, &t) in pose.iter().enumerate() {
        let hi = if k == 0 { FRAC_PI_2 } else { PI };
        if !(t.is_finite() && (0.0..=hi).contains(&t)) {
            return Err(PendulumError::Settings(format!(
                "--pose: theta{} = {t} rad is outside the link limits [0, {hi:.4}]",
                k + 1
            )));
        }
    }
    let phi = model.absolute_angles(pose)?;
    if let Some((k, p)) = phi
        .iter()
        .enumerate()
        .find(|(_, p)| p.abs() > settings.max_link_angle)
    {
        return Err(PendulumError::Settings(format!(
            "--pose: link {} leans {p:.4} rad, beyond max_link_angle = {:.4} rad",
            k + 1,
            settings.max_link_angle
        )));
    }
    Ok(())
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
    check_pose(&model, pose, settings)?;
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
    settings.validate()?;
    let model = Model::from_name(links, settings.g)?;
    super::pose::check_reachable(&model, y_com, settings)?;
    Ok(match criterion {
        Criterion::Sse => {
            let p = effort_pose(&model, y_com, settings)?;
            json!({"criterion": "sse", "theta": p.theta, "x_com": p.x_com, "y_com": p.y_com, "effort": p.effort})
        }
        Criterion::Robust(s) => {
            let r = robust_pose_alone(&model, y_com, s, settings)?;
            json!({"criterion": s.name(), "theta": r.pose.theta, "x_com": r.pose.x_com, "y_com": r.pose.y_com,
                   "effort": r.pose.effort, "p_plus": r.bounds().p_plus, "p_minus": r.bounds().p_minus, "cost": r.cost,
                   "horizon_limited": r.evaluation.horizon_limited})
        }
    })
}
