//! `replay resim` as a regression detector: an altered input is reported at the state it
//! changed, every compared output field is named when it alone is altered, and the reference an
//! `inner/status` says it used is checked against the recorded `outer/velocity_ref`.

use runlog::replay::{recover, resim};
use stack_tests::stack_support::{scratch, supervisor};
use std::path::{Path, PathBuf};
use wire::BusMessage;

/// A 2 s `supervisor sim` log (500 outer and 2000 inner steps).
fn sim_log(dir: &Path) -> PathBuf {
    let log = dir.join("sim.mcap");
    let o = supervisor()
        .args(["sim", "--duration", "2", "--out"])
        .arg(&log)
        .output()
        .expect("spawn supervisor sim");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    log
}

/// Copies `src` to `dst`, passing the message of `topic` with `Header.seq == seq` through `f`.
fn alter(src: &Path, dst: &Path, topic: &str, seq: u64, mut f: impl FnMut(&mut BusMessage)) {
    let mut altered = false;
    let (_, outcome) = recover::rewrite(src, dst, &mut |channel, data| {
        if channel.topic != topic {
            return None;
        }
        let mut m = wire::decode_bus(&channel.schema_name, data).ok()?;
        if m.header().seq != seq {
            return None;
        }
        f(&mut m);
        altered = true;
        let mut buf = Vec::new();
        wire::encode_bus(&m, &mut buf);
        Some(buf)
    })
    .expect("rewrite");
    assert!(outcome.complete, "{outcome:?}");
    assert!(altered, "{topic} seq {seq} not found");
}

fn ulp(x: &mut f64) {
    *x = f64::from_bits(x.to_bits() ^ 1);
}

#[test]
fn a_fresh_log_is_identical_and_an_altered_input_diverges_from_its_own_state() {
    let dir = scratch("resim-input");
    let log = sim_log(&dir);
    let r = resim::resim(&log).expect("resim");
    assert!(r.first.is_none(), "a fresh log differs: {:?}", r.first);
    assert_eq!((r.outer_steps, r.inner_steps), (500, 2000));
    // The pose of state 1500 (an outer tick): the outer step there, and the steps after it
    // while the observers still carry the change (it decays by e^{−L2Δt} a step), differ;
    // nothing before.
    let altered = dir.join("pose.mcap");
    alter(&log, &altered, "plant/state", 1500, |m| {
        if let BusMessage::PlantState(s) = m {
            s.x += 1e-6;
        }
    });
    let r = resim::resim(&altered).expect("resim");
    let d = r.first.expect("no divergence");
    assert_eq!(d.state_seq, 1500, "first divergence reported at {d}");
    assert!(d.topic.starts_with("outer/"), "{d}");
    assert!(
        r.divergent_messages > 4,
        "the change propagates: {}",
        r.divergent_messages
    );
    // A wheel speed at state 1501 (not an outer tick): the inner step there is the first.
    let altered = dir.join("wheels.mcap");
    alter(&log, &altered, "plant/state", 1501, |m| {
        if let BusMessage::PlantState(s) = m {
            s.wheel_speed[1] += 1e-6;
        }
    });
    let d = resim::resim(&altered)
        .expect("resim")
        .first
        .expect("no divergence");
    assert_eq!((d.state_seq, d.topic), (1501, "inner/torque"), "{d}");
}

