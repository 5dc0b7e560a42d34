//! Plug-in velocity laws: the trait every velocity (inner-loop) law implements, and the
//! registry that names them.
//!
//! Theory of operation. As a position law (`outer_loop::law`), a velocity law is a value that
//! owns its state and is stepped by whoever runs the velocity loop (the `inner_loop` process,
//! `supervisor sim`, lockstep, `replay resim`): [`VelocityLaw::step`] gets the measured wheel
//! speeds, the wheel-speed reference in force and the interval Δt since the previous step (from
//! the samples' tick numbers), and returns the torque. [`VelocityLaw::resume`] is called after a
//! gap; [`VelocityLaw::safe_output`] is the torque the loop sends when it must stop commanding
//! (zero: the plant's drive then brakes). Pure: no clock, no I/O, no allocation in `step`.
//!
//! `controller.velocity_law = "<name>"` selects a law of [`VELOCITY_LAWS`]; absent, the law is
//! `controller.kind`'s (`dob`, `smc`). Adding a law is one file with a [`VelocityLawEntry`] and
//! one line in [`VELOCITY_LAWS`]; a program of its own can pass a longer registry to
//! [`build_from`].

use crate::velocity::{DobVelocity, SmcVelocity, VelocityOutput};
use msgs::config::Config;

/// A velocity (inner-loop) law.
pub trait VelocityLaw: Send {
    /// One step: measured wheel speeds `v`, reference `v_d` (rad/s), `dt` the interval since
    /// the previous step's sample (s; ignored at the first).
    fn step(&mut self, v: [f64; 2], v_d: [f64; 2], dt: f64) -> VelocityOutput;
    /// After a gap (the loop was stalled or the reference went stale): take no difference
    /// across it.
    fn resume(&mut self);
    /// The torque the loop sends when it must stop commanding, N·m.
    fn safe_output(&self) -> [f64; 2] {
        [0.0; 2]
    }
}

impl VelocityLaw for DobVelocity {
    fn step(&mut self, v: [f64; 2], v_d: [f64; 2], dt: f64) -> VelocityOutput {
        DobVelocity::step(self, v, v_d, dt)
    }
    fn resume(&mut self) {
        DobVelocity::resume(self);
    }
}

impl VelocityLaw for SmcVelocity {
    fn step(&mut self, v: [f64; 2], v_d: [f64; 2], dt: f64) -> VelocityOutput {
        SmcVelocity::step(self, v, v_d, dt)
    }
    /// A static law: nothing to forget.
    fn resume(&mut self) {}
}

/// One registered velocity law.
pub struct VelocityLawEntry {
    /// Its name, as `controller.velocity_law` (or `controller.kind`) spells it.
    pub name: &'static str,
    /// One line for `--help` and the docs.
    pub summary: &'static str,
    /// Builds it from a validated configuration (the nominal robot `cfg.robot`, its torque
    /// limit, the law's keys).
    pub build: fn(&Config) -> Box<dyn VelocityLaw>,
}

fn dob(cfg: &Config) -> Box<dyn VelocityLaw> {
    let c = &cfg.controller.dob;
    Box::new(
        DobVelocity::new(cfg.robot, c.c1, c.l1, cfg.actuator().torque_limit_nm)
            .with_recovery(c.c1_recover),
    )
}

fn smc(cfg: &Config) -> Box<dyn VelocityLaw> {
    let c = &cfg.controller.smc;
    Box::new(SmcVelocity::new(
        cfg.robot,
        c.c_v,
        c.k_v,
        c.switching,
        c.phi_v,
        cfg.actuator().torque_limit_nm,
    ))
}

/// The velocity laws `controller.velocity_law` can name.
pub const VELOCITY_LAWS: &[VelocityLawEntry] = &[
    VelocityLawEntry {
        name: "dob",
        summary: "the paper's velocity law with disturbance observer, (19)–(20) (`[controller.dob]` c1, l1, c1_recover)",
        build: dob,
    },
    VelocityLawEntry {
        name: "smc",
        summary: "the sliding-mode baseline of SPEC §5 (`[controller.smc]` c_v, k_v, switching, phi_v)",
        build: smc,
    },
];

/// `controller.velocity_law` names no law of the registry.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("controller.velocity_law: unknown law `{name}` (known: {known})")]
pub struct UnknownVelocityLaw {
    /// The name given.
    pub name: String,
    /// The registered names, comma-separated.
    pub known: String,
}

/// The name of the configured velocity law.
pub fn name_of(cfg: &Config) -> &str {
    cfg.controller
        .velocity_law
        .as_deref()
        .unwrap_or(cfg.controller.kind.name())
}

