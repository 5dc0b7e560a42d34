//! Step 1 of the law (module doc): the slip estimate from the pose and wheel-speed
//! differences, each component low-passed with its rate and led by the filter's lag.

use super::{Measured, SlipLaw};

/// First-order low-pass with a rate estimate, output advanced by its own ramp lag.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(super) struct Lead {
    x: f64,
    pub(super) rate: f64,
    started: bool,
}

impl Lead {
    /// Feeds measurement z with smoothing factor α = 1 − e^{−Δt/τ_f} (`inv_dt` = 1/Δt).
    fn feed(&mut self, z: f64, alpha: f64, inv_dt: f64) {
        if !self.started {
            self.x = z;
            self.rate = 0.0;
            self.started = true;
            return;
        }
        let x_new = self.x + alpha * (z - self.x);
        self.rate += alpha * ((x_new - self.x) * inv_dt - self.rate);
        self.x = x_new;
    }

    /// The value advanced by `lead` s.
    pub(super) fn value(&self, lead: f64) -> f64 {
        self.x + self.rate * lead
    }
}

impl SlipLaw {
    /// Step 1: the slip estimate from the pose and wheel-speed differences; `sc` = (sin θ,
    /// cos θ) of this sample's heading.
    /// `sc` = (sin θ, cos θ) of this sample's heading, `d_theta` the heading change since the
    /// previous sample (wrapped) and `mid` = (sin, cos) of the mid heading θ0 + Δθ/2.
    pub(super) fn estimate(
        &mut self,
        m: &Measured,
        sc: (f64, f64),
        d_theta: f64,
        mid: (f64, f64),
        dt: f64,
    ) {
        if let Some((p0, w0, _)) = self.prev {
            if dt > 0.0 {
                if dt != self.filter_dt {
                    self.filter_dt = dt;
                    self.inv_dt = 1.0 / dt;
                    self.alpha = 1.0 - (-dt / self.p.filter_s).exp();
                    // Ramp lag of the low-pass, Δt(1 − α)/α, plus half a sample of measurement
                    // delay (the differences are interval means) and half a sample of hold.
                    self.lead_s = dt * (1.0 - self.alpha) / self.alpha + dt;
                }
                let (sm, cm) = mid;
                let inv_dt = self.inv_dt;
                let (vx, vy) = ((m.pose[0] - p0[0]) * inv_dt, (m.pose[1] - p0[1]) * inv_dt);
                // (1) in the body frame at the mid heading: forward ϑ and lateral η̇.
                let fwd = cm * vx + sm * vy;
                let lat = -sm * vx + cm * vy;
                let (wr, wl) = (
                    0.5 * (w0[0] + m.wheel_speed[0]),
                    0.5 * (w0[1] + m.wheel_speed[1]),
                );
                let odo_fwd = self.r * (wr + wl) / 2.0;
                let odo_yaw = self.r * (wr - wl) / (2.0 * self.b);
                let a = self.alpha;
                self.est[0].feed(fwd - odo_fwd, a, inv_dt);
                self.est[1].feed(lat, a, inv_dt);
                self.est[2].feed(d_theta * inv_dt - odo_yaw, a, inv_dt);
            }
        }
        self.prev = Some((m.pose, m.wheel_speed, sc));
    }
}
