//! Tracking metrics of a run, computed from its trace (SPEC §6). Definitions, also given in
//! REPRODUCTION.md:
//!
//! - error: |D − M| at every plant tick; `max_m`, `rms_m` over the run; `steady_mean_m`,
//!   `steady_max_m` over the last half of the run (the steady state); `tracking_mean_m`,
//!   `tracking_max_m` over the same window minus 2 s on either side of every cusp of the
//!   reference (|ẋ_D| = 0: the heart's t = 0, 20, 40, … s; the oval has none, so there they equal
//!   the steady figures), which separates tracking from the cusps' unavoidable transients;
//!   `cusp_max_m`: max |D − M| within 2 s of every cusp after the start (the heart's t = 20,
//!   40, 60, 80 s; the start's own cusp holds the initial transient), over the whole run; `None`
//!   (JSON null) where the run has no such cusp (the oval).
//! - overshoot (per world axis a ∈ {x, y}): with e_a = a_D − a and e_a(0) the initial error,
//!   `100 · max(0, max over the first half of −sign(e_a(0))·e_a) / |e_a(0)|`: how far the error
//!   goes past zero to the other side during the transient, relative to where it started.
//! - settling time: the first time after which |D − M| stays ≤ `metrics.settle_band_m` to the
//!   end; `None` (JSON null) when the last sample is outside the band.
//! - oscillation: `zero_crossings` counts sign changes of e_x and e_y (with hysteresis
//!   `metrics.crossing_hysteresis_m`) after settling, or over the last half when it never
//!   settles, counting a crossing only where |D − M| is outside the settling band (inside it a
//!   component's sign is noise, not oscillation); `torque_total_variation` = Σ_k (|Δτ_R| +
//!   |Δτ_L|) over the run, N·m (chattering).
//! - `torque_peak_nm` = max |τ| over both wheels; `effort` = ∫ (τ_R² + τ_L²) dt, N²·m²·s;
//!   `torque_saturated_fraction`: with a torque limit, the fraction of ticks at which a wheel's
//!   torque is at the limit (0 without one).

use crate::trace::TraceRow;
use msgs::config::{Config, MetricsConfig};
use outer_loop::Trajectory;
use serde::Serialize;

/// Half-width of the window taken out around each cusp for the tracking figures, s.
pub const CUSP_MARGIN_S: f64 = 2.0;

/// What the metrics need to know about the run besides its trace.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Context {
    /// Plant tick, s.
    pub dt: f64,
    /// The reference's cusps, s.
    pub cusps: Vec<f64>,
    /// `robot.torque_limit_nm`.
    pub torque_limit_nm: Option<f64>,
}

impl Context {
    /// The context of a configuration.
    pub fn of(cfg: &Config) -> Context {
        Context {
            dt: cfg.rates.plant_dt(),
            cusps: Trajectory::of(cfg).cusps(cfg.duration_s()),
            torque_limit_nm: cfg.robot.torque_limit_nm,
        }
    }
}

/// Error statistics, m.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct ErrorStats {
    /// Max |D − M| over the run.
    pub max_m: f64,
    /// RMS of |D − M| over the run.
    pub rms_m: f64,
    /// Mean |D − M| over the last half.
    pub steady_mean_m: f64,
    /// Max |D − M| over the last half.
    pub steady_max_m: f64,
    /// Mean |D − M| over the last half without the cusps' ±2 s.
    pub tracking_mean_m: f64,
    /// Max |D − M| over the last half without the cusps' ±2 s.
    pub tracking_max_m: f64,
    /// Max |D − M| within ±2 s of the cusps after the start; `None` without one.
    pub cusp_max_m: Option<f64>,
}

/// Per-axis overshoot, %.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct Overshoot {
    /// Along x.
    pub x: f64,
    /// Along y.
    pub y: f64,
}