/// Builds the configured velocity law from [`VELOCITY_LAWS`].
pub fn build(cfg: &Config) -> Result<Box<dyn VelocityLaw>, UnknownVelocityLaw> {
    build_from(VELOCITY_LAWS, cfg)
}

/// Builds the configured velocity law from `registry`.
pub fn build_from(
    registry: &[VelocityLawEntry],
    cfg: &Config,
) -> Result<Box<dyn VelocityLaw>, UnknownVelocityLaw> {
    let name = name_of(cfg);
    registry
        .iter()
        .find(|e| e.name == name)
        .map(|e| (e.build)(cfg))
        .ok_or_else(|| UnknownVelocityLaw {
            name: name.to_string(),
            known: registry
                .iter()
                .map(|e| e.name)
                .collect::<Vec<_>>()
                .join(", "),
        })
}

/// Checks that the configured velocity law exists (the config loader calls it).
pub fn check(cfg: &Config) -> Result<(), UnknownVelocityLaw> {
    build(cfg).map(|_| ())
}

/// The configured velocity law ([`build`]: `controller.velocity_law`, else
/// `controller.kind`'s), as the loop steps it.
pub struct VelocityController {
    law: Box<dyn VelocityLaw>,
}

impl VelocityController {
    /// Builds the configured law with the nominal robot parameters.
    ///
    /// # Panics
    /// When `controller.velocity_law` names no registered law: the loaders check it first
    /// ([`check`]), so only a configuration made in code can get here.
    pub fn from_config(cfg: &Config) -> Self {
        let law =
            build(cfg).unwrap_or_else(|e| panic!("a configuration the loader did not check: {e}"));
        VelocityController { law }
    }

    /// Steps `law` (one outside the registry, say).
    pub fn with_law(law: Box<dyn VelocityLaw>) -> Self {
        VelocityController { law }
    }

    /// After a gap: the warm restart of the gate's `restart` rule (DOB: keep d̂_v, drop the
    /// sample before the gap; SMC: nothing to do, it has no state).
    pub fn resume(&mut self) {
        self.law.resume();
    }

    /// One step; see [`VelocityLaw::step`].
    pub fn step(&mut self, v: [f64; 2], v_d: [f64; 2], dt: f64) -> VelocityOutput {
        self.law.step(v, v_d, dt)
    }

    /// The torque the loop sends when it must stop commanding.
    pub fn safe_output(&self) -> [f64; 2] {
        self.law.safe_output()
    }
}

impl std::fmt::Debug for VelocityController {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("VelocityController")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use msgs::config::ControllerKind;

    /// A law of its own with a safe output that is not zero (a holding brake).
    struct Braking;

    impl VelocityLaw for Braking {
        fn step(&mut self, _v: [f64; 2], _v_d: [f64; 2], _dt: f64) -> VelocityOutput {
            VelocityOutput::default()
        }
        fn resume(&mut self) {}
        fn safe_output(&self) -> [f64; 2] {
            [-2.5, 3.5]
        }
    }

    /// The controller hands on its law's safe output, and says what it is when printed.
    #[test]
    fn the_controller_sends_its_laws_safe_output() {
        let c = VelocityController::with_law(Box::new(Braking));
        assert_eq!(c.safe_output(), [-2.5, 3.5]);
        assert_eq!(format!("{c:?}"), "VelocityController");
    }

    /// The registry builds `controller.kind`'s law when no name is given, the named one
    /// otherwise, bit for bit the controller built directly; an unknown name is one line that
    /// lists the known ones.
    #[test]
    fn the_registry_builds_the_named_law() {
        let mut cfg = Config::default();
        let (v, v_d) = ([1.0, 2.0], [1.5, 1.0]);
        let direct = |cfg: &Config| match cfg.controller.kind {
            ControllerKind::Dob => dob(cfg).step(v, v_d, 0.001),
            ControllerKind::Smc => smc(cfg).step(v, v_d, 0.001),
        };
        for kind in [ControllerKind::Dob, ControllerKind::Smc] {
            cfg.controller.kind = kind;
            let mut l = build(&cfg).unwrap();
            assert_eq!(l.step(v, v_d, 0.001), direct(&cfg));
            assert_eq!(l.safe_output(), [0.0; 2]);
        }
        cfg.controller.kind = ControllerKind::Dob;
        cfg.controller.velocity_law = Some("smc".into());
        let mut l = build(&cfg).unwrap();
        cfg.controller.kind = ControllerKind::Smc;
        assert_eq!(l.step(v, v_d, 0.001), direct(&cfg));
        cfg.controller.velocity_law = Some("pi".into());
        let e = build(&cfg).err().unwrap();
        assert_eq!(
            e.to_string(),
            "controller.velocity_law: unknown law `pi` (known: dob, smc)"
        );
        assert!(check(&cfg).is_err());
    }
}
