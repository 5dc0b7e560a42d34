//! The law's scalar helpers: the angle wrap of a difference, sin and cos of a small angle, and
//! the out-of-line (cold) square roots of the rare cases.

use std::f64::consts::PI;

/// x − 2π·round(x/2π), in [−π, π]; only ever applied to a difference of angles (one
/// comparison for the usual small difference, `round` only for a difference beyond ±3π).
pub(super) fn wrap(x: f64) -> f64 {
    const TAU: f64 = 2.0 * PI;
    if x.abs() <= PI {
        x
    } else if x > PI && x <= 3.0 * PI {
        x - TAU
    } else if (-3.0 * PI..-PI).contains(&x) {
        x + TAU
    } else {
        x - TAU * (x / TAU).round()
    }
}

/// sin and cos of a small angle x: for |x| ≤ 0.05 rad (12 rad/s over a 4 ms step) the Taylor
/// series to x³ and x⁴ (errors below x⁵/120 = 3·10⁻⁹ relative, 3·10⁻¹¹ at the 0.02 rad of a
/// normal step), else libm.
pub(super) fn small_sin_cos(x: f64) -> (f64, f64) {
    if x.abs() <= 0.05 {
        let x2 = x * x;
        (
            x * (1.0 - x2 * (1.0 / 6.0)),
            1.0 - x2 * 0.5 * (1.0 - x2 * (1.0 / 12.0)),
        )
    } else {
        x.sin_cos()
    }
}

/// sin and cos of x for |x| ≤ 0.05 rad to the last bit (Taylor to x⁷ and x⁸: error below
/// x⁹/9! ≈ 5·10⁻¹⁸), else libm.
pub(super) fn exact_small_sin_cos(x: f64) -> (f64, f64) {
    if x.abs() <= 0.05 {
        let x2 = x * x;
        (
            x * (1.0 - x2 * (1.0 / 6.0) * (1.0 - x2 * (1.0 / 20.0) * (1.0 - x2 * (1.0 / 42.0)))),
            1.0 - x2
                * 0.5
                * (1.0 - x2 * (1.0 / 12.0) * (1.0 - x2 * (1.0 / 30.0) * (1.0 - x2 * (1.0 / 56.0)))),
        )
    } else {
        x.sin_cos()
    }
}

/// `v` scaled to the length `len` (`n2` = |v|²). Out of line and cold: the saturated case is
/// the exception, and inline the compiler computes its square root and division every step.
#[cold]
#[inline(never)]
pub(super) fn scale_to(v: [f64; 2], len: f64, n2: f64) -> [f64; 2] {
    let k = len / n2.sqrt();
    [v[0] * k, v[1] * k]
}

/// The signed chord ±√(2(1 − c)) (sign of s) for an angle beyond 45° (cold, see [`scale_to`]).
#[cold]
#[inline(never)]
pub(super) fn chord_far(c: f64, s: f64) -> f64 {
    (2.0 * (1.0 - c)).max(0.0).sqrt().copysign(s)
}

/// √x out of line (cold, see [`scale_to`]).
#[cold]
#[inline(never)]
pub(super) fn root_cold(x: f64) -> f64 {
    x.sqrt()
}
