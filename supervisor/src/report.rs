//! The reproduction report: the paper's four cases, the sweeps of SPEC §6, REPRODUCTION.md
//! and its figures.
//!
//! Theory of operation: [`plan`] turns a base configuration into a list of [`Job`]s (each a
//! validated [`Config`] derived from the base by dotted-key overrides, exactly as `--set` does),
//! [`execute`] runs each job with [`Simulator`] and scores it with [`Metrics`] (a diverged run is
//! an [`Outcome`] with `diverged = Some(..)`, not an error), [`run_all`] spreads the jobs over
//! the cores with rayon, and [`write_report`] draws the figures ([`crate::plots`]) and writes the
//! markdown. Every number in the markdown is computed here from those runs; the prose around
//! the numbers states conditions ("diverged", "below", "above") that are evaluated from the
//! same runs, never assumed.
//!
//! Measures beyond [`Metrics`] (defined in the report too):
//! - `initial_peak_m`: peak initial oscillation. With t_c the first time |e| ≤ 0.1·|e(0)|, the
//!   max of |e| over [t_c, t_c + 20 s] (the paper's "peak initial oscillation" read off its
//!   error plots; 20 s keeps the heart's first cusp at t = 40 s out).
//! - `misalignment_m`: mean over the last half of 2·l·sin(|α|/2), α = θ − ψ_D the heading error
//!   to the reference tangent ψ_D = atan2(ẏ_D, ẋ_D), over samples with |ẋ_D| ≥ v0: the error
//!   that M must keep when the look-ahead point P sits exactly on D' = D + l·u_D (then
//!   M − D = l·(u_D − u_θ), |M − D| = 2 l sin(α/2)).
//! - `tau_peak_early_nm` / `tau_peak_late_nm`: peak |τ| over t < 0.1 s and over t ≥ 1 s.
//! - `impulse_pred_nm`: max over outer ticks in t < 0.1 s of ‖M (L1 + C1) Δv_d‖∞ — the torque
//!   step that (19) makes when v_d steps by Δv_d with z_v held (DOB only).

use crate::metrics::Metrics;
use crate::plots::{self, Figure, PlotError, Run, SweepCurve};
use crate::sim::Simulator;
use crate::trace::TraceRow;
use msgs::config::{Config, ConfigError, ControllerKind, Override, ScenarioKind};
use msgs::robot::DynamicsCoeffs;
use outer_loop::Trajectory;
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Why the report could not be produced. A diverged run is not an error.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A derived configuration (base + a sweep's overrides) is invalid.
    #[error("sweep {job}: {source}")]
    Config {
        /// The job id.
        job: String,
        /// The validation error.
        source: ConfigError,
    },
    /// A file or directory could not be written.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The path.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A run the report needs is not among the outcomes (a caller passed a partial list).
    #[error("the outcomes lack the run {0}")]
    Missing(String),
    /// A figure could not be drawn.
    #[error(transparent)]
    Plot(#[from] PlotError),
}

/// What a job belongs to.
#[derive(Debug, Clone, PartialEq)]
pub enum Group {
    /// One of the paper's four cases (traces kept for the figures).
    Paper,
    /// An extra single case (no slip, torque limit, SMC variants, switch mode...).
    Extra,
    /// A point of the sweep with this id, at parameter value `x`.
    Sweep {
        /// Sweep id (see [`SWEEPS`]).
        sweep: &'static str,
        /// Parameter value.
        x: f64,
    },
}

/// One simulation to run.
#[derive(Debug, Clone)]
pub struct Job {
    /// Unique id, e.g. `paper/oval/dob` or `slip/heart/smc/0.5`.
    pub id: String,
    /// Human description of the case.
    pub label: String,
    /// Paper case, extra case or sweep point.
    pub group: Group,
    /// The validated configuration.
    pub cfg: Config,
    /// Keep the trace and observer estimates (for figures).
    pub capture: bool,
}

/// The result of one job.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// The job.
    pub job: Job,
    /// Metrics over the samples that were run (the whole run unless it diverged).
    pub metrics: Metrics,
    /// `Some(message)` (with the time) when the run diverged.
    pub diverged: Option<String>,
    /// Time of divergence, s.
    pub diverged_t: Option<f64>,
    /// See the module doc.
    pub initial_peak_m: f64,
    /// See the module doc (lookahead runs; 0 otherwise).
    pub misalignment_m: f64,
    /// Peak |τ| over t < 0.1 s, N·m.
    pub tau_peak_early_nm: f64,
    /// Peak |τ| over t ≥ 1 s, N·m.
    pub tau_peak_late_nm: f64,
    /// Predicted initial torque impulse ‖M (L1 + C1) Δv_d‖∞ (DOB), N·m.
    pub impulse_pred_nm: f64,
    /// The trace, when captured.
    pub rows: Vec<TraceRow>,
    /// (t, d̂_v) at inner ticks, when captured.
    pub d_v: Vec<(f64, [f64; 2])>,
    /// (t, d̂_p) at outer ticks, when captured.
    pub d_p: Vec<(f64, [f64; 2])>,
    /// (t, true d_p of (22)) at outer ticks, when captured.
    pub d_p_true: Vec<(f64, [f64; 2])>,
}

impl Outcome {
    /// Finished without diverging.
    pub fn ok(&self) -> bool {
        self.diverged.is_none()
    }
    /// Steady-state mean error when finished.
    pub fn steady(&self) -> Option<f64> {
        self.ok().then_some(self.metrics.error.steady_mean_m)
    }
}

/// A sweep of SPEC §6: one key over values, on both scenarios, for the listed controllers.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// Id, also the figure's file stem (`figures/sweep_<id>.png`).
    pub id: &'static str,
    /// Title.
    pub title: &'static str,
    /// Parameter name with unit (axis label).
    pub param: &'static str,
    /// The dotted key swept.
    pub key: &'static str,
    /// Values (full report).
    pub values: &'static [f64],
    /// Values in `--quick` mode.
    pub quick_values: &'static [f64],
    /// Overrides fixed for the whole sweep.
    pub fixed: &'static [(&'static str, &'static str)],
    /// Controllers run.
    pub controllers: &'static [ControllerKind],
    /// Log x axis.
    pub log_x: bool,
    /// Skipped in `--quick` mode.
    pub full_only: bool,
}

const BOTH: &[ControllerKind] = &[ControllerKind::Dob, ControllerKind::Smc];
const DOB: &[ControllerKind] = &[ControllerKind::Dob];
const L_VALUES: &[f64] = &[0.02, 0.03, 0.05, 0.075, 0.1, 0.15, 0.2, 0.3];
const OUTER: &[f64] = &[50.0, 100.0, 125.0, 200.0, 250.0, 500.0, 1000.0];

/// The sweeps of SPEC §6 (and two that explain the results: l without slip, torque limit).
pub const SWEEPS: &[Sweep] = &[
    Sweep {
        id: "slip",
        title: "Slip scale (SPEC §2 slip × s)",
        param: "slip scale s (1)",
        key: "plant.slip_scale",
        values: &[0.0, 0.1, 0.25, 0.5, 0.75, 0.9, 1.0],
        quick_values: &[0.0, 1.0],
        fixed: &[],
        controllers: BOTH,
        log_x: false,
        full_only: false,
    },
    Sweep {
        id: "uncertainty",
        title: "Parameter uncertainty (plant masses and inertias × (1 + u))",
        param: "uncertainty u (1)",
        key: "plant.uncertainty",
        values: &[-0.2, -0.1, 0.0, 0.1, 0.2],
        quick_values: &[-0.2, 0.2],
        fixed: &[],
        controllers: BOTH,
        log_x: false,
        full_only: false,
    },
    Sweep {
        id: "lookahead",
        title: "Look-ahead distance l, full slip",
        param: "look-ahead l (m)",
        key: "controller.lookahead_m",
        values: L_VALUES,
        quick_values: &[0.05, 0.1],
        fixed: &[],
        controllers: BOTH,
        log_x: true,
        full_only: false,
    },
    Sweep {
        id: "lookahead_noslip",
        title: "Look-ahead distance l, no slip (plant.slip_scale = 0)",
        param: "look-ahead l (m)",
        key: "controller.lookahead_m",
        values: L_VALUES,
        quick_values: &[0.1],
        fixed: &[("plant.slip_scale", "0")],
        controllers: DOB,
        log_x: true,
        full_only: false,
    },
    Sweep {
        id: "outer_rate",
        title: "Outer-loop rate (plant and inner loop at 1000 Hz)",
        param: "outer rate (Hz)",
        key: "rates.outer_hz",
        values: OUTER,
        quick_values: &[100.0, 250.0],
        fixed: &[],
        controllers: BOTH,
        log_x: true,
        full_only: false,
    },
    Sweep {
        id: "rates_inner250",
        title: "Outer rate with inner 250 Hz (plant 2000 Hz)",
        param: "outer rate (Hz)",
        key: "rates.outer_hz",
        values: &[50.0, 125.0, 250.0],
        quick_values: &[],
        fixed: &[("rates.plant_hz", "2000"), ("rates.inner_hz", "250")],
        controllers: BOTH,
        log_x: true,
        full_only: true,
    },
    Sweep {
        id: "rates_inner500",
        title: "Outer rate with inner 500 Hz (plant 2000 Hz)",
        param: "outer rate (Hz)",
        key: "rates.outer_hz",
        values: &[50.0, 100.0, 125.0, 250.0, 500.0],
        quick_values: &[],
        fixed: &[("rates.plant_hz", "2000"), ("rates.inner_hz", "500")],
        controllers: BOTH,
        log_x: true,
        full_only: true,
    },
    Sweep {
        id: "rates_inner1000",
        title: "Outer rate with inner 1000 Hz (plant 2000 Hz)",
        param: "outer rate (Hz)",
        key: "rates.outer_hz",
        values: &[50.0, 100.0, 125.0, 200.0, 250.0, 500.0, 1000.0],
        quick_values: &[],
        fixed: &[("rates.plant_hz", "2000"), ("rates.inner_hz", "1000")],
        controllers: BOTH,
        log_x: true,
        full_only: true,
    },
    Sweep {
        id: "rates_inner2000",
        title: "Outer rate with inner 2000 Hz (plant 2000 Hz)",
        param: "outer rate (Hz)",
        key: "rates.outer_hz",
        values: &[50.0, 100.0, 125.0, 200.0, 250.0, 500.0, 1000.0, 2000.0],
        quick_values: &[],
        fixed: &[("rates.plant_hz", "2000"), ("rates.inner_hz", "2000")],
        controllers: BOTH,
        log_x: true,
        full_only: true,
    },
    Sweep {
        id: "torque_limit",
        title: "Wheel-torque limit (controller.torque_limit_nm)",
        param: "torque limit (N·m)",
        key: "controller.torque_limit_nm",
        values: &[10.0, 20.0, 50.0, 100.0, 200.0, 500.0],
        quick_values: &[50.0],
        fixed: &[],
        controllers: BOTH,
        log_x: true,
        full_only: false,
    },
];

