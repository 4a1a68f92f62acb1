//! The per-point result cache: one JSON file per point under `output/<study>/cache/<label>/`,
//! named by a hash of everything that determines the point.

use serde::Serialize;
use serde::de::DeserializeOwned;
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

/// Bumped whenever the cache's format changes.
pub const CACHE_VERSION: &str = concat!(env!("CARGO_PKG_VERSION"), "+2");

/// A fingerprint of the running program: cached results are only reused by the same build, so
/// a change to the code can never serve stale numbers. Hashing the executable costs a fraction
/// of a second once per process.
pub fn build_id() -> &'static str {
    static ID: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    ID.get_or_init(|| {
        std::env::current_exe()
            .and_then(std::fs::read)
            .map(|bytes| digest(&bytes))
            .unwrap_or_else(|_| "unknown-build".to_string())
    })
}

/// SHA-256 of `bytes` in lower-case hex: the fingerprint of a file (a URDF, the program) in a
/// point's key.
pub fn digest(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

fn hex(bytes: &[u8]) -> String {
    use std::fmt::Write;
    bytes
        .iter()
        .fold(String::with_capacity(2 * bytes.len()), |mut s, b| {
            let _ = write!(s, "{b:02x}");
            s
        })
}

/// Hex key of a point: SHA-256 of the cache version, the build, the kind, the sweep label (each
/// length-prefixed, so no two inputs run together) and the point's canonical JSON.
pub fn key<P: Serialize>(kind: &str, label: &str, point: &P) -> anyhow::Result<String> {
    let json = serde_json::to_vec(point)?;
    let mut h = Sha256::new();
    for part in [
        CACHE_VERSION.as_bytes(),
        build_id().as_bytes(),
        kind.as_bytes(),
        label.as_bytes(),
        &json,
    ] {
        h.update((part.len() as u64).to_le_bytes());
        h.update(part);
    }
    Ok(hex(&h.finalize()))
}

/// One JSON file per point, `<key>.json`: a first line `{"key": ..., "payload_sha256": ...}`
/// and then the payload. An entry is used only when its key is the one asked for and its payload
/// has the checksum it was written with; anything else is recomputed with a warning.
pub struct Cache {
    dir: PathBuf,
    enabled: bool,
}

#[derive(Serialize, serde::Deserialize)]
struct EntryHeader {
    key: String,
    payload_sha256: String,
}

impl Cache {
    pub fn new(dir: PathBuf, enabled: bool) -> Self {
        Cache { dir, enabled }
    }

    fn path(&self, key: &str) -> PathBuf {
        self.dir.join(format!("{key}.json"))
    }

    /// A cached result; `None` when absent, disabled or not trustworthy (then it is recomputed).
    /// Errors only when the entry's path cannot be a file.
    pub fn get<R: DeserializeOwned>(&self, key: &str) -> anyhow::Result<Option<R>> {
        if !self.enabled {
            return Ok(None);
        }
        let path = self.path(key);
        if path.is_dir() {
            anyhow::bail!(
                "cache entry {} is a directory; remove it or run with --fresh",
                path.display()
            );
        }
        let Ok(bytes) = std::fs::read(&path) else {
            return Ok(None);
        };
        match Self::decode(key, &bytes) {
            Ok(r) => Ok(Some(r)),
            Err(why) => {
                eprintln!(
                    "warning: ignoring cache entry {} ({why}); recomputing it",
                    path.display()
                );
                Ok(None)
            }
        }
    }

    fn decode<R: DeserializeOwned>(key: &str, bytes: &[u8]) -> Result<R, String> {
        let split = bytes.iter().position(|&b| b == b'\n');
        let (head, payload) = split
            .map(|i| (&bytes[..i], &bytes[i + 1..]))
            .ok_or("no header line")?;
        let head: EntryHeader =
            serde_json::from_slice(head).map_err(|e| format!("unreadable header: {e}"))?;
        if head.key != key {
            return Err(format!("it belongs to key {}", head.key));
        }
        if head.payload_sha256 != digest(payload) {
            return Err("its payload does not match its checksum".into());
        }
        serde_json::from_slice(payload).map_err(|e| format!("unreadable payload: {e}"))
    }

    /// Stores a result. One that JSON cannot carry back (a NaN is written as null) is not
    /// stored: it is recomputed next time rather than read wrong.
    pub fn put<R: Serialize + DeserializeOwned>(&self, key: &str, value: &R) -> anyhow::Result<()> {
        let payload = serde_json::to_vec(value)?;
        if serde_json::from_slice::<R>(&payload).is_err() {
            return Ok(());
        }
        let head = EntryHeader {
            key: key.to_string(),
            payload_sha256: digest(&payload),
        };
        let mut bytes = serde_json::to_vec(&head)?;
        bytes.push(b'\n');
        bytes.extend_from_slice(&payload);
        // Atomic and cluster-safe: see `report::write_atomic`.
        crate::report::write_atomic(&self.path(key), &bytes)
            .map_err(|e| anyhow::anyhow!("writing cache entry {}: {e}", self.path(key).display()))
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }
}

/// Removes the temporary files (`.<name>.<...>.tmp`) that killed runs left below `dir`.
pub fn remove_orphans(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let path = e.path();
        let name = e.file_name().to_string_lossy().into_owned();
        if path.is_dir() {
            remove_orphans(&path);
        } else if name.starts_with('.') && name.ends_with(".tmp") {
            let _ = std::fs::remove_file(&path);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn digest_matches_the_fips_180_test_vectors() {
        assert_eq!(
            digest(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
        assert_eq!(
            digest(b""),
            "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"
        );
    }

    #[test]
    fn keys_depend_on_every_input() {
        let k = key("k", "l", &(1.0, 2)).unwrap();
        assert_eq!(k, key("k", "l", &(1.0, 2)).unwrap());
        assert_ne!(k, key("k", "l", &(1.0, 3)).unwrap());
        assert_ne!(k, key("k", "m", &(1.0, 2)).unwrap());
        assert_ne!(k, key("j", "l", &(1.0, 2)).unwrap());
        assert_eq!(k.len(), 64);
        // Length prefixes keep the parts apart: ("ab", "c") is not ("a", "bc").
        assert_ne!(key("ab", "c", &0).unwrap(), key("a", "bc", &0).unwrap());
    }

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("stance-cache-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    #[test]
    fn an_entry_is_trusted_only_under_its_key_and_checksum() {
        let dir = scratch("trust");
        let c = Cache::new(dir.clone(), true);
        let (k1, k2) = ("a".repeat(64), "b".repeat(64));
        c.put(&k1, &vec![1.5, 2.5]).unwrap();
        assert_eq!(c.get::<Vec<f64>>(&k1).unwrap(), Some(vec![1.5, 2.5]));
        // Another point's file copied under this key.
        std::fs::copy(c.path(&k1), c.path(&k2)).unwrap();
        assert_eq!(c.get::<Vec<f64>>(&k2).unwrap(), None);
        // A changed number inside valid JSON.
        let text = std::fs::read_to_string(c.path(&k1)).unwrap();
        std::fs::write(c.path(&k1), text.replace("2.5", "3.5")).unwrap();
        assert_eq!(c.get::<Vec<f64>>(&k1).unwrap(), None);
        // A directory where the entry should be.
        std::fs::remove_file(c.path(&k2)).unwrap();
        std::fs::create_dir_all(c.path(&k2)).unwrap();
        let e = c.get::<Vec<f64>>(&k2).unwrap_err().to_string();
        assert!(e.contains(&k2) && e.contains("directory"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_result_json_cannot_carry_is_not_stored() {
        let dir = scratch("nan");
        let c = Cache::new(dir.clone(), true);
        let k = "c".repeat(64);
        c.put(&k, &f64::NAN).unwrap();
        assert!(!c.path(&k).exists());
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn concurrent_writers_of_one_entry_leave_a_whole_entry() {
        let dir = scratch("race");
        let k = "d".repeat(64);
        let value: Vec<f64> = (0..2000).map(|i| i as f64 * 0.25).collect();
        std::thread::scope(|s| {
            for _ in 0..8 {
                s.spawn(|| {
                    let c = Cache::new(dir.clone(), true);
                    for _ in 0..20 {
                        c.put(&k, &value).unwrap();
                        // Every read sees a whole entry, never a torn one.
                        assert_eq!(c.get::<Vec<f64>>(&k).unwrap().as_ref(), Some(&value));
                    }
                });
            }
        });
        let left: Vec<_> = std::fs::read_dir(&dir).unwrap().flatten().collect();
        assert_eq!(left.len(), 1, "temporaries left behind: {left:?}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn orphaned_temporaries_are_removed() {
        let dir = scratch("orphans");
        std::fs::create_dir_all(dir.join("cache/x")).unwrap();
        std::fs::write(dir.join("cache/x/.k.json.123.tmp"), b"half").unwrap();
        std::fs::write(dir.join("table.csv"), b"a\n").unwrap();
        remove_orphans(&dir);
        assert!(!dir.join("cache/x/.k.json.123.tmp").exists());
        assert!(dir.join("table.csv").exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
