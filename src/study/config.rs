//! Study files: TOML with a `[study]` table naming the kind, the kind's settings in their own
//! tables, and a `[quick]` table whose entries override those settings for a fast run.
//!
//! The file is parsed once, into toml's spanned document. The settings are deserialised from
//! that document with `[study]` and `[quick]` taken out and, for a quick run, the `[quick]`
//! entries merged in where they stand; every value keeps the span it had in the file, so an
//! error names the file, the line and the key, whether it sits in a settings table or in
//! `[quick]`.

use anyhow::{Context, Result, anyhow, bail};
use serde::Deserialize;
use serde::de::DeserializeOwned;
use std::path::{Path, PathBuf};
use toml::Spanned;
use toml::de::{DeTable, DeValue};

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

#[derive(Deserialize)]
struct HeaderOnly {
    study: Header,
}

type Document = Spanned<DeTable<'static>>;

/// A study file read from disk and split into its parts.
#[derive(Clone, Debug)]
pub struct Source {
    pub path: PathBuf,
    /// File stem: the study's name and its output folder.
    pub name: String,
    pub text: &'static str,
    pub header: Header,
    /// The document without `[study]` and `[quick]`.
    settings: Document,
    /// The `[quick]` table, with the spans it has in the file.
    quick: Option<Spanned<DeValue<'static>>>,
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
        // The parsed document borrows the text, and a run keeps both until it ends: a study
        // file's few kilobytes live as long as the process.
        let text: &'static str = Box::leak(text.into_boxed_str());
        let mut doc: Document = DeTable::parse(text).map_err(|e| located(path, text, e))?;
        let study = doc.get_mut().remove("study").ok_or_else(|| {
            anyhow!(
                "{}: missing the [study] table; every study file starts with\n  [study]\n  kind = \"...\"",
                path.display()
            )
        })?;
        let span = study.span();
        let mut only = DeTable::new();
        only.insert(Spanned::new(span.clone(), "study".into()), study);
        let header =
            HeaderOnly::deserialize(toml::de::Deserializer::from(Spanned::new(span, only)))
                .map_err(|e| located(path, text, e))?
                .study;
        let quick = doc.get_mut().remove("quick");
        if let Some(q) = &quick
            && !matches!(q.get_ref(), DeValue::Table(_))
        {
            bail!(
                "{}{}: `quick` must be a table of overrides",
                path.display(),
                line_of(text, q.span().start)
            );
        }
        Ok(Source {
            path: path.to_path_buf(),
            name,
            text,
            header,
            settings: doc,
            quick,
        })
    }

    /// The kind's settings, with the `[quick]` overrides applied when `quick` is set.
    pub fn settings<C: DeserializeOwned>(&self, quick: bool) -> Result<C> {
        let mut doc = self.settings.clone();
        let overrides = self.quick.as_ref().filter(|_| quick).map(|q| q.get_ref());
        if let Some(DeValue::Table(over)) = overrides {
            merge(doc.get_mut(), over);
        }
        C::deserialize(toml::de::Deserializer::from(doc)).map_err(|e| {
            let mut e = located(&self.path, self.text, e);
            if overrides.is_some() {
                e = e.context("with the [quick] overrides applied");
            }
            e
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

/// The number checks of study files, under the name the study structs use.
pub mod value {
    pub use crate::serde_checks::*;
}

/// Deep merge: tables merge key by key, anything else is replaced (keeping the override's span,
/// so an error in it points into `[quick]`).
fn merge(base: &mut DeTable<'static>, over: &DeTable<'static>) {
    for (k, v) in over {
        match (base.get_mut(k.get_ref().as_ref()), v.get_ref()) {
            (Some(b), DeValue::Table(o)) if matches!(b.get_ref(), DeValue::Table(_)) => {
                if let DeValue::Table(b) = b.get_mut() {
                    merge(b, o);
                }
            }
            _ => {
                base.insert(k.clone(), v.clone());
            }
        }
    }
}

/// toml's message ("line N, column M", the offending snippet and what was expected), after the
/// file's path.
fn located(path: &Path, text: &str, mut e: toml::de::Error) -> anyhow::Error {
    e.set_input(Some(text));
    anyhow!("{}: {}", path.display(), e.to_string().trim_end())
}

/// ", line N" of a byte offset.
fn line_of(text: &str, offset: usize) -> String {
    let line = text[..offset.min(text.len())].matches('\n').count() + 1;
    format!(", line {line}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Demo {
        run: Run,
        #[serde(default)]
        grid: Grid,
    }

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Run {
        horizon: f64,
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

    const GOOD: &str = "[study]\nkind = \"demo\"\n\n[run]\nhorizon = 5.0\n[grid]\npoints = 41\n\n[quick]\nrun = { horizon = 1.0 }\n[quick.grid]\npoints = 3\n";

    #[test]
    fn quick_overrides_merge_deeply() {
        let s = src(GOOD).unwrap();
        assert_eq!(s.header.kind, "demo");
        let full: Demo = s.settings(false).unwrap();
        assert_eq!((full.run.horizon, full.grid.points), (5.0, 41));
        let quick: Demo = s.settings(true).unwrap();
        assert_eq!((quick.run.horizon, quick.grid.points), (1.0, 3));
    }

    #[test]
    fn tables_may_come_in_any_order() {
        let text = "[grid]\npoints = 41\n[quick.grid]\npoints = 3\n[study]\nkind = \"demo\"\n[run]\nhorizon = 5.0\n";
        let quick: Demo = src(text).unwrap().settings(true).unwrap();
        assert_eq!((quick.run.horizon, quick.grid.points), (5.0, 3));
    }

    #[test]
    fn a_key_inside_the_study_table_is_an_error_with_its_line() {
        let text = "[study]\nkind = \"demo\"\nhorizon = 5.0\n[run]\nhorizon = 1.0\n";
        let err = src(text).unwrap_err().to_string();
        assert!(err.contains("studies/demo.toml"), "{err}");
        assert!(err.contains("line 3"), "{err}");
        assert!(err.contains("horizon"), "{err}");
    }

    #[test]
    fn unknown_settings_key_names_file_line_and_key() {
        let text =
            "[study]\nkind = \"demo\"\n[run]\nhorizon = 5.0\n[grid]\npoints = 41\npionts = 2\n";
        let err = src(text)
            .unwrap()
            .settings::<Demo>(false)
            .unwrap_err()
            .to_string();
        assert!(err.contains("studies/demo.toml"), "{err}");
        assert!(err.contains("line 7"), "{err}");
        assert!(err.contains("pionts"), "{err}");
    }

    #[test]
    fn unknown_quick_key_names_its_line() {
        let text = "[study]\nkind = \"demo\"\n[run]\nhorizon = 5.0\n[quick.run]\nhorizn = 1.0\n";
        let s = src(text).unwrap();
        assert!(s.settings::<Demo>(false).is_ok());
        let err = format!("{:#}", s.settings::<Demo>(true).unwrap_err());
        assert!(err.contains("line 6") && err.contains("horizn"), "{err}");
        assert!(err.contains("[quick]"), "{err}");
    }

    #[test]
    fn a_bad_quick_value_points_into_quick() {
        let text = "[study]\nkind = \"demo\"\n[run]\nhorizon = 5.0\n[quick]\nrun = { horizon = \"short\" }\n";
        let err = format!(
            "{:#}",
            src(text).unwrap().settings::<Demo>(true).unwrap_err()
        );
        assert!(err.contains("line 6"), "{err}");
    }

    #[test]
    fn a_value_check_names_the_line_and_what_was_expected() {
        #[derive(Debug, serde::Deserialize)]
        #[allow(dead_code)]
        struct C {
            grid: G,
        }
        #[derive(Debug, serde::Deserialize)]
        #[allow(dead_code)]
        struct G {
            #[serde(deserialize_with = "value::positive")]
            step: f64,
            #[serde(default, deserialize_with = "value::positive_opt")]
            scan: Option<f64>,
        }
        let ok = src("[study]\nkind = \"tmsr\"\n[grid]\nstep = 0.5\n").unwrap();
        assert!(ok.settings::<C>(false).unwrap().grid.scan.is_none());
        for bad in [
            "step = 0.0",
            "step = -1.0\nscan = 2.0",
            "step = 1.0\nscan = 0.0",
        ] {
            let s = src(&format!("[study]\nkind = \"tmsr\"\n[grid]\n{bad}\n")).unwrap();
            let e = format!("{:#}", s.settings::<C>(false).unwrap_err());
            assert!(
                e.contains("line") && e.contains("expected a finite number > 0"),
                "{e}"
            );
        }
    }

    #[test]
    fn missing_study_table_says_what_to_write() {
        let err = src("[run]\nhorizon = 1.0\n").unwrap_err().to_string();
        assert!(err.contains("[study]") && err.contains("kind"), "{err}");
    }

    #[test]
    fn quick_that_is_not_a_table_is_an_error() {
        let err = src("quick = 3\n[study]\nkind = \"demo\"\n")
            .unwrap_err()
            .to_string();
        assert!(err.contains("line 1") && err.contains("quick"), "{err}");
    }
}
