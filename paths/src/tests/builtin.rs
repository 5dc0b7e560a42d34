//! The built-ins: the registry, derivatives, the paper's curves bit for bit, stops, periods,
//! start poses and the shapes of the parameterised ones.

use std::f64::consts::{PI, TAU};

use super::*;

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

/// The configuration reference lists what each built-in reads: every declared key once, in
/// the order read, with its default; the paper's paths read none.
#[test]
fn documented_params_are_every_declared_key_with_its_default() {
    let docs = Path::documented_params();
    assert_eq!(
        docs.iter().map(|(n, _)| *n).collect::<Vec<_>>(),
        Path::builtin_names().collect::<Vec<_>>()
    );
    for (name, keys) in &docs {
        let declared = BUILTINS.iter().find(|b| b.name == *name).unwrap().keys;
        let read: Vec<&str> = keys.iter().map(|k| k.key.as_str()).collect();
        let mut sorted = read.clone();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(sorted.len(), read.len(), "{name}: a key read twice");
        let mut want = declared.to_vec();
        want.sort_unstable();
        assert_eq!(sorted, want, "{name}: read keys against declared keys");
    }
    let circle = &docs.iter().find(|(n, _)| *n == "circle").unwrap().1;
    assert_eq!(circle[0].key, "radius_m");
    assert_eq!(circle[0].default, "2.0");
    assert_eq!(circle[0].rule, "a number in (0, 10000]");
    assert!(docs
        .iter()
        .find(|(n, _)| *n == "oval")
        .unwrap()
        .1
        .is_empty());
}
