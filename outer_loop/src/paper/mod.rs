//! The paper's family of position laws (SPEC §4–§5, see the crate root): the DOB law (24)–(27)
//! ([`DobPosition`]) and the SMC baseline ([`SmcPosition`]) on the geometry they share
//! ([`OuterGeometry`]), and the configured controller ([`PositionController`]) that adds, under a
//! torque limit, the hold-torque governor, the cusp planner and the v_d rate limit
//! ([`RateLimit`]).

mod blend;
mod dob;
#[cfg(test)]
mod fixtures;
mod geometry;
mod rate_limit;
mod smc;

pub use dob::DobPosition;
pub use geometry::OuterGeometry;
pub use rate_limit::RateLimit;
pub use smc::SmcPosition;

use crate::cusp;
use crate::governor::HoldGovernor;
use crate::{Measured, PositionOutput};
use msgs::config::{Config, ControllerKind};

/// The position law chosen by `controller.kind`.
#[derive(Debug, Clone)]
pub enum PaperLaw {
    /// (24)–(27).
    Dob(DobPosition),
    /// SPEC §5.
    Smc(SmcPosition),
}

/// The configured position controller: its law, and under a torque limit the hold-torque
/// governor and the v_d rate limit.
#[derive(Debug, Clone)]
pub struct PositionController {
    /// The law.
    pub law: PaperLaw,
    /// With `robot.torque_limit_nm`.
    pub limit: Option<RateLimit>,
    /// With `robot.torque_limit_nm`.
    pub governor: Option<HoldGovernor>,
    /// With `controller.cusp.enabled` (DOB law).
    pub cusp: Option<cusp::CuspPlanner>,
}

impl PositionController {
    /// Builds the configured controller.
    pub fn from_config(cfg: &Config) -> Self {
        let g = OuterGeometry::from_config(cfg);
        let c = &cfg.controller;
        let limit = cfg.actuator().torque_limit_nm;
        let trajectory = g.trajectory.clone();
        let law = match c.kind {
            ControllerKind::Dob => PaperLaw::Dob(
                DobPosition::new(g, c.dob.c2, c.dob.l2)
                    .with_approach_error(limit.map(|_| c.approach_error_m)),
            ),
            ControllerKind::Smc => PaperLaw::Smc(SmcPosition::new(
                g,
                c.smc.c_p,
                c.smc.k_p,
                c.smc.switching,
                c.smc.phi_p,
            )),
        };
        let cusp = (c.cusp.enabled && c.kind == ControllerKind::Dob && limit.is_some())
            .then(|| cusp::CuspPlanner::new(c.cusp, trajectory, cfg.robot, limit));
        PositionController {
            law,
            limit: RateLimit::from_config(cfg),
            governor: HoldGovernor::from_config(cfg),
            cusp,
        }
    }

    /// After a gap: the warm restart of the gate's `restart` rule (DOB: keep d̂_p, drop the
    /// sample before the gap; both: the crab estimate starts its differences again).
    pub fn resume(&mut self) {
        match &mut self.law {
            PaperLaw::Dob(c) => c.resume(),
            PaperLaw::Smc(c) => c.crab.resume(),
        }
        if let Some(g) = &mut self.governor {
            g.resume();
        }
        if let Some(p) = &mut self.cusp {
            p.resume();
        }
    }

    /// One step; see [`DobPosition::step`]. Under a torque limit v_d is governed (scaled to
    /// the hold-torque budget), replaced by the cusp planner's while it is in command
    /// ([`cusp`]), then rate-limited. The law steps every time, so that its state is current
    /// when the planner hands back.
    pub fn step(&mut self, t: f64, m: &Measured, dt: f64) -> PositionOutput {
        let mut o = match &mut self.law {
            PaperLaw::Dob(c) => c.step(t, m, dt),
            PaperLaw::Smc(c) => c.step(t, m, dt),
        };
        if let Some(g) = &mut self.governor {
            g.observe(m, dt);
            o.v_d = g.apply(o.v_d);
        }
        if let Some(p) = &mut self.cusp {
            let was = p.active();
            if let Some(v) = p.step(t, m.pose, m.wheel_speed, dt, o.v_d) {
                o.v_d = v;
            } else if was {
                // Handed back: the law drives in the direction of the heading that points along
                // the reference (the planner may have left the robot turned round).
                if let PaperLaw::Dob(c) = &mut self.law {
                    let rv = c.geometry.trajectory.sample(t).v;
                    let (sn, cs) = m.pose[2].sin_cos();
                    let want = if rv[0] * cs + rv[1] * sn >= 0.0 {
                        1.0
                    } else {
                        -1.0
                    };
                    c.take_direction(want);
                }
            }
        }
        if let Some(l) = &mut self.limit {
            o.v_d = l.apply(o.v_d, dt);
        }
        o
    }
}

