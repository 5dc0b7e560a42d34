//! `[controller.crab]`: the crab-angle estimate of outer mode `crab` (SPEC §4).

use super::{invalid, Range, RangeCheck, ValidationError};
use serde::{Deserialize, Serialize};
use std::f64::consts::{FRAC_PI_2, PI};

/// `[controller.crab]`: the crab-angle estimate of outer mode `crab` (SPEC §4).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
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

impl CrabParams {
    /// Time constants and speeds; the angles positive (their upper bounds are rules below).
    pub(super) fn ranges(&self) -> [RangeCheck; 8] {
        [
            ("controller.crab.tau_s", self.tau_s, Range::Positive),
            (
                "controller.crab.max_angle_rad",
                self.max_angle_rad,
                Range::Positive,
            ),
            (
                "controller.crab.min_speed_mps",
                self.min_speed_mps,
                Range::NonNegative,
            ),
            (
                "controller.crab.full_speed_mps",
                self.full_speed_mps,
                Range::Positive,
            ),
            (
                "controller.crab.lead_filter_s",
                self.lead_filter_s,
                Range::NonNegative,
            ),
            (
                "controller.crab.flip_blend_s",
                self.flip_blend_s,
                Range::NonNegative,
            ),
            ("controller.crab.fade_s", self.fade_s, Range::NonNegative),
            (
                "controller.crab.fade_in_angle_rad",
                self.fade_in_angle_rad,
                Range::Positive,
            ),
        ]
    }

    /// The estimate's clip is below π/2 (a crab angle of π/2 is moving sideways).
    pub(super) fn check_max_angle(&self) -> Result<(), ValidationError> {
        if self.max_angle_rad >= FRAC_PI_2 {
            return Err(invalid(
                "controller.crab.max_angle_rad",
                format!("must be below π/2, got {}", self.max_angle_rad),
            ));
        }
        Ok(())
    }

    /// The flip angle is in (π/2, π].
    pub(super) fn check_flip_angle(&self) -> Result<(), ValidationError> {
        let flip = self.flip_angle_rad;
        if !(flip > FRAC_PI_2 && flip <= PI) {
            return Err(invalid(
                "controller.crab.flip_angle_rad",
                format!("must be above π/2 and at most π, got {flip}"),
            ));
        }
        Ok(())
    }

    /// The reverse angle is in [π/2, π].
    pub(super) fn check_reverse_angle(&self) -> Result<(), ValidationError> {
        let rev = self.reverse_angle_rad;
        if !(FRAC_PI_2..=PI).contains(&rev) {
            return Err(invalid(
                "controller.crab.reverse_angle_rad",
                format!("must be from π/2 to π, got {rev}"),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::super::testing::{edge, Boundary, Fixture};
    use super::*;

    pub(crate) const BOUNDARIES: &[Boundary] = &[
        edge!(controller.crab.max_angle_rad: FRAC_PI_2 - 1e-4, FRAC_PI_2),
        edge!(controller.crab.lead_filter_s: 0.0, -1e-12),
        edge!(controller.crab.flip_blend_s: 0.0, -1e-12),
        edge!(controller.crab.fade_s: 0.0, f64::NEG_INFINITY),
        edge!(controller.crab.fade_in_angle_rad: 1e-9, 0.0),
        edge!(controller.crab.flip_angle_rad: PI, FRAC_PI_2),
        edge!(controller.crab.flip_angle_rad: FRAC_PI_2 + 1e-4, PI + 1e-9),
        edge!(controller.crab.reverse_angle_rad: FRAC_PI_2, FRAC_PI_2 - 1e-9),
        (
            "controller.crab.reverse_angle_rad",
            |c| c.controller.crab.reverse_angle_rad = PI,
            |c| c.controller.crab.reverse_angle_rad = f64::NAN,
        ),
    ];

    pub(crate) const FIXTURES: &[Fixture] = &[
        (
            "[controller.crab]\ntau_s = 0.0\n",
            "x.toml: controller.crab.tau_s: must be > 0, got 0",
        ),
        (
            "[controller.crab]\nmax_angle_rad = 1.6\n",
            "x.toml: controller.crab.max_angle_rad: must be below π/2, got 1.6",
        ),
        (
            "[controller.crab]\nflip_angle_rad = 1.5\n",
            "x.toml: controller.crab.flip_angle_rad: must be above π/2 and at most π, got 1.5",
        ),
        (
            "[controller.crab]\nflip_angle_rad = 3.2\n",
            "x.toml: controller.crab.flip_angle_rad: must be above π/2 and at most π, got 3.2",
        ),
        (
            "[controller.crab]\nreverse_angle_rad = 1.0\n",
            "x.toml: controller.crab.reverse_angle_rad: must be from π/2 to π, got 1",
        ),
        (
            "[controller.crab]\nreverse_angle_rad = nan\n",
            "x.toml: controller.crab.reverse_angle_rad: must be from π/2 to π, got NaN",
        ),
    ];
}
