//! A built-in's parameters: the sub-table `[scenario.<name>]`, checked at the door (every key
//! optional; an unknown key, a wrong type, NaN, infinity or a value outside its range is an
//! error naming `scenario.<name>.<key>`).

use std::cell::RefCell;
use std::fmt;

use crate::PathError;

/// An interval of allowed values. Every bound is finite, so NaN and ±∞ are always outside.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Range {
    /// Lower bound.
    pub lo: f64,
    /// Whether `lo` itself is allowed.
    pub lo_closed: bool,
    /// Upper bound (inclusive).
    pub hi: f64,
}

impl Range {
    /// (lo, hi].
    pub const fn open_closed(lo: f64, hi: f64) -> Range {
        Range {
            lo,
            lo_closed: false,
            hi,
        }
    }

    /// [lo, hi].
    pub const fn closed(lo: f64, hi: f64) -> Range {
        Range {
            lo,
            lo_closed: true,
            hi,
        }
    }

    /// Whether `x` is inside (false for NaN).
    pub fn contains(&self, x: f64) -> bool {
        let above = if self.lo_closed {
            x >= self.lo
        } else {
            x > self.lo
        };
        above && x <= self.hi
    }
}

impl fmt::Display for Range {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let open = if self.lo_closed { '[' } else { '(' };
        write!(f, "{open}{}, {}]", self.lo, self.hi)
    }
}

/// Lengths, m.
pub(crate) const LENGTH_M: Range = Range::open_closed(0.0, 1e4);
/// Speeds, m/s.
pub(crate) const SPEED_MPS: Range = Range::open_closed(0.0, 100.0);
/// Periods, s.
pub(crate) const PERIOD_S: Range = Range::open_closed(0.0, 1e6);
/// Coordinates of a centre, m.
pub(crate) const COORD_M: Range = Range::closed(-1e6, 1e6);

/// The parameters of one built-in.
pub(crate) struct Params<'a> {
    prefix: String,
    table: Option<&'a toml::Table>,
    allowed: &'static [&'static str],
    /// Where [`crate::Path::documented_params`] collects the keys a built-in reads.
    pub(crate) record: Option<&'a RefCell<Vec<ParamDoc>>>,
}

/// A parameter a built-in path reads, for the configuration reference.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamDoc {
    /// The key within `[scenario.<name>]`.
    pub key: String,
    /// Its default, as TOML.
    pub default: String,
    /// Its type and range.
    pub rule: String,
}

