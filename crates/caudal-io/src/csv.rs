//! Numeric CSV: a header row of column names, then one row of numbers per table row.
//!
//! Written by hand (no `csv` crate): the format is deliberately simple. Fields are separated by
//! `,`, lines end with `\n`. Numbers are written in Rust's shortest round-trip form, so reading a
//! file back gives bit-identical values (NaN is written `NaN`, infinities `inf` and `-inf`).
//! Very small or very large magnitudes use exponent notation (`1.5e-7`), which every common CSV
//! reader (pandas, numpy, spreadsheets) understands.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;

use crate::atomic::{read_err, write_atomic, write_err};
use crate::{IoError, Table};

/// Appends `x` in a shortest form that parses back to exactly the same `f64`.
pub(crate) fn push_f64(out: &mut String, x: f64) {
    let a = x.abs();
    // `{}` and `{:e}` of f64 both print the shortest digits that round-trip; `{}` never uses an
    // exponent, which would make 1e-300 three hundred characters long.
    let r = if x == 0.0 || !x.is_finite() || (1e-5..1e16).contains(&a) {
        write!(out, "{x}")
    } else {
        write!(out, "{x:e}")
    };
    debug_assert!(r.is_ok(), "writing to a String cannot fail");
}

/// Writes `table` to `path` as CSV: a header row of column names, then one line per row.
///
/// The file is written atomically (to `<path>.tmp`, then renamed). A table with no columns
/// gives an empty file.
///
/// # Errors
/// [`IoError::ColumnLength`] if the columns differ in length, [`IoError::InvalidTable`] if a
/// name is empty, repeated or contains `,`, `"`, or a line break, [`IoError::Write`] if the
/// file cannot be written.
pub fn write_csv(path: &Path, table: &Table) -> Result<(), IoError> {
    let rows = table.validate(path)?;
    if let Some(c) = table
        .columns
        .iter()
        .find(|c| c.name.contains([',', '"', '\n', '\r']))
    {
        return Err(IoError::InvalidTable {
            path: path.to_path_buf(),
            reason: format!(
                "column name {:?} contains a comma, quote or line break, which this CSV writer does not quote",
                c.name
            ),
        });
    }
    write_atomic(path, |w| {
        if table.columns.is_empty() {
            return Ok(());
        }
        let mut line = String::with_capacity(32 * table.columns.len());
        for (j, c) in table.columns.iter().enumerate() {
            if j > 0 {
                line.push(',');
            }
            line.push_str(&c.name);
        }
        line.push('\n');
        w.write_all(line.as_bytes()).map_err(write_err(path))?;
        for i in 0..rows {
            line.clear();
            for (j, c) in table.columns.iter().enumerate() {
                if j > 0 {
                    line.push(',');
                }
                push_f64(&mut line, c.values[i]);
            }
            line.push('\n');
            w.write_all(line.as_bytes()).map_err(write_err(path))?;
        }
        Ok(())
    })
}

/// Removes one pair of surrounding double quotes (and un-doubles inner ones), if present.
fn unquote(field: &str) -> String {
    let f = field.trim();
    if f.len() >= 2 && f.starts_with('"') && f.ends_with('"') {
        f[1..f.len() - 1].replace("\"\"", "\"")
    } else {
        f.to_string()
    }
}

/// Reads a numeric CSV file with a header row into a [`Table`].
///
/// Accepted: `\n` or `\r\n` line ends, a UTF-8 byte-order mark, blank lines (skipped), spaces
/// around numbers, header names in double quotes, and anything Rust's `f64` parser accepts
/// (`1`, `-2.5e-3`, `NaN`, `inf`, ...). An empty field reads as NaN, which is how pandas and many
/// other tools write a missing value. An empty file gives an empty table.
///
/// # Errors
/// [`IoError::Read`] if the file cannot be read, [`IoError::BadNumber`] (naming the line, the
/// column number and the column name) if a field is not a number, [`IoError::Format`] if the file
/// is not UTF-8 or a line has a different number of fields from the header.
pub fn read_csv(path: &Path) -> Result<Table, IoError> {
    let bytes = std::fs::read(path).map_err(read_err(path))?;
    let text = String::from_utf8(bytes).map_err(|e| IoError::Format {
        path: path.to_path_buf(),
        reason: format!("not UTF-8 text (byte {})", e.utf8_error().valid_up_to()),
    })?;
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text);

    let mut lines = text
        .split('\n')
        .enumerate()
        .map(|(i, l)| (i + 1, l.strip_suffix('\r').unwrap_or(l)))
        .filter(|(_, l)| !l.trim().is_empty());

    let mut table = Table::new();
    let Some((_, header)) = lines.next() else {
        return Ok(table);
    };
    for name in header.split(',') {
        table.push(unquote(name), Vec::new());
    }
    let width = table.columns.len();

    for (line_no, line) in lines {
        let mut n = 0;
        for (j, field) in line.split(',').enumerate() {
            n = j + 1;
            let Some(col) = table.columns.get_mut(j) else {
                continue; // counted, reported below
            };
            let f = field.trim();
            let v = if f.is_empty() {
                f64::NAN
            } else {
                f.parse::<f64>().map_err(|_| IoError::BadNumber {
                    path: path.to_path_buf(),
                    line: line_no,
                    column: j + 1,
                    name: col.name.clone(),
                    text: f.to_string(),
                })?
            };
            col.values.push(v);
        }
        if n != width {
            return Err(IoError::Format {
                path: path.to_path_buf(),
                reason: format!("line {line_no} has {n} fields but the header has {width}"),
            });
        }
    }
    Ok(table)
}
