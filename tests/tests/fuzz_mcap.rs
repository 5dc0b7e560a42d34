//! Fuzzing the MCAP reader (proptest): truncations, bit flips and spliced bytes of a real log
//! never panic `replay info` or the loader; a damaged log is an error or a partial read, never
//! a crash. For a longer campaign:
//! `PROPTEST_CASES=20000 cargo test --release -p stack-tests --test fuzz_mcap`.

use proptest::prelude::*;
use stack_tests::stack_support::{scratch, supervisor};
use std::sync::OnceLock;

/// A small real log (0.3 s of `sim` at 200 Hz), made once.
fn base() -> &'static [u8] {
    static LOG: OnceLock<Vec<u8>> = OnceLock::new();
    LOG.get_or_init(|| {
        let p = scratch("fuzz-mcap-base").join("base.mcap");
        let o = supervisor()
            .args(["sim", "--duration", "0.3", "--set", "rates.plant_hz=200"])
            .args([
                "--set",
                "rates.inner_hz=200",
                "--set",
                "rates.outer_hz=100",
                "--out",
            ])
            .arg(&p)
            .output()
            .expect("spawn supervisor sim");
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        std::fs::read(p).expect("the base log")
    })
}

fn read(bytes: &[u8], n: u64) {
    let dir = std::env::temp_dir().join(format!("wmr-fuzz-mcap-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(format!("case-{n}.mcap"));
    std::fs::write(&p, bytes).unwrap();
    if let Err(e) = runlog::replay::info::info(&p) {
        let line = e.to_string();
        assert!(!line.contains('\n'), "one line: {line:?}");
    }
    let _ = runlog::replay::load(&p, "fuzz", |_| true);
    let _ = std::fs::remove_file(&p);
}

proptest! {
    // 128 cases in the suite (each writes a file); PROPTEST_CASES for a longer campaign.
    #![proptest_config(ProptestConfig {
        cases: std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(128),
        ..ProptestConfig::default()
    })]

    #[test]
    fn truncated_logs_never_panic(frac in 0.0f64..1.0) {
        let b = base();
        read(&b[..(b.len() as f64 * frac) as usize], 0);
    }

    #[test]
    fn flipped_and_spliced_logs_never_panic(
        flips in proptest::collection::vec((0.0f64..1.0, 0u8..8), 1..8),
        splice in proptest::option::of((0.0f64..1.0, proptest::collection::vec(any::<u8>(), 0..64))),
        n in any::<u64>(),
    ) {
        let mut b = base().to_vec();
        for (at, bit) in flips {
            let i = ((b.len() - 1) as f64 * at) as usize;
            b[i] ^= 1 << bit;
        }
        if let Some((at, with)) = splice {
            let i = ((b.len() - 1) as f64 * at) as usize;
            let end = (i + with.len()).min(b.len());
            b.splice(i..end, with);
        }
        read(&b, n);
    }
}
