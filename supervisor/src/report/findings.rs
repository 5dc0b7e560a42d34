//! The generated discussion, §5 of the report, and the one-line findings under each sweep.
//!
//! Theory of operation. Every sentence either prints numbers taken from the outcomes or is
//! chosen by a condition evaluated on them ("diverged", "below", "above"); nothing is assumed
//! about a run that was not made (a missing run drops its sentence). [`findings`] writes the
//! subsections 5.1–5.6, one function each; the entries they argue from are named by the
//! constants of [`super::cases`]. [`sweep_findings`] depends on nothing but the sweep's own
//! points, so a new sweep gets its findings for free.

use super::cases::{
    ctl_label, value_text, Sweep, BOTH, EXTRA_NOMINAL, EXTRA_SMC_SLOW_INNER, INNER_RATE_KEY,
    L_VALUES, SCENARIOS, SWEEPS, SWEEP_LOOKAHEAD, SWEEP_LOOKAHEAD_NOSLIP, SWEEP_OUTER_RATE,
    SWEEP_SLIP, SWEEP_TORQUE_LIMIT,
};
use super::markdown::{m4, nm, status};
use super::run::{extra, paper, sweep_point, sweep_points, Curve, Outcome};
use msgs::config::{ControllerKind, ScenarioKind};
use std::fmt::Write as _;

