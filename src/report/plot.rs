//! SVG figures with plotters: line, dashed and marker series, log and symmetric-log axes,
//! reference lines and bands (ours grey, the paper's black), point marks and multi-panel grids.
//!
//! Axes are always drawn in linear coordinates; log and symlog scales transform the data. Ticks,
//! grid, axis labels, reference-line labels and the legend are laid out here in pixels rather
//! than by plotters, because their placement depends on the data: the legend goes in a corner no
//! data point or label reaches (else outside the plot), labels of nearby lines are stacked, log
//! axes are ticked at decades and linear ticks never print rounding noise.

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use serde::Serialize;

/// How an axis maps values to the page.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum Scale {
    Linear,
    /// Base-10 logarithm; non-positive values are not drawn.
    Log10,
    /// `sign(v) log10(1 + |v| / linthresh)`: linear near zero, logarithmic beyond `linthresh`.
    SymLog {
        linthresh: f64,
    },
}

impl Scale {
    fn forward(self, v: f64) -> Option<f64> {
        if !v.is_finite() {
            return None;
        }
        match self {
            Scale::Linear => Some(v),
            Scale::Log10 => (v > 0.0).then(|| v.log10()),
            Scale::SymLog { linthresh } => Some(v.signum() * (1.0 + v.abs() / linthresh).log10()),
        }
    }

    fn inverse(self, t: f64) -> f64 {
        match self {
            Scale::Linear => t,
            Scale::Log10 => 10f64.powf(t),
            Scale::SymLog { linthresh } => t.signum() * (10f64.powf(t.abs()) - 1.0) * linthresh,
        }
    }

    /// A symlog scale whose linear band lies a decade below the smallest non-zero magnitude of
    /// `values`, so that every one of them is drawn on the logarithmic part, apart from zero and
    /// from each other (a band above them would squash them all onto 0).
    pub fn symlog_below(values: impl IntoIterator<Item = f64>) -> Scale {
        let smallest = values
            .into_iter()
            .filter(|v| v.is_finite() && *v != 0.0)
            .map(f64::abs)
            .fold(f64::INFINITY, f64::min);
        let linthresh = if smallest.is_finite() {
            10f64.powf(smallest.log10().floor() - 1.0)
        } else {
            1.0
        };
        Scale::SymLog { linthresh }
    }
}

/// `v` with at most `sig` significant digits, in plain notation from 1e-3 to 1e5.
fn format_sig(v: f64, sig: i32) -> String {
    if v == 0.0 || !v.is_finite() {
        return if v == 0.0 { "0".into() } else { format!("{v}") };
    }
    let e = v.abs().log10().floor() as i32;
    if (-3..5).contains(&e) {
        let unit = 10f64.powi(e - sig + 1);
        let r = (v / unit).round() * unit;
        let s = format!("{:.*}", (sig - 1 - e).max(0) as usize, r);
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        let s = format!("{:.*e}", (sig - 1).max(0) as usize, v);
        let (m, x) = s.split_once('e').unwrap_or((&s, "0"));
        let m = if m.contains('.') {
            m.trim_end_matches('0').trim_end_matches('.')
        } else {
            m
        };
        format!("{m}e{x}")
    }
}

/// The label of a tick at `v` on an axis spanning `span`: 0 when `v` is within 1e-12 of the
/// span of it (rounding noise, never a value meant), else at most 3 significant digits.
pub fn tick_label(v: f64, span: f64) -> String {
    if v.abs() <= 1e-12 * span.abs() {
        "0".into()
    } else {
        format_sig(v, 3)
    }
}

/// The fewest significant digits (up to 3) that print every tick exactly; `None` if 3 do not.
fn digits_for(values: &[f64], step: f64) -> Option<i32> {
    (1..=3).find(|&sig| {
        values.iter().all(|&v| {
            v.abs() <= 1e-12 * step
                || format_sig(v, sig)
                    .parse::<f64>()
                    .is_ok_and(|p| (p - v).abs() <= 1e-6 * step)
        })
    })
}

/// Tick positions (in transformed coordinates) and labels for the range `lo..hi`.
fn ticks(
    scale: Scale,
    (lo, hi): (f64, f64),
    max_ticks: usize,
    integer: bool,
) -> Vec<(f64, String)> {
    let max_ticks = max_ticks.max(2);
    // A non-finite axis (a zero on a log axis, an absurd setting such as pole_tol = 1e300)
    // gets no ticks rather than a tick loop over billions of decades.
    if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
        return Vec::new();
    }
    // f64 spans about 10^-324 .. 10^308.
    let decade = |x: f64| x.clamp(-330.0, 310.0) as i32;
    match scale {
        Scale::Linear => linear_ticks(lo, hi, max_ticks, integer),
        Scale::Log10 => {
            let decades: Vec<i32> = (decade(lo.ceil())..=decade(hi.floor())).collect();
            if decades.len() < 3 {
                // Less than two decades: 1-2-5 steps.
                let mut v = Vec::new();
                for d in decade(lo.floor())..=decade(hi.ceil()) {
                    for m in [1.0, 2.0, 5.0] {
                        let x: f64 = m * 10f64.powi(d);
                        let t = x.log10();
                        if t >= lo && t <= hi {
                            v.push((t, format_sig(x, 1)));
                        }
                    }
                }
                return v;
            }
            let stride = decades.len().div_ceil(max_ticks) as i32;
            decades
                .into_iter()
                .filter(|d| d.rem_euclid(stride) == 0)
                .map(|d| (d as f64, format_sig(10f64.powi(d), 1)))
                .collect()
        }
        Scale::SymLog { linthresh } => {
            let top = scale.inverse(lo).abs().max(scale.inverse(hi).abs());
            let m0 = decade(linthresh.log10().ceil());
            let m1 = if top > linthresh {
                decade(top.log10().floor()).max(m0)
            } else {
                m0
            };
            let per_side = (max_ticks / 2).max(1);
            let count = (m1 - m0 + 1).max(1) as usize;
            let stride = count.div_ceil(per_side) as i32;
            let mut v = vec![(0.0, "0".to_string())];
            for m in (m0..=m1).rev().filter(|m| (m1 - m).rem_euclid(stride) == 0) {
                for sign in [1.0, -1.0] {
                    let x = sign * 10f64.powi(m);
                    let t = scale.forward(x).unwrap_or(0.0);
                    if t >= lo && t <= hi {
                        v.push((t, format_sig(x, 1)));
                    }
                }
            }
            v.retain(|(t, _)| *t >= lo && *t <= hi);
            v.sort_by(|a, b| a.0.total_cmp(&b.0));
            // Outward from 0, a tick nearer its inner neighbour than most of the stride (one
            // transformed unit is a decade outside the linear band) is dropped: the first
            // decades beyond the band sit closer to 0 than the stride apart and their labels
            // would overprint 0's.
            let gap = 0.6 * stride as f64;
            let outward = |side: Vec<(f64, String)>| {
                let mut kept: Vec<(f64, String)> = Vec::new();
                // The inner neighbour: 0 when it is on the axis.
                let mut last = (lo <= 0.0 && hi >= 0.0).then_some(0.0);
                for (t, l) in side {
                    if last.is_none_or(|x: f64| (t - x).abs() >= gap) {
                        last = Some(t);
                        kept.push((t, l));
                    }
                }
                kept
            };
            let (neg, rest): (Vec<_>, Vec<_>) = v.into_iter().partition(|(t, _)| *t < 0.0);
            let (zero, pos): (Vec<_>, Vec<_>) = rest.into_iter().partition(|(t, _)| *t == 0.0);
            let mut v = outward(neg.into_iter().rev().collect());
            v.reverse();
            v.extend(zero);
            v.extend(outward(pos));
            v
        }
    }
}

