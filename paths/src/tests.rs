//! The crate's behaviour through its public API.

use std::cell::Cell;
use std::f64::consts::{PI, TAU};

use super::*;
use crate::random::SplitMix64;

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

#[test]
fn the_registry_names_every_builtin_once() {
    let names: Vec<&str> = Path::builtin_names().collect();
    assert_eq!(
        names,
        [
            "oval",
            "heart",
            "circle",
            "figure8",
            "lane_change",
            "sine_lane",
            "rounded_rect",
            "random"
        ]
    );
    for n in &names {
        let p = builtin(n, "");
        assert_eq!(p.name(), *n);
        assert_eq!(p.spline_kind(), None);
        assert_eq!(p.source_text(), None);
        let expect = match *n {
            "oval" => 20.0,
            "heart" => 80.0,
            _ => 30.0,
        };
        assert_eq!(p.default_duration_s(), expect, "{n}");
        let pose = match *n {
            "oval" => Some([0.7, 1.2, 0.0]),
            "heart" => Some([-1.2, 4.0, 0.0]),
            _ => None,
        };
        assert_eq!(p.own_start_pose(), pose, "{n}");
    }
}

/// Every built-in's v and a against central differences of p and v.
#[test]
fn builtin_derivatives_match_finite_differences() {
    for path in all_builtins() {
        let h = 1e-5;
        for i in 0..400 {
            // Off the joins of the lane change and the rounded corners, where ẍ_D has a kink
            // (C², not C³) and differences of ẋ_D are only O(h) accurate.
            let t = i as f64 * 0.1037 - 2.987_654_3;
            let (m, s, p) = (path.sample(t - h), path.sample(t), path.sample(t + h));
            for k in 0..2 {
                let v_fd = (p.p[k] - m.p[k]) / (2.0 * h);
                let a_fd = (p.v[k] - m.v[k]) / (2.0 * h);
                let vs = 1.0 + s.v[k].abs();
                let as_ = 1.0 + s.a[k].abs();
                assert!(
                    (v_fd - s.v[k]).abs() < 1e-6 * vs,
                    "{} v[{k}] at t={t}: {v_fd} vs {}",
                    path.name(),
                    s.v[k]
                );
                assert!(
                    (a_fd - s.a[k]).abs() < 1e-6 * as_,
                    "{} a[{k}] at t={t}: {a_fd} vs {}",
                    path.name(),
                    s.a[k]
                );
            }
        }
    }
}

/// The oval and the heart are outer_loop/src/trajectory.rs's formulas, bit for bit.
#[test]
fn oval_and_heart_are_bit_identical_to_the_trajectory_formulas() {
    let (oval, heart) = (builtin("oval", ""), builtin("heart", ""));
    for i in 0..500 {
        let t = i as f64 * 0.173;
        // (34), as in trajectory.rs.
        let (s, c) = t.sin_cos();
        assert_eq!(
            oval.sample(t),
            RefSample {
                p: [1.0 + s, c],
                v: [c, -s],
                a: [-s, -c]
            }
        );
        // (35), §7.4, as in trajectory.rs.
        let w = std::f64::consts::PI / 20.0;
        let (s1, c1) = (w * t).sin_cos();
        let (s2, c2) = (2.0 * w * t).sin_cos();
        let (s3, c3) = (3.0 * w * t).sin_cos();
        let (s4, c4) = (4.0 * w * t).sin_cos();
        let w2 = w * w;
        let expect = RefSample {
            p: [12.0 * s1 - 4.0 * s3, 13.0 * c1 - 5.0 * c2 - 2.0 * c3 - c4],
            v: [
                w * (12.0 * c1 - 12.0 * c3),
                w * (-13.0 * s1 + 10.0 * s2 + 6.0 * s3 + 4.0 * s4),
            ],
            a: [
                w2 * (-12.0 * s1 + 36.0 * s3),
                w2 * (-13.0 * c1 + 20.0 * c2 + 18.0 * c3 + 16.0 * c4),
            ],
        };
        assert_eq!(heart.sample(t), expect, "t={t}");
    }
    // A few values copied from the formulas (trajectory.rs's own test: the heart's top cusp).
    assert_eq!(heart.sample(0.0).p, [0.0, 5.0]);
    assert_eq!(heart.sample(0.0).v, [0.0, 0.0]);
    assert_eq!(
        oval.sample(0.0),
        RefSample {
            p: [1.0, 1.0],
            v: [1.0, -0.0],
            a: [-0.0, -1.0]
        }
    );
    let h = heart.sample(5.0); // wt = π/4
    let r = std::f64::consts::FRAC_1_SQRT_2;
    assert!((h.p[0] - (12.0 * r - 4.0 * r)).abs() < 1e-12);
    assert!((h.p[1] - (13.0 * r - 0.0 + 2.0 * r + 1.0)).abs() < 1e-12);
}

