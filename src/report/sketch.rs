//! Plain-SVG sketches of a mechanism: views made of segments, dots, polygons and arrows given in
//! metres, laid out as a strip of snapshots (columns) by views (rows) at ONE scale, with equal
//! axes, so that a reader can compare heights and lean across the strip by eye.
//!
//! A view may be magnified (a close-up of the feet): its row is drawn at `magnify` times the
//! strip's scale, still with equal axes, and says so in its title. Millimetre heel lifts are
//! invisible on a 1.7 m figure; the close-up is what makes them readable at a glance.

use std::fmt::Write;

/// A point of a view's plane (m): `[horizontal, up]`.
pub type P2 = [f64; 2];

/// What a shape stands for, which fixes its colour and stroke.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ink {
    Ground,
    Link,
    Joint,
    Sole,
    /// A contact point that carries load.
    Contact,
    /// A contact point in the air (no normal force, above the ground).
    Lifted,
    Com,
    /// The CoM's vertical line and its point on the ground.
    ComProjection,
    Force,
    /// The pendulum's centre of pressure.
    Cop,
    /// The pendulum's Region-of-Trust edges.
    Edge,
    /// A failure rule's threshold (the lift height): a lifted point beyond it broke the rule.
    Threshold,
}

impl Ink {
    fn stroke(self) -> (&'static str, f64) {
        match self {
            Ink::Ground => ("#777777", 1.5),
            Ink::Link => ("#1f3b73", 2.5),
            Ink::Joint => ("#1f3b73", 1.0),
            Ink::Sole => ("#2a7f2a", 2.0),
            Ink::Contact => ("#2a7f2a", 1.0),
            Ink::Lifted => ("#d62728", 2.0),
            Ink::Com => ("#ff7f0e", 1.5),
            Ink::ComProjection => ("#ff7f0e", 1.2),
            Ink::Force => ("#9467bd", 1.5),
            Ink::Cop => ("#d62728", 1.5),
            Ink::Edge => ("#17becf", 1.5),
            Ink::Threshold => ("#d62728", 1.0),
        }
    }
}

/// One drawing element, in metres.
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    Segment { a: P2, b: P2, ink: Ink },
    Dot { at: P2, ink: Ink },
    Polygon { points: Vec<P2>, ink: Ink },
    Arrow { from: P2, to: P2, ink: Ink },
}

impl Shape {
    fn points(&self) -> Vec<P2> {
        match self {
            Shape::Segment { a, b, .. } => vec![*a, *b],
            Shape::Dot { at, .. } => vec![*at],
            Shape::Polygon { points, .. } => points.clone(),
            Shape::Arrow { from, to, .. } => vec![*from, *to],
        }
    }
}

/// An axis-aligned box of a view's plane (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    pub min: P2,
    pub max: P2,
}

impl Bounds {
    fn empty() -> Self {
        Bounds {
            min: [f64::INFINITY; 2],
            max: [f64::NEG_INFINITY; 2],
        }
    }
    fn add(&mut self, p: P2) {
        for (k, v) in p.into_iter().enumerate() {
            if v.is_finite() {
                self.min[k] = self.min[k].min(v);
                self.max[k] = self.max[k].max(v);
            }
        }
    }
    fn union(mut self, o: &Bounds) -> Self {
        self.add(o.min);
        self.add(o.max);
        self
    }
    fn is_empty(&self) -> bool {
        !(self.min[0] <= self.max[0] && self.min[1] <= self.max[1])
    }
    fn size(&self) -> P2 {
        [self.max[0] - self.min[0], self.max[1] - self.min[1]]
    }
}

/// One view of one snapshot.
#[derive(Clone, Debug, PartialEq)]
pub struct View {
    /// Row title, e.g. "side (x-z)"; every snapshot of a strip has the same views in order.
    pub title: String,
    pub shapes: Vec<Shape>,
    /// Drawn at this multiple of the strip's scale (1 = true scale).
    pub magnify: f64,
    /// Only this part of the plane is shown (a close-up); `None`: everything.
    pub window: Option<Bounds>,
}

