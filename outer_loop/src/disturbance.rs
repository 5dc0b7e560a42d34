//! The true position-loop disturbance d_p of (22), from the slip.
//!
//! Theory of operation (SPEC §4). The error of M to a desired point D in the robot frame,
//! `e_p = T (x_D − x, y_D − y)` (21), obeys `ė_p = T ẋ_D + h v + d_p` (22): differentiating
//! (21) along the slipping kinematics (1), the wheel speeds v make the `h v` term and the slip
//! (γ̇R, γ̇L, η̇) makes
//!
//! ```text
//! d_p = ( (γ̇R − γ̇L)/(2b) e_p2 − (γ̇R + γ̇L)/2 ,  −(γ̇R − γ̇L)/(2b) e_p1 − η̇ )      (22)
//! ```
//!
//! The laws never see it (the observer of (27) estimates it); the report and the tests compare
//! the estimate d̂_p with it. `e_m` is M's own error e_p, not the look-ahead error e_P: in
//! lookahead mode `e_p = e_P + (l, 0)`. Pure: no state, no I/O, no allocation.

/// d_p of (22), m/s, for M's error `e_m` = e_p (m, robot frame), the longitudinal slip
/// velocities `gamma_dot` = (γ̇R, γ̇L) (m/s), the lateral slip velocity `eta_dot` = η̇ (m/s) and
/// the half track `b` (m).
pub fn slip_disturbance(e_m: [f64; 2], gamma_dot: [f64; 2], eta_dot: f64, b: f64) -> [f64; 2] {
    let [g_r, g_l] = gamma_dot;
    // The slip's share of the yaw rate ω, 1/s.
    let w = (g_r - g_l) / (2.0 * b);
    // (22)
    [w * e_m[1] - 0.5 * (g_r + g_l), -w * e_m[0] - eta_dot]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// e_p of (21) for the pose (x, y, θ) and the point D.
    fn e_p(pose: [f64; 3], d: [f64; 2]) -> [f64; 2] {
        let (s, c) = pose[2].sin_cos();
        let (dx, dy) = (d[0] - pose[0], d[1] - pose[1]);
        [c * dx + s * dy, -s * dx + c * dy]
    }

    #[test]
    fn no_slip_no_disturbance() {
        assert_eq!(
            slip_disturbance([0.3, -0.2], [0.0, 0.0], 0.0, 0.25),
            [0.0, 0.0]
        );
    }

    #[test]
    fn equal_longitudinal_and_lateral_slip_shift_m() {
        // γ̇R = γ̇L: no yaw, M slides forward by γ̇ and sideways by η̇, whatever the error.
        let d = slip_disturbance([0.4, 0.1], [0.7, 0.7], -0.3, 0.25);
        assert_eq!(d, [-0.7, 0.3]);
    }

    /// ė_p by central differences along the slipping kinematics (1) with a fixed D (ẋ_D = 0)
    /// equals h v + d_p: (22) holds with this d_p, and h is the one of (22).
    #[test]
    fn matches_the_kinematics_of_one() {
        let (r, b) = (0.05, 0.25);
        let (v, g, eta) = ([4.0, -1.5], [0.8, 1.3], 0.6);
        let d_pt = [1.0, -0.4];
        // (1): forward speed and yaw rate of M, slip included.
        let fwd = r * (v[0] + v[1]) / 2.0 + (g[0] + g[1]) / 2.0;
        let omega = r * (v[0] - v[1]) / (2.0 * b) + (g[0] - g[1]) / (2.0 * b);
        let pose = [0.2, 0.3, 0.7];
        let at = |t: f64| {
            // First order in t is all the central difference keeps.
            let th = pose[2] + omega * t;
            let (s, c) = pose[2].sin_cos();
            let p = [
                pose[0] + t * (fwd * c - eta * s),
                pose[1] + t * (fwd * s + eta * c),
                th,
            ];
            e_p(p, d_pt)
        };
        let dt = 1e-6;
        let (hi, lo) = (at(dt), at(-dt));
        let e_dot = [(hi[0] - lo[0]) / (2.0 * dt), (hi[1] - lo[1]) / (2.0 * dt)];
        let e = e_p(pose, d_pt);
        let h_v = [
            (e[1] / b - 1.0) * r / 2.0 * v[0] - (e[1] / b + 1.0) * r / 2.0 * v[1],
            -e[0] * r / (2.0 * b) * v[0] + e[0] * r / (2.0 * b) * v[1],
        ];
        let d = slip_disturbance(e, g, eta, b);
        for i in 0..2 {
            assert!(
                (e_dot[i] - (h_v[i] + d[i])).abs() < 1e-6,
                "component {i}: ė_p = {}, h v + d_p = {}",
                e_dot[i],
                h_v[i] + d[i]
            );
        }
    }
}