#[test]
fn stops_are_the_hearts_cusps_and_scanned_minima_elsewhere() {
    let heart = builtin("heart", "");
    assert_eq!(heart.stops(80.0), vec![0.0, 20.0, 40.0, 60.0, 80.0]);
    assert_eq!(heart.stops(59.0), vec![0.0, 20.0, 40.0]);
    assert!(heart.stops(-1.0).is_empty() && heart.stops(f64::NAN).is_empty());
    for p in all_builtins().iter().filter(|p| p.name() != "heart") {
        assert!(
            p.stops(30.0).is_empty(),
            "{}: {:?}",
            p.name(),
            p.stops(30.0)
        );
    }
    // A file through a stop at t = 1 s: x = (t − 1)³ (speed 3(t − 1)²), then held after 2.5 s.
    let text: String = std::iter::once("t,x,y,vx,vy,ax,ay\n".to_string())
        .chain((0..=25).map(|i| {
            let t = i as f64 * 0.1;
            let u = t - 1.0;
            format!("{t},{},0,{},0,{},0\n", u * u * u, 3.0 * u * u, 6.0 * u)
        }))
        .collect();
    let p = Path::from_csv("stop.csv", &text).unwrap();
    let s = p.stops(4.0);
    assert_eq!(s.len(), 2, "{s:?}");
    assert!((s[0] - 1.0).abs() < 1.5e-3, "{s:?}");
    // The held end: the first instant after the last sample.
    assert!(s[1] > 2.5 && s[1] < 2.502, "{s:?}");
    assert_eq!(p.stops(2.0).len(), 1);
    // A minimum above 0.05 m/s is no stop; one below is, however shallow.
    for (floor, n) in [(0.06, 0), (0.04, 1)] {
        let text: String = std::iter::once("t,x,y,vx,vy,ax,ay\n".to_string())
            .chain((0..=40).map(|i| {
                let t = i as f64 * 0.1;
                let u = t - 2.0;
                format!(
                    "{t},{},0,{},0,{},0\n",
                    floor * t + u * u * u / 3.0,
                    floor + u * u,
                    2.0 * u
                )
            }))
            .collect();
        let p = Path::from_csv("min.csv", &text).unwrap();
        let s = p.stops(4.0);
        assert_eq!(s.len(), n, "{floor}: {s:?}");
        if n == 1 {
            assert!((s[0] - 2.0).abs() < 1.5e-3, "{s:?}");
        }
    }
    // Decelerating to 0.01 m/s at the end of the run: a minimum at the end.
    let text: String = std::iter::once("t,x,y,vx,vy\n".to_string())
        .chain((0..=20).map(|i| {
            let t = i as f64 * 0.1;
            format!("{t},{},0,{},0\n", 2.01 * t - 0.5 * t * t, 2.01 - t)
        }))
        .collect();
    let p = Path::from_csv("slow.csv", &text).unwrap();
    assert_eq!(p.stops(2.0), vec![2.0]);
    assert!(p.stops(1.9).is_empty());
}

#[test]
fn periods_repeat_the_closed_paths_and_open_ones_have_none() {
    for p in all_builtins() {
        match p.period_s() {
            Some(period) => {
                for i in 0..50 {
                    let t = i as f64 * 0.377;
                    let (a, b) = (p.sample(t), p.sample(t + period));
                    for k in 0..2 {
                        assert!((a.p[k] - b.p[k]).abs() < 1e-9, "{} p at {t}", p.name());
                        assert!((a.v[k] - b.v[k]).abs() < 1e-9, "{} v at {t}", p.name());
                    }
                }
                // And no shorter shift among its halves and thirds.
                for n in [2.0, 3.0] {
                    let max = (0..100)
                        .map(|i| {
                            let t = i as f64 * 0.37;
                            let (a, b) = (p.sample(t).p, p.sample(t + period / n).p);
                            (a[0] - b[0]).hypot(a[1] - b[1])
                        })
                        .fold(0.0, f64::max);
                    assert!(max > 0.1, "{} repeats after T/{n}", p.name());
                }
            }
            None => assert!(
                ["lane_change", "sine_lane"].contains(&p.name()),
                "{}",
                p.name()
            ),
        }
    }
    let c = builtin("circle", "[circle]\nradius_m = 3\nspeed_mps = 2\n");
    assert_eq!(c.period_s(), Some(TAU * 3.0 / 2.0));
    assert_eq!(builtin("oval", "").period_s(), Some(TAU));
    assert_eq!(builtin("heart", "").period_s(), Some(40.0));
    assert_eq!(
        builtin("figure8", "[figure8]\nperiod_s = 7\n").period_s(),
        Some(7.0)
    );
}

