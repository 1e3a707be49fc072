//! The metrics of a run ([`Metrics`], keyed by quantity and unit) and those derived from them:
//! speed in body lengths, stride length, both cost-of-transport forms.

use super::uncertainty::{ratio, scaled};
use super::AnalysisSettings;
use crate::data::Estimate;

/// Swimming metrics of one run; every estimate is `None` when the recording cannot give it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Metrics {
    /// Beat frequency, Hz.
    pub frequency_hz: Option<Estimate>,
    /// Steady swimming speed, m/s.
    pub speed_m_s: Option<Estimate>,
    /// Steady swimming speed, body lengths per second (needs `body_length_m`).
    pub speed_bl_s: Option<Estimate>,
    /// Yaw rate, °/s, counter-clockwise positive (seen from above).
    pub yaw_rate_deg_s: Option<Estimate>,
    /// Turning radius, m (`None` for straight swimming).
    pub turning_radius_m: Option<Estimate>,
    /// Fin-tip lateral amplitude in the body frame (half peak-to-peak), m.
    pub fin_tip_amplitude_m: Option<Estimate>,
    /// Mean thrust, N.
    pub thrust_n: Option<Estimate>,
    /// Mean electrical power, W.
    pub mean_power_w: Option<Estimate>,
    /// Cost of transport `P/(m g U)`, dimensionless (eq. 3.24).
    pub cot: Option<Estimate>,
    /// Cost of transport `P/(m U)`, J/(m·kg) (eq. 4.35).
    pub cot_j_per_m_kg: Option<Estimate>,
    /// Stride length `U/f`, m per beat.
    pub stride_length_m: Option<Estimate>,
    /// Start of the steady window of the tracking, s (`None` if never steady or no tracking).
    pub steady_from_s: Option<f64>,
    /// End of the steady window of the tracking, s.
    pub steady_to_s: Option<f64>,
    /// Beat cycles of the tracking the motion metrics came from (0 without tracking; summed by
    /// [`super::combine_runs`]).
    pub cycles: usize,
    /// What was assumed, detected or skipped.
    pub notes: Vec<String>,
}

impl Metrics {
    /// The estimates keyed by quantity and unit, in a fixed order: `frequency_hz`,
    /// `speed_m_s`, `speed_bl_s`, `yaw_rate_deg_s`, `turning_radius_m`, `fin_tip_amplitude_m`,
    /// `thrust_n`, `mean_power_w`, `cot`, `cot_j_per_m_kg`, `stride_length_m`.
    pub fn entries(&self) -> Vec<(&'static str, Option<Estimate>)> {
        vec![
            ("frequency_hz", self.frequency_hz),
            ("speed_m_s", self.speed_m_s),
            ("speed_bl_s", self.speed_bl_s),
            ("yaw_rate_deg_s", self.yaw_rate_deg_s),
            ("turning_radius_m", self.turning_radius_m),
            ("fin_tip_amplitude_m", self.fin_tip_amplitude_m),
            ("thrust_n", self.thrust_n),
            ("mean_power_w", self.mean_power_w),
            ("cot", self.cot),
            ("cot_j_per_m_kg", self.cot_j_per_m_kg),
            ("stride_length_m", self.stride_length_m),
        ]
    }

    pub(super) fn fields_mut(&mut self) -> [&mut Option<Estimate>; 11] {
        [
            &mut self.frequency_hz,
            &mut self.speed_m_s,
            &mut self.speed_bl_s,
            &mut self.yaw_rate_deg_s,
            &mut self.turning_radius_m,
            &mut self.fin_tip_amplitude_m,
            &mut self.thrust_n,
            &mut self.mean_power_w,
            &mut self.cot,
            &mut self.cot_j_per_m_kg,
            &mut self.stride_length_m,
        ]
    }
}

/// Speed and yaw rate of the filtered track, on the track's own time stamps.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct VelocitySeries {
    /// Time, s (the track's, every sample).
    pub t: Vec<f64>,
    /// Speed `|d(x, y)/dt|` of the head, m/s (`NaN` in excluded gaps).
    pub speed_m_s: Vec<f64>,
    /// Yaw rate, rad/s, counter-clockwise positive (`NaN` in excluded gaps or without yaw).
    pub yaw_rate_rad_s: Vec<f64>,
    /// The low-pass cutoff used, Hz.
    pub cutoff_hz: f64,
}

impl Metrics {
    /// Fills the derived figures from the measured ones (module docs of [`crate::analysis`],
    /// "Derived"): `speed_bl_s` (with `body_length_m`), `stride_length_m`, and both CoT forms
    /// (with `mass_kg`, and only for a speed above twice its uncertainty; a note otherwise); the
    /// stride only for a positive speed.
    pub fn derive(&mut self, s: &AnalysisSettings) {
        derive(self, s);
    }
}

/// Speed in BL/s, stride length and both CoT forms.
pub(super) fn derive(m: &mut Metrics, s: &AnalysisSettings) {
    if let (Some(u), Some(l)) = (m.speed_m_s, s.body_length_m) {
        m.speed_bl_s = Some(scaled(u, 1.0 / l));
    }
    if let (Some(u), Some(f)) = (m.speed_m_s, m.frequency_hz) {
        if u.value > 0.0 {
            m.stride_length_m = ratio(u, f, 1.0);
        } else {
            m.notes.push(format!(
                "speed {:.4} m/s is not positive (the robot goes backwards or stands): no stride_length_m",
                u.value
            ));
        }
    }
    if let (Some(p), Some(u)) = (m.mean_power_w, m.speed_m_s) {
        match s.mass_kg {
            None => m
                .notes
                .push("no mass_kg given: no cot / cot_j_per_m_kg".into()),
            Some(_) if u.value <= 2.0 * u.uncertainty => m.notes.push(format!(
                "speed {:.4} ± {:.4} m/s is not significantly above zero: no cot / cot_j_per_m_kg",
                u.value, u.uncertainty
            )),
            Some(mass) => {
                m.cot = ratio(p, u, 1.0 / (mass * s.gravity_m_s2));
                m.cot_j_per_m_kg = ratio(p, u, 1.0 / mass);
            }
        }
    }
}
