//! The crate's behaviour through its public API, one child module per part of it: the
//! built-ins, files, errors, random paths, robustness against arbitrary input, and `sample`
//! without allocation.

use super::*;

mod builtin;
mod csv;
mod errors;
mod no_allocation;
mod random;
mod robustness;

/// The built-in `name` with `[scenario]` sub-tables given as TOML text (e.g. "[circle]\nr = 1").
pub(crate) fn builtin(name: &str, scenario_toml: &str) -> Path {
    try_builtin(name, scenario_toml).unwrap_or_else(|e| panic!("{name}: {e}"))
}

pub(crate) fn try_builtin(name: &str, scenario_toml: &str) -> Result<Path, PathError> {
    let table: toml::Table = scenario_toml.parse().expect("test TOML");
    Path::resolve(name, Some(&table), &mut |f| {
        panic!("read_file({f}) for a built-in")
    })
}

fn speed(s: &RefSample) -> f64 {
    s.v[0].hypot(s.v[1])
}

/// Every built-in with its defaults and with some non-default parameters.
fn all_builtins() -> Vec<Path> {
    let mut v: Vec<Path> = Path::builtin_names().map(|n| builtin(n, "")).collect();
    for (name, params) in [
        ("circle", "[circle]\nradius_m = 0.7\nspeed_mps = 0.9\ncentre_m = [1, -2]\nclockwise = true\n"),
        ("figure8", "[figure8]\nsize_m = 1.5\nperiod_s = 9\ncentre_m = [0.5, 0.5]\n"),
        ("lane_change", "[lane_change]\nspeed_mps = 2\noffset_m = -0.5\nchange_length_m = 3\nstraight_length_m = 0\n"),
        ("sine_lane", "[sine_lane]\nspeed_mps = 0.8\namplitude_m = 1.2\nwavelength_m = 4\n"),
        ("rounded_rect", "[rounded_rect]\nwidth_m = 3\nheight_m = 5\ncorner_radius_m = 1.4\nspeed_mps = 1\n"),
        ("random", "[random]\nseed = 17\nspeed_min_mps = 0.5\nspeed_max_mps = 1.5\nsize_m = 2\nmax_curvature_per_m = 2.5\n"),
    ] {
        v.push(builtin(name, params));
    }
    v
}

fn circle_csv(columns: &str) -> String {
    let (r, w) = (2.0f64, 0.75f64);
    let mut out = format!("{columns}\n");
    for i in 0..=150 {
        let t = i as f64 * 0.1;
        let (s, c) = (w * t).sin_cos();
        let row = match columns {
            "t,x,y" => format!("{t},{},{}", r * c, r * s),
            "t,x,y,vx,vy" => format!("{t},{},{},{},{}", r * c, r * s, -r * w * s, r * w * c),
            _ => format!(
                "{t},{},{},{},{},{},{}",
                r * c,
                r * s,
                -r * w * s,
                r * w * c,
                -r * w * w * c,
                -r * w * w * s
            ),
        };
        out += &row;
        out.push('\n');
    }
    out
}
