//! Small multi-panel line/scatter charts written as PNG and SVG.
//!
//! granflow's commands all draw the same kind of figure: a grid of panels, each with a few named
//! series on linear or logarithmic axes (the planes of the extended critical-state framework, the
//! inclined-flow profiles, DEM time series and layer profiles). This crate wraps `plotters` once
//! so that every command draws them the same way. It embeds the DejaVu Sans font
//! (`fonts/DejaVu-LICENSE.txt`), so no system font library is needed.
//!
//! Files are written atomically: each image is drawn to a temporary file in the target folder and
//! renamed into place, so an interrupted run never leaves a half-written figure.

use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;

/// Errors from drawing or writing a figure.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The drawing backend failed (the message comes from `plotters`).
    #[error("drawing {path}: {message}")]
    Draw {
        /// File being drawn.
        path: PathBuf,
        /// Backend message.
        message: String,
    },
    /// Renaming the finished temporary file into place failed.
    #[error("writing {path}: {source}")]
    Io {
        /// Destination file.
        path: PathBuf,
        /// Underlying error.
        source: std::io::Error,
    },
    /// The figure has no panels, or its layout is zero-sized.
    #[error("figure has no panels or a zero-sized layout")]
    Empty,
}

/// Axis scale.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Scale {
    /// Linear axis.
    #[default]
    Linear,
    /// Base-10 logarithmic axis; non-positive values are left out of the plot.
    Log10,
}

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Marker {
    /// Straight segments between consecutive points.
    #[default]
    Line,
    /// Dashed-looking thin line (drawn thinner, for reference lines such as the CSL).
    ThinLine,
    /// Dashed line (reference lines such as the CSL).
    Dashed,
    /// Dotted line (reference lines).
    Dotted,
    /// Filled circles only.
    Points,
    /// Segments and circles.
    LinePoints,
}

/// One named data series of a panel.
#[derive(Clone, Debug, Default)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// (x, y) points in drawing order; non-finite points are skipped (a gap is left).
    pub points: Vec<(f64, f64)>,
    /// How to draw the series.
    pub marker: Marker,
    /// Palette index; `None` takes the series' position in the panel.
    pub color: Option<usize>,
}

impl Series {
    /// A line series.
    pub fn line(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self { label: label.into(), points, marker: Marker::Line, color: None }
    }

    /// A scatter series.
    pub fn points(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self { label: label.into(), points, marker: Marker::Points, color: None }
    }

    /// Sets the drawing style.
    pub fn with_marker(mut self, marker: Marker) -> Self {
        self.marker = marker;
        self
    }

    /// Sets the palette index.
    pub fn with_color(mut self, color: usize) -> Self {
        self.color = Some(color);
        self
    }
}

/// Where a panel draws its legend (the labelled series).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Legend {
    /// Inside the chart, upper right.
    #[default]
    UpperRight,
    /// Inside the chart, upper left.
    UpperLeft,
    /// Inside the chart, lower right.
    LowerRight,
    /// Inside the chart, lower left.
    LowerLeft,
    /// No legend.
    Hidden,
}

/// One chart of a figure.
#[derive(Clone, Debug, Default)]
pub struct Panel {
    /// Title drawn above the chart.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// x-axis scale.
    pub x_scale: Scale,
    /// y-axis scale.
    pub y_scale: Scale,
    /// Fixed x range; `None` fits the data.
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range; `None` fits the data.
    pub y_range: Option<(f64, f64)>,
    /// Series drawn in order.
    pub series: Vec<Series>,
    /// Legend placement (default upper right).
    pub legend: Legend,
}

impl Panel {
    /// A panel with a title and axis labels, linear axes, no series.
    pub fn new(title: impl Into<String>, x_label: impl Into<String>, y_label: impl Into<String>) -> Self {
        Self { title: title.into(), x_label: x_label.into(), y_label: y_label.into(), ..Self::default() }
    }

