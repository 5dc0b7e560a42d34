//! `paths`: reference paths as data (SPEC §8), pure.
//!
//! Theory of operation. A path is a reference `x_D(t) = (x_D, y_D)` (m) with its first and
//! second time derivatives, evaluated by [`Path::sample`] at any t (s); the laws see only these
//! three vectors, never which path they come from. A [`Path`] is resolved once from
//! `scenario.path` by [`Path::resolve`], either a built-in (one entry of the registry
//! `BUILTINS` below, with its parameters in `[scenario.<name>]`) or a CSV file whose text the
//! caller has read. After that it is immutable and cheap to clone (the data sit behind an
//! `Arc`), and `sample` neither allocates nor fails.
//!
//! Built-ins (analytic in t; parameters, defaults and ranges in [`Path::resolve`]):
//!
//! | name | curve | period |
//! | --- | --- | --- |
//! | `oval` | (34) x = 1 + sin t, y = cos t | 2π s |
//! | `heart` | (35) with SPEC §7.4, cusps at t = 20 k s | 40 s |
//! | `circle` | centre + R(cos φ, sin φ), φ = ±v t/R, from centre + (R, 0) | 2πR/v |
//! | `figure8` | lemniscate of Gerono x = A sin ωt, y = (A/2) sin 2ωt | 2π/ω |
//! | `lane_change` | x = v t, y: straights and smootherstep lane changes | none (open) |
//! | `sine_lane` | x = v t, y = A sin(2πx/λ) | none (open) |
//! | `rounded_rect` | w × h rectangle, corners of continuous curvature (one corner tabulated) | L/v |
//! | `random` | seeded Fourier loop within speed and curvature bounds | 2π/Ω |
//!
//! Files (module `csv`): `t,x,y` and optionally `vx,vy` and `ax,ay`, 10 Hz or faster, the first
//! sample's t shifted to 0. The interpolant depends on what the file gives ([`SplineKind`]):
//!
//! - `t,x,y` only: a C² cubic spline per coordinate with not-a-knot end conditions (the ends
//!   keep the curvature of the data instead of being forced straight as with a natural spline);
//! - with `vx,vy`: the velocities as given, the accelerations from the not-a-knot cubic spline
//!   through the velocity samples, and the positions by the quintic Hermite on (p, v, a): C²;
//! - with `vx,vy,ax,ay`: the quintic Hermite on (p, v, a) as given: C².
//!
//! Every kind is stored as knots (t, p, v, a) and evaluated by the quintic Hermite of the
//! interval that binary search finds; at a knot the knot's own values are returned bit for bit.
//! Before t = 0 the path is clamped (the t = 0 sample, derivatives included); after the last
//! sample it holds the last point with v = a = 0.
//!
//! Feasibility (SPEC §8) is [`check`]: speed against lateral slip, and the exact-tracking
//! torque of (1)–(2) against half the torque limit.

use std::fmt;
use std::fmt::Write as _;
use std::sync::Arc;

pub mod check;
mod csv;
mod error;
mod params;
mod random;
mod rounded_rect;
mod spline;

mod builtin;

pub use error::{PathError, Unreadable};

pub use params::ParamDoc;

/// The caller's file reader for [`Path::resolve`]: the text of the file a spec names, or why
/// not (the shell's own error, its message goes into [`PathError::Unresolved`]). The library
/// reads no file itself.
pub type ReadFile<'a> = dyn FnMut(&str) -> Result<String, Unreadable> + 'a;
use params::Params;
use spline::Knot;

/// D, Ḋ, D̈ at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RefSample {
    /// (x_D, y_D), m.
    pub p: [f64; 2],
    /// ẋ_D, m/s.
    pub v: [f64; 2],
    /// ẍ_D, m/s².
    pub a: [f64; 2],
}

/// How a file's samples are interpolated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SplineKind {
    /// `t,x,y` only: a C² cubic spline per coordinate, not-a-knot end conditions.
    CubicNotAKnot,
    /// `t,x,y,vx,vy`: ẍ from a not-a-knot cubic spline through the velocities, then the
    /// quintic Hermite on (p, v, a): C².
    HermiteVelocitySpline,
    /// `t,x,y,vx,vy,ax,ay`: the quintic Hermite on (p, v, a) as given: C².
    QuinticHermite,
}

impl SplineKind {
    /// Stable lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            SplineKind::CubicNotAKnot => "cubic_not_a_knot",
            SplineKind::HermiteVelocitySpline => "hermite_velocity_spline",
            SplineKind::QuinticHermite => "quintic_hermite",
        }
    }
}