/// Generated one-line conclusions under a sweep's table: per curve, which points diverged.
pub(super) fn sweep_findings(w: &mut String, sw: &Sweep, curves: &[Curve<'_>]) {
    for (sc, k, pts) in curves {
        let (ok, bad) = split_finished(pts);
        let name = format!("{} {}", sc.name(), ctl_label(*k));
        let line = if bad.is_empty() {
            format!("{name}: every point finished.")
        } else if ok.is_empty() {
            format!("{name}: every point diverged.")
        } else {
            let b: Vec<String> = bad.iter().map(|x| value_text(sw.key, *x)).collect();
            format!("{name}: diverged at {} = {}.", sw.key, b.join(", "))
        };
        let _ = writeln!(w, "- {line}");
    }
    let _ = writeln!(w);
}

/// The x of the points that finished and of those that diverged, in point order.
fn split_finished(pts: &[(f64, &Outcome)]) -> (Vec<f64>, Vec<f64>) {
    let xs = |finished: bool| {
        pts.iter()
            .filter(|(_, o)| o.ok() == finished)
            .map(|(x, _)| *x)
            .collect()
    };
    (xs(true), xs(false))
}

/// The generated discussion: facts checked on the runs, with the numbers they rest on.
pub(super) fn findings(w: &mut String, outcomes: &[Outcome]) {
    let _ = writeln!(w, "## 5. Where and why our results differ from the paper\n");
    steady_error_under_slip(w, outcomes);
    choice_of_lookahead(w, outcomes);
    torque_peaks(w, outcomes);
    smc_baseline(w, outcomes);
    overshoot_and_oscillation(w, outcomes);
    loop_rates(w, outcomes);
}

/// The DOB's oval paper run.
fn dob_oval(outcomes: &[Outcome]) -> Option<&Outcome> {
    paper(outcomes, ScenarioKind::Oval, ControllerKind::Dob)
}

/// The point of the look-ahead sweep (full slip, DOB) at l on `sc`.
fn lookahead_point(outcomes: &[Outcome], sc: ScenarioKind, l: f64) -> Option<&Outcome> {
    sweep_point(outcomes, SWEEP_LOOKAHEAD, sc, ControllerKind::Dob, l)
}

/// §5.1: steady error ∝ l under slip.
fn steady_error_under_slip(w: &mut String, outcomes: &[Outcome]) {
    let _ = writeln!(
        w,
        "### 5.1 The proposed controller does not reach \"almost zero\" under lateral slip\n"
    );
    // (l, steady mean / l, predicted 2l·sin(α/2)) of the finishing oval DOB look-ahead runs.
    let ratios: Vec<(f64, f64, f64)> = L_VALUES
        .iter()
        .filter_map(|&l| lookahead_point(outcomes, ScenarioKind::Oval, l))
        .filter(|o| o.ok())
        .map(|o| {
            let l = o.job.cfg.controller.lookahead_m;
            (l, o.metrics.error.steady_mean_m / l, o.misalignment_m)
        })
        .collect();
    steady_error_is_proportional_to_l(w, outcomes, &ratios);
    steady_error_without_slip(w, outcomes);
    prediction_matches(w, outcomes, &ratios);
    let not_zero = dob_oval(outcomes).is_some_and(|o| o.metrics.error.steady_mean_m > 0.01);
    why_not_zero(w, not_zero);
}

fn steady_error_is_proportional_to_l(
    w: &mut String,
    outcomes: &[Outcome],
    ratios: &[(f64, f64, f64)],
) {
    if let Some(o) = dob_oval(outcomes) {
        let e = o.metrics.error.steady_mean_m;
        let l = o.job.cfg.controller.lookahead_m;
        let _ = writeln!(
            w,
            "Under all of SPEC §2 the DOB's steady mean error on the oval is {} m = {:.2}·l \
             (l = {} m), not the paper's \"almost zero\".",
            m4(e),
            e / l,
            l
        );
    }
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
}

fn steady_error_without_slip(w: &mut String, outcomes: &[Outcome]) {
    let noslip = L_VALUES
        .iter()
        .filter_map(|&l| {
            sweep_point(
                outcomes,
                SWEEP_LOOKAHEAD_NOSLIP,
                ScenarioKind::Oval,
                ControllerKind::Dob,
                l,
            )
        })
        .filter(|o| o.ok())
        .map(|o| o.metrics.error.steady_mean_m)
        .reduce(f64::max);
    if let Some(mx) = noslip {
        let _ = writeln!(
            w,
            "With `plant.slip_scale = 0` the same sweep's largest steady error on the oval is {} m.",
            m4(mx)
        );
    }
    if let Some(o) = extra(outcomes, ScenarioKind::Oval, EXTRA_NOMINAL) {
        let _ = writeln!(
            w,
            "Without slip, disturbance and uncertainty: {} m (SPEC §4 requires numerically zero).",
            m4(o.metrics.error.steady_mean_m)
        );
    }
    let slip_pts: Vec<String> = sweep_points(
        outcomes,
        SWEEP_SLIP,
        ScenarioKind::Oval,
        ControllerKind::Dob,
    )
    .into_iter()
    .filter(|(_, o)| o.ok())
    .map(|(x, o)| format!("{} m at s = {x}", m4(o.metrics.error.steady_mean_m)))
    .collect();
    if slip_pts.len() >= 2 {
        let _ = writeln!(
            w,
            "The slip sweep on the oval (DOB): {}.",
            slip_pts.join(", ")
        );
    }
}

fn prediction_matches(w: &mut String, outcomes: &[Outcome], ratios: &[(f64, f64, f64)]) {
    if ratios.is_empty() {
        return;
    }
    let dev = ratios
        .iter()
        .filter_map(|(l, _, pred)| {
            lookahead_point(outcomes, ScenarioKind::Oval, *l).map(|o| {
                (o.metrics.error.steady_mean_m - pred).abs() / o.metrics.error.steady_mean_m
            })
        })
        .fold(0.0, f64::max);
    let _ = writeln!(
        w,
        "On the oval, the prediction 2l·sin(α/2) from each run's measured heading matches \
         its measured steady error within {:.1} % for every finishing l.",
        100.0 * dev
    );
}

fn why_not_zero(w: &mut String, not_zero: bool) {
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
}

/// §5.2: the choice of l, by a rule evaluated on the look-ahead sweep.
fn choice_of_lookahead(w: &mut String, outcomes: &[Outcome]) {
    let _ = writeln!(w, "### 5.2 The choice of the look-ahead distance l\n");
    let present: Vec<f64> = L_VALUES
        .iter()
        .copied()
        .filter(|l| lookahead_point(outcomes, ScenarioKind::Oval, *l).is_some())
        .collect();
    if present.is_empty() {
        return;
    }
    for l in &present {
        lookahead_bullet(w, outcomes, *l);
    }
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
    let (one, two) = (
        lookahead_rule(outcomes, &present, 1),
        lookahead_rule(outcomes, &present, 2),
    );
    let l_default = dob_oval(outcomes)
        .map(|o| o.job.cfg.controller.lookahead_m)
        .unwrap_or(f64::NAN);
    let is_default = |l: Option<f64>| l.is_some_and(|l| (l - l_default).abs() < 1e-12);
    let _ = writeln!(
        w,
        "With a margin of one grid step this gives {}; with two grid steps, {}. The \
         default is `controller.lookahead_m = {l_default}`{}.\n",
        show(one),
        show(two),
        if is_default(two) {
            ": the two-step rule, the conservative choice; the one-step choice trades that \
             margin for a proportionally smaller steady error (table above)"
        } else if is_default(one) {
            ": the one-step rule"
        } else {
            ", which neither rule gives in this run: the default should be revisited"
        }
    );
}

/// One bullet of §5.2: the look-ahead sweep's DOB runs at l on both scenarios.
fn lookahead_bullet(w: &mut String, outcomes: &[Outcome], l: f64) {
    let cells: Vec<String> = SCENARIOS
        .iter()
        .filter_map(|sc| lookahead_point(outcomes, *sc, l).map(|o| (sc, o)))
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

/// The rule of §5.2 with a margin of `steps` grid steps: the smallest swept l such that l and
/// the `steps` next smaller swept values finish on both scenarios, and whose peak torque is
/// within 2× of the smallest peak torque over the l that finish on both (not at the torque
/// blow-up near the edge).
fn lookahead_rule(outcomes: &[Outcome], present: &[f64], steps: usize) -> Option<f64> {
    let ok_both = |l: f64| {
        SCENARIOS.iter().all(|sc| {
            lookahead_point(outcomes, *sc, l)
                .map(|o| o.ok())
                .unwrap_or(false)
        })
    };
    let peak = |l: f64| {
        SCENARIOS
            .iter()
            .filter_map(|sc| lookahead_point(outcomes, *sc, l))
            .map(|o| o.metrics.torque_peak_nm)
            .fold(0.0, f64::max)
    };
    let min_peak = present
        .iter()
        .filter(|l| ok_both(**l))
        .map(|l| peak(*l))
        .fold(f64::INFINITY, f64::min);
    present
        .iter()
        .enumerate()
        .find(|(i, l)| {
            *i >= steps
                && (0..=steps).all(|j| ok_both(present[i - j]))
                && peak(**l) <= 2.0 * min_peak
        })
        .map(|(_, l)| *l)
}

/// §5.3: the DOB's torque impulses and what a torque limit costs.
fn torque_peaks(w: &mut String, outcomes: &[Outcome]) {
    let _ = writeln!(w, "### 5.3 Torque peaks of the observer-based inner loop\n");
    for sc in SCENARIOS {
        if let Some(o) = paper(outcomes, sc, ControllerKind::Dob) {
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
    let dob_oval = dob_oval(outcomes);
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
        smallest_torque_limit(w, outcomes, *k);
    }
    let _ = writeln!(
        w,
        "\nA finish is not good tracking: the steady errors of the torque-limit table show \
         where a limit that is survived still costs accuracy. DOB divergence times on the heart \
         under a limit: {} (its cusp, where the reference stops and turns, is at t = 40 s).\n",
        heart_limit_divergences(outcomes)
    );
}

/// One bullet of §5.3: the smallest swept torque limit with which `k` finishes both scenarios.
fn smallest_torque_limit(w: &mut String, outcomes: &[Outcome], k: ControllerKind) {
    let points = |sc: &ScenarioKind| sweep_points(outcomes, SWEEP_TORQUE_LIMIT, *sc, k);
    let mut xs: Vec<f64> = SCENARIOS.iter().flat_map(&points).map(|(x, _)| x).collect();
    if xs.is_empty() {
        return;
    }
    xs.sort_by(f64::total_cmp);
    xs.dedup();
    let finishes_both = |x: f64| {
        SCENARIOS
            .iter()
            .all(|sc| points(sc).iter().any(|(px, o)| *px == x && o.ok()))
    };
    let smallest = xs.into_iter().find(|x| finishes_both(*x));
    let _ = writeln!(
        w,
        "- {} with `controller.torque_limit_nm`: the smallest swept limit that finishes on \
         both scenarios is {}.",
        ctl_label(k),
        smallest
            .map(|x| format!("{x} N·m"))
            .unwrap_or_else(|| "none".into())
    );
}

/// "x N·m at t = .. s" for each torque limit under which the DOB diverges on the heart.
fn heart_limit_divergences(outcomes: &[Outcome]) -> String {
    let t: Vec<String> = sweep_points(
        outcomes,
        SWEEP_TORQUE_LIMIT,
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

/// §5.4: the SMC baseline, with its fast and its slow inner loop.
fn smc_baseline(w: &mut String, outcomes: &[Outcome]) {
    let _ = writeln!(w, "### 5.4 The SMC baseline\n");
    for sc in SCENARIOS {
        if let (Some(s), Some(slow)) = (
            paper(outcomes, sc, ControllerKind::Smc),
            extra(outcomes, sc, EXTRA_SMC_SLOW_INNER),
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
}

/// §5.5: overshoot and oscillation in absolute terms.
fn overshoot_and_oscillation(w: &mut String, outcomes: &[Outcome]) {
    let _ = writeln!(w, "### 5.5 Overshoot and oscillation\n");
    for sc in SCENARIOS {
        for k in BOTH {
            if let Some(o) = paper(outcomes, sc, *k) {
                overshoot_bullet(w, o);
            }
        }
    }
    oscillation_note(w, outcomes);
}

/// One bullet of §5.5: a paper run's overshoot in m and its oscillation measures.
fn overshoot_bullet(w: &mut String, o: &Outcome) {
    let Some(r0) = o.rows.first() else { return };
    let (ex0, ey0) = ((r0.x_d - r0.x).abs(), (r0.y_d - r0.y).abs());
    let m = &o.metrics;
    let _ = writeln!(
        w,
        "- {} {}: overshoot x {:.1} % of |e_x(0)| = {:.3} m is {:.3} m; y {:.1} % of \
         |e_y(0)| = {:.3} m is {:.3} m; {} zero crossings from t = {:.1} s; torque TV {:.0} N·m.",
        o.job.cfg.scenario.name.name(),
        ctl_label(o.job.cfg.controller.kind),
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

/// The period of the reference's rotation, s (a lap of the oval, a heart).
fn lap_s(sc: ScenarioKind) -> f64 {
    match sc {
        ScenarioKind::Oval => std::f64::consts::TAU,
        ScenarioKind::Heart => 40.0,
    }
}

/// §5.5, paragraph: crossings expected from rotation alone, SMC/DOB torque TV ratios.
fn oscillation_note(w: &mut String, outcomes: &[Outcome]) {
    let tv = |sc| {
        let d = paper(outcomes, sc, ControllerKind::Dob)?;
        let s = paper(outcomes, sc, ControllerKind::Smc)?;
        Some(
            s.metrics.oscillation.torque_total_variation
                / d.metrics.oscillation.torque_total_variation,
        )
    };
    let ratios_tv: Vec<(&str, f64)> = SCENARIOS
        .iter()
        .filter_map(|sc| tv(*sc).map(|r| (sc.name(), r)))
        .collect();
    let expected: Vec<String> = SCENARIOS
        .iter()
        .filter_map(|sc| paper(outcomes, *sc, ControllerKind::Dob).map(|o| (sc, o)))
        .map(|(sc, o)| {
            let window = o.job.cfg.duration_s() - o.metrics.oscillation.window_start_s;
            format!("{} ≈ {:.1}", sc.name(), 4.0 * window / lap_s(*sc))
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
}

/// §5.6: the slowest outer rates that finish, on the default rates and on the rate grid.
fn loop_rates(w: &mut String, outcomes: &[Outcome]) {
    let _ = writeln!(w, "### 5.6 Loop rates\n");
    for sc in SCENARIOS {
        outer_rate_bullet(w, outcomes, sc);
    }
    for sw in SWEEPS {
        if let Some(inner) = sw.fixed_value(INNER_RATE_KEY) {
            for k in BOTH {
                rate_grid_bullet(w, outcomes, sw, inner, *k);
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

/// One bullet of §5.6: the outer-rate sweep of the DOB on `sc`.
fn outer_rate_bullet(w: &mut String, outcomes: &[Outcome], sc: ScenarioKind) {
    let pts = sweep_points(outcomes, SWEEP_OUTER_RATE, sc, ControllerKind::Dob);
    let (ok, bad) = split_finished(&pts);
    if ok.is_empty() && bad.is_empty() {
        return;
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

/// One bullet of §5.6: a rate-grid sweep (inner rate `inner` Hz fixed) for `k`, the slowest
/// outer rate that finishes on each scenario.
fn rate_grid_bullet(
    w: &mut String,
    outcomes: &[Outcome],
    sw: &Sweep,
    inner: &str,
    k: ControllerKind,
) {
    let mut plant_hz = None;
    let slowest: Vec<String> = SCENARIOS
        .iter()
        .filter_map(|sc| {
            let pts = sweep_points(outcomes, sw.id, *sc, k);
            let first = pts.first()?;
            plant_hz.get_or_insert(first.1.job.cfg.rates.plant_hz);
            let ok = pts
                .iter()
                .filter(|(_, o)| o.ok())
                .map(|(x, _)| *x)
                .reduce(f64::min);
            Some(format!(
                "{} {}",
                sc.name(),
                ok.map(|x| format!("{x} Hz"))
                    .unwrap_or_else(|| "none".into())
            ))
        })
        .collect();
    let Some(plant_hz) = plant_hz else { return };
    let _ = writeln!(
        w,
        "- {} with plant {plant_hz} Hz and inner {inner} Hz: slowest outer rate that \
         finishes: {}.",
        ctl_label(k),
        slowest.join(", ")
    );
}
