//! Fuzzing the CSV path reader (proptest): mutations of a valid file and random text never
//! panic; an error is one line naming the file. For a longer campaign:
//! `PROPTEST_CASES=200000 cargo test --release -p paths --test fuzz_csv`.

use proptest::prelude::*;

fn valid() -> String {
    let mut s = String::from("t,x,y\n");
    for i in 0..40 {
        let t = i as f64 * 0.1;
        s.push_str(&format!("{t},{},{}\n", t.cos(), (2.0 * t).sin()));
    }
    s
}

fn read(text: &str) {
    match paths::Path::from_csv("fuzz.csv", text) {
        Ok(p) => {
            // A path that loads samples finitely everywhere on its span.
            let end = p.default_duration_s();
            for i in 0..=20 {
                let s = p.sample(end * i as f64 / 20.0);
                assert!(s.p.iter().chain(&s.v).chain(&s.a).all(|x| x.is_finite()));
            }
        }
        Err(e) => {
            let line = e.to_string();
            assert!(
                !line.contains('\n') && line.contains("fuzz.csv"),
                "{line:?}"
            );
        }
    }
}

proptest! {
    #[test]
    fn mutated_csv_never_panics(
        at in 0usize..800, cut in 0usize..12,
        with in proptest::collection::vec(prop_oneof![
            Just(b','), Just(b'\n'), Just(b'-'), Just(b'.'), Just(b'e'), b'0'..=b'9', any::<u8>()
        ], 0..12),
    ) {
        let base = valid();
        let mut b = base.into_bytes();
        let at = at.min(b.len());
        let end = (at + cut).min(b.len());
        b.splice(at..end, with);
        read(&String::from_utf8_lossy(&b));
    }

    #[test]
    fn random_csv_never_panics(text in "(t,x,y(,v[xy]|,a[xy]){0,3}\n)?([-0-9.e,naif ]{0,40}\n){0,30}") {
        read(&text);
    }
}
