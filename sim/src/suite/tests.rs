use super::*;

fn measures(mean_mm: f64, max_mm: f64, peak_m: f64, rec_s: Option<f64>) -> Measures {
    Measures {
        steady_mean_m: Some(mean_mm / 1e3),
        steady_max_m: Some(max_mm / 1e3),
        settling_s: Some(1.0),
        torque_peak_nm: Some(10.0),
        compute_p99_us: Some(1.0),
        gap_peak_m: Some(peak_m),
        gap_recovery_s: rec_s,
    }
}

/// The target rule: 5/20 mm without a limit, 10/30 mm with one; the gap's 0.2 m and 3 s;
/// bounds inclusive; a missing measure misses; infeasible paths are not judged.
#[test]
fn suite_targets_depend_on_the_limit_and_only_feasible_paths_are_judged() {
    let ok = measures(4.0, 19.0, 0.1, Some(2.0));
    assert_eq!(judge(None, true, &ok), Judgement::Pass);
    assert_eq!(judge(Some(20.0), true, &ok), Judgement::Pass);
    let edge = measures(5.0, 20.0, 0.2, Some(3.0));
    assert_eq!(judge(None, true, &edge), Judgement::Pass);
    // 8 mm mean, 25 mm max: a miss without a limit, a pass at 20 and at 50 N·m.
    let mid = measures(8.0, 25.0, 0.1, Some(1.0));
    let Judgement::Miss(m) = judge(None, true, &mid) else {
        panic!("8 mm passed without a limit")
    };
    assert_eq!(m.len(), 2, "{m:?}");
    assert!(m[0].contains("steady mean 8.0 mm > 5.0 mm"), "{m:?}");
    assert_eq!(judge(Some(20.0), true, &mid), Judgement::Pass);
    assert_eq!(judge(Some(50.0), true, &mid), Judgement::Pass);
    assert!(matches!(
        judge(Some(20.0), true, &measures(11.0, 25.0, 0.1, Some(1.0))),
        Judgement::Miss(_)
    ));
    assert!(matches!(
        judge(Some(20.0), true, &measures(9.0, 31.0, 0.1, Some(1.0))),
        Judgement::Miss(_)
    ));
    // The gap.
    let Judgement::Miss(m) = judge(None, true, &measures(1.0, 2.0, 0.25, Some(3.5))) else {
        panic!("a bad gap passed")
    };
    assert_eq!(m.len(), 2, "{m:?}");
    let Judgement::Miss(m) = judge(None, true, &measures(1.0, 2.0, 0.1, None)) else {
        panic!("no recovery passed")
    };
    assert!(m[0].contains("recovery"), "{m:?}");
    // A diverged clean run misses; infeasible is never judged.
    let diverged = Measures {
        steady_mean_m: None,
        steady_max_m: None,
        ..ok
    };
    assert!(matches!(
        judge(None, true, &diverged),
        Judgement::Miss(m) if m.len() == 2
    ));
    assert_eq!(judge(None, false, &diverged), Judgement::NotJudged);
    assert_eq!(judge(Some(20.0), false, &mid), Judgement::NotJudged);
}

/// 1 kHz synthetic error: 5 mm until the gap (10–10.1 s), then a bump to 80 mm that decays,
/// dips under 10 mm for 0.5 s, comes back over it, and settles at 11.4 s.
fn series(end_s: f64, tail_mm: f64) -> Vec<(f64, f64)> {
    (0..(end_s * 1000.0) as usize)
        .map(|k| {
            let t = k as f64 / 1000.0;
            let e = if t < 10.0 {
                0.005
            } else if t < 10.3 {
                0.005 + 0.075 * (t - 10.0) / 0.3
            } else if t < 10.6 {
                0.08 - 0.07 * (t - 10.3) / 0.3
            } else if t < 10.8 {
                0.009
            } else if t < 11.4 {
                0.015
            } else {
                tail_mm / 1e3
            };
            (t, e)
        })
        .collect()
}

#[test]
fn suite_gap_recovery_needs_the_error_to_stay_within_10_mm() {
    let (peak, rec) = gap_figures(series(20.0, 4.0), 10.0, 10.1);
    assert!((peak.unwrap() - 0.08).abs() < 1e-3, "{peak:?}");
    // The dip at 10.6–10.8 s does not count: back for good at 11.4 s, 1.3 s after the end.
    assert!((rec.unwrap() - 1.3).abs() < 1e-9, "{rec:?}");
    // Never back: None.
    assert_eq!(gap_figures(series(20.0, 12.0), 10.0, 10.1).1, None);
    // Back within but the run ends before the hold: back all the same.
    let (_, rec) = gap_figures(series(11.8, 4.0), 10.0, 10.1);
    assert!((rec.unwrap() - 1.3).abs() < 1e-9, "{rec:?}");
    // Within at the gap's end and staying so: 0; the error before the gap is not the peak.
    let flat: Vec<(f64, f64)> = (0..3000)
        .map(|k| (k as f64 / 1000.0, if k < 500 { 0.5 } else { 0.002 }))
        .collect();
    assert_eq!(
        gap_figures(flat.clone(), 1.0, 1.1),
        (Some(0.002), Some(0.0))
    );
    // Nothing after the gap: no figures.
    assert_eq!(gap_figures(flat, 5.0, 5.1), (None, None));
}

#[test]
fn suite_limits_parse_and_bad_ones_are_named() {
    assert_eq!(
        parse_limits("none,50,20").unwrap(),
        vec![None, Some(50.0), Some(20.0)]
    );
    assert_eq!(parse_limits("12.5").unwrap(), vec![Some(12.5)]);
    for (bad, names) in [
        ("abc", "`abc`"),
        ("0", "`0`"),
        ("-5", "`-5`"),
        ("nan", "`nan`"),
        ("", "``"),
        ("none,none", "twice"),
    ] {
        let e = parse_limits(bad).unwrap_err().to_string();
        assert!(e.contains(names), "{bad}: {e}");
    }
    assert_eq!(limit_name(Some(20.0)), "20");
    assert_eq!(limit_name(None), "none");
}

#[test]
fn suite_table_has_unique_ids_and_enough_paths() {
    assert!(PATHS.len() >= 13);
    let mut ids: Vec<&str> = PATHS.iter().map(|p| p.id).collect();
    ids.sort_unstable();
    ids.dedup();
    assert_eq!(ids.len(), PATHS.len());
    assert_eq!(Plan::quick(vec!["slip".into()], vec![None]).paths.len(), 4);
    // Every entry loads, and the gap is inside its run.
    let plan = Plan::full(vec!["slip".into()], vec![None, Some(20.0)]);
    for c in plan.cases() {
        let cfg = c.config(&Base::default()).unwrap();
        assert_eq!(cfg.scenario.start_offset, START_OFFSET);
        assert_eq!(cfg.robot.torque_limit_nm, c.limit_nm);
    }
    assert_eq!(p99_us(&[]), None);
    let ns: Vec<u32> = (1..=1000).collect();
    assert_eq!(p99_us(&ns), Some(0.99));
}
