//! The suite's paths: the table [`PATHS`], `--quick`'s subset and the default limits, and the
//! start offset every path is run from.

use serde::Serialize;

/// One path of the suite: an id, a built-in and its `--set`-style parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PathEntry {
    /// Short id, e.g. `circle-r2-v1.5` (the table's `path` column and the PNG's name).
    pub id: &'static str,
    /// The built-in (`scenario.path`).
    pub path: &'static str,
    /// Its parameters, as `(dotted key, TOML value)`.
    pub sets: &'static [(&'static str, &'static str)],
    /// Run length, s.
    pub duration_s: f64,
    /// Start of the gap run's stall of the velocity loop, s.
    pub gap_at_s: f64,
}

const fn entry(
    id: &'static str,
    path: &'static str,
    sets: &'static [(&'static str, &'static str)],
) -> PathEntry {
    PathEntry {
        id,
        path,
        sets,
        duration_s: 30.0,
        gap_at_s: 15.0,
    }
}

/// The suite's paths (one table; adding a path: one line). All 30 s with the gap at 15 s,
/// except the heart: 80 s (two laps) with the gap at 30 s.
pub const PATHS: &[PathEntry] = &[
    entry("oval", "oval", &[]),
    PathEntry {
        duration_s: 80.0,
        gap_at_s: 30.0,
        ..entry("heart", "heart", &[])
    },
    entry(
        "circle-r0.6-v0.8",
        "circle",
        &[
            ("scenario.circle.radius_m", "0.6"),
            ("scenario.circle.speed_mps", "0.8"),
        ],
    ),
    entry(
        "circle-r2-v1.5",
        "circle",
        &[
            ("scenario.circle.radius_m", "2.0"),
            ("scenario.circle.speed_mps", "1.5"),
        ],
    ),
    entry(
        "circle-r4-v1.5",
        "circle",
        &[
            ("scenario.circle.radius_m", "4.0"),
            ("scenario.circle.speed_mps", "1.5"),
        ],
    ),
    entry(
        "circle-r5-v2-cw",
        "circle",
        &[
            ("scenario.circle.radius_m", "5.0"),
            ("scenario.circle.speed_mps", "2.0"),
            ("scenario.circle.clockwise", "true"),
        ],
    ),
    entry(
        "figure8-a4-t12",
        "figure8",
        &[
            ("scenario.figure8.size_m", "4.0"),
            ("scenario.figure8.period_s", "12.0"),
        ],
    ),
    entry("lane_change", "lane_change", &[]),
    entry("sine_lane", "sine_lane", &[]),
    entry("rounded_rect", "rounded_rect", &[]),
    entry("random-1", "random", &[("scenario.random.seed", "1")]),
    entry("random-2", "random", &[("scenario.random.seed", "2")]),
    entry("random-3", "random", &[("scenario.random.seed", "3")]),
    entry("random-4", "random", &[("scenario.random.seed", "4")]),
];

/// `--quick`'s paths (ids of [`PATHS`]).
pub const QUICK_PATHS: [&str; 4] = ["oval", "circle-r2-v1.5", "lane_change", "random-1"];
/// `--quick`'s run length, s.
pub const QUICK_DURATION_S: f64 = 12.0;
/// `--quick`'s gap start, s.
pub const QUICK_GAP_AT_S: f64 = 6.0;
/// `--quick`'s limits, N·m (None = no limit).
pub const QUICK_LIMITS: [Option<f64>; 2] = [None, Some(20.0)];
/// The default limits, N·m (None = no limit).
pub const DEFAULT_LIMITS: [Option<f64>; 3] = [None, Some(50.0), Some(20.0)];

/// `scenario.start_offset` of every path without its own start pose: [along m, left m,
/// heading rad]: on the tangent at t = 0, 0.3 m to the left.
pub const START_OFFSET: [f64; 3] = [0.0, 0.3, 0.0];