fn linear_ticks(lo: f64, hi: f64, max_ticks: usize, integer: bool) -> Vec<(f64, String)> {
    let span = hi - lo;
    let raw = span / max_ticks as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let mults: &[f64] = if integer {
        &[1.0, 2.0, 5.0]
    } else {
        &[1.0, 2.0, 2.5, 5.0]
    };
    let all: Vec<f64> = [0.1 * mag, mag, 10.0 * mag, 100.0 * mag, 1000.0 * mag]
        .iter()
        .flat_map(|m| mults.iter().map(move |k| k * m))
        .filter(|s| !integer || *s >= 1.0)
        .collect();
    let count = |step: f64| (hi / step).floor() - (lo / step).ceil() + 1.0;
    let mut steps: Vec<f64> = all.iter().copied().filter(|s| *s >= raw).collect();
    // A short axis still gets two ticks, from a step finer than asked for.
    if steps.first().is_none_or(|s| count(*s) < 2.0)
        && let Some(s) = all
            .iter()
            .copied()
            .rev()
            .find(|s| *s < raw && count(*s) >= 2.0)
    {
        steps.insert(0, s);
    }
    let mut last = Vec::new();
    for step in steps {
        let values: Vec<f64> = ((lo / step).ceil() as i64..=(hi / step).floor() as i64)
            .map(|k| k as f64 * step)
            .collect();
        if let Some(sig) = digits_for(&values, step) {
            return values
                .into_iter()
                .map(|v| {
                    (
                        v,
                        if v.abs() <= 1e-12 * span {
                            "0".into()
                        } else {
                            format_sig(v, sig)
                        },
                    )
                })
                .collect();
        }
        if values.len() <= 2 {
            last = values;
            break;
        }
    }
    last.into_iter().map(|v| (v, tick_label(v, span))).collect()
}

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Style {
    Line,
    Dashed,
    Dotted,
    /// Markers only: for data whose order means nothing.
    Points,
    LinePoints,
}

/// The shape of a series' markers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Marker {
    Circle,
    Square,
    Triangle,
    Diamond,
    Cross,
    /// A hollow circle a little larger than the others: it marks a point that another series
    /// also draws (the study's own setting on a success map) without hiding that point.
    Ring,
}

/// The filled shapes, in the order a panel takes them once its colours are used up; a figure
/// that tells its series apart by shape as well as colour takes them in this order too.
pub const MARKERS: [Marker; 5] = [
    Marker::Circle,
    Marker::Square,
    Marker::Triangle,
    Marker::Diamond,
    Marker::Cross,
];

/// A named set of points in one style.
#[derive(Clone, Debug, Serialize)]
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
    pub style: Style,
    /// Index into the palette; `None` takes the series' position in its panel.
    pub color: Option<usize>,
    /// `None`: a circle, or the next shape once the palette has been used up.
    pub marker: Option<Marker>,
}

impl Series {
    pub fn new(name: impl Into<String>, points: Vec<(f64, f64)>, style: Style) -> Self {
        Series {
            name: name.into(),
            points,
            style,
            color: None,
            marker: None,
        }
    }
    pub fn line(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self::new(name, points, Style::Line)
    }
    pub fn dashed(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self::new(name, points, Style::Dashed)
    }
    pub fn points(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self::new(name, points, Style::Points)
    }
    pub fn line_points(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self::new(name, points, Style::LinePoints)
    }
    /// Fixes the palette colour, e.g. to keep one strategy one colour across panels.
    pub fn color(mut self, index: usize) -> Self {
        self.color = Some(index);
        self
    }
    /// Fixes the marker shape, e.g. to tell a second grouping apart from the colours.
    pub fn marker(mut self, m: Marker) -> Self {
        self.marker = Some(m);
        self
    }
    pub fn style(mut self, style: Style) -> Self {
        self.style = style;
        self
    }
}

/// A horizontal or vertical reference line with a label.
#[derive(Clone, Debug, Serialize)]
pub struct RefLine {
    pub value: f64,
    pub label: String,
    /// A number the paper gives (drawn black), not one of ours (grey).
    pub paper: bool,
}

/// A shaded interval across the panel, with a label.
#[derive(Clone, Debug, Serialize)]
pub struct Band {
    pub lo: f64,
    pub hi: f64,
    pub label: String,
    pub paper: bool,
}

/// A labelled point, e.g. where a run failed.
#[derive(Clone, Debug, Serialize)]
pub struct Mark {
    pub x: f64,
    pub y: f64,
    pub label: String,
}

/// One set of axes.
#[derive(Clone, Debug, Serialize)]
pub struct Panel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub x_scale: Scale,
    pub y_scale: Scale,
    pub x_range: Option<(f64, f64)>,
    pub y_range: Option<(f64, f64)>,
    pub series: Vec<Series>,
    pub hlines: Vec<RefLine>,
    pub vlines: Vec<RefLine>,
    pub vbands: Vec<Band>,
    pub hbands: Vec<Band>,
    pub marks: Vec<Mark>,
    pub legend: bool,
    pub legend_position: Corner,
    /// One data unit is as long on both axes (linear scales only).
    pub equal_aspect: bool,
    /// Ticks only at integers (for counts and orders).
    pub integer_x: bool,
    pub integer_y: bool,
}

/// Where a panel's legend sits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Corner {
    /// The corner of the plot that no data, mark or label reaches; outside the plot if none.
    Auto,
    /// Right of the plot area.
    Outside,
    UpperRight,
    UpperLeft,
    LowerRight,
    LowerLeft,
    /// Halfway up the right or left edge: often empty between a positive and a negative curve.
    CenterRight,
    CenterLeft,
}