#[test]
fn start_on_tangent_faces_the_first_motion() {
    let close = |a: [f64; 3], b: [f64; 3]| (0..3).all(|i| (a[i] - b[i]).abs() < 1e-12);
    // Circle (ccw, default): at (2, 0) facing +y.
    let c = builtin("circle", "");
    assert!(close(c.start_on_tangent([0.0; 3]), [2.0, 0.0, PI / 2.0]));
    // Offsets: along the tangent (+y), to the left (−x), heading.
    assert!(close(
        c.start_on_tangent([1.0, 0.5, 0.1]),
        [1.5, 1.0, PI / 2.0 + 0.1]
    ));
    let cw = builtin("circle", "[circle]\nclockwise = true\ncentre_m = [1, 1]\n");
    assert!(close(
        cw.start_on_tangent([0.0, 1.0, 0.0]),
        [4.0, 1.0, -PI / 2.0]
    ));
    // The heart's cusp: Ḋ(0) = 0, the direction of D̈(0) (+y).
    let h = builtin("heart", "");
    assert!(close(h.start_on_tangent([0.0; 3]), [0.0, 5.0, PI / 2.0]));
    // The oval: Ḋ(0) = (1, 0).
    assert!(close(
        builtin("oval", "").start_on_tangent([0.0, -0.2, 0.0]),
        [1.0, 0.8, 0.0]
    ));
    // A file that starts at rest (v = a = 0) and then moves off along (−1, −1).
    let text: String = std::iter::once("t,x,y,vx,vy,ax,ay\n".to_string())
        .chain((0..10).map(|i| {
            let t = i as f64 * 0.1;
            let s = t * t * t;
            format!(
                "{t},{},{},{},{},{},{}\n",
                1.0 - s,
                2.0 - s,
                -3.0 * t * t,
                -3.0 * t * t,
                -6.0 * t,
                -6.0 * t
            )
        }))
        .collect();
    let p = Path::from_csv("rest.csv", &text).unwrap();
    let pose = p.start_on_tangent([0.0; 3]);
    assert_eq!([pose[0], pose[1]], [1.0, 2.0]);
    assert!((pose[2] + 3.0 * PI / 4.0).abs() < 1e-6, "{pose:?}");
    // A path that never moves faces +x.
    let still = Path::from_csv("still.csv", "t,x,y\n0,1,1\n0.1,1,1\n0.2,1,1\n0.3,1,1\n").unwrap();
    assert_eq!(still.start_on_tangent([1.0, 1.0, 0.0]), [2.0, 2.0, 0.0]);
}

// ---- files ----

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

/// A CSV sampled at 10 Hz from a 2 m circle at 1.5 m/s: within 1 mm and 1 cm/s of the circle,
/// with every interpolant.
#[test]
fn a_ten_hertz_circle_file_stays_on_the_circle() {
    for (cols, kind, p_tol, v_tol, a_tol) in [
        ("t,x,y", SplineKind::CubicNotAKnot, 1e-3, 1e-2, 0.05),
        (
            "t,x,y,vx,vy",
            SplineKind::HermiteVelocitySpline,
            1e-5,
            1e-4,
            1e-3,
        ),
        (
            "t,x,y,vx,vy,ax,ay",
            SplineKind::QuinticHermite,
            1e-6,
            1e-5,
            1e-3,
        ),
    ] {
        let p = Path::from_csv("circle.csv", &circle_csv(cols)).unwrap();
        assert_eq!(p.spline_kind(), Some(kind));
        assert_eq!(p.name(), "circle.csv");
        assert_eq!(p.period_s(), None);
        assert_eq!(p.own_start_pose(), None);
        assert!((p.default_duration_s() - 15.0).abs() < 1e-12);
        let c = builtin("circle", "");
        let (mut ep, mut ev, mut ea) = (0.0f64, 0.0f64, 0.0f64);
        for i in 0..15_000 {
            let t = i as f64 * 1e-3;
            let (a, b) = (p.sample(t), c.sample(t));
            ep = ep.max((a.p[0] - b.p[0]).hypot(a.p[1] - b.p[1]));
            ev = ev.max((a.v[0] - b.v[0]).hypot(a.v[1] - b.v[1]));
            ea = ea.max((a.a[0] - b.a[0]).hypot(a.a[1] - b.a[1]));
        }
        assert!(
            ep < p_tol && ev < v_tol && ea < a_tol,
            "{cols}: {ep} m, {ev} m/s, {ea} m/s²"
        );
    }
}

