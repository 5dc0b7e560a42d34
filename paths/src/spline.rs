//! Knot tables and their interpolants: the quintic Hermite on (p, ṗ, p̈) that every sampled
//! path is evaluated with, and the not-a-knot cubic spline that supplies the derivatives a file
//! does not give.
//!
//! Theory of operation. A knot carries a position and its first two derivatives. Between two
//! knots the quintic Hermite interpolant is the unique degree-5 polynomial that matches all six
//! values at both ends (de Boor, *A Practical Guide to Splines*, ch. I; Hermite interpolation),
//! so a table whose knots share (p, ṗ, p̈) with their neighbours is C² by construction. A cubic
//! spline is stored the same way: its values, slopes and second derivatives at the knots are
//! knots of a quintic Hermite that reproduces the cubic pieces exactly (a cubic satisfies the six
//! end conditions itself, and the interpolant is unique), so one evaluator serves every kind.
//!
//! The not-a-knot spline (de Boor, ch. IV, "not-a-knot end condition") makes the third
//! derivative continuous at the second and the last-but-one knot instead of forcing the end
//! curvature to zero as a natural spline does, so that a path does not start and end flat.

use crate::RefSample;

/// One knot: the time (s; for a table in arc length, m), the position (m), its first (m/s or
/// m/m) and second (m/s² or 1/m) derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Knot {
    /// Parameter value: time in s (files) or arc length in m (corner tables).
    pub t: f64,
    /// Position, m.
    pub p: [f64; 2],
    /// First derivative with respect to `t`.
    pub v: [f64; 2],
    /// Second derivative with respect to `t`.
    pub a: [f64; 2],
}

impl Knot {
    /// The knot as a sample (its own values, bit for bit).
    pub fn sample(&self) -> RefSample {
        RefSample {
            p: self.p,
            v: self.v,
            a: self.a,
        }
    }
}

/// The quintic Hermite interpolant between `k0` and `k1` at `t` (normally `k0.t < t < k1.t`).
///
/// With h = t₁ − t₀, s = (t − t₀)/h and, per coordinate, Δ = p₁ − p₀, V₀ = h ṗ₀, V₁ = h ṗ₁,
/// A₀ = h² p̈₀, A₁ = h² p̈₁, the interpolant is p(s) = Σ cⱼ sʲ with
/// c₀ = p₀, c₁ = V₀, c₂ = A₀/2,
/// c₃ = 10Δ − 6V₀ − 4V₁ − (3/2)A₀ + A₁/2,
/// c₄ = −15Δ + 8V₀ + 7V₁ + (3/2)A₀ − A₁,
/// c₅ = 6Δ − 3V₀ − 3V₁ − A₀/2 + A₁/2
/// (the power form of the six quintic Hermite basis functions; it meets p, ṗ, p̈ at s = 0 and 1).
pub(crate) fn hermite(k0: &Knot, k1: &Knot, t: f64) -> RefSample {
    let h = k1.t - k0.t;
    let s = (t - k0.t) / h;
    let mut out = RefSample::default();
    for j in 0..2 {
        let d = k1.p[j] - k0.p[j];
        let v0 = h * k0.v[j];
        let v1 = h * k1.v[j];
        let a0 = h * h * k0.a[j];
        let a1 = h * h * k1.a[j];
        let c1 = v0;
        let c2 = 0.5 * a0;
        let c3 = 10.0 * d - 6.0 * v0 - 4.0 * v1 - 1.5 * a0 + 0.5 * a1;
        let c4 = -15.0 * d + 8.0 * v0 + 7.0 * v1 + 1.5 * a0 - a1;
        let c5 = 6.0 * d - 3.0 * v0 - 3.0 * v1 - 0.5 * a0 + 0.5 * a1;
        out.p[j] = k0.p[j] + s * (c1 + s * (c2 + s * (c3 + s * (c4 + s * c5))));
        out.v[j] = (c1 + s * (2.0 * c2 + s * (3.0 * c3 + s * (4.0 * c4 + s * 5.0 * c5)))) / h;
        out.a[j] = (2.0 * c2 + s * (6.0 * c3 + s * (12.0 * c4 + s * 20.0 * c5))) / (h * h);
    }
    out
}

/// A table at `t` inside [first knot, last knot]: the knot itself when `t` is one (bit for bit,
/// signed zeros included), else the quintic Hermite of the interval found by binary search.
/// Outside the range the nearest end interval is extrapolated; callers clamp first.
pub(crate) fn eval(knots: &[Knot], t: f64) -> RefSample {
    // Index of the first knot after t (knots are strictly increasing in t).
    let i = knots.partition_point(|k| k.t <= t);
    let (k0, k1) = match (knots.get(i.wrapping_sub(1)), knots.get(i)) {
        (Some(k0), _) if k0.t == t => return k0.sample(),
        (Some(k0), Some(k1)) => (k0, k1),
        // Before the first knot or after the last: the end interval, extrapolated.
        (None, _) => match (knots.first(), knots.get(1)) {
            (Some(k0), Some(k1)) => (k0, k1),
            (Some(k0), None) => return k0.sample(),
            _ => return RefSample::default(),
        },
        (Some(k0), None) => match knots.len().checked_sub(2).and_then(|j| knots.get(j)) {
            Some(kp) => (kp, k0),
            None => return k0.sample(),
        },
    };
    hermite(k0, k1, t)
}

