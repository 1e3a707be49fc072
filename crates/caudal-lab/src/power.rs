//! Power log: time, and supply voltage and current per motor.
//!
//! # Format read
//!
//! One voltage per motor:
//!
//! ```text
//! # any comment
//! t_s,voltage_1_v,current_1_a,voltage_2_v,current_2_a
//! 0.000,7.41,0.82,7.40,0.64
//! 0.001,7.41,,7.40,0.66             (a missing sample: empty cell)
//! ```
//!
//! or one shared supply voltage (every motor on the same rail):
//!
//! ```text
//! t_s,voltage_v,current_1_a,current_2_a
//! 0.000,7.41,0.82,0.64
//! ```
//!
//! - Comments: every line whose first non-blank character is `#`, anywhere; blank lines are
//!   skipped.
//! - Header: the first line that is neither blank nor a comment. Column names are compared
//!   without regard to ASCII case or surrounding spaces; columns may come in any order:
//!   - time, s: `t_s`, `time_s` or `t` (exactly one);
//!   - `current_<motor>_a`: the current of motor `<motor>`, A (at least one motor);
//!   - `voltage_<motor>_v`: that motor's supply voltage, V;
//!   - `voltage_v`: a supply voltage shared by every motor that has no `voltage_<motor>_v`
//!     of its own (the two forms may be mixed).
//!
//!   `<motor>` is the motor's name (`1`, `2`, …, or e.g. `tail`): letters, digits, `_`, `-`
//!   and `.`, kept as written. Every motor needs a current column and a voltage (its own or
//!   the shared one); a voltage column without a current, a column given twice, or any other
//!   column is refused. Motors are listed in the order their first column appears.
//! - Rows: as many fields as the header (further fields must be empty). The time must be a
//!   finite number, increasing strictly from row to row. An empty cell, or `NaN` (any case),
//!   is a missing sample (`NaN`); any other cell must be a finite decimal number. A shared
//!   voltage is copied into each motor's channel.
//!
//! [`write_power`] writes the per-motor form `t_s,voltage_<m>_v,current_<m>_a,…`.

use std::collections::HashMap;
use std::path::Path;

use crate::data::{MotorChannel, PowerLog};
use crate::detect::csv;
use crate::error::LabError;

/// The motor label of a `current_<m>_a` column name (already trimmed and lower-cased when
/// only testing; `raw` keeps the case of the label).
fn label<'a>(raw: &'a str, prefix: &str, suffix: &str) -> Option<&'a str> {
    let lower = raw.to_ascii_lowercase();
    if raw.len() < prefix.len() + suffix.len() + 1
        || !lower.starts_with(prefix)
        || !lower.ends_with(suffix)
    {
        return None;
    }
    raw.get(prefix.len()..raw.len() - suffix.len())
}

/// Whether a motor label is allowed: letters, digits, `_`, `-`, `.`.
fn valid_label(l: &str) -> bool {
    !l.is_empty()
        && l.chars()
            .all(|c| c.is_alphanumeric() || matches!(c, '_' | '-' | '.'))
}

/// Whether a (trimmed, lower-case) header name is a `current_<motor>_a` column.
pub(crate) fn is_current_column(name: &str) -> bool {
    label(name, "current_", "_a").is_some_and(valid_label)
}

#[derive(Default)]
struct MotorCols {
    name: String,
    voltage: Option<usize>,
    current: Option<usize>,
}

struct Header {
    line: usize,
    time: usize,
    /// Per motor: voltage field, current field.
    motors: Vec<(String, usize, usize)>,
    width: usize,
}

