//! `[rates]`: the loop rates (the struct is defined with the tick schedule it sets, in
//! [`crate::schedule`]; its rules are here).

use super::{invalid, ValidationError};

/// `[rates]` (defined with the tick schedule it sets).
pub use crate::schedule::Rates;

/// The fastest rate `rates.plant_hz` may be, Hz (a 10 µs tick).
pub const MAX_RATE_HZ: u32 = 100_000;

/// The period of a loop at `hz`, ms, as the rules and their messages state it (unrounded).
pub(super) fn period_ms(hz: u32) -> f64 {
    1000.0 / hz as f64
}

/// `key`'s rate `hz` divides `other_key`'s rate `other` (both positive), else the error on `key`.
fn divides(key: &str, hz: u32, other_key: &str, other: u32) -> Result<(), ValidationError> {
    if other.is_multiple_of(hz) {
        Ok(())
    } else {
        Err(invalid(
            key,
            format!("{hz} Hz does not divide {other_key} = {other} Hz"),
        ))
    }
}

impl Rates {
    /// Every rate positive and at most [`MAX_RATE_HZ`]; the inner and outer rates divide the
    /// plant's, and the outer rate divides the inner one.
    pub(super) fn check(&self) -> Result<(), ValidationError> {
        for (key, hz) in [
            ("rates.plant_hz", self.plant_hz),
            ("rates.inner_hz", self.inner_hz),
            ("rates.outer_hz", self.outer_hz),
        ] {
            if hz == 0 {
                return Err(invalid(key, "must be a positive rate in Hz"));
            }
            if hz > MAX_RATE_HZ {
                return Err(invalid(
                    key,
                    format!("{hz} Hz is above the maximum, {MAX_RATE_HZ} Hz"),
                ));
            }
        }
        let (plant, inner, outer) = (self.plant_hz, self.inner_hz, self.outer_hz);
        divides("rates.inner_hz", inner, "rates.plant_hz", plant)?;
        divides("rates.outer_hz", outer, "rates.plant_hz", plant)?;
        if outer > inner {
            return Err(invalid(
                "rates.outer_hz",
                format!("{outer} Hz is faster than rates.inner_hz = {inner} Hz"),
            ));
        }
        // Otherwise outer ticks fall between inner ticks and v_d reaches the inner loop with a
        // delay that varies from step to step (measured: it destabilises the DOB).
        divides("rates.outer_hz", outer, "rates.inner_hz", inner)
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::super::testing::{edge, Boundary, Fixture};
    use super::*;

    pub(crate) const BOUNDARIES: &[Boundary] = &[
        edge!(rates.plant_hz: 1000, 0),
        (
            "rates.plant_hz",
            |c| {
                c.rates.plant_hz = MAX_RATE_HZ;
                c.scenario.duration_s = Some(1.0);
            },
            |c| c.rates.plant_hz = MAX_RATE_HZ + 10,
        ),
        edge!(rates.inner_hz: 500, 300),
        edge!(rates.outer_hz: 200, 400),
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
    ];

    pub(crate) const FIXTURES: &[Fixture] = &[
        (
            "[rates]\nplant_hz = 0\n",
            "x.toml: rates.plant_hz: must be a positive rate in Hz",
        ),
        (
            "[rates]\nouter_hz = 0\n",
            "x.toml: rates.outer_hz: must be a positive rate in Hz",
        ),
        (
            "[rates]\nplant_hz = 200000\n",
            "x.toml: rates.plant_hz: 200000 Hz is above the maximum, 100000 Hz",
        ),
        (
            "[rates]\ninner_hz = 300\n",
            "x.toml: rates.inner_hz: 300 Hz does not divide rates.plant_hz = 1000 Hz",
        ),
        (
            "[rates]\nouter_hz = 300\n",
            "x.toml: rates.outer_hz: 300 Hz does not divide rates.plant_hz = 1000 Hz",
        ),
        (
            "[rates]\ninner_hz = 500\nouter_hz = 1000\n",
            "x.toml: rates.outer_hz: 1000 Hz is faster than rates.inner_hz = 500 Hz",
        ),
        (
            "[rates]\nplant_hz = 1200\ninner_hz = 400\nouter_hz = 300\n",
            "x.toml: rates.outer_hz: 300 Hz does not divide rates.inner_hz = 400 Hz",
        ),
    ];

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
        assert_eq!((period_ms(250), period_ms(3)), (4.0, 1000.0 / 3.0));
    }
}
