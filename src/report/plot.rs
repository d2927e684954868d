//! PNG pictures: heatmaps of a response over two factors (colour bar,
//! contour lines, marked points), maps of a categorical field (the most
//! influential factor), and the time series of one run. Text is drawn with
//! the DejaVu Sans font shipped in `assets/fonts` (no system fonts needed);
//! each picture is rendered in memory and written whole or not at all.

use std::ops::Range;
use std::path::Path;
use std::sync::Once;

use plotters::coord::Shift;
use plotters::coord::ranged1d::ValueFormatter;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::colors::colormaps::ViridisRGB;
use plotters::style::register_font;
use thiserror::Error;

use crate::results::AtomicFile;

/// Picture size of the maps, pixels.
pub const MAP_SIZE: (u32, u32) = (900, 700);
/// Picture size of the time series, pixels.
pub const TRACE_SIZE: (u32, u32) = (1000, 1300);

const FONT: &str = "sans-serif";

#[derive(Debug, Error)]
#[error("{path}: {message}")]
pub struct PlotError {
    pub path: String,
    pub message: String,
}

/// Registers the shipped font once per process.
fn font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
        if register_font(FONT, FontStyle::Normal, bytes).is_err() {
            unreachable!("the shipped font parses");
        }
    });
}

/// The colour of a value at fraction `t` of the colour bar (viridis).
pub fn colour(t: f64) -> RGBColor {
    ViridisRGB.get_color(t.clamp(0.0, 1.0) as f32)
}

/// Cells without a value (failed runs, events that did not occur).
pub const NO_VALUE: RGBColor = RGBColor(200, 200, 200);

/// Where a chart's data rectangle lies in the picture.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// Pixel columns and rows of the data rectangle's edges (left, right), (top, bottom).
    pub px: (i32, i32),
    pub py: (i32, i32),
    /// The data ranges along x and y.
    pub x: (f64, f64),
    pub y: (f64, f64),
}

impl Frame {
    /// The pixel of a data point.
    pub fn pixel(&self, x: f64, y: f64) -> (i32, i32) {
        let fx = (x - self.x.0) / (self.x.1 - self.x.0);
        let fy = (y - self.y.0) / (self.y.1 - self.y.0);
        (
            (self.px.0 as f64 + fx * (self.px.1 - self.px.0) as f64).round() as i32,
            (self.py.1 as f64 - fy * (self.py.1 - self.py.0) as f64).round() as i32,
        )
    }
}

/// A point to mark on a map.
#[derive(Clone, Debug)]
pub struct Mark {
    pub x: f64,
    pub y: f64,
    pub label: String,
}

/// A field over two factors' levels: `values[i·ny + j]` at (xs[i], ys[j]).
#[derive(Clone, Debug)]
pub struct Axes<'a> {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub xs: &'a [f64],
    pub ys: &'a [f64],
}

impl Axes<'_> {
    /// Cell edges: halfway between levels, half a step beyond the ends.
    fn edges(levels: &[f64]) -> Vec<f64> {
        let n = levels.len();
        if n == 1 {
            return vec![levels[0] - 0.5, levels[0] + 0.5];
        }
        let mut e = Vec::with_capacity(n + 1);
        e.push(levels[0] - 0.5 * (levels[1] - levels[0]));
        for w in levels.windows(2) {
            e.push(0.5 * (w[0] + w[1]));
        }
        e.push(levels[n - 1] + 0.5 * (levels[n - 1] - levels[n - 2]));
        e
    }
}

fn failed(path: &Path) -> impl Fn(String) -> PlotError + '_ {
    move |message| PlotError {
        path: path.display().to_string(),
        message,
    }
}

/// Renders `draw` on a white picture of `size` and writes it as PNG.
fn render(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&Area) -> Result<(), String>,
) -> Result<(), PlotError> {
    font();
    let fail = failed(path);
    let mut rgb = vec![255u8; size.0 as usize * size.1 as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
        draw(&root).map_err(&fail)?;
        root.present().map_err(|e| fail(e.to_string()))?;
    }
    let mut png_bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut png_bytes, size.0, size.1);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc.write_header().map_err(|e| fail(e.to_string()))?;
        w.write_image_data(&rgb).map_err(|e| fail(e.to_string()))?;
    }
    AtomicFile::write(path, &png_bytes).map_err(|e| fail(e.to_string()))
}

