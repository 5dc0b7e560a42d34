//! Errors: their kinds and messages, unresolved paths, parameter validation.

use std::cell::Cell;

use super::*;

#[test]
fn error_kinds_are_distinct_and_cover_the_file_kinds() {
    let errors = [
        PathError::Empty { file: "f".into() },
        PathError::MissingColumn {
            file: "f".into(),
            line: 1,
            column: "c".into(),
            hint: "h".into(),
        },
        PathError::UnknownColumn {
            file: "f".into(),
            line: 1,
            columns: vec!["c".into()],
        },
        PathError::DuplicateColumn {
            file: "f".into(),
            line: 1,
            column: "c".into(),
        },
        PathError::FieldCount {
            file: "f".into(),
            line: 1,
            found: 1,
            expected: 2,
        },
        PathError::NotANumber {
            file: "f".into(),
            line: 1,
            column: "c".into(),
            text: "x".into(),
        },
        PathError::NotFinite {
            file: "f".into(),
            line: 1,
            column: "c".into(),
            text: "x".into(),
        },
        PathError::NotIncreasing {
            file: "f".into(),
            line: 1,
            t: "1".into(),
            previous: "1".into(),
        },
        PathError::StepTooLong {
            file: "f".into(),
            line: 1,
            t: "1".into(),
            previous: "0".into(),
            step: "1".into(),
        },
        PathError::TooFewSamples {
            file: "f".into(),
            count: 1,
        },
        PathError::Unresolved {
            spec: "s".into(),
            builtins: "b".into(),
            reason: "r".into(),
        },
        PathError::UnknownKey {
            key: "k".into(),
            allowed: "a".into(),
        },
        PathError::WrongType {
            key: "k".into(),
            expected: "e".into(),
            found: "f".into(),
        },
        PathError::OutOfRange {
            key: "k".into(),
            value: "v".into(),
            range: "r".into(),
        },
        PathError::NoDraw {
            key: "k".into(),
            draws: 1,
            bounds: "b".into(),
        },
    ];
    let kinds: std::collections::BTreeSet<&str> = errors.iter().map(|e| e.kind()).collect();
    assert_eq!(kinds.len(), errors.len());
    for k in PathError::FILE_KINDS {
        assert!(kinds.contains(k));
    }
    assert_eq!(
        errors[0].to_string(),
        "f: empty file (no header line; the header must name t, x, y)"
    );
}

#[test]
fn unresolved_paths_name_the_spec_the_builtins_and_the_reason() {
    let calls = Cell::new(0);
    let e = Path::resolve("nope.csv", None, &mut |f| {
        calls.set(calls.get() + 1);
        assert_eq!(f, "nope.csv");
        Err(crate::Unreadable::new(std::io::Error::from_raw_os_error(2)))
    })
    .unwrap_err();
    assert_eq!(calls.get(), 1);
    assert_eq!(
        e.to_string(),
        "scenario.path = `nope.csv`: not a built-in path (oval, heart, circle, figure8, lane_change, sine_lane, rounded_rect, random) and not a readable file: No such file or directory (os error 2)"
    );
    // Built-ins never call the reader; a file is read once.
    let p = Path::resolve("track.csv", None, &mut |_| {
        calls.set(calls.get() + 1);
        Ok(circle_csv("t,x,y"))
    })
    .unwrap();
    assert_eq!((p.name(), calls.get()), ("track.csv", 2));
    // Built-in names are exact.
    assert!(Path::resolve("Oval", None, &mut |_| Err(crate::Unreadable::new("x"))).is_err());
}

