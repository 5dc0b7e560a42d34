//! The sweeps of SPEC §6 as data ([`SWEEPS`]), the ids the discussion names them by, and their
//! jobs ([`sweep_jobs`]): one key over values, on both scenarios, for the listed variants.

use super::{
    derive, value_text, variant_sets, Group, Job, Variant, ALL, BOTH, SCENARIOS, V_CRAB,
    V_CRAB_PLAN, V_DOB,
};
use crate::ReportError;
use msgs::config::Config;

/// The new controller without and with the cusp planner.
pub(super) const CRAB_AND_PLAN: &[Variant] = &[V_CRAB, V_CRAB_PLAN];
const DOB: &[Variant] = &[V_DOB];
pub(super) const CRAB: &[Variant] = &[V_CRAB];
/// The look-ahead distances swept, m.
pub(crate) const L_VALUES: &[f64] = &[0.02, 0.03, 0.05, 0.075, 0.1, 0.15, 0.2, 0.3];
const OUTER: &[f64] = &[50.0, 100.0, 125.0, 200.0, 250.0, 500.0, 1000.0];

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
pub(super) const AT_TARGET_LIMIT: &[(&str, &str)] = &[("robot.torque_limit_nm", "20")];

/// The sweep of the slip scale.
pub(crate) const SWEEP_SLIP: &str = "slip";
/// The sweep of l under full slip.
pub(crate) const SWEEP_LOOKAHEAD: &str = "lookahead";
/// The sweep of l without slip.
pub(crate) const SWEEP_LOOKAHEAD_NOSLIP: &str = "lookahead_noslip";
/// The sweep of the outer rate with the default plant and inner rates.
pub(crate) const SWEEP_OUTER_RATE: &str = "outer_rate";
/// The sweep of the torque limit.
pub(crate) const SWEEP_TORQUE_LIMIT: &str = "torque_limit";
/// The sweep of l in outer mode crab.
pub(crate) const SWEEP_LOOKAHEAD_CRAB: &str = "lookahead_crab";
/// The position-loop gain C2 of the new controller.
pub(crate) const SWEEP_CRAB_C2: &str = "crab_c2";
/// The governor's budget share of the new controller at the target torque limit.
pub(super) const SWEEP_CRAB_HOLD: &str = "crab_hold_share";
/// The approach-error bound of the new controller at the target torque limit.
pub(super) const SWEEP_CRAB_APPROACH: &str = "crab_approach_error";
/// The slip scale near the paper's conditions, for the new controller.
pub(crate) const SWEEP_CRAB_SLIP: &str = "crab_slip";
/// The plant's model error near the paper's 20 %, for the new controller.
pub(crate) const SWEEP_CRAB_UNCERTAINTY: &str = "crab_uncertainty";
/// The outer-loop rate of the new controller.
pub(crate) const SWEEP_CRAB_OUTER_RATE: &str = "crab_outer_rate";
/// The slip scale near the paper's at the target torque limit, with and without the planner.
pub(crate) const SWEEP_PLAN_SLIP: &str = "plan_slip";
/// The model error near the paper's at the target torque limit, with and without the planner.
pub(crate) const SWEEP_PLAN_UNCERTAINTY: &str = "plan_uncertainty";
/// The outer rate at the target torque limit, with and without the planner.
pub(crate) const SWEEP_PLAN_OUTER_RATE: &str = "plan_outer_rate";
/// The torque limit of the targets, N·m (a point of [`SWEEP_TORQUE_LIMIT`]).
pub(crate) const TARGET_TORQUE_NM: f64 = 20.0;
/// The key a rate-grid sweep fixes to name its inner rate (§5.6 lists every such sweep).
pub(crate) const INNER_RATE_KEY: &str = "rates.inner_hz";

