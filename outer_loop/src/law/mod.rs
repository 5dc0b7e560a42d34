//! Plug-in position laws: the trait every law implements, and the registry that names them.
//!
//! Theory of operation. A law is a value that owns its state and is stepped by whoever runs
//! the position loop (the `outer_loop` process, `supervisor sim`, lockstep, `replay resim`,
//! `suite`, `report`): [`PositionLaw::step`] gets the time of the sample, the reference at it
//! (x_D, ẋ_D, ẍ_D), the measurement (pose and wheel speeds) and the interval Δt since the
//! previous step (from the samples' tick numbers, never the nominal period), and returns the
//! wheel-speed reference v_d for the velocity loop. [`PositionLaw::resume`] is called after a
//! gap (the loop was held or restarted); [`PositionLaw::safe_output`] is what the loop sends
//! when it must stop commanding motion. A law is pure: no clock, no I/O, no allocation in
//! `step`.
//!
//! A law's keys live in its own section `[controller.<name>]`, which its constructor parses
//! with [`Section`] (an unknown key, a wrong type, NaN or a value outside its range is an error
//! naming `controller.<name>.<key>`). Adding a law is one file with a [`LawEntry`] and one line
//! in [`LAWS`]; `controller.law = "<name>"` (or `--controller <name>`) selects it. The guide
//! is docs/WRITE_A_CONTROLLER.md, the worked example [`crate::pid`].

pub mod api;

pub use api::{documented_keys, KeyDoc, LawContext, LawEntry, LawError, PositionLaw, Section};

use crate::{Measured, PositionController, PositionOutput, RefSample};
use msgs::config::Config;

/// Every law, in the order the docs list them. Adding a law: one line here.
pub const LAWS: &[LawEntry] = &[
    crate::slip::ENTRY,
    crate::pid::ENTRY,
    paper("crab", "the paper's DOB law with the crab-angle advance, hold governor and cusp planner (beyond the paper)"),
    paper("lookahead", "the paper's DOB position law (24)–(27), look-ahead point as corrected (§7.3)"),
    paper("switch", "the paper's DOB position law with the switched singularity treatment (SPEC §4)"),
    paper("smc", "the sliding-mode baseline of SPEC §5 (both loops)"),
];

const fn paper(name: &'static str, summary: &'static str) -> LawEntry {
    LawEntry {
        name,
        summary,
        build: build_paper,
    }
}

/// The paper's family: `controller.kind`, `controller.outer_mode` and their typed sections
/// (the configuration has set them to match the name, `msgs::config`).
fn build_paper(ctx: LawContext) -> Result<Box<dyn PositionLaw>, LawError> {
    ctx.section.finish()?;
    Ok(Box::new(PositionController::from_config(ctx.cfg)))
}

impl PositionLaw for PositionController {
    /// The paper's laws sample the trajectory themselves (the cusp planner looks ahead on it);
    /// `r` is the same sample.
    fn step(&mut self, t: f64, _r: &RefSample, m: &Measured, dt: f64) -> PositionOutput {
        PositionController::step(self, t, m, dt)
    }

    fn resume(&mut self) {
        PositionController::resume(self)
    }
}

/// The registered names, comma-separated.
pub fn known() -> String {
    LAWS.iter().map(|l| l.name).collect::<Vec<_>>().join(", ")
}

/// The entry named `name`.
pub fn find(name: &str) -> Option<&'static LawEntry> {
    LAWS.iter().find(|l| l.name == name)
}

/// Builds `cfg`'s law (`controller.law`) from the registry.
pub fn build(cfg: &Config) -> Result<Box<dyn PositionLaw>, LawError> {
    build_from(LAWS, cfg)
}

/// Builds `cfg`'s law from `registry` (a test or a downstream crate can extend [`LAWS`] with
/// its own entries). Every `[controller.<name>]` section must belong to a law of `registry`.
pub fn build_from(registry: &[LawEntry], cfg: &Config) -> Result<Box<dyn PositionLaw>, LawError> {
    let names = || {
        registry
            .iter()
            .map(|l| l.name)
            .collect::<Vec<_>>()
            .join(", ")
    };
    if let Some(s) = cfg
        .controller
        .laws
        .keys()
        .find(|s| registry.iter().all(|l| l.name != s.as_str()))
    {
        return Err(LawError::UnknownSection {
            name: s.clone(),
            known: names(),
        });
    }
    let entry = registry
        .iter()
        .find(|l| l.name == cfg.controller.law)
        .ok_or_else(|| LawError::UnknownLaw {
            name: cfg.controller.law.clone(),
            known: names(),
        })?;
    (entry.build)(LawContext {
        cfg,
        section: Section::new(entry.name, cfg.controller.laws.get(entry.name)),
    })
}