fn err(e: impl std::fmt::Display) -> String {
    e.to_string()
}

/// A tick label: at most six decimals, trailing zeros dropped (1200000, 0.25).
fn tick(v: &f64) -> String {
    let s = format!("{v:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.into() }
}

type Chart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The fixed layout of a map, in pixels: title band, outer margin, label
/// areas and the colour bar (or legend) column. No size depends on text, so
/// [`map_frame`] knows where every cell lies without drawing.
const TITLE_H: u32 = 36;
const MARGIN: u32 = 12;
const X_LABELS: u32 = 50;
const Y_LABELS: u32 = 80;
const SIDE_W: u32 = 170;

type Area<'b> = DrawingArea<BitMapBackend<'b>, Shift>;

/// The title band, the chart's area and the side column of a map.
fn map_areas<'b>(root: &Area<'b>) -> (Area<'b>, Area<'b>, Area<'b>) {
    let (title, body) = root.split_vertically(TITLE_H);
    let (main, side) = body.split_horizontally(MAP_SIZE.0 - SIDE_W);
    (title, main, side)
}

/// The chart of a map over its cell edges (nothing drawn yet).
fn map_chart<'a, 'b>(main: &'a Area<'b>, axes: &Axes) -> Result<Chart<'a, 'b>, String> {
    let (ex, ey) = (Axes::edges(axes.xs), Axes::edges(axes.ys));
    let x: Range<f64> = ex[0]..ex[ex.len() - 1];
    let y: Range<f64> = ey[0]..ey[ey.len() - 1];
    ChartBuilder::on(main)
        .margin(MARGIN)
        .x_label_area_size(X_LABELS)
        .y_label_area_size(Y_LABELS)
        .build_cartesian_2d(x, y)
        .map_err(err)
}

/// Draws the title and the axes of a map.
fn map_axes(title: &Area, chart: &mut Chart, axes: &Axes) -> Result<(), String> {
    title
        .draw(&Text::new(
            axes.title.clone(),
            (MARGIN as i32, 8),
            (FONT, 18),
        ))
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(&axes.x_label)
        .y_desc(&axes.y_label)
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 16))
        .draw()
        .map_err(err)
}

/// Where the cells of a map over `xs` × `ys` lie in its picture (the same
/// layout [`heatmap`] and [`categories`] draw).
pub fn map_frame(xs: &[f64], ys: &[f64]) -> Frame {
    let axes = Axes {
        title: String::new(),
        x_label: String::new(),
        y_label: String::new(),
        xs,
        ys,
    };
    let mut scratch = vec![0u8; MAP_SIZE.0 as usize * MAP_SIZE.1 as usize * 3];
    let root = BitMapBackend::with_buffer(&mut scratch, MAP_SIZE).into_drawing_area();
    let (_, main, _) = map_areas(&root);
    let chart = map_chart(&main, &axes).expect("a chart over finite ranges");
    let (ex, ey) = (Axes::edges(xs), Axes::edges(ys));
    let (x0, x1, y0, y1) = (ex[0], ex[ex.len() - 1], ey[0], ey[ey.len() - 1]);
    let top_left = chart.backend_coord(&(x0, y1));
    let bottom_right = chart.backend_coord(&(x1, y0));
    Frame {
        px: (top_left.0, bottom_right.0),
        py: (top_left.1, bottom_right.1),
        x: (x0, x1),
        y: (y0, y1),
    }
}

/// Fills every cell with `fill(i, j)`.
fn cells(
    chart: &mut Chart,
    axes: &Axes,
    fill: &dyn Fn(usize, usize) -> RGBColor,
) -> Result<(), String> {
    let (ex, ey) = (Axes::edges(axes.xs), Axes::edges(axes.ys));
    let ny = axes.ys.len();
    chart
        .draw_series((0..axes.xs.len() * ny).map(|c| {
            let (i, j) = (c / ny, c % ny);
            Rectangle::new(
                [(ex[i], ey[j]), (ex[i + 1], ey[j + 1])],
                fill(i, j).filled(),
            )
        }))
        .map_err(err)?;
    Ok(())
}

