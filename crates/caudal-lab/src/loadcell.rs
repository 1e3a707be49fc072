//! Load-cell log of the thrust rig: time, force at the cell, and the rig's lever ratio.
//!
//! # Format read
//!
//! ```text
//! # lever_ratio = 2.5                (the rig's l_cell / l_thrust; see ForceLog)
//! # any other comment
//! t_s,force_n
//! 0.000,0.412
//! 0.001,                             (a missing sample: empty cell)
//! 0.002,0.409
//! ```
//!
//! - Comments: every line whose first non-blank character is `#`, anywhere in the file.
//!   The comment `# lever_ratio = VALUE` (key in any case, spaces optional) gives the lever
//!   ratio; it may appear once, and VALUE must be a finite number > 0. Blank lines are
//!   skipped.
//! - The lever ratio passed to [`parse_loadcell`] overrides the file's. With neither, the log
//!   is refused with a [`LabError::Format`] naming `lever_ratio` (line of the header,
//!   column 0). An argument that is not finite and > 0 is refused with
//!   [`LabError::Invalid`].
//! - Header: the first line that is neither blank nor a comment, exactly two columns in any
//!   order (names compared without regard to ASCII case or surrounding spaces):
//!   - time, s: `t_s`, `time_s` or `t`;
//!   - force measured at the cell: `force_n` (newtons) or `force_kgf` (kilogram-force, as
//!     many hand-held gauges show; converted with standard gravity, 1 kgf = 9.80665 N).
//!
//!   Any other column is refused.
//! - Rows: as many fields as the header (further fields must be empty). The time must be a
//!   finite number, increasing strictly from row to row. An empty force cell, or `NaN` (any
//!   case), is a missing sample (`NaN`); any other cell must be a finite decimal number.
//!
//! [`write_loadcell`] writes `# lever_ratio = …`, then `t_s,force_n`.

use std::path::Path;

use crate::data::ForceLog;
use crate::detect::csv;
use crate::error::LabError;
use crate::track::comment_value;

/// Standard gravity, m/s², for `force_kgf` columns.
pub const STANDARD_GRAVITY: f64 = 9.80665;

/// Whether a (trimmed, lower-case) header name is a force column.
pub(crate) fn is_force_column(name: &str) -> bool {
    matches!(name, "force_n" | "force_kgf")
}

/// Read a load-cell log from CSV text (format in the [module documentation](self)).
///
/// `lever_ratio`, when given, overrides the file's `# lever_ratio = …` comment.
pub fn parse_loadcell(text: &str, lever_ratio: Option<f64>) -> Result<ForceLog, LabError> {
    if let Some(r) = lever_ratio {
        if !(r.is_finite() && r > 0.0) {
            return Err(LabError::Invalid {
                field: "lever_ratio".to_string(),
                value: r,
                allowed: "a finite number > 0".to_string(),
            });
        }
    }
    let mut in_file: Option<(f64, usize)> = None;
    // (line, time field, force field, force scale to N, width)
    let mut header: Option<(usize, usize, usize, f64, usize)> = None;
    let mut log = ForceLog::default();
    let mut order = csv::TimeOrder::default();

    for item in csv::items(text) {
        let rec = match item? {
            csv::CsvItem::Comment { line, text } => {
                if let Some(v) = comment_value(text, "lever_ratio") {
                    if let Some((_, first)) = in_file {
                        return Err(LabError::format(
                            line,
                            0,
                            format!("lever_ratio is given a second time (first on line {first})"),
                        ));
                    }
                    let r = v.parse::<f64>().ok().filter(|r| r.is_finite() && *r > 0.0);
                    match r {
                        Some(r) if !v.is_empty() => in_file = Some((r, line)),
                        _ => {
                            return Err(LabError::format(
                                line,
                                0,
                                format!(
                                    "lever_ratio must be a finite number > 0, found `{}`",
                                    csv::shorten(v, 40)
                                ),
                            ))
                        }
                    }
                }
                continue;
            }
            csv::CsvItem::Record(rec) => rec,
        };
        let line_no = rec.line();
        let fields = csv::fields(&rec);
        let Some((hline, tc, fc, scale, width)) = header else {
            header = Some(read_header(&fields, line_no)?);
            continue;
        };
        csv::check_width(
            &fields,
            width,
            line_no,
            &format!("the header on line {hline}"),
        )?;
        let cell = |c: usize| fields.get(c).copied().unwrap_or("");
        let t = csv::required_number(cell(tc), line_no, tc + 1, "the time")?;
        let t = csv::physical(t, csv::MAX_TIME_S, line_no, tc + 1, "the time", "s")?;
        order.check(t, line_no, tc + 1)?;
        let f = csv::number(cell(fc), line_no, fc + 1)? * scale;
        if f.is_infinite() {
            return Err(LabError::format(
                line_no,
                fc + 1,
                "the force is out of range once converted to newtons",
            ));
        }
        let f = csv::physical(f, csv::MAX_FORCE_N, line_no, fc + 1, "the force", "N")?;
        log.t.push(t);
        log.force_n.push(f);
    }
    let Some((hline, ..)) = header else {
        return Err(LabError::format(
            csv::end_line(text),
            0,
            "no header line `t_s,force_n` (the file has only comments or blank lines)",
        ));
    };
    log.lever_ratio = match (lever_ratio, in_file) {
        (Some(r), _) => r,
        (None, Some((r, _))) => r,
        (None, None) => {
            return Err(LabError::format(
                hline,
                0,
                "no lever_ratio: add a comment line `# lever_ratio = …` (l_cell / l_thrust) \
                 or pass the ratio",
            ))
        }
    };
    Ok(log)
}

