//! The contract of a position law: the trait, its constructor's context and section reader,
//! its errors and its registry entry (the registry itself is [`super::LAWS`]).

use crate::{Measured, PositionOutput, RefSample};
use msgs::config::Config;
use std::cell::RefCell;

/// A position (outer-loop) law.
pub trait PositionLaw: Send {
    /// One step at the sample of time `t` (s): `r` the reference at `t`, `m` the measurement,
    /// `dt` the interval since the previous step (s, > 0; the nominal period at the first).
    fn step(&mut self, t: f64, r: &RefSample, m: &Measured, dt: f64) -> PositionOutput;
    /// After a gap (the loop was held or restarted): take no difference across it.
    fn resume(&mut self);
    /// The wheel-speed reference the loop sends when it must stop commanding motion, rad/s.
    fn safe_output(&self) -> [f64; 2] {
        [0.0; 2]
    }
}

/// Why a law could not be built from a configuration: one line, naming the key.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LawError {
    /// `controller.law` names no registered law.
    #[error("controller.law: unknown law `{name}` (known: {known})")]
    UnknownLaw {
        /// The name given.
        name: String,
        /// The registered names, comma-separated.
        known: String,
    },
    /// A `[controller.<name>]` section that is no registered law's.
    #[error("controller.{name}: no law of that name takes a section (laws: {known})")]
    UnknownSection {
        /// The section's name.
        name: String,
        /// The registered names.
        known: String,
    },
    /// A key the law does not have.
    #[error("{key}: unknown key (allowed: {allowed})")]
    UnknownKey {
        /// `controller.<law>.<key>`.
        key: String,
        /// The law's keys, comma-separated, or "none".
        allowed: String,
    },
    /// A value of the wrong type, NaN, infinite or out of range.
    #[error("{key}: {message}")]
    BadValue {
        /// `controller.<law>.<key>`.
        key: String,
        /// What is wrong.
        message: String,
    },
}

/// What a law's constructor gets: the whole (validated) configuration, for the nominal robot
/// (`cfg.robot`, its torque limit `cfg.robot.torque_limit_nm`) and the rates, and its section.
pub struct LawContext<'a> {
    /// The configuration.
    pub cfg: &'a Config,
    /// `[controller.<name>]`.
    pub section: Section<'a>,
}

/// A law's section `[controller.<name>]`, read key by key; [`Section::finish`] rejects the
/// keys no one read.
pub struct Section<'a> {
    law: &'static str,
    table: Option<&'a toml::Table>,
    read: Vec<&'static str>,
    /// Where [`documented_keys`] collects what the constructor asks for.
    record: Option<&'a RefCell<Vec<KeyDoc>>>,
}

/// A key a law's constructor reads from its section, for the configuration reference.
#[derive(Debug, Clone, PartialEq)]
pub struct KeyDoc {
    /// The key within `[controller.<law>]`.
    pub key: &'static str,
    /// Its default, as TOML.
    pub default: String,
    /// The rule a value must pass (`> 0`), or its type.
    pub rule: String,
}

/// The keys `entry`'s constructor reads from its section when built on `cfg` with the section
/// absent (every key at its default), in the order it reads them.
pub fn documented_keys(entry: &LawEntry, cfg: &Config) -> Vec<KeyDoc> {
    let record = RefCell::new(Vec::new());
    let ctx = LawContext {
        cfg,
        section: Section {
            record: Some(&record),
            ..Section::new(entry.name, None)
        },
    };
    // A constructor that refuses the configuration still documents the keys it read.
    let _ = (entry.build)(ctx);
    record.into_inner()
}

