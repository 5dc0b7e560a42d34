use super::*;
use crate::tests::builtin;
use std::f64::consts::PI;

fn nominal() -> Dynamics {
    Dynamics::of(&Robot::NOMINAL)
}

fn no_disturbance(_: f64) -> [f64; 2] {
    [0.0, 0.0]
}

/// `path` checked for `duration_s` on the 1 ms grid at the nominal dynamics, under the paper's
/// slip × `scale` and no disturbance.
fn under_paper_slip(path: &Path, duration_s: f64, scale: f64) -> PathReport {
    check(
        path,
        duration_s,
        1e-3,
        &nominal(),
        &|t| Slip::paper(t, scale),
        &no_disturbance,
    )
}

/// Every sample of `r`'s torque series is `expect` (both wheels, to 1e-7 N·m).
fn assert_torque_everywhere(r: &PathReport, expect: [f64; 2], case: &str) {
    for s in &r.torque {
        for i in 0..2 {
            assert!(
                (s.tau_nm[i] - expect[i]).abs() < 1e-7,
                "{case}: {s:?} vs {expect:?}"
            );
        }
    }
}

fn no_slip(_: f64) -> Slip {
    Slip::NONE
}

#[test]
fn nominal_coefficients_match_spec_1() {
    let d = nominal();
    let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
    assert!(close(d.m11, 0.5275), "{}", d.m11);
    assert!(close(d.m12, -0.225), "{}", d.m12);
    assert!(close(d.b_coeff, 0.375));
    assert!(
        close(d.q1, 0.375 * (1.0 + 4.0 / 9.0) + 0.125 * 4.1),
        "{}",
        d.q1
    );
    assert!(
        close(d.q2, 0.375 * (1.0 - 4.0 / 9.0) - 0.125 * 4.1),
        "{}",
        d.q2
    );
    assert!(close(d.c_coeff, 0.75));
    assert!(close(d.g_coeff, 0.5));
    assert_eq!((d.r, d.b), (0.15, 0.3));
    // M is positive definite (SPEC §1).
    assert!(d.m11 > 0.0 && d.m11 * d.m11 - d.m12 * d.m12 > 0.0);
    // The a² of correction §7.1: a heavier offset changes m11 quadratically.
    let mut r = Robot::NOMINAL;
    r.a = 0.4;
    let d2 = Dynamics::of(&r);
    assert!(close(
        d2.m11 - d.m11,
        10.0 * 0.0225 / 4.0 * (0.16 - 0.04) / 0.09
    ));
}

#[test]
fn paper_slip_and_disturbance() {
    let s = Slip::paper(0.5, 2.0);
    let (sn, cs) = 0.5f64.sin_cos();
    assert_eq!(s.gamma_dot, [2.0 * (1.0 + sn), 2.0 * (1.0 + cs)]);
    assert_eq!(s.gamma_ddot, [2.0 * cs, -2.0 * sn]);
    assert_eq!((s.eta_dot, s.eta_ddot), (2.0 * sn, 2.0 * cs));
    assert_eq!(
        Slip::paper(1.0, 0.0),
        Slip {
            gamma_ddot: [0.0, -0.0],
            ..Slip::NONE
        }
    );
    let d = paper_disturbance(5.0, 0.5);
    assert_eq!(d, [0.5 * (1.0 + 1f64.sin()), 0.5 * (1.0 + 1f64.cos())]);
}

#[test]
fn wrap_and_difference() {
    assert_eq!(wrap(0.5), 0.5);
    assert!((wrap(3.5 * PI) + 0.5 * PI).abs() < 1e-12);
    assert!((wrap(-3.5 * PI) - 0.5 * PI).abs() < 1e-12);
    assert_eq!(difference(Some(1.0), 4.0, Some(9.0), 0.5), 8.0);
    assert_eq!(difference(None, 0.0, Some(1.0), 0.5), 2.0);
    assert_eq!(difference(Some(4.0), 9.0, None, 0.5), 10.0);
    assert_eq!(difference(None, 3.0, None, 1.0), 0.0);
}

