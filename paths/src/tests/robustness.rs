//! Arbitrary text and parameters: Ok or Err, never a panic.

use super::*;
use crate::random::SplitMix64;

/// Arbitrary text is Ok or Err, never a panic: random bytes, and valid files mutated.
#[test]
fn arbitrary_text_never_panics() {
    let mut rng = SplitMix64::new(99);
    let alphabet = b"0123456789.,-+eE \t\r\n#txyvaNnIif";
    let base = [
        circle_csv("t,x,y"),
        circle_csv("t,x,y,vx,vy"),
        circle_csv("t,x,y,vx,vy,ax,ay"),
    ];
    let mut ok = 0;
    for i in 0..3000 {
        let text: String = if i % 3 == 0 {
            let n = (rng.next_u64() % 200) as usize;
            let bytes: Vec<u8> = (0..n).map(|_| (rng.next_u64() & 0xff) as u8).collect();
            String::from_utf8_lossy(&bytes).into_owned()
        } else {
            let mut b = base[i % 3].clone().into_bytes();
            b.truncate(200 + (rng.next_u64() % 2000) as usize);
            // Mostly at a line's end (a cut line is just a field-count error).
            if !rng.next_u64().is_multiple_of(4) {
                while b.last().is_some_and(|&c| c != b'\n') {
                    b.pop();
                }
            }
            for _ in 0..1 + rng.next_u64() % 4 {
                let at = (rng.next_u64() as usize) % (b.len() + 1);
                let c = alphabet[(rng.next_u64() as usize) % alphabet.len()];
                match rng.next_u64() % 3 {
                    0 => b.insert(at, c),
                    1 if at < b.len() => b[at] = c,
                    _ if at < b.len() => {
                        b.remove(at);
                    }
                    _ => {}
                }
            }
            String::from_utf8_lossy(&b).into_owned()
        };
        if let Ok(p) = Path::from_csv("fuzz.csv", &text) {
            ok += 1;
            for t in [-1.0, 0.0, 0.05, 0.33, 1.0, 1e9, f64::NAN] {
                let _ = p.sample(t);
            }
            let _ = p.start_on_tangent([0.0; 3]);
            let _ = p.stops(0.5);
        }
    }
    assert!(
        ok > 100,
        "the mutations should leave many files valid ({ok})"
    );
}

/// Random parameter tables: Ok or Err, never a panic, and a path that samples.
#[test]
fn arbitrary_parameters_never_panic() {
    let mut rng = SplitMix64::new(5);
    let values = [
        "0", "-1", "1e-300", "1e300", "nan", "inf", "-inf", "2", "0.5", "true", "\"s\"", "[1, 2]",
        "[]", "9999", "1e4",
    ];
    let keys: &[&str] = &[
        "radius_m",
        "speed_mps",
        "centre_m",
        "clockwise",
        "size_m",
        "period_s",
        "offset_m",
        "change_length_m",
        "straight_length_m",
        "amplitude_m",
        "wavelength_m",
        "width_m",
        "height_m",
        "corner_radius_m",
        "seed",
        "speed_min_mps",
        "speed_max_mps",
        "max_curvature_per_m",
    ];
    let names: Vec<&str> = Path::builtin_names().filter(|n| *n != "random").collect();
    for i in 0..600 {
        let name = names[i % names.len()];
        let mut body = format!("[{name}]\n");
        for _ in 0..rng.next_u64() % 3 {
            let k = keys[(rng.next_u64() as usize) % keys.len()];
            let v = values[(rng.next_u64() as usize) % values.len()];
            if !body.contains(&format!("\n{k} =")) {
                body += &format!("{k} = {v}\n");
            }
        }
        if let Ok(p) = try_builtin(name, &body) {
            for t in [-5.0, 0.0, 0.7, 123.0, 1e12] {
                let _ = p.sample(t);
            }
            let _ = p.start_on_tangent([0.0; 3]);
            let _ = p.to_csv(0.5, 10.0);
        }
    }
}
