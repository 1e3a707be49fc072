//! [`Frame`]: a [`Table`] of numeric columns plus text columns, for result files that mix
//! numbers with text (e.g. the `error` column of `caudal sweep`'s `results.csv`).
//!
//! [`read_csv_frame`] reads any CSV whose fields follow RFC 4180 (quoted fields may hold
//! commas, doubled quotes and line breaks): a column is numeric when every non-empty field
//! parses as an `f64` (empty fields read as NaN) and at least one field is non-empty; every
//! other column is kept as text. [`read_parquet_frame`] reads flat Parquet columns: DOUBLE,
//! FLOAT, INT32, INT64 and BOOLEAN as numbers (nulls as NaN), BYTE_ARRAY as text (nulls as
//! empty strings); columns of other types are skipped. [`read_frame`] picks the reader from
//! the file's extension. The writers [`write_csv_frame`] and [`write_parquet_frame`] write the
//! numeric columns first, then the text columns.

use std::fs::File;
use std::io::Write as _;
use std::path::Path;
use std::sync::Arc;

use parquet::basic::{ConvertedType, Repetition, Type as PhysicalType};
use parquet::column::reader::ColumnReader;
use parquet::column::writer::ColumnWriter;
use parquet::data_type::ByteArray;
use parquet::file::properties::WriterProperties;
use parquet::file::reader::FileReader;
use parquet::file::serialized_reader::SerializedFileReader;
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::types::Type;

use crate::atomic::{read_err, write_atomic, write_err};
use crate::csv::push_f64;
use crate::{IoError, Table};

/// One named column of text of a [`Frame`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TextColumn {
    /// The column's name, e.g. `"error"`.
    pub name: String,
    /// The column's values, one per row (empty for a missing value).
    pub values: Vec<String>,
}

/// Numeric columns (a [`Table`]) and text columns of equal length.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Frame {
    /// The numeric columns, in file order.
    pub table: Table,
    /// The text columns, in file order.
    pub text: Vec<TextColumn>,
}

impl Frame {
    /// The number of rows (of the first numeric column, else of the first text column).
    #[must_use]
    pub fn len(&self) -> usize {
        if self.table.width() > 0 {
            self.table.len()
        } else {
            self.text.first().map_or(0, |c| c.values.len())
        }
    }

    /// Whether the frame has no rows.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The values of the first text column named `name`, if any.
    #[must_use]
    pub fn text_column(&self, name: &str) -> Option<&[String]> {
        self.text
            .iter()
            .find(|c| c.name == name)
            .map(|c| c.values.as_slice())
    }

    /// Checks lengths and names (numeric and text together). Returns the number of rows.
    fn validate(&self, path: &Path) -> Result<usize, IoError> {
        let mut all = self.table.clone();
        for c in &self.text {
            all.push(c.name.clone(), vec![0.0; c.values.len()]);
        }
        all.validate(path)
    }
}

/// Reads a result file into a [`Frame`]: Parquet for a `.parquet` or `.pq` extension, CSV
/// otherwise.
///
/// # Errors
/// As [`read_csv_frame`] or [`read_parquet_frame`].
pub fn read_frame(path: &Path) -> Result<Frame, IoError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    if ext == "parquet" || ext == "pq" {
        read_parquet_frame(path)
    } else {
        read_csv_frame(path)
    }
}

fn format_err(path: &Path, reason: String) -> IoError {
    IoError::Format {
        path: path.to_path_buf(),
        reason,
    }
}