/// A heatmap of `values` (`values[i·ny + j]` at (xs[i], ys[j])) with a colour
/// bar named `bar_label`, contour lines at ten levels and the `marks`.
pub fn heatmap(
    path: &Path,
    axes: &Axes,
    values: &[Option<f64>],
    bar_label: &str,
    marks: &[Mark],
) -> Result<(), PlotError> {
    let known = values.iter().flatten().copied();
    let lo = known.clone().fold(f64::INFINITY, f64::min);
    let hi = known.fold(f64::NEG_INFINITY, f64::max);
    let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) };
    // A constant field takes the middle of the bar.
    let span = if hi > lo { hi - lo } else { 1.0 };
    let t = |v: f64| if hi > lo { (v - lo) / span } else { 0.5 };
    let ny = axes.ys.len();
    render(path, MAP_SIZE, |root| {
        root.fill(&WHITE).map_err(err)?;
        let (title, main, bar) = map_areas(root);
        let mut chart = map_chart(&main, axes)?;
        map_axes(&title, &mut chart, axes)?;
        cells(&mut chart, axes, &|i, j| {
            values[i * ny + j].map_or(NO_VALUE, |v| colour(t(v)))
        })?;
        if hi > lo {
            let levels: Vec<f64> = (1..=10).map(|k| lo + span * k as f64 / 11.0).collect();
            let segments = contours(axes.xs, axes.ys, values, &levels);
            chart
                .draw_series(
                    segments.into_iter().map(|s| {
                        PathElement::new(vec![s[0], s[1]], WHITE.mix(0.7).stroke_width(1))
                    }),
                )
                .map_err(err)?;
        }
        let (ex, ey) = (Axes::edges(axes.xs), Axes::edges(axes.ys));
        for m in marks {
            chart
                .draw_series(std::iter::once(Cross::new(
                    (m.x, m.y),
                    9,
                    RED.stroke_width(3),
                )))
                .map_err(err)?;
            // The label on the side of the mark with room for it (about 8
            // pixels a character at this size).
            let width = 8 * m.label.chars().count() as i32;
            let dx = if 2.0 * m.x > ex[0] + ex[ex.len() - 1] {
                -12 - width
            } else {
                12
            };
            let dy = if 2.0 * m.y > ey[0] + ey[ey.len() - 1] {
                10
            } else {
                -26
            };
            chart
                .draw_series(std::iter::once(
                    EmptyElement::at((m.x, m.y))
                        + Text::new(
                            m.label.clone(),
                            (dx, dy),
                            (FONT, 15).into_font().color(&RED),
                        ),
                ))
                .map_err(err)?;
        }
        colour_bar(&bar, lo, hi, bar_label)?;
        Ok(())
    })
}

/// A vertical colour bar from `lo` to `hi`, named `label`.
fn colour_bar(area: &Area, lo: f64, hi: f64, label: &str) -> Result<(), String> {
    let (lo, hi) = if hi > lo {
        (lo, hi)
    } else {
        (lo - 0.5, lo + 0.5)
    };
    let mut chart = ChartBuilder::on(area)
        .margin_top(MARGIN)
        .margin_bottom(MARGIN + X_LABELS)
        .margin_right(8)
        .set_label_area_size(LabelAreaPosition::Right, 100)
        .build_cartesian_2d(0.0..1.0, lo..hi)
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc(label)
        .y_label_formatter(&tick)
        .label_style((FONT, 13))
        .axis_desc_style((FONT, 15))
        .draw()
        .map_err(err)?;
    let steps = 256;
    let h = (hi - lo) / steps as f64;
    chart
        .draw_series((0..steps).map(|k| {
            let v = lo + h * k as f64;
            Rectangle::new(
                [(0.0, v), (1.0, v + h)],
                colour((k as f64 + 0.5) / steps as f64).filled(),
            )
        }))
        .map_err(err)?;
    Ok(())
}

