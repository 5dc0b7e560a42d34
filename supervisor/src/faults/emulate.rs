//! `supervisor faults --emulate`: the campaign's loop stalls on the in-process simulator, at
//! many phases, in about a second.
//!
//! Theory of operation. A real campaign injects each stall once, at one instant of a noisy
//! machine, so its verdict on a law that recovers by the skin of its teeth is the stall's phase
//! against the loops' ticks (measured: the default law's 250 ms velocity-loop case of 8 s runs
//! passed for 5 of 20 stall times 13 ms apart). Here every stall case of [`super::plan::plan`]
//! whose target one loop process is (`inner_loop` or `outer_loop`), and the host noise's stalls
//! of those two loops (its stalls of the plant and of the supervisor left out), runs on
//! [`Simulator::with_stalls`] (the real stack's gate rules on an ideal machine, ARCHITECTURE.md
//! "Emulated stalls") once per phase: the case's stall times shifted by `k · step` for
//! k = 0 … phases − 1. Each run is judged as the real campaign judges a stall's outcome
//! ([`super::judge`]): no divergence, and a tracking mean error (`error.tracking_mean_m`, the
//! steady window without the cusps' ±2 s; on the oval the steady mean) within 10 % (or 5 mm) of
//! the reference run's, the same configuration without a stall; host noise by its own rule, the
//! steady mean within 2 × the reference's + 2 mm. What the simulator cannot do
//! (stalls of the plant or of all three, kills, NaN, load) is left to the real campaign and
//! listed as not emulated; so are the checks of the plant's safe state in its log (the
//! simulated plant runs the same watchdog and brake, `plant::watchdog`). Deterministic: the same configuration gives the
//! same table, bit for bit, whatever the number of threads.

use super::judge::{tracking_tolerance_m, HOST_ABS_TOL_M, HOST_REL_FACTOR};
use super::plan::{Case, Fault};
use msgs::config::Config;
use rayon::prelude::*;
use serde::Serialize;
use sim::metrics::Metrics;
use sim::{simulate_with_stalls, EmulatedStall, SimError, StalledLoop};

/// How many phases and how far apart, by default: 20 phases 13 ms apart (13 ms is no multiple
/// of any loop's period, so the stall meets every loop at a different point of its cycle).
pub const DEFAULT_PHASES: u32 = 20;
/// See [`DEFAULT_PHASES`], ms.
pub const DEFAULT_PHASE_STEP_MS: f64 = 13.0;

/// One run of one case at one phase.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PhaseRun {
    /// The shift of every stall time, ms.
    pub offset_ms: f64,
    /// Tracking mean |D − M| (`error.tracking_mean_m`), m (None when diverged).
    pub tracking_mean_m: Option<f64>,
    /// Its difference from the reference run's, m.
    pub tracking_delta_m: Option<f64>,
    /// Steady mean |D − M| (`error.steady_mean_m`), m (None when diverged): what a host-noise
    /// case is judged by.
    pub steady_mean_m: Option<f64>,
    /// Largest |D − M| of the run, m (None when diverged).
    pub max_m: Option<f64>,
    /// When the run diverged, s.
    pub diverged_at_s: Option<f64>,
    /// The verdict.
    pub pass: bool,
}

/// One case of the campaign over all phases.
#[derive(Debug, Clone, Serialize)]
pub struct EmulatedCase {
    /// The campaign's case name, e.g. `stall-inner_loop-250ms`.
    pub name: String,
    /// Its label, e.g. `SIGSTOP inner_loop 250 ms ×3`.
    pub label: String,
    /// The stall times at phase 0, s.
    pub at_s: Vec<f64>,
    /// Every phase, in order.
    pub phases: Vec<PhaseRun>,
    /// Phases that passed.
    pub passed: usize,
}

