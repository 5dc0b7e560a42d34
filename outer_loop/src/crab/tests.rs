use super::*;

fn params() -> CrabParams {
    CrabParams {
        tau_s: 0.02,
        max_angle_rad: 0.8,
        min_speed_mps: 0.1,
        full_speed_mps: 0.4,
        flip_angle_rad: 1.7,
        lead_filter_s: 0.0,
        flip_blend_s: 0.0,
        fade_s: 0.0,
        fade_in_angle_rad: std::f64::consts::PI,
        reverse_angle_rad: std::f64::consts::FRAC_PI_2,
    }
}

/// Moves `pose` over `dt` at the body velocity (fwd, lat) and yaw rate ω: the exact arc
/// (its chord points along the mid heading).
fn advance(pose: &mut [f64; 3], fwd: f64, lat: f64, omega: f64, dt: f64) {
    let th = pose[2];
    let mid = th + 0.5 * omega * dt;
    let chord = if omega.abs() > 0.0 {
        2.0 * (0.5 * omega * dt).sin() / omega
    } else {
        dt
    };
    let (s, c) = mid.sin_cos();
    pose[0] += chord * (c * fwd - s * lat);
    pose[1] += chord * (s * fwd + c * lat);
    pose[2] = th + omega * dt;
}

/// The oval's smooth branch: M's velocity turns at 1 rad/s in the body frame, α = t, from
/// 1.2 rad on through ±90° to 2.4 rad. `update_reversing` follows it past max_angle (0.8),
/// reverses exactly once, where α passes flip_angle (1.7), to α − π, with the rate
/// continuous; `update_in` holds at the last angle within max_angle instead.
#[test]
fn reversing_follows_the_smooth_branch_through_ninety_degrees() {
    let dt = 0.002;
    let mut est = CrabEstimator::new(params());
    let mut held = CrabEstimator::new(params());
    let mut pose = [0.0, 0.0, 0.0];
    let (mut s, mut reversals) = (1.0f64, 0);
    let mut prev_rate: Option<f64> = None;
    for i in 0..600 {
        let alpha = 1.2 + i as f64 * dt;
        let (a, rev) = est.update_reversing(pose, dt, s);
        let h = held.update_in(pose, dt, 1.0);
        if rev {
            reversals += 1;
            s = -s;
            assert!(alpha > 1.7, "reversed at {alpha}");
        }
        if i > 200 {
            // Filtered (τ = 20 ms): α̂ lags the true α by about τ·α̇.
            let want = if s > 0.0 {
                alpha
            } else {
                alpha - std::f64::consts::PI
            };
            assert!(
                (a.alpha - want + 0.02).abs() < 2e-3,
                "{alpha}: α̂ {}",
                a.alpha
            );
            assert!((a.rate - 1.0).abs() < 0.05, "rate {}", a.rate);
            if let Some(r) = prev_rate {
                assert!((a.rate - r).abs() < 1e-3, "rate jumps at {alpha}");
            }
            prev_rate = Some(a.rate);
            assert!(
                h.alpha.abs() <= 0.8 + 1e-12,
                "update_in holds within max_angle"
            );
        }
        advance(&mut pose, alpha.cos(), alpha.sin(), -0.5, dt);
    }
    assert_eq!(reversals, 1);
    assert!(est.yaw_rate().is_some_and(|w| (w + 0.5).abs() < 1e-9));
}