/// The spline passes through the samples exactly, is C¹ and C² at the interior knots, and its
/// derivatives are those of its positions.
#[test]
fn splines_interpolate_and_are_c2() {
    // Uneven steps and a wiggly, non-polynomial path.
    let mut text = String::from("t,x,y\n");
    let mut ts = Vec::new();
    let mut t = 0.0f64;
    for i in 0..40 {
        ts.push(t);
        text += &format!(
            "{t},{},{}\n",
            (3.0 * t).sin() + 0.2 * t,
            (i % 3) as f64 * 0.002 - t * t
        );
        t += 0.03 + 0.05 * ((i * 7 % 5) as f64 / 4.0);
    }
    for cols in ["t,x,y", "t,x,y,vx,vy"] {
        let text = if cols == "t,x,y" {
            text.clone()
        } else {
            // Add velocities (made up, not the derivative of the positions).
            let mut out = String::from("t,x,y,vx,vy\n");
            for (i, line) in text.lines().skip(1).enumerate() {
                let t: f64 = line.split(',').next().unwrap().parse().unwrap();
                let jitter = 0.05 * (i as f64 * 0.7).cos();
                out += &format!(
                    "{line},{},{}\n",
                    3.0 * (3.0 * t).cos() + 0.2 + jitter,
                    -2.0 * t - jitter
                );
            }
            out
        };
        let p = Path::from_csv("w.csv", &text).unwrap();
        for (i, line) in text.lines().skip(1).enumerate() {
            let f: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
            let s = p.sample(f[0]);
            assert_eq!(s.p, [f[1], f[2]], "{cols} knot {i}");
            if cols != "t,x,y" {
                assert_eq!(s.v, [f[3], f[4]], "{cols} knot {i}");
            }
        }
        // One-sided second-order differences either side of each interior knot:
        // f′(t±) ≈ ±(3f(t) − 4f(t ∓ δ) + f(t ∓ 2δ))/(2δ), error O(δ²).
        let d = 1e-6;
        let one_sided = |f: &dyn Fn(f64) -> f64, t: f64, side: f64| {
            side * (3.0 * f(t) - 4.0 * f(t - side * d) + f(t - 2.0 * side * d)) / (2.0 * d)
        };
        for &tk in &ts[1..ts.len() - 1] {
            let k = p.sample(tk);
            for j in 0..2 {
                let pos = |t: f64| p.sample(t).p[j];
                let vel = |t: f64| p.sample(t).v[j];
                let (vl, vr) = (one_sided(&pos, tk, 1.0), one_sided(&pos, tk, -1.0));
                let tol_v = 1e-4 * (1.0 + k.v[j].abs());
                assert!(
                    (vl - k.v[j]).abs() < tol_v && (vr - k.v[j]).abs() < tol_v,
                    "{cols} C¹ at {tk}: {vl} {vr} {}",
                    k.v[j]
                );
                let (al, ar) = (one_sided(&vel, tk, 1.0), one_sided(&vel, tk, -1.0));
                let tol_a = 1e-4 * (1.0 + k.a[j].abs());
                assert!(
                    (al - k.a[j]).abs() < tol_a && (ar - k.a[j]).abs() < tol_a,
                    "{cols} C² at {tk}: {al} {ar} {}",
                    k.a[j]
                );
                // And the interpolant's own a, just either side.
                let (l, r) = (p.sample(tk - 1e-9).a[j], p.sample(tk + 1e-9).a[j]);
                assert!(
                    (l - k.a[j]).abs() < tol_a && (r - k.a[j]).abs() < tol_a,
                    "{cols} a at {tk}"
                );
            }
        }
        // v and a are the derivatives of p between knots.
        for i in 0..300 {
            let t = 0.01 + i as f64 * 0.0071;
            let (m, s, q) = (p.sample(t - 1e-6), p.sample(t), p.sample(t + 1e-6));
            for j in 0..2 {
                assert!(((q.p[j] - m.p[j]) / 2e-6 - s.v[j]).abs() < 1e-5 * (1.0 + s.v[j].abs()));
                assert!(((q.v[j] - m.v[j]) / 2e-6 - s.a[j]).abs() < 1e-4 * (1.0 + s.a[j].abs()));
            }
        }
    }
}

/// Not-a-knot reproduces a cubic exactly (a natural spline would not).
#[test]
fn the_spline_reproduces_a_cubic() {
    let f = |t: f64| [1.0 + 2.0 * t - 3.0 * t * t + 0.5 * t * t * t, -t * t * t];
    let df = |t: f64| [2.0 - 6.0 * t + 1.5 * t * t, -3.0 * t * t];
    let ddf = |t: f64| [-6.0 + 3.0 * t, -6.0 * t];
    let mut text = String::from("t,y,x\n");
    for i in 0..12 {
        let t = i as f64 * 0.09;
        let [x, y] = f(t);
        text += &format!("{t},{y},{x}\n");
    }
    let p = Path::from_csv("cubic.csv", &text).unwrap();
    for i in 0..=99 {
        let t = i as f64 * 0.01;
        let s = p.sample(t);
        for j in 0..2 {
            assert!((s.p[j] - f(t)[j]).abs() < 1e-12, "p at {t}");
            assert!((s.v[j] - df(t)[j]).abs() < 1e-10, "v at {t}");
            assert!(
                (s.a[j] - ddf(t)[j]).abs() < 1e-8,
                "a at {t}: {} vs {}",
                s.a[j],
                ddf(t)[j]
            );
        }
    }
}

#[test]
fn files_clamp_before_the_start_and_hold_after_the_end() {
    let p = Path::from_csv("c.csv", &circle_csv("t,x,y,vx,vy,ax,ay")).unwrap();
    let first = p.sample(0.0);
    assert_eq!(p.sample(-1.0), first);
    assert_eq!(p.sample(f64::NAN), first);
    assert_eq!(p.sample(f64::NEG_INFINITY), first);
    let last_t = p.default_duration_s();
    let last = p.sample(last_t);
    assert!(speed(&last) > 1.0);
    for t in [last_t + 1e-9, last_t + 5.0, f64::INFINITY] {
        let s = p.sample(t);
        assert_eq!(
            s,
            RefSample {
                p: last.p,
                v: [0.0; 2],
                a: [0.0; 2]
            }
        );
    }
    // The file's first t becomes t = 0.
    let shifted = Path::from_csv("s.csv", "t,x,y\n10,0,0\n10.1,1,0\n10.2,2,0\n10.3,3,0\n").unwrap();
    assert!((shifted.sample(0.1).p[0] - 1.0).abs() < 1e-12);
    assert_eq!(shifted.sample(10.1 - 10.0).p, [1.0, 0.0]);
    assert!((shifted.default_duration_s() - 0.3).abs() < 1e-12);
    assert!((shifted.sample(0.15).v[0] - 10.0).abs() < 1e-9);
}

