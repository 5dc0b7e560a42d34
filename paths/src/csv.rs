//! CSV path files: parsing, validation and the choice of interpolant.
//!
//! Format. The first line that is neither blank nor a comment (`#` after optional whitespace) is
//! the header; it must name `t`, `x`, `y` in any order and may name `vx, vy` (together) and
//! `ax, ay` (together, and only with `vx, vy`: accelerations without velocities are refused,
//! since positions and accelerations alone leave the velocities to a spline that could not honour
//! both). Fields are separated by `,` and may carry whitespace; lines may end in `\r\n`. Units:
//! t in s, x, y in m, vx, vy in m/s, ax, ay in m/s². `t` must increase strictly in steps of at most
//! 0.1 s (plus 1e-9 s for decimal rounding): 10 Hz or faster. At least 4 samples. The first
//! sample's t becomes the path's t = 0 (every t is shifted by it). A leading UTF-8 byte-order
//! mark is ignored.

use crate::spline::{self, Knot};
use crate::{PathError, SplineKind};

/// The longest step allowed between two samples, s (10 Hz), and the rounding allowance, s.
const MAX_STEP_S: f64 = 0.1;
const STEP_SLACK_S: f64 = 1e-9;
/// The columns a file may name, in the order stored.
const COLUMNS: [&str; 7] = ["t", "x", "y", "vx", "vy", "ax", "ay"];

/// Numbers to at most 9 decimals, trailing zeros dropped (for messages).
fn short(x: f64) -> String {
    let s = format!("{x:.9}");
    let s = s.trim_end_matches('0');
    s.trim_end_matches('.').to_string()
}

/// The knots and the interpolation of a file's text (see the module doc for the format).
pub(crate) fn parse(file: &str, text: &str) -> Result<(Vec<Knot>, SplineKind), PathError> {
    // A byte-order mark (as spreadsheets write) is no part of the header.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut lines = text
        .split('\n')
        .enumerate()
        .map(|(i, l)| (i + 1, l.strip_suffix('\r').unwrap_or(l)))
        .filter(|(_, l)| {
            let l = l.trim();
            !l.is_empty() && !l.starts_with('#')
        });
    let Some((header_line, header)) = lines.next() else {
        return Err(PathError::Empty { file: file.into() });
    };
    let header = Header::parse(file, header_line, header)?;
    let (has_v, has_a) = (header.index[3].is_some(), header.index[5].is_some());
    let rows = rows(file, &header, lines)?;
    if rows.len() < 4 {
        return Err(PathError::TooFewSamples {
            file: file.into(),
            count: rows.len(),
        });
    }
    Ok(knots(&rows, has_v, has_a))
}

/// What a file's header names.
struct Header {
    /// Column index of each known name ([`COLUMNS`] order).
    index: [Option<usize>; 7],
    /// Which known name each header field is.
    fields_of: Vec<usize>,
}

impl Header {
    /// The header line `header` (line `header_line` of `file`): every field a known column,
    /// none twice, t, x, y present and the optional columns in their pairs.
    fn parse(file: &str, header_line: usize, header: &str) -> Result<Header, PathError> {
        // Column index of each known name, and which header field is which.
        let mut index: [Option<usize>; 7] = [None; 7];
        let mut unknown = Vec::new();
        let mut fields_of = Vec::new();
        for (i, name) in header.split(',').map(str::trim).enumerate() {
            match COLUMNS.iter().position(|c| *c == name) {
                Some(c) if index[c].is_some() => {
                    return Err(PathError::DuplicateColumn {
                        file: file.into(),
                        line: header_line,
                        column: name.into(),
                    })
                }
                Some(c) => {
                    index[c] = Some(i);
                    fields_of.push(c);
                }
                None => {
                    unknown.push(name.to_string());
                    fields_of.push(usize::MAX);
                }
            }
        }
        if !unknown.is_empty() {
            return Err(PathError::UnknownColumn {
                file: file.into(),
                line: header_line,
                columns: unknown,
            });
        }
        required_columns(file, header_line, &index)?;
        Ok(Header { index, fields_of })
    }
}

/// t, x, y present; vx, vy and ax, ay each both or neither; ax, ay only with vx, vy.
fn required_columns(
    file: &str,
    header_line: usize,
    index: &[Option<usize>; 7],
) -> Result<(), PathError> {
    let missing = |column: &str, hint: &str| PathError::MissingColumn {
        file: file.into(),
        line: header_line,
        column: column.into(),
        hint: hint.into(),
    };
    const REQUIRED: &str = "the header must name t, x, y; vx, vy, ax, ay are optional";
    for c in 0..3 {
        if index[c].is_none() {
            return Err(missing(COLUMNS[c], REQUIRED));
        }
    }
    for (a, b) in [(3, 4), (5, 6)] {
        match (index[a], index[b]) {
            (Some(_), None) => {
                return Err(missing(
                    COLUMNS[b],
                    &format!("{} and {} go together", COLUMNS[a], COLUMNS[b]),
                ))
            }
            (None, Some(_)) => {
                return Err(missing(
                    COLUMNS[a],
                    &format!("{} and {} go together", COLUMNS[a], COLUMNS[b]),
                ))
            }
            _ => {}
        }
    }
    let (has_v, has_a) = (index[3].is_some(), index[5].is_some());
    if has_a && !has_v {
        return Err(missing("vx", "ax, ay need vx, vy"));
    }
    Ok(())
}

