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
            torque_limit_nm: cfg.actuator().torque_limit_nm,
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
        let mut acc = Accumulator::new(ctx.clone(), *cfg, rows.len() as u64);
        for r in rows {
            acc.push(r);
        }
        acc.finish()
    }
}

/// Hysteresis state of [`crossings`], one sample at a time.
#[derive(Debug, Clone, Copy, Default)]
struct Crossings {
    side: i8,
    n: u64,
}

impl Crossings {
    fn push(&mut self, v: f64, mag: f64, h: f64, band: f64) {
        if mag <= band {
            return;
        }
        let s = if v > h {
            1
        } else if v < -h {
            -1
        } else {
            0
        };
        if s != 0 {
            if self.side != 0 && s != self.side {
                self.n += 1;
            }
            self.side = s;
        }
    }
}

/// The metrics of a trace computed one row at a time, in constant memory: what a run of any
/// length feeds as its rows arrive. `expected` is the number of rows of the whole run; the
/// steady window is the rows from index `expected / 2` on (for a trace given whole,
/// `expected = rows.len()`, and [`Metrics::with_context`] is this accumulator, bit for bit).
///
/// Settling and the crossings window need no look-back: the settling time is the time of the
/// row after the last one outside the band, and after settling every row is inside the band,
/// where [`crossings`] counts nothing; so crossings are counted over the steady window and
/// reported only when the run never settled.
#[derive(Debug, Clone)]
pub struct Accumulator {
    ctx: Context,
    cfg: MetricsConfig,
    half: u64,
    i: u64,
    first: Option<TraceRow>,
    prev: Option<TraceRow>,
    last: Option<TraceRow>,
    sum_e2: f64,
    max_e: f64,
    steady_sum: f64,
    steady_n: u64,
    steady_max: f64,
    track_sum: f64,
    track_n: u64,
    track_max: f64,
    cusp_max: Option<f64>,
    worst: [f64; 2],
    last_out: Option<u64>,
    t_after_out: Option<f64>,
    t_half: Option<f64>,
    cross: [Crossings; 2],
    tv: f64,
    peak: f64,
    effort: f64,
    saturated: u64,
}

impl Accumulator {
    /// An empty accumulator for a run of `expected` rows.
    pub fn new(ctx: Context, cfg: MetricsConfig, expected: u64) -> Accumulator {
        Accumulator {
            ctx,
            cfg,
            half: expected / 2,
            i: 0,
            first: None,
            prev: None,
            last: None,
            // `Sum` for f64 starts at −0.0; so do these, to stay bit for bit.
            sum_e2: -0.0,
            max_e: 0.0,
            steady_sum: -0.0,
            steady_n: 0,
            steady_max: 0.0,
            track_sum: -0.0,
            track_n: 0,
            track_max: 0.0,
            cusp_max: None,
            worst: [0.0; 2],
            last_out: None,
            t_after_out: None,
            t_half: None,
            cross: [Crossings::default(); 2],
            tv: -0.0,
            peak: 0.0,
            effort: -0.0,
            saturated: 0,
        }
    }

    /// Rows taken so far.
    pub fn rows(&self) -> u64 {
        self.i
    }

    /// Takes the next row.
    pub fn push(&mut self, r: &TraceRow) {
        let i = self.i;
        self.i += 1;
        let e = r.error_m();
        let ex = r.x_d - r.x;
        let ey = r.y_d - r.y;
        let first = *self.first.get_or_insert(*r);
        self.max_e = self.max_e.max(e);
        self.sum_e2 += e * e;
        let near = |t: f64, c: f64| (t - c).abs() <= CUSP_MARGIN_S;
        if i >= self.half {
            self.steady_sum += e;
            self.steady_n += 1;
            self.steady_max = self.steady_max.max(e);
            if !self.ctx.cusps.iter().any(|&c| near(r.t, c)) {
                self.track_sum += e;
                self.track_n += 1;
                self.track_max = self.track_max.max(e);
            }
            let (h, band) = (self.cfg.crossing_hysteresis_m, self.cfg.settle_band_m);
            self.cross[0].push(ex, e, h, band);
            self.cross[1].push(ey, e, h, band);
        }
        if i == self.half {
            self.t_half = Some(r.t);
        }
        if self.ctx.cusps.iter().any(|&c| c > 0.0 && near(r.t, c)) {
            self.cusp_max = Some(self.cusp_max.map_or(e, |m| m.max(e)));
        }
        // The transient is the rows before the steady window (at least the first row).
        if i < self.half.max(1) {
            let (ex0, ey0) = (first.x_d - first.x, first.y_d - first.y);
            self.worst[0] = self.worst[0].max(-ex0.signum() * ex);
            self.worst[1] = self.worst[1].max(-ey0.signum() * ey);
        }
        if self.last_out.is_some_and(|o| o + 1 == i) {
            self.t_after_out = Some(r.t);
        }
        if e > self.cfg.settle_band_m {
            self.last_out = Some(i);
            self.t_after_out = None;
        }
        if let Some(p) = self.prev {
            self.tv += (r.tau_r - p.tau_r).abs() + (r.tau_l - p.tau_l).abs();
        }
        self.peak = self.peak.max(r.tau_r.abs().max(r.tau_l.abs()));
        self.effort += r.tau_r * r.tau_r + r.tau_l * r.tau_l;
        if let Some(l) = self.ctx.torque_limit_nm {
            let at = |t: f64| t.abs() >= l * (1.0 - 1e-12);
            self.saturated += (at(r.tau_r) || at(r.tau_l)) as u64;
        }
        self.prev = Some(*r);
        self.last = Some(*r);
    }