/// Without slip and disturbance a straight line at constant speed needs no torque at all.
#[test]
fn a_straight_line_at_constant_speed_needs_zero_torque() {
    let line = builtin(
        "sine_lane",
        "[sine_lane]\namplitude_m = 0\nspeed_mps = 1.3\n",
    );
    let r = check(&line, 5.0, 1e-3, &nominal(), &no_slip, &no_disturbance);
    assert_eq!(r.torque_peak_nm, [0.0, 0.0]);
    assert!(r.torque.iter().all(|s| s.tau_nm == [0.0, 0.0]));
    assert_eq!(r.duration_s, 5.0);
    assert!((r.length_m - 6.5).abs() < 1e-9);
    assert!((r.speed_min_mps - 1.3).abs() < 1e-15 && (r.speed_max_mps - 1.3).abs() < 1e-15);
    assert_eq!(r.curvature_max_per_m, 0.0);
    assert_eq!(r.eta_dot_max_mps, 0.0);
    assert_eq!(r.slip_margin, f64::INFINITY);
    assert!(r.slip_feasible && r.slip_infeasible_from_s.is_none());
    assert!(r.feasible_at(Some(0.001)).feasible);
}

/// A circle without slip needs exactly B v (steady): τ = b_coeff·ω·(φ̇L, −φ̇R) with ω = v/R,
/// φ̇R,L = (v ± bω)/r.
#[test]
fn a_circle_without_slip_needs_exactly_b_v() {
    for (clockwise, sign) in [(false, 1.0), (true, -1.0)] {
        let c = builtin(
            "circle",
            &format!("[circle]\nradius_m = 2.0\nspeed_mps = 1.5\nclockwise = {clockwise}\n"),
        );
        let d = nominal();
        // 12 s: more than one lap, so θ crosses ±π and must be unwrapped.
        let r = check(&c, 12.0, 1e-3, &d, &no_slip, &no_disturbance);
        let w = sign * 1.5 / 2.0;
        let (pr, pl) = ((1.5 + d.b * w) / d.r, (1.5 - d.b * w) / d.r);
        let expect = [d.b_coeff * w * pl, -d.b_coeff * w * pr];
        assert_torque_everywhere(&r, expect, &format!("clockwise {clockwise}"));
        assert!((r.torque_peak_nm[0] - expect[0].abs()).abs() < 1e-7);
        assert!((r.torque_peak_nm[1] - expect[1].abs()).abs() < 1e-7);
        assert!((r.length_m - 18.0).abs() < 1e-9);
        assert!((r.curvature_max_per_m - 0.5).abs() < 1e-12);
        // The larger peak is the outer wheel's, and its time is the overall peak's.
        let big = if expect[0].abs() > expect[1].abs() {
            0
        } else {
            1
        };
        assert_eq!(big, if clockwise { 0 } else { 1 });
        assert_eq!(r.torque_peak_t_s, r.torque_peak_wheel_t_s[big]);
        // Verdicts: each wheel against half the limit.
        let (small, large) = (r.torque_peak_nm[1 - big], r.torque_peak_nm[big]);
        assert!(r.feasible_at(Some(2.0 * large * 1.001)).feasible);
        let v = r.feasible_at(Some(2.0 * large * 0.999));
        assert!(!v.feasible);
        let name = ["R", "L"][big];
        assert!(
            v.reason
                .starts_with(&format!("|τ_{name}| peaks at {large:.2} N·m at t = ")),
            "{}",
            v.reason
        );
        // Below both peaks: the right wheel, checked first, is named.
        let v = r.feasible_at(Some(2.0 * small * 0.999));
        assert!(v.reason.starts_with("|τ_R| peaks"), "{}", v.reason);
    }
}