/// Oscillation measures.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct Oscillation {
    /// Zero crossings of e_x plus those of e_y after settling.
    pub zero_crossings: u64,
    /// Σ |Δτ| over both wheels, N·m.
    pub torque_total_variation: f64,
    /// Start of the window in which crossings were counted, s.
    pub window_start_s: f64,
}

/// All tracking metrics of one run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct Metrics {
    /// |D − M| statistics.
    pub error: ErrorStats,
    /// Overshoot in % of the initial error.
    pub overshoot_pct: Overshoot,
    /// Settling time, s; `None` if never settled.
    pub settling_s: Option<f64>,
    /// Oscillation.
    pub oscillation: Oscillation,
    /// Peak |τ|, N·m.
    pub torque_peak_nm: f64,
    /// ∫ |τ|² dt.
    pub effort: f64,
    /// Fraction of ticks with a wheel at the torque limit (0 without a limit).
    pub torque_saturated_fraction: f64,
}

fn overshoot(e0: f64, rest: impl Iterator<Item = f64>) -> f64 {
    if e0.abs() < 1e-12 {
        return 0.0;
    }
    let worst = rest.map(|e| -e0.signum() * e).fold(0.0_f64, f64::max);
    100.0 * worst / e0.abs()
}

/// Sign changes of a component `v` with hysteresis `h`, seen only at samples whose error
/// magnitude exceeds `band` (pairs `(v, |e|)`).
fn crossings(values: impl Iterator<Item = (f64, f64)>, h: f64, band: f64) -> u64 {
    let mut side = 0i8;
    let mut n = 0;
    for (v, mag) in values {
        if mag <= band {
            continue;
        }
        let s = if v > h {
            1
        } else if v < -h {
            -1
        } else {
            0
        };
        if s != 0 {
            if side != 0 && s != side {
                n += 1;
            }
            side = s;
        }
    }
    n
}

impl Metrics {
    /// The metrics of a run of configuration `cfg` (its tick, the reference's cusps, its torque
    /// limit).
    pub fn of(rows: &[TraceRow], cfg: &Config) -> Metrics {
        Self::with_context(rows, &Context::of(cfg), &cfg.metrics)
    }

    /// Computes the metrics of a trace sampled every `dt` seconds, as if the reference had no
    /// cusp and there were no torque limit. Empty trace: all zero.
    pub fn compute(rows: &[TraceRow], dt: f64, cfg: &MetricsConfig) -> Metrics {
        let ctx = Context {
            dt,
            ..Context::default()
        };
        Self::with_context(rows, &ctx, cfg)
    }

