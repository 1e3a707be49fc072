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
use crate::csv::{check_names, read_text, syntax_err, Cell, CsvReader, CsvWriter};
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

/// Reads a CSV file with a header row into a [`Frame`]: numeric columns into its table, the
/// others as text.
///
/// A column is numeric when each of its non-empty fields parses as an `f64` (`1`, `-2.5e-3`,
/// `NaN`, `inf`, ...; spaces around it allowed) and at least one is non-empty; empty fields then
/// read as NaN. Text fields are kept as written (not trimmed). The layout accepted is
/// [`crate::CsvReader`]'s: RFC 4180 quoting, `\n` or `\r\n` line ends, a UTF-8 byte-order
/// mark, blank lines (skipped). An empty file gives an empty frame.
///
/// # Errors
/// [`IoError::Read`] if the file cannot be read, [`IoError::Format`] if it is not UTF-8, a
/// quote is broken (not closed, or text after it), or a line has a different number of fields from the header.
pub fn read_csv_frame(path: &Path) -> Result<Frame, IoError> {
    let text = read_text(path)?;
    let mut records = CsvReader::new(&text).records();
    let Some(header) = records.next().transpose().map_err(syntax_err(path))? else {
        return Ok(Frame::default());
    };
    let width = header.len();
    let mut cols: Vec<Vec<String>> = vec![Vec::new(); width];
    for rec in records {
        let rec = rec.map_err(syntax_err(path))?;
        if rec.len() != width {
            return Err(format_err(
                path,
                format!(
                    "line {} has {} fields but the header has {width}",
                    rec.line(),
                    rec.len()
                ),
            ));
        }
        for (col, f) in cols.iter_mut().zip(rec.iter()) {
            col.push(f.to_string());
        }
    }
    let mut frame = Frame::default();
    for (name, values) in header.iter().zip(cols) {
        let name = name.trim().to_string();
        let numeric = values.iter().any(|f| !f.trim().is_empty())
            && values
                .iter()
                .all(|f| f.trim().is_empty() || f.trim().parse::<f64>().is_ok());
        if numeric {
            let v = values
                .iter()
                .map(|f| f.trim().parse::<f64>().unwrap_or(f64::NAN))
                .collect();
            frame.table.push(name, v);
        } else {
            frame.text.push(TextColumn { name, values });
        }
    }
    Ok(frame)
}

/// Writes `frame` to `path` as CSV: the numeric columns (as [`crate::write_csv`] writes them),
/// then the text columns, quoted where needed (RFC 4180).
///
/// # Errors
/// [`IoError::ColumnLength`] if the columns differ in length, [`IoError::InvalidTable`] if a
/// name is empty, repeated or contains `,`, `"`, a line break or surrounding spaces,
/// [`IoError::Write`] if the file cannot be written.
pub fn write_csv_frame(path: &Path, frame: &Frame) -> Result<(), IoError> {
    let rows = frame.validate(path)?;
    let names: Vec<&str> = frame
        .table
        .names()
        .chain(frame.text.iter().map(|c| c.name.as_str()))
        .collect();
    check_names(path, names.iter().copied())?;
    write_atomic(path, |w| {
        if names.is_empty() {
            return Ok(());
        }
        let mut csv = CsvWriter::new(w);
        csv.write_texts(names.iter().copied())
            .map_err(write_err(path))?;
        for i in 0..rows {
            let nums = frame.table.columns.iter().map(|c| Cell::Num(c.values[i]));
            let texts = frame.text.iter().map(|c| Cell::Text(&c.values[i]));
            csv.write_row(nums.chain(texts)).map_err(write_err(path))?;
        }
        csv.flush().map_err(write_err(path))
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
