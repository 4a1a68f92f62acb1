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
    #[serde(default)]
    pub variants: Variants,
}

/// `[variants]`: named readings of what the paper leaves open, each a table of `[settings]`
/// overrides (`long_horizon = { horizon = 10.0 }`). The study runs once per variant besides
/// the baseline and writes `claims_<name>.csv` and `claims_by_variant.csv`. `name = false`
/// leaves a variant out (what a `[quick]` table uses).
#[derive(Debug, Default, Clone)]
pub struct Variants(pub Vec<(String, toml::Table)>);

impl<'de> Deserialize<'de> for Variants {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let table = toml::Table::deserialize(d)?;
        let mut out = Vec::new();
        for (name, value) in table {
            let ok_name = !name.is_empty()
                && name
                    .chars()
                    .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_');
            if !ok_name || name == "baseline" {
                return Err(D::Error::custom(format!(
                    "variant name '{name}': expected lowercase letters, digits and '_' (and not \
                     'baseline'): it names output files"
                )));
            }
            // `name = false` switches a variant off (a [quick] table cannot delete keys).
            if value.as_bool() == Some(false) {
                continue;
            }
            let toml::Value::Table(t) = value else {
                return Err(D::Error::custom(format!(
                    "variants.{name}: expected a table of [settings] overrides (or false, to \
                     switch it off)"
                )));
            };
            // Unknown keys and wrong types now, while the file is being read.
            Settings::deserialize(toml::Value::Table(t.clone()))
                .map_err(|e| D::Error::custom(format!("variants.{name}: {e}")))?;
            out.push((name, t));
        }
        Ok(Variants(out))
    }
}

impl Variants {
    /// Each variant's settings: `base` with the overrides merged in (nested tables key by key),
    /// checked as a whole.
    pub fn settings(&self, base: &Settings) -> anyhow::Result<Vec<(String, Settings)>> {
        let base = toml::Value::try_from(base)?;
        self.0
            .iter()
            .map(|(name, over)| {
                let mut v = base.clone();
                merge(&mut v, &toml::Value::Table(over.clone()));
                let s = Settings::deserialize(v)
                    .map_err(|e| anyhow::anyhow!("variants.{name}: {e}"))?;
                s.validate()
                    .map_err(|e| anyhow::anyhow!("variants.{name}: {e}"))?;
                Ok((name.clone(), s))
            })
            .collect()
    }
}

fn merge(into: &mut toml::Value, over: &toml::Value) {
    match (into, over) {
        (toml::Value::Table(a), toml::Value::Table(b)) => {
            for (k, v) in b {
                match a.get_mut(k) {
                    Some(slot) => merge(slot, v),
                    None => {
                        a.insert(k.clone(), v.clone());
                    }
                }
            }
        }
        (slot, v) => *slot = v.clone(),
    }
}

#[derive(Serialize, Deserialize)]
struct ClaimRow {
    id: String,
    claim: String,
    paper_value: String,
    ours: String,
    verdict: Verdict,
}

/// The claims of every variant: `claims_<name>.csv` each, and `claims_by_variant.csv` with one
/// row per claim (the baseline's order) and one verdict column per variant.
pub fn write_variant_claims(
    ctx: &mut super::StudyContext,
    baseline: &[Claim],
    variants: &[(String, Vec<Claim>)],
) -> anyhow::Result<()> {
    if variants.is_empty() {
        return Ok(());
    }
    for (name, claims) in variants {
        let rows: Vec<ClaimRow> = claims
            .iter()
            .map(|c| ClaimRow {
                id: c.id.clone(),
                claim: c.claim.clone(),
                paper_value: c.paper_value.clone(),
                ours: c.ours.clone(),
                verdict: c.verdict,
            })
            .collect();
        ctx.write_table(&format!("claims_{name}.csv"), &rows)?;
    }
    let name = |v: Verdict| {
        serde_json::to_value(v)
            .ok()
            .and_then(|j| j.as_str().map(str::to_string))
            .unwrap_or_default()
    };
    let mut header = vec!["id", "baseline"];
    header.extend(variants.iter().map(|(n, _)| n.as_str()));
    let rows: Vec<Vec<crate::report::Cell>> = baseline
        .iter()
        .map(|c| {
            let mut row = vec![
                crate::report::Cell::S(c.id.clone()),
                crate::report::Cell::S(name(c.verdict)),
            ];
            for (_, claims) in variants {
                let v = claims
                    .iter()
                    .find(|x| x.id == c.id)
                    .map_or("absent".to_string(), |x| name(x.verdict));
                row.push(crate::report::Cell::S(v));
            }
            row
        })
        .collect();
    ctx.write_csv("claims_by_variant.csv", &header, &rows)?;
    for c in baseline {
        if let Some(why) = variant_why(c, variants) {
            ctx.explain(&c.id, &why);
        }
    }
    let matrix: serde_json::Map<String, serde_json::Value> = baseline
        .iter()
        .zip(&rows)
        .map(|(c, r)| {
            let cells: Vec<String> = r[1..].iter().map(|x| x.to_string()).collect();
            (c.id.clone(), serde_json::json!(cells))
        })
        .collect();
    let mut names = vec!["baseline".to_string()];
    names.extend(variants.iter().map(|(n, _)| n.clone()));
    ctx.summary(
        "claims_by_variant",
        serde_json::json!({"variants": names, "verdicts": matrix}),
    );
    Ok(())
}

