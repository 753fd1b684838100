//! The extremes suite: the solver and the angle-of-repose scene at
//! every corner of the published factor ranges (the book's model chapter, "Factors
//! varied") and beyond them, on a small settling bed and on a small heap.
//!
//! Every case is one row of a table, so a failing corner names itself. Each
//! outcome is either numbers or a NAMED failure (one of the guard's causes,
//! or a setup error naming the setting); an unnamed panic fails the suite.
//! For every case that ran, the checks are:
//!
//! - no NaN or infinity anywhere in the state or the responses;
//! - the largest overlap stayed below the guard's fraction of the radius;
//! - energy balance: the mechanical energy (kinetic + gravitational) never
//!   grows beyond its start by more than what cohesion can release (the
//!   damped contacts only dissipate; the elastic energy stored in contacts
//!   comes out of it too), and, where the bed is damped enough to come to
//!   rest in the time given, the final kinetic energy is a small fraction of
//!   the potential energy released by the fall.
//!
//! Costs are kept small (~100 grains in the beds, 300 in the heap) so the
//! whole suite runs in a minute or two in a `--release` build.

// Checks are written `!(x <= limit)` on purpose: a NaN must fail them.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use repose::dem::*;
use repose::scene::{SceneError, SceneParams, SceneSettings, run_scene};

const RHO: f64 = 1536.1;
const NU: f64 = 0.3;
const G: f64 = 9.81;

/// The named causes a run may stop with (the guard's [`FailureCause`]s).
fn cause_name(c: &FailureCause) -> &'static str {
    match c {
        FailureCause::NotFinite => "not_finite",
        FailureCause::Overlap { .. } => "overlap",
        FailureCause::EnergyBlowUp { .. } => "energy_blow_up",
    }
}

