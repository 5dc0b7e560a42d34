//! The velocity loop as a task: its schedule and safety rules ([`InnerGate`]) and its law
//! ([`VelocityController`]) behind one step. The process (`rt_shell::task::velocity`), the
//! in-process simulator and lockstep all step the loop through [`VelocityTask::offer`], so
//! the rule "decide, restart if the rule says so, then step the law with the Δt of the
//! samples' tick numbers" is written once.

use crate::gate::{InnerDecision, InnerGate, InnerStep, RefSample};
use crate::law::VelocityController;
use crate::VelocityOutput;

/// What became of a state offered to the loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum VelocityTick {
    /// Dropped (older than one already used, or not the loop's tick).
    Skip,
    /// Kept: the reference it needs is still to come.
    Wait,
    /// Stepped: the gate's step (reference used, Δt, stale, restart) and the law's output.
    Stepped(InnerStep, VelocityOutput),
}

/// The velocity loop: gate and law.
pub struct VelocityTask {
    gate: InnerGate,
    law: VelocityController,
    /// Warm restarts after a gap longer than the torque timeout (the gate's rule).
    pub restarts: u64,
    /// Steps taken on a zero reference because the newest was stale.
    pub stale_steps: u64,
}

impl VelocityTask {
    /// The loop with these rules and this law.
    pub fn new(gate: InnerGate, law: VelocityController) -> Self {
        VelocityTask {
            gate,
            law,
            restarts: 0,
            stale_steps: 0,
        }
    }

    /// The state of tick `k`, wheel speeds `v`, with `newest_ref` the newest reference held:
    /// the gate decides; on a step the law is warm-restarted first when the gate says so
    /// (after a gap the observer's memory no longer describes the plant), then stepped on the
    /// reference and Δt the gate gives.
    pub fn offer(&mut self, k: u64, v: [f64; 2], newest_ref: Option<RefSample>) -> VelocityTick {
        let step = match self.gate.next(k, newest_ref) {
            InnerDecision::Skip => return VelocityTick::Skip,
            InnerDecision::Wait => return VelocityTick::Wait,
            InnerDecision::Step(step) => step,
        };
        VelocityTick::Stepped(step, self.apply(&step, v))
    }

    /// The step path every driver shares: the law warm-restarted first when `step` says so,
    /// then stepped on wheel speeds `v` with its reference and Δt. [`VelocityTask::offer`]
    /// takes `step` from the gate; `replay resim` from the log, which records each decision.
    pub fn apply(&mut self, step: &InnerStep, v: [f64; 2]) -> VelocityOutput {
        if step.restart {
            self.law.resume();
            self.restarts += 1;
        }
        self.stale_steps += step.stale as u64;
        self.law.step(v, step.v_d, step.dt)
    }

    /// The torque to apply when the loop cannot step (its law's safe output).
    pub fn safe_output(&self) -> [f64; 2] {
        self.law.safe_output()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use msgs::config::{ClockMode, Config};

    fn task(clock: ClockMode) -> (Config, VelocityTask) {
        let cfg = Config::from_toml_str("", "t", &[]).unwrap();
        let t = VelocityTask::new(
            InnerGate::from_config(&cfg, clock),
            VelocityController::from_config(&cfg),
        );
        (cfg, t)
    }

    /// The task is its gate then its law: the same decisions, the law's own output on a step,
    /// a restart counted and applied before the step, stale steps counted.
    #[test]
    fn a_task_is_its_gate_then_its_law() {
        let (cfg, mut task) = task(ClockMode::Realtime);
        let mut gate = InnerGate::from_config(&cfg, ClockMode::Realtime);
        let mut law = VelocityController::from_config(&cfg);
        let r = Some(RefSample {
            state_seq: 0,
            v_ref: [2.0, 1.0],
        });
        // Ticks 0..3, then a gap past the torque timeout, then a tick whose reference is stale.
        for (k, r) in [
            (0, r),
            (1, r),
            (2, None),
            (3, r),
            (400, r),
            (401, r),
            (402, r),
        ] {
            let v = [0.1 * k as f64, -0.05 * k as f64];
            let got = task.offer(k, v, r);
            let want = match gate.next(k, r) {
                InnerDecision::Skip => VelocityTick::Skip,
                InnerDecision::Wait => VelocityTick::Wait,
                InnerDecision::Step(s) => {
                    if s.restart {
                        law.resume();
                    }
                    VelocityTick::Stepped(s, law.step(v, s.v_d, s.dt))
                }
            };
            assert_eq!(got, want, "tick {k}");
        }
        assert_eq!(
            task.restarts, 1,
            "the gap past the torque timeout restarts once"
        );
        assert!(
            task.stale_steps >= 1,
            "the steps on a stale reference are counted"
        );
        assert_eq!(task.safe_output(), law.safe_output());
    }

    /// `apply` is the law's step after the restart the step asks for, and counts it.
    #[test]
    fn apply_restarts_when_asked_then_steps_the_law() {
        let (cfg, mut task) = task(ClockMode::Lockstep);
        let mut law = VelocityController::from_config(&cfg);
        let mut step = InnerStep {
            v_d: [1.5, -0.5],
            v_ref_state_seq: 0,
            stale: false,
            restart: false,
            dt: 0.001,
        };
        for k in 0..6 {
            step.restart = k == 3;
            step.stale = k == 4;
            let v = [0.2 * k as f64, 0.1];
            if step.restart {
                law.resume();
            }
            assert_eq!(
                task.apply(&step, v),
                law.step(v, step.v_d, step.dt),
                "step {k}"
            );
        }
        assert_eq!((task.restarts, task.stale_steps), (1, 1));
    }
}