fn read_header<S: AsRef<str>>(
    fields: &[S],
    line_no: usize,
) -> Result<(usize, usize, usize, f64, usize), LabError> {
    let mut time = None;
    let mut force: Option<(usize, f64)> = None;
    for (c, f) in fields.iter().enumerate() {
        let n = f.as_ref().trim().to_ascii_lowercase();
        let repeated = if csv::is_time_column(&n) {
            time.replace(c).is_some()
        } else if n == "force_n" {
            force.replace((c, 1.0)).is_some()
        } else if n == "force_kgf" {
            force.replace((c, STANDARD_GRAVITY)).is_some()
        } else {
            return Err(LabError::format(
                line_no,
                c + 1,
                format!(
                    "unknown column `{}`: a load-cell log has the columns t_s (or time_s, t) \
                     and force_n (or force_kgf)",
                    csv::shorten(f.as_ref().trim(), 40)
                ),
            ));
        };
        if repeated {
            return Err(LabError::format(
                line_no,
                c + 1,
                "a time or force column is given twice",
            ));
        }
    }
    match (time, force) {
        (Some(t), Some((f, s))) => Ok((line_no, t, f, s, fields.len())),
        (None, _) => Err(LabError::format(
            line_no,
            0,
            "the header has no time column (t_s, time_s or t)",
        )),
        (_, None) => Err(LabError::format(
            line_no,
            0,
            "the header has no force column (force_n or force_kgf)",
        )),
    }
}

/// Read the load-cell log in the file at `path` (see [`parse_loadcell`]).
pub fn read_loadcell(path: &Path, lever_ratio: Option<f64>) -> Result<ForceLog, LabError> {
    let text = csv::read_text(path)?;
    parse_loadcell(&text, lever_ratio).map_err(|e| e.in_file(path))
}

/// Write `log` as CSV: `# lever_ratio = …`, the header `t_s,force_n`, one row per time stamp
/// (missing samples, and samples past the end of a shorter force vector, as empty cells).
pub fn write_loadcell(log: &ForceLog) -> String {
    let mut out = format!(
        "# lever_ratio = {}\n",
        caudal_io::format_f64(log.lever_ratio)
    );
    let header = [csv::Cell::Text("t_s"), csv::Cell::Text("force_n")];
    let rows = log.t.iter().enumerate().map(|(k, &t)| {
        [
            csv::time_cell(t),
            csv::cell(log.force_n.get(k).copied().unwrap_or(f64::NAN)),
        ]
    });
    out.push_str(&csv::csv_string(std::iter::once(header).chain(rows)));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lever_ratio_from_file_or_argument() {
        let text = "# lever_ratio = 2.5\nt_s,force_n\n0,1\n";
        assert_eq!(parse_loadcell(text, None).unwrap().lever_ratio, 2.5);
        assert_eq!(parse_loadcell(text, Some(3.0)).unwrap().lever_ratio, 3.0);
        let e = parse_loadcell("t_s,force_n\n0,1\n", None).unwrap_err();
        assert!(
            matches!(e, LabError::Format { line: 1, column: 0, ref message, .. } if message.contains("lever_ratio"))
        );
        assert!(matches!(
            parse_loadcell(text, Some(-1.0)),
            Err(LabError::Invalid { .. })
        ));
        let e = parse_loadcell("# LEVER_RATIO=0\nt_s,force_n\n", None).unwrap_err();
        assert!(
            matches!(
                e,
                LabError::Format {
                    line: 1,
                    column: 0,
                    ..
                }
            ),
            "{e}"
        );
    }

    #[test]
    fn kgf_is_converted() {
        let log = parse_loadcell("# lever_ratio=1\ntime_s,force_kgf\n0,1\n1,\n", None).unwrap();
        assert_eq!(log.force_n[0], STANDARD_GRAVITY);
        assert!(log.force_n[1].is_nan());
    }
}