    /// Sets the axis scales.
    pub fn with_scales(mut self, x: Scale, y: Scale) -> Self {
        self.x_scale = x;
        self.y_scale = y;
        self
    }

    /// Adds a series.
    pub fn with_series(mut self, s: Series) -> Self {
        self.series.push(s);
        self
    }

    /// Adds a series in place.
    pub fn push(&mut self, s: Series) {
        self.series.push(s);
    }

    /// Sets the legend placement.
    pub fn with_legend(mut self, legend: Legend) -> Self {
        self.legend = legend;
        self
    }
}

/// A grid of panels.
#[derive(Clone, Debug)]
pub struct Figure {
    /// Panels, filled row by row.
    pub panels: Vec<Panel>,
    /// Number of columns of the grid.
    pub columns: usize,
    /// Size of one panel in pixels (width, height).
    pub panel_size: (u32, u32),
}

impl Figure {
    /// A figure with the given panels in `columns` columns, 640 × 480 pixels a panel.
    pub fn new(panels: Vec<Panel>, columns: usize) -> Self {
        Self { panels, columns, panel_size: (640, 480) }
    }

    /// Writes the figure as PNG (to `png`) and SVG (to `svg`).
    pub fn save(&self, png: &Path, svg: &Path) -> Result<(), PlotError> {
        self.save_png(png)?;
        self.save_svg(svg)
    }

    /// Writes the figure as a PNG image.
    pub fn save_png(&self, path: &Path) -> Result<(), PlotError> {
        let (w, h) = self.pixel_size()?;
        let tmp = temp_path(path);
        {
            let root = BitMapBackend::new(&tmp, (w, h)).into_drawing_area();
            self.draw(&root).map_err(|m| draw_err(path, m))?;
            root.present().map_err(|e| draw_err(path, e.to_string()))?;
        }
        finish(&tmp, path)
    }

    /// Writes the figure as an SVG image.
    pub fn save_svg(&self, path: &Path) -> Result<(), PlotError> {
        let (w, h) = self.pixel_size()?;
        let tmp = temp_path(path);
        {
            let root = SVGBackend::new(&tmp, (w, h)).into_drawing_area();
            self.draw(&root).map_err(|m| draw_err(path, m))?;
            root.present().map_err(|e| draw_err(path, e.to_string()))?;
        }
        finish(&tmp, path)
    }

    fn rows(&self) -> usize {
        self.panels.len().div_ceil(self.columns.max(1))
    }

    fn pixel_size(&self) -> Result<(u32, u32), PlotError> {
        if self.panels.is_empty() || self.columns == 0 || self.panel_size.0 == 0 || self.panel_size.1 == 0 {
            return Err(PlotError::Empty);
        }
        let cols = self.columns.min(self.panels.len()) as u32;
        Ok((self.panel_size.0 * cols, self.panel_size.1 * self.rows() as u32))
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        register_font();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let cols = self.columns.min(self.panels.len());
        let areas = root.split_evenly((self.rows(), cols));
        for (panel, area) in self.panels.iter().zip(areas.iter()) {
            draw_panel(panel, area)?;
        }
        Ok(())
    }
}

/// A colour-blind-safe palette (Okabe & Ito 2008), then black.
const PALETTE: [RGBColor; 8] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(240, 228, 66),
    RGBColor(0, 0, 0),
];

/// Palette colour `i` (wrapping).
pub fn palette(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../fonts/DejaVuSans.ttf");
        // Registration only fails for malformed font bytes; the embedded font is known good.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, bytes);
    });
}

fn usable(v: f64, scale: Scale) -> bool {
    v.is_finite() && (scale == Scale::Linear || v > 0.0)
}