impl View {
    pub fn new(title: impl Into<String>, shapes: Vec<Shape>) -> Self {
        View {
            title: title.into(),
            shapes,
            magnify: 1.0,
            window: None,
        }
    }

    /// A close-up: `window` drawn at `magnify` times the strip's scale.
    pub fn close_up(mut self, window: Bounds, magnify: f64) -> Self {
        self.window = Some(window);
        self.magnify = magnify;
        self
    }

    fn bounds(&self) -> Bounds {
        if let Some(w) = self.window {
            return w;
        }
        let mut b = Bounds::empty();
        for s in &self.shapes {
            for p in s.points() {
                b.add(p);
            }
        }
        b
    }
}

/// One instant: its caption (e.g. "t = 0.40 s"), an alert that marks it red (the failure and
/// the rule that fired), short notes under it, and its views.
#[derive(Clone, Debug, PartialEq)]
pub struct Snapshot {
    pub caption: String,
    pub alert: Option<String>,
    pub notes: Vec<String>,
    /// Draw the notes in red: they report a threshold crossed (a lifted edge).
    pub warn: bool,
    pub views: Vec<View>,
}

/// Layout of a strip.
#[derive(Clone, Debug)]
pub struct StripStyle {
    /// Height (px) of the tallest true-scale row; fixes the one scale of the strip.
    pub row_height_px: f64,
    /// Snapshots per band before the strip wraps onto a new band.
    pub columns: usize,
}

impl Default for StripStyle {
    fn default() -> Self {
        StripStyle {
            row_height_px: 300.0,
            columns: 9,
        }
    }
}

const PAD_M: f64 = 0.04;
const LEFT_PX: f64 = 110.0;
const TITLE_PX: f64 = 40.0;
const CAPTION_PX: f64 = 34.0;
const NOTE_PX: f64 = 15.0;
const GAP_PX: f64 = 8.0;

/// The map from a row's plane (m) to the page (px): `px = origin + scale * (p - min)`, with `y`
/// flipped. One `scale` for both axes: equal axes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PageMap {
    pub scale: f64,
    pub min: P2,
    pub max_up: f64,
    pub origin: P2,
}

impl PageMap {
    pub fn px(&self, p: P2) -> P2 {
        [
            self.origin[0] + self.scale * (p[0] - self.min[0]),
            self.origin[1] + self.scale * (self.max_up - p[1]),
        ]
    }
}

/// A strip rendered: the SVG text and, per snapshot and view, the map it was drawn with (so a
/// test can check what was drawn against the geometry it came from).
pub struct Strip {
    pub svg: String,
    pub maps: Vec<Vec<PageMap>>,
}