    /// The metrics of the rows taken. No row: all zero.
    pub fn finish(&self) -> Metrics {
        let (Some(first), Some(last)) = (self.first, self.last) else {
            return Metrics::default();
        };
        let n = self.i as f64;
        let pct = |e0: f64, worst: f64| {
            if e0.abs() < 1e-12 {
                0.0
            } else {
                100.0 * worst / e0.abs()
            }
        };
        // (settled at, crossings counted from): the row after the last one outside the band.
        let settling_s = match self.last_out {
            None => Some(first.t),
            Some(_) => self.t_after_out,
        };
        let (window_start_s, zero_crossings) = match settling_s {
            Some(t) => (t, 0),
            None => (
                self.t_half.unwrap_or(last.t),
                self.cross[0].n + self.cross[1].n,
            ),
        };
        Metrics {
            error: ErrorStats {
                max_m: self.max_e,
                rms_m: (self.sum_e2 / n).sqrt(),
                steady_mean_m: self.steady_sum / self.steady_n as f64,
                steady_max_m: self.steady_max,
                tracking_mean_m: if self.track_n == 0 {
                    0.0
                } else {
                    self.track_sum / self.track_n as f64
                },
                tracking_max_m: self.track_max,
                cusp_max_m: self.cusp_max,
            },
            overshoot_pct: Overshoot {
                x: pct(first.x_d - first.x, self.worst[0]),
                y: pct(first.y_d - first.y, self.worst[1]),
            },
            settling_s,
            oscillation: Oscillation {
                zero_crossings,
                torque_total_variation: self.tv,
                window_start_s,
            },
            torque_peak_nm: self.peak,
            effort: self.effort * self.ctx.dt,
            torque_saturated_fraction: match self.ctx.torque_limit_nm {
                None => 0.0,
                Some(_) => self.saturated as f64 / n,
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
        let mut c = Crossings::default();
        for (v, mag) in values {
            c.push(v, mag, h, band);
        }
        c.n
    }

    /// The whole-trace definitions, kept as the oracle of [`Accumulator`].
    fn batch(rows: &[TraceRow], ctx: &Context, cfg: &MetricsConfig) -> Metrics {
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

    fn bits(m: &Metrics) -> String {
        // Debug of f64 is exact (shortest round trip); compare the text to compare the bits.
        format!("{m:?}")
    }

    proptest::proptest! {
        /// The streaming accumulator is the whole-trace definitions, bit for bit, on traces
        /// that settle, that never settle, with cusps and with a torque limit.
        #[test]
        fn the_accumulator_is_the_batch_definitions_bit_for_bit(
            errs in proptest::collection::vec((-0.5f64..0.5, -0.5f64..0.5, -30.0f64..30.0), 0..300),
            decay in 0.0f64..1.0,
            cusp in proptest::option::of(0.0f64..30.0),
            limit in proptest::option::of(1.0f64..25.0),
            band in 0.0f64..0.2,
        ) {
            let rows: Vec<TraceRow> = errs
                .iter()
                .enumerate()
                .map(|(i, &(ex, ey, tau))| {
                    let t = i as f64 * 0.1;
                    let k = (-decay * t).exp();
                    let mut r = row(t, ex * k, ey * k, tau.clamp(-25.0, 25.0));
                    r.tau_l = if let Some(l) = limit { (tau * 2.0).clamp(-l, l) } else { -tau };
                    r
                })
                .collect();
            let ctx = Context { dt: 0.1, cusps: cusp.into_iter().chain([0.0]).collect(), torque_limit_nm: limit };
            let cfg = MetricsConfig { settle_band_m: band, crossing_hysteresis_m: 0.01, divergence_bound_m: 10.0 };
            proptest::prop_assert_eq!(bits(&Metrics::with_context(&rows, &ctx, &cfg)), bits(&batch(&rows, &ctx, &cfg)));
        }
    }
}
