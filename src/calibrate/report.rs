//! The calibration report: every DEM point beside the calibrated closure and Garzó–Dufty 1999
//! (the closure each prediction is made with is the ordinary homogeneous-shear solve,
//! `closures::simple_shear::at_phi`), relative errors per point, per μ and overall, and the
//! seed's figures (Θ*, p*, τ/p against φ and τ/p against I, one colour per μ).

use super::data::DemMeasurement;
use crate::closures::calibrated::{interp, CalibratedSpec};
use crate::closures::kinetic_stack::KineticStack;
use crate::closures::simple_shear::at_phi;
use crate::closures::{Closure, Material};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::fmt::Write as _;
use std::path::Path;

/// The closure criterion of issue 12 applies below φ_c(μ) − this gap.
pub const CRITERION_GAP: f64 = 0.02;

/// What a closure predicts at one (φ, e, μ).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Prediction {
    pub theta_star: f64,
    pub p_star: f64,
    pub stress_ratio: f64,
    pub inertial_number: f64,
}

/// One DEM point and the two closures' predictions.
#[derive(Clone, Debug)]
pub struct PointReport {
    pub dem: DemMeasurement,
    pub calibrated: Option<Prediction>,
    pub gd99: Option<Prediction>,
    /// Kept out of the fit.
    pub left_out: bool,
    /// φ ≤ φ_c(μ) − [`CRITERION_GAP`].
    pub in_range: bool,
}

/// The calibrated closure at (e, μ), or `None` outside its grid.
pub fn calibrated_at(spec: &CalibratedSpec, e: f64, mu: f64) -> Option<KineticStack> {
    let mut s = spec.clone();
    s.material.e = e;
    s.material.mu = mu;
    s.validate(Path::new("(calibrated closure)")).ok()?;
    Some(s.resolve().stack())
}

/// Garzó–Dufty 1999 as published (Carnahan–Starling g0, c* of the homogeneous cooling
/// state, e in every coefficient): `closures/garzo-dufty.toml`.
pub fn gd99(e: f64) -> KineticStack {
    KineticStack::garzo_dufty("GD99", Material::scaled(e, 0.0))
}

fn predict(c: &dyn Closure, phi: f64) -> Option<Prediction> {
    let s = at_phi(c, phi, 1.0).ok()?;
    Some(Prediction {
        theta_star: s.theta_star?,
        p_star: s.p_star,
        stress_ratio: s.stress_ratio,
        inertial_number: s.inertial_number,
    })
}

/// Predictions for every point (`left_out` as returned by the fit are marked).
pub fn evaluate(
    spec: &CalibratedSpec,
    data: &[DemMeasurement],
    left_out: &[DemMeasurement],
) -> Vec<PointReport> {
    data.iter()
        .map(|m| {
            let cal = calibrated_at(spec, m.e, m.mu);
            let phi_c = interp(&spec.grid.mu, &spec.radial.phi_c, m.mu);
            PointReport {
                dem: m.clone(),
                calibrated: cal.as_ref().and_then(|c| predict(c, m.phi.mean)),
                gd99: predict(&gd99(m.e), m.phi.mean),
                left_out: left_out.iter().any(|l| l.hash == m.hash),
                in_range: m.phi.mean <= phi_c - CRITERION_GAP,
            }
        })
        .collect()
}

fn rel(model: Option<f64>, dem: f64) -> Option<f64> {
    model.map(|v| (v - dem) / dem)
}

/// Relative errors (calibrated, GD99) of Θ*, p*, τ/p at a point.
pub fn relative_errors(r: &PointReport) -> [(Option<f64>, Option<f64>); 3] {
    let d = &r.dem;
    let pick =
        |p: Option<Prediction>, k: usize| p.map(|p| [p.theta_star, p.p_star, p.stress_ratio][k]);
    let dem = [d.theta_star.mean, d.p_star.mean, d.stress_ratio.mean];
    [0, 1, 2].map(|k| {
        (
            rel(pick(r.calibrated, k), dem[k]),
            rel(pick(r.gd99, k), dem[k]),
        )
    })
}

fn pct(x: Option<f64>) -> String {
    x.map_or("—".into(), |v| format!("{:+.1}", 100.0 * v))
}

/// Largest |relative error| of each quantity over the `rows` that have a prediction
/// (calibrated, GD99); None where none has (a line outside the calibrated grid).
fn worst(rows: &[&PointReport]) -> [(Option<f64>, Option<f64>); 3] {
    let mut w = [(None, None); 3];
    let larger = |a: Option<f64>, b: Option<f64>| match (a, b.map(f64::abs)) {
        (Some(a), Some(b)) => Some(a.max(b)),
        (a, b) => a.or(b),
    };
    for r in rows {
        for (k, (c, g)) in relative_errors(r).into_iter().enumerate() {
            w[k] = (larger(w[k].0, c), larger(w[k].1, g));
        }
    }
    w
}

