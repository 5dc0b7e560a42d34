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

/// One section's file with its cases (for [`super::tests`]' scan).
pub(crate) struct Section {
    pub name: &'static str,
    pub source: &'static str,
    pub boundaries: &'static [Boundary],
    pub fixtures: &'static [Fixture],
}

/// Every section with rules of its own.
pub(crate) const SECTIONS: [Section; 8] = [
    Section {
        name: "scenario",
        source: include_str!("scenario.rs"),
        boundaries: super::scenario::tests::BOUNDARIES,
        fixtures: super::scenario::tests::FIXTURES,
    },
    Section {
        name: "robot",
        source: include_str!("robot.rs"),
        boundaries: super::robot::tests::BOUNDARIES,
        fixtures: super::robot::tests::FIXTURES,
    },
    Section {
        name: "plant",
        source: include_str!("plant.rs"),
        boundaries: super::plant::tests::BOUNDARIES,
        fixtures: super::plant::tests::FIXTURES,
    },
    Section {
        name: "rates",
        source: include_str!("rates.rs"),
        boundaries: super::rates::tests::BOUNDARIES,
        fixtures: super::rates::tests::FIXTURES,
    },
    Section {
        name: "controller",
        source: include_str!("controller.rs"),
        boundaries: super::controller::tests::BOUNDARIES,
        fixtures: super::controller::tests::FIXTURES,
    },
    Section {
        name: "controller.crab",
        source: include_str!("crab.rs"),
        boundaries: super::crab::tests::BOUNDARIES,
        fixtures: super::crab::tests::FIXTURES,
    },
    Section {
        name: "controller.cusp",
        source: include_str!("cusp.rs"),
        boundaries: super::cusp::tests::BOUNDARIES,
        fixtures: super::cusp::tests::FIXTURES,
    },
    Section {
        name: "realtime",
        source: include_str!("realtime.rs"),
        boundaries: super::realtime::tests::BOUNDARIES,
        fixtures: super::realtime::tests::FIXTURES,
    },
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