/// The lead: M's velocity turns steadily at 1 rad/s in the body frame (α = t + 0.2, as on the
/// oval). Without it α̂ lags by τ·α̇ (20 mrad); with it (`lead_filter_s` = 0.1 s) the lag is
/// gone once the rate filter has settled, and the rate returned is still α̂'s rate.
#[test]
fn the_lead_cancels_the_filter_lag_of_a_steadily_turning_velocity() {
    let dt = 0.002;
    let base = CrabParams {
        max_angle_rad: 1.5,
        ..params()
    };
    let lead = CrabParams {
        lead_filter_s: 0.1,
        ..base
    };
    let (mut plain, mut led) = (CrabEstimator::new(base), CrabEstimator::new(lead));
    let mut pose = [0.0, 0.0, 0.0];
    let mut prev: Option<f64> = None;
    for i in 0..600 {
        let alpha = 0.2 + i as f64 * dt;
        let (p, l) = (plain.update(pose, dt), led.update(pose, dt));
        if let Some(a0) = prev.filter(|_| i > 1) {
            // The rate returned is the led angle's own, also while the rate filter settles.
            let fd = (l.alpha - a0) / dt;
            assert!((l.rate - fd).abs() < 1e-6, "{i}: rate {} vs {fd}", l.rate);
        }
        prev = Some(l.alpha);
        if i > 500 {
            // α̂ is the angle measured over the last step, whose midpoint was dt/2 ago.
            let want = alpha - 0.5 * dt;
            assert!(
                (p.alpha - (want - 0.02)).abs() < 2e-3,
                "plain α̂ {}",
                p.alpha
            );
            assert!(
                (l.alpha - want).abs() < 1e-3,
                "led α̂ {} want {want}",
                l.alpha
            );
            assert!((l.rate - 1.0).abs() < 0.01, "rate {}", l.rate);
        }
        advance(&mut pose, alpha.cos(), alpha.sin(), 0.0, dt);
    }
    // A sample without elapsed time changes nothing: the same led angle, no rate.
    let before = led.update(pose, dt);
    let still = led.update(pose, 0.0);
    assert_eq!(still.alpha, before.alpha, "dt = 0 keeps the lead");
    assert_eq!(still.rate, 0.0);
    // A change of direction restarts α̂ from 0 and drops the rate the lead had.
    let turned = led.update_in(pose, dt, -1.0);
    assert!(turned.alpha.abs() < 1e-12, "restarted: {}", turned.alpha);
    assert_eq!(turned.rate, 0.0);
}

/// The on-track weight: without `fade_s` always (1, 0); with it, 0 while far (start), then
/// w = 3p² − 2p³ with p rising at 1/fade_s once within l (w = 1/2 at half the fade time, its
/// rate 0 at the start and at the end), held between l and 2l, falling beyond 2l; the rate
/// returned is the change over the step.
#[test]
fn the_rotation_fades_in_on_track_and_out_off_it() {
    let dt = 0.004;
    let mut off = CrabEstimator::new(params());
    assert_eq!(off.fade(5.0, 0.1, dt), (1.0, 0.0));
    let mut est = CrabEstimator::new(CrabParams {
        fade_s: 0.2,
        ..params()
    });
    assert_eq!(est.fade(0.5, 0.1, dt), (0.0, 0.0));
    let mut w = 0.0;
    let mut rates = Vec::new();
    for _ in 0..25 {
        let (next, rate) = est.fade(0.05, 0.1, dt);
        assert!((rate - (next - w) / dt).abs() < 1e-12);
        rates.push(rate);
        w = next;
    }
    assert!((w - 0.5).abs() < 1e-12, "w = {w} at half the fade");
    assert!(
        rates[0] < 0.1 * rates[24],
        "the rate starts near 0: {rates:?}"
    );
    let (held, _) = est.fade(0.15, 0.1, dt);
    assert!(held > w, "between l and 2l it keeps heading for 1");
    for _ in 0..40 {
        est.fade(0.05, 0.1, dt);
    }
    assert_eq!(
        est.fade(0.05, 0.1, dt),
        (1.0, 0.0),
        "settled at 1 with no rate"
    );
    let (out, rate) = est.fade(0.25, 0.1, dt);
    assert!(out < 1.0 && rate < 0.0, "beyond 2l it fades out");
    assert_eq!(est.fade(0.25, 0.1, 0.0), (out, 0.0), "no time, no change");
}

