//! Line-plot figures (SVG or PNG, chosen by the file extension): several panels
//! side by side, each with any number of labelled series, one legend for the
//! figure below the panels and notes under it. Used by the closure comparison
//! plot, the continuum `compare` command, `dem plot` and validation figures.
//!
//! Every series gets a colour from the Okabe–Ito colour-blind-safe palette
//! (Okabe & Ito 2008, "Color Universal Design"; its yellow is left out: it has
//! too little contrast on white), a dash pattern and a marker shape, all by its
//! place in the legend, so that curves lying on top of each other stay
//! distinguishable. The legend sits outside the plot areas, so it covers no
//! curve; lines are clipped to their panel.

use crate::io::paths;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

/// One labelled curve.
#[derive(Clone, Debug, Default)]
pub struct Series {
    pub label: String,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
}

/// One panel (axes) of a figure.
#[derive(Clone, Debug, Default)]
pub struct Panel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    /// Logarithmic y axis (non-positive values are dropped).
    pub log_y: bool,
    /// Logarithmic x axis (non-positive values are dropped).
    pub log_x: bool,
    /// An x interval to shade and name in the legend (e.g. the averaging window).
    pub window: Option<Window>,
}

/// A shaded x interval of a panel.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Window {
    pub label: String,
    pub from: f64,
    pub to: f64,
}

/// A whole figure: title, panels side by side, and notes printed under the legend
/// (what could not be drawn and why, so that a missing curve is never silent).
#[derive(Clone, Debug, Default)]
pub struct Figure {
    pub title: String,
    pub panels: Vec<Panel>,
    pub notes: Vec<String>,
}

/// Why a figure could not be written: one line naming the file.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("{path}: unsupported figure format (use .svg or .png)")]
    Format { path: String },
    #[error("{path}: cannot draw the figure: {message}")]
    Draw { path: String, message: String },
    #[error(transparent)]
    Write(#[from] paths::WriteError),
}

const PANEL_WIDTH: u32 = 520;
const PANEL_HEIGHT: u32 = 440;
const TITLE_HEIGHT: u32 = 34;
/// Height of one legend or note row.
const ROW_HEIGHT: u32 = 20;
/// Legend entry width: sample line and gap, plus an upper bound of the width of one
/// character of the 14 px legend font.
const LEGEND_SAMPLE_WIDTH: u32 = 56;
const LEGEND_CHAR_WIDTH: u32 = 8;

/// Okabe–Ito colours without yellow, in an order whose neighbours differ in hue and
/// lightness: blue, vermillion, bluish green, reddish purple, black, sky blue, orange.
const PALETTE: [(u8, u8, u8); 7] = [
    (0, 114, 178),
    (213, 94, 0),
    (0, 158, 115),
    (204, 121, 167),
    (0, 0, 0),
    (86, 180, 233),
    (230, 159, 0),
];
/// Dash patterns (dash, gap) in pixels; (0, 0) is solid. Four patterns against seven
/// colours: two series share both only 28 places apart.
const DASHES: [(u32, u32); 4] = [(0, 0), (10, 5), (3, 4), (18, 5)];
/// Markers per curve: enough to tell curves apart, few enough not to hide them.
const MARKERS_PER_SERIES: usize = 8;

/// plotters measures text with a registered font; DejaVu Sans is compiled in so
/// figures look the same on every machine, fonts installed or not.
pub fn register_fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The bytes are a valid TrueType font (the dejavu crate ships them); a
        // failure here would be a packaging bug, and text would then be skipped.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}

/// Write `panels` side by side under `title` to `path` (.svg or .png), no notes.
pub fn write_figure(path: &Path, title: &str, panels: &[Panel]) -> Result<(), PlotError> {
    write(
        path,
        &Figure {
            title: title.to_owned(),
            panels: panels.to_vec(),
            notes: vec![],
        },
    )
}

