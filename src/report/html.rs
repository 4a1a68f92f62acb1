//! `output/index.html`: the papers' claims first (counted per paper, filterable by verdict),
//! then every study in the papers' order with its own claims, captioned figure thumbnails,
//! collapsed table previews and where the numbers came from. Rebuilt from the `summary.json`
//! files under the output folder.

use anyhow::{Context, Result};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use super::{Claim, ClaimKind, Verdict};

#[derive(Debug, Deserialize)]
struct Summary {
    study: String,
    #[serde(default)]
    kind: String,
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
    /// Figure file -> one or two sentences: what it shows, what the paper's figure showed.
    #[serde(default)]
    captions: BTreeMap<String, String>,
    /// Extra HTML pages of the study (a trace player), relative to its folder.
    #[serde(default)]
    pages: Vec<String>,
    /// Figure file -> the page (with fragment) that animates it: a run's snapshot strip to the
    /// player at that run.
    #[serde(default)]
    figure_pages: BTreeMap<String, String>,
    /// Sentences a study states about its own results (not paper claims).
    #[serde(default)]
    findings: Vec<String>,
    #[serde(default)]
    stance_version: String,
    #[serde(default)]
    generated_utc: String,
    #[serde(default)]
    commit: Option<String>,
    /// Set when the study failed: the index shows the error and no results.
    #[serde(default)]
    error: Option<String>,
}

/// Rows of a table shown inline.
const PREVIEW_ROWS: usize = 40;
/// Tables longer than this (a simulation trace) get a link and no preview.
const PREVIEW_MAX_ROWS: usize = 200;

/// The papers in the order the index shows them.
const PAPERS: [(&str, &str); 2] = [
    (
        "TMSR",
        "Nagarajan &amp; Yamane, <i>Automatic Task-specific Model Reduction for Humanoid Robots</i>",
    ),
    (
        "ATR/UTR",
        "Giftthaler &amp; Byl, <i>Increased Robustness of Humanoid Standing Balance in the \
         Sagittal Plane through Adaptive Joint Torque Reduction</i>",
    ),
];

pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Where a study kind's results come in the papers: TMSR Table I and Figs. 2-3, TMSR Figs.
/// 4-13, then ATR/UTR Figs. 4 and 6, 5, 7; the engine demo last.
pub(crate) fn paper_rank(kind: &str) -> u8 {
    match kind {
        "tmsr" => 0,
        "tmsr_sim" => 1,
        "atr_poses" => 2,
        "atr_response" => 3,
        "atr_locked" => 4,
        "hsv_demo" => 9,
        _ => 8,
    }
}

fn verdict_name(v: Verdict) -> (&'static str, &'static str) {
    match v {
        Verdict::Reproduced => ("ok", "reproduced"),
        Verdict::Differs => ("bad", "differs"),
        Verdict::NotRun => ("na", "not run"),
        Verdict::Undecided => ("na", "undecided"),
    }
}

fn verdict_cell(c: &Claim) -> String {
    let (class, text) = verdict_name(c.verdict);
    format!("<td class=\"{class}\">{text}</td>")
}

/// An anchor id for a file of a study (ids may not hold `/` portably in CSS selectors).
fn anchor(prefix: &str, study: &str, file: &str) -> String {
    let clean: String = format!("{study}-{file}")
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '-' })
        .collect();
    format!("{prefix}-{clean}")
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
    v.sort_by(|a, b| (paper_rank(&a.kind), &a.study).cmp(&(paper_rank(&b.kind), &b.study)));
    Ok(v)
}

