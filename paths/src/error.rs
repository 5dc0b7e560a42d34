//! [`PathError`]: everything that can go wrong resolving a path, one line each.

/// Why a path could not be resolved. Every message is one line. File errors name the file, the
/// line (1-based, counted as in the file, comments and blank lines included) and the column;
/// parameter errors name the key as `scenario.<name>.<key>`.
/// Why the caller's file reader ([`crate::ReadFile`]) gave no text: the caller's own error
/// (a shell's I/O error, say), kept as the source of its message.
#[derive(Debug, thiserror::Error)]
#[error(transparent)]
pub struct Unreadable(pub Box<dyn std::error::Error + Send + Sync>);

impl Unreadable {
    /// The reader's error, or a message.
    pub fn new(e: impl Into<Box<dyn std::error::Error + Send + Sync>>) -> Self {
        Unreadable(e.into())
    }
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PathError {
    /// The file has no header line (nothing but blank lines and comments).
    #[error("{file}: empty file (no header line; the header must name t, x, y)")]
    Empty {
        /// The file's name as given.
        file: String,
    },
    /// A required column (t, x, y) is missing, or one of a pair (vx with vy, ax with ay, and
    /// ax, ay need vx, vy).
    #[error("{file}:{line}: missing column `{column}` ({hint})")]
    MissingColumn {
        /// The file's name as given.
        file: String,
        /// The header's line.
        line: usize,
        /// The missing column.
        column: String,
        /// Why it is needed.
        hint: String,
    },
    /// The header names columns other than t, x, y, vx, vy, ax, ay.
    #[error("{file}:{line}: unknown column{} {} (known: t, x, y, vx, vy, ax, ay)",
        if .columns.len() == 1 { "" } else { "s" },
        .columns.iter().map(|c| format!("`{c}`")).collect::<Vec<_>>().join(", "))]
    UnknownColumn {
        /// The file's name as given.
        file: String,
        /// The header's line.
        line: usize,
        /// Every unknown column, in header order.
        columns: Vec<String>,
    },
    /// The header names a column twice.
    #[error("{file}:{line}: column `{column}` appears twice in the header")]
    DuplicateColumn {
        /// The file's name as given.
        file: String,
        /// The header's line.
        line: usize,
        /// The repeated column.
        column: String,
    },
    /// A data line has more or fewer fields than the header has columns.
    #[error("{file}:{line}: {found} fields, but the header names {expected} columns")]
    FieldCount {
        /// The file's name as given.
        file: String,
        /// The line.
        line: usize,
        /// Fields on the line.
        found: usize,
        /// Columns in the header.
        expected: usize,
    },
    /// A field is not a number.
    #[error("{file}:{line}: column `{column}`: not a number: `{text}`")]
    NotANumber {
        /// The file's name as given.
        file: String,
        /// The line.
        line: usize,
        /// The column.
        column: String,
        /// The field, trimmed.
        text: String,
    },
    /// A field is NaN or infinite.
    #[error("{file}:{line}: column `{column}`: not finite: `{text}`")]
    NotFinite {
        /// The file's name as given.
        file: String,
        /// The line.
        line: usize,
        /// The column.
        column: String,
        /// The field, trimmed.
        text: String,
    },
    /// `t` does not increase strictly.
    #[error("{file}:{line}: column `t`: {t} is not after the previous {previous}")]
    NotIncreasing {
        /// The file's name as given.
        file: String,
        /// The line.
        line: usize,
        /// This line's t, as written.
        t: String,
        /// The previous sample's t, as written.
        previous: String,
    },
    /// A time step longer than 0.1 s (the sample rate must be 10 Hz or more).
    #[error("{file}:{line}: column `t`: {t} is {step} s after the previous {previous}; steps must be at most 0.1 s (10 Hz or faster)")]
    StepTooLong {
        /// The file's name as given.
        file: String,
        /// The line.
        line: usize,
        /// This line's t, as written.
        t: String,
        /// The previous sample's t, as written.
        previous: String,
        /// The step, s, formatted to at most 9 decimals.
        step: String,
    },
    /// Fewer than 4 samples.
    #[error("{file}: {count} samples; a path needs at least 4")]
    TooFewSamples {
        /// The file's name as given.
        file: String,
        /// Samples found.
        count: usize,
    },
    /// `scenario.path` is no built-in and the reader could not read it as a file.
    #[error("scenario.path = `{spec}`: not a built-in path ({builtins}) and not a readable file: {reason}")]
    Unresolved {
        /// The spec as given.
        spec: String,
        /// The built-in names, comma-separated.
        builtins: String,
        /// The reader's message.
        reason: String,
    },
    /// A parameter table names a key the built-in does not have.
    #[error("{key}: unknown key (allowed: {allowed})")]
    UnknownKey {
        /// `scenario.<name>.<key>`.
        key: String,
        /// The built-in's keys, comma-separated, or "none".
        allowed: String,
    },
    /// A parameter (or the built-in's table) has the wrong TOML type.
    #[error("{key}: expected {expected}, found {found}")]
    WrongType {
        /// `scenario.<name>.<key>` (or `scenario.<name>` for the table).
        key: String,
        /// What the key takes.
        expected: String,
        /// The TOML type found.
        found: String,
    },
    /// A parameter is NaN, infinite or outside its allowed range.
    #[error("{key}: {value} is out of range (allowed: {range})")]
    OutOfRange {
        /// `scenario.<name>.<key>`.
        key: String,
        /// The value, as parsed.
        value: String,
        /// The allowed range, e.g. `(0, 10000]`.
        range: String,
    },
    /// The random path found no draw within its bounds.
    #[error("{key}: no draw in {draws} meets the bounds ({bounds}); widen the speed range, raise max_curvature_per_m or size_m")]
    NoDraw {
        /// `scenario.random`.
        key: String,
        /// Draws tried.
        draws: usize,
        /// The bounds, in words.
        bounds: String,
    },
}

impl PathError {
    /// The variant's name in snake case (the fixture files are named after it).
    pub fn kind(&self) -> &'static str {
        match self {
            PathError::Empty { .. } => "empty",
            PathError::MissingColumn { .. } => "missing_column",
            PathError::UnknownColumn { .. } => "unknown_column",
            PathError::DuplicateColumn { .. } => "duplicate_column",
            PathError::FieldCount { .. } => "field_count",
            PathError::NotANumber { .. } => "not_a_number",
            PathError::NotFinite { .. } => "not_finite",
            PathError::NotIncreasing { .. } => "not_increasing",
            PathError::StepTooLong { .. } => "step_too_long",
            PathError::TooFewSamples { .. } => "too_few_samples",
            PathError::Unresolved { .. } => "unresolved",
            PathError::UnknownKey { .. } => "unknown_key",
            PathError::WrongType { .. } => "wrong_type",
            PathError::OutOfRange { .. } => "out_of_range",
            PathError::NoDraw { .. } => "no_draw",
        }
    }

    /// The kinds (see [`PathError::kind`]) that a CSV file's text can cause.
    pub const FILE_KINDS: &'static [&'static str] = &[
        "empty",
        "missing_column",
        "unknown_column",
        "duplicate_column",
        "field_count",
        "not_a_number",
        "not_finite",
        "not_increasing",
        "step_too_long",
        "too_few_samples",
    ];
}