/// source_text round trip: the same samples, bit for bit.
#[test]
fn source_text_round_trips_bit_for_bit() {
    for cols in ["t,x,y", "t,x,y,vx,vy", "t,x,y,vx,vy,ax,ay"] {
        let text = format!("# comment\n{}", circle_csv(cols));
        let p = Path::from_csv("a.csv", &text).unwrap();
        assert_eq!(p.source_text(), Some(text.as_str()));
        let q = Path::from_csv("a.csv", p.source_text().unwrap()).unwrap();
        for i in 0..2000 {
            let t = i as f64 * 0.00791;
            let (a, b) = (p.sample(t), q.sample(t));
            for k in 0..2 {
                assert_eq!(a.p[k].to_bits(), b.p[k].to_bits());
                assert_eq!(a.v[k].to_bits(), b.v[k].to_bits());
                assert_eq!(a.a[k].to_bits(), b.a[k].to_bits());
            }
        }
    }
}

/// to_csv parses back into a path whose samples at the knots are the original's, bit for bit.
#[test]
fn to_csv_parses_back_bit_for_bit_at_the_knots() {
    let mut paths = all_builtins();
    paths.push(Path::from_csv("c.csv", &circle_csv("t,x,y")).unwrap());
    for p in paths {
        let csv = p.to_csv(3.0, 50.0);
        assert!(csv.starts_with("t,x,y,vx,vy,ax,ay\n"));
        assert_eq!(csv.lines().count(), 1 + 151, "{}", p.name());
        let q = Path::from_csv("out.csv", &csv).unwrap();
        assert_eq!(q.spline_kind(), Some(SplineKind::QuinticHermite));
        for k in 0..=150 {
            let t = k as f64 / 50.0;
            let (a, b) = (p.sample(t), q.sample(t));
            for j in 0..2 {
                assert_eq!(a.p[j].to_bits(), b.p[j].to_bits(), "{} p at {t}", p.name());
                assert_eq!(a.v[j].to_bits(), b.v[j].to_bits(), "{} v at {t}", p.name());
                assert_eq!(a.a[j].to_bits(), b.a[j].to_bits(), "{} a at {t}", p.name());
            }
        }
    }
    let oval = builtin("oval", "");
    let csv = oval.to_csv(0.1, 10.0);
    assert_eq!(
        csv,
        format!(
            "t,x,y,vx,vy,ax,ay\n0.0,1.0,1.0,1.0,-0.0,-0.0,-1.0\n0.1,{:?},{:?},{:?},{:?},{:?},{:?}\n",
            1.0 + 0.1f64.sin(),
            0.1f64.cos(),
            0.1f64.cos(),
            -0.1f64.sin(),
            -0.1f64.sin(),
            -0.1f64.cos()
        )
    );
    for (d, r) in [
        (-1.0, 10.0),
        (1.0, 0.0),
        (1.0, -5.0),
        (f64::NAN, 10.0),
        (1.0, f64::INFINITY),
        (f64::INFINITY, 1.0),
    ] {
        assert_eq!(oval.to_csv(d, r), "t,x,y,vx,vy,ax,ay\n", "{d} {r}");
    }
    assert_eq!(oval.to_csv(0.0, 10.0).lines().count(), 2);
}

/// Each fixture under tests/fixtures/ fails with the message in its `.err` twin, and there is one
/// fixture for each error a file can cause.
#[test]
fn every_file_error_has_a_fixture_with_its_message() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures");
    let mut seen = std::collections::BTreeSet::new();
    let mut count = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("csv") {
            continue;
        }
        let name = path.file_name().unwrap().to_str().unwrap().to_string();
        let text = std::fs::read_to_string(&path).unwrap();
        let expected = std::fs::read_to_string(path.with_extension("err"))
            .unwrap_or_else(|_| panic!("{name} has no .err"));
        let err = Path::from_csv(&name, &text).unwrap_err();
        assert_eq!(err.to_string(), expected.trim_end(), "{name}");
        assert!(!err.to_string().contains('\n'), "{name}: not one line");
        assert!(
            name.starts_with(err.kind()),
            "{name} gives a {} error",
            err.kind()
        );
        // Through resolve too, with the reader returning the text.
        let via = Path::resolve(&name, None, &mut |_| Ok(text.clone())).unwrap_err();
        assert_eq!(via, err);
        seen.insert(err.kind());
        count += 1;
    }
    let kinds: std::collections::BTreeSet<&str> = PathError::FILE_KINDS.iter().copied().collect();
    assert_eq!(seen, kinds, "one fixture per file error kind");
    assert!(count >= kinds.len());
}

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
        Err("No such file or directory (os error 2)".into())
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
    assert!(Path::resolve("Oval", None, &mut |_| Err("x".into())).is_err());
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
    assert!(Path::resolve("circle", None, &mut |_| Err(String::new())).is_ok());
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

