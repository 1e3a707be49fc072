//! [`Table`]: named, equally long columns of `f64`, the unit of exchange of this crate.

use std::collections::HashSet;
use std::path::Path;

use crate::IoError;

/// One named column of a [`Table`].
///
/// By convention the name ends with its unit, e.g. `"t_s"`, `"head_x_m"`, `"power_W"`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Column {
    /// The column's name, including its unit.
    pub name: String,
    /// The column's values, one per row.
    pub values: Vec<f64>,
}

/// A table of equally long f64 columns, each named with its unit, e.g. "t_s", "head_x_m".
///
/// The fields are public, so a table can hold columns of differing lengths; the writers
/// ([`crate::write_csv`], [`crate::write_parquet`]) check for that and refuse such a table.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Table {
    /// The columns, in the order they are written.
    pub columns: Vec<Column>,
}

impl Table {
    /// An empty table: no columns, no rows.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Appends a column named `name` (include the unit, e.g. `"t_s"`).
    ///
    /// Lengths are not checked here; the writers reject a table whose columns differ in length.
    pub fn push(&mut self, name: impl Into<String>, values: Vec<f64>) {
        self.columns.push(Column {
            name: name.into(),
            values,
        });
    }

    /// Chaining form of [`Table::push`]: `Table::new().with("t_s", t).with("x_m", x)`.
    #[must_use]
    pub fn with(mut self, name: impl Into<String>, values: Vec<f64>) -> Self {
        self.push(name, values);
        self
    }

    /// The number of rows: the length of the first column (0 for a table with no columns).
    #[must_use]
    pub fn len(&self) -> usize {
        self.columns.first().map_or(0, |c| c.values.len())
    }

    /// Whether the table has no rows.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The number of columns.
    #[must_use]
    pub fn width(&self) -> usize {
        self.columns.len()
    }

    /// The values of the first column named `name`, if any.
    #[must_use]
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.columns
            .iter()
            .find(|c| c.name == name)
            .map(|c| c.values.as_slice())
    }

    /// The column names, in order.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.columns.iter().map(|c| c.name.as_str())
    }

    /// Checks that the table can be written to `path`: all columns equally long, every name
    /// non-empty and unique. Returns the number of rows.
    pub(crate) fn validate(&self, path: &Path) -> Result<usize, IoError> {
        let Some(first) = self.columns.first() else {
            return Ok(0);
        };
        let expected = first.values.len();
        if let Some(bad) = self.columns.iter().find(|c| c.values.len() != expected) {
            return Err(IoError::ColumnLength {
                path: path.to_path_buf(),
                column: bad.name.clone(),
                len: bad.values.len(),
                first: first.name.clone(),
                expected,
            });
        }
        let mut seen = HashSet::new();
        for (i, c) in self.columns.iter().enumerate() {
            if c.name.is_empty() {
                return Err(IoError::InvalidTable {
                    path: path.to_path_buf(),
                    reason: format!("column {} has an empty name", i + 1),
                });
            }
            if !seen.insert(c.name.as_str()) {
                return Err(IoError::InvalidTable {
                    path: path.to_path_buf(),
                    reason: format!("column name {:?} appears more than once", c.name),
                });
            }
        }
        Ok(expected)
    }
}