/// Contour segments of `values` at `levels` by marching squares over the
/// squares of four neighbouring levels; each crossing is placed by linear
/// interpolation along the square's edge, and a saddle is resolved by the
/// square's mean. Squares with a missing corner draw nothing.
pub fn contours(
    xs: &[f64],
    ys: &[f64],
    values: &[Option<f64>],
    levels: &[f64],
) -> Vec<[(f64, f64); 2]> {
    let ny = ys.len();
    let mut out = Vec::new();
    for i in 0..xs.len().saturating_sub(1) {
        for j in 0..ny.saturating_sub(1) {
            // Corners counter-clockwise from (i, j).
            let c = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)];
            let Some(v) = c
                .iter()
                .map(|&(a, b)| values[a * ny + b])
                .collect::<Option<Vec<f64>>>()
            else {
                continue;
            };
            let p = |k: usize| (xs[c[k].0], ys[c[k].1]);
            for &level in levels {
                // The crossing on edge k (corner k to corner k + 1), if any.
                let cross = |k: usize| -> Option<(f64, f64)> {
                    let (a, b) = (v[k], v[(k + 1) % 4]);
                    if (a >= level) == (b >= level) {
                        return None;
                    }
                    let s = (level - a) / (b - a);
                    let (pa, pb) = (p(k), p((k + 1) % 4));
                    Some((pa.0 + s * (pb.0 - pa.0), pa.1 + s * (pb.1 - pa.1)))
                };
                let hits: Vec<(usize, (f64, f64))> =
                    (0..4).filter_map(|k| cross(k).map(|q| (k, q))).collect();
                match hits.as_slice() {
                    [(_, a), (_, b)] => out.push([*a, *b]),
                    [(k0, a), (_, b), (_, c), (_, d)] => {
                        // Saddle: corners 0 and 2 lie on one side of the
                        // level, 1 and 3 on the other. The side the mean is
                        // on joins its two corners through the centre, so
                        // the lines cut off the other two.
                        let mean_above = v.iter().sum::<f64>() / 4.0 >= level;
                        if mean_above == (v[*k0] >= level) {
                            out.push([*a, *b]); // around corner 1
                            out.push([*c, *d]); // around corner 3
                        } else {
                            out.push([*d, *a]); // around corner 0
                            out.push([*b, *c]); // around corner 2
                        }
                    }
                    _ => {}
                }
            }
        }
    }
    out
}

