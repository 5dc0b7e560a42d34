//! Reference trajectories of SPEC §6 with analytic first and second derivatives.

use msgs::config::ScenarioKind;

/// The desired point D and its derivatives at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefSample {
    /// (x_D, y_D), m.
    pub p: [f64; 2],
    /// ẋ_D, m/s.
    pub v: [f64; 2],
    /// ẍ_D, m/s².
    pub a: [f64; 2],
}

/// A reference trajectory, evaluated analytically at time t (s).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Trajectory {
    /// (34): x_D = 1 + sin t, y_D = cos t. Speed exactly 1 m/s.
    Oval,
    /// (35) with correction §7.4 (last term cos(4πt/20)): period 40 s, zero speed at its two
    /// cusps, the top (t = 0, 40 s, …) and the bottom (t = 20, 60 s, …).
    Heart,
}

impl Trajectory {
    /// The trajectory of a scenario.
    pub fn of(s: ScenarioKind) -> Trajectory {
        match s {
            ScenarioKind::Oval => Trajectory::Oval,
            ScenarioKind::Heart => Trajectory::Heart,
        }
    }

    /// The instants in [0, `duration_s`] where the reference stops, |ẋ_D| = 0: the heart's cusps
    /// at t = 20 k s (k = 0, 1, …); the oval has none. Used to take the cusps out of the
    /// tracking metrics.
    pub fn cusps(&self, duration_s: f64) -> Vec<f64> {
        match self {
            Trajectory::Oval => Vec::new(),
            Trajectory::Heart => (0..)
                .map(|k| 20.0 * k as f64)
                .take_while(|&t| t <= duration_s + 1e-9)
                .collect(),
        }
    }

    /// The period of the path, s: D(t + T) = D(t) (oval 2π s, heart 40 s). One period drawn is
    /// the whole path (the 3D view's reference line).
    pub fn period_s(&self) -> f64 {
        match self {
            Trajectory::Oval => std::f64::consts::TAU,
            Trajectory::Heart => 40.0,
        }
    }

    /// D(t), Ḋ(t), D̈(t).
    pub fn sample(&self, t: f64) -> RefSample {
        match self {
            Trajectory::Oval => {
                // (34)
                let (s, c) = t.sin_cos();
                RefSample {
                    p: [1.0 + s, c],
                    v: [c, -s],
                    a: [-s, -c],
                }
            }
            Trajectory::Heart => {
                // (35), §7.4: y_D's last term is cos(4πt/20).
                // x = 12 sin(w t) − 4 sin(3 w t); y = 13 cos(w t) − 5 cos(2wt) − 2 cos(3wt) − cos(4wt)
                let w = std::f64::consts::PI / 20.0;
                let (s1, c1) = (w * t).sin_cos();
                let (s2, c2) = (2.0 * w * t).sin_cos();
                let (s3, c3) = (3.0 * w * t).sin_cos();
                let (s4, c4) = (4.0 * w * t).sin_cos();
                let x = 12.0 * s1 - 4.0 * s3;
                let y = 13.0 * c1 - 5.0 * c2 - 2.0 * c3 - c4;
                let vx = w * (12.0 * c1 - 12.0 * c3);
                let vy = w * (-13.0 * s1 + 10.0 * s2 + 6.0 * s3 + 4.0 * s4);
                let w2 = w * w;
                let ax = w2 * (-12.0 * s1 + 36.0 * s3);
                let ay = w2 * (-13.0 * c1 + 20.0 * c2 + 18.0 * c3 + 16.0 * c4);
                RefSample {
                    p: [x, y],
                    v: [vx, vy],
                    a: [ax, ay],
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The analytic derivatives agree with central differences of the positions.
    #[test]
    fn derivatives_match_finite_differences() {
        for traj in [Trajectory::Oval, Trajectory::Heart] {
            for i in 0..200 {
                let t = i as f64 * 0.41;
                let h = 1e-5;
                let (a, b, c) = (traj.sample(t - h), traj.sample(t), traj.sample(t + h));
                for k in 0..2 {
                    let v_fd = (c.p[k] - a.p[k]) / (2.0 * h);
                    let a_fd = (c.v[k] - a.v[k]) / (2.0 * h);
                    assert!((v_fd - b.v[k]).abs() < 1e-6, "{traj:?} v at t={t}");
                    assert!((a_fd - b.a[k]).abs() < 1e-6, "{traj:?} a at t={t}");
                }
            }
        }
    }

    /// The listed cusps are where the speed vanishes, and the speed vanishes nowhere else.
    #[test]
    fn cusps_are_exactly_the_zero_speed_instants() {
        let h = Trajectory::Heart;
        let cusps = h.cusps(80.0);
        assert_eq!(cusps, vec![0.0, 20.0, 40.0, 60.0, 80.0]);
        for &t in &cusps {
            let v = h.sample(t).v;
            assert!(v[0].hypot(v[1]) < 1e-12, "speed at {t}: {v:?}");
        }
        for i in 0..8000 {
            let t = i as f64 * 0.01;
            if cusps.iter().all(|c| (t - c).abs() > 0.5) {
                let v = h.sample(t).v;
                assert!(v[0].hypot(v[1]) > 0.05, "slow at {t}: {v:?}");
            }
        }
        assert!(Trajectory::Oval.cusps(20.0).is_empty());
    }

    /// D(t + T) = D(t), and T is the smallest such shift among its divisors by 2, 3 and 4.
    #[test]
    fn the_period_repeats_the_path() {
        for traj in [Trajectory::Oval, Trajectory::Heart] {
            let period = traj.period_s();
            let apart = |t: f64, dt: f64| {
                let (a, b) = (traj.sample(t).p, traj.sample(t + dt).p);
                (a[0] - b[0]).hypot(a[1] - b[1])
            };
            for i in 0..100 {
                let t = i as f64 * 0.37;
                assert!(apart(t, period) < 1e-9, "{traj:?} at {t}");
            }
            for n in [2.0, 3.0, 4.0] {
                let max = (0..100)
                    .map(|i| apart(i as f64 * 0.37, period / n))
                    .fold(0.0, f64::max);
                assert!(max > 0.1, "{traj:?} repeats after T/{n}");
            }
        }
    }

    #[test]
    fn heart_has_zero_speed_at_the_cusp_and_oval_unit_speed() {
        let s = Trajectory::Heart.sample(0.0);
        assert!(s.v[0].abs() < 1e-12 && s.v[1].abs() < 1e-12);
        assert_eq!(s.p, [0.0, 5.0]);
        for i in 0..50 {
            let v = Trajectory::Oval.sample(i as f64 * 0.3).v;
            assert!(((v[0] * v[0] + v[1] * v[1]).sqrt() - 1.0).abs() < 1e-12);
        }
    }
}