/// Data range of one axis over all series, padded by 5 % (linear) or a tenth of a decade (log).
fn fit_range(values: impl Iterator<Item = f64>, scale: Scale) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|&v| usable(v, scale)) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return match scale {
            Scale::Linear => (0.0, 1.0),
            Scale::Log10 => (0.1, 10.0),
        };
    }
    match scale {
        Scale::Linear => {
            // Data constant up to round-off (e.g. μ = √(AD) of Savage 1998 at every state) gets the
            // degenerate range, not a window a few ulps wide that magnifies the round-off.
            let flat = hi - lo <= 1e-9 * lo.abs().max(hi.abs());
            let span = if !flat { hi - lo } else { lo.abs().max(1.0) };
            (lo - 0.05 * span, hi + 0.05 * span)
        }
        Scale::Log10 => {
            let (l, h) = (lo.log10(), hi.log10());
            let span = if h > l { h - l } else { 1.0 };
            (10f64.powf(l - 0.05 * span), 10f64.powf(h + 0.05 * span))
        }
    }
}

fn draw_panel<DB: DrawingBackend>(panel: &Panel, area: &DrawingArea<DB, Shift>) -> Result<(), String> {
    let xs = panel.series.iter().flat_map(|s| s.points.iter().map(|p| p.0));
    let ys = panel.series.iter().flat_map(|s| s.points.iter().map(|p| p.1));
    let xr = panel.x_range.unwrap_or_else(|| fit_range(xs, panel.x_scale));
    let yr = panel.y_range.unwrap_or_else(|| fit_range(ys, panel.y_scale));
    match (panel.x_scale, panel.y_scale) {
        (Scale::Linear, Scale::Linear) => chart(panel, area, xr.0..xr.1, yr.0..yr.1),
        (Scale::Log10, Scale::Linear) => chart(panel, area, (xr.0..xr.1).log_scale(), yr.0..yr.1),
        (Scale::Linear, Scale::Log10) => chart(panel, area, xr.0..xr.1, (yr.0..yr.1).log_scale()),
        (Scale::Log10, Scale::Log10) => {
            chart(panel, area, (xr.0..xr.1).log_scale(), (yr.0..yr.1).log_scale())
        }
    }
}

