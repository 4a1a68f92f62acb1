//! Comparing PNG screenshots in the tests: `#[path = "common/png.rs"] mod png;`. Rendering an
//! SVG is `stance::report::raster`'s job.

// Each includer uses its own subset.
#![allow(dead_code)]

use resvg::tiny_skia;
use std::path::Path;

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