/// Splits CSV text into records of fields (RFC 4180), with the line number each record starts
/// on. Blank lines are skipped.
fn csv_records(path: &Path, text: &str) -> Result<Vec<(usize, Vec<String>)>, IoError> {
    let mut records = Vec::new();
    let mut fields: Vec<String> = Vec::new();
    let mut field = String::new();
    let mut quoted = false; // inside a quoted field
    let mut was_quoted = false; // the current field was quoted (do not trim it)
    let mut line = 1;
    let mut start_line = 1;
    let mut chars = text.chars().peekable();
    let end_field = |field: &mut String, was_quoted: &mut bool, fields: &mut Vec<String>| {
        let f = std::mem::take(field);
        fields.push(if *was_quoted { f } else { f.trim().to_string() });
        *was_quoted = false;
    };
    while let Some(c) = chars.next() {
        if quoted {
            match c {
                '"' if chars.peek() == Some(&'"') => {
                    chars.next();
                    field.push('"');
                }
                '"' => quoted = false,
                c => {
                    if c == '\n' {
                        line += 1;
                    }
                    field.push(c);
                }
            }
            continue;
        }
        match c {
            '"' if field.trim().is_empty() && !was_quoted => {
                field.clear();
                quoted = true;
                was_quoted = true;
            }
            ',' => end_field(&mut field, &mut was_quoted, &mut fields),
            '\r' if chars.peek() == Some(&'\n') => {}
            '\n' => {
                end_field(&mut field, &mut was_quoted, &mut fields);
                let blank = fields.len() == 1 && fields[0].is_empty();
                let rec = std::mem::take(&mut fields);
                if !blank {
                    records.push((start_line, rec));
                }
                line += 1;
                start_line = line;
            }
            c => {
                if was_quoted {
                    if c.is_whitespace() {
                        continue;
                    }
                    return Err(format_err(
                        path,
                        format!("line {line}: text after the closing quote of a field"),
                    ));
                }
                field.push(c);
            }
        }
    }
    if quoted {
        return Err(format_err(
            path,
            format!("line {start_line}: a quoted field is not closed"),
        ));
    }
    if !field.is_empty() || !fields.is_empty() || was_quoted {
        end_field(&mut field, &mut was_quoted, &mut fields);
        let blank = fields.len() == 1 && fields[0].is_empty();
        if !blank {
            records.push((start_line, fields));
        }
    }
    Ok(records)
}

/// Reads a CSV file with a header row into a [`Frame`]: numeric columns into its table, the
/// others as text.
///
/// A column is numeric when each of its non-empty fields parses as an `f64` (`1`, `-2.5e-3`,
/// `NaN`, `inf`, ...) and at least one is non-empty; empty fields then read as NaN. Fields may
/// be quoted as in RFC 4180; unquoted fields are trimmed. Accepted: `\n` or `\r\n` line ends, a
/// UTF-8 byte-order mark, blank lines (skipped). An empty file gives an empty frame.
///
/// # Errors
/// [`IoError::Read`] if the file cannot be read, [`IoError::Format`] if it is not UTF-8, a
/// quote is not closed, or a line has a different number of fields from the header.
pub fn read_csv_frame(path: &Path) -> Result<Frame, IoError> {
    let bytes = std::fs::read(path).map_err(read_err(path))?;
    let text = String::from_utf8(bytes).map_err(|e| {
        format_err(
            path,
            format!("not UTF-8 text (byte {})", e.utf8_error().valid_up_to()),
        )
    })?;
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
    let mut records = csv_records(path, text)?.into_iter();
    let Some((_, header)) = records.next() else {
        return Ok(Frame::default());
    };
    let width = header.len();
    let mut cols: Vec<Vec<String>> = vec![Vec::new(); width];
    for (line_no, rec) in records {
        if rec.len() != width {
            return Err(format_err(
                path,
                format!(
                    "line {line_no} has {} fields but the header has {width}",
                    rec.len()
                ),
            ));
        }
        for (col, f) in cols.iter_mut().zip(rec) {
            col.push(f);
        }
    }
    let mut frame = Frame::default();
    for (name, values) in header.into_iter().zip(cols) {
        let numeric = values.iter().any(|f| !f.is_empty())
            && values
                .iter()
                .all(|f| f.is_empty() || f.parse::<f64>().is_ok());
        if numeric {
            let v = values
                .iter()
                .map(|f| f.parse::<f64>().unwrap_or(f64::NAN))
                .collect();
            frame.table.push(name, v);
        } else {
            frame.text.push(TextColumn { name, values });
        }
    }
    Ok(frame)
}

