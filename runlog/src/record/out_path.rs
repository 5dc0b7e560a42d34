//! The default output of a run (`runs/<UTC date-time>.mcap`), claimed so that two runs never
//! write one file.

use sim::wall::{civil_from_days, unix_now_ns};
use std::path::PathBuf;

/// The default output of a run: `runs/<UTC date-time>.mcap`, as `runs/20261213T110203Z.mcap`.
pub fn default_out_path() -> PathBuf {
    let secs = unix_now_ns() / 1_000_000_000;
    let (days, rem) = (secs / 86_400, secs % 86_400);
    let (y, mo, d) = civil_from_days(days as i64);
    PathBuf::from(format!(
        "runs/{y:04}{mo:02}{d:02}T{:02}{:02}{:02}Z.mcap",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    ))
}

/// [`default_out_path`], claimed for this run: the file is created empty and exclusively
/// (`O_EXCL`), and if a run that started in the same second already has the name, the next free
/// one of `<stamp>-2.mcap`, `<stamp>-3.mcap`, … is taken. Two runs at once must not write one
/// file: each would truncate the other's log. Where `runs/` cannot be created or written, the
/// plain name comes back and the recorder reports the error as it would have.
pub fn claim_default_out_path() -> PathBuf {
    claim_unique(&default_out_path())
}

/// `base` or the first free `<stem>-N.<ext>` beside it (N = 2, 3, …), created empty (see
/// [`claim_default_out_path`]).
fn claim_unique(base: &std::path::Path) -> PathBuf {
    if let Some(dir) = base.parent().filter(|d| !d.as_os_str().is_empty()) {
        let _ = std::fs::create_dir_all(dir);
    }
    let stem = base.file_stem().map(|s| s.to_string_lossy().into_owned());
    let ext = base.extension().map(|s| s.to_string_lossy().into_owned());
    for n in 1..1000 {
        let candidate = match (n, &stem) {
            (1, _) | (_, None) => base.to_path_buf(),
            (n, Some(stem)) => base.with_file_name(match &ext {
                Some(ext) => format!("{stem}-{n}.{ext}"),
                None => format!("{stem}-{n}"),
            }),
        };
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&candidate)
        {
            Ok(_) => return candidate,
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(_) => break,
        }
    }
    base.to_path_buf()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two claims of one name get two files: the name, then `-2`, then `-3`.
    #[test]
    fn claimed_names_never_collide() {
        let dir = std::env::temp_dir().join(format!("wmr-claim-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let base = dir.join("20261217T152745Z.mcap");
        let a = claim_unique(&base);
        let b = claim_unique(&base);
        let c = claim_unique(&base);
        assert_eq!(a, base);
        assert_eq!(b, dir.join("20261217T152745Z-2.mcap"));
        assert_eq!(c, dir.join("20261217T152745Z-3.mcap"));
        assert!(a.exists() && b.exists() && c.exists(), "each is created");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn civil_dates() {
        assert_eq!(civil_from_days(0), (1970, 1, 1));
        assert_eq!(civil_from_days(20_800), (2026, 12, 13));
    }
}
