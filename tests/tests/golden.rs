//! Golden results: the committed REPRODUCTION.md is what the code gives. Table 1's rows (the
//! paper's four cases and the new controller beside them) and the no-slip extra cases are
//! re-simulated here and must match the numbers printed in REPRODUCTION.md within 1e-4 m (the
//! report prints 4 decimals, so rounding is at most 5e-5 m); the oval without slip,
//! disturbance and uncertainty converges to numerically zero (< 1e-5 m); and the ordering the
//! paper claims holds: the DOB below the SMC in steady error and in torque variation, on both
//! scenarios.
//!
//! When a change to the controllers, the model or the metrics is deliberate, this test fails
//! until the report is regenerated and committed with it:
//!
//!     cargo build --release --workspace && target/release/supervisor report
//!
//! at the repository root (it rewrites REPRODUCTION.md and figures/ in about 20 s).

use report::PAPER_BASE;
use sim::metrics::Metrics;
use sim::simulate;
use stack_tests::config;
use std::path::Path;

const TOL_M: f64 = 1e-4;

/// Dotted-key overrides of the embedded configuration.
type Sets = &'static [(&'static str, &'static str)];
const REGENERATE: &str = "if the change is deliberate, regenerate the report at the repository \
    root with `cargo build --release --workspace && target/release/supervisor report` and \
    commit REPRODUCTION.md and figures/ with it";

fn reproduction() -> String {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../REPRODUCTION.md");
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The metrics of a report case: the paper's outer mode and no planner
/// (`report::PAPER_BASE`, as every case of the report starts), then `sets`.
fn metrics(sets: &[(&str, &str)]) -> Metrics {
    let mut all = PAPER_BASE.to_vec();
    all.extend_from_slice(sets);
    let cfg = config(&all);
    let rows = simulate(&cfg).unwrap_or_else(|e| panic!("{sets:?}: {e}"));
    Metrics::of(&rows, &cfg)
}

/// The cells of the markdown table row whose first cells are `first` (trimmed).
fn row<'a>(doc: &'a str, first: &[&str]) -> Vec<&'a str> {
    doc.lines()
        .filter(|l| l.starts_with('|'))
        .map(|l| {
            l.trim_matches('|')
                .split('|')
                .map(str::trim)
                .collect::<Vec<_>>()
        })
        .find(|cells| cells.len() >= first.len() && cells[..first.len()] == *first)
        .unwrap_or_else(|| panic!("REPRODUCTION.md has no table row {first:?}; {REGENERATE}"))
}

fn num(cell: &str) -> f64 {
    cell.trim_matches('*')
        .parse()
        .unwrap_or_else(|e| panic!("{cell:?} is not a number ({e})"))
}

/// "0.0852 / 0.1680" → (0.0852, 0.1680).
fn pair(cell: &str) -> (f64, f64) {
    let (a, b) = cell
        .split_once('/')
        .unwrap_or_else(|| panic!("{cell:?} is not `mean / max`"));
    (num(a.trim()), num(b.trim()))
}

fn close(what: &str, measured: f64, printed: f64) {
    assert!(
        (measured - printed).abs() <= TOL_M,
        "{what}: measured {measured} m, REPRODUCTION.md says {printed} m; {REGENERATE}"
    );
}

/// [`close`] for each (measure, measured, printed) of one case.
fn all_close(case: &str, measures: &[(&str, f64, f64)]) {
    for (measure, measured, printed) in measures {
        close(&format!("{case} {measure}"), *measured, *printed);
    }
}