/// A curve: one built-in, or a file's knots.
pub(crate) trait Curve: Send + Sync + fmt::Debug {
    /// D, Ḋ, D̈ at t (s). No allocation.
    fn sample(&self, t: f64) -> RefSample;
    /// The speed minima in [0, `duration_s`] when known in closed form; None: scan.
    fn stops(&self, _duration_s: f64) -> Option<Vec<f64>> {
        None
    }
}

/// What a built-in's builder returns.
pub(crate) struct Built {
    pub curve: Box<dyn Curve>,
    /// s; None for an open path.
    pub period_s: Option<f64>,
    /// (x m, y m, θ rad).
    pub own_start_pose: Option<[f64; 3]>,
    /// s.
    pub default_duration_s: f64,
}

/// One built-in: its name (`scenario.path`), its parameter keys (`[scenario.<name>]`) and its
/// builder.
pub(crate) struct Builtin {
    pub name: &'static str,
    pub keys: &'static [&'static str],
    pub build: fn(&Params) -> Result<Built, PathError>,
}

/// The registry: adding a built-in is one line here (and its module). Nothing else matches on
/// a built-in's name.
pub(crate) const BUILTINS: &[Builtin] = &[
    Builtin {
        name: "oval",
        keys: &[],
        build: builtin::oval,
    },
    Builtin {
        name: "heart",
        keys: &[],
        build: builtin::heart,
    },
    Builtin {
        name: "circle",
        keys: builtin::CIRCLE_KEYS,
        build: builtin::circle,
    },
    Builtin {
        name: "figure8",
        keys: builtin::FIGURE8_KEYS,
        build: builtin::figure8,
    },
    Builtin {
        name: "lane_change",
        keys: builtin::LANE_CHANGE_KEYS,
        build: builtin::lane_change,
    },
    Builtin {
        name: "sine_lane",
        keys: builtin::SINE_LANE_KEYS,
        build: builtin::sine_lane,
    },
    Builtin {
        name: "rounded_rect",
        keys: rounded_rect::KEYS,
        build: rounded_rect::build,
    },
    Builtin {
        name: "random",
        keys: random::KEYS,
        build: random::build,
    },
];

/// A file's knots: clamped before t = 0, held (v = a = 0) after the last.
#[derive(Debug)]
struct Sampled {
    knots: Vec<Knot>,
}

impl Curve for Sampled {
    fn sample(&self, t: f64) -> RefSample {
        let (Some(first), Some(last)) = (self.knots.first(), self.knots.last()) else {
            return RefSample::default();
        };
        if t > last.t {
            RefSample {
                p: last.p,
                v: [0.0; 2],
                a: [0.0; 2],
            }
        } else if t > first.t {
            spline::eval(&self.knots, t)
        } else {
            // Before the start, and NaN: the first sample.
            first.sample()
        }
    }
}

struct Inner {
    name: String,
    curve: Box<dyn Curve>,
    default_duration_s: f64,
    own_start_pose: Option<[f64; 3]>,
    period_s: Option<f64>,
    spline_kind: Option<SplineKind>,
    source_text: Option<String>,
}

/// A reference path: a built-in or a file, resolved once, immutable, cheap to clone.
#[derive(Clone)]
pub struct Path {
    inner: Arc<Inner>,
}

impl fmt::Debug for Path {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Path")
            .field("name", &self.inner.name)
            .field("spline_kind", &self.inner.spline_kind)
            .field("period_s", &self.inner.period_s)
            .finish_non_exhaustive()
    }
}

/// Scan rate of [`Path::stops`] and [`Path::start_on_tangent`], Hz (1 ms steps; t = k/rate).
const SCAN_HZ: f64 = 1000.0;
/// [`Path::stops`]: a local speed minimum below this is a stop, m/s.
const STOP_SPEED_MPS: f64 = 0.05;

impl Path {
    /// Each built-in's parameters as its constructor reads them with every key absent (name,
    /// then key, default and rule in the order read), for the configuration reference.
    pub fn documented_params() -> Vec<(&'static str, Vec<ParamDoc>)> {
        BUILTINS
            .iter()
            .map(|b| {
                let record = std::cell::RefCell::new(Vec::new());
                if let Ok(mut p) = Params::new(b.name, None, b.keys) {
                    p.record = Some(&record);
                    // A constructor that refuses its defaults still documents what it read.
                    let _ = (b.build)(&p);
                }
                (b.name, record.into_inner())
            })
            .collect()
    }

