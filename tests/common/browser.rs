//! Headless Chromium for the tests that look at a page the way a reader does: screenshots, and
//! a page run with its console errors and the value of a probe expression.
//!
//! Include with `#[path = "common/browser.rs"] mod browser;`. Every function takes a local file
//! (and an optional `#fragment`), starts a fresh Chromium with its own temporary profile, and
//! kills it after [`TIMEOUT`], so a hanging browser never stalls the suite.
//!
//! Where Chromium is not installed (`tools/install-chromium.sh` puts Debian's package at
//! `/usr/bin/chromium`), [`chromium`] prints a loud `SKIPPED` line and the test returns early.

// Each includer uses its own subset.
#![allow(dead_code)]

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Longest a single Chromium run may take before it is killed and the call fails.
pub const TIMEOUT: Duration = Duration::from_secs(90);

/// The Chromium binary: `$STANCE_CHROMIUM`, else the first of `chromium`, `chromium-browser`,
/// `google-chrome` on `PATH`. `None` (after printing `SKIPPED: chromium not found ...` to
/// stderr) when there is none: the caller returns early.
pub fn chromium() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("STANCE_CHROMIUM").map(PathBuf::from)
        && p.is_file()
    {
        return Some(p);
    }
    let path = std::env::var_os("PATH").unwrap_or_default();
    for name in ["chromium", "chromium-browser", "google-chrome"] {
        for dir in std::env::split_paths(&path) {
            let p = dir.join(name);
            if p.is_file() {
                return Some(p);
            }
        }
    }
    // Straight to the stderr handle: libtest captures `eprintln!` of a passing test, and a
    // skip must show without --nocapture.
    let _ = writeln!(
        std::io::stderr(),
        "\n*** SKIPPED: chromium not found on PATH (run tools/install-chromium.sh, or set \
         STANCE_CHROMIUM); the browser checks of this test did not run ***"
    );
    None
}

/// A fresh, empty profile directory for one run (removed when dropped).
struct Profile(PathBuf);

impl Profile {
    fn new() -> Self {
        static N: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        let dir = std::env::temp_dir().join(format!(
            "stance-chromium-{}-{}",
            std::process::id(),
            N.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
        ));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("creating a Chromium profile directory");
        Profile(dir)
    }
}

impl Drop for Profile {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// The `file://` URL of `page` (made absolute) with `fragment` (without `#`) appended.
pub fn file_url(page: &Path, fragment: Option<&str>) -> String {
    let abs = std::fs::canonicalize(page).unwrap_or_else(|_| page.to_path_buf());
    let mut url = format!("file://{}", abs.display());
    if let Some(f) = fragment {
        url.push('#');
        url.push_str(f);
    }
    url
}

/// What one Chromium run printed: stdout (the DOM with `--dump-dom`) and stderr (the log).
pub struct Output {
    pub stdout: String,
    pub stderr: String,
}

/// Runs Chromium headless on `url` with `extra` flags, as root-safe and offline as the machine
/// requires (`--no-sandbox`, no background networking), killed after [`TIMEOUT`].
pub fn run(url: &str, extra: &[String]) -> Result<Output, String> {
    let bin = chromium().ok_or("chromium not found")?;
    let profile = Profile::new();
    let mut cmd = Command::new(&bin);
    cmd.args([
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--hide-scrollbars",
        "--enable-logging=stderr",
        "--v=0",
    ])
    .arg(format!("--user-data-dir={}", profile.0.display()))
    .args(extra)
    .arg(url)
    .stdin(Stdio::null())
    .stdout(Stdio::piped())
    .stderr(Stdio::piped());
    let mut child = cmd
        .spawn()
        .map_err(|e| format!("starting {}: {e}", bin.display()))?;
    // Read both pipes on threads, so a chatty browser never blocks on a full pipe.
    let mut out = child.stdout.take().expect("piped stdout");
    let mut err = child.stderr.take().expect("piped stderr");
    let t_out = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = std::io::Read::read_to_string(&mut out, &mut s);
        s
    });
    let t_err = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = std::io::Read::read_to_string(&mut err, &mut s);
        s
    });
    let start = Instant::now();
    let status = loop {
        match child.try_wait() {
            Ok(Some(s)) => break s,
            Ok(None) if start.elapsed() > TIMEOUT => {
                let _ = child.kill();
                let _ = child.wait();
                return Err(format!("chromium on {url} did not finish in {TIMEOUT:?}"));
            }
            Ok(None) => std::thread::sleep(Duration::from_millis(50)),
            Err(e) => return Err(format!("waiting for chromium: {e}")),
        }
    };
    let stdout = t_out.join().unwrap_or_default();
    let stderr = t_err.join().unwrap_or_default();
    if !status.success() {
        return Err(format!("chromium on {url} exited with {status}:\n{stderr}"));
    }
    Ok(Output { stdout, stderr })
}

