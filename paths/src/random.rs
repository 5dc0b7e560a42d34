//! `random`: a seeded, smooth, closed path within speed and curvature bounds.
//!
//! Theory of operation. A draw is a closed curve c(τ), τ ∈ [0, 2π), written as a Fourier series
//! of harmonics 1..4 (dimensionless): harmonic 1 is an ellipse of semi-axes 1 and e ∈ [0.55, 1],
//! turned by a random angle and run either way round; harmonics k = 2..4 have coefficients
//! uniform in ±0.45/k² (they bend the ellipse into eggs, beans and rounded
//! triangles; larger ones rarely keep the speed within a factor of about 2). Its coefficients come
//! from splitmix64 (Steele, Lea, Flood, *Fast splittable pseudorandom number generators*, 2014)
//! seeded with `seed`, so a seed names the same numbers on every machine.
//!
//! The draw is then scaled: in space by σ = `size_m` / rms|c| (so `size_m` is the curve's RMS
//! radius about its centre, the origin), and in time by τ = Ω t with σΩ = √(v_min v_max / (min|c′|
//! max|c′|)), which puts the speed range geometrically in the middle of [v_min, v_max]. On a
//! scan of 2048 points per lap the draw is kept when the speed then lies in
//! [1.01 v_min, v_max/1.01] and the curvature |c′ × c″| / (σ |c′|³) ≤ 0.99 κ_max (the 1 % margins
//! cover the gaps between scan points); otherwise the next PRNG values are drawn, up to 1000
//! draws.
//!
//! Bits. Everything here uses only IEEE-754 +, −, ×, ÷ and √ (correctly rounded on every
//! platform, and Rust never fuses them), including the sine and cosine, which are computed by
//! [`sin_cos`] below instead of the platform's libm: the same seed and parameters give the same
//! path, bit for bit, on every machine and in every version that keeps this file's arithmetic.

use std::f64::consts::TAU;

use crate::params::{Params, Range, LENGTH_M, SPEED_MPS};
use crate::{Built, Curve, PathError, RefSample};

/// Harmonics per coordinate.
const HARMONICS: usize = 4;
/// Scan points per lap.
const SCAN: usize = 2048;
/// Draws before giving up.
pub(crate) const MAX_DRAWS: usize = 1000;
/// Relative margin kept inside each bound.
const MARGIN: f64 = 0.01;

/// splitmix64 (Steele et al. 2014; the reference constants of Vigna's `splitmix64.c`).
#[derive(Debug, Clone)]
pub(crate) struct SplitMix64(u64);