    /// The built-in names, in registry order.
    pub fn builtin_names() -> impl Iterator<Item = &'static str> {
        BUILTINS.iter().map(|b| b.name)
    }

    /// Resolve `scenario.path`: a built-in name or a CSV file. `params` is the `[scenario]`
    /// TOML table (the built-in's parameters are its sub-table `[scenario.<name>]`, absent =
    /// defaults); `read_file` is a callback that returns a file's text (the caller does the
    /// I/O), called only for files, with `spec` as given.
    ///
    /// Built-in parameters (every key optional; numbers may be TOML integers or floats):
    /// - `circle`: `radius_m` (2.0, (0, 1e4]), `speed_mps` (1.5, (0, 100]), `centre_m`
    ///   ([0, 0], each in [−1e6, 1e6]), `clockwise` (false);
    /// - `figure8`: `size_m` = A (3.0), `period_s` (15.0, (0, 1e6]), `centre_m` ([0, 0]);
    /// - `lane_change`: `speed_mps` (1.5), `offset_m` (1.0, [−1e3, 1e3], positive = left
    ///   first), `change_length_m` (4.0), `straight_length_m` (4.0, [0, 1e4]);
    /// - `sine_lane`: `speed_mps` (1.5, the speed along x), `amplitude_m` (0.5, [0, 1e3]),
    ///   `wavelength_m` (6.0);
    /// - `rounded_rect`: `width_m` (6.0), `height_m` (4.0), `corner_radius_m` (1.0, up to what
    ///   fits: min(w, h)/(2·0.9243…)), `speed_mps` (1.5);
    /// - `random`: `seed` (1, integer ≥ 0), `speed_min_mps` (1.2), `speed_max_mps` (2.5, above
    ///   the minimum), `max_curvature_per_m` (1.0, (0, 1e3]), `size_m` (4.0, the RMS radius);
    /// - `oval`, `heart`: none.
    ///
    /// Lengths are in (0, 1e4] m and speeds in (0, 100] m/s unless said otherwise.
    pub fn resolve(
        spec: &str,
        params: Option<&toml::Table>,
        read_file: &mut ReadFile,
    ) -> Result<Path, PathError> {
        if let Some(b) = BUILTINS.iter().find(|b| b.name == spec) {
            let p = Params::new(b.name, params, b.keys)?;
            let built = (b.build)(&p)?;
            return Ok(Path {
                inner: Arc::new(Inner {
                    name: b.name.to_string(),
                    curve: built.curve,
                    default_duration_s: built.default_duration_s,
                    own_start_pose: built.own_start_pose,
                    period_s: built.period_s,
                    spline_kind: None,
                    source_text: None,
                }),
            });
        }
        match read_file(spec) {
            Ok(text) => Path::from_csv(spec, &text),
            Err(reason) => Err(PathError::Unresolved {
                spec: spec.to_string(),
                builtins: Path::builtin_names().collect::<Vec<_>>().join(", "),
                reason: reason.to_string(),
            }),
        }
    }

    /// A path from a CSV file's text (format: module doc); `name` is the file's name, used in
    /// messages and returned by [`Path::name`].
    pub fn from_csv(name: &str, text: &str) -> Result<Path, PathError> {
        let (knots, kind) = csv::parse(name, text)?;
        let last_t = knots.last().map_or(0.0, |k| k.t);
        Ok(Path {
            inner: Arc::new(Inner {
                name: name.to_string(),
                curve: Box::new(Sampled { knots }),
                default_duration_s: last_t,
                own_start_pose: None,
                period_s: None,
                spline_kind: Some(kind),
                source_text: Some(text.to_string()),
            }),
        })
    }

    /// D, Ḋ, D̈ at t (s): m, m/s, m/s². No allocation, no failure (NaN in, NaN out for the
    /// built-ins; a file clamps NaN to its first sample).
    pub fn sample(&self, t: f64) -> RefSample {
        self.inner.curve.sample(t)
    }

    /// "oval", "circle", "random", …, or the file's name as given.
    pub fn name(&self) -> &str {
        &self.inner.name
    }

    /// The run length when the scenario gives none, s: oval 20, heart 80, the other built-ins
    /// 30, a file its last t (after the shift to 0).
    pub fn default_duration_s(&self) -> f64 {
        self.inner.default_duration_s
    }

    /// The scenario's own start pose (x m, y m, θ rad): oval (0.7, 1.2, 0), heart (−1.2, 4, 0)
    /// (SPEC §6); None for the others.
    pub fn own_start_pose(&self) -> Option<[f64; 3]> {
        self.inner.own_start_pose
    }

    /// The pose on the path at t = 0 facing its tangent, plus `offset` = (along the tangent m,
    /// to the left of it m, heading rad). The tangent is the direction of Ḋ(0); where
    /// |Ḋ(0)| ≤ 1e-9 m/s that of D̈(0); where that vanishes too (≤ 1e-9 m/s²), the direction
    /// to the first point, scanning at 1 ms over the default duration, that is more than 1e-9 m
    /// from D(0); a path that never moves faces +x.
    pub fn start_on_tangent(&self, offset: [f64; 3]) -> [f64; 3] {
        const TINY: f64 = 1e-9;
        let s0 = self.sample(0.0);
        let dir = if s0.v[0].hypot(s0.v[1]) > TINY {
            s0.v
        } else if s0.a[0].hypot(s0.a[1]) > TINY {
            s0.a
        } else {
            let steps = (self.default_duration_s() * SCAN_HZ).min(1e7) as u64;
            (1..=steps)
                .map(|k| self.sample(k as f64 / SCAN_HZ).p)
                .map(|p| [p[0] - s0.p[0], p[1] - s0.p[1]])
                .find(|d| d[0].hypot(d[1]) > TINY)
                .unwrap_or([1.0, 0.0])
        };
        let heading = dir[1].atan2(dir[0]);
        let n = dir[0].hypot(dir[1]);
        let (u, l) = ([dir[0] / n, dir[1] / n], [-dir[1] / n, dir[0] / n]);
        [
            s0.p[0] + offset[0] * u[0] + offset[1] * l[0],
            s0.p[1] + offset[0] * u[1] + offset[1] * l[1],
            heading + offset[2],
        ]
    }

    /// The period of a closed path, s (D(t + T) = D(t)): oval 2π, heart 40, circle 2πR/v,
    /// figure8 its `period_s`, rounded_rect perimeter/v, random 2π/Ω; None for the open
    /// built-ins and for files.
    pub fn period_s(&self) -> Option<f64> {
        self.inner.period_s
    }

    /// The instants in [0, `duration_s`] where the speed has a local minimum below 0.05 m/s:
    /// the heart's cusps 0, 20, 40, … s in closed form; for the rest a scan at 1 ms that takes
    /// a minimum once the speed has risen more than 1e-6 m/s above it (or the scan ends), and
    /// reports the first instant of a flat minimum (e.g. a file's held end). O(duration/1 ms).
    pub fn stops(&self, duration_s: f64) -> Vec<f64> {
        if duration_s.is_nan() || duration_s < 0.0 {
            return Vec::new();
        }
        if let Some(s) = self.inner.curve.stops(duration_s) {
            return s;
        }
        const RISE: f64 = 1e-6; // m/s
        const FALL: f64 = 1e-9; // m/s: smaller drops are rounding
        let speed = |k: u64| {
            let v = self.sample(k as f64 / SCAN_HZ).v;
            v[0].hypot(v[1])
        };
        let n = (duration_s * SCAN_HZ + 1e-6) as u64;
        let mut out = Vec::new();
        let (mut seeking_min, mut best, mut best_k) = (true, speed(0), 0u64);
        for k in 1..=n {
            let s = speed(k);
            if seeking_min {
                if s < best - FALL {
                    (best, best_k) = (s, k);
                } else if s > best + RISE {
                    if best < STOP_SPEED_MPS {
                        out.push(best_k as f64 / SCAN_HZ);
                    }
                    (seeking_min, best) = (false, s);
                }
            } else if s > best {
                best = s;
            } else if s < best - RISE {
                (seeking_min, best, best_k) = (true, s, k);
            }
        }
        if seeking_min && best < STOP_SPEED_MPS {
            out.push(best_k as f64 / SCAN_HZ);
        }
        out
    }

    /// For a file: the interpolation used ([`SplineKind`], chosen by the columns given); None
    /// for a built-in.
    pub fn spline_kind(&self) -> Option<SplineKind> {
        self.inner.spline_kind
    }

    /// `t,x,y,vx,vy,ax,ay` samples at t = k/`rate_hz` (k = 0, 1, … while t ≤ `duration_s`),
    /// every number in Rust's shortest round-trip form (`{:?}`: parses back bit for bit). The
    /// header alone when the rate is not a positive finite number or the duration is negative
    /// or not finite. At 10 Hz or more and ≥ 4 rows it is itself a valid path file.
    pub fn to_csv(&self, duration_s: f64, rate_hz: f64) -> String {
        let mut out = String::from("t,x,y,vx,vy,ax,ay\n");
        if !(rate_hz > 0.0 && rate_hz.is_finite() && duration_s >= 0.0 && duration_s.is_finite()) {
            return out;
        }
        let n = (duration_s * rate_hz + 1e-9) as u64;
        for k in 0..=n {
            let t = k as f64 / rate_hz;
            let s = self.sample(t);
            // Writing to a String cannot fail.
            let _ = writeln!(
                out,
                "{t:?},{:?},{:?},{:?},{:?},{:?},{:?}",
                s.p[0], s.p[1], s.v[0], s.v[1], s.a[0], s.a[1]
            );
        }
        out
    }

    /// For a file: its CSV text verbatim (a log can store it, and [`Path::from_csv`] on it gives
    /// the same samples bit for bit); None for a built-in.
    pub fn source_text(&self) -> Option<&str> {
        self.inner.source_text.as_deref()
    }
}

#[cfg(test)]
mod tests;
