//! Reports: CSV tables, SVG figures (and their PNG contact sheet), `summary.json` and the HTML
//! index, all written atomically.

pub mod html;
pub mod player;
pub mod plot;
pub mod raster;
pub mod sketch;
pub mod stick_figure;
pub mod table;

use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::Path;

/// One cell of a CSV table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Cell {
    I(i64),
    F(f64),
    S(String),
}

impl From<f64> for Cell {
    fn from(v: f64) -> Self {
        Cell::F(v)
    }
}
impl From<i64> for Cell {
    fn from(v: i64) -> Self {
        Cell::I(v)
    }
}
impl From<usize> for Cell {
    fn from(v: usize) -> Self {
        Cell::I(v as i64)
    }
}
impl From<i32> for Cell {
    fn from(v: i32) -> Self {
        Cell::I(v as i64)
    }
}
impl From<bool> for Cell {
    fn from(v: bool) -> Self {
        Cell::S(v.to_string())
    }
}
impl From<&str> for Cell {
    fn from(v: &str) -> Self {
        Cell::S(v.to_string())
    }
}
impl From<String> for Cell {
    fn from(v: String) -> Self {
        Cell::S(v)
    }
}

impl std::fmt::Display for Cell {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Cell::I(v) => write!(f, "{v}"),
            // Shortest representation that round-trips: the CSV is the data, not a rounding of it.
            Cell::F(v) if v.is_finite() => write!(f, "{v:?}"),
            Cell::F(v) if v.is_nan() => write!(f, "NaN"),
            Cell::F(v) if *v > 0.0 => write!(f, "inf"),
            Cell::F(_) => write!(f, "-inf"),
            Cell::S(s) => write!(f, "{s}"),
        }
    }
}

/// Whether our reproduction agrees with a paper's claim; always computed from results.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    Reproduced,
    Differs,
    NotRun,
    /// The numbers cannot decide our answer, so it is compared with nothing: a Table I order
    /// rests on a pole whose error bound straddles the tolerance (rounding would decide it), or
    /// the contact check's finer step has not converged where it would decide, or its two
    /// integrators part in the limit (neither is known to be right).
    Undecided,
}

impl Verdict {
    /// `Reproduced` when `holds`, `Differs` otherwise.
    pub fn from_bool(holds: bool) -> Self {
        if holds {
            Verdict::Reproduced
        } else {
            Verdict::Differs
        }
    }
}

/// What a claims row is: only [`ClaimKind::Paper`] rows are the papers' claims, and only they
/// are counted at the top of the report.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ClaimKind {
    /// A claim the paper makes (a number, a figure's pattern, a sentence of its text).
    #[default]
    Paper,
    /// A check of our own: an assumption we made, a property the paper does not state, or a
    /// paper's statement tried beyond the paper's setting (another robot).
    Check,
    /// A row that repeats or summarises paper claims already listed (kept for the reader).
    Derived,
}

/// A paper's claim beside the value we obtained.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Claim {
    pub id: String,
    /// "TMSR" or "ATR/UTR".
    pub paper: String,
    pub claim: String,
    pub paper_value: String,
    pub ours: String,
    pub verdict: Verdict,
    #[serde(default)]
    pub kind: ClaimKind,
    /// The figure (a file of the study's folder) that shows this claim's numbers.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub figure: Option<String>,
    /// The table (a file of the study's folder) that holds this claim's numbers.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub table: Option<String>,
    /// What the study found about this verdict, computed from its results: the readings
    /// (variants) under which it holds or not, the same experiment at another order, the
    /// region of a swept parameter where it holds. None: nothing established.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub why: Option<String>,
}

impl Claim {
    /// A paper claim with no figure or table yet.
    pub fn new(
        id: &str,
        paper: &str,
        claim: &str,
        paper_value: impl ToString,
        ours: impl ToString,
        verdict: Verdict,
    ) -> Self {
        Claim {
            id: id.to_string(),
            paper: paper.to_string(),
            claim: claim.to_string(),
            paper_value: paper_value.to_string(),
            ours: ours.to_string(),
            verdict,
            kind: ClaimKind::Paper,
            figure: None,
            table: None,
            why: None,
        }
    }

    /// Marks the row as [`ClaimKind::Check`] or [`ClaimKind::Derived`].
    pub fn kind(mut self, kind: ClaimKind) -> Self {
        self.kind = kind;
        self
    }

    /// The figure this claim is read from.
    pub fn figure(mut self, file: &str) -> Self {
        self.figure = Some(file.to_string());
        self
    }

    /// The table this claim is read from.
    pub fn table(mut self, file: &str) -> Self {
        self.table = Some(file.to_string());
        self
    }

    /// Adds a sentence to [`Claim::why`] (after any it has).
    pub fn explain(&mut self, text: &str) {
        match &mut self.why {
            Some(w) => {
                w.push(' ');
                w.push_str(text);
            }
            None => self.why = Some(text.to_string()),
        }
    }
}

