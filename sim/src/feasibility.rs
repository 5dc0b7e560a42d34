//! SPEC §8 for a configuration: can the robot follow `scenario.path` under the configured slip
//! and disturbance, and at what torque? The figures are `paths::check`'s, evaluated with the
//! nominal robot (`[robot]`, what the controllers know) and the plant's slip and disturbance
//! signals (`[plant]`) on the plant's tick over the run.

use msgs::config::Config;
use paths::check::{self, Dynamics, PathReport, Robot, Slip, Verdict};

/// The nominal robot of `cfg` as `paths::check` takes it.
pub fn robot(cfg: &Config) -> Robot {
    cfg.robot.body()
}

/// SPEC §8's figures for `cfg`'s path over its run, on the plant tick.
pub fn report(cfg: &Config) -> PathReport {
    let signals = plant::Signals::new(&cfg.plant);
    let slip = |t: f64| {
        let s = signals.slip(t);
        Slip {
            gamma_dot: s.gamma_dot,
            gamma_ddot: s.gamma_ddot,
            eta_dot: s.eta_dot,
            eta_ddot: s.eta_ddot,
        }
    };
    let disturbance = |t: f64| signals.disturbance(t);
    check::check(
        &cfg.path(),
        cfg.duration_s(),
        cfg.rates.plant_dt(),
        &Dynamics::of(&robot(cfg)),
        &slip,
        &disturbance,
    )
}

/// The verdict at the configured torque limit.
pub fn verdict(cfg: &Config, report: &PathReport) -> Verdict {
    report.feasible_at(cfg.actuator().torque_limit_nm)
}

/// The one-line warning `sim` and `run` print for an infeasible path (they run it anyway);
/// None for a feasible one.
pub fn warning(cfg: &Config) -> Option<String> {
    let r = report(cfg);
    let v = verdict(cfg, &r);
    (!v.feasible).then(|| {
        format!(
            "warning: path `{}` is not feasible: {} (SPEC §8; `supervisor path check` shows \
             the figures); running it anyway",
            cfg.scenario.path, v.reason
        )
    })
}