/// Distinct colours for categories (Okabe–Ito, safe for colour blindness).
pub const CATEGORY: [RGBColor; 8] = [
    RGBColor(0, 114, 178),
    RGBColor(230, 159, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(86, 180, 233),
    RGBColor(213, 94, 0),
    RGBColor(240, 228, 66),
    RGBColor(0, 0, 0),
];

/// A map of categories (`cells[i·ny + j]` indexes `names`), with a legend
/// under a one-line `note`.
pub fn categories(
    path: &Path,
    axes: &Axes,
    cells_of: &[Option<usize>],
    names: &[String],
    note: &str,
) -> Result<(), PlotError> {
    let ny = axes.ys.len();
    let pick = |k: usize| CATEGORY[k % CATEGORY.len()];
    render(path, MAP_SIZE, |root| {
        root.fill(&WHITE).map_err(err)?;
        let (title, main, legend) = map_areas(root);
        let mut chart = map_chart(&main, axes)?;
        map_axes(&title, &mut chart, axes)?;
        cells(&mut chart, axes, &|i, j| {
            cells_of[i * ny + j].map_or(NO_VALUE, pick)
        })?;
        legend
            .draw(&Text::new(note.to_string(), (10, 20), (FONT, 12)))
            .map_err(err)?;
        for (k, name) in names.iter().enumerate() {
            let y = 60 + 30 * k as i32;
            legend
                .draw(&Rectangle::new([(10, y), (30, y + 18)], pick(k).filled()))
                .map_err(err)?;
            legend
                .draw(&Text::new(name.clone(), (38, y), (FONT, 15)))
                .map_err(err)?;
        }
        Ok(())
    })
}

/// One panel of a time series: curves sharing a unit.
pub struct Panel {
    pub label: String,
    pub curves: Vec<(String, Vec<f64>)>,
}

/// A vertical line at an event.
pub struct Event {
    pub t: f64,
    pub label: String,
}

/// The time series of one run: panels stacked over a shared time axis, the
/// response windows shaded and the events marked.
pub fn traces(
    path: &Path,
    title: &str,
    t: &[f64],
    panels: &[Panel],
    windows: &[(String, [f64; 2])],
    events: &[Event],
) -> Result<(), PlotError> {
    let t0 = t.first().copied().unwrap_or(0.0);
    let t1 = t.last().copied().unwrap_or(1.0).max(t0 + 1e-9);
    render(path, TRACE_SIZE, |root| {
        root.fill(&WHITE).map_err(err)?;
        let root = root.titled(title, (FONT, 22)).map_err(err)?;
        let rows = root.split_evenly((panels.len(), 1));
        for (k, (area, panel)) in rows.iter().zip(panels).enumerate() {
            let all = panel
                .curves
                .iter()
                .flat_map(|(_, v)| v.iter().copied())
                .filter(|v| v.is_finite());
            let lo = all.clone().fold(f64::INFINITY, f64::min);
            let hi = all.fold(f64::NEG_INFINITY, f64::max);
            let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) };
            let pad = if hi > lo {
                0.06 * (hi - lo)
            } else {
                0.5 * lo.abs().max(1.0)
            };
            let (lo, hi) = (lo - pad, hi + pad);
            let last = k + 1 == panels.len();
            let mut chart = ChartBuilder::on(area)
                .margin(8)
                .x_label_area_size(if last { 40 } else { 8 })
                .y_label_area_size(90)
                .build_cartesian_2d(t0..t1, lo..hi)
                .map_err(err)?;
            let mut mesh = chart.configure_mesh();
            mesh.y_desc(&panel.label)
                .x_label_formatter(&tick)
                .y_label_formatter(&tick)
                .label_style((FONT, 13))
                .axis_desc_style((FONT, 14))
                .light_line_style(WHITE.mix(0.0));
            if last {
                mesh.x_desc("t, s");
            } else {
                mesh.x_labels(0);
            }
            mesh.draw().map_err(err)?;
            for (w, (name, span)) in windows.iter().enumerate() {
                let tint = CATEGORY[w % CATEGORY.len()];
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(span[0], lo), (span[1], hi)],
                        tint.mix(0.10).filled(),
                    )))
                    .map_err(err)?;
                if k == 0 {
                    chart
                        .draw_series(std::iter::once(
                            EmptyElement::at((span[1], hi))
                                + Text::new(
                                    format!("{name} window"),
                                    (-90, 4),
                                    (FONT, 12).into_font().color(&tint),
                                ),
                        ))
                        .map_err(err)?;
                }
            }
            for (n, e) in events.iter().enumerate() {
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        vec![(e.t, lo), (e.t, hi)],
                        BLACK.mix(0.45).stroke_width(1),
                    )))
                    .map_err(err)?;
                if k == 0 {
                    // Staggered, as events of one shift lie close together.
                    let dy = 20 + 14 * (n % 3) as i32;
                    chart
                        .draw_series(std::iter::once(
                            EmptyElement::at((e.t, hi))
                                + Text::new(e.label.clone(), (3, dy), (FONT, 12)),
                        ))
                        .map_err(err)?;
                }
            }
            for (c, (name, v)) in panel.curves.iter().enumerate() {
                let colour = CATEGORY[c % CATEGORY.len()];
                chart
                    .draw_series(LineSeries::new(
                        t.iter()
                            .copied()
                            .zip(v.iter().copied())
                            .filter(|p| p.1.is_finite()),
                        colour.stroke_width(2),
                    ))
                    .map_err(err)?
                    .label(name.clone())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2))
                    });
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperLeft)
                .label_font((FONT, 13))
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK.mix(0.3))
                .draw()
                .map_err(err)?;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn contours_of_a_plane_are_straight_lines_where_it_crosses_the_level() {
        // y = x + 2·y on a 5 × 4 lattice; the level 3 crosses at x = 3 − 2y.
        let xs = [0.0, 1.0, 2.0, 3.0, 4.0];
        let ys = [0.0, 0.5, 1.0, 1.5];
        let values: Vec<Option<f64>> = xs
            .iter()
            .flat_map(|x| ys.iter().map(move |y| Some(x + 2.0 * y)))
            .collect();
        let segs = contours(&xs, &ys, &values, &[3.0]);
        assert!(!segs.is_empty());
        for s in &segs {
            for (x, y) in s {
                assert!(
                    (x + 2.0 * y - 3.0).abs() < 1e-12,
                    "({x}, {y}) off the level"
                );
            }
        }
    }

    #[test]
    fn a_missing_corner_draws_no_contour_there() {
        let xs = [0.0, 1.0];
        let ys = [0.0, 1.0];
        let values = [Some(0.0), Some(1.0), None, Some(1.0)];
        assert!(contours(&xs, &ys, &values, &[0.5]).is_empty());
    }
}

/// One line of a log-log chart: labelled points (x, y, point label).
#[derive(Clone, Debug)]
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64, String)>,
}

