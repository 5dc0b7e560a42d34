//! `replay plot --out DIR`: the paper-style figures from any log, drawn with [`sim::plots`].
//!
//! The log is turned back into plain data: one [`TraceRow`] per `plant/state` (torque from the
//! `plant/truth` of the same tick, D(t) and v_d held from the latest `outer/status` /
//! `outer/velocity_ref` answering an earlier or the same tick), and the observers' estimates
//! as `(t, [·; 2])` series from `inner/status` and `outer/status`.

use super::{load, ReplayError};
use sim::plots::{self, Run};
use sim::trace::TraceRow;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use wire::topics;
use wire::BusMessage;

/// Plain data of a log, ready to plot.
#[derive(Debug, Clone, Default)]
pub struct PlotData {
    /// One row per plant tick, in tick order.
    pub rows: Vec<TraceRow>,
    /// Inner observer d̂_v, (sim time s, [R, L]).
    pub d_v: Vec<(f64, [f64; 2])>,
    /// Outer observer d̂_p, (sim time s, [1, 2]).
    pub d_p: Vec<(f64, [f64; 2])>,
}

/// Rebuilds [`PlotData`] from decoded bus messages.
pub fn plot_data(bus: &[(u64, BusMessage)]) -> PlotData {
    let mut states = BTreeMap::new();
    let mut tau = BTreeMap::new();
    let mut desired = BTreeMap::new();
    let mut v_ref = BTreeMap::new();
    let mut d = PlotData::default();
    for (_, m) in bus {
        match m {
            BusMessage::PlantState(s) => {
                states.insert(s.header.seq, *s);
            }
            BusMessage::PlantTruth(t) => {
                tau.insert(t.header.state_seq, t.applied_torque);
            }
            BusMessage::OuterStatus(o) => {
                desired.insert(o.header.state_seq, o.desired);
                d.d_p.push((o.header.sim_time_s, o.d_hat));
            }
            BusMessage::VelocityRef(v) => {
                v_ref.insert(v.header.state_seq, v.v_ref);
            }
            BusMessage::InnerStatus(i) => d.d_v.push((i.header.sim_time_s, i.d_hat)),
            _ => {}
        }
    }
    let held = |m: &BTreeMap<u64, [f64; 2]>, k: u64| {
        m.range(..=k)
            .next_back()
            .map(|(_, v)| *v)
            .unwrap_or([f64::NAN; 2])
    };
    d.rows = states
        .values()
        .map(|s| {
            let k = s.header.seq;
            let t = tau.get(&k).copied().unwrap_or([f64::NAN; 2]);
            TraceRow::of_state(
                s.header.sim_time_s,
                s,
                t,
                held(&desired, k),
                held(&v_ref, k),
            )
        })
        .filter(|r| r.x_d.is_finite())
        .collect();
    d.d_v.sort_by(|a, b| a.0.total_cmp(&b.0));
    d.d_p.sort_by(|a, b| a.0.total_cmp(&b.0));
    d
}

/// Draws trajectory, error, torque and observer figures of `input` into `dir`.
pub fn plot(input: &Path, dir: &Path) -> Result<Vec<PathBuf>, ReplayError> {
    let wanted = [
        topics::PLANT_STATE.name,
        topics::PLANT_TRUTH.name,
        topics::OUTER_STATUS.name,
        topics::OUTER_VELOCITY_REF.name,
        topics::INNER_STATUS.name,
    ];
    let log = load(input, "plot", |t| wanted.contains(&t))?;
    let data = plot_data(&log.bus);
    if data.rows.is_empty() {
        return Err(ReplayError::Other(format!(
            "{}: no plant/state with a recorded reference: nothing to plot",
            input.display()
        )));
    }
    std::fs::create_dir_all(dir).map_err(|e| ReplayError::Output {
        path: dir.to_path_buf(),
        detail: e.to_string(),
    })?;
    // Logs before the law registry name only the velocity law (`controller`).
    let law = log
        .recording
        .get("law")
        .cloned()
        .or_else(|| log.recording.get("controller").map(|c| c.to_uppercase()));
    let label = match (log.recording.get("scenario"), law) {
        (Some(s), Some(c)) => format!("{s}, {c}"),
        _ => input
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default(),
    };
    let runs = [Run {
        label: &label,
        rows: &data.rows,
    }];
    let figs = [
        (
            "trajectory.png",
            plots::trajectory_figure(&format!("Trajectory ({label})"), &runs),
        ),
        (
            "error.png",
            plots::error_figure(&format!("Tracking error ({label})"), &runs),
        ),
        (
            "torque.png",
            plots::torque_figure(&format!("Wheel torques ({label})"), &runs),
        ),
        (
            "observers.png",
            plots::observer_figure(
                &format!("Disturbance estimates ({label})"),
                &data.d_v,
                &data.d_p,
                None,
            ),
        ),
    ];
    let mut out = Vec::new();
    for (name, fig) in figs {
        let p = dir.join(name);
        plots::draw(&p, &fig).map_err(|e| ReplayError::Output {
            path: p.clone(),
            detail: e.to_string(),
        })?;
        out.push(p);
    }
    log.require_complete(input)?;
    Ok(out)
}
