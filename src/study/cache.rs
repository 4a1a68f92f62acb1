//! The per-point result cache: one JSON file per point under
//! `output/<study>/cache/<build>/<label>/`, named by a hash of everything that determines the
//! point. `<build>` is the start of the program's fingerprint, so the entries no build can read
//! again sit in folders of their own and [`prune_other_builds`] can remove them whole.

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

/// The folder under `cache/` that holds this build's entries: the first 16 hex digits of
/// [`build_id`] (64 bits, so two builds share a folder only by a collision that would also
/// have to hit every key).
pub fn build_dir() -> &'static str {
    let id = build_id();
    &id[..id.len().min(16)]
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

/// What [`prune_other_builds`] removed.
#[derive(Debug, Default, PartialEq, Eq)]
pub struct Pruned {
    /// Folders of other builds (or of the layout before per-build folders) removed.
    pub folders: usize,
    /// Cache entries in them.
    pub entries: u64,
    pub bytes: u64,
}

/// Removes from `cache_root` (an `output/<study>/cache/`) every folder but `keep`, this build's,
/// whose contents are cache entries only: every key holds the build, so no other build's entry
/// can ever be read again, and a user who rebuilds would otherwise fill the disk (one build's
/// `tmsr_sim` entries take 1.9 GB). A folder holding anything else (a file a user put there) is
/// left alone and named in the returned warnings, as is one that cannot be removed.
pub fn prune_other_builds(cache_root: &Path, keep: &str) -> (Pruned, Vec<String>) {
    let mut pruned = Pruned::default();
    let mut warnings = Vec::new();
    let Ok(children) = std::fs::read_dir(cache_root) else {
        return (pruned, warnings);
    };
    for child in children.flatten() {
        let path = child.path();
        // A link is not followed: whatever it points at is not this cache's to remove.
        let is_dir = child.file_type().is_ok_and(|t| t.is_dir());
        if child.file_name() == keep || !is_dir {
            continue;
        }
        // Per-build folders hold label folders of entries; the older layout held the label
        // folders directly.
        let Some((entries, bytes)) = entry_tree(&path, 2) else {
            warnings.push(format!(
                "{} holds files that are not cache entries; left in place",
                path.display()
            ));
            continue;
        };
        match std::fs::remove_dir_all(&path) {
            Ok(()) => {
                pruned.folders += 1;
                pruned.entries += entries;
                pruned.bytes += bytes;
            }
            Err(e) => warnings.push(format!("could not remove {}: {e}", path.display())),
        }
    }
    (pruned, warnings)
}

/// Counts the entries and bytes below `dir` when it holds nothing but cache entries
/// (`<64 hex digits>.json`, or the temporaries of a killed run) in folders at most `depth` deep.
fn entry_tree(dir: &Path, depth: usize) -> Option<(u64, u64)> {
    let (mut entries, mut bytes) = (0, 0);
    for e in std::fs::read_dir(dir).ok()?.flatten() {
        let path = e.path();
        let meta = std::fs::symlink_metadata(&path).ok()?;
        if meta.is_dir() {
            let (n, b) = entry_tree(&path, depth.checked_sub(1)?)?;
            entries += n;
            bytes += b;
        } else if meta.is_file() && is_entry_name(&e.file_name().to_string_lossy()) {
            entries += 1;
            bytes += meta.len();
        } else {
            return None;
        }
    }
    Some((entries, bytes))
}

fn is_entry_name(name: &str) -> bool {
    let key = name.strip_suffix(".json").unwrap_or("");
    let is_key = key.len() == 64 && key.bytes().all(|b| b.is_ascii_hexdigit());
    is_key || (name.starts_with('.') && name.ends_with(".tmp"))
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

    #[test]
    fn only_other_builds_entry_folders_are_pruned() {
        let dir = scratch("prune");
        let entry = |p: &Path, k: char| {
            std::fs::create_dir_all(p).unwrap();
            let path = p.join(format!("{}.json", k.to_string().repeat(64)));
            std::fs::write(path, b"{}\n[1]").unwrap();
        };
        entry(&dir.join("aaaa/tasks"), 'a');
        entry(&dir.join("aaaa/experiments"), 'b');
        std::fs::write(dir.join("aaaa/experiments/.x.json.1.tmp"), b"half").unwrap();
        entry(&dir.join("bbbb/tasks"), 'c');
        // The layout before per-build folders: label folders of entries directly under cache/.
        entry(&dir.join("tasks"), 'd');
        // Not ours: a user's note, a label folder too deep, an entry name that is not a key.
        entry(&dir.join("notes"), 'e');
        std::fs::write(dir.join("notes/README.txt"), b"mine").unwrap();
        entry(&dir.join("deep/a/b"), 'f');
        entry(&dir.join("deep/a/b/c"), 'f');
        std::fs::create_dir_all(dir.join("odd")).unwrap();
        std::fs::write(dir.join("odd/key.json"), b"{}").unwrap();
        std::fs::write(dir.join("loose.txt"), b"mine").unwrap();
        entry(&dir.join("keep/tasks"), 'g');
        // A link to a folder of entries elsewhere.
        let elsewhere = scratch("prune-elsewhere");
        entry(&elsewhere.join("tasks"), 'h');
        #[cfg(unix)]
        std::os::unix::fs::symlink(&elsewhere, dir.join("linked")).unwrap();

        let (pruned, warnings) = prune_other_builds(&dir, "keep");
        assert_eq!(
            pruned,
            Pruned {
                folders: 3,
                entries: 5,
                bytes: 4 * 6 + 4,
            }
        );
        for gone in ["aaaa", "bbbb", "tasks"] {
            assert!(!dir.join(gone).exists(), "{gone} was kept");
        }
        for kept in ["notes", "deep", "odd", "loose.txt", "keep/tasks"] {
            assert!(dir.join(kept).exists(), "{kept} was removed");
        }
        assert!(elsewhere.join("tasks").is_dir(), "followed a link");
        assert_eq!(warnings.len(), 3, "{warnings:?}");
        assert!(warnings.iter().all(|w| w.contains("not cache entries")));
        // Nothing left to prune: a second pass removes nothing and says the same.
        let (again, warnings) = prune_other_builds(&dir, "keep");
        assert_eq!(again, Pruned::default());
        assert_eq!(warnings.len(), 3);
        // No cache folder at all is not an error.
        assert_eq!(
            prune_other_builds(&dir.join("none"), "keep").0,
            Pruned::default()
        );
        std::fs::remove_dir_all(&dir).unwrap();
        std::fs::remove_dir_all(&elsewhere).unwrap();
    }
}