#[test]
fn circle_figure8_and_lanes_have_their_shapes() {
    let c = builtin(
        "circle",
        "[circle]\nradius_m = 1.5\nspeed_mps = 2\ncentre_m = [1, 2]\n",
    );
    for i in 0..100 {
        let s = c.sample(i as f64 * 0.1);
        assert!(((s.p[0] - 1.0).hypot(s.p[1] - 2.0) - 1.5).abs() < 1e-12);
        assert!((speed(&s) - 2.0).abs() < 1e-12);
        assert!((s.a[0].hypot(s.a[1]) - 4.0 / 1.5).abs() < 1e-12);
    }
    assert_eq!(c.sample(0.0).p, [2.5, 2.0]);
    // ccw: y increases at the start.
    assert!(c.sample(0.0).v[1] > 0.0);
    let f = builtin("figure8", "");
    let max_x = (0..1500)
        .map(|i| f.sample(i as f64 * 0.01).p[0])
        .fold(0.0, f64::max);
    let max_y = (0..1500)
        .map(|i| f.sample(i as f64 * 0.01).p[1])
        .fold(0.0, f64::max);
    assert!((max_x - 3.0).abs() < 1e-4 && (max_y - 1.5).abs() < 1e-4);
    // The lane change: a straight first, the offset, back, with C² joins.
    let l = builtin("lane_change", "");
    assert_eq!(
        l.sample(0.0),
        RefSample {
            p: [0.0, 0.0],
            v: [1.5, 0.0],
            a: [0.0, 0.0]
        }
    );
    assert_eq!(l.sample(2.0).p, [3.0, 0.0]);
    assert_eq!(l.sample(6.0).p[1], 1.0); // x = 9: on the other lane
    assert!((l.sample(4.0).p[1] - 0.5).abs() < 1e-12); // x = 6: midway through the first change
    assert!((l.sample(28.0 / 3.0).p[1] - 0.5).abs() < 1e-12); // x = 14: midway back
    assert_eq!(l.sample(12.0).p[1], 0.0); // x = 18: the next period's first straight
    for x_join in [4.0, 8.0, 12.0, 16.0] {
        let t = x_join / 1.5;
        let (a, b) = (l.sample(t - 1e-7), l.sample(t + 1e-7));
        assert!(
            (a.p[1] - b.p[1]).abs() < 1e-9
                && (a.v[1] - b.v[1]).abs() < 1e-6
                && (a.a[1] - b.a[1]).abs() < 1e-5
        );
    }
    let ys: Vec<f64> = (0..3000).map(|i| l.sample(i as f64 * 0.01).p[1]).collect();
    assert!(ys.iter().all(|&y| (-1e-12..=1.0 + 1e-12).contains(&y)));
    let w = builtin("sine_lane", "");
    let amp = (0..3000)
        .map(|i| w.sample(i as f64 * 0.01).p[1].abs())
        .fold(0.0, f64::max);
    assert!((amp - 0.5).abs() < 1e-4);
    assert!((w.sample(2.0).p[1] - 0.5 * (TAU * 3.0 / 6.0).sin()).abs() < 1e-15);
}

/// The rounded rectangle: its bounding box, constant speed, and curvature without steps.
#[test]
fn the_rounded_rectangle_is_smooth_and_fits_its_box() {
    for (params, w, h, r) in [
        ("", 6.0, 4.0, 1.0),
        (
            "[rounded_rect]\nwidth_m = 3\nheight_m = 5\ncorner_radius_m = 1.4\nspeed_mps = 1\n",
            3.0,
            5.0,
            1.4,
        ),
    ] {
        let p = builtin("rounded_rect", params);
        let period = p.period_s().unwrap();
        let v = if params.is_empty() { 1.5 } else { 1.0 };
        let n = 20_000;
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        let (mut kmax, mut prev_k, mut max_step) = (0.0f64, 0.0f64, 0.0f64);
        for i in 0..=n {
            let s = p.sample(i as f64 * period / n as f64);
            for j in 0..2 {
                lo[j] = lo[j].min(s.p[j]);
                hi[j] = hi[j].max(s.p[j]);
            }
            assert!((speed(&s) - v).abs() < 1e-12);
            // Signed curvature ≥ 0 (ccw) and without steps.
            let k = (s.v[0] * s.a[1] - s.v[1] * s.a[0]) / (v * v * v);
            assert!(k >= -1e-12);
            kmax = kmax.max(k);
            if i > 0 {
                max_step = max_step.max((k - prev_k).abs());
            }
            prev_k = k;
        }
        assert!((kmax - 1.875 / r).abs() < 1e-3, "{kmax}");
        // The curvature's slope is at most 5.77/(R·L_c) per metre (S″ ≤ 5.77): steps of ds.
        let ds = v * period / n as f64;
        assert!(
            max_step < 6.0 / (r * r * FRAC_PI_2_) * ds * 1.01,
            "{max_step}"
        );
        assert!(
            (lo[0] + w / 2.0).abs() < 1e-6 && (hi[0] - w / 2.0).abs() < 1e-6,
            "{lo:?} {hi:?}"
        );
        assert!(
            (lo[1] + h / 2.0).abs() < 1e-6 && (hi[1] - h / 2.0).abs() < 1e-6,
            "{lo:?} {hi:?}"
        );
        // Starts at the middle of the bottom side heading +x; closes.
        let s0 = p.sample(0.0);
        assert_eq!(s0.p, [0.0, -h / 2.0]);
        assert_eq!(s0.v, [v, 0.0]);
        let s1 = p.sample(period);
        assert!((s1.p[0] - s0.p[0]).abs() < 1e-9 && (s1.p[1] - s0.p[1]).abs() < 1e-9);
        // Positions are continuous at every join (dense around them).
        for i in 0..200_000 {
            let t = i as f64 * period / 200_000.0;
            let (a, b) = (p.sample(t), p.sample(t + period / 200_000.0));
            assert!((a.p[0] - b.p[0]).hypot(a.p[1] - b.p[1]) < 1.01 * v * period / 200_000.0);
        }
    }
}