/// Lays out `snaps` (every one with the same views) at one scale and returns the SVG.
pub fn strip(title: &str, subtitle: &str, snaps: &[Snapshot], style: &StripStyle) -> Strip {
    let nviews = snaps.first().map_or(0, |s| s.views.len());
    // One box per row, over every snapshot, padded: a fixed frame for the whole strip.
    let rows: Vec<Bounds> = (0..nviews)
        .map(|r| {
            let mut b = snaps
                .iter()
                .filter_map(|s| s.views.get(r))
                .map(View::bounds)
                .fold(Bounds::empty(), |acc, b| acc.union(&b));
            if b.is_empty() {
                b = Bounds {
                    min: [0.0, 0.0],
                    max: [1.0, 1.0],
                };
            }
            let pad = if snaps[0].views[r].window.is_some() {
                0.0
            } else {
                PAD_M
            };
            Bounds {
                min: [b.min[0] - pad, b.min[1] - pad],
                max: [b.max[0] + pad, b.max[1] + pad],
            }
        })
        .collect();
    let magnify: Vec<f64> = (0..nviews).map(|r| snaps[0].views[r].magnify).collect();
    let tallest = rows
        .iter()
        .zip(&magnify)
        .filter(|(_, m)| **m == 1.0)
        .map(|(b, _)| b.size()[1])
        .fold(0.0, f64::max);
    let scale = if tallest > 0.0 {
        style.row_height_px / tallest
    } else {
        style.row_height_px
    };
    let cell_w = rows
        .iter()
        .zip(&magnify)
        .map(|(b, m)| b.size()[0] * scale * m)
        .fold(120.0, f64::max);
    let row_h: Vec<f64> = rows
        .iter()
        .zip(&magnify)
        .map(|(b, m)| b.size()[1] * scale * m)
        .collect();
    // Notes wrapped to the cell (about 6.8 px per character at 12 px), so that a long one
    // never runs into the next snapshot.
    let note_chars = ((cell_w - 8.0) / 6.8) as usize;
    let wrapped: Vec<Vec<String>> = snaps
        .iter()
        .map(|s| s.notes.iter().flat_map(|n| wrap(n, note_chars)).collect())
        .collect();
    let notes = wrapped.iter().map(Vec::len).max().unwrap_or(0);
    let alerts: Vec<Vec<String>> = snaps
        .iter()
        .map(|s| {
            s.alert
                .as_deref()
                .map_or(Vec::new(), |a| wrap(a, note_chars))
        })
        .collect();
    let caption_h = CAPTION_PX
        + NOTE_PX
            * alerts
                .iter()
                .map(Vec::len)
                .max()
                .unwrap_or(0)
                .saturating_sub(1) as f64;
    let band_h = caption_h + row_h.iter().map(|h| h + GAP_PX).sum::<f64>() + notes as f64 * NOTE_PX;
    let columns = style.columns.max(1);
    let bands = snaps.len().div_ceil(columns).max(1);
    // A scale bar: what 0.5 m is on the page at true scale.
    let bar = if magnify.iter().any(|&m| m != 1.0) {
        "0.5 m (close-ups magnified as their titles say)"
    } else {
        "0.5 m"
    };
    // Wide enough for the title and the scale bar's label too (about 8.5 px per character at
    // 16 px bold, 6.8 at 12 px).
    let width = (LEFT_PX + columns.min(snaps.len().max(1)) as f64 * (cell_w + GAP_PX) + GAP_PX)
        .max(20.0 + 8.5 * title.chars().count() as f64)
        .max(LEFT_PX + 0.5 * scale + 16.0 + 6.8 * bar.chars().count() as f64);
    let sub_lines = wrap(subtitle, ((width - 20.0) / 6.5) as usize).len().max(1);
    let top = TITLE_PX + 15.0 * (sub_lines - 1) as f64;
    let height = top + bands as f64 * (band_h + GAP_PX) + 20.0;
    let mut svg = String::new();
    let _ = write!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0}" height="{height:.0}" viewBox="0 0 {width:.0} {height:.0}" font-family="sans-serif">"#
    );
    let _ = write!(
        svg,
        r##"<rect width="100%" height="100%" fill="white"/><text x="10" y="20" font-size="16" font-weight="bold">{}</text>"##,
        esc(title)
    );
    for (i, line) in wrap(subtitle, ((width - 20.0) / 6.5) as usize)
        .iter()
        .enumerate()
    {
        let _ = write!(
            svg,
            r##"<text x="10" y="{}" font-size="12" fill="#444">{}</text>"##,
            36 + 15 * i,
            esc(line)
        );
    }
    let mut maps = Vec::with_capacity(snaps.len());
    for (i, snap) in snaps.iter().enumerate() {
        let (band, col) = (i / columns, i % columns);
        let x0 = LEFT_PX + col as f64 * (cell_w + GAP_PX);
        let y0 = top + band as f64 * (band_h + GAP_PX);
        let red = snap.alert.is_some();
        let _ = write!(
            svg,
            r##"<rect x="{x0:.1}" y="{y0:.1}" width="{cell_w:.1}" height="{band_h:.1}" fill="{}" stroke="{}" stroke-width="{}"/>"##,
            if red { "#fff0f0" } else { "none" },
            if red { "#d62728" } else { "#cccccc" },
            if red { 3 } else { 1 }
        );
        let _ = write!(
            svg,
            r#"<text x="{:.1}" y="{:.1}" font-size="13" font-weight="bold" fill="{}">{}</text>"#,
            x0 + 4.0,
            y0 + 14.0,
            if red { "#d62728" } else { "black" },
            esc(&snap.caption)
        );
        for (l, line) in alerts[i].iter().enumerate() {
            let _ = write!(
                svg,
                r##"<text x="{:.1}" y="{:.1}" font-size="12" fill="#d62728">{}</text>"##,
                x0 + 4.0,
                y0 + 28.0 + NOTE_PX * l as f64,
                esc(line)
            );
        }
        let mut y = y0 + caption_h;
        let mut snap_maps = Vec::with_capacity(nviews);
        for (r, view) in snap.views.iter().enumerate().take(nviews) {
            let b = rows[r];
            let s = scale * magnify[r];
            let map = PageMap {
                scale: s,
                min: b.min,
                max_up: b.max[1],
                origin: [x0 + (cell_w - b.size()[0] * s) / 2.0, y],
            };
            if col == 0 {
                let _ = write!(
                    svg,
                    r##"<text x="8" y="{:.1}" font-size="12" fill="#333">{}</text>"##,
                    y + row_h[r] / 2.0,
                    esc(&view.title)
                );
            }
            let clip = format!("c{i}_{r}");
            let _ = write!(
                svg,
                r#"<clipPath id="{clip}"><rect x="{x0:.1}" y="{y:.1}" width="{cell_w:.1}" height="{:.1}"/></clipPath><g clip-path="url(#{clip})">"#,
                row_h[r]
            );
            for shape in &view.shapes {
                draw(&mut svg, shape, &map);
            }
            svg.push_str("</g>");
            snap_maps.push(map);
            y += row_h[r] + GAP_PX;
        }
        for note in &wrapped[i] {
            y += NOTE_PX;
            let _ = write!(
                svg,
                r##"<text x="{:.1}" y="{:.1}" font-size="12" fill="{}">{}</text>"##,
                x0 + 4.0,
                y - 4.0,
                if snap.warn { "#d62728" } else { "#333" },
                esc(note)
            );
        }
        maps.push(snap_maps);
    }
    let _ = write!(
        svg,
        r#"<line x1="{LEFT_PX:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="black" stroke-width="3"/><text x="{:.1}" y="{:.1}" font-size="12">{bar}</text>"#,
        height - 8.0,
        LEFT_PX + 0.5 * scale,
        height - 8.0,
        LEFT_PX + 0.5 * scale + 6.0,
        height - 4.0
    );
    svg.push_str("</svg>\n");
    Strip { svg, maps }
}

