//! Plots of already-computed results: pole maps, grids of x-y line panels and
//! labelled scatter maps (`scatter`).
//!
//! Nothing here computes anything about the system; the functions take plain
//! data and draw it, to PNG or SVG.
//!
//! * Text uses DejaVu Sans, embedded through the `dejavu` crate and
//!   registered once with plotters' `ab_glyph` font table under the family
//!   name `"sans-serif"`, so no system font library is involved.
//! * A figure is drawn to a temporary file beside the target and renamed onto
//!   it at the end: a failed plot leaves neither a half-written file nor the
//!   temporary one behind.
//! * Data are validated before anything is written: empty input, x/y length
//!   mismatches and non-finite values (naming the series) are errors.

use std::fs;
use std::io;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Once;

use num_complex::Complex64;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{register_font, FontStyle, RGBColor};

mod scatter;
pub use scatter::{labelled_scatter, LabelledPoint, ScatterSeries};

/// Output image format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Format {
    /// Raster PNG (text rasterised from the embedded DejaVu Sans).
    Png,
    /// Vector SVG (text as `<text>` elements in family `sans-serif`).
    Svg,
}

impl Format {
    fn extension(self) -> &'static str {
        match self {
            Format::Png => "png",
            Format::Svg => "svg",
        }
    }
}

/// Errors of the plotting functions.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The drawing backend (plotters, image encoder) failed.
    #[error("drawing backend error: {0}")]
    Backend(String),
    /// There is nothing to draw; the text says what is empty.
    #[error("nothing to plot: {0}")]
    EmptyData(String),
    /// A series holds a NaN or infinite value. For panels `series` reads
    /// `"<panel title> / <series label>"`.
    #[error("non-finite value at point {index} of series `{series}`")]
    NonFinite {
        /// The offending series.
        series: String,
        /// Index of the first non-finite point.
        index: usize,
    },
    /// A line series has different numbers of x and y values.
    #[error("series `{series}` has {x_len} x values but {y_len} y values")]
    LengthMismatch {
        /// The offending series (as in [`PlotError::NonFinite`]).
        series: String,
        /// Number of x values.
        x_len: usize,
        /// Number of y values.
        y_len: usize,
    },
    /// An argument other than the data is unusable (grid shape, axis window,
    /// target path).
    #[error("invalid argument: {0}")]
    InvalidArgument(String),
    /// Writing, renaming or cleaning up the output file failed.
    #[error("I/O error on {path}: {source}")]
    Io {
        /// The file concerned.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: io::Error,
    },
    /// The embedded font could not be registered with plotters.
    #[error("the embedded DejaVu Sans font could not be registered with plotters")]
    Font,
}

/// The poles of one system (or one operating point) on a pole map.
#[derive(Debug, Clone, PartialEq)]
pub struct PoleSeries {
    /// Legend text.
    pub label: String,
    /// Poles, rad/s.
    pub poles: Vec<Complex64>,
}

/// One line of an x-y panel.
#[derive(Debug, Clone, PartialEq)]
pub struct LineSeries {
    /// Legend text (an empty label gets no legend entry).
    pub label: String,
    /// Abscissae.
    pub x: Vec<f64>,
    /// Ordinates, as many as `x`.
    pub y: Vec<f64>,
}

/// One x-y plot of a [`panels`] grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// Panel caption.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// The lines, drawn in palette order.
    pub series: Vec<LineSeries>,
}

/// Pole marker radius, px.
const POLE_RADIUS: i32 = 5;
/// Pole-map size, px.
const POLE_MAP_SIZE: (u32, u32) = (1000, 800);
/// Panel cell size, px (width per column, height per row).
const PANEL_SIZE: (u32, u32) = (500, 350);

/// Largest image side, px (bounds the bitmap a panel grid may allocate).
const MAX_SIDE: u32 = 32_768;

/// Font family every text uses; registered by [`ensure_font`].
const FONT: &str = "sans-serif";

/// Series colours (the ten "Tableau 10" hues); series beyond ten reuse them
/// (with a second style, see [`second_style`]).
const PALETTE: [RGBColor; 10] = [
    RGBColor(0x1f, 0x77, 0xb4), // blue
    RGBColor(0xff, 0x7f, 0x0e), // orange
    RGBColor(0x2c, 0xa0, 0x2c), // green
    RGBColor(0xd6, 0x27, 0x28), // red
    RGBColor(0x94, 0x67, 0xbd), // purple
    RGBColor(0x8c, 0x56, 0x4b), // brown
    RGBColor(0xe3, 0x77, 0xc2), // pink
    RGBColor(0x7f, 0x7f, 0x7f), // grey
    RGBColor(0xbc, 0xbd, 0x22), // olive
    RGBColor(0x17, 0xbe, 0xcf), // cyan
];

fn colour(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// Series 10 to 19 (then 30 to 39, ...) get the second style: dashed lines,
/// hollow pole markers, so twenty series in one plot stay distinguishable.
fn second_style(i: usize) -> bool {
    (i / PALETTE.len()) % 2 == 1
}

/// Dash length and gap of dashed lines, px.
const DASH: i32 = 8;
const DASH_GAP: i32 = 5;

static FONT_ONCE: Once = Once::new();
static FONT_OK: AtomicBool = AtomicBool::new(false);

/// Registers DejaVu Sans (regular and bold) as plotters' `"sans-serif"`
/// family, once per process.
fn ensure_font() -> Result<(), PlotError> {
    FONT_ONCE.call_once(|| {
        let ok = register_font(FONT, FontStyle::Normal, dejavu::sans::regular()).is_ok()
            && register_font(FONT, FontStyle::Bold, dejavu::sans::bold()).is_ok();
        FONT_OK.store(ok, Ordering::Release);
    });
    if FONT_OK.load(Ordering::Acquire) {
        Ok(())
    } else {
        Err(PlotError::Font)
    }
}

/// A drawing area in pixel coordinates.
type Area<DB> = DrawingArea<DB, Shift>;

/// The two sizes of chart: a whole figure (pole map, scatter map) or one panel of a grid.
#[derive(Clone, Copy)]
enum ChartSize {
    Figure,
    Panel,
}

/// Axis titles, tick labels and grid lines of a chart, in the one style of every figure.
fn draw_mesh<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    (x_label, y_label): (&str, &str),
    x_range: (f64, f64),
    y_range: (f64, f64),
    size: ChartSize,
) -> Result<(), PlotError> {
    let (desc, label, ticks) = match size {
        ChartSize::Figure => (20, 16, 10),
        ChartSize::Panel => (16, 14, 6),
    };
    let x_ticks = |v: &f64| tick_label(*v, x_range);
    let y_ticks = |v: &f64| tick_label(*v, y_range);
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .axis_desc_style((FONT, desc))
        .label_style((FONT, label))
        .x_labels(ticks)
        .y_labels(ticks)
        .x_label_formatter(&x_ticks)
        .y_label_formatter(&y_ticks)
        .bold_line_style(BLACK.mix(0.15))
        .light_line_style(BLACK.mix(0.05))
        .draw()
        .map_err(backend_error)
}

