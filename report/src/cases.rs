//! What the report runs, as data: the paper's four cases and the new controller beside them,
//! the extra single cases and the sweeps, and [`plan`], which turns them into [`Job`]s.
//!
//! Theory of operation. A case is a list of dotted-key overrides of the base configuration
//! (after [`PAPER_BASE`], which pins the paper's outer mode);
//! [`derive`] applies them through the same path as `--set` (so every derived configuration is
//! validated), and [`plan`] walks [`PAPER`], [`EXTRAS`] and [`SWEEPS`] in that order, each on
//! both scenarios. A controller as the report runs it is a [`Variant`]: a kind and the
//! overrides that make it ([`V_DOB`] the paper's proposed law as corrected, [`V_SMC`] the
//! baseline, [`V_CRAB`] the DOB with `controller.outer_mode = crab`); the paper cases and the
//! sweeps list variants, and every curve of a sweep is one (scenario, variant). Adding a case,
//! a variant or a sweep is adding one entry: the extras table of the markdown lists every
//! extra, and a sweep's table, figure and one-line findings come from its entry alone. The
//! discussion (`findings`) names the few entries it argues from by the constants below (and of
//! `cases/sweeps.rs`), so
//! that renaming one is a compile error there and not a silent omission.
//!
//! The sweeps, their ids and their jobs are `cases/sweeps.rs`; this file keeps the variants,
//! the paper cases, the extras and the plan.

mod sweeps;
#[cfg(test)]
mod tests;

use super::ReportError;
use msgs::config::{Config, ControllerKind, Override, ScenarioKind};
use sweeps::sweep_jobs;
pub use sweeps::{Measure, Sweep, SWEEPS};
pub(super) use sweeps::{
    INNER_RATE_KEY, L_VALUES, SWEEP_CRAB_C2, SWEEP_CRAB_OUTER_RATE, SWEEP_CRAB_SLIP,
    SWEEP_CRAB_UNCERTAINTY, SWEEP_LOOKAHEAD, SWEEP_LOOKAHEAD_CRAB, SWEEP_LOOKAHEAD_NOSLIP,
    SWEEP_OUTER_RATE, SWEEP_PLAN_OUTER_RATE, SWEEP_PLAN_SLIP, SWEEP_PLAN_UNCERTAINTY, SWEEP_SLIP,
    SWEEP_TORQUE_LIMIT, TARGET_TORQUE_NM,
};

/// What a job belongs to.
#[derive(Debug, Clone, PartialEq)]
pub enum Group {
    /// One of the paper's cases, or the new controller beside them (traces kept for the
    /// figures).
    Paper,
    /// An extra single case (no slip, torque limit, SMC variants, switch mode...).
    Extra,
    /// A point of the sweep with this id, for one variant, at parameter value `x`.
    Sweep {
        /// Sweep id (see [`SWEEPS`]).
        sweep: &'static str,
        /// [`Variant::name`] of the curve.
        variant: &'static str,
        /// Parameter value.
        x: f64,
    },
}

/// A controller as the report runs it: a kind and the overrides that make it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Variant {
    /// Id part of its jobs (`paper/oval/<name>`, `<sweep>/oval/<name>/<x>`).
    pub name: &'static str,
    /// Short label in tables and legends.
    pub label: &'static str,
    /// Controller.
    pub controller: ControllerKind,
    /// Overrides of the base configuration beyond `controller.kind`.
    pub sets: &'static [(&'static str, &'static str)],
}

/// What every case starts from beyond the base configuration: the paper's outer mode
/// (`lookahead`, not the default `crab`) and no cusp planner, so that a case that names
/// neither is the paper's controller; the new controller's variants and cases set them.
pub const PAPER_BASE: &[(&str, &str)] = &[
    ("controller.outer_mode", "lookahead"),
    ("controller.cusp.enabled", "false"),
];

