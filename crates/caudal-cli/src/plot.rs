//! `caudal plot`: heat maps and line plots from the results file of `caudal sweep`
//! (`results.csv` or `results.parquet`, one row per case), like the thesis's Figs. 3.9 and 3.13
//! (a metric over two gait parameters) and Figs. 3.12, 3.14 and 3.17 (a metric against one
//! parameter, one line per value of another).
//!
//! Swept parameters other than the plotted ones are either fixed with `--where COL=VALUE`
//! (matched to 1e-9 relative) or reduced over with `--reduce max|min|mean` (default max; NaN
//! values, e.g. of failed cases, are left out of the reduction). The output format follows the
//! extension of `--out`: `.svg`, or `.png` (rasterised by caudal-io). Without `--out` the SVG
//! is written next to the results file as `<z>_vs_<x>_<y>.svg` (heat map) or `<z>_vs_<x>.svg`
//! (line plot). The written path is printed.

use std::path::{Path, PathBuf};

use anyhow::Result;
use caudal_io::{Frame, XySeries};

use crate::UserError;

/// Options of `caudal plot`.
#[derive(clap::Args)]
pub struct Args {
    /// The results file of `caudal sweep`: results.csv or results.parquet.
    results: PathBuf,
    #[command(subcommand)]
    kind: Kind,
}

/// The kind of plot.
#[derive(clap::Subcommand)]
enum Kind {
    /// A heat map of --z over the grid of --x and --y (Figs. 3.9, 3.13).
    Heatmap(HeatmapArgs),
    /// --z against --x, one line per value of --series (Figs. 3.12, 3.14, 3.17).
    Line(LineArgs),
}

/// Options of `caudal plot RESULTS heatmap`.
#[derive(clap::Args)]
struct HeatmapArgs {
    /// Column on the x axis, e.g. frequency_hz.
    #[arg(long)]
    x: String,
    /// Column on the y axis, e.g. amplitude_deg.
    #[arg(long)]
    y: String,
    /// Column shown as colour, e.g. speed_m_s.
    #[arg(long)]
    z: String,
    #[command(flatten)]
    common: Common,
}

/// Options of `caudal plot RESULTS line`.
#[derive(clap::Args)]
struct LineArgs {
    /// Column on the x axis, e.g. frequency_hz.
    #[arg(long)]
    x: String,
    /// Column on the y axis, e.g. speed_m_s.
    #[arg(long)]
    z: String,
    /// Draw one line per value of this column, e.g. phase_lag_deg.
    #[arg(long)]
    series: Option<String>,
    #[command(flatten)]
    common: Common,
}

/// Options shared by both kinds of plot.
#[derive(clap::Args)]
struct Common {
    /// Keep only the rows where COL equals VALUE (to 1e-9 relative); repeatable.
    #[arg(long = "where", value_name = "COL=VALUE", allow_hyphen_values = true)]
    filters: Vec<String>,
    /// How the other swept parameters are reduced over.
    #[arg(long, value_enum, default_value_t = Reduce::Max)]
    reduce: Reduce,
    /// Output file, .svg or .png [default: next to RESULTS, named after the columns].
    #[arg(long)]
    out: Option<PathBuf>,
}

/// How several rows that fall on one plotted point are combined.
#[derive(Clone, Copy, PartialEq, Eq, Debug, clap::ValueEnum)]
enum Reduce {
    /// The largest finite value.
    Max,
    /// The smallest finite value.
    Min,
    /// The mean of the finite values.
    Mean,
}

impl Reduce {
    fn name(self) -> &'static str {
        match self {
            Self::Max => "max",
            Self::Min => "min",
            Self::Mean => "mean",
        }
    }

    /// Combines the finite values of `v`; NaN if there are none.
    fn apply(self, v: impl IntoIterator<Item = f64>) -> f64 {
        let finite: Vec<f64> = v.into_iter().filter(|x| x.is_finite()).collect();
        if finite.is_empty() {
            return f64::NAN;
        }
        match self {
            Self::Max => finite.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            Self::Min => finite.iter().copied().fold(f64::INFINITY, f64::min),
            Self::Mean => finite.iter().sum::<f64>() / finite.len() as f64,
        }
    }
}

/// Whether a column of a results file is a metric (everything else numeric, except `case`,
/// is a swept parameter).
fn is_metric(name: &str) -> bool {
    caudal_study::study::METRICS.contains(&name) || name == "wall_time_s"
}

