//! A position law defined outside the registry's crate, written only against
//! `outer_loop::law::PositionLaw`, runs through the in-process lockstep simulator
//! (`Simulator::with_law`) and through a registry extended with its entry (`law::build_from`),
//! its own section parsed and checked like a built-in law's. A velocity law defined here too,
//! written only against `inner_loop::law::VelocityLaw`, runs with it in the simulator
//! (`Simulator::with_laws`) and through an extended velocity registry
//! (`inner_loop::law::build_from`, selected by `controller.velocity_law`).

use msgs::config::{Config, Override};
use outer_loop::law::{self, LawContext, LawEntry, LawError, PositionLaw, LAWS};
use outer_loop::{Measured, PositionOutput, RefSample};
use supervisor::metrics::Metrics;
use supervisor::sim::Simulator;
use supervisor::trace::TraceRow;

/// Feedforward plus a proportional pull of the point `l` ahead of M to the point `l` ahead of D
/// along the reference (so that M itself is brought onto D): textbook, no slip model.
struct AheadP {
    l: f64,
    k: f64,
    r: f64,
    b: f64,
}

impl PositionLaw for AheadP {
    fn step(&mut self, _t: f64, r: &RefSample, m: &Measured, _dt: f64) -> PositionOutput {
        let (s, c) = m.pose[2].sin_cos();
        let p = [m.pose[0] + self.l * c, m.pose[1] + self.l * s];
        let speed = r.v[0].hypot(r.v[1]).max(1e-9);
        let u = [r.v[0] / speed, r.v[1] / speed];
        let along = u[0] * r.a[0] + u[1] * r.a[1];
        // D' = D + l·u and its rate D + l·(ẍ_D − (u·ẍ_D)u)/|ẋ_D|.
        let target = [r.p[0] + self.l * u[0], r.p[1] + self.l * u[1]];
        let du = [
            (r.a[0] - along * u[0]) / speed,
            (r.a[1] - along * u[1]) / speed,
        ];
        let e = [target[0] - p[0], target[1] - p[1]];
        let pd = [
            r.v[0] + self.l * du[0] + self.k * e[0],
            r.v[1] + self.l * du[1] + self.k * e[1],
        ];
        let fwd = c * pd[0] + s * pd[1];
        let yaw = (-s * pd[0] + c * pd[1]) / self.l;
        PositionOutput {
            v_d: [(fwd + self.b * yaw) / self.r, (fwd - self.b * yaw) / self.r],
            desired: r.p,
            target: r.p,
            e_p: e,
            d_hat: [0.0; 2],
        }
    }

    fn resume(&mut self) {}
}

fn build(mut ctx: LawContext) -> Result<Box<dyn PositionLaw>, LawError> {
    let l = ctx.section.f64("lookahead_m", 0.1, |x| x > 0.0, "> 0")?;
    let k = ctx.section.f64("gain_per_s", 3.0, |x| x > 0.0, "> 0")?;
    ctx.section.finish()?;
    Ok(Box::new(AheadP {
        l,
        k,
        r: ctx.cfg.robot.r,
        b: ctx.cfg.robot.b,
    }))
}

const ENTRY: LawEntry = LawEntry {
    name: "ahead_p",
    summary: "test: feedforward + P on the look-ahead point",
    build,
};

/// A 2 m circle at 1.5 m/s without slip, starting on it.
fn config(extra: &[(&str, &str)]) -> Config {
    let mut sets: Vec<Override> = [
        ("scenario.path", "circle"),
        ("scenario.duration_s", "12"),
        ("plant.slip_scale", "0"),
        ("plant.disturbance_scale", "0"),
    ]
    .iter()
    .chain(extra)
    .map(|(k, v)| Override {
        key: k.to_string(),
        value: v.to_string(),
    })
    .collect();
    sets.shrink_to_fit();
    Config::from_toml_str("", "test", &sets).expect("config")
}

fn run(cfg: &Config, law: Box<dyn PositionLaw>) -> Vec<TraceRow> {
    let mut sim = Simulator::with_law(cfg, law);
    let mut rows = Vec::new();
    sim.run(|r| rows.push(r.row())).expect("the run completes");
    rows
}

#[test]
fn an_outside_law_runs_in_the_simulator_deterministically_and_tracks() {
    let cfg = config(&[]);
    let registry: Vec<LawEntry> = vec![ENTRY];
    let make = || {
        let mut c = cfg.clone();
        c.controller.law = "ahead_p".into();
        law::build_from(&registry, &c).expect("builds")
    };
    let a = run(&cfg, make());
    let b = run(&cfg, make());
    assert_eq!(a.len(), 12_000);
    assert!(
        a.iter().zip(&b).all(|(x, y)| x == y),
        "two lockstep runs of the same law differ"
    );
    let m = Metrics::of(&a, &cfg);
    assert!(
        m.error.steady_mean_m < 0.01,
        "steady mean {} m without slip",
        m.error.steady_mean_m
    );
}