/// Appends `s` as a CSV field, quoted when it holds a comma, a quote, a line break or
/// surrounding spaces.
fn push_text_field(out: &mut String, s: &str) {
    if s.contains([',', '"', '\n', '\r']) || s.trim() != s {
        out.push('"');
        out.push_str(&s.replace('"', "\"\""));
        out.push('"');
    } else {
        out.push_str(s);
    }
}

/// Writes `frame` to `path` as CSV: the numeric columns (as [`crate::write_csv`] writes them),
/// then the text columns, quoted where needed (RFC 4180).
///
/// # Errors
/// [`IoError::ColumnLength`] if the columns differ in length, [`IoError::InvalidTable`] if a
/// name is empty, repeated or contains `,`, `"` or a line break, [`IoError::Write`] if the file
/// cannot be written.
pub fn write_csv_frame(path: &Path, frame: &Frame) -> Result<(), IoError> {
    let rows = frame.validate(path)?;
    let names: Vec<&str> = frame
        .table
        .names()
        .chain(frame.text.iter().map(|c| c.name.as_str()))
        .collect();
    if let Some(n) = names.iter().find(|n| n.contains([',', '"', '\n', '\r'])) {
        return Err(IoError::InvalidTable {
            path: path.to_path_buf(),
            reason: format!("column name {n:?} contains a comma, quote or line break"),
        });
    }
    write_atomic(path, |w| {
        if names.is_empty() {
            return Ok(());
        }
        let mut line = names.join(",");
        line.push('\n');
        w.write_all(line.as_bytes()).map_err(write_err(path))?;
        for i in 0..rows {
            line.clear();
            let mut first = true;
            for c in &frame.table.columns {
                if !first {
                    line.push(',');
                }
                first = false;
                push_f64(&mut line, c.values[i]);
            }
            for c in &frame.text {
                if !first {
                    line.push(',');
                }
                first = false;
                push_text_field(&mut line, &c.values[i]);
            }
            line.push('\n');
            w.write_all(line.as_bytes()).map_err(write_err(path))?;
        }
        Ok(())
    })
}

fn pq_err(path: &Path) -> impl Fn(parquet::errors::ParquetError) -> IoError + '_ {
    move |source| IoError::Parquet {
        path: path.to_path_buf(),
        source,
    }
}

