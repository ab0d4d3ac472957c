//! Labelled scatter plot: one marker per point, a short label beside it,
//! one marker shape and colour per series (for maps such as the paper's
//! Inaccuracy-versus-Consumption map, Figure 5-2).

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::{
    backend_error, colour, draw_mesh, render, split_legend, titled, ChartSize, Extent, Figure, Format, PlotError, FONT,
};

/// One point of a [`ScatterSeries`].
#[derive(Debug, Clone, PartialEq)]
pub struct LabelledPoint {
    pub x: f64,
    pub y: f64,
    /// Text written beside the marker (e.g. a run number).
    pub label: String,
}

/// The points of one series, drawn with one marker and colour.
#[derive(Debug, Clone, PartialEq)]
pub struct ScatterSeries {
    /// Legend text.
    pub label: String,
    pub points: Vec<LabelledPoint>,
}

/// Scatter-plot size, px.
const SCATTER_SIZE: (u32, u32) = (1000, 800);
/// Marker size, px.
const MARKER: i32 = 6;
/// Points of one series closer than this on the image share one label
/// ("0,2,3"), so that coincident points stay readable, px.
const MERGE_PX: i32 = 7;

struct Scatter<'a> {
    title: &'a str,
    x_label: &'a str,
    y_label: &'a str,
    series: &'a [ScatterSeries],
    x_range: (f64, f64),
    y_range: (f64, f64),
}

/// Labels of the points of one series, merged where markers coincide on
/// the image: (marker pixel of the first, "a,b,c").
fn merged_labels(pixels: &[(i32, i32)], points: &[LabelledPoint]) -> Vec<((i32, i32), String)> {
    let mut clusters: Vec<((i32, i32), Vec<&str>)> = Vec::new();
    for (px, p) in pixels.iter().zip(points) {
        let near = clusters.iter_mut().find(|(c, _)| (c.0 - px.0).abs() <= MERGE_PX && (c.1 - px.1).abs() <= MERGE_PX);
        match near {
            Some((_, labels)) => labels.push(&p.label),
            None => clusters.push((*px, vec![&p.label])),
        }
    }
    clusters.into_iter().map(|(at, labels)| (at, labels.join(","))).collect()
}

/// A label to place: its series, its marker's pixel, its text size.
struct LabelBox {
    series: usize,
    anchor: (i32, i32),
    size: (i32, i32),
}

/// `[x0, y0, x1, y1]`, px.
type Rect = [i32; 4];

fn overlap(a: &Rect, b: &Rect) -> i64 {
    let w = (a[2].min(b[2]) - a[0].max(b[0])).max(0);
    let h = (a[3].min(b[3]) - a[1].max(b[1])).max(0);
    i64::from(w) * i64::from(h)
}

/// Top-left corners of the labels, placed greedily in order: each takes the
/// first of eight positions around its marker (above right first for even
/// series, below right first for odd ones) that covers no marker and no
/// label already placed, or else the one covering the least area.
fn place_labels(markers: &[(i32, i32)], labels: &[LabelBox]) -> Vec<(i32, i32)> {
    let gap = MARKER + 2;
    let mut taken: Vec<Rect> = markers.iter().map(|&(x, y)| [x - MARKER, y - MARKER, x + MARKER, y + MARKER]).collect();
    let mut out = Vec::with_capacity(labels.len());
    for l in labels {
        let ((x, y), (w, h)) = (l.anchor, l.size);
        let mut candidates = [
            (x + gap, y - gap - h),
            (x + gap, y + gap),
            (x - gap - w, y - gap - h),
            (x - gap - w, y + gap),
            (x + gap + 1, y - h / 2),
            (x - gap - 1 - w, y - h / 2),
            (x - w / 2, y - gap - 1 - h),
            (x - w / 2, y + gap + 1),
        ];
        if l.series % 2 == 1 {
            candidates.swap(0, 1);
            candidates.swap(2, 3);
        }
        let rect = |(cx, cy): (i32, i32)| [cx, cy, cx + w, cy + h];
        let cost = |c: (i32, i32)| taken.iter().map(|t| overlap(&rect(c), t)).sum::<i64>();
        let best = candidates.iter().copied().min_by_key(|&c| cost(c)).expect("eight candidates");
        let best = candidates.iter().copied().find(|&c| cost(c) == 0).unwrap_or(best);
        taken.push(rect(best));
        out.push(best);
    }
    out
}

