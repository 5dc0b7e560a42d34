//! cyclictest (rt-tests), the reference timer-latency test, run at the plant's priority and
//! period, and its histogram output parsed.
//!
//! `cyclictest -m -p PRIO -i INTERVAL_US -l LOOPS -q -h MAX_US` prints one line per µs bucket
//! (`000012 000274`: 274 wake-ups 12 µs late) and a footer (`# Total:`, `# Min Latencies:`,
//! `# Avg Latencies:`, `# Max Latencies:`, `# Histogram Overflows:`); samples beyond MAX_US are
//! only counted as overflows (their values are lost), so percentiles that fall among them are
//! reported as the measured maximum.

use std::process::Command;

/// Why there is no cyclictest histogram.
#[derive(Debug, thiserror::Error)]
pub enum CyclictestError {
    /// The text has no `# Total:` footer.
    #[error("no `# Total:` line: not cyclictest -h output")]
    NotItsOutput,
    /// The `cyclictest` binary could not be started.
    #[error("cyclictest is not installed ({0}): apt-get install rt-tests to compare")]
    NotInstalled(std::io::Error),
    /// cyclictest ran and failed.
    #[error("cyclictest failed ({status}): {stderr}")]
    Failed {
        /// Its exit status.
        status: std::process::ExitStatus,
        /// Its standard error, trimmed.
        stderr: String,
    },
}

/// Largest latency the histogram keeps, µs.
pub const HIST_MAX_US: u64 = 20_000;

/// A parsed cyclictest histogram.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CyclicHistogram {
    /// (µs, count), ascending, buckets with samples only.
    pub buckets: Vec<(u64, u64)>,
    /// Samples in total (histogram + overflows).
    pub total: u64,
    /// Minimum, µs.
    pub min_us: u64,
    /// Average, µs.
    pub avg_us: u64,
    /// Maximum, µs.
    pub max_us: u64,
    /// Samples beyond the histogram's range.
    pub overflows: u64,
}

fn footer(line: &str, key: &str) -> Option<u64> {
    line.strip_prefix(key)?
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

/// Parses cyclictest's `-h` output (one thread). Errors name what is missing.
pub fn parse(text: &str) -> Result<CyclicHistogram, CyclictestError> {
    let mut h = CyclicHistogram::default();
    let mut saw_total = false;
    for line in text.lines() {
        let line = line.trim();
        if let Some(v) = footer(line, "# Total:") {
            h.total = v;
            saw_total = true;
        } else if let Some(v) = footer(line, "# Min Latencies:") {
            h.min_us = v;
        } else if let Some(v) = footer(line, "# Avg Latencies:") {
            h.avg_us = v;
        } else if let Some(v) = footer(line, "# Max Latencies:") {
            h.max_us = v;
        } else if let Some(v) = footer(line, "# Histogram Overflows:") {
            h.overflows = v;
        } else if !line.starts_with('#') && !line.is_empty() {
            let mut it = line.split_whitespace();
            if let (Some(a), Some(b)) = (it.next(), it.next()) {
                if let (Ok(us), Ok(n)) = (a.parse::<u64>(), b.parse::<u64>()) {
                    if n > 0 {
                        h.buckets.push((us, n));
                    }
                }
            }
        }
    }
    if !saw_total {
        return Err(CyclictestError::NotItsOutput);
    }
    h.buckets.sort_unstable();
    Ok(h)
}

impl CyclicHistogram {
    /// The latency at quantile `q` (0..=1), µs; within the overflows: the maximum.
    pub fn quantile_us(&self, q: f64) -> u64 {
        let target = (q * self.total as f64).ceil().max(1.0) as u64;
        let mut seen = 0;
        for &(us, n) in &self.buckets {
            seen += n;
            if seen >= target {
                return us;
            }
        }
        self.max_us
    }

    /// Samples at or beyond `us`.
    pub fn at_least(&self, us: u64) -> u64 {
        self.buckets
            .iter()
            .filter(|b| b.0 >= us)
            .map(|b| b.1)
            .sum::<u64>()
            + self.overflows
    }
}

/// Runs cyclictest for `loops` wake-ups every `interval_us` at SCHED_FIFO `priority`, or says
/// why it could not.
pub fn run(priority: u8, interval_us: u64, loops: u64) -> Result<CyclicHistogram, CyclictestError> {
    let out = Command::new("cyclictest")
        .args([
            "-m",
            "-p",
            &priority.max(1).to_string(),
            "-i",
            &interval_us.to_string(),
            "-l",
            &loops.to_string(),
            "-q",
            "-h",
            &HIST_MAX_US.to_string(),
        ])
        .output()
        .map_err(CyclictestError::NotInstalled)?;
    if !out.status.success() {
        return Err(CyclictestError::Failed {
            status: out.status,
            stderr: String::from_utf8_lossy(&out.stderr).trim().to_string(),
        });
    }
    parse(&String::from_utf8_lossy(&out.stdout))
}

#[cfg(test)]
mod tests {
    use super::*;

    const SAMPLE: &str = "# /dev/cpu_dma_latency set to 0us\n# Histogram\n000000 000000\n\
        000005 000002\n000006 000005\n000012 000090\n000100 000002\n000101 000000\n\
        # Total: 000000100\n# Min Latencies: 00005\n# Avg Latencies: 00015\n\
        # Max Latencies: 09000\n# Histogram Overflows: 00001\n\
        # Histogram Overflow at cycle number:\n# Thread 0: 00042\n";

    #[test]
    fn parses_buckets_and_footer() {
        let h = parse(SAMPLE).unwrap();
        assert_eq!(h.buckets, vec![(5, 2), (6, 5), (12, 90), (100, 2)]);
        assert_eq!(
            (h.total, h.min_us, h.avg_us, h.max_us, h.overflows),
            (100, 5, 15, 9000, 1)
        );
        assert_eq!(h.quantile_us(0.5), 12);
        assert_eq!(h.quantile_us(0.99), 100);
        assert_eq!(h.quantile_us(1.0), 9000, "the overflow: the measured max");
        assert_eq!(h.at_least(100), 3);
    }

    #[test]
    fn rejects_what_is_not_cyclictest_output() {
        assert!(matches!(
            parse("hello\n"),
            Err(CyclictestError::NotItsOutput)
        ));
    }
}