/// The fade-in waits for a calm estimate: a robot on track (|e_P| < l) that moves at 0.6 rad
/// off its heading, as it coasts sideways after a stall, does not get the rotation while
/// `fade_in_angle_rad` = 0.5; with 0.7 it does. Fading out does not wait.
#[test]
fn the_rotation_fades_in_only_at_a_calm_angle() {
    let dt = 0.004;
    let run = |gate: f64| {
        let mut est = CrabEstimator::new(CrabParams {
            fade_s: 0.2,
            fade_in_angle_rad: gate,
            max_angle_rad: 1.2,
            ..params()
        });
        let mut pose = [0.0, 0.0, 0.3];
        let (sin, cos) = 0.6f64.sin_cos();
        // The first sample only starts the differences: no estimate yet to judge.
        est.update_in(pose, dt, 1.0);
        advance(&mut pose, cos, sin, 0.0, dt);
        let mut w = 0.0;
        for _ in 0..200 {
            let a = est.update_in(pose, dt, 1.0);
            w = est.fade(0.05, 0.1, dt).0;
            assert!(a.alpha.abs() < 0.6 + 1e-9);
            advance(&mut pose, cos, sin, 0.0, dt);
        }
        assert!((est.update_in(pose, dt, 1.0).alpha - 0.6).abs() < 1e-6);
        (est, w)
    };
    let (mut gated, w) = run(0.5);
    assert_eq!(w, 0.0, "|α̂| = 0.6 > 0.5: no fade-in");
    let (mut open, w) = run(0.7);
    assert_eq!(w, 1.0, "|α̂| = 0.6 < 0.7: faded in");
    assert!(open.fade(0.25, 0.1, dt).0 < 1.0, "beyond 2l it fades out");
    assert_eq!(gated.fade(0.15, 0.1, dt).0, 0.0, "held between l and 2l");
}

/// A change of direction with the lead on: the estimate restarts at the angle measured from
/// the new direction of travel, with no lead (the rate filter restarts too). Here the robot
/// moves at 0.3 rad from straight backwards: held forwards (beyond max_angle), −0.3 rad
/// once it drives backwards.
#[test]
fn a_change_of_direction_restarts_the_lead() {
    let dt = 0.004;
    let mut est = CrabEstimator::new(CrabParams {
        lead_filter_s: 0.1,
        ..params()
    });
    let mut pose = [0.0, 0.0, 0.0];
    let (fwd, lat) = (-(0.3f64.cos()), 0.3f64.sin());
    for _ in 0..50 {
        let a = est.update_in(pose, dt, 1.0);
        assert_eq!(a.alpha, 0.0, "held beyond max_angle");
        advance(&mut pose, fwd, lat, 0.0, dt);
    }
    let back = est.update_in(pose, dt, -1.0);
    assert!((back.alpha + 0.3).abs() < 1e-9, "α̂ = {}", back.alpha);
}

/// α̂ never passes flip_angle: no reversal, the same estimate as `update_in` while within
/// max_angle.
#[test]
fn reversing_without_reaching_the_flip_angle_changes_nothing() {
    let dt = 0.004;
    let mut a = CrabEstimator::new(params());
    let mut b = CrabEstimator::new(params());
    let mut pose = [0.0, 0.0, 0.3];
    for _ in 0..300 {
        let (x, rev) = a.update_reversing(pose, dt, 1.0);
        assert!(!rev);
        assert_eq!(x, b.update_in(pose, dt, 1.0));
        advance(&mut pose, 1.0, 0.5, 0.3, dt);
    }
}

/// A robot driving forward at 1 m/s while it slips sideways at a known 0.4 m/s, turning
/// at 0.5 rad/s: the estimate converges to atan2(0.4, 1).
#[test]
fn known_lateral_velocity_gives_its_crab_angle() {
    let (fwd, lat, omega, dt) = (1.0, 0.4, 0.5, 0.004);
    let mut est = CrabEstimator::new(params());
    let mut pose = [0.0, 0.0, 0.3];
    let mut last = CrabAngle::default();
    for _ in 0..200 {
        last = est.update(pose, dt);
        advance(&mut pose, fwd, lat, omega, dt);
    }
    let want = f64::atan2(lat, fwd);
    assert!(
        (last.alpha - want).abs() < 1e-9,
        "α̂ = {}, want {want}",
        last.alpha
    );
    assert!(last.rate.abs() < 1e-6, "steady: rate {}", last.rate);
    let v = est.velocity().unwrap();
    // The chord of an arc is sin(x)/x of its length (x = ωΔt/2): speeds to 2e-7.
    assert!((v[0] - fwd).abs() < 1e-6 && (v[1] - lat).abs() < 1e-6);
}