fn read_header<S: AsRef<str>>(fields: &[S], line_no: usize) -> Result<Header, LabError> {
    let mut time = None;
    let mut shared = None;
    let mut motors: Vec<MotorCols> = Vec::new();
    let mut index: HashMap<String, usize> = HashMap::new();
    for (c, f) in fields.iter().enumerate() {
        let raw = f.as_ref().trim();
        let lower = raw.to_ascii_lowercase();
        let twice = || {
            LabError::format(
                line_no,
                c + 1,
                format!("column `{}` is given twice", csv::shorten(raw, 40)),
            )
        };
        if csv::is_time_column(&lower) {
            if time.replace(c).is_some() {
                return Err(twice());
            }
            continue;
        }
        if lower == "voltage_v" {
            if shared.replace(c).is_some() {
                return Err(twice());
            }
            continue;
        }
        let (m, is_voltage) = match (label(raw, "voltage_", "_v"), label(raw, "current_", "_a")) {
            (Some(m), _) => (m, true),
            (None, Some(m)) => (m, false),
            (None, None) => {
                return Err(LabError::format(
                    line_no,
                    c + 1,
                    format!(
                        "unknown column `{}`: a power log has t_s (or time_s, t), \
                         current_<motor>_a, and voltage_<motor>_v or a shared voltage_v",
                        csv::shorten(raw, 40)
                    ),
                ))
            }
        };
        if !valid_label(m) {
            return Err(LabError::format(
                line_no,
                c + 1,
                format!(
                    "motor name `{}` in column `{}` may only hold letters, digits, `_`, `-`, `.`",
                    csv::shorten(m, 40),
                    csv::shorten(raw, 40)
                ),
            ));
        }
        let k = *index.entry(m.to_string()).or_insert_with(|| {
            motors.push(MotorCols {
                name: m.to_string(),
                ..MotorCols::default()
            });
            motors.len() - 1
        });
        let slot = if is_voltage {
            &mut motors[k].voltage
        } else {
            &mut motors[k].current
        };
        if slot.replace(c).is_some() {
            return Err(twice());
        }
    }
    let Some(time) = time else {
        return Err(LabError::format(
            line_no,
            0,
            "the header has no time column (t_s, time_s or t)",
        ));
    };
    if motors.is_empty() {
        return Err(LabError::format(
            line_no,
            0,
            "the header has no current_<motor>_a column",
        ));
    }
    let mut out = Vec::with_capacity(motors.len());
    for m in motors {
        match (m.voltage.or(shared), m.current) {
            (Some(v), Some(i)) => out.push((m.name, v, i)),
            (_, None) => {
                return Err(LabError::format(
                    line_no,
                    m.voltage.map_or(0, |v| v + 1),
                    format!(
                        "motor `{}` has a voltage but no current_{}_a column",
                        m.name, m.name
                    ),
                ))
            }
            (None, Some(i)) => {
                return Err(LabError::format(
                    line_no,
                    i + 1,
                    format!(
                        "motor `{}` has no voltage: add voltage_{}_v or a shared voltage_v",
                        m.name, m.name
                    ),
                ))
            }
        }
    }
    Ok(Header {
        line: line_no,
        time,
        motors: out,
        width: fields.len(),
    })
}

/// Read a power log from CSV text (format in the [module documentation](self)).
pub fn parse_power(text: &str) -> Result<PowerLog, LabError> {
    let mut header: Option<Header> = None;
    let mut log = PowerLog::default();
    let mut order = csv::TimeOrder::default();
    let mut row: Vec<f64> = Vec::new();
    for rec in csv::rows(text) {
        let rec = rec?;
        let line_no = rec.line();
        let fields = csv::fields(&rec);
        let Some(h) = &header else {
            let h = read_header(&fields, line_no)?;
            log.motors = h
                .motors
                .iter()
                .map(|(name, _, _)| MotorChannel {
                    name: name.clone(),
                    ..MotorChannel::default()
                })
                .collect();
            header = Some(h);
            continue;
        };
        csv::check_width(
            &fields,
            h.width,
            line_no,
            &format!("the header on line {}", h.line),
        )?;
        let cell = |c: usize| fields.get(c).copied().unwrap_or("");
        let t = csv::required_number(cell(h.time), line_no, h.time + 1, "the time")?;
        let t = csv::physical(t, csv::MAX_TIME_S, line_no, h.time + 1, "the time", "s")?;
        order.check(t, line_no, h.time + 1)?;
        row.clear();
        for (c, f) in fields.iter().enumerate().take(h.width) {
            row.push(if c == h.time {
                t
            } else {
                csv::number(f, line_no, c + 1)?
            });
        }
        log.t.push(t);
        for (ch, (_, v, i)) in log.motors.iter_mut().zip(&h.motors) {
            let volts = row.get(*v).copied().unwrap_or(f64::NAN);
            let amps = row.get(*i).copied().unwrap_or(f64::NAN);
            ch.voltage_v.push(csv::physical(
                volts,
                csv::MAX_VOLTAGE_V,
                line_no,
                v + 1,
                "the voltage",
                "V",
            )?);
            ch.current_a.push(csv::physical(
                amps,
                csv::MAX_CURRENT_A,
                line_no,
                i + 1,
                "the current",
                "A",
            )?);
        }
    }
    if header.is_none() {
        return Err(LabError::format(
            csv::end_line(text),
            0,
            "no header line `t_s,voltage_1_v,current_1_a,…` (the file has only comments or \
             blank lines)",
        ));
    }
    Ok(log)
}

