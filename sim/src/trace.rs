//! The per-tick trace: one CSV row per plant tick, full f64 precision.
//!
//! `(x … w_l)` is the state at t; `(tau_r, tau_l)` is the torque applied over `[t, t + dt)`;
//! `(x_d, y_d)` is D(t); `(vd_r, vd_l)` the wheel-speed reference in force.

use std::io::{self, BufRead, Write};

/// CSV header of the trace.
pub const HEADER: &str = "t,x,y,theta,w_r,w_l,tau_r,tau_l,x_d,y_d,vd_r,vd_l";

/// One plant tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TraceRow {
    /// Simulated time, s.
    pub t: f64,
    /// x of M, m.
    pub x: f64,
    /// y of M, m.
    pub y: f64,
    /// Heading, rad.
    pub theta: f64,
    /// Right wheel speed, rad/s.
    pub w_r: f64,
    /// Left wheel speed, rad/s.
    pub w_l: f64,
    /// Right torque over [t, t+dt), N·m.
    pub tau_r: f64,
    /// Left torque over [t, t+dt), N·m.
    pub tau_l: f64,
    /// x_D(t), m.
    pub x_d: f64,
    /// y_D(t), m.
    pub y_d: f64,
    /// Right wheel-speed reference, rad/s.
    pub vd_r: f64,
    /// Left wheel-speed reference, rad/s.
    pub vd_l: f64,
}

impl TraceRow {
    /// The row of a *plant/state* `s` at `t` (a run of the processes, live or from its log):
    /// `tau` the torque applied over `[t, t + dt)`, `desired` D(t), `v_d` the reference in
    /// force.
    pub fn of_state(
        t: f64,
        s: &wire::messages::PlantState,
        tau: [f64; 2],
        desired: [f64; 2],
        v_d: [f64; 2],
    ) -> TraceRow {
        TraceRow {
            t,
            x: s.x,
            y: s.y,
            theta: s.theta,
            w_r: s.wheel_speed[0],
            w_l: s.wheel_speed[1],
            tau_r: tau[0],
            tau_l: tau[1],
            x_d: desired[0],
            y_d: desired[1],
            vd_r: v_d[0],
            vd_l: v_d[1],
        }
    }

    /// The fields in header order.
    pub fn fields(&self) -> [f64; 12] {
        [
            self.t, self.x, self.y, self.theta, self.w_r, self.w_l, self.tau_r, self.tau_l,
            self.x_d, self.y_d, self.vd_r, self.vd_l,
        ]
    }

    /// Position error |D − M|, m.
    pub fn error_m(&self) -> f64 {
        (self.x_d - self.x).hypot(self.y_d - self.y)
    }
}

/// Writes the header and rows. Rust's `{}` for f64 is the shortest text that parses back to
/// the same bits, so the CSV is lossless.
pub fn write_csv(mut w: impl Write, rows: &[TraceRow]) -> io::Result<()> {
    writeln!(w, "{HEADER}")?;
    for r in rows {
        write_row(&mut w, r)?;
    }
    w.flush()
}

/// Writes one row (after a [`HEADER`] line), as [`write_csv`] does.
pub fn write_row(mut w: impl Write, r: &TraceRow) -> io::Result<()> {
    let f = r.fields();
    writeln!(
        w,
        "{},{},{},{},{},{},{},{},{},{},{},{}",
        f[0], f[1], f[2], f[3], f[4], f[5], f[6], f[7], f[8], f[9], f[10], f[11]
    )
}

/// A trace CSV written row by row as a run goes (`--trace`): memory independent of the run's
/// length. The first write error is kept and returned by [`CsvWriter::finish`].
pub struct CsvWriter {
    path: std::path::PathBuf,
    w: io::BufWriter<std::fs::File>,
    error: Option<io::Error>,
}

/// Why a trace file could not be written; names the file.
#[derive(Debug, thiserror::Error)]
pub enum TraceWriteError {
    /// It could not be created.
    #[error("cannot create {}: {source}", path.display())]
    Create {
        /// The file.
        path: std::path::PathBuf,
        /// Why.
        source: io::Error,
    },
    /// Writing it failed.
    #[error("cannot write {}: {source}", path.display())]
    Write {
        /// The file.
        path: std::path::PathBuf,
        /// Why.
        source: io::Error,
    },
}

