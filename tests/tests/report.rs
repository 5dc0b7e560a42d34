//! Closed-loop behaviour of the in-process simulator, configuration fixtures, and the
//! reproduction report (issue 2's tests).

use anyhow::{ensure, Context, Result};
use msgs::config::{Config, ControllerKind, ScenarioKind};
use sim::metrics::Metrics;
use sim::ConfigSource;
use stack_tests::config;
use stack_tests::mcap_support::{supervisor_bin, target_dir};
use stack_tests::sim_support::simulate;
use std::path::{Path, PathBuf};
use std::process::Command;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn metrics(cfg: &Config) -> Result<Metrics> {
    let rows = simulate(cfg)?;
    Ok(Metrics::compute(&rows, cfg.rates.plant_dt(), &cfg.metrics))
}

/// SPEC §4: without slip and disturbance, `lookahead` DOB on the oval converges: M's steady
/// mean error is below 1 mm (the +20 % plant uncertainty is kept).
#[test]
fn dob_lookahead_converges_on_the_oval_without_slip() -> Result<()> {
    let cfg = config(&[
        ("plant.slip_scale", "0"),
        ("plant.disturbance_scale", "0"),
        ("controller.outer_mode", "lookahead"),
    ]);
    let m = metrics(&cfg)?;
    ensure!(
        m.error.steady_mean_m < 1e-3,
        "steady mean error {} m is not below 1 mm",
        m.error.steady_mean_m
    );
    ensure!(
        m.error.steady_max_m < 1e-3,
        "steady max {} m",
        m.error.steady_max_m
    );
    Ok(())
}

/// Under all of SPEC §2 every paper case finishes, stays finite and bounded: the error never
/// exceeds the initial one by more than 0.15 m, and the steady-state error stays below 0.6 m
/// (measured: the oval DOB transient goes 0.106 m past its initial error, because the position
/// observer is fed the wheel speeds achieved and no longer pushes the slow (C1 = 2) velocity
/// loop; 0.17–0.42 m steady max; the bounds are loose on purpose, they are not results).
#[test]
fn every_paper_case_stays_bounded_under_full_conditions() -> Result<()> {
    for sc in ["oval", "heart"] {
        for k in ["dob", "smc"] {
            // The paper's cases: its outer mode (the report's `PAPER_BASE`).
            let cfg = config(&[
                ("scenario.name", sc),
                ("controller.kind", k),
                ("controller.outer_mode", "lookahead"),
            ]);
            let rows = sim::simulate(&cfg).map_err(|e| anyhow::anyhow!("{sc}/{k}: {e}"))?;
            ensure!(rows.len() as u64 == cfg.ticks(), "{sc}/{k}: short run");
            ensure!(
                rows.iter()
                    .all(|r| r.fields().iter().all(|v| v.is_finite())),
                "{sc}/{k}: non-finite sample"
            );
            let m = Metrics::compute(&rows, cfg.rates.plant_dt(), &cfg.metrics);
            let e0 = rows[0].error_m();
            ensure!(
                m.error.max_m <= e0 + 0.15,
                "{sc}/{k}: max error {} m vs initial {e0} m",
                m.error.max_m
            );
            ensure!(
                m.error.steady_max_m < 0.6,
                "{sc}/{k}: steady max error {} m",
                m.error.steady_max_m
            );
        }
    }
    Ok(())
}

/// Two runs of the same configuration are equal bit for bit (heart, SMC: the most switching).
#[test]
fn simulation_is_deterministic() -> Result<()> {
    let cfg = config(&[("scenario.name", "heart"), ("controller.kind", "smc")]);
    let (a, b) = (simulate(&cfg)?, simulate(&cfg)?);
    ensure!(a.len() == b.len(), "lengths differ");
    for (i, (x, y)) in a.iter().zip(&b).enumerate() {
        let same = x
            .fields()
            .iter()
            .zip(y.fields().iter())
            .all(|(p, q)| p.to_bits() == q.to_bits());
        ensure!(same, "rows {i} differ: {x:?} vs {y:?}");
    }
    Ok(())
}

