//! SVG figures with plotters: line, dashed and point series, log and symmetric-log axes,
//! reference lines and multi-panel grids.
//!
//! Axes are always drawn in linear coordinates; log and symlog scales transform the data and
//! label the ticks with the original values, which keeps one drawing path for every figure.

use plotters::prelude::*;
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

    fn label(self, t: f64) -> String {
        let v = self.inverse(t);
        match self {
            Scale::Linear => format_number(v),
            _ if v == 0.0 => "0".to_string(),
            _ => format!("{v:.0e}"),
        }
    }
}

fn format_number(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if !(1e-3..1e5).contains(&a) {
        format!("{v:.1e}")
    } else {
        let s = format!("{v:.4}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    }
}

/// Pixel offsets of a legend glyph's strokes.
type Path = Vec<(i32, i32)>;

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Style {
    Line,
    Dashed,
    Dotted,
    Points,
    LinePoints,
}

/// A named set of points in one style.
#[derive(Clone, Debug, Serialize)]
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
    pub style: Style,
    /// Index into the palette; `None` takes the series' position in its panel.
    pub color: Option<usize>,
}

impl Series {
    pub fn new(name: impl Into<String>, points: Vec<(f64, f64)>, style: Style) -> Self {
        Series {
            name: name.into(),
            points,
            style,
            color: None,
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
}

/// A horizontal or vertical reference line with a label.
#[derive(Clone, Debug, Serialize)]
pub struct RefLine {
    pub value: f64,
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
    pub legend: bool,
    pub legend_position: Corner,
}

/// Where a panel's legend sits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Corner {
    UpperRight,
    UpperLeft,
    LowerRight,
    LowerLeft,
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
            legend: true,
            legend_position: Corner::UpperRight,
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
    pub fn hline(mut self, value: f64, label: impl Into<String>) -> Self {
        self.hlines.push(RefLine {
            value,
            label: label.into(),
        });
        self
    }
    pub fn vline(mut self, value: f64, label: impl Into<String>) -> Self {
        self.vlines.push(RefLine {
            value,
            label: label.into(),
        });
        self
    }
    /// Moves the legend away from the data.
    pub fn legend_at(mut self, corner: Corner) -> Self {
        self.legend_position = corner;
        self
    }
    pub fn no_legend(mut self) -> Self {
        self.legend = false;
        self
    }

    /// Data range in transformed coordinates, padded by 5 %.
    fn range(&self, axis: usize) -> (f64, f64) {
        let (scale, fixed, refs) = if axis == 0 {
            (self.x_scale, self.x_range, &self.vlines)
        } else {
            (self.y_scale, self.y_range, &self.hlines)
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

/// Tableau-10: distinguishable and colour-blind friendly enough for a handful of series.
const PALETTE: [(u8, u8, u8); 10] = [
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (127, 127, 127),
    (188, 189, 34),
    (23, 190, 207),
];

fn palette(i: usize) -> RGBColor {
    let (r, g, b) = PALETTE[i % PALETTE.len()];
    RGBColor(r, g, b)
}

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
            width: 520 * cols as u32,
            height: 400 * rows as u32 + 40,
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
                root.titled(&self.title, ("sans-serif", 24))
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

fn plot_err<E: std::fmt::Debug>(e: E) -> anyhow::Error {
    anyhow::anyhow!("drawing a figure failed: {e:?}")
}

/// The drawing surface of one panel, in transformed coordinates.
type Chart<'a, 'b> = ChartContext<
    'a,
    SVGBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

fn draw_panel(
    panel: &Panel,
    area: &DrawingArea<SVGBackend<'_>, plotters::coord::Shift>,
) -> anyhow::Result<()> {
    let (x0, x1) = panel.range(0);
    let (y0, y1) = panel.range(1);
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(plot_err)?;
    let (xs, ys) = (panel.x_scale, panel.y_scale);
    let xfmt = move |v: &f64| xs.label(*v);
    let yfmt = move |v: &f64| ys.label(*v);
    chart
        .configure_mesh()
        .x_desc(&panel.x_label)
        .y_desc(&panel.y_label)
        .x_label_formatter(&xfmt)
        .y_label_formatter(&yfmt)
        .light_line_style(RGBColor(235, 235, 235))
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 15))
        .draw()
        .map_err(plot_err)?;
    let mut any_label = false;
    for (i, s) in panel.series.iter().enumerate() {
        any_label |= draw_series(&mut chart, panel, i, s)?;
    }
    draw_ref_lines(&mut chart, panel, (x0, x1), (y0, y1))?;
    if panel.legend && any_label {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(180, 180, 180))
            .label_font(("sans-serif", 13))
            .position(match panel.legend_position {
                Corner::UpperRight => SeriesLabelPosition::UpperRight,
                Corner::UpperLeft => SeriesLabelPosition::UpperLeft,
                Corner::LowerRight => SeriesLabelPosition::LowerRight,
                Corner::LowerLeft => SeriesLabelPosition::LowerLeft,
            })
            .draw()
            .map_err(plot_err)?;
    }
    Ok(())
}

/// Draws series `i` of `panel` and its legend entry; whether it has one.
fn draw_series<'a, 'b: 'a>(
    chart: &mut Chart<'a, 'b>,
    panel: &Panel,
    i: usize,
    s: &Series,
) -> anyhow::Result<bool> {
    let (xs, ys) = (panel.x_scale, panel.y_scale);
    let color = palette(s.color.unwrap_or(i));
    let pts: Vec<(f64, f64)> = s
        .points
        .iter()
        .filter_map(|&(x, y)| Some((xs.forward(x)?, ys.forward(y)?)))
        .collect();
    let stroke = color.stroke_width(2);
    let legend_style = stroke;
    let anno = match s.style {
        Style::Line => chart
            .draw_series(LineSeries::new(pts, stroke))
            .map_err(plot_err)?,
        Style::Dashed => chart
            .draw_series(DashedLineSeries::new(pts, 8, 5, stroke))
            .map_err(plot_err)?,
        Style::Dotted => chart
            .draw_series(DashedLineSeries::new(pts, 2, 4, stroke))
            .map_err(plot_err)?,
        Style::Points => chart
            .draw_series(pts.into_iter().map(|p| Circle::new(p, 3, color.filled())))
            .map_err(plot_err)?,
        Style::LinePoints => {
            chart
                .draw_series(LineSeries::new(pts.clone(), stroke))
                .map_err(plot_err)?;
            chart
                .draw_series(pts.into_iter().map(|p| Circle::new(p, 3, color.filled())))
                .map_err(plot_err)?
        }
    };
    if s.name.is_empty() {
        return Ok(false);
    }
    let (a, b): (Path, Path) = match s.style {
        Style::Line | Style::LinePoints => (vec![(0, 0), (19, 0)], vec![]),
        Style::Dashed => (vec![(0, 0), (7, 0)], vec![(12, 0), (19, 0)]),
        Style::Dotted => (vec![(0, 0), (2, 0)], vec![(8, 0), (10, 0)]),
        Style::Points => (vec![], vec![]),
    };
    let dot = if matches!(s.style, Style::Points | Style::LinePoints) {
        color.filled()
    } else {
        TRANSPARENT.filled()
    };
    anno.label(&s.name).legend(move |(x, y)| {
        EmptyElement::at((x, y))
            + PathElement::new(a.clone(), legend_style)
            + PathElement::new(b.clone(), legend_style)
            + Circle::new((10, 0), 3, dot)
    });
    Ok(true)
}

/// Horizontal and vertical reference lines with their labels, across the whole panel.
fn draw_ref_lines<'a, 'b: 'a>(
    chart: &mut Chart<'a, 'b>,
    panel: &Panel,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
) -> anyhow::Result<()> {
    // (segment end points, label anchor) in chart coordinates.
    let horizontal = panel.hlines.iter().filter_map(|r| {
        let v = panel.y_scale.forward(r.value)?;
        Some(((x0, v), (x1, v), (x0 + 0.01 * (x1 - x0), v), &r.label))
    });
    let vertical = panel.vlines.iter().filter_map(|r| {
        let v = panel.x_scale.forward(r.value)?;
        Some(((v, y0), (v, y1), (v, y1 - 0.04 * (y1 - y0)), &r.label))
    });
    let grey = RGBColor(90, 90, 90);
    for (from, to, anchor, label) in horizontal.chain(vertical) {
        chart
            .draw_series(DashedLineSeries::new(
                vec![from, to],
                4,
                4,
                grey.stroke_width(1),
            ))
            .map_err(plot_err)?;
        chart
            .draw_series(std::iter::once(Text::new(
                label.clone(),
                anchor,
                ("sans-serif", 12).into_font().color(&grey),
            )))
            .map_err(plot_err)?;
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
}