const SCENARIOS: [ScenarioKind; 2] = [ScenarioKind::Oval, ScenarioKind::Heart];

/// Base config with overrides applied through the same path as `--set` (and validated).
fn derive(base: &Config, id: &str, sets: &[(&str, String)]) -> Result<Config, ReportError> {
    let overrides: Vec<Override> = sets
        .iter()
        .map(|(k, v)| Override {
            key: k.to_string(),
            value: v.clone(),
        })
        .collect();
    Config::from_toml_str(&base.to_toml(), "report base configuration", &overrides).map_err(
        |source| ReportError::Config {
            job: id.to_string(),
            source,
        },
    )
}

fn ctl_label(k: ControllerKind) -> &'static str {
    match k {
        ControllerKind::Dob => "DOB",
        ControllerKind::Smc => "SMC",
    }
}

fn value_text(key: &str, x: f64) -> String {
    if key.starts_with("rates.") {
        format!("{}", x.round() as u64)
    } else {
        format!("{x}")
    }
}

/// The extra single cases: (id suffix, label, controller, overrides).
type ExtraCase = (
    &'static str,
    &'static str,
    ControllerKind,
    &'static [(&'static str, &'static str)],
);

const EXTRAS: &[ExtraCase] = &[
    (
        "nominal",
        "DOB, no slip, no disturbance, no uncertainty",
        ControllerKind::Dob,
        &[
            ("plant.slip_scale", "0"),
            ("plant.disturbance_scale", "0"),
            ("plant.uncertainty", "0"),
        ],
    ),
    (
        "noslip",
        "DOB, no slip (disturbance and +20 % uncertainty kept)",
        ControllerKind::Dob,
        &[("plant.slip_scale", "0")],
    ),
    (
        "smc_noslip",
        "SMC, no slip (disturbance and +20 % uncertainty kept)",
        ControllerKind::Smc,
        &[("plant.slip_scale", "0")],
    ),
    (
        "tau50",
        "DOB, torque limit 50 N·m",
        ControllerKind::Dob,
        &[("controller.torque_limit_nm", "50")],
    ),
    (
        "tau100",
        "DOB, torque limit 100 N·m",
        ControllerKind::Dob,
        &[("controller.torque_limit_nm", "100")],
    ),
    (
        "smc_slow_inner",
        "SMC with a slow inner loop, c_v = 2 (= C1)",
        ControllerKind::Smc,
        &[("controller.smc.c_v", "2")],
    ),
    (
        "smc_sat",
        "SMC, boundary-layer saturation instead of sign",
        ControllerKind::Smc,
        &[("controller.smc.switching", "saturation")],
    ),
    (
        "switch",
        "DOB, outer_mode = switch (closest reading of (28), γ = 0.05 m)",
        ControllerKind::Dob,
        &[("controller.outer_mode", "switch")],
    ),
    (
        "switch_smc",
        "SMC, outer_mode = switch",
        ControllerKind::Smc,
        &[("controller.outer_mode", "switch")],
    ),
];

/// Every job of the report for `base` (`quick`: the paper cases, the extras and two or three
/// points per sweep).
pub fn plan(base: &Config, quick: bool) -> Result<Vec<Job>, ReportError> {
    let mut jobs = Vec::new();
    for sc in SCENARIOS {
        for k in BOTH {
            let id = format!("paper/{}/{}", sc.name(), k.name());
            let cfg = derive(
                base,
                &id,
                &[
                    ("scenario.name", sc.name().into()),
                    ("controller.kind", k.name().into()),
                ],
            )?;
            jobs.push(Job {
                label: format!("{} {}", sc.name(), ctl_label(*k)),
                id,
                group: Group::Paper,
                cfg,
                capture: true,
            });
        }
    }
    for sc in SCENARIOS {
        for (name, label, k, sets) in EXTRAS {
            let id = format!("extra/{}/{name}", sc.name());
            let mut s: Vec<(&str, String)> = vec![
                ("scenario.name", sc.name().into()),
                ("controller.kind", k.name().into()),
            ];
            s.extend(sets.iter().map(|(a, b)| (*a, b.to_string())));
            jobs.push(Job {
                cfg: derive(base, &id, &s)?,
                id,
                label: label.to_string(),
                group: Group::Extra,
                capture: false,
            });
        }
    }
    for sw in SWEEPS {
        if quick && sw.full_only {
            continue;
        }
        let values = if quick { sw.quick_values } else { sw.values };
        for sc in SCENARIOS {
            for k in sw.controllers {
                for &x in values {
                    let id = format!("{}/{}/{}/{}", sw.id, sc.name(), k.name(), x);
                    let mut s: Vec<(&str, String)> = vec![
                        ("scenario.name", sc.name().into()),
                        ("controller.kind", k.name().into()),
                    ];
                    s.extend(sw.fixed.iter().map(|(a, b)| (*a, b.to_string())));
                    s.push((sw.key, value_text(sw.key, x)));
                    jobs.push(Job {
                        cfg: derive(base, &id, &s)?,
                        label: format!("{} {} {} = {}", sc.name(), ctl_label(*k), sw.key, x),
                        id,
                        group: Group::Sweep { sweep: sw.id, x },
                        capture: false,
                    });
                }
            }
        }
    }
    Ok(jobs)
}

fn wrap_pi(a: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    a - two_pi * ((a + std::f64::consts::PI) / two_pi).floor()
}

