//! Fuzzing the configuration parser (proptest): byte-level mutations of the shipped configs,
//! random `--set` overrides and random documents never panic, and every error is one line that
//! names its document. CI runs the default case count; for a longer campaign:
//! `PROPTEST_CASES=200000 cargo test --release -p msgs --test fuzz_config` (BENCHMARKS.md,
//! "Fuzzing"). A crash found becomes a fixture in `tests/fuzz/`, replayed by
//! `crashes_found_stay_fixed`; none has been found so far, and the one there is a seed worth
//! keeping (rates at `u32::MAX`, the overflow edge of the tick arithmetic).

use msgs::config::{Config, Override};
use proptest::prelude::*;

const OVAL: &str = include_str!("../../config/oval.toml");
const HEART: &str = include_str!("../../config/heart.toml");

fn parse(text: &str, overrides: &[Override]) {
    match Config::from_toml_str(text, "fuzz.toml", overrides) {
        Ok(c) => assert!(c.validate().is_ok(), "a loaded config validates"),
        Err(e) => {
            let line = e.to_string();
            assert!(!line.contains('\n'), "one line: {line:?}");
            assert!(
                line.starts_with("fuzz.toml") || line.contains("--set"),
                "{line}"
            );
        }
    }
}

/// A document with one byte range replaced.
fn mutated(base: &'static str) -> impl Strategy<Value = String> {
    (
        0..base.len(),
        0usize..16,
        proptest::collection::vec(any::<u8>(), 0..16),
    )
        .prop_map(move |(at, cut, with)| {
            let mut b = base.as_bytes().to_vec();
            let end = (at + cut).min(b.len());
            b.splice(at..end, with);
            String::from_utf8_lossy(&b).into_owned()
        })
}

proptest! {
    #[test]
    fn mutated_shipped_configs_never_panic(text in prop_oneof![mutated(OVAL), mutated(HEART)]) {
        parse(&text, &[]);
    }

    #[test]
    fn random_overrides_never_panic(
        key in "[a-z_]{1,12}(\\.[a-z_0-9]{1,16}){0,3}",
        value in prop_oneof![
            "-?[0-9]{1,20}(\\.[0-9]{0,6})?(e-?[0-9]{1,3})?".prop_map(String::from),
            Just("nan".to_string()), Just("inf".to_string()), Just("-inf".to_string()),
            "\"[ -~]{0,12}\"".prop_map(String::from),
            "\\[[0-9., -]{0,20}\\]".prop_map(String::from),
            "[ -~]{0,12}".prop_map(String::from),
        ],
    ) {
        parse("", &[Override { key, value }]);
    }

    #[test]
    fn random_documents_never_panic(text in "([a-z_\\[\\]=\\.\"0-9 -]{0,40}\n){0,12}") {
        parse(&text, &[]);
    }
}

/// Every fixture in `tests/fuzz/` (inputs a fuzzer crashed on, and seeds at the edges) loads
/// or fails cleanly.
#[test]
fn crashes_found_stay_fixed() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).expect("tests/fuzz") {
        let p = e.unwrap().path();
        let text = String::from_utf8_lossy(&std::fs::read(&p).unwrap()).into_owned();
        parse(&text, &[]);
        n += 1;
    }
    assert!(n >= 1, "no fixture in {}", dir.display());
}