/// A diverging configuration is an outcome of the report, with its time, not a panic.
#[test]
fn a_diverged_run_is_a_result() {
    // The SMC baseline with a slow inner loop (c_v = C1 = 2) on the heart: diverges (REPRODUCTION
    // §3 reports it).
    let cfg = config(&[
        ("scenario.name", "heart"),
        ("controller.kind", "smc"),
        ("controller.smc.c_v", "2"),
        ("controller.outer_mode", "lookahead"),
    ]);
    let job = report::Job {
        id: "test/smc-slow-inner".into(),
        label: "SMC, c_v = 2".into(),
        group: report::Group::Extra,
        cfg,
        capture: false,
    };
    let o = report::execute(&job);
    assert!(
        !o.ok(),
        "the slow-inner SMC was expected to diverge on the heart"
    );
    assert!(o
        .diverged
        .as_deref()
        .unwrap_or("")
        .contains("diverged at t ="));
    assert!(o.diverged_t.is_some_and(|t| t > 0.0 && t < 80.0));
}

/// The shipped example files load and are the scenarios they say.
#[test]
fn example_configs_load() -> Result<()> {
    for (file, sc) in [("oval", ScenarioKind::Oval), ("heart", ScenarioKind::Heart)] {
        let p = repo().join("config").join(format!("{file}.toml"));
        let c = ConfigSource {
            file: Some(&p),
            ..Default::default()
        }
        .load()
        .with_context(|| p.display().to_string())?;
        ensure!(
            c.scenario.paper() == Some(sc),
            "{file}: scenario {:?}",
            c.scenario.path
        );
        ensure!(
            c.controller.kind == ControllerKind::Dob,
            "{file}: controller"
        );
    }
    Ok(())
}

/// Every `tests/config/*_invalid.toml` with its `# expect:` substring.
fn invalid_fixtures() -> Vec<(PathBuf, String)> {
    let dir = repo().join("tests/config");
    let mut out: Vec<(PathBuf, String)> = std::fs::read_dir(&dir)
        .expect("tests/config exists")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.ends_with("_invalid.toml"))
        })
        .map(|p| {
            let text = std::fs::read_to_string(&p).expect("readable fixture");
            let expect = text
                .lines()
                .find_map(|l| l.strip_prefix("# expect: "))
                .unwrap_or_else(|| panic!("{} has no `# expect:` line", p.display()))
                .to_string();
            (p, expect)
        })
        .collect();
    out.sort();
    out
}

/// Each broken file fails to load with its expected message, naming the file.
#[test]
fn invalid_configs_fail_with_the_expected_message() {
    let fixtures = invalid_fixtures();
    assert!(fixtures.len() >= 7, "expected at least 7 fixtures");
    for (p, expect) in fixtures {
        let e = ConfigSource {
            file: Some(&p),
            ..Default::default()
        }
        .load()
        .expect_err(&format!("{} must not load", p.display()));
        let line = e.to_string();
        assert!(
            line.contains(&expect),
            "{}: `{line}` lacks `{expect}`",
            p.display()
        );
        assert!(line.starts_with(&p.display().to_string()), "{line}");
        assert!(!line.contains('\n'), "not one line: {line}");
    }
}

/// The binary: exit code 2 and one stderr line naming the file and the key.
#[test]
fn sim_rejects_invalid_configs_with_exit_code_2() -> Result<()> {
    let bin = supervisor_bin();
    for (p, expect) in invalid_fixtures() {
        let out = Command::new(&bin)
            .arg("sim")
            .arg("--config")
            .arg(&p)
            .output()?;
        let stderr = String::from_utf8_lossy(&out.stderr);
        ensure!(
            out.status.code() == Some(2),
            "{}: exit {:?}, stderr {stderr}",
            p.display(),
            out.status.code()
        );
        ensure!(
            stderr.trim_end().lines().count() == 1,
            "not one line: {stderr}"
        );
        let key = expect.split(':').next().unwrap_or_default();
        ensure!(
            stderr.contains(&p.display().to_string()) && stderr.contains(key),
            "{stderr} does not name {} and {key}",
            p.display()
        );
        ensure!(out.stdout.is_empty(), "printed results for a bad config");
    }
    Ok(())
}