/// Unit suffixes of column names and how they are shown, longest first.
const UNITS: [(&str, &str); 23] = [
    ("_j_per_m_kg", "J/(m·kg)"),
    ("_kg_m2", "kg·m²"),
    ("_kg_m3", "kg/m³"),
    ("_deg_s", "°/s"),
    ("_m_s2", "m/s²"),
    ("_bl_s", "BL/s"),
    ("_n_m", "N·m"),
    ("_per_s", "1/s"),
    ("_m_s", "m/s"),
    ("_deg", "°"),
    ("_rpm", "rpm"),
    ("_m2", "m²"),
    ("_mm", "mm"),
    ("_hz", "Hz"),
    ("_pa", "Pa"),
    ("_kg", "kg"),
    ("_bl", "BL"),
    ("_w", "W"),
    ("_m", "m"),
    ("_n", "N"),
    ("_s", "s"),
    ("_v", "V"),
    ("_a", "A"),
];

/// A column name split into readable words and its unit (`None` when dimensionless):
/// `fin.length_m` → ("fin length", Some("m")).
fn name_and_unit(col: &str) -> (String, Option<&'static str>) {
    let lower = col.to_ascii_lowercase();
    let (stem, unit) = UNITS
        .iter()
        .find(|(suffix, _)| lower.len() > suffix.len() && lower.ends_with(suffix))
        .map_or((col, None), |(suffix, unit)| {
            (&col[..col.len() - suffix.len()], Some(*unit))
        });
    let words = stem.replace(['_', '.'], " ");
    (words.trim().to_string(), unit)
}

/// An axis label with its unit: `amplitude_deg` → "amplitude (°)", `speed_m_s` →
/// "speed (m/s)", `cot` → "cot".
fn label(col: &str) -> String {
    match name_and_unit(col) {
        (n, Some(u)) => format!("{n} ({u})"),
        (n, None) => n,
    }
}

/// A value with the column's unit, for legends and titles: "30°", "1.5 Hz", "0.2".
fn value_with_unit(col: &str, v: f64) -> String {
    let num = format_value(v);
    match name_and_unit(col).1 {
        Some("°") => format!("{num}°"),
        Some(u) => format!("{num} {u}"),
        None => num,
    }
}

