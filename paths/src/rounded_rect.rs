//! `rounded_rect`: a closed rectangle driven at constant speed, counter-clockwise, with corners
//! of continuous curvature.
//!
//! Theory of operation. Along the arc length s the heading turns by π/2 over each corner of
//! length L_c with the smootherstep profile, ψ(s) = ψ₀ + (π/2)·S(s/L_c), S(u) = 6u⁵ − 15u⁴ + 10u³,
//! so the curvature κ = dψ/ds = (π/2)·S′(u)/L_c rises from 0 and falls back to 0 (no curvature
//! step where a corner meets a straight; peak 1.875·(π/2)/L_c). L_c = R·π/2 with
//! R = `corner_radius_m`: the corner's mean curvature is 1/R, as for a circular arc of radius R,
//! and its peak curvature is 1.875/R. A corner's position has no closed form (Fresnel-like
//! integrals), so one corner of unit R is integrated once at resolve time, with 5-point
//! Gauss–Legendre on each of 256 sub-intervals (error far below 1e-15 m per metre), into a knot
//! table of (p, dp/ds = (cos ψ, sin ψ), d²p/ds² = κ(−sin ψ, cos ψ)); the corner is evaluated by
//! the quintic Hermite of that table (error O(h⁶), ~1e-14 m) and scaled by R. The derivatives
//! returned are the analytic ones: ẋ_D = v·(cos ψ, sin ψ), ẍ_D = v²κ·(−sin ψ, cos ψ).
//!
//! A corner cuts d = R·(π/2)∫₀¹ cos((π/2)S(u)) du ≈ 0.9243 R (1 R for a circular arc) off each
//! side it joins, so
//! the straights are `width_m` − 2d and `height_m` − 2d long and the path's bounding box is
//! exactly `width_m` × `height_m`, centred on the origin. The path starts at the middle of the
//! bottom side, (0, −height/2), heading +x.

use std::f64::consts::FRAC_PI_2;

use crate::builtin::smootherstep;
use crate::params::{Params, Range, LENGTH_M, SPEED_MPS};
use crate::spline::{self, Knot};
use crate::{Built, Curve, PathError, RefSample};

/// Sub-intervals of the corner table.
const CORNER_KNOTS: usize = 256;

/// 5-point Gauss–Legendre nodes on [−1, 1] and their weights (Abramowitz & Stegun 25.4.30).
const GL_X: [f64; 5] = [
    -0.906_179_845_938_664,
    -0.538_469_310_105_683,
    0.0,
    0.538_469_310_105_683,
    0.906_179_845_938_664,
];
const GL_W: [f64; 5] = [
    0.236_926_885_056_189_1,
    0.478_628_670_499_366_5,
    0.568_888_888_888_888_9,
    0.478_628_670_499_366_5,
    0.236_926_885_056_189_1,
];

/// Heading ψ (rad) and curvature κ (1/m) at arc length `s` into a corner of unit R
/// (L_c = π/2), s clamped to [0, L_c].
fn corner_heading(s: f64) -> (f64, f64) {
    let u = (s / FRAC_PI_2).clamp(0.0, 1.0);
    let [f, f1, _] = smootherstep(u);
    (FRAC_PI_2 * f, f1)
}

/// The knot table of one corner of unit R, from (0, 0) heading +x to (d, d) heading +y.
pub(crate) fn unit_corner() -> Vec<Knot> {
    let h = FRAC_PI_2 / CORNER_KNOTS as f64;
    let knot = |s: f64, p: [f64; 2]| {
        let (psi, k) = corner_heading(s);
        let (sn, cs) = psi.sin_cos();
        Knot {
            t: s,
            p,
            v: [cs, sn],
            a: [-k * sn, k * cs],
        }
    };
    let mut knots = Vec::with_capacity(CORNER_KNOTS + 1);
    let mut p = [0.0, 0.0];
    knots.push(knot(0.0, p));
    for j in 0..CORNER_KNOTS {
        let (s0, s1) = (j as f64 * h, (j + 1) as f64 * h);
        let mid = 0.5 * (s0 + s1);
        for (x, w) in GL_X.iter().zip(GL_W) {
            let (sn, cs) = corner_heading(mid + 0.5 * h * x).0.sin_cos();
            p[0] += 0.5 * h * w * cs;
            p[1] += 0.5 * h * w * sn;
        }
        knots.push(knot(if j + 1 == CORNER_KNOTS { FRAC_PI_2 } else { s1 }, p));
    }
    knots
}

