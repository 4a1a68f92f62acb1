//! What the ATR/UTR study kinds share: the CoM-height axis, the model choice, the settings
//! that sweep points carry, and claim helpers.

use serde::{Deserialize, Serialize};

use crate::pendulum::settings::PoseSettings;
use crate::pendulum::{Model, Settings};
use crate::report::{Claim, Verdict};

/// Evenly spaced CoM heights `[from, to]` (m), `count` of them.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Heights {
    #[serde(deserialize_with = "super::config::value::positive")]
    pub from: f64,
    #[serde(deserialize_with = "super::config::value::positive")]
    pub to: f64,
    #[serde(deserialize_with = "super::config::value::count_in_usize::<_, 1, 10000>")]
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

/// The study file of an ATR/UTR kind that sweeps CoM heights: `[model]`, the kind's `[sweep]`,
/// pendulum `[settings]` (any subset of `src/pendulum/settings.rs`) and the paper's numbers
/// with their agreement tolerances under `[paper]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepConfig<S, P> {
    pub model: ModelConfig,
    pub sweep: S,
    #[serde(default, deserialize_with = "valid_settings")]
    pub settings: Settings,
    pub paper: P,
}

/// `[settings]`, checked as a whole (e.g. `p_tol <= p_max`) where the file is read, so an
/// error names the file and the table.
pub fn valid_settings<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Settings, D::Error> {
    let s = Settings::deserialize(d)?;
    s.validate()
        .map_err(|e| <D::Error as serde::de::Error>::custom(format!("in [settings]: {e}")))?;
    Ok(s)
}

/// `settings` as a cache key for bounds and simulations at a given pose: they read no pose
/// budget, so editing one does not recompute them.
pub fn bound_settings(settings: &Settings) -> Settings {
    Settings {
        pose: PoseSettings::default(),
        ..settings.clone()
    }
}

/// A claim of the ATR/UTR paper beside our value.
pub fn claim(
    id: &str,
    claim: &str,
    paper_value: impl ToString,
    ours: impl ToString,
    verdict: Verdict,
) -> Claim {
    Claim {
        id: id.to_string(),
        paper: "ATR/UTR".to_string(),
        claim: claim.to_string(),
        paper_value: paper_value.to_string(),
        ours: ours.to_string(),
        verdict,
    }
}

/// `Reproduced` / `Differs` by `holds`, or `NotRun` when nothing was compared.
pub fn verdict(compared: bool, holds: bool) -> Verdict {
    if compared {
        Verdict::from_bool(holds)
    } else {
        Verdict::NotRun
    }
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
