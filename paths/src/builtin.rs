//! The analytic built-ins: the paper's oval (34) and heart (35), and the parameterised circle,
//! figure-eight, lane change and sine lane. Each is a [`Curve`] with closed-form derivatives and
//! a builder that reads its `[scenario.<name>]` parameters; the registry is [`crate::BUILTINS`].

use std::f64::consts::{PI, TAU};

use crate::params::{Params, Range, COORD_M, LENGTH_M, PERIOD_S, SPEED_MPS};
use crate::{Built, Curve, PathError, RefSample};

/// The smootherstep S(u) = 6u⁵ − 15u⁴ + 10u³ and its first two derivatives (Perlin's
/// "improved noise" fade; S, S′, S″ vanish appropriately at 0 and 1, so a profile made of it is
/// C² where it joins a constant). `u` is not clamped.
pub(crate) fn smootherstep(u: f64) -> [f64; 3] {
    let w = 1.0 - u;
    [
        u * u * u * (10.0 - 15.0 * u + 6.0 * u * u),
        30.0 * u * u * w * w,
        60.0 * u * w * (1.0 - 2.0 * u),
    ]
}

/// (34): x_D = 1 + sin t, y_D = cos t (m, t in s). Speed exactly 1 m/s, period 2π s.
#[derive(Debug)]
pub(crate) struct Oval;

impl Curve for Oval {
    fn sample(&self, t: f64) -> RefSample {
        // (34), as outer_loop/src/trajectory.rs.
        let (s, c) = t.sin_cos();
        RefSample {
            p: [1.0 + s, c],
            v: [c, -s],
            a: [-s, -c],
        }
    }
}

pub(crate) fn oval(_: &Params) -> Result<Built, PathError> {
    Ok(Built {
        curve: Box::new(Oval),
        period_s: Some(TAU),
        own_start_pose: Some([0.7, 1.2, 0.0]),
        default_duration_s: 20.0,
    })
}

/// (35) with correction §7.4 (last term of y_D is cos(4πt/20)): period 40 s, zero speed at the
/// cusps t = 20 k s.
#[derive(Debug)]
pub(crate) struct Heart;