/// `supervisor report --quick` writes the markdown and non-empty PNGs.
#[test]
fn report_quick_smoke() -> Result<()> {
    let dir = target_dir().join("report-tests/quick");
    let _ = std::fs::remove_dir_all(&dir);
    let out = Command::new(supervisor_bin())
        .args(["report", "--quick", "--out"])
        .arg(&dir)
        .output()?;
    ensure!(
        out.status.success(),
        "report failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let md = std::fs::read_to_string(dir.join("REPRODUCTION.md"))?;
    ensure!(md.contains("Table 1"), "no Table 1");
    ensure!(md.contains("supervisor report"), "no regenerating command");
    let mut pngs = 0;
    for e in std::fs::read_dir(dir.join("figures"))? {
        let p = e?.path();
        let bytes = std::fs::read(&p)?;
        ensure!(bytes.len() > 10_000, "{} is too small", p.display());
        ensure!(
            bytes.starts_with(b"\x89PNG"),
            "{} is not a PNG",
            p.display()
        );
        pngs += 1;
    }
    ensure!(pngs >= 8, "only {pngs} figures");
    // Every figure the markdown links exists.
    for link in md.split("](figures/").skip(1) {
        let name = link.split(')').next().unwrap_or_default();
        ensure!(dir.join("figures").join(name).exists(), "missing {name}");
    }
    Ok(())
}

/// A bad base configuration is a usage error for `report` too.
#[test]
fn report_rejects_a_bad_config() -> Result<()> {
    let out = Command::new(supervisor_bin())
        .args(["report", "--quick", "--set", "rates.outer_hz=300", "--out"])
        .arg(target_dir().join("report-tests/bad"))
        .output()?;
    ensure!(out.status.code() == Some(2), "exit {:?}", out.status.code());
    Ok(())
}

/// `supervisor sim --stall`: a malformed stall, or one after the run's end, is a usage error
/// (exit 2, one line naming it); a valid one runs and is named in the JSON summary.
#[test]
fn sim_stall_is_checked_and_reported() -> Result<()> {
    let bin = supervisor_bin();
    for (bad, names) in [
        ("plant:250@1", "plant"),
        ("inner_loop:250@x", "`x`"),
        ("inner_loop:250@30", "after the run's end"),
    ] {
        let out = Command::new(&bin).args(["sim", "--stall", bad]).output()?;
        let stderr = String::from_utf8_lossy(&out.stderr);
        ensure!(
            out.status.code() == Some(2),
            "{bad}: exit {:?}",
            out.status.code()
        );
        ensure!(stderr.contains(names), "{bad}: {stderr}");
        ensure!(
            stderr
                .trim_end()
                .lines()
                .filter(|l| !l.trim().is_empty())
                .count()
                <= 3,
            "{bad}: {stderr}"
        );
        ensure!(out.stdout.is_empty(), "printed results for a bad stall");
    }
    let out = Command::new(&bin)
        .args([
            "sim",
            "--json",
            "--duration",
            "4",
            "--stall",
            "inner_loop:250@1,1.4",
        ])
        .output()?;
    ensure!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let j: serde_json::Value = serde_json::from_slice(&out.stdout)?;
    let st = j["emulated_stalls"].as_array().expect("emulated_stalls");
    ensure!(
        st.len() == 2 && st[1]["at_s"] == 1.4 && st[0]["process"] == "inner_loop",
        "{j}"
    );
    Ok(())
}