/// The report as Markdown: per-point table, then the largest errors per (e, μ) and overall
/// within the criterion range φ ≤ φ_c(μ) − 0.02.
pub fn markdown(reports: &[PointReport], closure: &str, dataset: &str) -> String {
    let mut o = String::new();
    let _ = writeln!(
        o,
        "# Calibration report\n\nclosure: `{closure}`; dataset: `{dataset}`; {}.\n",
        crate::provenance::Provenance::now().program
    );
    let _ = writeln!(o, "Relative errors (model − DEM)/DEM in %, calibrated closure | GD99. `*`: left out of the fit; `†`: φ > φ_c(μ) − 0.02 (outside the criterion range); `!`: not steady.\n");
    let _ = writeln!(o, "| e | μ | φ | Θ* DEM | Θ* cal | Θ* GD99 | p* DEM | p* cal | p* GD99 | τ/p DEM | τ/p cal | τ/p GD99 |");
    let _ = writeln!(o, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in reports {
        let d = &r.dem;
        let [t, p, s] = relative_errors(r);
        let mark = format!(
            "{}{}{}",
            if r.left_out { "*" } else { "" },
            if r.in_range { "" } else { "†" },
            if d.steady { "" } else { "!" }
        );
        let _ = writeln!(
            o,
            "| {} | {} | {:.4}{mark} | {:.4} ± {:.4} | {} | {} | {:.4} ± {:.4} | {} | {} | {:.4} ± {:.4} | {} | {} |",
            d.e, d.mu, d.phi.mean, d.theta_star.mean, d.theta_star.err, pct(t.0), pct(t.1),
            d.p_star.mean, d.p_star.err, pct(p.0), pct(p.1),
            d.stress_ratio.mean, d.stress_ratio.err, pct(s.0), pct(s.1)
        );
    }
    let _ = writeln!(
        o,
        "\nLargest |relative error| in % over φ ≤ φ_c(μ) − 0.02 (calibrated | GD99):\n"
    );
    let _ = writeln!(
        o,
        "| e | μ | points | Θ* | p* | τ/p |\n|---|---|---|---|---|---|"
    );
    let mut groups: Vec<(f64, f64)> = reports.iter().map(|r| (r.dem.e, r.dem.mu)).collect();
    groups.dedup();
    let line = |rows: &[&PointReport]| {
        let w = worst(rows);
        let f = |x: Option<f64>| x.map_or("—".into(), |v| format!("{:.1}", 100.0 * v));
        w.map(|(c, g)| format!("{} \\| {}", f(c), f(g)))
    };
    for (e, mu) in groups {
        let rows: Vec<&PointReport> = reports
            .iter()
            .filter(|r| r.in_range && r.dem.e == e && r.dem.mu == mu)
            .collect();
        let [a, b, c] = line(&rows);
        let _ = writeln!(o, "| {e} | {mu} | {} | {a} | {b} | {c} |", rows.len());
    }
    let all: Vec<&PointReport> = reports.iter().filter(|r| r.in_range).collect();
    let [a, b, c] = line(&all);
    let _ = writeln!(o, "| all | all | {} | {a} | {b} | {c} |", all.len());
    let left: Vec<&PointReport> = all.iter().copied().filter(|r| r.left_out).collect();
    if !left.is_empty() {
        let [a, b, c] = line(&left);
        let _ = writeln!(o, "| left out | | {} | {a} | {b} | {c} |", left.len());
    }
    o
}

/// One panel of a report figure.
struct PanelSpec {
    title: &'static str,
    x_label: &'static str,
    y_label: &'static str,
    log_x: bool,
    log_y: bool,
    /// Where the legend sits, clear of the data; one panel carries it (the colours are
    /// the same on all four, and ten μ lines' keys on every panel hid the dense end).
    legend: Option<SeriesLabelPosition>,
    /// (x, y, err) of a DEM point.
    dem: fn(&DemMeasurement) -> (f64, f64, f64),
    /// (x, y) of a prediction at φ.
    model: fn(f64, &Prediction) -> (f64, f64),
}

const PANELS: [PanelSpec; 4] = [
    PanelSpec {
        title: "Θ* = Θ/(γ̇d)²",
        x_label: "φ",
        y_label: "Θ*",
        log_x: false,
        log_y: true,
        legend: None,
        dem: |m| (m.phi.mean, m.theta_star.mean, m.theta_star.err),
        model: |phi, p| (phi, p.theta_star),
    },
    PanelSpec {
        title: "p* = p/(ρ_s γ̇²d²)",
        x_label: "φ",
        y_label: "p*",
        log_x: false,
        log_y: true,
        legend: Some(SeriesLabelPosition::UpperLeft),
        dem: |m| (m.phi.mean, m.p_star.mean, m.p_star.err),
        model: |phi, p| (phi, p.p_star),
    },
    PanelSpec {
        title: "τ/p",
        x_label: "φ",
        y_label: "τ/p",
        log_x: false,
        log_y: false,
        legend: None,
        dem: |m| (m.phi.mean, m.stress_ratio.mean, m.stress_ratio.err),
        model: |phi, p| (phi, p.stress_ratio),
    },
    PanelSpec {
        title: "τ/p against I",
        x_label: "I = γ̇d/√(p/ρ_s)",
        y_label: "τ/p",
        log_x: true,
        log_y: false,
        legend: None,
        dem: |m| {
            (
                m.inertial_number.mean,
                m.stress_ratio.mean,
                m.stress_ratio.err,
            )
        },
        model: |_, p| (p.inertial_number, p.stress_ratio),
    },
];

/// A curve drawn on every panel: label, colour index (None: black, dashed), predictions.
struct Curve {
    label: String,
    colour: Option<usize>,
    points: Vec<(f64, Prediction)>,
}

fn curve(c: &dyn Closure, phi_max: f64) -> Vec<(f64, Prediction)> {
    (1..=400)
        .map(|k| 0.01 + (phi_max - 0.01) * k as f64 / 400.0)
        .filter_map(|phi| predict(c, phi).map(|p| (phi, p)))
        .collect()
}

/// Draw the report figure of restitution `e` (all μ of the dataset) to `path` (.svg/.png).
pub fn write_figure(
    path: &Path,
    spec: &CalibratedSpec,
    reports: &[PointReport],
    e: f64,
) -> Result<(), String> {
    let rows: Vec<&PointReport> = reports.iter().filter(|r| r.dem.e == e).collect();
    let mut mus: Vec<f64> = rows.iter().map(|r| r.dem.mu).collect();
    mus.dedup();
    let mut curves = Vec::new();
    for (j, &mu) in mus.iter().enumerate() {
        if let Some(c) = calibrated_at(spec, e, mu) {
            let phi_c = c.radial.phi_limit();
            curves.push(Curve {
                label: format!("calibrated μ = {mu}"),
                colour: Some(j),
                points: curve(&c, phi_c - 0.005),
            });
        }
    }
    curves.push(Curve {
        label: "GD99".into(),
        colour: None,
        points: curve(&gd99(e), 0.64),
    });
    let title = format!(
        "DEM (points, ±1σ) vs calibrated closure (lines) vs GD99 (dashed), e = {e}; {}",
        crate::provenance::Provenance::now().program
    );
    let size = (1200, 1000);
    let result = match path.extension().and_then(|x| x.to_str()) {
        Some("svg") => {
            let root = SVGBackend::new(path, size).into_drawing_area();
            draw(&root, &title, &rows, &mus, &curves)
                .and_then(|_| root.present().map_err(|e| e.to_string()))
        }
        Some("png") => {
            let root = BitMapBackend::new(path, size).into_drawing_area();
            draw(&root, &title, &rows, &mus, &curves)
                .and_then(|_| root.present().map_err(|e| e.to_string()))
        }
        _ => Err("unsupported figure format (use .svg or .png)".into()),
    };
    result.map_err(|m| format!("{}: {m}", path.display()))
}

fn colour(j: Option<usize>) -> RGBAColor {
    j.map_or(BLACK.to_rgba(), |j| Palette99::pick(j).to_rgba())
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    rows: &[&PointReport],
    mus: &[f64],
    curves: &[Curve],
) -> Result<(), String> {
    crate::io::plot::register_fonts();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let root = root
        .titled(title, ("sans-serif", 18))
        .map_err(|e| e.to_string())?;
    for (panel, area) in PANELS.iter().zip(root.split_evenly((2, 2)).iter()) {
        draw_panel(area, panel, rows, mus, curves)?;
    }
    Ok(())
}

fn padded(lo: f64, hi: f64, log: bool) -> (f64, f64) {
    if log {
        (lo / 1.3, hi * 1.3)
    } else {
        let pad = 0.05 * (hi - lo).max(1e-3);
        (lo - pad, hi + pad)
    }
}

/// An axis label with three significant digits (log axes put ticks at values such as
/// 0.30000000000000004).
fn tick(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return crate::input::compact(v);
    }
    let scale = 10f64.powi(2 - v.abs().log10().floor() as i32);
    crate::input::compact((v * scale).round() / scale)
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &PanelSpec,
    rows: &[&PointReport],
    mus: &[f64],
    curves: &[Curve],
) -> Result<(), String> {
    let dem: Vec<(usize, (f64, f64, f64))> = rows
        .iter()
        .map(|r| {
            (
                mus.iter().position(|&m| m == r.dem.mu).unwrap_or(0),
                (panel.dem)(&r.dem),
            )
        })
        .filter(|(_, (x, y, _))| x.is_finite() && y.is_finite() && (!panel.log_y || *y > 0.0))
        .collect();
    let lines: Vec<Vec<(f64, f64)>> = curves
        .iter()
        .map(|c| {
            c.points
                .iter()
                .map(|(phi, p)| (panel.model)(*phi, p))
                .collect()
        })
        .collect();
    // Axes span the DEM points (curves are clipped to them, with a margin), so that a
    // diverging closure does not flatten the data.
    let fold = |it: &mut dyn Iterator<Item = f64>| {
        it.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        })
    };
    let (x0, x1) = fold(&mut dem.iter().map(|d| d.1 .0));
    let (y0, y1) = fold(&mut dem.iter().flat_map(|d| [d.1 .1 - d.1 .2, d.1 .1 + d.1 .2]));
    let y0 = if panel.log_y {
        y0.max(dem.iter().map(|d| d.1 .1).fold(f64::INFINITY, f64::min) / 2.0)
    } else {
        y0
    };
    if !(x0.is_finite() && y0.is_finite()) {
        return Ok(());
    }
    let (x0, x1) = padded(x0, x1, panel.log_x);
    let (y0, y1) = padded(y0, y1, panel.log_y);
    let mut builder = ChartBuilder::on(area);
    builder
        .caption(panel.title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(64);
    macro_rules! body {
        ($chart:expr) => {{
            let mut chart = $chart;
            chart
                .configure_mesh()
                .x_desc(panel.x_label)
                .y_desc(panel.y_label)
                .label_style(("sans-serif", 14))
                .x_labels(8)
                .y_labels(8)
                .x_label_formatter(&|v| tick(*v))
                .y_label_formatter(&|v| tick(*v))
                .light_line_style(TRANSPARENT)
                .draw()
                .map_err(|e| e.to_string())?;
            let inside =
                |&(x, y): &(f64, f64)| x >= x0 && x <= x1 && y >= y0 && y <= y1 && y.is_finite();
            for (c, pts) in curves.iter().zip(&lines) {
                let col = colour(c.colour);
                let pts: Vec<(f64, f64)> = pts.iter().copied().filter(inside).collect();
                let label = c.label.clone();
                if c.colour.is_some() {
                    chart
                        .draw_series(LineSeries::new(pts, col.stroke_width(2)))
                        .map_err(|e| e.to_string())?
                        .label(label)
                        .legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 18, y)], col.stroke_width(2))
                        });
                } else {
                    chart
                        .draw_series(DashedLineSeries::new(pts, 6, 4, col.stroke_width(2)))
                        .map_err(|e| e.to_string())?
                        .label(label)
                        // Dashed like the curve (6 on, 4 off), so the key matches the title.
                        .legend(move |(x, y)| {
                            EmptyElement::at((x, y))
                                + PathElement::new(vec![(0, 0), (6, 0)], col.stroke_width(2))
                                + PathElement::new(vec![(10, 0), (16, 0)], col.stroke_width(2))
                        });
                }
            }
            for &(j, (x, y, err)) in &dem {
                let col = colour(Some(j));
                let lo = if panel.log_y {
                    (y - err).max(y0)
                } else {
                    y - err
                };
                chart
                    .draw_series([PathElement::new(
                        vec![(x, lo), (x, y + err)],
                        col.stroke_width(1),
                    )])
                    .map_err(|e| e.to_string())?;
                chart
                    .draw_series([Circle::new((x, y), 3, col.filled())])
                    .map_err(|e| e.to_string())?;
            }
            if let Some(position) = panel.legend.clone() {
                chart
                    .configure_series_labels()
                    .background_style(WHITE.mix(0.85))
                    .border_style(BLACK)
                    .label_font(("sans-serif", 12))
                    .position(position)
                    .draw()
                    .map_err(|e| e.to_string())?;
            }
        }};
    }
    match (panel.log_x, panel.log_y) {
        (false, false) => body!(builder
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| e.to_string())?),
        (false, true) => body!(builder
            .build_cartesian_2d(x0..x1, (y0..y1).log_scale())
            .map_err(|e| e.to_string())?),
        (true, false) => body!(builder
            .build_cartesian_2d((x0..x1).log_scale(), y0..y1)
            .map_err(|e| e.to_string())?),
        (true, true) => body!(builder
            .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
            .map_err(|e| e.to_string())?),
    }
    Ok(())
}
