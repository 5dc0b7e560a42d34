use super::math::wrap;
use super::*;
use crate::test_support::{at, steady};
use std::f64::consts::PI;

fn robot() -> RobotParams {
    RobotParams::default()
}

/// The law at its defaults for [`robot`], without a torque limit.
fn unlimited() -> SlipLaw {
    SlipLaw::new(&robot(), None, SlipParams::default())
}

/// Kinematics (1) with constant body velocities, integrated exactly (circular arc).
fn advance(pose: [f64; 3], fwd: f64, lat: f64, w: f64, dt: f64) -> [f64; 3] {
    // Integrate in small steps (RK-free: exact for constant ω via substeps).
    let n = 1000;
    let h = dt / n as f64;
    let mut p = pose;
    for _ in 0..n {
        let th = p[2] + 0.5 * w * h;
        let (s, c) = th.sin_cos();
        p[0] += (fwd * c - lat * s) * h;
        p[1] += (fwd * s + lat * c) * h;
        p[2] += w * h;
    }
    p
}

/// No slip, M on D facing the tangent, wheels at the reference's own speeds: v_d is the
/// kinematic wheel speeds of the reference, (|ẋ_D| ± bψ̇)/r.
#[test]
fn no_slip_exact_start_gives_kinematic_wheel_speeds() {
    let rp = robot();
    // A circle of radius 2 at 1.5 m/s, counter-clockwise, at its start point (2, 0).
    let (rad, v) = (2.0, 1.5);
    let r = RefSample {
        p: [rad, 0.0],
        v: [0.0, v],
        a: [-v * v / rad, 0.0],
    };
    let psi_rate = v / rad;
    let want = [(v + rp.b * psi_rate) / rp.r, (v - rp.b * psi_rate) / rp.r];
    let mut law = unlimited();
    let m = at([rad, 0.0, PI / 2.0], want);
    let got = law.step(&r, &m, 0.004);
    assert!(
        (got[0] - want[0]).abs() < 1e-9 && (got[1] - want[1]).abs() < 1e-9,
        "{got:?} vs {want:?}"
    );
    assert_eq!(law.direction(), 1.0);
}

/// A known constant slip (γ̄, η̇, γ_ω) is recovered from the poses and wheel speeds.
#[test]
fn estimator_recovers_a_constant_slip() {
    let rp = robot();
    let (g_fwd, eta, g_yaw) = (0.7, -0.4, 0.3);
    let wheels = [5.0, 3.0];
    let odo_fwd = rp.r * (wheels[0] + wheels[1]) / 2.0;
    let odo_yaw = rp.r * (wheels[0] - wheels[1]) / (2.0 * rp.b);
    let mut law = unlimited();
    let mut pose = [0.3, -0.2, 3.0]; // near +π: the heading wraps on the way
    let r = steady([0.0, 0.0], [1.0, 0.0]);
    let dt = 0.004;
    for _ in 0..200 {
        law.step(&r, &at([pose[0], pose[1], wrap(pose[2])], wheels), dt);
        pose = advance(pose, odo_fwd + g_fwd, eta, odo_yaw + g_yaw, dt);
    }
    let est = law.slip_estimate();
    assert!((est[0] - g_fwd).abs() < 1e-4, "{est:?}");
    assert!((est[1] - eta).abs() < 1e-4, "{est:?}");
    assert!((est[2] - g_yaw).abs() < 1e-4, "{est:?}");
}

/// Signs: the robot at rest 0.3 m to the right of a reference going +x at 1 m/s, no slip:
/// it drives forward and turns left (ω > 0: φ̇R > φ̇L).
#[test]
fn off_to_the_right_it_turns_left_and_drives_forward() {
    let rp = robot();
    let p = SlipParams {
        wheel_accel_max: 1e9,
        ..Default::default()
    };
    let mut law = SlipLaw::new(&rp, None, p);
    let r = steady([0.0, 0.0], [1.0, 0.0]);
    let v = law.step(&r, &at([0.0, -0.3, 0.0], [0.0; 2]), 0.004);
    assert!(v[0] > v[1], "{v:?}");
    assert!(v[0] + v[1] > 0.0, "{v:?}");
}

