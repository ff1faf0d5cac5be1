//! Manufactured solutions for the 2D finite-volume operators (the momentum and
//! energy equations are both of this diffusion–convection form), and the
//! conservation of the transient continuity equation.

use granflow::fv::boundary::{SideBc, SideBcs};
use granflow::fv::discretise::{assemble, Convection, TimeTerm, Transport};
use granflow::fv::mesh::{Axis, Geometry, Mesh};
use std::f64::consts::PI;

const V: [f64; 2] = [3.0, 2.0];

fn psi(x: f64, z: f64) -> f64 {
    (PI * x).sin() * (PI * z).cos() + 0.5 * x * z
}
fn psi_x(x: f64, z: f64) -> f64 {
    PI * (PI * x).cos() * (PI * z).cos() + 0.5 * z
}
fn psi_z(x: f64, z: f64) -> f64 {
    -PI * (PI * x).sin() * (PI * z).sin() + 0.5 * x
}
fn gamma(x: f64, z: f64) -> f64 {
    1.0 + 0.5 * x * z
}

/// S = ∇·(vψ) − ∇·(Γ∇ψ) in planar (m = 0) or axisymmetric (m = 1, x = r) form,
/// (1/r^m)∂x[r^m(v_x ψ − Γψ_x)] + ∂z(v_z ψ − Γψ_z), differentiated with a
/// fourth-order central stencil of step 1e-3 (truncation ~1e-12, far below the
/// discretisation errors measured here).
fn source(x: f64, z: f64, m: i32, v: [f64; 2]) -> f64 {
    let fx = |x: f64| x.powi(m) * (v[0] * psi(x, z) - gamma(x, z) * psi_x(x, z));
    let fz = |z: f64| v[1] * psi(x, z) - gamma(x, z) * psi_z(x, z);
    let e = 1e-3;
    let d = |f: &dyn Fn(f64) -> f64, s: f64| {
        (f(s - 2.0 * e) - 8.0 * f(s - e) + 8.0 * f(s + e) - f(s + 2.0 * e)) / (12.0 * e)
    };
    d(&fx, x) / x.powi(m) + d(&fz, z)
}

/// Volume-weighted L2 error of the steady solve on an n×n stretched grid.
fn error(n: usize, geometry: Geometry, v: [f64; 2], scheme: Convection) -> f64 {
    let mesh = Mesh::new(
        Axis::stretched(0.5, 1.5, n, 1.0 + 1.0 / n as f64).unwrap(),
        Axis::stretched(0.0, 1.0, n, 1.0 - 0.5 / n as f64).unwrap(),
        geometry,
    )
    .unwrap();
    let m = if geometry == Geometry::Axisymmetric {
        1
    } else {
        0
    };
    let (nx, nz) = (mesh.nx(), mesh.nz());
    let mut diff = vec![0.0; nx * nz];
    let mut src = vec![0.0; nx * nz];
    for k in 0..nz {
        for i in 0..nx {
            let (x, z) = (mesh.x.centre(i), mesh.z.centre(k));
            diff[mesh.index(i, k)] = gamma(x, z);
            src[mesh.index(i, k)] = source(x, z, m, v);
        }
    }
    let mut xf = vec![0.0; (nx + 1) * nz];
    let mut zf = vec![0.0; nx * (nz + 1)];
    for k in 0..nz {
        for i in 0..=nx {
            xf[k * (nx + 1) + i] = v[0] * mesh.area_x(i, k);
        }
    }
    for k in 0..=nz {
        for i in 0..nx {
            zf[k * nx + i] = v[1] * mesh.area_z(i);
        }
    }
    let zc: Vec<f64> = (0..nz).map(|k| mesh.z.centre(k)).collect();
    let xc: Vec<f64> = (0..nx).map(|i| mesh.x.centre(i)).collect();
    let bcs = SideBcs {
        west: SideBc::Value(zc.iter().map(|&z| psi(0.5, z)).collect()),
        east: SideBc::Value(zc.iter().map(|&z| psi(1.5, z)).collect()),
        south: SideBc::Value(xc.iter().map(|&x| psi(x, 0.0)).collect()),
        north: SideBc::Value(xc.iter().map(|&x| psi(x, 1.0)).collect()),
    };
    let ones = vec![1.0; nx * nz];
    let t = Transport {
        diffusivity: &diff,
        capacity: &ones,
        x_flux: &xf,
        z_flux: &zf,
        source: &src,
        bcs: &bcs,
        convection: scheme,
    };
    // Deferred-correction iterations until the TVD correction is converged.
    let mut sol = vec![0.0; nx * nz];
    for _ in 0..200 {
        let (a, b) = assemble(&mesh, &t, &TimeTerm::Steady, &sol);
        let next = a.solve(&b).unwrap();
        let change = next
            .iter()
            .zip(&sol)
            .fold(0.0f64, |c, (a, b)| c.max((a - b).abs()));
        sol = next;
        if change < 1e-13 {
            break;
        }
    }
    let (mut e2, mut vol) = (0.0, 0.0);
    for k in 0..nz {
        for i in 0..nx {
            let dv = mesh.volume(i, k);
            e2 += (sol[mesh.index(i, k)] - psi(mesh.x.centre(i), mesh.z.centre(k))).powi(2) * dv;
            vol += dv;
        }
    }
    (e2 / vol).sqrt()
}

