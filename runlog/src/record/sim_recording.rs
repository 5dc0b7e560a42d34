//! [`SimRecording`]: `supervisor sim --out`.

use super::{
    sim_ns, RecordError, RecordOptions, RecordStats, Recorder, TimeBase, META_TIMING,
    QUEUE_CAPACITY,
};
use msgs::config::Config;
use std::collections::BTreeMap;
use std::net::SocketAddr;
use std::path::Path;
use std::time::{Duration, Instant};

/// `supervisor sim --out`: the simulator's ticks, as the bus messages the multi-process stack
/// would publish ([`sim::bus::SimPublishers`]), into a lossless [`Recorder`] on the sim time
/// base, optionally paced to a multiple of real time.
pub struct SimRecording {
    rec: Recorder,
    pubs: sim::bus::SimPublishers,
    pace: Option<f64>,
    started: Instant,
    last_ns: u64,
}

impl SimRecording {
    /// Creates `path`; `pace = Some(x)` slows the simulation to x × real time (x > 0);
    /// `live = Some(addr)` also serves every channel to Foxglove there.
    pub fn start(
        path: &Path,
        cfg: &Config,
        pace: Option<f64>,
        live: Option<SocketAddr>,
    ) -> Result<SimRecording, RecordError> {
        let mut extra = BTreeMap::from([("clock".to_string(), "lockstep".to_string())]);
        if let Some(p) = pace {
            extra.insert("pace".into(), p.to_string());
        }
        let mut rec = Recorder::create(
            path,
            cfg,
            RecordOptions {
                time_base: TimeBase::Sim,
                lossless: true,
                source: "sim".into(),
                extra,
                queue_capacity: QUEUE_CAPACITY,
                live,
            },
        )?;
        rec.event_at(0, "start", "supervisor sim: in-process lockstep simulation");
        Ok(SimRecording {
            rec,
            pubs: sim::bus::SimPublishers::default(),
            pace: pace.filter(|p| *p > 0.0 && p.is_finite()),
            started: Instant::now(),
            last_ns: 0,
        })
    }

    /// Where the live server listens (`--live`).
    pub fn live_addr(&self) -> Option<SocketAddr> {
        self.rec.live_addr()
    }

    /// Records one tick (and waits, when paced, until its time has come).
    pub fn tick(&mut self, r: &sim::TickRecord) {
        if let Some(p) = self.pace {
            let due = Duration::from_secs_f64(r.t / p);
            let now = self.started.elapsed();
            if due > now + Duration::from_millis(1) {
                std::thread::sleep(due - now);
            }
        }
        let rec = &mut self.rec;
        self.pubs.messages(r, |m| rec.message(0, &m));
        self.last_ns = sim_ns(r.t);
    }

    /// Records the outcome (`stop` or `diverged` event, `timing` metadata) and finishes.
    pub fn finish(
        mut self,
        outcome: Result<u64, String>,
        wall_s: f64,
    ) -> Result<RecordStats, RecordError> {
        let (kind, detail, ticks) = match &outcome {
            Ok(n) => ("stop", format!("finished after {n} ticks"), *n),
            Err(e) => ("diverged", e.clone(), 0),
        };
        self.rec.event_at(self.last_ns, kind, &detail);
        self.rec.metadata(
            META_TIMING,
            BTreeMap::from([
                ("wall_s".to_string(), wall_s.to_string()),
                ("ticks".to_string(), ticks.to_string()),
                (
                    "sim_s".to_string(),
                    (self.last_ns as f64 * 1e-9).to_string(),
                ),
            ]),
        );
        self.rec.finish()
    }
}