/// Second derivatives Mᵢ at the knots of the not-a-knot cubic spline through (tᵢ, yᵢ), n ≥ 4.
///
/// Interior equations (the C² condition, de Boor ch. IV):
/// h_{i−1} M_{i−1} + 2(h_{i−1} + h_i) M_i + h_i M_{i+1} = 6 (d_i − d_{i−1}), d_i = (y_{i+1} − y_i)/h_i.
/// Not-a-knot at t₁: (M₁ − M₀)/h₀ = (M₂ − M₁)/h₁, so M₀ = ((h₀ + h₁) M₁ − h₀ M₂)/h₁, and the same
/// at t_{n−2}; substituted into the first and last interior rows the system stays tridiagonal and
/// strictly diagonally dominant, so the Thomas algorithm needs no pivoting.
/// Fewer than 4 knots: all zeros (the callers require 4).
pub(crate) fn not_a_knot_moments(t: &[f64], y: &[f64]) -> Vec<f64> {
    let n = t.len().min(y.len());
    let mut m = vec![0.0; n];
    if n < 4 {
        return m;
    }
    let h: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    let d: Vec<f64> = (0..n - 1).map(|i| (y[i + 1] - y[i]) / h[i]).collect();
    // Rows r = 1 ..= n−2 stored at index r − 1.
    let rows = n - 2;
    let mut sub = vec![0.0; rows];
    let mut diag = vec![0.0; rows];
    let mut sup = vec![0.0; rows];
    let mut rhs = vec![0.0; rows];
    for r in 1..=n - 2 {
        let i = r - 1;
        sub[i] = h[r - 1];
        diag[i] = 2.0 * (h[r - 1] + h[r]);
        sup[i] = h[r];
        rhs[i] = 6.0 * (d[r] - d[r - 1]);
    }
    // Not-a-knot at t₁: M₀ eliminated from row 1.
    let (h0, h1) = (h[0], h[1]);
    diag[0] += h0 * (h0 + h1) / h1;
    sup[0] -= h0 * h0 / h1;
    sub[0] = 0.0;
    // Not-a-knot at t_{n−2}: M_{n−1} eliminated from row n−2.
    let (ha, hb) = (h[n - 3], h[n - 2]);
    diag[rows - 1] += hb * (ha + hb) / ha;
    sub[rows - 1] -= hb * hb / ha;
    sup[rows - 1] = 0.0;
    // Thomas algorithm.
    for i in 1..rows {
        let w = sub[i] / diag[i - 1];
        diag[i] -= w * sup[i - 1];
        rhs[i] -= w * rhs[i - 1];
    }
    m[rows] = rhs[rows - 1] / diag[rows - 1];
    for i in (0..rows - 1).rev() {
        m[i + 1] = (rhs[i] - sup[i] * m[i + 2]) / diag[i];
    }
    m[0] = ((h0 + h1) * m[1] - h0 * m[2]) / h1;
    m[n - 1] = ((ha + hb) * m[n - 2] - hb * m[n - 3]) / ha;
    m
}