/// Writes `frame` to `path` as Parquet: `REQUIRED DOUBLE` numeric columns, then `REQUIRED
/// BYTE_ARRAY` (UTF8) text columns, uncompressed, in one row group.
///
/// # Errors
/// [`IoError::ColumnLength`] if the columns differ in length, [`IoError::InvalidTable`] if the
/// frame has no columns or a name is empty or repeated, [`IoError::Parquet`] or
/// [`IoError::Write`] if encoding or writing fails.
pub fn write_parquet_frame(path: &Path, frame: &Frame) -> Result<(), IoError> {
    let rows = frame.validate(path)?;
    if frame.table.width() + frame.text.len() == 0 {
        return Err(IoError::InvalidTable {
            path: path.to_path_buf(),
            reason: "a Parquet file needs at least one column".to_string(),
        });
    }
    let mut fields = Vec::new();
    for c in &frame.table.columns {
        fields.push(Arc::new(
            Type::primitive_type_builder(&c.name, PhysicalType::DOUBLE)
                .with_repetition(Repetition::REQUIRED)
                .build()
                .map_err(pq_err(path))?,
        ));
    }
    for c in &frame.text {
        fields.push(Arc::new(
            Type::primitive_type_builder(&c.name, PhysicalType::BYTE_ARRAY)
                .with_repetition(Repetition::REQUIRED)
                .with_converted_type(ConvertedType::UTF8)
                .build()
                .map_err(pq_err(path))?,
        ));
    }
    let schema = Arc::new(
        Type::group_type_builder("schema")
            .with_fields(fields)
            .build()
            .map_err(pq_err(path))?,
    );
    let props = Arc::new(WriterProperties::builder().build());
    write_atomic(path, |w| {
        let mut writer = SerializedFileWriter::new(w, schema, props).map_err(pq_err(path))?;
        if rows > 0 {
            let mut group = writer.next_row_group().map_err(pq_err(path))?;
            for c in &frame.table.columns {
                let mut col = group
                    .next_column()
                    .map_err(pq_err(path))?
                    .ok_or_else(|| format_err(path, format!("no writer for {:?}", c.name)))?;
                let ColumnWriter::DoubleColumnWriter(typed) = col.untyped() else {
                    return Err(format_err(path, format!("{:?} is not DOUBLE", c.name)));
                };
                typed
                    .write_batch(&c.values, None, None)
                    .map_err(pq_err(path))?;
                col.close().map_err(pq_err(path))?;
            }
            for c in &frame.text {
                let mut col = group
                    .next_column()
                    .map_err(pq_err(path))?
                    .ok_or_else(|| format_err(path, format!("no writer for {:?}", c.name)))?;
                let ColumnWriter::ByteArrayColumnWriter(typed) = col.untyped() else {
                    return Err(format_err(path, format!("{:?} is not BYTE_ARRAY", c.name)));
                };
                let values: Vec<ByteArray> = c
                    .values
                    .iter()
                    .map(|s| ByteArray::from(s.as_str()))
                    .collect();
                typed
                    .write_batch(&values, None, None)
                    .map_err(pq_err(path))?;
                col.close().map_err(pq_err(path))?;
            }
            group.close().map_err(pq_err(path))?;
        }
        writer.close().map_err(pq_err(path))?;
        Ok(())
    })
}

/// Rows requested per `read_records` call when reading.
const READ_BATCH: usize = 64 * 1024;

/// Reads all records of one typed column reader, spreading the non-null values over the
/// definition levels (`optional`), with `null` for the missing ones.
macro_rules! read_column {
    ($path:expr, $reader:expr, $optional:expr, $null:expr, $conv:expr, $out:expr) => {{
        let mut vals = Vec::new();
        let mut defs = Vec::new();
        loop {
            vals.clear();
            defs.clear();
            let (records, _, _) = $reader
                .read_records(
                    READ_BATCH,
                    if $optional { Some(&mut defs) } else { None },
                    None,
                    &mut vals,
                )
                .map_err(pq_err($path))?;
            if records == 0 {
                break;
            }
            if $optional {
                let mut it = vals.iter();
                for &d in &defs {
                    let v = if d == 1 { it.next().map($conv) } else { None };
                    $out.push(v.unwrap_or_else(|| $null));
                }
            } else {
                $out.extend(vals.iter().map($conv));
            }
        }
    }};
}

