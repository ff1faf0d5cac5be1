//! Solve time of the steady 1D column against cell count (issue 4, "Speed").
//! Run: `cargo bench --bench fv_column` (release profile); prints a table and
//! writes validation/fv/bench.csv. Each entry is the median of 5 solves,
//! from the case's own initial guess, through the same runner code as `granflow run`
//! minus the file output.

use granflow::cases::file::CaseFile;
use granflow::cases::{chute, shear_cell};
use granflow::closures::load_closure;
use granflow::fv::solver::{solve_sequenced, SteadyParams};
use granflow::io::plot::{write_figure, Panel, Series};
use std::io::Write;
use std::path::Path;
use std::time::Instant;

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let cases = [
        "cases/chute/mu-i-bagnold.toml",
        "cases/chute/garzo-dufty.toml",
        "cases/chute/chialvo-sundaresan.toml",
        "cases/shear-cell/couette-gravity.toml",
    ];
    let mut csv = String::from("case,cells,iterations,median_seconds,status\n");
    let mut series = Vec::new();
    println!(
        "{:<40} {:>6} {:>6} {:>12}",
        "case", "cells", "iters", "median [s]"
    );
    for case_path in cases {
        let mut curve = Series {
            label: case_path
                .trim_start_matches("cases/")
                .trim_end_matches(".toml")
                .to_owned(),
            ..Series::default()
        };
        for cells in [50, 100, 200, 400, 800, 1600] {
            let path = root.join(case_path);
            let case = CaseFile::load(&path, &[format!("grid.cells={cells}")]).unwrap();
            let closure = load_closure(&case.closure_path(&path)).unwrap();
            let c = closure.as_ref();
            let rheology_phi =
                (c.kind() == granflow::closures::ClosureKind::Rheology).then_some(0.6);
            let (col, dt) = match (&case.chute, &case.couette) {
                (Some(s), _) => (
                    chute::column(s, &case.grid, c, rheology_phi),
                    chute::time_scale(s, c),
                ),
                (_, Some(s)) => (
                    shear_cell::column(s, &case.grid, c, rheology_phi),
                    shear_cell::time_scale(s),
                ),
                _ => unreachable!(),
            };
            let params = SteadyParams {
                tolerance: case.solver.tolerance,
                max_iterations: case.solver.max_iterations,
                dt_initial: case.solver.dt_fraction * dt,
                ..SteadyParams::default()
            };
            let mut times = Vec::new();
            let mut status = String::from("steady");
            let mut iterations = 0;
            for _ in 0..5 {
                let t = Instant::now();
                let mut x = col.initial_guess();
                match solve_sequenced(&col, &mut x, 1.0, &params, &mut |_| {}) {
                    Ok((info, _)) => iterations = info.iterations,
                    Err(e) => {
                        iterations = e.history().len().saturating_sub(1);
                        status = "no steady state".into();
                    }
                }
                times.push(t.elapsed().as_secs_f64());
            }
            times.sort_by(f64::total_cmp);
            println!(
                "{:<40} {:>6} {:>6} {:>12.4e} {status}",
                case_path, cells, iterations, times[2]
            );
            csv += &format!(
                "{case_path},{cells},{iterations},{:.6e},{status}\n",
                times[2]
            );
            if status == "steady" {
                curve.x.push(cells as f64);
                curve.y.push(times[2]);
            }
        }
        series.push(curve);
    }
    let panel = Panel {
        title: "steady column solve".into(),
        x_label: "cells".into(),
        y_label: "median solve time [s]".into(),
        series,
        log_y: true,
        ..Default::default()
    };
    write_figure(
        &root.join("validation/fv/bench.svg"),
        "granflow fv column benchmark",
        &[panel],
    )
    .unwrap();
    let out = root.join("validation/fv/bench.csv");
    std::fs::File::create(&out)
        .and_then(|mut f| f.write_all(csv.as_bytes()))
        .unwrap();
    println!("wrote {}", out.display());
}
