//! What the analysis is told about a recording ([`AnalysisSettings`]) and their check.

use crate::error::LabError;

/// What [`super::analyze`] is told about the recording.
#[derive(Clone, Debug, PartialEq)]
pub struct AnalysisSettings {
    /// Rigid body to use (default: the first of the take); an exact, else case-insensitive,
    /// name match.
    pub body: Option<String>,
    /// Fin-tip marker (default: the marker farthest behind the body on average, if any lies at
    /// least `max(2 cm, 0.1 body length)` behind; see the module docs).
    pub fin_marker: Option<String>,
    /// Beat frequency, Hz, if known (cycles are then tiled at its period); else detected.
    pub frequency_hz: Option<f64>,
    /// Robot mass, kg, for the cost of transport (CoT metrics are absent without it).
    pub mass_kg: Option<f64>,
    /// Body length, m, for `speed_bl_s` and the straight-swimming rule (optional).
    pub body_length_m: Option<f64>,
    /// Gravitational acceleration, m/s² (9.81).
    pub gravity_m_s2: f64,
    /// Longest dropout bridged by interpolation, s (0.1); longer gaps split the data.
    pub max_gap_s: f64,
    /// Low-pass cutoff of [`super::filtered_velocity`], Hz (default: 3 × the beat frequency, else 5 Hz).
    pub cutoff_hz: Option<f64>,
}

impl Default for AnalysisSettings {
    fn default() -> Self {
        AnalysisSettings {
            body: None,
            fin_marker: None,
            frequency_hz: None,
            mass_kg: None,
            body_length_m: None,
            gravity_m_s2: 9.81,
            max_gap_s: 0.1,
            cutoff_hz: None,
        }
    }
}

pub(super) fn positive(x: f64) -> bool {
    x.is_finite() && x > 0.0
}

pub(super) fn validate(s: &AnalysisSettings) -> Result<(), LabError> {
    let bad = |field: &str, value: f64, allowed: &str| LabError::Invalid {
        field: field.to_string(),
        value,
        allowed: allowed.to_string(),
    };
    let opt = [
        ("frequency_hz", s.frequency_hz),
        ("mass_kg", s.mass_kg),
        ("body_length_m", s.body_length_m),
        ("cutoff_hz", s.cutoff_hz),
    ];
    for (field, v) in opt {
        if let Some(v) = v {
            if !positive(v) {
                return Err(bad(field, v, "finite and > 0"));
            }
        }
    }
    if !positive(s.gravity_m_s2) {
        return Err(bad("gravity_m_s2", s.gravity_m_s2, "finite and > 0"));
    }
    if !(s.max_gap_s.is_finite() && s.max_gap_s >= 0.0) {
        return Err(bad("max_gap_s", s.max_gap_s, "finite and ≥ 0"));
    }
    Ok(())
}
