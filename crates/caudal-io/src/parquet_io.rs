//! Parquet tables through the `parquet` crate's low-level API (no Arrow).
//!
//! [`write_parquet`] writes one `REQUIRED DOUBLE` column per [`crate::Column`], uncompressed, in
//! row groups of at most [`ROW_GROUP_ROWS`] rows. [`read_parquet`] reads such files back, and
//! also the flat files pandas/pyarrow write for a frame of floats (`OPTIONAL DOUBLE` columns;
//! nulls become NaN).

use std::fs::File;
use std::path::Path;
use std::sync::Arc;

use parquet::basic::{Repetition, Type as PhysicalType};
use parquet::column::reader::ColumnReader;
use parquet::column::writer::ColumnWriter;
use parquet::file::properties::WriterProperties;
use parquet::file::reader::FileReader;
use parquet::file::serialized_reader::SerializedFileReader;
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::types::Type;

use crate::atomic::{read_err, write_atomic};
use crate::{IoError, Table};

/// The largest number of rows written into one Parquet row group.
pub const ROW_GROUP_ROWS: usize = 1 << 20;

/// Rows requested per `read_records` call when reading.
const READ_BATCH: usize = 64 * 1024;

fn pq_err(path: &Path) -> impl Fn(parquet::errors::ParquetError) -> IoError + '_ {
    move |source| IoError::Parquet {
        path: path.to_path_buf(),
        source,
    }
}

fn format_err(path: &Path, reason: String) -> IoError {
    IoError::Format {
        path: path.to_path_buf(),
        reason,
    }
}

/// The schema: a root group `schema` holding one `REQUIRED DOUBLE` field per column.
fn schema(path: &Path, table: &Table) -> Result<Type, IoError> {
    let fields = table
        .columns
        .iter()
        .map(|c| {
            Type::primitive_type_builder(&c.name, PhysicalType::DOUBLE)
                .with_repetition(Repetition::REQUIRED)
                .build()
                .map(Arc::new)
        })
        .collect::<Result<Vec<_>, _>>()
        .map_err(pq_err(path))?;
    Type::group_type_builder("schema")
        .with_fields(fields)
        .build()
        .map_err(pq_err(path))
}

/// Writes `table` to `path` as Parquet: one `REQUIRED DOUBLE` column per column, named as in
/// the table, uncompressed.
///
/// The file is written atomically (a temporary file, then renamed). A table with no rows still
/// records its column names (the file has the schema and no row groups).
///
/// # Errors
/// [`IoError::ColumnLength`] if the columns differ in length, [`IoError::InvalidTable`] if the
/// table has no columns or a name is empty or repeated, [`IoError::Parquet`] or
/// [`IoError::Write`] if encoding or writing fails.
pub fn write_parquet(path: &Path, table: &Table) -> Result<(), IoError> {
    let rows = table.validate(path)?;
    if table.columns.is_empty() {
        return Err(IoError::InvalidTable {
            path: path.to_path_buf(),
            reason: "a Parquet file needs at least one column".to_string(),
        });
    }
    let schema = Arc::new(schema(path, table)?);
    let props = Arc::new(WriterProperties::builder().build());
    write_atomic(path, |w| {
        let mut writer = SerializedFileWriter::new(w, schema, props).map_err(pq_err(path))?;
        let mut start = 0;
        while start < rows {
            let end = rows.min(start + ROW_GROUP_ROWS);
            let mut group = writer.next_row_group().map_err(pq_err(path))?;
            for column in &table.columns {
                let Some(mut col) = group.next_column().map_err(pq_err(path))? else {
                    return Err(format_err(
                        path,
                        format!("the Parquet writer has no column for {:?}", column.name),
                    ));
                };
                let ColumnWriter::DoubleColumnWriter(typed) = col.untyped() else {
                    return Err(format_err(
                        path,
                        format!(
                            "the Parquet writer's column {:?} is not DOUBLE",
                            column.name
                        ),
                    ));
                };
                typed
                    .write_batch(&column.values[start..end], None, None)
                    .map_err(pq_err(path))?;
                col.close().map_err(pq_err(path))?;
            }
            group.close().map_err(pq_err(path))?;
            start = end;
        }
        // Writes the footer; `write_atomic` then flushes, syncs and renames.
        writer.close().map_err(pq_err(path))?;
        Ok(())
    })
}

