//! Step-by-step agreement of the shear-cell integrator with LAMMPS on two-sphere collisions
//! (velocity Verlet of `fix nve/sphere`, `pair gran/hooke/history`, `fix deform 1 xy erate 1
//! remap v flip yes`, `comm_modify vel yes`, LAMMPS 29 Sep 2021 - Update 2). The reference
//! numbers are LAMMPS's own output: `validation/dem/lammps/trajectory/in.pair` run with the
//! arguments given at each test, dump format `%.17g`.
//!
//! Why this test exists (issue 3, item 4): at the dilute point granflow's Θ sat 2.2 % below
//! LAMMPS and moved with dt, which suggested a difference between the two integration schemes.
//! There is none: the same initial state gives the same trajectory to round-off. The one
//! scheme difference is where LAMMPS keeps the box tilt during a step: `fix deform` updates
//! xy in `end_of_step`, so the forces of step n + 1 (positions x(n+1), half-step velocities
//! v(n+½), ghost velocities shifted by the tilt rate h_rate) see the tilt of time t_n, while
//! granflow places the image at the offset of t_(n+1). LAMMPS's Lees–Edwards offset therefore
//! lags granflow's by exactly γ̇ L_y dt at all times, a constant phase of the boundary
//! condition (the same as starting the shear one step later) that cannot change any steady
//! state. Starting granflow with offset −γ̇ L_y dt reproduces LAMMPS's trajectory; without it a
//! collision through the y boundary differs at the 10⁻³ level (a slightly different impact
//! parameter), which this test also checks, so it resolves the image position to one step.
//!
//! What does differ is a LAMMPS error at the box flip (`flip yes`, each unit of strain at
//! tilt L_x/2): FixDeform::pre_exchange re-wraps the atoms with Domain::remap(x, image),
//! which has no velocity argument, so an atom that crossed a y face since the last
//! neighbour build (LAMMPS re-wraps only then) is moved by L_y without the `remap v` jump
//! γ̇ L_y of its x velocity, and keeps a peculiar velocity of ≈ γ̇ L_y. At the dilute point
//! that heats LAMMPS's gas: validation/dem/README.md, "Agreement". The last test pins
//! granflow's treatment of that case.

use granflow::dem::cell::{Protocol, ShearCell};
use granflow::dem::contact::{ContactLaw, HistoryRotation, NormalDamping, NormalLaw};
use granflow::dem::forces::ForceField;
use granflow::dem::lees_edwards::LeesEdwardsBox;
use granflow::dem::particles::Particles;
use nalgebra::Vector3;

/// LAMMPS's time step at the dilute point, t_c/50 (validation/dem/lammps/in.dilute).
const DT: f64 = 9.940173660127392e-05;
/// γ_n of e = 0.9 at k_n = 2×10⁵, m_eff = 1/2 (validation/dem/lammps/README.md).
const GAMMA_N: f64 = 42.39785712414847;
const L: f64 = 6.0;
const RATE: f64 = 1.0;

/// Two unit spheres (m = 1) with the given centres and velocities, μ = 0, in a 6³ box sheared
/// at γ̇ = 1, the Lees–Edwards offset starting at `offset0`.
fn cell(x: [[f64; 3]; 2], v: [[f64; 3]; 2], offset0: f64) -> ShearCell<3> {
    let law = ContactLaw {
        normal: NormalLaw::Linear { k_n: 2.0e5 },
        damping: NormalDamping::PerMass { gamma_n: GAMMA_N },
        k_t: 2.0 / 7.0 * 2.0e5,
        gamma_t_ratio: 0.5,
        mu: 0.0,
        rotation: HistoryRotation::Project,
        dt: DT,
    };
    let mut p = Particles::new(
        x.iter().map(|c| Vector3::from(*c)).collect(),
        vec![0.5, 0.5],
        6.0 / std::f64::consts::PI,
    );
    for (pv, c) in p.v.iter_mut().zip(v.iter()) {
        *pv = Vector3::from(*c);
    }
    let mut bx = LeesEdwardsBox::new(Vector3::repeat(L));
    bx.offset = offset0;
    let forces = ForceField::new(law, 0.5, 2);
    ShearCell::new(p, bx, forces, Protocol::Steady { rate: RATE }, None, DT).unwrap()
}

/// Largest deviation of positions and velocities from LAMMPS's (x y z vx vy vz per atom).
fn deviation(c: &ShearCell<3>, lammps: [[f64; 6]; 2]) -> f64 {
    let mut worst: f64 = 0.0;
    for (i, l) in lammps.iter().enumerate() {
        for k in 0..3 {
            worst = worst.max((c.p.x[i][k] - l[k]).abs());
            worst = worst.max((c.p.v[i][k] - l[3 + k]).abs());
        }
    }
    worst
}