impl Panel {
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        Panel {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            x_scale: Scale::Linear,
            y_scale: Scale::Linear,
            x_range: None,
            y_range: None,
            series: Vec::new(),
            hlines: Vec::new(),
            vlines: Vec::new(),
            vbands: Vec::new(),
            hbands: Vec::new(),
            marks: Vec::new(),
            legend: true,
            legend_position: Corner::Auto,
            equal_aspect: false,
            integer_x: false,
            integer_y: false,
        }
    }
    pub fn series(mut self, s: Series) -> Self {
        self.series.push(s);
        self
    }
    pub fn x_scale(mut self, s: Scale) -> Self {
        self.x_scale = s;
        self
    }
    pub fn y_scale(mut self, s: Scale) -> Self {
        self.y_scale = s;
        self
    }
    pub fn x_range(mut self, lo: f64, hi: f64) -> Self {
        self.x_range = Some((lo, hi));
        self
    }
    pub fn y_range(mut self, lo: f64, hi: f64) -> Self {
        self.y_range = Some((lo, hi));
        self
    }
    fn line(value: f64, label: impl Into<String>, paper: bool) -> RefLine {
        RefLine {
            value,
            label: label.into(),
            paper,
        }
    }
    pub fn hline(mut self, value: f64, label: impl Into<String>) -> Self {
        self.hlines.push(Self::line(value, label, false));
        self
    }
    pub fn vline(mut self, value: f64, label: impl Into<String>) -> Self {
        self.vlines.push(Self::line(value, label, false));
        self
    }
    /// A value the paper gives, drawn black so it reads apart from our reference lines.
    pub fn paper_hline(mut self, value: f64, label: impl Into<String>) -> Self {
        self.hlines.push(Self::line(value, label, true));
        self
    }
    pub fn paper_vline(mut self, value: f64, label: impl Into<String>) -> Self {
        self.vlines.push(Self::line(value, label, true));
        self
    }
    fn band(lo: f64, hi: f64, label: impl Into<String>, paper: bool) -> Band {
        Band {
            lo: lo.min(hi),
            hi: lo.max(hi),
            label: label.into(),
            paper,
        }
    }
    /// A shaded x interval, e.g. a push window.
    pub fn vband(mut self, lo: f64, hi: f64, label: impl Into<String>) -> Self {
        self.vbands.push(Self::band(lo, hi, label, false));
        self
    }
    /// A shaded y interval the paper gives, e.g. its range of a quantity.
    pub fn paper_hband(mut self, lo: f64, hi: f64, label: impl Into<String>) -> Self {
        self.hbands.push(Self::band(lo, hi, label, true));
        self
    }
    pub fn mark(mut self, x: f64, y: f64, label: impl Into<String>) -> Self {
        self.marks.push(Mark {
            x,
            y,
            label: label.into(),
        });
        self
    }
    /// Fixes the legend's place instead of choosing it from the data.
    pub fn legend_at(mut self, corner: Corner) -> Self {
        self.legend_position = corner;
        self
    }
    pub fn no_legend(mut self) -> Self {
        self.legend = false;
        self
    }
    pub fn equal_aspect(mut self) -> Self {
        self.equal_aspect = true;
        self
    }
    pub fn integer_x(mut self) -> Self {
        self.integer_x = true;
        self
    }
    pub fn integer_y(mut self) -> Self {
        self.integer_y = true;
        self
    }

    /// Data range in transformed coordinates, padded by 5 %.
    fn range(&self, axis: usize) -> (f64, f64) {
        let (scale, fixed, refs, bands) = if axis == 0 {
            (self.x_scale, self.x_range, &self.vlines, &self.vbands)
        } else {
            (self.y_scale, self.y_range, &self.hlines, &self.hbands)
        };
        if let Some((lo, hi)) = fixed
            && let (Some(a), Some(b)) = (scale.forward(lo), scale.forward(hi))
            && b > a
        {
            return (a, b);
        }
        let values = self
            .series
            .iter()
            .flat_map(|s| {
                s.points
                    .iter()
                    .map(move |p| if axis == 0 { p.0 } else { p.1 })
            })
            .chain(refs.iter().map(|r| r.value))
            // The paper's bands must show whole; ours (a motion's window) are clipped to the
            // data, so a window longer than a short run does not squash it.
            .chain(bands.iter().filter(|b| b.paper).flat_map(|b| [b.lo, b.hi]))
            .chain(self.marks.iter().map(|m| if axis == 0 { m.x } else { m.y }))
            .filter_map(|v| scale.forward(v));
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for v in values {
            lo = lo.min(v);
            hi = hi.max(v);
        }
        if !lo.is_finite() {
            return (0.0, 1.0);
        }
        if hi - lo < 1e-12 * (1.0 + lo.abs()) {
            let d = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
            return (lo - d, hi + d);
        }
        let pad = 0.05 * (hi - lo);
        (lo - pad, hi + pad)
    }

    /// Every point of every series and mark in pixels, lines sampled every 3 px between their
    /// points, for finding the empty parts of the plot.
    fn drawn_points(&self, frame: &Frame) -> Vec<(f64, f64)> {
        let mut v = Vec::new();
        for s in &self.series {
            let px: Vec<(f64, f64)> = s
                .points
                .iter()
                .filter_map(|&(x, y)| {
                    Some(frame.px((self.x_scale.forward(x)?, self.y_scale.forward(y)?)))
                })
                .collect();
            v.extend(&px);
            if s.style != Style::Points {
                for w in px.windows(2) {
                    let (a, b) = (w[0], w[1]);
                    let n = ((b.0 - a.0).hypot(b.1 - a.1) / 3.0).ceil().min(2000.0) as usize;
                    for k in 1..n {
                        let f = k as f64 / n as f64;
                        v.push((a.0 + f * (b.0 - a.0), a.1 + f * (b.1 - a.1)));
                    }
                }
            }
        }
        for m in &self.marks {
            if let (Some(x), Some(y)) = (self.x_scale.forward(m.x), self.y_scale.forward(m.y)) {
                v.push(frame.px((x, y)));
            }
        }
        v
    }

    fn legend_entries(&self) -> Vec<Entry> {
        self.series
            .iter()
            .enumerate()
            .filter(|(_, s)| !s.name.is_empty())
            .map(|(i, s)| Entry {
                name: s.name.clone(),
                style: s.style,
                color: s.color.unwrap_or(i),
                marker: marker_of(s, i),
            })
            .collect()
    }
}

fn marker_of(s: &Series, i: usize) -> Marker {
    s.marker
        .unwrap_or(MARKERS[(s.color.unwrap_or(i) / PALETTE.len()) % MARKERS.len()])
}

/// A figure: one or more panels on a grid.
#[derive(Clone, Debug, Serialize)]
pub struct Figure {
    pub title: String,
    pub panels: Vec<Panel>,
    pub cols: usize,
    pub width: u32,
    pub height: u32,
}

impl From<Panel> for Figure {
    fn from(p: Panel) -> Self {
        Figure::single(p)
    }
}

/// Okabe & Ito (2008): told apart by readers with any common colour-vision deficiency. Past
/// eight series the colours repeat with the next marker shape.
const PALETTE: [(u8, u8, u8); 8] = [
    (0, 114, 178),
    (230, 159, 0),
    (0, 158, 115),
    (213, 94, 0),
    (204, 121, 167),
    (86, 180, 233),
    (0, 0, 0),
    (240, 228, 66),
];

fn palette(i: usize) -> RGBColor {
    let (r, g, b) = PALETTE[i % PALETTE.len()];
    RGBColor(r, g, b)
}

/// Font sizes as passed to plotters, whose SVG backend writes 0.806 of them: 15 is 12.1 px.
const TICK_FONT: u32 = 15;
const DESC_FONT: u32 = 16;
const TITLE_FONT: u32 = 18;
/// Width of one character at `TICK_FONT`, for laying out labels before they are drawn.
const CHAR_W: f64 = 7.2;
const ROW_H: f64 = 18.0;
const GREY: RGBColor = RGBColor(110, 110, 110);
const GRID: RGBColor = RGBColor(228, 228, 228);

impl Figure {
    pub fn single(panel: Panel) -> Self {
        Figure {
            title: String::new(),
            panels: vec![panel],
            cols: 1,
            width: 800,
            height: 560,
        }
    }

    /// Panels laid out row by row on `cols` columns.
    pub fn grid(title: impl Into<String>, cols: usize, panels: Vec<Panel>) -> Self {
        let cols = cols.max(1).min(panels.len().max(1));
        let rows = panels.len().div_ceil(cols).max(1);
        Figure {
            title: title.into(),
            panels,
            cols,
            width: 560 * cols as u32,
            height: 420 * rows as u32 + 40,
        }
    }

    pub fn size(mut self, width: u32, height: u32) -> Self {
        self.width = width;
        self.height = height;
        self
    }

    /// Renders the figure as an SVG document.
    pub fn to_svg(&self) -> anyhow::Result<String> {
        let mut out = String::new();
        {
            let root =
                SVGBackend::with_string(&mut out, (self.width, self.height)).into_drawing_area();
            root.fill(&WHITE).map_err(plot_err)?;
            let area = if self.title.is_empty() {
                root.clone()
            } else {
                root.titled(
                    &self.title,
                    ("sans-serif", fit_font(&self.title, self.width, 24)),
                )
                .map_err(plot_err)?
            };
            let rows = self.panels.len().div_ceil(self.cols).max(1);
            let cells = area.split_evenly((rows, self.cols));
            for (panel, cell) in self.panels.iter().zip(cells.iter()) {
                draw_panel(panel, cell)?;
            }
            root.present().map_err(plot_err)?;
        }
        Ok(out)
    }
}

/// The font size (as passed to plotters) at which `title` fits `width` pixels: `max`, or smaller
/// down to the tick font, so that a long title is not cut at the canvas' edges.
fn fit_font(title: &str, width: u32, max: u32) -> u32 {
    // A character is about 0.6 em wide, and plotters writes 0.806 of the size it is given.
    let per_size = title.chars().count().max(1) as f64 * 0.6 * 0.806;
    ((width as f64 - 16.0) / per_size)
        .floor()
        .clamp(TICK_FONT as f64, max as f64) as u32
}