#[test]
fn an_extended_registry_parses_the_outside_laws_section() {
    let registry: Vec<LawEntry> = LAWS.iter().map(copy).chain([ENTRY]).collect();
    let mut c = config(&[]);
    c.controller.law = "ahead_p".into();
    let table: toml::Table = toml::from_str("gain_per_s = 5.0\nzz = 1").unwrap();
    c.controller.laws.insert("ahead_p".into(), table);
    let err = law::build_from(&registry, &c).err().expect("zz is no key");
    assert_eq!(
        err.to_string(),
        "controller.ahead_p.zz: unknown key (allowed: lookahead_m, gain_per_s)"
    );
    // The built-in registry alone does not know it.
    assert!(law::build(&c).is_err());
    c.controller.laws.get_mut("ahead_p").unwrap().remove("zz");
    assert!(law::build_from(&registry, &c).is_ok());
}

/// A textbook velocity law: the nominal model's inertia times a proportional pull of each
/// wheel's speed to its reference, no observer.
struct WheelP {
    k: f64,
    inertia: f64,
}

impl inner_loop::law::VelocityLaw for WheelP {
    fn step(&mut self, v: [f64; 2], v_d: [f64; 2], _dt: f64) -> inner_loop::VelocityOutput {
        let e = [v[0] - v_d[0], v[1] - v_d[1]];
        inner_loop::VelocityOutput {
            tau: [-self.inertia * self.k * e[0], -self.inertia * self.k * e[1]],
            e_v: e,
            d_hat: [0.0; 2],
        }
    }
    fn resume(&mut self) {}
}

fn wheel_p(cfg: &Config) -> Box<dyn inner_loop::law::VelocityLaw> {
    // m11 of SPEC §1's M with the nominal parameters: a wheel's own share of the inertia.
    Box::new(WheelP {
        k: 40.0,
        inertia: msgs::robot::DynamicsCoeffs::new(&cfg.robot).m11,
    })
}

const WHEEL_P: inner_loop::law::VelocityLawEntry = inner_loop::law::VelocityLawEntry {
    name: "wheel_p",
    summary: "a proportional wheel-speed law (test)",
    build: wheel_p,
};

/// Both loops' laws from outside their crates, in lockstep: deterministic, tracking, and the
/// velocity law is the one stepped (its torque differs from the built-in `dob`'s).
#[test]
fn outside_laws_for_both_loops_run_in_the_simulator() {
    let mut cfg = config(&[]);
    cfg.controller.law = "ahead_p".into();
    cfg.controller.velocity_law = Some("wheel_p".into());
    let registry: Vec<inner_loop::law::VelocityLawEntry> = inner_loop::law::VELOCITY_LAWS
        .iter()
        .map(|e| inner_loop::law::VelocityLawEntry {
            name: e.name,
            summary: e.summary,
            build: e.build,
        })
        .chain([WHEEL_P])
        .collect();
    assert!(inner_loop::law::build(&cfg).is_err(), "not a built-in");
    let go = || {
        let outer = law::build_from(&[ENTRY], &cfg).expect("builds");
        let inner = inner_loop::law::build_from(&registry, &cfg).expect("builds");
        let mut sim =
            Simulator::with_laws(&cfg, outer, inner_loop::VelocityController::with_law(inner));
        let mut rows = Vec::new();
        sim.run(|r| rows.push(r.row())).expect("the run completes");
        rows
    };
    let (a, b) = (go(), go());
    assert_eq!(a, b, "two lockstep runs differ");
    let m = Metrics::of(&a, &cfg);
    assert!(
        m.error.steady_mean_m < 0.05,
        "steady mean {} m",
        m.error.steady_mean_m
    );
    let mut dob_cfg = cfg.clone();
    dob_cfg.controller.velocity_law = None;
    let dob = run(&dob_cfg, law::build_from(&[ENTRY], &dob_cfg).unwrap());
    assert!(
        a.iter().zip(&dob).any(|(x, y)| x.tau_r != y.tau_r),
        "the law was not stepped"
    );
}

fn copy(e: &LawEntry) -> LawEntry {
    LawEntry {
        name: e.name,
        summary: e.summary,
        build: e.build,
    }
}
