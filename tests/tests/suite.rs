//! `supervisor suite` as a user runs it: the real binary, `--quick`, its table, its files, and
//! its exit codes (0 when the judged law meets every target on the feasible paths, 2 for bad
//! usage). Outcomes only, never times (STYLE §7).

use anyhow::{ensure, Context, Result};
use sim::suite::{limit_name, QUICK_LIMITS, QUICK_PATHS};
use stack_tests::mcap_support::{supervisor_bin, target_dir};
use std::path::PathBuf;
use std::process::Command;

fn scratch(name: &str) -> PathBuf {
    let d = target_dir().join("suite-tests").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("create scratch dir");
    d
}

fn non_empty(p: &std::path::Path) -> Result<()> {
    let len = std::fs::metadata(p)
        .with_context(|| format!("{} is missing", p.display()))?
        .len();
    ensure!(len > 0, "{} is empty", p.display());
    Ok(())
}

/// `suite --quick` passes with the default law, prints one row per path × limit, and writes
/// suite.md, suite.json and one non-empty PNG per limit and path.
#[test]
fn quick_suite_passes_and_writes_its_table_and_figures() -> Result<()> {
    let dir = scratch("quick");
    let out = Command::new(supervisor_bin())
        .args(["suite", "--quick", "--out"])
        .arg(&dir)
        .output()?;
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    ensure!(
        out.status.code() == Some(0),
        "exit {:?}\n{stdout}\n{stderr}",
        out.status.code()
    );
    let rows: Vec<Vec<&str>> = stdout
        .lines()
        .map(|l| l.split_whitespace().collect())
        .collect();
    ensure!(
        rows.first()
            .is_some_and(|h| h.first() == Some(&"controller")),
        "no header:\n{stdout}"
    );
    for limit in QUICK_LIMITS {
        for path in QUICK_PATHS {
            let l = limit_name(limit);
            let n = rows
                .iter()
                .filter(|r| r.len() >= 12 && r[0] == "slip" && r[1] == l && r[2] == path)
                .count();
            ensure!(n == 1, "{n} rows for slip / {l} / {path}:\n{stdout}");
            non_empty(&dir.join(&l).join(format!("{path}.png")))?;
        }
    }
    let md = std::fs::read_to_string(dir.join("suite.md"))?;
    ensure!(md.contains("suite --quick"), "no command line in suite.md");
    ensure!(
        md.lines().filter(|l| l.starts_with("| slip |")).count()
            == QUICK_PATHS.len() * QUICK_LIMITS.len(),
        "suite.md:\n{md}"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("suite.json"))?)?;
    ensure!(json["passed"] == true, "suite.json: {json}");
    ensure!(
        json["results"].as_array().map(Vec::len) == Some(QUICK_PATHS.len() * QUICK_LIMITS.len()),
        "suite.json: {json}"
    );
    Ok(())
}

/// An unknown law or limit is a usage error (exit 2) that names the known laws, before any run.
#[test]
fn unknown_controller_or_limit_is_a_usage_error() -> Result<()> {
    let dir = scratch("bad");
    for (option, value, says) in [
        (
            "--controller",
            "slip,nope",
            &["unknown law `nope`", "slip, pid, crab"][..],
        ),
        ("--limits", "abc", &["`abc`"]),
    ] {
        let out = Command::new(supervisor_bin())
            .args(["suite", "--quick", option, value, "--out"])
            .arg(&dir)
            .output()?;
        let stderr = String::from_utf8_lossy(&out.stderr);
        ensure!(out.status.code() == Some(2), "exit {:?}", out.status.code());
        ensure!(says.iter().all(|s| stderr.contains(s)), "{stderr}");
        ensure!(!dir.join("suite.md").exists(), "wrote output on bad usage");
    }
    Ok(())
}
