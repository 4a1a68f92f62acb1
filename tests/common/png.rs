//! SVG to PNG with resvg (a dev-dependency), for the tests and tools that look at the figures:
//! `#[path = "common/png.rs"] mod png;` (`examples/svg_png.rs` includes it too).

// Each includer uses its own subset.
#![allow(dead_code)]

use resvg::{tiny_skia, usvg};
use std::path::Path;

/// Renders the SVG file `svg` at `zoom` times its size; text with the system's fonts.
pub fn render(svg: &Path, zoom: f32) -> Result<tiny_skia::Pixmap, String> {
    let data = std::fs::read(svg).map_err(|e| format!("{}: {e}", svg.display()))?;
    let mut opt = usvg::Options::default();
    let db = opt.fontdb_mut();
    db.load_system_fonts();
    // fontdb maps the generic `sans-serif` to Arial, which Debian does not ship: without this
    // every label of a figure silently disappears from the picture.
    let installed = |name: &str| {
        db.faces()
            .any(|f| f.families.iter().any(|(n, _)| n == name))
    };
    if let Some(name) = ["Arial", "Liberation Sans", "DejaVu Sans"]
        .into_iter()
        .find(|n| installed(n))
    {
        db.set_sans_serif_family(name);
    }
    let tree = usvg::Tree::from_data(&data, &opt).map_err(|e| format!("{}: {e}", svg.display()))?;
    let size = tree
        .size()
        .to_int_size()
        .scale_by(zoom)
        .ok_or("empty SVG")?;
    let mut pixmap = tiny_skia::Pixmap::new(size.width(), size.height()).ok_or("empty SVG")?;
    pixmap.fill(tiny_skia::Color::WHITE);
    resvg::render(
        &tree,
        tiny_skia::Transform::from_scale(zoom, zoom),
        &mut pixmap.as_mut(),
    );
    Ok(pixmap)
}

/// Renders `svg` to the PNG file `png`.
pub fn svg_to_png(svg: &Path, png: &Path, zoom: f32) -> Result<(), String> {
    render(svg, zoom)?
        .save_png(png)
        .map_err(|e| format!("{}: {e}", png.display()))
}

/// Decodes a PNG file.
pub fn load(png: &Path) -> Result<tiny_skia::Pixmap, String> {
    tiny_skia::Pixmap::load_png(png).map_err(|e| format!("{}: {e}", png.display()))
}

/// Pixels whose colour differs between two images of the same size (`None`: sizes differ).
pub fn differing_pixels(a: &tiny_skia::Pixmap, b: &tiny_skia::Pixmap) -> Option<usize> {
    (a.width() == b.width() && a.height() == b.height()).then(|| {
        a.pixels()
            .iter()
            .zip(b.pixels())
            .filter(|(p, q)| p != q)
            .count()
    })
}

/// Pixels of a strongly red colour (the failure marks: `#d62728`).
pub fn red_pixels(p: &tiny_skia::Pixmap) -> usize {
    p.pixels()
        .iter()
        .map(|c| c.demultiply())
        .filter(|c| c.red() > 180 && c.green() < 90 && c.blue() < 90)
        .count()
}