fn plot_err<E: std::fmt::Debug>(e: E) -> anyhow::Error {
    anyhow::anyhow!("drawing a figure failed: {e:?}")
}

/// The plot area of a panel in pixels of its cell, and the transformed ranges it shows.
#[derive(Clone, Copy, Debug)]
struct Frame {
    l: f64,
    t: f64,
    r: f64,
    b: f64,
    x: (f64, f64),
    y: (f64, f64),
}

impl Frame {
    fn px(&self, (tx, ty): (f64, f64)) -> (f64, f64) {
        (
            self.l + (tx - self.x.0) / (self.x.1 - self.x.0) * (self.r - self.l),
            self.b - (ty - self.y.0) / (self.y.1 - self.y.0) * (self.b - self.t),
        )
    }
}

/// The transformed x and y ranges a panel shows.
type Ranges = ((f64, f64), (f64, f64));

/// An axis-aligned box in pixels: (x0, y0, x1, y1).
type Rect = (f64, f64, f64, f64);

fn overlaps(a: Rect, b: Rect) -> bool {
    a.0 < b.2 && b.0 < a.2 && a.1 < b.3 && b.1 < a.3
}

fn text_w(s: &str) -> f64 {
    s.chars().count() as f64 * CHAR_W
}

/// One legend row.
struct Entry {
    name: String,
    style: Style,
    color: usize,
    marker: Marker,
}

fn legend_size(entries: &[Entry]) -> (f64, f64) {
    let w = entries.iter().map(|e| text_w(&e.name)).fold(0.0, f64::max) + 44.0;
    (w, entries.len() as f64 * ROW_H + 8.0)
}

/// Where each corner would put a legend of size `(w, h)`.
fn corner_rect(c: Corner, f: &Frame, (w, h): (f64, f64)) -> Rect {
    let mid = 0.5 * (f.t + f.b - h);
    let (x0, y0) = match c {
        Corner::CenterRight => (f.r - 6.0 - w, mid),
        Corner::CenterLeft => (f.l + 6.0, mid),
        Corner::UpperLeft => (f.l + 6.0, f.t + 6.0),
        Corner::LowerLeft => (f.l + 6.0, f.b - 6.0 - h),
        Corner::LowerRight => (f.r - 6.0 - w, f.b - 6.0 - h),
        Corner::UpperRight | Corner::Auto => (f.r - 6.0 - w, f.t + 6.0),
        Corner::Outside => (f.r + 10.0, f.t),
    };
    (x0, y0, x0 + w, y0 + h)
}

/// The corner whose legend box holds no drawn point and overlaps no label; `Outside` if every
/// corner is taken or the legend is taller than the plot.
fn choose_corner(points: &[(f64, f64)], labels: &[Rect], f: &Frame, size: (f64, f64)) -> Corner {
    if size.1 > f.b - f.t - 12.0 || size.0 > f.r - f.l - 12.0 {
        return Corner::Outside;
    }
    let corners = [
        Corner::UpperRight,
        Corner::UpperLeft,
        Corner::LowerRight,
        Corner::LowerLeft,
        Corner::CenterRight,
        Corner::CenterLeft,
    ];
    corners
        .into_iter()
        .find(|&c| {
            let r = corner_rect(c, f, size);
            let grown = (r.0 - 3.0, r.1 - 3.0, r.2 + 3.0, r.3 + 3.0);
            !points
                .iter()
                .any(|p| p.0 >= grown.0 && p.0 <= grown.2 && p.1 >= grown.1 && p.1 <= grown.3)
                && !labels.iter().any(|l| overlaps(*l, r))
        })
        .unwrap_or(Corner::Outside)
}

/// A reference line's or band's label placed in pixels.
struct Placed {
    text: String,
    at: (f64, f64),
    rect: Rect,
    paper: bool,
}

/// Labels of vertical lines and bands stacked in rows so that none overlaps another, under the
/// top of the plot or over its bottom, whichever covers fewer data points; labels of horizontal
/// ones just above their line, moved right past any label they would cover; labels of point
/// marks beside their mark, inside the plot and clear of the other labels.
fn place_labels(panel: &Panel, f: &Frame) -> Vec<Placed> {
    let mut vert: Vec<(f64, &str, bool)> = panel
        .vlines
        .iter()
        .filter_map(|r| {
            Some((
                f.px((panel.x_scale.forward(r.value)?, f.y.0)).0,
                r.label.as_str(),
                r.paper,
            ))
        })
        .chain(panel.vbands.iter().filter_map(|b| {
            let (lo, hi) = (panel.x_scale.forward(b.lo)?, panel.x_scale.forward(b.hi)?);
            (lo.max(f.x.0) < hi.min(f.x.1))
                .then(|| (f.px((lo.max(f.x.0), f.y.0)).0, b.label.as_str(), b.paper))
        }))
        .filter(|(_, l, _)| !l.is_empty())
        .collect();
    vert.sort_by(|a, b| a.0.total_cmp(&b.0));
    let stack = |from_top: bool| -> Vec<Placed> {
        let mut placed: Vec<Placed> = Vec::new();
        for &(x, text, paper) in &vert {
            let w = text_w(text);
            let x0 = if x + 3.0 + w <= f.r {
                x + 3.0
            } else {
                (x - 3.0 - w).max(f.l)
            };
            let mut row = 0.0;
            loop {
                let y0 = if from_top {
                    f.t + 3.0 + row * (ROW_H - 2.0)
                } else {
                    f.b - ROW_H - row * (ROW_H - 2.0)
                };
                let rect = (x0, y0, x0 + w, y0 + ROW_H - 3.0);
                if !placed.iter().any(|p| overlaps(p.rect, rect)) || row > 20.0 {
                    placed.push(Placed {
                        text: text.to_string(),
                        at: (x0, y0),
                        rect,
                        paper,
                    });
                    break;
                }
                row += 1.0;
            }
        }
        placed
    };
    let points = panel.drawn_points(f);
    let covered = |placed: &[Placed]| {
        points
            .iter()
            .filter(|p| {
                placed.iter().any(|l| {
                    p.0 >= l.rect.0 && p.0 <= l.rect.2 && p.1 >= l.rect.1 && p.1 <= l.rect.3
                })
            })
            .count()
    };
    let (top, bottom) = (stack(true), stack(false));
    // Ties go to the top, where readers look for them.
    let mut placed = if covered(&bottom) < covered(&top) {
        bottom
    } else {
        top
    };
    let horiz = panel
        .hlines
        .iter()
        .filter_map(|r| {
            Some((
                f.px((f.x.0, panel.y_scale.forward(r.value)?)).1,
                r.label.as_str(),
                r.paper,
            ))
        })
        .chain(panel.hbands.iter().filter_map(|b| {
            Some((
                f.px((f.x.0, panel.y_scale.forward(b.hi)?)).1,
                b.label.as_str(),
                b.paper,
            ))
        }))
        .filter(|(_, l, _)| !l.is_empty());
    for (y, text, paper) in horiz {
        let w = text_w(text);
        let y0 = (y - ROW_H + 2.0).max(f.t);
        let mut x0 = f.l + 4.0;
        while let Some(p) = placed
            .iter()
            .find(|p| overlaps(p.rect, (x0, y0, x0 + w, y0 + ROW_H - 3.0)))
        {
            x0 = p.rect.2 + 8.0;
        }
        placed.push(Placed {
            text: text.to_string(),
            at: (x0, y0),
            rect: (x0, y0, x0 + w, y0 + ROW_H - 3.0),
            paper,
        });
    }
    for m in &panel.marks {
        let (Some(x), Some(y)) = (panel.x_scale.forward(m.x), panel.y_scale.forward(m.y)) else {
            continue;
        };
        if m.label.is_empty() {
            continue;
        }
        let (cx, cy) = f.px((x, y));
        let (w, h) = (text_w(&m.label), ROW_H - 3.0);
        // Above right, above left, below right or below left of the cross, or moved a few rows
        // further away: inside the plot before all, then over no other label, then near and
        // over few data points (a row further counts as 20 points covered, about 60 px of line:
        // a label far from its mark no longer reads as its label).
        let candidates = (0..8).flat_map(|k| {
            let d = 9.0 + k as f64 * (ROW_H - 2.0);
            [
                (cx + 9.0, cy - d - h),
                (cx - 9.0 - w, cy - d - h),
                (cx + 9.0, cy + d),
                (cx - 9.0 - w, cy + d),
            ]
            .map(|(x0, y0)| (k, (x0, y0, x0 + w, y0 + h)))
        });
        let cost = |(k, r): &(usize, Rect)| {
            let outside = !(r.0 >= f.l && r.2 <= f.r && r.1 >= f.t && r.3 <= f.b);
            let on_label = placed.iter().any(|p| overlaps(p.rect, *r));
            let on_data = points
                .iter()
                .filter(|p| p.0 >= r.0 && p.0 <= r.2 && p.1 >= r.1 && p.1 <= r.3)
                .count();
            (outside, on_label, on_data + 20 * k)
        };
        let rect = candidates
            .min_by_key(cost)
            .map_or((cx + 9.0, cy - 9.0 - h, cx + 9.0 + w, cy - 9.0), |c| c.1);
        placed.push(Placed {
            text: m.label.clone(),
            at: (rect.0, rect.1),
            rect,
            paper: true,
        });
    }
    placed
}

