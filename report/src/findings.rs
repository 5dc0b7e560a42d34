//! The generated discussion, §5 of the report, and the one-line findings under each sweep.
//!
//! Theory of operation. Every sentence either prints numbers taken from the outcomes or is
//! chosen by a condition evaluated on them ("diverged", "below", "above", "met"); nothing is
//! assumed about a run that was not made (a missing run drops its sentence or its row).
//! [`findings`] writes the subsections 5.1–5.7, one function each; the entries they argue from
//! are named by the constants of [`super::cases`]. [`sweep_findings`] depends on nothing but
//! the sweep's own points, so a new sweep gets its findings for free.

use super::cases::{
    value_text, Sweep, Variant, ALL, BOTH, EXTRA_NOMINAL, EXTRA_ONREF, EXTRA_ONREF_CRAB,
    EXTRA_SMC_SLOW_INNER, INNER_RATE_KEY, L_VALUES, PAPER, SCENARIOS, SWEEPS, SWEEP_CRAB_C2,
    SWEEP_CRAB_OUTER_RATE, SWEEP_CRAB_SLIP, SWEEP_CRAB_UNCERTAINTY, SWEEP_LOOKAHEAD,
    SWEEP_LOOKAHEAD_CRAB, SWEEP_LOOKAHEAD_NOSLIP, SWEEP_OUTER_RATE, SWEEP_PLAN_OUTER_RATE,
    SWEEP_PLAN_SLIP, SWEEP_PLAN_UNCERTAINTY, SWEEP_SLIP, SWEEP_TORQUE_LIMIT, TARGET_TORQUE_NM,
    V_CRAB, V_CRAB_PLAN, V_DOB, V_SMC,
};
use super::format::{m4, nm, status, Figures};
use super::manoeuvre;
use super::orbit;
use super::run::{extra, paper, sweep_point, sweep_points, Curve, Outcome};
use super::ReportError;
use msgs::config::ScenarioKind;
use outer_loop::Trajectory;
use sim::metrics::CUSP_MARGIN_S;
use sim::plots::{self, Figure, Panel, Series};
use sim::trace::TraceRow;
use std::fmt::Write as _;