    /// Computes the metrics of a trace in its context. Empty trace: all zero.
    pub fn with_context(rows: &[TraceRow], ctx: &Context, cfg: &MetricsConfig) -> Metrics {
        let dt = ctx.dt;
        let n = rows.len();
        if n == 0 {
            return Metrics::default();
        }
        let half = n / 2;
        let err: Vec<f64> = rows.iter().map(TraceRow::error_m).collect();
        let steady = &err[half..];
        let near_cusp = |t: f64| ctx.cusps.iter().any(|c| (t - c).abs() <= CUSP_MARGIN_S);
        let tracking: Vec<f64> = rows[half..]
            .iter()
            .zip(steady)
            .filter(|(r, _)| !near_cusp(r.t))
            .map(|(_, e)| *e)
            .collect();
        let error = ErrorStats {
            max_m: err.iter().copied().fold(0.0, f64::max),
            rms_m: (err.iter().map(|e| e * e).sum::<f64>() / n as f64).sqrt(),
            steady_mean_m: steady.iter().sum::<f64>() / steady.len() as f64,
            steady_max_m: steady.iter().copied().fold(0.0, f64::max),
            tracking_mean_m: if tracking.is_empty() {
                0.0
            } else {
                tracking.iter().sum::<f64>() / tracking.len() as f64
            },
            tracking_max_m: tracking.iter().copied().fold(0.0, f64::max),
            cusp_max_m: rows
                .iter()
                .zip(&err)
                .filter(|(r, _)| {
                    ctx.cusps
                        .iter()
                        .any(|&c| c > 0.0 && (r.t - c).abs() <= CUSP_MARGIN_S)
                })
                .map(|(_, e)| *e)
                .reduce(f64::max),
        };
        let ex = |r: &TraceRow| r.x_d - r.x;
        let ey = |r: &TraceRow| r.y_d - r.y;
        let transient = &rows[..half.max(1)];
        let overshoot_pct = Overshoot {
            x: overshoot(ex(&rows[0]), transient.iter().map(ex)),
            y: overshoot(ey(&rows[0]), transient.iter().map(ey)),
        };
        let band = cfg.settle_band_m;
        let settle_idx = match err.iter().rposition(|&e| e > band) {
            None => Some(0),
            Some(i) if i + 1 < n => Some(i + 1),
            Some(_) => None,
        };
        let settling_s = settle_idx.map(|i| rows[i].t);
        let window = settle_idx.unwrap_or(half);
        let h = cfg.crossing_hysteresis_m;
        let w = &rows[window..];
        let mags = &err[window..];
        let zero_crossings = crossings(w.iter().map(ex).zip(mags.iter().copied()), h, band)
            + crossings(w.iter().map(ey).zip(mags.iter().copied()), h, band);
        let torque_total_variation = rows
            .windows(2)
            .map(|p| (p[1].tau_r - p[0].tau_r).abs() + (p[1].tau_l - p[0].tau_l).abs())
            .sum();
        let torque_peak_nm = rows
            .iter()
            .map(|r| r.tau_r.abs().max(r.tau_l.abs()))
            .fold(0.0, f64::max);
        let effort = rows
            .iter()
            .map(|r| r.tau_r * r.tau_r + r.tau_l * r.tau_l)
            .sum::<f64>()
            * dt;
        let torque_saturated_fraction = match ctx.torque_limit_nm {
            None => 0.0,
            Some(l) => {
                let at = |t: f64| t.abs() >= l * (1.0 - 1e-12);
                rows.iter().filter(|r| at(r.tau_r) || at(r.tau_l)).count() as f64 / n as f64
            }
        };
        Metrics {
            error,
            overshoot_pct,
            settling_s,
            oscillation: Oscillation {
                zero_crossings,
                torque_total_variation,
                window_start_s: rows[window].t,
            },
            torque_peak_nm,
            effort,
            torque_saturated_fraction,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(t: f64, ex: f64, ey: f64, tau: f64) -> TraceRow {
        TraceRow {
            t,
            x_d: ex,
            y_d: ey,
            tau_r: tau,
            tau_l: -tau,
            ..Default::default()
        }
    }

    #[test]
    fn known_signal_gives_known_metrics() {
        // e_x decays from 1 and overshoots to −0.1 at t=1, then 0; e_y = 0; τ toggles ±1.
        let dt = 0.5;
        let rows = [
            row(0.0, 1.0, 0.0, 1.0),
            row(0.5, 0.5, 0.0, -1.0),
            row(1.0, -0.1, 0.0, 1.0),
            row(1.5, 0.0, 0.0, -1.0),
            row(2.0, 0.0, 0.0, 1.0),
            row(2.5, 0.0, 0.0, -1.0),
        ];
        let cfg = MetricsConfig {
            settle_band_m: 0.2,
            crossing_hysteresis_m: 0.05,
            divergence_bound_m: 10.0,
        };
        let m = Metrics::compute(&rows, dt, &cfg);
        assert_eq!(m.error.max_m, 1.0);
        assert_eq!(m.error.steady_mean_m, 0.0);
        assert!((m.overshoot_pct.x - 10.0).abs() < 1e-12);
        assert_eq!(m.overshoot_pct.y, 0.0);
        assert_eq!(m.settling_s, Some(1.0));
        assert_eq!(m.oscillation.zero_crossings, 0);
        assert_eq!(m.oscillation.torque_total_variation, 20.0);
        assert_eq!(m.torque_peak_nm, 1.0);
        assert_eq!(m.effort, 6.0);
    }

    #[test]
    fn crossings_use_hysteresis_and_only_count_outside_the_band() {
        let v = [0.2, 0.01, -0.01, 0.02, -0.2, 0.3, -0.3];
        let big = v.iter().map(|&x| (x, 1.0));
        assert_eq!(crossings(big, 0.05, 0.02), 3);
        // Inside the settling band a component's sign changes are not oscillation.
        let small = v.iter().map(|&x| (x, 0.01));
        assert_eq!(crossings(small, 0.05, 0.02), 0);
    }

    /// The cusps' max takes the samples within ±2 s of every cusp after the start, over the
    /// whole run (not only the steady half), and is None without such a cusp.
    #[test]
    fn cusp_max_takes_the_windows_of_the_cusps_after_the_start() {
        let cfg = MetricsConfig::default();
        // 0.1 s samples over 0..30 s, error 0.01 m, with a bump of 0.5 m at t = 1 (near the
        // start's own cusp: not counted), 0.3 m at t = 18.5 (within 2 s of 20, in the first
        // half) and 0.9 m at t = 23 (outside every window).
        let rows: Vec<TraceRow> = (0..=300)
            .map(|i| {
                let t = i as f64 * 0.1;
                let e = match i {
                    10 => 0.5,
                    185 => 0.3,
                    230 => 0.9,
                    _ => 0.01,
                };
                row(t, e, 0.0, 0.0)
            })
            .collect();
        let ctx = Context {
            dt: 0.1,
            cusps: vec![0.0, 20.0],
            torque_limit_nm: None,
        };
        let m = Metrics::with_context(&rows, &ctx, &cfg);
        assert_eq!(m.error.cusp_max_m, Some(0.3));
        let none = Metrics::with_context(
            &rows,
            &Context {
                cusps: vec![0.0],
                ..ctx
            },
            &cfg,
        );
        assert_eq!(none.error.cusp_max_m, None);
        assert_eq!(Metrics::compute(&rows, 0.1, &cfg).error.cusp_max_m, None);
    }

    /// The tracking window leaves out ±2 s around each cusp; the saturated fraction counts the
    /// ticks at the limit.
    #[test]
    fn tracking_leaves_the_cusps_out_and_saturation_is_counted() {
        // 10 s at 10 Hz; error 1 m within 2 s of t = 8, else 0.1 m; torque at the limit for
        // the first 25 samples.
        let rows: Vec<TraceRow> = (0..100)
            .map(|i| {
                let t = i as f64 * 0.1;
                let e = if (t - 8.0f64).abs() <= 2.0 { 1.0 } else { 0.1 };
                row(t, e, 0.0, if i < 25 { 20.0 } else { 5.0 })
            })
            .collect();
        let cfg = MetricsConfig {
            settle_band_m: 0.02,
            crossing_hysteresis_m: 0.001,
            divergence_bound_m: 10.0,
        };
        let ctx = Context {
            dt: 0.1,
            cusps: vec![8.0],
            torque_limit_nm: Some(20.0),
        };
        let m = Metrics::with_context(&rows, &ctx, &cfg);
        assert!((m.error.tracking_mean_m - 0.1).abs() < 1e-12);
        assert!((m.error.tracking_max_m - 0.1).abs() < 1e-12);
        assert!(m.error.steady_max_m == 1.0 && m.error.steady_mean_m > 0.5);
        assert!((m.torque_saturated_fraction - 0.25).abs() < 1e-12);
        // No cusp, no limit: tracking = steady, nothing saturated.
        let m = Metrics::compute(&rows, 0.1, &cfg);
        assert_eq!(m.error.tracking_mean_m, m.error.steady_mean_m);
        assert_eq!(m.torque_saturated_fraction, 0.0);
    }
}
