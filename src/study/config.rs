//! Study files: TOML with a `[study]` header naming the kind, the kind's own settings, and a
//! `[quick]` table whose entries override the settings for a fast run.
//!
//! Errors name the file, the line and the key. To keep toml's line numbers, the kind's settings
//! are deserialised from the original text with the `[study]` and `[quick]` sections blanked out
//! line for line; the quick overrides are merged afterwards and checked by a second pass.

use anyhow::{Context, Result, anyhow, bail};
use serde::Deserialize;
use serde::de::DeserializeOwned;
use std::path::{Path, PathBuf};

/// The `[study]` table every study file starts with.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Header {
    /// Which study kind runs the file, e.g. "tmsr" or "hsv_demo".
    pub kind: String,
    /// A human title for the report; the file name when absent.
    #[serde(default)]
    pub title: Option<String>,
    /// A paragraph for the report.
    #[serde(default)]
    pub description: Option<String>,
}

/// A study file read from disk and split into its parts.
#[derive(Clone, Debug)]
pub struct Source {
    pub path: PathBuf,
    /// File stem: the study's name and its output folder.
    pub name: String,
    pub text: String,
    pub header: Header,
    /// The text with `[study]` and `[quick]` blanked (same line numbers as `text`).
    settings_text: String,
    quick: Option<toml::Table>,
}

impl Source {
    pub fn read(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read study file {}", path.display()))?;
        Self::parse(path, text)
    }

    pub fn parse(path: &Path, text: String) -> Result<Self> {
        let name = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .filter(|s| !s.is_empty())
            .ok_or_else(|| anyhow!("{} is not a study file name", path.display()))?;
        let doc: toml::Table = toml::from_str(&text).map_err(|e| located(path, &e))?;
        let header_value = doc.get("study").ok_or_else(|| {
            anyhow!(
                "{}: missing the [study] table; every study file starts with\n  [study]\n  kind = \"...\"",
                path.display()
            )
        })?;
        let header: Header = header_value
            .clone()
            .try_into()
            .map_err(|e: toml::de::Error| {
                anyhow!(
                    "{}{}: in [study]: {}",
                    path.display(),
                    line_suffix(
                        &text,
                        unknown_field(&e.to_string()).as_deref(),
                        Some("study")
                    ),
                    e.message()
                )
            })?;
        let quick = match doc.get("quick") {
            None => None,
            Some(toml::Value::Table(t)) => Some(t.clone()),
            Some(_) => bail!("{}: `quick` must be a table of overrides", path.display()),
        };
        let settings_text = blank_sections(&text, &["study", "quick"]);
        Ok(Source {
            path: path.to_path_buf(),
            name,
            text,
            header,
            settings_text,
            quick,
        })
    }

    /// The kind's settings, with the `[quick]` overrides applied when `quick` is set.
    pub fn settings<C: DeserializeOwned>(&self, quick: bool) -> Result<C> {
        let base: C = toml::from_str(&self.settings_text).map_err(|e| located(&self.path, &e))?;
        if !quick {
            return Ok(base);
        }
        let Some(overrides) = &self.quick else {
            return Ok(base);
        };
        let mut doc: toml::Table =
            toml::from_str(&self.settings_text).map_err(|e| located(&self.path, &e))?;
        merge(&mut doc, overrides);
        toml::Value::Table(doc)
            .try_into()
            .map_err(|e: toml::de::Error| {
                anyhow!(
                    "{}{}: in [quick]: {}",
                    self.path.display(),
                    line_suffix(
                        &self.text,
                        unknown_field(&e.to_string()).as_deref(),
                        Some("quick")
                    ),
                    e.message()
                )
            })
    }

    /// A path written in the study file, relative to the file's folder.
    pub fn resolve(&self, p: &str) -> PathBuf {
        let p = Path::new(p);
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            self.path.parent().unwrap_or(Path::new(".")).join(p)
        }
    }
}