/// A log-log chart of lines through labelled points (the work-precision
/// diagram: error against runs/s, one line per backend and precision).
pub fn log_log(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> Result<(), PlotError> {
    let all = || series.iter().flat_map(|s| s.points.iter());
    let positive = |v: f64| v.is_finite() && v > 0.0;
    let range = |vals: Vec<f64>| {
        let lo = vals
            .iter()
            .copied()
            .filter(|v| positive(*v))
            .fold(f64::INFINITY, f64::min);
        let hi = vals
            .iter()
            .copied()
            .filter(|v| positive(*v))
            .fold(0.0, f64::max);
        if lo.is_finite() {
            (lo / 2.0, hi * 2.0)
        } else {
            (1e-6, 1.0)
        }
    };
    let (x0, x1) = range(all().map(|p| p.0).collect());
    let (y0, y1) = range(all().map(|p| p.1).collect());
    render(path, MAP_SIZE, |root| {
        root.fill(&WHITE).map_err(err)?;
        let mut chart = ChartBuilder::on(root)
            .caption(title, (FONT, 20))
            .margin(16)
            .x_label_area_size(50)
            .y_label_area_size(80)
            .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .x_label_formatter(&tick)
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .label_style((FONT, 13))
            .axis_desc_style((FONT, 14))
            .draw()
            .map_err(err)?;
        for (k, s) in series.iter().enumerate() {
            let c = CATEGORY[k % CATEGORY.len()];
            let pts: Vec<(f64, f64)> = s
                .points
                .iter()
                .filter(|p| positive(p.0) && positive(p.1))
                .map(|p| (p.0, p.1))
                .collect();
            chart
                .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))
                .map_err(err)?
                .label(&s.name)
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], c.stroke_width(2)));
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 4, c.filled())))
                .map_err(err)?;
            chart
                .draw_series(
                    s.points
                        .iter()
                        .filter(|p| positive(p.0) && positive(p.1))
                        .map(|p| {
                            Text::new(
                                p.2.clone(),
                                (p.0, p.1),
                                (FONT, 12).into_font().color(&BLACK),
                            )
                        }),
                )
                .map_err(err)?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font((FONT, 14))
            .draw()
            .map_err(err)
    })
}

/// Empirical distribution functions, one step line per sample: F(x) = the
/// share of the sample at or below x (the robust comparison's pictures).
pub fn ecdf(
    path: &Path,
    title: &str,
    x_label: &str,
    samples: &[(String, Vec<f64>)],
) -> Result<(), PlotError> {
    let all = || samples.iter().flat_map(|s| s.1.iter().copied());
    let lo = all().fold(f64::INFINITY, f64::min);
    let hi = all().fold(f64::NEG_INFINITY, f64::max);
    let (x0, x1) = if lo.is_finite() && hi > lo {
        let pad = 0.03 * (hi - lo);
        (lo - pad, hi + pad)
    } else if lo.is_finite() {
        (lo - 0.5 * lo.abs().max(1.0), lo + 0.5 * lo.abs().max(1.0))
    } else {
        (0.0, 1.0)
    };
    render(path, MAP_SIZE, |root| {
        root.fill(&WHITE).map_err(err)?;
        let mut chart = ChartBuilder::on(root)
            .caption(title, (FONT, 20))
            .margin(16)
            .x_label_area_size(50)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, 0.0..1.0)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc("share of draws at or below")
            .x_label_formatter(&tick)
            .label_style((FONT, 13))
            .axis_desc_style((FONT, 14))
            .draw()
            .map_err(err)?;
        for (k, (name, values)) in samples.iter().enumerate() {
            let c = CATEGORY[k % CATEGORY.len()];
            let mut v = values.clone();
            v.sort_by(f64::total_cmp);
            let n = v.len() as f64;
            let mut pts = vec![(x0, 0.0)];
            for (i, &x) in v.iter().enumerate() {
                pts.push((x, i as f64 / n));
                pts.push((x, (i + 1) as f64 / n));
            }
            pts.push((x1, 1.0));
            chart
                .draw_series(LineSeries::new(pts, c.stroke_width(2)))
                .map_err(err)?
                .label(name)
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], c.stroke_width(2)));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font((FONT, 14))
            .draw()
            .map_err(err)
    })
}

/// How a curve of a [`chart`] is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Style {
    Line,
    Dots,
    LineDots,
    /// A thin grey reference line (y = x, a threshold).
    Reference,
}