/// Write `figure` to `path` (.svg or .png), creating the folder it goes into.
pub fn write(path: &Path, figure: &Figure) -> Result<(), PlotError> {
    register_fonts();
    let name = path.display().to_string();
    let ext = path.extension().and_then(|e| e.to_str());
    if !matches!(ext, Some("svg" | "png")) {
        return Err(PlotError::Format { path: name });
    }
    paths::create_parent(path)?;
    let legend = legend_entries(figure);
    let width = PANEL_WIDTH * figure.panels.len().max(1) as u32;
    let longest = legend
        .iter()
        .map(|e| e.label().chars().count())
        .max()
        .unwrap_or(0);
    let entry_width = (LEGEND_SAMPLE_WIDTH + LEGEND_CHAR_WIDTH * longest as u32).min(width);
    let per_row = (width / entry_width).max(1) as usize;
    let legend_rows = legend.len().div_ceil(per_row) as u32;
    let note_rows = figure.notes.len() as u32;
    let footer =
        (legend_rows + note_rows) * ROW_HEIGHT + if legend_rows + note_rows > 0 { 12 } else { 0 };
    let size = (width, TITLE_HEIGHT + PANEL_HEIGHT + footer);
    let err = |e: String| PlotError::Draw {
        path: name.clone(),
        message: e,
    };
    // The backends write the file on `present`; their errors are debug text, so
    // they are checked here first: the folder must be writable.
    std::fs::File::create(path).map_err(|reason| paths::WriteError {
        path: path.to_owned(),
        reason,
    })?;
    if ext == Some("svg") {
        let root = SVGBackend::new(path, size).into_drawing_area();
        draw(&root, figure, &legend, (per_row, entry_width)).map_err(err)?;
        root.present().map_err(|e| err(e.to_string()))
    } else {
        let root = BitMapBackend::new(path, size).into_drawing_area();
        draw(&root, figure, &legend, (per_row, entry_width)).map_err(err)?;
        root.present().map_err(|e| err(e.to_string()))
    }
}

/// A legend entry: a series label, or a shaded window's label.
#[derive(Clone, Debug, PartialEq)]
enum Entry {
    Series(String),
    Window(String),
}

impl Entry {
    fn label(&self) -> &str {
        match self {
            Entry::Series(l) | Entry::Window(l) => l,
        }
    }
}

/// The figure's legend: every distinct series label in order of appearance, then
/// every distinct window label. A series' style is its label's place here, so one
/// closure or run looks the same in every panel.
fn legend_entries(figure: &Figure) -> Vec<Entry> {
    let mut out: Vec<Entry> = vec![];
    for p in &figure.panels {
        for s in &p.series {
            let e = Entry::Series(s.label.clone());
            if !s.label.is_empty() && !out.contains(&e) {
                out.push(e);
            }
        }
    }
    for p in &figure.panels {
        if let Some(w) = &p.window {
            let e = Entry::Window(w.label.clone());
            if !out.contains(&e) {
                out.push(e);
            }
        }
    }
    out
}

/// Line style of the legend's `i`-th series.
fn style(i: usize) -> (RGBColor, (u32, u32)) {
    let (r, g, b) = PALETTE[i % PALETTE.len()];
    (RGBColor(r, g, b), DASHES[i % DASHES.len()])
}

const WINDOW_FILL: RGBColor = RGBColor(225, 225, 225);

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    figure: &Figure,
    legend: &[Entry],
    layout: (usize, u32),
) -> Result<(), String> {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let (top, rest) = root.split_vertically(TITLE_HEIGHT);
    top.titled(&figure.title, ("sans-serif", 22))
        .map_err(|e| e.to_string())?;
    let (plots, footer) = rest.split_vertically(PANEL_HEIGHT);
    let areas = plots.split_evenly((1, figure.panels.len().max(1)));
    let index = |label: &str| {
        legend
            .iter()
            .position(|e| *e == Entry::Series(label.to_owned()))
            .unwrap_or(0)
    };
    for (panel, area) in figure.panels.iter().zip(areas.iter()) {
        draw_panel(area, panel, &index)?;
    }
    draw_footer(&footer, legend, layout, &figure.notes)
}

/// Legend rows, then note rows, below the panels.
fn draw_footer<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    legend: &[Entry],
    (per_row, entry_width): (usize, u32),
    notes: &[String],
) -> Result<(), String> {
    let text = ("sans-serif", 14).into_font();
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let mut series_index = 0;
    for (k, entry) in legend.iter().enumerate() {
        let x = 16 + (k % per_row) as i32 * entry_width as i32;
        let y = 6 + (k / per_row) as i32 * ROW_HEIGHT as i32 + ROW_HEIGHT as i32 / 2;
        let label = match entry {
            Entry::Series(label) => {
                let (color, dash) = style(series_index);
                let line = [(x, y), (x + 36, y)];
                for seg in dash_segments(&line, dash) {
                    area.draw(&PathElement::new(seg, color.stroke_width(2)))
                        .map_err(e)?;
                }
                draw_marker(area, (x + 18, y), series_index, color).map_err(e)?;
                series_index += 1;
                label
            }
            Entry::Window(label) => {
                area.draw(&Rectangle::new(
                    [(x, y - 6), (x + 36, y + 6)],
                    WINDOW_FILL.filled(),
                ))
                .map_err(e)?;
                label
            }
        };
        area.draw(&Text::new(label.clone(), (x + 44, y - 8), text.clone()))
            .map_err(e)?;
    }
    let rows = legend.len().div_ceil(per_row) as i32;
    for (k, note) in notes.iter().enumerate() {
        let y = 6 + (rows + k as i32) * ROW_HEIGHT as i32 + 2;
        area.draw(&Text::new(format!("Note: {note}"), (16, y), text.clone()))
            .map_err(e)?;
    }
    Ok(())
}