const FRAC_PI_2_: f64 = std::f64::consts::FRAC_PI_2;

// ---- random ----

#[test]
fn random_paths_are_reproducible_bounded_and_varied() {
    let sample_bits = |p: &Path| -> Vec<u64> {
        (0..200)
            .flat_map(|i| {
                let s = p.sample(i as f64 * 0.1);
                [s.p[0], s.p[1], s.v[0], s.v[1], s.a[0], s.a[1]].map(f64::to_bits)
            })
            .collect()
    };
    let a = builtin("random", "[random]\nseed = 5\n");
    let b = builtin("random", "[random]\nseed = 5\n");
    assert_eq!(sample_bits(&a), sample_bits(&b));
    assert_eq!(a.period_s(), b.period_s());
    // The default seed is 1.
    assert_eq!(
        sample_bits(&builtin("random", "")),
        sample_bits(&builtin("random", "[random]\nseed = 1\n"))
    );
    let mut shapes: Vec<Vec<[f64; 2]>> = Vec::new();
    for seed in 0..50 {
        let p = builtin("random", &format!("[random]\nseed = {seed}\n"));
        let period = p.period_s().unwrap();
        let n = 10_000;
        let (mut smin, mut smax, mut kmax, mut r2) = (f64::INFINITY, 0.0f64, 0.0f64, 0.0);
        let mut shape = Vec::new();
        for i in 0..n {
            let s = p.sample(i as f64 * period / n as f64);
            let sp = speed(&s);
            smin = smin.min(sp);
            smax = smax.max(sp);
            kmax = kmax.max((s.v[0] * s.a[1] - s.v[1] * s.a[0]).abs() / (sp * sp * sp));
            r2 += s.p[0] * s.p[0] + s.p[1] * s.p[1];
            if i % 500 == 0 {
                shape.push(s.p);
            }
        }
        assert!(
            smin >= 1.2 && smax <= 2.5,
            "seed {seed}: speed in [{smin}, {smax}]"
        );
        assert!(kmax <= 1.0, "seed {seed}: curvature {kmax}");
        assert!(
            ((r2 / n as f64).sqrt() - 4.0).abs() < 1e-3,
            "seed {seed}: size"
        );
        // Closed.
        let (s0, s1) = (p.sample(0.0), p.sample(period));
        assert!((s0.p[0] - s1.p[0]).abs() < 1e-9 && (s0.v[1] - s1.v[1]).abs() < 1e-9);
        shapes.push(shape);
    }
    // Different seeds, visibly different shapes: neighbouring seeds differ by more than 0.5 m
    // somewhere and no two are the same; the roundness (min/max distance from the centre)
    // varies from near-circles to flat ones.
    let dist = |a: &[[f64; 2]], b: &[[f64; 2]]| {
        a.iter()
            .zip(b)
            .map(|(a, b)| (a[0] - b[0]).hypot(a[1] - b[1]))
            .fold(0.0, f64::max)
    };
    for i in 0..shapes.len() {
        if i + 1 < shapes.len() {
            let d = dist(&shapes[i], &shapes[i + 1]);
            assert!(d > 0.5, "seeds {i} and {} look alike ({d} m)", i + 1);
        }
        for j in i + 1..shapes.len() {
            assert!(
                dist(&shapes[i], &shapes[j]) > 0.05,
                "seeds {i} and {j} are the same"
            );
        }
    }
    let roundness: Vec<f64> = shapes
        .iter()
        .map(|s| {
            let r: Vec<f64> = s.iter().map(|p| p[0].hypot(p[1])).collect();
            r.iter().copied().fold(f64::INFINITY, f64::min) / r.iter().copied().fold(0.0, f64::max)
        })
        .collect();
    let lo = roundness.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = roundness.iter().copied().fold(0.0, f64::max);
    assert!(lo < 0.6 && hi > 0.8, "roundness only in [{lo}, {hi}]");
}

/// The bits of one random path, pinned: a change to the PRNG, the draw, the fit or the trig
/// shows here (every machine must give these).
#[test]
fn random_bits_are_pinned() {
    let p = builtin("random", "[random]\nseed = 42\n");
    let s = p.sample(1.25);
    let got = [
        p.period_s().unwrap(),
        s.p[0],
        s.p[1],
        s.v[0],
        s.v[1],
        s.a[0],
        s.a[1],
    ]
    .map(f64::to_bits);
    assert_eq!(got, PINNED_SEED_42, "{:?}", got.map(f64::from_bits));
}

const PINNED_SEED_42: [u64; 7] = [
    4624118890856468229,
    13822088351193788810,
    4615927221595525289,
    13834766003866734029,
    13826649918520065390,
    4601701190748982143,
    13826953187318465343,
];

// ---- robustness ----