#[test]
fn collision_through_the_lees_edwards_boundary_follows_lammps_step_by_step() {
    // Sphere 1 leaves through the top face at step ≈ 40 (re-entering at the bottom with
    // v_x − γ̇ L_y) and then hits sphere 2's image one box up, which moves 6 faster in x; after
    // the collision sphere 1 crosses back through the bottom face. in.pair defaults.
    let x = [[2.0, 5.96, 3.0], [1.63, 1.06, 3.05]];
    let v = [[0.5, 1.0, 0.0], [-0.2, -1.0, 0.1]];
    // LAMMPS at step 1000, both atoms inside the box.
    let lammps = [
        [
            2.0576597699238897,
            5.958982286805012,
            2.9943677776324784,
            0.6795602098394307,
            -1.2693481824822481,
            -0.12729325960439974,
        ],
        [
            1.602160751056534,
            1.0610177131947747,
            3.065572396027702,
            -0.3795602098394319,
            1.2693481824822637,
            0.22729325960440058,
        ],
    ];
    // LAMMPS's tilt lags by one step (module comment): offset −γ̇ L_y dt at t = 0.
    let mut lagged = cell(x, v, -RATE * L * DT);
    let mut plain = cell(x, v, 0.0);
    for _ in 0..1000 {
        lagged.advance(false).unwrap();
        plain.advance(false).unwrap();
    }
    // Round-off only: the collision (50 steps of a stiff spring) amplifies the last bits of
    // the 0.02 % different order of floating-point operations to ≈ 1e-12.
    let dev = deviation(&lagged, lammps);
    assert!(dev < 1e-10, "deviation from LAMMPS {dev:e}");
    // The collision did happen (|Δv_y| = 2.27 from LAMMPS's velocities) ...
    assert!((lagged.p.v[0][1] - 1.0).abs() > 2.0);
    // ... and one step of image offset (6e-4 d) changes its outcome far beyond round-off, so
    // the agreement above pins the image position and velocity used at every step.
    let dev_plain = deviation(&plain, lammps);
    assert!(dev_plain > 1e-4, "offset lag not resolved: {dev_plain:e}");
}

#[test]
fn oblique_collision_in_the_sheared_box_follows_lammps_step_by_step() {
    // Away from the y faces the box tilt plays no part: no lag to emulate.
    // in.pair with -var x1 2.5 -var y1 3.0 -var x2 2.9 -var y2 4.2 -var nsteps 2000.
    let x = [[2.5, 3.0, 3.0], [2.9, 4.2, 3.05]];
    let v = [[0.5, 1.0, 0.0], [-0.2, -1.0, 0.1]];
    let lammps = [
        [
            2.5554058503449073,
            3.0649961610471372,
            2.99108866411742,
            -0.12414066709456273,
            -0.8982404332049456,
            -0.12642714323903512,
        ],
        [
            2.9042351916156184,
            4.135003838953725,
            3.078791683202945,
            0.4241406670945626,
            0.8982404332049456,
            0.22642714323903518,
        ],
    ];
    let mut c = cell(x, v, 0.0);
    for _ in 0..2000 {
        c.advance(false).unwrap();
    }
    let dev = deviation(&c, lammps);
    assert!(dev < 1e-11, "deviation from LAMMPS {dev:e}");
    assert!((c.p.v[0][1] - 1.0).abs() > 1.5);
}

#[test]
fn velocity_jump_is_applied_when_a_crossing_coincides_with_the_offset_wrap() {
    // LAMMPS 29 Sep 2021 misses exactly this (module comment): when `fix deform ... flip yes`
    // flips the box it re-wraps the atoms that crossed a y face since the last neighbour
    // build with Domain::remap, which moves them by L_y but leaves out the `remap v`
    // velocity jump γ̇ L_y. granflow wraps offset and particles in the same step; the
    // expected values are the Lees–Edwards map (lees_edwards.rs) applied by hand.
    let (vx, vy) = (0.25, 1.0);
    // Offset 3 − 3 dt grows by γ̇ L_y dt = 6 dt in the step to 3 + 3 dt and wraps to −3 + 3 dt;
    // the sphere starts half a step's flight below the top face.
    let mut c = cell(
        [[1.0, L - 0.5 * vy * DT, 3.0], [4.0, 3.0, 3.0]],
        [[vx, vy, 0.0], [0.0, 0.0, 0.0]],
        0.5 * L - 0.5 * RATE * L * DT,
    );
    c.advance(false).unwrap();
    let offset = -0.5 * L + 0.5 * RATE * L * DT;
    assert!((c.bx.offset - offset).abs() < 1e-15);
    // Re-entered at the bottom, shifted by −δ in x, x velocity lowered by γ̇ L_y.
    let x_expected = (1.0 + vx * DT - offset).rem_euclid(L);
    assert!((c.p.x[0][1] - 0.5 * vy * DT).abs() < 1e-15);
    assert!((c.p.x[0][0] - x_expected).abs() < 1e-14);
    assert_eq!(c.p.v[0][0], vx - RATE * L);
    assert_eq!(c.p.v[0][1], vy);
}
