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
//! discussion (`findings`) names the few entries it argues from by the constants below, so
//! that renaming one is a compile error there and not a silent omission.

use super::ReportError;
use msgs::config::{Config, ControllerKind, Override, ScenarioKind};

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
/// The new controller without and with the cusp planner.
const CRAB_AND_PLAN: &[Variant] = &[V_CRAB, V_CRAB_PLAN];
const DOB: &[Variant] = &[V_DOB];
const CRAB: &[Variant] = &[V_CRAB];
/// The look-ahead distances swept, m.
pub(super) const L_VALUES: &[f64] = &[0.02, 0.03, 0.05, 0.075, 0.1, 0.15, 0.2, 0.3];
const OUTER: &[f64] = &[50.0, 100.0, 125.0, 200.0, 250.0, 500.0, 1000.0];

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
    /// Controllers run, one curve per scenario and variant.
    pub variants: &'static [Variant],
    /// Log x axis.
    pub log_x: bool,
    /// Skipped in `--quick` mode.
    pub full_only: bool,
    /// x is the look-ahead l: the `lookahead`-mode DOB rows of the table add steady mean / l
    /// and the predicted 2l·sin(α/2) (`Outcome::misalignment_m`).
    pub lookahead_rows: bool,
    /// The table's rows per curve, in order (the first also names a divergence and its time).
    pub rows: &'static [Measure],
    /// The figure's panels, top to bottom.
    pub panels: &'static [Measure],
}

/// A number a sweep shows per point (a table row, a figure panel).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Measure {
    /// `error.steady_mean_m`.
    SteadyMean,
    /// `error.steady_max_m`.
    SteadyMax,
    /// `error.tracking_mean_m` (the steady window without the cusps' ±2 s).
    TrackingMean,
    /// `error.tracking_max_m`.
    TrackingMax,
    /// `Outcome::cusp_max_m` (references with cusps only).
    CuspMax,
    /// `torque_peak_nm`.
    PeakTorque,
    /// `torque_saturated_fraction`.
    Saturated,
}

/// The rows and panels of most sweeps.
const STEADY_AND_PEAK: &[Measure] = &[Measure::SteadyMean, Measure::PeakTorque];
/// The rows of the sweeps that compare tracking (the new controller's).
const TRACKING_ROWS: &[Measure] = &[
    Measure::SteadyMean,
    Measure::SteadyMax,
    Measure::TrackingMean,
    Measure::TrackingMax,
    Measure::CuspMax,
    Measure::PeakTorque,
];

/// The rows of the sweeps of the new controller's torque-limit keys.
const LIMITED_ROWS: &[Measure] = &[
    Measure::SteadyMean,
    Measure::SteadyMax,
    Measure::TrackingMax,
    Measure::CuspMax,
    Measure::Saturated,
];
/// Their panels.
const LIMITED_PANELS: &[Measure] = &[Measure::TrackingMax, Measure::CuspMax, Measure::Saturated];
/// What those sweeps fix: the target torque limit ([`TARGET_TORQUE_NM`], checked by a test).
const AT_TARGET_LIMIT: &[(&str, &str)] = &[("robot.torque_limit_nm", "20")];