/// The whole emulated campaign.
#[derive(Debug, Clone, Serialize)]
pub struct EmulatedCampaign {
    /// What ran.
    #[serde(flatten)]
    pub setup: super::CampaignSetup,
    /// The reference run's tracking mean error, m.
    pub reference_tracking_mean_m: f64,
    /// The tolerance on the tracking mean's difference, m.
    pub tolerance_m: f64,
    /// The bound on a host-noise case's steady mean, m.
    pub noise_bound_m: f64,
    /// Phases per case.
    pub phases: u32,
    /// Phase step, ms.
    pub phase_step_ms: f64,
    /// The emulated cases.
    pub cases: Vec<EmulatedCase>,
    /// The cases of the plan left to the real stack (names).
    pub not_emulated: Vec<String>,
    /// Runs (case × phase) that passed.
    pub runs_passed: usize,
    /// Runs that failed.
    pub runs_failed: usize,
}

/// Why the emulation could not run.
#[derive(Debug, thiserror::Error)]
pub enum EmulateError {
    /// The reference run itself diverged: nothing to compare with.
    #[error("the reference run (no stall) {0}")]
    Reference(SimError),
    /// No case of the selection can be emulated.
    #[error(
        "none of the selected cases can be emulated (only stalls of inner_loop or outer_loop can)"
    )]
    NothingToEmulate,
}

/// Whether the simulator can run `case` (stalls of the loop processes, not of the plant).
pub fn can_emulate(case: &Case) -> bool {
    emulated_plan(case).is_some()
}

/// How an emulated case is judged: as the real campaign judges it.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Rule {
    /// A stall: the tracking mean within [`tracking_tolerance_m`] of the reference's.
    Stall,
    /// Host noise: the steady mean within [`HOST_REL_FACTOR`] × the reference's +
    /// [`HOST_ABS_TOL_M`].
    Noise,
}

/// The stalls a case makes at phase 0, when the simulator can make them all or (host noise)
/// those of the two loops: the noise's stalls of the plant and of the supervisor are left out
/// (the simulated plant does not stop, and no supervisor steps it).
fn emulated_plan(case: &Case) -> Option<(Vec<EmulatedStall>, Rule)> {
    let of = |name: &str| StalledLoop::ALL.into_iter().find(|l| l.name() == name);
    match &case.fault {
        Fault::Stall { targets, ms, times } if targets.len() == 1 => {
            let process = of(targets[0])?;
            let stalls = (0..*times)
                .map(|j| EmulatedStall {
                    process,
                    at_s: case.at_s + j as f64 * case.every_s,
                    ms: *ms as f64,
                })
                .collect();
            Some((stalls, Rule::Stall))
        }
        Fault::Noise { stalls, .. } => {
            let loops: Vec<EmulatedStall> = stalls
                .iter()
                .filter_map(|st| {
                    of(st.target).map(|process| EmulatedStall {
                        process,
                        at_s: st.at_s,
                        ms: st.ms as f64,
                    })
                })
                .collect();
            (!loops.is_empty()).then_some((loops, Rule::Noise))
        }
        _ => None,
    }
}

/// Runs `cfg` with `stalls`: the metrics, or the divergence.
fn run(cfg: &Config, stalls: &[EmulatedStall]) -> Result<Metrics, SimError> {
    Ok(Metrics::of(&simulate_with_stalls(cfg, stalls)?, cfg))
}

