//! Serde checks for numbers that TOML's types cannot constrain (finite, positive, bounded), used
//! by every settings struct a study file fills (`study`, `humanoid`, `pendulum`), so that a bad
//! value fails where the file is read, with toml's line and column, before anything runs.

use serde::{Deserialize, Deserializer, de::Error};
use std::collections::BTreeMap;

fn finite_above<'de, D: Deserializer<'de>>(d: D, lo: f64, strict: bool) -> Result<f64, D::Error> {
    let v = f64::deserialize(d)?;
    let ok = v.is_finite() && if strict { v > lo } else { v >= lo };
    if ok {
        Ok(v)
    } else {
        Err(D::Error::custom(format!(
            "expected a finite number {} {lo}, got {v}",
            if strict { ">" } else { ">=" }
        )))
    }
}

/// A finite number > 0.
pub fn positive<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    finite_above(d, 0.0, true)
}

/// An LQR weight: > 0 and at most [`MAX_WEIGHT`](crate::lti::util::MAX_WEIGHT) (1e150), above which the Riccati solvers' products
/// overflow (only the ratio of Q and R matters, so scale both down).
pub fn weight<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    let v = positive(d)?;
    let cap = crate::lti::util::MAX_WEIGHT;
    if v > cap {
        return Err(D::Error::custom(format!(
            "expected a weight of at most {cap:e} (the Riccati solvers square it), got {v:e}; \
             only the ratio of q_weight and r_weight sets the gain, so scale both down"
        )));
    }
    Ok(v)
}

/// Longest simulated time a setting may ask for (s): a mistyped horizon must not become a run
/// of days.
pub const MAX_SIMULATED_S: f64 = 1000.0;

/// A simulated instant: 0 to [`MAX_SIMULATED_S`] s.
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

/// A simulated duration or period: > 0 and at most [`MAX_SIMULATED_S`] s.
pub fn duration<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    let v = f64::deserialize(d)?;
    if v > 0.0 && v <= MAX_SIMULATED_S {
        Ok(v)
    } else {
        Err(D::Error::custom(format!(
            "expected a time > 0 s and at most {MAX_SIMULATED_S} s, got {v:e}"
        )))
    }
}

/// An optional [`duration`] (use with `#[serde(default)]`).
pub fn duration_opt<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
    duration(d).map(Some)
}

/// An optional finite number > 0 (use with `#[serde(default)]`).
pub fn positive_opt<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
    positive(d).map(Some)
}

/// A finite number >= 1.
pub fn at_least_one<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    finite_above(d, 1.0, false)
}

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

/// A finite number >= 0.
pub fn finite_nonneg<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    finite_above(d, 0.0, false)
}

/// Two finite numbers `[a, b]`.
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

/// A list with at least one entry.
pub fn nonempty<'de, D: Deserializer<'de>, T: Deserialize<'de>>(d: D) -> Result<Vec<T>, D::Error> {
    let v = Vec::<T>::deserialize(d)?;
    if v.is_empty() {
        Err(D::Error::custom("expected a non-empty list, got []"))
    } else {
        Ok(v)
    }
}

/// A non-empty list of finite numbers.
pub fn nonempty_finite<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
    let v: Vec<f64> = nonempty(d)?;
    match v.iter().find(|x| !x.is_finite()) {
        Some(x) => Err(D::Error::custom(format!(
            "expected finite numbers, got {x}"
        ))),
        None => Ok(v),
    }
}

/// A non-empty list of finite numbers >= 0.
pub fn nonempty_nonneg<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
    let v = nonempty_finite(d)?;
    match v.iter().find(|x| **x < 0.0) {
        Some(x) => Err(D::Error::custom(format!(
            "expected finite numbers >= 0, got {x}"
        ))),
        None => Ok(v),
    }
}

/// A list (possibly empty) of finite numbers >= 0.
pub fn list_nonneg<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
    let v = Vec::<f64>::deserialize(d)?;
    match v.iter().find(|x| !(x.is_finite() && **x >= 0.0)) {
        Some(x) => Err(D::Error::custom(format!(
            "expected finite numbers >= 0, got {x}"
        ))),
        None => Ok(v),
    }
}

/// A non-empty list of finite numbers > 0.
pub fn nonempty_positive<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
    let v = nonempty_finite(d)?;
    match v.iter().find(|x| **x <= 0.0) {
        Some(x) => Err(D::Error::custom(format!(
            "expected finite numbers > 0, got {x}"
        ))),
        None => Ok(v),
    }
}

/// A count `LO..=HI` (an upper limit keeps a typo from allocating without bound).
pub fn count_in<'de, D: Deserializer<'de>, const LO: u64, const HI: u64>(
    d: D,
) -> Result<u64, D::Error> {
    let v = u64::deserialize(d)?;
    if (LO..=HI).contains(&v) {
        Ok(v)
    } else {
        Err(D::Error::custom(format!(
            "expected a count from {LO} to {HI}, got {v}"
        )))
    }
}

/// [`count_in`] for `usize` fields.
pub fn count_in_usize<'de, D: Deserializer<'de>, const LO: u64, const HI: u64>(
    d: D,
) -> Result<usize, D::Error> {
    count_in::<D, LO, HI>(d).and_then(|v| usize::try_from(v).map_err(D::Error::custom))
}

/// `(name, value)` entries with finite values (joint angles of a pose).
pub fn finite_map<'de, D: Deserializer<'de>>(d: D) -> Result<BTreeMap<String, f64>, D::Error> {
    let v = BTreeMap::<String, f64>::deserialize(d)?;
    match v.iter().find(|(_, x)| !x.is_finite()) {
        Some((k, x)) => Err(D::Error::custom(format!(
            "expected a finite value for `{k}`, got {x}"
        ))),
        None => Ok(v),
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
