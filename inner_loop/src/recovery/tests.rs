use super::*;
use crate::DobVelocity;
use msgs::config::RobotParams;

fn v(a: f64, b: f64) -> Vector2<f64> {
    Vector2::new(a, b)
}

/// Without a limit the whole extra rate; with one, the largest s that keeps each wheel within
/// it (each sign of g), 0 where (19) is already beyond it, and the lesser of the two wheels.
#[test]
fn headroom_is_the_largest_rate_within_the_limit() {
    assert_eq!(headroom(v(50.0, -70.0), v(3.0, -2.0), 18.0, None), 18.0);
    // g > 0: τ₁ − s g ≥ −l, s ≤ (τ₁ + l)/g = (4 + 20)/2 = 12; the other wheel has g = 0.
    assert_eq!(headroom(v(4.0, 1.0), v(2.0, 0.0), 18.0, Some(20.0)), 12.0);
    // g < 0: τ₁ − s g ≤ l, s ≤ (τ₁ − l)/g = (−6 − 20)/(−2) = 13.
    assert_eq!(headroom(v(-6.0, 1.0), v(-2.0, 0.0), 18.0, Some(20.0)), 13.0);
    // Room for more than s_max: s_max.
    assert_eq!(headroom(v(1.0, 1.0), v(0.1, -0.1), 18.0, Some(20.0)), 18.0);
    // The lesser of the two wheels: 12 (right) against (1 − 20)/(−1) = 19 (left) → 12; and
    // 19 once the right wheel has room for all.
    assert_eq!(headroom(v(4.0, 1.0), v(2.0, -1.0), 18.0, Some(20.0)), 12.0);
    assert_eq!(headroom(v(4.0, 1.0), v(0.0, -1.0), 30.0, Some(20.0)), 19.0);
    // (19) beyond the limit on one wheel: no recovery, whatever the other.
    assert_eq!(headroom(v(20.5, 0.0), v(-1.0, 0.0), 18.0, Some(20.0)), 0.0);
    assert_eq!(headroom(v(0.0, -20.5), v(0.0, 1.0), 18.0, Some(20.0)), 0.0);
    // Exactly at the limit is within it: s = 0 from that wheel's bound, not from the rule.
    assert_eq!(headroom(v(20.0, 0.0), v(-1.0, 0.0), 18.0, Some(20.0)), 0.0);
    assert_eq!(headroom(v(20.0, 0.0), v(1.0, 0.0), 18.0, Some(20.0)), 18.0);
}

/// A recovery no faster than C1 is none; otherwise it lasts [`TIME_CONSTANTS`]/C_r after a
/// start, subtracts s·M e inside, counts the time given, and gives τ₁ itself outside.
#[test]
fn the_window_lasts_five_time_constants_of_the_recovery_rate() {
    for c in [1.0, 2.0] {
        let mut none = Recovery::new(2.0, c);
        assert_eq!(none, Recovery::NONE);
        none.start();
        assert!(!none.active());
        assert_eq!(
            none.apply(v(1.0, 2.0), v(3.0, 4.0), None, 0.001),
            v(1.0, 2.0)
        );
    }
    let mut r = Recovery::new(2.0, 20.0);
    assert!(!r.active(), "not before a restart");
    assert_eq!(r.apply(v(1.0, 2.0), v(3.0, 4.0), None, 0.001), v(1.0, 2.0));
    r.start();
    assert!(r.active());
    // Inside: τ₁ − 18·M e.
    assert_eq!(r.apply(v(1.0, 2.0), v(0.5, -0.25), None, 0.0), v(-8.0, 6.5));
    // The time given is counted: 0.25 s in all.
    let mut steps = 0;
    while r.active() {
        r.apply(v(1.0, 2.0), v(0.5, -0.25), None, 0.001);
        steps += 1;
        assert!(steps < 1000);
    }
    assert!((250..=251).contains(&steps), "{steps} steps of 1 ms");
    assert_eq!(
        r.apply(v(1.0, 2.0), v(0.5, -0.25), None, 0.001),
        v(1.0, 2.0)
    );
    // A second start opens it again, limited by the torque limit.
    r.start();
    assert_eq!(
        r.apply(v(4.0, 1.0), v(2.0, 0.0), Some(20.0), 0.001),
        v(4.0 - 24.0, 1.0)
    );
}

/// The nominal error model of (19), `ė = −M⁻¹B e + M⁻¹τ` (no disturbance), from an error of
/// 1 rad/s per wheel left by a gap: with the recovery e decays at C_r = 20/s (e⁻² after 0.1 s),
/// without it at C1 = 2/s; the first step's Δt (the gap) does not shorten the window; and
/// without a restart the two laws give the same torque to the bit.
#[test]
fn after_a_restart_the_error_decays_at_the_recovery_rate() {
    let p = RobotParams::default();
    let c = msgs::robot::coeffs(&p);
    let m = nalgebra::Matrix2::new(c.m11, c.m12, c.m12, c.m11);
    let m_inv = m.try_inverse().unwrap();
    let run = |recover: f64, resume: bool| -> (f64, f64) {
        let mut ctl = DobVelocity::new(p, 2.0, 200.0, None).with_recovery(recover);
        let v_d = [2.0, 2.0];
        for _ in 0..50 {
            ctl.step(v_d, v_d, 1e-3);
        }
        if resume {
            ctl.resume();
        }
        let mut w = Vector2::new(3.0, 3.0);
        // The first step after the gap comes 30 ms after the last.
        let out = ctl.step(w.into(), v_d, 0.03);
        let (tau0, mut tau) = (out.tau[0], Vector2::from(out.tau));
        for _ in 0..100 {
            // Equal wheel speeds: B = 0.
            w += m_inv * tau * 1e-3;
            tau = Vector2::from(ctl.step(w.into(), v_d, 1e-3).tau);
        }
        (w[0] - v_d[0], tau0)
    };
    let (fast, _) = run(20.0, true);
    let (slow, _) = run(2.0, true);
    assert!(
        (fast - (-2.0f64).exp()).abs() < 0.03,
        "with the recovery: {fast}"
    );
    assert!((slow - (-0.2f64).exp()).abs() < 0.03, "without: {slow}");
    assert_eq!(run(20.0, false), run(2.0, false), "no restart, no change");
}
