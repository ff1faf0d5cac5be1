//! Line-plot figures (SVG or PNG, chosen by the file extension): several panels
//! side by side, each with any number of labelled series. Used by the closure
//! comparison plot, the continuum `compare` command and validation figures.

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
}

/// Why a figure could not be written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("{path}: unsupported figure format (use .svg or .png)")]
    Format { path: String },
    #[error("{path}: {message}")]
    Draw { path: String, message: String },
}

const PANEL_WIDTH: u32 = 520;
const HEIGHT: u32 = 460;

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

/// Write `panels` side by side under `title` to `path` (.svg or .png).
pub fn write_figure(path: &Path, title: &str, panels: &[Panel]) -> Result<(), PlotError> {
    register_fonts();
    let size = (PANEL_WIDTH * panels.len().max(1) as u32, HEIGHT);
    let name = path.display().to_string();
    let err = |e: String| PlotError::Draw {
        path: name.clone(),
        message: e,
    };
    match path.extension().and_then(|e| e.to_str()) {
        Some("svg") => {
            let root = SVGBackend::new(path, size).into_drawing_area();
            draw(&root, title, panels).map_err(err)?;
            root.present().map_err(|e| PlotError::Draw {
                path: name.clone(),
                message: e.to_string(),
            })
        }
        Some("png") => {
            let root = BitMapBackend::new(path, size).into_drawing_area();
            draw(&root, title, panels).map_err(err)?;
            root.present().map_err(|e| PlotError::Draw {
                path: name.clone(),
                message: e.to_string(),
            })
        }
        _ => Err(PlotError::Format { path: name }),
    }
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

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    panels: &[Panel],
) -> Result<(), String> {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let root = root
        .titled(title, ("sans-serif", 22))
        .map_err(|e| e.to_string())?;
    let areas = root.split_evenly((1, panels.len().max(1)));
    for (panel, area) in panels.iter().zip(areas.iter()) {
        draw_panel(area, panel)?;
    }
    Ok(())
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
) -> Result<(), String> {
    let keep = |y: f64| y.is_finite() && (!panel.log_y || y > 0.0);
    let points: Vec<Vec<(f64, f64)>> = panel
        .series
        .iter()
        .map(|s| {
            s.x.iter()
                .zip(&s.y)
                .filter(|(x, y)| x.is_finite() && keep(**y))
                .map(|(x, y)| (*x, *y))
                .collect()
        })
        .collect();
    let (x0, x1) = finite_range(points.iter().flatten().map(|p| p.0)).unwrap_or((0.0, 1.0));
    let (y0, y1) = finite_range(points.iter().flatten().map(|p| p.1)).unwrap_or((1.0, 10.0));
    let (x0, x1) = padded(x0, x1, false);
    let (y0, y1) = padded(y0, y1, panel.log_y);
    let mut builder = ChartBuilder::on(area);
    builder
        .caption(&panel.title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(64);
    let palette = |i: usize| Palette99::pick(i).to_rgba();
    macro_rules! body {
        ($chart:expr) => {{
            let mut chart = $chart;
            chart
                .configure_mesh()
                .x_desc(panel.x_label.as_str())
                .y_desc(panel.y_label.as_str())
                .label_style(("sans-serif", 14))
                .draw()
                .map_err(|e| e.to_string())?;
            for (i, (s, pts)) in panel.series.iter().zip(&points).enumerate() {
                let color = palette(i);
                chart
                    .draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))
                    .map_err(|e| e.to_string())?
                    .label(s.label.as_str())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
                    });
            }
            if panel.series.iter().any(|s| !s.label.is_empty()) {
                chart
                    .configure_series_labels()
                    .background_style(WHITE.mix(0.85))
                    .border_style(BLACK)
                    .label_font(("sans-serif", 13))
                    .position(SeriesLabelPosition::UpperLeft)
                    .draw()
                    .map_err(|e| e.to_string())?;
            }
        }};
    }
    if panel.log_y {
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
}
