//! Random paths: reproducible, bounded, varied, and their bits pinned.

use super::*;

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