/// Arbitrary text is Ok or Err, never a panic: random bytes, and valid files mutated.
#[test]
fn arbitrary_text_never_panics() {
    let mut rng = SplitMix64::new(99);
    let alphabet = b"0123456789.,-+eE \t\r\n#txyvaNnIif";
    let base = [
        circle_csv("t,x,y"),
        circle_csv("t,x,y,vx,vy"),
        circle_csv("t,x,y,vx,vy,ax,ay"),
    ];
    let mut ok = 0;
    for i in 0..3000 {
        let text: String = if i % 3 == 0 {
            let n = (rng.next_u64() % 200) as usize;
            let bytes: Vec<u8> = (0..n).map(|_| (rng.next_u64() & 0xff) as u8).collect();
            String::from_utf8_lossy(&bytes).into_owned()
        } else {
            let mut b = base[i % 3].clone().into_bytes();
            b.truncate(200 + (rng.next_u64() % 2000) as usize);
            // Mostly at a line's end (a cut line is just a field-count error).
            if !rng.next_u64().is_multiple_of(4) {
                while b.last().is_some_and(|&c| c != b'\n') {
                    b.pop();
                }
            }
            for _ in 0..1 + rng.next_u64() % 4 {
                let at = (rng.next_u64() as usize) % (b.len() + 1);
                let c = alphabet[(rng.next_u64() as usize) % alphabet.len()];
                match rng.next_u64() % 3 {
                    0 => b.insert(at, c),
                    1 if at < b.len() => b[at] = c,
                    _ if at < b.len() => {
                        b.remove(at);
                    }
                    _ => {}
                }
            }
            String::from_utf8_lossy(&b).into_owned()
        };
        if let Ok(p) = Path::from_csv("fuzz.csv", &text) {
            ok += 1;
            for t in [-1.0, 0.0, 0.05, 0.33, 1.0, 1e9, f64::NAN] {
                let _ = p.sample(t);
            }
            let _ = p.start_on_tangent([0.0; 3]);
            let _ = p.stops(0.5);
        }
    }
    assert!(
        ok > 100,
        "the mutations should leave many files valid ({ok})"
    );
}

/// Random parameter tables: Ok or Err, never a panic, and a path that samples.
#[test]
fn arbitrary_parameters_never_panic() {
    let mut rng = SplitMix64::new(5);
    let values = [
        "0", "-1", "1e-300", "1e300", "nan", "inf", "-inf", "2", "0.5", "true", "\"s\"", "[1, 2]",
        "[]", "9999", "1e4",
    ];
    let keys: &[&str] = &[
        "radius_m",
        "speed_mps",
        "centre_m",
        "clockwise",
        "size_m",
        "period_s",
        "offset_m",
        "change_length_m",
        "straight_length_m",
        "amplitude_m",
        "wavelength_m",
        "width_m",
        "height_m",
        "corner_radius_m",
        "seed",
        "speed_min_mps",
        "speed_max_mps",
        "max_curvature_per_m",
    ];
    let names: Vec<&str> = Path::builtin_names().filter(|n| *n != "random").collect();
    for i in 0..600 {
        let name = names[i % names.len()];
        let mut body = format!("[{name}]\n");
        for _ in 0..rng.next_u64() % 3 {
            let k = keys[(rng.next_u64() as usize) % keys.len()];
            let v = values[(rng.next_u64() as usize) % values.len()];
            if !body.contains(&format!("\n{k} =")) {
                body += &format!("{k} = {v}\n");
            }
        }
        if let Ok(p) = try_builtin(name, &body) {
            for t in [-5.0, 0.0, 0.7, 123.0, 1e12] {
                let _ = p.sample(t);
            }
            let _ = p.start_on_tangent([0.0; 3]);
            let _ = p.to_csv(0.5, 10.0);
        }
    }
}

// ---- no allocation in sample ----

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

struct CountingAlloc;

// SAFETY: forwards to the system allocator; only counts, on the calling thread.
unsafe impl std::alloc::GlobalAlloc for CountingAlloc {
    unsafe fn alloc(&self, layout: std::alloc::Layout) -> *mut u8 {
        let _ = COUNTING.try_with(|c| {
            if c.get() {
                let _ = ALLOCATIONS.try_with(|a| a.set(a.get() + 1));
            }
        });
        // SAFETY: the caller's contract, passed on.
        unsafe { std::alloc::System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: std::alloc::Layout) {
        // SAFETY: the caller's contract, passed on.
        unsafe { std::alloc::System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static ALLOC: CountingAlloc = CountingAlloc;

#[test]
fn sample_does_not_allocate() {
    let mut paths = all_builtins();
    for cols in ["t,x,y", "t,x,y,vx,vy", "t,x,y,vx,vy,ax,ay"] {
        paths.push(Path::from_csv("c.csv", &circle_csv(cols)).unwrap());
    }
    let mut sink = 0.0;
    COUNTING.with(|c| c.set(true));
    for p in &paths {
        for i in 0..2000 {
            let s = p.sample(i as f64 * 0.0123 - 1.0);
            sink += s.p[0] + s.v[1] + s.a[0];
        }
    }
    COUNTING.with(|c| c.set(false));
    assert!(sink.is_finite());
    assert_eq!(ALLOCATIONS.with(Cell::get), 0);
    // The counter works.
    COUNTING.with(|c| c.set(true));
    let v = std::hint::black_box(vec![1u8; 10]);
    COUNTING.with(|c| c.set(false));
    drop(v);
    assert_eq!(ALLOCATIONS.with(Cell::get), 1);
}