fn chart<DB, X, Y>(panel: &Panel, area: &DrawingArea<DB, Shift>, x: X, y: Y) -> Result<(), String>
where
    DB: DrawingBackend,
    X: plotters::coord::ranged1d::AsRangedCoord<Value = f64>,
    Y: plotters::coord::ranged1d::AsRangedCoord<Value = f64>,
    X::CoordDescType: plotters::coord::ranged1d::ValueFormatter<f64>,
    Y::CoordDescType: plotters::coord::ranged1d::ValueFormatter<f64>,
{
    let mut ch = ChartBuilder::on(area)
        .caption(&panel.title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(42)
        .y_label_area_size(64)
        .build_cartesian_2d(x, y)
        .map_err(|e| e.to_string())?;
    let log_label = |v: &f64| log_tick_label(*v);
    let mut mesh = ch.configure_mesh();
    mesh.x_desc(panel.x_label.as_str())
        .y_desc(panel.y_label.as_str())
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 15))
        .light_line_style(RGBColor(235, 235, 235));
    // plotters' default labels of a log axis print every digit of large and small powers of ten
    // (1000000000, 0.0000001), which overlap; decades are written compactly instead.
    if panel.x_scale == Scale::Log10 {
        mesh.x_label_formatter(&log_label);
    }
    if panel.y_scale == Scale::Log10 {
        mesh.y_label_formatter(&log_label);
    }
    mesh.draw().map_err(|e| e.to_string())?;
    let mut any_label = false;
    for (i, s) in panel.series.iter().enumerate() {
        let color = palette(s.color.unwrap_or(i));
        let ok = |p: &&(f64, f64)| usable(p.0, panel.x_scale) && usable(p.1, panel.y_scale);
        // Split into runs of usable points so that invalid states leave gaps, not false segments.
        let mut runs: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
        for p in &s.points {
            if ok(&p) {
                if let Some(last) = runs.last_mut() {
                    last.push(*p);
                }
            } else if runs.last().is_some_and(|r| !r.is_empty()) {
                runs.push(Vec::new());
            }
        }
        let mut first = true;
        let draw_line = matches!(s.marker, Marker::Line | Marker::LinePoints | Marker::ThinLine);
        let width = if s.marker == Marker::ThinLine { 1 } else { 2 };
        for run in runs.iter().filter(|r| !r.is_empty()) {
            if matches!(s.marker, Marker::Dashed | Marker::Dotted) {
                let (dash, gap) = if s.marker == Marker::Dashed { (8, 5) } else { (2, 4) };
                let style = color.stroke_width(if s.marker == Marker::Dashed { 2 } else { 3 });
                let series = ch
                    .draw_series(DashedLineSeries::new(run.iter().copied(), dash, gap, style))
                    .map_err(|e| e.to_string())?;
                if first && !s.label.is_empty() {
                    // Legend glyph: the same pattern in miniature.
                    let (d, g) = if s.marker == Marker::Dashed { (5, 2) } else { (1, 3) };
                    series.label(s.label.as_str()).legend(move |(x, y)| {
                        plotters::element::DashedPathElement::new(vec![(x, y), (x + 19, y)], d, g, style)
                    });
                    any_label = true;
                    first = false;
                }
            }
            if draw_line {
                let series = ch
                    .draw_series(LineSeries::new(run.iter().copied(), color.stroke_width(width)))
                    .map_err(|e| e.to_string())?;
                if first && !s.label.is_empty() {
                    series.label(s.label.as_str()).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(width))
                    });
                    any_label = true;
                    first = false;
                }
            }
            if matches!(s.marker, Marker::Points | Marker::LinePoints) {
                let series = ch
                    .draw_series(run.iter().map(|&p| Circle::new(p, 3, color.filled())))
                    .map_err(|e| e.to_string())?;
                if first && !s.label.is_empty() {
                    series
                        .label(s.label.as_str())
                        .legend(move |(x, y)| Circle::new((x + 9, y), 3, color.filled()));
                    any_label = true;
                    first = false;
                }
            }
        }
    }
    let position = match panel.legend {
        Legend::UpperRight => Some(SeriesLabelPosition::UpperRight),
        Legend::UpperLeft => Some(SeriesLabelPosition::UpperLeft),
        Legend::LowerRight => Some(SeriesLabelPosition::LowerRight),
        Legend::LowerLeft => Some(SeriesLabelPosition::LowerLeft),
        Legend::Hidden => None,
    };
    if let (true, Some(position)) = (any_label, position) {
        ch.configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(200, 200, 200))
            .label_font(("sans-serif", 12))
            .position(position)
            .draw()
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// Tick label of a logarithmic axis: plain numbers from 0.001 to 10⁴, `1e-5`-style outside.
fn log_tick_label(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let mut exp = v.abs().log10().floor();
    let mut mantissa = v / 10f64.powf(exp);
    if mantissa.abs() >= 9.999_999_5 {
        exp += 1.0;
        mantissa /= 10.0;
    }
    if (-3.0..=4.0).contains(&exp) {
        // Round away binary noise (0.30000000000000004) to 6 significant digits.
        let digits = (5.0 - exp).max(0.0) as usize;
        let s = format!("{v:.digits$}");
        if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s }
    } else if (mantissa - mantissa.round()).abs() < 1e-6 {
        format!("{}e{}", mantissa.round(), exp)
    } else {
        format!("{mantissa:.2}e{exp}")
    }
}

fn temp_path(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let ext = path.extension().map(|e| e.to_string_lossy().into_owned()).unwrap_or_default();
    // Keep the extension last: the bitmap backend picks the image format from it.
    path.with_file_name(format!(".{name}.tmp-{}.{ext}", std::process::id()))
}

fn finish(tmp: &Path, path: &Path) -> Result<(), PlotError> {
    std::fs::rename(tmp, path).map_err(|source| PlotError::Io { path: path.to_path_buf(), source })
}

