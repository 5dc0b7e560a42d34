//! The one configuration file of the stack, shared by every process.
//!
//! Theory of operation: a TOML document is parsed into a [`toml::Table`], the command line's
//! `--set dotted.key=value` overrides are written into that table, and only then is it
//! deserialised (serde, `deny_unknown_fields` everywhere) and checked by [`Config::validate`].
//! Every error names the origin (the file, the embedded default or the `--set` that caused it) and
//! the dotted key, on one line. Parsing is pure: the caller reads the file.
//!
//! Every field has a default; the defaults are the paper's oval scenario (SPEC §6) under all of
//! SPEC §2, so an empty file is the embedded default. Units are in the key names.

use serde::{Deserialize, Serialize};
use std::fmt;

/// Longest run accepted, in plant ticks (about 28 h at 1 kHz): every tick's trace row is kept
/// in memory for the metrics (96 B each).
pub const MAX_TICKS: u64 = 100_000_000;

/// The longest any `*_ms` timeout or interval of the configuration may be (10 minutes): every
/// one is a safety or liveness bound, and time arithmetic on them stays far from overflow.
pub const MAX_TIMEOUT_MS: u32 = 600_000;

/// The fastest rate `rates.plant_hz` may be, Hz (a 10 µs tick).
pub const MAX_RATE_HZ: u32 = 100_000;

/// The plant's torque timeout when `plant.torque_timeout_ms` is absent (and two inner periods
/// are shorter), ms. Short on purpose: a SIGKILLed velocity loop leaves the plant on its last
/// torque for at most this long (2 ticks at 1 kHz), whether or not the supervisor has noticed.
pub const DEFAULT_TORQUE_TIMEOUT_MS: u32 = 2;

/// The velocity loop's stale-reference limit when `controller.stale_ref_ms` is absent (and two
/// outer periods are shorter), ms.
pub const DEFAULT_STALE_REF_MS: u32 = 50;

/// The default position law (`controller.law`).
pub const DEFAULT_LAW: &str = "slip";

/// The laws of the paper's family, named by their outer mode (and `smc`): giving one sets
/// `controller.kind` and `controller.outer_mode` to match.
pub const PAPER_LAWS: [&str; 4] = ["crab", "lookahead", "switch", "smc"];

/// The typed sub-tables of `[controller]`; any other sub-table is a law's own section.
const CONTROLLER_TABLES: [&str; 5] = ["dob", "smc", "crab", "cusp", "laws"];

/// Name used as the origin of the embedded default configuration.
pub const EMBEDDED: &str = "<embedded default>";

/// A configuration error: where it came from, which key, what is wrong. Displayed on one line.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub struct ConfigError {
    /// The file name, [`EMBEDDED`], or `--set KEY=VALUE` when an override caused it.
    pub origin: String,
    /// Dotted key, e.g. `plant.slip_scale`; empty when the document itself is malformed.
    pub key: String,
    /// What is wrong, on one line.
    pub message: String,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.origin.is_empty() && self.key.is_empty() {
            write!(f, "{}", self.message)
        } else if self.key.is_empty() {
            write!(f, "{}: {}", self.origin, self.message)
        } else {
            write!(f, "{}: {}: {}", self.origin, self.key, self.message)
        }
    }
}

/// The two scenarios of the paper (SPEC §6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum ScenarioKind {
    /// (34): x_D = 1 + sin t, y_D = cos t; start (0.7, 1.2, 0); 20 s.
    #[default]
    Oval,
    /// (35) with correction §7.4; start (−1.2, 4, 0); 80 s (two laps).
    Heart,
}

impl ScenarioKind {
    /// Stable lower-case name, as in the config file and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            ScenarioKind::Oval => "oval",
            ScenarioKind::Heart => "heart",
        }
    }
    /// Start pose (x, y, θ) of SPEC §6, in m, m, rad.
    pub fn start_pose(self) -> [f64; 3] {
        match self {
            ScenarioKind::Oval => [0.7, 1.2, 0.0],
            ScenarioKind::Heart => [-1.2, 4.0, 0.0],
        }
    }
    /// Run length of SPEC §6, in s.
    pub fn default_duration_s(self) -> f64 {
        match self {
            ScenarioKind::Oval => 20.0,
            ScenarioKind::Heart => 80.0,
        }
    }
}

/// Which controller pair runs: the paper's observer-based one or the SMC baseline (SPEC §5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum ControllerKind {
    /// Disturbance-observer controllers (16)–(27).
    #[default]
    Dob,
    /// Sliding-mode baseline (SPEC §5).
    Smc,
}

impl ControllerKind {
    /// Stable lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            ControllerKind::Dob => "dob",
            ControllerKind::Smc => "smc",
        }
    }
}

/// How the outer loop avoids the singularity of h (SPEC §4, correction §7.3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum OuterMode {
    /// Control a point P at `lookahead_m` ahead of M, with the reference advanced by the same.
    #[default]
    Lookahead,
    /// Closest reading of (28): |e_p1| < γ is replaced by sign(e_p1)·γ inside h.
    Switch,
    /// Beyond the paper (SPEC §4): `lookahead` with the advance rotated by the estimated crab
    /// angle, so that M itself (not only P) tracks D under lateral slip.
    Crab,
}

impl OuterMode {
    /// Stable lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            OuterMode::Lookahead => "lookahead",
            OuterMode::Switch => "switch",
            OuterMode::Crab => "crab",
        }
    }
}

/// Switching function of the SMC baseline.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Switching {
    /// Pure sign function: chatters, like the paper's baseline.
    #[default]
    Sign,
    /// Boundary layer: sat(s/φ) with the `phi_*` widths.
    Saturation,
}

impl Switching {
    /// The switching function of both SMC laws: `sign(s)` (0 at 0) or `sat(s/φ)`.
    pub fn apply(self, s: f64, phi: f64) -> f64 {
        match self {
            Switching::Sign => {
                if s > 0.0 {
                    1.0
                } else if s < 0.0 {
                    -1.0
                } else {
                    0.0
                }
            }
            Switching::Saturation => (s / phi).clamp(-1.0, 1.0),
        }
    }
}

/// Clock of a multi-process run (DESIGN "Two clocks").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum ClockMode {
    /// Wall-clock time, loops at their rates.
    #[default]
    Realtime,
    /// Simulated time; every hand-off is waited for; deterministic.
    Lockstep,
}

impl ClockMode {
    /// Stable lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            ClockMode::Realtime => "realtime",
            ClockMode::Lockstep => "lockstep",
        }
    }
}

/// `[scenario]`: which reference, for how long, from where.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ScenarioConfig {
    /// `scenario.path`: a built-in (`oval`, `heart`, `circle`, `figure8`, `lane_change`,
    /// `sine_lane`, `rounded_rect`, `random`) or a CSV file (`t,x,y[,vx,vy[,ax,ay]]`, module
    /// doc of the `paths` crate). `scenario.name` is accepted as its old spelling.
    pub path: String,
    /// `scenario.path_csv`: a file's text, filled in by the loader when `path` names a file, so
    /// that every process and every log holds the samples themselves, not a file name. When
    /// present it is the path (`path` is then only its name).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub path_csv: Option<String>,
    /// `scenario.duration_s`: run length in s; absent = the path's own (oval 20 s, heart 80 s,
    /// the other built-ins 30 s, a file its last t).
    pub duration_s: Option<f64>,
    /// `scenario.start_pose`: the robot's start pose [x, y, θ] (m, m, rad); absent = the
    /// path's own (oval and heart, SPEC §6), else on the path's tangent at t = 0 moved by
    /// `start_offset`.
    pub start_pose: Option<[f64; 3]>,
    /// `scenario.start_offset`: [along the tangent m, to its left m, heading rad] of the
    /// default start of a path without its own start pose.
    pub start_offset: [f64; 3],
    /// `[scenario.circle]`: the built-in's parameters (`paths::Path::resolve`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub circle: Option<toml::Table>,
    /// `[scenario.figure8]`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub figure8: Option<toml::Table>,
    /// `[scenario.lane_change]`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lane_change: Option<toml::Table>,
    /// `[scenario.sine_lane]`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sine_lane: Option<toml::Table>,
    /// `[scenario.rounded_rect]`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rounded_rect: Option<toml::Table>,
    /// `[scenario.random]`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub random: Option<toml::Table>,
}

impl Default for ScenarioConfig {
    fn default() -> Self {
        ScenarioConfig {
            path: "oval".into(),
            path_csv: None,
            duration_s: None,
            start_pose: None,
            start_offset: [0.0; 3],
            circle: None,
            figure8: None,
            lane_change: None,
            sine_lane: None,
            rounded_rect: None,
            random: None,
        }
    }
}

impl ScenarioConfig {
    /// The paper's scenario this is, if it is one (`oval` or `heart` by name).
    pub fn paper(&self) -> Option<ScenarioKind> {
        match (self.path.as_str(), &self.path_csv) {
            ("oval", None) => Some(ScenarioKind::Oval),
            ("heart", None) => Some(ScenarioKind::Heart),
            _ => None,
        }
    }

    /// Resolves the path: the embedded file text when present, else a built-in with its
    /// `[scenario.<name>]` parameters. Pure: a file must have been read into `path_csv` (the
    /// loader does it); a name that is neither a built-in nor loaded is an error.
    pub fn resolve(&self) -> Result<paths::Path, paths::PathError> {
        if let Some(text) = &self.path_csv {
            return paths::Path::from_csv(&self.path, text);
        }
        let mut params = toml::Table::new();
        for (name, t) in [
            ("circle", &self.circle),
            ("figure8", &self.figure8),
            ("lane_change", &self.lane_change),
            ("sine_lane", &self.sine_lane),
            ("rounded_rect", &self.rounded_rect),
            ("random", &self.random),
        ] {
            if let Some(t) = t {
                params.insert(name.into(), toml::Value::Table(t.clone()));
            }
        }
        paths::Path::resolve(&self.path, Some(&params), &mut |_| {
            Err("not a built-in, and no file was loaded for it".into())
        })
    }

    /// Whether `path` names a file rather than a built-in.
    pub fn names_a_file(&self) -> bool {
        paths::Path::builtin_names().all(|b| b != self.path)
    }
}

/// `[robot]`: the nominal parameters of SPEC §1 (what the controllers know).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RobotParams {
    /// `robot.m_g`: platform mass mG, kg.
    pub m_g: f64,
    /// `robot.m_w`: wheel mass mw, kg.
    pub m_w: f64,
    /// `robot.i_g`: platform yaw inertia IG, kg·m².
    pub i_g: f64,
    /// `robot.i_w`: wheel spin inertia Iw, kg·m².
    pub i_w: f64,
    /// `robot.i_d`: wheel diametral inertia ID, kg·m².
    pub i_d: f64,
    /// `robot.a`: distance from M to the centre of mass G, m.
    pub a: f64,
    /// `robot.b`: half the track width, m.
    pub b: f64,
    /// `robot.r`: wheel radius, m.
    pub r: f64,
    /// `robot.torque_limit_nm`: the motors' symmetric wheel-torque limit, N·m; absent = none
    /// (the paper's cases). The plant applies no more than it, as a motor would; both loops
    /// read this one value: the velocity loop saturates its command and feeds its observer the
    /// torque applied, the position loop asks for no more acceleration than it gives.
    /// `robot.torque_limit_nm` is accepted as its old spelling.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub torque_limit_nm: Option<f64>,
}