/// A `width` x `height` screenshot of `page` (optionally at `#fragment`) into `png`.
pub fn screenshot(
    page: &Path,
    fragment: Option<&str>,
    png: &Path,
    width: u32,
    height: u32,
) -> Result<(), String> {
    let _ = std::fs::remove_file(png);
    run(
        &file_url(page, fragment),
        &[
            format!("--screenshot={}", png.display()),
            format!("--window-size={width},{height}"),
            // Let the page's timers and animation frames run before the picture is taken.
            "--virtual-time-budget=2000".into(),
        ],
    )?;
    if !png.is_file() {
        return Err(format!("chromium wrote no screenshot {}", png.display()));
    }
    Ok(())
}

/// A page run: the console errors it logged (`console.error`, uncaught exceptions, failed
/// loads) and the JSON value of the probe.
#[derive(Debug)]
pub struct PageRun {
    pub console_errors: Vec<String>,
    pub probe: String,
}

/// Opens `page` (at `#fragment`), and after its `load` event and `settle_ms` of its own timers
/// evaluates `probe` (a JS expression) and returns `JSON.stringify` of it, with every console
/// error. The probe runs from a copy of the page beside it (so relative links still resolve)
/// with two scripts added: one first in `<head>` that records errors, one that writes the
/// probe's value into the DOM, which `--dump-dom` prints.
pub fn run_page(
    page: &Path,
    fragment: Option<&str>,
    probe: &str,
    settle_ms: u32,
) -> Result<PageRun, String> {
    run_page_in(page, fragment, probe, settle_ms, None)
}

/// [`run_page`] in a `width` x `height` window (`None`: Chromium's default), for probes that
/// measure layout, such as horizontal overflow at a given width.
pub fn run_page_in(
    page: &Path,
    fragment: Option<&str>,
    probe: &str,
    settle_ms: u32,
    window: Option<(u32, u32)>,
) -> Result<PageRun, String> {
    let html = std::fs::read_to_string(page).map_err(|e| format!("{}: {e}", page.display()))?;
    let hook = r#"<script>window.__errors = [];
window.addEventListener("error", (e) => window.__errors.push("uncaught: " + (e.message || (e.target && (e.target.src || e.target.href)) || "error")), true);
window.addEventListener("unhandledrejection", (e) => window.__errors.push("unhandled rejection: " + e.reason));
const __ce = console.error; console.error = (...a) => { window.__errors.push(a.join(" ")); __ce(...a); };
</script>"#;
    let probe_script = format!(
        r#"<script>window.addEventListener("load", () => setTimeout(() => {{
let v; try {{ v = ({probe}); }} catch (e) {{ v = "probe threw: " + e; }}
const pre = document.createElement("pre"); pre.id = "__probe";
pre.textContent = JSON.stringify({{ errors: window.__errors, value: v }});
document.body.appendChild(pre); }}, {settle_ms}));</script>"#
    );
    let with_hook = match html.find("<head>") {
        Some(i) => format!("{}{hook}{}", &html[..i + 6], &html[i + 6..]),
        None => format!("{hook}{html}"),
    };
    let probed = match with_hook.rfind("</body>") {
        Some(i) => format!("{}{probe_script}{}", &with_hook[..i], &with_hook[i..]),
        None => format!("{with_hook}{probe_script}"),
    };
    let copy = page.with_file_name(format!(
        ".probe-{}-{}",
        std::process::id(),
        page.file_name()
            .and_then(|n| n.to_str())
            .unwrap_or("page.html")
    ));
    std::fs::write(&copy, probed).map_err(|e| format!("{}: {e}", copy.display()))?;
    let mut flags = vec![
        "--dump-dom".to_string(),
        format!("--virtual-time-budget={}", settle_ms + 3000),
    ];
    if let Some((w, h)) = window {
        flags.push(format!("--window-size={w},{h}"));
    }
    let out = run(&file_url(&copy, fragment), &flags);
    let _ = std::fs::remove_file(&copy);
    let out = out?;
    let start = out
        .stdout
        .find("<pre id=\"__probe\">")
        .ok_or_else(|| format!("the probe never ran; stderr:\n{}", out.stderr))?;
    let body = &out.stdout[start + "<pre id=\"__probe\">".len()..];
    let body = &body[..body.find("</pre>").unwrap_or(body.len())];
    let text = body
        .replace("&quot;", "\"")
        .replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&amp;", "&");
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| format!("probe output {text:?}: {e}"))?;
    let mut console_errors: Vec<String> = v["errors"]
        .as_array()
        .map(|a| a.iter().map(|e| e.to_string()).collect())
        .unwrap_or_default();
    // Chromium's own log has what the page cannot catch (a script that fails to parse).
    for line in out.stderr.lines() {
        if line.contains("CONSOLE") && (line.contains(":ERROR:") || line.contains("Uncaught")) {
            console_errors.push(line.to_string());
        }
    }
    Ok(PageRun {
        console_errors,
        probe: v["value"].to_string(),
    })
}