/// The sweep of the slip scale.
pub(super) const SWEEP_SLIP: &str = "slip";
/// The sweep of l under full slip.
pub(super) const SWEEP_LOOKAHEAD: &str = "lookahead";
/// The sweep of l without slip.
pub(super) const SWEEP_LOOKAHEAD_NOSLIP: &str = "lookahead_noslip";
/// The sweep of the outer rate with the default plant and inner rates.
pub(super) const SWEEP_OUTER_RATE: &str = "outer_rate";
/// The sweep of the torque limit.
pub(super) const SWEEP_TORQUE_LIMIT: &str = "torque_limit";
/// The sweep of l in outer mode crab.
pub(super) const SWEEP_LOOKAHEAD_CRAB: &str = "lookahead_crab";
/// The position-loop gain C2 of the new controller.
pub(super) const SWEEP_CRAB_C2: &str = "crab_c2";
/// The governor's budget share of the new controller at the target torque limit.
pub(super) const SWEEP_CRAB_HOLD: &str = "crab_hold_share";
/// The approach-error bound of the new controller at the target torque limit.
pub(super) const SWEEP_CRAB_APPROACH: &str = "crab_approach_error";
/// The slip scale near the paper's conditions, for the new controller.
pub(super) const SWEEP_CRAB_SLIP: &str = "crab_slip";
/// The plant's model error near the paper's 20 %, for the new controller.
pub(super) const SWEEP_CRAB_UNCERTAINTY: &str = "crab_uncertainty";
/// The outer-loop rate of the new controller.
pub(super) const SWEEP_CRAB_OUTER_RATE: &str = "crab_outer_rate";
/// The slip scale near the paper's at the target torque limit, with and without the planner.
pub(super) const SWEEP_PLAN_SLIP: &str = "plan_slip";
/// The model error near the paper's at the target torque limit, with and without the planner.
pub(super) const SWEEP_PLAN_UNCERTAINTY: &str = "plan_uncertainty";
/// The outer rate at the target torque limit, with and without the planner.
pub(super) const SWEEP_PLAN_OUTER_RATE: &str = "plan_outer_rate";
/// The torque limit of the targets, N·m (a point of [`SWEEP_TORQUE_LIMIT`]).
pub(super) const TARGET_TORQUE_NM: f64 = 20.0;
/// The key a rate-grid sweep fixes to name its inner rate (§5.6 lists every such sweep).
pub(super) const INNER_RATE_KEY: &str = "rates.inner_hz";