/// Marker of the legend's `i`-th series at pixel `at`: circle, triangle, square, cross.
fn draw_marker<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    at: (i32, i32),
    i: usize,
    color: RGBColor,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let (x, y) = at;
    let s = color.stroke_width(2);
    match i % 4 {
        0 => area.draw(&Circle::new(at, 4, s)),
        1 => area.draw(&Polygon::new(
            vec![(x, y - 5), (x + 5, y + 4), (x - 5, y + 4)],
            color.filled(),
        )),
        2 => area.draw(&Rectangle::new([(x - 4, y - 4), (x + 4, y + 4)], s)),
        _ => {
            area.draw(&PathElement::new(vec![(x - 4, y - 4), (x + 4, y + 4)], s))?;
            area.draw(&PathElement::new(vec![(x - 4, y + 4), (x + 4, y - 4)], s))
        }
    }
}

/// Split a pixel polyline into the visible pieces of a (dash, gap) pattern; (0, 0)
/// or a too-short pattern keeps the line whole.
fn dash_segments(line: &[(i32, i32)], (dash, gap): (u32, u32)) -> Vec<Vec<(i32, i32)>> {
    if dash == 0 || line.len() < 2 {
        return vec![line.to_vec()];
    }
    let period = f64::from(dash + gap);
    let mut out = vec![];
    let mut current: Vec<(i32, i32)> = vec![];
    let mut travelled = 0.0;
    for w in line.windows(2) {
        let (a, b) = (
            (w[0].0 as f64, w[0].1 as f64),
            (w[1].0 as f64, w[1].1 as f64),
        );
        let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
        let at = |t: f64| {
            let f = if len > 0.0 { t / len } else { 0.0 };
            (
                (a.0 + f * (b.0 - a.0)).round() as i32,
                (a.1 + f * (b.1 - a.1)).round() as i32,
            )
        };
        let mut t = 0.0;
        while t < len {
            let phase = (travelled + t) % period;
            let on = phase < f64::from(dash);
            let step = if on {
                f64::from(dash) - phase
            } else {
                period - phase
            };
            let end = (t + step).min(len);
            if on {
                if current.is_empty() {
                    current.push(at(t));
                }
                current.push(at(end));
                if end < len || (travelled + end) % period >= f64::from(dash) {
                    out.push(std::mem::take(&mut current));
                }
            } else if !current.is_empty() {
                out.push(std::mem::take(&mut current));
            }
            t = end;
        }
        travelled += len;
    }
    if current.len() > 1 {
        out.push(current);
    }
    out
}

/// Axis tick text: short decimals, powers of ten as 1e4 rather than 10000.0; a tick
/// within round-off of zero on an axis [`lo`, `hi`] that contains zero is 0 (not
/// -1.11e-16). Only such an axis: a log axis spanning 1e-3 … 1e8 has ticks far below
/// 1e-9 of its span that are not zero (they printed as 0).
fn tick(v: f64, lo: f64, hi: f64) -> String {
    let crosses_zero = lo <= 0.0 && hi >= 0.0;
    let v = if crosses_zero && v.abs() < 1e-9 * (hi - lo).abs() {
        0.0
    } else {
        v
    };
    let a = v.abs();
    if a != 0.0 && !(1e-3..1e4).contains(&a) {
        // Log-axis ticks are 10^k computed in floating point (9.999999999999999e-6): four
        // significant digits, trailing zeros dropped, give 1e-5.
        let t = format!("{v:.3e}");
        let (mantissa, exponent) = t.split_once('e').unwrap_or((&t, "0"));
        let mantissa = mantissa.trim_end_matches('0').trim_end_matches('.');
        format!("{mantissa}e{exponent}")
    } else {
        // Ticks are round numbers; 4 significant digits drop float noise (0.30000000000000004).
        let t = format!("{v:.4}");
        let t = t.trim_end_matches('0').trim_end_matches('.');
        if t == "-0" {
            "0".into()
        } else {
            t.into()
        }
    }
}