fn draw(svg: &mut String, shape: &Shape, map: &PageMap) {
    match shape {
        Shape::Segment { a, b, ink } => {
            let (c, w) = ink.stroke();
            let (a, b) = (map.px(*a), map.px(*b));
            let dash = match ink {
                Ink::ComProjection => r#" stroke-dasharray="4 3""#,
                Ink::Threshold => r#" stroke-dasharray="2 2""#,
                _ => "",
            };
            let _ = write!(
                svg,
                r#"<line x1="{:.3}" y1="{:.3}" x2="{:.3}" y2="{:.3}" stroke="{c}" stroke-width="{w}" stroke-linecap="round"{dash}/>"#,
                a[0], a[1], b[0], b[1]
            );
        }
        Shape::Dot { at, ink } => {
            let (c, w) = ink.stroke();
            let p = map.px(*at);
            let (r, fill) = match ink {
                Ink::Lifted => (4.0, "white"),
                Ink::Com => (5.0, "white"),
                Ink::Joint => (2.5, c),
                _ => (3.0, c),
            };
            let _ = write!(
                svg,
                r#"<circle cx="{:.3}" cy="{:.3}" r="{r}" fill="{fill}" stroke="{c}" stroke-width="{w}"/>"#,
                p[0], p[1]
            );
        }
        Shape::Polygon { points, ink } => {
            let (c, w) = ink.stroke();
            let pts: Vec<String> = points
                .iter()
                .map(|p| {
                    let q = map.px(*p);
                    format!("{:.3},{:.3}", q[0], q[1])
                })
                .collect();
            let _ = write!(
                svg,
                r#"<polygon points="{}" fill="{c}" fill-opacity="0.25" stroke="{c}" stroke-width="{w}" stroke-linejoin="round"/>"#,
                pts.join(" ")
            );
        }
        Shape::Arrow { from, to, ink } => {
            let (c, w) = ink.stroke();
            let (a, b) = (map.px(*from), map.px(*to));
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let len = (dx * dx + dy * dy).sqrt();
            if len < 0.5 {
                return;
            }
            let (ux, uy) = (dx / len, dy / len);
            let head = 6.0f64.min(len / 2.0);
            let l = [b[0] - head * (ux - 0.5 * uy), b[1] - head * (uy + 0.5 * ux)];
            let r = [b[0] - head * (ux + 0.5 * uy), b[1] - head * (uy - 0.5 * ux)];
            let _ = write!(
                svg,
                r#"<line x1="{:.3}" y1="{:.3}" x2="{:.3}" y2="{:.3}" stroke="{c}" stroke-width="{w}"/><polygon points="{:.3},{:.3} {:.3},{:.3} {:.3},{:.3}" fill="{c}"/>"#,
                a[0], a[1], b[0], b[1], b[0], b[1], l[0], l[1], r[0], r[1]
            );
        }
    }
}