/// Splits `body` into the plot and, right of it, a legend column as wide as the longest of
/// `labels` (17 px text) plus 50 px, clamped to `width_range` and to half the body: the legend
/// then never hides a point.
fn split_legend<'a, DB: DrawingBackend>(
    body: &Area<DB>,
    labels: impl Iterator<Item = &'a str>,
    width_range: (u32, u32),
) -> Result<(Area<DB>, Area<DB>), PlotError> {
    let legend_font: TextStyle = (FONT, 17).into();
    let mut text_width = 0;
    for label in labels {
        let (w, _) = body.estimate_text_size(label, &legend_font).map_err(backend_error)?;
        text_width = text_width.max(w);
    }
    let (body_width, _) = body.dim_in_pixel();
    let legend_width = (text_width + 50).clamp(width_range.0, width_range.1).min(body_width / 2);
    Ok(body.split_horizontally(body_width - legend_width))
}

fn backend_error<E: std::error::Error + Send + Sync>(e: DrawingAreaErrorKind<E>) -> PlotError {
    PlotError::Backend(e.to_string())
}

/// Axis range covering `[min, max]` with a 5 % margin of the span on each
/// side. A degenerate (constant) range is widened to ±5 % of its value, or
/// ±1 around zero, so that it still plots.
fn padded_range(min: f64, max: f64) -> (f64, f64) {
    // Halves avoid overflow for spans near f64::MAX.
    let centre = min / 2.0 + max / 2.0;
    let half = max / 2.0 - min / 2.0;
    let scale = min.abs().max(max.abs());
    let half = if half <= 1e-12 * scale {
        if scale == 0.0 {
            1.0
        } else {
            0.05 * scale
        }
    } else {
        1.1 * half
    };
    ((centre - half).max(-f64::MAX), (centre + half).min(f64::MAX))
}

/// `((x_min, x_max), (y_min, y_max))`.
type XyRanges = ((f64, f64), (f64, f64));

/// Running minimum and maximum.
#[derive(Clone, Copy)]
struct Extent {
    min: f64,
    max: f64,
}

impl Extent {
    const EMPTY: Extent = Extent { min: f64::INFINITY, max: f64::NEG_INFINITY };
    fn add(&mut self, v: f64) {
        self.min = self.min.min(v);
        self.max = self.max.max(v);
    }
    fn padded(self) -> (f64, f64) {
        padded_range(self.min, self.max)
    }
}

/// Draws `title` centred in a band across the top of `root` and returns the
/// area below it.
fn titled<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    size: u32,
) -> Result<DrawingArea<DB, Shift>, PlotError> {
    let (band, body) = root.split_vertically(size * 2);
    let (w, h) = band.dim_in_pixel();
    let style = TextStyle::from((FONT, size)).pos(Pos::new(HPos::Center, VPos::Center));
    band.draw(&Text::new(title, (w as i32 / 2, h as i32 / 2), &style)).map_err(backend_error)?;
    Ok(body)
}

/// Something that can draw itself on any plotters backend.
trait Figure {
    fn size(&self) -> (u32, u32);
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError>;
}

static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// A fresh temporary path in the target's directory, ending in the format's
/// extension (the PNG encoder picks the format from it).
fn temp_path(path: &Path, format: Format) -> Result<PathBuf, PlotError> {
    let name = path
        .file_name()
        .ok_or_else(|| PlotError::InvalidArgument(format!("output path {} has no file name", path.display())))?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let n = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
    Ok(dir.join(format!(".{}.{}-{}.tmp.{}", name.to_string_lossy(), std::process::id(), n, format.extension())))
}

fn render_png<F: Figure>(tmp: &Path, figure: &F) -> Result<(), PlotError> {
    let root = BitMapBackend::new(tmp, figure.size()).into_drawing_area();
    root.fill(&WHITE).map_err(backend_error)?;
    figure.draw(&root)?;
    root.present().map_err(backend_error)
}

fn render_svg_string<F: Figure>(figure: &F) -> Result<String, PlotError> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, figure.size()).into_drawing_area();
        root.fill(&WHITE).map_err(backend_error)?;
        figure.draw(&root)?;
        root.present().map_err(backend_error)?;
    }
    Ok(svg)
}

/// Draws `figure` to a temporary file beside `path`, then renames it onto
/// `path`; on any failure the temporary file is removed.
fn render<F: Figure>(path: &Path, format: Format, figure: &F) -> Result<(), PlotError> {
    ensure_font()?;
    let tmp = temp_path(path, format)?;
    let io_err = |p: &Path| {
        let p = p.to_path_buf();
        move |source| PlotError::Io { path: p, source }
    };
    let result = match format {
        Format::Png => render_png(&tmp, figure),
        Format::Svg => render_svg_string(figure).and_then(|svg| fs::write(&tmp, svg).map_err(io_err(&tmp))),
    }
    .and_then(|()| fs::rename(&tmp, path).map_err(io_err(path)));
    if result.is_err() {
        // The backend may or may not have created it; nothing to report.
        let _ = fs::remove_file(&tmp);
    }
    result
}

// ---------------------------------------------------------------- pole map

struct PoleMap<'a> {
    title: &'a str,
    series: &'a [PoleSeries],
    x_range: (f64, f64),
    y_range: (f64, f64),
}