/// The sweeps of SPEC §6 (and three that explain the results: l without slip, the torque
/// limit, l of the new controller).
pub const SWEEPS: &[Sweep] = &[
    Sweep {
        id: SWEEP_SLIP,
        title: "Slip scale (SPEC §2 slip × s)",
        param: "slip scale s (1)",
        key: "plant.slip_scale",
        values: &[0.0, 0.1, 0.25, 0.5, 0.75, 0.9, 1.0],
        quick_values: &[0.0, 1.0],
        fixed: &[],
        variants: BOTH,
        log_x: false,
        full_only: false,
        lookahead_rows: false,
        rows: STEADY_AND_PEAK,
        panels: STEADY_AND_PEAK,
    },
    Sweep {
        id: "uncertainty",
        title: "Parameter uncertainty (plant masses and inertias × (1 + u))",
        param: "uncertainty u (1)",
        key: "plant.uncertainty",
        values: &[-0.2, -0.1, 0.0, 0.1, 0.2],
        quick_values: &[-0.2, 0.2],
        fixed: &[],
        variants: BOTH,
        log_x: false,
        full_only: false,
        lookahead_rows: false,
        rows: STEADY_AND_PEAK,
        panels: STEADY_AND_PEAK,
    },
    Sweep {
        id: SWEEP_LOOKAHEAD,
        title: "Look-ahead distance l, full slip",
        param: "look-ahead l (m)",
        key: "controller.lookahead_m",
        values: L_VALUES,
        quick_values: &[0.05, 0.1],
        fixed: &[],
        variants: BOTH,
        log_x: true,
        full_only: false,
        lookahead_rows: true,
        rows: STEADY_AND_PEAK,
        panels: STEADY_AND_PEAK,
    },
    Sweep {
        id: SWEEP_LOOKAHEAD_NOSLIP,
        title: "Look-ahead distance l, no slip (plant.slip_scale = 0)",
        param: "look-ahead l (m)",
        key: "controller.lookahead_m",
        values: L_VALUES,
        quick_values: &[0.1],
        fixed: &[("plant.slip_scale", "0")],
        variants: DOB,
        log_x: true,
        full_only: false,
        lookahead_rows: true,
        rows: STEADY_AND_PEAK,
        panels: STEADY_AND_PEAK,
    },
    Sweep {
        id: SWEEP_OUTER_RATE,
        title: "Outer-loop rate (plant and inner loop at 1000 Hz)",
        param: "outer rate (Hz)",
        key: "rates.outer_hz",
        values: OUTER,
        quick_values: &[100.0, 250.0],
        fixed: &[],
        variants: BOTH,
        log_x: true,
        full_only: false,
        lookahead_rows: false,
        rows: STEADY_AND_PEAK,
        panels: STEADY_AND_PEAK,
    },
    Sweep {
        id: "rates_inner250",
        title: "Outer rate with inner 250 Hz (plant 2000 Hz)",
        param: "outer rate (Hz)",
        key: "rates.outer_hz",
        values: &[50.0, 125.0, 250.0],
        quick_values: &[],
        fixed: &[("rates.plant_hz", "2000"), (INNER_RATE_KEY, "250")],
        variants: BOTH,
        log_x: true,
        full_only: true,
        lookahead_rows: false,
        rows: STEADY_AND_PEAK,
        panels: STEADY_AND_PEAK,
    },
    Sweep {
        id: "rates_inner500",
        title: "Outer rate with inner 500 Hz (plant 2000 Hz)",
        param: "outer rate (Hz)",
        key: "rates.outer_hz",
        values: &[50.0, 100.0, 125.0, 250.0, 500.0],
        quick_values: &[],
        fixed: &[("rates.plant_hz", "2000"), (INNER_RATE_KEY, "500")],
        variants: BOTH,
        log_x: true,
        full_only: true,
        lookahead_rows: false,
        rows: STEADY_AND_PEAK,
        panels: STEADY_AND_PEAK,
    },
    Sweep {
        id: "rates_inner1000",
        title: "Outer rate with inner 1000 Hz (plant 2000 Hz)",
        param: "outer rate (Hz)",
        key: "rates.outer_hz",
        values: &[50.0, 100.0, 125.0, 200.0, 250.0, 500.0, 1000.0],
        quick_values: &[],
        fixed: &[("rates.plant_hz", "2000"), (INNER_RATE_KEY, "1000")],
        variants: BOTH,
        log_x: true,
        full_only: true,
        lookahead_rows: false,
        rows: STEADY_AND_PEAK,
        panels: STEADY_AND_PEAK,
    },
    Sweep {
        id: "rates_inner2000",
        title: "Outer rate with inner 2000 Hz (plant 2000 Hz)",
        param: "outer rate (Hz)",
        key: "rates.outer_hz",
        values: &[50.0, 100.0, 125.0, 200.0, 250.0, 500.0, 1000.0, 2000.0],
        quick_values: &[],
        fixed: &[("rates.plant_hz", "2000"), (INNER_RATE_KEY, "2000")],
        variants: BOTH,
        log_x: true,
        full_only: true,
        lookahead_rows: false,
        rows: STEADY_AND_PEAK,
        panels: STEADY_AND_PEAK,
    },
    Sweep {
        id: SWEEP_TORQUE_LIMIT,
        title: "Wheel-torque limit (robot.torque_limit_nm)",
        param: "torque limit (N·m)",
        key: "robot.torque_limit_nm",
        values: &[5.0, 10.0, 20.0, 30.0, 50.0, 75.0, 100.0, 200.0, 500.0],
        quick_values: &[20.0, 50.0],
        fixed: &[],
        variants: ALL,
        log_x: true,
        full_only: false,
        lookahead_rows: false,
        rows: &[
            Measure::SteadyMean,
            Measure::SteadyMax,
            Measure::TrackingMean,
            Measure::TrackingMax,
            Measure::CuspMax,
            Measure::Saturated,
        ],
        panels: &[
            Measure::SteadyMean,
            Measure::TrackingMax,
            Measure::Saturated,
        ],
    },
    Sweep {
        id: SWEEP_LOOKAHEAD_CRAB,
        title: "Look-ahead distance l of the new controller (outer_mode = crab), full slip",
        param: "look-ahead l (m)",
        key: "controller.lookahead_m",
        values: L_VALUES,
        quick_values: &[0.1],
        fixed: &[],
        variants: CRAB,
        log_x: true,
        full_only: false,
        lookahead_rows: false,
        rows: TRACKING_ROWS,
        panels: &[
            Measure::SteadyMean,
            Measure::TrackingMax,
            Measure::PeakTorque,
        ],
    },
    Sweep {
        id: SWEEP_CRAB_C2,
        title: "Position-loop gain C2 of the new controller (outer_mode = crab), full slip",
        param: "C2 (1/s)",
        key: "controller.dob.c2",
        values: &[1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 10.0],
        quick_values: &[2.0, 6.0],
        fixed: &[],
        variants: CRAB,
        log_x: false,
        full_only: false,
        lookahead_rows: false,
        rows: TRACKING_ROWS,
        panels: &[
            Measure::SteadyMean,
            Measure::TrackingMax,
            Measure::PeakTorque,
        ],
    },
    Sweep {
        id: SWEEP_CRAB_HOLD,
        title: "Governor budget of the new controller at a 20 N·m torque limit",
        param: "hold_share",
        key: "controller.hold_share",
        values: &[0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0],
        quick_values: &[0.6],
        fixed: AT_TARGET_LIMIT,
        variants: CRAB,
        log_x: false,
        full_only: false,
        lookahead_rows: false,
        rows: LIMITED_ROWS,
        panels: LIMITED_PANELS,
    },
    Sweep {
        id: SWEEP_CRAB_APPROACH,
        title: "Approach-error bound of the new controller at a 20 N·m torque limit",
        param: "approach_error_m (m)",
        key: "controller.approach_error_m",
        values: &[0.1, 0.15, 0.2, 0.25, 0.3, 0.5, 1.0, 100.0],
        quick_values: &[0.25],
        fixed: AT_TARGET_LIMIT,
        variants: CRAB,
        log_x: true,
        full_only: false,
        lookahead_rows: false,
        rows: LIMITED_ROWS,
        panels: LIMITED_PANELS,
    },
    crab_near(
        SWEEP_CRAB_SLIP,
        "The new controller (outer_mode = crab) near the paper's slip (SPEC §2 slip × s)",
        ("slip scale s (1)", "plant.slip_scale"),
        &[0.8, 0.9, 0.95, 1.0, 1.05, 1.1, 1.2],
        &[1.0],
        false,
    ),
    crab_near(
        SWEEP_CRAB_UNCERTAINTY,
        "The new controller (outer_mode = crab) near the paper's 20 % model error",
        ("uncertainty u (1)", "plant.uncertainty"),
        &[0.1, 0.15, 0.19, 0.2, 0.21, 0.25, 0.3],
        &[0.2],
        false,
    ),
    crab_near(
        SWEEP_CRAB_OUTER_RATE,
        "The new controller's (outer_mode = crab) outer-loop rate (plant and inner loop at 1000 Hz)",
        ("outer rate (Hz)", "rates.outer_hz"),
        &[125.0, 200.0, 250.0, 500.0, 1000.0],
        &[250.0],
        true,
    ),
    plan_near(
        SWEEP_PLAN_SLIP,
        "The new controller at a 20 N·m torque limit, with and without the cusp planner, near the paper's slip (SPEC §2 slip × s)",
        ("slip scale s (1)", "plant.slip_scale"),
        &[0.8, 0.9, 0.95, 1.0, 1.05, 1.1, 1.2],
        false,
    ),
    plan_near(
        SWEEP_PLAN_UNCERTAINTY,
        "The new controller at a 20 N·m torque limit, with and without the cusp planner, near the paper's 20 % model error",
        ("uncertainty u (1)", "plant.uncertainty"),
        &[0.1, 0.15, 0.19, 0.2, 0.21, 0.25, 0.3],
        false,
    ),
    plan_near(
        SWEEP_PLAN_OUTER_RATE,
        "The new controller at a 20 N·m torque limit, with and without the cusp planner: outer-loop rate (plant and inner loop at 1000 Hz)",
        ("outer rate (Hz)", "rates.outer_hz"),
        &[125.0, 200.0, 250.0, 500.0, 1000.0],
        true,
    ),
];