impl Curve for Heart {
    fn sample(&self, t: f64) -> RefSample {
        // (35), §7.4, as outer_loop/src/trajectory.rs:
        // x = 12 sin(w t) − 4 sin(3 w t); y = 13 cos(w t) − 5 cos(2wt) − 2 cos(3wt) − cos(4wt)
        let w = PI / 20.0;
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

    /// The cusps, t = 20 k s: ẋ_D = w(12 cos wt − 12 cos 3wt) and ẏ_D vanish together only
    /// where sin wt = 0.
    fn stops(&self, duration_s: f64) -> Option<Vec<f64>> {
        Some(
            (0u32..)
                .map(|k| 20.0 * f64::from(k))
                .take_while(|&t| t <= duration_s + 1e-9)
                .collect(),
        )
    }
}

pub(crate) fn heart(_: &Params) -> Result<Built, PathError> {
    Ok(Built {
        curve: Box::new(Heart),
        period_s: Some(40.0),
        own_start_pose: Some([-1.2, 4.0, 0.0]),
        default_duration_s: 80.0,
    })
}

/// A circle: centre c (m) + R (cos φ, sin φ), φ = ±(v/R) t, starting at c + (R, 0).
#[derive(Debug)]
pub(crate) struct Circle {
    /// Centre, m.
    centre: [f64; 2],
    /// Radius, m.
    radius: f64,
    /// Signed angular rate v/R, rad/s (negative: clockwise).
    rate: f64,
}

impl Curve for Circle {
    fn sample(&self, t: f64) -> RefSample {
        let (s, c) = (self.rate * t).sin_cos();
        let (r, w) = (self.radius, self.rate);
        RefSample {
            p: [self.centre[0] + r * c, self.centre[1] + r * s],
            v: [-r * w * s, r * w * c],
            a: [-r * w * w * c, -r * w * w * s],
        }
    }
}

pub(crate) const CIRCLE_KEYS: &[&str] = &["radius_m", "speed_mps", "centre_m", "clockwise"];

pub(crate) fn circle(p: &Params) -> Result<Built, PathError> {
    let radius = p.number("radius_m", 2.0, LENGTH_M)?;
    let speed = p.number("speed_mps", 1.5, SPEED_MPS)?;
    let centre = p.point("centre_m", [0.0, 0.0], COORD_M)?;
    let sign = if p.boolean("clockwise", false)? {
        -1.0
    } else {
        1.0
    };
    Ok(Built {
        curve: Box::new(Circle {
            centre,
            radius,
            rate: sign * speed / radius,
        }),
        period_s: Some(TAU * radius / speed),
        own_start_pose: None,
        default_duration_s: 30.0,
    })
}

/// The lemniscate of Gerono: x = c_x + A sin ωt, y = c_y + (A/2) sin 2ωt, ω = 2π/T.
#[derive(Debug)]
pub(crate) struct Figure8 {
    /// Centre, m.
    centre: [f64; 2],
    /// Half-width A, m.
    size: f64,
    /// ω = 2π/T, rad/s.
    omega: f64,
}

impl Curve for Figure8 {
    fn sample(&self, t: f64) -> RefSample {
        let (a, w) = (self.size, self.omega);
        let (s1, c1) = (w * t).sin_cos();
        let (s2, c2) = (2.0 * w * t).sin_cos();
        RefSample {
            p: [self.centre[0] + a * s1, self.centre[1] + 0.5 * a * s2],
            v: [a * w * c1, a * w * c2],
            a: [-a * w * w * s1, -2.0 * a * w * w * s2],
        }
    }
}

pub(crate) const FIGURE8_KEYS: &[&str] = &["size_m", "period_s", "centre_m"];

pub(crate) fn figure8(p: &Params) -> Result<Built, PathError> {
    let size = p.number("size_m", 3.0, LENGTH_M)?;
    let period = p.number("period_s", 15.0, PERIOD_S)?;
    let centre = p.point("centre_m", [0.0, 0.0], COORD_M)?;
    Ok(Built {
        curve: Box::new(Figure8 {
            centre,
            size,
            omega: TAU / period,
        }),
        period_s: Some(period),
        own_start_pose: None,
        default_duration_s: 30.0,
    })
}

/// Straight along +x at x = v t; y(x) repeats with period 2(S + C) in x: a straight of S at
/// y = 0, a change to y = offset over C with the smootherstep profile, a straight of S, a change
/// back over C. ẏ = offset·S′(u)·v/C, ÿ = offset·S″(u)·v²/C², u = (x − x_start)/C.
#[derive(Debug)]
pub(crate) struct LaneChange {
    /// Forward speed, m/s.
    speed: f64,
    /// Sideways offset of a change, m (positive: to the left first).
    offset: f64,
    /// Length of a change along x, m.
    change: f64,
    /// Length of a straight along x, m.
    straight: f64,
}

impl Curve for LaneChange {
    fn sample(&self, t: f64) -> RefSample {
        let (v, c, s) = (self.speed, self.change, self.straight);
        let x = v * t;
        let xl = x.rem_euclid(2.0 * (s + c));
        // (lane from, lane to, u) of the current piece.
        let (from, to, u) = if xl < s {
            (0.0, 0.0, 0.0)
        } else if xl < s + c {
            (0.0, self.offset, (xl - s) / c)
        } else if xl < 2.0 * s + c {
            (self.offset, self.offset, 0.0)
        } else {
            (self.offset, 0.0, ((xl - 2.0 * s - c) / c).min(1.0))
        };
        let [f, f1, f2] = smootherstep(u);
        let dy = to - from;
        RefSample {
            p: [x, from + dy * f],
            v: [v, dy * f1 * v / c],
            a: [0.0, dy * f2 * v * v / (c * c)],
        }
    }
}

pub(crate) const LANE_CHANGE_KEYS: &[&str] = &[
    "speed_mps",
    "offset_m",
    "change_length_m",
    "straight_length_m",
];

pub(crate) fn lane_change(p: &Params) -> Result<Built, PathError> {
    Ok(Built {
        curve: Box::new(LaneChange {
            speed: p.number("speed_mps", 1.5, SPEED_MPS)?,
            offset: p.number("offset_m", 1.0, Range::closed(-1e3, 1e3))?,
            change: p.number("change_length_m", 4.0, LENGTH_M)?,
            straight: p.number("straight_length_m", 4.0, Range::closed(0.0, 1e4))?,
        }),
        period_s: None,
        own_start_pose: None,
        default_duration_s: 30.0,
    })
}

/// x = v t, y = A sin(2π x/λ): `speed_mps` is the speed along x (the path's speed is
/// v √(1 + (2πA/λ)² cos²), at least v).
#[derive(Debug)]
pub(crate) struct SineLane {
    /// Speed along x, m/s.
    speed: f64,
    /// Amplitude A, m.
    amplitude: f64,
    /// Wave number 2π/λ, rad/m.
    k: f64,
}

impl Curve for SineLane {
    fn sample(&self, t: f64) -> RefSample {
        let (v, a, k) = (self.speed, self.amplitude, self.k);
        let x = v * t;
        let (s, c) = (k * x).sin_cos();
        RefSample {
            p: [x, a * s],
            v: [v, a * k * v * c],
            a: [0.0, -a * k * k * v * v * s],
        }
    }
}

pub(crate) const SINE_LANE_KEYS: &[&str] = &["speed_mps", "amplitude_m", "wavelength_m"];

pub(crate) fn sine_lane(p: &Params) -> Result<Built, PathError> {
    let speed = p.number("speed_mps", 1.5, SPEED_MPS)?;
    let amplitude = p.number("amplitude_m", 0.5, Range::closed(0.0, 1e3))?;
    let wavelength = p.number("wavelength_m", 6.0, LENGTH_M)?;
    Ok(Built {
        curve: Box::new(SineLane {
            speed,
            amplitude,
            k: TAU / wavelength,
        }),
        period_s: None,
        own_start_pose: None,
        default_duration_s: 30.0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn smootherstep_values_and_derivatives() {
        assert_eq!(smootherstep(0.0), [0.0, 0.0, 0.0]);
        assert_eq!(smootherstep(1.0), [1.0, 0.0, 0.0]);
        assert_eq!(smootherstep(0.5), [0.5, 1.875, 0.0]);
        let [f, f1, f2] = smootherstep(0.25);
        assert!((f - 0.103515625).abs() < 1e-15);
        assert!((f1 - 30.0 * 0.0625 * 0.5625).abs() < 1e-15);
        assert!((f2 - 60.0 * 0.25 * 0.75 * 0.5).abs() < 1e-15);
        for i in 1..100 {
            let u = i as f64 / 100.0;
            let h = 1e-6;
            let (m, p) = (smootherstep(u - h), smootherstep(u + h));
            let s = smootherstep(u);
            assert!(((p[0] - m[0]) / (2.0 * h) - s[1]).abs() < 1e-8);
            assert!(((p[1] - m[1]) / (2.0 * h) - s[2]).abs() < 1e-7);
        }
    }

    /// The oval and the heart, against values of outer_loop/src/trajectory.rs's formulas.
    #[test]
    fn oval_and_heart_match_the_paper_formulas() {
        for &t in &[0.0, 0.3, 1.7, 5.0, 12.34, 40.0, 77.7] {
            let (s, c) = f64::sin_cos(t);
            let o = Oval.sample(t);
            assert_eq!(o.p, [1.0 + s, c]);
            assert_eq!(o.v, [c, -s]);
            assert_eq!(o.a, [-s, -c]);
        }
        let h = Heart.sample(0.0);
        assert_eq!(h.p, [0.0, 5.0]);
        assert_eq!(h.v, [0.0, 0.0]);
        let w = PI / 20.0;
        assert_eq!(h.a, [0.0, w * w * 41.0]);
        // t = 10 s: wt = π/2 (values in closed form).
        let h = Heart.sample(10.0);
        assert!(
            (h.p[0] - 16.0).abs() < 1e-12 && (h.p[1] - 4.0).abs() < 1e-12,
            "{h:?}"
        );
        assert!(h.v[0].abs() < 1e-12 && (h.v[1] - w * (-13.0 - 6.0)).abs() < 1e-12);
        assert!(
            (h.a[0] - w * w * (-48.0)).abs() < 1e-12
                && (h.a[1] - w * w * (-20.0 + 16.0)).abs() < 1e-12
        );
        // t = 20 s (bottom cusp): (0, −13 − 5 + 2 − 1) = (0, −17).
        let h = Heart.sample(20.0);
        assert!(h.p[0].abs() < 1e-12 && (h.p[1] + 17.0).abs() < 1e-12);
        assert!(h.v[0].abs() < 1e-12 && h.v[1].abs() < 1e-12);
        assert_eq!(Heart.stops(45.0), Some(vec![0.0, 20.0, 40.0]));
        assert_eq!(Heart.stops(40.0), Some(vec![0.0, 20.0, 40.0]));
        assert_eq!(Heart.stops(39.9), Some(vec![0.0, 20.0]));
        assert_eq!(Oval.stops(45.0), None);
    }

    #[test]
    fn circle_figure8_lane_and_sine_in_closed_form() {
        let c = Circle {
            centre: [1.0, -2.0],
            radius: 2.0,
            rate: -0.75,
        };
        let s = c.sample(0.0);
        assert_eq!(s.p, [3.0, -2.0]);
        assert_eq!(s.v, [0.0, -1.5]);
        assert_eq!(s.a, [-1.125, -0.0]);
        let s = c.sample(std::f64::consts::FRAC_PI_2 / 0.75);
        assert!((s.p[0] - 1.0).abs() < 1e-12 && (s.p[1] + 4.0).abs() < 1e-12);

        let f = Figure8 {
            centre: [0.5, 0.25],
            size: 3.0,
            omega: TAU / 15.0,
        };
        let s = f.sample(0.0);
        assert_eq!(s.p, [0.5, 0.25]);
        assert_eq!(s.v, [3.0 * TAU / 15.0, 3.0 * TAU / 15.0]);
        let s = f.sample(3.75); // quarter period: (A, 0)
        assert!((s.p[0] - 3.5).abs() < 1e-12 && (s.p[1] - 0.25).abs() < 1e-12);
        assert!((s.a[0] + 3.0 * (TAU / 15.0).powi(2)).abs() < 1e-12);

        let l = LaneChange {
            speed: 2.0,
            offset: 1.0,
            change: 4.0,
            straight: 3.0,
        };
        // x = 2 t: straight to x = 3, change to x = 7, straight to 10, change back to 14.
        assert_eq!(l.sample(1.0).p, [2.0, 0.0]);
        assert_eq!(l.sample(2.5).p, [5.0, 0.5]);
        assert_eq!(l.sample(2.5).v, [2.0, 1.875 * 2.0 / 4.0]);
        assert_eq!(l.sample(4.0).p, [8.0, 1.0]);
        assert_eq!(l.sample(6.0).p, [12.0, 0.5]);
        assert_eq!(l.sample(6.0).v, [2.0, -1.875 * 2.0 / 4.0]);
        assert_eq!(l.sample(7.5).p, [15.0, 0.0]);
        let s = l.sample(1.5 + 0.5); // u = 0.25 into the first change
        assert_eq!(s.a, [0.0, 5.625 * 4.0 / 16.0]);
        assert_eq!(l.sample(-1.0).p[1], 0.5); // x = −2 ≡ 12 (period 14): midway back

        let w = SineLane {
            speed: 1.5,
            amplitude: 0.5,
            k: TAU / 6.0,
        };
        let s = w.sample(1.0); // x = 1.5: a quarter wavelength
        assert_eq!(s.p[0], 1.5);
        assert!((s.p[1] - 0.5).abs() < 1e-15);
        assert!((s.a[1] + 0.5 * (TAU / 6.0).powi(2) * 2.25).abs() < 1e-12);
        assert_eq!(w.sample(0.0).v, [1.5, 0.5 * TAU / 6.0 * 1.5]);
    }
}