/// No lateral slip: the robot moves along its heading, on a curve: α̂ stays 0 to rounding.
#[test]
fn no_slip_gives_zero() {
    let mut est = CrabEstimator::new(params());
    let (mut x, mut y, mut th) = (0.0f64, 0.0f64, 0.0f64);
    let (v, omega, dt) = (0.8, 1.3, 0.004);
    for _ in 0..500 {
        let a = est.update([x, y, th], dt);
        assert!(a.alpha.abs() < 1e-9, "α̂ = {}", a.alpha);
        let mid = th + 0.5 * omega * dt;
        let chord = 2.0 * (0.5 * omega * dt).sin() / omega * v;
        x += chord * mid.cos();
        y += chord * mid.sin();
        th += omega * dt;
    }
}

/// The filter: a step in lateral velocity reaches 1 − e^{−t/τ} of its crab angle's tangent,
/// whatever the step length.
#[test]
fn low_pass_is_first_order_at_any_step() {
    for dt in [0.001, 0.004, 0.02] {
        let p = params();
        let mut est = CrabEstimator::new(p);
        let mut pose = [0.0, 0.0, 0.0];
        // Forward 1 m/s to settle the filter.
        for _ in 0..200 {
            est.update(pose, dt);
            pose[0] += dt;
        }
        // Then a lateral 0.5 m/s.
        let n = (0.02 / dt).round() as usize; // one time constant
        for _ in 0..n {
            pose[0] += dt;
            pose[1] += 0.5 * dt;
            est.update(pose, dt);
        }
        let v = est.velocity().unwrap();
        let want = 0.5 * (1.0 - (-1.0f64).exp());
        assert!(
            (v[1] - want).abs() < 1e-9,
            "dt {dt}: v_lat {} vs {want}",
            v[1]
        );
    }
}

/// Driving backwards (heading opposite to the motion) the angle is measured from the
/// direction of travel: a backwards robot that slips to its right (its left as it travels)
/// has the same crab angle as a forwards one slipping to its left.
#[test]
fn backwards_crab_angle_is_measured_from_the_direction_of_travel() {
    let mut est = CrabEstimator::new(params());
    let dt = 0.004;
    let mut pose = [0.0, 0.0, std::f64::consts::PI];
    let mut a = CrabAngle::default();
    for _ in 0..100 {
        a = est.update_in(pose, dt, -1.0);
        // Moving +x at 1 m/s while heading −x, and +y at 0.3 m/s.
        pose[0] += dt;
        pose[1] += 0.3 * dt;
    }
    assert!(
        (a.alpha - f64::atan2(0.3, 1.0)).abs() < 1e-9,
        "α̂ = {}",
        a.alpha
    );
}

/// A held estimate that follows M's velocity again (the reference reaching full speed,
/// `update_reversing`) jumps to the velocity's direction; that jump is no motion and is
/// not reported as a rate (its rate fed D' and v1: 336 rad/s asked at a heart's cusp, and
/// the direction then reversed back and forth for three steps). M moving steadily
/// sideways: the rate is 0 while held and 0 after the jump.
#[test]
fn a_held_estimate_that_follows_again_jumps_without_a_rate() {
    let mut est = CrabEstimator::new(params());
    let dt = 0.004;
    let mut p = [0.0, 0.0, 0.0];
    est.update(p, dt);
    for _ in 0..300 {
        p[1] += 1.0 * dt; // 1 m/s to the left of the heading: π/2, beyond the 0.8 bound.
        est.update(p, dt);
    }
    let held = est.update(p, dt);
    assert!(held.alpha <= 0.8, "held at the bound: {held:?}");
    p[1] += dt;
    let (a, reversed) = est.update_reversing(p, dt, 1.0);
    assert!(!reversed, "π/2 is within flip_angle 1.7");
    assert!(
        (a.alpha - std::f64::consts::FRAC_PI_2).abs() < 1e-3,
        "{a:?}"
    );
    assert!(a.rate.abs() < 1e-6, "the jump is no rate: {a:?}");
    p[1] += dt;
    let (b, _) = est.update_reversing(p, dt, 1.0);
    assert!(b.rate.abs() < 1e-6, "{b:?}");
}