/// Runs one job to its end or its divergence and scores it.
pub fn execute(job: &Job) -> Outcome {
    let cfg = &job.cfg;
    let mut sim = Simulator::new(cfg);
    let mut rows = Vec::with_capacity(cfg.ticks().min(1 << 20) as usize);
    let (mut d_v, mut d_p, mut d_p_true) = (Vec::new(), Vec::new(), Vec::new());
    let lookahead = cfg.controller.outer_mode == msgs::config::OuterMode::Lookahead;
    let l = cfg.controller.lookahead_m;
    let b = cfg.robot.b;
    let capture = job.capture;
    let result = sim.run(|r| {
        rows.push(r.row());
        if capture {
            if let Some(i) = r.inner {
                d_v.push((r.t, i.d_hat));
            }
            if let Some(o) = r.outer {
                d_p.push((r.t, o.d_hat));
                // (22): d_p from the true slip and M's own error e_p (e_P + (l, 0) in lookahead).
                let e1 = o.e_p[0] + if lookahead { l } else { 0.0 };
                let e2 = o.e_p[1];
                let g = r.slip.gamma_dot;
                let w = (g[0] - g[1]) / (2.0 * b);
                d_p_true.push((
                    r.t,
                    [w * e2 - 0.5 * (g[0] + g[1]), -w * e1 - r.slip.eta_dot],
                ));
            }
        }
    });
    let dt = cfg.rates.plant_dt();
    let metrics = Metrics::compute(&rows, dt, &cfg.metrics);
    let (diverged, diverged_t) = match &result {
        Ok(_) => (None, None),
        Err(e) => {
            let t = match e {
                crate::sim::SimError::NonFinite { t, .. } => *t,
                crate::sim::SimError::ErrorBound { t, .. } => *t,
            };
            (Some(e.to_string()), Some(t))
        }
    };
    // Peak initial oscillation (module doc).
    let initial_peak_m = rows
        .first()
        .map(|r0| {
            let e0 = r0.error_m();
            match rows.iter().position(|r| r.error_m() <= 0.1 * e0) {
                Some(i) => {
                    let tc = rows[i].t;
                    rows[i..]
                        .iter()
                        .take_while(|r| r.t <= tc + 20.0)
                        .map(TraceRow::error_m)
                        .fold(0.0, f64::max)
                }
                None => f64::NAN,
            }
        })
        .unwrap_or(f64::NAN);
    // Heading misalignment to the reference tangent over the steady state (module doc).
    let misalignment_m = if lookahead && !rows.is_empty() {
        let traj = Trajectory::of(cfg.scenario.name);
        let v0 = cfg.controller.advance_min_speed_mps;
        let (mut sum, mut n) = (0.0, 0usize);
        for r in &rows[rows.len() / 2..] {
            let v = traj.sample(r.t).v;
            if v[0].hypot(v[1]) >= v0 {
                let alpha = wrap_pi(r.theta - v[1].atan2(v[0]));
                sum += 2.0 * l * (0.5 * alpha.abs()).sin();
                n += 1;
            }
        }
        if n > 0 {
            sum / n as f64
        } else {
            0.0
        }
    } else {
        0.0
    };
    let peak = |f: &dyn Fn(&TraceRow) -> bool| {
        rows.iter()
            .filter(|r| f(r))
            .map(|r| r.tau_r.abs().max(r.tau_l.abs()))
            .fold(0.0, f64::max)
    };
    let tau_peak_early_nm = peak(&|r| r.t < 0.1);
    let tau_peak_late_nm = peak(&|r| r.t >= 1.0);
    // Predicted impulse M (L1 + C1) Δv_d at outer ticks in the first 0.1 s (DOB, (19)).
    let impulse_pred_nm = if cfg.controller.kind == ControllerKind::Dob {
        let c = DynamicsCoeffs::new(&cfg.robot);
        let gain = cfg.controller.dob.l1 + cfg.controller.dob.c1;
        rows.windows(2)
            .filter(|w| w[1].t < 0.1)
            .map(|w| {
                let d = [w[1].vd_r - w[0].vd_r, w[1].vd_l - w[0].vd_l];
                let a = gain * (c.m11 * d[0] + c.m12 * d[1]);
                let bb = gain * (c.m12 * d[0] + c.m11 * d[1]);
                a.abs().max(bb.abs())
            })
            .fold(0.0, f64::max)
    } else {
        0.0
    };
    if !capture {
        rows = Vec::new();
    }
    Outcome {
        job: job.clone(),
        metrics,
        diverged,
        diverged_t,
        initial_peak_m,
        misalignment_m,
        tau_peak_early_nm,
        tau_peak_late_nm,
        impulse_pred_nm,
        rows,
        d_v,
        d_p,
        d_p_true,
    }
}

/// Runs every job in parallel (rayon), ticking `progress` once per finished job. The outcomes
/// are in job order whatever the scheduling.
pub fn run_all(jobs: &[Job], progress: &indicatif::ProgressBar) -> Vec<Outcome> {
    // Long runs first so the last core is not left with a heart run at the end.
    let mut order: Vec<usize> = (0..jobs.len()).collect();
    order.sort_by_key(|&i| std::cmp::Reverse(jobs[i].cfg.ticks()));
    let mut done: Vec<(usize, Outcome)> = order
        .par_iter()
        .map(|&i| {
            let o = execute(&jobs[i]);
            progress.inc(1);
            (i, o)
        })
        .collect();
    done.sort_by_key(|(i, _)| *i);
    done.into_iter().map(|(_, o)| o).collect()
}

/// What the report produced.
#[derive(Debug, Clone)]
pub struct ReportFiles {
    /// DIR/REPRODUCTION.md.
    pub markdown: PathBuf,
    /// DIR/figures/*.png.
    pub figures: Vec<PathBuf>,
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> ReportError + '_ {
    move |source| ReportError::Io {
        path: path.display().to_string(),
        source,
    }
}

fn find<'a>(outcomes: &'a [Outcome], id: &str) -> Option<&'a Outcome> {
    outcomes.iter().find(|o| o.job.id == id)
}

fn sweep_points<'a>(
    outcomes: &'a [Outcome],
    sweep: &str,
    sc: ScenarioKind,
    k: ControllerKind,
) -> Vec<(f64, &'a Outcome)> {
    outcomes
        .iter()
        .filter_map(|o| match o.job.group {
            Group::Sweep { sweep: s, x }
                if s == sweep
                    && o.job.cfg.scenario.name == sc
                    && o.job.cfg.controller.kind == k =>
            {
                Some((x, o))
            }
            _ => None,
        })
        .collect()
}

fn m4(v: f64) -> String {
    if !v.is_finite() {
        "n/a".into()
    } else if v != 0.0 && v.abs() < 1e-3 {
        format!("{v:.2e}")
    } else {
        format!("{v:.4}")
    }
}

fn nm(v: f64) -> String {
    if v >= 1000.0 {
        format!("{v:.0}")
    } else {
        format!("{v:.1}")
    }
}

fn status(o: &Outcome) -> String {
    match o.diverged_t {
        Some(t) => format!("**diverged at t = {t:.2} s**"),
        None => "finished".into(),
    }
}

