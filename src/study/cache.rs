//! The per-point result cache: one JSON file per point under `output/<study>/cache/<label>/`,
//! named by a hash of everything that determines the point.

use serde::Serialize;
use serde::de::DeserializeOwned;
use std::path::{Path, PathBuf};

/// Bumped whenever the cache's format changes.
pub const CACHE_VERSION: &str = concat!(env!("CARGO_PKG_VERSION"), "+1");

/// A fingerprint of the running program: cached results are only reused by the same build, so
/// a change to the code can never serve stale numbers. Hashing the executable costs a few
/// milliseconds once per process.
pub fn build_id() -> &'static str {
    static ID: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    ID.get_or_init(|| {
        std::env::current_exe()
            .and_then(std::fs::read)
            .map(|bytes| format!("{:016x}", fnv1a64(&bytes)))
            .unwrap_or_else(|_| "unknown-build".to_string())
    })
}

/// 64-bit FNV-1a: stable across runs, platforms and Rust versions (unlike `DefaultHasher`).
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// Hex key of a point: the kind, the sweep label and the point's canonical JSON, plus the
/// cache version and the build. Two independent FNV lanes make accidental collisions negligible.
pub fn key<P: Serialize>(kind: &str, label: &str, point: &P) -> anyhow::Result<String> {
    let json = serde_json::to_vec(point)?;
    let mut bytes = Vec::with_capacity(json.len() + 64);
    for part in [
        CACHE_VERSION.as_bytes(),
        build_id().as_bytes(),
        kind.as_bytes(),
        label.as_bytes(),
    ] {
        bytes.extend_from_slice(&(part.len() as u64).to_le_bytes());
        bytes.extend_from_slice(part);
    }
    bytes.extend_from_slice(&json);
    let a = fnv1a64(&bytes);
    bytes.push(0x5a);
    let b = fnv1a64(&bytes);
    Ok(format!("{a:016x}{b:016x}"))
}

pub struct Cache {
    dir: PathBuf,
    enabled: bool,
}

impl Cache {
    pub fn new(dir: PathBuf, enabled: bool) -> Self {
        Cache { dir, enabled }
    }

    fn path(&self, key: &str) -> PathBuf {
        self.dir.join(format!("{key}.json"))
    }

    /// A cached result, or `None` when absent, disabled or unreadable (then it is recomputed).
    pub fn get<R: DeserializeOwned>(&self, key: &str) -> Option<R> {
        if !self.enabled {
            return None;
        }
        let bytes = std::fs::read(self.path(key)).ok()?;
        serde_json::from_slice(&bytes).ok()
    }

    pub fn put<R: Serialize>(&self, key: &str, value: &R) -> anyhow::Result<()> {
        let bytes = serde_json::to_vec(value)?;
        crate::report::write_atomic(&self.path(key), &bytes)?;
        Ok(())
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv_matches_the_published_test_vectors() {
        assert_eq!(fnv1a64(b""), 0xcbf29ce484222325);
        assert_eq!(fnv1a64(b"a"), 0xaf63dc4c8601ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x85944171f73967e8);
    }

    #[test]
    fn keys_depend_on_every_input() {
        let k = key("k", "l", &(1.0, 2)).unwrap();
        assert_eq!(k, key("k", "l", &(1.0, 2)).unwrap());
        assert_ne!(k, key("k", "l", &(1.0, 3)).unwrap());
        assert_ne!(k, key("k", "m", &(1.0, 2)).unwrap());
        assert_ne!(k, key("j", "l", &(1.0, 2)).unwrap());
        assert_eq!(k.len(), 32);
    }
}