impl Default for RobotParams {
    fn default() -> Self {
        RobotParams {
            m_g: 10.0,
            m_w: 2.0,
            i_g: 4.0,
            i_w: 0.1,
            i_d: 0.05,
            a: 0.2,
            b: 0.3,
            r: 0.15,
            torque_limit_nm: None,
        }
    }
}

impl RobotParams {
    /// The same robot with every mass and inertia multiplied by `1 + uncertainty` (SPEC §2);
    /// geometry (a, b, r) is unchanged.
    pub fn with_mass_scale(self, uncertainty: f64) -> Self {
        let k = 1.0 + uncertainty;
        RobotParams {
            m_g: self.m_g * k,
            m_w: self.m_w * k,
            i_g: self.i_g * k,
            i_w: self.i_w * k,
            i_d: self.i_d * k,
            ..self
        }
    }
}

/// `[plant]`: the emulated robot's test conditions (SPEC §2) and its integrator.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlantConfig {
    /// `plant.uncertainty`: fraction by which the plant's masses and inertias exceed the nominal
    /// ones (0.2 = +20 %, −0.2 = −20 %). Must be > −1.
    pub uncertainty: f64,
    /// `plant.slip_scale`: factor on the slip signals (0 = no slip, 1 = SPEC §2).
    pub slip_scale: f64,
    /// `plant.disturbance_scale`: factor on τ_d (0 = none, 1 = SPEC §2).
    pub disturbance_scale: f64,
    /// `plant.substeps`: RK4 steps per plant tick (integration step = tick / substeps).
    pub substeps: u32,
    /// `plant.torque_timeout_ms`: the plant leaves the torque to its safe-state brake
    /// (`safe_speed_rad_s`, `brake_gain`) and raises its safe-state flag
    /// when the newest torque answers a state older than this (simulated time, from the tick
    /// numbers, so it means the same at every plant rate), ms; at least one inner period.
    /// Absent: [`DEFAULT_TORQUE_TIMEOUT_MS`] or two inner periods, whichever is longer
    /// ([`Config::torque_timeout_ticks`]).
    pub torque_timeout_ms: Option<u32>,
    /// `plant.safe_speed_rad_s`: in the safe state the drive lets a wheel coast up
    /// to this speed and brakes what it turns faster (`plant::watchdog`), rad/s; ≥ 0 (0: brake
    /// every wheel to a stop). The same in a latched SAFE (a loop died).
    pub safe_speed_rad_s: f64,
    /// `plant.brake_gain`: the safe state's braking torque per rad/s of wheel speed above the
    /// safe speed, N·m·s/rad (capped at `robot.torque_limit_nm` when set); ≥ 0, 0 = coast
    /// (exactly zero torque).
    pub brake_gain: f64,
}

impl Default for PlantConfig {
    fn default() -> Self {
        PlantConfig {
            uncertainty: 0.2,
            slip_scale: 1.0,
            disturbance_scale: 1.0,
            substeps: 1,
            torque_timeout_ms: None,
            safe_speed_rad_s: 30.0,
            brake_gain: 20.0,
        }
    }
}

/// `[rates]` (defined with the tick schedule it sets).
pub use crate::schedule::Rates;

/// `[controller.dob]`: gains of the observer-based controllers (SPEC §3–§4).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DobGains {
    /// `controller.dob.c1`: inner error decay rate C1, 1/s.
    pub c1: f64,
    /// `controller.dob.l1`: inner observer gain L1, 1/s.
    pub l1: f64,
    /// `controller.dob.c2`: outer error decay rate C2, 1/s.
    pub c2: f64,
    /// `controller.dob.l2`: outer observer gain L2, 1/s.
    pub l2: f64,
}

impl Default for DobGains {
    fn default() -> Self {
        DobGains {
            c1: 2.0,
            l1: 200.0,
            c2: 2.0,
            l2: 300.0,
        }
    }
}

/// `[controller.smc]`: gains of the sliding-mode baseline (SPEC §5).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SmcGains {
    /// `controller.smc.c_p`: outer linear reaching rate, 1/s (same role as C2).
    pub c_p: f64,
    /// `controller.smc.c_v`: inner linear reaching rate, 1/s (same role as C1).
    pub c_v: f64,
    /// `controller.smc.k_p`: outer switching gain K_p, m/s (bounds |d_p| of (22)).
    pub k_p: f64,
    /// `controller.smc.k_v`: inner switching gain K_v, rad/s² (bounds |d_v|).
    pub k_v: f64,
    /// `controller.smc.switching`: `sign` (chattering) | `saturation` (boundary layer).
    pub switching: Switching,
    /// `controller.smc.phi_p`: outer boundary-layer width, m (saturation only).
    pub phi_p: f64,
    /// `controller.smc.phi_v`: inner boundary-layer width, rad/s (saturation only).
    pub phi_v: f64,
}

impl Default for SmcGains {
    fn default() -> Self {
        SmcGains {
            c_p: 2.0,
            c_v: 50.0,
            k_p: 1.0,
            k_v: 50.0,
            switching: Switching::Sign,
            phi_p: 0.02,
            phi_v: 0.5,
        }
    }
}

/// `[controller.crab]`: the crab-angle estimate of outer mode `crab` (SPEC §4).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CrabParams {
    /// `controller.crab.tau_s`: time constant of the low-pass on M's body-frame velocity, s.
    pub tau_s: f64,
    /// `controller.crab.max_angle_rad`: the estimate is clipped to ± this, rad (< π/2).
    pub max_angle_rad: f64,
    /// `controller.crab.min_speed_mps`: below this filtered speed the estimate is held, m/s.
    pub min_speed_mps: f64,
    /// `controller.crab.full_speed_mps`: the rotation by α̂ is applied in full above this
    /// reference speed and faded out linearly down to v0 (`advance_min_speed_mps`), m/s.
    pub full_speed_mps: f64,
    /// `controller.crab.flip_angle_rad`: with the reference at full speed, α̂ follows M's
    /// velocity past ±`max_angle_rad` and the drive direction reverses when |α̂| passes this,
    /// rad, in (π/2, π]; π: never.
    pub flip_angle_rad: f64,
    /// `controller.crab.lead_filter_s`: the rotation uses α̂ + τ·ᾱ̇ (τ = `tau_s`), ᾱ̇ α̂'s
    /// rate low-passed over this time constant, s: cancels the lag τ·α̇ of the velocity filter
    /// where α changes steadily (the oval's α̇ = 1 rad/s). 0 = no lead.
    pub lead_filter_s: f64,
    /// `controller.crab.flip_blend_s`: where the drive direction changes at a stop of the
    /// reference, D' is first moved to P's new place and eased back with this time constant, s
    /// (bumpless: e_P and e_p1 do not jump through the singularity of h). 0 = jump.
    pub flip_blend_s: f64,
    /// `controller.crab.fade_s`: the rotation is faded in (out), smoothly over this time, once
    /// |e_P| < l and |α̂| < `fade_in_angle_rad` (once |e_P| > 2l), s: off track, as in a
    /// transient or after a stall, the law is `lookahead`'s. 0 = always applied.
    pub fade_s: f64,
    /// `controller.crab.fade_in_angle_rad`: the rotation fades in only while |α̂| (before the
    /// lead) is below this, rad: after a stall the robot coasts sideways, α̂ near ±90° describes
    /// the coast, and rotating D' by it sent e_p1 through 0. Positive; ≥ π = no such gate.
    pub fade_in_angle_rad: f64,
    /// `controller.crab.reverse_angle_rad`: when the reference starts moving, the drive
    /// direction reverses only if the reference points more than this from it, rad, in
    /// [π/2, π]: a reference across the heading (the heart's start) keeps the robot driving
    /// as it was. π/2 = the nearer direction.
    pub reverse_angle_rad: f64,
}

impl Default for CrabParams {
    fn default() -> Self {
        CrabParams {
            tau_s: 0.06,
            max_angle_rad: 1.45,
            min_speed_mps: 0.1,
            full_speed_mps: 0.8,
            flip_angle_rad: 1.6,
            lead_filter_s: 0.7,
            flip_blend_s: 0.2,
            fade_s: 0.5,
            fade_in_angle_rad: 0.5,
            reverse_angle_rad: 2.0944,
        }
    }
}

/// `[controller.cusp]`: the receding-horizon cusp planner (`outer_loop::cusp`, beyond the
/// paper): where the reference is slower than the slip lets M be, it plans M's motion instead
/// of the law.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CuspParams {
    /// `controller.cusp.enabled`: whether the planner runs (DOB law, any outer mode, and only
    /// under `robot.torque_limit_nm`). Default true.
    pub enabled: bool,
    /// `controller.cusp.horizon_s`: the plan's horizon H, s.
    pub horizon_s: f64,
    /// `controller.cusp.on_speed_mps`: the planner takes over where the reference is slower
    /// than this somewhere within the horizon, m/s.
    pub on_speed_mps: f64,
    /// `controller.cusp.off_speed_mps`: it keeps command until the reference is faster than
    /// this over the whole horizon (and M is within `exit_radius_m` of D), m/s.
    pub off_speed_mps: f64,
    /// `controller.cusp.enter_radius_m`: it takes over only with M this close to D, m.
    pub enter_radius_m: f64,
    /// `controller.cusp.exit_radius_m`: once the reference is fast again, it hands back when M
    /// is this close to D, m.
    pub exit_radius_m: f64,
    /// `controller.cusp.release_radius_m`: once the reference is fast, it also hands back when M
    /// is farther than this from D (a plan that fails to catch up), m.
    pub release_radius_m: f64,
    /// `controller.cusp.abort_radius_m`: it hands back to the law when M is farther than this
    /// from D, m.
    pub abort_radius_m: f64,
    /// `controller.cusp.radius_m`: the distance from D beyond which the plan pays heavily, m.
    pub radius_m: f64,
    /// `controller.cusp.torque_share`: the plan keeps the torque (2) of the nominal robot
    /// within this share of `robot.torque_limit_nm`, in (0, 1].
    pub torque_share: f64,
    /// `controller.cusp.filter_s`: time constant of the low-pass on the slip measured from the
    /// poses, s.
    pub filter_s: f64,
    /// `controller.cusp.rate_filter_s`: time constant of the low-pass on the slip's rates, s.
    pub rate_filter_s: f64,
    /// `controller.cusp.predict_s`: the plan takes the slip to go on at its measured rate,
    /// fading with this time constant, s; 0 = held at its estimate.
    pub predict_s: f64,
    /// `controller.cusp.iterations`: Levenberg–Marquardt iterations per step.
    pub iterations: u32,
    /// `controller.cusp.weight_error`: weight of |D − M| along the horizon, 1/m.
    pub weight_error: f64,
    /// `controller.cusp.weight_radius`: weight of |D − M|'s excess over `radius_m`, 1/m.
    pub weight_radius: f64,
    /// `controller.cusp.weight_torque`: weight of the torque's excess, 1/(N·m).
    pub weight_torque: f64,
    /// `controller.cusp.weight_change`: weight of the change of ϑ (and b·ω) between knots, s/m.
    pub weight_change: f64,
    /// `controller.cusp.weight_wheel`: weight of the wheel speeds, s/rad: of two motions that
    /// keep M as close, the plan takes the one on slower wheels (under a forward longitudinal
    /// slip, driving forwards).
    pub weight_wheel: f64,
    /// `controller.cusp.weight_end`: weight of |D − M| at the horizon's end, 1/m.
    pub weight_end: f64,
}

