//! `[scenario]`: which reference, for how long, from where; and the run length it gives.

use super::overrides::{origin_of, Override};
use super::{invalid, Config, ConfigError, Range, RangeCheck, ValidationError};
use serde::{Deserialize, Serialize};

/// Longest run accepted, in plant ticks (about 28 h at 1 kHz): every tick's trace row is kept
/// in memory for the metrics (96 B each).
pub const MAX_TICKS: u64 = 100_000_000;

/// The two scenarios of the paper (SPEC §6).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, schemars::JsonSchema,
)]
#[serde(rename_all = "lowercase")]
pub enum ScenarioKind {
    /// (34): x_D = 1 + sin t, y_D = cos t; start (0.7, 1.2, 0); 20 s.
    #[default]
    Oval,
    /// (35) with correction §7.4; start (−1.2, 4, 0); 80 s (two laps).
    Heart,
}

impl ScenarioKind {
    /// Stable lower-case name, as in the config file and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            ScenarioKind::Oval => "oval",
            ScenarioKind::Heart => "heart",
        }
    }
    /// Start pose (x, y, θ) of SPEC §6, in m, m, rad.
    pub fn start_pose(self) -> [f64; 3] {
        match self {
            ScenarioKind::Oval => [0.7, 1.2, 0.0],
            ScenarioKind::Heart => [-1.2, 4.0, 0.0],
        }
    }
    /// Run length of SPEC §6, in s.
    pub fn default_duration_s(self) -> f64 {
        match self {
            ScenarioKind::Oval => 20.0,
            ScenarioKind::Heart => 80.0,
        }
    }
}

/// `[scenario]`: which reference, for how long, from where.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct ScenarioConfig {
    /// `scenario.path`: a built-in (`oval`, `heart`, `circle`, `figure8`, `lane_change`,
    /// `sine_lane`, `rounded_rect`, `random`) or a CSV file (`t,x,y[,vx,vy[,ax,ay]]`, module
    /// doc of the `paths` crate). `scenario.name` is accepted as its old spelling.
    pub path: String,
    /// `scenario.path_csv`: a file's text, filled in by the loader when `path` names a file, so
    /// that every process and every log holds the samples themselves, not a file name. When
    /// present it is the path (`path` is then only its name).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub path_csv: Option<String>,
    /// `scenario.duration_s`: run length in s; absent = the path's own (oval 20 s, heart 80 s,
    /// the other built-ins 30 s, a file its last t).
    pub duration_s: Option<f64>,
    /// `scenario.start_pose`: the robot's start pose [x, y, θ] (m, m, rad); absent = the
    /// path's own (oval and heart, SPEC §6), else on the path's tangent at t = 0 moved by
    /// `start_offset`.
    pub start_pose: Option<[f64; 3]>,
    /// `scenario.start_offset`: [along the tangent m, to its left m, heading rad] of the
    /// default start of a path without its own start pose.
    pub start_offset: [f64; 3],
    /// `[scenario.circle]`: the built-in's parameters (`paths::Path::resolve`).
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schemars(skip)]
    pub circle: Option<toml::Table>,
    /// `[scenario.figure8]`.
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schemars(skip)]
    pub figure8: Option<toml::Table>,
    /// `[scenario.lane_change]`.
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schemars(skip)]
    pub lane_change: Option<toml::Table>,
    /// `[scenario.sine_lane]`.
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schemars(skip)]
    pub sine_lane: Option<toml::Table>,
    /// `[scenario.rounded_rect]`.
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schemars(skip)]
    pub rounded_rect: Option<toml::Table>,
    /// `[scenario.random]`.
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schemars(skip)]
    pub random: Option<toml::Table>,
}

impl Default for ScenarioConfig {
    fn default() -> Self {
        ScenarioConfig {
            path: "oval".into(),
            path_csv: None,
            duration_s: None,
            start_pose: None,
            start_offset: [0.0; 3],
            circle: None,
            figure8: None,
            lane_change: None,
            sine_lane: None,
            rounded_rect: None,
            random: None,
        }
    }
}

impl ScenarioConfig {
    /// The paper's scenario this is, if it is one (`oval` or `heart` by name).
    pub fn paper(&self) -> Option<ScenarioKind> {
        match (self.path.as_str(), &self.path_csv) {
            ("oval", None) => Some(ScenarioKind::Oval),
            ("heart", None) => Some(ScenarioKind::Heart),
            _ => None,
        }
    }