/// A collapsed preview of a CSV table, or None when it is too long to be worth one (the row
/// count is returned either way).
fn csv_preview(path: &Path) -> (Option<String>, usize) {
    let Ok(mut r) = csv::ReaderBuilder::new().has_headers(true).from_path(path) else {
        return (None, 0);
    };
    let Ok(header) = r.headers().cloned() else {
        return (None, 0);
    };
    let records: Vec<csv::StringRecord> = r.records().filter_map(|x| x.ok()).collect();
    let n = records.len();
    if n > PREVIEW_MAX_ROWS {
        return (None, n);
    }
    let mut html = String::from("<div class=\"scroll\"><table class=\"data\"><tr>");
    for h in header.iter() {
        let _ = write!(html, "<th>{}</th>", escape(h));
    }
    html.push_str("</tr>");
    for rec in records.iter().take(PREVIEW_ROWS) {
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
    (Some(html), n)
}

const STYLE: &str = concat!(
    "body{font-family:system-ui,sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;color:#222}",
    "table{border-collapse:collapse;margin:.5em 0;max-width:100%}",
    "td,th{border:1px solid #ccc;padding:.25em .5em;font-size:.9em;vertical-align:top;overflow-wrap:break-word}",
    "th{background:#f3f3f3}td.ok{background:#dff5df}td.bad{background:#fbe0e0}td.na{background:#eee}",
    "td.ok,td.bad,td.na{white-space:nowrap}",
    ".note{color:#666;font-size:.85em}.failed{color:#a00;font-weight:bold}",
    ".why{color:#555;font-size:.85em;margin-top:.3em}",
    ".quick{background:#fff3c4;padding:0 .4em;border-radius:3px;font-size:.8em}",
    "table.data td{font-family:ui-monospace,monospace;font-size:.8em;overflow-wrap:normal}",
    ".scroll{overflow-x:auto;max-width:100%}",
    ".thumbs{display:grid;grid-template-columns:repeat(auto-fill,minmax(260px,1fr));gap:1em}",
    ".thumbs figure{margin:0;border:1px solid #ddd;padding:.4em;background:#fff}",
    ".thumbs img{width:100%;height:auto;display:block}",
    ".thumbs figcaption{font-size:.85em;color:#444;margin-top:.3em}",
    ".filter button{margin-right:.4em}.filter button.on{font-weight:bold}",
    "body[data-filter=reproduced] tr.claim:not([data-verdict=reproduced]),",
    "body[data-filter=differs] tr.claim:not([data-verdict=differs]),",
    "body[data-filter=undecided] tr.claim:not([data-verdict=undecided]),",
    "body[data-filter=not-run] tr.claim:not([data-verdict=not-run]){display:none}",
    "details{margin:.4em 0}summary{cursor:pointer}",
);

/// Shows only the claims rows of one verdict (`data-filter` on the body, read by the CSS).
const FILTER_JS: &str = concat!(
    "document.querySelectorAll('.filter button').forEach(function(b){",
    "b.addEventListener('click',function(){",
    "document.body.dataset.filter=b.dataset.filter;",
    "document.querySelectorAll('.filter button').forEach(function(o){o.classList.toggle('on',o===b);});",
    "});});"
);

/// Rebuilds `out/index.html`.
pub fn write_index(out: &Path) -> Result<()> {
    let studies = read_summaries(out)?;
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
         <meta name=\"viewport\" content=\"width=device-width,initial-scale=1\">\
         <title>stance: reproduction report</title><style>{STYLE}</style></head>\
         <body data-filter=\"all\">\n<h1>stance: reproduction report</h1>\n\
         <p>Each claim of the two papers beside the value this run obtained. Verdicts are \
         computed from the study results, never typed in. Only the papers' own claims are \
         counted; our checks and the rows derived from other claims are listed apart.</p>\n"
    );
    h.push_str(&provenance(&studies));
    h.push_str(&contents(&studies));
    h.push_str(&claims_section(&studies));
    for s in &studies {
        h.push_str(&study_section(out, s));
    }
    let _ = write!(h, "<script>{FILTER_JS}</script>\n</body></html>\n");
    super::write_atomic(&out.join("index.html"), h.as_bytes())
        .with_context(|| format!("writing {}", out.join("index.html").display()))
}

/// When, by which program and from which commit the results were made.
fn provenance(studies: &[Summary]) -> String {
    let pick = |f: fn(&Summary) -> Option<&str>| {
        let mut v: Vec<&str> = studies
            .iter()
            .filter_map(f)
            .filter(|x| !x.is_empty())
            .collect();
        v.sort();
        v.dedup();
        if v.is_empty() {
            "unknown".to_string()
        } else {
            v.join(", ")
        }
    };
    let versions = pick(|s| Some(s.stance_version.as_str()));
    let commits = pick(|s| s.commit.as_deref());
    let dates: Vec<&str> = studies
        .iter()
        .map(|s| s.generated_utc.as_str())
        .filter(|d| !d.is_empty())
        .collect();
    let span = match (dates.iter().min(), dates.iter().max()) {
        (Some(a), Some(b)) if a == b => a.to_string(),
        (Some(a), Some(b)) => format!("{a} to {b}"),
        _ => "unknown".to_string(),
    };
    let quick = studies.iter().filter(|s| s.quick).count();
    format!(
        "<p class=\"note\">Index written {}. Studies run {}; stance {}, commit {}; {} of {} \
         studies with quick settings.</p>\n",
        escape(&super::utc_now()),
        escape(&span),
        escape(&versions),
        escape(&commits),
        quick,
        studies.len()
    )
}