impl<'a> Section<'a> {
    /// The section `table` of law `law` (None: absent, every key at its default).
    pub fn new(law: &'static str, table: Option<&'a toml::Table>) -> Section<'a> {
        Section {
            law,
            table,
            read: Vec::new(),
            record: None,
        }
    }

    fn note(&self, key: &'static str, default: String, rule: &str) {
        if let Some(r) = self.record {
            r.borrow_mut().push(KeyDoc {
                key,
                default,
                rule: rule.to_string(),
            });
        }
    }

    fn key(&self, key: &str) -> String {
        format!("controller.{}.{key}", self.law)
    }

    /// The number at `key` (an integer is taken as a float), `default` when absent; it must be
    /// finite and pass `ok`, else the error says `must be {what}`.
    pub fn f64(
        &mut self,
        key: &'static str,
        default: f64,
        ok: fn(f64) -> bool,
        what: &str,
    ) -> Result<f64, LawError> {
        self.read.push(key);
        self.note(key, format!("{default:?}"), what);
        let v = match self.table.and_then(|t| t.get(key)) {
            None => return Ok(default),
            Some(toml::Value::Float(x)) => *x,
            Some(toml::Value::Integer(i)) => *i as f64,
            Some(other) => {
                return Err(LawError::BadValue {
                    key: self.key(key),
                    message: format!("expected a number, found {}", other.type_str()),
                })
            }
        };
        if v.is_finite() && ok(v) {
            Ok(v)
        } else {
            Err(LawError::BadValue {
                key: self.key(key),
                message: format!("must be {what}, got {v}"),
            })
        }
    }

    /// The boolean at `key`, `default` when absent.
    pub fn bool(&mut self, key: &'static str, default: bool) -> Result<bool, LawError> {
        self.read.push(key);
        self.note(key, default.to_string(), "true or false");
        match self.table.and_then(|t| t.get(key)) {
            None => Ok(default),
            Some(toml::Value::Boolean(b)) => Ok(*b),
            Some(other) => Err(LawError::BadValue {
                key: self.key(key),
                message: format!("expected true or false, found {}", other.type_str()),
            }),
        }
    }

    /// Rejects every key of the section that was not read.
    pub fn finish(self) -> Result<(), LawError> {
        let Some(t) = self.table else {
            return Ok(());
        };
        if let Some(k) = t.keys().find(|k| !self.read.contains(&k.as_str())) {
            return Err(LawError::UnknownKey {
                key: self.key(k),
                allowed: if self.read.is_empty() {
                    "none".into()
                } else {
                    self.read.join(", ")
                },
            });
        }
        Ok(())
    }
}

/// One registered law.
pub struct LawEntry {
    /// Its name (`controller.law`, `--controller`, the suite's columns).
    pub name: &'static str,
    /// One line for `--help` and the docs.
    pub summary: &'static str,
    /// Builds it from a configuration (its section included).
    pub build: fn(LawContext) -> Result<Box<dyn PositionLaw>, LawError>,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A switch reads its value or its default, a non-boolean is an error naming the key, and
    /// the key counts as read.
    #[test]
    fn a_boolean_key_reads_its_value_or_default() {
        let t: toml::Table = toml::from_str("on = false\nbad = 1").unwrap();
        let mut s = Section::new("x", Some(&t));
        assert!(!s.bool("on", true).unwrap());
        assert!(s.bool("absent", true).unwrap());
        assert!(!s.bool("absent_too", false).unwrap());
        let e = s.bool("bad", true).unwrap_err().to_string();
        assert!(
            e.starts_with("controller.x.bad: expected true or false"),
            "{e}"
        );
        assert!(s.finish().is_ok());
    }

    /// The reference lists what a constructor reads, with its default and its rule, in order;
    /// a plain section records nothing.
    #[test]
    fn documented_keys_are_what_the_constructor_reads() {
        fn build(mut ctx: LawContext) -> Result<Box<dyn PositionLaw>, LawError> {
            ctx.section.f64("gain", 2.5, |x| x > 0.0, "> 0")?;
            ctx.section.bool("on", true)?;
            Err(LawError::BadValue {
                key: "x".into(),
                message: "refused".into(),
            })
        }
        let e = LawEntry {
            name: "t",
            summary: "test",
            build,
        };
        let cfg = Config::from_toml_str("", "t", &[]).unwrap();
        let keys = documented_keys(&e, &cfg);
        assert_eq!(
            keys,
            vec![
                KeyDoc {
                    key: "gain",
                    default: "2.5".into(),
                    rule: "> 0".into()
                },
                KeyDoc {
                    key: "on",
                    default: "true".into(),
                    rule: "true or false".into()
                }
            ]
        );
        let mut s = Section::new("t", None);
        s.f64("gain", 1.0, |_| true, "any").unwrap();
        assert!(s.record.is_none());
    }
}