/// The data lines after the header as rows [t, x, y, vx, vy, ax, ay] (absent columns 0), t
/// shifted to the first sample's and increasing in steps of at most [`MAX_STEP_S`].
fn rows<'a>(
    file: &str,
    header: &Header,
    lines: impl Iterator<Item = (usize, &'a str)>,
) -> Result<Vec<[f64; 7]>, PathError> {
    let ncols = header.fields_of.len();
    let mut rows: Vec<[f64; 7]> = Vec::new();
    let mut first_t = 0.0;
    let mut prev_text = String::new();
    for (line, l) in lines {
        let fields: Vec<&str> = l.split(',').map(str::trim).collect();
        if fields.len() != ncols {
            return Err(PathError::FieldCount {
                file: file.into(),
                line,
                found: fields.len(),
                expected: ncols,
            });
        }
        let mut row = parse_row(file, line, &fields, &header.fields_of)?;
        let t_text = fields[header.index[0].unwrap_or(0)];
        match rows.last() {
            None => first_t = row[0],
            Some(prev) => {
                let t = row[0] - first_t;
                // The comparison is on the shifted times, the ones the path keeps (finite, or
                // ±∞ for absurd files: never NaN).
                if t <= prev[0] {
                    return Err(PathError::NotIncreasing {
                        file: file.into(),
                        line,
                        t: t_text.into(),
                        previous: prev_text,
                    });
                }
                if t - prev[0] > MAX_STEP_S + STEP_SLACK_S {
                    return Err(PathError::StepTooLong {
                        file: file.into(),
                        line,
                        t: t_text.into(),
                        previous: prev_text,
                        step: short(t - prev[0]),
                    });
                }
            }
        }
        row[0] -= first_t;
        prev_text = t_text.to_string();
        rows.push(row);
    }
    Ok(rows)
}

/// One data line's fields (line `line`), each a finite number, as a row in [`COLUMNS`] order
/// (absent columns 0); `fields_of` says which column each field is.
fn parse_row(
    file: &str,
    line: usize,
    fields: &[&str],
    fields_of: &[usize],
) -> Result<[f64; 7], PathError> {
    let mut row = [0.0; 7];
    for (&text, &c) in fields.iter().zip(fields_of) {
        let column = COLUMNS[c];
        let x: f64 = text.parse().map_err(|_| PathError::NotANumber {
            file: file.into(),
            line,
            column: column.into(),
            text: text.into(),
        })?;
        if !x.is_finite() {
            return Err(PathError::NotFinite {
                file: file.into(),
                line,
                column: column.into(),
                text: text.into(),
            });
        }
        row[c] = x;
    }
    Ok(row)
}

