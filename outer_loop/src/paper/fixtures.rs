//! Test fixtures of the paper's family: geometries and configurations, and the laws of SPEC
//! §4–§5 restated with plain arithmetic.

use super::OuterGeometry;
use crate::Measured;
use msgs::config::{Config, ControllerKind, OuterMode, Switching};

pub(super) fn geometry(mode: OuterMode) -> OuterGeometry {
    OuterGeometry::from_config(&Config {
        controller: msgs::config::ControllerConfig {
            outer_mode: mode,
            ..Default::default()
        },
        ..Default::default()
    })
}

// ---- The laws against SPEC §4–§5 restated with plain arithmetic (r = 0.15 m, b = 0.3 m). ----

const R: f64 = 0.15;
const B: f64 = 0.3;

/// h of (22), written out from SPEC §4.
pub(super) fn spec_h(e1: f64, e2: f64) -> [[f64; 2]; 2] {
    [
        [(e2 / B - 1.0) * R / 2.0, -(e2 / B + 1.0) * R / 2.0],
        [-e1 * R / (2.0 * B), e1 * R / (2.0 * B)],
    ]
}

/// T of (21) applied to a world vector.
pub(super) fn spec_t(theta: f64, w: [f64; 2]) -> [f64; 2] {
    let (s, c) = theta.sin_cos();
    [c * w[0] + s * w[1], -s * w[0] + c * w[1]]
}

/// Tᵀ: body → world.
pub(super) fn spec_t_inv(theta: f64, w: [f64; 2]) -> [f64; 2] {
    let (s, c) = theta.sin_cos();
    [c * w[0] - s * w[1], s * w[0] + c * w[1]]
}

/// The oval (34) and the look-ahead advance of SPEC §4 at speed 1 m/s > v0:
/// D' = D + l ẋ_D, ẋ_D' = ẋ_D + l ẍ_D (the oval's ẍ_D is normal to ẋ_D). Returns (D, D', ẋ_D').
pub(super) fn spec_oval_advanced(t: f64, l: f64) -> ([f64; 2], [f64; 2], [f64; 2]) {
    let (s, c) = t.sin_cos();
    let d = [1.0 + s, c];
    (d, [d[0] + l * c, d[1] - l * s], [c - l * s, -s - l * c])
}

/// The right-hand side T ẋ + C_p e + K_p sat(e/φ) of the SMC position law (SPEC §5) at the
/// gains of [`config`] (C_p = 1.5, K_p = 0.3, saturation with φ = 0.05), for heading `theta`,
/// the target's velocity `x_dot` and the error `e`.
pub(super) fn spec_smc_rhs(theta: f64, x_dot: [f64; 2], e: [f64; 2]) -> [f64; 2] {
    let sat = |x: f64| (x / 0.05).clamp(-1.0, 1.0);
    let t_x = spec_t(theta, x_dot);
    [
        t_x[0] + 1.5 * e[0] + 0.3 * sat(e[0]),
        t_x[1] + 1.5 * e[1] + 0.3 * sat(e[1]),
    ]
}

/// `h v = −rhs` to rounding, i.e. v = −h⁻¹ rhs.
pub(super) fn assert_h_v_is_minus(h: [[f64; 2]; 2], v: [f64; 2], rhs: [f64; 2]) {
    for i in 0..2 {
        let hv = h[i][0] * v[0] + h[i][1] * v[1];
        assert!(
            (hv + rhs[i]).abs() < 1e-9 * (1.0 + rhs[i].abs()),
            "row {i}: h v = {hv}, −rhs = {}",
            -rhs[i]
        );
    }
}

pub(super) fn config(mode: OuterMode, kind: ControllerKind) -> Config {
    let mut cfg = Config::default();
    cfg.controller.outer_mode = mode;
    cfg.controller.kind = kind;
    cfg.controller.smc.c_p = 1.5;
    cfg.controller.smc.k_p = 0.3;
    cfg.controller.smc.switching = Switching::Saturation;
    cfg.controller.smc.phi_p = 0.05;
    cfg
}

pub(super) fn measured(pose: [f64; 3]) -> Measured {
    Measured {
        pose,
        wheel_speed: [0.0; 2],
    }
}
