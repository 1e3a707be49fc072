//! File input and output for caudal: tables of simulation results as CSV and Parquet, JSON
//! documents, and plots as hand-written SVG.
//!
//! - [`Table`]: named, equally long `f64` columns (names carry units, e.g. `"t_s"`), written with
//!   [`write_csv`] / [`write_parquet`] and read back bit-identically with [`read_csv`] /
//!   [`read_parquet`].
//! - [`CsvReader`], [`CsvWriter`]: the one CSV layer (on the `csv` crate) under every CSV file
//!   caudal reads or writes: rows with their line numbers, strict quotes, comments, numbers in
//!   their shortest round-trip form ([`format_f64`]); [`write_csv_with`] writes mixed rows
//!   atomically.
//! - [`write_json_atomic`] (anything serde serialises), [`write_bytes_atomic`]: other outputs.
//! - [`Frame`]: a table plus text columns (e.g. the `error` column of a sweep's results), read
//!   with [`read_frame`] / [`read_csv_frame`] / [`read_parquet_frame`], written with
//!   [`write_csv_frame`] / [`write_parquet_frame`].
//! - [`plot_panels`], [`plot_xy`], [`plot_snapshots`], [`plot_heatmap`], [`plot_bars`]: SVG
//!   figures (time series, metric against a parameter, body-shape filmstrips, parameter
//!   sweeps, bar charts); a path ending in `.png` gives a PNG instead, the same SVG rendered by
//!   resvg ([`svg_to_png`], cargo feature `png`, on by default).
//!
//! - [`Report`]: a self-contained HTML report of sections, tables and inline SVG figures
//!   ([`svg_panels`], [`svg_xy`] give a plot's SVG text).
//!
//! Every writer is atomic: it writes a temporary file with a unique name beside `<path>`
//! (`tempfile`), syncs it, renames it over `<path>` and syncs the folder, so a reader never
//! sees a half-written file. Parent directories are not created. Every error is an
//! [`IoError`] that names the file concerned.
//!
//! ```no_run
//! use caudal_io::{write_csv, Table};
//! let table = Table::new().with("t_s", vec![0.0, 0.1]).with("head_x_m", vec![0.0, 0.02]);
//! write_csv(std::path::Path::new("out.csv"), &table)?;
//! # Ok::<(), caudal_io::IoError>(())
//! ```

mod atomic;
mod bars;
mod csv;
mod error;
mod frame;
mod parquet_io;
mod raster;
mod report;
mod svg;
mod table;

pub use atomic::{write_bytes_atomic, write_json_atomic};
pub use bars::{plot_bars, svg_bars, BarCategory, BarPanel};
pub use csv::{
    csv_string, format_f64, read_csv, write_csv, write_csv_with, Cell, CsvItem, CsvReader,
    CsvRecord, CsvSyntaxError, CsvSyntaxKind, CsvWriter,
};
pub use error::IoError;
pub use frame::{
    read_csv_frame, read_frame, read_parquet_frame, write_csv_frame, write_parquet_frame, Frame,
    TextColumn,
};
pub use parquet_io::{read_parquet, write_parquet, ROW_GROUP_ROWS};
pub use raster::{svg_to_png, PngError};
pub use report::{Block, Report, Section};
pub use svg::{
    colormap, plot_heatmap, plot_panels, plot_snapshots, plot_xy, svg_panels, svg_xy, Panel,
    Series, Snapshot, XySeries,
};
pub use table::{Column, Table};