/// Split a pixel polyline where it turns by more than 90°, dropping repeated points.
/// A thick line's miter join at a near-reversal (a zig-zag series, a degenerate
/// segment) spikes far out of the panel in plotters' bitmap backend; segments meeting
/// at ≤ 90° have joins at most √2 line widths long.
fn split_at_reversals(line: &[(i32, i32)]) -> Vec<Vec<(i32, i32)>> {
    let mut points: Vec<(i32, i32)> = line.to_vec();
    points.dedup();
    let mut out = vec![];
    let mut current: Vec<(i32, i32)> = vec![];
    for (k, &p) in points.iter().enumerate() {
        if current.len() >= 2 {
            let (a, b) = (current[current.len() - 2], current[current.len() - 1]);
            let turn =
                (b.0 - a.0) as i64 * (p.0 - b.0) as i64 + (b.1 - a.1) as i64 * (p.1 - b.1) as i64;
            if turn < 0 {
                out.push(std::mem::replace(&mut current, vec![b]));
            }
        }
        current.push(p);
        if k + 1 == points.len() && current.len() >= 2 {
            out.push(std::mem::take(&mut current));
        }
    }
    if points.len() == 1 {
        out.push(points);
    }
    out
}

fn finite_range(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// Pad a range so that flat or single-point data still gets visible axes.
fn padded(lo: f64, hi: f64, log: bool) -> (f64, f64) {
    if log {
        let (a, b) = (lo.log10(), hi.log10());
        let pad = ((b - a) * 0.05).max(0.1);
        (10f64.powf(a - pad), 10f64.powf(b + pad))
    } else {
        let pad = ((hi - lo) * 0.05).max(1e-12 + 0.05 * hi.abs().max(lo.abs()));
        (lo - pad, hi + pad)
    }
}

/// Clip the segment a–b to the box [x0, x1] × [y0, y1] (Liang–Barsky); `None`
/// when it lies outside. Coordinates are those the axes are linear in.
fn clip_segment(
    a: (f64, f64),
    b: (f64, f64),
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
) -> Option<((f64, f64), (f64, f64))> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-dx, a.0 - x0),
        (dx, x1 - a.0),
        (-dy, a.1 - y0),
        (dy, y1 - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    }
    (t0 <= t1).then_some((
        (a.0 + t0 * dx, a.1 + t0 * dy),
        (a.0 + t1 * dx, a.1 + t1 * dy),
    ))
}