/// Slopes S'(tᵢ) of the cubic spline with values `y` and second derivatives `m` at the knots:
/// S'(tᵢ) = dᵢ − hᵢ (2Mᵢ + M_{i+1})/6, and at the last knot d_{n−2} + h_{n−2}(M_{n−2} + 2M_{n−1})/6
/// (differentiating the moment form of the cubic piece).
pub(crate) fn slopes(t: &[f64], y: &[f64], m: &[f64]) -> Vec<f64> {
    let n = t.len().min(y.len()).min(m.len());
    if n < 2 {
        return vec![0.0; n];
    }
    let mut s = Vec::with_capacity(n);
    for i in 0..n - 1 {
        let h = t[i + 1] - t[i];
        let d = (y[i + 1] - y[i]) / h;
        s.push(d - h * (2.0 * m[i] + m[i + 1]) / 6.0);
    }
    let h = t[n - 1] - t[n - 2];
    let d = (y[n - 1] - y[n - 2]) / h;
    s.push(d + h * (m[n - 2] + 2.0 * m[n - 1]) / 6.0);
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn knot(t: f64, f: &dyn Fn(f64) -> [f64; 3]) -> Knot {
        let [p, v, a] = f(t);
        Knot {
            t,
            p: [p, -p],
            v: [v, -v],
            a: [a, -a],
        }
    }

    /// A quintic is reproduced exactly by its own Hermite data.
    #[test]
    fn hermite_reproduces_a_quintic() {
        let f = |t: f64| {
            [
                1.0 - 2.0 * t + 0.5 * t.powi(2) + 0.3 * t.powi(3) - 0.7 * t.powi(4)
                    + 0.2 * t.powi(5),
                -2.0 + t + 0.9 * t.powi(2) - 2.8 * t.powi(3) + t.powi(4),
                1.0 + 1.8 * t - 8.4 * t.powi(2) + 4.0 * t.powi(3),
            ]
        };
        let (k0, k1) = (knot(0.3, &f), knot(1.1, &f));
        for i in 0..=20 {
            let t = 0.3 + 0.8 * i as f64 / 20.0;
            let s = hermite(&k0, &k1, t);
            let [p, v, a] = f(t);
            assert!((s.p[0] - p).abs() < 1e-13, "p at {t}");
            assert!((s.v[0] - v).abs() < 1e-12, "v at {t}");
            assert!((s.a[0] - a).abs() < 1e-11, "a at {t}");
            assert!((s.p[1] + p).abs() < 1e-13 && (s.v[1] + v).abs() < 1e-12);
            assert!((s.a[1] + a).abs() < 1e-11);
        }
    }

    #[test]
    fn eval_returns_knots_bit_for_bit_and_extrapolates_the_end_intervals() {
        let f = |t: f64| [t * t * t, 3.0 * t * t, 6.0 * t];
        let knots: Vec<Knot> = [0.0, 0.5, 1.25, 2.0].iter().map(|&t| knot(t, &f)).collect();
        for k in &knots {
            assert_eq!(eval(&knots, k.t), k.sample());
        }
        let neg_zero = [Knot {
            t: 0.0,
            p: [-0.0, -0.0],
            v: [0.0; 2],
            a: [0.0; 2],
        }];
        assert!(eval(&neg_zero, 0.0).p[0].is_sign_negative());
        for t in [-0.5, 0.2, 1.0, 1.9, 2.5] {
            let s = eval(&knots, t);
            assert!((s.p[0] - t * t * t).abs() < 1e-12, "{t}");
            assert!((s.a[0] - 6.0 * t).abs() < 1e-10, "{t}");
        }
        assert_eq!(eval(&knots[..1], 5.0), knots[0].sample());
        assert_eq!(eval(&[], 5.0), RefSample::default());
        assert_eq!(eval(&knots[..1], -5.0), knots[0].sample());
    }

    /// Not-a-knot reproduces any cubic, on uneven knots, at n = 4 and beyond.
    #[test]
    fn not_a_knot_reproduces_cubics() {
        let c = |t: f64| 0.7 - 1.3 * t + 0.4 * t * t - 0.25 * t * t * t;
        let c1 = |t: f64| -1.3 + 0.8 * t - 0.75 * t * t;
        let c2 = |t: f64| 0.8 - 1.5 * t;
        for n in [4usize, 5, 9] {
            let t: Vec<f64> = (0..n)
                .map(|i| i as f64 * 0.3 + 0.05 * (i * i) as f64)
                .collect();
            let y: Vec<f64> = t.iter().map(|&t| c(t)).collect();
            let m = not_a_knot_moments(&t, &y);
            let s = slopes(&t, &y, &m);
            for i in 0..n {
                assert!((m[i] - c2(t[i])).abs() < 1e-11, "n={n} M[{i}]");
                assert!((s[i] - c1(t[i])).abs() < 1e-11, "n={n} S'[{i}]");
            }
        }
        assert_eq!(
            not_a_knot_moments(&[0.0, 1.0, 2.0], &[1.0, 2.0, 0.0]),
            vec![0.0; 3]
        );
        assert_eq!(slopes(&[0.0], &[1.0], &[0.0]), vec![0.0]);
    }

    /// The moments satisfy the interior C² equations and the not-a-knot conditions on data that
    /// is no cubic.
    #[test]
    fn moments_meet_their_equations() {
        let t = [0.0, 0.1, 0.25, 0.3, 0.5, 0.55, 0.7];
        let y = [0.0, 1.0, -0.5, 0.2, 2.0, 1.5, -1.0];
        let m = not_a_knot_moments(&t, &y);
        let n = t.len();
        let h: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
        let d: Vec<f64> = (0..n - 1).map(|i| (y[i + 1] - y[i]) / h[i]).collect();
        for i in 1..n - 1 {
            let lhs = h[i - 1] * m[i - 1] + 2.0 * (h[i - 1] + h[i]) * m[i] + h[i] * m[i + 1];
            assert!((lhs - 6.0 * (d[i] - d[i - 1])).abs() < 1e-9, "row {i}");
        }
        let j = |i: usize| (m[i + 1] - m[i]) / h[i];
        assert!((j(0) - j(1)).abs() < 1e-8 * j(0).abs().max(1.0));
        assert!((j(n - 2) - j(n - 3)).abs() < 1e-8 * j(n - 2).abs().max(1.0));
        // The slopes are the derivative of the cubic pieces at both of their ends.
        let s = slopes(&t, &y, &m);
        for i in 0..n - 1 {
            let right = d[i] + h[i] * (m[i] + 2.0 * m[i + 1]) / 6.0;
            assert!(
                (right - s[i + 1]).abs() < 1e-9,
                "slope continuity at {}",
                i + 1
            );
        }
    }
}