fn orders(geometry: Geometry, v: [f64; 2], scheme: Convection) -> Vec<f64> {
    let e: Vec<f64> = [16, 32, 64]
        .iter()
        .map(|&n| error(n, geometry, v, scheme))
        .collect();
    let o: Vec<f64> = e.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
    eprintln!("{geometry:?} v={v:?} {scheme:?}: errors {e:?}, orders {o:?}");
    o
}

#[test]
fn diffusion_operator_is_second_order_planar_and_axisymmetric() {
    // Design order 2: two-point central fluxes with series-mean Γ on a smoothly stretched grid.
    for g in [Geometry::Planar, Geometry::Axisymmetric] {
        for o in orders(g, [0.0, 0.0], Convection::Upwind) {
            assert!(o > 1.9, "{g:?}: order {o}");
        }
    }
}

#[test]
fn convection_orders_upwind_first_tvd_second() {
    // Upwind: first order (design); van Leer TVD: second order on smooth data, the
    // limiter's clipping at extrema costs a little (L2 norm, Leveque 2002 §6.12).
    for g in [Geometry::Planar, Geometry::Axisymmetric] {
        let up = orders(g, V, Convection::Upwind);
        // The 16→32 pair is pre-asymptotic (0.75 measured); the 32→64 pair approaches 1.
        assert!(
            up[1] > 0.8 && up[1] < 1.2 && up[1] > up[0],
            "{g:?} upwind {up:?}"
        );
        let tvd = orders(g, V, Convection::VanLeer);
        assert!(tvd.iter().all(|&o| o > 1.9), "{g:?} TVD {tvd:?}");
    }
}

#[test]
fn transient_continuity_conserves_mass_to_round_off() {
    // Σ φ V changes only by boundary fluxes; with periodic x and closed walls in z
    // every face flux enters two cells with opposite signs, so it is constant to
    // round-off for upwind and TVD, backward Euler and BDF2, around an obstacle.
    for (geometry, scheme) in [
        (Geometry::Planar, Convection::VanLeer),
        (Geometry::Axisymmetric, Convection::Upwind),
    ] {
        let (nx, nz) = (24, 16);
        let mut mask = vec![true; nx * nz];
        for k in 6..9 {
            for i in 10..13 {
                mask[k * nx + i] = false;
            }
        }
        let mesh = Mesh::new(
            Axis::uniform(0.2, 1.2, nx).unwrap(),
            Axis::stretched(0.0, 1.0, nz, 1.05).unwrap(),
            geometry,
        )
        .unwrap()
        .with_mask(mask)
        .unwrap();
        let mut xf = vec![0.0; (nx + 1) * nz];
        let mut zf = vec![0.0; nx * (nz + 1)];
        for k in 0..nz {
            for i in 0..=nx {
                xf[k * (nx + 1) + i] = (2.0 * PI * mesh.z.centre(k)).sin() * mesh.area_x(i, k);
            }
        }
        for k in 1..nz {
            for i in 0..nx {
                zf[k * nx + i] = 0.3 * (2.0 * PI * mesh.x.centre(i)).sin() * mesh.area_z(i);
            }
        }
        let zero = vec![0.0; nx * nz];
        let ones = vec![1.0; nx * nz];
        let bcs = SideBcs {
            west: SideBc::Periodic,
            east: SideBc::Periodic,
            south: SideBc::Flux(vec![0.0; nx]),
            north: SideBc::Flux(vec![0.0; nx]),
        };
        let t = Transport {
            diffusivity: &zero,
            capacity: &ones,
            x_flux: &xf,
            z_flux: &zf,
            source: &zero,
            bcs: &bcs,
            convection: scheme,
        };
        let mut phi: Vec<f64> = (0..nx * nz)
            .map(|c| {
                if mesh.mask()[c] {
                    0.3 + 0.2 * ((c % nx) as f64 / 3.0).sin()
                } else {
                    0.0
                }
            })
            .collect();
        let mass = |p: &[f64]| {
            let mut s = 0.0;
            for k in 0..nz {
                for i in 0..nx {
                    s += p[mesh.index(i, k)] * mesh.volume(i, k);
                }
            }
            s
        };
        let m0 = mass(&phi);
        let mut older = phi.clone();
        for step in 0..20 {
            let old = phi.clone();
            let time = if step == 0 {
                TimeTerm::BackwardEuler {
                    dt: 0.01,
                    old: &old,
                }
            } else {
                TimeTerm::Bdf2 {
                    dt: 0.01,
                    old: &old,
                    older: &older,
                }
            };
            let (a, b) = assemble(&mesh, &t, &time, &phi);
            phi = a.solve(&b).unwrap();
            older = old;
        }
        let rel = (mass(&phi) - m0).abs() / m0;
        // Round-off: 20 solves of ~400 unknowns in double precision.
        assert!(rel < 1e-13, "{geometry:?}: relative mass change {rel:e}");
        assert!(phi.iter().all(|p| p.is_finite()));
    }
}