/// The sweeps of SPEC §6 (and three that explain the results: l without slip, the torque
/// limit, l of the new controller).
pub const SWEEPS: &[Sweep] = &[
    sweep(
        MOST,
        SWEEP_SLIP,
        "Slip scale (SPEC §2 slip × s)",
        ("slip scale s (1)", "plant.slip_scale"),
        &[0.0, 0.1, 0.25, 0.5, 0.75, 0.9, 1.0],
        &[0.0, 1.0],
    ),
    sweep(
        MOST,
        "uncertainty",
        "Parameter uncertainty (plant masses and inertias × (1 + u))",
        ("uncertainty u (1)", "plant.uncertainty"),
        &[-0.2, -0.1, 0.0, 0.1, 0.2],
        &[-0.2, 0.2],
    ),
    sweep(
        LOOKAHEAD_L,
        SWEEP_LOOKAHEAD,
        "Look-ahead distance l, full slip",
        LOOKAHEAD,
        L_VALUES,
        &[0.05, 0.1],
    ),
    Sweep {
        fixed: &[("plant.slip_scale", "0")],
        variants: DOB,
        ..sweep(
            LOOKAHEAD_L,
            SWEEP_LOOKAHEAD_NOSLIP,
            "Look-ahead distance l, no slip (plant.slip_scale = 0)",
            LOOKAHEAD,
            L_VALUES,
            &[0.1],
        )
    },
    Sweep {
        log_x: true,
        ..sweep(
            MOST,
            SWEEP_OUTER_RATE,
            "Outer-loop rate (plant and inner loop at 1000 Hz)",
            OUTER_RATE,
            OUTER,
            &[100.0, 250.0],
        )
    },
    Sweep {
        fixed: &[("rates.plant_hz", "2000"), (INNER_RATE_KEY, "250")],
        ..sweep(
            RATE_GRID,
            "rates_inner250",
            "Outer rate with inner 250 Hz (plant 2000 Hz)",
            OUTER_RATE,
            &[50.0, 125.0, 250.0],
            &[],
        )
    },
    Sweep {
        fixed: &[("rates.plant_hz", "2000"), (INNER_RATE_KEY, "500")],
        ..sweep(
            RATE_GRID,
            "rates_inner500",
            "Outer rate with inner 500 Hz (plant 2000 Hz)",
            OUTER_RATE,
            &[50.0, 100.0, 125.0, 250.0, 500.0],
            &[],
        )
    },
    Sweep {
        fixed: &[("rates.plant_hz", "2000"), (INNER_RATE_KEY, "1000")],
        ..sweep(
            RATE_GRID,
            "rates_inner1000",
            "Outer rate with inner 1000 Hz (plant 2000 Hz)",
            OUTER_RATE,
            &[50.0, 100.0, 125.0, 200.0, 250.0, 500.0, 1000.0],
            &[],
        )
    },
    Sweep {
        fixed: &[("rates.plant_hz", "2000"), (INNER_RATE_KEY, "2000")],
        ..sweep(
            RATE_GRID,
            "rates_inner2000",
            "Outer rate with inner 2000 Hz (plant 2000 Hz)",
            OUTER_RATE,
            &[50.0, 100.0, 125.0, 200.0, 250.0, 500.0, 1000.0, 2000.0],
            &[],
        )
    },
    sweep(
        TORQUE_LIMIT,
        SWEEP_TORQUE_LIMIT,
        "Wheel-torque limit (robot.torque_limit_nm)",
        ("torque limit (N·m)", "robot.torque_limit_nm"),
        &[5.0, 10.0, 20.0, 30.0, 50.0, 75.0, 100.0, 200.0, 500.0],
        &[20.0, 50.0],
    ),
    Sweep {
        log_x: true,
        ..sweep(
            CRAB_GAIN,
            SWEEP_LOOKAHEAD_CRAB,
            "Look-ahead distance l of the new controller (outer_mode = crab), full slip",
            LOOKAHEAD,
            L_VALUES,
            &[0.1],
        )
    },
    sweep(
        CRAB_GAIN,
        SWEEP_CRAB_C2,
        "Position-loop gain C2 of the new controller (outer_mode = crab), full slip",
        ("C2 (1/s)", "controller.dob.c2"),
        &[1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 10.0],
        &[2.0, 6.0],
    ),
    sweep(
        CRAB_LIMITED,
        SWEEP_CRAB_HOLD,
        "Governor budget of the new controller at a 20 N·m torque limit",
        ("hold_share", "controller.hold_share"),
        &[0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0],
        &[0.6],
    ),
    Sweep {
        log_x: true,
        ..sweep(
            CRAB_LIMITED,
            SWEEP_CRAB_APPROACH,
            "Approach-error bound of the new controller at a 20 N·m torque limit",
            ("approach_error_m (m)", "controller.approach_error_m"),
            &[0.1, 0.15, 0.2, 0.25, 0.3, 0.5, 1.0, 100.0],
            &[0.25],
        )
    },
    sweep(
        CRAB_NEAR,
        SWEEP_CRAB_SLIP,
        "The new controller (outer_mode = crab) near the paper's slip (SPEC §2 slip × s)",
        ("slip scale s (1)", "plant.slip_scale"),
        &[0.8, 0.9, 0.95, 1.0, 1.05, 1.1, 1.2],
        &[1.0],
    ),
    sweep(
        CRAB_NEAR,
        SWEEP_CRAB_UNCERTAINTY,
        "The new controller (outer_mode = crab) near the paper's 20 % model error",
        ("uncertainty u (1)", "plant.uncertainty"),
        &[0.1, 0.15, 0.19, 0.2, 0.21, 0.25, 0.3],
        &[0.2],
    ),
    Sweep {
        log_x: true,
        ..sweep(
            CRAB_NEAR,
            SWEEP_CRAB_OUTER_RATE,
            "The new controller's (outer_mode = crab) outer-loop rate (plant and inner loop at 1000 Hz)",
            OUTER_RATE,
            &[125.0, 200.0, 250.0, 500.0, 1000.0],
            &[250.0],
        )
    },
    sweep(
        PLAN_NEAR,
        SWEEP_PLAN_SLIP,
        "The new controller at a 20 N·m torque limit, with and without the cusp planner, near the paper's slip (SPEC §2 slip × s)",
        ("slip scale s (1)", "plant.slip_scale"),
        &[0.8, 0.9, 0.95, 1.0, 1.05, 1.1, 1.2],
        &[],
    ),
    sweep(
        PLAN_NEAR,
        SWEEP_PLAN_UNCERTAINTY,
        "The new controller at a 20 N·m torque limit, with and without the cusp planner, near the paper's 20 % model error",
        ("uncertainty u (1)", "plant.uncertainty"),
        &[0.1, 0.15, 0.19, 0.2, 0.21, 0.25, 0.3],
        &[],
    ),
    Sweep {
        log_x: true,
        ..sweep(
            PLAN_NEAR,
            SWEEP_PLAN_OUTER_RATE,
            "The new controller at a 20 N·m torque limit, with and without the cusp planner: outer-loop rate (plant and inner loop at 1000 Hz)",
            OUTER_RATE,
            &[125.0, 200.0, 250.0, 500.0, 1000.0],
            &[],
        )
    },
];