    /// Resolves the path: the embedded file text when present, else a built-in with its
    /// `[scenario.<name>]` parameters. Pure: a file must have been read into `path_csv` (the
    /// loader does it); a name that is neither a built-in nor loaded is an error.
    pub fn resolve(&self) -> Result<paths::Path, paths::PathError> {
        if let Some(text) = &self.path_csv {
            return paths::Path::from_csv(&self.path, text);
        }
        let mut params = toml::Table::new();
        for (name, t) in [
            ("circle", &self.circle),
            ("figure8", &self.figure8),
            ("lane_change", &self.lane_change),
            ("sine_lane", &self.sine_lane),
            ("rounded_rect", &self.rounded_rect),
            ("random", &self.random),
        ] {
            if let Some(t) = t {
                params.insert(name.into(), toml::Value::Table(t.clone()));
            }
        }
        paths::Path::resolve(&self.path, Some(&params), &mut |_| {
            Err(paths::Unreadable::new(
                "not a built-in, and no file was loaded for it",
            ))
        })
    }

    /// Whether `path` names a file rather than a built-in.
    pub fn names_a_file(&self) -> bool {
        paths::Path::builtin_names().all(|b| b != self.path)
    }

    /// `scenario.duration_s`, when given, is a positive number of seconds.
    pub(super) fn duration_range(&self) -> Option<RangeCheck> {
        self.duration_s
            .map(|d| ("scenario.duration_s", d, Range::Positive))
    }

    /// `scenario.start_offset` is three finite numbers.
    pub(super) fn check_start_offset(&self) -> Result<(), ValidationError> {
        match self.start_offset.iter().find(|v| !v.is_finite()) {
            Some(bad) => Err(invalid(
                "scenario.start_offset",
                format!("must be three finite numbers [along, left, heading], got {bad}"),
            )),
            None => Ok(()),
        }
    }

    /// The path resolves: a parameter of a built-in is named by its own key
    /// (`scenario.<name>.<key>`), anything else by `scenario.path`.
    pub(super) fn check_path(&self) -> Result<(), ValidationError> {
        let Err(e) = self.resolve() else {
            return Ok(());
        };
        use paths::PathError as P;
        match &e {
            P::UnknownKey { key, .. }
            | P::WrongType { key, .. }
            | P::OutOfRange { key, .. }
            | P::NoDraw { key, .. } => {
                let text = e.to_string();
                let message = text.strip_prefix(&format!("{key}: ")).unwrap_or(&text);
                Err(invalid(key, message))
            }
            _ => Err(invalid("scenario.path", e.to_string())),
        }
    }

    /// `scenario.start_pose`, when given, is three finite numbers.
    pub(super) fn check_start_pose(&self) -> Result<(), ValidationError> {
        match self
            .start_pose
            .and_then(|p| p.into_iter().find(|v| !v.is_finite()))
        {
            Some(bad) => Err(invalid(
                "scenario.start_pose",
                format!("must be three finite numbers [x, y, θ], got {bad}"),
            )),
            None => Ok(()),
        }
    }
}

/// A `scenario.path` that names a file and has no `scenario.path_csv` yet: read it, check it
/// parses, and put its text into `scenario.path_csv`.
pub(super) fn load_path_file(
    table: &mut toml::Table,
    origin: &str,
    overrides: &[Override],
    read_file: &mut paths::ReadFile,
) -> Result<(), ConfigError> {
    let Some(toml::Value::Table(sc)) = table.get_mut("scenario") else {
        return Ok(());
    };
    let Some(toml::Value::String(spec)) = sc.get("path").cloned() else {
        return Ok(());
    };
    if sc.contains_key("path_csv") || paths::Path::builtin_names().any(|b| b == spec) {
        return Ok(());
    }
    let text = read_file(&spec).map_err(|reason| ConfigError {
        origin: origin_of("scenario.path", origin, overrides),
        key: "scenario.path".into(),
        message: format!(
            "`{spec}` is not a built-in path ({}) and not a readable file: {reason}",
            paths::Path::builtin_names().collect::<Vec<_>>().join(", ")
        ),
    })?;
    // The file's own error names the file, the line and the column: no origin before it.
    paths::Path::from_csv(&spec, &text).map_err(|e| ConfigError {
        origin: String::new(),
        key: String::new(),
        message: e.to_string(),
    })?;
    sc.insert("path_csv".into(), toml::Value::String(text));
    Ok(())
}

impl Config {
    /// The reference path (`scenario.path`), resolved. A validated configuration always
    /// resolves ([`Config::validate`] checks it).
    ///
    /// # Panics
    /// On a configuration that [`Config::validate`] would reject for `scenario.*`.
    pub fn path(&self) -> paths::Path {
        match self.scenario.resolve() {
            Ok(p) => p,
            Err(e) => panic!("an unvalidated scenario.path: {e}"),
        }
    }

    /// Run length in s: `scenario.duration_s`, or the path's own.
    pub fn duration_s(&self) -> f64 {
        match self.scenario.duration_s {
            Some(d) => d,
            None => match self.scenario.paper() {
                Some(k) => k.default_duration_s(),
                None => self.path().default_duration_s(),
            },
        }
    }

