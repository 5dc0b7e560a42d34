//! The v_d rate limit of the paper's family under a torque limit (`controller.accel_share`).

use msgs::config::Config;

/// The v_d rate limit that keeps the position loop within the torque limit: each wheel's
/// reference changes by at most `max_rate · Δt` per step (`controller.accel_share`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RateLimit {
    /// rad/s².
    pub max_rate: f64,
    prev: Option<[f64; 2]>,
}

impl RateLimit {
    /// The limit of a configuration: `accel_share · torque_limit_nm / λ_max(M)` with the nominal
    /// M (its largest eigenvalue, m11 + |m12|: the most inertia a torque on the wheels meets);
    /// none without a torque limit.
    pub fn from_config(cfg: &Config) -> Option<RateLimit> {
        let limit = cfg.actuator().torque_limit_nm?;
        let c = msgs::robot::coeffs(&cfg.robot);
        Some(RateLimit {
            max_rate: cfg.controller.accel_share * limit / (c.m11 + c.m12.abs()),
            prev: None,
        })
    }

    /// `v` limited to within `max_rate · dt` of the previous output (the first passes). The
    /// change is scaled as a whole, so it keeps its direction: clamping each wheel on its own
    /// moved both by the same step when both asked for more, which froze the yaw command
    /// (measured: the heart at 20 N·m held a 13.6 rad/s difference for seconds while spinning).
    pub fn apply(&mut self, v: [f64; 2], dt: f64) -> [f64; 2] {
        let out = match self.prev {
            Some(p) if dt > 0.0 && dt.is_finite() => {
                let m = self.max_rate * dt;
                let d = [v[0] - p[0], v[1] - p[1]];
                let big = d[0].abs().max(d[1].abs());
                let k = if big > m { m / big } else { 1.0 };
                [p[0] + k * d[0], p[1] + k * d[1]]
            }
            _ => v,
        };
        self.prev = Some(out);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The rate limit: λ_max(M) = m11 + |m12| of SPEC §1's M (nominal), `accel_share · τ_max /
    /// λ_max` rad/s², each wheel clamped to the previous output ± max_rate·Δt, the first
    /// output and one without elapsed time passed through.
    #[test]
    fn rate_limit_from_the_torque_limit() {
        let mut cfg = Config::default();
        assert_eq!(RateLimit::from_config(&cfg), None);
        cfg.robot.torque_limit_nm = Some(2.0);
        cfg.controller.accel_share = 0.5;
        let (m_g, m_w, i_g, i_w, i_d, a, b, r) = (10.0, 2.0, 4.0, 0.1, 0.05, 0.2, 0.3, 0.15);
        let m11 = m_g * (r * r / 4.0 + a * a * r * r / (4.0 * b * b))
            + r * r / (4.0 * b * b) * (i_g + 2.0 * i_d)
            + 2.0 * m_w * r * r
            + i_w;
        let m12: f64 = m_g * (r * r / 4.0 - a * a * r * r / (4.0 * b * b))
            - r * r / (4.0 * b * b) * (i_g + 2.0 * i_d);
        let want = 0.5 * 2.0 / (m11 + m12.abs());
        let mut rl = RateLimit::from_config(&cfg).unwrap();
        assert!(
            (rl.max_rate - want).abs() < 1e-12,
            "{} vs {want}",
            rl.max_rate
        );
        rl.max_rate = 100.0;
        assert_eq!(rl.apply([5.0, -5.0], 0.01), [5.0, -5.0], "first passes");
        assert_eq!(rl.apply([5.5, -5.5], 0.01), [5.5, -5.5], "within 1 rad/s");
        assert_eq!(
            rl.apply([9.0, -9.0], 0.01),
            [6.5, -6.5],
            "clamped, both signs"
        );
        assert_eq!(rl.apply([0.0, 0.0], 0.02), [4.5, -4.5]);
        assert_eq!(rl.apply([1.0, 2.0], 0.0), [1.0, 2.0], "no time: passed");
        assert_eq!(rl.apply([9.0, 9.0], f64::NAN), [9.0, 9.0]);
        assert_eq!(rl.apply([0.0, 0.0], 0.001), [8.9, 8.9]);
        // A change is scaled as a whole: (+4, +1) asked, 1 allowed → (+1, +0.25), the ratio
        // kept (per-wheel clamping would give (+1, +1) and lose the difference).
        let mut rl = RateLimit::from_config(&cfg).unwrap();
        rl.max_rate = 100.0;
        rl.apply([0.0, 0.0], 0.01);
        assert_eq!(rl.apply([4.0, 1.0], 0.01), [1.0, 0.25]);
        assert_eq!(rl.apply([1.0 - 8.0, 0.25 + 2.0], 0.01), [0.0, 0.5]);
    }
}
