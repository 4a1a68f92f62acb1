//! `output/index.html`: every study's figures and tables, and one table of the papers' claims
//! beside our values and verdicts, rebuilt from the `summary.json` files under the output folder.

use anyhow::{Context, Result};
use serde::Deserialize;
use std::fmt::Write as _;
use std::path::Path;

use super::Claim;

#[derive(Debug, Deserialize)]
struct Summary {
    study: String,
    #[serde(default)]
    title: String,
    #[serde(default)]
    description: String,
    #[serde(default)]
    quick: bool,
    #[serde(default)]
    seconds: f64,
    #[serde(default)]
    claims: Vec<Claim>,
    #[serde(default)]
    figures: Vec<String>,
    #[serde(default)]
    tables: Vec<String>,
    /// Sentences a study states about its own results (not paper claims).
    #[serde(default)]
    findings: Vec<String>,
    /// Set when the study failed: the index shows the error and no results.
    #[serde(default)]
    error: Option<String>,
}

/// Rows of a table shown inline; longer tables are linked only.
const PREVIEW_ROWS: usize = 40;

pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn verdict_cell(c: &Claim) -> String {
    let (class, text) = match c.verdict {
        super::Verdict::Reproduced => ("ok", "reproduced"),
        super::Verdict::Differs => ("bad", "differs"),
        super::Verdict::NotRun => ("na", "not run"),
        super::Verdict::Undecided => ("na", "undecided"),
    };
    format!("<td class=\"{class}\">{text}</td>")
}

fn read_summaries(out: &Path) -> Result<Vec<Summary>> {
    let mut v = Vec::new();
    let Ok(entries) = std::fs::read_dir(out) else {
        return Ok(v);
    };
    for e in entries.flatten() {
        let p = e.path().join("summary.json");
        if p.is_file() {
            let bytes = std::fs::read(&p).with_context(|| format!("reading {}", p.display()))?;
            match serde_json::from_slice::<Summary>(&bytes) {
                Ok(s) => v.push(s),
                Err(err) => eprintln!(
                    "warning: {} is not a study summary ({err}); left out of the index",
                    p.display()
                ),
            }
        }
    }
    v.sort_by(|a, b| a.study.cmp(&b.study));
    Ok(v)
}

fn csv_preview(path: &Path) -> Option<String> {
    let mut r = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_path(path)
        .ok()?;
    let header = r.headers().ok()?.clone();
    let mut html = String::from("<div class=\"scroll\"><table class=\"data\"><tr>");
    for h in header.iter() {
        let _ = write!(html, "<th>{}</th>", escape(h));
    }
    html.push_str("</tr>");
    let mut n = 0;
    for rec in r.records() {
        let rec = rec.ok()?;
        n += 1;
        if n > PREVIEW_ROWS {
            continue;
        }
        html.push_str("<tr>");
        for c in rec.iter() {
            let shown = c
                .parse::<f64>()
                .ok()
                .filter(|_| c.len() > 10)
                .map_or_else(|| c.to_string(), |v| format!("{v:.6}"));
            let _ = write!(html, "<td>{}</td>", escape(&shown));
        }
        html.push_str("</tr>");
    }
    html.push_str("</table></div>");
    if n > PREVIEW_ROWS {
        let _ = write!(
            html,
            "<p class=\"note\">first {PREVIEW_ROWS} of {n} rows</p>"
        );
    }
    Some(html)
}

/// Rebuilds `out/index.html`.
pub fn write_index(out: &Path) -> Result<()> {
    let studies = read_summaries(out)?;
    let mut h = String::new();
    h.push_str(concat!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">",
        "<title>stance: reproduction report</title><style>",
        "body{font-family:system-ui,sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;color:#222}",
        "table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #ccc;padding:.25em .5em;font-size:.9em;vertical-align:top}",
        "th{background:#f3f3f3}td.ok{background:#dff5df}td.bad{background:#fbe0e0}td.na{background:#eee}",
        "img{max-width:100%;border:1px solid #ddd;margin:.5em 0}.note{color:#666;font-size:.85em}",
        ".failed{color:#a00;font-weight:bold}.quick{background:#fff3c4;padding:0 .4em;border-radius:3px;font-size:.8em}",
        "table.data td{font-family:ui-monospace,monospace;font-size:.8em}.scroll{overflow-x:auto}</style></head><body>\n",
        "<h1>stance: reproduction report</h1>\n",
        "<p>Each claim of the two papers beside the value this run obtained. Verdicts are computed ",
        "from the study results, never typed in. TMSR: Nagarajan &amp; Yamane, <i>Automatic ",
        "Task-specific Model Reduction for Humanoid Robots</i>. ATR/UTR: Giftthaler &amp; Byl, ",
        "<i>Increased Robustness of Humanoid Standing Balance in the Sagittal Plane through Adaptive ",
        "Joint Torque Reduction</i>.</p>\n"
    ));
    h.push_str(&claims_section(&studies));
    for s in &studies {
        h.push_str(&study_section(out, s));
    }
    h.push_str("</body></html>\n");
    super::write_atomic(&out.join("index.html"), h.as_bytes())
        .with_context(|| format!("writing {}", out.join("index.html").display()))
}