/// The emulated campaign of `cases` (the [`super::plan::plan`] of `cfg`'s duration) for `cfg`:
/// `phases` runs per emulated case, `step_ms` apart. `progress` is called once per run done.
pub fn emulate(
    cfg: &Config,
    cases: &[Case],
    phases: u32,
    step_ms: f64,
    progress: impl Fn() + Sync,
) -> Result<EmulatedCampaign, EmulateError> {
    let reference = run(cfg, &[]).map_err(EmulateError::Reference)?;
    let clean = reference.error.tracking_mean_m;
    let tol = tracking_tolerance_m(clean);
    let noise_bound = HOST_REL_FACTOR * reference.error.steady_mean_m + HOST_ABS_TOL_M;
    let mut not_emulated = Vec::new();
    let mut plans = Vec::new();
    for c in cases {
        match (&c.fault, emulated_plan(c)) {
            (Fault::Clean, _) => {}
            (_, Some(p)) => plans.push((c, p)),
            (_, None) => not_emulated.push(c.name.clone()),
        }
    }
    if plans.is_empty() {
        return Err(EmulateError::NothingToEmulate);
    }
    let end = cfg.duration_s();
    let jobs: Vec<(usize, u32)> = (0..plans.len())
        .flat_map(|i| (0..phases).map(move |k| (i, k)))
        .collect();
    let runs: Vec<PhaseRun> = jobs
        .par_iter()
        .map(|&(i, k)| {
            let (_, (at_zero, rule)) = &plans[i];
            let offset_s = k as f64 * step_ms / 1000.0;
            let stalls: Vec<EmulatedStall> = at_zero
                .iter()
                .map(|st| EmulatedStall {
                    at_s: st.at_s + offset_s,
                    ..*st
                })
                .filter(|s| s.at_s < end)
                .collect();
            let r = run(cfg, &stalls);
            progress();
            match r {
                Ok(m) => {
                    let delta = m.error.tracking_mean_m - clean;
                    PhaseRun {
                        offset_ms: k as f64 * step_ms,
                        tracking_mean_m: Some(m.error.tracking_mean_m),
                        tracking_delta_m: Some(delta),
                        steady_mean_m: Some(m.error.steady_mean_m),
                        max_m: Some(m.error.max_m),
                        diverged_at_s: None,
                        // As `judge` (NaN fails).
                        pass: match rule {
                            Rule::Stall => delta.abs() <= tol,
                            Rule::Noise => m.error.steady_mean_m <= noise_bound,
                        },
                    }
                }
                Err(e) => PhaseRun {
                    offset_ms: k as f64 * step_ms,
                    tracking_mean_m: None,
                    tracking_delta_m: None,
                    steady_mean_m: None,
                    max_m: None,
                    diverged_at_s: Some(e.t_s()),
                    pass: false,
                },
            }
        })
        .collect();
    let per = phases as usize;
    let cases: Vec<EmulatedCase> = plans
        .iter()
        .enumerate()
        .map(|(i, (c, (at_zero, _)))| {
            let phases = runs[i * per..(i + 1) * per].to_vec();
            EmulatedCase {
                name: c.name.clone(),
                label: c.label(),
                at_s: at_zero.iter().map(|st| st.at_s).collect(),
                passed: phases.iter().filter(|p| p.pass).count(),
                phases,
            }
        })
        .collect();
    let runs_passed = runs.iter().filter(|p| p.pass).count();
    Ok(EmulatedCampaign {
        setup: super::CampaignSetup::of(cfg, end),
        reference_tracking_mean_m: clean,
        tolerance_m: tol,
        noise_bound_m: noise_bound,
        phases,
        phase_step_ms: step_ms,
        runs_failed: runs.len() - runs_passed,
        runs_passed,
        cases,
        not_emulated,
    })
}

impl EmulatedCampaign {
    /// Whether every run of every case passed.
    pub fn pass(&self) -> bool {
        self.runs_failed == 0
    }

