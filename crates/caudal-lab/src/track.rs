//! Plain pose CSV: time, x, y, yaw of one body in the pool frame.
//!
//! # Format read
//!
//! ```text
//! # name = head                      (optional: the track's name; "robot" if absent)
//! # any other comment
//! t_s,x_m,y_m,yaw_deg
//! 0.00,0.100,0.200,90.0
//! 0.01,,,                            (a dropped sample: empty cells)
//! 0.02,0.104,0.203,89.5
//! ```
//!
//! - Comments: every line whose first non-blank character is `#`, anywhere in the file. A
//!   comment `# name = VALUE` (key in any case, spaces optional) names the track. Blank lines
//!   are skipped.
//! - Header: the first line that is neither blank nor a comment. It must name exactly four
//!   columns, in any order, each once (names compared without regard to ASCII case or
//!   surrounding spaces):
//!   - time, s: `t_s`, `time_s` or `t`;
//!   - x in the pool plane: `x_m` (m) or `x_mm` (mm);
//!   - y in the pool plane: `y_m` (m) or `y_mm` (mm);
//!   - yaw, counter-clockwise about the vertical seen from above, from the pool's x axis:
//!     `yaw_deg` (degrees) or `yaw_rad` (radians).
//!
//!   Any other column name is refused.
//! - Rows: comma-separated, as many fields as the header (further fields must be empty);
//!   fields may be quoted (`"…"`, `""` for a quote).
//!   The time must be a finite number, increasing strictly from row to row. An empty x, y or
//!   yaw cell, or the text `NaN` (any case), is a dropped sample (`NaN`); any other cell must
//!   be a finite decimal number (`inf` and other text are refused).
//! - Values are converted to SI (m, rad); yaw is wrapped into (−π, π] when it lies outside.
//!
//! [`write_track`] writes `# name = …`, then `t_s,x_m,y_m,yaw_deg`, with `NaN` samples as
//! empty cells and every number in the shortest form that reads back to the same value.

use std::path::Path;

use crate::data::PoseTrack;
use crate::detect::csv;
use crate::error::LabError;

/// The accepted header, for messages.
const ACCEPTED: &str =
    "a track has the columns t_s (or time_s, t), x_m or x_mm, y_m or y_mm, yaw_deg or yaw_rad";

/// Whether a (trimmed, lower-case) header name is an x column (`x_m` or `x_mm`).
pub(crate) fn is_x_column(name: &str) -> bool {
    matches!(name, "x_m" | "x_mm")
}

/// Wrap an angle into (−π, π]; values already inside are returned unchanged.
pub(crate) fn wrap_angle(a: f64) -> f64 {
    use std::f64::consts::PI;
    if !a.is_finite() || (a > -PI && a <= PI) {
        return a;
    }
    // `rem_euclid` is exact, so the result is in [−π, π] whatever the size of `a`.
    let w = (a + PI).rem_euclid(2.0 * PI) - PI;
    if w <= -PI {
        PI
    } else {
        w.min(PI)
    }
}

/// The value of a `# key = value` comment line, if the key is `key` (ASCII case ignored).
pub(crate) fn comment_value<'a>(line: &'a str, key: &str) -> Option<&'a str> {
    let body = line.trim_start().strip_prefix('#')?;
    let (k, v) = body.split_once('=')?;
    k.trim().eq_ignore_ascii_case(key).then(|| v.trim())
}

#[derive(Clone, Copy)]
enum Role {
    Time,
    X(f64),
    Y(f64),
    Yaw(f64),
}

/// Read a pose track from CSV text (format in the [module documentation](self)).
pub fn parse_track(text: &str) -> Result<PoseTrack, LabError> {
    let mut name: Option<String> = None;
    let mut header: Option<(usize, [usize; 4], [f64; 4], usize)> = None;
    let mut track = PoseTrack::default();
    let mut order = csv::TimeOrder::default();
    let mut values = [0.0f64; 4];

    for item in csv::items(text) {
        let rec = match item? {
            csv::CsvItem::Comment { text, .. } => {
                if let Some(v) = comment_value(text, "name") {
                    if !v.is_empty() {
                        name = Some(v.to_string());
                    }
                }
                continue;
            }
            csv::CsvItem::Record(rec) => rec,
        };
        let line_no = rec.line();
        let fields = csv::fields(&rec);
        let Some((hline, cols, scale, width)) = header else {
            header = Some(read_header(&fields, line_no)?);
            continue;
        };
        csv::check_width(
            &fields,
            width,
            line_no,
            &format!("the header on line {hline}"),
        )?;
        for (k, (&c, v)) in cols.iter().zip(values.iter_mut()).enumerate() {
            let cell = fields.get(c).copied().unwrap_or("");
            *v = if k == 0 {
                let t = csv::required_number(cell, line_no, c + 1, "the time")?;
                csv::physical(t, csv::MAX_TIME_S, line_no, c + 1, "the time", "s")?
            } else if k < 3 {
                let x = csv::number(cell, line_no, c + 1)? / scale[k];
                csv::physical(x, csv::MAX_POSITION_M, line_no, c + 1, "a position", "m")?
            } else {
                csv::number(cell, line_no, c + 1)? / scale[k]
            };
        }
        order.check(values[0], line_no, cols[0] + 1)?;
        track.t.push(values[0]);
        track.x.push(values[1]);
        track.y.push(values[2]);
        track.yaw.push(wrap_angle(values[3]));
    }
    if header.is_none() {
        return Err(LabError::format(
            csv::end_line(text),
            0,
            format!("no header line (the file has only comments or blank lines); {ACCEPTED}"),
        ));
    }
    track.name = name.unwrap_or_else(|| "robot".to_string());
    Ok(track)
}

