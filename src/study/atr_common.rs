//! What the ATR/UTR study kinds share: the CoM-height axis, the model choice and claim helpers.

use serde::{Deserialize, Serialize};

use crate::pendulum::{Model, Settings};

/// Evenly spaced CoM heights `[from, to]` (m), `count` of them.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Heights {
    pub from: f64,
    pub to: f64,
    pub count: usize,
}

impl Heights {
    pub fn values(&self) -> anyhow::Result<Vec<f64>> {
        anyhow::ensure!(self.count >= 1, "heights.count must be >= 1");
        anyhow::ensure!(
            self.from.is_finite() && self.to.is_finite(),
            "heights must be finite"
        );
        if self.count == 1 {
            return Ok(vec![self.from]);
        }
        // Rounded to 1e-9 m so the cache keys do not depend on float noise of the grid.
        Ok((0..self.count)
            .map(|i| {
                let y = self.from + (self.to - self.from) * i as f64 / (self.count - 1) as f64;
                (y * 1e9).round() / 1e9
            })
            .collect())
    }
}

/// `[model]` of the ATR/UTR studies.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelConfig {
    /// Link set (`"atlas3"`: the paper's Table I).
    pub links: String,
}

pub fn model(links: &str, settings: &Settings) -> anyhow::Result<Model> {
    settings.validate()?;
    Ok(Model::from_name(links, settings.g)?)
}

/// `(min, max)` of finite values (NaN, NaN when empty).
pub fn range(v: impl IntoIterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for x in v.into_iter().filter(|x| x.is_finite()) {
        lo = lo.min(x);
        hi = hi.max(x);
    }
    if lo > hi {
        (f64::NAN, f64::NAN)
    } else {
        (lo, hi)
    }
}

/// Relative gain in percent, `100 (a / b - 1)`; NaN when `b` is 0.
pub fn gain_percent(a: f64, b: f64) -> f64 {
    if b.abs() > 0.0 {
        100.0 * (a / b - 1.0)
    } else {
        f64::NAN
    }
}

/// A percent range compared with the paper's: each end within `tol` percentage points.
pub fn range_matches(ours: (f64, f64), paper: (f64, f64), tol: f64) -> bool {
    (ours.0 - paper.0).abs() <= tol && (ours.1 - paper.1).abs() <= tol
}