#[cfg(test)]
mod tests {
    use super::fixtures::*;
    use super::*;
    use crate::crab::CrabAngle;
    use msgs::config::{OuterMode, Switching};

    /// Both laws, mode `crab`: a heading against the reference as it leaves its stop changes the
    /// drive direction at the first step; from then on the target is the blended D', which
    /// starts where P now is (e_P = 0) and eases back to the crab advance.
    #[test]
    fn both_laws_blend_after_a_change_of_direction() {
        let mut cfg = config(OuterMode::Crab, ControllerKind::Dob);
        cfg.scenario.path = "heart".into();
        let dt = 0.004;
        for kind in [ControllerKind::Dob, ControllerKind::Smc] {
            cfg.controller.kind = kind;
            let g = OuterGeometry::from_config(&cfg);
            let mut pc = PositionController::from_config(&cfg);
            let t0 = 20.5;
            let r = g.trajectory.sample(t0);
            let back = r.v[1].atan2(r.v[0]) + std::f64::consts::PI;
            let pose = [r.p[0] + 0.1, r.p[1] - 0.05, back];
            let first = pc.step(t0, &measured(pose), dt);
            assert!(
                (first.e_p[0].hypot(first.e_p[1])) < 1e-12,
                "{kind:?}: e_P {:?}",
                first.e_p
            );
            let t1 = t0 + dt;
            let next = pc.step(t1, &measured(pose), dt);
            let raw = g
                .crab_target(&g.trajectory.sample(t1), CrabAngle::default())
                .0;
            let moved = (next.target[0] - raw[0]).hypot(next.target[1] - raw[1]);
            assert!(
                moved > 1e-3,
                "{kind:?}: the blend still holds D' off its place"
            );
        }
    }

    /// `PositionController::step` is the law's step, rate-limited under a torque limit.
    #[test]
    fn position_controller_steps_the_law_then_limits() {
        let mut cfg = config(OuterMode::Lookahead, ControllerKind::Smc);
        let g = OuterGeometry::from_config(&cfg);
        let mut law = SmcPosition::new(g.clone(), 1.5, 0.3, Switching::Saturation, 0.05);
        let mut pc = PositionController::from_config(&cfg);
        assert!(pc.limit.is_none());
        let m = measured([1.5, 0.6, 0.4]);
        assert_eq!(pc.step(1.3, &m, 0.004), law.step(1.3, &m, 0.004));

        cfg.robot.torque_limit_nm = Some(1.0);
        let mut pc = PositionController::from_config(&cfg);
        let (mut gov, mut rl) = (pc.governor.unwrap(), pc.limit.unwrap());
        let max = rl.max_rate * 0.004;
        let mut law = SmcPosition::new(g.clone(), 1.5, 0.3, Switching::Saturation, 0.05);
        let (m1, m2) = (measured([0.7, 1.2, 0.0]), measured([0.2, 1.9, 2.0]));
        let first = pc.step(0.0, &m1, 0.004);
        gov.observe(&m1, 0.004);
        let want1 = rl.apply(gov.apply(law.step(0.0, &m1, 0.004).v_d), 0.004);
        assert_eq!(first.v_d, want1);
        let free = law.step(0.004, &m2, 0.004);
        let second = pc.step(0.004, &m2, 0.004);
        gov.observe(&m2, 0.004);
        let governed = gov.apply(free.v_d);
        assert!(gov.demand(free.v_d) > gov.budget, "the governor acts");
        assert_ne!(governed, free.v_d);
        let want2 = rl.apply(governed, 0.004);
        assert_eq!(second.v_d, want2);
        let step = (want2[0] - want1[0]).abs().max((want2[1] - want1[1]).abs());
        assert!(
            (step - max).abs() < 1e-12,
            "the rate limit acts: {step} vs {max}"
        );
        assert_eq!(second.e_p, free.e_p, "only v_d is limited");
        // resume restarts the governor's pose differences.
        pc.resume();
        assert_eq!(pc.governor.unwrap().estimates(), gov.estimates());
    }
}