fn draw_err(path: &Path, message: impl Into<String>) -> PlotError {
    PlotError::Draw { path: path.to_path_buf(), message: message.into() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_png_and_svg_with_log_axes_and_gaps() {
        let dir = tempfile::tempdir().expect("tempdir");
        let pts: Vec<(f64, f64)> = (1..50).map(|i| (i as f64 * 0.1, (i as f64).powi(2))).collect();
        let mut gappy = pts.clone();
        gappy[10].1 = f64::NAN;
        gappy[20].1 = -1.0; // invalid on a log axis
        let fig = Figure::new(
            vec![
                Panel::new("linear", "x", "y").with_series(Series::line("a", pts.clone())),
                Panel::new("log", "x", "y")
                    .with_scales(Scale::Log10, Scale::Log10)
                    .with_series(Series::points("b", gappy).with_marker(Marker::LinePoints)),
                Panel::new("empty", "x", "y"),
            ],
            2,
        );
        let png = dir.path().join("f.png");
        let svg = dir.path().join("f.svg");
        fig.save(&png, &svg).expect("save");
        let png_bytes = std::fs::read(&png).expect("png");
        assert_eq!(&png_bytes[1..4], b"PNG");
        let svg_text = std::fs::read_to_string(&svg).expect("svg");
        assert!(svg_text.contains("<svg"));
        // No temporary files are left behind.
        let leftovers = std::fs::read_dir(dir.path()).expect("dir").count();
        assert_eq!(leftovers, 2);
    }

    #[test]
    fn log_tick_labels_are_compact() {
        assert_eq!(log_tick_label(1e9), "1e9");
        assert_eq!(log_tick_label(1e-7), "1e-7");
        assert_eq!(log_tick_label(3e-7), "3e-7");
        assert_eq!(log_tick_label(1000.0), "1000");
        assert_eq!(log_tick_label(0.001), "0.001");
        assert_eq!(log_tick_label(0.30000000000000004), "0.3");
        assert_eq!(log_tick_label(2.5e6), "2.50e6");
    }

    #[test]
    fn dashed_dotted_lines_and_legend_positions_draw() {
        let dir = tempfile::tempdir().expect("tempdir");
        let pts: Vec<(f64, f64)> = (1..20).map(|i| (i as f64, (i as f64).sqrt())).collect();
        let fig = Figure::new(
            vec![
                Panel::new("dashed", "x", "y")
                    .with_series(Series::line("d", pts.clone()).with_marker(Marker::Dashed))
                    .with_series(Series::line("o", pts.clone()).with_marker(Marker::Dotted))
                    .with_legend(Legend::LowerRight),
                Panel::new("hidden", "x", "y")
                    .with_series(Series::line("h", pts))
                    .with_legend(Legend::Hidden),
            ],
            2,
        );
        fig.save(&dir.path().join("d.png"), &dir.path().join("d.svg")).expect("save");
    }

    #[test]
    fn empty_figure_is_an_error() {
        let fig = Figure::new(vec![], 2);
        let dir = tempfile::tempdir().expect("tempdir");
        assert!(matches!(fig.save_png(&dir.path().join("x.png")), Err(PlotError::Empty)));
    }

    #[test]
    fn fit_range_pads_and_handles_degenerate_data() {
        let (lo, hi) = fit_range([1.0, 2.0].into_iter(), Scale::Linear);
        assert!(lo < 1.0 && hi > 2.0);
        let (lo, hi) = fit_range([5.0].into_iter(), Scale::Linear);
        assert!(lo < 5.0 && hi > 5.0);
        let (lo, hi) = fit_range([-1.0, 0.0].into_iter(), Scale::Log10);
        assert!(lo > 0.0 && hi > lo);
        let (lo, hi) = fit_range([0.34, 0.34 + 5e-17, 0.34 - 5e-17].into_iter(), Scale::Linear);
        assert!(lo < 0.3 && hi > 0.38, "({lo}, {hi})");
    }
}