/// Read the power log in the file at `path` (see [`parse_power`]).
pub fn read_power(path: &Path) -> Result<PowerLog, LabError> {
    let text = csv::read_text(path)?;
    parse_power(&text).map_err(|e| e.in_file(path))
}

/// Write `log` as CSV in the per-motor form `t_s,voltage_<m>_v,current_<m>_a,…`.
///
/// A motor name with characters a header cannot hold has them replaced by `_`; an empty name
/// becomes the motor's number from 1, and a name already used gets `_<number>` appended.
/// Missing samples, and samples past the end of a shorter vector, are empty cells.
pub fn write_power(log: &PowerLog) -> String {
    let mut used: Vec<String> = Vec::new();
    for (k, m) in log.motors.iter().enumerate() {
        let mut n: String = m
            .name
            .chars()
            .map(|c| {
                if c.is_alphanumeric() || matches!(c, '_' | '-' | '.') {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        if n.is_empty() {
            n = (k + 1).to_string();
        }
        while used.iter().any(|u| u == &n) {
            n = format!("{n}_{}", k + 1);
        }
        used.push(n);
    }
    let mut header = vec!["t_s".to_string()];
    for n in &used {
        header.push(format!("voltage_{n}_v"));
        header.push(format!("current_{n}_a"));
    }
    let get = |v: &[f64], k: usize| v.get(k).copied().unwrap_or(f64::NAN);
    let rows = log.t.iter().enumerate().map(|(k, &t)| {
        let mut row = vec![csv::time_cell(t)];
        for m in &log.motors {
            row.push(csv::cell(get(&m.voltage_v, k)));
            row.push(csv::cell(get(&m.current_a, k)));
        }
        row
    });
    let header: Vec<csv::Cell<'_>> = header.iter().map(|h| csv::Cell::Text(h)).collect();
    csv::csv_string(std::iter::once(header).chain(rows))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shared_and_own_voltages() {
        let log =
            parse_power("t,current_A_a,voltage_v,Voltage_b_V,current_b_a\n0,1,7,6,2\n").unwrap();
        assert_eq!(log.motors.len(), 2);
        assert_eq!(log.motors[0].name, "A");
        assert_eq!(log.motors[0].voltage_v, vec![7.0]);
        assert_eq!(log.motors[1].name, "b");
        assert_eq!(log.motors[1].voltage_v, vec![6.0]);
        assert_eq!(log.total_power_w(), vec![7.0 + 12.0]);
    }

    #[test]
    fn refuses_incomplete_motors() {
        let e = parse_power("t_s,current_1_a\n").unwrap_err();
        assert!(
            matches!(
                e,
                LabError::Format {
                    line: 1,
                    column: 2,
                    ..
                }
            ),
            "{e}"
        );
        let e = parse_power("t_s,voltage_1_v,current_2_a,voltage_2_v\n").unwrap_err();
        assert!(
            matches!(
                e,
                LabError::Format {
                    line: 1,
                    column: 2,
                    ..
                }
            ),
            "{e}"
        );
        let e = parse_power("t_s,voltage_v\n").unwrap_err();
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
        let e = parse_power("t_s,voltage_v,current_x y_a\n").unwrap_err();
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
        let e = parse_power("t_s,voltage_v,current__a\n").unwrap_err();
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
    }

    #[test]
    fn writer_sanitises_names() {
        let mut log = PowerLog {
            t: vec![0.0],
            motors: vec![MotorChannel::default(), MotorChannel::default()],
        };
        log.motors[0].name = "a b".into();
        log.motors[1].name = "a_b".into();
        let text = write_power(&log);
        assert!(text.starts_with("t_s,voltage_a_b_v,current_a_b_a,voltage_a_b_2_v,"));
        let back = parse_power(&text).unwrap();
        assert_eq!(back.motors.len(), 2);
        assert!(back.motors[0].current_a[0].is_nan());
    }
}
