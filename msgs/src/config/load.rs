//! Loading: a TOML document, the `--set` overrides written into it, the keys that moved, and
//! the errors named by their origin; then [`Config::validate`].

use super::controller::select_law;
use super::overrides::{origin_of, Override, RENAMED};
use super::scenario::load_path_file;
use super::{Config, ConfigError};

/// Moves every key of [`RENAMED`] a document spells the old way to its new place (both in one
/// document is an error naming the old one).
fn rename_old_keys(table: &mut toml::Table, origin: &str) -> Result<(), ConfigError> {
    for (old, new) in RENAMED {
        let (old_sec, old_key) = old.split_once('.').expect("dotted");
        let (new_sec, new_key) = new.split_once('.').expect("dotted");
        let Some(toml::Value::Table(sec)) = table.get_mut(old_sec) else {
            continue;
        };
        let Some(v) = sec.remove(old_key) else {
            continue;
        };
        let target = table
            .entry(new_sec.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        let toml::Value::Table(target) = target else {
            continue;
        };
        if target.contains_key(new_key) {
            return Err(ConfigError {
                origin: origin.to_string(),
                key: old.to_string(),
                message: format!("is the old spelling of {new}: give one of them"),
            });
        }
        target.insert(new_key.to_string(), v);
    }
    Ok(())
}

impl Config {
    /// Parses a TOML document, applies the overrides, deserialises and validates. A
    /// `scenario.path` that names a file must already be loaded (`scenario.path_csv`, as in
    /// every configuration the supervisor hands on); [`Config::from_toml_str_reading`] loads it.
    ///
    /// `origin` names the document in errors (a file name or [`super::EMBEDDED`]).
    pub fn from_toml_str(
        text: &str,
        origin: &str,
        overrides: &[Override],
    ) -> Result<Config, ConfigError> {
        Config::from_toml_str_reading(text, origin, overrides, &mut |_| {
            Err(paths::Unreadable::new(
                "no file reader here (the path must be given as scenario.path_csv)",
            ))
        })
    }

    /// [`Config::from_toml_str`], reading a `scenario.path` that names a file with `read_file`
    /// (the caller's I/O: it returns the text or why not) into `scenario.path_csv`. A file
    /// that does not parse is one error naming the file, the line and the column.
    pub fn from_toml_str_reading(
        text: &str,
        origin: &str,
        overrides: &[Override],
        read_file: &mut paths::ReadFile,
    ) -> Result<Config, ConfigError> {
        let mut table: toml::Table = toml::from_str(text).map_err(|e| ConfigError {
            origin: origin.to_string(),
            key: String::new(),
            message: one_line(e.message()),
        })?;
        rename_old_keys(&mut table, origin)?;
        for o in overrides {
            o.apply(&mut table)?;
        }
        load_path_file(&mut table, origin, overrides, read_file)?;
        select_law(&mut table, overrides);
        let config: Config =
            serde_path_to_error::deserialize(toml::Value::Table(table)).map_err(|e| {
                // serde_path_to_error's path already ends in an unknown field's own name.
                let mut key = e.path().to_string();
                let mut message = one_line(&e.inner().to_string());
                // Some deserializers repeat the key at the end; it is already in `key`.
                if let Some(stripped) = message.strip_suffix(&format!(" in `{key}`")) {
                    message = stripped.to_string();
                }
                if key == "." {
                    key.clear();
                }
                ConfigError {
                    origin: origin_of(&key, origin, overrides),
                    key,
                    message,
                }
            })?;
        config.validate().map_err(|e| ConfigError {
            origin: origin_of(&e.key, origin, overrides),
            key: e.key,
            message: e.message,
        })?;
        Ok(config)
    }
}

/// The text on one line: every run of white space becomes one space.
pub(super) fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

#[cfg(test)]
mod tests {
    use super::super::{ControllerKind, EMBEDDED};
    use super::*;

    #[test]
    fn overrides_apply_before_validation() {
        let o = [
            Override::parse("plant.slip_scale=0").unwrap(),
            Override::parse("controller.kind=smc").unwrap(),
        ];
        let c = Config::from_toml_str("", EMBEDDED, &o).unwrap();
        assert_eq!(c.plant.slip_scale, 0.0);
        assert_eq!(c.controller.kind, ControllerKind::Smc);
        let bad = [Override::parse("rates.outer_hz=300").unwrap()];
        let e = Config::from_toml_str("", "x.toml", &bad).unwrap_err();
        assert_eq!(e.key, "rates.outer_hz");
        assert_eq!(e.origin, "--set rates.outer_hz=300");
    }

    #[test]
    fn unknown_key_is_named() {
        let e = Config::from_toml_str("[plant]\nslipscale = 1\n", "f.toml", &[]).unwrap_err();
        assert_eq!(e.key, "plant.slipscale");
        assert_eq!(e.origin, "f.toml");
        let e = Config::from_toml_str("bogus = 1\n", "f.toml", &[]).unwrap_err();
        assert_eq!(e.key, "bogus");
    }

    /// An old spelling is moved to the new key, in a document and in `--set`; both in one
    /// document is an error naming the old one.
    #[test]
    fn old_spellings_are_accepted_once() {
        let c = Config::from_toml_str("[scenario]\nname = \"heart\"\n", "f.toml", &[]).unwrap();
        assert_eq!(c.scenario.path, "heart");
        let o = [Override::parse("controller.torque_limit_nm=2.5").unwrap()];
        let c = Config::from_toml_str("", "f.toml", &o).unwrap();
        assert_eq!(c.robot.torque_limit_nm, Some(2.5));
        let e = Config::from_toml_str(
            "[scenario]\nname = \"oval\"\npath = \"heart\"\n",
            "x.toml",
            &[],
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "x.toml: scenario.name: is the old spelling of scenario.path: give one of them"
        );
    }

    /// `--set` parsing, values as TOML or bare words, nested tables created on the way, a value
    /// in the way of a table named, and errors blamed on the override that caused them.
    #[test]
    fn overrides_parse_apply_and_are_blamed() {
        let o = Override::parse(" plant.slip_scale = 0.5 ").unwrap();
        assert_eq!(
            (o.key.as_str(), o.value.as_str()),
            ("plant.slip_scale", "0.5")
        );
        assert_eq!(o.origin(), "--set plant.slip_scale=0.5");
        assert_eq!(o.toml_value(), toml::Value::Float(0.5));
        let w = Override::parse("controller.kind=smc").unwrap();
        assert_eq!(w.toml_value(), toml::Value::String("smc".into()));
        for bad in ["plant.slip_scale", "=1", "  =1"] {
            let e = Override::parse(bad).unwrap_err();
            assert_eq!(e.origin, format!("--set {bad}"));
            assert!(e.message.contains("KEY=VALUE"));
        }
        let mut root = toml::Table::new();
        Override::parse("a.b.c=3")
            .unwrap()
            .apply(&mut root)
            .unwrap();
        assert_eq!(root["a"]["b"]["c"], toml::Value::Integer(3));
        let e = Override::parse("a.b.c.d=1")
            .unwrap()
            .apply(&mut root)
            .unwrap_err();
        assert_eq!(e.key, "a.b.c");
        assert_eq!(e.message, "is a value, not a table");
        assert_eq!(e.origin, "--set a.b.c.d=1");
        // Through the whole path: the value reaches the Config.
        let sets = [Override::parse("rates.inner_hz=500").unwrap()];
        let c = Config::from_toml_str("[plant]\nslip_scale = 0.25\n", "f.toml", &sets).unwrap();
        assert_eq!((c.plant.slip_scale, c.rates.inner_hz), (0.25, 500));
        // Blame: an override of the key, of a table above it, or of a key below it.
        let sets = [
            Override::parse("plant.slip_scale=1").unwrap(),
            Override::parse("rates={ plant_hz = 1000, inner_hz = 300 }").unwrap(),
        ];
        assert_eq!(
            origin_of("rates.inner_hz", "f.toml", &sets),
            "--set rates={ plant_hz = 1000, inner_hz = 300 }"
        );
        assert_eq!(
            origin_of("plant", "f.toml", &sets),
            "--set plant.slip_scale=1"
        );
        assert_eq!(
            origin_of("plant.slip_scale", "f.toml", &sets),
            "--set plant.slip_scale=1"
        );
        assert_eq!(origin_of("robot.m_g", "f.toml", &sets), "f.toml");
        assert_eq!(origin_of("", "f.toml", &sets), "f.toml");
        assert_eq!(origin_of("pla", "f.toml", &sets), "f.toml");
        let e = Config::from_toml_str("", "f.toml", &sets[1..]).unwrap_err();
        assert_eq!(e.key, "rates.inner_hz");
        assert_eq!(e.origin, sets[1].origin());
    }
}