/// Checks that `cfg`'s law builds (the loaders call it, so a bad section is a configuration
/// error before anything runs).
pub fn check(cfg: &Config) -> Result<(), LawError> {
    build(cfg).map(|_| ())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg(text: &str) -> Config {
        Config::from_toml_str(text, "test", &[]).unwrap()
    }

    #[test]
    fn every_law_builds_with_its_defaults_and_the_names_are_unique() {
        for l in LAWS {
            let c = cfg(&format!("[controller]\nlaw = \"{}\"", l.name));
            assert!(build(&c).is_ok(), "{}", l.name);
            assert_eq!(LAWS.iter().filter(|m| m.name == l.name).count(), 1);
            assert!(find(l.name).is_some());
        }
        assert!(find("nope").is_none());
        assert_eq!(Config::default().controller.law, "slip");
    }

    #[test]
    fn errors_name_the_law_the_section_and_the_key() {
        let e = |text: &str| build(&cfg(text)).err().unwrap().to_string();
        assert!(e("[controller]\nlaw = \"nope\"")
            .starts_with("controller.law: unknown law `nope` (known: slip, pid"));
        assert!(e("[controller.nope]\nx = 1").starts_with("controller.nope: no law of that name"));
        assert_eq!(
            e("[controller]\nlaw = \"pid\"\n[controller.pid]\nkp_per_s = 2\nzz = 1"),
            "controller.pid.zz: unknown key (allowed: lookahead_m, kp_per_s, ki_per_s2, integral_limit_m)"
        );
        assert_eq!(
            e("[controller]\nlaw = \"pid\"\n[controller.pid]\nkp_per_s = -1"),
            "controller.pid.kp_per_s: must be > 0, got -1"
        );
        assert_eq!(
            e("[controller]\nlaw = \"pid\"\n[controller.pid]\nkp_per_s = \"x\""),
            "controller.pid.kp_per_s: expected a number, found string"
        );
        assert_eq!(
            e("[controller]\nlaw = \"lookahead\"\n[controller.lookahead]\nl = 1"),
            "controller.lookahead.l: unknown key (allowed: none)"
        );
    }

    #[test]
    fn kind_and_outer_mode_select_the_paper_family() {
        let set = |k: &str, v: &str| msgs::config::Override {
            key: k.into(),
            value: v.into(),
        };
        let c =
            Config::from_toml_str("", "t", &[set("controller.outer_mode", "lookahead")]).unwrap();
        assert_eq!(c.controller.law, "lookahead");
        let c = Config::from_toml_str("", "t", &[set("controller.kind", "smc")]).unwrap();
        assert_eq!(
            (c.controller.law.as_str(), c.controller.kind),
            ("smc", msgs::config::ControllerKind::Smc)
        );
        let c = Config::from_toml_str("", "t", &[set("controller.law", "lookahead")]).unwrap();
        assert_eq!(c.controller.outer_mode, msgs::config::OuterMode::Lookahead);
        let c = cfg("[controller]\nkind = \"dob\"\nouter_mode = \"switch\"");
        assert_eq!(c.controller.law, "switch");
        // A section round-trips through the resolved configuration children are handed.
        let c = cfg("[controller]\nlaw = \"pid\"\n[controller.pid]\nkp_per_s = 3.0");
        let back = Config::from_toml_str(&c.to_toml(), "t", &[]).unwrap();
        assert_eq!(back, c);
        assert!(build(&back).is_ok());
    }

    /// The registry's names for `--help`, `check` as the loaders call it, and the paper family
    /// through the trait: the same commands as `PositionController` stepped directly, and a
    /// `resume` that reaches it (a pose that jumps across the gap is no motion).
    #[test]
    fn the_registry_lists_checks_and_steps_the_paper_family() {
        assert_eq!(known(), "slip, pid, crab, lookahead, switch, smc");
        assert!(check(&cfg(
            "[controller]\nlaw = \"pid\"\n[controller.pid]\nkp_per_s = 0"
        ))
        .is_err());
        assert!(check(&cfg("[controller]\nlaw = \"pid\"")).is_ok());

        let c = cfg("[controller]\nlaw = \"crab\"");
        let mut boxed = build(&c).unwrap();
        let mut direct = PositionController::from_config(&c);
        let traj = crate::trajectory::Trajectory::of(&c);
        let m = |k: usize| Measured {
            pose: [
                0.7 + 0.01 * k as f64,
                1.2 - 0.005 * k as f64,
                -0.02 * k as f64,
            ],
            wheel_speed: [2.0, 1.5],
        };
        for k in 0..5 {
            let t = 0.004 * k as f64;
            let a = boxed.step(t, &traj.sample(t), &m(k), 0.004);
            let b = direct.step(t, &m(k), 0.004);
            assert_eq!(a.v_d, b.v_d);
            assert_eq!(a.target, b.target);
        }
        let mut cold = PositionController::from_config(&c);
        for k in 0..5 {
            let t = 0.004 * k as f64;
            cold.step(t, &m(k), 0.004);
        }
        boxed.resume();
        direct.resume();
        let jumped = Measured {
            pose: [1.5, 0.4, 0.8],
            wheel_speed: [2.0, 1.5],
        };
        let t = 0.3;
        let a = boxed.step(t, &traj.sample(t), &jumped, 0.28);
        let b = direct.step(t, &jumped, 0.28);
        let not_resumed = cold.step(t, &jumped, 0.28);
        assert_eq!(a.v_d, b.v_d);
        assert_ne!(a.v_d, not_resumed.v_d);
    }
}