/// v rotated by q quarter turns counter-clockwise (exact: no rounding).
fn rot(q: u8, v: [f64; 2]) -> [f64; 2] {
    match q % 4 {
        0 => v,
        1 => [-v[1], v[0]],
        2 => [-v[0], -v[1]],
        _ => [v[1], -v[0]],
    }
}

/// One piece of the loop.
#[derive(Debug, Clone, Copy)]
enum Piece {
    /// From `origin` (m) along the unit vector `dir`.
    Straight { origin: [f64; 2], dir: [f64; 2] },
    /// The unit corner scaled by R, turned by `quarter` quarter turns, from `origin` (m).
    Corner { origin: [f64; 2], quarter: u8 },
}

#[derive(Debug)]
pub(crate) struct RoundedRect {
    /// Speed, m/s.
    speed: f64,
    /// Corner radius R, m.
    radius: f64,
    /// Loop length, m.
    length: f64,
    /// (start arc length m, piece), in order around the loop.
    pieces: [(f64, Piece); 9],
    /// The corner of unit R.
    corner: Vec<Knot>,
}

impl Curve for RoundedRect {
    fn sample(&self, t: f64) -> RefSample {
        let v = self.speed;
        let s = (v * t).rem_euclid(self.length);
        let (start, piece) = self
            .pieces
            .iter()
            .rev()
            .find(|(s0, _)| *s0 <= s)
            .copied()
            .unwrap_or(self.pieces[0]);
        let local = (s - start).max(0.0);
        match piece {
            Piece::Straight { origin, dir } => RefSample {
                p: [origin[0] + dir[0] * local, origin[1] + dir[1] * local],
                v: [v * dir[0], v * dir[1]],
                a: [0.0, 0.0],
            },
            Piece::Corner { origin, quarter } => {
                let r = self.radius;
                let su = (local / r).min(FRAC_PI_2);
                let (psi, k) = corner_heading(su);
                let (sn, cs) = psi.sin_cos();
                let q = spline::eval(&self.corner, su).p;
                let q = rot(quarter, [r * q[0], r * q[1]]);
                let tan = rot(quarter, [cs, sn]);
                let nor = rot(quarter, [-sn, cs]);
                let ka = v * v * k / r;
                RefSample {
                    p: [origin[0] + q[0], origin[1] + q[1]],
                    v: [v * tan[0], v * tan[1]],
                    a: [ka * nor[0], ka * nor[1]],
                }
            }
        }
    }
}

pub(crate) const KEYS: &[&str] = &["width_m", "height_m", "corner_radius_m", "speed_mps"];

