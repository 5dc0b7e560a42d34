//! The `--set KEY=VALUE` overrides: parsed, written into a document (keys that moved are
//! taken in their new spelling), and the origin an error names.

use super::ConfigError;

/// One `--set dotted.key=value` override, parsed.
#[derive(Debug, Clone, PartialEq)]
pub struct Override {
    /// Dotted key.
    pub key: String,
    /// The raw text after `=`.
    pub value: String,
}

impl Override {
    /// Parses `KEY=VALUE`. The value is TOML (`0.5`, `true`, `"oval"`); a bare word that is not
    /// TOML is taken as a string, so `controller.kind=smc` works.
    pub fn parse(text: &str) -> Result<Override, ConfigError> {
        match text.split_once('=') {
            Some((k, v)) if !k.trim().is_empty() => Ok(Override {
                key: k.trim().to_string(),
                value: v.trim().to_string(),
            }),
            _ => Err(ConfigError {
                origin: format!("--set {text}"),
                key: String::new(),
                message: "expected KEY=VALUE, e.g. plant.slip_scale=0".into(),
            }),
        }
    }

    pub(super) fn origin(&self) -> String {
        format!("--set {}={}", self.key, self.value)
    }

    pub(super) fn toml_value(&self) -> toml::Value {
        match toml::from_str::<toml::Table>(&format!("v = {}", self.value)) {
            Ok(mut t) => t
                .remove("v")
                .unwrap_or(toml::Value::String(self.value.clone())),
            Err(_) => toml::Value::String(self.value.clone()),
        }
    }

    pub(super) fn apply(&self, root: &mut toml::Table) -> Result<(), ConfigError> {
        let mut table = root;
        let key = new_spelling(&self.key);
        let parts: Vec<&str> = key.split('.').collect();
        let (last, path) = parts.split_last().expect("split yields at least one part");
        for (i, part) in path.iter().enumerate() {
            let entry = table
                .entry(part.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            table = match entry {
                toml::Value::Table(t) => t,
                _ => {
                    return Err(ConfigError {
                        origin: self.origin(),
                        key: parts[..=i].join("."),
                        message: "is a value, not a table".into(),
                    })
                }
            };
        }
        table.insert(last.to_string(), self.toml_value());
        Ok(())
    }
}

/// Keys that moved, (old, new): the old spelling is still accepted, in a file and in `--set`.
pub(super) const RENAMED: [(&str, &str); 2] = [
    ("scenario.name", "scenario.path"),
    ("controller.torque_limit_nm", "robot.torque_limit_nm"),
];

/// The current spelling of a dotted key.
pub(super) fn new_spelling(key: &str) -> &str {
    RENAMED
        .iter()
        .find(|(old, _)| *old == key)
        .map_or(key, |(_, new)| new)
}

/// The override that set `key` (or a table above it), else the document's origin.
pub(super) fn origin_of(key: &str, origin: &str, overrides: &[Override]) -> String {
    overrides
        .iter()
        .rev()
        .find(|o| {
            key == o.key
                || key.starts_with(&format!("{}.", o.key))
                || o.key.starts_with(&format!("{key}.")) && !key.is_empty()
        })
        .map(|o| o.origin())
        .unwrap_or_else(|| origin.to_string())
}