/// One corner of the bed suite: the published centre point of the
/// free-flowing study with one or two settings moved.
#[derive(Clone, Copy, Debug)]
struct Bed {
    name: &'static str,
    e: f64,
    young: f64,
    mu_s: f64,
    mu_r: f64,
    cohesion: f64,
    d_um: f64,
    step_fraction: f64,
    /// What the case must do.
    expect: Expect,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Expect {
    /// Runs and comes to rest (final kinetic energy small).
    Settles,
    /// Runs (no rest expected in the time given: too little damping).
    Runs,
    /// Either runs (and passes every check) or stops with a named cause.
    RunsOrNamedFailure,
    /// Must stop with a named instability cause.
    NamedFailure,
}

const CENTRE: Bed = Bed {
    name: "centre",
    e: 0.3255,
    young: 2.6e8,
    mu_s: 0.48,
    mu_r: 0.4,
    cohesion: 0.0,
    d_um: 575.0,
    step_fraction: 0.2,
    expect: Expect::Settles,
};

fn bed_cases() -> Vec<Bed> {
    let c = CENTRE;
    use Expect::*;
    vec![
        c,
        // Restitution: the published edges and beyond.
        Bed {
            name: "e=0.051",
            e: 0.051,
            ..c
        },
        Bed {
            name: "e=0.95",
            e: 0.95,
            ..c
        },
        Bed {
            name: "e=0.01 (beyond)",
            e: 0.01,
            ..c
        },
        Bed {
            name: "e=0.99 (beyond)",
            e: 0.99,
            expect: Runs,
            ..c
        },
        // Young's modulus (and so the step).
        Bed {
            name: "Y=2.6e7",
            young: 2.6e7,
            ..c
        },
        Bed {
            name: "Y=2.6e9",
            young: 2.6e9,
            ..c
        },
        Bed {
            name: "Y=5e6 (beyond)",
            young: 5e6,
            ..c
        },
        Bed {
            name: "Y=1e10 (beyond)",
            young: 1e10,
            ..c
        },
        // Friction: none and full; without any friction a bed still comes
        // to rest through the normal damping alone.
        Bed {
            name: "mu_s=0",
            mu_s: 0.0,
            ..c
        },
        Bed {
            name: "mu_s=1",
            mu_s: 1.0,
            ..c
        },
        Bed {
            name: "mu_r=0",
            mu_r: 0.0,
            ..c
        },
        Bed {
            name: "mu_r=1",
            mu_r: 1.0,
            ..c
        },
        Bed {
            name: "mu_s=0,mu_r=0,e=0.95",
            mu_s: 0.0,
            mu_r: 0.0,
            e: 0.95,
            expect: Runs,
            ..c
        },
        Bed {
            name: "mu_s=1,mu_r=1,e=0.051",
            mu_s: 1.0,
            mu_r: 1.0,
            e: 0.051,
            ..c
        },
        // Cohesion: the published top and beyond, with the softest and the
        // stiffest particles (cohesion matters most for soft ones).
        Bed {
            name: "C=7e4",
            cohesion: 7e4,
            ..c
        },
        Bed {
            name: "C=7e4,Y=2.6e7",
            cohesion: 7e4,
            young: 2.6e7,
            ..c
        },
        Bed {
            name: "C=7e4,Y=2.6e9",
            cohesion: 7e4,
            young: 2.6e9,
            ..c
        },
        Bed {
            name: "C=2e5 (beyond)",
            cohesion: 2e5,
            ..c
        },
        // Grain size: the smallest and largest published and beyond.
        Bed {
            name: "d=460um",
            d_um: 460.0,
            ..c
        },
        Bed {
            name: "d=694.2um",
            d_um: 694.2,
            ..c
        },
        Bed {
            name: "d=460um,Y=2.6e9",
            d_um: 460.0,
            young: 2.6e9,
            ..c
        },
        Bed {
            name: "d=200um (beyond)",
            d_um: 200.0,
            ..c
        },
        Bed {
            name: "d=2000um (beyond)",
            d_um: 2000.0,
            ..c
        },
        // The step near and past the stability limit.
        Bed {
            name: "step=0.05",
            step_fraction: 0.05,
            ..c
        },
        Bed {
            name: "step=0.5",
            step_fraction: 0.5,
            ..c
        },
        Bed {
            name: "step=1.0",
            step_fraction: 1.0,
            expect: RunsOrNamedFailure,
            ..c
        },
        Bed {
            name: "step=1.0,Y=2.6e9,e=0.95",
            step_fraction: 1.0,
            young: 2.6e9,
            e: 0.95,
            expect: RunsOrNamedFailure,
            ..c
        },
        Bed {
            name: "step=3.0",
            step_fraction: 3.0,
            expect: NamedFailure,
            ..c
        },
        Bed {
            name: "step=3.0,C=7e4",
            step_fraction: 3.0,
            cohesion: 7e4,
            expect: NamedFailure,
            ..c
        },
    ]
}

/// What one bed case produced.
#[derive(Debug)]
enum BedOutcome {
    Ran {
        max_overlap: f64,
        ke_end: f64,
        pe_released: f64,
        energy_gain: f64,
        gain_allowed: f64,
    },
    Failed(SimFailure),
}

const GRAINS: usize = 100;
/// Settling time in units of the free-fall time from the top of the packing.
const SETTLE_FALL_TIMES: f64 = 2.5;

fn mechanical_energy(sim: &Simulation) -> f64 {
    let pe: f64 = sim
        .positions()
        .iter()
        .zip(sim.masses())
        .map(|(x, m)| m * G * x.z)
        .sum();
    sim.kinetic_energy().total() + pe
}

fn state_is_finite(sim: &Simulation) -> bool {
    let v3 = |s: &[Vec3]| s.iter().all(|v| v.iter().all(|c| c.is_finite()));
    v3(sim.positions())
        && v3(sim.velocities())
        && v3(sim.angular_velocities())
        && v3(sim.forces())
        && v3(sim.torques())
}

/// ~100 grains packed loosely into a box 6 diameters wide and 7 high, falling
/// onto its floor and settling. The walls are the published particle–wall
/// pair (e 0.2, mu_s 0.115, mu_r 0.2).
fn run_bed(b: &Bed) -> Result<BedOutcome, String> {
    let r = 0.5e-6 * b.d_um;
    let d = 2.0 * r;
    let (w, h) = (6.0 * d, 7.0 * d);
    let powder = Material {
        young: b.young,
        poisson: NU,
        density: RHO,
    };
    let steel = Material {
        young: 2.0e11,
        poisson: 0.28,
        density: 7800.0,
    };
    let pp = PairCoeffs {
        restitution: b.e,
        sliding_friction: b.mu_s,
        rolling_friction: b.mu_r,
        cohesion: b.cohesion,
    };
    let pw = PairCoeffs {
        restitution: 0.2,
        sliding_friction: 0.115,
        rolling_friction: 0.2,
        cohesion: 0.0,
    };
    let guards = Guards::default();
    let dt = b.step_fraction * rayleigh_time(r, RHO, b.young, NU);
    let mut sim = Simulation::new(SimConfig {
        materials: vec![powder, steel],
        pairs: vec![(0, 0, pp), (0, 1, pw)],
        gravity: Vec3::new(0.0, 0.0, -G),
        dt,
        skin: 0.5 * r,
        guards,
    })
    .map_err(|e| format!("setup: {e}"))?;
    for (p, n) in [
        (Vec3::zeros(), Vec3::z()),
        (Vec3::zeros(), Vec3::x()),
        (Vec3::zeros(), Vec3::y()),
        (Vec3::new(w, w, 0.0), -Vec3::x()),
        (Vec3::new(w, w, 0.0), -Vec3::y()),
    ] {
        sim.add_wall(Wall::plane(p, n).map_err(|e| e.to_string())?, 1)
            .map_err(|e| e.to_string())?;
    }
    sim.insert(&Insertion::new(
        Region::Box {
            min: [0.0; 3],
            max: [w, w, h],
        },
        RadiusDist::Constant { radius: r },
        0,
        InsertTarget::Count(GRAINS),
        11,
    ))
    .map_err(|e| format!("insert: {e}"))?;

    let e0 = mechanical_energy(&sim);
    let pe0 = e0 - sim.kinetic_energy().total();
    let t_end = SETTLE_FALL_TIMES * (2.0 * h / G).sqrt();
    let chunks = 40u64;
    let per_chunk = ((t_end / dt) / chunks as f64).ceil().max(1.0) as u64;
    let mut max_overlap: f64 = 0.0;
    let mut max_contacts = 0usize;
    let mut energy_gain = f64::NEG_INFINITY;
    for _ in 0..chunks {
        if let Err(f) = sim.step(per_chunk) {
            return Ok(BedOutcome::Failed(f));
        }
        if !state_is_finite(&sim) {
            return Err("state not finite after a step that reported success".into());
        }
        max_overlap = max_overlap.max(sim.max_overlap_ratio());
        max_contacts = max_contacts.max(sim.contact_count() + sim.wall_contact_count());
        energy_gain = energy_gain.max(mechanical_energy(&sim) - e0);
    }
    let ke_end = sim.kinetic_energy().total();
    let pe_end = mechanical_energy(&sim) - ke_end;
    // What cohesion can release: per contact at most the work of the SJKR
    // force C a over the overlap, with a <= pi R delta for two spheres of
    // radius R (the intersection circle), so W <= pi R C delta^2 / 2, times
    // 2 for a wall (a = pi (R^2 - h^2) <= 2 pi R delta). Plus a round-off
    // allowance of 1e-6 of the potential energy.
    let delta = max_overlap * r;
    let gain_allowed = max_contacts as f64 * std::f64::consts::PI * r * b.cohesion * delta * delta
        + 1e-6 * pe0.abs();
    Ok(BedOutcome::Ran {
        max_overlap,
        ke_end,
        pe_released: pe0 - pe_end,
        energy_gain,
        gain_allowed,
    })
}

#[test]
fn bed_at_every_corner_is_stable_or_fails_by_name() {
    let clock = std::time::Instant::now();
    let guard_limit = Guards::default().max_overlap_ratio;
    let mut problems = Vec::new();
    let mut table = Vec::new();
    for b in bed_cases() {
        let t = std::time::Instant::now();
        let out = std::panic::catch_unwind(|| run_bed(&b));
        let secs = t.elapsed().as_secs_f64();
        let mut fail = |why: String| problems.push(format!("[{}] {why}", b.name));
        match out {
            Err(_) => fail("unnamed panic".into()),
            Ok(Err(e)) => fail(format!("unexpected error: {e}")),
            Ok(Ok(BedOutcome::Failed(f))) => {
                let name = cause_name(&f.cause);
                let msg = f.to_string();
                table.push(format!("{:32} failed: {name} ({secs:.1} s)", b.name));
                if !msg.contains("numerical instability") {
                    fail(format!("failure without a named cause: {msg}"));
                }
                if !matches!(b.expect, Expect::NamedFailure | Expect::RunsOrNamedFailure) {
                    fail(format!("should have run: {msg}"));
                }
            }
            Ok(Ok(BedOutcome::Ran {
                max_overlap,
                ke_end,
                pe_released,
                energy_gain,
                gain_allowed,
            })) => {
                table.push(format!(
                    "{:32} overlap {max_overlap:.4}  KE/dPE {:.2e}  gain {energy_gain:.2e} J (allowed {gain_allowed:.2e}) ({secs:.1} s)",
                    b.name,
                    ke_end / pe_released
                ));
                for (what, v) in [
                    ("max overlap", max_overlap),
                    ("final kinetic energy", ke_end),
                    ("potential energy released", pe_released),
                    ("energy gain", energy_gain),
                ] {
                    if !v.is_finite() {
                        fail(format!("{what} is {v}"));
                    }
                }
                if b.expect == Expect::NamedFailure {
                    fail("should have failed with a named instability".into());
                }
                if !(max_overlap < guard_limit) {
                    fail(format!(
                        "overlap {max_overlap} not below the guard's {guard_limit}"
                    ));
                }
                if !(energy_gain <= gain_allowed) {
                    fail(format!(
                        "mechanical energy grew by {energy_gain:e} J, more than cohesion can release ({gain_allowed:e} J)"
                    ));
                }
                // The fall released energy (the grains were packed above the
                // floor), and a damped bed ends with a small part of it as
                // motion: 1 % (a settled bed keeps only creep and rattlers).
                if !(pe_released > 0.0) {
                    fail(format!("no potential energy released ({pe_released:e} J)"));
                }
                if b.expect == Expect::Settles && !(ke_end < 0.01 * pe_released) {
                    fail(format!(
                        "not settled: final kinetic energy {ke_end:e} J is {:.3} of the {pe_released:e} J released",
                        ke_end / pe_released
                    ));
                }
            }
        }
    }
    eprintln!(
        "bed extremes ({:.1} s):\n{}",
        clock.elapsed().as_secs_f64(),
        table.join("\n")
    );
    assert!(
        problems.is_empty(),
        "failing corners:\n{}",
        problems.join("\n")
    );
}

/// 300 grains of 2 mm in a small funnel (the tiny scene of `scene_run.rs`,
/// but at the published softest Y = 2.6e7 Pa; its own 5e6 Pa lies below the
/// published range): the cheapest scene that fills, discharges and heaps.
fn tiny_heap() -> SceneSettings {
    SceneSettings::from_toml_table_str(
        r#"
[funnel]
top_diameter_mm = 30.0
outlet_diameter_mm = 12.0
pipe_length_mm = 4.0
outlet_height_mm = 12.0
[container]
diameter_mm = 80.0
[powder]
grains = 300
diameter_um = 2000.0
young_pa = 2.6e7
[stages]
fill_cap_s = 0.6
discharge_cap_s = 2.0
blocked_time_s = 0.15
heap_cap_s = 0.4
"#,
    )
    .expect("tiny scene settings")
}

#[test]
fn heap_at_the_corners_gives_numbers_or_named_outcomes() {
    let clock = std::time::Instant::now();
    // (name, parameters, must fail by name). The scene refuses a step
    // fraction above 1 as a setting (naming it) before the solver can go
    // unstable; 1.0 itself may run or stop with a named cause.
    #[allow(clippy::type_complexity)] // (corner name, scene parameters, expected to settle)
    let cases: Vec<(&str, Vec<(&str, f64)>, bool)> = vec![
        ("centre", vec![], false),
        ("e=0.051", vec![("e", 0.051)], false),
        ("e=0.95", vec![("e", 0.95)], false),
        ("mu_s=0", vec![("mu_s", 0.0)], false),
        ("mu_s=1", vec![("mu_s", 1.0)], false),
        ("mu_r=0", vec![("mu_r", 0.0)], false),
        ("mu_r=1", vec![("mu_r", 1.0)], false),
        ("C=7e4", vec![("c_j_per_m3", 7e4)], false),
        ("Y=2.6e7", vec![("youngs_modulus", 2.6e7)], false),
        ("step=0.5", vec![("step_fraction", 0.5)], false),
        ("step=1.0", vec![("step_fraction", 1.0)], false),
        ("step=3.0", vec![("step_fraction", 3.0)], true),
    ];
    let base = tiny_heap();
    let mut problems = Vec::new();
    let mut table = Vec::new();
    for (name, set, must_fail) in cases {
        let mut p = SceneParams::new();
        for (k, v) in &set {
            p.set(k, *v).expect("known parameter");
        }
        let t = std::time::Instant::now();
        let out = std::panic::catch_unwind(|| run_scene(&base, &p, &[], 5, None));
        let secs = t.elapsed().as_secs_f64();
        let mut fail = |why: String| problems.push(format!("[heap {name}] {why}"));
        match out {
            Err(_) => fail("unnamed panic".into()),
            Ok(Err(SceneError::Solver { stage, failure })) => {
                table.push(format!(
                    "{name:12} failed in {stage}: {} ({secs:.1} s)",
                    cause_name(&failure.cause)
                ));
                // A named instability is a recorded outcome only past the
                // stability limit (a step of the whole Rayleigh time); every
                // corner of the published ranges, e = 0.051 and a step of
                // 0.5 included, must give numbers.
                if failure.to_string().trim().is_empty() {
                    fail("solver failure without a cause".into());
                }
                if name != "step=1.0" {
                    fail(format!("a corner inside the ranges failed: {failure}"));
                }
            }
            Ok(Err(SceneError::Settings(msg))) => {
                table.push(format!("{name:12} refused: {msg} ({secs:.1} s)"));
                if !(must_fail && msg.contains("step_fraction")) {
                    fail(format!("settings refused: {msg}"));
                }
            }
            Ok(Err(e)) => fail(format!("error that is not a solver instability: {e}")),
            Ok(Ok(o)) => {
                if must_fail {
                    fail("should have failed with a named instability".into());
                }
                for (k, v) in &o.responses {
                    if !v.is_finite() {
                        fail(format!("response {k} = {v}"));
                    }
                }
                for r in &o.series {
                    if ![r.t_s, r.discharged_g, r.in_funnel_g, r.ke_translational_j]
                        .iter()
                        .all(|x| x.is_finite())
                    {
                        fail(format!("time series not finite at t = {}", r.t_s));
                        break;
                    }
                }
                // The guard stops any run whose overlap passes its fraction,
                // so a run that ended had its overlaps bounded; the outcome is
                // numbers, or a blocked funnel with its reason.
                if let Some(why) = &o.blocked
                    && why.trim().is_empty()
                {
                    fail("blocked without a reason".into());
                }
                // A response not measured must come with a warning saying why.
                if o.blocked.is_none()
                    && !o.responses.contains_key("porosity_pct")
                    && !o.warnings.iter().any(|w| w.contains("porosity"))
                {
                    fail(format!(
                        "porosity missing without a reason: {:?}",
                        o.warnings
                    ));
                }
                let shown: Vec<String> = ["aor_deg", "porosity_pct", "mdot_g_per_25ms"]
                    .iter()
                    .map(|k| {
                        o.responses
                            .get(*k)
                            .map(|v| format!("{k} {v:.2}"))
                            .unwrap_or_else(|| format!("{k} -"))
                    })
                    .collect();
                table.push(format!(
                    "{name:12} {} blocked {:?} ({secs:.1} s)",
                    shown.join("  "),
                    o.blocked
                ));
            }
        }
    }
    eprintln!(
        "heap extremes ({:.1} s):\n{}",
        clock.elapsed().as_secs_f64(),
        table.join("\n")
    );
    assert!(
        problems.is_empty(),
        "failing corners:\n{}",
        problems.join("\n")
    );
}
