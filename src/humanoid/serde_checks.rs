//! Serde checks for the humanoid settings and motions a study file writes, so that a bad
//! value fails where the file is read, with toml's line and column, before anything runs.

use serde::{Deserialize, Deserializer, de::Error};

/// Longest simulated time a setting may ask for (s): a mistyped horizon must not become a run
/// of days.
pub const MAX_SIMULATED_S: f64 = 1000.0;

/// A finite number.
pub fn finite<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    let v = f64::deserialize(d)?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(D::Error::custom(format!(
            "expected a finite number, got {v}"
        )))
    }
}

/// A finite number > 0.
pub fn positive<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    let v = f64::deserialize(d)?;
    if v > 0.0 && v.is_finite() {
        Ok(v)
    } else {
        Err(D::Error::custom(format!(
            "expected a finite number > 0, got {v}"
        )))
    }
}

/// A finite number >= 0.
pub fn nonneg<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    let v = f64::deserialize(d)?;
    if v >= 0.0 && v.is_finite() {
        Ok(v)
    } else {
        Err(D::Error::custom(format!(
            "expected a finite number >= 0, got {v}"
        )))
    }
}

/// Contact points per sole edge: 2 (the corners) to 100.
pub fn points_along<'de, D: Deserializer<'de>>(d: D) -> Result<usize, D::Error> {
    let v = u64::deserialize(d)?;
    if (2..=100).contains(&v) {
        Ok(v as usize)
    } else {
        Err(D::Error::custom(format!(
            "expected 2 to 100 points per sole edge, got {v}"
        )))
    }
}

/// `(name, value)` entries with finite values (joint angles of a pose).
pub fn finite_map<'de, D: Deserializer<'de>>(
    d: D,
) -> Result<std::collections::BTreeMap<String, f64>, D::Error> {
    let v = std::collections::BTreeMap::<String, f64>::deserialize(d)?;
    match v.iter().find(|(_, x)| !x.is_finite()) {
        Some((k, x)) => Err(D::Error::custom(format!(
            "expected a finite value for `{k}`, got {x}"
        ))),
        None => Ok(v),
    }
}

/// A simulated time: 0 to [`MAX_SIMULATED_S`] s.
pub fn seconds<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    let v = f64::deserialize(d)?;
    if (0.0..=MAX_SIMULATED_S).contains(&v) {
        Ok(v)
    } else {
        Err(D::Error::custom(format!(
            "expected a time from 0 to {MAX_SIMULATED_S} s, got {v}"
        )))
    }
}

/// A duration or period: > 0 and at most [`MAX_SIMULATED_S`] s.
pub fn duration<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    let v = seconds(d)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(D::Error::custom("expected a time > 0 s, got 0"))
    }
}

/// Two finite numbers.
pub fn finite_pair<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 2], D::Error> {
    let v = <[f64; 2]>::deserialize(d)?;
    if v.iter().all(|x| x.is_finite()) {
        Ok(v)
    } else {
        Err(D::Error::custom(format!(
            "expected two finite numbers, got [{}, {}]",
            v[0], v[1]
        )))
    }
}

/// `(joint pattern, gain)` pairs with finite gains.
pub fn finite_gains<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<(String, f64)>, D::Error> {
    let v = Vec::<(String, f64)>::deserialize(d)?;
    match v.iter().find(|(_, g)| !g.is_finite()) {
        Some((j, g)) => Err(D::Error::custom(format!(
            "expected a finite gain for `{j}`, got {g}"
        ))),
        None => Ok(v),
    }
}