/// The knots of the rows and their interpolation: the derivatives a file does not give from
/// the not-a-knot cubic spline (see the module doc of the crate).
fn knots(rows: &[[f64; 7]], has_v: bool, has_a: bool) -> (Vec<Knot>, SplineKind) {
    let t: Vec<f64> = rows.iter().map(|r| r[0]).collect();
    let column = |c: usize| -> Vec<f64> { rows.iter().map(|r| r[c]).collect() };
    let mut knots: Vec<Knot> = rows
        .iter()
        .map(|r| Knot {
            t: r[0],
            p: [r[1], r[2]],
            v: [r[3], r[4]],
            a: [r[5], r[6]],
        })
        .collect();
    let kind = if has_a {
        SplineKind::QuinticHermite
    } else if has_v {
        // ẍ from the not-a-knot cubic spline through the velocity samples.
        for j in 0..2 {
            let v = column(3 + j);
            let m = spline::not_a_knot_moments(&t, &v);
            for (k, a) in knots.iter_mut().zip(spline::slopes(&t, &v, &m)) {
                k.a[j] = a;
            }
        }
        SplineKind::HermiteVelocitySpline
    } else {
        // The not-a-knot cubic spline through the positions: its slopes and moments.
        for j in 0..2 {
            let p = column(1 + j);
            let m = spline::not_a_knot_moments(&t, &p);
            let s = spline::slopes(&t, &p, &m);
            for ((k, v), a) in knots.iter_mut().zip(s).zip(m) {
                k.v[j] = v;
                k.a[j] = a;
            }
        }
        SplineKind::CubicNotAKnot
    };
    (knots, kind)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_numbers() {
        assert_eq!(short(0.25), "0.25");
        assert_eq!(short(0.19999999999999996), "0.2");
        assert_eq!(short(2.0), "2");
        assert_eq!(short(0.1000001), "0.1000001");
    }

    #[test]
    fn header_order_whitespace_comments_and_crlf() {
        let text = "# a path\r\n\r\n  y , t,x \r\n0,0,0\r\n  # mid comment\n1, 0.1 ,0.5\n2,0.2,1\n3,0.3,1.5\n";
        let (k, kind) = parse("f", text).unwrap();
        assert_eq!(kind, SplineKind::CubicNotAKnot);
        assert_eq!(k.len(), 4);
        assert_eq!(k[1].t, 0.1);
        assert_eq!(k[1].p, [0.5, 1.0]);
        // A straight line at (5, 10) m/s: the spline's slopes and zero curvature.
        for kn in &k {
            assert!((kn.v[0] - 5.0).abs() < 1e-12 && (kn.v[1] - 10.0).abs() < 1e-12);
            assert!(kn.a[0].abs() < 1e-9 && kn.a[1].abs() < 1e-9);
        }
    }

    #[test]
    fn a_byte_order_mark_is_ignored() {
        let (k, _) = parse("f", "\u{feff}t,x,y\n0,0,0\n0.1,1,0\n0.2,2,0\n0.3,3,0\n").unwrap();
        assert_eq!(k.len(), 4);
        let e = parse("f", "x\u{feff},t,y\n").unwrap_err();
        assert!(
            e.to_string().starts_with("f:1: unknown column `x\u{feff}`"),
            "{e}"
        );
    }

    #[test]
    fn the_first_t_becomes_zero() {
        let (k, _) = parse("f", "t,x,y\n-5,0,0\n-4.95,1,0\n-4.9,2,0\n-4.85,3,0\n").unwrap();
        let t: Vec<f64> = k.iter().map(|k| k.t).collect();
        assert_eq!(t, vec![0.0, -4.95 + 5.0, -4.9 + 5.0, -4.85 + 5.0]);
        let (k, _) = parse("f", "t,x,y\n7,0,0\n7.1,1,0\n7.2,2,0\n7.3,3,0\n").unwrap();
        assert_eq!(k[0].t, 0.0);
        assert_eq!(k[3].t, 7.3 - 7.0);
    }

    #[test]
    fn steps_of_exactly_a_tenth_pass_and_longer_fail() {
        let ok = "t,x,y\n1.0,0,0\n1.1,0,0\n1.2,0,0\n1.3,0,0\n";
        assert!(parse("f", ok).is_ok());
        let e = parse("f", "t,x,y\n0,0,0\n0.1,0,0\n0.2000001,0,0\n0.3,0,0\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "f:4: column `t`: 0.2000001 is 0.1000001 s after the previous 0.1; steps must be at most 0.1 s (10 Hz or faster)"
        );
    }

    #[test]
    fn pairs_and_velocity_only_files() {
        for (header, error) in [
            ("t,x,y,vy", "missing column `vx` (vx and vy go together)"),
            ("t,x,y,vx", "missing column `vy` (vx and vy go together)"),
            (
                "t,x,y,vx,vy,ay",
                "missing column `ax` (ax and ay go together)",
            ),
            (
                "t,x,y,vx,vy,ax",
                "missing column `ay` (ax and ay go together)",
            ),
            ("t,x,y,ax,ay", "missing column `vx` (ax, ay need vx, vy)"),
            (
                "x,y",
                "missing column `t` (the header must name t, x, y; vx, vy, ax, ay are optional)",
            ),
            (
                "t,x,q,r",
                "unknown columns `q`, `r` (known: t, x, y, vx, vy, ax, ay)",
            ),
        ] {
            let e = parse("f", &format!("{header}\n")).unwrap_err();
            assert_eq!(e.to_string(), format!("f:1: {error}"), "{header}");
        }
        let e = parse("f", "t,y\n").unwrap_err();
        assert!(e.to_string().starts_with("f:1: missing column `x` "), "{e}");
        // Velocities given: kept as given; accelerations from the spline through them (v = t²:
        // a cubic spline reproduces it, so a = 2t).
        let text: String = std::iter::once("t,x,y,vx,vy\n".to_string())
            .chain((0..6).map(|i| {
                let t = i as f64 * 0.1;
                format!("{t},{},{},{},{}\n", t * t * t / 3.0, 0.0, t * t, -1.0)
            }))
            .collect();
        let (k, kind) = parse("f", &text).unwrap();
        assert_eq!(kind, SplineKind::HermiteVelocitySpline);
        for kn in &k {
            assert_eq!(kn.v, [kn.t * kn.t, -1.0]);
            assert!(
                (kn.a[0] - 2.0 * kn.t).abs() < 1e-12 && kn.a[1].abs() < 1e-12,
                "{kn:?}"
            );
        }
        // Everything given: kept bit for bit.
        let (k, kind) = parse(
            "f",
            "vx,t,ay,x,vy,ax,y\n1,0,2,3,4,5,6\n1,0.1,2,3,4,5,6\n1,0.2,2,3,4,5,6\n1,0.3,2,3,4,5,6\n",
        )
        .unwrap();
        assert_eq!(kind, SplineKind::QuinticHermite);
        assert_eq!(k[2].t, 0.2);
        assert_eq!(
            (k[2].p, k[2].v, k[2].a),
            ([3.0, 6.0], [1.0, 4.0], [5.0, 2.0])
        );
    }
}