/// Every term of (2) at once: a circle under constant slip, constant γ̈, η̈ and disturbance,
/// against the closed form.
#[test]
fn every_term_of_the_torque_against_the_closed_form() {
    let c = builtin("circle", "[circle]\nradius_m = 3.0\nspeed_mps = 2.0\n");
    let d = nominal();
    let slip = |_: f64| Slip {
        gamma_dot: [0.3, -0.1],
        gamma_ddot: [0.7, -1.1],
        eta_dot: 0.4,
        eta_ddot: 0.9,
    };
    let dist = |_: f64| [0.25, -0.6];
    let r = check(&c, 3.0, 1e-3, &d, &slip, &dist);
    let w = 2.0 / 3.0;
    let fwd = (4.0f64 - 0.16).sqrt();
    let lin = fwd - 0.5 * (0.3 - 0.1);
    let ang = d.b * (w - (0.3 + 0.1) / (2.0 * d.b));
    let (pr, pl) = ((lin + ang) / d.r, (lin - ang) / d.r);
    let expect = [
        d.b_coeff * w * pl
            + d.q1 * 0.7
            + d.q2 * -1.1
            + d.c_coeff * w * 0.4
            + d.g_coeff * 0.9
            + 0.25,
        -d.b_coeff * w * pr + d.q2 * 0.7 + d.q1 * -1.1 + d.c_coeff * w * 0.4
            - d.g_coeff * 0.9
            - 0.6,
    ];
    assert_torque_everywhere(&r, expect, "every term");
    assert!((r.eta_dot_max_mps - 0.4).abs() < 1e-15);
    assert!((r.slip_margin - 5.0).abs() < 1e-12);
    assert!(r.slip_feasible);
}

/// M v̇: speeding up in a straight line, v = 1 + t, needs (m11 + m12)/r per wheel.
#[test]
fn acceleration_needs_m_times_the_wheel_acceleration() {
    let text: String = std::iter::once("t,x,y,vx,vy,ax,ay\n".to_string())
        .chain((0..=30).map(|i| {
            let t = i as f64 * 0.1;
            format!("{t},{},0,{},0,1,0\n", t + 0.5 * t * t, 1.0 + t)
        }))
        .collect();
    let p = Path::from_csv("accel.csv", &text).unwrap();
    let d = nominal();
    let slip = |_: f64| Slip {
        gamma_dot: [0.2, 0.2],
        ..Slip::NONE
    };
    let r = check(&p, 3.0, 1e-3, &d, &slip, &no_disturbance);
    let expect = (d.m11 + d.m12) / d.r;
    for s in r.torque.iter().filter(|s| s.t_s > 0.01 && s.t_s < 2.99) {
        assert!(
            (s.tau_nm[0] - expect).abs() < 1e-6 && (s.tau_nm[1] - expect).abs() < 1e-6,
            "{s:?}"
        );
    }
    assert!((r.speed_min_mps - 1.0).abs() < 1e-12 && r.speed_min_t_s == 0.0);
    assert!((r.speed_max_mps - 4.0).abs() < 1e-12);
    assert!((r.length_m - 7.5).abs() < 1e-6);
}

/// The oval at full slip sits on the edge (speed 1 = max |η̇|): not slip-feasible.
#[test]
fn the_oval_at_full_slip_is_not_slip_feasible() {
    let oval = builtin("oval", "");
    let r = check(
        &oval,
        20.0,
        1e-3,
        &nominal(),
        &|t| Slip::paper(t, 1.0),
        &|t| paper_disturbance(t, 1.0),
    );
    assert!(!r.slip_feasible);
    assert!((r.slip_margin - 1.0).abs() < 1e-6, "{}", r.slip_margin);
    assert!((r.eta_dot_max_mps - 1.0).abs() < 1e-6);
    let v = r.feasible_at(None);
    assert!(!v.feasible);
    assert!(
        v.reason.starts_with("speed 1.00 m/s at t = "),
        "{}",
        v.reason
    );
    assert!(
        v.reason.ends_with(" s is below 1.05 × max |η̇| = 1.05 m/s"),
        "{}",
        v.reason
    );
    assert!(!r.feasible_at(Some(1e9)).feasible);
    // Without slip it is.
    let r = check(&oval, 20.0, 1e-3, &nominal(), &no_slip, &no_disturbance);
    assert!(r.slip_feasible && r.feasible_at(None).feasible);
}

