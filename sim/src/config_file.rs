//! Loading the configuration from a file (or the embedded default) plus command-line overrides.

use msgs::config::{Config, ConfigError, Override, EMBEDDED};
use std::path::Path;

/// The embedded default: the paper's oval scenario under all of SPEC §2. The same text ships
/// as `config/oval.toml`.
pub const DEFAULT_TOML: &str = include_str!("../../config/oval.toml");

/// Where the configuration comes from and what the command line changes in it.
#[derive(Debug, Clone, Default)]
pub struct ConfigSource<'a> {
    /// `--config FILE`; `None` = the embedded default.
    pub file: Option<&'a Path>,
    /// `--scenario` / `--path`, applied as `scenario.path=…` before the `--set`s.
    pub scenario: Option<&'a str>,
    /// `--controller`, applied as `controller.law=…` (`dob`: `controller.kind=dob`) before the
    /// `--set`s.
    pub controller: Option<&'a str>,
    /// Any further shorthands as (key, value), applied before the `--set`s.
    pub extra: Vec<(String, String)>,
    /// Every `--set KEY=VALUE`, in order.
    pub sets: &'a [String],
}

impl ConfigSource<'_> {
    /// Reads, overrides, deserialises and validates. Every failure is one [`ConfigError`] line.
    pub fn load(&self) -> Result<Config, ConfigError> {
        let (text, origin) = match self.file {
            None => (DEFAULT_TOML.to_string(), EMBEDDED.to_string()),
            Some(p) => {
                let origin = p.display().to_string();
                let text = std::fs::read_to_string(p).map_err(|e| ConfigError {
                    origin: origin.clone(),
                    key: String::new(),
                    message: format!("cannot read the file: {e}"),
                })?;
                (text, origin)
            }
        };
        let mut overrides = Vec::new();
        if let Some(s) = self.scenario {
            overrides.push(Override {
                key: "scenario.path".into(),
                value: s.into(),
            });
        }
        if let Some(c) = self.controller {
            // `--controller dob` keeps its old meaning (the paper's DOB family, velocity law
            // DOB); any other name is a law of the registry.
            let key = if c == "dob" {
                "controller.kind"
            } else {
                "controller.law"
            };
            overrides.push(Override {
                key: key.into(),
                value: c.into(),
            });
        }
        for (k, v) in &self.extra {
            overrides.push(Override {
                key: k.clone(),
                value: v.clone(),
            });
        }
        for s in self.sets {
            overrides.push(Override::parse(s)?);
        }
        // A path file is read here, relative to the working directory, and travels on as
        // text (`scenario.path_csv`) in every configuration handed to a child or a log.
        let cfg = Config::from_toml_str_reading(&text, &origin, &overrides, &mut |f| {
            std::fs::read_to_string(f).map_err(paths::Unreadable::new)
        })?;
        // The law parses its own section: a bad key there is a configuration error too.
        outer_loop::law::check(&cfg).map_err(|e| ConfigError {
            origin: origin.clone(),
            key: String::new(),
            message: e.to_string(),
        })?;
        inner_loop::law::check(&cfg).map_err(|e| ConfigError {
            origin: origin.clone(),
            key: String::new(),
            message: e.to_string(),
        })?;
        Ok(cfg)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_default_is_the_documented_default() {
        let c = ConfigSource::default().load().unwrap();
        assert_eq!(c, Config::default());
    }
}