impl Default for CuspParams {
    fn default() -> Self {
        CuspParams {
            enabled: true,
            horizon_s: 1.8,
            on_speed_mps: 0.9,
            off_speed_mps: 1.5,
            enter_radius_m: 0.3,
            exit_radius_m: 0.05,
            release_radius_m: 0.6,
            abort_radius_m: 1.5,
            radius_m: 0.2,
            torque_share: 0.9,
            filter_s: 0.03,
            rate_filter_s: 0.15,
            predict_s: 2.0,
            iterations: 4,
            weight_error: 1.0,
            weight_radius: 20.0,
            weight_torque: 5.0,
            weight_change: 0.3,
            weight_wheel: 0.005,
            weight_end: 5.0,
        }
    }
}

/// `[controller]`: which laws run and how.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerConfig {
    /// `controller.law`: the position law, a name in `outer_loop::law::LAWS`: `slip` (the
    /// default, beyond the paper), `pid` (the worked example of docs/WRITE_A_CONTROLLER.md),
    /// or one of the paper's family `crab` | `lookahead` | `switch` | `smc` (these set
    /// `kind` and `outer_mode` to match). A document or `--set` that gives `kind` or
    /// `outer_mode` but not `law` selects the paper's family: `smc` for kind `smc`, else the
    /// outer mode.
    pub law: String,
    /// `[controller.<law>]`: each law's own section, parsed and validated by the law (an
    /// unknown key is an error naming it). Every sub-table of `[controller]` that is not one of
    /// the typed ones below lands here.
    #[serde(skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub laws: std::collections::BTreeMap<String, toml::Table>,
    /// `controller.kind`: the velocity law, `dob` | `smc`.
    pub kind: ControllerKind,
    /// `controller.velocity_law`: a velocity law of `inner_loop::law::VELOCITY_LAWS` by name,
    /// in place of `kind`'s (absent: `kind`'s, `dob` or `smc`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub velocity_law: Option<String>,
    /// `controller.outer_mode`: `crab` (default, beyond the paper) | `lookahead` (the paper's,
    /// as corrected) | `switch` (SPEC §4).
    pub outer_mode: OuterMode,
    /// `controller.lookahead_m`: look-ahead distance l, m (lookahead mode).
    pub lookahead_m: f64,
    /// `controller.advance_min_speed_mps`: v0 of the reference advance
    /// `D' = D + l·ẋ_D / max(|ẋ_D|, v0)`, m/s.
    pub advance_min_speed_mps: f64,
    /// `controller.switch_gamma_m`: γ of the switch mode, m.
    pub switch_gamma_m: f64,
    /// `controller.h_floor_m`: in lookahead mode, |e_p1| inside h is kept ≥ this (sign kept),
    /// a guard against the singularity when P runs more than l ahead of D', m.
    pub h_floor_m: f64,
    /// `controller.accel_share`: with a torque limit, the position loop changes v_d no faster
    /// than `accel_share · torque_limit_nm / λ_max(M)` (rad/s²: the wheel acceleration that
    /// share of the torque gives; the rest is left for the disturbances), in (0, 1].
    pub accel_share: f64,
    /// `controller.hold_share`: with a torque limit, the position loop scales v_d down (both
    /// wheels alike) where the torque B v + C η̇ of (2) needed to hold it would exceed this
    /// share of the limit (`outer_loop::governor`), in (0, 1].
    pub hold_share: f64,
    /// `controller.hold_filter_s`: time constant of the governor's low-pass on the slip yaw
    /// rate and the lateral velocity measured from the poses, s.
    pub hold_filter_s: f64,
    /// `controller.approach_error_m`: with a torque limit, the DOB position law's C2·e_P term
    /// uses e_P clipped to this length, m: far off track the law asks for an approach at
    /// C2 times this, not for the yaw rate C2·|e_P|/l that a large error gives.
    pub approach_error_m: f64,
    /// `controller.stale_ref_ms`: in realtime, the inner loop holds v_d = 0 when the newest
    /// velocity reference answers a state older than this (simulated time), ms; at least one
    /// outer period. Absent: [`DEFAULT_STALE_REF_MS`] or two outer periods, whichever is longer
    /// ([`Config::stale_ref_ticks`]).
    pub stale_ref_ms: Option<u32>,
    /// `[controller.dob]`.
    pub dob: DobGains,
    /// `[controller.smc]`.
    pub smc: SmcGains,
    /// `[controller.crab]`.
    pub crab: CrabParams,
    /// `[controller.cusp]`.
    pub cusp: CuspParams,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        ControllerConfig {
            law: DEFAULT_LAW.into(),
            velocity_law: None,
            laws: std::collections::BTreeMap::new(),
            kind: ControllerKind::Dob,
            outer_mode: OuterMode::Crab,
            lookahead_m: 0.1,
            advance_min_speed_mps: 0.2,
            switch_gamma_m: 0.05,
            h_floor_m: 0.05,
            accel_share: 0.9,
            hold_share: 0.6,
            hold_filter_s: 0.05,
            approach_error_m: 0.25,
            stale_ref_ms: None,
            dob: DobGains::default(),
            smc: SmcGains::default(),
            crab: CrabParams::default(),
            cusp: CuspParams::default(),
        }
    }
}

/// `[metrics]`: how a run is scored (definitions in REPRODUCTION.md).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MetricsConfig {
    /// `metrics.settle_band_m`: settling time = first time after which |D − M| stays below
    /// this, m.
    pub settle_band_m: f64,
    /// `metrics.crossing_hysteresis_m`: an error component counts as crossing zero when it goes
    /// from below −h to above +h or back, m.
    pub crossing_hysteresis_m: f64,
    /// `metrics.divergence_bound_m`: a run whose |D − M| exceeds this is stopped as diverged, m.
    pub divergence_bound_m: f64,
}

impl Default for MetricsConfig {
    fn default() -> Self {
        MetricsConfig {
            settle_band_m: 0.02,
            crossing_hysteresis_m: 0.001,
            divergence_bound_m: 10.0,
        }
    }
}

/// Real-time settings of one loop process.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LoopRt {
    /// SCHED_FIFO priority 1..=99; 0 = stay at normal (SCHED_OTHER) priority.
    pub priority: u8,
    /// CPU to pin the loop thread to; absent = no affinity.
    pub cpu: Option<usize>,
    /// The loop's deadline budget, µs: a cycle misses its deadline when its start lateness plus
    /// its compute time exceed it; absent = the loop's period.
    pub budget_us: Option<u32>,
}

impl Default for LoopRt {
    fn default() -> Self {
        LoopRt {
            priority: 80,
            cpu: None,
            budget_us: None,
        }
    }
}

/// `[realtime]`: process set-up of `supervisor run` (ignored by `supervisor sim`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RealtimeConfig {
    /// `realtime.plant.priority`, `realtime.plant.cpu`.
    pub plant: LoopRt,
    /// `realtime.inner.priority`, `realtime.inner.cpu`.
    pub inner: LoopRt,
    /// `realtime.outer.priority`, `realtime.outer.cpu`.
    pub outer: LoopRt,
    /// `realtime.mlockall`: lock all pages of the loop processes in memory.
    pub mlockall: bool,
    /// `realtime.heartbeat_timeout_ms`: a child whose messages stop for this long is declared
    /// dead by the supervisor, ms.
    pub heartbeat_timeout_ms: u32,
    /// `realtime.startup_timeout_ms`: how long the supervisor waits for all children to be
    /// ready, ms.
    pub startup_timeout_ms: u32,
    /// `realtime.gap_event_ms`: a loop that steps more than this late on its own period, or on
    /// an input older than this, has lived through a gap: the supervisor logs a `gap` event
    /// with its duration, ms.
    pub gap_event_ms: u32,
    /// `realtime.supervisor.priority` (SCHED_FIFO, 0 = normal): the supervisor's watchdog
    /// thread, which puts the plant in its safe state as soon as a loop dies; `.cpu` pins it.
    pub supervisor: LoopRt,
    /// `realtime.max_lag_ms`: when the plant falls further behind real time than this (its
    /// tick k published later than start + k·period + this), the supervisor says so and the
    /// run fails, unless `allow_lag`, ms.
    pub max_lag_ms: u32,
    /// `realtime.allow_lag`: only warn (once) when the plant falls behind `max_lag_ms`.
    pub allow_lag: bool,
}

impl Default for RealtimeConfig {
    fn default() -> Self {
        RealtimeConfig {
            plant: LoopRt {
                priority: 80,
                cpu: None,
                budget_us: None,
            },
            inner: LoopRt {
                priority: 79,
                cpu: None,
                budget_us: None,
            },
            outer: LoopRt {
                priority: 70,
                cpu: None,
                budget_us: None,
            },
            mlockall: true,
            heartbeat_timeout_ms: 500,
            startup_timeout_ms: 10_000,
            gap_event_ms: 5,
            max_lag_ms: 1000,
            allow_lag: false,
            supervisor: LoopRt {
                priority: 60,
                cpu: None,
                budget_us: None,
            },
        }
    }
}

/// The whole configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// `[scenario]`.
    pub scenario: ScenarioConfig,
    /// `[robot]`: nominal parameters.
    pub robot: RobotParams,
    /// `[plant]`: test conditions of the emulated robot.
    pub plant: PlantConfig,
    /// `[rates]`.
    pub rates: Rates,
    /// `[controller]`.
    pub controller: ControllerConfig,
    /// `[metrics]`.
    pub metrics: MetricsConfig,
    /// `[realtime]`.
    pub realtime: RealtimeConfig,
}

/// One `--set dotted.key=value` override, parsed.
#[derive(Debug, Clone, PartialEq)]
pub struct Override {
    /// Dotted key.
    pub key: String,
    /// The raw text after `=`.
    pub value: String,
}