/// The axis label and key of the look-ahead sweeps.
const LOOKAHEAD: (&str, &str) = ("look-ahead l (m)", "controller.lookahead_m");
/// The axis label and key of the outer-rate sweeps.
const OUTER_RATE: (&str, &str) = ("outer rate (Hz)", "rates.outer_hz");

/// What most sweeps are: nothing fixed, both paper controllers, linear x, steady mean and peak
/// torque. The bases below start from it; [`sweep`] fills in what is swept.
const MOST: Sweep = Sweep {
    id: "",
    title: "",
    param: "",
    key: "",
    values: &[],
    quick_values: &[],
    fixed: &[],
    variants: BOTH,
    log_x: false,
    full_only: false,
    lookahead_rows: false,
    rows: STEADY_AND_PEAK,
    panels: STEADY_AND_PEAK,
};
/// A sweep of the look-ahead l of the paper's controllers: log x, the `lookahead` rows.
const LOOKAHEAD_L: Sweep = Sweep {
    log_x: true,
    lookahead_rows: true,
    ..MOST
};
/// §5.6's grid: the outer rate at the plant and inner rates it fixes; not in `--quick`.
const RATE_GRID: Sweep = Sweep {
    log_x: true,
    full_only: true,
    ..MOST
};
/// The torque limit, for every variant.
const TORQUE_LIMIT: Sweep = Sweep {
    variants: ALL,
    log_x: true,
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
    ..MOST
};
/// One of the new controller's gains: `crab` only, the tracking rows.
const CRAB_GAIN: Sweep = Sweep {
    variants: CRAB,
    rows: TRACKING_ROWS,
    panels: &[
        Measure::SteadyMean,
        Measure::TrackingMax,
        Measure::PeakTorque,
    ],
    ..MOST
};
/// One of the new controller's torque-limit keys, at the target torque limit.
const CRAB_LIMITED: Sweep = Sweep {
    fixed: AT_TARGET_LIMIT,
    variants: CRAB,
    rows: LIMITED_ROWS,
    panels: LIMITED_PANELS,
    ..MOST
};
/// The new controller near the paper's conditions: `crab` only, the tracking rows; `quick` is
/// its one point (the base configuration's, which the targets table checks).
const CRAB_NEAR: Sweep = Sweep {
    variants: CRAB,
    rows: TRACKING_ROWS,
    panels: &[Measure::SteadyMean, Measure::TrackingMax, Measure::CuspMax],
    ..MOST
};
/// The new controller with and without the cusp planner at the target torque limit near the
/// paper's conditions, with the limited rows; not in `--quick`.
const PLAN_NEAR: Sweep = Sweep {
    fixed: AT_TARGET_LIMIT,
    variants: CRAB_AND_PLAN,
    full_only: true,
    rows: LIMITED_ROWS,
    panels: &[Measure::CuspMax, Measure::TrackingMax, Measure::Saturated],
    ..MOST
};

/// `base` sweeping `key` (axis label `param`) over `values` (`quick`: in `--quick` mode).
const fn sweep(
    base: Sweep,
    id: &'static str,
    title: &'static str,
    (param, key): (&'static str, &'static str),
    values: &'static [f64],
    quick: &'static [f64],
) -> Sweep {
    Sweep {
        id,
        title,
        param,
        key,
        values,
        quick_values: quick,
        ..base
    }
}

impl Sweep {
    /// The value this sweep fixes for `key`, if it fixes it.
    pub(crate) fn fixed_value(&self, key: &str) -> Option<&'static str> {
        self.fixed.iter().find(|(k, _)| *k == key).map(|(_, v)| *v)
    }
}

pub(super) fn sweep_jobs(base: &Config, sw: &Sweep, quick: bool) -> Result<Vec<Job>, ReportError> {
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