#[derive(Default)]
struct Counts {
    reproduced: usize,
    differs: usize,
    undecided: usize,
    not_run: usize,
}

impl Counts {
    fn of<'a>(claims: impl Iterator<Item = &'a Claim>) -> Self {
        let mut c = Counts::default();
        for x in claims {
            match x.verdict {
                Verdict::Reproduced => c.reproduced += 1,
                Verdict::Differs => c.differs += 1,
                Verdict::Undecided => c.undecided += 1,
                Verdict::NotRun => c.not_run += 1,
            }
        }
        c
    }

    fn sentence(&self) -> String {
        format!(
            "{} reproduced, {} differ, {} undecided, {} not run",
            self.reproduced, self.differs, self.undecided, self.not_run
        )
    }
}

fn paper_claims<'a>(studies: &'a [Summary], paper: &'a str) -> impl Iterator<Item = &'a Claim> {
    studies
        .iter()
        .flat_map(|s| &s.claims)
        .filter(move |c| c.kind == ClaimKind::Paper && c.paper == paper)
}

/// The contents list: each paper with its verdict counts, each study, the filter buttons.
fn contents(studies: &[Summary]) -> String {
    let mut h = String::from("<nav><h2>Contents</h2><ul>");
    for (paper, cite) in PAPERS {
        let counts = Counts::of(paper_claims(studies, paper));
        let _ = write!(
            h,
            "<li><a href=\"#claims-{}\">{paper}</a> ({cite}): {}<ul>",
            anchor_paper(paper),
            counts.sentence()
        );
        for s in studies.iter().filter(|s| study_paper(s) == Some(paper)) {
            let _ = write!(h, "<li>{}</li>", study_link(s));
        }
        h.push_str("</ul></li>");
    }
    let others: Vec<&Summary> = studies
        .iter()
        .filter(|s| study_paper(s).is_none())
        .collect();
    if !others.is_empty() {
        h.push_str("<li>Other studies<ul>");
        for s in others {
            let _ = write!(h, "<li>{}</li>", study_link(s));
        }
        h.push_str("</ul></li>");
    }
    h.push_str("<li><a href=\"#claims-checks\">Our checks and derived rows</a></li></ul>");
    h.push_str(
        "<p class=\"filter\">Show claims: <button data-filter=\"all\" class=\"on\">all</button>\
         <button data-filter=\"reproduced\">reproduced</button>\
         <button data-filter=\"differs\">differs</button>\
         <button data-filter=\"undecided\">undecided</button>\
         <button data-filter=\"not-run\">not run</button></p></nav>\n",
    );
    h
}

fn anchor_paper(paper: &str) -> String {
    paper.replace('/', "-").to_lowercase()
}

/// The paper a study reproduces (by its paper claims, or by its kind when it has none).
fn study_paper(s: &Summary) -> Option<&'static str> {
    if let Some(c) = s.claims.iter().find(|c| c.kind == ClaimKind::Paper) {
        return PAPERS.iter().map(|p| p.0).find(|p| *p == c.paper);
    }
    match paper_rank(&s.kind) {
        0 | 1 => Some("TMSR"),
        2..=4 => Some("ATR/UTR"),
        _ => None,
    }
}

fn study_link(s: &Summary) -> String {
    let mut h = format!(
        "<a href=\"#{0}\">{1}</a>",
        escape(&s.study),
        escape(if s.title.is_empty() {
            &s.study
        } else {
            &s.title
        })
    );
    if s.error.is_some() {
        h.push_str(" <span class=\"failed\">FAILED</span>");
    }
    h
}

/// A file name that may wrap after its underscores in a narrow column.
fn breakable(file: &str) -> String {
    escape(file).replace('_', "_<wbr>")
}