/// Reads a flat Parquet file into a [`Frame`]: DOUBLE, FLOAT, INT32, INT64 and BOOLEAN columns
/// as numbers (nulls as NaN), BYTE_ARRAY columns as text (nulls as empty strings, invalid UTF-8
/// replaced); columns of other types and nested or repeated columns are skipped.
///
/// # Errors
/// [`IoError::Read`] if the file cannot be opened, [`IoError::Parquet`] if it is not valid
/// Parquet, [`IoError::Format`] if its row counts are inconsistent.
pub fn read_parquet_frame(path: &Path) -> Result<Frame, IoError> {
    enum Slot {
        Num(usize),
        Text(usize),
        Skip,
    }
    let file = File::open(path).map_err(read_err(path))?;
    let reader = SerializedFileReader::new(file).map_err(pq_err(path))?;
    let meta = reader.metadata();
    let schema = meta.file_metadata().schema_descr();
    let mut frame = Frame::default();
    let mut slots = Vec::new();
    for col in schema.columns() {
        let name = col.path().string();
        let flat =
            col.max_rep_level() == 0 && col.max_def_level() <= 1 && col.path().parts().len() == 1;
        let slot = match col.physical_type() {
            _ if !flat => Slot::Skip,
            PhysicalType::DOUBLE
            | PhysicalType::FLOAT
            | PhysicalType::INT32
            | PhysicalType::INT64
            | PhysicalType::BOOLEAN => {
                frame.table.push(name, Vec::new());
                Slot::Num(frame.table.width() - 1)
            }
            PhysicalType::BYTE_ARRAY => {
                frame.text.push(TextColumn {
                    name,
                    values: Vec::new(),
                });
                Slot::Text(frame.text.len() - 1)
            }
            _ => Slot::Skip,
        };
        slots.push(slot);
    }
    for g in 0..reader.num_row_groups() {
        let group = reader.get_row_group(g).map_err(pq_err(path))?;
        for (j, slot) in slots.iter().enumerate() {
            let optional = schema.column(j).max_def_level() == 1;
            match *slot {
                Slot::Skip => {}
                Slot::Num(k) => {
                    let out = &mut frame.table.columns[k].values;
                    match group.get_column_reader(j).map_err(pq_err(path))? {
                        ColumnReader::DoubleColumnReader(mut r) => {
                            read_column!(path, r, optional, f64::NAN, |v: &f64| *v, out);
                        }
                        ColumnReader::FloatColumnReader(mut r) => {
                            read_column!(path, r, optional, f64::NAN, |v: &f32| f64::from(*v), out);
                        }
                        ColumnReader::Int32ColumnReader(mut r) => {
                            read_column!(path, r, optional, f64::NAN, |v: &i32| f64::from(*v), out);
                        }
                        ColumnReader::Int64ColumnReader(mut r) => {
                            read_column!(path, r, optional, f64::NAN, |v: &i64| *v as f64, out);
                        }
                        ColumnReader::BoolColumnReader(mut r) => {
                            read_column!(
                                path,
                                r,
                                optional,
                                f64::NAN,
                                |v: &bool| f64::from(u8::from(*v)),
                                out
                            );
                        }
                        _ => {
                            return Err(format_err(path, format!("column {j} changed type")));
                        }
                    }
                }
                Slot::Text(k) => {
                    let out = &mut frame.text[k].values;
                    let ColumnReader::ByteArrayColumnReader(mut r) =
                        group.get_column_reader(j).map_err(pq_err(path))?
                    else {
                        return Err(format_err(path, format!("column {j} changed type")));
                    };
                    read_column!(
                        path,
                        r,
                        optional,
                        String::new(),
                        |v: &ByteArray| String::from_utf8_lossy(v.data()).into_owned(),
                        out
                    );
                }
            }
        }
    }
    let rows = usize::try_from(meta.file_metadata().num_rows()).unwrap_or(0);
    let lens = frame
        .table
        .columns
        .iter()
        .map(|c| (&c.name, c.values.len()))
        .chain(frame.text.iter().map(|c| (&c.name, c.values.len())));
    for (name, n) in lens {
        if n != rows {
            return Err(format_err(
                path,
                format!("column {name:?}: read {n} values, the file has {rows} rows"),
            ));
        }
    }
    Ok(frame)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_follow_rfc4180() {
        let p = Path::new("x.csv");
        let r = csv_records(p, "a,b\n1,\"x, \"\"y\"\"\nz\"\n\n 2 , w\r\n").expect("parse");
        assert_eq!(r.len(), 3);
        assert_eq!(r[1], (2, vec!["1".to_string(), "x, \"y\"\nz".to_string()]));
        assert_eq!(r[2], (5, vec!["2".to_string(), "w".to_string()]));
        assert!(csv_records(p, "a\n\"open").is_err());
    }
}