/// Generated one-line conclusions under a sweep's table: per curve, which points diverged and
/// when.
pub(super) fn sweep_findings(w: &mut String, sw: &Sweep, curves: &[Curve<'_>]) {
    for (sc, v, pts) in curves {
        let (ok, _) = split_finished(pts);
        let name = format!("{} {}", sc.name(), v.label);
        let bad: Vec<String> = pts
            .iter()
            .filter_map(|(x, o)| {
                o.diverged_t
                    .map(|t| format!("{} (at t = {t:.2} s)", value_text(sw.key, *x)))
            })
            .collect();
        let line = if bad.is_empty() {
            format!("{name}: every point finished.")
        } else if ok.is_empty() {
            format!(
                "{name}: every point diverged: {} = {}.",
                sw.key,
                bad.join(", ")
            )
        } else {
            format!("{name}: diverged at {} = {}.", sw.key, bad.join(", "))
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
pub(super) fn findings(
    w: &mut String,
    outcomes: &[Outcome],
    figs: &mut Figures,
    quick: bool,
) -> Result<(), ReportError> {
    let _ = writeln!(w, "## 5. Where and why our results differ from the paper\n");
    steady_error_under_slip(w, outcomes);
    choice_of_lookahead(w, outcomes);
    torque_peaks(w, outcomes);
    smc_baseline(w, outcomes);
    overshoot_and_oscillation(w, outcomes);
    loop_rates(w, outcomes);
    new_controller(w, outcomes, figs, quick)
}

/// The DOB's oval paper run.
fn dob_oval(outcomes: &[Outcome]) -> Option<&Outcome> {
    paper(outcomes, ScenarioKind::Oval, &V_DOB)
}

/// The point of the look-ahead sweep (full slip, DOB) at l on `sc`.
fn lookahead_point(outcomes: &[Outcome], sc: ScenarioKind, l: f64) -> Option<&Outcome> {
    sweep_point(outcomes, SWEEP_LOOKAHEAD, sc, &V_DOB, l)
}

/// The heart's cusps within its paper run and the largest |ẋ_D| at them, m/s.
fn heart_cusps(outcomes: &[Outcome]) -> Option<(Vec<f64>, f64)> {
    let o = paper(outcomes, ScenarioKind::Heart, &V_DOB)?;
    let traj = &Trajectory::heart();
    let cusps = traj.cusps(o.job.cfg.duration_s());
    let v = cusps
        .iter()
        .map(|c| {
            let v = traj.sample(*c).v;
            v[0].hypot(v[1])
        })
        .fold(0.0, f64::max);
    Some((cusps, v))
}

/// "t = 0, 20, 40 s".
fn times(ts: &[f64]) -> String {
    let t: Vec<String> = ts.iter().map(|t| format!("{t}")).collect();
    format!("t = {} s", t.join(", "))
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
    why_not_zero(w, outcomes, not_zero);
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
                &V_DOB,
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
    let slip_pts: Vec<String> = sweep_points(outcomes, SWEEP_SLIP, ScenarioKind::Oval, &V_DOB)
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

fn why_not_zero(w: &mut String, outcomes: &[Outcome], not_zero: bool) {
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
         just compensate the sideways slip, and the heart's speed falls to zero at its cusps{}, \
         where any controller is pushed off by η̇ (the heart's error and torque peaks in the \
         figures sit there).\n",
        match heart_cusps(outcomes) {
            Some((c, v)) => format!(
                " ({}; |ẋ_D| ≤ {v:.1e} m/s there; the upper point at the start and end of each \
                 lap and the lower point half a lap later are both cusps — the lower point is \
                 not a rounded tip: the reference stops there and leaves in the opposite \
                 direction)",
                times(&c)
            ),
            None => String::new(),
        }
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
    let crab = paper(outcomes, ScenarioKind::Oval, &V_CRAB);
    if let (Some(c), Some(d)) = (crab, dob_oval(outcomes)) {
        let (ec, ed) = (c.metrics.error.steady_mean_m, d.metrics.error.steady_mean_m);
        if c.ok() && ec < ed {
            let _ = writeln!(
                w,
                "The new outer mode `crab` (SPEC §4, beyond the paper; §5.7) advances D' along \
                 the direction rotated by the estimated crab angle, so that M rather than P sits \
                 on the reference: on the oval its steady mean error is {:.1} mm against {:.1} mm \
                 (the misalignment above removed, {:.0}× smaller).\n",
                1e3 * ec,
                1e3 * ed,
                ed / ec
            );
        }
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
        if let Some(o) = paper(outcomes, sc, &V_DOB) {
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
    for v in ALL {
        smallest_torque_limit(w, outcomes, v);
    }
    let _ = writeln!(
        w,
        "\nA finish is not good tracking: the steady errors of the torque-limit table show \
         where a limit that is survived still costs accuracy. Divergence times on the heart \
         under a limit{}:",
        match heart_cusps(outcomes) {
            Some((c, _)) => format!(
                " (its cusps, where the reference stops and leaves in the opposite direction, \
                 are at {})",
                times(&c)
            ),
            None => String::new(),
        }
    );
    for v in ALL {
        let _ = writeln!(
            w,
            "- {}: {}.",
            v.label,
            heart_limit_divergences(outcomes, v)
        );
    }
    let _ = writeln!(w);
}

/// One bullet of §5.3: the smallest swept torque limit with which `v` finishes both scenarios.
fn smallest_torque_limit(w: &mut String, outcomes: &[Outcome], v: &Variant) {
    let points = |sc: &ScenarioKind| sweep_points(outcomes, SWEEP_TORQUE_LIMIT, *sc, v);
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
        "- {} with `robot.torque_limit_nm`: the smallest swept limit that finishes on \
         both scenarios is {}.",
        v.label,
        smallest
            .map(|x| format!("{x} N·m"))
            .unwrap_or_else(|| "none".into())
    );
}

/// Where a divergence at `t` sits among the reference's cusps: in the initial approach (before
/// the first cusp after the start) or how long after the last cusp before it.
fn phase(cusps: &[f64], t: f64) -> String {
    let later: Vec<f64> = cusps.iter().copied().filter(|c| *c > 0.0).collect();
    match later.iter().rev().find(|c| **c <= t) {
        Some(c) => format!("{:.2} s after the cusp at t = {c} s", t - c),
        None => match later.first() {
            Some(first) => format!(
                "in the initial approach, before the first cusp after the start (t = {first} s)"
            ),
            None => "no cusp".into(),
        },
    }
}

/// "x N·m at t = .. s (phase)" for each torque limit under which `v` diverges on the heart.
fn heart_limit_divergences(outcomes: &[Outcome], v: &Variant) -> String {
    let cusps = heart_cusps(outcomes).map(|c| c.0).unwrap_or_default();
    let t: Vec<String> = sweep_points(outcomes, SWEEP_TORQUE_LIMIT, ScenarioKind::Heart, v)
        .iter()
        .filter_map(|(x, o)| {
            o.diverged_t
                .map(|t| format!("{x} N·m at t = {t:.2} s ({})", phase(&cusps, t)))
        })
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
            paper(outcomes, sc, &V_SMC),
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
    for p in PAPER {
        if let Some(o) = paper(outcomes, p.scenario, &p.variant) {
            overshoot_bullet(w, o);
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
        "- {}: overshoot x {:.1} % of |e_x(0)| = {:.3} m is {:.3} m; y {:.1} % of \
         |e_y(0)| = {:.3} m is {:.3} m; {} zero crossings from t = {:.1} s; torque TV {:.0} N·m.",
        o.job.label,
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
        let d = paper(outcomes, sc, &V_DOB)?;
        let s = paper(outcomes, sc, &V_SMC)?;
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
        .filter_map(|sc| paper(outcomes, *sc, &V_DOB).map(|o| (sc, o)))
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
            for v in BOTH {
                rate_grid_bullet(w, outcomes, sw, inner, v);
            }
        }
    }
    let _ = writeln!(
        w,
        "\nThe paper's gains are continuous-time. An earlier version of this report integrated \
         the observers' `ż` exactly but kept L on the sampled e, which leaves the \
         estimation-error pole at 1 − L2·Δt: the outer loop then needed about 150–200 Hz and \
         diverged at 100 Hz and below, and the boundary was blamed on the loop delay. With the \
         discrete gain K the pole is e^{{−L2·Δt}} ∈ (0, 1) at every rate: the observers' \
         stability no longer depends on the loop rate. The rates still change the result, \
         through the loop delay and the v_d held between outer steps; what the sweeps show:"
    );
    rate_effect(w, outcomes);
}

/// §5.6, closing bullets: which swept DOB outer rates diverge (every rate-grid sweep
/// included), and how the steady error and the peak torque of the default-rates sweep change
/// from its fastest to its slowest finishing rate.
fn rate_effect(w: &mut String, outcomes: &[Outcome]) {
    let mut all = 0;
    let mut diverged = Vec::new();
    for sw in SWEEPS.iter().filter(|s| s.key == "rates.outer_hz") {
        for sc in SCENARIOS {
            for (x, o) in sweep_points(outcomes, sw.id, sc, &V_DOB) {
                all += 1;
                if !o.ok() {
                    diverged.push(format!("{} {} at {x} Hz", sw.id, sc.name()));
                }
            }
        }
    }
    if all == 0 {
        return;
    }
    let _ = writeln!(
        w,
        "\n- DOB: {} of {all} swept outer-rate points diverge{}.",
        diverged.len(),
        if diverged.is_empty() {
            ": no rate boundary is left within the swept range, down to its slowest rate"
                .to_string()
        } else {
            format!(" ({})", diverged.join(", "))
        }
    );
    for sc in SCENARIOS {
        let pts: Vec<(f64, &Outcome)> = sweep_points(outcomes, SWEEP_OUTER_RATE, sc, &V_DOB)
            .into_iter()
            .filter(|(_, o)| o.ok())
            .collect();
        let (Some(slow), Some(fast)) = (
            pts.iter().min_by(|a, b| a.0.total_cmp(&b.0)),
            pts.iter().max_by(|a, b| a.0.total_cmp(&b.0)),
        ) else {
            continue;
        };
        if slow.0 == fast.0 {
            continue;
        }
        let _ = writeln!(
            w,
            "- {} DOB, outer {} Hz → {} Hz: steady mean {} m → {} m, peak torque {} N·m → {} N·m.",
            sc.name(),
            fast.0,
            slow.0,
            m4(fast.1.metrics.error.steady_mean_m),
            m4(slow.1.metrics.error.steady_mean_m),
            nm(fast.1.metrics.torque_peak_nm),
            nm(slow.1.metrics.torque_peak_nm),
        );
    }
    let _ = writeln!(w);
}

/// One bullet of §5.6: the outer-rate sweep of the DOB on `sc`.
fn outer_rate_bullet(w: &mut String, outcomes: &[Outcome], sc: ScenarioKind) {
    let pts = sweep_points(outcomes, SWEEP_OUTER_RATE, sc, &V_DOB);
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

/// One bullet of §5.6: a rate-grid sweep (inner rate `inner` Hz fixed) for `v`, the slowest
/// outer rate that finishes on each scenario.
fn rate_grid_bullet(w: &mut String, outcomes: &[Outcome], sw: &Sweep, inner: &str, v: &Variant) {
    let mut plant_hz = None;
    let slowest: Vec<String> = SCENARIOS
        .iter()
        .filter_map(|sc| {
            let pts = sweep_points(outcomes, sw.id, *sc, v);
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
        v.label,
        slowest.join(", ")
    );
}

/// §5.7: the new controller beside the paper's, against the targets; the smallest
/// torque limits; why the heart is lost at the target limit; its look-ahead sweep.
fn new_controller(
    w: &mut String,
    outcomes: &[Outcome],
    figs: &mut Figures,
    quick: bool,
) -> Result<(), ReportError> {
    let _ = writeln!(
        w,
        "### 5.7 The new controller: outer mode `crab` (beyond the paper)\n"
    );
    crab_beside_lookahead(w, outcomes);
    let _ = writeln!(
        w,
        "\nOn the oval the lateral slip η̇ = sin t is as fast as the path (1 m/s) at t = π/2 + kπ, \
         where M must move straight sideways (α = ±90°). There the two crab angles that let M \
         follow D (sin α = η̇/|ẋ_D|) meet: staying in forward drive turns α back with a kink, a \
         step of 2 rad/s in the heading's rate that a torque limit cannot follow; `crab` carries \
         α on and reverses its drive direction (`controller.crab.flip_angle_rad`), so the robot \
         drives backwards for half of each lap. The `torque_limit` sweep shows what that buys \
         under a limit. On the heart the reference is faster than the slip except near its \
         cusps, and the recovery after each cusp is sensitive to every parameter (see the \
         tracking max along the C2 and look-ahead sweeps below): the heart's tracking max is a \
         property of a chaotic transient, not a smooth function of the gains.\n"
    );
    targets_table(w, outcomes);
    smallest_limits_table(w, outcomes);
    heart_under_the_target_limit(w, outcomes);
    cusp_orbit_budget(w, outcomes, figs, quick)?;
    cusp_planner(w, outcomes);
    crab_lookahead_sweep(w, outcomes);
    crab_c2_sweep(w, outcomes);
    crab_near_the_paper(w, outcomes);
    Ok(())
}

/// §5.7: the cusp planner (`outer_loop::cusp`) at the target limit beside `crab` alone, per
/// cusp, and along the sweeps near the paper's point.
fn cusp_planner(w: &mut String, outcomes: &[Outcome]) {
    let at = |v: &Variant| {
        sweep_point(
            outcomes,
            SWEEP_TORQUE_LIMIT,
            ScenarioKind::Heart,
            v,
            TARGET_TORQUE_NM,
        )
    };
    let (Some(crab), Some(plan)) = (at(&V_CRAB), at(&V_CRAB_PLAN)) else {
        return;
    };
    let p = &plan.job.cfg.controller.cusp;
    let _ = writeln!(
        w,
        "The cusp planner (`controller.cusp.enabled = true`, `outer_loop/src/cusp.rs`): an \
         online controller that makes the plan the manoeuvres above show is needed, from what \
         the position loop knows. Where the reference ahead (known: the trajectory is given) \
         slows below {on} m/s within the horizon of {h} s, and M is within {enter} m of D, it \
         takes over from the law; at every outer step it plans M's forward speed and yaw rate \
         over the horizon ({seg} linear segments) from the measured pose, with the slip measured \
         so far from the poses and the wheel speeds (low-passed over {f} s) and extrapolated along \
         its measured rate and curvature, fading over {pr} s: the slip ahead is not known, and \
         replanning at every step is what follows it. The cost is |D − M| along the horizon, \
         heavily its excess over {rad} m, the excess of the nominal torque (2) over {share} of \
         the limit, the wheel speeds, the changes between knots and |D − M| at the end; \
         {it} Levenberg–Marquardt iterations per step, warm-started from the last plan. It \
         hands back to the law (whose state has been stepped all along, its drive direction set \
         to the robot's) once the reference is faster than {off} m/s over the whole horizon and \
         M is within {exit} m of D (or farther than {rel} m: a plan that fails to catch up hands \
         over to the law's approach), and whenever M is farther than {abort} m. Without a torque limit it is not \
         built (the unlimited law holds the cusps within {free:.2} m by itself, above), and on \
         the oval it never takes over.\n",
        on = p.on_speed_mps,
        h = p.horizon_s,
        enter = p.enter_radius_m,
        seg = outer_loop::cusp::SEGMENTS,
        f = p.filter_s,
        pr = p.predict_s,
        rad = p.radius_m,
        share = p.torque_share,
        it = p.iterations,
        off = p.off_speed_mps,
        exit = p.exit_radius_m,
        rel = p.release_radius_m,
        abort = p.abort_radius_m,
        free = paper(outcomes, ScenarioKind::Heart, &V_CRAB)
            .and_then(|o| o.metrics.error.cusp_max_m)
            .unwrap_or(f64::NAN),
    );
    let per = |o: &Outcome, c: f64| {
        o.cusps
            .error_max_per_cusp_m
            .iter()
            .find(|(t, _)| (t - c).abs() < 1e-9)
            .map(|(_, e)| format!("{e:.3}"))
            .unwrap_or_else(|| "—".into())
    };
    let mut rows = Vec::new();
    for (c, _) in &crab.cusps.error_max_per_cusp_m {
        rows.push(format!("| {c} | {} | {} |", per(crab, *c), per(plan, *c)));
    }
    let cell = |o: &Outcome| match (o.diverged_t, o.metrics.error.cusp_max_m) {
        (Some(t), _) => format!("diverged at t = {t:.2} s"),
        (None, Some(e)) => format!(
            "finished, max {e:.3} m ({:.2}× the aim), saturated fraction {:.3}",
            e / AIM_CUSP_M,
            o.metrics.torque_saturated_fraction
        ),
        (None, None) => "finished".into(),
    };
    let _ = writeln!(
        w,
        "The heart at {TARGET_TORQUE_NM} N·m (`{}` and `{}`): `crab` alone {}; with the planner \
         {}. Max error within ±{CUSP_MARGIN_S} s of each cusp after the start (m):\n\n\
         | cusp t (s) | `crab` | `crab` + cusp planner |\n|---|---|---|\n{}\n",
        crab.job.id,
        plan.job.id,
        cell(crab),
        cell(plan),
        rows.join("\n")
    );
    // Along the sweeps near the paper's point: how often each meets the aim.
    let mut lines = Vec::new();
    let mut misses: Vec<f64> = Vec::new();
    let mut crab_all: Vec<f64> = Vec::new();
    for (id, name) in [
        (SWEEP_PLAN_SLIP, "slip scale"),
        (SWEEP_PLAN_UNCERTAINTY, "model error"),
        (SWEEP_PLAN_OUTER_RATE, "outer rate"),
    ] {
        let count = |v: &Variant| {
            let pts = sweep_points(outcomes, id, ScenarioKind::Heart, v);
            let ok: Vec<String> = pts
                .iter()
                .filter(|(_, o)| {
                    o.ok() && o.metrics.error.cusp_max_m.is_some_and(|e| e <= AIM_CUSP_M)
                })
                .map(|(x, _)| format!("{x}"))
                .collect();
            let div = pts.iter().filter(|(_, o)| !o.ok()).count();
            (ok, pts.len(), div)
        };
        let ((a, n, da), (b, m, db)) = (count(&V_CRAB), count(&V_CRAB_PLAN));
        if n == 0 && m == 0 {
            continue;
        }
        let cusp_of = |v: &Variant| -> Vec<f64> {
            sweep_points(outcomes, id, ScenarioKind::Heart, v)
                .iter()
                .filter(|(_, o)| o.ok())
                .filter_map(|(_, o)| o.metrics.error.cusp_max_m)
                .collect()
        };
        misses.extend(
            cusp_of(&V_CRAB_PLAN)
                .into_iter()
                .filter(|e| *e > AIM_CUSP_M),
        );
        crab_all.extend(cusp_of(&V_CRAB));
        let diverged = |d: usize| match d {
            0 => "none diverged".to_string(),
            d => format!("{d} diverged"),
        };
        lines.push(format!(
            "- {name} (`{id}`): the aim met at {} of {n} values by `crab` ({}), at {} of {m} with \
             the planner ({}; met at {}).",
            a.len(),
            diverged(da),
            b.len(),
            diverged(db),
            list_or_none(&b),
        ));
    }
    if !lines.is_empty() {
        let _ = writeln!(
            w,
            "Near the paper's point, at {TARGET_TORQUE_NM} N·m (the sweeps `{SWEEP_PLAN_SLIP}`, \
             `{SWEEP_PLAN_UNCERTAINTY}` and `{SWEEP_PLAN_OUTER_RATE}`, §4), the aim of \
             {AIM_CUSP_M} m at the cusps:\n\n{}\n\n{}\n",
            lines.join("\n"),
            range_text(&misses, &crab_all),
        );
    }
}

/// The sentence on the planner's misses along the near sweeps beside `crab`'s range there.
fn range_text(misses: &[f64], crab: &[f64]) -> String {
    let span = |v: &[f64]| {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        format!("{lo:.2} to {hi:.2} m")
    };
    let crab_text = if crab.is_empty() {
        String::new()
    } else {
        format!(" (`crab` alone, at the same points: {})", span(crab))
    };
    if misses.is_empty() {
        format!("The planner met the aim at every point that finished{crab_text}.")
    } else {
        format!(
            "Where the planner misses the aim its max error near the cusps is {}{crab_text}: \
             the result at a cusp is the outcome of a nonconvex search on a prediction of the \
             slip, not a margin.",
            span(misses)
        )
    }
}

/// §5.7, first paragraph: the crab runs beside the `lookahead` ones, without a limit.
fn crab_beside_lookahead(w: &mut String, outcomes: &[Outcome]) {
    for sc in SCENARIOS {
        let (Some(c), Some(d)) = (paper(outcomes, sc, &V_CRAB), paper(outcomes, sc, &V_DOB)) else {
            continue;
        };
        let (ec, ed) = (&c.metrics.error, &d.metrics.error);
        let _ = writeln!(
            w,
            "- {}, no torque limit: crab steady mean / max {:.1} / {:.1} mm, tracking mean / \
             max {:.1} / {:.1} mm ({}); `lookahead` {:.1} / {:.1} mm and {:.1} / {:.1} mm ({}).",
            sc.name(),
            1e3 * ec.steady_mean_m,
            1e3 * ec.steady_max_m,
            1e3 * ec.tracking_mean_m,
            1e3 * ec.tracking_max_m,
            status(c),
            1e3 * ed.steady_mean_m,
            1e3 * ed.steady_max_m,
            1e3 * ed.tracking_mean_m,
            1e3 * ed.tracking_max_m,
            status(d),
        );
    }
    let _ = writeln!(w);
}

/// The first time after which |D − M| stays ≤ `band` to the end of `rows`, if the last sample
/// is inside.
fn settling_time(rows: &[TraceRow], band: f64) -> Option<f64> {
    match rows.iter().rposition(|r| r.error_m() > band) {
        None => rows.first().map(|r| r.t),
        Some(i) => rows.get(i + 1).map(|r| r.t),
    }
}

/// One row of the targets table: the measured text and whether the target is met.
struct Check {
    case: String,
    target: String,
    run: String,
    measured: String,
    met: bool,
}

/// `value(o) ≤ limit_mm` on a run that must have finished.
fn at_most(
    case: &str,
    target: &str,
    o: Option<&Outcome>,
    limit_mm: f64,
    value: impl Fn(&Outcome) -> Option<f64>,
) -> Option<Check> {
    let o = o?;
    let (measured, met) = match o.diverged_t {
        Some(t) => (format!("diverged at t = {t:.2} s"), false),
        None => {
            let v = 1e3 * value(o)?;
            (
                format!("{v:.1} mm ({:.2}× the bound)", v / limit_mm),
                v <= limit_mm,
            )
        }
    };
    Some(Check {
        case: case.into(),
        target: format!("{target} ≤ {limit_mm} mm"),
        run: o.job.id.clone(),
        measured,
        met,
    })
}

/// The targets without a torque limit, mm: oval steady mean and max, heart tracking mean
/// and max (and the oval settles within the 2 cm band).
const OVAL_STEADY_MEAN_MM: f64 = 5.0;
const OVAL_STEADY_MAX_MM: f64 = 10.0;
const HEART_TRACKING_MEAN_MM: f64 = 5.0;
const HEART_TRACKING_MAX_MM: f64 = 20.0;

/// The four targets under the target torque limit, on the torque-limit sweep's oval and
/// heart points of one controller; `limited` names the case ("torque limit 20 N·m", …).
fn limited_checks(limited: &str, oval: Option<&Outcome>, heart: Option<&Outcome>) -> Vec<Check> {
    let mut rows = Vec::new();
    rows.extend(at_most(
        &format!("oval, {limited}"),
        "steady mean",
        oval,
        8.0,
        |o| Some(o.metrics.error.steady_mean_m),
    ));
    rows.extend(at_most(
        &format!("oval, {limited}"),
        "steady max",
        oval,
        30.0,
        |o| Some(o.metrics.error.steady_max_m),
    ));
    rows.extend(heart.map(|o| Check {
        case: format!("heart, {limited}"),
        target: format!("finishes its {} s", o.job.cfg.duration_s()),
        run: o.job.id.clone(),
        measured: status(o).replace("**", ""),
        met: o.ok(),
    }));
    rows.extend(at_most(
        &format!("heart, {limited}"),
        &format!("max error within ±{CUSP_MARGIN_S} s of the cusps"),
        heart,
        1000.0 * AIM_CUSP_M,
        |o| o.metrics.error.cusp_max_m,
    ));
    rows
}

/// A met/not-met table of `rows`.
fn checks_table(w: &mut String, rows: &[Check]) {
    let _ = writeln!(w, "| case | target | run | measured | met |");
    let _ = writeln!(w, "|---|---|---|---|---|");
    for c in rows {
        let _ = writeln!(
            w,
            "| {} | {} | `{}` | {} | {} |",
            c.case,
            c.target,
            c.run,
            c.measured,
            if c.met { "met" } else { "**not met**" }
        );
    }
}

/// §5.7, the targets of the issue as a met/not-met table.
fn targets_table(w: &mut String, outcomes: &[Outcome]) {
    let oval = paper(outcomes, ScenarioKind::Oval, &V_CRAB);
    let heart = paper(outcomes, ScenarioKind::Heart, &V_CRAB);
    let lim = |sc| sweep_point(outcomes, SWEEP_TORQUE_LIMIT, sc, &V_CRAB, TARGET_TORQUE_NM);
    let (oval_l, heart_l) = (lim(ScenarioKind::Oval), lim(ScenarioKind::Heart));
    let free = "no torque limit";
    let limited = format!("torque limit {TARGET_TORQUE_NM} N·m");
    let band = 0.02;
    let mut rows: Vec<Check> = Vec::new();
    let mut push = |c: Option<Check>| rows.extend(c);
    push(at_most(
        &format!("oval, {free}"),
        "steady mean",
        oval,
        OVAL_STEADY_MEAN_MM,
        |o| Some(o.metrics.error.steady_mean_m),
    ));
    push(at_most(
        &format!("oval, {free}"),
        "steady max",
        oval,
        OVAL_STEADY_MAX_MM,
        |o| Some(o.metrics.error.steady_max_m),
    ));
    push(oval.map(|o| {
        let t = if o.ok() {
            settling_time(&o.rows, band)
        } else {
            None
        };
        Check {
            case: format!("oval, {free}"),
            target: format!("settles within the {} cm band", 100.0 * band),
            run: o.job.id.clone(),
            measured: match (o.diverged_t, t) {
                (Some(d), _) => format!("diverged at t = {d:.2} s"),
                (None, Some(t)) => format!("from t = {t:.2} s"),
                (None, None) => {
                    let last = o
                        .rows
                        .iter()
                        .rev()
                        .take_while(|r| r.t >= 0.5 * o.job.cfg.duration_s());
                    let over = last.filter(|r| r.error_m() > band).count();
                    format!("never ({over} ticks of the last half outside)")
                }
            },
            met: t.is_some(),
        }
    }));
    push(at_most(
        &format!("heart, {free}"),
        "tracking mean",
        heart,
        HEART_TRACKING_MEAN_MM,
        |o| Some(o.metrics.error.tracking_mean_m),
    ));
    push(at_most(
        &format!("heart, {free}"),
        "tracking max",
        heart,
        HEART_TRACKING_MAX_MM,
        |o| Some(o.metrics.error.tracking_max_m),
    ));
    rows.extend(limited_checks(&limited, oval_l, heart_l));
    if rows.is_empty() {
        return;
    }
    let _ = writeln!(
        w,
        "The issue's targets for the new controller, each checked on the run named (the paper's \
         case with `outer_mode = crab`, or the point of the torque-limit sweep):\n"
    );
    checks_table(w, &rows);
    let met = rows.iter().filter(|c| c.met).count();
    let _ = writeln!(w, "\n{met} of {} targets met.\n", rows.len());
    // The same limited targets with the cusp planner; without a torque limit the planner is not
    // built, so the unlimited rows above are its runs too.
    let plan = |sc| {
        sweep_point(
            outcomes,
            SWEEP_TORQUE_LIMIT,
            sc,
            &V_CRAB_PLAN,
            TARGET_TORQUE_NM,
        )
    };
    let (oval_p, heart_p) = (plan(ScenarioKind::Oval), plan(ScenarioKind::Heart));
    let planned = limited_checks(&format!("{limited}, cusp planner"), oval_p, heart_p);
    if planned.is_empty() {
        return;
    }
    let _ = writeln!(
        w,
        "With the cusp planner (`controller.cusp.enabled = true`, `outer_loop::cusp`, below), \
         the limited targets on the same points of the torque-limit sweep:\n"
    );
    checks_table(w, &planned);
    let unlimited = rows.len().saturating_sub(4);
    let unlimited_met = rows.iter().take(unlimited).filter(|c| c.met).count();
    let p_met = planned.iter().filter(|c| c.met).count();
    let _ = writeln!(
        w,
        "\n{p_met} of {} met. The planner is built only under a torque limit, so the {unlimited} \
         targets without one are the runs above ({unlimited_met} of them met): with the planner \
         the new controller meets {} of {} targets.\n",
        planned.len(),
        unlimited_met + p_met,
        unlimited + planned.len()
    );
}

/// A run "holds" its reference when it finishes with a steady max error at most this, m (the
/// issue's bound on the heart's error at its cusps).
const HOLD_BOUND_M: f64 = 0.3;

/// Finished with steady max ≤ [`HOLD_BOUND_M`].
fn holds(o: &Outcome) -> bool {
    o.ok() && o.metrics.error.steady_max_m <= HOLD_BOUND_M
}

/// The smallest swept value whose point and every larger swept point pass `pass`, and the
/// smallest that passes at all.
fn smallest_passing(
    pts: &[(f64, &Outcome)],
    pass: impl Fn(&Outcome) -> bool,
) -> (Option<f64>, Option<f64>) {
    let mut sorted: Vec<(f64, bool)> = pts.iter().map(|(x, o)| (*x, pass(o))).collect();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
    let any = sorted.iter().find(|p| p.1).map(|p| p.0);
    let from = sorted
        .iter()
        .rposition(|p| !p.1)
        .map_or(sorted.first().map(|p| p.0), |i| {
            sorted.get(i + 1).map(|p| p.0)
        });
    (from, any)
}

/// §5.7, the smallest torque limit at which each controller finishes each scenario, and at
/// which it holds it.
fn smallest_limits_table(w: &mut String, outcomes: &[Outcome]) {
    let Some(sw) = SWEEPS.iter().find(|s| s.id == SWEEP_TORQUE_LIMIT) else {
        return;
    };
    let any = ALL.iter().any(|v| {
        SCENARIOS
            .iter()
            .any(|sc| !sweep_points(outcomes, sw.id, *sc, v).is_empty())
    });
    if !any {
        return;
    }
    let _ = writeln!(
        w,
        "The smallest torque limit with which each controller finishes each scenario (runs its \
         full 20 s / 80 s without diverging), with which it holds it (finishes with a steady \
         max error ≤ {HOLD_BOUND_M} m), and with which it meets the issue's aim at the heart's \
         cusps (finishes with a max error ≤ {AIM_CUSP_M} m within ±{CUSP_MARGIN_S} s of every \
         cusp after the start), from the `{}` sweep (§4); the last column is that max error \
         without a torque limit (the paper's case):\n",
        sw.id
    );
    let _ = writeln!(
        w,
        "| controller | oval: finishes | oval: holds | heart: finishes | heart: holds | heart: \
         cusps ≤ {AIM_CUSP_M} m | heart cusps, no limit (m) |"
    );
    let _ = writeln!(w, "|---|---|---|---|---|---|---|");
    let cusp_aim =
        |o: &Outcome| o.ok() && o.metrics.error.cusp_max_m.is_some_and(|e| e <= AIM_CUSP_M);
    for v in ALL {
        let mut cells: Vec<String> = Vec::new();
        for sc in SCENARIOS {
            let pts = sweep_points(outcomes, sw.id, sc, v);
            let lo = pts.iter().map(|(x, _)| *x).fold(f64::INFINITY, f64::min);
            let hi = pts
                .iter()
                .map(|(x, _)| *x)
                .fold(f64::NEG_INFINITY, f64::max);
            let mut passes: Vec<&dyn Fn(&Outcome) -> bool> = vec![&|o: &Outcome| o.ok(), &holds];
            if sc == ScenarioKind::Heart {
                passes.push(&cusp_aim);
            }
            for pass in passes {
                cells.push(match smallest_passing(&pts, pass) {
                    (_, None) if pts.is_empty() => "not run".into(),
                    (_, None) => format!("none of {lo}–{hi} N·m"),
                    (Some(from), Some(first)) if from == first => format!("{from} N·m"),
                    (from, Some(first)) => format!(
                        "{first} N·m, but not every larger one (all from {})",
                        from.map(|x| format!("{x} N·m"))
                            .unwrap_or_else(|| "none".into())
                    ),
                });
            }
        }
        cells.push(
            match paper(outcomes, ScenarioKind::Heart, v)
                .map(|o| (o.diverged_t, o.metrics.error.cusp_max_m))
            {
                Some((Some(t), _)) => format!("diverged at t = {t:.2} s"),
                Some((None, Some(e))) => format!("{e:.2}"),
                _ => "—".into(),
            },
        );
        let _ = writeln!(w, "| {} | {} |", v.label, cells.join(" | "));
    }
    let _ = writeln!(w);
}

/// §5.7: why the heart fails under the target limit, from the runs: where its divergences sit
/// (the initial approach or after a cusp), whether the oval is held at that limit, how much of
/// the run the reference is slower than the slip, and the torque the unlimited run takes near
/// the cusps against elsewhere.
fn heart_under_the_target_limit(w: &mut String, outcomes: &[Outcome]) {
    let Some(free) = paper(outcomes, ScenarioKind::Heart, &V_CRAB) else {
        return;
    };
    let Some((cusps, _)) = heart_cusps(outcomes) else {
        return;
    };
    let first_later = cusps.iter().copied().find(|c| *c > 0.0);
    let at = |sc, v| sweep_point(outcomes, SWEEP_TORQUE_LIMIT, sc, v, TARGET_TORQUE_NM);
    let crab_finishes = at(ScenarioKind::Heart, &V_CRAB).is_some_and(Outcome::ok);
    let _ = writeln!(
        w,
        "{} at {TARGET_TORQUE_NM} N·m, from the runs (what these laws do and ask for, not a \
         proof of what no law could do). First, at that limit:\n",
        if crab_finishes {
            "The heart"
        } else {
            "Why our controllers lose the heart"
        }
    );
    let mut in_approach = 0;
    let mut heart_runs = 0;
    for v in ALL {
        let Some(o) = at(ScenarioKind::Heart, v) else {
            continue;
        };
        heart_runs += 1;
        if o.diverged_t
            .is_some_and(|t| first_later.is_some_and(|c| t < c))
        {
            in_approach += 1;
        }
        let _ = writeln!(
            w,
            "- heart {} at {TARGET_TORQUE_NM} N·m: {}.",
            v.label,
            match o.diverged_t {
                Some(t) => format!("diverged at t = {t:.2} s, {}", phase(&cusps, t)),
                None => format!(
                    "finished, max error within ±{CUSP_MARGIN_S} s of the cusps {} m, \
                     saturated fraction {:.3}",
                    o.metrics
                        .error
                        .cusp_max_m
                        .map(m4)
                        .unwrap_or_else(|| "n/a".into()),
                    o.metrics.torque_saturated_fraction
                ),
            }
        );
    }
    let mut oval_held = 0;
    let mut oval_runs = 0;
    for v in ALL {
        let Some(o) = at(ScenarioKind::Oval, v) else {
            continue;
        };
        oval_runs += 1;
        let held = holds(o);
        oval_held += held as usize;
        let _ = writeln!(
            w,
            "- oval {} at {TARGET_TORQUE_NM} N·m: {}.",
            v.label,
            match o.diverged_t {
                Some(t) => format!("diverged at t = {t:.2} s"),
                None => format!(
                    "finished, {} (steady mean {} m, steady max {} m), saturated fraction {:.3}",
                    if held { "held" } else { "not held" },
                    m4(o.metrics.error.steady_mean_m),
                    m4(o.metrics.error.steady_max_m),
                    o.metrics.torque_saturated_fraction
                ),
            }
        );
    }
    // The same limit started on the reference (no initial error): is it the approach?
    let onref: Vec<(&str, &Outcome)> = [("DOB", EXTRA_ONREF), ("DOB crab", EXTRA_ONREF_CRAB)]
        .iter()
        .filter_map(|(l, n)| extra(outcomes, ScenarioKind::Heart, n).map(|o| (*l, o)))
        .collect();
    let onref_lost = !onref.is_empty() && onref.iter().all(|(_, o)| o.diverged_t.is_some());
    if heart_runs > 0 && in_approach == heart_runs {
        let e0 = free.rows.first().map(TraceRow::error_m).unwrap_or(f64::NAN);
        let oval = if oval_runs > 0 && oval_held == 0 {
            format!(
                ", as it fails the oval, which none of the controllers holds at \
                 {TARGET_TORQUE_NM} N·m (held: finished with steady max ≤ {HOLD_BOUND_M} m)"
            )
        } else {
            String::new()
        };
        if onref.is_empty() {
            let _ = writeln!(
                w,
                "\nEvery controller is lost at {TARGET_TORQUE_NM} N·m before the heart's first \
                 cusp after the start, in the approach from the initial error ({e0:.2} m){oval}."
            );
        } else {
            let each: Vec<String> =
                onref
                    .iter()
                    .map(|(l, o)| match o.diverged_t {
                        Some(t) => format!("{l} diverged at t = {t:.2} s"),
                        None => {
                            format!(
                        "{l} finished (max error within ±{CUSP_MARGIN_S} s of the cusps {} m)",
                        o.metrics.error.cusp_max_m.map(m4).unwrap_or_else(|| "n/a".into())
                    )
                        }
                    })
                    .collect();
            let _ = writeln!(
                w,
                "\nEvery controller is lost at {TARGET_TORQUE_NM} N·m before the heart's first \
                 cusp after the start{oval}. Started on the reference instead, at its cusp with \
                 the heading it leaves in and no initial error (the extra cases of §3): {}. {}",
                each.join("; "),
                if onref_lost {
                    format!(
                        "So the initial error ({e0:.2} m) is not the cause: leaving the cusp at \
                         t = 0 under the slip already loses the robot at this limit."
                    )
                } else {
                    format!(
                        "So at this limit it is the approach from the initial error ({e0:.2} m) \
                         that fails."
                    )
                }
            );
        }
    }
    let _ = writeln!(
        w,
        "\nSecond, the cusps. Under the limits where the heart gets past its approach, the runs \
         that still diverge do so after a cusp:\n"
    );
    for v in ALL {
        let after: Vec<String> = sweep_points(outcomes, SWEEP_TORQUE_LIMIT, ScenarioKind::Heart, v)
            .iter()
            .filter_map(|(x, o)| {
                let t = o.diverged_t?;
                first_later
                    .is_some_and(|c| t >= c)
                    .then(|| format!("{x} N·m at t = {t:.2} s ({})", phase(&cusps, t)))
            })
            .collect();
        let _ = writeln!(
            w,
            "- {}: {}.",
            v.label,
            if after.is_empty() {
                "none".to_string()
            } else {
                after.join(", ")
            }
        );
    }
    if let Some(s) = &free.slow_reference {
        let around: Vec<String> = s
            .around_cusps
            .iter()
            .map(|(c, a, b)| {
                if *a == 0.0 && *b == 0.0 {
                    format!("t = {c} s: not slower there")
                } else {
                    format!("t = {c} s: from {a:.2} s before to {b:.2} s after")
                }
            })
            .collect();
        let _ = writeln!(
            w,
            "- The reference speed V = |ẋ_D| is below the lateral slip |η̇| (the slip the plant \
             applied, `plant::Signals`) over {:.1} % of the heart's {} s; around each cusp, \
             without a break: {}.",
            100.0 * s.fraction,
            free.job.cfg.duration_s(),
            around.join("; ")
        );
    }
    let c = &free.cusps;
    if let (Some(pn), Some(pa), Some(mn), Some(ma)) = (
        c.tau_p99_near_nm,
        c.tau_p99_away_nm,
        c.tau_max_near_nm,
        c.tau_max_away_nm,
    ) {
        let _ =
            writeln!(
            w,
            "- The unlimited crab run (`{}`) takes, within ±{CUSP_MARGIN_S} s of the cusps after \
             the start, |τ| p99 {} N·m and max {} N·m; elsewhere (t > {CUSP_MARGIN_S} s) p99 {} \
             N·m and max {} N·m. Peak wheel speed |φ̇| near the cusps {} rad/s, elsewhere {} \
             rad/s.",
            free.job.id,
            nm(pn),
            nm(mn),
            nm(pa),
            nm(ma),
            c.wheel_max_near_rad_s.map(nm).unwrap_or_else(|| "n/a".into()),
            c.wheel_max_away_rad_s.map(nm).unwrap_or_else(|| "n/a".into()),
        );
        let verdict = if pa <= TARGET_TORQUE_NM && pn > TARGET_TORQUE_NM {
            format!(
                "away from the cusps {TARGET_TORQUE_NM} N·m covers 99 % of what the unlimited \
                 law asks for; within ±{CUSP_MARGIN_S} s of them its 99th percentile is {:.0}× \
                 the limit",
                pn / TARGET_TORQUE_NM
            )
        } else if pn > TARGET_TORQUE_NM {
            format!(
                "both near the cusps and away from them the unlimited law asks for more than \
                 {TARGET_TORQUE_NM} N·m at its 99th percentile"
            )
        } else {
            format!(
                "the unlimited law's 99th percentile is within {TARGET_TORQUE_NM} N·m near the \
                 cusps too, so the torque alone does not explain a failure there"
            )
        };
        let _ = writeln!(
            w,
            "\nWhile V < |η̇|, M cannot follow D whatever the wheels do: its lateral velocity in \
             the body frame is η̇, so the reference is left behind until it is faster than the \
             slip again, and the only way the law keeps P (l ahead of M) near D' is to spin the \
             robot fast enough that P's own lateral motion cancels η̇ (a yaw rate of the order \
             of |η̇|/l), which takes wheel speeds and torques far above those of tracking. In \
             the runs, {verdict}. (Under a limit the position loop also rate-limits v_d, so a \
             limited run asks for less than the unlimited one: these percentiles are the \
             unlimited law's demand, not a bound on what a limited law needs.)\n"
        );
    }
}

/// §5.7: what the target limit can hold at a cusp: the quasi-steady orbit of M about D on each
/// side (`orbit.rs`), over each interval where the reference is slower than the slip.
fn cusp_orbit_budget(
    w: &mut String,
    outcomes: &[Outcome],
    figs: &mut Figures,
    quick: bool,
) -> Result<(), ReportError> {
    let Some(o) = sweep_point(
        outcomes,
        SWEEP_TORQUE_LIMIT,
        ScenarioKind::Heart,
        &V_CRAB,
        TARGET_TORQUE_NM,
    ) else {
        return Ok(());
    };
    let model = plant::Model::from_config(&o.job.cfg);
    let traj = &Trajectory::heart();
    let end = o.job.cfg.duration_s();
    let share = |tau: f64| 100.0 * tau / TARGET_TORQUE_NM;
    let radius =
        |r: Option<f64>| r.map_or_else(|| format!("> {MAX_ORBIT_M}"), |r| format!("{r:.2}"));
    let side_name = |side: f64| {
        if side < 0.0 {
            "D behind M"
        } else {
            "D ahead of M"
        }
    };
    let mut fits: Vec<String> = Vec::new();
    let mut neither: Vec<String> = Vec::new();
    let mut law: Vec<String> = Vec::new();
    let mut rows: Vec<String> = Vec::new();
    for &(c, err) in &o.cusps.error_max_per_cusp_m {
        let Some((from, to)) = orbit::slow_interval(&model, traj, c, end) else {
            continue;
        };
        let [behind, ahead] = [-1.0, 1.0].map(|side| {
            let (tau, wheel) = orbit::interval_torque(&model, from, to, AIM_CUSP_M, side);
            let rho = orbit::smallest_radius(&model, from, to, side, TARGET_TORQUE_NM, MAX_ORBIT_M);
            (side, tau, wheel, rho)
        });
        let ok: Vec<&str> = [behind, ahead]
            .iter()
            .filter(|(_, tau, _, _)| *tau <= TARGET_TORQUE_NM)
            .map(|(side, ..)| side_name(*side))
            .collect();
        if ok.is_empty() {
            neither.push(format!("{c} s"));
        } else {
            fits.push(format!("{c} s ({})", ok.join(" or ")));
            if err > AIM_CUSP_M {
                law.push(format!("{c} s ({err:.2} m)"));
            }
        }
        rows.push(format!(
            "| {c} | {:.2} to {:+.2} | {:.1} ({:.0} %) | {:.1} ({:.0} %) | {} / {} | {:.1} | {err:.2} |",
            from - c,
            to - c,
            behind.1,
            share(behind.1),
            ahead.1,
            share(ahead.1),
            radius(behind.3),
            radius(ahead.3),
            behind.2,
        ));
    }
    if rows.is_empty() {
        return Ok(());
    }
    let _ = writeln!(
        w,
        "What {TARGET_TORQUE_NM} N·m can hold at a cusp. While V < |η̇| (the intervals in the table, clipped to the run), \
         the closest M can keep to D is a circle about it (`report/src/orbit.rs`): \
         M's velocity in its own frame is (ϑ, η̇), ϑ free and η̇ the slip's, so on a circle of \
         radius ρ the heading turns at |(ϑ, η̇)|/ρ, and the side of M that D is on, ahead \
         (e_p1 > 0) or behind, fixes the sense of that turn for a given η̇. The wheel speeds of \
         that motion ((1) inverted) and the torque that holds them ((2) with v̇ = 0, with the \
         plant's masses, slip and τ_d) come from `plant::Model`. Per cusp, over its interval, \
         the worst instant of the cheapest orbit (ϑ chosen at each instant) of the aim's radius \
         {AIM_CUSP_M} m on each side, and the smallest radius whose orbit fits the limit. This \
         is quasi-steady, a necessary condition and not a plan: the wheels' accelerations, into \
         the orbit and as the slip changes under it, come on top.\n\n\
         | cusp t (s) | V < \\|η̇\\| from / to (s) | {AIM_CUSP_M} m orbit, D behind M (N·m, share \
         of the limit) | {AIM_CUSP_M} m orbit, D ahead of M (N·m, share) | smallest orbit \
         within the limit, D behind / ahead (m) | its wheel speed, D behind, max \\|φ̇\\| \
         (rad/s) | measured max error ±{CUSP_MARGIN_S} s (m) |\n|---|---|---|---|---|---|---|\n{}\n",
        rows.join("\n")
    );
    let _ = writeln!(
        w,
        "A {AIM_CUSP_M} m orbit fits {TARGET_TORQUE_NM} N·m at: {}; on neither side at: {}.\n",
        list_or_none(&fits),
        list_or_none(&neither),
    );
    cusp_leaving(w, o, &model, &law, figs, quick)
}

/// §5.7, after [`cusp_orbit_budget`]: leaving in step. Per cusp whose slow interval ends within
/// the run: the circles about the moving D that the robot can leave in step with the reference
/// (`orbit::leaving_radius`), on each side, and the plan of least torque within the aim's radius
/// (`orbit::best_plan`); `law` lists the cusps where the quasi-steady orbit of the aim's radius
/// fits and the measured error is larger. `quick` (`report --quick`) skips the searches of the
/// manoeuvre from the track and back (`manoeuvre::best`, `manoeuvre::refine`): they take about
/// a minute, the rest of the report seconds.
fn cusp_leaving(
    w: &mut String,
    o: &Outcome,
    model: &plant::Model,
    law: &[String],
    figs: &mut Figures,
    quick: bool,
) -> Result<(), ReportError> {
    use rayon::prelude::*;
    let traj = &Trajectory::heart();
    let end = o.job.cfg.duration_s();
    let cusps = &o.cusps.error_max_per_cusp_m;
    let found: Vec<CuspPlans> = cusps
        .par_iter()
        .filter_map(|&(c, err)| {
            let (from, to) = orbit::slow_interval(model, traj, c, end)?;
            (to < end).then(|| {
                let circles = [-1.0, 1.0]
                    .map(|side| orbit::leaving_radius(model, traj, from, to, side, MAX_LEAVING_M));
                let plan = orbit::best_plan(model, traj, from, to, AIM_CUSP_M);
                let manoeuvre = if quick {
                    None
                } else {
                    manoeuvre::best(model, traj, (from, to), end, AIM_CUSP_M, None)
                };
                let (steps, iters) = manoeuvre::REFINE_PASSES;
                let refined = manoeuvre.as_ref().and_then(|(_, m, _)| {
                    manoeuvre::refine(model, traj, m, AIM_CUSP_M, &steps, iters)
                });
                CuspPlans {
                    cusp: c,
                    error: err,
                    interval: (from, to),
                    circles,
                    plan,
                    manoeuvre,
                    refined,
                }
            })
        })
        .collect();
    let followed = (!quick).then(|| super::followed::follow(&o.job.cfg, AIM_CUSP_M));
    let figure = cusp_plan_figure(o, model, &found, followed.as_ref());
    type Circle = Option<(f64, orbit::Leaving)>;
    let mut rows: Vec<String> = Vec::new();
    let mut fit: Vec<String> = Vec::new();
    let mut short: Vec<String> = Vec::new();
    let mut circle_short: Vec<String> = Vec::new();
    let mut needed = 0.0_f64;
    let mut tightest = f64::NAN;
    let (mut man_rows, mut man_fit, mut man_short) = (Vec::new(), Vec::new(), Vec::new());
    for CuspPlans {
        cusp: c,
        error: err,
        circles: [behind, ahead],
        plan,
        manoeuvre,
        refined,
        ..
    } in found
    {
        match manoeuvre {
            Some((pad, _, at)) => {
                // The refined manoeuvre, as checked at the finer knots, decides; without one
                // (the programme failed) the bumps' own.
                let (free, decide) = match refined {
                    Some(r) => (
                        format!(
                            "{:.1} | {:.4} / {:.1}",
                            r.outcome.torque, r.fine.radius, r.fine.torque
                        ),
                        r.fine,
                    ),
                    None => ("— | —".to_string(), at),
                };
                man_rows.push(format!(
                    "| {c} | {pad:.1} | {:.2} | {:+.2} | {:.1} | {free} |",
                    at.radius, at.turn, at.torque
                ));
                let within = decide.radius <= AIM_CUSP_M + manoeuvre::ACCEPT_M
                    && decide.end_miss <= manoeuvre::ACCEPT_M;
                if within && decide.torque <= TARGET_TORQUE_NM {
                    man_fit.push(format!(
                        "{c} s ({:.1} N·m, {:.1} N·m to spare)",
                        decide.torque,
                        TARGET_TORQUE_NM - decide.torque
                    ));
                } else if within {
                    man_short.push(format!(
                        "{c} s ({:.1} N·m, {:.0} % over)",
                        decide.torque,
                        100.0 * (decide.torque / TARGET_TORQUE_NM - 1.0)
                    ));
                } else {
                    man_short.push(format!(
                        "{c} s (the finer check leaves {AIM_CUSP_M} m: {:.4} m)",
                        decide.radius
                    ));
                }
            }
            None => {
                man_rows.push(format!("| {c} | none found | — | — | — | — | — |"));
                man_short.push(format!("{c} s (none found within {AIM_CUSP_M} m)"));
            }
        }
        let cell = |l: Circle| {
            l.map_or_else(
                || format!("none up to {MAX_LEAVING_M} m | — | —"),
                |(rho, at)| format!("{rho:.2} | {:+.2} | {:.1}", at.turn, at.torque),
            )
        };
        let circle = [behind, ahead]
            .into_iter()
            .flatten()
            .filter(|(rho, _)| *rho <= AIM_CUSP_M)
            .map(|(_, at)| at.torque)
            .fold(f64::INFINITY, f64::min);
        if circle > TARGET_TORQUE_NM {
            circle_short.push(format!("{c} s"));
        }
        let planned = plan.map_or(f64::INFINITY, |(_, at)| at.torque).min(circle);
        if planned > needed {
            tightest = c;
        }
        needed = needed.max(planned);
        if planned <= TARGET_TORQUE_NM {
            fit.push(format!("{c} s ({planned:.1} N·m)"));
        } else if planned.is_finite() {
            short.push(format!("{c} s ({planned:.1} N·m)"));
        } else {
            short.push(format!("{c} s (none found within {AIM_CUSP_M} m)"));
        }
        let plan_cell = plan.map_or_else(
            || "none found | — | — | —".to_string(),
            |(p, at)| {
                let side = if p.beta[0].cos() > 0.0 {
                    "behind"
                } else {
                    "ahead"
                };
                format!(
                    "{side} | {:.2} | {:+.2} | {:.1}",
                    at.radius, at.turn, at.torque
                )
            },
        );
        rows.push(format!(
            "| {c} | {} | {} | {plan_cell} | {err:.2} |",
            cell(behind),
            cell(ahead)
        ));
    }
    if rows.is_empty() {
        return Ok(());
    }
    let _ = writeln!(
        w,
        "Leaving in step. An orbit must also end so that the robot can follow D out of the \
         cusp: at each end of the interval V = |η̇|, and M can only move with D by moving \
         straight across its own axis, so the heading there is fixed (the heading that follows \
         D sideways). The path's turn in between must take the robot from the one to the other \
         (else it must still turn, under the slip, while D leaves). `orbit::follow` takes a \
         path of M about the moving D, given by D's place in M's frame, d = ρ·(−cos β, −sin β) \
         (β = 0: D behind M on its axis, π: ahead), starts it on the heading that follows D at \
         the interval's start and integrates the heading that M's lateral velocity, the slip's \
         η̇, forces: θ̇ = (Ḋ·n − η̇ − ḋ₂)/d₁. The torque is (2) in full along the path, the \
         wheels' accelerations M v̇ included. First the circles about the moving D (ρ constant, \
         D on M's axis): the radius whose turn ends on the heading that follows D at the \
         interval's end (the widest such radius, by bisection). Then the plan: ρ and β \
         quadratic in time, the one of least peak torque that leaves in step with |D − M| ≤ \
         {AIM_CUSP_M} m, by a Nelder–Mead search (`argmin`, `orbit::best_plan`). The interval of \
         the cusp at 80 s ends with the run, so it has no end to leave by. A plan is a witness \
         for the plant, not a controller: it knows the slip ahead (an oracle), and it starts and \
         ends with M already off D by its radius (the way into and out of it, while V > |η̇|, \
         is not part of it).\n\n\
         | cusp t (s) | circle, D behind M: radius that leaves in step (m) | its turn (rad) | \
         its torque (N·m) | circle, D ahead of M: radius (m) | turn (rad) | torque (N·m) | plan \
         within {AIM_CUSP_M} m: D | largest \\|D − M\\| (m) | turn (rad) | torque (N·m) | \
         measured max error ±{CUSP_MARGIN_S} s (m) |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|\n{}\n",
        rows.join("\n")
    );
    let circles = if circle_short.is_empty() {
        format!("A circle that leaves in step fits {TARGET_TORQUE_NM} N·m within {AIM_CUSP_M} m at every cusp with an end. ")
    } else {
        format!(
            "No circle that leaves in step fits both {AIM_CUSP_M} m and {TARGET_TORQUE_NM} N·m \
             at: {}, so the quasi-steady fit above is too kind there. ",
            circle_short.join(", ")
        )
    };
    let verdict = if short.is_empty() {
        format!(
            "{circles}A plan that leaves in step within {AIM_CUSP_M} m fits {TARGET_TORQUE_NM} \
             N·m at every cusp with an end: {}. So the aim is within the plant's reach (for a \
             controller that knew the slip ahead, and up to the way into and out of the plan), \
             and the excess is the law's: `crab` regulates its look-ahead point and plans no \
             orbit, neither its side, nor its radius, nor its turn, ahead of the cusp: {}. The \
             margin is thin: the tightest plan, at {tightest} s, leaves {:.1} N·m ({:.0} % of the \
             limit) with the plant's own masses and the slip known ahead, where a law knows only \
             the nominal masses (the plant's differ from them by {:.0} %) and learns the slip as it comes.",
            fit.join(", "),
            list_or_none(law),
            TARGET_TORQUE_NM - needed,
            100.0 * (TARGET_TORQUE_NM - needed) / TARGET_TORQUE_NM,
            100.0 * o.job.cfg.plant.uncertainty.abs()
        )
    } else {
        format!(
            "{circles}A plan that leaves in step within {AIM_CUSP_M} m fits {TARGET_TORQUE_NM} \
             N·m at: {}; the best found needs more at: {}. By these plans the aim needs \
             {needed:.1} N·m at the cusps (a wider family of plans could need less); `crab` \
             plans no orbit at all, and its measured errors are larger still.",
            list_or_none(&fit),
            short.join(", ")
        )
    };
    let _ = writeln!(w, "{verdict}\n");
    if quick {
        let _ = writeln!(
            w,
            "The way in and out (the manoeuvre from the track and back, `report/manoeuvre.rs`) \
             is searched by the full `supervisor report` only (about a minute of searches); \
             `--quick` skips it.\n"
        );
    } else {
        let man_verdict = if man_short.is_empty() {
            format!(
                "A manoeuvre from the track and back within {AIM_CUSP_M} m fits {TARGET_TORQUE_NM} \
                 N·m at every cusp with an end, as checked at the finer knots: {}. The way in and \
                 out included, the aim is within the plant's reach for a controller that knew the \
                 slip ahead, with a margin larger than the plans over the interval alone suggested: \
                 the bumps held the forward speed to one family of curves, and the programme shows \
                 what that family cost. The excess of the measured errors is the law's.",
                man_fit.join(", ")
            )
        } else {
            format!(
                "A manoeuvre from the track and back within {AIM_CUSP_M} m fits {TARGET_TORQUE_NM} \
                 N·m at: {}; the best found needs more at: {}. Whether the aim fits \
                 {TARGET_TORQUE_NM} N·m at all is open at those cusps (the speed is optimal for the \
                 heading found, but another heading could need less; none found within the limit \
                 is no proof that none exists).",
                list_or_none(&man_fit),
                man_short.join(", ")
            )
        };
        let _ = writeln!(
            w,
            "The way in and out. A manoeuvre (`report/manoeuvre.rs`) starts on the track {pads} s \
             before the interval and ends on it as long after: at both ends M is on D and drives \
             with the crab angle that follows D, Ḋ = ϑ·h + η̇·n (forwards or backwards), which fixes \
             the heading θ, the forward speed ϑ and their rates there. In between θ and ϑ are cubic \
             Hermite curves meeting those ends plus five bumps each (vanishing with their slopes at \
             both ends), M is integrated from D under the plant's slip ({steps} midpoint steps), \
             and the torque is (2) in full. A Nelder–Mead search finds the bumps of least peak \
             torque that keep |D − M| ≤ {AIM_CUSP_M} m and end on D, for each drive direction at \
             the two ends and −1, 0 or +1 extra turn, the bound tightened in stages from {loose} m \
             (a direct search scattered by 10–20 N·m).\n\n\
             Then the forward speed is set free. For a fixed heading the yaw rate is fixed, so (1) \
             and (2) are affine in ϑ: M's path is linear in it and each step's torque is affine in \
             ϑ at its two knots. The least peak torque over every forward speed at the knots, with \
             |D − M| ≤ {AIM_CUSP_M} m and M back on D at the end, is then a second-order cone \
             programme, solved exactly by an interior-point solver (`clarabel`); a \
             Nelder–Mead pass over the heading's bumps ({iters} iterations) takes that optimum as \
             its cost. The result is checked by integrating it again at {fine}× as many knots (the \
             heading from its curve, the speed interpolated). A manoeuvre found is a witness, an \
             upper bound on the torque the aim needs; none found proves nothing.\n\n\
             | cusp t (s) | pad (s) | largest \\|D − M\\| (m) | turn (rad) | torque, bumps (N·m) \
             | torque, speed free (N·m) | checked at {fine}× the knots: \\|D − M\\| (m) / torque (N·m) |\n\
             |---|---|---|---|---|---|---|\n{}\n\n{man_verdict}\n",
            man_rows.join("\n"),
            pads = manoeuvre::PADS_S
                .iter()
                .map(|p| format!("{p}"))
                .collect::<Vec<_>>()
                .join(" or "),
            loose = manoeuvre::HOMOTOPY_M[0],
            steps = manoeuvre::STEPS,
            iters = manoeuvre::REFINE_PASSES.1,
            fine = manoeuvre::CHECK_FACTOR,
        );
        if let Some(f) = &followed {
            super::followed::write(
                w,
                f,
                &o.job.cfg,
                cusps,
                (AIM_CUSP_M, CUSP_MARGIN_S, TARGET_TORQUE_NM),
            );
        }
    }
    if let Some(fig) = figure {
        let path = figs.draw("cusp_plans.png", &fig)?;
        let _ = writeln!(
            w,
            "![The plans at the heart's cusps beside the run at {TARGET_TORQUE_NM} N·m]({path})\n\n\
             Each panel: D (dashed) and, within ±{CUSP_MARGIN_S} s of the cusp, M in the run \
             with `crab` at {TARGET_TORQUE_NM} N·m, and M on the plan over the interval where \
             V < |η̇| (it starts and ends off D by its radius: the way into and out of it is \
             not part of the plan), M in the same run with the cusp planner (online, below){}.\n",
            if quick {
                ""
            } else {
                ", M on the manoeuvre from the track and back with the forward speed free \
                 (it starts and ends on D), and M in the run with the manoeuvres fed through the \
                 loops (each searched again for the run's drive direction, so at a cusp where \
                 the run drives the other way it is another manoeuvre than the one drawn)"
            }
        );
    }
    Ok(())
}

/// What [`cusp_leaving`] finds at one cusp.
struct CuspPlans {
    /// The cusp's time, s.
    cusp: f64,
    /// The measured max error within ±[`CUSP_MARGIN_S`] of it, m.
    error: f64,
    /// Its slow interval, s.
    interval: (f64, f64),
    /// The circles on M's axis that leave in step, D behind and ahead: (radius, how it goes).
    circles: [Option<(f64, orbit::Leaving)>; 2],
    /// The plan of least torque within the aim's radius.
    plan: Option<(orbit::Plan, orbit::Leaving)>,
    /// The manoeuvre from the track and back of least torque within it: (pad, it, how it goes).
    manoeuvre: Option<(f64, manoeuvre::Manoeuvre, manoeuvre::Outcome)>,
    /// That manoeuvre with its forward speed free at every knot and its heading searched again.
    refined: Option<manoeuvre::Refined>,
}

/// The figure of [`cusp_leaving`]: per cusp with a plan, one x–y panel with D over the cusp's
/// ±[`CUSP_MARGIN_S`], M in `o`'s run (re-simulated with its trace), M on the plan and M on the
/// refined manoeuvre from the track and back.
fn cusp_plan_figure(
    o: &Outcome,
    model: &plant::Model,
    found: &[CuspPlans],
    followed: Option<&super::followed::FollowedRun>,
) -> Option<Figure> {
    let traj = &Trajectory::heart();
    let mut job = o.job.clone();
    job.capture = true;
    let run = super::run::execute(&job);
    // The same run with the cusp planner.
    job.cfg.controller.cusp.enabled = true;
    let planned = super::run::execute(&job);
    let panels: Vec<Panel> = found
        .iter()
        .filter_map(|f| {
            let (c, (from, to)) = (f.cusp, f.interval);
            let (plan, at) = f.plan.as_ref()?;
            let near: Vec<&TraceRow> = run
                .rows
                .iter()
                .filter(|r| (r.t - c).abs() <= CUSP_MARGIN_S)
                .collect();
            let d: Vec<(f64, f64)> = near.iter().map(|r| (r.x_d, r.y_d)).collect();
            let m: Vec<(f64, f64)> = near.iter().map(|r| (r.x, r.y)).collect();
            let p: Vec<(f64, f64)> = orbit::plan_path(model, traj, from, to, plan)
                .into_iter()
                .map(|(_, x, y)| (x, y))
                .collect();
            let mut series = vec![
                Series::dashed("reference D", d, plots::BLACK_RGB),
                Series::line(
                    format!("M, crab at {TARGET_TORQUE_NM} N·m"),
                    m,
                    plots::color(1),
                ),
                Series::line("M, plan (V < |η̇|)", p, plots::color(0)),
            ];
            let mut title = format!(
                "cusp at {c} s: plan within {:.2} m at {:.1} N·m",
                at.radius, at.torque
            );
            if let Some(r) = &f.refined {
                let path = r
                    .path(model, traj)
                    .into_iter()
                    .map(|[x, y]| (x, y))
                    .collect();
                series.push(Series::line(
                    "M, manoeuvre from the track and back",
                    path,
                    plots::color(2),
                ));
                title += &format!("; manoeuvre {:.1} N·m", r.fine.torque);
            }
            let pm: Vec<(f64, f64)> = planned
                .rows
                .iter()
                .filter(|r| (r.t - c).abs() <= CUSP_MARGIN_S)
                .map(|r| (r.x, r.y))
                .collect();
            if !pm.is_empty() {
                series.push(Series::line(
                    format!("M, crab + cusp planner at {TARGET_TORQUE_NM} N·m"),
                    pm,
                    plots::color(4),
                ));
            }
            if let Some(f) = followed.filter(|f| f.cusps.iter().any(|x| x.cusp == c)) {
                let m: Vec<(f64, f64)> = f
                    .rows
                    .iter()
                    .filter(|r| (r.t - c).abs() <= CUSP_MARGIN_S)
                    .map(|r| (r.x, r.y))
                    .collect();
                series.push(Series::line(
                    format!("M, manoeuvres fed through the loops at {TARGET_TORQUE_NM} N·m"),
                    m,
                    plots::color(3),
                ));
            }
            let mut panel = Panel::new(title, "x (m)", "y (m)", series);
            panel.equal_aspect = true;
            Some(panel)
        })
        .collect();
    (!panels.is_empty()).then(|| Figure {
        title: "The heart's cusps: plans that leave in step, manoeuvres, and the run".into(),
        width: plots::WIDTH_PX,
        panel_height: 600,
        panels,
    })
}

/// The items joined with commas, or "none".
fn list_or_none(v: &[String]) -> String {
    if v.is_empty() {
        "none".to_string()
    } else {
        v.join(", ")
    }
}

/// The widest circle about the moving D that [`cusp_leaving`] tries, m.
const MAX_LEAVING_M: f64 = 2.0;

/// The widest orbit [`cusp_orbit_budget`] tries, m.
const MAX_ORBIT_M: f64 = 5.0;

/// The aim for the error at the heart's cusps under the target torque limit, m.
const AIM_CUSP_M: f64 = 0.3;

/// §5.7, the look-ahead sweep of the new controller.
fn crab_lookahead_sweep(w: &mut String, outcomes: &[Outcome]) {
    let mut lines = Vec::new();
    for (sc, what, f) in [
        (
            ScenarioKind::Oval,
            "steady mean",
            (|o: &Outcome| o.metrics.error.steady_mean_m) as fn(&Outcome) -> f64,
        ),
        (ScenarioKind::Heart, "tracking mean", |o: &Outcome| {
            o.metrics.error.tracking_mean_m
        }),
        (ScenarioKind::Heart, "tracking max", |o: &Outcome| {
            o.metrics.error.tracking_max_m
        }),
    ] {
        let pts = sweep_points(outcomes, SWEEP_LOOKAHEAD_CRAB, sc, &V_CRAB);
        if pts.is_empty() {
            continue;
        }
        let ok: Vec<(f64, f64)> = pts
            .iter()
            .filter(|(_, o)| o.ok())
            .map(|(x, o)| (*x, f(o)))
            .collect();
        let bad: Vec<String> = pts
            .iter()
            .filter_map(|(x, o)| o.diverged_t.map(|t| format!("l = {x} m (t = {t:.2} s)")))
            .collect();
        let (Some(lo), Some(hi)) = (
            ok.iter().min_by(|a, b| a.1.total_cmp(&b.1)),
            ok.iter().max_by(|a, b| a.1.total_cmp(&b.1)),
        ) else {
            lines.push(format!("{}: every l diverged.", sc.name()));
            continue;
        };
        lines.push(format!(
            "{} {what}: from {:.1} mm (l = {} m) to {:.1} mm (l = {} m) over the {} l that \
             finish{}",
            sc.name(),
            1e3 * lo.1,
            lo.0,
            1e3 * hi.1,
            hi.0,
            ok.len(),
            if bad.is_empty() {
                String::new()
            } else {
                format!("; diverged at {}", bad.join(", "))
            }
        ));
    }
    if lines.is_empty() {
        return;
    }
    let _ = writeln!(
        w,
        "The look-ahead sweep of the new controller (`{SWEEP_LOOKAHEAD_CRAB}`, §4):\n"
    );
    for l in lines {
        let _ = writeln!(w, "- {l}.");
    }
    let _ = writeln!(w);
}

/// §5.7: the C2 sweep of the new controller against the five targets without a torque limit
/// (oval steady mean ≤ 5 mm, steady max ≤ 10 mm, settled within 2 cm; heart tracking mean
/// ≤ 5 mm, tracking max ≤ 20 mm).
fn crab_c2_sweep(w: &mut String, outcomes: &[Outcome]) {
    let intro = format!(
        "The position-loop gain of the new controller (`{SWEEP_CRAB_C2}`, §4; the paper's \
         C2 = 2 is kept by every other run). Each value against the five targets without a \
         torque limit:\n"
    );
    let Some(all) = crab_targets_along(w, outcomes, SWEEP_CRAB_C2, "C2 (1/s)", &intro) else {
        return;
    };
    let _ = writeln!(
        w,
        "\n{}\n",
        if all.is_empty() {
            "No swept C2 meets all five targets without a torque limit.".to_string()
        } else {
            format!(
                "All five targets without a torque limit are met at C2 = {} 1/s (a faster \
                 position loop than the paper's 2 1/s; `--set controller.dob.c2=…`); the \
                 torque-limit targets are not (the sweep above and the tables of this \
                 section are at C2 = 2).",
                all.join(", ")
            )
        }
    );
}

/// §5.7, last: how far the targets hold near the paper's conditions (the slip's scale, the
/// model error, the outer rate), each value against the five targets without a limit.
fn crab_near_the_paper(w: &mut String, outcomes: &[Outcome]) {
    let Some(base) = paper(outcomes, ScenarioKind::Oval, &V_CRAB).map(|o| &o.job.cfg) else {
        return;
    };
    // Each sweep: its id, the table's header, its name in the text, and the paper case's value.
    let near = [
        (
            SWEEP_CRAB_SLIP,
            "slip scale",
            "slip scale",
            format!("{}", base.plant.slip_scale),
        ),
        (
            SWEEP_CRAB_UNCERTAINTY,
            "uncertainty",
            "uncertainty",
            format!("{}", base.plant.uncertainty),
        ),
        (
            SWEEP_CRAB_OUTER_RATE,
            "outer rate (Hz)",
            "outer rate",
            format!("{} Hz", base.rates.outer_hz),
        ),
    ];
    let mut any = false;
    for (id, header, what, at) in &near {
        let intro = if any {
            String::new()
        } else {
            format!(
                "How far the five targets without a torque limit hold near the paper's \
                 conditions (the sweeps `crab_slip`, `crab_uncertainty` and `crab_outer_rate` \
                 above; slip {}, uncertainty {} and {} are the case that the targets table \
                 checks). Every value against the five targets:\n",
                near[0].3, near[1].3, near[2].3
            )
        };
        let Some(all) = crab_targets_along(w, outcomes, id, header, &intro) else {
            continue;
        };
        any = true;
        let n = sweep_points(outcomes, id, ScenarioKind::Oval, &V_CRAB).len();
        let _ = writeln!(
            w,
            "\nAll five met at {} of {n} values of the {what} ({}; the targets table's: {at}).\n",
            all.len(),
            if all.is_empty() {
                "none".to_string()
            } else {
                all.join(", ")
            }
        );
    }
    if !any {
        return;
    }
    let heart: Vec<f64> = near
        .iter()
        .flat_map(|(id, ..)| sweep_points(outcomes, id, ScenarioKind::Heart, &V_CRAB))
        .filter(|(_, o)| o.ok())
        .map(|(_, o)| o.metrics.error.tracking_max_m)
        .collect();
    if let (Some(lo), Some(hi)) = (
        heart.iter().copied().reduce(f64::min),
        heart.iter().copied().reduce(f64::max),
    ) {
        let _ = writeln!(
            w,
            "Over these {} heart runs the tracking max goes from {:.1} to {:.1} mm: it is the \
             recovery after the cusps, the chaotic transient named at the start of this section, so the \
             heart's targets met at the paper's point are not a margin around it.\n",
            heart.len(),
            1e3 * lo,
            1e3 * hi
        );
    }
}

/// The table of a sweep of the new controller against the five targets without a torque
/// limit, after `intro`; the values (as printed) that meet all five, or None when the sweep
/// has not run on both scenarios.
fn crab_targets_along(
    w: &mut String,
    outcomes: &[Outcome],
    id: &str,
    param: &str,
    intro: &str,
) -> Option<Vec<String>> {
    let oval = sweep_points(outcomes, id, ScenarioKind::Oval, &V_CRAB);
    let heart = sweep_points(outcomes, id, ScenarioKind::Heart, &V_CRAB);
    if oval.is_empty() || heart.is_empty() {
        return None;
    }
    if !intro.is_empty() {
        let _ = writeln!(w, "{intro}");
    }
    let _ = writeln!(
        w,
        "| {param} | oval steady mean / max (mm) | oval settles | heart tracking mean / max (mm) | targets met |"
    );
    let _ = writeln!(w, "|---|---|---|---|---|");
    let mut all = Vec::new();
    for (x, o) in &oval {
        let Some((_, h)) = heart.iter().find(|(hx, _)| hx == x) else {
            continue;
        };
        let cell = |o: &Outcome, a: f64, b: f64| {
            if o.ok() {
                format!("{:.1} / {:.1}", 1e3 * a, 1e3 * b)
            } else {
                format!("diverged at t = {:.2} s", o.diverged_t.unwrap_or(f64::NAN))
            }
        };
        let e = &o.metrics.error;
        let he = &h.metrics.error;
        let met = [
            o.ok() && 1e3 * e.steady_mean_m <= OVAL_STEADY_MEAN_MM,
            o.ok() && 1e3 * e.steady_max_m <= OVAL_STEADY_MAX_MM,
            o.ok() && o.metrics.settling_s.is_some(),
            h.ok() && 1e3 * he.tracking_mean_m <= HEART_TRACKING_MEAN_MM,
            h.ok() && 1e3 * he.tracking_max_m <= HEART_TRACKING_MAX_MM,
        ];
        let n = met.iter().filter(|m| **m).count();
        if n == met.len() {
            all.push(format!("{x}"));
        }
        let _ = writeln!(
            w,
            "| {x} | {} | {} | {} | {n} of 5 |",
            cell(o, e.steady_mean_m, e.steady_max_m),
            o.metrics
                .settling_s
                .filter(|_| o.ok())
                .map(|t| format!("from t = {t:.2} s"))
                .unwrap_or_else(|| "no".into()),
            cell(h, he.tracking_mean_m, he.tracking_max_m),
        );
    }
    Some(all)
}