/// The paper's proposed controller as corrected (DOB, outer mode `lookahead`: [`PAPER_BASE`]).
pub const V_DOB: Variant = Variant {
    name: "dob",
    label: "DOB",
    controller: ControllerKind::Dob,
    sets: &[],
};
/// The SMC baseline.
pub const V_SMC: Variant = Variant {
    name: "smc",
    label: "SMC",
    controller: ControllerKind::Smc,
    sets: &[],
};
/// The new controller (SPEC §4, beyond the paper): the DOB with `controller.outer_mode = crab`.
pub const V_CRAB: Variant = Variant {
    name: "crab",
    label: "DOB crab",
    controller: ControllerKind::Dob,
    sets: &[("controller.outer_mode", "crab")],
};

/// The new controller with the cusp planner (`controller.cusp`, beyond the paper): built only
/// under a torque limit, so without one its runs are [`V_CRAB`]'s.
pub const V_CRAB_PLAN: Variant = Variant {
    name: "crab_plan",
    label: "DOB crab + cusp planner",
    controller: ControllerKind::Dob,
    sets: &[
        ("controller.outer_mode", "crab"),
        ("controller.cusp.enabled", "true"),
    ],
};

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

/// The two scenarios every case runs on, in report order.
pub(super) const SCENARIOS: [ScenarioKind; 2] = [ScenarioKind::Oval, ScenarioKind::Heart];
/// Both of the paper's controllers, DOB first.
pub(super) const BOTH: &[Variant] = &[V_DOB, V_SMC];
/// The paper's controllers and the new one (with and without the cusp planner).
pub(super) const ALL: &[Variant] = &[V_DOB, V_CRAB, V_CRAB_PLAN, V_SMC];

/// One of the paper's four cases, with the paper's Table 1 entries for it, or the new
/// controller beside them (the paper's entries "—").
#[derive(Debug, Clone, Copy)]
pub(super) struct PaperCase {
    /// Scenario.
    pub scenario: ScenarioKind,
    /// Controller.
    pub variant: Variant,
    /// The "controller" column of Table 1.
    pub label: &'static str,
    /// Table 1, "steady-state error (m)".
    pub steady_error: &'static str,
    /// Table 1, "overshoot (%)".
    pub overshoot: &'static str,
    /// Table 1, "oscillation".
    pub oscillation: &'static str,
}

/// The paper's cases (its Figs. 3–6 and Table 1), in Table 1 order, each scenario followed by
/// the new controller (not in the paper).
pub(super) const PAPER: &[PaperCase] = &[
    PaperCase {
        scenario: ScenarioKind::Oval,
        variant: V_DOB,
        label: "proposed (DOB)",
        steady_error: "almost zero",
        overshoot: "no",
        oscillation: "no",
    },
    PaperCase {
        scenario: ScenarioKind::Oval,
        variant: V_SMC,
        label: "SMC",
        steady_error: "0.05",
        overshoot: "no",
        oscillation: "yes",
    },
    PaperCase {
        scenario: ScenarioKind::Oval,
        variant: V_CRAB,
        label: CRAB_LABEL,
        steady_error: "—",
        overshoot: "—",
        oscillation: "—",
    },
    PaperCase {
        scenario: ScenarioKind::Heart,
        variant: V_DOB,
        label: "proposed (DOB)",
        steady_error: "almost zero",
        overshoot: "10",
        oscillation: "no",
    },
    PaperCase {
        scenario: ScenarioKind::Heart,
        variant: V_SMC,
        label: "SMC",
        steady_error: "0.1",
        overshoot: "40",
        oscillation: "yes",
    },
    PaperCase {
        scenario: ScenarioKind::Heart,
        variant: V_CRAB,
        label: CRAB_LABEL,
        steady_error: "—",
        overshoot: "—",
        oscillation: "—",
    },
];

/// The new controller's name in Table 1.
const CRAB_LABEL: &str = "new: crab (DOB, `outer_mode = crab`)";