impl Override {
    /// Parses `KEY=VALUE`. The value is TOML (`0.5`, `true`, `"oval"`); a bare word that is not
    /// TOML is taken as a string, so `controller.kind=smc` works.
    pub fn parse(text: &str) -> Result<Override, ConfigError> {
        match text.split_once('=') {
            Some((k, v)) if !k.trim().is_empty() => Ok(Override {
                key: k.trim().to_string(),
                value: v.trim().to_string(),
            }),
            _ => Err(ConfigError {
                origin: format!("--set {text}"),
                key: String::new(),
                message: "expected KEY=VALUE, e.g. plant.slip_scale=0".into(),
            }),
        }
    }

    fn origin(&self) -> String {
        format!("--set {}={}", self.key, self.value)
    }

    fn toml_value(&self) -> toml::Value {
        match toml::from_str::<toml::Table>(&format!("v = {}", self.value)) {
            Ok(mut t) => t
                .remove("v")
                .unwrap_or(toml::Value::String(self.value.clone())),
            Err(_) => toml::Value::String(self.value.clone()),
        }
    }

    fn apply(&self, root: &mut toml::Table) -> Result<(), ConfigError> {
        let mut table = root;
        let key = new_spelling(&self.key);
        let parts: Vec<&str> = key.split('.').collect();
        let (last, path) = parts.split_last().expect("split yields at least one part");
        for (i, part) in path.iter().enumerate() {
            let entry = table
                .entry(part.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            table = match entry {
                toml::Value::Table(t) => t,
                _ => {
                    return Err(ConfigError {
                        origin: self.origin(),
                        key: parts[..=i].join("."),
                        message: "is a value, not a table".into(),
                    })
                }
            };
        }
        table.insert(last.to_string(), self.toml_value());
        Ok(())
    }
}

/// Keys that moved, (old, new): the old spelling is still accepted, in a file and in `--set`.
const RENAMED: [(&str, &str); 2] = [
    ("scenario.name", "scenario.path"),
    ("controller.torque_limit_nm", "robot.torque_limit_nm"),
];

/// The current spelling of a dotted key.
fn new_spelling(key: &str) -> &str {
    RENAMED
        .iter()
        .find(|(old, _)| *old == key)
        .map_or(key, |(_, new)| new)
}

/// Moves every key of [`RENAMED`] a document spells the old way to its new place (both in one
/// document is an error naming the old one).
fn rename_old_keys(table: &mut toml::Table, origin: &str) -> Result<(), ConfigError> {
    for (old, new) in RENAMED {
        let (old_sec, old_key) = old.split_once('.').expect("dotted");
        let (new_sec, new_key) = new.split_once('.').expect("dotted");
        let Some(toml::Value::Table(sec)) = table.get_mut(old_sec) else {
            continue;
        };
        let Some(v) = sec.remove(old_key) else {
            continue;
        };
        let target = table
            .entry(new_sec.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        let toml::Value::Table(target) = target else {
            continue;
        };
        if target.contains_key(new_key) {
            return Err(ConfigError {
                origin: origin.to_string(),
                key: old.to_string(),
                message: format!("is the old spelling of {new}: give one of them"),
            });
        }
        target.insert(new_key.to_string(), v);
    }
    Ok(())
}

/// `[controller]`: moves every sub-table that is not a typed one into `controller.laws` (the
/// laws' own sections), and settles `controller.law` against `kind` / `outer_mode`: an
/// override of `kind` or `outer_mode` without one of `law` selects the paper's family, as does
/// a document that gives `kind` or `outer_mode` but no `law`; a paper law sets the two to
/// match.
fn select_law(table: &mut toml::Table, overrides: &[Override]) {
    let ctl = table
        .entry("controller".to_string())
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    let toml::Value::Table(ctl) = ctl else {
        return;
    };
    let sections: Vec<String> = ctl
        .iter()
        .filter(|(k, v)| v.is_table() && !CONTROLLER_TABLES.contains(&k.as_str()))
        .map(|(k, _)| k.clone())
        .collect();
    for name in sections {
        if let Some(v) = ctl.remove(&name) {
            let laws = ctl
                .entry("laws".to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            if let toml::Value::Table(laws) = laws {
                laws.insert(name, v);
            }
        }
    }
    let given = |k: &str| overrides.iter().any(|o| o.key == format!("controller.{k}"));
    if (given("kind") || given("outer_mode")) && !given("law") {
        ctl.remove("law");
    }
    let text = |v: Option<&toml::Value>| v.and_then(|v| v.as_str()).map(str::to_string);
    if !ctl.contains_key("law") && (ctl.contains_key("kind") || ctl.contains_key("outer_mode")) {
        // Derived from them: `kind` and `outer_mode` stay as given (and are validated as such).
        let law = match text(ctl.get("kind")).as_deref() {
            Some("smc") => "smc".to_string(),
            _ => text(ctl.get("outer_mode")).unwrap_or_else(|| "crab".into()),
        };
        ctl.insert("law".into(), toml::Value::String(law));
        return;
    }
    match text(ctl.get("law")).as_deref() {
        Some("smc") => {
            ctl.insert("kind".into(), toml::Value::String("smc".into()));
        }
        Some(mode @ ("crab" | "lookahead" | "switch")) => {
            ctl.insert("kind".into(), toml::Value::String("dob".into()));
            ctl.insert("outer_mode".into(), toml::Value::String(mode.into()));
        }
        _ => {}
    }
}

/// A `scenario.path` that names a file and has no `scenario.path_csv` yet: read it, check it
/// parses, and put its text into `scenario.path_csv`.
fn load_path_file(
    table: &mut toml::Table,
    origin: &str,
    overrides: &[Override],
    read_file: &mut dyn FnMut(&str) -> Result<String, String>,
) -> Result<(), ConfigError> {
    let Some(toml::Value::Table(sc)) = table.get_mut("scenario") else {
        return Ok(());
    };
    let Some(toml::Value::String(spec)) = sc.get("path").cloned() else {
        return Ok(());
    };
    if sc.contains_key("path_csv") || paths::Path::builtin_names().any(|b| b == spec) {
        return Ok(());
    }
    let text = read_file(&spec).map_err(|reason| ConfigError {
        origin: origin_of("scenario.path", origin, overrides),
        key: "scenario.path".into(),
        message: format!(
            "`{spec}` is not a built-in path ({}) and not a readable file: {reason}",
            paths::Path::builtin_names().collect::<Vec<_>>().join(", ")
        ),
    })?;
    // The file's own error names the file, the line and the column: no origin before it.
    paths::Path::from_csv(&spec, &text).map_err(|e| ConfigError {
        origin: String::new(),
        key: String::new(),
        message: e.to_string(),
    })?;
    sc.insert("path_csv".into(), toml::Value::String(text));
    Ok(())
}

impl Config {
    /// Parses a TOML document, applies the overrides, deserialises and validates. A
    /// `scenario.path` that names a file must already be loaded (`scenario.path_csv`, as in
    /// every configuration the supervisor hands on); [`Config::from_toml_str_reading`] loads it.
    ///
    /// `origin` names the document in errors (a file name or [`EMBEDDED`]).
    pub fn from_toml_str(
        text: &str,
        origin: &str,
        overrides: &[Override],
    ) -> Result<Config, ConfigError> {
        Config::from_toml_str_reading(text, origin, overrides, &mut |_| {
            Err("no file reader here (the path must be given as scenario.path_csv)".into())
        })
    }

    /// [`Config::from_toml_str`], reading a `scenario.path` that names a file with `read_file`
    /// (the caller's I/O: it returns the text or why not) into `scenario.path_csv`. A file
    /// that does not parse is one error naming the file, the line and the column.
    pub fn from_toml_str_reading(
        text: &str,
        origin: &str,
        overrides: &[Override],
        read_file: &mut dyn FnMut(&str) -> Result<String, String>,
    ) -> Result<Config, ConfigError> {
        let mut table: toml::Table = toml::from_str(text).map_err(|e| ConfigError {
            origin: origin.to_string(),
            key: String::new(),
            message: one_line(e.message()),
        })?;
        rename_old_keys(&mut table, origin)?;
        for o in overrides {
            o.apply(&mut table)?;
        }
        load_path_file(&mut table, origin, overrides, read_file)?;
        select_law(&mut table, overrides);
        let config: Config =
            serde_path_to_error::deserialize(toml::Value::Table(table)).map_err(|e| {
                // serde_path_to_error's path already ends in an unknown field's own name.
                let mut key = e.path().to_string();
                let mut message = one_line(&e.inner().to_string());
                // Some deserializers repeat the key at the end; it is already in `key`.
                if let Some(stripped) = message.strip_suffix(&format!(" in `{key}`")) {
                    message = stripped.to_string();
                }
                if key == "." {
                    key.clear();
                }
                ConfigError {
                    origin: origin_of(&key, origin, overrides),
                    key,
                    message,
                }
            })?;
        config.validate().map_err(|(key, message)| ConfigError {
            origin: origin_of(&key, origin, overrides),
            key,
            message,
        })?;
        Ok(config)
    }

    /// The reference path (`scenario.path`), resolved. A validated configuration always
    /// resolves ([`Config::validate`] checks it).
    ///
    /// # Panics
    /// On a configuration that [`Config::validate`] would reject for `scenario.*`.
    pub fn path(&self) -> paths::Path {
        match self.scenario.resolve() {
            Ok(p) => p,
            Err(e) => panic!("an unvalidated scenario.path: {e}"),
        }
    }

    /// Run length in s: `scenario.duration_s`, or the path's own.
    pub fn duration_s(&self) -> f64 {
        match self.scenario.duration_s {
            Some(d) => d,
            None => match self.scenario.paper() {
                Some(k) => k.default_duration_s(),
                None => self.path().default_duration_s(),
            },
        }
    }

    /// Start pose (x, y, θ): `scenario.start_pose`, or the path's own (SPEC §6), or on its
    /// tangent at t = 0 moved by `scenario.start_offset`.
    pub fn start_pose(&self) -> [f64; 3] {
        if let Some(p) = self.scenario.start_pose {
            return p;
        }
        if let Some(k) = self.scenario.paper() {
            return k.start_pose();
        }
        let p = self.path();
        p.own_start_pose()
            .unwrap_or_else(|| p.start_on_tangent(self.scenario.start_offset))
    }

    /// Number of plant ticks in the run.
    pub fn ticks(&self) -> u64 {
        (self.duration_s() * self.rates.plant_hz as f64).round() as u64
    }

    /// The plant's torque timeout in plant ticks: `plant.torque_timeout_ms`, or when absent
    /// [`DEFAULT_TORQUE_TIMEOUT_MS`] or two inner periods, whichever is longer.
    pub fn torque_timeout_ticks(&self) -> u64 {
        let s = crate::schedule::Schedule::new(&self.rates);
        match self.plant.torque_timeout_ms {
            Some(ms) => s.ms_to_ticks(ms),
            None => s
                .ms_to_ticks(DEFAULT_TORQUE_TIMEOUT_MS)
                .max(2 * s.inner_every()),
        }
    }

    /// The stale-reference limit in plant ticks: `controller.stale_ref_ms`, or when absent
    /// [`DEFAULT_STALE_REF_MS`] or two outer periods, whichever is longer.
    pub fn stale_ref_ticks(&self) -> u64 {
        let s = crate::schedule::Schedule::new(&self.rates);
        match self.controller.stale_ref_ms {
            Some(ms) => s.ms_to_ticks(ms),
            None => s.ms_to_ticks(DEFAULT_STALE_REF_MS).max(2 * s.outer_every()),
        }
    }

    /// The deadline budgets of plant, inner loop and outer loop, ns: `realtime.<loop>.budget_us`
    /// or the loop's period.
    pub fn budgets_ns(&self) -> [u64; 3] {
        let r = &self.rates;
        let rt = &self.realtime;
        let b = |l: &LoopRt, hz: u32| match l.budget_us {
            Some(us) => us as u64 * 1000,
            None => 1_000_000_000 / hz as u64,
        };
        [
            b(&rt.plant, r.plant_hz),
            b(&rt.inner, r.inner_hz),
            b(&rt.outer, r.outer_hz),
        ]
    }

    /// Serialises the resolved configuration as TOML (for logs and child processes).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a validated Config always serialises")
    }

    /// Checks ranges and consistency. Returns the offending dotted key and what is wrong.
    pub fn validate(&self) -> Result<(), (String, String)> {
        let mut checks: Vec<(&str, f64, Range)> = vec![
            ("robot.m_g", self.robot.m_g, Range::Positive),
            ("robot.m_w", self.robot.m_w, Range::Positive),
            ("robot.i_g", self.robot.i_g, Range::Positive),
            ("robot.i_w", self.robot.i_w, Range::Positive),
            ("robot.i_d", self.robot.i_d, Range::Positive),
            ("robot.a", self.robot.a, Range::NonNegative),
            ("robot.b", self.robot.b, Range::Positive),
            ("robot.r", self.robot.r, Range::Positive),
            (
                "plant.uncertainty",
                self.plant.uncertainty,
                Range::AboveMinusOne,
            ),
            (
                "plant.slip_scale",
                self.plant.slip_scale,
                Range::NonNegative,
            ),
            (
                "plant.disturbance_scale",
                self.plant.disturbance_scale,
                Range::NonNegative,
            ),
            (
                "controller.lookahead_m",
                self.controller.lookahead_m,
                Range::Positive,
            ),
            (
                "controller.advance_min_speed_mps",
                self.controller.advance_min_speed_mps,
                Range::Positive,
            ),
            (
                "controller.h_floor_m",
                self.controller.h_floor_m,
                Range::Positive,
            ),
            (
                "controller.switch_gamma_m",
                self.controller.switch_gamma_m,
                Range::Positive,
            ),
            ("controller.dob.c1", self.controller.dob.c1, Range::Positive),
            ("controller.dob.l1", self.controller.dob.l1, Range::Positive),
            ("controller.dob.c2", self.controller.dob.c2, Range::Positive),
            ("controller.dob.l2", self.controller.dob.l2, Range::Positive),
            (
                "controller.smc.c_p",
                self.controller.smc.c_p,
                Range::NonNegative,
            ),
            (
                "controller.smc.c_v",
                self.controller.smc.c_v,
                Range::NonNegative,
            ),
            (
                "controller.smc.k_p",
                self.controller.smc.k_p,
                Range::Positive,
            ),
            (
                "controller.smc.k_v",
                self.controller.smc.k_v,
                Range::Positive,
            ),
            (
                "controller.smc.phi_p",
                self.controller.smc.phi_p,
                Range::Positive,
            ),
            (
                "controller.smc.phi_v",
                self.controller.smc.phi_v,
                Range::Positive,
            ),
            (
                "controller.crab.tau_s",
                self.controller.crab.tau_s,
                Range::Positive,
            ),
            (
                "controller.crab.max_angle_rad",
                self.controller.crab.max_angle_rad,
                Range::Positive,
            ),
            (
                "controller.crab.min_speed_mps",
                self.controller.crab.min_speed_mps,
                Range::NonNegative,
            ),
            (
                "controller.crab.full_speed_mps",
                self.controller.crab.full_speed_mps,
                Range::Positive,
            ),
            (
                "controller.crab.lead_filter_s",
                self.controller.crab.lead_filter_s,
                Range::NonNegative,
            ),
            (
                "controller.crab.flip_blend_s",
                self.controller.crab.flip_blend_s,
                Range::NonNegative,
            ),
            (
                "controller.crab.fade_s",
                self.controller.crab.fade_s,
                Range::NonNegative,
            ),
            (
                "controller.crab.fade_in_angle_rad",
                self.controller.crab.fade_in_angle_rad,
                Range::Positive,
            ),
            (
                "controller.cusp.horizon_s",
                self.controller.cusp.horizon_s,
                Range::Positive,
            ),
            (
                "controller.cusp.on_speed_mps",
                self.controller.cusp.on_speed_mps,
                Range::Positive,
            ),
            (
                "controller.cusp.off_speed_mps",
                self.controller.cusp.off_speed_mps,
                Range::Positive,
            ),
            (
                "controller.cusp.enter_radius_m",
                self.controller.cusp.enter_radius_m,
                Range::Positive,
            ),
            (
                "controller.cusp.exit_radius_m",
                self.controller.cusp.exit_radius_m,
                Range::Positive,
            ),
            (
                "controller.cusp.release_radius_m",
                self.controller.cusp.release_radius_m,
                Range::Positive,
            ),
            (
                "controller.cusp.abort_radius_m",
                self.controller.cusp.abort_radius_m,
                Range::Positive,
            ),
            (
                "controller.cusp.radius_m",
                self.controller.cusp.radius_m,
                Range::Positive,
            ),
            (
                "controller.cusp.torque_share",
                self.controller.cusp.torque_share,
                Range::Positive,
            ),
            (
                "controller.cusp.filter_s",
                self.controller.cusp.filter_s,
                Range::NonNegative,
            ),
            (
                "controller.cusp.rate_filter_s",
                self.controller.cusp.rate_filter_s,
                Range::NonNegative,
            ),
            (
                "controller.cusp.predict_s",
                self.controller.cusp.predict_s,
                Range::NonNegative,
            ),
            (
                "controller.cusp.weight_error",
                self.controller.cusp.weight_error,
                Range::NonNegative,
            ),
            (
                "controller.cusp.weight_radius",
                self.controller.cusp.weight_radius,
                Range::NonNegative,
            ),
            (
                "controller.cusp.weight_torque",
                self.controller.cusp.weight_torque,
                Range::NonNegative,
            ),
            (
                "controller.cusp.weight_change",
                self.controller.cusp.weight_change,
                Range::NonNegative,
            ),
            (
                "controller.cusp.weight_wheel",
                self.controller.cusp.weight_wheel,
                Range::NonNegative,
            ),
            (
                "controller.cusp.weight_end",
                self.controller.cusp.weight_end,
                Range::NonNegative,
            ),
            (
                "controller.accel_share",
                self.controller.accel_share,
                Range::Positive,
            ),
            (
                "controller.hold_share",
                self.controller.hold_share,
                Range::Positive,
            ),
            (
                "controller.hold_filter_s",
                self.controller.hold_filter_s,
                Range::Positive,
            ),
            (
                "controller.approach_error_m",
                self.controller.approach_error_m,
                Range::Positive,
            ),
            (
                "plant.safe_speed_rad_s",
                self.plant.safe_speed_rad_s,
                Range::NonNegative,
            ),
            (
                "plant.brake_gain",
                self.plant.brake_gain,
                Range::NonNegative,
            ),
            (
                "metrics.settle_band_m",
                self.metrics.settle_band_m,
                Range::Positive,
            ),
            (
                "metrics.crossing_hysteresis_m",
                self.metrics.crossing_hysteresis_m,
                Range::NonNegative,
            ),
            (
                "metrics.divergence_bound_m",
                self.metrics.divergence_bound_m,
                Range::Positive,
            ),
        ];
        if let Some(d) = self.scenario.duration_s {
            checks.push(("scenario.duration_s", d, Range::Positive));
        }
        if let Some(l) = self.robot.torque_limit_nm {
            checks.push(("robot.torque_limit_nm", l, Range::Positive));
        }
        for (key, value, range) in checks {
            range.check(value).map_err(|m| (key.to_string(), m))?;
        }
        let err = |k: &str, m: String| Err((k.to_string(), m));
        if let Some(bad) = self.scenario.start_offset.iter().find(|v| !v.is_finite()) {
            return err(
                "scenario.start_offset",
                format!("must be three finite numbers [along, left, heading], got {bad}"),
            );
        }
        if let Err(e) = self.scenario.resolve() {
            use paths::PathError as P;
            return match &e {
                P::UnknownKey { key, .. }
                | P::WrongType { key, .. }
                | P::OutOfRange { key, .. }
                | P::NoDraw { key, .. } => {
                    let text = e.to_string();
                    let message = text.strip_prefix(&format!("{key}: ")).unwrap_or(&text);
                    err(key, message.to_string())
                }
                _ => err("scenario.path", e.to_string()),
            };
        }
        if self.controller.crab.max_angle_rad >= std::f64::consts::FRAC_PI_2 {
            return err(
                "controller.crab.max_angle_rad",
                format!(
                    "must be below π/2, got {}",
                    self.controller.crab.max_angle_rad
                ),
            );
        }
        if let Some(bad) = self
            .scenario
            .start_pose
            .and_then(|p| p.into_iter().find(|v| !v.is_finite()))
        {
            return err(
                "scenario.start_pose",
                format!("must be three finite numbers [x, y, θ], got {bad}"),
            );
        }
        let flip = self.controller.crab.flip_angle_rad;
        if !(flip > std::f64::consts::FRAC_PI_2 && flip <= std::f64::consts::PI) {
            return err(
                "controller.crab.flip_angle_rad",
                format!("must be above π/2 and at most π, got {flip}"),
            );
        }
        for (key, share) in [
            ("controller.accel_share", self.controller.accel_share),
            ("controller.hold_share", self.controller.hold_share),
            (
                "controller.cusp.torque_share",
                self.controller.cusp.torque_share,
            ),
        ] {
            if share > 1.0 {
                return err(key, format!("must be at most 1, got {share}"));
            }
        }
        let cusp = &self.controller.cusp;
        if cusp.off_speed_mps < cusp.on_speed_mps {
            return err(
                "controller.cusp.off_speed_mps",
                format!(
                    "must be at least controller.cusp.on_speed_mps ({}), got {}",
                    cusp.on_speed_mps, cusp.off_speed_mps
                ),
            );
        }
        if cusp.iterations == 0 {
            return err("controller.cusp.iterations", "must be at least 1".into());
        }
        let rev = self.controller.crab.reverse_angle_rad;
        if !(std::f64::consts::FRAC_PI_2..=std::f64::consts::PI).contains(&rev) {
            return err(
                "controller.crab.reverse_angle_rad",
                format!("must be from π/2 to π, got {rev}"),
            );
        }
        let r = &self.rates;
        for (key, hz) in [
            ("rates.plant_hz", r.plant_hz),
            ("rates.inner_hz", r.inner_hz),
            ("rates.outer_hz", r.outer_hz),
        ] {
            if hz == 0 {
                return err(key, "must be a positive rate in Hz".into());
            }
            if hz > MAX_RATE_HZ {
                return err(
                    key,
                    format!("{hz} Hz is above the maximum, {MAX_RATE_HZ} Hz"),
                );
            }
        }
        if !r.plant_hz.is_multiple_of(r.inner_hz) {
            return err(
                "rates.inner_hz",
                format!(
                    "{} Hz does not divide rates.plant_hz = {} Hz",
                    r.inner_hz, r.plant_hz
                ),
            );
        }
        if !r.plant_hz.is_multiple_of(r.outer_hz) {
            return err(
                "rates.outer_hz",
                format!(
                    "{} Hz does not divide rates.plant_hz = {} Hz",
                    r.outer_hz, r.plant_hz
                ),
            );
        }
        if r.outer_hz > r.inner_hz {
            return err(
                "rates.outer_hz",
                format!(
                    "{} Hz is faster than rates.inner_hz = {} Hz",
                    r.outer_hz, r.inner_hz
                ),
            );
        }
        if !r.inner_hz.is_multiple_of(r.outer_hz) {
            // Otherwise outer ticks fall between inner ticks and v_d reaches the inner loop
            // with a delay that varies from step to step (measured: it destabilises the DOB).
            return err(
                "rates.outer_hz",
                format!(
                    "{} Hz does not divide rates.inner_hz = {} Hz",
                    r.outer_hz, r.inner_hz
                ),
            );
        }
        if self.plant.substeps == 0 {
            return err("plant.substeps", "must be at least 1".into());
        }
        let period_ms = |hz: u32| 1000.0 / hz as f64;
        if let Some(ms) = self.plant.torque_timeout_ms {
            if (ms as f64) < period_ms(r.inner_hz) {
                // The torque is renewed once per inner period: a shorter timeout would put the
                // plant in its safe state between two healthy inner steps.
                return err(
                    "plant.torque_timeout_ms",
                    format!(
                        "{ms} ms is shorter than one inner period ({} ms at rates.inner_hz = {} Hz)",
                        period_ms(r.inner_hz),
                        r.inner_hz
                    ),
                );
            }
        }
        if let Some(ms) = self.controller.stale_ref_ms {
            if (ms as f64) < period_ms(r.outer_hz) {
                return err(
                    "controller.stale_ref_ms",
                    format!(
                        "{ms} ms is shorter than one outer period ({} ms at rates.outer_hz = {} Hz)",
                        period_ms(r.outer_hz),
                        r.outer_hz
                    ),
                );
            }
        }
        for (key, rt) in [
            ("realtime.plant", self.realtime.plant),
            ("realtime.inner", self.realtime.inner),
            ("realtime.outer", self.realtime.outer),
            ("realtime.supervisor", self.realtime.supervisor),
        ] {
            if rt.priority > 99 {
                return err(
                    &format!("{key}.priority"),
                    format!("{} is outside 0..=99", rt.priority),
                );
            }
        }
        for (key, ms) in [
            (
                "realtime.heartbeat_timeout_ms",
                Some(self.realtime.heartbeat_timeout_ms),
            ),
            (
                "realtime.startup_timeout_ms",
                Some(self.realtime.startup_timeout_ms),
            ),
            ("realtime.gap_event_ms", Some(self.realtime.gap_event_ms)),
            ("realtime.max_lag_ms", Some(self.realtime.max_lag_ms)),
            ("plant.torque_timeout_ms", self.plant.torque_timeout_ms),
            ("controller.stale_ref_ms", self.controller.stale_ref_ms),
        ] {
            match ms {
                Some(0) => return err(key, "must be positive".into()),
                Some(ms) if ms > MAX_TIMEOUT_MS => {
                    return err(
                        key,
                        format!("{ms} ms is longer than the maximum, {MAX_TIMEOUT_MS} ms"),
                    )
                }
                _ => {}
            }
        }
        for (key, rt) in [
            ("realtime.plant", self.realtime.plant),
            ("realtime.inner", self.realtime.inner),
            ("realtime.outer", self.realtime.outer),
        ] {
            if rt.budget_us == Some(0) {
                return err(&format!("{key}.budget_us"), "must be positive".into());
            }
        }
        if self.duration_s() * self.rates.plant_hz as f64 > MAX_TICKS as f64 {
            return err(
                "scenario.duration_s",
                format!(
                    "{} s at rates.plant_hz = {} Hz is more than {MAX_TICKS} plant ticks",
                    self.duration_s(),
                    self.rates.plant_hz
                ),
            );
        }
        if self.ticks() == 0 {
            return err(
                "scenario.duration_s",
                "is shorter than one plant tick".into(),
            );
        }
        Ok(())
    }
}

#[derive(Clone, Copy)]
enum Range {
    Positive,
    NonNegative,
    AboveMinusOne,
}

impl Range {
    fn check(self, v: f64) -> Result<(), String> {
        if !v.is_finite() {
            return Err(format!("must be a finite number, got {v}"));
        }
        match self {
            Range::Positive if v <= 0.0 => Err(format!("must be > 0, got {v}")),
            Range::NonNegative if v < 0.0 => Err(format!("must be >= 0, got {v}")),
            Range::AboveMinusOne if v <= -1.0 => Err(format!("must be > -1, got {v}")),
            _ => Ok(()),
        }
    }
}

fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// The override that set `key` (or a table above it), else the document's origin.
fn origin_of(key: &str, origin: &str, overrides: &[Override]) -> String {
    overrides
        .iter()
        .rev()
        .find(|o| {
            key == o.key
                || key.starts_with(&format!("{}.", o.key))
                || o.key.starts_with(&format!("{key}.")) && !key.is_empty()
        })
        .map(|o| o.origin())
        .unwrap_or_else(|| origin.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_document_is_the_default() {
        let c = Config::from_toml_str("", EMBEDDED, &[]).unwrap();
        assert_eq!(c, Config::default());
        assert_eq!(c.ticks(), 20_000);
        assert_eq!(c.rates.outer_every(), 4);
    }

    #[test]
    fn overrides_apply_before_validation() {
        let o = [
            Override::parse("plant.slip_scale=0").unwrap(),
            Override::parse("controller.kind=smc").unwrap(),
        ];
        let c = Config::from_toml_str("", EMBEDDED, &o).unwrap();
        assert_eq!(c.plant.slip_scale, 0.0);
        assert_eq!(c.controller.kind, ControllerKind::Smc);
        let bad = [Override::parse("rates.outer_hz=300").unwrap()];
        let e = Config::from_toml_str("", "x.toml", &bad).unwrap_err();
        assert_eq!(e.key, "rates.outer_hz");
        assert_eq!(e.origin, "--set rates.outer_hz=300");
    }

    #[test]
    fn unknown_key_is_named() {
        let e = Config::from_toml_str("[plant]\nslipscale = 1\n", "f.toml", &[]).unwrap_err();
        assert_eq!(e.key, "plant.slipscale");
        assert_eq!(e.origin, "f.toml");
        let e = Config::from_toml_str("bogus = 1\n", "f.toml", &[]).unwrap_err();
        assert_eq!(e.key, "bogus");
    }

    #[test]
    fn torque_timeout_defaults_to_2_ms_or_two_inner_periods() {
        let mut c = Config::default();
        assert_eq!(c.torque_timeout_ticks(), 2);
        c.rates = Rates {
            plant_hz: 2000,
            inner_hz: 250,
            outer_hz: 125,
        };
        assert_eq!(c.torque_timeout_ticks(), 16, "two inner periods of 8 ticks");
        c.plant.torque_timeout_ms = Some(20);
        assert_eq!(c.torque_timeout_ticks(), 40);
        c.rates = Rates::default();
        c.plant.torque_timeout_ms = None;
        assert_eq!(c.stale_ref_ticks(), 50);
        c.rates.outer_hz = 10;
        assert_eq!(c.stale_ref_ticks(), 200, "two outer periods of 100 ms");
        let e = Config::from_toml_str(
            "[plant]\ntorque_timeout_ms = 3\n[rates]\ninner_hz = 250\nplant_hz = 1000\n",
            "f.toml",
            &[],
        )
        .unwrap_err();
        assert_eq!(e.key, "plant.torque_timeout_ms");
        assert!(e.message.contains("shorter than one inner period"), "{e}");
    }

    #[test]
    fn resolved_config_round_trips() {
        let c = Config::default();
        let back = Config::from_toml_str(&c.to_toml(), EMBEDDED, &[]).unwrap();
        assert_eq!(c, back);
    }

    /// Every rule of [`Config::validate`] at its boundary: the last accepted value passes and
    /// the first rejected one fails, naming its key (the `tests/config` fixtures check the
    /// messages of clearly wrong files; this checks where each line is drawn).
    #[test]
    fn validate_draws_each_line_where_it_says() {
        type Edit = fn(&mut Config);
        let cases: &[(&str, Edit, Edit)] = &[
            ("robot.m_g", |c| c.robot.m_g = 1e-9, |c| c.robot.m_g = 0.0),
            ("robot.a", |c| c.robot.a = 0.0, |c| c.robot.a = -1e-9),
            (
                "plant.uncertainty",
                |c| c.plant.uncertainty = -0.999,
                |c| c.plant.uncertainty = -1.0,
            ),
            (
                "plant.slip_scale",
                |c| c.plant.slip_scale = 0.0,
                |c| c.plant.slip_scale = f64::INFINITY,
            ),
            (
                "scenario.duration_s",
                |c| c.scenario.duration_s = Some(0.001),
                |c| c.scenario.duration_s = Some(0.0),
            ),
            (
                "scenario.duration_s",
                |c| c.scenario.duration_s = Some(0.0005),
                |c| c.scenario.duration_s = Some(0.0004),
            ),
            (
                "scenario.duration_s",
                |c| c.scenario.duration_s = Some(MAX_TICKS as f64 / 1000.0),
                |c| c.scenario.duration_s = Some(MAX_TICKS as f64 / 1000.0 + 0.01),
            ),
            (
                "robot.torque_limit_nm",
                |c| c.robot.torque_limit_nm = Some(1e-9),
                |c| c.robot.torque_limit_nm = Some(f64::NAN),
            ),
            (
                "plant.safe_speed_rad_s",
                |c| c.plant.safe_speed_rad_s = 0.0,
                |c| c.plant.safe_speed_rad_s = -1.0,
            ),
            (
                "plant.brake_gain",
                |c| c.plant.brake_gain = 0.0,
                |c| c.plant.brake_gain = f64::NAN,
            ),
            (
                "controller.crab.max_angle_rad",
                |c| c.controller.crab.max_angle_rad = std::f64::consts::FRAC_PI_2 - 1e-4,
                |c| c.controller.crab.max_angle_rad = std::f64::consts::FRAC_PI_2,
            ),
            (
                "controller.crab.lead_filter_s",
                |c| c.controller.crab.lead_filter_s = 0.0,
                |c| c.controller.crab.lead_filter_s = -1e-12,
            ),
            (
                "controller.crab.flip_blend_s",
                |c| c.controller.crab.flip_blend_s = 0.0,
                |c| c.controller.crab.flip_blend_s = -1e-12,
            ),
            (
                "controller.crab.fade_s",
                |c| c.controller.crab.fade_s = 0.0,
                |c| c.controller.crab.fade_s = f64::NEG_INFINITY,
            ),
            (
                "controller.crab.fade_in_angle_rad",
                |c| c.controller.crab.fade_in_angle_rad = 1e-9,
                |c| c.controller.crab.fade_in_angle_rad = 0.0,
            ),
            (
                "scenario.start_pose",
                |c| c.scenario.start_pose = Some([0.0, 5.0, -1e300]),
                |c| c.scenario.start_pose = Some([0.0, 5.0, f64::INFINITY]),
            ),
            (
                "controller.crab.flip_angle_rad",
                |c| c.controller.crab.flip_angle_rad = std::f64::consts::PI,
                |c| c.controller.crab.flip_angle_rad = std::f64::consts::FRAC_PI_2,
            ),
            (
                "controller.crab.flip_angle_rad",
                |c| c.controller.crab.flip_angle_rad = std::f64::consts::FRAC_PI_2 + 1e-4,
                |c| c.controller.crab.flip_angle_rad = std::f64::consts::PI + 1e-9,
            ),
            (
                "controller.accel_share",
                |c| c.controller.accel_share = 1.0,
                |c| c.controller.accel_share = 1.0 + 1e-9,
            ),
            (
                "controller.hold_share",
                |c| c.controller.hold_share = 1.0,
                |c| c.controller.hold_share = 1.0 + 1e-9,
            ),
            (
                "controller.hold_share",
                |c| c.controller.hold_share = 1e-9,
                |c| c.controller.hold_share = 0.0,
            ),
            (
                "controller.hold_filter_s",
                |c| c.controller.hold_filter_s = 1e-9,
                |c| c.controller.hold_filter_s = 0.0,
            ),
            (
                "controller.approach_error_m",
                |c| c.controller.approach_error_m = 1e-9,
                |c| c.controller.approach_error_m = -1e-9,
            ),
            (
                "controller.crab.reverse_angle_rad",
                |c| c.controller.crab.reverse_angle_rad = std::f64::consts::FRAC_PI_2,
                |c| c.controller.crab.reverse_angle_rad = std::f64::consts::FRAC_PI_2 - 1e-9,
            ),
            (
                "controller.crab.reverse_angle_rad",
                |c| c.controller.crab.reverse_angle_rad = std::f64::consts::PI,
                |c| c.controller.crab.reverse_angle_rad = f64::NAN,
            ),
            (
                "rates.plant_hz",
                |c| c.rates.plant_hz = 1000,
                |c| c.rates.plant_hz = 0,
            ),
            (
                "rates.inner_hz",
                |c| c.rates.inner_hz = 500,
                |c| c.rates.inner_hz = 300,
            ),
            (
                "rates.outer_hz",
                |c| c.rates.outer_hz = 200,
                |c| c.rates.outer_hz = 400,
            ),
            (
                "rates.outer_hz",
                |c| {
                    c.rates.inner_hz = 500;
                    c.rates.outer_hz = 500;
                },
                |c| {
                    c.rates.inner_hz = 500;
                    c.rates.outer_hz = 1000;
                },
            ),
            (
                "rates.outer_hz",
                |c| {
                    c.rates.plant_hz = 1200;
                    c.rates.inner_hz = 400;
                    c.rates.outer_hz = 200;
                },
                |c| {
                    c.rates.plant_hz = 1200;
                    c.rates.inner_hz = 400;
                    c.rates.outer_hz = 300;
                },
            ),
            (
                "plant.substeps",
                |c| c.plant.substeps = 1,
                |c| c.plant.substeps = 0,
            ),
            (
                "plant.torque_timeout_ms",
                |c| {
                    c.rates.inner_hz = 250;
                    c.plant.torque_timeout_ms = Some(4);
                },
                |c| {
                    c.rates.inner_hz = 250;
                    c.plant.torque_timeout_ms = Some(3);
                },
            ),
            (
                "controller.stale_ref_ms",
                |c| c.controller.stale_ref_ms = Some(4),
                |c| c.controller.stale_ref_ms = Some(3),
            ),
            (
                "realtime.inner.priority",
                |c| c.realtime.inner.priority = 99,
                |c| c.realtime.inner.priority = 100,
            ),
            (
                "realtime.supervisor.priority",
                |c| c.realtime.supervisor.priority = 99,
                |c| c.realtime.supervisor.priority = 100,
            ),
            (
                "realtime.plant.priority",
                |c| c.realtime.plant.priority = 99,
                |c| c.realtime.plant.priority = 100,
            ),
            (
                "controller.cusp.iterations",
                |c| c.controller.cusp.iterations = 1,
                |c| c.controller.cusp.iterations = 0,
            ),
            (
                "controller.cusp.off_speed_mps",
                |c| c.controller.cusp.off_speed_mps = c.controller.cusp.on_speed_mps,
                |c| c.controller.cusp.off_speed_mps = c.controller.cusp.on_speed_mps * 0.99,
            ),
            (
                "controller.cusp.torque_share",
                |c| c.controller.cusp.torque_share = 1.0,
                |c| c.controller.cusp.torque_share = 1.0 + 1e-9,
            ),
            (
                "scenario.start_offset",
                |c| c.scenario.start_offset = [1.0, -0.5, 3.0],
                |c| c.scenario.start_offset = [0.0, f64::INFINITY, 0.0],
            ),
            (
                "scenario.path",
                |c| c.scenario.path = "circle".into(),
                |c| c.scenario.path = "no_such_path".into(),
            ),
            (
                "realtime.heartbeat_timeout_ms",
                |c| c.realtime.heartbeat_timeout_ms = 1,
                |c| c.realtime.heartbeat_timeout_ms = 0,
            ),
            (
                "realtime.heartbeat_timeout_ms",
                |c| c.realtime.heartbeat_timeout_ms = MAX_TIMEOUT_MS,
                |c| c.realtime.heartbeat_timeout_ms = MAX_TIMEOUT_MS + 1,
            ),
            (
                "realtime.startup_timeout_ms",
                |c| c.realtime.startup_timeout_ms = MAX_TIMEOUT_MS,
                |c| c.realtime.startup_timeout_ms = MAX_TIMEOUT_MS + 1,
            ),
            (
                "realtime.gap_event_ms",
                |c| c.realtime.gap_event_ms = MAX_TIMEOUT_MS,
                |c| c.realtime.gap_event_ms = MAX_TIMEOUT_MS + 1,
            ),
            (
                "realtime.max_lag_ms",
                |c| c.realtime.max_lag_ms = MAX_TIMEOUT_MS,
                |c| c.realtime.max_lag_ms = MAX_TIMEOUT_MS + 1,
            ),
            (
                "plant.torque_timeout_ms",
                |c| c.plant.torque_timeout_ms = Some(MAX_TIMEOUT_MS),
                |c| c.plant.torque_timeout_ms = Some(MAX_TIMEOUT_MS + 1),
            ),
            (
                "plant.torque_timeout_ms",
                |c| c.plant.torque_timeout_ms = Some(MAX_TIMEOUT_MS / 2),
                |c| c.plant.torque_timeout_ms = Some(u32::MAX),
            ),
            (
                "controller.stale_ref_ms",
                |c| c.controller.stale_ref_ms = Some(MAX_TIMEOUT_MS),
                |c| c.controller.stale_ref_ms = Some(u32::MAX),
            ),
            (
                "rates.plant_hz",
                |c| {
                    c.rates.plant_hz = MAX_RATE_HZ;
                    c.scenario.duration_s = Some(1.0);
                },
                |c| c.rates.plant_hz = MAX_RATE_HZ + 10,
            ),
            (
                "realtime.startup_timeout_ms",
                |c| c.realtime.startup_timeout_ms = 1,
                |c| c.realtime.startup_timeout_ms = 0,
            ),
            (
                "realtime.gap_event_ms",
                |c| c.realtime.gap_event_ms = 1,
                |c| c.realtime.gap_event_ms = 0,
            ),
            (
                "realtime.max_lag_ms",
                |c| c.realtime.max_lag_ms = 1,
                |c| c.realtime.max_lag_ms = 0,
            ),
            (
                "realtime.outer.budget_us",
                |c| c.realtime.outer.budget_us = Some(1),
                |c| c.realtime.outer.budget_us = Some(0),
            ),
        ];
        assert_eq!(Config::default().validate(), Ok(()));
        for (key, ok, bad) in cases {
            let mut c = Config::default();
            ok(&mut c);
            assert_eq!(c.validate(), Ok(()), "{key}: the last accepted value");
            let mut c = Config::default();
            bad(&mut c);
            match c.validate() {
                Err((k, _)) => assert_eq!(&k, key),
                Ok(()) => panic!("{key}: the first rejected value passes"),
            }
        }
    }

    /// The three ranges, at their edges and on non-finite values, with the message naming the
    /// value.
    #[test]
    fn ranges_reject_exactly_their_complement() {
        for r in [Range::Positive, Range::NonNegative, Range::AboveMinusOne] {
            for v in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                assert!(r.check(v).unwrap_err().contains("finite"));
            }
            assert_eq!(r.check(1.0), Ok(()));
        }
        assert_eq!(Range::Positive.check(1e-300), Ok(()));
        assert_eq!(Range::Positive.check(0.0), Err("must be > 0, got 0".into()));
        assert!(Range::Positive.check(-1.0).is_err());
        assert_eq!(Range::NonNegative.check(0.0), Ok(()));
        assert_eq!(
            Range::NonNegative.check(-0.5),
            Err("must be >= 0, got -0.5".into())
        );
        assert_eq!(Range::AboveMinusOne.check(-0.5), Ok(()));
        assert_eq!(
            Range::AboveMinusOne.check(-1.0),
            Err("must be > -1, got -1".into())
        );
        assert!(Range::AboveMinusOne.check(-2.0).is_err());
    }

    #[test]
    fn error_display_is_one_line_with_or_without_a_key() {
        let e = ConfigError {
            origin: "f.toml".into(),
            key: "plant.slip_scale".into(),
            message: "must be >= 0, got -1".into(),
        };
        assert_eq!(
            e.to_string(),
            "f.toml: plant.slip_scale: must be >= 0, got -1"
        );
        let e = ConfigError {
            key: String::new(),
            ..e
        };
        assert_eq!(e.to_string(), "f.toml: must be >= 0, got -1");
        // A TOML syntax error: no key, the document named, the parser's message on one line.
        let e = Config::from_toml_str("[plant\nslip_scale = 1\n", "bad.toml", &[]).unwrap_err();
        assert_eq!((e.origin.as_str(), e.key.as_str()), ("bad.toml", ""));
        assert!(!e.message.is_empty() && !e.message.contains('\n'), "{e}");
        assert_eq!(one_line("a\n  b\tc "), "a b c");
    }

    /// `name()` is the spelling of the config file (serde's), for every variant; SPEC §6's
    /// start poses and run lengths.
    #[test]
    fn names_poses_and_durations() {
        fn serde_name<T: Serialize>(v: T) -> String {
            #[derive(Serialize)]
            struct W<T> {
                v: T,
            }
            let t = toml::to_string(&W { v }).unwrap();
            t.trim()
                .trim_start_matches("v = ")
                .trim_matches('"')
                .to_string()
        }
        for k in [ScenarioKind::Oval, ScenarioKind::Heart] {
            assert_eq!(k.name(), serde_name(k));
        }
        for k in [ControllerKind::Dob, ControllerKind::Smc] {
            assert_eq!(k.name(), serde_name(k));
        }
        for k in [OuterMode::Lookahead, OuterMode::Switch, OuterMode::Crab] {
            assert_eq!(k.name(), serde_name(k));
        }
        for k in [ClockMode::Realtime, ClockMode::Lockstep] {
            assert_eq!(k.name(), serde_name(k));
        }
        assert_eq!(ScenarioKind::Oval.name(), "oval");
        assert_eq!(ScenarioKind::Oval.start_pose(), [0.7, 1.2, 0.0]);
        assert_eq!(ScenarioKind::Heart.start_pose(), [-1.2, 4.0, 0.0]);
        assert_eq!(ScenarioKind::Oval.default_duration_s(), 20.0);
        assert_eq!(ScenarioKind::Heart.default_duration_s(), 80.0);
        let mut c = Config::default();
        c.scenario.path = "heart".into();
        assert_eq!((c.duration_s(), c.ticks()), (80.0, 80_000));
        c.scenario.duration_s = Some(1.5);
        c.rates.plant_hz = 2000;
        assert_eq!((c.duration_s(), c.ticks()), (1.5, 3000));
    }

    #[test]
    fn switching_functions() {
        let sign = Switching::Sign;
        assert_eq!(sign.apply(0.3, 0.5), 1.0);
        assert_eq!(sign.apply(-1e-9, 0.5), -1.0);
        assert_eq!(sign.apply(0.0, 0.5), 0.0);
        let sat = Switching::Saturation;
        assert_eq!(sat.apply(0.2, 0.5), 0.4);
        assert_eq!(sat.apply(-0.2, 0.5), -0.4);
        assert_eq!(sat.apply(3.0, 0.5), 1.0);
        assert_eq!(sat.apply(-3.0, 0.5), -1.0);
    }

    /// SPEC §2's uncertainty: masses and inertias × (1 + u), geometry unchanged.
    #[test]
    fn mass_scale_scales_masses_and_inertias_only() {
        let p = RobotParams::default();
        let q = p.with_mass_scale(0.2);
        assert_eq!(
            [q.m_g, q.m_w, q.i_g, q.i_w, q.i_d],
            [10.0 * 1.2, 2.0 * 1.2, 4.0 * 1.2, 0.1 * 1.2, 0.05 * 1.2]
        );
        assert_eq!((q.a, q.b, q.r), (p.a, p.b, p.r));
        let q = p.with_mass_scale(-0.5);
        assert_eq!(q.m_g, 5.0);
    }

    #[test]
    fn rate_periods_and_tick_ratios() {
        let r = Rates {
            plant_hz: 2000,
            inner_hz: 500,
            outer_hz: 250,
        };
        assert_eq!(
            (r.plant_dt(), r.inner_dt(), r.outer_dt()),
            (0.0005, 0.002, 0.004)
        );
        assert_eq!((r.inner_every(), r.outer_every()), (4, 8));
    }

    #[test]
    fn budgets_default_to_the_period_or_take_budget_us() {
        let mut c = Config::default();
        assert_eq!(c.budgets_ns(), [1_000_000, 1_000_000, 4_000_000]);
        c.rates.inner_hz = 500;
        c.realtime.plant.budget_us = Some(300);
        assert_eq!(c.budgets_ns(), [300_000, 2_000_000, 4_000_000]);
    }

    /// `--set` parsing, values as TOML or bare words, nested tables created on the way, a value
    /// in the way of a table named, and errors blamed on the override that caused them.
    #[test]
    fn overrides_parse_apply_and_are_blamed() {
        let o = Override::parse(" plant.slip_scale = 0.5 ").unwrap();
        assert_eq!(
            (o.key.as_str(), o.value.as_str()),
            ("plant.slip_scale", "0.5")
        );
        assert_eq!(o.origin(), "--set plant.slip_scale=0.5");
        assert_eq!(o.toml_value(), toml::Value::Float(0.5));
        let w = Override::parse("controller.kind=smc").unwrap();
        assert_eq!(w.toml_value(), toml::Value::String("smc".into()));
        for bad in ["plant.slip_scale", "=1", "  =1"] {
            let e = Override::parse(bad).unwrap_err();
            assert_eq!(e.origin, format!("--set {bad}"));
            assert!(e.message.contains("KEY=VALUE"));
        }
        let mut root = toml::Table::new();
        Override::parse("a.b.c=3")
            .unwrap()
            .apply(&mut root)
            .unwrap();
        assert_eq!(root["a"]["b"]["c"], toml::Value::Integer(3));
        let e = Override::parse("a.b.c.d=1")
            .unwrap()
            .apply(&mut root)
            .unwrap_err();
        assert_eq!(e.key, "a.b.c");
        assert_eq!(e.message, "is a value, not a table");
        assert_eq!(e.origin, "--set a.b.c.d=1");
        // Through the whole path: the value reaches the Config.
        let sets = [Override::parse("rates.inner_hz=500").unwrap()];
        let c = Config::from_toml_str("[plant]\nslip_scale = 0.25\n", "f.toml", &sets).unwrap();
        assert_eq!((c.plant.slip_scale, c.rates.inner_hz), (0.25, 500));
        // Blame: an override of the key, of a table above it, or of a key below it.
        let sets = [
            Override::parse("plant.slip_scale=1").unwrap(),
            Override::parse("rates={ plant_hz = 1000, inner_hz = 300 }").unwrap(),
        ];
        assert_eq!(
            origin_of("rates.inner_hz", "f.toml", &sets),
            "--set rates={ plant_hz = 1000, inner_hz = 300 }"
        );
        assert_eq!(
            origin_of("plant", "f.toml", &sets),
            "--set plant.slip_scale=1"
        );
        assert_eq!(
            origin_of("plant.slip_scale", "f.toml", &sets),
            "--set plant.slip_scale=1"
        );
        assert_eq!(origin_of("robot.m_g", "f.toml", &sets), "f.toml");
        assert_eq!(origin_of("", "f.toml", &sets), "f.toml");
        assert_eq!(origin_of("pla", "f.toml", &sets), "f.toml");
        let e = Config::from_toml_str("", "f.toml", &sets[1..]).unwrap_err();
        assert_eq!(e.key, "rates.inner_hz");
        assert_eq!(e.origin, sets[1].origin());
    }

    /// A configuration far from the default survives `to_toml` and back (the children get
    /// theirs this way): every section, optional keys set.
    #[test]
    fn non_default_config_round_trips() {
        let mut c = Config::default();
        c.scenario.path = "heart".into();
        c.scenario.duration_s = Some(12.5);
        c.robot.m_g = 11.0;
        c.plant.torque_timeout_ms = Some(7);
        c.rates.inner_hz = 500;
        c.controller.kind = ControllerKind::Smc;
        c.controller.outer_mode = OuterMode::Crab;
        c.robot.torque_limit_nm = Some(3.5);
        c.controller.smc.switching = Switching::Saturation;
        c.metrics.settle_band_m = 0.03;
        c.realtime.inner.cpu = Some(1);
        c.realtime.allow_lag = true;
        assert_eq!(c.validate(), Ok(()));
        let text = c.to_toml();
        assert!(text.contains("heart") && text.contains("crab"), "{text}");
        assert_eq!(Config::from_toml_str(&text, EMBEDDED, &[]).unwrap(), c);
    }

    /// The quoted `section.key` names in `text`.
    fn key_literals(text: &str) -> std::collections::BTreeSet<String> {
        text.split('"')
            .skip(1)
            .step_by(2)
            .filter(|l| {
                l.contains('.')
                    && !l.starts_with('.')
                    && !l.ends_with('.')
                    && l.chars()
                        .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || "._".contains(c))
            })
            .map(str::to_string)
            .collect()
    }

    /// Every rule of `Config::validate` has a fixture that trips it: each key the function names
    /// is either range-checked (each such key is then tripped here by `-1`, which every range
    /// rejects) or a key (or the prefix of the keys) of `validate_draws_each_line_where_it_says`.
    /// A new rule without a fixture fails this test.
    #[test]
    fn every_validate_rule_has_a_fixture() {
        let src = include_str!("config.rs");
        let body = |start: &str, end: &str| {
            let a = src.find(start).expect(start);
            let b = a + src[a..].find(end).expect(end);
            &src[a..b]
        };
        let validate = body(
            "    pub fn validate(&self)",
            "\n#[derive(Clone, Copy)]\nenum Range",
        );
        let (ranges, rules) =
            validate.split_at(validate.find("for (key, value, range) in checks").unwrap());
        let fixtures = key_literals(body(
            "    fn validate_draws_each_line_where_it_says",
            "\n    }\n",
        ));
        for key in key_literals(ranges) {
            let o = Override {
                key: key.clone(),
                value: "-1".into(),
            };
            let e = Config::from_toml_str("", "x.toml", &[o]).expect_err(&key);
            assert_eq!(e.key, key, "{e}");
        }
        let missing: Vec<String> = key_literals(rules)
            .into_iter()
            .filter(|k| {
                !fixtures
                    .iter()
                    .any(|f| f == k || f.starts_with(&format!("{k}.")))
            })
            .collect();
        assert!(
            missing.is_empty(),
            "validate rules without a fixture: {missing:?}"
        );
        let n = key_literals(rules).len();
        assert!(n >= 25, "the scan found only {n} rule keys");
    }
}
