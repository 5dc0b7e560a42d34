//! The cases and sweeps as planned: valid, unique, named entries present, variants making
//! their configuration.

use super::sweeps::{AT_TARGET_LIMIT, CRAB, CRAB_AND_PLAN, SWEEP_CRAB_APPROACH, SWEEP_CRAB_HOLD};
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
    let points = [
        base.plant.slip_scale,
        base.plant.uncertainty,
        f64::from(base.rates.outer_hz),
    ];
    // The planner's sweeps are full-report only.
    for (ids, variants, quick) in [
        (
            [
                SWEEP_CRAB_SLIP,
                SWEEP_CRAB_UNCERTAINTY,
                SWEEP_CRAB_OUTER_RATE,
            ],
            CRAB,
            true,
        ),
        (
            [
                SWEEP_PLAN_SLIP,
                SWEEP_PLAN_UNCERTAINTY,
                SWEEP_PLAN_OUTER_RATE,
            ],
            CRAB_AND_PLAN,
            false,
        ),
    ] {
        for (id, at) in ids.into_iter().zip(points) {
            let sw = SWEEPS.iter().find(|s| s.id == id).unwrap();
            assert!(sw.values.contains(&at), "{id}: {at}");
            let quick_values: &[f64] = if quick { &[at] } else { &[] };
            assert_eq!(sw.quick_values, quick_values, "{id}");
            assert_eq!(sw.variants, variants, "{id}");
        }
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