/// Where |ẋ_D| < |η̇| the report says from when, and for how long.
#[test]
fn slip_faster_than_the_path_is_flagged() {
    let oval = builtin("oval", "");
    let r = under_paper_slip(&oval, 3.0, 1.2);
    // 1.2 |sin t| > 1 from t = asin(1/1.2) to π − asin(1/1.2).
    let t0 = (1.0f64 / 1.2).asin();
    let from = r.slip_infeasible_from_s.unwrap();
    assert!(from > t0 && from < t0 + 1.001e-3, "{from} vs {t0}");
    assert!(
        (r.slip_infeasible_s - (PI - 2.0 * t0)).abs() < 2.5e-3,
        "{}",
        r.slip_infeasible_s
    );
    let v = r.feasible_at(None);
    assert!(
        v.reason
            .contains(&format!("; |ẋ_D| < |η̇| from t = {from:.2} s (")),
        "{}",
        v.reason
    );
    assert!(
        v.reason.ends_with(" s in all): no exact tracking there"),
        "{}",
        v.reason
    );
    assert!(r
        .torque
        .iter()
        .all(|s| s.tau_nm.iter().all(|x| x.is_finite())));
}

/// A 2 m circle at 1.5 m/s is slip-feasible under the paper's slip (1.5 ≥ 1.05).
#[test]
fn a_two_metre_circle_at_one_and_a_half_is_slip_feasible() {
    let c = builtin("circle", "");
    let r = check(&c, 30.0, 1e-3, &nominal(), &|t| Slip::paper(t, 1.0), &|t| {
        paper_disturbance(t, 1.0)
    });
    assert!(r.slip_feasible);
    assert!((r.slip_margin - 1.5).abs() < 1e-6);
    let v = r.feasible_at(None);
    assert!(v.feasible);
    assert_eq!(
        v.reason,
        "speed ≥ 1.05 × max |η̇| (min 1.50 m/s, max |η̇| 1.00 m/s); no torque limit given"
    );
    let peak = r.torque_peak_nm[0].max(r.torque_peak_nm[1]);
    assert!(peak > 0.5 && peak < 50.0, "{peak}");
    let v = r.feasible_at(Some(2.0 * peak + 0.1));
    assert!(v.feasible);
    assert!(
        v.reason.contains(&format!(
            "; peak |τ| {peak:.2} N·m at t = {:.2} s ≤ L/2 = ",
            r.torque_peak_t_s
        )),
        "{}",
        v.reason
    );
    for bad in [0.0, -1.0, f64::NAN] {
        let v = r.feasible_at(Some(bad));
        assert!(
            !v.feasible && v.reason.contains("is not a positive number"),
            "{}",
            v.reason
        );
    }
}