/// Table 1 of §1: columns scenario, controller, paper steady, ours steady mean / max, ours
/// tracking mean / max, …
#[test]
fn table_1_matches_the_committed_report() {
    let doc = reproduction();
    let cases: [(&str, &str, Sets); 6] = [
        ("oval", "proposed (DOB)", &[]),
        ("oval", "SMC", &[("controller.kind", "smc")]),
        (
            "oval",
            "new: crab (DOB, `outer_mode = crab`)",
            &[("controller.outer_mode", "crab")],
        ),
        ("heart", "proposed (DOB)", &[]),
        ("heart", "SMC", &[("controller.kind", "smc")]),
        (
            "heart",
            "new: crab (DOB, `outer_mode = crab`)",
            &[("controller.outer_mode", "crab")],
        ),
    ];
    for (scenario, label, extra) in cases {
        let cells = row(&doc, &[scenario, label]);
        let (steady_mean, steady_max) = pair(cells[3]);
        let (tracking_mean, tracking_max) = pair(cells[4]);
        let mut sets = vec![("scenario.name", scenario)];
        sets.extend_from_slice(extra);
        let e = metrics(&sets).error;
        all_close(
            &format!("{scenario} {label}"),
            &[
                ("steady mean", e.steady_mean_m, steady_mean),
                ("steady max", e.steady_max_m, steady_max),
                ("tracking mean", e.tracking_mean_m, tracking_mean),
                ("tracking max", e.tracking_max_m, tracking_max),
            ],
        );
    }
}

/// §3's no-slip extra cases: columns scenario, case, status, steady mean, steady max, …
#[test]
fn no_slip_cases_match_the_committed_report_and_converge() {
    let doc = reproduction();
    let nominal: Sets = &[
        ("plant.slip_scale", "0"),
        ("plant.disturbance_scale", "0"),
        ("plant.uncertainty", "0"),
    ];
    let no_slip: Sets = &[("plant.slip_scale", "0")];
    let cases: [(&str, Sets, Sets); 3] = [
        ("DOB, no slip, no disturbance, no uncertainty", nominal, &[]),
        (
            "DOB, no slip (disturbance and +20 % uncertainty kept)",
            no_slip,
            &[],
        ),
        (
            "SMC, no slip (disturbance and +20 % uncertainty kept)",
            no_slip,
            &[("controller.kind", "smc")],
        ),
    ];
    for scenario in ["oval", "heart"] {
        for (label, sets, extra) in cases {
            let cells = row(&doc, &[scenario, label]);
            assert_eq!(cells[2], "finished", "{scenario} {label}");
            let mut all = vec![("scenario.name", scenario)];
            all.extend_from_slice(sets);
            all.extend_from_slice(extra);
            let e = metrics(&all).error;
            all_close(
                &format!("{scenario} {label}"),
                &[
                    ("steady mean", e.steady_mean_m, num(cells[3])),
                    ("steady max", e.steady_max_m, num(cells[4])),
                ],
            );
        }
    }
    // SPEC §4: without slip, disturbance and uncertainty the oval converges to numerically
    // zero. (The heart does not: its cusps, where the reference stops and reverses, leave
    // the look-ahead law millimetres behind; REPRODUCTION.md §3 shows it.)
    let m = metrics(&[
        ("scenario.name", "oval"),
        nominal[0],
        nominal[1],
        nominal[2],
    ]);
    assert!(
        m.error.steady_max_m < 1e-5,
        "oval without slip: steady max {} m, not numerically zero",
        m.error.steady_max_m
    );
}

/// The paper's claim, in kind: the proposed DOB has the smaller steady error and far less
/// torque variation (chattering) than the SMC, on both scenarios.
#[test]
fn dob_beats_smc_as_the_paper_claims() {
    for scenario in ["oval", "heart"] {
        let dob = metrics(&[("scenario.name", scenario)]);
        let smc = metrics(&[("scenario.name", scenario), ("controller.kind", "smc")]);
        assert!(
            dob.error.steady_mean_m < smc.error.steady_mean_m,
            "{scenario}: DOB steady mean {} m is not below SMC's {} m",
            dob.error.steady_mean_m,
            smc.error.steady_mean_m
        );
        assert!(
            dob.oscillation.torque_total_variation < smc.oscillation.torque_total_variation,
            "{scenario}: DOB torque TV {} is not below SMC's {}",
            dob.oscillation.torque_total_variation,
            smc.oscillation.torque_total_variation
        );
    }
}