/// A sweep of the new controller with and without the cusp planner at the target torque limit
/// near the paper's conditions ([`crab_near`]'s, with the limited rows; not in `--quick`).
const fn plan_near(
    id: &'static str,
    title: &'static str,
    param_key: (&'static str, &'static str),
    values: &'static [f64],
    log_x: bool,
) -> Sweep {
    Sweep {
        fixed: AT_TARGET_LIMIT,
        variants: CRAB_AND_PLAN,
        full_only: true,
        rows: LIMITED_ROWS,
        panels: &[Measure::CuspMax, Measure::TrackingMax, Measure::Saturated],
        ..crab_near(id, title, param_key, values, &[], log_x)
    }
}

/// The panels of the new controller's sweeps near the paper's conditions.
const CRAB_NEAR_PANELS: &[Measure] = &[Measure::SteadyMean, Measure::TrackingMax, Measure::CuspMax];

/// A sweep of the new controller near the paper's conditions: `crab` only, the tracking rows,
/// `quick` its one point (the base configuration's, which the targets table checks).
const fn crab_near(
    id: &'static str,
    title: &'static str,
    (param, key): (&'static str, &'static str),
    values: &'static [f64],
    quick: &'static [f64],
    log_x: bool,
) -> Sweep {
    Sweep {
        id,
        title,
        param,
        key,
        values,
        quick_values: quick,
        fixed: &[],
        variants: CRAB,
        log_x,
        full_only: false,
        lookahead_rows: false,
        rows: TRACKING_ROWS,
        panels: CRAB_NEAR_PANELS,
    }
}