/// An extra single case, run on both scenarios.
#[derive(Debug, Clone, Copy)]
pub(super) struct ExtraCase {
    /// Id suffix: the job is `extra/<scenario>/<name>`.
    pub name: &'static str,
    /// Description (the "case" column of §3).
    pub label: &'static str,
    /// Controller.
    pub controller: ControllerKind,
    /// Overrides of the base configuration.
    pub sets: &'static [(&'static str, &'static str)],
    /// Only on this scenario (None: on both).
    pub only: Option<ScenarioKind>,
}

/// The extra cases on the heart at the target torque limit, started on the reference (at its
/// cusp, heading along the direction it leaves in, no initial error): DOB and crab.
pub(super) const EXTRA_ONREF: &str = "onref_tau20";
/// See [`EXTRA_ONREF`].
pub(super) const EXTRA_ONREF_CRAB: &str = "onref_tau20_crab";

/// The extra case without slip, disturbance and uncertainty (SPEC §4's zero-error check).
pub(super) const EXTRA_NOMINAL: &str = "nominal";
/// The extra case of the SMC with a slow inner loop (c_v = C1).
pub(super) const EXTRA_SMC_SLOW_INNER: &str = "smc_slow_inner";

/// The extra single cases, in the order of §3.
pub(super) const EXTRAS: &[ExtraCase] = &[
    ExtraCase {
        name: EXTRA_NOMINAL,
        label: "DOB, no slip, no disturbance, no uncertainty",
        controller: ControllerKind::Dob,
        sets: &[
            ("plant.slip_scale", "0"),
            ("plant.disturbance_scale", "0"),
            ("plant.uncertainty", "0"),
        ],
        only: None,
    },
    ExtraCase {
        name: "noslip",
        label: "DOB, no slip (disturbance and +20 % uncertainty kept)",
        controller: ControllerKind::Dob,
        sets: &[("plant.slip_scale", "0")],
        only: None,
    },
    ExtraCase {
        name: "smc_noslip",
        label: "SMC, no slip (disturbance and +20 % uncertainty kept)",
        controller: ControllerKind::Smc,
        sets: &[("plant.slip_scale", "0")],
        only: None,
    },
    ExtraCase {
        name: "tau50",
        label: "DOB, torque limit 50 N·m",
        controller: ControllerKind::Dob,
        sets: &[("robot.torque_limit_nm", "50")],
        only: None,
    },
    ExtraCase {
        name: "tau100",
        label: "DOB, torque limit 100 N·m",
        controller: ControllerKind::Dob,
        sets: &[("robot.torque_limit_nm", "100")],
        only: None,
    },
    ExtraCase {
        name: EXTRA_SMC_SLOW_INNER,
        label: "SMC with a slow inner loop, c_v = 2 (= C1)",
        controller: ControllerKind::Smc,
        sets: &[("controller.smc.c_v", "2")],
        only: None,
    },
    ExtraCase {
        name: "smc_sat",
        label: "SMC, boundary-layer saturation instead of sign",
        controller: ControllerKind::Smc,
        sets: &[("controller.smc.switching", "saturation")],
        only: None,
    },
    ExtraCase {
        name: "switch",
        label: "DOB, outer_mode = switch (closest reading of (28), γ = 0.05 m)",
        controller: ControllerKind::Dob,
        sets: &[("controller.outer_mode", "switch")],
        only: None,
    },
    ExtraCase {
        name: "switch_smc",
        label: "SMC, outer_mode = switch",
        controller: ControllerKind::Smc,
        sets: &[("controller.outer_mode", "switch")],
        only: None,
    },
    ExtraCase {
        name: EXTRA_ONREF,
        label: "DOB, torque limit 20 N·m, started on the reference at its cusp, (0, 5, π/2)",
        controller: ControllerKind::Dob,
        sets: &[
            ("robot.torque_limit_nm", "20"),
            ("scenario.start_pose", "[0.0, 5.0, 1.5707963267948966]"),
        ],
        only: Some(ScenarioKind::Heart),
    },
    ExtraCase {
        name: EXTRA_ONREF_CRAB,
        label: "DOB crab, torque limit 20 N·m, started on the reference at its cusp, (0, 5, π/2)",
        controller: ControllerKind::Dob,
        sets: &[
            ("robot.torque_limit_nm", "20"),
            ("scenario.start_pose", "[0.0, 5.0, 1.5707963267948966]"),
            ("controller.outer_mode", "crab"),
        ],
        only: Some(ScenarioKind::Heart),
    },
];