/// What the variants (the readings the paper leaves open) say about the baseline's verdict of
/// `c`: the readings under which a claim that does not hold in the baseline holds, or does not
/// either; or those under which a claim that holds in the baseline does not. Each reading is
/// named with its own value of the claim (its `ours`), so the reader sees how far each moves
/// the number, not only that none moves the verdict. None: no variant ran it, or a reproduced
/// claim holds under every reading.
pub fn variant_why(c: &Claim, variants: &[(String, Vec<Claim>)]) -> Option<String> {
    let (mut holds, mut not) = (Vec::new(), Vec::new());
    for (name, claims) in variants {
        match claims.iter().find(|x| x.id == c.id) {
            Some(x) if x.verdict == Verdict::Reproduced => holds.push((name.as_str(), &x.ours)),
            Some(x) => not.push((name.as_str(), &x.ours)),
            None => {}
        }
    }
    let values = |readings: &[(&str, &String)]| {
        readings
            .iter()
            .map(|(n, ours)| format!("{n}: {ours}"))
            .collect::<Vec<_>>()
            .join("; ")
    };
    let readings = |n: usize| if n == 1 { "a reading" } else { "readings" };
    match (
        c.verdict == Verdict::Reproduced,
        holds.is_empty(),
        not.is_empty(),
    ) {
        (false, false, true) => Some(format!(
            "Reproduced under {} of the study file's [variants] that the baseline does not \
             take (baseline: {}): {}.",
            readings(holds.len()),
            c.ours,
            values(&holds)
        )),
        (false, false, false) => Some(format!(
            "Reproduced under {} of the study file's [variants] (baseline: {}): {}; not under: \
             {}.",
            readings(holds.len()),
            c.ours,
            values(&holds),
            values(&not)
        )),
        (false, true, false) => Some(format!(
            "Not reproduced under any of the study file's [variants] either: {}. None of these \
             choices explains it.",
            values(&not)
        )),
        (true, _, false) => Some(format!(
            "Holds under the baseline reading, but not under {} of the study file's \
             [variants]: {}.",
            readings(not.len()),
            values(&not)
        )),
        _ => None,
    }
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

/// `settings` as a cache key for work on `strategy` alone: `utr_scale` is reset unless the
/// strategy is UTR, so a variant that changes only UTR recomputes only UTR.
pub fn strategy_settings(settings: &Settings, strategy: crate::pendulum::Strategy) -> Settings {
    if strategy == crate::pendulum::Strategy::Utr {
        settings.clone()
    } else {
        Settings {
            utr_scale: Default::default(),
            ..settings.clone()
        }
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
    Claim::new(id, "ATR/UTR", claim, paper_value, ours, verdict)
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
/// How many percentage points `ours` is from the paper's value, both rounded as printed: the
/// agreement tolerance at which the claim would be reproduced, since ours is a choice.
pub fn points_off(ours: f64, paper: f64) -> f64 {
    (ours.round() - paper.round()).abs()
}

/// [`points_off`] for each end of a range.
pub fn range_offsets(ours: (f64, f64), paper: (f64, f64)) -> String {
    format!(
        "ends {:.0} and {:.0} points off",
        points_off(ours.0, paper.0),
        points_off(ours.1, paper.1)
    )
}

pub fn range_matches(ours: (f64, f64), paper: (f64, f64), tol: f64) -> bool {
    (ours.0 - paper.0).abs() <= tol && (ours.1 - paper.1).abs() <= tol
}

#[cfg(test)]
mod tests {
    use super::*;

    fn claim(id: &str, v: Verdict) -> Claim {
        Claim::new(id, "ATR/UTR", "a claim", "1", "2", v)
    }

    fn claim_of(id: &str, ours: &str, v: Verdict) -> Claim {
        Claim::new(id, "ATR/UTR", "a claim", "1", ours, v)
    }

    #[test]
    fn variants_explain_a_verdict_by_the_readings_under_which_it_holds() {
        let variants = vec![
            (
                "utr_feedback".to_string(),
                vec![
                    claim_of("a", "3", Verdict::Reproduced),
                    claim_of("b", "4", Verdict::Differs),
                ],
            ),
            (
                "long_horizon".to_string(),
                vec![
                    claim_of("a", "5", Verdict::Differs),
                    claim_of("b", "6", Verdict::Differs),
                ],
            ),
        ];
        let why = |c: &Claim| variant_why(c, &variants);
        let a = why(&claim("a", Verdict::Differs)).unwrap();
        assert!(
            a.starts_with("Reproduced under a reading of the study file's [variants] (baseline: 2): utr_feedback: 3;"),
            "{a}"
        );
        assert!(a.ends_with("not under: long_horizon: 5."), "{a}");
        let b = why(&claim("b", Verdict::Differs)).unwrap();
        // Each reading with its own value: a mutation that drops the values fails here.
        assert!(
            b.contains("either: utr_feedback: 4; long_horizon: 6."),
            "{b}"
        );
        let held = why(&claim("a", Verdict::Reproduced)).unwrap();
        assert!(
            held.ends_with("not under a reading of the study file's [variants]: long_horizon: 5."),
            "{held}"
        );
        // Holding everywhere, or run by no variant: nothing to say.
        let everywhere = vec![("v".to_string(), vec![claim("a", Verdict::Reproduced)])];
        assert_eq!(
            variant_why(&claim("a", Verdict::Reproduced), &everywhere),
            None
        );
        assert_eq!(why(&claim("absent", Verdict::Differs)), None);
        let only = vec![("v".to_string(), vec![claim("a", Verdict::Reproduced)])];
        let w = variant_why(&claim("a", Verdict::Undecided), &only).unwrap();
        assert!(
            w.contains("that the baseline does not take (baseline: 2): v: 2."),
            "{w}"
        );
    }
}