#[test]
fn held_beyond_the_bound_and_at_low_speed_and_first_pose_is_zero() {
    let mut est = CrabEstimator::new(params());
    assert_eq!(est.update([0.0, 0.0, 0.0], 0.004).alpha, 0.0, "first pose");
    // 0.6 rad of crab (below the 0.8 bound): taken. The first direction of M's velocity
    // is a value, not a motion: no rate (from the initial 0 it would be 150 rad/s).
    let (c, s) = (0.6f64.cos(), 0.6f64.sin());
    let a = est.update([0.004 * c, 0.004 * s, 0.0], 0.004);
    assert!((a.alpha - 0.6).abs() < 1e-12);
    assert_eq!(a.rate, 0.0);
    // Then pure sideways motion (atan2 = π/2, beyond the bound): held, not clipped.
    let mut p = [0.004 * c, 0.004 * s, 0.0];
    let mut last = a;
    for _ in 0..200 {
        p[1] += 0.004;
        last = est.update(p, 0.004);
    }
    assert!(
        est.velocity().unwrap()[0] < 0.01,
        "the filter has turned sideways"
    );
    // It followed the turn up to the bound, then held (no jump to the clip or beyond).
    let held = last.alpha;
    assert!(held > 0.7 && held <= 0.8, "α̂ = {held}");
    assert_eq!(last.rate, 0.0);
    // Standing still: the filtered speed decays below 0.1 m/s; α̂ is held.
    for _ in 0..1000 {
        last = est.update(p, 0.004);
    }
    assert_eq!(last.alpha, held, "held");
    assert!(est.velocity().unwrap()[1] < 0.1);
    // No time passed: nothing changes.
    assert_eq!(est.update([5.0, 5.0, 1.0], 0.0).alpha, held);
}

/// The heading wraps at ±π between two poses (measured headings are in (−π, π]): the mid
/// heading is taken across the wrap, so a robot driving straight along θ ≈ π without slip
/// still has α̂ = 0 and its forward speed positive.
#[test]
fn heading_wrap_between_poses_is_not_a_turn() {
    let mut est = CrabEstimator::new(params());
    let dt = 0.004;
    let pi = std::f64::consts::PI;
    // Turning slowly through θ = π while moving along the heading at 1 m/s.
    let mut th: f64 = pi - 0.02;
    let (mut x, mut y) = (0.0, 0.0);
    for _ in 0..20 {
        let wrapped = if th > pi { th - 2.0 * pi } else { th };
        let a = est.update([x, y, wrapped], dt);
        assert!(a.alpha.abs() < 1e-6, "θ = {th}: α̂ = {}", a.alpha);
        let mid = th + 0.001;
        x += dt * mid.cos();
        y += dt * mid.sin();
        th += 0.002;
    }
    assert!(th > pi + 0.01, "the heading did cross π");
    let v = est.velocity().unwrap();
    assert!((v[0] - 1.0).abs() < 1e-3 && v[1].abs() < 1e-3, "{v:?}");
}

/// A sample without elapsed time (dt = 0, negative or NaN) changes nothing: not the
/// estimate, not its rate (0, never 0/0), not the filtered velocity, and it does not become
/// the pose the next difference starts from.
#[test]
fn samples_without_elapsed_time_are_ignored_entirely() {
    let dt = 0.004;
    let run = |bad: Option<f64>| {
        let mut est = CrabEstimator::new(params());
        let (c, s) = (0.3f64.cos(), 0.3f64.sin());
        let mut p = [0.0, 0.0, 0.0];
        for _ in 0..50 {
            est.update(p, dt);
            p[0] += dt * c;
            p[1] += dt * s;
        }
        let before = (est.update(p, dt), est.velocity());
        if let Some(b) = bad {
            let a = est.update([5.0, -5.0, 1.0], b);
            assert_eq!(a.alpha, before.0.alpha, "dt = {b}");
            assert_eq!(a.rate, 0.0, "dt = {b}");
            assert_eq!(est.velocity(), before.1, "dt = {b}");
        }
        p[0] += dt * c;
        p[1] += dt * s;
        (est.update(p, dt), est.velocity())
    };
    let clean = run(None);
    for bad in [0.0, -dt, f64::NAN, f64::INFINITY] {
        assert_eq!(run(Some(bad)), clean, "dt = {bad}");
    }
    assert!((clean.0.alpha - 0.3).abs() < 1e-9);
}