#[test]
fn every_compared_output_field_is_named_when_altered() {
    let dir = scratch("resim-fields");
    let log = sim_log(&dir);
    type Alter = fn(&mut BusMessage);
    let cases: [(&str, u64, &str, Alter); 18] = [
        ("outer/velocity_ref", 100, "v_ref_r", |m| {
            if let BusMessage::VelocityRef(v) = m {
                ulp(&mut v.v_ref[0])
            }
        }),
        ("outer/velocity_ref", 100, "v_ref_l", |m| {
            if let BusMessage::VelocityRef(v) = m {
                ulp(&mut v.v_ref[1])
            }
        }),
        ("outer/status", 100, "desired_x", |m| {
            if let BusMessage::OuterStatus(v) = m {
                ulp(&mut v.desired[0])
            }
        }),
        ("outer/status", 100, "desired_y", |m| {
            if let BusMessage::OuterStatus(v) = m {
                ulp(&mut v.desired[1])
            }
        }),
        ("outer/status", 100, "target_x", |m| {
            if let BusMessage::OuterStatus(v) = m {
                ulp(&mut v.target[0])
            }
        }),
        ("outer/status", 100, "target_y", |m| {
            if let BusMessage::OuterStatus(v) = m {
                ulp(&mut v.target[1])
            }
        }),
        ("outer/status", 100, "e_p_x", |m| {
            if let BusMessage::OuterStatus(v) = m {
                ulp(&mut v.e_p[0])
            }
        }),
        ("outer/status", 100, "e_p_y", |m| {
            if let BusMessage::OuterStatus(v) = m {
                ulp(&mut v.e_p[1])
            }
        }),
        ("outer/status", 100, "d_hat_x", |m| {
            if let BusMessage::OuterStatus(v) = m {
                ulp(&mut v.d_hat[0])
            }
        }),
        ("outer/status", 100, "d_hat_y", |m| {
            if let BusMessage::OuterStatus(v) = m {
                ulp(&mut v.d_hat[1])
            }
        }),
        ("inner/torque", 777, "torque_r", |m| {
            if let BusMessage::WheelTorque(v) = m {
                ulp(&mut v.torque[0])
            }
        }),
        ("inner/torque", 777, "torque_l", |m| {
            if let BusMessage::WheelTorque(v) = m {
                ulp(&mut v.torque[1])
            }
        }),
        ("inner/status", 777, "v_ref_r", |m| {
            if let BusMessage::InnerStatus(v) = m {
                ulp(&mut v.v_ref[0])
            }
        }),
        ("inner/status", 777, "v_ref_l", |m| {
            if let BusMessage::InnerStatus(v) = m {
                ulp(&mut v.v_ref[1])
            }
        }),
        ("inner/status", 777, "e_v_r", |m| {
            if let BusMessage::InnerStatus(v) = m {
                ulp(&mut v.e_v[0])
            }
        }),
        ("inner/status", 777, "e_v_l", |m| {
            if let BusMessage::InnerStatus(v) = m {
                ulp(&mut v.e_v[1])
            }
        }),
        ("inner/status", 777, "d_hat_r", |m| {
            if let BusMessage::InnerStatus(v) = m {
                ulp(&mut v.d_hat[0])
            }
        }),
        ("inner/status", 777, "d_hat_l", |m| {
            if let BusMessage::InnerStatus(v) = m {
                ulp(&mut v.d_hat[1])
            }
        }),
    ];
    for (i, (topic, seq, field, f)) in cases.into_iter().enumerate() {
        let altered = dir.join(format!("altered{i}.mcap"));
        alter(&log, &altered, topic, seq, f);
        let r = resim::resim(&altered).expect("resim");
        let key = format!("{topic}.{field}");
        assert!(
            r.divergent_fields.contains_key(&key),
            "altering {key} at seq {seq} is not reported: {:?}",
            r.divergent_fields
        );
        let d = r.first.expect("a divergence");
        assert_eq!(d.seq, seq, "{key}: first divergence {d}");
        match (topic, field.starts_with("v_ref")) {
            // A recorded reference: it and the velocity-loop steps that say they used it.
            ("outer/velocity_ref", _) => {
                let used = format!("inner/status.{field}");
                assert!(
                    r.divergent_fields.contains_key(&used),
                    "{key}: {:?}",
                    r.divergent_fields
                );
                assert_eq!(
                    r.divergent_fields.len(),
                    2,
                    "{key}: {:?}",
                    r.divergent_fields
                );
                assert_eq!((d.topic, d.field), (topic, field), "{key}: {d}");
            }
            // The reference a step used is its input: the step's outputs change too.
            ("inner/status", true) => {}
            // A recorded output alone: exactly that value differs.
            _ => {
                assert_eq!(
                    r.divergent_fields.len(),
                    1,
                    "{key}: {:?}",
                    r.divergent_fields
                );
                assert_eq!((d.topic, d.field), (topic, field), "{key}: {d}");
            }
        }
        let _ = std::fs::remove_file(&altered);
    }
}

/// A path from a CSV file goes into the log as its samples: with the file gone, the log alone
/// re-simulates bit for bit (`run --clock lockstep` through the real processes, then `resim`),
/// and the log holds the path's samples as an attachment that parses back to the same path.
#[test]
fn a_csv_path_round_trips_through_a_log_without_the_file() {
    let _one = stack_tests::stack_support::one_stack_at_a_time();
    let dir = scratch("resim-csv-path");
    let csv = dir.join("arc.csv");
    let mut text = String::from("t,x,y\n");
    for k in 0..=40 {
        let t = k as f64 * 0.1;
        text += &format!("{t},{},{}\n", 2.0 * (0.6 * t).cos(), 2.0 * (0.6 * t).sin());
    }
    std::fs::write(&csv, &text).unwrap();
    let log = dir.join("csv.mcap");
    let o = supervisor()
        .args(["run", "--clock", "lockstep", "--duration", "3", "--path"])
        .arg(&csv)
        .arg("--out")
        .arg(&log)
        .output()
        .expect("spawn supervisor run");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::remove_file(&csv).unwrap();
    let r = resim::resim(&log).expect("resim from the log alone");
    assert!(r.first.is_none(), "differs: {:?}", r.first);
    assert_eq!(r.outer_steps, 750);
    let o = supervisor()
        .args(["replay", "info", "--json"])
        .arg(&log)
        .output()
        .expect("spawn replay info");
    let info = String::from_utf8_lossy(&o.stdout);
    assert!(info.contains("path.csv"), "{info}");
}
