//! MCAP recording and replay (issue 4): Python interop, `resim` as a golden-run check, clear
//! errors on damaged files, crash safety under SIGKILL.

use anyhow::{ensure, Context, Result};
use runlog::record::FLUSH_PERIOD;
use runlog::replay::read::{scan, Flow, Item};
use stack_tests::mcap_support::{python_venv, scratch, supervisor_bin};
use stack_tests::stack_support::shm_with_prefix;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, SystemTime, UNIX_EPOCH};
use wire::BusMessage;

fn supervisor(args: &[&str]) -> Output {
    Command::new(supervisor_bin())
        .args(args)
        .output()
        .expect("run supervisor")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// `supervisor sim --out FILE` with extra arguments; must succeed.
fn record_sim(out: &Path, extra: &[&str]) -> Result<()> {
    let mut args = vec!["sim", "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    let o = supervisor(&args);
    ensure!(o.status.success(), "sim --out failed: {}", text(&o.stderr));
    Ok(())
}

/// A fresh scratch directory `<tag>` holding `sim.mcap`, a `supervisor sim --duration
/// SECONDS` log: the directory and the log.
fn sim_log(tag: &str, seconds: &str) -> Result<(PathBuf, PathBuf)> {
    let dir = scratch(tag);
    let log = dir.join("sim.mcap");
    record_sim(&log, &["--duration", seconds])?;
    Ok((dir, log))
}

fn topic_counts(info_json: &serde_json::Value) -> BTreeMap<String, u64> {
    info_json["topics"]
        .as_array()
        .into_iter()
        .flatten()
        .map(|t| {
            (
                t["topic"].as_str().unwrap_or_default().to_string(),
                t["messages"].as_u64().unwrap_or(0),
            )
        })
        .collect()
}

/// `supervisor replay recover SRC DST` (its output, to be judged by the caller).
fn recover(src: &Path, dst: &Path) -> Output {
    supervisor(&[
        "replay",
        "recover",
        src.to_str().unwrap(),
        dst.to_str().unwrap(),
    ])
}

/// `supervisor replay VERB LOG FLAG DIR` (`export --csv`, `plot --out`), which must succeed.
fn replay_into(verb: &str, log: &Path, flag: &str, dir: &Path) -> Result<()> {
    let o = supervisor(&[
        "replay",
        verb,
        log.to_str().unwrap(),
        flag,
        dir.to_str().unwrap(),
    ]);
    ensure!(o.status.success(), "{verb}: {}", text(&o.stderr));
    Ok(())
}

/// Every *plant/state* of a log, in file order (`what` names the scan in its errors).
fn plant_states(log: &Path, what: &str) -> Result<Vec<wire::messages::PlantState>> {
    let mut states = Vec::new();
    scan(log, what, |item| {
        if let Item::Message { channel, data, .. } = item {
            if let Ok(BusMessage::PlantState(s)) = wire::decode_bus(&channel.schema_name, data) {
                states.push(s);
            }
        }
        Flow::Continue
    })?;
    Ok(states)
}

const PY_READ: &str = r#"
import json, sys
from collections import Counter
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

counts = Counter()
with open(sys.argv[1], "rb") as f:
    reader = make_reader(f, decoder_factories=[DecoderFactory()])
    for schema, channel, message, proto in reader.iter_decoded_messages():
        assert proto is not None, channel.topic
        if channel.topic == "plant/state":
            assert proto.header.seq == counts[channel.topic], (proto.header.seq, counts[channel.topic])
            float(proto.x); float(proto.wheel_speed_r)
        if channel.topic == "/tf":
            assert proto.parent_frame_id == "world" and proto.child_frame_id == "robot"
            assert abs(proto.rotation.w ** 2 + proto.rotation.z ** 2 - 1) < 1e-9
        if channel.topic == "/scene":
            ids = [e.id for e in proto.entities]
            assert ids == ["robot", "reference_path", "desired_point", "lookahead_point"], ids
            assert len(proto.entities[0].cylinders) == 2 and len(proto.entities[1].lines[0].points) == 200
        counts[channel.topic] += 1
print(json.dumps(counts))
"#;

#[test]
fn python_mcap_reads_every_message_of_a_sim_log() -> Result<()> {
    let (dir, log) = sim_log("python", "3")?;
    let py = python_venv().map_err(anyhow::Error::msg)?;
    let script = dir.join("read.py");
    std::fs::write(&script, PY_READ)?;
    // The official reader's message count of each topic of `log` (`what` names the read).
    let py_read = |log: &Path, what: &str| -> Result<BTreeMap<String, u64>> {
        let o = Command::new(&py).arg(&script).arg(log).output()?;
        ensure!(o.status.success(), "{what} failed:\n{}", text(&o.stderr));
        Ok(serde_json::from_slice(&o.stdout)?)
    };
    let py_counts = py_read(&log, "python read-back")?;
    let info = supervisor(&["replay", "info", "--json", log.to_str().unwrap()]);
    ensure!(info.status.success(), "info: {}", text(&info.stderr));
    let rust: serde_json::Value = serde_json::from_slice(&info.stdout)?;
    let mut rust_counts = topic_counts(&rust);
    rust_counts.retain(|_, n| *n > 0);
    assert_eq!(py_counts, rust_counts);
    assert_eq!(rust_counts["plant/state"], 3000, "{rust_counts:?}");
    for t in [
        "/tf",
        "/robot/pose",
        "/reference/pose",
        "/scene",
        "/supervisor/events",
    ] {
        assert!(rust_counts.get(t).copied().unwrap_or(0) > 0, "{t} missing");
    }
    // The scene: one update per ⌈outer_hz / 50⌉ = 5 outer steps.
    assert_eq!(
        rust_counts["/scene"],
        rust_counts["outer/status"] / 5,
        "{rust_counts:?}"
    );
    // A truncated log, once recovered, is a valid file for the official (index-based) reader.
    let bytes = std::fs::read(&log)?;
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 7 / 10])?;
    let fixed = dir.join("fixed.mcap");
    let o = recover(&cut, &fixed);
    ensure!(o.status.success(), "recover: {}", text(&o.stderr));
    let fixed_counts = py_read(&fixed, "python read of the recovered file")?;
    let n = fixed_counts.get("plant/state").copied().unwrap_or(0);
    assert!(n > 0 && n < 3000, "recovered plant/state count {n}");
    assert!(
        fixed_counts.get("/scene").copied().unwrap_or(0) > 0,
        "no scene in the recovered log: {fixed_counts:?}"
    );
    Ok(())
}

