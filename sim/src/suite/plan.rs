//! What a suite runs: its paths, controllers and limits as cases, and each case's
//! configuration.

use super::{
    PathEntry, GAP_MS, PATHS, QUICK_DURATION_S, QUICK_GAP_AT_S, QUICK_PATHS, START_OFFSET,
};
use crate::ConfigSource;
use msgs::config::Config;
use serde::Serialize;
use std::path::PathBuf;

/// One path as a suite runs it (its length and gap time, from the table or `--quick`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PathRun {
    /// The table's entry.
    pub entry: PathEntry,
    /// Run length, s.
    pub duration_s: f64,
    /// Gap start, s.
    pub gap_at_s: f64,
}

/// What a suite runs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Plan {
    /// Position laws, the first judged for the exit code.
    pub controllers: Vec<String>,
    /// Torque limits, N·m (None = no limit).
    pub limits: Vec<Option<f64>>,
    /// Paths.
    pub paths: Vec<PathRun>,
}

impl Plan {
    /// Every path of [`PATHS`] at its own length.
    pub fn full(controllers: Vec<String>, limits: Vec<Option<f64>>) -> Plan {
        let paths = PATHS
            .iter()
            .map(|&entry| PathRun {
                entry,
                duration_s: entry.duration_s,
                gap_at_s: entry.gap_at_s,
            })
            .collect();
        Plan {
            controllers,
            limits,
            paths,
        }
    }

    /// `--quick`: [`QUICK_PATHS`], [`QUICK_DURATION_S`] each, the gap at [`QUICK_GAP_AT_S`].
    pub fn quick(controllers: Vec<String>, limits: Vec<Option<f64>>) -> Plan {
        let paths = QUICK_PATHS
            .iter()
            .filter_map(|id| PATHS.iter().find(|p| p.id == *id))
            .map(|&entry| PathRun {
                entry,
                duration_s: QUICK_DURATION_S,
                gap_at_s: QUICK_GAP_AT_S,
            })
            .collect();
        Plan {
            controllers,
            limits,
            paths,
        }
    }

    /// Every (controller, limit, path), in that order.
    pub fn cases(&self) -> Vec<Case> {
        let mut v = Vec::new();
        for c in &self.controllers {
            for &limit_nm in &self.limits {
                for &path in &self.paths {
                    v.push(Case {
                        controller: c.clone(),
                        limit_nm,
                        path,
                    });
                }
            }
        }
        v
    }
}

/// One (controller, limit, path).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Case {
    /// The position law.
    pub controller: String,
    /// The torque limit, N·m (None = no limit).
    pub limit_nm: Option<f64>,
    /// The path.
    pub path: PathRun,
}

/// `none` or the limit in N·m, as the table, `--limits` and the figures' folders spell it.
pub fn limit_name(limit_nm: Option<f64>) -> String {
    match limit_nm {
        None => "none".into(),
        Some(l) => format!("{l}"),
    }
}

/// Why `--limits` does not parse (a usage error).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LimitsError {
    /// An entry that is neither `none` nor a positive number.
    #[error(
        "--limits: `{0}` is neither `none` nor a number of N·m > 0 (e.g. --limits none,50,20)"
    )]
    NotALimit(String),
    /// An entry given twice.
    #[error("--limits: `{0}` is given twice")]
    Twice(String),
}

/// Parses `--limits`: comma-separated `none` or numbers of N·m > 0, at least one, none twice.
pub fn parse_limits(text: &str) -> Result<Vec<Option<f64>>, LimitsError> {
    let mut v = Vec::new();
    for part in text.split(',').map(str::trim) {
        let l = match part {
            "none" => None,
            p => match p.parse::<f64>() {
                Ok(x) if x.is_finite() && x > 0.0 => Some(x),
                _ => return Err(LimitsError::NotALimit(p.to_string())),
            },
        };
        if v.contains(&l) {
            return Err(LimitsError::Twice(part.to_string()));
        }
        v.push(l);
    }
    Ok(v)
}

/// Why a suite could not run (the command makes these usage errors, exit 2).
#[derive(Debug, thiserror::Error)]
pub enum SuiteError {
    /// A case's configuration does not load.
    #[error("{case}: config error: {message}")]
    Config {
        /// `controller / limit / path`.
        case: String,
        /// The loader's one line.
        message: String,
    },
    /// The gap does not fall inside the run.
    #[error("{case}: the gap at {gap_at_s} s is not inside the run ({duration_s} s)")]
    GapOutsideRun {
        /// `controller / limit / path`.
        case: String,
        /// Gap start, s.
        gap_at_s: f64,
        /// Run length, s.
        duration_s: f64,
    },
}

/// The base configuration: `--config` and the user's `--set`s.
#[derive(Debug, Clone, Default)]
pub struct Base {
    /// `--config FILE`; None = the embedded default.
    pub file: Option<PathBuf>,
    /// Every `--set KEY=VALUE`, applied after the suite's own keys.
    pub sets: Vec<String>,
}

impl Case {
    /// `controller / limit / path`, for messages.
    pub fn label(&self) -> String {
        format!(
            "{} / {} / {}",
            self.controller,
            limit_name(self.limit_nm),
            self.path.entry.id
        )
    }

    /// The case's configuration (module doc for the order of the keys).
    pub fn config(&self, base: &Base) -> Result<Config, SuiteError> {
        let config_error = |message: String| SuiteError::Config {
            case: self.label(),
            message,
        };
        let mut extra: Vec<(String, String)> = self
            .path
            .entry
            .sets
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        extra.push((
            "scenario.duration_s".into(),
            format!("{:?}", self.path.duration_s),
        ));
        extra.push(("scenario.start_offset".into(), format!("{START_OFFSET:?}")));
        let mut cfg = ConfigSource {
            file: base.file.as_deref(),
            scenario: Some(self.path.entry.path),
            controller: Some(&self.controller),
            extra,
            sets: &base.sets,
        }
        .load()
        .map_err(|e| config_error(e.to_string()))?;
        cfg.robot.torque_limit_nm = self.limit_nm;
        outer_loop::law::check(&cfg).map_err(|e| config_error(e.to_string()))?;
        let duration_s = cfg.duration_s();
        let gap_at_s = self.path.gap_at_s;
        if gap_at_s + GAP_MS / 1e3 >= duration_s {
            return Err(SuiteError::GapOutsideRun {
                case: self.label(),
                gap_at_s,
                duration_s,
            });
        }
        Ok(cfg)
    }
}