/// The links of a claim to its figure and table, where the study wrote them.
fn claim_links(s: &Summary, c: &Claim) -> String {
    let mut parts = Vec::new();
    if let Some(f) = c.figure.as_ref().filter(|f| s.figures.contains(f)) {
        parts.push(format!(
            "<a href=\"#{}\">{}</a>",
            anchor("fig", &s.study, f),
            breakable(f)
        ));
    }
    if let Some(t) = c.table.as_ref().filter(|t| s.tables.contains(t)) {
        parts.push(format!(
            "<a href=\"#{}\">{}</a>",
            anchor("tab", &s.study, t),
            breakable(t)
        ));
    }
    parts.join("<br>")
}

const CLAIMS_HEADER: &str = "<tr><th>study</th><th>claim</th><th>paper value</th><th>ours</th>\
                             <th>verdict</th><th>from</th></tr>\n";

fn claim_row(s: &Summary, c: &Claim) -> String {
    let (_, v) = verdict_name(c.verdict);
    format!(
        "<tr class=\"claim\" data-verdict=\"{}\"><td><a href=\"#{}\">{}</a>{}</td><td>{}</td>\
         <td>{}</td><td>{}</td>{}<td>{}</td></tr>\n",
        v.replace(' ', "-"),
        escape(&s.study),
        breakable(&s.study),
        if s.quick {
            " <span class=\"quick\">quick</span>"
        } else {
            ""
        },
        claim_text(c),
        escape(&c.paper_value),
        escape(&c.ours),
        verdict_cell(c),
        claim_links(s, c)
    )
}

/// The claim and, below it, what the study found about its verdict; a paper claim that differs
/// with nothing found says so, so that no "differs" reads as explained when it is not.
fn claim_text(c: &Claim) -> String {
    let why = match (&c.why, c.verdict, c.kind) {
        (Some(w), _, _) => format!("<div class=\"why\">Why: {}</div>", escape(w)),
        (None, Verdict::Differs, ClaimKind::Paper) => {
            "<div class=\"why\">Why: not established by this study's results.</div>".to_string()
        }
        _ => String::new(),
    };
    format!("{}{why}", escape(&c.claim))
}

/// Per paper, its claims; then our checks and derived rows, uncounted; and the FAILED studies.
fn claims_section(studies: &[Summary]) -> String {
    let mut h = String::new();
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
    for (paper, cite) in PAPERS {
        let counts = Counts::of(paper_claims(studies, paper));
        let _ = writeln!(
            h,
            "<h2 id=\"claims-{}\">{paper}: the paper's claims</h2><p>{cite}. {}.</p>",
            anchor_paper(paper),
            counts.sentence()
        );
        h.push_str("<table>");
        h.push_str(CLAIMS_HEADER);
        for s in studies {
            for c in s
                .claims
                .iter()
                .filter(|c| c.kind == ClaimKind::Paper && c.paper == paper)
            {
                h.push_str(&claim_row(s, c));
            }
        }
        h.push_str("</table>\n");
    }
    h.push_str(
        "<h2 id=\"claims-checks\">Our checks and derived rows</h2><p class=\"note\">Checks \
         test an assumption of ours or a property the papers do not state; derived rows repeat \
         or summarise the claims above (an experiment at our MSR order beside the paper's, a \
         comparison of single experiments). Neither is counted.</p>",
    );
    for (kind, title) in [
        (ClaimKind::Check, "Our checks"),
        (ClaimKind::Derived, "Derived rows"),
    ] {
        let rows: Vec<String> = studies
            .iter()
            .flat_map(|s| {
                s.claims
                    .iter()
                    .filter(move |c| c.kind == kind)
                    .map(move |c| claim_row(s, c))
            })
            .collect();
        let _ = writeln!(
            h,
            "<details open><summary>{title} ({})</summary><table>{CLAIMS_HEADER}{}</table></details>",
            rows.len(),
            rows.concat()
        );
    }
    h
}

/// Table I of the TMSR paper beside ours, from the study's `tmsr_rmin_<task>` claims.
fn table1(s: &Summary) -> Option<String> {
    let rows: Vec<&Claim> = s
        .claims
        .iter()
        .filter(|c| c.id.starts_with("tmsr_rmin_") && c.id != "tmsr_rmin_grows_with_task")
        .filter(|c| c.id != "tmsr_rmin_com_is_unstable_count")
        .collect();
    if rows.is_empty() {
        return None;
    }
    let mut h = String::from(
        "<h3>Table I: minimum stable reduced orders</h3><table><tr><th>task</th>\
         <th>paper r_min</th><th>our r_min</th><th>verdict</th></tr>",
    );
    for c in rows {
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td>{}</tr>",
            escape(c.id.trim_start_matches("tmsr_rmin_")),
            escape(&c.paper_value),
            escape(&c.ours),
            verdict_cell(c)
        );
    }
    h.push_str("</table>\n");
    Some(h)
}