/// The job id of a paper case.
pub(super) fn paper_id(sc: ScenarioKind, v: &Variant) -> String {
    format!("paper/{}/{}", sc.name(), v.name)
}

/// The job id of an extra case.
pub(super) fn extra_id(sc: ScenarioKind, name: &str) -> String {
    format!("extra/{}/{name}", sc.name())
}

/// A swept value as text: the value an override takes, and a table column head.
pub(super) fn value_text(key: &str, x: f64) -> String {
    if key.starts_with("rates.") {
        format!("{}", x.round() as u64)
    } else {
        format!("{x}")
    }
}

/// Base config with overrides applied through the same path as `--set` (and validated).
pub(super) fn derive(
    base: &Config,
    id: &str,
    sets: &[(&str, String)],
) -> Result<Config, ReportError> {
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

/// The overrides every job starts with: its scenario and controller, the paper's outer mode
/// without the planner ([`PAPER_BASE`]), then `sets`.
fn case_sets<'a>(
    sc: ScenarioKind,
    k: ControllerKind,
    sets: impl IntoIterator<Item = (&'a str, String)>,
) -> Vec<(&'a str, String)> {
    let mut s: Vec<(&str, String)> = vec![
        ("scenario.name", sc.name().into()),
        ("controller.kind", k.name().into()),
    ];
    s.extend(PAPER_BASE.iter().map(|(a, b)| (*a, b.to_string())));
    s.extend(sets);
    s
}

/// The overrides of a variant's job: its scenario and controller, its own overrides, then
/// `sets`.
fn variant_sets<'a>(
    sc: ScenarioKind,
    v: &Variant,
    sets: impl IntoIterator<Item = (&'a str, String)>,
) -> Vec<(&'a str, String)> {
    let own = v.sets.iter().map(|(a, b)| (*a, b.to_string()));
    case_sets(sc, v.controller, own.chain(sets))
}

/// Every job of the report for `base` (`quick`: the paper cases, the extras and two or three
/// points per sweep).
pub fn plan(base: &Config, quick: bool) -> Result<Vec<Job>, ReportError> {
    let mut jobs = paper_jobs(base)?;
    jobs.extend(extra_jobs(base)?);
    for sw in SWEEPS.iter().filter(|sw| !(quick && sw.full_only)) {
        jobs.extend(sweep_jobs(base, sw, quick)?);
    }
    Ok(jobs)
}

fn paper_jobs(base: &Config) -> Result<Vec<Job>, ReportError> {
    PAPER
        .iter()
        .map(|p| {
            let id = paper_id(p.scenario, &p.variant);
            let cfg = derive(base, &id, &variant_sets(p.scenario, &p.variant, []))?;
            Ok(Job {
                label: format!("{} {}", p.scenario.name(), p.variant.label),
                id,
                group: Group::Paper,
                cfg,
                capture: true,
            })
        })
        .collect()
}

fn extra_jobs(base: &Config) -> Result<Vec<Job>, ReportError> {
    let mut jobs = Vec::new();
    for sc in SCENARIOS {
        for e in EXTRAS.iter().filter(|e| e.only.is_none_or(|o| o == sc)) {
            let id = extra_id(sc, e.name);
            let sets = e.sets.iter().map(|(a, b)| (*a, b.to_string()));
            jobs.push(Job {
                cfg: derive(base, &id, &case_sets(sc, e.controller, sets))?,
                id,
                label: e.label.to_string(),
                group: Group::Extra,
                capture: false,
            });
        }
    }
    Ok(jobs)
}
