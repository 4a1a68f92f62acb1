//! SVG figures rendered to pixels with resvg: a PNG per figure for tests, and one contact sheet
//! of every figure of a run (`figures.png`), so whoever changes a figure can look at all of them.

use anyhow::{Context, Result, bail};
use resvg::{tiny_skia, usvg};
use std::path::Path;
use std::sync::{Arc, OnceLock};

/// Families tried, in order, for the figures' generic `sans-serif` (plotters names no other).
const SANS: [&str; 4] = ["DejaVu Sans", "Liberation Sans", "Arial", "Helvetica"];

/// The system fonts, loaded once per process (loading them takes longer than a render).
fn fonts() -> Arc<usvg::fontdb::Database> {
    static DB: OnceLock<Arc<usvg::fontdb::Database>> = OnceLock::new();
    DB.get_or_init(|| {
        let mut db = usvg::fontdb::Database::new();
        db.load_system_fonts();
        let family = SANS.iter().find(|f| {
            db.faces()
                .any(|face| face.families.iter().any(|(name, _)| name == *f))
        });
        if let Some(f) = family {
            db.set_sans_serif_family(*f);
        }
        Arc::new(db)
    })
    .clone()
}

/// Whether a sans-serif font was found; without one, text is not drawn at all.
pub fn has_fonts() -> bool {
    let db = fonts();
    SANS.iter().any(|f| {
        db.faces()
            .any(|face| face.families.iter().any(|(name, _)| name == *f))
    })
}

fn parse(svg: &str) -> Result<usvg::Tree> {
    let opt = usvg::Options {
        fontdb: fonts(),
        ..Default::default()
    };
    usvg::Tree::from_str(svg, &opt).context("parsing the SVG")
}

/// A rendered figure and what a test wants to know of it.
pub struct Rendered {
    pub pixmap: tiny_skia::Pixmap,
    /// Bounding boxes of every text element, in canvas pixels (x0, y0, x1, y1).
    pub text_boxes: Vec<(f32, f32, f32, f32)>,
}

impl Rendered {
    /// How many pixels differ from the top-left one (the background).
    pub fn inked_pixels(&self) -> usize {
        let px = self.pixmap.pixels();
        let bg = px[0];
        px.iter().filter(|p| **p != bg).count()
    }

    pub fn png(&self) -> Result<Vec<u8>> {
        self.pixmap.encode_png().context("encoding the PNG")
    }
}

fn text_boxes(group: &usvg::Group, out: &mut Vec<(f32, f32, f32, f32)>) {
    for node in group.children() {
        match node {
            usvg::Node::Group(g) => text_boxes(g, out),
            usvg::Node::Text(t) => {
                let b = t.abs_bounding_box();
                out.push((b.left(), b.top(), b.right(), b.bottom()));
            }
            _ => {}
        }
    }
}

/// Renders an SVG at `scale` times its own size.
pub fn render(svg: &str, scale: f32) -> Result<Rendered> {
    render_tree(&parse(svg)?, scale)
}

/// Renders an SVG scaled to `width` pixels wide.
pub fn render_width(svg: &str, width: u32) -> Result<Rendered> {
    let tree = parse(svg)?;
    let scale = width as f32 / tree.size().width();
    render_tree(&tree, scale)
}

fn render_tree(tree: &usvg::Tree, scale: f32) -> Result<Rendered> {
    let size = tree.size();
    let (w, h) = (
        (size.width() * scale).ceil() as u32,
        (size.height() * scale).ceil() as u32,
    );
    let Some(mut pixmap) = tiny_skia::Pixmap::new(w.max(1), h.max(1)) else {
        bail!("cannot allocate a {w} x {h} image");
    };
    pixmap.fill(tiny_skia::Color::WHITE);
    resvg::render(
        tree,
        tiny_skia::Transform::from_scale(scale, scale),
        &mut pixmap.as_mut(),
    );
    let mut boxes = Vec::new();
    text_boxes(tree.root(), &mut boxes);
    Ok(Rendered {
        pixmap,
        text_boxes: boxes,
    })
}