    /// The table for the terminal.
    pub fn table(&self) -> String {
        let mm = |m: f64| m * 1000.0;
        let mut s = format!(
            "emulated campaign (sim --stall): {} runs, each case at {} phases {} ms apart\n\
             reference tracking mean {:.2} mm (the steady window without ±2 s of the cusps); a run passes with no divergence and a tracking mean within {:.2} mm of it\n\n",
            self.setup.describe(),
            self.phases,
            self.phase_step_ms,
            mm(self.reference_tracking_mean_m),
            mm(self.tolerance_m),
        );
        if self.cases.iter().any(|c| c.name == "host-noise") {
            s += &format!(
                "host noise (its stalls of the two loops; the plant's and the supervisor's are not emulated): a run passes with a steady mean within {:.2} mm ({HOST_REL_FACTOR} × the reference's + {:.0} mm)\n\n",
                mm(self.noise_bound_m),
                mm(HOST_ABS_TOL_M)
            );
        }
        s += &format!(
            "{:<32} {:>7}  {:>29}  {:>8}  {:>9}  failing phases (offset ms)\n",
            "fault", "passed", "tracking Δ mm: min / med / max", "max mm", "diverged"
        );
        for c in &self.cases {
            let mut d: Vec<f64> = c.phases.iter().filter_map(|p| p.tracking_delta_m).collect();
            d.sort_by(f64::total_cmp);
            let stats = if d.is_empty() {
                "—".to_string()
            } else {
                format!(
                    "{:+.2} / {:+.2} / {:+.2}",
                    mm(d[0]),
                    mm(d[d.len() / 2]),
                    mm(d[d.len() - 1])
                )
            };
            let worst = c
                .phases
                .iter()
                .filter_map(|p| p.max_m)
                .fold(f64::NAN, f64::max);
            let diverged = c
                .phases
                .iter()
                .filter(|p| p.diverged_at_s.is_some())
                .count();
            let failing: Vec<String> = c
                .phases
                .iter()
                .filter(|p| !p.pass)
                .map(|p| format!("{:.0}", p.offset_ms))
                .collect();
            s += &format!(
                "{:<32} {:>7}  {:>29}  {:>8}  {:>9}  {}\n",
                c.label,
                format!("{}/{}", c.passed, c.phases.len()),
                stats,
                if worst.is_nan() {
                    "—".to_string()
                } else {
                    format!("{:.0}", mm(worst))
                },
                diverged,
                if failing.is_empty() {
                    "—".to_string()
                } else {
                    failing.join(" ")
                }
            );
        }
        if !self.not_emulated.is_empty() {
            s += &format!(
                "\nnot emulated (the real stack only, `supervisor faults`): {}\n",
                self.not_emulated.join(", ")
            );
        }
        s += &format!(
            "\n{} of {} runs passed; {} of {} cases passed at every phase\n",
            self.runs_passed,
            self.runs_passed + self.runs_failed,
            self.cases
                .iter()
                .filter(|c| c.passed == c.phases.len())
                .count(),
            self.cases.len()
        );
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::faults::plan::{plan, QUICK_DURATION_S};
    use msgs::config::OuterMode;

    fn cfg(mode: OuterMode, duration: f64) -> Config {
        let mut c = Config::default();
        c.controller.outer_mode = mode;
        c.controller.law = mode.name().into();
        c.scenario.duration_s = Some(duration);
        c
    }

    fn only(cases: &[Case], name: &str) -> Vec<Case> {
        cases
            .iter()
            .filter(|c| c.fault == Fault::Clean || c.name == name)
            .cloned()
            .collect()
    }

    /// The quick campaign's velocity-loop case with `lookahead` (the default law until
    /// 2026-12-22): its 12 s runs pass it at every phase; 10 s runs (the steady window from 5 s,
    /// 2.5 s after the last stall) fail it without the velocity loop's recovery after a gap
    /// (`controller.dob.c1_recover` = C1) at the offsets 0, 4, 5 and 6 ms, where the recovery
    /// goes the long way round and is still in the window (the reason for `QUICK_DURATION_S`),
    /// and pass it with the recovery by less than 5 % of the tolerance. Each phase is the `sim --stall` run of its
    /// shifted times, and the plant and all-three case is listed as not emulated.
    #[test]
    fn the_quick_velocity_loop_case_passes_at_12_s_not_at_10() {
        let stalls_only = |d: f64| -> Vec<Case> {
            plan(d, true)
                .into_iter()
                .filter(|c| c.name == "clean" || c.name.starts_with("stall-"))
                .collect()
        };
        let c12 = cfg(OuterMode::Lookahead, QUICK_DURATION_S);
        let look = emulate(&c12, &stalls_only(QUICK_DURATION_S), 3, 13.0, || {}).unwrap();
        assert_eq!(look.not_emulated, vec!["stall-all-100ms".to_string()]);
        assert_eq!(look.cases.len(), 1);
        assert_eq!(look.cases[0].name, "stall-inner_loop-250ms");
        assert_eq!(look.cases[0].at_s, vec![1.5, 2.1, 2.7]);
        assert_eq!(look.cases[0].passed, 3, "{}", look.table());
        assert!(look.pass());
        let c10 = cfg(OuterMode::Lookahead, 10.0);
        let close = emulate(&c10, &stalls_only(10.0), 7, 1.0, || {}).unwrap();
        assert!(close.pass(), "{}", close.table());
        let worst = close.cases[0]
            .phases
            .iter()
            .filter_map(|p| p.tracking_delta_m)
            .fold(0.0, f64::max);
        assert!(worst > 0.95 * close.tolerance_m, "{}", close.table());
        let mut c10 = c10;
        c10.controller.dob.c1_recover = c10.controller.dob.c1;
        let short = emulate(&c10, &stalls_only(10.0), 7, 1.0, || {}).unwrap();
        let failing: Vec<usize> = short.cases[0]
            .phases
            .iter()
            .enumerate()
            .filter(|(_, p)| !p.pass)
            .map(|(i, _)| i)
            .collect();
        assert_eq!(failing, vec![0, 4, 5, 6], "{}", short.table());
        assert!(!short.pass());
        // Phase 5 is `sim --duration 10 --stall inner_loop:250@1.255,1.755,2.255 --set
        // controller.dob.c1_recover=2`.
        let stalls = sim::parse_stalls("inner_loop:250@1.255,1.755,2.255").unwrap();
        let m = run(&c10, &stalls).unwrap();
        assert_eq!(
            short.cases[0].phases[5].tracking_mean_m,
            Some(m.error.tracking_mean_m)
        );
        assert!(short.table().contains("3/7"), "{}", short.table());
    }

    /// Bit for bit the same campaign on one thread as on the pool.
    #[test]
    fn deterministic_whatever_the_threads() {
        let c = cfg(OuterMode::Lookahead, 6.0);
        let cases = only(&plan(6.0, false), "stall-outer_loop-100ms");
        let a = emulate(&c, &cases, 4, 13.0, || {}).unwrap();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let b = pool.install(|| emulate(&c, &cases, 4, 13.0, || {}).unwrap());
        assert_eq!(
            serde_json::to_string(&a).unwrap(),
            serde_json::to_string(&b).unwrap()
        );
    }

    #[test]
    fn a_selection_without_loop_stalls_is_an_error() {
        let cases = only(&plan(6.0, false), "kill-plant");
        assert!(matches!(
            emulate(&cfg(OuterMode::Lookahead, 6.0), &cases, 2, 13.0, || {}),
            Err(EmulateError::NothingToEmulate)
        ));
    }

    /// A diverging phase fails and is counted, not a panic: on the heart with `lookahead`
    /// and a drive that coasts in its safe state (`plant.brake_gain = 0`), the full campaign's
    /// three 250 ms velocity-loop stalls (at 20, 24, 28 s) shifted by 30 ms diverge (a stall
    /// that begins with the wheels spun up lets them coast on), the unshifted ones do not. With
    /// the default brake the same phase passes (`plant::watchdog`).
    #[test]
    fn a_diverging_phase_fails_and_is_counted() {
        let mut c = cfg(OuterMode::Lookahead, 80.0);
        c.scenario.path = "heart".into();
        let cases = only(&plan(80.0, false), "stall-inner_loop-250ms");
        let mut coast = c.clone();
        coast.plant.brake_gain = 0.0;
        // Since the velocity loop stopped taking the reference's jump at a restart as a
        // disturbance, the coasting stalls no longer diverge at 10 m (they reach 4.5 m): the
        // bound is lowered to 1 m so that they do, and are counted.
        coast.metrics.divergence_bound_m = 3.0;
        let e = emulate(&coast, &cases, 2, 30.0, || {}).unwrap();
        let p = &e.cases[0].phases;
        assert!(
            p.iter().all(|p| !p.pass && p.diverged_at_s.is_some()),
            "{}",
            e.table()
        );
        assert_eq!((e.runs_passed, e.runs_failed), (0, 2));
        assert!(e.table().contains("0/2"), "{}", e.table());
        let braked = emulate(&c, &cases, 2, 30.0, || {}).unwrap();
        assert_eq!(
            (braked.runs_passed, braked.runs_failed),
            (2, 0),
            "{}",
            braked.table()
        );
    }

    /// A reference run that diverges is an error naming it (the heart at 5 N·m diverges by
    /// itself).
    #[test]
    fn a_diverging_reference_is_reported() {
        let mut c = cfg(OuterMode::Lookahead, 10.0);
        c.scenario.path = "heart".into();
        c.robot.torque_limit_nm = Some(5.0);
        let cases = only(&plan(10.0, true), "stall-inner_loop-250ms");
        let e = emulate(&c, &cases, 1, 13.0, || {}).unwrap_err();
        assert!(
            e.to_string().contains("reference run (no stall) diverged"),
            "{e}"
        );
    }
}
