//! Files: interpolation, clamping, round trips, and the fixtures of every file error.

use super::*;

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
                // (the function, its derivative at tk, which continuity it checks)
                type Derivative<'a> = (&'a dyn Fn(f64) -> f64, f64, &'a str);
                let derivatives: [Derivative; 2] = [(&pos, k.v[j], "C¹"), (&vel, k.a[j], "C²")];
                for (f, want, what) in derivatives {
                    let (l, r) = (one_sided(f, tk, 1.0), one_sided(f, tk, -1.0));
                    let tol = 1e-4 * (1.0 + want.abs());
                    assert!(
                        (l - want).abs() < tol && (r - want).abs() < tol,
                        "{cols} {what} at {tk}: {l} {r} {want}"
                    );
                }
                let tol_a = 1e-4 * (1.0 + k.a[j].abs());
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