type Cell<'a> = DrawingArea<SVGBackend<'a>, plotters::coord::Shift>;

/// The drawing surface of one panel, in transformed coordinates.
type Chart<'a, 'b> = ChartContext<
    'a,
    SVGBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

fn build_chart<'a, 'b>(
    panel: &Panel,
    area: &'a Cell<'b>,
    (x, y): Ranges,
    legend_w: f64,
) -> anyhow::Result<Chart<'a, 'b>> {
    ChartBuilder::on(area)
        .caption(
            &panel.title,
            (
                "sans-serif",
                fit_font(&panel.title, area.dim_in_pixel().0, TITLE_FONT),
            ),
        )
        .margin(12)
        .margin_right(12 + legend_w.ceil() as u32)
        .x_label_area_size(50)
        .y_label_area_size(86)
        .build_cartesian_2d(x.0..x.1, y.0..y.1)
        .map_err(plot_err)
}

fn frame_of(chart: &Chart<'_, '_>, area: &Cell<'_>, x: (f64, f64), y: (f64, f64)) -> Frame {
    let (xr, yr) = chart.plotting_area().get_pixel_range();
    let base = area.get_base_pixel();
    Frame {
        l: (xr.start - base.0) as f64,
        r: (xr.end - base.0) as f64,
        t: (yr.start - base.1) as f64,
        b: (yr.end - base.1) as f64,
        x,
        y,
    }
}

/// The plot area the panel would get with a legend of width `legend_w` beside it, found by
/// laying the chart out on a scratch surface.
fn probe(panel: &Panel, dim: (u32, u32), ranges: Ranges, legend_w: f64) -> anyhow::Result<Frame> {
    let mut scratch = String::new();
    let area = SVGBackend::with_string(&mut scratch, dim).into_drawing_area();
    let chart = build_chart(panel, &area, ranges, legend_w)?;
    Ok(frame_of(&chart, &area, ranges.0, ranges.1))
}

/// Widens one range so that a data unit spans as many pixels on both axes.
fn equalise(f: &Frame, (x, y): Ranges) -> Ranges {
    let ux = (x.1 - x.0) / (f.r - f.l);
    let uy = (y.1 - y.0) / (f.b - f.t);
    let grow = |(lo, hi): (f64, f64), u: f64, px: f64| {
        let c = 0.5 * (lo + hi);
        (c - 0.5 * u * px, c + 0.5 * u * px)
    };
    if ux > uy {
        (x, grow(y, ux, f.b - f.t))
    } else {
        (grow(x, uy, f.r - f.l), y)
    }
}

fn draw_panel(panel: &Panel, area: &Cell<'_>) -> anyhow::Result<()> {
    let dim = area.dim_in_pixel();
    let base = (panel.range(0), panel.range(1));
    let linear = panel.x_scale == Scale::Linear && panel.y_scale == Scale::Linear;
    let fit = |legend_w: f64| -> anyhow::Result<(Frame, Ranges)> {
        let f = probe(panel, dim, base, legend_w)?;
        if panel.equal_aspect && linear {
            let r = equalise(&f, base);
            Ok((
                Frame {
                    x: r.0,
                    y: r.1,
                    ..f
                },
                r,
            ))
        } else {
            Ok((f, base))
        }
    };
    let entries = panel.legend_entries();
    let show_legend = panel.legend && !entries.is_empty();
    let size = legend_size(&entries);
    let (mut frame, mut ranges) = fit(0.0)?;
    let mut corner = panel.legend_position;
    if show_legend && corner == Corner::Auto {
        let labels: Vec<Rect> = place_labels(panel, &frame).iter().map(|p| p.rect).collect();
        corner = choose_corner(&panel.drawn_points(&frame), &labels, &frame, size);
    }
    let legend_w = if show_legend && corner == Corner::Outside {
        size.0 + 14.0
    } else {
        0.0
    };
    if legend_w > 0.0 {
        (frame, ranges) = fit(legend_w)?;
    }
    let mut chart = build_chart(panel, area, ranges, legend_w)?;
    let f = frame_of(&chart, area, ranges.0, ranges.1);
    debug_assert!((f.l - frame.l).abs() < 1.0 && (f.b - frame.b).abs() < 1.0);
    draw_bands(&mut chart, panel, &f)?;
    let (nx, ny) = (
        ((f.r - f.l) / 80.0).floor() as usize,
        ((f.b - f.t) / 45.0).floor() as usize,
    );
    let xt = ticks(panel.x_scale, f.x, nx, panel.integer_x);
    let yt = ticks(panel.y_scale, f.y, ny, panel.integer_y);
    draw_grid(area, &f, &xt, &yt)?;
    for (i, s) in panel.series.iter().enumerate() {
        draw_series(&mut chart, area, panel, &f, i, s)?;
    }
    draw_ref_lines(&mut chart, area, panel, &f)?;
    draw_axes(area, panel, &f, &xt, &yt)?;
    if show_legend {
        draw_legend(area, &entries, corner_rect(corner, &f, size))?;
    }
    Ok(())
}

fn ipt((x, y): (f64, f64)) -> (i32, i32) {
    (x.round() as i32, y.round() as i32)
}

fn font(size: u32, color: &RGBColor) -> TextStyle<'static> {
    ("sans-serif", size).into_font().color(color)
}

fn draw_bands(chart: &mut Chart<'_, '_>, panel: &Panel, f: &Frame) -> anyhow::Result<()> {
    let fill = |paper: bool| {
        if paper {
            RGBColor(0, 0, 0).mix(0.08)
        } else {
            RGBColor(120, 120, 120).mix(0.15)
        }
    };
    for b in &panel.vbands {
        if let (Some(lo), Some(hi)) = (panel.x_scale.forward(b.lo), panel.x_scale.forward(b.hi)) {
            let (lo, hi) = (lo.max(f.x.0), hi.min(f.x.1));
            if lo >= hi {
                continue;
            }
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(lo, f.y.0), (hi, f.y.1)],
                    fill(b.paper).filled(),
                )))
                .map_err(plot_err)?;
        }
    }
    for b in &panel.hbands {
        if let (Some(lo), Some(hi)) = (panel.y_scale.forward(b.lo), panel.y_scale.forward(b.hi)) {
            let (lo, hi) = (lo.max(f.y.0), hi.min(f.y.1));
            if lo >= hi {
                continue;
            }
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(f.x.0, lo), (f.x.1, hi)],
                    fill(b.paper).filled(),
                )))
                .map_err(plot_err)?;
        }
    }
    Ok(())
}

