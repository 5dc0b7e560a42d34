//! What the sections' tests share: boundary cases of the rules, TOML fixtures with the exact
//! error line, and the scan that finds a rule without them.

use super::{Config, EMBEDDED};
use serde::Serialize;

/// An edit of the default configuration.
pub(crate) type Edit = fn(&mut Config);

/// A rule at its boundary: (key, the last value accepted, the first value rejected). The
/// rejected edit must fail on that key; the accepted one must pass.
pub(crate) type Boundary = (&'static str, Edit, Edit);

/// A TOML document that breaks exactly one rule, and the one-line error it gives when loaded
/// as `x.toml`.
pub(crate) type Fixture = (&'static str, &'static str);

/// A [`Boundary`] of one field: `edge!(plant.substeps: 1, 0)` is the case
/// `("plant.substeps", |c| c.plant.substeps = 1, |c| c.plant.substeps = 0)`; the key is the
/// field's path, so the two cannot disagree.
macro_rules! edge {
    ($($field:ident).+ : $ok:expr, $bad:expr) => {
        (
            stringify!($($field).+),
            |c| c.$($field).+ = $ok,
            |c| c.$($field).+ = $bad,
        )
    };
}
pub(crate) use edge;

/// One section's file with its cases (for [`super::tests`]' scan).
pub(crate) struct Section {
    pub name: &'static str,
    pub source: &'static str,
    pub boundaries: &'static [Boundary],
    pub fixtures: &'static [Fixture],
}

/// The [`Section`] `name` of the module `file` (`file.rs`, its `tests::BOUNDARIES` and
/// `tests::FIXTURES`).
macro_rules! section {
    ($name:literal, $file:ident) => {
        Section {
            name: $name,
            source: include_str!(concat!(stringify!($file), ".rs")),
            boundaries: super::$file::tests::BOUNDARIES,
            fixtures: super::$file::tests::FIXTURES,
        }
    };
}

/// Every section with rules of its own.
pub(crate) const SECTIONS: [Section; 8] = [
    section!("scenario", scenario),
    section!("robot", robot),
    section!("plant", plant),
    section!("rates", rates),
    section!("controller", controller),
    section!("controller.crab", crab),
    section!("controller.cusp", cusp),
    section!("realtime", realtime),
];

/// Each rule at its boundary: the last accepted value passes and the first rejected one fails,
/// naming its key (the `tests/config` fixtures and [`check_fixtures`] check the messages; this
/// checks where each line is drawn).
pub(crate) fn check_boundaries(cases: &[Boundary]) {
    assert_eq!(Config::default().validate(), Ok(()));
    for (key, ok, bad) in cases {
        let mut c = Config::default();
        ok(&mut c);
        assert_eq!(c.validate(), Ok(()), "{key}: the last accepted value");
        let mut c = Config::default();
        bad(&mut c);
        match c.validate() {
            Err(e) => assert_eq!(&e.key, key),
            Ok(()) => panic!("{key}: the first rejected value passes"),
        }
    }
}

/// Each fixture, loaded as `x.toml`, fails with exactly its line.
pub(crate) fn check_fixtures(cases: &[Fixture]) {
    for (text, line) in cases {
        match Config::from_toml_str(text, "x.toml", &[]) {
            Err(e) => assert_eq!(e.to_string(), *line, "{text}"),
            Ok(_) => panic!("{text:?} loads; expected {line}"),
        }
    }
    assert!(Config::from_toml_str("", EMBEDDED, &[]).is_ok());
}

/// The key of a fixture's line `x.toml: KEY: MESSAGE`.
pub(crate) fn fixture_key(line: &str) -> &str {
    line.split(": ").nth(1).unwrap_or("")
}

/// A section file's code without its tests, its comments and its range lists (the methods
/// whose name ends in `ranges` or `_range`, checked by their own test).
pub(crate) fn rule_code(source: &str) -> String {
    let code = source.split("\n#[cfg(test)]").next().unwrap_or("");
    let mut out = String::new();
    let mut in_ranges = false;
    for line in code.lines() {
        let t = line.trim_start();
        if t.starts_with("pub(super) fn ") && (t.contains("ranges(") || t.contains("_range(")) {
            in_ranges = true;
        }
        if !in_ranges && !t.starts_with("//") {
            out.push_str(line);
            out.push('\n');
        }
        if in_ranges && line == "    }" {
            in_ranges = false;
        }
    }
    out
}

/// The quoted `section.key` names in `text`.
pub(crate) fn key_literals(text: &str) -> std::collections::BTreeSet<String> {
    text.split('"')
        .skip(1)
        .step_by(2)
        .filter(|l| {
            l.contains('.')
                && !l.starts_with('.')
                && !l.ends_with('.')
                && l.chars()
                    .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || "._".contains(c))
        })
        .map(str::to_string)
        .collect()
}

/// A value's spelling in the config file (serde's).
pub(crate) fn serde_name<T: Serialize>(v: T) -> String {
    #[derive(Serialize)]
    struct W<T> {
        v: T,
    }
    let t = toml::to_string(&W { v }).unwrap();
    t.trim()
        .trim_start_matches("v = ")
        .trim_matches('"')
        .to_string()
}
