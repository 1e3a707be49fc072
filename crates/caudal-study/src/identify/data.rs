//! Measured series: reading them from CSV files or pool recordings, writing them, and linear
//! interpolation at the measured times.

use super::{IdentifyError, Quantity};
use caudal_io::{IoError, Table};
use std::path::Path;

/// A time series: times (s) and values of the quantity.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Series {
    /// Times, s.
    pub t: Vec<f64>,
    /// Values, in the quantity's unit.
    pub y: Vec<f64>,
}

/// Read one measurement: a CSV with column `t_s` and the quantity's column, or a pool
/// recording reduced to the quantity (see [`read_recording_as`]).
pub fn read_measurement(path: &Path, quantity: Quantity) -> Result<Series, IdentifyError> {
    if let Some(s) = read_recording_as(path, quantity)? {
        return Ok(s);
    }
    let table = caudal_io::read_csv(path)?;
    let col = |name: &str| {
        table
            .column(name)
            .map(<[f64]>::to_vec)
            .ok_or_else(|| IdentifyError::MissingColumn {
                path: path.to_path_buf(),
                column: name.to_string(),
                found: table.names().collect::<Vec<_>>().join(", "),
            })
    };
    let t = col("t_s")?;
    let y = col(quantity.column())?;
    Ok(Series { t, y })
}

/// A pool recording as a measured series, or `None` if the file is not one
/// ([`caudal_lab::detect`] recognises it from its content):
/// - fin-tip displacement from a motion-capture take: the `fin_tip` marker's (else the last
///   marker's) offset across the first rigid body's axis in its own frame
///   ([`caudal_lab::analysis::fin_tip_lateral`]);
/// - thrust from a load-cell log: lever ratio × force;
/// - speed from a take or pose track: the filtered speed of the first rigid body
///   ([`caudal_lab::analysis::filtered_velocity`]).
///
/// Missing samples (dropped frames) are left out.
pub fn read_recording_as(path: &Path, quantity: Quantity) -> Result<Option<Series>, IdentifyError> {
    use caudal_lab::analysis::{filtered_velocity, fin_tip_lateral, AnalysisSettings};
    use caudal_lab::{detect, Recording};
    let Ok(text) = std::fs::read_to_string(path) else {
        return Ok(None); // the CSV reader reports it
    };
    let Some(format) = detect::sniff(&text) else {
        return Ok(None);
    };
    let (_, rec) = detect::parse_recording(&text, None).map_err(|e| e.in_file(path))?;
    let bad = |reason: String| IdentifyError::Measurement {
        path: path.to_path_buf(),
        reason,
    };
    let (t, y) = match (quantity, rec) {
        (Quantity::FinTipDisplacement, Recording::Motion(m)) => {
            let body = m
                .bodies
                .first()
                .ok_or_else(|| bad("the take has no rigid body (the head)".into()))?;
            let tip = m
                .markers
                .iter()
                .find(|p| p.name == "fin_tip")
                .or(m.markers.last())
                .ok_or_else(|| bad("the take has no marker for the fin tip".into()))?;
            (tip.t.clone(), fin_tip_lateral(body, tip))
        }
        (Quantity::Thrust, Recording::Force(f)) => (f.t.clone(), f.thrust_n()),
        (Quantity::Speed, Recording::Motion(m)) => {
            let body = m
                .bodies
                .first()
                .ok_or_else(|| bad("the take has no rigid body".into()))?;
            let v = filtered_velocity(body, &AnalysisSettings::default())
                .map_err(|e| bad(e.to_string()))?;
            (v.t, v.speed_m_s)
        }
        (q, _) => {
            return Err(bad(format!(
                "a {} recording does not give the {} this identification fits",
                format.name(),
                q.name()
            )))
        }
    };
    let (t, y): (Vec<f64>, Vec<f64>) = t
        .into_iter()
        .zip(y)
        .filter(|(t, y)| t.is_finite() && y.is_finite())
        .unzip();
    if t.len() < 2 {
        return Err(bad("fewer than two usable samples".into()));
    }
    Ok(Some(Series { t, y }))
}

/// Write one measurement CSV (creating its folder).
pub fn write_measurement(path: &Path, quantity: Quantity, s: &Series) -> Result<(), IdentifyError> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|source| IoError::Write {
            path: dir.to_path_buf(),
            source,
        })?;
    }
    let table = Table::new()
        .with("t_s", s.t.clone())
        .with(quantity.column(), s.y.clone());
    caudal_io::write_csv(path, &table)?;
    Ok(())
}

/// Linear interpolation of the uniform-or-not increasing series `(t, y)` at `tq`, clamped
/// to the end values outside the span.
pub(super) fn interpolate(t: &[f64], y: &[f64], tq: f64) -> f64 {
    let n = t.len();
    if n == 0 {
        return f64::NAN;
    }
    if tq <= t[0] {
        return y[0];
    }
    if tq >= t[n - 1] {
        return y[n - 1];
    }
    let k = t.partition_point(|&x| x <= tq).clamp(1, n - 1);
    let (t0, t1) = (t[k - 1], t[k]);
    let w = if t1 > t0 { (tq - t0) / (t1 - t0) } else { 0.0 };
    y[k - 1] + w * (y[k] - y[k - 1])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolation() {
        let t = [0.0, 1.0, 2.0];
        let y = [0.0, 10.0, 0.0];
        assert_eq!(interpolate(&t, &y, 0.5), 5.0);
        assert_eq!(interpolate(&t, &y, 1.5), 5.0);
        assert_eq!(interpolate(&t, &y, 2.0), 0.0);
    }
}