impl PoleMap<'_> {
    fn inside(&self, p: &Complex64) -> bool {
        (self.x_range.0..=self.x_range.1).contains(&p.re) && (self.y_range.0..=self.y_range.1).contains(&p.im)
    }
}

impl PoleMap<'_> {
    /// Legend text of series `s`: label, pole count, poles left out.
    fn legend_label(&self, s: &PoleSeries) -> String {
        let n = s.poles.len();
        let plural = if n == 1 { "" } else { "s" };
        let hidden = s.poles.iter().filter(|p| !self.inside(p)).count();
        if hidden > 0 {
            format!("{} ({n} pole{plural}, {hidden} outside window)", s.label)
        } else {
            format!("{} ({n} pole{plural})", s.label)
        }
    }
}

impl Figure for PoleMap<'_> {
    fn size(&self) -> (u32, u32) {
        POLE_MAP_SIZE
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        let body = titled(root, self.title, 30)?;

        // The legend gets its own column right of the plot, so that it can
        // never hide a pole.
        let labels: Vec<String> = self.series.iter().map(|s| self.legend_label(s)).collect();
        let (plot, legend) = split_legend(&body, labels.iter().map(String::as_str), (140, 400))?;

        let (x0, x1) = self.x_range;
        let (y0, y1) = self.y_range;
        let mut chart = ChartBuilder::on(&plot)
            .margin(20)
            .x_label_area_size(55)
            .y_label_area_size(80)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(backend_error)?;
        draw_mesh(
            &mut chart,
            ("Real part [rad/s]", "Imaginary part [rad/s]"),
            self.x_range,
            self.y_range,
            ChartSize::Figure,
        )?;

        // The axes through the origin: the imaginary axis is the stability
        // boundary.
        let axis = BLACK.mix(0.6).stroke_width(1);
        if x0 < 0.0 && 0.0 < x1 {
            chart
                .draw_series(std::iter::once(PathElement::new(vec![(0.0, y0), (0.0, y1)], axis)))
                .map_err(backend_error)?;
        }
        if y0 < 0.0 && 0.0 < y1 {
            chart
                .draw_series(std::iter::once(PathElement::new(vec![(x0, 0.0), (x1, 0.0)], axis)))
                .map_err(backend_error)?;
        }

        for (i, s) in self.series.iter().enumerate() {
            let style = pole_marker_style(i);
            chart
                .draw_series(
                    s.poles.iter().filter(|p| self.inside(p)).map(|p| Circle::new((p.re, p.im), POLE_RADIUS, style)),
                )
                .map_err(backend_error)?;
        }

        // Legend column: one marker and label per series, top-aligned with
        // the plotting area, in a light frame.
        let (_, plot_rows) = chart.plotting_area().get_pixel_range();
        let (_, body_top) = legend.get_base_pixel();
        let top = plot_rows.start - body_top;
        let row = 26;
        let legend_font: TextStyle = (FONT, 17).into();
        let text_style = legend_font.pos(Pos::new(HPos::Left, VPos::Center));
        for (i, label) in labels.iter().enumerate() {
            let y = top + 16 + row * i as i32;
            legend.draw(&Circle::new((16, y), POLE_RADIUS, pole_marker_style(i))).map_err(backend_error)?;
            legend.draw(&Text::new(label.as_str(), (32, y), &text_style)).map_err(backend_error)?;
        }
        let bottom = top + 16 + row * (labels.len() as i32 - 1) + 16;
        legend
            .draw(&Rectangle::new([(4, top), (legend.dim_in_pixel().0 as i32 - 12, bottom)], BLACK.mix(0.4)))
            .map_err(backend_error)?;
        Ok(())
    }
}

/// Pole markers: filled circles in the palette colours for series 0 to 9,
/// hollow ones for 10 to 19, and so on alternately.
fn pole_marker_style(i: usize) -> ShapeStyle {
    if second_style(i) {
        colour(i).stroke_width(2)
    } else {
        colour(i).mix(0.85).filled()
    }
}

fn check_window(window: XyRanges) -> Result<(), PlotError> {
    let ((x0, x1), (y0, y1)) = window;
    let ok = |a: f64, b: f64| a.is_finite() && b.is_finite() && a < b;
    if ok(x0, x1) && ok(y0, y1) {
        Ok(())
    } else {
        Err(PlotError::InvalidArgument(format!("axis window x {x0}..{x1}, y {y0}..{y1} must be finite with min < max")))
    }
}

/// Pole map (real part on x, imaginary on y), one marker colour per series,
/// legend, grid, axis labels in rad/s, optional axis window.
///
/// The image is 1000 × 800 px. Without `window` the axes span all poles with
/// a 5 % margin; with `window = Some(((re_min, re_max), (im_min, im_max)))`
/// they span the window and poles outside it are left out (the legend counts
/// them). Each pole is one circle: filled in the ten palette colours for the
/// first ten series, hollow in the same colours for the next ten. An empty series is allowed (it only appears in the
/// legend) as long as some series has a pole.
pub fn pole_map(
    path: &Path,
    format: Format,
    title: &str,
    series: &[PoleSeries],
    window: Option<((f64, f64), (f64, f64))>,
) -> Result<(), PlotError> {
    if series.is_empty() {
        return Err(PlotError::EmptyData("no pole series given".into()));
    }
    let mut re = Extent::EMPTY;
    let mut im = Extent::EMPTY;
    for s in series {
        if let Some(index) = s.poles.iter().position(|p| !(p.re.is_finite() && p.im.is_finite())) {
            return Err(PlotError::NonFinite { series: s.label.clone(), index });
        }
        for p in &s.poles {
            re.add(p.re);
            im.add(p.im);
        }
    }
    if series.iter().all(|s| s.poles.is_empty()) {
        return Err(PlotError::EmptyData("none of the pole series has a pole".into()));
    }
    let (x_range, y_range) = match window {
        Some(w) => {
            check_window(w)?;
            w
        }
        None => (re.padded(), im.padded()),
    };
    render(path, format, &PoleMap { title, series, x_range, y_range })
}

// ------------------------------------------------------------------ panels

struct Panels<'a> {
    title: &'a str,
    rows: usize,
    cols: usize,
    panels: &'a [Panel],
    /// Padded (x, y) ranges per panel.
    ranges: Vec<XyRanges>,
}