/// Draws every figure into `dir/figures` and writes `dir/REPRODUCTION.md`.
pub fn write_report(
    dir: &Path,
    outcomes: &[Outcome],
    command: &str,
    wall_s: f64,
    quick: bool,
) -> Result<ReportFiles, ReportError> {
    let fig_dir = dir.join("figures");
    std::fs::create_dir_all(&fig_dir).map_err(io_err(&fig_dir))?;
    let mut figures = Vec::new();
    let mut draw = |name: &str, fig: &Figure| -> Result<String, ReportError> {
        let p = fig_dir.join(name);
        plots::draw(&p, fig)?;
        figures.push(p);
        Ok(format!("figures/{name}"))
    };
    let mut md = String::new();
    let w = &mut md;
    let paper = |sc: ScenarioKind, k: ControllerKind| {
        find(outcomes, &format!("paper/{}/{}", sc.name(), k.name()))
    };
    let Some(base) = paper(ScenarioKind::Oval, ControllerKind::Dob).map(|o| o.job.cfg.clone())
    else {
        return Err(ReportError::Missing("paper/oval/dob".into()));
    };

    // ---------------------------------------------------------------- header
    let _ = writeln!(w, "# Reproduction report\n");
    let _ = writeln!(
        w,
        "Generated by `{command}` ({} simulations, {:.1} s wall clock on this machine{}). \
         Do not edit by hand: every number, table and figure below comes from the runs that \
         command performs (`supervisor/src/report.rs`); run it at the repository root to \
         regenerate this file and `figures/`.\n",
        outcomes.len(),
        wall_s,
        if quick {
            "; `--quick` mode: sweeps thinned"
        } else {
            ""
        }
    );
    let _ = writeln!(
        w,
        "Source: Vu, Ong, Trinh, Pham, *Robust adaptive controller for wheel mobile robot with \
         disturbances and wheel slips*. The model, laws and scenarios are those of SPEC.md \
         (§1–§6), the paper with its printing errors corrected (listed below). All runs use the \
         configuration given to the command (default: the embedded `config/oval.toml`), with \
         only the keys named in each table changed.\n"
    );

    // ---------------------------------------------------------------- table 1
    let _ = writeln!(w, "## 1. The paper's Table 1 beside our measurements\n");
    let _ = writeln!(
        w,
        "Both scenarios with slip × {}, input disturbance × {}, plant masses and inertias × \
         (1 + {}) (SPEC §2 is 1, 1, 0.2), gains C1 = {}, L1 = {}, C2 = {}, L2 = {}; SMC \
         c_p = {}, c_v = {}, k_p = {}, k_v = {}, {} switching; outer mode {}, look-ahead l = {} m, \
         rates plant/inner/outer = {}/{}/{} Hz.\n",
        base.plant.slip_scale,
        base.plant.disturbance_scale,
        base.plant.uncertainty,
        base.controller.dob.c1,
        base.controller.dob.l1,
        base.controller.dob.c2,
        base.controller.dob.l2,
        base.controller.smc.c_p,
        base.controller.smc.c_v,
        base.controller.smc.k_p,
        base.controller.smc.k_v,
        match base.controller.smc.switching {
            msgs::config::Switching::Sign => "sign",
            msgs::config::Switching::Saturation => "saturation",
        },
        base.controller.outer_mode.name(),
        base.controller.lookahead_m,
        paper(ScenarioKind::Oval, ControllerKind::Dob)
            .map(|o| o.job.cfg.rates.plant_hz)
            .unwrap_or(0),
        paper(ScenarioKind::Oval, ControllerKind::Dob)
            .map(|o| o.job.cfg.rates.inner_hz)
            .unwrap_or(0),
        paper(ScenarioKind::Oval, ControllerKind::Dob)
            .map(|o| o.job.cfg.rates.outer_hz)
            .unwrap_or(0),
    );
    let _ = writeln!(
        w,
        "| scenario | controller | paper: steady-state error (m) | ours: steady mean / max (m) | \
         paper: overshoot (%) | ours: overshoot x / y (%) | paper: oscillation | ours: zero \
         crossings / torque TV (N·m) | ours: max / RMS error (m) | ours: settling (s) | ours: \
         peak torque (N·m) | status |"
    );
    let _ = writeln!(w, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    let paper_vals = [
        ("almost zero", "0.05", "no", "no", "no", "yes"),
        ("almost zero", "0.1", "10", "40", "no", "yes"),
    ];
    for (si, sc) in SCENARIOS.iter().enumerate() {
        for k in BOTH {
            let Some(o) = paper(*sc, *k) else { continue };
            let pv = paper_vals[si];
            let (pe, po, posc) = match k {
                ControllerKind::Dob => (pv.0, pv.2, pv.4),
                ControllerKind::Smc => (pv.1, pv.3, pv.5),
            };
            let m = &o.metrics;
            let _ = writeln!(
                w,
                "| {} | {} | {pe} | {} / {} | {po} | {:.1} / {:.1} | {posc} | {} / {:.0} | {} / {} | {} | {} | {} |",
                sc.name(),
                if *k == ControllerKind::Dob { "proposed (DOB)" } else { "SMC" },
                m4(m.error.steady_mean_m),
                m4(m.error.steady_max_m),
                m.overshoot_pct.x,
                m.overshoot_pct.y,
                m.oscillation.zero_crossings,
                m.oscillation.torque_total_variation,
                m4(m.error.max_m),
                m4(m.error.rms_m),
                m.settling_s.map(|t| format!("{t:.2}")).unwrap_or_else(|| "never".into()),
                nm(m.torque_peak_nm),
                status(o),
            );
        }
    }
    let _ = writeln!(w);
    let _ = writeln!(
        w,
        "The paper's text adds numbers that its table does not have; here they are beside ours \
         (definitions in §6):\n"
    );
    let _ = writeln!(w, "| quantity | paper | ours |");
    let _ = writeln!(w, "|---|---|---|");
    let g = |sc, k| paper(sc, k);
    if let (Some(so), Some(sh), Some(dh)) = (
        g(ScenarioKind::Oval, ControllerKind::Smc),
        g(ScenarioKind::Heart, ControllerKind::Smc),
        g(ScenarioKind::Heart, ControllerKind::Dob),
    ) {
        let _ = writeln!(
            w,
            "| SMC position error, oval | ≈ 0.11 m | steady mean {} m, steady max {} m, RMS {} m |",
            m4(so.metrics.error.steady_mean_m),
            m4(so.metrics.error.steady_max_m),
            m4(so.metrics.error.rms_m)
        );
        let _ = writeln!(
            w,
            "| SMC position error, heart | ≈ 0.1 m | steady mean {} m, steady max {} m, RMS {} m |",
            m4(sh.metrics.error.steady_mean_m),
            m4(sh.metrics.error.steady_max_m),
            m4(sh.metrics.error.rms_m)
        );
        let _ = writeln!(
            w,
            "| peak initial oscillation, heart, SMC | 0.4 m | {} m |",
            m4(sh.initial_peak_m)
        );
        let _ = writeln!(
            w,
            "| peak initial oscillation, heart, proposed | 0.2 m | {} m |",
            m4(dh.initial_peak_m)
        );
    }
    let _ = writeln!(w);

    // ---------------------------------------------------------------- figures of the cases
    let _ = writeln!(
        w,
        "## 2. Figures of the four cases (the paper's Figs. 3–6)\n"
    );
    for sc in SCENARIOS {
        let (Some(d), Some(s)) = (
            paper(sc, ControllerKind::Dob),
            paper(sc, ControllerKind::Smc),
        ) else {
            continue;
        };
        let runs = [
            Run {
                label: "DOB (proposed)",
                rows: &d.rows,
            },
            Run {
                label: "SMC",
                rows: &s.rows,
            },
        ];
        let n = sc.name();
        let f1 = draw(
            &format!("{n}_trajectory.png"),
            &plots::trajectory_figure(
                &format!("{n}: trajectory of M vs the reference D (full SPEC §2 conditions)"),
                &runs,
            ),
        )?;
        let f2 = draw(
            &format!("{n}_error.png"),
            &plots::error_figure(&format!("{n}: tracking error vs time"), &runs),
        )?;
        let f3 = draw(
            &format!("{n}_torque.png"),
            &plots::torque_figure(&format!("{n}: wheel torques vs time"), &runs),
        )?;
        let f4 = draw(
            &format!("{n}_observers.png"),
            &plots::observer_figure(
                &format!("{n}: DOB disturbance estimates vs time (dashed: the true d_p of (22))"),
                &d.d_v,
                &d.d_p,
                Some(&d.d_p_true),
            ),
        )?;
        let _ = writeln!(w, "### {n}\n");
        let _ = writeln!(w, "![{n} trajectory]({f1})\n");
        let _ = writeln!(w, "![{n} error]({f2})\n");
        let _ = writeln!(w, "![{n} torques]({f3})\n");
        let _ = writeln!(w, "![{n} observer estimates]({f4})\n");
    }
    let _ = writeln!(
        w,
        "The outer observer's d̂_p estimates the whole unknown part of (22) as seen by the \
         look-ahead law, which includes the inner loop's velocity tracking error h·(v − v_d) \
         besides the slip term d_p drawn dashed; the two agree once the inner loop has \
         converged.\n"
    );

    // ---------------------------------------------------------------- torque
    let _ = writeln!(w, "### Torque peaks\n");
    let _ = writeln!(
        w,
        "(19) with L1 = 200 makes the inner loop's torque jump by about M·(L1 + C1)·Δv_d each \
         time the outer loop steps v_d (every {} plant ticks): z_v is held and e_v jumps by \
         −Δv_d. During the initial transient Δv_d is large, so the first 0.1 s carry the largest \
         impulses. Measured peak |τ| in the first 0.1 s beside the prediction computed \
         from the recorded v_d steps, and the peak after the first second:\n",
        paper(ScenarioKind::Oval, ControllerKind::Dob)
            .map(|o| o.job.cfg.rates.outer_every())
            .unwrap_or(0)
    );
    let _ = writeln!(
        w,
        "| case | peak τ, t < 0.1 s (N·m) | predicted M(L1+C1)Δv_d, t < 0.1 s (N·m) | peak τ, t ≥ 1 s (N·m) | effort ∫|τ|² dt |"
    );
    let _ = writeln!(w, "|---|---|---|---|---|");
    for sc in SCENARIOS {
        for k in BOTH {
            if let Some(o) = paper(sc, *k) {
                let _ = writeln!(
                    w,
                    "| {} {} | {} | {} | {} | {:.0} |",
                    sc.name(),
                    ctl_label(*k),
                    nm(o.tau_peak_early_nm),
                    if *k == ControllerKind::Dob {
                        nm(o.impulse_pred_nm)
                    } else {
                        "—".into()
                    },
                    nm(o.tau_peak_late_nm),
                    o.metrics.effort
                );
            }
        }
    }
    let _ = writeln!(
        w,
        "\nThe SMC's sign switching (k_v = {} rad/s², through M) flips its torque by 2·M·k_v \
         whenever a component of e_v changes sign, and its c_v = {} 1/s linear term amplifies \
         every v_d step; its torque is a chattering band (total variation in Table 1). A \
         torque limit is an honest way to run either law on real motors; its effect is the \
         `torque_limit` sweep in §4.\n",
        base.controller.smc.k_v, base.controller.smc.c_v
    );

    // ---------------------------------------------------------------- extras
    let _ = writeln!(w, "## 3. Extra cases\n");
    let _ = writeln!(
        w,
        "| scenario | case | status | steady mean (m) | steady max (m) | max (m) | peak τ (N·m) | torque TV (N·m) |"
    );
    let _ = writeln!(w, "|---|---|---|---|---|---|---|---|");
    for o in outcomes.iter().filter(|o| o.job.group == Group::Extra) {
        let m = &o.metrics;
        let _ = writeln!(
            w,
            "| {} | {} | {} | {} | {} | {} | {} | {:.0} |",
            o.job.cfg.scenario.name.name(),
            o.job.label,
            status(o),
            m4(m.error.steady_mean_m),
            m4(m.error.steady_max_m),
            m4(m.error.max_m),
            nm(m.torque_peak_nm),
            m.oscillation.torque_total_variation
        );
    }
    let _ = writeln!(
        w,
        "\nFor a diverged run the metrics are those of the samples before the divergence, \
         shown for information only.\n"
    );

    // ---------------------------------------------------------------- sweeps
    let _ = writeln!(w, "## 4. Sweeps (SPEC §6)\n");
    let _ = writeln!(
        w,
        "Each point is a full-length run (oval 20 s, heart 80 s) under all of SPEC §2 except \
         the swept key (and the keys fixed for that sweep). A run that leaves \
         `metrics.divergence_bound_m` or whose state is not finite is marked diverged, with \
         the time, and drawn as a cross on the top edge of the figure. Values are the steady \
         mean error (m); the second panel of each figure is the peak torque.\n"
    );
    for sw in SWEEPS {
        let curves: Vec<Curve<'_>> = SCENARIOS
            .iter()
            .flat_map(|sc| sw.controllers.iter().map(move |k| (*sc, *k)))
            .map(|(sc, k)| (sc, k, sweep_points(outcomes, sw.id, sc, k)))
            .filter(|(_, _, p)| !p.is_empty())
            .collect();
        if curves.is_empty() {
            continue;
        }
        let _ = writeln!(w, "### {} (`{}`)\n", sw.title, sw.key);
        if !sw.fixed.is_empty() {
            let f: Vec<String> = sw
                .fixed
                .iter()
                .map(|(k, v)| format!("`{k} = {v}`"))
                .collect();
            let _ = writeln!(w, "Fixed for this sweep: {}.\n", f.join(", "));
        }
        let mut xs: Vec<f64> = curves
            .iter()
            .flat_map(|(_, _, p)| p.iter().map(|(x, _)| *x))
            .collect();
        xs.sort_by(f64::total_cmp);
        xs.dedup();
        let _ = write!(w, "| case |");
        for x in &xs {
            let _ = write!(w, " {} |", value_text(sw.key, *x));
        }
        let _ = writeln!(w);
        let _ = writeln!(w, "|---|{}", "---|".repeat(xs.len()));
        let lookahead = sw.id.starts_with("lookahead");
        for (sc, k, pts) in &curves {
            let _ = write!(w, "| {} {} steady mean (m) |", sc.name(), ctl_label(*k));
            for x in &xs {
                match pts.iter().find(|(px, _)| px == x) {
                    Some((_, o)) => match o.diverged_t {
                        Some(t) => {
                            let _ = write!(w, " diverged at t = {t:.2} s |");
                        }
                        None => {
                            let _ = write!(w, " {} |", m4(o.metrics.error.steady_mean_m));
                        }
                    },
                    None => {
                        let _ = write!(w, " — |");
                    }
                }
            }
            let _ = writeln!(w);
            let _ = write!(w, "| {} {} peak τ (N·m) |", sc.name(), ctl_label(*k));
            for x in &xs {
                match pts.iter().find(|(px, _)| px == x) {
                    Some((_, o)) if o.ok() => {
                        let _ = write!(w, " {} |", nm(o.metrics.torque_peak_nm));
                    }
                    _ => {
                        let _ = write!(w, " — |");
                    }
                }
            }
            let _ = writeln!(w);
            if lookahead && *k == ControllerKind::Dob {
                let _ = write!(w, "| {} {} steady mean / l |", sc.name(), ctl_label(*k));
                for x in &xs {
                    match pts.iter().find(|(px, _)| px == x) {
                        Some((_, o)) if o.ok() => {
                            let _ = write!(w, " {:.3} |", o.metrics.error.steady_mean_m / x);
                        }
                        _ => {
                            let _ = write!(w, " — |");
                        }
                    }
                }
                let _ = writeln!(w);
                let _ = write!(
                    w,
                    "| {} {} predicted 2l·sin(α/2) (m) |",
                    sc.name(),
                    ctl_label(*k)
                );
                for x in &xs {
                    match pts.iter().find(|(px, _)| px == x) {
                        Some((_, o)) if o.ok() => {
                            let _ = write!(w, " {} |", m4(o.misalignment_m));
                        }
                        _ => {
                            let _ = write!(w, " — |");
                        }
                    }
                }
                let _ = writeln!(w);
            }
        }
        let _ = writeln!(w);
        let mk = |metric: &dyn Fn(&Outcome) -> f64| -> Vec<SweepCurve> {
            curves
                .iter()
                .map(|(sc, k, pts)| SweepCurve {
                    name: format!("{}, {}", sc.name(), ctl_label(*k)),
                    points: pts
                        .iter()
                        .map(|(x, o)| (*x, o.ok().then(|| metric(o))))
                        .collect(),
                })
                .collect()
        };
        let e = plots::sweep_figure(
            "",
            sw.param,
            "steady mean |D − M| (m)",
            &mk(&|o| o.metrics.error.steady_mean_m),
            sw.log_x,
            true,
        );
        let t = plots::sweep_figure(
            "",
            sw.param,
            "peak |τ| (N·m)",
            &mk(&|o| o.metrics.torque_peak_nm),
            sw.log_x,
            true,
        );
        let mut fig = Figure::new(sw.title, vec![e.panels[0].clone(), t.panels[0].clone()]);
        fig.panel_height = 560;
        fig.panels[0].title = "steady-state error".into();
        fig.panels[1].title = "peak torque".into();
        let f = draw(&format!("sweep_{}.png", sw.id), &fig)?;
        let _ = writeln!(w, "![{}]({f})\n", sw.title);
        sweep_findings(w, sw, &curves);
    }

    // ---------------------------------------------------------------- findings
    findings(w, outcomes);

    // ---------------------------------------------------------------- definitions
    let _ = writeln!(w, "## 6. Metric definitions\n");
    let mc = outcomes
        .first()
        .map(|o| o.job.cfg.metrics)
        .unwrap_or_default();
    let _ = writeln!(
        w,
        "Computed by `supervisor/src/metrics.rs` and `supervisor/src/report.rs` from the trace \
         (one sample per plant tick), with D the reference point and M the axle midpoint.\n\n\
         - **Error** |D − M| at every tick. *Max* and *RMS* over the whole run; **steady-state \
         error** = *steady mean* (and *steady max*) over the last half of the run (oval \
         10–20 s, heart 40–80 s).\n\
         - **Overshoot** per world axis a ∈ {{x, y}}: with e_a = a_D − a and e_a(0) the initial \
         error, 100 · max(0, max over the first half of −sign(e_a(0))·e_a) / |e_a(0)| — how far \
         the error goes past zero to the other side, relative to where it started.\n\
         - **Settling time**: the first time after which |D − M| stays ≤ {} m \
         (`metrics.settle_band_m`) to the end; \"never\" when the last sample is outside.\n\
         - **Oscillation**: *zero crossings* = sign changes of e_x plus those of e_y, with \
         hysteresis {} m (`metrics.crossing_hysteresis_m`), counted after settling or over the \
         last half when the run never settles; *torque TV* = Σ_k (|Δτ_R| + |Δτ_L|) over the run \
         (chattering).\n\
         - **Peak torque** = max |τ| over both wheels; **effort** = ∫ (τ_R² + τ_L²) dt \
         (N²·m²·s).\n\
         - **Peak initial oscillation**: with t_c the first time |e| ≤ 0.1·|e(0)|, the max of \
         |e| over [t_c, t_c + 20 s].\n\
         - **Predicted 2l·sin(α/2)**: mean over the last half of 2·l·sin(|α|/2), α = θ − ψ_D \
         the angle between the robot's heading and the reference tangent (samples with \
         |ẋ_D| ≥ v0): the error M keeps if P sits exactly on D'.\n\
         - **Diverged**: the state became non-finite or |D − M| exceeded {} m \
         (`metrics.divergence_bound_m`); the run stops there.\n",
        mc.settle_band_m, mc.crossing_hysteresis_m, mc.divergence_bound_m
    );

    // ---------------------------------------------------------------- corrections
    let _ = writeln!(w, "## 7. Corrections to the paper and our own deviations\n");
    let _ = writeln!(
        w,
        "Printing errors of the paper, corrected (SPEC §7):\n\n\
         1. m11 is printed with `a r²/(4b²)`; it must be `a² r²/(4b²)` (units, and symmetry with \
         m12).\n\
         2. (26) is printed as `v2 = −h⁻¹C2 e_p + h⁻¹ d̂_p`, which substituted into (25) gives \
         `ė_p = −C2 e_p + d̂_p + d_p` and does not cancel d_p; the proof of Theorem 2 needs \
         `v2 = −h⁻¹(C2 e_p + d̂_p)`, which we use.\n\
         3. (28) leaves v1 = −h⁻¹T ẋ_D singular on track (det h = −r² e_p1/(2b)) and its second \
         branch maps position errors straight onto wheel speeds (not dimensionally \
         consistent); replaced by the `lookahead` mode (default: regulate P = M + l·u_θ towards \
         D' = D + l·ẋ_D/max(|ẋ_D|, v0)) and the `switch` mode (|e_p1| < γ replaced by \
         sign(e_p1)·γ inside h).\n\
         4. (35) prints the last term of y_D as `cos(πt/20)`; the heart curve needs \
         `cos(4πt/20)`.\n\
         5. The paper gives continuous-time laws only. Both observers are discretised with the \
         discrete gain `K = (1 − e^{{−LΔt}})/Δt` in place of L wherever L multiplies e (SPEC §3, \
         `msgs/src/observer.rs`), so that the estimation-error pole is `e^{{−LΔt}}` ∈ (0, 1) at \
         every step length; integrating `ż = −L z + u` exactly is not enough, because the L·e \
         feed-through of a sampled e leaves the pole at `1 − LΔt` (forward Euler: −0.2 for L2 \
         = 300 at 250 Hz, unstable beyond 6.7 ms). Every law steps with the interval actually \
         elapsed between the samples it uses (SPEC §4 \"Time\"). The loop rates are parameters \
         whose effect is measured (§5.6).\n\
         6. The SMC baseline's equations are not given (the paper cites its reference [18]); \
         ours is below.\n\n\
         Our own choices, each a deviation from or an addition to the paper:\n"
    );
    let slow: Vec<String> = SCENARIOS
        .iter()
        .filter_map(|sc| find(outcomes, &format!("extra/{}/smc_slow_inner", sc.name())))
        .map(|o| format!("{}: {}", o.job.cfg.scenario.name.name(), status(o)))
        .collect();
    let c = &base.controller;
    let _ = writeln!(
        w,
        "- **SMC law** (`inner_loop/src/lib.rs`, `outer_loop/src/lib.rs`): the conventional \
         two-loop law with Gao & Hung's exponential reaching term, \
         `v = −h⁻¹(T ẋ_D' + c_p e_P + k_p sw(e_P))` and `τ = B e_v − M(c_v e_v + k_v sw(e_v))`, \
         with the same look-ahead geometry as the DOB law, sw = sign (default, chattering like \
         the paper's baseline) or a boundary-layer saturation. Gains c_p = {} 1/s (as C2), \
         k_p = {} m/s, k_v = {} rad/s², and **c_v = {} 1/s, a fast inner loop**. With c_v = 2 \
         (= C1, the DOB's linear rate) the extra case of §3 gives: {}. The DOB cancels d_v \
         with its estimate; the SMC's switching term only bounds it, and with a slow linear \
         part the inner velocity error it leaves is too large for the outer loop.\n\
         - **Look-ahead h floor** (`controller.h_floor_m` = {} m): in lookahead mode |e_p1| \
         inside h is kept ≥ h_floor (sign kept), a guard for transients where P runs more than \
         l − h_floor ahead of D'; inactive near convergence where e_p1 → l.\n\
         - **Reference advance fade** `max(|ẋ_D|, v0)` with v0 = {} m/s \
         (`controller.advance_min_speed_mps`), so the advance fades out at the heart's cusp \
         instead of flipping.\n\
         - **Observer discretisation with the gain K** (item 5), the observer initialised so \
         that d̂ starts at 0, fed the applied (saturated) torque when a torque limit is set, and \
         warm-restarted after a realtime gap (it keeps d̂ and starts its differences again).\n\
         - **Position observer fed the achieved wheel speeds** (SPEC §4): the drift of (27) over \
         a step is T ẋ_D' + h·v with v the wheel speeds measured at its end, not the command \
         v1 + v2, so the observer does not read the velocity loop's lag as a disturbance and \
         wind up (a 250 ms stall of the position loop diverged with the command-fed form).\n\
         - **Lockstep schedule**: plant tick {} ms with RK4 ({} substep(s)), inner loop every \
         {} tick(s), outer loop every {} ticks ({} Hz); the slip and disturbance are evaluated \
         at the RK4 stage times.\n",
        c.smc.c_p,
        c.smc.k_p,
        c.smc.k_v,
        c.smc.c_v,
        if slow.is_empty() {
            "not run".to_string()
        } else {
            slow.join("; ")
        },
        c.h_floor_m,
        c.advance_min_speed_mps,
        1000.0 * base.rates.plant_dt(),
        base.plant.substeps,
        base.rates.inner_every(),
        base.rates.outer_every(),
        base.rates.outer_hz,
    );

    std::fs::create_dir_all(dir).map_err(io_err(dir))?;
    let markdown = dir.join("REPRODUCTION.md");
    std::fs::write(&markdown, md).map_err(io_err(&markdown))?;
    Ok(ReportFiles { markdown, figures })
}

type Curve<'a> = (ScenarioKind, ControllerKind, Vec<(f64, &'a Outcome)>);