/// Closed loop on the kinematics (1) with an ideal inner loop (wheels = v_d) and a constant
/// slip (γ̄, η̇, γ_ω), the lateral slip to the left: on a straight +x reference at 1 m/s the
/// robot takes the crab heading to the right, θ = −asin(η̇/|ẋ_D|), and M converges onto D.
#[test]
fn constant_slip_closed_loop_takes_the_crab_heading_and_converges() {
    let rp = robot();
    let mut law = unlimited();
    let (g_fwd, eta, g_yaw) = (0.3, 0.5, 0.2);
    let dt = 0.004;
    let v_ref = 1.0;
    let mut pose = [0.0, 0.05, 0.0];
    let mut err = 0.0;
    let mut wheels = [0.0; 2];
    for k in 0..1000 {
        let t = k as f64 * dt;
        let r = steady([v_ref * t, 0.0], [v_ref, 0.0]);
        err = (r.p[0] - pose[0]).hypot(r.p[1] - pose[1]);
        let w = law.step(&r, &at(pose, wheels), dt);
        wheels = w;
        let fwd = rp.r * (w[0] + w[1]) / 2.0 + g_fwd;
        let yaw = rp.r * (w[0] - w[1]) / (2.0 * rp.b) + g_yaw;
        pose = advance(pose, fwd, eta, yaw, dt);
    }
    let crab = -(eta / v_ref).asin();
    assert!(err < 1e-3, "|D − M| = {err}");
    assert!(
        (pose[2] - crab).abs() < 0.01,
        "θ = {}, crab {crab}",
        pose[2]
    );
    let (th_r, _) = law.heading_ref();
    assert!((th_r - crab).abs() < 0.01, "θ_r = {th_r}");
    assert_eq!(law.direction(), 1.0);
}

/// The paper's oval under its slip, kinematically (the wheels do what v_d says): exact
/// tracking holds the heading constant at π while the drive reverses twice a lap, at the
/// points where the lateral slip is as fast as the path (|η̇| = |ẋ_D| = 1 m/s, sin β → 1).
/// Started on that solution just before such a point (where the reference is slower than
/// the slip's margin, so the law may take the backward branch it is on), the law keeps it
/// through the next three: θ within 30 mrad of π (measured 15 mrad; with β̇ = q̇/cos β
/// clipped there and the branch chosen by those rates, 74 mrad) and M within 2 mm of D.
#[test]
fn the_oval_passes_its_drive_reversals_on_the_constant_heading() {
    let rp = robot();
    let mut law = unlimited();
    let dt = 0.004;
    let t0 = 1.4;
    let reference = |t: f64| RefSample {
        p: [1.0 + t.sin(), t.cos()],
        v: [t.cos(), -t.sin()],
        a: [-t.sin(), -t.cos()],
    };
    let slip = |t: f64| {
        let (s, c) = t.sin_cos();
        (1.0 + 0.5 * (s + c), s, (s - c) / (2.0 * rp.b))
    };
    // On the solution: θ = π, M = D, the wheels at ϑ = −cos t, ω = 0 by (1) inverted.
    let (g, _, gw) = slip(t0);
    let fwd = -t0.cos() - g;
    let yaw = -gw;
    let mut wheels = [(fwd + rp.b * yaw) / rp.r, (fwd - rp.b * yaw) / rp.r];
    let mut pose = [1.0 + t0.sin(), t0.cos(), PI];
    let (mut worst_th, mut worst_e) = (0.0_f64, 0.0_f64);
    let steps = (4.0 * PI / dt) as usize;
    for k in 0..steps {
        let t = t0 + k as f64 * dt;
        let r = reference(t);
        if t > t0 + 1.0 {
            worst_e = worst_e.max((r.p[0] - pose[0]).hypot(r.p[1] - pose[1]));
            worst_th = worst_th.max((pose[2] - PI).abs());
        }
        let w = law.step(&r, &at(pose, wheels), dt);
        wheels = w;
        let (g, eta, gw) = slip(t + 0.5 * dt);
        let fwd = rp.r * (w[0] + w[1]) / 2.0 + g;
        let yaw = rp.r * (w[0] - w[1]) / (2.0 * rp.b) + gw;
        pose = advance(pose, fwd, eta, yaw, dt);
    }
    assert!(worst_th < 0.03, "θ left π by {worst_th} rad");
    assert!(worst_e < 2e-3, "|D − M| reached {worst_e} m");
}