impl SplitMix64 {
    pub fn new(seed: u64) -> Self {
        SplitMix64(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1): the top 53 bits.
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in [−1, 1).
    pub fn signed(&mut self) -> f64 {
        2.0 * self.unit() - 1.0
    }
}

/// sin x and cos x from IEEE basic operations only (so the bits do not depend on the
/// platform's libm): Cody–Waite reduction by π/2 in three parts (fdlibm's `__ieee754_rem_pio2`
/// constants; exact products for |x| < 2²⁰·π/2, accurate to a few ulps well beyond), then the
/// Taylor series of sin and cos on |r| ≤ π/4, to the terms r¹⁷/17! and r¹⁸/18! (truncation
/// below 1e-19). Non-finite x gives NaN.
pub(crate) fn sin_cos(x: f64) -> (f64, f64) {
    const PIO2_1: f64 = 1.570_796_326_734_125_6e0; // first 33 bits of π/2
    const PIO2_2: f64 = 6.077_100_506_303_966e-11; // next 33 bits
    const PIO2_3: f64 = 2.022_266_248_711_166_5e-21; // next 33 bits
    const PIO2_3T: f64 = 8.478_427_660_368_9e-32; // π/2 − the three above
    if !x.is_finite() {
        return (f64::NAN, f64::NAN);
    }
    // Far out, first the exact remainder by the double nearest 2π (fmod is exact, so
    // deterministic; such angles carry no accurate phase anyway).
    let x = if x.abs() > 1e9 { x % TAU } else { x };
    let n = (x * std::f64::consts::FRAC_2_PI).round();
    let r = (((x - n * PIO2_1) - n * PIO2_2) - n * PIO2_3) - n * PIO2_3T;
    let r2 = r * r;
    // sin r = r (1 − r²/3! (1 − r²/(4·5) (1 − …))), nested from the r¹⁷ term.
    let mut s = 1.0;
    let mut c = 1.0;
    for k in (1..=8).rev() {
        let k = k as f64;
        s = 1.0 - r2 / ((2.0 * k) * (2.0 * k + 1.0)) * s;
    }
    for k in (1..=9).rev() {
        let k = k as f64;
        c = 1.0 - r2 / ((2.0 * k - 1.0) * (2.0 * k)) * c;
    }
    let s = r * s;
    // Quadrant n mod 4 (n is an integer-valued float; `as` saturates, never panics).
    match (n as i64).rem_euclid(4) {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// A closed Fourier path: x(t) = Σₖ aₖ cos kΩt + bₖ sin kΩt, y likewise, k = 1..4.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Fourier {
    /// Ω, rad/s.
    omega: f64,
    /// (aₖ, bₖ) of x for k = 1..4, m.
    x: [[f64; 2]; HARMONICS],
    /// (aₖ, bₖ) of y for k = 1..4, m.
    y: [[f64; 2]; HARMONICS],
}

impl Fourier {
    /// Position, velocity and acceleration at τ = Ω t with d/dt = Ω d/dτ.
    fn eval(&self, t: f64) -> RefSample {
        let w = self.omega;
        let (s1, c1) = sin_cos(w * t);
        let (mut s, mut c) = (s1, c1);
        let mut out = RefSample::default();
        for k in 0..HARMONICS {
            let kf = (k + 1) as f64;
            for (j, ab) in [self.x[k], self.y[k]].iter().enumerate() {
                let (a, b) = (ab[0], ab[1]);
                out.p[j] += a * c + b * s;
                out.v[j] += kf * w * (b * c - a * s);
                out.a[j] -= kf * kf * w * w * (a * c + b * s);
            }
            // sin, cos of (k+1)τ by the angle-addition formulas.
            (s, c) = (s * c1 + c * s1, c * c1 - s * s1);
        }
        out
    }
}

impl Curve for Fourier {
    fn sample(&self, t: f64) -> RefSample {
        self.eval(t)
    }
}

/// sin kτⱼ, cos kτⱼ on the scan τⱼ = 2πj/SCAN, k = 1..4.
fn scan_table() -> Vec<[(f64, f64); HARMONICS]> {
    (0..SCAN)
        .map(|j| {
            let tau = TAU * j as f64 / SCAN as f64;
            let mut row = [(0.0, 0.0); HARMONICS];
            for (k, e) in row.iter_mut().enumerate() {
                *e = sin_cos((k + 1) as f64 * tau);
            }
            row
        })
        .collect()
}

/// One draw of dimensionless coefficients (see the module doc).
fn draw(rng: &mut SplitMix64) -> ([[f64; 2]; HARMONICS], [[f64; 2]; HARMONICS]) {
    let e = 0.55 + 0.45 * rng.unit();
    let (sa, ca) = sin_cos(TAU * rng.unit());
    let dir = if rng.unit() < 0.5 { 1.0 } else { -1.0 };
    let mut x = [[0.0; 2]; HARMONICS];
    let mut y = [[0.0; 2]; HARMONICS];
    // Rot(α)·(cos τ, dir·e·sin τ).
    x[0] = [ca, -dir * e * sa];
    y[0] = [sa, dir * e * ca];
    for k in 1..HARMONICS {
        let amp = 0.45 / ((k + 1) * (k + 1)) as f64;
        x[k] = [amp * rng.signed(), amp * rng.signed()];
        y[k] = [amp * rng.signed(), amp * rng.signed()];
    }
    (x, y)
}

/// The bounds a draw must meet.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Bounds {
    /// m/s.
    pub speed_min: f64,
    /// m/s.
    pub speed_max: f64,
    /// 1/m.
    pub curvature_max: f64,
    /// RMS radius, m.
    pub size: f64,
}

/// The draw scaled to the bounds, or None when it cannot meet them.
fn fit(
    x: &[[f64; 2]; HARMONICS],
    y: &[[f64; 2]; HARMONICS],
    table: &[[(f64, f64); HARMONICS]],
    b: &Bounds,
) -> Option<Fourier> {
    let (mut r2, mut smin, mut smax, mut kraw) = (0.0, f64::INFINITY, 0.0f64, 0.0f64);
    for row in table {
        let (mut p, mut d1, mut d2) = ([0.0; 2], [0.0; 2], [0.0; 2]);
        for (k, &(s, c)) in row.iter().enumerate() {
            let kf = (k + 1) as f64;
            for (j, ab) in [x[k], y[k]].iter().enumerate() {
                p[j] += ab[0] * c + ab[1] * s;
                d1[j] += kf * (ab[1] * c - ab[0] * s);
                d2[j] -= kf * kf * (ab[0] * c + ab[1] * s);
            }
        }
        r2 += p[0] * p[0] + p[1] * p[1];
        let sp = (d1[0] * d1[0] + d1[1] * d1[1]).sqrt();
        smin = smin.min(sp);
        smax = smax.max(sp);
        kraw = kraw.max((d1[0] * d2[1] - d1[1] * d2[0]).abs() / (sp * sp * sp));
    }
    let rms = (r2 / table.len() as f64).sqrt();
    // NaN-safe: every test is written so that NaN fails it.
    if !(smin > 0.0 && rms > 0.0) {
        return None;
    }
    let sigma = b.size / rms;
    let sw = (b.speed_min * b.speed_max / (smin * smax)).sqrt(); // σΩ
                                                                 // With σΩ centred, the speeds span [√(v_min v_max/ρ), √(v_min v_max ρ)], ρ = max|c′|/min|c′|:
                                                                 // both bounds hold with the margin exactly when ρ (1 + m)² ≤ v_max/v_min.
    let ok = smax / smin * (1.0 + MARGIN) * (1.0 + MARGIN) <= b.speed_max / b.speed_min
        && kraw / sigma <= b.curvature_max * (1.0 - MARGIN);
    if !ok {
        return None;
    }
    let scale = |c: &[[f64; 2]; HARMONICS]| c.map(|ab| [sigma * ab[0], sigma * ab[1]]);
    Some(Fourier {
        omega: sw / sigma,
        x: scale(x),
        y: scale(y),
    })
}

/// The first draw of `seed` that meets `bounds` (or None after [`MAX_DRAWS`]), and how many
/// draws it took.
pub(crate) fn generate(seed: u64, bounds: &Bounds) -> (Option<Fourier>, usize) {
    let table = scan_table();
    let mut rng = SplitMix64::new(seed);
    for n in 1..=MAX_DRAWS {
        let (x, y) = draw(&mut rng);
        if let Some(f) = fit(&x, &y, &table, bounds) {
            return (Some(f), n);
        }
    }
    (None, MAX_DRAWS)
}

pub(crate) const KEYS: &[&str] = &[
    "seed",
    "speed_min_mps",
    "speed_max_mps",
    "max_curvature_per_m",
    "size_m",
];

pub(crate) fn build(p: &Params) -> Result<Built, PathError> {
    let seed = p.natural("seed", 1)?;
    let speed_min = p.number("speed_min_mps", 1.2, SPEED_MPS)?;
    let speed_max = p.number("speed_max_mps", 2.5, SPEED_MPS)?;
    // The maximum must exceed the minimum (an open lower bound at speed_min).
    let speed_max = p.check(
        "speed_max_mps",
        speed_max,
        Range::open_closed(speed_min, SPEED_MPS.hi),
    )?;
    let curvature_max = p.number("max_curvature_per_m", 1.0, Range::open_closed(0.0, 1e3))?;
    let size = p.number("size_m", 4.0, LENGTH_M)?;
    let bounds = Bounds {
        speed_min,
        speed_max,
        curvature_max,
        size,
    };
    match generate(seed, &bounds) {
        (Some(f), _) => {
            let period = TAU / f.omega;
            Ok(Built {
                curve: Box::new(f),
                period_s: Some(period),
                own_start_pose: None,
                default_duration_s: 30.0,
            })
        }
        (None, draws) => Err(PathError::NoDraw {
            key: p.prefix().to_string(),
            draws,
            bounds: format!(
                "speed in [{speed_min}, {speed_max}] m/s, curvature ≤ {curvature_max} 1/m, size {size} m"
            ),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Vigna's splitmix64.c with seed 0 gives these first outputs.
    #[test]
    fn splitmix_matches_the_reference_sequence() {
        let mut r = SplitMix64::new(0);
        assert_eq!(r.next_u64(), 0xe220_a839_7b1d_cdaf);
        assert_eq!(r.next_u64(), 0x6e78_9e6a_a1b9_65f4);
        assert_eq!(r.next_u64(), 0x06c4_5d18_8009_454f);
        let mut r = SplitMix64::new(1234567);
        assert_eq!(r.next_u64(), 6457827717110365317);
        assert_eq!(r.next_u64(), 3203168211198807973);
        let mut r = SplitMix64::new(7);
        for _ in 0..1000 {
            let u = r.unit();
            assert!((0.0..1.0).contains(&u));
            let s = r.signed();
            assert!((-1.0..1.0).contains(&s));
        }
        let mut r = SplitMix64::new(u64::MAX);
        let u = r.unit();
        assert_eq!(
            u,
            (SplitMix64::new(u64::MAX).next_u64() >> 11) as f64 / 9007199254740992.0
        );
    }

    #[test]
    fn sin_cos_agrees_with_libm() {
        let mut worst: f64 = 0.0;
        for i in -20000..20000 {
            let x = i as f64 * 0.0137 + 0.001;
            let (s, c) = sin_cos(x);
            worst = worst.max((s - x.sin()).abs()).max((c - x.cos()).abs());
        }
        assert!(worst < 4e-16, "{worst}");
        for x in [1e5, 123456.789, -98765.4321, 1e6 + 0.5] {
            let (s, c) = sin_cos(x);
            assert!(
                (s - x.sin()).abs() < 1e-15 && (c - x.cos()).abs() < 1e-15,
                "{x}"
            );
        }
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        let (s, c) = sin_cos(std::f64::consts::FRAC_PI_2);
        assert!((s - 1.0).abs() < 1e-16 && c.abs() < 1e-16);
        let (s, c) = sin_cos(std::f64::consts::PI);
        assert!(s.abs() < 1e-15 && (c + 1.0).abs() < 1e-16);
        let (s, c) = sin_cos(-std::f64::consts::FRAC_PI_2);
        assert!((s + 1.0).abs() < 1e-16 && c.abs() < 1e-16);
        assert!(sin_cos(f64::NAN).0.is_nan() && sin_cos(f64::INFINITY).1.is_nan());
        let (s, c) = sin_cos(1e300);
        assert!(s.is_finite() && c.is_finite());
    }

    #[test]
    fn an_impossible_bound_gives_up_after_every_draw() {
        let b = Bounds {
            speed_min: 1.0,
            speed_max: 1.001,
            curvature_max: 1.0,
            size: 4.0,
        };
        assert_eq!(generate(3, &b), (None, MAX_DRAWS));
    }

    /// A draw that fails one bound only is rejected, and passes when that bound is widened.
    #[test]
    fn each_bound_rejects() {
        let table = scan_table();
        let (x, y) = draw(&mut SplitMix64::new(11));
        let ok = Bounds {
            speed_min: 0.1,
            speed_max: 100.0,
            curvature_max: 100.0,
            size: 4.0,
        };
        let f = fit(&x, &y, &table, &ok).expect("wide bounds");
        // The scale: RMS radius = size.
        let r2: f64 = (0..1000)
            .map(|i| {
                let p = f.eval(i as f64 / 1000.0 * TAU / f.omega).p;
                p[0] * p[0] + p[1] * p[1]
            })
            .sum::<f64>()
            / 1000.0;
        assert!((r2.sqrt() - 4.0).abs() < 1e-6, "{}", r2.sqrt());
        // The speed range is centred geometrically in [0.1, 100].
        let sp: Vec<f64> = (0..SCAN)
            .map(|i| {
                let v = f.eval(i as f64 / SCAN as f64 * TAU / f.omega).v;
                v[0].hypot(v[1])
            })
            .collect();
        let (lo, hi) = sp
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(a, b), &s| (a.min(s), b.max(s)));
        assert!((lo * hi - 10.0).abs() < 1e-9, "{lo} {hi}");
        let narrow = |speed_min, speed_max, curvature_max| Bounds {
            speed_min,
            speed_max,
            curvature_max,
            size: 4.0,
        };
        // Only the ratio v_max/v_min matters: ρ·1.01² must fit in it.
        assert!(fit(&x, &y, &table, &narrow(lo * 0.99, hi * 1.03, 100.0)).is_some());
        assert!(fit(&x, &y, &table, &narrow(lo, hi * 1.025, 100.0)).is_some());
        assert!(fit(&x, &y, &table, &narrow(lo, hi * 1.015, 100.0)).is_none());
        assert!(fit(&x, &y, &table, &narrow(lo / 1.025, hi, 100.0)).is_some());
        assert!(fit(&x, &y, &table, &narrow(lo / 1.015, hi, 100.0)).is_none());
        let kmax = (0..SCAN)
            .map(|i| {
                let s = f.eval(i as f64 / SCAN as f64 * TAU / f.omega);
                (s.v[0] * s.a[1] - s.v[1] * s.a[0]).abs() / s.v[0].hypot(s.v[1]).powi(3)
            })
            .fold(0.0, f64::max);
        assert!(fit(&x, &y, &table, &narrow(0.1, 100.0, kmax * 1.02)).is_some());
        assert!(fit(&x, &y, &table, &narrow(0.1, 100.0, kmax * 1.005)).is_none());
        // A degenerate draw (a point) is never accepted.
        let zero = [[0.0; 2]; HARMONICS];
        assert!(fit(&zero, &zero, &table, &ok).is_none());
    }
}