/// Copies `src` to `dst`, changing the right torque of `inner/torque` message `seq` by one ulp.
fn alter_one_torque(src: &Path, dst: &Path, seq: u64) -> Result<()> {
    let mut altered = false;
    let (_, outcome) = runlog::replay::recover::rewrite(src, dst, &mut |channel, data| {
        if channel.topic != "inner/torque" {
            return None;
        }
        match wire::decode_bus(&channel.schema_name, data) {
            Ok(BusMessage::WheelTorque(mut t)) if t.header.seq == seq => {
                t.torque[0] = f64::from_bits(t.torque[0].to_bits() + 1);
                let mut buf = Vec::new();
                wire::encode_bus(&BusMessage::WheelTorque(t), &mut buf);
                altered = true;
                Some(buf)
            }
            _ => None,
        }
    })?;
    ensure!(outcome.complete && outcome.problem.is_none(), "{outcome:?}");
    ensure!(altered, "inner/torque seq {seq} not found");
    Ok(())
}

#[test]
fn resim_passes_on_a_fresh_log_and_names_an_altered_torque() -> Result<()> {
    let dir = scratch("resim");
    let log = dir.join("sim.mcap");
    for controller in ["dob", "smc"] {
        record_sim(&log, &["--duration", "4", "--controller", controller])?;
        let o = supervisor(&["replay", "resim", log.to_str().unwrap()]);
        assert!(
            o.status.success(),
            "resim of a fresh {controller} log failed: {}{}",
            text(&o.stdout),
            text(&o.stderr)
        );
        assert!(text(&o.stdout).contains("identical"), "{}", text(&o.stdout));
    }
    record_sim(&log, &["--duration", "4"])?;
    let altered = dir.join("altered.mcap");
    alter_one_torque(&log, &altered, 1234)?;
    let o = supervisor(&["replay", "resim", altered.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o.stdout));
    let err = text(&o.stderr);
    assert!(
        err.contains("inner/torque seq 1234") && err.contains("torque_r"),
        "divergence not named: {err}"
    );
    assert!(err.contains("1 output messages differ"), "{err}");
    Ok(())
}