impl<'a> Params<'a> {
    /// The sub-table `name` of the `[scenario]` table (absent = every default), with its keys
    /// checked against `allowed`.
    pub fn new(
        name: &str,
        scenario: Option<&'a toml::Table>,
        allowed: &'static [&'static str],
    ) -> Result<Params<'a>, PathError> {
        let prefix = format!("scenario.{name}");
        let table = match scenario.and_then(|s| s.get(name)) {
            None => None,
            Some(toml::Value::Table(t)) => Some(t),
            Some(other) => {
                return Err(PathError::WrongType {
                    key: prefix,
                    expected: "a table of parameters".into(),
                    found: other.type_str().into(),
                })
            }
        };
        if let Some(t) = table {
            if let Some(k) = t.keys().find(|k| !allowed.contains(&k.as_str())) {
                return Err(PathError::UnknownKey {
                    key: format!("{prefix}.{k}"),
                    allowed: if allowed.is_empty() {
                        "none".into()
                    } else {
                        allowed.join(", ")
                    },
                });
            }
        }
        Ok(Params {
            prefix,
            table,
            allowed,
            record: None,
        })
    }

    fn note(&self, key: &str, default: String, rule: String) {
        if let Some(r) = self.record {
            r.borrow_mut().push(ParamDoc {
                key: key.to_string(),
                default,
                rule,
            });
        }
    }

    /// `scenario.<name>.<key>`.
    pub fn key(&self, key: &str) -> String {
        format!("{}.{key}", self.prefix)
    }

    /// `scenario.<name>`.
    pub fn prefix(&self) -> &str {
        &self.prefix
    }

    fn get(&self, key: &str) -> Option<&'a toml::Value> {
        debug_assert!(self.allowed.contains(&key), "{key} is not declared");
        self.table.and_then(|t| t.get(key))
    }

    fn wrong_type(&self, key: &str, expected: &str, v: &toml::Value) -> PathError {
        PathError::WrongType {
            key: self.key(key),
            expected: expected.into(),
            found: v.type_str().into(),
        }
    }

    /// A number (TOML float or integer) in `range`.
    pub fn number(&self, key: &str, default: f64, range: Range) -> Result<f64, PathError> {
        self.note(key, format!("{default:?}"), format!("a number in {range}"));
        let x = match self.get(key) {
            None => return Ok(default),
            Some(v) => self.as_number(key, v)?,
        };
        self.check(key, x, range)
    }

    /// `x` against `range`, as an error naming the key.
    pub fn check(&self, key: &str, x: f64, range: Range) -> Result<f64, PathError> {
        if range.contains(x) {
            Ok(x)
        } else {
            Err(PathError::OutOfRange {
                key: self.key(key),
                value: format!("{x}"),
                range: range.to_string(),
            })
        }
    }

    fn as_number(&self, key: &str, v: &toml::Value) -> Result<f64, PathError> {
        match v {
            toml::Value::Float(x) => Ok(*x),
            toml::Value::Integer(i) => Ok(*i as f64),
            other => Err(self.wrong_type(key, "a number", other)),
        }
    }

    /// A boolean.
    pub fn boolean(&self, key: &str, default: bool) -> Result<bool, PathError> {
        self.note(key, default.to_string(), "true or false".into());
        match self.get(key) {
            None => Ok(default),
            Some(toml::Value::Boolean(b)) => Ok(*b),
            Some(other) => Err(self.wrong_type(key, "a boolean", other)),
        }
    }

    /// An integer ≥ 0.
    pub fn natural(&self, key: &str, default: u64) -> Result<u64, PathError> {
        self.note(key, default.to_string(), "an integer ≥ 0".into());
        match self.get(key) {
            None => Ok(default),
            Some(toml::Value::Integer(i)) => u64::try_from(*i).map_err(|_| PathError::OutOfRange {
                key: self.key(key),
                value: i.to_string(),
                range: format!("[0, {}]", i64::MAX),
            }),
            Some(other) => Err(self.wrong_type(key, "an integer", other)),
        }
    }

    /// A point `[x, y]`, each coordinate in `range`.
    pub fn point(&self, key: &str, default: [f64; 2], range: Range) -> Result<[f64; 2], PathError> {
        self.note(
            key,
            format!("[{:?}, {:?}]", default[0], default[1]),
            format!("[x, y], each in {range}"),
        );
        let v = match self.get(key) {
            None => return Ok(default),
            Some(v) => v,
        };
        let expected = "an array of two numbers [x, y]";
        match v {
            toml::Value::Array(a) if a.len() == 2 => {
                let mut out = [0.0; 2];
                for (o, x) in out.iter_mut().zip(a) {
                    let x = match x {
                        toml::Value::Float(x) => *x,
                        toml::Value::Integer(i) => *i as f64,
                        other => return Err(self.wrong_type(key, expected, other)),
                    };
                    *o = self.check(key, x, range)?;
                }
                Ok(out)
            }
            toml::Value::Array(a) => Err(PathError::WrongType {
                key: self.key(key),
                expected: expected.into(),
                found: format!("an array of {}", a.len()),
            }),
            other => Err(self.wrong_type(key, expected, other)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(text: &str) -> toml::Table {
        text.parse().unwrap()
    }

    #[test]
    fn ranges_include_their_closed_bounds_only() {
        let r = Range::open_closed(0.0, 2.0);
        assert!(!r.contains(0.0) && r.contains(1e-300) && r.contains(2.0) && !r.contains(2.0001));
        assert!(!r.contains(f64::NAN) && !r.contains(f64::INFINITY));
        let c = Range::closed(-1.0, 1.0);
        assert!(c.contains(-1.0) && c.contains(1.0) && !c.contains(-1.0001));
        assert_eq!(r.to_string(), "(0, 2]");
        assert_eq!(c.to_string(), "[-1, 1]");
    }

    #[test]
    fn values_defaults_and_errors() {
        let t = table(
            "[c]\nr = 2\nf = 1.5\nb = true\nn = 7\np = [1, 2.5]\nneg = -3\nbad = nan\ns = \"x\"\nshort = [1]\nsp = [1, \"a\"]\n",
        );
        let keys = &[
            "r", "f", "b", "n", "p", "neg", "bad", "s", "short", "sp", "absent",
        ];
        let p = Params::new("c", Some(&t), keys).unwrap();
        assert_eq!(p.prefix(), "scenario.c");
        assert_eq!(p.number("r", 9.0, LENGTH_M), Ok(2.0));
        assert_eq!(p.number("f", 9.0, LENGTH_M), Ok(1.5));
        assert_eq!(p.number("absent", 9.0, LENGTH_M), Ok(9.0));
        assert_eq!(p.boolean("b", false), Ok(true));
        assert_eq!(p.boolean("absent", true), Ok(true));
        assert_eq!(p.natural("n", 0), Ok(7));
        assert_eq!(p.natural("absent", 3), Ok(3));
        assert_eq!(p.point("p", [0.0; 2], COORD_M), Ok([1.0, 2.5]));
        assert_eq!(p.point("absent", [4.0, 5.0], COORD_M), Ok([4.0, 5.0]));
        let msg = |e: PathError| e.to_string();
        assert_eq!(
            msg(p.number("neg", 1.0, LENGTH_M).unwrap_err()),
            "scenario.c.neg: -3 is out of range (allowed: (0, 10000])"
        );
        assert_eq!(
            msg(p.number("bad", 1.0, LENGTH_M).unwrap_err()),
            "scenario.c.bad: NaN is out of range (allowed: (0, 10000])"
        );
        assert_eq!(
            msg(p.number("s", 1.0, LENGTH_M).unwrap_err()),
            "scenario.c.s: expected a number, found string"
        );
        assert_eq!(
            msg(p.boolean("n", false).unwrap_err()),
            "scenario.c.n: expected a boolean, found integer"
        );
        assert_eq!(
            msg(p.natural("neg", 0).unwrap_err()),
            format!(
                "scenario.c.neg: -3 is out of range (allowed: [0, {}])",
                i64::MAX
            )
        );
        assert_eq!(
            msg(p.natural("f", 0).unwrap_err()),
            "scenario.c.f: expected an integer, found float"
        );
        assert_eq!(
            msg(p.point("short", [0.0; 2], COORD_M).unwrap_err()),
            "scenario.c.short: expected an array of two numbers [x, y], found an array of 1"
        );
        assert_eq!(
            msg(p.point("sp", [0.0; 2], COORD_M).unwrap_err()),
            "scenario.c.sp: expected an array of two numbers [x, y], found string"
        );
        assert_eq!(
            msg(p.point("r", [0.0; 2], COORD_M).unwrap_err()),
            "scenario.c.r: expected an array of two numbers [x, y], found integer"
        );
        assert_eq!(
            msg(p.point("p", [0.0; 2], Range::closed(0.0, 2.0)).unwrap_err()),
            "scenario.c.p: 2.5 is out of range (allowed: [0, 2])"
        );
    }

    #[test]
    fn unknown_keys_and_non_tables_are_errors() {
        let t = table("[c]\nr = 1\nzz = 2\n");
        let e = Params::new("c", Some(&t), &["r", "q"]).err().unwrap();
        assert_eq!(e.to_string(), "scenario.c.zz: unknown key (allowed: r, q)");
        let e = Params::new("c", Some(&t), &[]).err().unwrap();
        assert_eq!(e.to_string(), "scenario.c.r: unknown key (allowed: none)");
        let t = table("c = 3\n");
        let e = Params::new("c", Some(&t), &[]).err().unwrap();
        assert_eq!(
            e.to_string(),
            "scenario.c: expected a table of parameters, found integer"
        );
        // Other built-ins' tables and an absent table are fine.
        assert!(Params::new("d", Some(&t), &[]).is_ok());
        assert!(Params::new("d", None, &[]).is_ok());
        let empty = table("[c]\n");
        assert!(Params::new("c", Some(&empty), &[]).is_ok());
    }
}