impl Figure for Panels<'_> {
    fn size(&self) -> (u32, u32) {
        // Validated in `panels` to fit in u32.
        (PANEL_SIZE.0 * self.cols as u32, PANEL_SIZE.1 * self.rows as u32)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        let body = titled(root, self.title, 24)?;
        let cells = body.split_evenly((self.rows, self.cols));
        for ((panel, cell), &(x_range, y_range)) in self.panels.iter().zip(&cells).zip(&self.ranges) {
            draw_panel(cell, panel, x_range, y_range)?;
        }
        Ok(())
    }
}

/// Draws one panel of a grid on `cell`.
fn draw_panel<DB: DrawingBackend>(
    cell: &DrawingArea<DB, Shift>,
    panel: &Panel,
    x_range: (f64, f64),
    y_range: (f64, f64),
) -> Result<(), PlotError> {
    let mut chart = ChartBuilder::on(cell)
        .caption(&panel.title, (FONT, 20))
        .margin(8)
        .x_label_area_size(42)
        .y_label_area_size(66)
        .build_cartesian_2d(x_range.0..x_range.1, y_range.0..y_range.1)
        .map_err(backend_error)?;
    draw_mesh(&mut chart, (&panel.x_label, &panel.y_label), x_range, y_range, ChartSize::Panel)?;
    for (i, s) in panel.series.iter().enumerate() {
        let style = colour(i).stroke_width(2);
        let points = s.x.iter().copied().zip(s.y.iter().copied());
        let anno = if second_style(i) {
            chart.draw_series(DashedLineSeries::new(points, DASH, DASH_GAP, style))
        } else {
            chart.draw_series(plotters::series::LineSeries::new(points, style))
        }
        .map_err(backend_error)?;
        if !s.label.is_empty() {
            anno.label(s.label.as_str()).legend(move |(x, y)| {
                let sample = vec![(x, y), (x + 20, y)];
                if second_style(i) {
                    plotters::element::DashedPathElement::new(sample, DASH, DASH_GAP, style).into_dyn()
                } else {
                    PathElement::new(sample, style).into_dyn()
                }
            });
        }
    }

    let labels: Vec<&str> = panel.series.iter().map(|s| s.label.as_str()).filter(|l| !l.is_empty()).collect();
    if labels.is_empty() {
        return Ok(());
    }
    // Put the legend where it covers the fewest line segments.
    let label_font: TextStyle = (FONT, 14).into();
    let mut text = MultiLineText::<_, &str>::new((0, 0), &label_font);
    labels.iter().for_each(|l| text.push_line(*l));
    let (w, h) = text.estimate_dimension().map_err(|e| PlotError::Backend(format!("text layout failed: {e:?}")))?;
    let legend_box = (w + LEGEND_SAMPLE_WIDTH + 2 * LEGEND_MARGIN, h + 2 * LEGEND_MARGIN);
    let (bx, by) = chart.plotting_area().get_base_pixel();
    let to_px = |x: f64, y: f64| {
        let (px, py) = chart.backend_coord(&(x, y));
        (f64::from(px - bx), f64::from(py - by))
    };
    let segments = panel.series.iter().flat_map(|s| {
        let pts: Vec<(f64, f64)> = s.x.iter().zip(&s.y).map(|(&x, &y)| to_px(x, y)).collect();
        let single = (pts.len() == 1).then(|| (pts[0], pts[0]));
        let pairs: Vec<_> = pts.windows(2).map(|w| (w[0], w[1])).collect();
        pairs.into_iter().chain(single)
    });
    let area = chart.plotting_area().dim_in_pixel();
    let position = legend_position(legend_box, area, segments);
    chart
        .configure_series_labels()
        .position(position)
        .margin(LEGEND_MARGIN as u32)
        .legend_area_size(LEGEND_SAMPLE_WIDTH as u32)
        .label_font(label_font.clone())
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.4))
        .draw()
        .map_err(backend_error)?;
    Ok(())
}

/// Width reserved for the line sample in front of a legend label, px.
const LEGEND_SAMPLE_WIDTH: i32 = 30;
/// Padding inside the legend frame, px.
const LEGEND_MARGIN: i32 = 8;

/// Number of legend positions tried by [`legend_candidate`].
const LEGEND_CANDIDATES: usize = 8;

/// Legend position number `i`, in order of preference.
fn legend_candidate(i: usize) -> SeriesLabelPosition {
    use SeriesLabelPosition as P;
    match i {
        0 => P::UpperRight,
        1 => P::UpperLeft,
        2 => P::LowerRight,
        3 => P::LowerLeft,
        4 => P::MiddleRight,
        5 => P::MiddleLeft,
        6 => P::UpperMiddle,
        _ => P::LowerMiddle,
    }
}

/// The legend box of size `(w, h)` at `position` in a plotting area of
/// `area` pixels, as `(x0, y0, x1, y1)` (plotters' own layout: 5 px from the
/// edges).
fn legend_rect(position: &SeriesLabelPosition, (w, h): (i32, i32), area: (u32, u32)) -> [f64; 4] {
    use SeriesLabelPosition as P;
    let (aw, ah) = (area.0 as i32, area.1 as i32);
    let x = match position {
        P::UpperLeft | P::MiddleLeft | P::LowerLeft => 5,
        P::UpperMiddle | P::MiddleMiddle | P::LowerMiddle => (aw - w) / 2,
        P::UpperRight | P::MiddleRight | P::LowerRight => aw - w - 5,
        P::Coordinate(x, _) => *x,
    };
    let y = match position {
        P::UpperLeft | P::UpperMiddle | P::UpperRight => 5,
        P::MiddleLeft | P::MiddleMiddle | P::MiddleRight => (ah - h) / 2,
        P::LowerLeft | P::LowerMiddle | P::LowerRight => ah - h - 5,
        P::Coordinate(_, y) => *y,
    };
    [f64::from(x), f64::from(y), f64::from(x + w), f64::from(y + h)]
}