/// Width of one thumbnail on the contact sheet, in pixels.
const THUMB: u32 = 420;
const COLS: u32 = 4;
const GAP: u32 = 12;
/// Height of the file name above each thumbnail.
const LABEL: u32 = 22;

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// Every figure of every study under `out` (in the order of each `summary.json`), as
/// `(study/file, path)`.
fn figures(out: &Path) -> Vec<(String, std::path::PathBuf)> {
    let mut studies: Vec<(u8, String, std::path::PathBuf, serde_json::Value)> =
        std::fs::read_dir(out)
            .into_iter()
            .flatten()
            .flatten()
            .map(|e| e.path())
            .filter_map(|d| {
                let bytes = std::fs::read(d.join("summary.json")).ok()?;
                let summary = serde_json::from_slice::<serde_json::Value>(&bytes).ok()?;
                let study = d.file_name()?.to_string_lossy().to_string();
                let rank = super::html::paper_rank(summary["kind"].as_str().unwrap_or(""));
                Some((rank, study, d, summary))
            })
            .collect();
    // The index's order: the papers' own, then the demo.
    studies.sort_by(|a, b| (a.0, &a.1).cmp(&(b.0, &b.1)));
    let mut v = Vec::new();
    for (_, study, d, summary) in studies {
        for f in summary["figures"].as_array().into_iter().flatten() {
            if let Some(f) = f.as_str()
                && d.join(f).is_file()
            {
                v.push((format!("{study}/{f}"), d.join(f)));
            }
        }
    }
    v
}

/// Writes `out/figures.png`: every figure of the run as a thumbnail under its name. A figure
/// that does not render gets its error written in its place, so the sheet still shows the rest.
pub fn write_contact_sheet(out: &Path) -> Result<()> {
    let figs = figures(out);
    let path = out.join("figures.png");
    if figs.is_empty() {
        let _ = std::fs::remove_file(&path);
        return Ok(());
    }
    let mut thumbs = Vec::new();
    for (name, p) in &figs {
        let svg = std::fs::read_to_string(p).unwrap_or_default();
        let label = match render_width(&svg, THUMB) {
            Ok(r) => {
                thumbs.push((name.clone(), Some(r.pixmap)));
                continue;
            }
            Err(e) => format!("{name}: {e:#}"),
        };
        thumbs.push((label, None));
    }
    let rows: Vec<&[(String, Option<tiny_skia::Pixmap>)]> = thumbs.chunks(COLS as usize).collect();
    let row_h: Vec<u32> = rows
        .iter()
        .map(|r| {
            r.iter()
                .map(|(_, p)| p.as_ref().map_or(60, |p| p.height()))
                .max()
                .unwrap_or(0)
                + LABEL
                + GAP
        })
        .collect();
    let width = COLS * (THUMB + GAP) + GAP;
    let height = row_h.iter().sum::<u32>() + GAP;
    let mut sheet = tiny_skia::Pixmap::new(width, height).context("allocating the sheet")?;
    sheet.fill(tiny_skia::Color::from_rgba8(235, 235, 235, 255));
    // Labels are one SVG over the whole sheet, drawn after the thumbnails.
    let mut labels =
        format!(r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}">"#);
    let mut y = GAP;
    for (row, h) in rows.iter().zip(&row_h) {
        for (i, (name, pix)) in row.iter().enumerate() {
            let x = GAP + i as u32 * (THUMB + GAP);
            labels.push_str(&format!(
                r#"<text x="{x}" y="{}" font-family="sans-serif" font-size="14" fill="{}">{}</text>"#,
                y + 15,
                if pix.is_some() { "black" } else { "red" },
                escape(name)
            ));
            if let Some(p) = pix {
                sheet.draw_pixmap(
                    x as i32,
                    (y + LABEL) as i32,
                    p.as_ref(),
                    &tiny_skia::PixmapPaint::default(),
                    tiny_skia::Transform::identity(),
                    None,
                );
            }
        }
        y += h;
    }
    labels.push_str("</svg>");
    let tree = parse(&labels)?;
    resvg::render(&tree, tiny_skia::Transform::identity(), &mut sheet.as_mut());
    let png = sheet.encode_png().context("encoding figures.png")?;
    crate::report::write_atomic(&path, &png).with_context(|| format!("writing {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_text_inside_the_canvas() {
        let svg = r#"<svg xmlns="http://www.w3.org/2000/svg" width="200" height="100"><rect x="10" y="10" width="50" height="50" fill="blue"/><text x="70" y="50" font-family="sans-serif" font-size="16">abc</text></svg>"#;
        let r = render(svg, 2.0).unwrap();
        assert_eq!((r.pixmap.width(), r.pixmap.height()), (400, 200));
        assert!(r.inked_pixels() > 50 * 50 * 4);
        if has_fonts() {
            assert_eq!(r.text_boxes.len(), 1);
            let (x0, _, x1, _) = r.text_boxes[0];
            assert!(x0 >= 70.0 && x1 < 200.0, "{:?}", r.text_boxes);
        }
    }
}
