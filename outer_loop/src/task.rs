//! The position loop as a task: its schedule and safety rules ([`OuterGate`]), its reference
//! ([`Trajectory`]) and its law ([`PositionLaw`]) behind one step. The process
//! (`rt_shell::task::position`), the in-process simulator and lockstep all step the loop
//! through [`PositionTask::offer`], so the rule "decide, restart if the rule says so, then step
//! the law on the reference at the sample's time with the Δt of the samples' tick numbers" is
//! written once.

use crate::gate::{OuterDecision, OuterGate, OuterStep};
use crate::{Measured, PositionLaw, PositionOutput, Trajectory};

/// What became of a state offered to the loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PositionTick {
    /// Nothing to do with it.
    Skip,
    /// Anti-windup: the velocity loop is silent; the loop holds.
    Hold,
    /// Stepped: the gate's step (restart, Δt) and the law's output.
    Stepped(OuterStep, PositionOutput),
}

/// The position loop: gate, reference and law.
pub struct PositionTask {
    gate: OuterGate,
    path: Trajectory,
    law: Box<dyn PositionLaw>,
    /// Steps held because the velocity loop was not answering (anti-windup).
    pub held: u64,
    /// Warm restarts after such a gap.
    pub restarts: u64,
}

impl PositionTask {
    /// The loop with these rules, this reference and this law.
    pub fn new(gate: OuterGate, path: Trajectory, law: Box<dyn PositionLaw>) -> Self {
        PositionTask {
            gate,
            path,
            law,
            held: 0,
            restarts: 0,
        }
    }

    /// The newest state, tick `k` at time `t`, measured `m`, with `newest_torque` the tick the
    /// newest velocity-loop torque answers (None: none seen): the gate decides; on a step the
    /// law is warm-restarted first when the gate says so, then stepped on the reference at `t`
    /// with the Δt the gate gives.
    pub fn offer(
        &mut self,
        k: u64,
        t: f64,
        m: &Measured,
        newest_torque: Option<u64>,
    ) -> PositionTick {
        let step = match self.gate.next(k, newest_torque) {
            OuterDecision::Skip => return PositionTick::Skip,
            OuterDecision::Hold => {
                self.held += 1;
                return PositionTick::Hold;
            }
            OuterDecision::Step(step) => step,
        };
        PositionTick::Stepped(step, self.apply(&step, t, m))
    }

    /// The step path every driver shares: the law warm-restarted first when `step` says so,
    /// then stepped on the reference at time `t` and measurement `m` with the step's Δt.
    /// [`PositionTask::offer`] takes `step` from the gate; `replay resim` from the log, which
    /// records each decision.
    pub fn apply(&mut self, step: &OuterStep, t: f64, m: &Measured) -> PositionOutput {
        if step.restart {
            self.law.resume();
            self.restarts += 1;
        }
        let r = self.path.sample(t);
        self.law.step(t, &r, m, step.dt)
    }

    /// The reference the law follows.
    pub fn path(&self) -> &Trajectory {
        &self.path
    }

    /// The reference to send when the loop cannot step (its law's safe output).
    pub fn safe_output(&self) -> [f64; 2] {
        self.law.safe_output()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use msgs::config::{ClockMode, Config};

    /// The task is its gate then its law on the reference: the same decisions, the law's own
    /// output on a step, holds and restarts counted, the restart applied before the step.
    #[test]
    fn a_task_is_its_gate_then_its_law_on_the_reference() {
        let cfg = Config::from_toml_str("", "t", &[]).unwrap();
        let clock = ClockMode::Realtime;
        let mut task = PositionTask::new(
            OuterGate::from_config(&cfg, clock),
            Trajectory::of(&cfg),
            crate::law::build(&cfg).unwrap(),
        );
        let mut gate = OuterGate::from_config(&cfg, clock);
        let mut law = crate::law::build(&cfg).unwrap();
        let path = Trajectory::of(&cfg);
        let (mut holds, mut restarts) = (0, 0);
        // Steps with the velocity loop answering, then silent (hold), then back after a gap.
        let plan = [
            (0, None),
            (4, Some(3)),
            (8, Some(7)),
            (12, Some(7)),
            (40, Some(8)),
            (400, Some(399)),
            (404, Some(403)),
        ];
        for (k, torque) in plan {
            let t = k as f64 / cfg.rates.plant_hz as f64;
            let m = Measured {
                pose: [0.7 + 0.01 * k as f64, 1.2, 0.001 * k as f64],
                wheel_speed: [1.0, 1.1],
            };
            let got = task.offer(k, t, &m, torque);
            let want = match gate.next(k, torque) {
                OuterDecision::Skip => PositionTick::Skip,
                OuterDecision::Hold => {
                    holds += 1;
                    PositionTick::Hold
                }
                OuterDecision::Step(s) => {
                    if s.restart {
                        law.resume();
                        restarts += 1;
                    }
                    PositionTick::Stepped(s, law.step(t, &path.sample(t), &m, s.dt))
                }
            };
            assert_eq!(got, want, "tick {k}");
        }
        assert_eq!((task.held, task.restarts), (holds, restarts));
        assert!(holds > 0 && restarts > 0, "the plan holds and restarts");
        assert_eq!(task.safe_output(), law.safe_output());
        assert_eq!(task.path().sample(1.0), path.sample(1.0));
    }

    /// `apply` is the law's step on the reference at `t` after the restart the step asks for.
    #[test]
    fn apply_restarts_when_asked_then_steps_the_law_on_the_reference() {
        let cfg = Config::from_toml_str("", "t", &[]).unwrap();
        let mut task = PositionTask::new(
            OuterGate::from_config(&cfg, ClockMode::Lockstep),
            Trajectory::of(&cfg),
            crate::law::build(&cfg).unwrap(),
        );
        let mut law = crate::law::build(&cfg).unwrap();
        let path = Trajectory::of(&cfg);
        for k in 0..6u64 {
            let step = OuterStep {
                restart: k == 2,
                dt: 0.004,
            };
            let t = 0.004 * k as f64;
            let m = Measured {
                pose: [0.7 + 0.01 * k as f64, 1.2, 0.0],
                wheel_speed: [1.0, 1.0],
            };
            if step.restart {
                law.resume();
            }
            let want = law.step(t, &path.sample(t), &m, step.dt);
            assert_eq!(task.apply(&step, t, &m), want, "step {k}");
        }
        assert_eq!(task.restarts, 1);
    }
}