/// The first and last 50 ms do not count towards the peaks.
#[test]
fn the_first_and_last_fifty_milliseconds_are_ignored() {
    let line = builtin("sine_lane", "[sine_lane]\namplitude_m = 0\n");
    let spike = |at: f64| {
        move |t: f64| {
            if (t - at).abs() < 1e-6 {
                [100.0, -200.0]
            } else {
                [0.0, 0.0]
            }
        }
    };
    let peaks = |at: f64| check(&line, 1.0, 1e-3, &nominal(), &no_slip, &spike(at)).torque_peak_nm;
    assert_eq!(peaks(0.049), [0.0, 0.0]);
    assert_eq!(peaks(0.951), [0.0, 0.0]);
    assert_eq!(peaks(0.05), [100.0, 200.0]);
    assert_eq!(peaks(0.95), [100.0, 200.0]);
    let r = check(&line, 1.0, 1e-3, &nominal(), &no_slip, &spike(0.5));
    assert_eq!(r.torque_peak_wheel_t_s, [0.5, 0.5]);
    assert_eq!(r.torque_peak_t_s, 0.5);
    // A run too short to leave anything after the edges counts every step.
    let r = check(&line, 0.08, 1e-3, &nominal(), &no_slip, &spike(0.01));
    assert_eq!(r.torque_peak_nm, [100.0, 200.0]);
    // NaN torque is a peak that stays, and fails the verdict.
    let nan = |t: f64| if t < 0.5 { [f64::NAN, 0.0] } else { [1.0, 0.0] };
    let r = check(&line, 1.0, 1e-3, &nominal(), &no_slip, &nan);
    assert!(r.torque_peak_nm[0].is_nan());
    assert!(!r.feasible_at(Some(100.0)).feasible);
}

#[test]
fn grid_decimation_and_bad_arguments() {
    let line = builtin("sine_lane", "[sine_lane]\namplitude_m = 0\n");
    let r = check(&line, 2.0, 1e-3, &nominal(), &no_slip, &no_disturbance);
    assert_eq!(r.torque.len(), 201);
    assert_eq!(r.torque[1].t_s, 0.01);
    let r = check(&line, 2.0, 0.02, &nominal(), &no_slip, &no_disturbance);
    assert_eq!((r.torque.len(), r.dt_s), (101, 0.02));
    let r = check(&line, 1.0, -1.0, &nominal(), &no_slip, &no_disturbance);
    assert_eq!((r.dt_s, r.duration_s, r.torque.len()), (1e-3, 1.0, 101));
    let r = check(
        &line,
        f64::NAN,
        f64::NAN,
        &nominal(),
        &no_slip,
        &no_disturbance,
    );
    assert_eq!((r.dt_s, r.duration_s, r.torque.len()), (1e-3, 0.0, 1));
    assert_eq!(r.length_m, 0.0);
    let r = check(&line, -3.0, 1e-3, &nominal(), &no_slip, &no_disturbance);
    assert_eq!(r.duration_s, 0.0);
    // A run longer than MAX_STEPS points is cut there.
    let r = check(&line, 1e9, 0.01, &nominal(), &no_slip, &no_disturbance);
    assert_eq!(r.duration_s, (MAX_STEPS - 1) as f64 * 0.01);
    // And the series is thinned to at most MAX_SERIES entries.
    let every = MAX_STEPS.div_ceil(MAX_SERIES);
    assert_eq!(r.torque.len(), MAX_STEPS.div_ceil(every));
    assert_eq!(r.torque[1].t_s, every as f64 * 0.01);
    let r = check(&line, 1000.0, 0.01, &nominal(), &no_slip, &no_disturbance);
    assert_eq!(r.torque.len(), 50_001);
    let r = check(
        &line,
        (MAX_SERIES - 1) as f64 * 0.5,
        0.5,
        &nominal(),
        &no_slip,
        &no_disturbance,
    );
    assert_eq!(r.torque.len(), MAX_SERIES);
}

/// The heart's cusps: zero speed; with slip, the figures say it cannot be followed.
#[test]
fn the_heart_under_slip_is_infeasible_and_its_curvature_large() {
    let heart = builtin("heart", "");
    let r = under_paper_slip(&heart, 40.0, 1.0);
    assert!(r.speed_min_mps < 1e-12 && r.speed_min_t_s == 0.0);
    assert!(!r.slip_feasible && r.slip_infeasible_from_s.is_some());
    assert!(r.curvature_max_per_m > 10.0);
    assert!(r.speed_max_mps > 2.0);
}