/// The rate limit bounds the change of v_d per step, from the measured wheel speeds.
#[test]
fn v_d_is_rate_limited_from_rest() {
    let mut law = unlimited();
    let r = steady([1.0, 0.0], [2.0, 0.0]);
    let v = law.step(&r, &at([0.0, 0.0, 0.0], [0.0; 2]), 0.004);
    let max = SlipParams::WHEEL_ACCEL_MAX * 0.004;
    assert!(
        v[0].abs() <= max + 1e-12 && v[1].abs() <= max + 1e-12,
        "{v:?}"
    );
}
/// A measured heading that wraps (θ reported in (−π, π], crossing ±π) gives the same v_d as
/// the continuous one: no angle wrap ever enters a difference as a 2π step.
#[test]
fn a_wrapped_heading_gives_the_same_commands_as_a_continuous_one() {
    let rp = robot();
    let mut cont = unlimited();
    let mut wrapped = unlimited();
    let dt = 0.004;
    // A circle of radius 2 at 1.5 m/s, started where the heading is near π.
    let (rad, v) = (2.0, 1.5);
    let w = v / rad;
    let mut worst: f64 = 0.0;
    for k in 0..500 {
        let t = k as f64 * dt;
        let ph = PI / 2.0 - 0.3 + w * t;
        let r = RefSample {
            p: [rad * ph.cos(), rad * ph.sin()],
            v: [-v * ph.sin(), v * ph.cos()],
            a: [-v * w * ph.cos(), -v * w * ph.sin()],
        };
        let th = ph + PI / 2.0; // passes π at t = 0.3/w = 0.4 s
        let wheels = [(v + rp.b * w) / rp.r, (v - rp.b * w) / rp.r];
        let a = cont.step(&r, &at([r.p[0], r.p[1], th], wheels), dt);
        let b = wrapped.step(&r, &at([r.p[0], r.p[1], wrap(th)], wheels), dt);
        worst = worst.max((a[0] - b[0]).abs()).max((a[1] - b[1]).abs());
    }
    assert!(worst < 1e-6, "v_d differs by {worst} rad/s");
}

/// After `resume`, a pose that jumped during the gap is not read as a velocity: the slip
/// estimate is the one held before the gap.
#[test]
fn resume_takes_no_difference_across_the_gap() {
    let mut law = unlimited();
    let r = steady([0.0, 0.0], [1.0, 0.0]);
    let dt = 0.004;
    let mut pose = [0.0, 0.0, 0.0];
    for _ in 0..100 {
        law.step(&r, &at(pose, [0.0; 2]), dt);
        pose = advance(pose, 0.5, 0.2, 0.0, dt);
    }
    let before = law.slip_estimate();
    law.resume();
    pose[0] += 0.3; // moved during the gap
    law.step(&r, &at(pose, [0.0; 2]), 0.1);
    let after = law.slip_estimate();
    for i in 0..3 {
        assert!(
            (after[i] - before[i]).abs() < 1e-3,
            "{before:?} → {after:?}"
        );
    }
}