fn draw_grid(
    area: &Cell<'_>,
    f: &Frame,
    xt: &[(f64, String)],
    yt: &[(f64, String)],
) -> anyhow::Result<()> {
    let style = GRID.stroke_width(1);
    for (t, _) in xt {
        let x = f.px((*t, f.y.0)).0;
        area.draw(&PathElement::new(vec![ipt((x, f.t)), ipt((x, f.b))], style))
            .map_err(plot_err)?;
    }
    for (t, _) in yt {
        let y = f.px((f.x.0, *t)).1;
        area.draw(&PathElement::new(vec![ipt((f.l, y)), ipt((f.r, y))], style))
            .map_err(plot_err)?;
    }
    Ok(())
}

fn draw_axes(
    area: &Cell<'_>,
    panel: &Panel,
    f: &Frame,
    xt: &[(f64, String)],
    yt: &[(f64, String)],
) -> anyhow::Result<()> {
    let black = BLACK.stroke_width(1);
    area.draw(&PathElement::new(
        vec![ipt((f.l, f.t)), ipt((f.l, f.b)), ipt((f.r, f.b))],
        black,
    ))
    .map_err(plot_err)?;
    let tick_font = font(TICK_FONT, &BLACK);
    for (t, label) in xt {
        let x = f.px((*t, f.y.0)).0;
        area.draw(&PathElement::new(
            vec![ipt((x, f.b)), ipt((x, f.b + 5.0))],
            black,
        ))
        .map_err(plot_err)?;
        area.draw(&Text::new(
            label.clone(),
            ipt((x, f.b + 8.0)),
            tick_font.pos(Pos::new(HPos::Center, VPos::Top)),
        ))
        .map_err(plot_err)?;
    }
    for (t, label) in yt {
        let y = f.px((f.x.0, *t)).1;
        area.draw(&PathElement::new(
            vec![ipt((f.l - 5.0, y)), ipt((f.l, y))],
            black,
        ))
        .map_err(plot_err)?;
        area.draw(&Text::new(
            label.clone(),
            ipt((f.l - 8.0, y)),
            tick_font.pos(Pos::new(HPos::Right, VPos::Center)),
        ))
        .map_err(plot_err)?;
    }
    let desc = font(DESC_FONT, &BLACK);
    area.draw(&Text::new(
        panel.x_label.clone(),
        ipt((0.5 * (f.l + f.r), f.b + 30.0)),
        desc.pos(Pos::new(HPos::Center, VPos::Top)),
    ))
    .map_err(plot_err)?;
    let y_label_x = f.l - 8.0 - yt.iter().map(|(_, l)| text_w(l)).fold(0.0, f64::max) - 8.0;
    area.draw(&Text::new(
        panel.y_label.clone(),
        ipt((y_label_x.max(4.0), 0.5 * (f.t + f.b))),
        desc.transform(FontTransform::Rotate270)
            .pos(Pos::new(HPos::Center, VPos::Bottom)),
    ))
    .map_err(plot_err)?;
    Ok(())
}

/// Draws one marker centred on `c` (pixels of the cell).
fn draw_marker(
    area: &Cell<'_>,
    c: (i32, i32),
    m: Marker,
    color: RGBColor,
    r: i32,
) -> anyhow::Result<()> {
    let fill = color.filled();
    let res = match m {
        Marker::Circle => area.draw(&Circle::new(c, r, fill)),
        Marker::Ring => area.draw(&Circle::new(c, r + 3, color.stroke_width(2))),
        Marker::Square => area.draw(&Rectangle::new(
            [(c.0 - r, c.1 - r), (c.0 + r, c.1 + r)],
            fill,
        )),
        Marker::Triangle => area.draw(&Polygon::new(
            vec![
                (c.0, c.1 - r - 1),
                (c.0 + r + 1, c.1 + r),
                (c.0 - r - 1, c.1 + r),
            ],
            fill,
        )),
        Marker::Diamond => area.draw(&Polygon::new(
            vec![
                (c.0, c.1 - r - 1),
                (c.0 + r + 1, c.1),
                (c.0, c.1 + r + 1),
                (c.0 - r - 1, c.1),
            ],
            fill,
        )),
        Marker::Cross => {
            let s = color.stroke_width(2);
            area.draw(&PathElement::new(
                vec![(c.0 - r, c.1 - r), (c.0 + r, c.1 + r)],
                s,
            ))
            .and_then(|_| {
                area.draw(&PathElement::new(
                    vec![(c.0 - r, c.1 + r), (c.0 + r, c.1 - r)],
                    s,
                ))
            })
        }
    };
    res.map_err(plot_err)
}

fn draw_series(
    chart: &mut Chart<'_, '_>,
    area: &Cell<'_>,
    panel: &Panel,
    f: &Frame,
    i: usize,
    s: &Series,
) -> anyhow::Result<()> {
    let (xs, ys) = (panel.x_scale, panel.y_scale);
    let color = palette(s.color.unwrap_or(i));
    let pts: Vec<(f64, f64)> = s
        .points
        .iter()
        .filter_map(|&(x, y)| Some((xs.forward(x)?, ys.forward(y)?)))
        .collect();
    let stroke = color.stroke_width(2);
    match s.style {
        Style::Line | Style::LinePoints => {
            chart
                .draw_series(LineSeries::new(pts.clone(), stroke))
                .map_err(plot_err)?;
        }
        Style::Dashed => {
            chart
                .draw_series(DashedLineSeries::new(pts.clone(), 8, 5, stroke))
                .map_err(plot_err)?;
        }
        Style::Dotted => {
            chart
                .draw_series(DashedLineSeries::new(pts.clone(), 2, 4, stroke))
                .map_err(plot_err)?;
        }
        Style::Points => {}
    }
    if matches!(s.style, Style::Points | Style::LinePoints) {
        let m = marker_of(s, i);
        // Earlier marker series are drawn larger, so coinciding points of later ones nest
        // inside them instead of hiding them.
        let later = panel.series[i + 1..]
            .iter()
            .filter(|o| o.style == Style::Points)
            .count();
        let radius = if s.style == Style::Points {
            3 + later.min(3) as i32
        } else {
            3
        };
        for p in pts {
            let (x, y) = f.px(p);
            if x >= f.l - 1.0 && x <= f.r + 1.0 && y >= f.t - 1.0 && y <= f.b + 1.0 {
                draw_marker(area, ipt((x, y)), m, color, radius)?;
            }
        }
    }
    Ok(())
}

fn draw_legend(area: &Cell<'_>, entries: &[Entry], r: Rect) -> anyhow::Result<()> {
    area.draw(&Rectangle::new(
        [ipt((r.0, r.1)), ipt((r.2, r.3))],
        WHITE.mix(0.9).filled(),
    ))
    .map_err(plot_err)?;
    area.draw(&Rectangle::new(
        [ipt((r.0, r.1)), ipt((r.2, r.3))],
        RGBColor(180, 180, 180).stroke_width(1),
    ))
    .map_err(plot_err)?;
    for (k, e) in entries.iter().enumerate() {
        let y = r.1 + 4.0 + (k as f64 + 0.5) * ROW_H;
        let color = palette(e.color);
        let stroke = color.stroke_width(2);
        let (x0, x1) = (r.0 + 6.0, r.0 + 30.0);
        let segs: Vec<(f64, f64)> = match e.style {
            Style::Line | Style::LinePoints => vec![(x0, x1)],
            Style::Dashed => vec![(x0, x0 + 9.0), (x0 + 15.0, x1)],
            Style::Dotted => vec![
                (x0, x0 + 2.0),
                (x0 + 7.0, x0 + 9.0),
                (x0 + 14.0, x0 + 16.0),
                (x0 + 21.0, x0 + 23.0),
            ],
            Style::Points => vec![],
        };
        for (a, b) in segs {
            area.draw(&PathElement::new(vec![ipt((a, y)), ipt((b, y))], stroke))
                .map_err(plot_err)?;
        }
        if matches!(e.style, Style::Points | Style::LinePoints) {
            draw_marker(area, ipt((0.5 * (x0 + x1), y)), e.marker, color, 3)?;
        }
        area.draw(&Text::new(
            e.name.clone(),
            ipt((r.0 + 36.0, y)),
            font(TICK_FONT, &BLACK).pos(Pos::new(HPos::Left, VPos::Center)),
        ))
        .map_err(plot_err)?;
    }
    Ok(())
}