/// The header: its line, the field index of time, x, y, yaw, the divisors that take them to
/// SI, and the width.
fn read_header<S: AsRef<str>>(
    fields: &[S],
    line_no: usize,
) -> Result<(usize, [usize; 4], [f64; 4], usize), LabError> {
    let mut cols: [Option<usize>; 4] = [None; 4];
    let mut scale = [1.0; 4];
    for (c, f) in fields.iter().enumerate() {
        let n = f.as_ref().trim().to_ascii_lowercase();
        let role = match n.as_str() {
            n if csv::is_time_column(n) => Role::Time,
            "x_m" => Role::X(1.0),
            "x_mm" => Role::X(1e3),
            "y_m" => Role::Y(1.0),
            "y_mm" => Role::Y(1e3),
            "yaw_deg" => Role::Yaw(180.0 / std::f64::consts::PI),
            "yaw_rad" => Role::Yaw(1.0),
            _ => {
                return Err(LabError::format(
                    line_no,
                    c + 1,
                    format!(
                        "unknown column `{}`: {ACCEPTED}",
                        csv::shorten(f.as_ref().trim(), 40)
                    ),
                ))
            }
        };
        let (k, s) = match role {
            Role::Time => (0, 1.0),
            Role::X(s) => (1, s),
            Role::Y(s) => (2, s),
            Role::Yaw(s) => (3, s),
        };
        if let Some(prev) = cols[k] {
            return Err(LabError::format(
                line_no,
                c + 1,
                format!(
                    "column `{}` repeats column {} (each of time, x, y, yaw once)",
                    csv::shorten(f.as_ref().trim(), 40),
                    prev + 1
                ),
            ));
        }
        cols[k] = Some(c);
        scale[k] = s;
    }
    let missing = ["time (t_s)", "x (x_m)", "y (y_m)", "yaw (yaw_deg)"];
    let mut found = [0usize; 4];
    for k in 0..4 {
        match cols[k] {
            Some(c) => found[k] = c,
            None => {
                return Err(LabError::format(
                    line_no,
                    0,
                    format!("the header has no {} column; {ACCEPTED}", missing[k]),
                ))
            }
        }
    }
    Ok((line_no, found, scale, fields.len()))
}

/// Read the pose track in the file at `path` (see [`parse_track`]).
pub fn read_track(path: &Path) -> Result<PoseTrack, LabError> {
    let text = csv::read_text(path)?;
    parse_track(&text).map_err(|e| e.in_file(path))
}

/// Write `track` as CSV: a `# name = …` comment, the header `t_s,x_m,y_m,yaw_deg`, one row
/// per time stamp (missing samples as empty cells). Samples past the end of a shorter vector
/// are written as empty cells. A `\n` in the name becomes a space.
pub fn write_track(track: &PoseTrack) -> String {
    let mut out = String::new();
    // Only a line feed can break the comment line; a `\r` inside the name reads back as is.
    out.push_str(&format!("# name = {}\n", track.name.replace('\n', " ")));
    let get = |v: &[f64], k: usize| v.get(k).copied().unwrap_or(f64::NAN);
    let header = ["t_s", "x_m", "y_m", "yaw_deg"].map(csv::Cell::Text);
    let rows = track.t.iter().enumerate().map(|(k, &t)| {
        [
            csv::time_cell(t),
            csv::cell(get(&track.x, k)),
            csv::cell(get(&track.y, k)),
            csv::cell(get(&track.yaw, k).to_degrees()),
        ]
    });
    out.push_str(&csv::csv_string(std::iter::once(header).chain(rows)));
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn wraps_angles() {
        assert_eq!(wrap_angle(PI), PI);
        assert_eq!(wrap_angle(0.5), 0.5);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-15);
        assert!((wrap_angle(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-12);
        assert!((wrap_angle(-7.0 * PI / 2.0) - PI / 2.0).abs() < 1e-12);
        for a in [1e10, -1e10, 1e300, 7.0, -7.0] {
            let w = wrap_angle(a);
            assert!(w > -PI && w <= PI, "{a} → {w}");
        }
    }

    #[test]
    fn reads_units_and_name() {
        let t = parse_track("# name = head\nT,yaw_rad,x_mm,y_mm\n0,1,1000,-500\n1,,,\n").unwrap();
        assert_eq!(t.name, "head");
        assert_eq!(t.t, vec![0.0, 1.0]);
        assert_eq!(t.x[0], 1.0);
        assert_eq!(t.y[0], -0.5);
        assert_eq!(t.yaw[0], 1.0);
        assert!(t.x[1].is_nan() && t.y[1].is_nan() && t.yaw[1].is_nan());
    }

    #[test]
    fn refuses_unknown_and_missing_columns() {
        let e = parse_track("t_s,x_m,y_m,heading\n").unwrap_err();
        assert!(
            matches!(
                e,
                LabError::Format {
                    line: 1,
                    column: 4,
                    ..
                }
            ),
            "{e}"
        );
        let e = parse_track("t_s,x_m,y_m\n").unwrap_err();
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
        let e = parse_track("t_s,x_m,x_mm,y_m,yaw_deg\n").unwrap_err();
        assert!(
            matches!(
                e,
                LabError::Format {
                    line: 1,
                    column: 3,
                    ..
                }
            ),
            "{e}"
        );
        let e = parse_track("# only\n\n").unwrap_err();
        assert!(
            matches!(
                e,
                LabError::Format {
                    line: 3,
                    column: 0,
                    ..
                }
            ),
            "{e}"
        );
    }
}