    /// Start pose (x, y, θ): `scenario.start_pose`, or the path's own (SPEC §6), or on its
    /// tangent at t = 0 moved by `scenario.start_offset`.
    pub fn start_pose(&self) -> [f64; 3] {
        if let Some(p) = self.scenario.start_pose {
            return p;
        }
        if let Some(k) = self.scenario.paper() {
            return k.start_pose();
        }
        let p = self.path();
        p.own_start_pose()
            .unwrap_or_else(|| p.start_on_tangent(self.scenario.start_offset))
    }

    /// Number of plant ticks in the run.
    pub fn ticks(&self) -> u64 {
        (self.duration_s() * self.rates.plant_hz as f64).round() as u64
    }

    /// The run is at most [`MAX_TICKS`] plant ticks long, and at least one.
    pub(super) fn check_run_length(&self) -> Result<(), ValidationError> {
        if self.duration_s() * self.rates.plant_hz as f64 > MAX_TICKS as f64 {
            return Err(invalid(
                "scenario.duration_s",
                format!(
                    "{} s at rates.plant_hz = {} Hz is more than {MAX_TICKS} plant ticks",
                    self.duration_s(),
                    self.rates.plant_hz
                ),
            ));
        }
        if self.ticks() == 0 {
            return Err(invalid(
                "scenario.duration_s",
                "is shorter than one plant tick",
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::super::testing::{edge, serde_name, Boundary, Fixture};
    use super::*;

    pub(crate) const BOUNDARIES: &[Boundary] = &[
        edge!(scenario.duration_s: Some(0.001), Some(0.0)),
        edge!(scenario.duration_s: Some(0.0005), Some(0.0004)),
        edge!(scenario.duration_s: Some(MAX_TICKS as f64 / 1000.0), Some(MAX_TICKS as f64 / 1000.0 + 0.01)),
        edge!(scenario.start_pose: Some([0.0, 5.0, -1e300]), Some([0.0, 5.0, f64::INFINITY])),
        edge!(scenario.start_offset: [1.0, -0.5, 3.0], [0.0, f64::INFINITY, 0.0]),
        edge!(scenario.path: "circle".into(), "no_such_path".into()),
    ];

    pub(crate) const FIXTURES: &[Fixture] = &[
        (
            "[scenario]\nduration_s = -2.0\n",
            "x.toml: scenario.duration_s: must be > 0, got -2",
        ),
        (
            "[scenario]\nduration_s = 0.0004\n",
            "x.toml: scenario.duration_s: is shorter than one plant tick",
        ),
        (
            "[scenario]\nduration_s = 100000.5\n",
            "x.toml: scenario.duration_s: 100000.5 s at rates.plant_hz = 1000 Hz is more than \
             100000000 plant ticks",
        ),
        (
            "[scenario]\nstart_offset = [0.0, inf, 0.0]\n",
            "x.toml: scenario.start_offset: must be three finite numbers [along, left, heading], \
             got inf",
        ),
        (
            "[scenario]\nstart_pose = [0.0, 5.0, nan]\n",
            "x.toml: scenario.start_pose: must be three finite numbers [x, y, θ], got NaN",
        ),
        (
            "[scenario]\npath = \"p.csv\"\npath_csv = \"t,x\\n0,1\\n\"\n",
            "x.toml: scenario.path: p.csv:1: missing column `y` (the header must name t, x, y; \
             vx, vy, ax, ay are optional)",
        ),
        (
            "[scenario]\npath = \"circle\"\n[scenario.circle]\nbogus = 1\n",
            "x.toml: scenario.circle.bogus: unknown key (allowed: radius_m, speed_mps, centre_m, \
             clockwise)",
        ),
    ];

    /// `name()` is the spelling of the config file (serde's); SPEC §6's start poses and run
    /// lengths.
    #[test]
    fn names_poses_and_durations() {
        for k in [ScenarioKind::Oval, ScenarioKind::Heart] {
            assert_eq!(k.name(), serde_name(k));
        }
        assert_eq!(ScenarioKind::Oval.name(), "oval");
        assert_eq!(ScenarioKind::Oval.start_pose(), [0.7, 1.2, 0.0]);
        assert_eq!(ScenarioKind::Heart.start_pose(), [-1.2, 4.0, 0.0]);
        assert_eq!(ScenarioKind::Oval.default_duration_s(), 20.0);
        assert_eq!(ScenarioKind::Heart.default_duration_s(), 80.0);
        let mut c = Config::default();
        c.scenario.path = "heart".into();
        assert_eq!((c.duration_s(), c.ticks()), (80.0, 80_000));
        c.scenario.duration_s = Some(1.5);
        c.rates.plant_hz = 2000;
        assert_eq!((c.duration_s(), c.ticks()), (1.5, 3000));
    }
}