/// One study: heading, provenance, description, its claims, findings, figure thumbnails with
/// captions, extra pages and collapsed table previews.
fn study_section(out: &Path, s: &Summary) -> String {
    let mut h = String::new();
    let title = if s.title.is_empty() {
        &s.study
    } else {
        &s.title
    };
    let _ = write!(
        h,
        "<section><h2 id=\"{}\">{}",
        escape(&s.study),
        escape(title)
    );
    if s.quick {
        h.push_str(" <span class=\"quick\">quick settings</span>");
    }
    let _ = writeln!(
        h,
        "</h2><p class=\"note\">study <code>{}</code>, {} settings, {:.1} s wall time, run {}{}; \
         <a href=\"{}/summary.json\">summary.json</a></p>",
        escape(&s.study),
        if s.quick { "quick" } else { "full" },
        s.seconds,
        escape(if s.generated_utc.is_empty() {
            "at an unknown time"
        } else {
            &s.generated_utc
        }),
        s.commit
            .as_ref()
            .map_or(String::new(), |c| format!(" at {}", escape(c))),
        escape(&s.study)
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
    if let Some(t) = table1(s) {
        h.push_str(&t);
    }
    if !s.claims.is_empty() {
        let _ = write!(
            h,
            "<details open><summary>Claims of this study ({})</summary><table>{CLAIMS_HEADER}",
            s.claims.len()
        );
        for c in &s.claims {
            h.push_str(&claim_row(s, c));
        }
        h.push_str("</table></details>\n");
    }
    if !s.findings.is_empty() {
        h.push_str("<ul class=\"findings\">");
        for f in &s.findings {
            let _ = write!(h, "<li>{}</li>", escape(f));
        }
        h.push_str("</ul>\n");
    }
    for p in &s.pages {
        let _ = writeln!(
            h,
            "<p><a href=\"{0}/{1}\">{1}</a> (opens in the browser, no network needed)</p>",
            escape(&s.study),
            escape(p)
        );
    }
    if !s.figures.is_empty() {
        h.push_str("<div class=\"thumbs\">");
        for f in &s.figures {
            let mut caption = s.captions.get(f).map_or(String::new(), |c| escape(c));
            if let Some(p) = s.figure_pages.get(f) {
                let _ = write!(
                    caption,
                    " <a href=\"{}/{}\">Play this run</a>.",
                    escape(&s.study),
                    escape(p)
                );
            }
            let _ = write!(
                h,
                "<figure id=\"{0}\"><a href=\"{1}/{2}\"><img src=\"{1}/{2}\" alt=\"{2}\" \
                 loading=\"lazy\"></a><figcaption><b>{2}</b> {3}</figcaption></figure>",
                anchor("fig", &s.study, f),
                escape(&s.study),
                escape(f),
                caption
            );
        }
        h.push_str("</div>\n");
    }
    for t in &s.tables {
        let (preview, rows) = csv_preview(&out.join(&s.study).join(t));
        let link = format!(
            "<a href=\"{0}/{1}\">{1}</a> ({rows} rows)",
            escape(&s.study),
            escape(t)
        );
        let id = anchor("tab", &s.study, t);
        match preview {
            Some(p) => {
                let _ = writeln!(
                    h,
                    "<details id=\"{id}\"><summary>{link}</summary>{p}</details>"
                );
            }
            None => {
                let _ = writeln!(h, "<p id=\"{id}\">{link}, no preview</p>");
            }
        }
    }
    h.push_str("</section>\n");
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    fn claim(id: &str, paper: &str, kind: ClaimKind, v: Verdict) -> Claim {
        Claim::new(id, paper, "a claim", "1", "1", v).kind(kind)
    }

    fn summary(study: &str, kind: &str, claims: Vec<Claim>) -> serde_json::Value {
        serde_json::json!({
            "study": study, "kind": kind, "claims": claims,
            "figures": ["f.svg"], "tables": ["t.csv"], "captions": {"f.svg": "What f shows."},
        })
    }

    fn index_of(studies: &[serde_json::Value]) -> String {
        let dir = std::env::temp_dir().join(format!(
            "stance-index-{}-{}",
            std::process::id(),
            studies.len()
        ));
        let _ = std::fs::remove_dir_all(&dir);
        for s in studies {
            let d = dir.join(s["study"].as_str().unwrap());
            std::fs::create_dir_all(&d).unwrap();
            std::fs::write(d.join("summary.json"), s.to_string()).unwrap();
            std::fs::write(d.join("t.csv"), "a,b\n1,2\n").unwrap();
        }
        write_index(&dir).unwrap();
        let h = std::fs::read_to_string(dir.join("index.html")).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        h
    }

    #[test]
    fn only_paper_claims_are_counted_and_studies_follow_the_papers() {
        let h = index_of(&[
            summary("zz_demo", "hsv_demo", vec![]),
            summary(
                "b_atr",
                "atr_poses",
                vec![
                    claim("a1", "ATR/UTR", ClaimKind::Paper, Verdict::Differs),
                    claim("a2", "ATR/UTR", ClaimKind::Check, Verdict::Reproduced),
                ],
            ),
            summary(
                "a_tmsr_sim",
                "tmsr_sim",
                vec![
                    claim("t1", "TMSR", ClaimKind::Paper, Verdict::Reproduced),
                    claim("t2", "TMSR", ClaimKind::Derived, Verdict::Reproduced),
                ],
            ),
            summary("c_table", "tmsr", vec![]),
        ]);
        assert!(h.contains("TMSR</a> (Nagarajan"));
        assert!(h.contains(": 1 reproduced, 0 differ, 0 undecided, 0 not run"));
        assert!(h.contains(": 0 reproduced, 1 differ, 0 undecided, 0 not run"));
        // Table I's study before the simulation, TMSR before ATR/UTR, the demo last.
        let at = |id: &str| h.find(&format!("<h2 id=\"{id}\"")).unwrap();
        assert!(at("c_table") < at("a_tmsr_sim"));
        assert!(at("a_tmsr_sim") < at("b_atr"));
        assert!(at("b_atr") < at("zz_demo"));
        // Claims link to their figure only where the study wrote it, captions are shown.
        assert!(h.contains("What f shows."));
        assert!(h.contains("id=\"fig-b-atr-f-svg\""));
        assert!(h.contains("<th>paper value</th>"));
    }

    #[test]
    fn a_claim_links_its_figure_and_table_when_written() {
        let c = claim("x", "TMSR", ClaimKind::Paper, Verdict::Reproduced)
            .figure("f.svg")
            .table("missing.csv");
        let s: Summary = serde_json::from_value(summary("s", "tmsr", vec![c.clone()])).unwrap();
        let links = claim_links(&s, &c);
        assert!(links.contains("href=\"#fig-s-f-svg\""), "{links}");
        assert!(!links.contains("missing.csv"), "{links}");
    }

    #[test]
    fn a_claim_shows_why_and_an_unexplained_difference_says_so() {
        let mut explained = claim("e", "TMSR", ClaimKind::Paper, Verdict::Differs);
        explained.explain("Reproduced under <b>utr_feedback</b>.");
        explained.explain("Second sentence.");
        let bare = claim("b", "TMSR", ClaimKind::Paper, Verdict::Differs);
        let check = claim("c", "TMSR", ClaimKind::Check, Verdict::Differs);
        let fine = claim("f", "TMSR", ClaimKind::Paper, Verdict::Reproduced);
        let h = index_of(&[summary("s", "tmsr", vec![explained, bare, check, fine])]);
        assert!(
            h.contains("Why: Reproduced under &lt;b&gt;utr_feedback&lt;/b&gt;. Second sentence."),
            "the why is escaped and its sentences joined"
        );
        // Listed twice (the papers' claims, the study's own table): one unexplained paper
        // claim, and neither the check nor the reproduced claim is marked.
        assert_eq!(h.matches("Why: not established").count(), 2);
        // Summaries without the field still read.
        let old: Summary = serde_json::from_value(summary("s", "tmsr", vec![])).unwrap();
        assert!(old.claims.is_empty());
    }
}