impl Figure for Scatter<'_> {
    fn size(&self) -> (u32, u32) {
        SCATTER_SIZE
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        let body = titled(root, self.title, 26)?;
        let (plot, legend) = split_legend(&body, self.series.iter().map(|s| s.label.as_str()), (120, 300))?;
        let mut chart = ChartBuilder::on(&plot)
            .margin(20)
            .x_label_area_size(55)
            .y_label_area_size(80)
            .build_cartesian_2d(self.x_range.0..self.x_range.1, self.y_range.0..self.y_range.1)
            .map_err(backend_error)?;
        draw_mesh(&mut chart, (self.x_label, self.y_label), self.x_range, self.y_range, ChartSize::Figure)?;
        for (i, s) in self.series.iter().enumerate() {
            // series 0, 2, … as filled circles, 1, 3, … as filled triangles
            let style = colour(i).mix(0.9).filled();
            if i % 2 == 0 {
                chart.draw_series(s.points.iter().map(|p| Circle::new((p.x, p.y), MARKER, style)))
            } else {
                chart.draw_series(s.points.iter().map(|p| TriangleMarker::new((p.x, p.y), MARKER + 2, style)))
            }
            .map_err(backend_error)?;
        }
        // labels placed after every marker is known, so that none covers a
        // marker or another label where there is room
        let (bx, by) = plot.get_base_pixel();
        let label_font: TextStyle = (FONT, 15).into();
        let mut markers = Vec::new();
        let mut labels = Vec::new();
        for (i, s) in self.series.iter().enumerate() {
            let pixels: Vec<(i32, i32)> = s
                .points
                .iter()
                .map(|p| {
                    let (x, y) = chart.backend_coord(&(p.x, p.y));
                    (x - bx, y - by)
                })
                .collect();
            markers.extend(pixels.iter().copied());
            for (at, text) in merged_labels(&pixels, &s.points) {
                let (w, h) = plot.estimate_text_size(&text, &label_font).map_err(backend_error)?;
                labels.push((i, at, text, (w as i32, h as i32)));
            }
        }
        let boxes: Vec<LabelBox> =
            labels.iter().map(|(i, at, _, size)| LabelBox { series: *i, anchor: *at, size: *size }).collect();
        let corners = place_labels(&markers, &boxes);
        for ((i, _, text, _), corner) in labels.iter().zip(corners) {
            let text_colour = colour(*i);
            let style = label_font.color(&text_colour).pos(Pos::new(HPos::Left, VPos::Top));
            plot.draw(&Text::new(text.as_str(), corner, &style)).map_err(backend_error)?;
        }
        // legend column right of the plot, top-aligned with its area
        let (_, rows) = chart.plotting_area().get_pixel_range();
        let (_, legend_top) = legend.get_base_pixel();
        let top = rows.start - legend_top;
        let row = 28;
        let legend_font: TextStyle = (FONT, 17).into();
        let text_style = legend_font.pos(Pos::new(HPos::Left, VPos::Center));
        for (i, s) in self.series.iter().enumerate() {
            let y = top + 18 + row * i as i32;
            let at = (16, y);
            let style = colour(i).mix(0.9).filled();
            if i % 2 == 0 {
                legend.draw(&Circle::new(at, MARKER, style)).map_err(backend_error)?;
            } else {
                legend.draw(&TriangleMarker::new(at, MARKER + 2, style)).map_err(backend_error)?;
            }
            legend.draw(&Text::new(s.label.as_str(), (32, y), &text_style)).map_err(backend_error)?;
        }
        let bottom = top + 18 + row * (self.series.len() as i32 - 1) + 18;
        legend
            .draw(&Rectangle::new([(4, top), (legend.dim_in_pixel().0 as i32 - 12, bottom)], BLACK.mix(0.4)))
            .map_err(backend_error)?;
        Ok(())
    }
}