/// Trace samples at every multiple of `interval` (the first sample at or after it), the last
/// sample (where a failed run was stopped), and the failure's sample (the first at or after
/// the failure time): `(sample, is_failure)`, in time order.
pub fn snapshot_samples(t: &[f64], interval: f64, failure: Option<f64>) -> Vec<(usize, bool)> {
    let mut out: Vec<(usize, bool)> = Vec::new();
    let Some(&last) = t.last() else {
        return out;
    };
    let first_at = |at: f64| t.iter().position(|&s| s >= at - 1e-9);
    let mut k = 0usize;
    loop {
        let at = t[0] + k as f64 * interval;
        if at > last + 1e-9 {
            break;
        }
        if let Some(i) = first_at(at)
            && out.last().is_none_or(|l| l.0 != i)
        {
            out.push((i, false));
        }
        k += 1;
    }
    if out.last().is_some_and(|l| l.0 + 1 != t.len()) {
        out.push((t.len() - 1, false));
    }
    if let Some(tf) = failure {
        let i = first_at(tf).unwrap_or(t.len() - 1);
        match out.iter_mut().find(|s| s.0 == i) {
            Some(s) => s.1 = true,
            None => out.push((i, true)),
        }
        out.sort();
    }
    out
}

/// Greedy word wrap at `width` characters.
fn wrap(s: &str, width: usize) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    for word in s.split_whitespace() {
        match lines.last_mut() {
            Some(l) if l.len() + 1 + word.len() <= width.max(20) => {
                l.push(' ');
                l.push_str(word);
            }
            _ => lines.push(word.to_string()),
        }
    }
    lines
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(x: f64, side: f64) -> View {
        View::new(
            "side",
            vec![Shape::Polygon {
                points: vec![[x, 0.0], [x + side, 0.0], [x + side, side], [x, side]],
                ink: Ink::Sole,
            }],
        )
    }

    fn polygons(svg: &str) -> Vec<Vec<P2>> {
        svg.split("<polygon points=\"")
            .skip(1)
            .map(|rest| {
                rest.split('"')
                    .next()
                    .unwrap()
                    .split(' ')
                    .map(|xy| {
                        let (x, y) = xy.split_once(',').unwrap();
                        [x.parse().unwrap(), y.parse().unwrap()]
                    })
                    .collect()
            })
            .collect()
    }

    #[test]
    fn a_square_stays_square_and_one_scale_holds_across_the_strip() {
        let snaps: Vec<Snapshot> = [(0.0, 1.0), (3.0, 0.5)]
            .iter()
            .map(|&(x, side)| Snapshot {
                caption: format!("x = {x}"),
                alert: None,
                notes: vec![],
                warn: false,
                views: vec![square(x, side)],
            })
            .collect();
        let s = strip("t", "", &snaps, &StripStyle::default());
        let drawn = polygons(&s.svg);
        assert_eq!(drawn.len(), 2);
        let w = |p: &Vec<P2>| (p[1][0] - p[0][0], p[3][1] - p[0][1]);
        let (w0, h0) = w(&drawn[0]);
        let (w1, h1) = w(&drawn[1]);
        // Equal axes (y flipped on the page) and one scale: the half-size square is half as big.
        assert!((w0 + h0).abs() < 2e-3, "{w0} {h0}");
        assert!((w1 + h1).abs() < 2e-3, "{w1} {h1}");
        assert!((w1 / w0 - 0.5).abs() < 1e-4, "{w0} {w1}");
        // What was drawn is the map of the geometry.
        let p = s.maps[1][0].px([3.5, 0.5]);
        assert!((drawn[1][2][0] - p[0]).abs() < 1e-3 && (drawn[1][2][1] - p[1]).abs() < 1e-3);
    }

    #[test]
    fn an_alert_frames_the_snapshot_in_red_and_names_the_rule() {
        let snap = Snapshot {
            caption: "t = 0.52 s".into(),
            alert: Some("failure: heel edge lifted 5.0 mm".into()),
            notes: vec!["max lift 5.0 mm".into()],
            warn: true,
            views: vec![square(0.0, 1.0)],
        };
        let s = strip("t", "", &[snap], &StripStyle::default());
        assert!(s.svg.contains("stroke=\"#d62728\" stroke-width=\"3\""));
        assert!(s.svg.contains("heel edge lifted 5.0 mm"));
    }

    #[test]
    fn a_close_up_is_magnified_with_equal_axes() {
        let snap = Snapshot {
            caption: "c".into(),
            alert: None,
            notes: vec![],
            warn: false,
            views: vec![
                square(0.0, 1.0),
                square(0.0, 0.1).close_up(
                    Bounds {
                        min: [-0.05, -0.05],
                        max: [0.15, 0.15],
                    },
                    4.0,
                ),
            ],
        };
        let s = strip("t", "", &[snap], &StripStyle::default());
        let m = &s.maps[0];
        assert!((m[1].scale / m[0].scale - 4.0).abs() < 1e-12);
    }
    #[test]
    fn snapshots_fall_on_the_interval_and_the_failure_is_added_in_order() {
        let t: Vec<f64> = (0..=100).map(|k| k as f64 * 0.01).collect();
        let s = snapshot_samples(&t, 0.2, Some(0.537));
        let times: Vec<(f64, bool)> = s.iter().map(|&(k, f)| (t[k], f)).collect();
        let want = [
            (0.0, false),
            (0.2, false),
            (0.4, false),
            (0.54, true),
            (0.6, false),
            (0.8, false),
            (1.0, false),
        ];
        let end = snapshot_samples(&t[..96], 0.2, None);
        assert_eq!(end.last().unwrap().0, 95, "the last sample ends the strip");
        assert_eq!(times.len(), want.len(), "{times:?}");
        for (a, b) in times.iter().zip(want) {
            assert!((a.0 - b.0).abs() < 1e-12 && a.1 == b.1, "{times:?}");
        }
        // A failure on an interval instant marks that snapshot, no duplicate.
        let s = snapshot_samples(&t, 0.2, Some(0.4));
        assert_eq!(s.iter().filter(|x| x.1).count(), 1);
        assert_eq!(s.len(), 6);
        assert!(snapshot_samples(&[], 0.2, None).is_empty());
    }
}
