//! The law in the registry: its entry, the configuration it is built from (`[controller.slip]`),
//! and the stop planner around it under a torque limit.

use super::{Measured, RefSample, SlipLaw, SlipParams};
use crate::cusp::CuspPlanner;
use crate::law::api::{LawContext, LawEntry, LawError, PositionLaw};
use crate::trajectory::Trajectory;
use crate::PositionOutput;
use msgs::config::CuspParams;

/// The registry's entry: `controller.law = "slip"`, keys in `[controller.slip]`.
pub const ENTRY: LawEntry = LawEntry {
    name: "slip",
    summary: "the default: crab heading from the slip measured by the poses, point ahead in the world frame (beyond the paper)",
    build,
};

fn build(mut ctx: LawContext) -> Result<Box<dyn PositionLaw>, LawError> {
    let s = &mut ctx.section;
    let pos = |x: f64| x > 0.0;
    let p = SlipParams {
        lookahead_m: s.f64("lookahead_m", SlipParams::LOOKAHEAD_M, pos, "> 0")?,
        filter_s: s.f64("filter_s", SlipParams::FILTER_S, pos, "> 0")?,
        gain_per_s: s.f64("gain_per_s", SlipParams::GAIN_PER_S, pos, "> 0")?,
        approach_mps: s.f64("approach_mps", SlipParams::APPROACH_MPS, pos, "> 0")?,
        heading_gain_per_s: s.f64(
            "heading_gain_per_s",
            SlipParams::HEADING_GAIN_PER_S,
            pos,
            "> 0",
        )?,
        yaw_rate_max_rad_s: s.f64(
            "yaw_rate_max_rad_s",
            SlipParams::YAW_RATE_MAX_RAD_S,
            pos,
            "> 0",
        )?,
        wheel_accel_max: s.f64(
            "wheel_accel_max_rad_s2",
            SlipParams::WHEEL_ACCEL_MAX,
            pos,
            "> 0",
        )?,
        hold_share: s.f64(
            "hold_share",
            SlipParams::HOLD_SHARE,
            |x| x > 0.0 && x <= 1.0,
            "in (0, 1]",
        )?,
        flip_margin_rad: s.f64(
            "flip_margin_rad",
            SlipParams::FLIP_MARGIN_RAD,
            |x| (0.0..1.5).contains(&x),
            "in [0, 1.5)",
        )?,
    };
    let stop_planner = s.bool("stop_planner", true)?;
    ctx.section.finish()?;
    let cfg = ctx.cfg;
    let limit = cfg.actuator().torque_limit_nm;
    let law = SlipLaw::new(&cfg.robot, limit, p);
    // The stop planner at its own constants (`CuspParams::default()`, documented in
    // `cusp.rs`): `[controller.cusp]` tunes the `crab` law's copy, and the default law keeps
    // to its own keys.
    let planner = (stop_planner && limit.is_some())
        .then(|| CuspPlanner::new(CuspParams::default(), Trajectory::of(cfg), cfg.robot, limit));
    Ok(Box::new(Planned { law, planner }))
}

/// The law with, under a torque limit, the stop planner ([`crate::cusp`]): where the reference
/// ahead slows below what the slip lets M follow (a stop, a cusp, a turn on the spot), no
/// law that regulates a point near M can keep it on D within a motor's torque (the yaw rate it
/// asks is |η̇|/l); the planner plans M's motion over the next seconds instead, from the slip
/// measured so far, and hands back once the reference is fast again. Measured on the heart at
/// 20 N·m: 0.29 m max within ±2 s of the cusps and 35 mm after them, against 1.45 m and 2.54 m
/// without it (`--set controller.slip.stop_planner=false`).
struct Planned {
    law: SlipLaw,
    planner: Option<CuspPlanner>,
}

impl PositionLaw for Planned {
    fn step(&mut self, t: f64, r: &RefSample, m: &Measured, dt: f64) -> PositionOutput {
        let mut o = PositionLaw::step(&mut self.law, t, r, m, dt);
        if let Some(p) = &mut self.planner {
            let was = p.active();
            if let Some(v) = p.step(t, m.pose, m.wheel_speed, dt, o.v_d) {
                // The law steps all along (its slip estimate stays current); its rate limit
                // continues from the planner's command.
                o.v_d = v;
                self.law.v_prev = Some(v);
            } else if was {
                // Handed back: the heading reference restarts at the measured heading, as
                // after a gap (the planner has turned the robot its own way).
                self.law.resume();
            }
        }
        o
    }

    fn resume(&mut self) {
        self.law.resume();
        if let Some(p) = &mut self.planner {
            p.resume();
        }
    }
}

impl PositionLaw for SlipLaw {
    fn step(&mut self, _t: f64, r: &RefSample, m: &Measured, dt: f64) -> PositionOutput {
        let v_d = SlipLaw::step(self, r, m, dt);
        let (st, ct) = m.pose[2].sin_cos();
        let e = [r.p[0] - m.pose[0], r.p[1] - m.pose[1]];
        let [g_fwd, eta, _] = self.slip_estimate();
        PositionOutput {
            v_d,
            desired: r.p,
            target: r.p,
            e_p: [ct * e[0] + st * e[1], -st * e[0] + ct * e[1]],
            d_hat: [g_fwd, eta],
        }
    }

    fn resume(&mut self) {
        SlipLaw::resume(self)
    }
}
