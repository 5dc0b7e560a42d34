//! A position law defined outside the registry's crate, written only against
//! `outer_loop::law::PositionLaw`, runs through the in-process lockstep simulator
//! (`Simulator::with_law`) and through a registry extended with its entry (`law::build_from`),
//! its own section parsed and checked like a built-in law's.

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

fn copy(e: &LawEntry) -> LawEntry {
    LawEntry {
        name: e.name,
        summary: e.summary,
        build: e.build,
    }
}