/// One curve of a [`chart`].
#[derive(Clone, Debug)]
pub struct Curve {
    pub name: String,
    pub points: Vec<(f64, f64)>,
    pub style: Style,
}

/// An x–y chart of curves (lines, points or both, and grey reference
/// lines), y on a log scale with `log_y`; non-finite points are left out.
pub fn chart(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    curves: &[Curve],
    log_y: bool,
) -> Result<(), PlotError> {
    let ok = |p: &(f64, f64)| p.0.is_finite() && p.1.is_finite() && (!log_y || p.1 > 0.0);
    let all: Vec<(f64, f64)> = curves
        .iter()
        .flat_map(|c| c.points.iter().copied())
        .filter(ok)
        .collect();
    let span = |v: Vec<f64>| {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if !lo.is_finite() {
            (0.0, 1.0)
        } else if hi > lo {
            let pad = 0.04 * (hi - lo);
            (lo - pad, hi + pad)
        } else {
            let w = 0.5 * lo.abs().max(1.0);
            (lo - w, lo + w)
        }
    };
    let (x0, x1) = span(all.iter().map(|p| p.0).collect());
    let (y0, y1) = if log_y {
        let lo = all.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
        let hi = all.iter().map(|p| p.1).fold(0.0, f64::max);
        if lo.is_finite() && hi > 0.0 {
            (lo / 1.5, hi * 1.5)
        } else {
            (1e-3, 1.0)
        }
    } else {
        span(all.iter().map(|p| p.1).collect())
    };
    render(path, MAP_SIZE, |root| {
        root.fill(&WHITE).map_err(err)?;
        let mut builder = ChartBuilder::on(root);
        builder
            .caption(title, (FONT, 20))
            .margin(16)
            .x_label_area_size(50)
            .y_label_area_size(80);
        let axes = ChartAxes {
            x_label,
            y_label,
            y_tick: if log_y {
                &|v| format!("{v:.1e}")
            } else {
                &tick
            },
        };
        if log_y {
            let mut chart = builder
                .build_cartesian_2d(x0..x1, (y0..y1).log_scale())
                .map_err(err)?;
            draw_curves(&mut chart, &axes, curves, &ok)
        } else {
            let mut chart = builder.build_cartesian_2d(x0..x1, y0..y1).map_err(err)?;
            draw_curves(&mut chart, &axes, curves, &ok)
        }
    })
}

/// The axis descriptions of a [`chart`] and its y ticks' format.
struct ChartAxes<'a> {
    x_label: &'a str,
    y_label: &'a str,
    y_tick: &'a dyn Fn(&f64) -> String,
}

/// The mesh, curves and legend of a [`chart`], on either kind of y axis.
fn draw_curves<'a, X, Y>(
    chart: &mut ChartContext<'a, BitMapBackend<'a>, Cartesian2d<X, Y>>,
    axes: &ChartAxes,
    curves: &[Curve],
    ok: &dyn Fn(&(f64, f64)) -> bool,
) -> Result<(), String>
where
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    chart
        .configure_mesh()
        .x_desc(axes.x_label)
        .y_desc(axes.y_label)
        .x_label_formatter(&tick)
        .y_label_formatter(axes.y_tick)
        .label_style((FONT, 13))
        .axis_desc_style((FONT, 14))
        .draw()
        .map_err(err)?;
    let mut k = 0;
    for c in curves {
        let pts: Vec<(f64, f64)> = c.points.iter().copied().filter(|p| ok(p)).collect();
        let colour = if c.style == Style::Reference {
            RGBColor(150, 150, 150)
        } else {
            k += 1;
            CATEGORY[(k - 1) % CATEGORY.len()]
        };
        let width = if c.style == Style::Reference { 1 } else { 2 };
        if matches!(c.style, Style::Line | Style::LineDots | Style::Reference) {
            chart
                .draw_series(LineSeries::new(pts.clone(), colour.stroke_width(width)))
                .map_err(err)?
                .label(&c.name)
                .legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 20, y)], colour.stroke_width(width))
                });
        }
        if matches!(c.style, Style::Dots | Style::LineDots) {
            let series = chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 4, colour.filled())))
                .map_err(err)?;
            if c.style == Style::Dots {
                series
                    .label(&c.name)
                    .legend(move |(x, y)| Circle::new((x + 10, y), 4, colour.filled()));
            }
        }
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font((FONT, 14))
        .draw()
        .map_err(err)
}
