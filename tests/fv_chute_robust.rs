//! Robustness of the steady chute solve across grid sizes: the Chialvo–Sundaresan
//! (seed form) chute of `cases/chute/chialvo-sundaresan.toml` converges at 50–400
//! cells, and its profiles converge under refinement.

use granflow::cases::chute;
use granflow::cases::file::CaseFile;
use granflow::closures::{load_closure, Closure};
use granflow::fv::column::solver::{solve_steady, SteadyParams};
use granflow::fv::column::{Column, Profile, F, T, U, VARS};
use std::path::{Path, PathBuf};
use std::time::Instant;

fn case_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/chute/chialvo-sundaresan.toml")
}

fn column(closure: &dyn Closure, cells: usize) -> Column<'_> {
    let case = CaseFile::load(&case_path(), &[format!("grid.cells={cells}")]).unwrap();
    chute::column(case.chute.as_ref().unwrap(), &case.grid, closure, None)
}

#[test]
fn chialvo_sundaresan_chute_converges_on_every_grid_and_under_refinement() {
    let case = CaseFile::load(&case_path(), &[]).unwrap();
    let closure = load_closure(&case.closure_path(&case_path())).unwrap();
    let solve = |n: usize| {
        let col = column(closure.as_ref(), n);
        let mut x = col.initial_guess();
        let t = Instant::now();
        let info = solve_steady(&col, &mut x, 1.0, &SteadyParams::default(), &mut |_| {
            std::ops::ControlFlow::Continue(())
        })
        .unwrap_or_else(|e| panic!("{n} cells: {e}"));
        eprintln!(
            "{n} cells: {} iterations, residual {:.2e}, {:.3} s",
            info.iterations,
            info.residual,
            t.elapsed().as_secs_f64()
        );
        assert!(info.residual < 1e-9);
        x
    };
    // Every solution carried to the finest grid's centres (linear interpolation in the mass
    // coordinate, second order) and compared with the next finer one there, over the lower
    // 90 % of the mass: in the dilute top of a KT layer the profile depends on the top cell's
    // mass (the atmosphere has no finite top, validation/fv/README.md), so it is not a
    // converging quantity.
    let finest = column(closure.as_ref(), 800);
    let mut on_finest = Vec::new();
    for n in [50, 100, 200, 400, 800] {
        let col = column(closure.as_ref(), n);
        let x = solve(n);
        on_finest.push(finest.interpolate_from(&col, &x));
    }
    let mut prof = Profile::default();
    finest.profile(&on_finest[4], &mut prof);
    let u_surface = prof.u[799];
    let theta_max = (0..800).map(|i| prof.theta[i]).fold(0.0, f64::max);
    for (v, name, scale) in [(U, "u", u_surface), (T, "Θ", theta_max), (F, "φ", 1.0)] {
        let diffs: Vec<f64> = on_finest
            .windows(2)
            .map(|w| {
                (0..720)
                    .map(|i| (w[0][VARS * i + v] - w[1][VARS * i + v]).abs())
                    .fold(0.0, f64::max)
                    / scale
            })
            .collect();
        let orders: Vec<f64> = diffs.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
        let shown: Vec<String> = diffs.iter().map(|d| format!("{d:.3e}")).collect();
        eprintln!("{name}: max |q_n − q_2n| (scaled), n = 50, 100, 200, 400: {shown:?}; orders {orders:.2?}");
        // The interior scheme is second order (tests/fv_bagnold.rs); measured here (2026-12-14)
        // u: 2.15, 2.50, 1.25; Θ: 1.83, 1.82, 1.21; φ: 1.88, 1.86, 1.83. The drop between 400
        // and 800 cells is where an O(Δz) boundary term (the Johnson–Jackson energy condition
        // uses the wall cell's φ, Θ, g0, as MFIX does) starts to dominate the O(Δz²) part.
        for &o in &orders {
            assert!(o > 1.2, "{name}: order {o} ({diffs:?})");
        }
        assert!(
            diffs[3] < 0.05 * diffs[0],
            "{name} does not converge: {diffs:?}"
        );
    }
}

#[test]
fn grid_sequencing_recovers_a_solve_trapped_on_a_closure_kink() {
    // Jenkins–Berzi on the GD99 chute (15°, JJ base), 100 cells: from the initial guess the
    // top cell's φ runs onto the freezing point φ_f = 0.49 of the Torquato g0, where
    // ∂g0/∂φ (and with it GD99's κ_φ) jumps by 27 % (κ_φ = 1.042e-3 → 1.323e-3 at
    // Θ = 8.5e-3, measured 2026-12-14), the energy residual is discontinuous and the
    // iteration stagnates (or its pseudo-time step collapses). The 50-cell solution, carried over, starts on the right
    // side of the kink: a steady state with the top cell at φ = 0.4889 (found from 50, 200
    // and 400 cells alike).
    use granflow::fv::column::solver::{solve_sequenced, SteadyError};
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/chute/garzo-dufty.toml");
    let case = CaseFile::load(&path, &[]).unwrap();
    let closure =
        load_closure(&Path::new(env!("CARGO_MANIFEST_DIR")).join("closures/jenkins-berzi.toml"))
            .unwrap();
    let col = chute::column(
        case.chute.as_ref().unwrap(),
        &case.grid,
        closure.as_ref(),
        None,
    );
    let params = SteadyParams::default();
    let mut x = col.initial_guess();
    let direct = solve_steady(&col, &mut x, 1.0, &params, &mut |_| {
        std::ops::ControlFlow::Continue(())
    });
    assert!(
        matches!(
            direct,
            Err(SteadyError::Stalled { .. } | SteadyError::NoConvergence { .. })
        ),
        "the direct solve no longer fails: {:?} (then this test needs another case)",
        direct.map(|i| i.iterations)
    );
    let mut x = col.initial_guess();
    let (info, levels) = solve_sequenced(&col, &mut x, 1.0, &params, &mut |_| {
        std::ops::ControlFlow::Continue(())
    })
    .unwrap();
    assert!(info.residual < 1e-9 && levels >= 1, "{info:?} {levels}");
    let top = x[VARS * 99 + F];
    assert!((top - 0.48889).abs() < 1e-4, "top φ {top}");
}
