//! The generated references in docs/ are what the code says: docs/CLI.md is `supervisor docs
//! cli` (every command's `--help`), docs/CONFIG.md is `supervisor docs config` (the
//! configuration's schema and the laws' sections). A change to an option, a key, its default or
//! its doc comment fails here until the reference is regenerated.

use stack_tests::stack_support::{describe, first_difference, supervisor};
use std::path::Path;

fn assert_fresh(what: &str, file: &str) {
    let o = supervisor()
        .args(["docs", what])
        .output()
        .expect("spawn supervisor docs");
    assert!(o.status.success(), "docs {what} failed:\n{}", describe(&o));
    let generated = String::from_utf8(o.stdout).expect("UTF-8");
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(file);
    let committed = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    if let Some((line, g, c)) = first_difference(&generated, &committed) {
        panic!(
            "{file} is stale: regenerate it with `target/release/supervisor docs {what} > {file}`\n\
             first difference at line {line}:\n  generated: {g}\n  committed: {c}"
        );
    }
}

#[test]
fn the_cli_reference_is_generated_from_the_command_line() {
    assert_fresh("cli", "docs/CLI.md");
}

#[test]
fn the_config_reference_is_generated_from_the_schema() {
    assert_fresh("config", "docs/CONFIG.md");
}

/// The reference names every command and every configuration section it should.
#[test]
fn the_references_cover_every_command_and_section() {
    let o = supervisor().args(["docs", "cli"]).output().unwrap();
    let cli = String::from_utf8(o.stdout).unwrap();
    for c in [
        "sim", "run", "replay", "report", "bench", "faults", "latency", "path", "suite",
    ] {
        assert!(
            cli.contains(&format!("## `supervisor {c}`")),
            "no section for {c}"
        );
    }
    let o = supervisor().args(["docs", "config"]).output().unwrap();
    let cfg = String::from_utf8(o.stdout).unwrap();
    for k in [
        "`scenario.path`",
        "`robot.torque_limit_nm`",
        "`plant.slip_scale`",
        "`rates.outer_hz`",
        "`controller.law`",
        "`controller.dob.",
        "`controller.slip.",
        "`controller.pid.",
    ] {
        assert!(cfg.contains(k), "no {k} in the config reference");
    }
}