/// Scatter plot of labelled points, one marker shape and colour per series
/// (circles and triangles alternately), the legend in a column on the
/// right. The axes span the points and the origin with a 5 % margin (an
/// index map reads from zero). Points of a series that fall on one spot
/// share one label, joined by commas. 1000 × 800 px.
pub fn labelled_scatter(
    path: &Path,
    format: Format,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[ScatterSeries],
) -> Result<(), PlotError> {
    if series.iter().all(|s| s.points.is_empty()) {
        return Err(PlotError::EmptyData("no scatter point given".into()));
    }
    let mut x = Extent::EMPTY;
    let mut y = Extent::EMPTY;
    x.add(0.0);
    y.add(0.0);
    for s in series {
        if let Some(index) = s.points.iter().position(|p| !(p.x.is_finite() && p.y.is_finite())) {
            return Err(PlotError::NonFinite { series: s.label.clone(), index });
        }
        s.points.iter().for_each(|p| {
            x.add(p.x);
            y.add(p.y);
        });
    }
    render(path, format, &Scatter { title, x_label, y_label, series, x_range: x.padded(), y_range: y.padded() })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(x: f64, y: f64, label: &str) -> LabelledPoint {
        LabelledPoint { x, y, label: label.into() }
    }

    #[test]
    fn coincident_points_share_one_label() {
        let pts = [point(0.0, 0.0, "0"), point(1.0, 1.0, "1"), point(0.0, 0.0, "2")];
        let got = merged_labels(&[(10, 10), (100, 40), (12, 9)], &pts);
        assert_eq!(got, vec![((10, 10), "0,2".to_string()), ((100, 40), "1".to_string())]);
    }

    /// Crowded labels are moved off each other and off the markers; with
    /// room, an even series' label sits above right of its marker.
    #[test]
    fn labels_avoid_markers_and_each_other() {
        let markers = [(100, 100), (104, 96), (108, 100), (300, 300)];
        let labels: Vec<LabelBox> =
            markers.iter().map(|&m| LabelBox { series: 0, anchor: m, size: (20, 14) }).collect();
        let corners = place_labels(&markers, &labels);
        let rects: Vec<Rect> = corners.iter().map(|&(x, y)| [x, y, x + 20, y + 14]).collect();
        for (i, a) in rects.iter().enumerate() {
            for (j, b) in rects.iter().enumerate().skip(i + 1) {
                assert_eq!(overlap(a, b), 0, "labels {i} and {j}: {a:?} {b:?}");
            }
            for &(x, y) in &markers {
                assert_eq!(overlap(a, &[x - MARKER, y - MARKER, x + MARKER, y + MARKER]), 0, "label {i}");
            }
        }
        assert_eq!(corners[3], (300 + MARKER + 2, 300 - MARKER - 2 - 14));
    }

    /// Both formats written; the SVG holds every label, one legend entry per
    /// series; empty and non-finite input refused.
    #[test]
    fn labelled_scatter_writes_png_and_svg() {
        let dir = std::env::temp_dir().join(format!("scatter_test_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let series = vec![
            ScatterSeries { label: "RMC".into(), points: vec![point(0.15, 0.04, "0"), point(0.29, 0.30, "4")] },
            ScatterSeries { label: "NFLC".into(), points: vec![point(0.12, 0.03, "0"), point(0.28, 0.38, "4")] },
        ];
        let svg = dir.join("s.svg");
        labelled_scatter(&svg, Format::Svg, "Inaccuracy vs Consumption", "Consumption", "Inaccuracy", &series).unwrap();
        labelled_scatter(&dir.join("s.png"), Format::Png, "t", "x", "y", &series).unwrap();
        let text = std::fs::read_to_string(&svg).unwrap();
        assert!(text.starts_with("<svg") && text.trim_end().ends_with("</svg>"));
        // plotters writes each text's content on a line of its own
        let texts = |t: &str| text.lines().filter(|l| l.trim() == t).count();
        for t in ["RMC", "NFLC", "Consumption", "Inaccuracy", "0"] {
            assert!(texts(t) >= 1, "{t}");
        }
        assert_eq!(texts("4"), 2, "one label per series");
        assert!(std::fs::metadata(dir.join("s.png")).unwrap().len() > 1000);
        let empty = [ScatterSeries { label: "x".into(), points: vec![] }];
        assert!(matches!(labelled_scatter(&svg, Format::Svg, "t", "x", "y", &empty), Err(PlotError::EmptyData(_))));
        let nan = [ScatterSeries { label: "x".into(), points: vec![point(f64::NAN, 0.0, "0")] }];
        assert!(matches!(
            labelled_scatter(&svg, Format::Svg, "t", "x", "y", &nan),
            Err(PlotError::NonFinite { index: 0, .. })
        ));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