/// Every parameter is validated, and every error names its key.
#[test]
fn parameter_errors_name_the_key() {
    let cases: &[(&str, &str, &str)] = &[
        ("circle", "radius_m = 0", "scenario.circle.radius_m: 0 is out of range (allowed: (0, 10000])"),
        ("circle", "radius_m = -1.5", "scenario.circle.radius_m: -1.5 is out of range (allowed: (0, 10000])"),
        ("circle", "speed_mps = nan", "scenario.circle.speed_mps: NaN is out of range (allowed: (0, 100])"),
        ("circle", "speed_mps = inf", "scenario.circle.speed_mps: inf is out of range (allowed: (0, 100])"),
        ("circle", "centre_m = [0, 2e6]", "scenario.circle.centre_m: 2000000 is out of range (allowed: [-1000000, 1000000])"),
        ("circle", "centre_m = 3", "scenario.circle.centre_m: expected an array of two numbers [x, y], found integer"),
        ("circle", "clockwise = 1", "scenario.circle.clockwise: expected a boolean, found integer"),
        ("circle", "radius = 1", "scenario.circle.radius: unknown key (allowed: radius_m, speed_mps, centre_m, clockwise)"),
        ("figure8", "size_m = 0", "scenario.figure8.size_m: 0 is out of range (allowed: (0, 10000])"),
        ("figure8", "period_s = -1", "scenario.figure8.period_s: -1 is out of range (allowed: (0, 1000000])"),
        ("figure8", "centre_m = [1]", "scenario.figure8.centre_m: expected an array of two numbers [x, y], found an array of 1"),
        ("lane_change", "speed_mps = 0", "scenario.lane_change.speed_mps: 0 is out of range (allowed: (0, 100])"),
        ("lane_change", "offset_m = 2000", "scenario.lane_change.offset_m: 2000 is out of range (allowed: [-1000, 1000])"),
        ("lane_change", "change_length_m = 0", "scenario.lane_change.change_length_m: 0 is out of range (allowed: (0, 10000])"),
        ("lane_change", "straight_length_m = -1", "scenario.lane_change.straight_length_m: -1 is out of range (allowed: [0, 10000])"),
        ("sine_lane", "speed_mps = \"fast\"", "scenario.sine_lane.speed_mps: expected a number, found string"),
        ("sine_lane", "amplitude_m = -0.5", "scenario.sine_lane.amplitude_m: -0.5 is out of range (allowed: [0, 1000])"),
        ("sine_lane", "wavelength_m = 0", "scenario.sine_lane.wavelength_m: 0 is out of range (allowed: (0, 10000])"),
        ("rounded_rect", "width_m = 0", "scenario.rounded_rect.width_m: 0 is out of range (allowed: (0, 10000])"),
        ("rounded_rect", "height_m = 1e5", "scenario.rounded_rect.height_m: 100000 is out of range (allowed: (0, 10000])"),
        ("rounded_rect", "speed_mps = 0", "scenario.rounded_rect.speed_mps: 0 is out of range (allowed: (0, 100])"),
        ("random", "seed = -1", "scenario.random.seed: -1 is out of range (allowed: [0, 9223372036854775807])"),
        ("random", "seed = 1.5", "scenario.random.seed: expected an integer, found float"),
        ("random", "speed_min_mps = 0", "scenario.random.speed_min_mps: 0 is out of range (allowed: (0, 100])"),
        ("random", "speed_max_mps = 1.0", "scenario.random.speed_max_mps: 1 is out of range (allowed: (1.2, 100])"),
        ("random", "speed_max_mps = 1.2", "scenario.random.speed_max_mps: 1.2 is out of range (allowed: (1.2, 100])"),
        ("random", "speed_max_mps = 101", "scenario.random.speed_max_mps: 101 is out of range (allowed: (0, 100])"),
        ("random", "max_curvature_per_m = 0", "scenario.random.max_curvature_per_m: 0 is out of range (allowed: (0, 1000])"),
        ("random", "size_m = -4", "scenario.random.size_m: -4 is out of range (allowed: (0, 10000])"),
        ("oval", "speed_mps = 1", "scenario.oval.speed_mps: unknown key (allowed: none)"),
        ("heart", "x = 1", "scenario.heart.x: unknown key (allowed: none)"),
    ];
    for (name, body, expected) in cases {
        let e = try_builtin(name, &format!("[{name}]\n{body}\n")).unwrap_err();
        assert_eq!(e.to_string(), *expected);
    }
    // The corner radius must fit the sides: its bound depends on width and height.
    let e = try_builtin(
        "rounded_rect",
        "[rounded_rect]\nwidth_m = 3\nheight_m = 5\ncorner_radius_m = 1.7\n",
    )
    .unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.starts_with(
            "scenario.rounded_rect.corner_radius_m: 1.7 is out of range (allowed: (0, 1.622"
        ),
        "{msg}"
    );
    assert!(try_builtin(
        "rounded_rect",
        "[rounded_rect]\nwidth_m = 3\nheight_m = 5\ncorner_radius_m = 1.62\n"
    )
    .is_ok());
    // The table itself must be a table.
    let e = try_builtin("circle", "circle = 3\n").unwrap_err();
    assert_eq!(
        e.to_string(),
        "scenario.circle: expected a table of parameters, found integer"
    );
    // Integers are numbers, absent keys take their defaults, empty tables and other built-ins'
    // tables are fine.
    let c = builtin("circle", "[circle]\nradius_m = 3\n[figure8]\nbogus = 1\n");
    assert_eq!(c.sample(0.0).p, [3.0, 0.0]);
    assert!((speed(&c.sample(0.3)) - 1.5).abs() < 1e-12);
    assert!(try_builtin("oval", "[oval]\n").is_ok());
    assert!(Path::resolve("circle", None, &mut |_| Err(crate::Unreadable::new(""))).is_ok());
    // An impossible random bound: no draw.
    let e = try_builtin(
        "random",
        "[random]\nspeed_min_mps = 1\nspeed_max_mps = 1.0001\n",
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "scenario.random: no draw in 1000 meets the bounds (speed in [1, 1.0001] m/s, curvature ≤ 1 1/m, size 4 m); widen the speed range, raise max_curvature_per_m or size_m"
    );
}