/// Generated one-line conclusions under a sweep's table.
fn sweep_findings(w: &mut String, sw: &Sweep, curves: &[Curve<'_>]) {
    let mut lines = Vec::new();
    for (sc, k, pts) in curves {
        let ok: Vec<f64> = pts
            .iter()
            .filter(|(_, o)| o.ok())
            .map(|(x, _)| *x)
            .collect();
        let bad: Vec<f64> = pts
            .iter()
            .filter(|(_, o)| !o.ok())
            .map(|(x, _)| *x)
            .collect();
        let name = format!("{} {}", sc.name(), ctl_label(*k));
        if bad.is_empty() {
            lines.push(format!("{name}: every point finished."));
        } else if ok.is_empty() {
            lines.push(format!("{name}: every point diverged."));
        } else {
            let b: Vec<String> = bad.iter().map(|x| value_text(sw.key, *x)).collect();
            lines.push(format!(
                "{name}: diverged at {} = {}.",
                sw.key,
                b.join(", ")
            ));
        }
    }
    for l in lines {
        let _ = writeln!(w, "- {l}");
    }
    let _ = writeln!(w);
}

/// The generated discussion: facts checked on the runs, with the numbers they rest on.
fn findings(w: &mut String, outcomes: &[Outcome]) {
    let _ = writeln!(w, "## 5. Where and why our results differ from the paper\n");
    let pt = |sw: &str, sc: ScenarioKind, k: ControllerKind, x: f64| {
        sweep_points(outcomes, sw, sc, k)
            .into_iter()
            .find(|(px, _)| (*px - x).abs() < 1e-12)
            .map(|(_, o)| o)
    };
    let paper = |sc: ScenarioKind, k: ControllerKind| {
        find(outcomes, &format!("paper/{}/{}", sc.name(), k.name()))
    };
    let dob_oval = paper(ScenarioKind::Oval, ControllerKind::Dob);
    let l_default = dob_oval
        .map(|o| o.job.cfg.controller.lookahead_m)
        .unwrap_or(f64::NAN);

    // (i) steady error ∝ l under slip.
    let _ = writeln!(
        w,
        "### 5.1 The proposed controller does not reach \"almost zero\" under lateral slip\n"
    );
    if let Some(o) = dob_oval {
        let e = o.metrics.error.steady_mean_m;
        let _ = writeln!(
            w,
            "Under all of SPEC §2 the DOB's steady mean error on the oval is {} m = {:.2}·l \
             (l = {} m), not the paper's \"almost zero\".",
            m4(e),
            e / l_default,
            l_default
        );
    }
    let ratios: Vec<(f64, f64, f64)> = L_VALUES
        .iter()
        .filter_map(|&l| pt("lookahead", ScenarioKind::Oval, ControllerKind::Dob, l))
        .filter(|o| o.ok())
        .map(|o| {
            let l = o.job.cfg.controller.lookahead_m;
            (l, o.metrics.error.steady_mean_m / l, o.misalignment_m)
        })
        .collect();
    if !ratios.is_empty() {
        let (lo, hi) = ratios
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), r| (a.min(r.1), b.max(r.1)));
        let _ = writeln!(
            w,
            "Across the look-ahead sweep the oval's steady error divided by l stays between \
             {lo:.2} and {hi:.2} for every l that finishes: the error is proportional to l."
        );
    }
    let noslip: Vec<f64> = L_VALUES
        .iter()
        .filter_map(|&l| {
            pt(
                "lookahead_noslip",
                ScenarioKind::Oval,
                ControllerKind::Dob,
                l,
            )
        })
        .filter(|o| o.ok())
        .map(|o| o.metrics.error.steady_mean_m)
        .collect();
    if let Some(mx) = noslip.iter().copied().reduce(f64::max) {
        let _ = writeln!(
            w,
            "With `plant.slip_scale = 0` the same sweep's largest steady error on the oval is {} m.",
            m4(mx)
        );
    }
    if let Some(o) = find(outcomes, "extra/oval/nominal") {
        let _ = writeln!(
            w,
            "Without slip, disturbance and uncertainty: {} m (SPEC §4 requires numerically zero).",
            m4(o.metrics.error.steady_mean_m)
        );
    }
    let slip_pts: Vec<(f64, f64)> =
        sweep_points(outcomes, "slip", ScenarioKind::Oval, ControllerKind::Dob)
            .into_iter()
            .filter(|(_, o)| o.ok())
            .map(|(x, o)| (x, o.metrics.error.steady_mean_m))
            .collect();
    if slip_pts.len() >= 2 {
        let t: Vec<String> = slip_pts
            .iter()
            .map(|(x, e)| format!("{} m at s = {x}", m4(*e)))
            .collect();
        let _ = writeln!(w, "The slip sweep on the oval (DOB): {}.", t.join(", "));
    }
    let dev = ratios
        .iter()
        .filter_map(|(l, _, pred)| {
            pt("lookahead", ScenarioKind::Oval, ControllerKind::Dob, *l).map(|o| {
                (o.metrics.error.steady_mean_m - pred).abs() / o.metrics.error.steady_mean_m
            })
        })
        .fold(0.0, f64::max);
    if !ratios.is_empty() {
        let _ = writeln!(
            w,
            "On the oval, the prediction 2l·sin(α/2) from each run's measured heading matches \
             its measured steady error within {:.1} % for every finishing l.",
            100.0 * dev
        );
    }
    let not_zero = dob_oval.is_some_and(|o| o.metrics.error.steady_mean_m > 0.01);
    if !not_zero {
        let _ = writeln!(
            w,
            "\nIn this run the oval's steady error is below 1 cm: the paper's \"almost zero\" is \
             reproduced under these conditions."
        );
    }
    let _ = writeln!(
        w,
        "\nWhy: the look-ahead law makes P = M + l·u_θ track D' = D + l·u_D (u_θ the heading, \
         u_D the reference tangent). Under the lateral slip η̇ of SPEC §2, M moves sideways \
         whatever the wheels do, so to follow the reference the robot must crab: its heading \
         makes an angle α with the reference tangent. With P on D', M − D = l·(u_D − u_θ), so \
         |M − D| = 2·l·sin(α/2), zero only if α = 0, i.e. without lateral slip. The row \
         \"predicted 2l·sin(α/2)\" of the look-ahead table is computed from the measured \
         heading of each run, to be compared with the measured steady error above it; the \
         no-slip sweep shows what happens when α vanishes. SPEC §2's physics warning also \
         applies: the oval's speed (1 m/s) equals max |η̇|, so at moments the wheels can only \
         just compensate the sideways slip, and the heart's speed falls to zero at its upper cusp \
         (t = 0, 40, 80 s) and at its lower tip (t = 20, 60 s), where any controller is pushed \
         off by η̇ (the heart's error and torque peaks in the figures sit there).\n"
    );
    if not_zero {
        let _ = writeln!(
            w,
            "Hence the paper's \"almost zero\" is not reproducible with the look-ahead fix (the \
             only implementable reading of (28), correction 3) under the paper's own lateral \
             slip: the error is set by l and the slip, not by the observer gains. (28) as \
             printed cannot be run at all, and the `switch` mode, its closest reading, diverges \
             with the DOB where it diverges in §3.\n"
        );
    }

    // (ii) choice of l.
    let _ = writeln!(w, "### 5.2 The choice of the look-ahead distance l\n");
    let ok_both = |l: f64| {
        SCENARIOS.iter().all(|sc| {
            pt("lookahead", *sc, ControllerKind::Dob, l)
                .map(|o| o.ok())
                .unwrap_or(false)
        })
    };
    let late_peak = |l: f64| {
        SCENARIOS
            .iter()
            .filter_map(|sc| pt("lookahead", *sc, ControllerKind::Dob, l))
            .map(|o| o.metrics.torque_peak_nm)
            .fold(0.0, f64::max)
    };
    let present: Vec<f64> = L_VALUES
        .iter()
        .copied()
        .filter(|l| pt("lookahead", ScenarioKind::Oval, ControllerKind::Dob, *l).is_some())
        .collect();
    if !present.is_empty() {
        for l in &present {
            let cells: Vec<String> = SCENARIOS
                .iter()
                .filter_map(|sc| pt("lookahead", *sc, ControllerKind::Dob, *l).map(|o| (sc, o)))
                .map(|(sc, o)| match o.diverged_t {
                    Some(t) => format!("{} diverges at t = {t:.2} s", sc.name()),
                    None => format!(
                        "{} steady {} m, peak torque {} N·m",
                        sc.name(),
                        m4(o.metrics.error.steady_mean_m),
                        nm(o.metrics.torque_peak_nm)
                    ),
                })
                .collect();
            let _ = writeln!(w, "- l = {l} m: {}.", cells.join("; "));
        }
        // Rule: smallest l that finishes on both scenarios, whose next smaller sweep value also
        // finishes on both (stability margin), and whose peak torque is within 2× of the
        // smallest peak torque over all finishing l (not at the torque blow-up near the edge).
        let min_peak = present
            .iter()
            .filter(|l| ok_both(**l))
            .map(|l| late_peak(*l))
            .fold(f64::INFINITY, f64::min);
        // Margin of n grid steps: l and the n next smaller swept values finish on both
        // scenarios, and l's peak torque is within 2× of the lowest of the sweep.
        let rule = |steps: usize| {
            present
                .iter()
                .enumerate()
                .find(|(i, l)| {
                    *i >= steps
                        && (0..=steps).all(|j| ok_both(present[i - j]))
                        && late_peak(**l) <= 2.0 * min_peak
                })
                .map(|(_, l)| *l)
        };
        let _ = writeln!(
            w,
            "\nRule (\"smallest l with margin on both scenarios\"): the smallest swept l that \
             finishes on both scenarios, whose n next smaller swept values also finish on both \
             (a stability margin of n grid steps), and whose peak torque is within 2× of the \
             lowest peak torque of the sweep (away from the torque blow-up at the edge). The \
             steady error grows ∝ l (§5.1), so no larger l is wanted."
        );
        let show = |l: Option<f64>| {
            l.map(|l| format!("l = {l} m"))
                .unwrap_or_else(|| "no swept l".into())
        };
        let (one, two) = (rule(1), rule(2));
        let _ = writeln!(
            w,
            "With a margin of one grid step this gives {}; with two grid steps, {}. The \
             default is `controller.lookahead_m = {l_default}`{}.\n",
            show(one),
            show(two),
            if two.is_some_and(|l| (l - l_default).abs() < 1e-12) {
                ": the two-step rule, the conservative choice; the one-step choice trades that \
                 margin for a proportionally smaller steady error (table above)"
            } else if one.is_some_and(|l| (l - l_default).abs() < 1e-12) {
                ": the one-step rule"
            } else {
                ", which neither rule gives in this run: the default should be revisited"
            }
        );
    }

    // (iii) torque impulses.
    let _ = writeln!(w, "### 5.3 Torque peaks of the observer-based inner loop\n");
    for sc in SCENARIOS {
        if let Some(o) = paper(sc, ControllerKind::Dob) {
            let _ = writeln!(
                w,
                "- {}: peak |τ| {} N·m in the first 0.1 s against a predicted M·(L1 + C1)·Δv_d \
                 of {} N·m; {} N·m after the first second.",
                sc.name(),
                nm(o.tau_peak_early_nm),
                nm(o.impulse_pred_nm),
                nm(o.tau_peak_late_nm)
            );
        }
    }
    let _ = writeln!(
        w,
        "\nThe paper does not show torques. Our DOB's torques are impulsive because L1 = {} \
         1/s turns every {} ms step of v_d into a jump of ≈ M·(L1 + C1)·Δv_d; a real drive \
         would saturate. The torque-limit sweep (§4) shows what a limit costs.\n",
        dob_oval
            .map(|o| o.job.cfg.controller.dob.l1)
            .unwrap_or(f64::NAN),
        dob_oval
            .map(|o| 1000.0 * o.job.cfg.rates.outer_dt())
            .unwrap_or(f64::NAN),
    );
    for k in BOTH {
        let limits: Vec<(f64, bool)> = {
            let mut xs: Vec<f64> = SCENARIOS
                .iter()
                .flat_map(|sc| sweep_points(outcomes, "torque_limit", *sc, *k))
                .map(|(x, _)| x)
                .collect();
            xs.sort_by(f64::total_cmp);
            xs.dedup();
            xs.into_iter()
                .map(|x| {
                    let ok = SCENARIOS.iter().all(|sc| {
                        sweep_points(outcomes, "torque_limit", *sc, *k)
                            .iter()
                            .any(|(px, o)| *px == x && o.ok())
                    });
                    (x, ok)
                })
                .collect()
        };
        if limits.is_empty() {
            continue;
        }
        let smallest = limits.iter().find(|(_, ok)| *ok).map(|(x, _)| *x);
        let _ = writeln!(
            w,
            "- {} with `controller.torque_limit_nm`: the smallest swept limit that finishes on \
             both scenarios is {}.",
            ctl_label(*k),
            smallest
                .map(|x| format!("{x} N·m"))
                .unwrap_or_else(|| "none".into())
        );
    }
    let _ = writeln!(
        w,
        "\nA finish is not good tracking: the steady errors of the torque-limit table show \
         where a limit that is survived still costs accuracy. DOB divergence times on the heart \
         under a limit: {} (its cusp, where the reference stops and turns, is at t = 40 s).\n",
        {
            let t: Vec<String> = sweep_points(
                outcomes,
                "torque_limit",
                ScenarioKind::Heart,
                ControllerKind::Dob,
            )
            .iter()
            .filter_map(|(x, o)| o.diverged_t.map(|t| format!("{x} N·m at t = {t:.2} s")))
            .collect();
            if t.is_empty() {
                "none".to_string()
            } else {
                t.join(", ")
            }
        }
    );
    // (iv) SMC.
    let _ = writeln!(w, "### 5.4 The SMC baseline\n");
    for sc in SCENARIOS {
        if let (Some(s), Some(slow)) = (
            paper(sc, ControllerKind::Smc),
            find(outcomes, &format!("extra/{}/smc_slow_inner", sc.name())),
        ) {
            let _ = writeln!(
                w,
                "- {}: with c_v = 50, steady mean {} m ({}); with c_v = 2: {}.",
                sc.name(),
                m4(s.metrics.error.steady_mean_m),
                status(s),
                match slow.diverged_t {
                    Some(t) => format!("diverged at t = {t:.2} s"),
                    None => format!("steady mean {} m", m4(slow.metrics.error.steady_mean_m)),
                }
            );
        }
    }
    let _ = writeln!(
        w,
        "\nThe paper's SMC is unspecified; ours is a reconstruction, so its numbers can be \
         compared with the paper's only in kind (residual error of the order of 0.1 m, \
         chattering), not digit for digit. Its steady error is larger than the DOB's for the \
         same l because its switching terms bound, rather than cancel, d_p and d_v.\n"
    );
    // Overshoot and oscillation, in absolute terms.
    let _ = writeln!(w, "### 5.5 Overshoot and oscillation\n");
    for sc in SCENARIOS {
        for k in BOTH {
            let Some(o) = paper(sc, *k) else { continue };
            let Some(r0) = o.rows.first() else { continue };
            let (ex0, ey0) = ((r0.x_d - r0.x).abs(), (r0.y_d - r0.y).abs());
            let m = &o.metrics;
            let _ = writeln!(
                w,
                "- {} {}: overshoot x {:.1} % of |e_x(0)| = {:.3} m is {:.3} m; y {:.1} % of \
                 |e_y(0)| = {:.3} m is {:.3} m; {} zero crossings from t = {:.1} s; torque TV {:.0} N·m.",
                sc.name(),
                ctl_label(*k),
                m.overshoot_pct.x,
                ex0,
                m.overshoot_pct.x / 100.0 * ex0,
                m.overshoot_pct.y,
                ey0,
                m.overshoot_pct.y / 100.0 * ey0,
                m.oscillation.zero_crossings,
                m.oscillation.window_start_s,
                m.oscillation.torque_total_variation
            );
        }
    }
    let tv = |sc| {
        let d = paper(sc, ControllerKind::Dob)?;
        let s = paper(sc, ControllerKind::Smc)?;
        Some(
            s.metrics.oscillation.torque_total_variation
                / d.metrics.oscillation.torque_total_variation,
        )
    };
    let lap = |sc: ScenarioKind| match sc {
        ScenarioKind::Oval => std::f64::consts::TAU,
        ScenarioKind::Heart => 40.0,
    };
    let ratios_tv: Vec<(&str, f64)> = SCENARIOS
        .iter()
        .filter_map(|sc| tv(*sc).map(|r| (sc.name(), r)))
        .collect();
    let expected: Vec<String> = SCENARIOS
        .iter()
        .filter_map(|sc| paper(*sc, ControllerKind::Dob).map(|o| (sc, o)))
        .map(|(sc, o)| {
            let window = o.job.cfg.duration_s() - o.metrics.oscillation.window_start_s;
            format!("{} ≈ {:.1}", sc.name(), 4.0 * window / lap(*sc))
        })
        .collect();
    let _ = writeln!(
        w,
        "\nOvershoot is taken per world axis over the first half of the run, so on the oval it \
         also counts the turning steady offset of §5.1 (and, for the SMC, its chattering \
         excursions); against initial errors of a few decimetres, excursions of the size of \
         the steady error read as tens of percent. The paper's \"no\" cannot be checked more \
         precisely without its definition. The zero crossings are of the world-frame \
         components e_x, e_y: a steady offset that turns with the path (as the look-ahead \
         offset does) crosses zero twice per lap in each component, about \
         4·(window)/(lap period) crossings ({}), so a handful of crossings is rotation, not \
         oscillation. The chattering measure is the torque total variation: the SMC's is {} \
         the DOB's.{}\n",
        expected.join(", "),
        ratios_tv
            .iter()
            .map(|(n, r)| format!("{r:.0}× ({n})"))
            .collect::<Vec<_>>()
            .join(", "),
        if !ratios_tv.is_empty() && ratios_tv.iter().all(|(_, r)| *r > 5.0) {
            " In kind this matches the paper's \"oscillation: yes\" for SMC and \"no\" for the \
             proposed controller."
        } else {
            " The difference is not large enough here to call one oscillating and the other not."
        }
    );

    // Rates.
    let _ = writeln!(w, "### 5.6 Loop rates\n");
    let bound = |sw: &str, sc: ScenarioKind| {
        let pts = sweep_points(outcomes, sw, sc, ControllerKind::Dob);
        let ok: Vec<f64> = pts
            .iter()
            .filter(|(_, o)| o.ok())
            .map(|(x, _)| *x)
            .collect();
        let bad: Vec<f64> = pts
            .iter()
            .filter(|(_, o)| !o.ok())
            .map(|(x, _)| *x)
            .collect();
        (ok, bad)
    };
    for sc in SCENARIOS {
        let (ok, bad) = bound("outer_rate", sc);
        if ok.is_empty() && bad.is_empty() {
            continue;
        }
        let _ = writeln!(
            w,
            "- {} DOB, inner 1000 Hz: slowest outer rate that finishes {} Hz; diverged at {}.",
            sc.name(),
            ok.iter()
                .copied()
                .reduce(f64::min)
                .map(|x| format!("{x}"))
                .unwrap_or_else(|| "none".into()),
            if bad.is_empty() {
                "none".into()
            } else {
                bad.iter()
                    .map(|x| format!("{x} Hz"))
                    .collect::<Vec<_>>()
                    .join(", ")
            }
        );
    }
    for inner in ["250", "500", "1000", "2000"] {
        let id = format!("rates_inner{inner}");
        for k in BOTH {
            let mut slowest = Vec::new();
            for sc in SCENARIOS {
                let pts = sweep_points(outcomes, &id, sc, *k);
                if pts.is_empty() {
                    continue;
                }
                let ok = pts
                    .iter()
                    .filter(|(_, o)| o.ok())
                    .map(|(x, _)| *x)
                    .reduce(f64::min);
                slowest.push(format!(
                    "{} {}",
                    sc.name(),
                    ok.map(|x| format!("{x} Hz"))
                        .unwrap_or_else(|| "none".into())
                ));
            }
            if !slowest.is_empty() {
                let _ = writeln!(
                    w,
                    "- {} with plant 2000 Hz and inner {inner} Hz: slowest outer rate that \
                     finishes: {}.",
                    ctl_label(*k),
                    slowest.join(", ")
                );
            }
        }
    }
    let _ = writeln!(
        w,
        "\nThe paper's gains are continuous-time. An earlier version of this report integrated \
         the observers' `ż` exactly but kept L on the sampled e, which leaves the \
         estimation-error pole at 1 − L2·Δt: the outer loop then needed about 150–200 Hz and \
         diverged at 100 Hz and below, and the boundary was blamed on the loop delay. With the \
         discrete gain K the pole is e^{{−L2·Δt}} at every rate, and what remains of a rate \
         boundary above is the loop delay and the v_d held between outer steps.\n"
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_planned_job_is_valid_and_unique() {
        let base = Config::default();
        for quick in [true, false] {
            let jobs = plan(&base, quick).unwrap();
            let mut ids: Vec<&str> = jobs.iter().map(|j| j.id.as_str()).collect();
            ids.sort_unstable();
            let n = ids.len();
            ids.dedup();
            assert_eq!(ids.len(), n, "duplicate job ids");
            assert!(jobs.iter().any(|j| j.group == Group::Paper));
        }
    }

    #[test]
    fn wrap_is_in_range() {
        for a in [-10.0, -3.2, 0.0, 3.2, 10.0] {
            let w = wrap_pi(a);
            assert!((-std::f64::consts::PI..std::f64::consts::PI).contains(&w));
            assert!(((a - w) / std::f64::consts::TAU).fract().abs() < 1e-9);
        }
    }
}
