//! A position law and a velocity law defined outside the registries' crates
//! (`stack_tests::outside_laws`), written only against `outer_loop::law::PositionLaw` and
//! `inner_loop::law::VelocityLaw`:
//! - in the in-process simulator (`Simulator::with_law`, `Simulator::with_laws`) and through
//!   registries extended with their entries (`law::build_from`, `inner_loop::law::build_from`),
//!   the position law's own section parsed and checked like a built-in law's;
//! - in the three-process stack's lockstep (`run_stack` with a directory whose `outer_loop` and
//!   `inner_loop` are the binaries `outer_loop_ahead` and `inner_loop_wheel_p`, each a `main` of
//!   three lines around `rt_shell::task`), bit for bit the simulator's run of the same laws.

use msgs::config::{ClockMode, Config, Override};
use outer_loop::law::{self, LawEntry, PositionLaw};
use sim::metrics::Metrics;
use sim::trace::TraceRow;
use sim::Simulator;
use stack_tests::outside_laws::{position_registry, velocity_registry, ENTRY};
use stack_tests::stack_support::{one_stack_at_a_time, release_bin, scratch};
use supervisor::stack::{run_stack, RunOptions};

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
    let registry: Vec<LawEntry> = position_registry();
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

/// Both loops' laws from outside their crates, in lockstep: deterministic, tracking, and the
/// velocity law is the one stepped (its torque differs from the built-in `dob`'s).
#[test]
fn outside_laws_for_both_loops_run_in_the_simulator() {
    let mut cfg = config(&[]);
    cfg.controller.law = "ahead_p".into();
    cfg.controller.velocity_law = Some("wheel_p".into());
    let registry = velocity_registry();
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

/// The simulator's rows of both outside laws on `cfg`.
fn sim_rows(cfg: &Config) -> Vec<TraceRow> {
    let outer = law::build_from(&position_registry(), cfg).expect("builds");
    let inner = inner_loop::law::build_from(&velocity_registry(), cfg).expect("builds");
    let mut sim = Simulator::with_laws(cfg, outer, inner_loop::VelocityController::with_law(inner));
    let mut rows = Vec::new();
    sim.run(|r| rows.push(r.row())).expect("the run completes");
    rows
}

/// The stack in lockstep with the caller's own loop binaries: a directory where `plant` is the
/// stack's and `outer_loop`, `inner_loop` are binaries whose registries hold the outside laws.
/// Its trace is the simulator's, bit for bit.
#[test]
fn outside_laws_run_in_the_stacks_lockstep_bit_for_bit_the_simulator() {
    let _one = one_stack_at_a_time();
    let dir = scratch("law-plugin-stack");
    let bins = dir.join("bin");
    std::fs::create_dir_all(&bins).unwrap();
    for (name, from) in [
        ("plant", "plant"),
        ("inner_loop", "inner_loop_wheel_p"),
        ("outer_loop", "outer_loop_ahead"),
    ] {
        let link = bins.join(name);
        let _ = std::fs::remove_file(&link);
        std::os::unix::fs::symlink(release_bin(from), &link).unwrap();
    }
    let mut cfg = config(&[("scenario.duration_s", "4")]);
    cfg.controller.law = "ahead_p".into();
    cfg.controller.velocity_law = Some("wheel_p".into());
    let table: toml::Table = toml::from_str("gain_per_s = 4.0").unwrap();
    cfg.controller.laws.insert("ahead_p".into(), table);
    let trace = dir.join("run.csv");
    let out = run_stack(
        &RunOptions {
            cfg: cfg.clone(),
            clock: ClockMode::Lockstep,
            bin_dir: bins,
            trace: Some(trace.clone()),
        },
        None,
    )
    .expect("the stack starts");
    assert!(
        out.summary.failure.is_none(),
        "the run failed: {:?}",
        out.summary.failure
    );
    let run = std::fs::read_to_string(&trace).expect("the run's trace");
    let mut sim = Vec::new();
    sim::trace::write_csv(&mut sim, &sim_rows(&cfg)).unwrap();
    let sim = String::from_utf8(sim).unwrap();
    assert_eq!(sim.lines().count(), 4_001, "4 s at 1 kHz plus the header");
    if let Some((i, (a, b))) = sim
        .lines()
        .zip(run.lines())
        .enumerate()
        .find(|(_, (a, b))| a != b)
    {
        panic!("line {i} differs:\n  sim:      {a}\n  lockstep: {b}");
    }
    assert_eq!(sim.lines().count(), run.lines().count(), "lengths differ");
    // The built-in `outer_loop` does not know the law: the stack's own binaries refuse it.
    assert!(law::build(&cfg).is_err());
}

/// The stack's own position loop does not hold the outside law: it refuses the configuration
/// as a configuration error (exit code 2), before it is ready, and the run fails saying so.
#[test]
fn the_stock_binary_refuses_an_outside_law_as_a_configuration_error() {
    let _one = one_stack_at_a_time();
    let dir = scratch("law-plugin-stock");
    let mut cfg = config(&[("scenario.duration_s", "1")]);
    cfg.controller.law = "ahead_p".into();
    let out = run_stack(
        &RunOptions {
            cfg,
            clock: ClockMode::Lockstep,
            bin_dir: release_bin("outer_loop").parent().unwrap().to_path_buf(),
            trace: Some(dir.join("run.csv")),
        },
        None,
    )
    .expect("the stack starts");
    let failure = out.summary.failure.expect("the run fails");
    assert!(
        failure.contains("outer_loop") && failure.contains("configuration error"),
        "{failure}"
    );
}
