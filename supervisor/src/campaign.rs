//! What the campaigns of `supervisor run` children ([`crate::faults`], [`crate::latency`])
//! share: the binary each child runs, the configuration passed on to it, the directory they
//! write to, and so the arguments of one child.

use std::ffi::OsString;
use std::path::{Path, PathBuf};

/// How a campaign starts its `supervisor run` children, and where they write.
#[derive(Debug, Clone)]
pub struct Children {
    /// The `supervisor` executable to run each child with.
    pub supervisor: PathBuf,
    /// Configuration arguments passed to every `supervisor run` (`--config`, `--set`, …; not
    /// `--duration`, which each run sets).
    pub config_args: Vec<String>,
    /// Where the logs, summaries and the other outputs go.
    pub out_dir: PathBuf,
}

impl Children {
    /// The arguments of one child: `run --json --out LOG`, the campaign's configuration,
    /// `--duration duration_s`, then `extra`.
    pub fn run_args(&self, log: &Path, duration_s: f64, extra: &[&str]) -> Vec<OsString> {
        let mut a: Vec<OsString> = vec!["run".into(), "--json".into(), "--out".into()];
        a.push(log.into());
        a.extend(self.config_args.iter().map(OsString::from));
        a.push("--duration".into());
        a.push(duration_s.to_string().into());
        a.extend(extra.iter().map(OsString::from));
        a
    }

    /// The file `name` in [`Children::out_dir`].
    pub fn file(&self, name: &str) -> PathBuf {
        self.out_dir.join(name)
    }

    /// Creates [`Children::out_dir`] and its parents.
    pub fn create_out_dir(&self) -> std::io::Result<()> {
        std::fs::create_dir_all(&self.out_dir)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_childs_arguments_put_the_duration_after_the_configuration() {
        let c = Children {
            supervisor: PathBuf::from("supervisor"),
            config_args: vec!["--set".into(), "rates.outer_hz=250".into()],
            out_dir: PathBuf::from("runs"),
        };
        let a = c.run_args(Path::new("runs/x.mcap"), 2.5, &["--clock", "lockstep"]);
        let expected = [
            "run",
            "--json",
            "--out",
            "runs/x.mcap",
            "--set",
            "rates.outer_hz=250",
            "--duration",
            "2.5",
            "--clock",
            "lockstep",
        ];
        assert_eq!(a, expected.map(OsString::from));
    }
}