/// `v` in a short form: at most 6 significant digits, no trailing zeros.
fn format_value(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let a = v.abs();
    if (1e-4..1e7).contains(&a) {
        let decimals = (5.0 - a.log10().floor()).clamp(0.0, 10.0) as usize;
        let s = format!("{v:.decimals$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        format!("{v:.5e}")
    }
}

/// Whether `a` and `b` are the same parameter value: equal to 1e-9 relative (or 1e-12
/// absolute, for values that should be zero).
fn same(a: f64, b: f64) -> bool {
    a == b || (a - b).abs() <= (1e-9 * a.abs().max(b.abs())).max(1e-12)
}

/// The distinct finite values of `v`, ascending (values that are [`same`] merged).
fn distinct(v: impl IntoIterator<Item = f64>) -> Vec<f64> {
    let mut all: Vec<f64> = v.into_iter().filter(|x| x.is_finite()).collect();
    all.sort_by(f64::total_cmp);
    let mut out: Vec<f64> = Vec::new();
    for x in all {
        if out.last().is_none_or(|&l| !same(l, x)) {
            out.push(x);
        }
    }
    out
}

/// The index in the ascending `levels` of the level that is [`same`] as `v`.
fn level_of(levels: &[f64], v: f64) -> Option<usize> {
    let i = levels.partition_point(|&l| l < v && !same(l, v));
    (i < levels.len() && same(levels[i], v)).then_some(i)
}

fn user(msg: String) -> anyhow::Error {
    UserError(msg).into()
}

/// The results file read, with the rows left after `--where`.
struct Data {
    frame: Frame,
    path: PathBuf,
    /// Indices of the selected rows.
    rows: Vec<usize>,
    /// The `--where` conditions, as "COL = VALUE" text for the title.
    fixed: Vec<String>,
    /// The columns fixed by `--where`.
    fixed_cols: Vec<String>,
}

impl Data {
    fn load(path: &Path, filters: &[String]) -> Result<Self> {
        let frame = caudal_io::read_frame(path).map_err(|e| user(e.to_string()))?;
        let mut d = Self {
            rows: (0..frame.len()).collect(),
            frame,
            path: path.to_path_buf(),
            fixed: Vec::new(),
            fixed_cols: Vec::new(),
        };
        if d.frame.is_empty() {
            return Err(user(format!("{} has no rows", path.display())));
        }
        for f in filters {
            let Some((col, value)) = f.split_once('=') else {
                return Err(user(format!(
                    "--where {f:?}: expected COL=VALUE, e.g. --where phase_lag_deg=30"
                )));
            };
            let (col, value) = (col.trim(), value.trim());
            let values = d.column(col)?;
            let v: f64 = value
                .parse()
                .map_err(|_| user(format!("--where {f:?}: {value:?} is not a number")))?;
            let kept: Vec<usize> = d
                .rows
                .iter()
                .copied()
                .filter(|&r| same(values[r], v))
                .collect();
            if kept.is_empty() {
                let present = distinct(d.rows.iter().map(|&r| values[r]));
                let list: Vec<String> = present.iter().map(|x| format_value(*x)).collect();
                return Err(user(format!(
                    "--where {col}={value}: no row of {} has {col} = {value} (among the rows selected so far it takes {})",
                    d.path.display(),
                    if list.is_empty() {
                        "no finite value".to_string()
                    } else {
                        list.join(", ")
                    }
                )));
            }
            d.rows = kept;
            d.fixed.push(format!(
                "{} = {}",
                name_and_unit(col).0,
                value_with_unit(col, v)
            ));
            d.fixed_cols.push(col.to_string());
        }
        Ok(d)
    }

    /// The numeric column `name`, or a user error listing the available ones.
    fn column(&self, name: &str) -> Result<&[f64]> {
        if let Some(c) = self.frame.table.column(name) {
            return Ok(c);
        }
        let numeric: Vec<&str> = self.frame.table.names().collect();
        if self.frame.text_column(name).is_some() {
            return Err(user(format!(
                "column {name:?} of {} holds text, not numbers; numeric columns: {}",
                self.path.display(),
                numeric.join(", ")
            )));
        }
        Err(user(format!(
            "unknown column {name:?} in {}; available columns: {}",
            self.path.display(),
            numeric.join(", ")
        )))
    }

    /// Swept-parameter columns other than `plotted` and the `--where` ones that the reducer
    /// really reduces over: they take more than one value among rows that share the plotted
    /// coordinates (a time series, one row per time, reduces over nothing).
    fn reduced_over(&self, plotted: &[&str]) -> Vec<String> {
        let keys: Vec<&[f64]> = plotted
            .iter()
            .filter_map(|p| self.frame.table.column(p))
            .collect();
        let mut rows = self.rows.clone();
        let key_cmp = |a: &usize, b: &usize| {
            keys.iter()
                .map(|k| k[*a].total_cmp(&k[*b]))
                .find(|o| o.is_ne())
                .unwrap_or(std::cmp::Ordering::Equal)
        };
        rows.sort_by(key_cmp);
        // Groups of rows with the same plotted coordinates.
        let mut groups: Vec<&[usize]> = Vec::new();
        let mut start = 0;
        for i in 1..=rows.len() {
            let split = i == rows.len() || !keys.iter().all(|k| same(k[rows[i]], k[rows[start]]));
            if split {
                groups.push(&rows[start..i]);
                start = i;
            }
        }
        self.frame
            .table
            .columns
            .iter()
            .filter(|c| {
                c.name != "case"
                    && !is_metric(&c.name)
                    && !plotted.contains(&c.name.as_str())
                    && !self.fixed_cols.contains(&c.name)
            })
            .filter(|c| {
                groups
                    .iter()
                    .any(|g| g.len() > 1 && distinct(g.iter().map(|&r| c.values[r])).len() > 1)
            })
            .map(|c| c.name.clone())
            .collect()
    }

    /// The title: the plotted quantity, the reducer and what it reduced over, the `--where`
    /// conditions.
    fn title(&self, z: &str, plotted: &[&str], reduce: Reduce) -> String {
        let mut parts = vec![label(z)];
        let over = self.reduced_over(plotted);
        if over.len() > 4 {
            parts.push(format!("{} over {} columns", reduce.name(), over.len()));
        } else if !over.is_empty() {
            let names: Vec<String> = over.iter().map(|c| name_and_unit(c).0).collect();
            parts.push(format!("{} over {}", reduce.name(), names.join(", ")));
        }
        if !self.fixed.is_empty() {
            parts.push(self.fixed.join(", "));
        }
        parts.join("; ")
    }

    /// The rows selected whose values of `cols` are all finite.
    fn finite_rows(&self, cols: &[&[f64]]) -> Vec<usize> {
        self.rows
            .iter()
            .copied()
            .filter(|&r| cols.iter().all(|c| c[r].is_finite()))
            .collect()
    }

    fn out_path(&self, out: Option<PathBuf>, stem: &str) -> PathBuf {
        out.unwrap_or_else(|| {
            self.path
                .parent()
                .unwrap_or_else(|| Path::new(""))
                .join(format!("{stem}.svg"))
        })
    }
}

/// Checks that `--out` names an .svg or a .png file.
fn check_out(out: Option<&Path>) -> Result<()> {
    if let Some(p) = out {
        let ext = p
            .extension()
            .and_then(|e| e.to_str())
            .unwrap_or("")
            .to_ascii_lowercase();
        if ext != "svg" && ext != "png" {
            return Err(user(format!(
                "--out {}: the extension must be .svg or .png",
                p.display()
            )));
        }
    }
    Ok(())
}

fn distinct_columns(names: &[(&str, &str)]) -> Result<()> {
    for (i, (fa, a)) in names.iter().enumerate() {
        for (fb, b) in &names[i + 1..] {
            if a == b {
                return Err(user(format!(
                    "{fa} and {fb} are both {a:?}; choose different columns"
                )));
            }
        }
    }
    Ok(())
}

fn heatmap(results: &Path, a: HeatmapArgs) -> Result<PathBuf> {
    check_out(a.common.out.as_deref())?;
    distinct_columns(&[("--x", &a.x), ("--y", &a.y), ("--z", &a.z)])?;
    let d = Data::load(results, &a.common.filters)?;
    let (xc, yc, zc) = (d.column(&a.x)?, d.column(&a.y)?, d.column(&a.z)?);
    let rows = d.finite_rows(&[xc, yc]);
    if rows.is_empty() {
        return Err(user(format!(
            "no rows left to plot in {} (after --where, with finite {} and {})",
            d.path.display(),
            a.x,
            a.y
        )));
    }
    let xs = distinct(rows.iter().map(|&r| xc[r]));
    let ys = distinct(rows.iter().map(|&r| yc[r]));
    let mut cells: Vec<Vec<Vec<f64>>> = vec![vec![Vec::new(); xs.len()]; ys.len()];
    let mut filled = vec![vec![false; xs.len()]; ys.len()];
    for &r in &rows {
        if let (Some(i), Some(j)) = (level_of(&ys, yc[r]), level_of(&xs, xc[r])) {
            cells[i][j].push(zc[r]);
            filled[i][j] = true;
        }
    }
    let missing: Vec<String> = filled
        .iter()
        .enumerate()
        .flat_map(|(i, row)| {
            row.iter()
                .enumerate()
                .filter(|(_, f)| !**f)
                .map(move |(j, _)| (i, j))
        })
        .map(|(i, j)| format!("({}, {})", format_value(xs[j]), format_value(ys[i])))
        .collect();
    if !missing.is_empty() {
        let shown: Vec<&str> = missing.iter().take(5).map(String::as_str).collect();
        return Err(user(format!(
            "the selected rows do not form a rectangular {} × {} grid of {} × {}: no row at ({}, {}) = {}{}; fix the other parameters with --where or check the sweep",
            xs.len(),
            ys.len(),
            a.x,
            a.y,
            a.x,
            a.y,
            shown.join(", "),
            if missing.len() > shown.len() {
                format!(" and {} more", missing.len() - shown.len())
            } else {
                String::new()
            }
        )));
    }
    let z: Vec<Vec<f64>> = cells
        .into_iter()
        .map(|row| row.into_iter().map(|v| a.common.reduce.apply(v)).collect())
        .collect();
    let title = d.title(&a.z, &[&a.x, &a.y], a.common.reduce);
    let out = d.out_path(a.common.out, &format!("{}_vs_{}_{}", a.z, a.x, a.y));
    caudal_io::plot_heatmap(
        &out,
        &title,
        &label(&a.x),
        &xs,
        &label(&a.y),
        &ys,
        &z,
        &label(&a.z),
    )
    .map_err(|e| user(e.to_string()))?;
    Ok(out)
}

fn line(results: &Path, a: LineArgs) -> Result<PathBuf> {
    check_out(a.common.out.as_deref())?;
    let mut names = vec![("--x", a.x.as_str()), ("--z", a.z.as_str())];
    if let Some(s) = &a.series {
        names.push(("--series", s));
    }
    distinct_columns(&names)?;
    let d = Data::load(results, &a.common.filters)?;
    let (xc, zc) = (d.column(&a.x)?, d.column(&a.z)?);
    let sc = a.series.as_deref().map(|s| d.column(s)).transpose()?;
    let mut need = vec![xc];
    need.extend(sc);
    let rows = d.finite_rows(&need);
    if rows.is_empty() {
        return Err(user(format!(
            "no rows left to plot in {} (after --where, with finite {})",
            d.path.display(),
            names
                .iter()
                .filter(|(f, _)| *f != "--z")
                .map(|(_, c)| *c)
                .collect::<Vec<_>>()
                .join(" and ")
        )));
    }
    let xs = distinct(rows.iter().map(|&r| xc[r]));
    let levels = sc.map_or_else(|| vec![0.0], |s| distinct(rows.iter().map(|&r| s[r])));
    let mut series = Vec::new();
    for (k, &lv) in levels.iter().enumerate() {
        let mut groups: Vec<Vec<f64>> = vec![Vec::new(); xs.len()];
        for &r in &rows {
            if sc.is_some_and(|s| level_of(&levels, s[r]) != Some(k)) {
                continue;
            }
            if let Some(j) = level_of(&xs, xc[r]) {
                groups[j].push(zc[r]);
            }
        }
        let (mut px, mut py) = (Vec::new(), Vec::new());
        for (j, g) in groups.into_iter().enumerate() {
            if !g.is_empty() {
                px.push(xs[j]);
                py.push(a.common.reduce.apply(g));
            }
        }
        let name = match &a.series {
            Some(s) => format!("{} = {}", name_and_unit(s).0, value_with_unit(s, lv)),
            None => label(&a.z),
        };
        series.push(XySeries::new(name, px, py));
    }
    let mut plotted = vec![a.x.as_str()];
    plotted.extend(a.series.as_deref());
    let title = d.title(&a.z, &plotted, a.common.reduce);
    let out = d.out_path(a.common.out, &format!("{}_vs_{}", a.z, a.x));
    caudal_io::plot_xy(&out, &title, &label(&a.x), &label(&a.z), &series)
        .map_err(|e| user(e.to_string()))?;
    Ok(out)
}

/// Run the command.
pub fn run(a: Args) -> Result<()> {
    let out = match a.kind {
        Kind::Heatmap(h) => heatmap(&a.results, h)?,
        Kind::Line(l) => line(&a.results, l)?,
    };
    println!("{}", out.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_carry_units() {
        assert_eq!(label("amplitude_deg"), "amplitude (°)");
        assert_eq!(label("speed_m_s"), "speed (m/s)");
        assert_eq!(label("fin.length_m"), "fin length (m)");
        assert_eq!(label("frequency_hz"), "frequency (Hz)");
        assert_eq!(label("mean_power_w"), "mean power (W)");
        assert_eq!(label("thrust_n"), "thrust (N)");
        assert_eq!(label("wall_time_s"), "wall time (s)");
        assert_eq!(label("cot_j_per_m_kg"), "cot (J/(m·kg))");
        assert_eq!(label("stride_length_bl"), "stride length (BL)");
        assert_eq!(label("speed_bl_s"), "speed (BL/s)");
        assert_eq!(label("head.area_y_m2"), "head area y (m²)");
        assert_eq!(label("fin.youngs_modulus_pa"), "fin youngs modulus (Pa)");
        assert_eq!(label("tail.drag_coefficient"), "tail drag coefficient");
        assert_eq!(label("cot"), "cot");
        assert_eq!(label("current_m_s"), "current (m/s)");
        assert_eq!(label("yaw_rate_deg_s"), "yaw rate (°/s)");
    }

    #[test]
    fn values_group_to_tolerance() {
        let v = distinct([3.0, 1.0, 1.0 + 1e-12, 2.0, f64::NAN, 3.0]);
        assert_eq!(v, vec![1.0, 2.0, 3.0]);
        assert_eq!(level_of(&v, 2.0 * (1.0 + 1e-10)), Some(1));
        assert_eq!(level_of(&v, 2.5), None);
        assert_eq!(value_with_unit("phase_lag_deg", 30.0), "30°");
        assert_eq!(value_with_unit("frequency_hz", 1.5), "1.5 Hz");
        assert_eq!(format_value(0.1 + 0.2), "0.3");
    }

    #[test]
    fn reducers_skip_nan() {
        let v = [1.0, f64::NAN, 3.0];
        assert_eq!(Reduce::Max.apply(v), 3.0);
        assert_eq!(Reduce::Min.apply(v), 1.0);
        assert_eq!(Reduce::Mean.apply(v), 2.0);
        assert!(Reduce::Max.apply([f64::NAN]).is_nan());
    }
}