/// Writes `bytes` to `path` through a temporary file in the same directory (so on the same
/// filesystem), flushed to disk, then renamed over `path`: a reader, or an interrupted run, sees
/// the old file or the new one, never part of one. The temporary name carries the host, the
/// process and a counter, and is created exclusively: two threads, or two cluster nodes computing
/// the same cache point (a requeued array task), each write their own file, and whichever rename
/// comes last leaves the same bytes. Leftovers are named `.<name>.<...>.tmp`.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    static WRITES: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty());
    if let Some(dir) = dir {
        std::fs::create_dir_all(dir)?;
    }
    let file_name = path
        .file_name()
        .ok_or_else(|| std::io::Error::other(format!("{} is not a file path", path.display())))?;
    let tmp = path.with_file_name(format!(
        ".{}.{}.{}.{}.tmp",
        file_name.to_string_lossy(),
        host(),
        std::process::id(),
        WRITES.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
    ));
    let result = (|| {
        let mut f = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// This machine's name, made safe for a file name (`host` when it cannot be read).
fn host() -> &'static str {
    static HOST: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    HOST.get_or_init(|| {
        let name = std::fs::read_to_string("/proc/sys/kernel/hostname")
            .ok()
            .or_else(|| std::env::var("HOSTNAME").ok())
            .unwrap_or_default();
        let safe: String = name
            .trim()
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '-' {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        if safe.is_empty() { "host".into() } else { safe }
    })
}

/// The current time as `YYYY-MM-DD hh:mm:ss UTC` (no time-zone database needed).
pub fn utc_now() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    utc_of(secs)
}

/// [`utc_now`] of a Unix time, by the proleptic Gregorian calendar (Hinnant's days-to-civil).
pub fn utc_of(unix_seconds: u64) -> String {
    let days = (unix_seconds / 86_400) as i64;
    let rem = unix_seconds % 86_400;
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02} {:02}:{:02}:{:02} UTC",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

/// `git describe --always --dirty` of the working directory's checkout, once per process; None
/// outside a git checkout or without git (a release tarball).
pub fn git_describe() -> Option<String> {
    static DESCRIBE: std::sync::OnceLock<Option<String>> = std::sync::OnceLock::new();
    DESCRIBE
        .get_or_init(|| {
            let out = std::process::Command::new("git")
                .args(["describe", "--always", "--dirty", "--tags"])
                .stderr(std::process::Stdio::null())
                .output()
                .ok()?;
            let s = String::from_utf8(out.stdout).ok()?.trim().to_string();
            (out.status.success() && !s.is_empty()).then_some(s)
        })
        .clone()
}

/// Renders a CSV table (header row first) to bytes.
pub fn csv_bytes(header: &[&str], rows: &[Vec<Cell>]) -> anyhow::Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(header)?;
    for (i, row) in rows.iter().enumerate() {
        anyhow::ensure!(
            row.len() == header.len(),
            "table row {} has {} cells but the header has {} columns",
            i + 1,
            row.len(),
            header.len()
        );
        w.write_record(row.iter().map(|c| c.to_string()))?;
    }
    Ok(w.into_inner()?)
}

/// Each distinct item with how often it occurs, in the order first seen.
pub fn tally<K: PartialEq>(items: impl IntoIterator<Item = K>) -> Vec<(K, usize)> {
    let mut counts: Vec<(K, usize)> = Vec::new();
    for it in items {
        match counts.iter_mut().find(|(k, _)| *k == it) {
            Some((_, n)) => *n += 1,
            None => counts.push((it, 1)),
        }
    }
    counts
}

/// Counts of equal texts as prose, most frequent first and ties by name: "ATR p+ 12, UTR p+
/// 5", for a claim's Why.
pub fn counted(items: impl IntoIterator<Item = String>) -> String {
    let mut counts = tally(items);
    counts.sort_by(|a, b| b.1.cmp(&a.1).then_with(|| a.0.cmp(&b.0)));
    counts
        .iter()
        .map(|(k, n)| format!("{k} {n}"))
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floats_round_trip_through_csv_text() {
        let x = 0.1 + 0.2;
        let s = Cell::F(x).to_string();
        assert_eq!(s.parse::<f64>().unwrap(), x);
        assert_eq!(Cell::F(f64::INFINITY).to_string(), "inf");
    }

    #[test]
    fn utc_dates_match_known_instants() {
        assert_eq!(utc_of(0), "1970-01-01 00:00:00 UTC");
        // 2000-02-29 (a leap day of a century year) 12:34:56.
        assert_eq!(utc_of(951_827_696), "2000-02-29 12:34:56 UTC");
        assert_eq!(utc_of(1_798_761_599), "2026-12-31 23:59:59 UTC");
    }

    #[test]
    fn csv_rejects_ragged_rows() {
        let err = csv_bytes(&["a", "b"], &[vec![1.0.into()]]).unwrap_err();
        assert!(err.to_string().contains("row 1"));
    }

    #[test]
    fn atomic_write_leaves_only_the_target() {
        let dir = std::env::temp_dir().join(format!("stance-atomic-{}", std::process::id()));
        let p = dir.join("x.csv");
        write_atomic(&p, b"a\n1\n").unwrap();
        let names: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        assert_eq!(names, vec!["x.csv".to_string()]);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
