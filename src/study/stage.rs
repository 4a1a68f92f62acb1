//! Stages and shards: how one study is split over many processes (the array tasks of a Slurm
//! job, or any other launcher) that share one `--out` folder.
//!
//! A *stage* is one sweep call of a study, in the order the study makes them: a later sweep's
//! points may be built from an earlier sweep's results, so a stage can only run once every
//! earlier stage is in the cache. Each kind declares its stages (`stages(cfg)` in its module);
//! the engine checks the declaration against the sweeps the study really makes, so a wrong list
//! fails instead of computing on one node what should have been spread over many.
//!
//! A *shard* `K/N` of a stage computes the points whose cache key falls in share `K` of `N`.
//! The share is a function of the key alone, so it does not depend on the order of the points,
//! on the other shards, or on which of them ran before.

use anyhow::{Result, bail};
use std::fmt;

/// One stage: a name for the command line and the sweep call it runs, as the sweep's label and
/// how many times the study has called a sweep of that label before (a study that runs its
/// sweeps once per variant calls `poses` once for the baseline and once per variant).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Stage {
    pub name: String,
    pub label: String,
    /// 0 for the first call of `label`, 1 for the second, ...
    pub occurrence: usize,
}

impl Stage {
    /// The first (often the only) sweep of `label`, named after it.
    pub fn first(label: &str) -> Self {
        Stage {
            name: label.to_string(),
            label: label.to_string(),
            occurrence: 0,
        }
    }

    /// The `occurrence`-th repeat of sweep `label`, named `<scope>/<label>`.
    pub fn repeat(scope: &str, label: &str, occurrence: usize) -> Self {
        Stage {
            name: format!("{scope}/{label}"),
            label: label.to_string(),
            occurrence,
        }
    }
}

/// Share `index` of `count` (0-based, as Slurm's `SLURM_ARRAY_TASK_ID`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub index: u64,
    pub count: u64,
}

impl Shard {
    /// The whole sweep in one process.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Whether the point with this cache key (hex SHA-256) belongs to this shard: the key's
    /// first 64 bits modulo the shard count. SHA-256 spreads the points evenly.
    pub fn owns(&self, key: &str) -> bool {
        let head = key.get(..16).and_then(|h| u64::from_str_radix(h, 16).ok());
        // A key is always 64 hex digits (cache::key); anything else goes to shard 0, so no
        // point is ever skipped by every shard.
        head.map_or(0, |h| h % self.count) == self.index
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl std::str::FromStr for Shard {
    type Err = anyhow::Error;

    /// `K/N` with `0 <= K < N`.
    fn from_str(s: &str) -> Result<Self> {
        let expected = "expected K/N with 0 <= K < N, e.g. 0/4 (K is Slurm's SLURM_ARRAY_TASK_ID)";
        let Some((k, n)) = s.split_once('/') else {
            bail!("--shard `{s}`: {expected}");
        };
        let (Ok(index), Ok(count)) = (k.trim().parse::<u64>(), n.trim().parse::<u64>()) else {
            bail!("--shard `{s}`: {expected}");
        };
        if count == 0 || index >= count {
            bail!("--shard `{s}`: {expected}");
        }
        Ok(Shard { index, count })
    }
}

/// The signal a sweep raises once a stage's share is computed: the study cannot go on (later
/// sweeps need the other shards' results), and the engine counts this as success.
#[derive(Debug)]
pub(crate) struct StageDone;

impl fmt::Display for StageDone {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("stage computed; the study stops here in a staged run")
    }
}

impl std::error::Error for StageDone {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_parse_and_refuse_what_is_not_k_of_n() {
        assert_eq!(
            "2/4".parse::<Shard>().unwrap(),
            Shard { index: 2, count: 4 }
        );
        for bad in ["4/4", "1/0", "x/2", "3", "-1/2", ""] {
            let e = bad.parse::<Shard>().unwrap_err().to_string();
            assert!(e.contains("K/N"), "{bad}: {e}");
        }
    }

    #[test]
    fn every_key_belongs_to_exactly_one_shard() {
        // Fixed SHA-256 digests, not `cache::key`: those hash the build identity too, so their
        // spread over the shards (and this test's evenness check) changed with every build.
        use sha2::Digest;
        let mut keys: Vec<String> = (0..200u64)
            .map(|i| {
                sha2::Sha256::digest(i.to_le_bytes())
                    .iter()
                    .map(|b| format!("{b:02x}"))
                    .collect()
            })
            .collect();
        let real = super::super::cache::key("k", "l", &1).unwrap();
        assert_eq!(real.len(), 64, "{real}");
        keys.push(real);
        for count in [1, 2, 3, 4, 7] {
            let mut per_shard = vec![0; count as usize];
            for k in &keys {
                let owners: Vec<u64> = (0..count)
                    .filter(|&index| Shard { index, count }.owns(k))
                    .collect();
                assert_eq!(owners.len(), 1, "{k} in {count} shards");
                per_shard[owners[0] as usize] += 1;
            }
            // Roughly even: no shard gets less than half its share of the keys.
            assert!(
                per_shard
                    .iter()
                    .all(|&n| n * count * 2 >= keys.len() as u64),
                "{per_shard:?}"
            );
        }
    }
}
