//! [`RunRecording`]: the recorder of `supervisor run`, behind [`crate::events::RunRecorder`].

use super::writer::Cmd;
use super::{
    RecordError, RecordOptions, RecordStats, Recorder, TimeBase, META_TIMING, QUEUE_CAPACITY,
};
use msgs::config::Config;
use std::collections::BTreeMap;
use std::net::SocketAddr;
use std::path::Path;
use wire::BusMessage;

/// `supervisor run`: the [`crate::events::RunRecorder`] that records a multi-process run.
///
/// Realtime runs use the [`TimeBase::Realtime`] base (receive instant); lockstep runs the
/// [`TimeBase::Sim`] base, like `supervisor sim`, and their events take the log time of the
/// latest message. A realtime recording never blocks (the supervisor's loop must not wait for
/// the disk: a full queue drops and counts). A lockstep recording is lossless: when the writer
/// falls behind, the supervisor's loop waits for it, holds back its *supervisor/progress*, and
/// the plant's flow control makes the whole stack wait too, so simulated time loses nothing.
pub struct RunRecording {
    rec: Recorder,
    last_log_time: u64,
}

impl RunRecording {
    /// Creates `path` (and its directory); `live = Some(addr)` also serves every channel to
    /// Foxglove there.
    pub fn start(
        path: &Path,
        cfg: &Config,
        clock: msgs::config::ClockMode,
        live: Option<SocketAddr>,
    ) -> Result<RunRecording, RecordError> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|source| RecordError::Create {
                path: path.to_path_buf(),
                source,
            })?;
        }
        let time_base = match clock {
            msgs::config::ClockMode::Lockstep => TimeBase::Sim,
            msgs::config::ClockMode::Realtime => TimeBase::realtime_now(),
        };
        let rec = Recorder::create(
            path,
            cfg,
            RecordOptions {
                time_base,
                lossless: clock == msgs::config::ClockMode::Lockstep,
                source: "run".into(),
                extra: BTreeMap::from([("clock".to_string(), clock.name().to_string())]),
                queue_capacity: queue_capacity_from_env(),
                live,
            },
        )?;
        Ok(RunRecording {
            rec,
            last_log_time: 0,
        })
    }

    /// Bus messages the recorder had to drop so far (queue full).
    pub fn queue_full(&self) -> u64 {
        self.rec.queue_full()
    }

    /// Where the live server listens (`--live`).
    pub fn live_addr(&self) -> Option<SocketAddr> {
        self.rec.live_addr()
    }

    /// Writes `drops`, summary and index.
    pub fn finish(self) -> Result<RecordStats, RecordError> {
        self.rec.finish()
    }
}

/// The run recorder's queue capacity: [`QUEUE_CAPACITY`], or the positive integer in the
/// environment variable `WMR_RECORDER_QUEUE` (a test hook: a tiny queue makes the loss path of
/// a realtime recording, and the back-pressure of a lockstep one, happen on any machine).
fn queue_capacity_from_env() -> usize {
    std::env::var("WMR_RECORDER_QUEUE")
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
        .filter(|n| *n > 0)
        .unwrap_or(QUEUE_CAPACITY)
}

/// Flattens a JSON value into dotted keys (`plant.period.p99_ns = …`).
fn flatten_json(prefix: &str, v: &serde_json::Value, out: &mut BTreeMap<String, String>) {
    match v {
        serde_json::Value::Object(m) => {
            for (k, x) in m {
                let key = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                flatten_json(&key, x, out);
            }
        }
        serde_json::Value::Null => {}
        serde_json::Value::String(t) => {
            out.insert(prefix.to_string(), t.clone());
        }
        other => {
            out.insert(prefix.to_string(), other.to_string());
        }
    }
}

impl crate::events::RunRecorder for RunRecording {
    fn message(&mut self, receive_mono_ns: u64, m: &BusMessage) {
        self.last_log_time = self.rec.time_base.log_time(receive_mono_ns, &m.header());
        self.rec.send(Cmd::Bus(self.last_log_time, *m), true);
    }

    fn event(&mut self, e: &crate::events::SupervisorEvent) {
        let t = match self.rec.time_base {
            TimeBase::Sim => self.last_log_time,
            tb => tb.shift(e.mono_ns),
        };
        self.rec.event_at(t, e.name(), &e.to_string());
    }

    fn timing(&mut self, t: &sim::summary::TimingSummary) {
        let mut map = BTreeMap::new();
        if let Ok(v) = serde_json::to_value(t) {
            flatten_json("", &v, &mut map);
        }
        self.rec.metadata(META_TIMING, map);
    }
}
