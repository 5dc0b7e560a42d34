//! The model and the control laws are pure (DESIGN "Pure core, thin shell"): their library
//! sources read no clock, do no I/O and spawn nothing. Their process shells live in `rt_shell`.

use std::path::{Path, PathBuf};

const PURE_CRATES: [&str; 6] = ["wire", "msgs", "plant", "inner_loop", "outer_loop", "paths"];

/// Uses that do not belong in a pure library.
const FORBIDDEN: [&str; 10] = [
    "Instant::now",
    "SystemTime",
    "std::fs",
    "std::io",
    "std::net",
    "std::thread",
    "std::process",
    "println!",
    "eprintln!",
    "std::env",
];

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            // A `tests/` directory under src/ holds `#[cfg(test)]` modules (fixtures on disk).
            if p.file_name().is_some_and(|n| n != "tests") {
                rust_files(&p, out);
            }
        } else if p.extension().is_some_and(|x| x == "rs")
            // tests.rs is a `#[cfg(test)]` module, which may read its fixtures from disk.
            && p.file_name().is_some_and(|n| n != "tests.rs")
        {
            out.push(p);
        }
    }
}

#[test]
fn pure_libraries_read_no_clock_and_do_no_io() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut offences = Vec::new();
    let mut checked = 0;
    for c in PURE_CRATES {
        let mut files = Vec::new();
        rust_files(&root.join(c).join("src"), &mut files);
        for f in files {
            checked += 1;
            let text = std::fs::read_to_string(&f).unwrap();
            for (i, line) in text.lines().enumerate() {
                let code = line.split("//").next().unwrap_or("");
                for bad in FORBIDDEN {
                    if code.contains(bad) {
                        offences.push(format!("{}:{}: {bad}", f.display(), i + 1));
                    }
                }
            }
        }
    }
    assert!(
        checked >= 8,
        "only {checked} library files found: wrong root?"
    );
    assert!(
        offences.is_empty(),
        "impure code in pure crates:\n{}",
        offences.join("\n")
    );
}