fn assert_clear_failure(o: &Output, what: &str, expect: &[&str]) {
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{what}: exit code; stderr: {err}");
    assert!(!err.contains("panicked"), "{what}: panic: {err}");
    for e in expect {
        assert!(err.contains(e), "{what}: `{e}` not in: {err}");
    }
}

#[test]
fn damaged_files_give_a_clear_error() -> Result<()> {
    let (dir, log) = sim_log("damaged", "6")?;
    let bytes = std::fs::read(&log)?;
    let truncated = dir.join("truncated.mcap");
    std::fs::write(&truncated, &bytes[..bytes.len() * 6 / 10])?;
    let garbage = dir.join("garbage.mcap");
    std::fs::write(
        &garbage,
        (0..5000u32)
            .map(|i| (i * 7919 % 251) as u8)
            .collect::<Vec<_>>(),
    )?;
    let empty = dir.join("empty.mcap");
    std::fs::write(&empty, b"")?;
    let missing = dir.join("missing.mcap");
    let csv = dir.join("csv");
    for verb in [
        vec!["info"],
        vec!["resim"],
        vec!["export", "--csv", csv.to_str().unwrap()],
    ] {
        let run = |f: &Path| {
            let mut a = vec!["replay", verb[0], f.to_str().unwrap()];
            a.extend_from_slice(&verb[1..]);
            supervisor(&a)
        };
        assert_clear_failure(
            &run(&truncated),
            "truncated",
            &["truncated", "read ", "bytes"],
        );
        assert_clear_failure(&run(&garbage), "garbage", &["not an MCAP file"]);
        assert_clear_failure(&run(&empty), "empty", &["empty"]);
        assert_clear_failure(&run(&missing), "missing", &["cannot open"]);
    }
    // The truncated file still yields what it holds, and says how much: 60 % of a 6 s log
    // covers less than 6 s of log time, and more than nothing.
    let o = supervisor(&["replay", "info", truncated.to_str().unwrap()]);
    assert!(text(&o.stdout).contains("INCOMPLETE"));
    let err = text(&o.stderr);
    let span: f64 = err
        .split("covering ")
        .nth(1)
        .and_then(|r| r.split(" s of log time").next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no log-time span in: {err}"));
    assert!(span > 1.0 && span < 5.9, "{span} s: {err}");
    let fixed = dir.join("fixed.mcap");
    let o = recover(&truncated, &fixed);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let o = supervisor(&["replay", "info", fixed.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    Ok(())
}

fn unix_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap()
        .as_nanos() as u64
}

/// A killed recording `log`: `replay info` calls it incomplete (exit 1), and `replay recover`
/// writes `recovered.mcap` beside it, which `replay info` reads. Its info, and the recovered
/// file.
fn recover_killed(log: &Path) -> Result<(serde_json::Value, std::path::PathBuf)> {
    let o = supervisor(&["replay", "info", "--json", log.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "a killed log is incomplete");
    let info: serde_json::Value = serde_json::from_slice(&o.stdout).context("info --json")?;
    assert_eq!(info["complete"], false);
    let fixed = log.with_file_name("recovered.mcap");
    let o = recover(log, &fixed);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(text(&o.stdout).contains("recovered"), "{}", text(&o.stdout));
    let o = supervisor(&["replay", "info", "--json", fixed.to_str().unwrap()]);
    assert!(
        o.status.success(),
        "recovered file invalid: {}",
        text(&o.stderr)
    );
    Ok((info, fixed))
}

#[test]
fn sigkill_mid_recording_loses_at_most_two_flush_periods() -> Result<()> {
    let dir = scratch("sigkill");
    let log = dir.join("killed.mcap");
    // A 60 s sim paced at real time, killed after ~2.5 s. Low rates (500 Hz plant and inner loop)
    // keep the data rate low (~70 kB/s compressed), so the writer's 64 KiB buffer and zstd's
    // block buffering would hold seconds of data: only the timed chunk flush (FLUSH_PERIOD,
    // 500 ms) puts it on disk in time (with the flush period set to 5 s this test fails, 0
    // messages readable).
    let mut child = Command::new(supervisor_bin())
        .args(["sim", "--duration", "60", "--pace", "1"])
        .args(["--set", "rates.plant_hz=500", "--set", "rates.inner_hz=500"])
        .args(["--set", "rates.outer_hz=125", "--out"])
        .arg(&log)
        .stdout(std::process::Stdio::null())
        .spawn()?;
    std::thread::sleep(Duration::from_millis(2500));
    let kill_ns = unix_ns();
    child.kill()?; // SIGKILL
    child.wait()?;

    let (info, fixed) = recover_killed(&log)?;
    assert!(info["problem"].as_str().unwrap_or("").contains("truncated"));
    let created_ns: u64 = info["metadata"]["recording"]["created_unix_ns"]
        .as_str()
        .context("created_unix_ns")?
        .parse()?;

    // Sim time runs at wall-clock pace from the file's creation; every plant/state older than
    // two flush periods before the kill must be there, contiguous from seq 0.
    let kill_sim_s = (kill_ns - created_ns) as f64 * 1e-9;
    let states = plant_states(&fixed, "check")?;
    let seqs: Vec<u64> = states.iter().map(|s| s.header.seq).collect();
    let last_t = states
        .iter()
        .map(|s| s.header.sim_time_s)
        .fold(0.0f64, f64::max);
    assert!(
        seqs.iter().enumerate().all(|(i, s)| *s == i as u64),
        "gap in plant/state"
    );
    eprintln!(
        "sim killed: newest recovered plant/state {:.1} ms before the kill",
        (kill_sim_s - last_t) * 1e3
    );
    assert!(
        last_t >= kill_sim_s - 2.0 * FLUSH_PERIOD.as_secs_f64(),
        "newest recovered plant/state is at {last_t:.3} s, the kill at {kill_sim_s:.3} s: \
         more than two flush periods lost"
    );
    assert!(kill_sim_s > 1.0, "the recording did not run: {kill_sim_s}");
    Ok(())
}

#[test]
fn play_republishes_the_recorded_messages_onto_iceoryx2() -> Result<()> {
    use rt_shell::ipc::Rx;
    use wire::messages::PlantState;
    let (_, log) = sim_log("play", "2")?;
    let recorded = plant_states(&log, "read")?;
    let name = format!("mcaptest{}", std::process::id());
    let ns = supervisor::play::namespace(&name);
    std::fs::create_dir_all(&ns.root)?;
    let mut received: Vec<PlantState> = Vec::new();
    let played = {
        let node = ns.node("mcap_test_sub").map_err(anyhow::Error::msg)?;
        let rx = Rx::<PlantState>::new(
            &node,
            wire::topics::PLANT_STATE,
            rt_shell::ipc::MAX_BUFFER,
            false,
        )
        .map_err(anyhow::Error::msg)?;
        let mut child = Command::new(supervisor_bin())
            .args([
                "replay",
                "play",
                "--rate",
                "4",
                "--topics",
                "plant/state,inner/torque",
            ])
            .args(["--namespace", &name])
            .arg(&log)
            .stdout(std::process::Stdio::piped())
            .spawn()?;
        let deadline = std::time::Instant::now() + Duration::from_secs(30);
        let status = loop {
            while let Some(m) = rx.receive().map_err(anyhow::Error::msg)? {
                received.push(m);
            }
            if let Some(st) = child.try_wait()? {
                break st;
            }
            ensure!(std::time::Instant::now() < deadline, "play did not finish");
            std::thread::sleep(Duration::from_millis(1));
        };
        while let Some(m) = rx.receive().map_err(anyhow::Error::msg)? {
            received.push(m);
        }
        let mut out = String::new();
        std::io::Read::read_to_string(&mut child.stdout.take().unwrap(), &mut out)?;
        ensure!(status.success(), "play failed: {out}");
        out
    };
    supervisor::play::cleanup(&ns);
    let left = shm_with_prefix(&ns.prefix);
    assert!(left.is_empty(), "iceoryx2 files left: {left:?}");
    assert!(played.contains("played 4000 messages"), "{played}");
    assert_eq!(received.len(), recorded.len(), "every plant/state arrives");
    assert!(received == recorded, "payloads differ from the log");
    Ok(())
}

#[test]
fn sigkill_of_supervisor_run_loses_at_most_two_flush_periods() -> Result<()> {
    use stack_tests::stack_support;
    let _one = stack_support::one_stack_at_a_time();
    let dir = scratch("sigkill-run");
    let log = dir.join("killed.mcap");
    // Realtime run at the default rates (plant 1 kHz). The sim variant above, at a lower data
    // rate, is the one that fails without the timed flush; this one checks the same property
    // end to end with the real supervisor.
    let mut child = stack_support::supervisor()
        .args(["run", "--duration", "60", "--out"])
        .arg(&log)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()?;
    std::thread::sleep(Duration::from_millis(4000));
    let kill_ns = unix_ns();
    child.kill()?; // SIGKILL of the supervisor; the loops follow (PR_SET_PDEATHSIG)
    child.wait()?;
    std::thread::sleep(Duration::from_millis(300));
    supervisor::stack::namespace::clean_stale_runs();

    let (_, fixed) = recover_killed(&log)?;

    // Realtime logs are stamped with the receive instant on the Unix epoch: every plant/state
    // received more than two flush periods before the kill must be in the recovered file.
    let (mut n, mut newest) = (0u64, 0u64);
    scan(&fixed, "check", |item| {
        if let Item::Message {
            channel, header, ..
        } = item
        {
            if channel.topic == "plant/state" {
                n += 1;
                newest = newest.max(header.log_time);
            }
        }
        Flow::Continue
    })?;
    assert!(n > 500, "only {n} plant/state messages recovered");
    let lost_ms = kill_ns.saturating_sub(newest) as f64 * 1e-6;
    eprintln!("run killed: newest recovered plant/state {lost_ms:.1} ms before the kill");
    assert!(
        lost_ms <= 2e3 * FLUSH_PERIOD.as_secs_f64(),
        "the newest recovered plant/state was received {lost_ms:.1} ms before the kill"
    );
    Ok(())
}

#[test]
fn export_and_plot_a_sim_log() -> Result<()> {
    let (dir, log) = sim_log("export", "2")?;
    let csv = dir.join("csv");
    replay_into("export", &log, "--csv", &csv)?;
    let state = std::fs::read_to_string(csv.join("plant__state.csv"))?;
    let mut lines = state.lines();
    assert_eq!(
        lines.next(),
        Some(
            "log_time_ns,publish_time_ns,header.seq,header.state_seq,header.sim_time_s,\
             header.publish_mono_ns,x,y,theta,wheel_speed_r,wheel_speed_l"
        )
    );
    assert_eq!(lines.count(), 2000);
    let torque = std::fs::read_to_string(csv.join("inner__torque.csv"))?;
    assert!(torque.starts_with("log_time_ns,publish_time_ns,header.seq,"));
    assert!(torque
        .lines()
        .next()
        .unwrap_or("")
        .ends_with("torque_r,torque_l"));
    let plots = dir.join("plots");
    replay_into("plot", &log, "--out", &plots)?;
    for f in ["trajectory.png", "error.png", "torque.png", "observers.png"] {
        let len = std::fs::metadata(plots.join(f))?.len();
        assert!(len > 10_000, "{f}: {len} bytes");
    }
    Ok(())
}

/// A 1-million-message sim log holds exactly the messages the tick schedule makes, topic by
/// topic (nothing lost, nothing doubled): plant 10 kHz, inner 10 kHz, outer 1 kHz, 24 s.
#[test]
fn a_million_message_log_holds_exactly_every_message() -> Result<()> {
    let dir = scratch("million");
    let log = dir.join("big.mcap");
    record_sim(
        &log,
        &[
            "--set",
            "rates.plant_hz=10000",
            "--set",
            "rates.inner_hz=10000",
            "--set",
            "rates.outer_hz=1000",
            "--duration",
            "24",
        ],
    )?;
    let o = supervisor(&["replay", "info", "--json", log.to_str().unwrap()]);
    ensure!(o.status.success(), "info failed: {}", text(&o.stderr));
    let info: serde_json::Value = serde_json::from_slice(&o.stdout)?;
    let counts = topic_counts(&info);
    let ticks = 240_000u64;
    let outer = ticks / 10;
    // The Foxglove poses: every ⌈plant_hz / 100⌉-th state and ⌈outer_hz / 100⌉-th outer step.
    let poses = ticks / 100;
    let expected: BTreeMap<String, u64> = [
        ("plant/state", ticks),
        ("plant/truth", ticks),
        ("inner/torque", ticks),
        ("inner/status", ticks),
        ("outer/velocity_ref", outer),
        ("outer/status", outer),
        ("supervisor/control", 0),
        ("/tf", poses),
        ("/robot/pose", poses),
        ("/reference/pose", outer / 10),
        // The scene: every ⌈outer_hz / 50⌉ = 20th outer step.
        ("/scene", outer / 20),
    ]
    .into_iter()
    .map(|(t, n)| (t.to_string(), n))
    .collect();
    let events = counts.get("/supervisor/events").copied().unwrap_or(0);
    let mut without_events = counts.clone();
    without_events.remove("/supervisor/events");
    ensure!(
        without_events == expected,
        "{without_events:?}\nvs\n{expected:?}"
    );
    let total = info["messages"].as_u64().unwrap_or(0);
    ensure!(
        total == expected.values().sum::<u64>() + events && total >= 1_000_000,
        "total {total}"
    );
    Ok(())
}

/// Two `replay play` on one namespace: the second refuses with a message naming the first, and
/// removes none of its files; the first plays on, and cleans up after itself at the end.
#[test]
fn a_second_player_on_the_same_namespace_refuses_and_removes_nothing() -> Result<()> {
    let (_, log) = sim_log("play-twice", "2")?;
    let name = format!("twice{}", std::process::id());
    let ns = supervisor::play::namespace(&name);
    let files = || -> Vec<String> {
        let mut v = shm_with_prefix(&ns.prefix);
        v.sort();
        v
    };
    let mut first = Command::new(supervisor_bin())
        .args(["replay", "play", "--loop", "--namespace", &name])
        .arg(&log)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()?;
    let deadline = std::time::Instant::now() + Duration::from_secs(20);
    while files().len() < 3 {
        ensure!(
            std::time::Instant::now() < deadline,
            "the first player made no files"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(200));
    let before = files();
    let second = supervisor(&[
        "replay",
        "play",
        "--namespace",
        &name,
        log.to_str().unwrap(),
    ]);
    let err = text(&second.stderr);
    ensure!(second.status.code() == Some(1), "second player: {err}");
    ensure!(
        err.contains(&format!("namespace \"{name}\" is in use"))
            && err.contains(&format!("pid {}", first.id())),
        "unclear refusal: {err}"
    );
    let after = files();
    ensure!(
        before.iter().all(|f| after.contains(f)),
        "the second player removed files of the first:\nbefore {before:?}\nafter {after:?}"
    );
    ensure!(first.try_wait()?.is_none(), "the first player stopped");
    let s = Command::new("kill")
        .args(["-INT", &first.id().to_string()])
        .status()?;
    ensure!(s.success());
    let st = first.wait()?;
    ensure!(st.success(), "first player after SIGINT: {st:?}");
    ensure!(files().is_empty(), "files left: {:?}", files());
    ensure!(
        !std::env::temp_dir()
            .join("wmr-replay")
            .join(format!("{name}.lock"))
            .exists(),
        "lock file left"
    );
    Ok(())
}
