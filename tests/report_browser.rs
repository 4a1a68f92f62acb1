//! The report in a real browser (issue 11): quick studies run through the binary, then
//! `index.html` is opened in headless Chromium, which must load every image, show no console
//! error and fit 1280 px without horizontal scrolling; every link of the page must resolve.
//! Without Chromium (`tools/install-chromium.sh`) the browser half is skipped, loudly.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;

#[path = "common/browser.rs"]
mod browser;

fn scratch() -> PathBuf {
    let d = std::env::temp_dir().join(format!("stance-report-browser-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Every `href="..."` and `src="..."` of the page, unescaped.
fn references(html: &str) -> Vec<String> {
    let mut v = Vec::new();
    for attr in ["href=\"", "src=\""] {
        let mut rest = html;
        while let Some(i) = rest.find(attr) {
            rest = &rest[i + attr.len()..];
            let end = rest.find('"').expect("attribute closed");
            v.push(rest[..end].replace("&amp;", "&"));
            rest = &rest[end..];
        }
    }
    v
}

/// Every `id="..."` of the page.
fn ids(html: &str) -> BTreeSet<String> {
    let mut s = BTreeSet::new();
    let mut rest = html;
    while let Some(i) = rest.find(" id=\"") {
        rest = &rest[i + 5..];
        let end = rest.find('"').unwrap();
        s.insert(rest[..end].to_string());
        rest = &rest[end..];
    }
    s
}

fn run_quick_studies(out: &Path) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let status = Command::new(env!("CARGO_BIN_EXE_stance"))
        .current_dir(root)
        .args(["study", "--quick", "--out"])
        .arg(out)
        .args(
            ["tmsr_table1", "atr_response", "atr_locked", "hsv_demo"]
                .map(|s| root.join(format!("studies/{s}.toml"))),
        )
        .status()
        .expect("the stance binary runs");
    assert!(status.success());
}

#[test]
fn the_index_loads_cleanly_in_a_browser_and_every_link_resolves() {
    let dir = scratch();
    let out = dir.join("out");
    run_quick_studies(&out);
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();

    // Links: files exist, anchors name an element of the page.
    let anchors = ids(&html);
    let refs = references(&html);
    assert!(refs.len() > 20, "only {} links", refs.len());
    for r in &refs {
        if let Some(a) = r.strip_prefix('#') {
            assert!(anchors.contains(a), "link #{a} names no element");
        } else {
            assert!(!r.contains("://"), "{r}: the report must work offline");
            // A fragment into another page (`player.html#track=...`) is that page's to read.
            let file = r.split('#').next().unwrap_or(r);
            assert!(out.join(file).is_file(), "link {r} names no file");
        }
    }

    if browser::chromium().is_none() {
        return;
    }
    // Images load lazily below the fold; the probe wants them all.
    // The eager copy sits beside the report so its relative links resolve.
    let probe_page = out.join("index.eager.html");
    std::fs::write(&probe_page, html.replace(" loading=\"lazy\"", "")).unwrap();
    let run = browser::run_page_in(
        &probe_page,
        None,
        "({\
           broken: Array.from(document.images).filter(i => !(i.complete && i.naturalWidth > 0)).map(i => i.src),\
           images: document.images.length,\
           overflow: document.documentElement.scrollWidth - window.innerWidth,\
         })",
        500,
        Some((1280, 1000)),
    )
    .expect("chromium runs the probe");
    std::fs::remove_file(&probe_page).unwrap();
    assert!(
        run.console_errors.is_empty(),
        "console errors: {:?}",
        run.console_errors
    );
    let v: serde_json::Value = serde_json::from_str(&run.probe).expect("probe JSON");
    assert!(v["images"].as_u64().unwrap() >= 4, "{v}");
    assert_eq!(
        v["broken"],
        serde_json::json!([]),
        "images that did not load"
    );
    assert!(
        v["overflow"].as_i64().unwrap() <= 0,
        "the page scrolls sideways at 1280 px: {v}"
    );
    let png = out.join("index.png");
    browser::screenshot(&out.join("index.html"), None, &png, 1280, 2000).unwrap();
    assert!(std::fs::metadata(&png).unwrap().len() > 10_000);
    std::fs::remove_dir_all(&dir).unwrap();
}