/// Reference lines across the whole panel, their labels where [`place_labels`] puts them, and
/// the point marks.
fn draw_ref_lines(
    chart: &mut Chart<'_, '_>,
    area: &Cell<'_>,
    panel: &Panel,
    f: &Frame,
) -> anyhow::Result<()> {
    let style = |paper: bool| {
        if paper {
            (BLACK.stroke_width(2), 2, 4)
        } else {
            (GREY.stroke_width(1), 4, 4)
        }
    };
    let horizontal = panel.hlines.iter().filter_map(|r| {
        let v = panel.y_scale.forward(r.value)?;
        Some(((f.x.0, v), (f.x.1, v), r.paper))
    });
    let vertical = panel.vlines.iter().filter_map(|r| {
        let v = panel.x_scale.forward(r.value)?;
        Some(((v, f.y.0), (v, f.y.1), r.paper))
    });
    for (from, to, paper) in horizontal.chain(vertical) {
        let (s, on, off) = style(paper);
        chart
            .draw_series(DashedLineSeries::new(vec![from, to], on, off, s))
            .map_err(plot_err)?;
    }
    for p in place_labels(panel, f) {
        let c = if p.paper { BLACK } else { GREY };
        area.draw(&Rectangle::new(
            [ipt((p.rect.0, p.rect.1)), ipt((p.rect.2, p.rect.3))],
            WHITE.mix(0.7).filled(),
        ))
        .map_err(plot_err)?;
        area.draw(&Text::new(
            p.text,
            ipt(p.at),
            font(TICK_FONT, &c).pos(Pos::new(HPos::Left, VPos::Top)),
        ))
        .map_err(plot_err)?;
    }
    for m in &panel.marks {
        let (Some(x), Some(y)) = (panel.x_scale.forward(m.x), panel.y_scale.forward(m.y)) else {
            continue;
        };
        let c = ipt(f.px((x, y)));
        draw_marker(area, c, Marker::Cross, BLACK, 6)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn symlog_round_trips() {
        let s = Scale::SymLog { linthresh: 1e-6 };
        for v in [-3.0, -1e-7, 0.0, 2e-5, 40.0] {
            let t = s.forward(v).unwrap();
            assert!((s.inverse(t) - v).abs() <= 1e-12 * (1.0 + v.abs()));
        }
    }

    #[test]
    fn figure_renders_labels_legend_and_reference_lines() {
        let p = Panel::new("HSV", "state index", "value")
            .y_scale(Scale::Log10)
            .series(Series::line_points(
                "whole",
                vec![(1.0, 10.0), (2.0, 1.0), (3.0, 0.0)],
            ))
            .series(Series::dashed(
                "com",
                vec![(1.0, 5.0), (2.0, f64::INFINITY)],
            ))
            .vline(2.0, "r_min");
        let svg = Figure::grid("demo", 2, vec![p.clone(), p])
            .to_svg()
            .unwrap();
        assert!(svg.starts_with("<svg"));
        for needle in ["state index", "whole", "com", "r_min", "demo"] {
            assert!(svg.contains(needle), "missing {needle}");
        }
    }

    /// A ringed point leaves the point under it visible: the ring is drawn unfilled and wider
    /// than the dot it surrounds, and the legend shows a ring too.
    #[test]
    fn a_ring_marks_a_point_without_hiding_it() {
        let dot = |svg: &str| svg.matches("<circle").count();
        let base = Panel::new("map", "x", "y")
            .series(Series::points("outcome", vec![(1.0, 1.0), (2.0, 2.0)]).color(3));
        let plain = Figure::grid("m", 1, vec![base.clone()]).to_svg().unwrap();
        let ringed = Figure::grid(
            "m",
            1,
            vec![
                base.series(
                    Series::points("setting", vec![(2.0, 2.0)])
                        .color(0)
                        .marker(Marker::Ring),
                ),
            ],
        )
        .to_svg()
        .unwrap();
        // One ring on the plot and one in the legend, both unfilled.
        assert_eq!(dot(&ringed), dot(&plain) + 2);
        let rings: Vec<&str> = ringed
            .split("<circle")
            .skip(1)
            .filter(|c| c.split("/>").next().unwrap().contains("fill=\"none\""))
            .collect();
        assert_eq!(rings.len(), 2, "{ringed}");
    }

    /// Significant digits of a label: digits between the first and last non-zero one.
    fn significant(label: &str) -> usize {
        let m = label.trim_start_matches('-').split('e').next().unwrap();
        let d: String = m.chars().filter(char::is_ascii_digit).collect();
        d.trim_start_matches('0').trim_end_matches('0').len()
    }

    #[test]
    fn absurd_axis_ranges_give_few_or_no_ticks_not_billions() {
        for scale in [
            Scale::Linear,
            Scale::Log10,
            Scale::SymLog { linthresh: 1e-300 },
        ] {
            for range in [
                (f64::NEG_INFINITY, 1.0),
                (0.0, f64::NAN),
                (-1e300, 1e300),
                (-320.0, 300.0),
            ] {
                let t = ticks(scale, range, 10, false);
                assert!(t.len() <= 700, "{scale:?} {range:?}: {} ticks", t.len());
            }
        }
        let t = ticks(Scale::SymLog { linthresh: 0.0 }, (-1.0, 1.0), 10, false);
        assert!(t.len() <= 700, "{} ticks", t.len());
    }

    #[test]
    fn ticks_snap_noise_to_zero_and_keep_three_digits() {
        assert_eq!(tick_label(-2.8e-17, 1.0), "0");
        assert_eq!(tick_label(3.5e-18, 0.04), "0");
        assert_eq!(tick_label(1.0 / 3.0, 1.0), "0.333");
        assert_eq!(tick_label(-1.5e-13, 1e-12), "-1.5e-13");
        for range in [
            (-2.8e-17, 1.0),
            (0.55, 0.96),
            (1000.0, 1010.0),
            (-0.025, 0.017),
            (1e4, 1.01e4),
        ] {
            let t = ticks(Scale::Linear, range, 10, false);
            assert!(t.len() >= 2, "{range:?}: {t:?}");
            for (v, l) in &t {
                assert!(significant(l) <= 3, "{range:?}: {l}");
                assert!(
                    (l.parse::<f64>().unwrap() - v).abs() <= 1e-9 * (range.1 - range.0),
                    "{l} for {v}"
                );
            }
            if range.0 < 0.0 && range.1 > 0.0 {
                assert!(t.iter().any(|(_, l)| l == "0"), "{range:?}: {t:?}");
            }
        }
        let ints = ticks(Scale::Linear, (0.8, 2.2), 10, true);
        assert_eq!(
            ints.iter().map(|t| t.1.as_str()).collect::<Vec<_>>(),
            ["1", "2"]
        );
    }

    #[test]
    fn symlog_labels_near_zero_do_not_crowd_it() {
        // TALOS's abscissa_vs_r axis: values from -1 to 100, the linear band at 1e-11. The
        // decades are labelled every third, so 1e-10 (a unit from 0) would overprint 0.
        let s = Scale::SymLog { linthresh: 1e-11 };
        let (lo, hi) = (s.forward(-1.0).unwrap(), s.forward(200.0).unwrap());
        let t = ticks(s, (lo, hi), 10, false);
        let labels: Vec<&str> = t.iter().map(|x| x.1.as_str()).collect();
        assert!(
            labels.contains(&"0") && labels.contains(&"100"),
            "{labels:?}"
        );
        assert!(
            labels.contains(&"1e-7") && labels.contains(&"-1e-7"),
            "{labels:?}"
        );
        assert!(
            !labels.contains(&"1e-10") && !labels.contains(&"-1e-10"),
            "{labels:?}"
        );
        for w in t.windows(2) {
            assert!(w[1].0 - w[0].0 >= 1.5, "{labels:?}");
        }
    }

    #[test]
    fn symlog_below_separates_tiny_values_from_zero_and_each_other() {
        let s = Scale::symlog_below([1e-13, -1e-13, -0.5, 0.0]);
        let t = |v: f64| s.forward(v).unwrap();
        let (lo, hi) = (t(-0.5), t(1e-13));
        // Each of ±1e-13 lies at least 2 % of the axis from 0.
        assert!(t(1e-13) / (hi - lo) > 0.02 && -t(-1e-13) / (hi - lo) > 0.02);
        let labels: Vec<String> = ticks(s, (lo, hi), 10, false)
            .into_iter()
            .map(|t| t.1)
            .collect();
        assert!(
            labels.contains(&"0".to_string()) && labels.iter().all(|l| significant(l) <= 1),
            "{labels:?}"
        );
    }

    fn frame() -> Frame {
        Frame {
            l: 0.0,
            t: 0.0,
            r: 400.0,
            b: 300.0,
            x: (0.0, 1.0),
            y: (0.0, 1.0),
        }
    }

    #[test]
    fn legend_goes_to_the_corner_without_data_or_outside() {
        let f = frame();
        // A rising line fills the lower left and upper right corners.
        let p = Panel::new("", "", "")
            .x_range(0.0, 1.0)
            .y_range(0.0, 1.0)
            .series(Series::line("a", vec![(0.0, 0.0), (1.0, 1.0)]));
        let pts = p.drawn_points(&f);
        let size = legend_size(&p.legend_entries());
        let c = choose_corner(&pts, &[], &f, size);
        assert!(matches!(c, Corner::UpperLeft | Corner::LowerRight), "{c:?}");
        let r = corner_rect(c, &f, size);
        assert!(
            !pts.iter()
                .any(|p| p.0 >= r.0 && p.0 <= r.2 && p.1 >= r.1 && p.1 <= r.3)
        );
        // Points in every corner and halfway up both edges: outside.
        let q = p.series(Series::points(
            "b",
            vec![
                (0.0, 1.0),
                (1.0, 0.0),
                (0.05, 0.95),
                (0.95, 0.05),
                (0.02, 0.5),
                (0.98, 0.5),
            ],
        ));
        assert_eq!(
            choose_corner(&q.drawn_points(&f), &[], &f, size),
            Corner::Outside
        );
    }

    #[test]
    fn labels_of_close_lines_do_not_overlap() {
        let f = frame();
        let p = Panel::new("", "", "")
            .x_range(0.0, 1.0)
            .y_range(0.0, 1.0)
            .vline(0.50, "r_min = 19 (whole)")
            .vline(0.51, "r_min = 20 (upper)")
            .paper_vline(0.52, "paper: 22 (upper)")
            .hline(0.5, "pole_tol")
            .hline(0.51, "0 (the paper's criterion)")
            .mark(1.0, 1.0, "UTR fails at 0.34 s")
            .mark(0.98, 1.0, "ATR fails at 0.48 s");
        let placed = place_labels(&p, &f);
        assert_eq!(placed.len(), 7);
        // Marks in the upper right corner get their labels inside the plot.
        for m in &placed[5..] {
            let r = m.rect;
            assert!(
                r.0 >= f.l && r.2 <= f.r && r.1 >= f.t && r.3 <= f.b,
                "{}",
                m.text
            );
        }
        for (i, a) in placed.iter().enumerate() {
            for b in &placed[i + 1..] {
                assert!(!overlaps(a.rect, b.rect), "{} / {}", a.text, b.text);
            }
        }
    }

    #[test]
    fn equal_aspect_gives_both_axes_one_scale() {
        let f = frame();
        let (x, y) = equalise(&f, ((0.0, 1.0), (0.0, 4.0)));
        let ux = (x.1 - x.0) / (f.r - f.l);
        let uy = (y.1 - y.0) / (f.b - f.t);
        assert!((ux - uy).abs() < 1e-12 && y == (0.0, 4.0));
    }

    /// Pixel bounding box of the first polyline drawn in `stroke` in an SVG from plotters.
    fn polyline_box(svg: &str, stroke: &str) -> (f64, f64, f64, f64) {
        let line = svg
            .split("<polyline")
            .skip(1)
            .find(|l| l.contains(&format!("stroke=\"{stroke}\"")))
            .expect("the series' polyline");
        let pts = line
            .split("points=\"")
            .nth(1)
            .unwrap()
            .split('"')
            .next()
            .unwrap();
        let mut b = (
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        );
        for xy in pts.split_whitespace() {
            let (x, y) = xy.split_once(',').unwrap();
            let (x, y): (f64, f64) = (x.parse().unwrap(), y.parse().unwrap());
            b = (b.0.min(x), b.1.min(y), b.2.max(x), b.3.max(y));
        }
        b
    }

    #[test]
    fn equal_aspect_draws_a_unit_square_square() {
        // A wide, flat data range in a wide panel: without equal axes the square would be
        // drawn about 3 times wider than tall (and taller than wide with the ranges swapped).
        for (far, size) in [((3.0, 0.5), (800, 560)), ((0.5, 3.0), (560, 900))] {
            let p = Panel::new("sticks", "x (m)", "y (m)")
                .equal_aspect()
                .series(Series::line(
                    "square",
                    vec![(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0), (0.0, 0.0)],
                ))
                .series(Series::points("far", vec![far]));
            let svg = Figure::single(p).size(size.0, size.1).to_svg().unwrap();
            let b = polyline_box(&svg, "#0072B2");
            let (w, h) = (b.2 - b.0, b.3 - b.1);
            assert!(w > 50.0 && (w - h).abs() <= 2.0, "{far:?}: {w} x {h}");
        }
    }

    #[test]
    fn rendered_figure_keeps_text_inside_and_draws_the_legend_clear_of_data() {
        let p = Panel::new("legend", "x", "y")
            .series(Series::line(
                "rising",
                (0..50).map(|i| (i as f64, i as f64)).collect(),
            ))
            .vband(10.0, 12.0, "push")
            .paper_hline(40.0, "paper: 40")
            .mark(49.0, 49.0, "failure");
        let svg = Figure::grid("t", 2, vec![p.clone(), p.integer_x()])
            .to_svg()
            .unwrap();
        let r = crate::report::raster::render(&svg, 1.0).unwrap();
        assert_eq!((r.pixmap.width(), r.pixmap.height()), (1120, 460));
        assert!(r.inked_pixels() > 10_000);
        if crate::report::raster::has_fonts() {
            assert!(r.text_boxes.len() > 20);
            for b in &r.text_boxes {
                assert!(
                    b.0 >= 0.0 && b.1 >= 0.0 && b.2 <= 1120.0 && b.3 <= 460.0,
                    "{b:?}"
                );
            }
        }
        for needle in ["push", "paper: 40", "failure", "rising"] {
            assert!(svg.contains(needle), "missing {needle}");
        }
    }
}
