//! Two control laws written outside the registries' crates, only against the law traits
//! (`outer_loop::law::PositionLaw`, `inner_loop::law::VelocityLaw`), as a researcher's crate
//! would: the integration tests run them in the simulator (tests/tests/law_plugin.rs) and, through
//! the binaries `outer_loop_ahead` and `inner_loop_wheel_p` (src/bin/), in the three-process
//! stack's lockstep.

use msgs::config::Config;
use outer_loop::law::{LawContext, LawEntry, LawError, PositionLaw, LAWS};
use outer_loop::{Measured, PositionOutput, RefSample};

/// Feedforward plus a proportional pull of the point `l` ahead of M to the point `l` ahead of D
/// along the reference (so that M itself is brought onto D): textbook, no slip model.
pub struct AheadP {
    l: f64,
    k: f64,
    r: f64,
    b: f64,
}

impl PositionLaw for AheadP {
    fn step(&mut self, _t: f64, r: &RefSample, m: &Measured, _dt: f64) -> PositionOutput {
        let (s, c) = m.pose[2].sin_cos();
        let p = [m.pose[0] + self.l * c, m.pose[1] + self.l * s];
        let speed = r.v[0].hypot(r.v[1]).max(1e-9);
        let u = [r.v[0] / speed, r.v[1] / speed];
        let along = u[0] * r.a[0] + u[1] * r.a[1];
        // D' = D + l·u and its rate D + l·(ẍ_D − (u·ẍ_D)u)/|ẋ_D|.
        let target = [r.p[0] + self.l * u[0], r.p[1] + self.l * u[1]];
        let du = [
            (r.a[0] - along * u[0]) / speed,
            (r.a[1] - along * u[1]) / speed,
        ];
        let e = [target[0] - p[0], target[1] - p[1]];
        let pd = [
            r.v[0] + self.l * du[0] + self.k * e[0],
            r.v[1] + self.l * du[1] + self.k * e[1],
        ];
        let fwd = c * pd[0] + s * pd[1];
        let yaw = (-s * pd[0] + c * pd[1]) / self.l;
        PositionOutput {
            v_d: [(fwd + self.b * yaw) / self.r, (fwd - self.b * yaw) / self.r],
            desired: r.p,
            target: r.p,
            e_p: e,
            d_hat: [0.0; 2],
        }
    }

    fn resume(&mut self) {}
}

pub fn build(mut ctx: LawContext) -> Result<Box<dyn PositionLaw>, LawError> {
    let l = ctx.section.f64("lookahead_m", 0.1, |x| x > 0.0, "> 0")?;
    let k = ctx.section.f64("gain_per_s", 3.0, |x| x > 0.0, "> 0")?;
    ctx.section.finish()?;
    Ok(Box::new(AheadP {
        l,
        k,
        r: ctx.cfg.robot.r,
        b: ctx.cfg.robot.b,
    }))
}

pub const ENTRY: LawEntry = LawEntry {
    name: "ahead_p",
    summary: "test: feedforward + P on the look-ahead point",
    build,
};

/// A textbook velocity law: the nominal model's inertia times a proportional pull of each
/// wheel's speed to its reference, no observer.
pub struct WheelP {
    k: f64,
    inertia: f64,
}

impl inner_loop::law::VelocityLaw for WheelP {
    fn step(&mut self, v: [f64; 2], v_d: [f64; 2], _dt: f64) -> inner_loop::VelocityOutput {
        let e = [v[0] - v_d[0], v[1] - v_d[1]];
        inner_loop::VelocityOutput {
            tau: [-self.inertia * self.k * e[0], -self.inertia * self.k * e[1]],
            e_v: e,
            d_hat: [0.0; 2],
        }
    }
    fn resume(&mut self) {}
}

pub fn wheel_p(cfg: &Config) -> Box<dyn inner_loop::law::VelocityLaw> {
    // m11 of SPEC §1's M with the nominal parameters: a wheel's own share of the inertia.
    Box::new(WheelP {
        k: 40.0,
        inertia: msgs::robot::coeffs(&cfg.robot).m11,
    })
}

pub const WHEEL_P: inner_loop::law::VelocityLawEntry = inner_loop::law::VelocityLawEntry {
    name: "wheel_p",
    summary: "a proportional wheel-speed law (test)",
    build: wheel_p,
};

/// The built-in position laws and [`ENTRY`].
pub fn position_registry() -> Vec<LawEntry> {
    LAWS.iter()
        .map(|e| LawEntry {
            name: e.name,
            summary: e.summary,
            build: e.build,
        })
        .chain([ENTRY])
        .collect()
}

/// The built-in velocity laws and [`WHEEL_P`].
pub fn velocity_registry() -> Vec<inner_loop::law::VelocityLawEntry> {
    inner_loop::law::VELOCITY_LAWS
        .iter()
        .map(|e| inner_loop::law::VelocityLawEntry {
            name: e.name,
            summary: e.summary,
            build: e.build,
        })
        .chain([WHEEL_P])
        .collect()
}