impl CsvWriter {
    /// Creates the file and writes the header; the error names the file.
    pub fn create(path: &std::path::Path) -> Result<CsvWriter, TraceWriteError> {
        let f = std::fs::File::create(path).map_err(|source| TraceWriteError::Create {
            path: path.to_path_buf(),
            source,
        })?;
        let mut w = io::BufWriter::new(f);
        writeln!(w, "{HEADER}").map_err(|source| TraceWriteError::Write {
            path: path.to_path_buf(),
            source,
        })?;
        Ok(CsvWriter {
            path: path.to_path_buf(),
            w,
            error: None,
        })
    }

    /// Appends a row (after an error, nothing more is written).
    pub fn row(&mut self, r: &TraceRow) {
        if self.error.is_none() {
            if let Err(e) = write_row(&mut self.w, r) {
                self.error = Some(e);
            }
        }
    }

    /// Flushes; the first error, naming the file.
    pub fn finish(mut self) -> Result<(), TraceWriteError> {
        let result = match self.error.take() {
            Some(e) => Err(e),
            None => self.w.flush(),
        };
        result.map_err(|source| TraceWriteError::Write {
            path: self.path,
            source,
        })
    }
}

/// Why a trace does not read back. Every message names the line (1-based).
#[derive(Debug, thiserror::Error)]
pub enum TraceReadError {
    /// No line at all.
    #[error("empty file: no header")]
    Empty,
    /// The first line is not [`HEADER`].
    #[error("line 1: expected header `{HEADER}`, got `{0}`")]
    Header(String),
    /// Reading a line failed.
    #[error("line {line}: {source}")]
    Io {
        /// The line.
        line: usize,
        /// Why.
        source: io::Error,
    },
    /// A row with more than 12 cells.
    #[error("line {0}: more than 12 columns")]
    TooManyColumns(usize),
    /// A row with fewer than 12 cells.
    #[error("line {line}: {n} columns, expected 12")]
    TooFewColumns {
        /// The line.
        line: usize,
        /// Its cells.
        n: usize,
    },
    /// A cell that is not a number.
    #[error("line {line}, column {column}: {source}")]
    Number {
        /// The line.
        line: usize,
        /// The column (1-based).
        column: usize,
        /// Why.
        source: std::num::ParseFloatError,
    },
}

/// Reads a trace written by [`write_csv`]. Errors name the line.
pub fn read_csv(r: impl BufRead) -> Result<Vec<TraceRow>, TraceReadError> {
    let mut lines = r.lines();
    match lines.next() {
        Some(Ok(h)) if h.trim() == HEADER => {}
        Some(Ok(h)) => return Err(TraceReadError::Header(h)),
        Some(Err(source)) => return Err(TraceReadError::Io { line: 1, source }),
        None => return Err(TraceReadError::Empty),
    }
    let mut rows = Vec::new();
    for (i, line) in lines.enumerate() {
        let line_no = i + 2;
        let line = line.map_err(|source| TraceReadError::Io {
            line: line_no,
            source,
        })?;
        let mut f = [0.0; 12];
        let mut n = 0;
        for (j, cell) in line.split(',').enumerate() {
            if j >= 12 {
                return Err(TraceReadError::TooManyColumns(line_no));
            }
            f[j] = cell
                .trim()
                .parse()
                .map_err(|source| TraceReadError::Number {
                    line: line_no,
                    column: j + 1,
                    source,
                })?;
            n += 1;
        }
        if n != 12 {
            return Err(TraceReadError::TooFewColumns { line: line_no, n });
        }
        rows.push(TraceRow {
            t: f[0],
            x: f[1],
            y: f[2],
            theta: f[3],
            w_r: f[4],
            w_l: f[5],
            tau_r: f[6],
            tau_l: f[7],
            x_d: f[8],
            y_d: f[9],
            vd_r: f[10],
            vd_l: f[11],
        });
    }
    Ok(rows)
}