/// Serde checks for values that TOML's types cannot express, so that a bad value fails when the
/// file is checked, with toml's line and column, before any study runs or writes.
pub mod value {
    use serde::{Deserialize, Deserializer, de::Error};

    fn finite_above<'de, D: Deserializer<'de>>(
        d: D,
        lo: f64,
        strict: bool,
    ) -> Result<f64, D::Error> {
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

    /// An optional finite number > 0 (use with `#[serde(default)]`).
    pub fn positive_opt<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
        positive(d).map(Some)
    }

    /// A finite number >= 1.
    pub fn at_least_one<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        finite_above(d, 1.0, false)
    }
}

/// Deep merge: tables merge key by key, anything else is replaced.
fn merge(base: &mut toml::Table, over: &toml::Table) {
    for (k, v) in over {
        match (base.get_mut(k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            _ => {
                base.insert(k.clone(), v.clone());
            }
        }
    }
}

fn located(path: &Path, e: &toml::de::Error) -> anyhow::Error {
    // toml's message already carries "line N, column M" and the offending snippet.
    anyhow!("{}: {}", path.display(), e.to_string().trim_end())
}

fn unknown_field(msg: &str) -> Option<String> {
    let rest = msg.split("unknown field `").nth(1)?;
    Some(rest.split('`').next()?.to_string())
}

/// ", line N, key `k`" for the first line at or after the section `within` that sets `key`.
fn line_suffix(text: &str, key: Option<&str>, within: Option<&str>) -> String {
    let Some(key) = key else {
        return String::new();
    };
    let mut in_section = within.is_none();
    for (i, line) in text.lines().enumerate() {
        if let Some(h) = header_name(line) {
            in_section = within.is_none_or(|w| h == w || h.starts_with(&format!("{w}.")));
            if in_section && (h == key || h.ends_with(&format!(".{key}"))) {
                return format!(", line {}, key `{key}`", i + 1);
            }
            continue;
        }
        let lhs = line.split('=').next().unwrap_or("").trim();
        if in_section && line.contains('=') && (lhs == key || lhs.ends_with(&format!(".{key}"))) {
            return format!(", line {}, key `{key}`", i + 1);
        }
    }
    format!(", key `{key}`")
}

/// The dotted name of a `[table]` or `[[array]]` header line, if the line is one.
fn header_name(line: &str) -> Option<String> {
    let t = line.trim();
    let t = t.split_once('#').map_or(t, |(a, _)| a).trim();
    let inner = t.strip_prefix("[[").and_then(|r| r.strip_suffix("]]"));
    let inner = inner.or_else(|| t.strip_prefix('[').and_then(|r| r.strip_suffix(']')))?;
    let parts: Vec<&str> = inner.split('.').map(str::trim).collect();
    let is_key = |p: &&str| {
        let bare = !p.is_empty()
            && p.chars()
                .next()
                .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
            && p.chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
        let quoted = ['"', '\''].iter().any(|&q| {
            p.len() >= 2 && p.starts_with(q) && p.ends_with(q) && !p[1..p.len() - 1].contains(q)
        });
        bare || quoted
    };
    parts.iter().all(is_key).then(|| {
        parts
            .iter()
            .map(|p| p.trim_matches(|c| c == '"' || c == '\''))
            .collect::<Vec<_>>()
            .join(".")
    })
}

/// Replaces the lines of the named top-level sections (and their sub-tables) by empty lines.
fn blank_sections(text: &str, names: &[&str]) -> String {
    let mut out = String::with_capacity(text.len());
    let mut blank = false;
    for line in text.lines() {
        if let Some(h) = header_name(line) {
            let top = h.split('.').next().unwrap_or("");
            blank = names.contains(&top);
        }
        if !blank {
            out.push_str(line);
        }
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Demo {
        horizon: f64,
        #[serde(default)]
        grid: Grid,
    }

    #[derive(Debug, Default, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Grid {
        #[serde(default)]
        points: usize,
    }

    fn src(text: &str) -> Result<Source> {
        Source::parse(Path::new("studies/demo.toml"), text.to_string())
    }

    const GOOD: &str = "[study]\nkind = \"demo\"\n\nhorizon = 5.0\n[grid]\npoints = 41\n\n[quick]\nhorizon = 1.0\n[quick.grid]\npoints = 3\n";

    #[test]
    fn quick_overrides_merge_deeply() {
        // `horizon` appears after [study] in GOOD, so it belongs to [study]; put it first.
        let text = "horizon = 5.0\n[study]\nkind = \"demo\"\n[grid]\npoints = 41\n[quick]\nhorizon = 1.0\n[quick.grid]\npoints = 3\n";
        let s = src(text).unwrap();
        assert_eq!(s.header.kind, "demo");
        let full: Demo = s.settings(false).unwrap();
        assert_eq!((full.horizon, full.grid.points), (5.0, 41));
        let quick: Demo = s.settings(true).unwrap();
        assert_eq!((quick.horizon, quick.grid.points), (1.0, 3));
    }

    #[test]
    fn a_key_inside_the_study_table_is_an_error_with_its_line() {
        let err = src(GOOD).unwrap_err().to_string();
        assert!(err.contains("studies/demo.toml"), "{err}");
        assert!(err.contains("line 4"), "{err}");
        assert!(err.contains("horizon"), "{err}");
    }

    #[test]
    fn unknown_settings_key_names_file_line_and_key() {
        let text = "horizon = 5.0\n[study]\nkind = \"demo\"\n[grid]\npoints = 41\npionts = 2\n";
        let err = src(text)
            .unwrap()
            .settings::<Demo>(false)
            .unwrap_err()
            .to_string();
        assert!(err.contains("studies/demo.toml"), "{err}");
        assert!(err.contains("line 6"), "{err}");
        assert!(err.contains("pionts"), "{err}");
    }

    #[test]
    fn unknown_quick_key_names_its_line() {
        let text = "horizon = 5.0\n[study]\nkind = \"demo\"\n[quick]\nhorizn = 1.0\n";
        let err = src(text)
            .unwrap()
            .settings::<Demo>(true)
            .unwrap_err()
            .to_string();
        assert!(err.contains("line 5") && err.contains("horizn"), "{err}");
    }

    #[test]
    fn a_value_check_names_the_line_and_what_was_expected() {
        #[derive(Debug, serde::Deserialize)]
        #[allow(dead_code)]
        struct C {
            #[serde(deserialize_with = "value::positive")]
            step: f64,
            #[serde(default, deserialize_with = "value::positive_opt")]
            scan: Option<f64>,
        }
        let ok = src("step = 0.5\n[study]\nkind = \"tmsr\"\n").unwrap();
        assert!(ok.settings::<C>(false).unwrap().scan.is_none());
        for bad in [
            "step = 0.0",
            "step = -1.0\nscan = 2.0",
            "step = 1.0\nscan = 0.0",
        ] {
            let s = src(&format!("{bad}\n[study]\nkind = \"tmsr\"\n")).unwrap();
            let e = format!("{:#}", s.settings::<C>(false).unwrap_err());
            assert!(
                e.contains("line") && e.contains("expected a finite number > 0"),
                "{e}"
            );
        }
    }

    #[test]
    fn missing_study_table_says_what_to_write() {
        let err = src("horizon = 1.0\n").unwrap_err().to_string();
        assert!(err.contains("[study]") && err.contains("kind"), "{err}");
    }

    #[test]
    fn headers_inside_arrays_are_not_taken_for_tables() {
        assert_eq!(header_name("[\"a\", \"b\"]"), None);
        assert_eq!(header_name("  [quick.grid] # c"), Some("quick.grid".into()));
        assert_eq!(header_name("[[runs]]"), Some("runs".into()));
        assert_eq!(header_name("[0.5, 1.0]"), None);
    }
}