/// Reads a flat Parquet file of DOUBLE columns into a [`Table`], keeping the column names.
///
/// `REQUIRED` columns (as [`write_parquet`] writes them) and `OPTIONAL` ones (as pandas and
/// pyarrow write them) are both accepted; a null reads as NaN.
///
/// # Errors
/// [`IoError::Read`] if the file cannot be opened, [`IoError::Parquet`] if it is not valid
/// Parquet, [`IoError::Format`] if a column is not a flat DOUBLE column or the file's row counts
/// are inconsistent.
pub fn read_parquet(path: &Path) -> Result<Table, IoError> {
    let file = File::open(path).map_err(read_err(path))?;
    let reader = SerializedFileReader::new(file).map_err(pq_err(path))?;
    let meta = reader.metadata();
    let schema = meta.file_metadata().schema_descr();

    let mut table = Table::new();
    let total_rows = usize::try_from(meta.file_metadata().num_rows()).unwrap_or(0);
    for col in schema.columns() {
        let name = col.path().string();
        if col.physical_type() != PhysicalType::DOUBLE {
            return Err(format_err(
                path,
                format!(
                    "column {name:?} is {}, only DOUBLE columns are read",
                    col.physical_type()
                ),
            ));
        }
        if col.max_rep_level() != 0 || col.max_def_level() > 1 || col.path().parts().len() != 1 {
            return Err(format_err(
                path,
                format!("column {name:?} is nested or repeated, only flat columns are read"),
            ));
        }
        table.push(name, Vec::with_capacity(total_rows));
    }

    for g in 0..reader.num_row_groups() {
        let group = reader.get_row_group(g).map_err(pq_err(path))?;
        let rows = usize::try_from(group.metadata().num_rows())
            .map_err(|_| format_err(path, format!("row group {g} has a negative row count")))?;
        for (j, column) in table.columns.iter_mut().enumerate() {
            let optional = schema.column(j).max_def_level() == 1;
            let ColumnReader::DoubleColumnReader(mut r) =
                group.get_column_reader(j).map_err(pq_err(path))?
            else {
                return Err(format_err(
                    path,
                    format!("column {:?} is not DOUBLE", column.name),
                ));
            };
            let before = column.values.len();
            let mut vals = Vec::new();
            let mut defs = Vec::new();
            loop {
                vals.clear();
                defs.clear();
                let (records, _values, _levels) = r
                    .read_records(
                        READ_BATCH,
                        if optional { Some(&mut defs) } else { None },
                        None,
                        &mut vals,
                    )
                    .map_err(pq_err(path))?;
                if records == 0 {
                    break;
                }
                if optional {
                    // Values hold only the non-null entries; spread them over the levels.
                    let mut it = vals.iter();
                    for &d in &defs {
                        let v = if d == 1 { it.next().copied() } else { None };
                        column.values.push(v.unwrap_or(f64::NAN));
                    }
                } else {
                    column.values.extend_from_slice(&vals);
                }
            }
            let got = column.values.len() - before;
            if got != rows {
                return Err(format_err(
                    path,
                    format!(
                        "row group {g}, column {:?}: read {got} values, expected {rows}",
                        column.name
                    ),
                ));
            }
        }
    }
    Ok(table)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schema_uses_required_double() {
        let t = Table::new().with("t_s", vec![0.0]).with("x_m", vec![1.0]);
        let s = schema(Path::new("x"), &t).expect("schema");
        let fields = s.get_fields();
        assert_eq!(fields.len(), 2);
        assert_eq!(fields[1].name(), "x_m");
        assert_eq!(fields[0].get_physical_type(), PhysicalType::DOUBLE);
        assert_eq!(
            fields[0].get_basic_info().repetition(),
            Repetition::REQUIRED
        );
    }
}