/// Whether the segment `a`-`b` meets the rectangle `[x0, y0, x1, y1]`
/// (Liang-Barsky clipping).
fn segment_meets_rect(a: (f64, f64), b: (f64, f64), [x0, y0, x1, y1]: [f64; 4]) -> bool {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
    for (p, q) in [(-dx, a.0 - x0), (dx, x1 - a.0), (-dy, a.1 - y0), (dy, y1 - a.1)] {
        if p == 0.0 {
            if q < 0.0 {
                return false;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
            if t0 > t1 {
                return false;
            }
        }
    }
    true
}

/// The first legend candidate whose box meets the fewest segments.
fn legend_position(
    legend_box: (i32, i32),
    area: (u32, u32),
    segments: impl Iterator<Item = ((f64, f64), (f64, f64))>,
) -> SeriesLabelPosition {
    let rects: [[f64; 4]; LEGEND_CANDIDATES] =
        std::array::from_fn(|i| legend_rect(&legend_candidate(i), legend_box, area));
    let mut hits = [0usize; LEGEND_CANDIDATES];
    for (a, b) in segments {
        for (hit, rect) in hits.iter_mut().zip(&rects) {
            *hit += usize::from(segment_meets_rect(a, b, *rect));
        }
    }
    let best = (0..hits.len()).min_by_key(|&i| (hits[i], i)).unwrap_or(0);
    legend_candidate(best)
}

/// A tick label with as few digits as represent `v` to 1e-6 of the axis
/// span; scientific notation on axes whose largest magnitude is at least
/// 1e5 or below 1e-3.
fn tick_label(v: f64, (lo, hi): (f64, f64)) -> String {
    let span = (hi - lo).abs();
    if v.abs() <= span * 1e-9 {
        return "0".into();
    }
    let magnitude = lo.abs().max(hi.abs());
    let scientific = !(1e-3..1e5).contains(&magnitude);
    for digits in 0..=15 {
        let text = if scientific { format!("{v:.digits$e}") } else { format!("{v:.digits$}") };
        if text.parse::<f64>().is_ok_and(|back| (back - v).abs() <= span * 1e-6) {
            return text;
        }
    }
    format!("{v:e}")
}

/// Checks one panel and returns its padded (x, y) ranges.
fn panel_ranges(panel: &Panel) -> Result<XyRanges, PlotError> {
    if panel.series.is_empty() {
        return Err(PlotError::EmptyData(format!("panel `{}` has no series", panel.title)));
    }
    let mut x = Extent::EMPTY;
    let mut y = Extent::EMPTY;
    for s in &panel.series {
        let name = || format!("{} / {}", panel.title, s.label);
        if s.x.len() != s.y.len() {
            return Err(PlotError::LengthMismatch { series: name(), x_len: s.x.len(), y_len: s.y.len() });
        }
        if s.x.is_empty() {
            return Err(PlotError::EmptyData(format!("series `{}` has no points", name())));
        }
        if let Some(index) = s.x.iter().zip(&s.y).position(|(a, b)| !(a.is_finite() && b.is_finite())) {
            return Err(PlotError::NonFinite { series: name(), index });
        }
        s.x.iter().for_each(|&v| x.add(v));
        s.y.iter().for_each(|&v| y.add(v));
    }
    Ok((x.padded(), y.padded()))
}

/// A grid of panels (rows × cols), each an x-y line plot with legend, for
/// time histories and step-response grids.
///
/// The image is `500 · cols` × `350 · rows` px (at most 32 768 px a side),
/// with `title` across the top.
/// Panels fill the grid row by row; `panels.len()` may be less than
/// `rows · cols` (the rest stays blank). Each panel's axes span its data with
/// a 5 % margin; a constant series still plots. Series are styled by their
/// index within the panel (ten colours, solid for the first ten and dashed
/// for the next ten), so the same index looks the same in every panel. Each
/// panel's legend goes in the corner (or edge middle) where it covers the
/// fewest line segments; a series with an empty label gets no legend entry.
pub fn panels(
    path: &Path,
    format: Format,
    title: &str,
    rows: usize,
    cols: usize,
    panels: &[Panel],
) -> Result<(), PlotError> {
    if panels.is_empty() {
        return Err(PlotError::EmptyData("no panels given".into()));
    }
    let side = |n: usize, px: u32| {
        u32::try_from(n).ok().and_then(|n| n.checked_mul(px)).filter(|&side| side > 0 && side <= MAX_SIDE)
    };
    if side(rows, PANEL_SIZE.1).is_none() || side(cols, PANEL_SIZE.0).is_none() {
        return Err(PlotError::InvalidArgument(format!("a {rows} × {cols} panel grid is not drawable")));
    }
    if panels.len() > rows.saturating_mul(cols) {
        return Err(PlotError::InvalidArgument(format!(
            "{} panels do not fit in a {rows} × {cols} grid",
            panels.len()
        )));
    }
    let ranges = panels.iter().map(panel_ranges).collect::<Result<Vec<_>, _>>()?;
    render(path, format, &Panels { title, rows, cols, panels, ranges })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fresh, empty directory under the system temp dir.
    fn scratch_dir(name: &str) -> PathBuf {
        static N: AtomicU64 = AtomicU64::new(0);
        let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos());
        let dir = std::env::temp_dir().join(format!(
            "plot_test_{name}_{}_{nanos}_{}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        ));
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    /// File names in `dir`, sorted.
    fn listing(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> =
            fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        names.sort();
        names
    }

    fn crc32(bytes: &[u8]) -> u32 {
        let mut crc = !0u32;
        for &b in bytes {
            crc ^= u32::from(b);
            for _ in 0..8 {
                crc = if crc & 1 == 1 { (crc >> 1) ^ 0xedb8_8320 } else { crc >> 1 };
            }
        }
        !crc
    }

    /// Checks the PNG structure (signature, every chunk's CRC, IHDR first,
    /// image data present, IEND last) and returns the IHDR width and height.
    fn png_size(bytes: &[u8]) -> (u32, u32) {
        let be32 = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
        let mut pos = 8;
        let mut chunks = Vec::new();
        let mut size = (0, 0);
        while pos < bytes.len() {
            let len = be32(&bytes[pos..]) as usize;
            let kind = &bytes[pos + 4..pos + 8];
            let data = &bytes[pos + 8..pos + 8 + len];
            let crc = be32(&bytes[pos + 8 + len..]);
            assert_eq!(crc, crc32(&bytes[pos + 4..pos + 8 + len]), "CRC of {kind:?}");
            if kind == b"IHDR" {
                size = (be32(data), be32(&data[4..]));
            }
            chunks.push(kind.to_vec());
            pos += 12 + len;
        }
        assert_eq!(pos, bytes.len());
        assert_eq!(chunks.first().unwrap(), b"IHDR");
        assert_eq!(chunks.last().unwrap(), b"IEND");
        assert!(chunks.iter().any(|c| c == b"IDAT"));
        size
    }

    fn count(haystack: &str, needle: &str) -> usize {
        haystack.matches(needle).count()
    }

    /// `<polyline` elements not stroked in black (data lines and legend
    /// samples).
    fn coloured_polylines(svg: &str) -> usize {
        svg.lines().filter(|l| l.contains("<polyline") && !l.contains("stroke=\"#000000\"")).count()
    }

    fn poles() -> Vec<PoleSeries> {
        let c = Complex64::new;
        vec![
            PoleSeries {
                label: "rigid body".into(),
                poles: vec![c(-0.8, 1.9), c(-0.8, -1.9), c(0.35, 0.0), c(-4.0, 0.0)],
            },
            PoleSeries { label: "first bending mode".into(), poles: vec![c(-0.3, 25.0), c(-0.3, -25.0)] },
            PoleSeries { label: "actuator".into(), poles: vec![c(-21.0, 21.4), c(-21.0, -21.4), c(-40.0, 0.0)] },
        ]
    }

    fn panel_data() -> Vec<Panel> {
        let t: Vec<f64> = (0..=400).map(|i| f64::from(i) * 0.025).collect();
        let step = |zeta: f64, wn: f64| -> Vec<f64> {
            let wd = wn * (1.0 - zeta * zeta).sqrt();
            t.iter()
                .map(|&t| 1.0 - (-zeta * wn * t).exp() * ((wd * t).cos() + zeta * wn / wd * (wd * t).sin()))
                .collect()
        };
        let line = |label: &str, y: Vec<f64>| LineSeries { label: label.into(), x: t.clone(), y };
        vec![
            Panel {
                title: "Attitude step".into(),
                x_label: "time [s]".into(),
                y_label: "theta [rad]".into(),
                series: vec![line("zeta 0.3", step(0.3, 2.0)), line("zeta 0.7", step(0.7, 2.0))],
            },
            Panel {
                title: "Nozzle deflection".into(),
                x_label: "time [s]".into(),
                y_label: "beta [deg]".into(),
                series: vec![line("beta", t.iter().map(|&t| 3.0 * (-t).exp() * (5.0 * t).sin()).collect())],
            },
            Panel {
                title: "Constant".into(),
                x_label: "time [s]".into(),
                y_label: "q [Pa]".into(),
                series: vec![line("dynamic pressure", vec![4.2e4; t.len()])],
            },
        ]
    }

    #[test]
    fn padded_range_margin_and_degenerate_cases() {
        let (a, b) = padded_range(0.0, 10.0);
        assert!((a + 0.5).abs() < 1e-12 && (b - 10.5).abs() < 1e-12);
        assert_eq!(padded_range(5.0, 5.0), (4.75, 5.25));
        assert_eq!(padded_range(-2.0, -2.0), (-2.1, -1.9));
        assert_eq!(padded_range(0.0, 0.0), (-1.0, 1.0));
        let (a, b) = padded_range(1.0, 1.0 + 1e-15);
        assert!(a < 0.96 && b > 1.04);
        let (a, b) = padded_range(-f64::MAX, f64::MAX);
        assert!(a.is_finite() && b.is_finite() && a < b);
    }

    #[test]
    fn tick_labels_are_short_and_exact() {
        assert_eq!(tick_label(0.1 + 0.2, (0.0, 1.0)), "0.3");
        assert_eq!(tick_label(25.0, (-30.0, 30.0)), "25");
        assert_eq!(tick_label(-2.5, (-30.0, 30.0)), "-2.5");
        assert_eq!(tick_label(1e-17, (-1.0, 1.0)), "0");
        assert_eq!(tick_label(-1e-17, (-1.0, 1.0)), "0");
        assert_eq!(tick_label(42_000.0, (40_000.0, 44_000.0)), "42000");
        assert_eq!(tick_label(-5e-6, (-1.1e-5, 1.1e-5)), "-5e-6");
        assert_eq!(tick_label(2.5e5, (0.0, 1e6)), "2.5e5");
        assert_eq!(tick_label(0.125, (0.0, 0.5)), "0.125");
    }

    #[test]
    fn legend_goes_where_the_lines_are_not() {
        let rect = [10.0, 10.0, 20.0, 20.0];
        assert!(segment_meets_rect((0.0, 15.0), (30.0, 15.0), rect));
        assert!(segment_meets_rect((12.0, 12.0), (13.0, 13.0), rect));
        assert!(segment_meets_rect((15.0, 15.0), (15.0, 15.0), rect));
        assert!(!segment_meets_rect((0.0, 0.0), (30.0, 5.0), rect));
        assert!(!segment_meets_rect((0.0, 25.0), (25.0, 50.0), rect));
        assert!(!segment_meets_rect((0.0, 9.0), (9.0, 0.0), rect));

        let area = (400, 300);
        let legend = (100, 50);
        // Nothing drawn: the preferred upper right corner.
        let pos = legend_position(legend, area, std::iter::empty());
        assert_eq!(pos, SeriesLabelPosition::UpperRight);
        // A line along the top: a lower corner.
        let top = [((0.0, 20.0), (400.0, 20.0))];
        let pos = legend_position(legend, area, top.into_iter());
        assert_eq!(pos, SeriesLabelPosition::LowerRight);
        // A step response rising from the lower left to the upper right.
        let step = [((0.0, 290.0), (60.0, 20.0)), ((60.0, 20.0), (400.0, 20.0))];
        let pos = legend_position(legend, area, step.into_iter());
        assert_eq!(pos, SeriesLabelPosition::LowerRight);
        let dive = [((0.0, 20.0), (60.0, 290.0)), ((60.0, 290.0), (400.0, 290.0))];
        let pos = legend_position(legend, area, dive.into_iter());
        assert_eq!(pos, SeriesLabelPosition::UpperRight);
    }

    #[test]
    fn many_series_cycle_colours_and_dash() {
        assert!((0..10).all(|i| !second_style(i)) && (10..20).all(second_style) && !second_style(20));
        let distinct: std::collections::HashSet<_> = PALETTE.iter().map(|c| (c.0, c.1, c.2)).collect();
        assert_eq!(distinct.len(), 10);

        let dir = scratch_dir("many");
        let x: Vec<f64> = (0..50).map(f64::from).collect();
        let series = (0..25)
            .map(|k| LineSeries {
                label: format!("s{k}"),
                x: x.clone(),
                y: x.iter().map(|v| v * f64::from(k)).collect(),
            })
            .collect();
        let data = [Panel { title: "many".into(), x_label: "x".into(), y_label: "y".into(), series }];
        for format in [Format::Png, Format::Svg] {
            let path = dir.join(format!("many.{}", format.extension()));
            panels(&path, format, "Many", 1, 1, &data).unwrap();
        }
        let poles: Vec<PoleSeries> = (0..12)
            .map(|k| PoleSeries { label: format!("p{k}"), poles: vec![Complex64::new(-f64::from(k), f64::from(k))] })
            .collect();
        let path = dir.join("many_poles.svg");
        pole_map(&path, Format::Svg, "Many", &poles, None).unwrap();
        assert_eq!(count(&fs::read_to_string(&path).unwrap(), "<circle"), 24);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn pole_map_png_and_svg() {
        let dir = scratch_dir("pole_map");
        let series = poles();
        let png = dir.join("poles.png");
        pole_map(&png, Format::Png, "Pitch loop poles", &series, None).unwrap();
        assert_eq!(png_size(&fs::read(&png).unwrap()), (1000, 800));

        let svg_path = dir.join("poles.svg");
        pole_map(&svg_path, Format::Svg, "Pitch loop poles", &series, None).unwrap();
        let svg = fs::read_to_string(&svg_path).unwrap();
        assert!(svg.contains("Pitch loop poles"));
        assert!(svg.contains("Real part [rad/s]") && svg.contains("Imaginary part [rad/s]"));
        assert!(svg.contains("first bending mode (2 poles)"));
        // One circle per pole plus one legend marker per series.
        let n_poles: usize = series.iter().map(|s| s.poles.len()).sum();
        assert_eq!(count(&svg, "<circle"), n_poles + series.len());
        // Each series has its own colour.
        for i in 0..series.len() {
            let RGBColor(r, g, b) = colour(i);
            let hex = format!("#{r:02X}{g:02X}{b:02X}");
            assert!(svg.to_ascii_uppercase().contains(&hex), "colour {hex} missing");
        }
        assert_eq!(listing(&dir), ["poles.png", "poles.svg"]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn pole_map_window_leaves_out_poles_outside() {
        let dir = scratch_dir("pole_window");
        let series = poles();
        let path = dir.join("zoom.svg");
        let window = Some(((-5.0, 1.0), (-3.0, 3.0)));
        pole_map(&path, Format::Svg, "Zoom", &series, window).unwrap();
        let svg = fs::read_to_string(&path).unwrap();
        // Only the four rigid-body poles are inside.
        assert_eq!(count(&svg, "<circle"), 4 + series.len());
        assert!(svg.contains("actuator (3 poles, 3 outside window)"));
        let png = dir.join("zoom.png");
        pole_map(&png, Format::Png, "Zoom", &series, window).unwrap();
        assert_eq!(png_size(&fs::read(&png).unwrap()), (1000, 800));

        let bad = pole_map(&path, Format::Svg, "Zoom", &series, Some(((1.0, 1.0), (0.0, 1.0))));
        assert!(matches!(bad, Err(PlotError::InvalidArgument(_))), "{bad:?}");
        let bad = pole_map(&path, Format::Svg, "Zoom", &series, Some(((0.0, 1.0), (f64::NAN, 1.0))));
        assert!(matches!(bad, Err(PlotError::InvalidArgument(_))), "{bad:?}");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn pole_map_single_pole_and_escaped_title() {
        let dir = scratch_dir("pole_single");
        let series = [PoleSeries { label: "integrator".into(), poles: vec![Complex64::new(0.0, 0.0)] }];
        let path = dir.join("one.svg");
        pole_map(&path, Format::Svg, "K < 1 & open loop", &series, None).unwrap();
        let svg = fs::read_to_string(&path).unwrap();
        assert!(svg.contains("K &lt; 1 &amp; open loop"));
        assert_eq!(count(&svg, "<circle"), 2);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn pole_map_rejects_bad_data_and_writes_nothing() {
        let dir = scratch_dir("pole_bad");
        let path = dir.join("bad.png");
        let mut series = poles();
        series[1].poles[1].im = f64::NAN;
        let err = pole_map(&path, Format::Png, "t", &series, None).unwrap_err();
        match &err {
            PlotError::NonFinite { series, index } => {
                assert_eq!(series, "first bending mode");
                assert_eq!(*index, 1);
            }
            other => panic!("{other:?}"),
        }
        assert!(err.to_string().contains("first bending mode"), "{err}");
        series[1].poles[1].im = f64::INFINITY;
        assert!(matches!(pole_map(&path, Format::Svg, "t", &series, None), Err(PlotError::NonFinite { .. })));
        assert!(matches!(pole_map(&path, Format::Png, "t", &[], None), Err(PlotError::EmptyData(_))));
        let empty = [PoleSeries { label: "none".into(), poles: vec![] }];
        assert!(matches!(pole_map(&path, Format::Png, "t", &empty, None), Err(PlotError::EmptyData(_))));
        assert!(listing(&dir).is_empty());
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn panels_png_and_svg() {
        let dir = scratch_dir("panels");
        let data = panel_data();
        let png = dir.join("steps.png");
        panels(&png, Format::Png, "Step responses", 2, 2, &data).unwrap();
        assert_eq!(png_size(&fs::read(&png).unwrap()), (1000, 700));

        let svg_path = dir.join("steps.svg");
        panels(&svg_path, Format::Svg, "Step responses", 2, 2, &data).unwrap();
        let svg = fs::read_to_string(&svg_path).unwrap();
        assert!(svg.contains("Step responses"));
        for p in &data {
            assert!(svg.contains(&p.title), "{}", p.title);
            assert!(svg.contains(&p.y_label), "{}", p.y_label);
        }
        // One coloured polyline per series plus one per legend sample (axes
        // and ticks are black polylines).
        let n_series: usize = data.iter().map(|p| p.series.len()).sum();
        assert_eq!(coloured_polylines(&svg), 2 * n_series);
        let RGBColor(r, g, b) = colour(1);
        let second = format!("stroke=\"#{r:02X}{g:02X}{b:02X}\"");
        assert_eq!(count(&svg, &second), 2, "second series of panel 1, and legend");

        // A 1 × 3 strip.
        let strip = dir.join("strip.png");
        panels(&strip, Format::Png, "Time histories", 1, 3, &data).unwrap();
        assert_eq!(png_size(&fs::read(&strip).unwrap()), (1500, 350));
        assert_eq!(listing(&dir), ["steps.png", "steps.svg", "strip.png"]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn panels_unlabelled_series_get_no_legend() {
        let dir = scratch_dir("panels_nolegend");
        let data = [Panel {
            title: "bare".into(),
            x_label: "x".into(),
            y_label: "y".into(),
            series: vec![LineSeries { label: String::new(), x: vec![0.0, 1.0, 2.0], y: vec![1.0, -1.0, 1.0] }],
        }];
        let path = dir.join("bare.svg");
        panels(&path, Format::Svg, "No legend", 1, 1, &data).unwrap();
        let svg = fs::read_to_string(&path).unwrap();
        assert_eq!(coloured_polylines(&svg), 1);
        // No legend box: the only rectangle is the background.
        assert_eq!(count(&svg, "<rect"), 1);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn panels_reject_bad_data_and_write_nothing() {
        let dir = scratch_dir("panels_bad");
        let path = dir.join("bad.svg");
        let mut data = panel_data();
        data[1].series[0].y[7] = f64::NEG_INFINITY;
        let err = panels(&path, Format::Svg, "t", 2, 2, &data).unwrap_err();
        match &err {
            PlotError::NonFinite { series, index } => {
                assert_eq!(series, "Nozzle deflection / beta");
                assert_eq!(*index, 7);
            }
            other => panic!("{other:?}"),
        }
        assert!(err.to_string().contains("beta"), "{err}");

        let mut data = panel_data();
        data[0].series[1].x[3] = f64::NAN;
        let err = panels(&path, Format::Png, "t", 2, 2, &data).unwrap_err();
        assert!(err.to_string().contains("Attitude step / zeta 0.7"), "{err}");

        let mut data = panel_data();
        data[2].series[0].y.pop();
        assert!(matches!(panels(&path, Format::Png, "t", 2, 2, &data), Err(PlotError::LengthMismatch { .. })));
        let mut data = panel_data();
        data[2].series[0].x.clear();
        data[2].series[0].y.clear();
        assert!(matches!(panels(&path, Format::Png, "t", 2, 2, &data), Err(PlotError::EmptyData(_))));
        let mut data = panel_data();
        data[0].series.clear();
        assert!(matches!(panels(&path, Format::Png, "t", 2, 2, &data), Err(PlotError::EmptyData(_))));
        assert!(matches!(panels(&path, Format::Png, "t", 2, 2, &[]), Err(PlotError::EmptyData(_))));
        let data = panel_data();
        for (rows, cols) in [(1, 2), (0, 3), (3, 0), (1000, 1)] {
            assert!(
                matches!(panels(&path, Format::Png, "t", rows, cols, &data), Err(PlotError::InvalidArgument(_))),
                "{rows} x {cols}"
            );
        }
        assert!(listing(&dir).is_empty());
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn failed_write_leaves_nothing_behind() {
        let dir = scratch_dir("atomic");
        let data = panel_data();
        // The target is an existing directory: drawing succeeds, the final
        // rename fails, and the temporary file must be gone.
        let target = dir.join("occupied");
        fs::create_dir(&target).unwrap();
        fs::write(target.join("keep"), b"x").unwrap();
        for format in [Format::Png, Format::Svg] {
            let err = panels(&target, format, "t", 2, 2, &data).unwrap_err();
            assert!(matches!(err, PlotError::Io { .. }), "{err:?}");
            assert_eq!(listing(&dir), ["occupied"]);
        }
        // A missing directory: the temporary file cannot even be created.
        let missing = dir.join("no_such_dir").join("x.png");
        let err = pole_map(&missing, Format::Png, "t", &poles(), None).unwrap_err();
        assert!(matches!(err, PlotError::Backend(_)), "{err:?}");
        let err = pole_map(&missing.with_extension("svg"), Format::Svg, "t", &poles(), None).unwrap_err();
        assert!(matches!(err, PlotError::Io { .. }), "{err:?}");
        assert_eq!(listing(&dir), ["occupied"]);

        // An existing plot is replaced only by a complete new one.
        let path = dir.join("plot.svg");
        fs::write(&path, "old").unwrap();
        let mut bad = poles();
        bad[0].poles[0].re = f64::NAN;
        assert!(pole_map(&path, Format::Svg, "new", &bad, None).is_err());
        assert_eq!(fs::read_to_string(&path).unwrap(), "old");
        pole_map(&path, Format::Svg, "new", &poles(), None).unwrap();
        assert!(fs::read_to_string(&path).unwrap().contains("new"));
        fs::remove_dir_all(&dir).unwrap();
    }

    /// Renders into an in-memory bitmap and checks that the title band holds
    /// dark (text) pixels: the embedded font is registered and rasterised.
    #[test]
    fn text_is_rasterised() {
        ensure_font().unwrap();
        let figure = PoleMap { title: "Title text", series: &poles(), x_range: (-45.0, 5.0), y_range: (-30.0, 30.0) };
        let (w, h) = figure.size();
        let mut buf = vec![0u8; (w * h * 3) as usize];
        {
            let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
            root.fill(&WHITE).unwrap();
            figure.draw(&root).unwrap();
            root.present().unwrap();
        }
        // Rows 20..60 hold only the caption.
        let dark = buf[(20 * w * 3) as usize..(60 * w * 3) as usize]
            .chunks(3)
            .filter(|px| px.iter().all(|&c| c < 100))
            .count();
        assert!(dark > 200, "only {dark} dark pixels in the title band");
    }
}
