//! Formatting shared by the report's sections and its generated findings: numbers as the
//! tables print them, and the figures directory.

use super::run::Outcome;
use super::ReportError;
use sim::plots::{self, Figure};
use std::path::{Path, PathBuf};

pub(super) fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> ReportError + '_ {
    move |source| ReportError::Io {
        path: path.display().to_string(),
        source,
    }
}

/// The figures directory and the figures drawn into it so far.
pub(super) struct Figures {
    pub(super) dir: PathBuf,
    pub(super) drawn: Vec<PathBuf>,
}

impl Figures {
    /// Creates `dir`.
    pub(super) fn new(dir: PathBuf) -> Result<Self, ReportError> {
        std::fs::create_dir_all(&dir).map_err(io_err(&dir))?;
        Ok(Figures {
            dir,
            drawn: Vec::new(),
        })
    }

    /// Draws `fig` as `name` and returns its path relative to the report (`figures/<name>`).
    pub(super) fn draw(&mut self, name: &str, fig: &Figure) -> Result<String, ReportError> {
        let p = self.dir.join(name);
        plots::draw(&p, fig)?;
        self.drawn.push(p);
        Ok(format!("figures/{name}"))
    }
}

/// A length in m: 4 decimals, scientific below 1 mm, "n/a" when not finite.
pub(super) fn m4(v: f64) -> String {
    if !v.is_finite() {
        "n/a".into()
    } else if v != 0.0 && v.abs() < 1e-3 {
        format!("{v:.2e}")
    } else {
        format!("{v:.4}")
    }
}

/// A torque in N·m: one decimal below 1000.
pub(super) fn nm(v: f64) -> String {
    if v >= 1000.0 {
        format!("{v:.0}")
    } else {
        format!("{v:.1}")
    }
}

/// "finished" or the time of divergence, in bold.
pub(super) fn status(o: &Outcome) -> String {
    match o.diverged_t {
        Some(t) => format!("**diverged at t = {t:.2} s**"),
        None => "finished".into(),
    }
}