pub(crate) fn build(p: &Params) -> Result<Built, PathError> {
    let w = p.number("width_m", 6.0, LENGTH_M)?;
    let h = p.number("height_m", 4.0, LENGTH_M)?;
    let corner = unit_corner();
    let d1 = corner.last().map_or(1.0, |k| k.p[0]);
    let r = p.number(
        "corner_radius_m",
        1.0,
        Range::open_closed(0.0, 0.5 * w.min(h) / d1),
    )?;
    let speed = p.number("speed_mps", 1.5, SPEED_MPS)?;
    let d = r * d1;
    let lc = r * FRAC_PI_2;
    let (sx, sy) = ((w - 2.0 * d).max(0.0), (h - 2.0 * d).max(0.0));
    let (hw, hh) = (0.5 * w, 0.5 * h);
    let lens = [0.5 * sx, lc, sy, lc, sx, lc, sy, lc, 0.5 * sx];
    let shapes = [
        Piece::Straight {
            origin: [0.0, -hh],
            dir: [1.0, 0.0],
        },
        Piece::Corner {
            origin: [hw - d, -hh],
            quarter: 0,
        },
        Piece::Straight {
            origin: [hw, -hh + d],
            dir: [0.0, 1.0],
        },
        Piece::Corner {
            origin: [hw, hh - d],
            quarter: 1,
        },
        Piece::Straight {
            origin: [hw - d, hh],
            dir: [-1.0, 0.0],
        },
        Piece::Corner {
            origin: [-hw + d, hh],
            quarter: 2,
        },
        Piece::Straight {
            origin: [-hw, hh - d],
            dir: [0.0, -1.0],
        },
        Piece::Corner {
            origin: [-hw, -hh + d],
            quarter: 3,
        },
        Piece::Straight {
            origin: [-hw + d, -hh],
            dir: [1.0, 0.0],
        },
    ];
    let mut pieces = [(0.0, shapes[0]); 9];
    let mut s = 0.0;
    for (i, (len, shape)) in lens.iter().zip(shapes).enumerate() {
        pieces[i] = (s, shape);
        s += len;
    }
    Ok(Built {
        curve: Box::new(RoundedRect {
            speed,
            radius: r,
            length: s,
            pieces,
            corner,
        }),
        period_s: Some(s / speed),
        own_start_pose: None,
        default_duration_s: 30.0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_unit_corner_is_symmetric_and_accurate() {
        let c = unit_corner();
        assert_eq!(c.len(), CORNER_KNOTS + 1);
        let end = c[CORNER_KNOTS];
        assert_eq!(end.t, FRAC_PI_2);
        // S(1 − u) = 1 − S(u): the corner is symmetric about its bisector, so it ends at (d, d).
        assert!((end.p[0] - end.p[1]).abs() < 1e-14, "{end:?}");
        // ∫₀¹ cos((π/2) S(u)) du · π/2, by a much finer midpoint rule.
        let n = 200_000;
        let d: f64 = (0..n)
            .map(|i| (FRAC_PI_2 * smootherstep((i as f64 + 0.5) / n as f64)[0]).cos())
            .sum::<f64>()
            * FRAC_PI_2
            / n as f64;
        assert!((end.p[0] - d).abs() < 1e-10, "{} vs {d}", end.p[0]);
        assert!(end.p[0] > 0.924 && end.p[0] < 0.925, "{}", end.p[0]);
        assert!((end.v[0]).abs() < 1e-15 && end.v[1] == 1.0 && end.a == [-0.0, 0.0]);
        // Midway the heading is π/4 and the curvature 1.875 (per unit R).
        let mid = c[CORNER_KNOTS / 2];
        assert!((mid.v[0] - mid.v[1]).abs() < 1e-15);
        assert!((mid.a[0].hypot(mid.a[1]) - 1.875).abs() < 1e-12);
        // Between knots the Hermite agrees with direct integration.
        let s = 0.777;
        let m = 20_000;
        let mut p = [0.0, 0.0];
        for i in 0..m {
            let (sn, cs) = corner_heading((i as f64 + 0.5) * s / m as f64).0.sin_cos();
            p[0] += cs * s / m as f64;
            p[1] += sn * s / m as f64;
        }
        let q = spline::eval(&c, s).p;
        assert!((q[0] - p[0]).abs() < 1e-9 && (q[1] - p[1]).abs() < 1e-9);
    }

    #[test]
    fn rotations_are_quarter_turns() {
        assert_eq!(rot(0, [1.0, 2.0]), [1.0, 2.0]);
        assert_eq!(rot(1, [1.0, 2.0]), [-2.0, 1.0]);
        assert_eq!(rot(2, [1.0, 2.0]), [-1.0, -2.0]);
        assert_eq!(rot(3, [1.0, 2.0]), [2.0, -1.0]);
        assert_eq!(rot(5, [1.0, 2.0]), [-2.0, 1.0]);
    }
}