/// The claims table of every study, after the counts of verdicts and the FAILED studies.
fn claims_section(studies: &[Summary]) -> String {
    let mut h = String::new();
    let (mut ok, mut bad, mut na, mut und) = (0, 0, 0, 0);
    for c in studies.iter().flat_map(|s| &s.claims) {
        match c.verdict {
            super::Verdict::Reproduced => ok += 1,
            super::Verdict::Differs => bad += 1,
            super::Verdict::NotRun => na += 1,
            super::Verdict::Undecided => und += 1,
        }
    }
    let _ = writeln!(
        h,
        "<h2>Claims</h2><p>{ok} reproduced, {bad} differ, {und} undecided (rounding decides our answer), {na} not run.</p>"
    );
    let failed: Vec<&Summary> = studies.iter().filter(|s| s.error.is_some()).collect();
    if !failed.is_empty() {
        let _ = write!(
            h,
            "<p class=\"failed\">{} {} FAILED and {} no claims:</p><ul class=\"failed\">",
            failed.len(),
            if failed.len() == 1 {
                "study"
            } else {
                "studies"
            },
            if failed.len() == 1 { "makes" } else { "make" }
        );
        for s in &failed {
            let _ = write!(
                h,
                "<li><a href=\"#{0}\">{0}</a>: <code>{1}</code></li>",
                escape(&s.study),
                escape(s.error.as_deref().unwrap_or_default())
            );
        }
        h.push_str("</ul>\n");
    }
    h.push_str("<table><tr><th>study</th><th>paper</th><th>claim</th><th>paper</th><th>ours</th><th>verdict</th></tr>\n");
    for s in studies {
        for c in &s.claims {
            let _ = writeln!(
                h,
                "<tr><td><a href=\"#{0}\">{0}</a>{6}</td><td>{1}</td><td>{2}</td><td>{3}</td><td>{4}</td>{5}</tr>",
                escape(&s.study),
                escape(&c.paper),
                escape(&c.claim),
                escape(&c.paper_value),
                escape(&c.ours),
                verdict_cell(c),
                if s.quick {
                    " <span class=\"quick\">quick</span>"
                } else {
                    ""
                }
            );
        }
    }
    h.push_str("</table>\n");
    h
}

/// One study's heading, description, findings, figures and table previews.
fn study_section(out: &Path, s: &Summary) -> String {
    let mut h = String::new();
    let title = if s.title.is_empty() {
        &s.study
    } else {
        &s.title
    };
    let _ = write!(h, "<h2 id=\"{}\">{}", escape(&s.study), escape(title));
    if s.quick {
        h.push_str(" <span class=\"quick\">quick settings</span>");
    }
    let _ = writeln!(
        h,
        "</h2><p class=\"note\">study <code>{}</code>, {:.1} s</p>",
        escape(&s.study),
        s.seconds
    );
    if let Some(e) = &s.error {
        let _ = writeln!(
            h,
            "<p class=\"failed\">FAILED: <code>{}</code></p>",
            escape(e)
        );
    }
    if !s.description.is_empty() {
        let _ = writeln!(h, "<p>{}</p>", escape(&s.description));
    }
    if !s.findings.is_empty() {
        h.push_str("<ul class=\"findings\">");
        for f in &s.findings {
            let _ = write!(h, "<li>{}</li>", escape(f));
        }
        h.push_str("</ul>\n");
    }
    for f in &s.figures {
        let _ = writeln!(
            h,
            "<figure><img src=\"{0}/{1}\" alt=\"{1}\"><figcaption class=\"note\">{1}</figcaption></figure>",
            escape(&s.study),
            escape(f)
        );
    }
    for t in &s.tables {
        let _ = writeln!(
            h,
            "<h3><a href=\"{0}/{1}\">{1}</a></h3>",
            escape(&s.study),
            escape(t)
        );
        if let Some(p) = csv_preview(&out.join(&s.study).join(t)) {
            h.push_str(&p);
        }
    }
    h
}
