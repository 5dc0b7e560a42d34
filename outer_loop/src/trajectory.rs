//! The reference of a run: a [`paths::Path`] (SPEC §6 and §8) behind the name the loops use.
//!
//! The laws see only x_D, ẋ_D, ẍ_D ([`RefSample`]); which path they come from (the paper's
//! oval (34) and heart (35), a parameterised built-in or a user's file) is the `paths` crate's
//! business. A `Trajectory` is cheap to clone (the data sit behind an `Arc`) and `sample`
//! neither allocates nor fails.

use msgs::config::Config;
pub use paths::RefSample;

/// A reference trajectory, evaluated at time t (s).
#[derive(Debug, Clone)]
pub struct Trajectory(paths::Path);

impl Trajectory {
    /// The paper's oval (34): x_D = 1 + sin t, y_D = cos t, speed exactly 1 m/s.
    pub fn oval() -> Trajectory {
        Trajectory::builtin("oval")
    }

    /// The paper's heart (35) with correction §7.4: period 40 s, zero speed at its cusps
    /// t = 20 k s.
    pub fn heart() -> Trajectory {
        Trajectory::builtin("heart")
    }

    fn builtin(name: &str) -> Trajectory {
        match paths::Path::resolve(name, None, &mut |_| {
            Err(paths::Unreadable::new("a built-in reads no file"))
        }) {
            Ok(p) => Trajectory(p),
            Err(e) => unreachable!("built-in {name} without parameters: {e}"),
        }
    }

    /// The trajectory of a (validated) configuration: `scenario.path`.
    pub fn of(cfg: &Config) -> Trajectory {
        Trajectory(cfg.path())
    }

    /// The path itself.
    pub fn path(&self) -> &paths::Path {
        &self.0
    }

    /// The instants in [0, `duration_s`] where the reference stops (a local speed minimum
    /// below 0.05 m/s): the heart's cusps at t = 20 k s; none on the oval. Used to take the
    /// stops out of the tracking metrics.
    pub fn cusps(&self, duration_s: f64) -> Vec<f64> {
        self.0.stops(duration_s)
    }

    /// The period of a closed path, s (oval 2π, heart 40); None for an open one.
    pub fn period_s(&self) -> Option<f64> {
        self.0.period_s()
    }

    /// D(t), Ḋ(t), D̈(t).
    pub fn sample(&self, t: f64) -> RefSample {
        self.0.sample(t)
    }

    /// The path's name: the built-in's or the file's as given.
    pub fn name(&self) -> &str {
        self.0.name()
    }
}

impl PartialEq for Trajectory {
    /// Same name and same samples at the first instants and over 100 s (a cheap check that
    /// suffices for the tests and configuration comparisons that use it).
    fn eq(&self, other: &Trajectory) -> bool {
        self.name() == other.name()
            && (0..=100).all(|i| self.sample(i as f64) == other.sample(i as f64))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The listed cusps are where the speed vanishes, and the speed vanishes nowhere else.
    #[test]
    fn cusps_are_exactly_the_zero_speed_instants() {
        let h = Trajectory::heart();
        let cusps = h.cusps(80.0);
        assert_eq!(cusps, vec![0.0, 20.0, 40.0, 60.0, 80.0]);
        for &t in &cusps {
            let v = h.sample(t).v;
            assert!(v[0].hypot(v[1]) < 1e-12, "speed at {t}: {v:?}");
        }
        assert!(Trajectory::oval().cusps(20.0).is_empty());
    }

    #[test]
    fn the_paper_paths_have_their_periods_and_start_points() {
        assert_eq!(Trajectory::oval().period_s(), Some(std::f64::consts::TAU));
        assert_eq!(Trajectory::heart().period_s(), Some(40.0));
        assert_eq!(Trajectory::heart().sample(0.0).p, [0.0, 5.0]);
        assert_eq!(Trajectory::oval().sample(0.0).p, [1.0, 1.0]);
        assert_eq!(Trajectory::oval().name(), "oval");
        assert!(Trajectory::oval() != Trajectory::heart());
        let cfg = Config::default();
        assert!(Trajectory::of(&cfg) == Trajectory::oval());
    }
}