impl Sweep {
    /// The value this sweep fixes for `key`, if it fixes it.
    pub(super) fn fixed_value(&self, key: &str) -> Option<&'static str> {
        self.fixed.iter().find(|(k, _)| *k == key).map(|(_, v)| *v)
    }
}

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

fn sweep_jobs(base: &Config, sw: &Sweep, quick: bool) -> Result<Vec<Job>, ReportError> {
    let values = if quick { sw.quick_values } else { sw.values };
    let mut jobs = Vec::new();
    for sc in SCENARIOS {
        for v in sw.variants {
            for &x in values {
                let id = format!("{}/{}/{}/{}", sw.id, sc.name(), v.name, x);
                let sets = sw
                    .fixed
                    .iter()
                    .map(|(a, b)| (*a, b.to_string()))
                    .chain([(sw.key, value_text(sw.key, x))]);
                jobs.push(Job {
                    cfg: derive(base, &id, &variant_sets(sc, v, sets))?,
                    label: format!("{} {} {} = {}", sc.name(), v.label, sw.key, x),
                    id,
                    group: Group::Sweep {
                        sweep: sw.id,
                        variant: v.name,
                        x,
                    },
                    capture: false,
                });
            }
        }
    }
    Ok(jobs)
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

    /// The torque-limit sweeps of the new controller run at the target limit, and their
    /// titles name it.
    #[test]
    fn the_limited_sweeps_fix_the_target_limit() {
        let [(key, value)] = AT_TARGET_LIMIT else {
            panic!("{AT_TARGET_LIMIT:?}")
        };
        assert_eq!(*key, "robot.torque_limit_nm");
        assert_eq!(value.parse::<f64>().unwrap(), TARGET_TORQUE_NM);
        for id in [
            SWEEP_CRAB_HOLD,
            SWEEP_CRAB_APPROACH,
            SWEEP_PLAN_SLIP,
            SWEEP_PLAN_UNCERTAINTY,
            SWEEP_PLAN_OUTER_RATE,
        ] {
            let sw = SWEEPS.iter().find(|s| s.id == id).unwrap();
            assert_eq!(sw.fixed, AT_TARGET_LIMIT);
            assert!(
                sw.title.contains(&format!("{TARGET_TORQUE_NM} N·m")),
                "{}",
                sw.title
            );
        }
    }

    /// The sweeps near the paper's conditions pass through the base configuration's point (the
    /// case that the targets table checks), in the full report and in `--quick`.
    #[test]
    fn the_sweeps_near_the_paper_hold_its_point() {
        let base = Config::default();
        for (id, at) in [
            (SWEEP_CRAB_SLIP, base.plant.slip_scale),
            (SWEEP_CRAB_UNCERTAINTY, base.plant.uncertainty),
            (SWEEP_CRAB_OUTER_RATE, f64::from(base.rates.outer_hz)),
        ] {
            let sw = SWEEPS.iter().find(|s| s.id == id).unwrap();
            assert!(sw.values.contains(&at), "{id}: {at}");
            assert_eq!(sw.quick_values, &[at], "{id}");
            assert_eq!(sw.variants, CRAB, "{id}");
        }
        for (id, at) in [
            (SWEEP_PLAN_SLIP, base.plant.slip_scale),
            (SWEEP_PLAN_UNCERTAINTY, base.plant.uncertainty),
            (SWEEP_PLAN_OUTER_RATE, f64::from(base.rates.outer_hz)),
        ] {
            let sw = SWEEPS.iter().find(|s| s.id == id).unwrap();
            assert!(sw.values.contains(&at), "{id}: {at}");
            assert_eq!(sw.variants, CRAB_AND_PLAN, "{id}");
        }
    }

    #[test]
    fn the_named_entries_exist() {
        for id in [
            SWEEP_SLIP,
            SWEEP_LOOKAHEAD,
            SWEEP_LOOKAHEAD_NOSLIP,
            SWEEP_OUTER_RATE,
            SWEEP_TORQUE_LIMIT,
            SWEEP_LOOKAHEAD_CRAB,
            SWEEP_CRAB_HOLD,
            SWEEP_CRAB_APPROACH,
            SWEEP_CRAB_SLIP,
            SWEEP_CRAB_UNCERTAINTY,
            SWEEP_CRAB_OUTER_RATE,
        ] {
            assert_eq!(SWEEPS.iter().filter(|s| s.id == id).count(), 1, "{id}");
        }
        for name in [
            EXTRA_NOMINAL,
            EXTRA_SMC_SLOW_INNER,
            EXTRA_ONREF,
            EXTRA_ONREF_CRAB,
        ] {
            assert_eq!(
                EXTRAS.iter().filter(|e| e.name == name).count(),
                1,
                "{name}"
            );
        }
        assert!(SWEEPS
            .iter()
            .any(|s| s.fixed_value(INNER_RATE_KEY).is_some()));
    }

    /// Every controller has its paper case on each scenario, except the planner's variant:
    /// without a torque limit the planner is not built, so its case would be `crab`'s.
    #[test]
    fn paper_cases_are_every_scenario_and_controller() {
        for sc in SCENARIOS {
            for v in ALL {
                let n = PAPER
                    .iter()
                    .filter(|p| p.scenario == sc && p.variant == *v)
                    .count();
                let want = usize::from(*v != V_CRAB_PLAN);
                assert_eq!(n, want, "{} {}", sc.name(), v.name);
            }
        }
        let mut names: Vec<&str> = ALL.iter().map(|v| v.name).collect();
        names.dedup();
        assert_eq!(names.len(), ALL.len(), "variant names are ids");
    }

    /// The crab variant is outer mode crab, the paper's controllers `lookahead` whatever the
    /// base's default (`PAPER_BASE`), the planner only where a variant asks for it; the
    /// torque-limit sweep has the point of the targets.
    #[test]
    fn variants_make_their_configuration() {
        let base = Config::default();
        let jobs = plan(&base, false).unwrap();
        let cfg = |id: &str| &jobs.iter().find(|j| j.id == id).unwrap().cfg;
        use msgs::config::OuterMode;
        assert_eq!(
            cfg("paper/oval/crab").controller.outer_mode,
            OuterMode::Crab
        );
        assert_eq!(base.controller.outer_mode, OuterMode::Crab, "the default");
        for id in ["paper/heart/dob", "paper/oval/smc", "extra/oval/tau50"] {
            assert_eq!(cfg(id).controller.outer_mode, OuterMode::Lookahead, "{id}");
            assert!(!cfg(id).controller.cusp.enabled, "{id}");
        }
        assert!(!cfg("torque_limit/heart/crab/20").controller.cusp.enabled);
        assert!(
            cfg("torque_limit/heart/crab_plan/20")
                .controller
                .cusp
                .enabled
        );
        assert_eq!(cfg("paper/heart/crab").controller.kind, ControllerKind::Dob);
        let t = cfg("torque_limit/heart/crab/20");
        assert_eq!(t.controller.outer_mode, OuterMode::Crab);
        assert_eq!(t.robot.torque_limit_nm, Some(TARGET_TORQUE_NM));
        assert_eq!(
            cfg("lookahead_crab/oval/crab/0.05").controller.lookahead_m,
            0.05
        );
    }
}
