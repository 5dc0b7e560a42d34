//! `[plant]`: the emulated robot's test conditions (SPEC §2), its integrator and its safe state.

use super::rates::period_ms;
use super::{invalid, Config, Range, RangeCheck, Rates, ValidationError};
use serde::{Deserialize, Serialize};

/// The plant's torque timeout when `plant.torque_timeout_ms` is absent (and two inner periods
/// are shorter), ms. Short on purpose: a SIGKILLed velocity loop leaves the plant on its last
/// torque for at most this long (2 ticks at 1 kHz), whether or not the supervisor has noticed.
pub const DEFAULT_TORQUE_TIMEOUT_MS: u32 = 2;

/// `[plant]`: the emulated robot's test conditions (SPEC §2) and its integrator.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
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

impl PlantConfig {
    /// The test conditions: uncertainty above −1, the scales ≥ 0.
    pub(super) fn model_ranges(&self) -> [RangeCheck; 3] {
        [
            ("plant.uncertainty", self.uncertainty, Range::AboveMinusOne),
            ("plant.slip_scale", self.slip_scale, Range::NonNegative),
            (
                "plant.disturbance_scale",
                self.disturbance_scale,
                Range::NonNegative,
            ),
        ]
    }

    /// The safe state's speed and gain: ≥ 0 (checked after the controller's ranges).
    pub(super) fn safe_state_ranges(&self) -> [RangeCheck; 2] {
        [
            (
                "plant.safe_speed_rad_s",
                self.safe_speed_rad_s,
                Range::NonNegative,
            ),
            ("plant.brake_gain", self.brake_gain, Range::NonNegative),
        ]
    }

    /// At least one substep; a torque timeout of at least one inner period (its bound,
    /// [`super::MAX_TIMEOUT_MS`], is checked with the other timeouts).
    pub(super) fn check(&self, r: &Rates) -> Result<(), ValidationError> {
        if self.substeps == 0 {
            return Err(invalid("plant.substeps", "must be at least 1"));
        }
        if let Some(ms) = self.torque_timeout_ms {
            if (ms as f64) < period_ms(r.inner_hz) {
                // The torque is renewed once per inner period: a shorter timeout would put the
                // plant in its safe state between two healthy inner steps.
                return Err(invalid(
                    "plant.torque_timeout_ms",
                    format!(
                        "{ms} ms is shorter than one inner period ({} ms at rates.inner_hz = {} Hz)",
                        period_ms(r.inner_hz),
                        r.inner_hz
                    ),
                ));
            }
        }
        Ok(())
    }
}

impl Config {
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
}

#[cfg(test)]
pub(super) mod tests {
    use super::super::testing::{edge, Boundary, Fixture};
    use super::super::MAX_TIMEOUT_MS;
    use super::*;

    pub(crate) const BOUNDARIES: &[Boundary] = &[
        edge!(plant.uncertainty: -0.999, -1.0),
        edge!(plant.slip_scale: 0.0, f64::INFINITY),
        edge!(plant.safe_speed_rad_s: 0.0, -1.0),
        edge!(plant.brake_gain: 0.0, f64::NAN),
        edge!(plant.substeps: 1, 0),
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
        edge!(plant.torque_timeout_ms: Some(MAX_TIMEOUT_MS), Some(MAX_TIMEOUT_MS + 1)),
        edge!(plant.torque_timeout_ms: Some(MAX_TIMEOUT_MS / 2), Some(u32::MAX)),
    ];

    pub(crate) const FIXTURES: &[Fixture] = &[
        (
            "[plant]\nuncertainty = -1.0\n",
            "x.toml: plant.uncertainty: must be > -1, got -1",
        ),
        (
            "[plant]\nbrake_gain = -0.5\n",
            "x.toml: plant.brake_gain: must be >= 0, got -0.5",
        ),
        (
            "[plant]\nsubsteps = 0\n",
            "x.toml: plant.substeps: must be at least 1",
        ),
        (
            "[plant]\ntorque_timeout_ms = 3\n[rates]\ninner_hz = 250\n",
            "x.toml: plant.torque_timeout_ms: 3 ms is shorter than one inner period (4 ms at \
             rates.inner_hz = 250 Hz)",
        ),
        // 0 is shorter than any period: that rule comes before "must be positive".
        (
            "[plant]\ntorque_timeout_ms = 0\n",
            "x.toml: plant.torque_timeout_ms: 0 ms is shorter than one inner period (1 ms at \
             rates.inner_hz = 1000 Hz)",
        ),
        (
            "[plant]\ntorque_timeout_ms = 600001\n",
            "x.toml: plant.torque_timeout_ms: 600001 ms is longer than the maximum, 600000 ms",
        ),
    ];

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
        let e = Config::from_toml_str(
            "[plant]\ntorque_timeout_ms = 3\n[rates]\ninner_hz = 250\nplant_hz = 1000\n",
            "f.toml",
            &[],
        )
        .unwrap_err();
        assert_eq!(e.key, "plant.torque_timeout_ms");
        assert!(e.message.contains("shorter than one inner period"), "{e}");
    }
}
