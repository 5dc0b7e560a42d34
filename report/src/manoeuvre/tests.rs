//! The manoeuvre's pieces and its searches, on the heart's cusps.

use super::speed::least_torque_speed;
use super::*;
use msgs::config::Config;

/// On the track M's velocity (ϑ, η̇) in the body frame is the reference's: Ḋ = ϑ·h + η̇·n,
/// in either drive direction, and there is no such motion where V < |η̇|.
#[test]
fn on_track_follows_the_reference() {
    let model = Model::from_config(&Config::default());
    let traj = &Trajectory::heart();
    for t in [5.0, 13.0, 18.5, 22.0, 37.0] {
        let v = traj.sample(t).v;
        let eta = model.signals.slip(t).eta_dot;
        for dir in [1.0, -1.0] {
            let (th, fwd) = on_track(&model, traj, t, dir).expect("on track");
            let (sn, cs) = th.sin_cos();
            let m = [fwd * cs - eta * sn, fwd * sn + eta * cs];
            assert!(
                (m[0] - v[0]).abs() < 1e-12 && (m[1] - v[1]).abs() < 1e-12,
                "{t}"
            );
            assert!(fwd * dir > 0.0);
        }
    }
    assert!(
        on_track(&model, traj, 20.0, 1.0).is_none(),
        "V = 0 at the cusp"
    );
}

/// The curves meet their end values and rates whatever the bumps, and the rate they report
/// is their derivative.
#[test]
fn curves_meet_their_ends_and_their_rate_is_the_derivative() {
    let e = Ends {
        start: (0.4, -1.3),
        end: (3.9, 0.7),
    };
    let c = [0.5, -2.0, 1.5, 0.3, -0.8];
    let span = 2.5;
    let (v0, r0) = curve(&e, &c, 0.0, span);
    let (v1, r1) = curve(&e, &c, 1.0, span);
    assert!((v0 - 0.4).abs() < 1e-12 && (r0 + 1.3).abs() < 1e-12);
    assert!((v1 - 3.9).abs() < 1e-12 && (r1 - 0.7).abs() < 1e-12);
    for s in [0.1, 0.37, 0.5, 0.81] {
        let h = 1e-6;
        let d = (curve(&e, &c, s + h, span).0 - curve(&e, &c, s - h, span).0) / (2.0 * h * span);
        assert!((d - curve(&e, &c, s, span).1).abs() < 1e-6, "{s}");
    }
}

/// At the heart's cusp of 60 s the search finds a manoeuvre from the track and back that
/// keeps M within 0.3 m of D and takes less than 20 N·m (measured 14.9 N·m), and the same
/// search gives the same bits.
#[test]
fn a_manoeuvre_through_the_cusp_of_sixty_seconds_fits_twenty_newton_metres() {
    let model = Model::from_config(&Config::default());
    let traj = &Trajectory::heart();
    let iv = super::super::orbit::slow_interval(&model, traj, 60.0, 80.0).expect("slow");
    let (pad, m, o) = best(&model, traj, iv, 80.0, 0.3, None).expect("a manoeuvre");
    assert!(o.radius <= 0.301 && o.end_miss <= 1e-3, "{o:?}");
    assert!(o.torque < 20.0, "{o:?}");
    assert!(PADS_S.contains(&pad));
    assert_eq!(
        m.follow(&model, traj),
        o,
        "the outcome is the manoeuvre's own"
    );
    assert_eq!(
        best(&model, traj, iv, 80.0, 0.3, None).map(|b| b.2),
        Some(o)
    );
}

/// The programme on one heading (the Hermite curve without bumps at 60 s): its speed
/// starts and ends at the track's, keeps M within the bound and ends on D, its optimum is
/// the peak torque that (2) gives along it, and a looser bound never costs more; where the
/// bound cannot be kept, the cost says so.
#[test]
fn the_programme_keeps_its_bounds_and_its_optimum_is_the_torque_along_it() {
    let model = Model::from_config(&Config::default());
    let traj = &Trajectory::heart();
    let (from, to) = super::super::orbit::slow_interval(&model, traj, 60.0, 80.0).expect("slow");
    let m = base(&model, traj, (from - 1.0, to + 1.0), (1.0, 1.0), 0.0).expect("on track");
    let mut knots = m.knots();
    let ends = (m.fwd.start.0, m.fwd.end.0);
    let mut before = f64::INFINITY;
    for rho in [1.0, 2.0, 4.0] {
        let (fwd, cost) =
            least_torque_speed(&model, traj, (m.t0, m.t1), &knots, ends, rho).expect("solved");
        assert!((fwd[0] - ends.0).abs() < 1e-6 && (fwd[STEPS] - ends.1).abs() < 1e-6);
        for (k, f) in knots.iter_mut().zip(&fwd) {
            k.fwd = *f;
        }
        let o = follow(&model, traj, (m.t0, m.t1), &knots);
        assert!(o.radius <= rho + 1e-6 && o.end_miss < 1e-6, "{rho}: {o:?}");
        assert!(
            (o.torque - cost).abs() < 1e-3 * cost,
            "{rho}: {o:?} against {cost}"
        );
        assert!(cost <= before + 1e-6, "{rho}: {cost} after {before}");
        before = cost;
    }
    // Without bumps this heading cannot keep M within 0.5 m: the slack takes the excess
    // (measured 0.044 m), and the cost says so.
    let (fwd, cost) =
        least_torque_speed(&model, traj, (m.t0, m.t1), &knots, ends, 0.5).expect("solved");
    for (k, f) in knots.iter_mut().zip(&fwd) {
        k.fwd = *f;
    }
    let o = follow(&model, traj, (m.t0, m.t1), &knots);
    assert!(
        o.radius > 0.5 + 0.01 && cost > PENALTY * 0.01,
        "{o:?}: {cost}"
    );
}

/// A witness at the cusp of 20 s, the tightest: the heading the report's search found
/// (pad 1 s, forwards in, backwards out, no extra turn), with the forward speed of the
/// programme, keeps M within 0.3 m of D and takes less than 20 N·m, also at 16 times as many
/// knots (measured 16.3 N·m, 0.3001 m).
#[test]
fn a_manoeuvre_through_the_cusp_of_twenty_seconds_fits_twenty_newton_metres() {
    let model = Model::from_config(&Config::default());
    let traj = &Trajectory::heart();
    let (from, to) = super::super::orbit::slow_interval(&model, traj, 20.0, 80.0).expect("slow");
    let mut m = base(&model, traj, (from - 1.0, to + 1.0), (1.0, -1.0), 0.0).expect("on track");
    m.c_theta = [
        -47.30357933983494,
        63.83860105123702,
        111.59580731341362,
        -25.553803610338647,
        -100.94215200663697,
    ];
    let r = refine(&model, traj, &m, 0.3, &[], 0).expect("solved");
    for o in [r.outcome, r.fine] {
        assert!(
            o.radius <= 0.3 + ACCEPT_M && o.end_miss <= ACCEPT_M,
            "{o:?}"
        );
        assert!(o.torque < 20.0, "{o:?}");
    }
    assert_eq!(r.heading, m, "no pass, the heading is kept");
    assert_eq!(r.knots.len(), STEPS + 1);
    assert_eq!(r.path(&model, traj).len(), STEPS + 1);
}