/// The pieces of a polyline inside the box, each a polyline (in axis-linear
/// coordinates: log10 of a log axis).
fn clip_polyline(pts: &[(f64, f64)], xr: (f64, f64), yr: (f64, f64)) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = vec![];
    let mut current: Vec<(f64, f64)> = vec![];
    for w in pts.windows(2) {
        match clip_segment(w[0], w[1], xr, yr) {
            Some((a, b)) => {
                if current.last() != Some(&a) {
                    if current.len() > 1 {
                        out.push(std::mem::take(&mut current));
                    }
                    current = vec![a];
                }
                current.push(b);
            }
            None => {
                if current.len() > 1 {
                    out.push(std::mem::take(&mut current));
                }
                current.clear();
            }
        }
    }
    if current.len() > 1 {
        out.push(current);
    }
    out
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    index: &dyn Fn(&str) -> usize,
) -> Result<(), String> {
    let keep = |v: f64, log: bool| v.is_finite() && (!log || v > 0.0);
    let points: Vec<Vec<(f64, f64)>> = panel
        .series
        .iter()
        .map(|s| {
            s.x.iter()
                .zip(&s.y)
                .filter(|(x, y)| keep(**x, panel.log_x) && keep(**y, panel.log_y))
                .map(|(x, y)| (*x, *y))
                .collect()
        })
        .collect();
    let window_x = panel
        .window
        .iter()
        .flat_map(|w| [w.from, w.to])
        .filter(|x| keep(*x, panel.log_x));
    let xs = points.iter().flatten().map(|p| p.0).chain(window_x);
    let (x0, x1) = finite_range(xs).unwrap_or(if panel.log_x { (1.0, 10.0) } else { (0.0, 1.0) });
    let (y0, y1) = finite_range(points.iter().flatten().map(|p| p.1)).unwrap_or((1.0, 10.0));
    let (x0, x1) = padded(x0, x1, panel.log_x);
    let (y0, y1) = padded(y0, y1, panel.log_y);
    let mut builder = ChartBuilder::on(area);
    builder
        .caption(&panel.title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(64);
    // Clip in the coordinates the axes are linear in, then map back.
    let lin = |v: f64, log: bool| if log { v.log10() } else { v };
    let unlin = |v: f64, log: bool| if log { 10f64.powf(v) } else { v };
    let xr = (lin(x0, panel.log_x), lin(x1, panel.log_x));
    let yr = (lin(y0, panel.log_y), lin(y1, panel.log_y));
    macro_rules! body {
        ($chart:expr) => {{
            let mut chart = $chart;
            chart
                .configure_mesh()
                .x_desc(panel.x_label.as_str())
                .y_desc(panel.y_label.as_str())
                .label_style(("sans-serif", 14))
                // Few labels: a log axis spanning less than two decades otherwise labels
                // every tick between them, and they run into each other.
                .x_labels(6)
                .y_labels(8)
                .x_label_formatter(&|v| tick(*v, x0, x1))
                .y_label_formatter(&|v| tick(*v, y0, y1))
                .draw()
                .map_err(|e| e.to_string())?;
            if let Some(w) = &panel.window {
                let (a, b) = (w.from.max(x0), w.to.min(x1));
                if a < b {
                    chart
                        .draw_series(std::iter::once(Rectangle::new(
                            [(a, y0), (b, y1)],
                            WINDOW_FILL.mix(0.6).filled(),
                        )))
                        .map_err(|e| e.to_string())?;
                }
            }
            // Draw in pixels relative to the plotting area (dashes are in pixels).
            let plot_area = chart.plotting_area().strip_coord_spec();
            let (ox, oy) = plot_area.get_base_pixel();
            for (s, pts) in panel.series.iter().zip(&points) {
                let i = index(&s.label);
                let (color, dash) = style(i);
                let linear: Vec<(f64, f64)> = pts
                    .iter()
                    .map(|&(x, y)| (lin(x, panel.log_x), lin(y, panel.log_y)))
                    .collect();
                for piece in clip_polyline(&linear, xr, yr) {
                    let pixels: Vec<(i32, i32)> = piece
                        .iter()
                        .map(|&(x, y)| {
                            let (px, py) = chart
                                .backend_coord(&(unlin(x, panel.log_x), unlin(y, panel.log_y)));
                            (px - ox, py - oy)
                        })
                        .collect();
                    for seg in dash_segments(&pixels, dash)
                        .iter()
                        .flat_map(|s| split_at_reversals(s))
                    {
                        plot_area
                            .draw(&PathElement::new(seg, color.stroke_width(2)))
                            .map_err(|e| e.to_string())?;
                    }
                }
                // Markers at evenly spaced samples, offset per series so that equal
                // curves show each other's markers.
                if !pts.is_empty() {
                    let step = (pts.len() / MARKERS_PER_SERIES).max(1);
                    let offset = (i * step / 4) % step;
                    for &(x, y) in pts.iter().skip(offset).step_by(step) {
                        let (px, py) = chart.backend_coord(&(x, y));
                        draw_marker(&plot_area, (px - ox, py - oy), i, color)
                            .map_err(|e| e.to_string())?;
                    }
                }
            }
        }};
    }
    if panel.log_x && panel.log_y {
        body!(builder
            .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
            .map_err(|e| e.to_string())?);
    } else if panel.log_x {
        body!(builder
            .build_cartesian_2d((x0..x1).log_scale(), y0..y1)
            .map_err(|e| e.to_string())?);
    } else if panel.log_y {
        body!(builder
            .build_cartesian_2d(x0..x1, (y0..y1).log_scale())
            .map_err(|e| e.to_string())?);
    } else {
        body!(builder
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| e.to_string())?);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn panel() -> Panel {
        Panel {
            title: "t".into(),
            x_label: "x".into(),
            y_label: "y".into(),
            series: vec![Series {
                label: "line".into(),
                x: vec![0.0, 1.0, 2.0],
                y: vec![1.0, 10.0, 100.0],
            }],
            log_y: true,
            ..Default::default()
        }
    }

    #[test]
    fn writes_svg_and_png_and_rejects_other_formats() {
        let dir = tempfile::tempdir().unwrap();
        let svg = dir.path().join("f.svg");
        write_figure(
            &svg,
            "title",
            &[
                panel(),
                Panel {
                    log_y: false,
                    ..panel()
                },
            ],
        )
        .unwrap();
        let text = std::fs::read_to_string(&svg).unwrap();
        assert!(text.contains("<svg") && text.contains("polyline") && text.contains("line"));
        let png = dir.path().join("f.png");
        write_figure(&png, "title", &[panel()]).unwrap();
        let bytes = std::fs::read(&png).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        assert!(matches!(
            write_figure(&dir.path().join("f.pdf"), "t", &[panel()]),
            Err(PlotError::Format { .. })
        ));
    }

    #[test]
    fn a_figure_in_a_missing_folder_is_written_and_an_unwritable_one_is_one_line() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a/b/f.svg");
        write_figure(&path, "t", &[panel()]).unwrap();
        assert!(path.exists());
        let e = write_figure(Path::new("/proc/granflow-test/f.svg"), "t", &[panel()])
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("/proc/granflow-test") && !e.contains('\n'),
            "{e}"
        );
    }

    #[test]
    fn notes_and_every_legend_label_are_on_the_figure() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("f.svg");
        let mut second = panel();
        second.series[0].label = "second-series".into();
        write(
            &path,
            &Figure {
                title: "t".into(),
                panels: vec![panel(), second],
                notes: vec!["closure X: no steady state".into()],
            },
        )
        .unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.contains("closure X: no steady state"), "{text}");
        // "line" is the first panel's label: both labels are in the one legend.
        assert!(
            text.contains("\nline\n") && text.contains("second-series"),
            "{text}"
        );
    }

    #[test]
    fn segments_are_clipped_to_the_box() {
        // A segment crossing the box from (−1, 0.5) to (2, 0.5) keeps its [0, 1] part;
        // one wholly outside is dropped; a polyline leaving and re-entering splits in two.
        let b = ((0.0, 1.0), (0.0, 1.0));
        assert_eq!(
            clip_segment((-1.0, 0.5), (2.0, 0.5), b.0, b.1),
            Some(((0.0, 0.5), (1.0, 0.5)))
        );
        assert_eq!(clip_segment((2.0, 2.0), (3.0, 3.0), b.0, b.1), None);
        let pieces = clip_polyline(&[(0.1, 0.5), (0.5, 2.0), (0.9, 0.5)], b.0, b.1);
        assert_eq!(pieces.len(), 2);
        for p in pieces.iter().flatten() {
            assert!((0.0..=1.0).contains(&p.0) && (0.0..=1.0).contains(&p.1));
        }
    }

    #[test]
    fn zig_zags_are_split_at_reversals_and_ticks_near_zero_read_zero() {
        // The oscillatory-shear strain axis runs back and forth: every reversal starts
        // a new piece, so no miter join can spike out of the panel (issue 9 item 9).
        let pieces = split_at_reversals(&[(0, 0), (100, 10), (0, 20), (0, 20), (100, 30)]);
        assert_eq!(
            pieces,
            vec![
                vec![(0, 0), (100, 10)],
                vec![(100, 10), (0, 20)],
                vec![(0, 20), (100, 30)]
            ]
        );
        // A bend of less than 90° stays one piece.
        assert_eq!(split_at_reversals(&[(0, 0), (10, 0), (20, 5)]).len(), 1);
        assert_eq!(tick(-1.1102230246251565e-16, -0.5, 0.5), "0");
        assert_eq!(tick(1e6, 0.0, 1e6), "1e6");
        // A log axis from 1e-3 to 1e8 keeps its small ticks (not rounded to 0).
        assert_eq!(tick(0.1, 1e-3, 1e8), "0.1");
        assert_eq!(tick(1e-3, 1e-3, 1e8), "0.001");
        // A log axis's 10^-5 as floating point computes it.
        assert_eq!(tick(9.999999999999999e-6, 1e-6, 1.0), "1e-5");
        assert_eq!(tick(2.5e-5, 1e-6, 1.0), "2.5e-5");
        assert_eq!(tick(0.30000000000000004, 0.0, 1.0), "0.3");
    }

    #[test]
    fn dashes_cover_the_line_with_gaps() {
        // A 100 px line in (10, 5) dashes: 7 dashes of 10 px (0–10, 15–25, …, 90–100).
        let pieces = dash_segments(&[(0, 0), (100, 0)], (10, 5));
        assert_eq!(pieces.len(), 7);
        assert_eq!(pieces[0], vec![(0, 0), (10, 0)]);
        assert_eq!(pieces[1][0], (15, 0));
        // Solid stays whole.
        assert_eq!(dash_segments(&[(0, 0), (100, 0)], (0, 0)).len(), 1);
    }
}
