//! Renders SVG figures to PNG with resvg, to look at them: `cargo run --release --example
//! svg_png -- [--zoom Z] FILE.svg...` writes `FILE.png` beside each.

use stance::report::raster;

/// `svg` rendered at `zoom` into `png`.
fn svg_to_png(svg: &std::path::Path, png: &std::path::Path, zoom: f32) -> Result<(), String> {
    let text = std::fs::read_to_string(svg).map_err(|e| format!("{}: {e}", svg.display()))?;
    let bytes = raster::render(&text, zoom)
        .and_then(|r| r.png())
        .map_err(|e| format!("{}: {e:#}", svg.display()))?;
    std::fs::write(png, bytes).map_err(|e| format!("{}: {e}", png.display()))
}

fn main() {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let mut zoom = 1.0f32;
    if let Some(i) = args.iter().position(|a| a == "--zoom") {
        zoom = args
            .get(i + 1)
            .and_then(|z| z.parse().ok())
            .filter(|z: &f32| *z > 0.0)
            .unwrap_or_else(|| {
                eprintln!("--zoom needs a number > 0");
                std::process::exit(2)
            });
        args.drain(i..i + 2);
    }
    if args.is_empty() {
        eprintln!("usage: svg_png [--zoom Z] FILE.svg...");
        std::process::exit(2);
    }
    let mut failed = false;
    for a in &args {
        let svg = std::path::Path::new(a);
        let out = svg.with_extension("png");
        match svg_to_png(svg, &out, zoom) {
            Ok(()) => println!("{}", out.display()),
            Err(e) => {
                eprintln!("{e}");
                failed = true;
            }
        }
    }
    if failed {
        std::process::exit(1);
    }
}
