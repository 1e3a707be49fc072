//! The ground truth of a synthetic run ([`PoolTruth`], written as `truth.json`) and the run
//! itself ([`PoolRun`]).

use super::signal::round_clean;
use super::{PoolOptions, RunConditions, RunGait};
use caudal_lab::data::PowerLog;
use caudal_lab::{ForceLog, MotionTake};
use serde::Serialize;

/// The ground truth of a run: the simulator's own values (its `Summary`), what an analysis of
/// the files should recover.
#[derive(Clone, Debug)]
pub struct PoolTruth {
    /// Robot name.
    pub robot: String,
    /// Whether the head was clamped (thrust rig).
    pub thrust_test: bool,
    /// Mean swimming speed over the simulator's window, m/s (0 on the rig).
    pub speed_m_s: f64,
    /// Mean yaw rate, degrees/s (positive: counter-clockwise seen from above).
    pub yaw_rate_deg_s: f64,
    /// Turning radius U/|ω|, m (`None` when straight or on the rig).
    pub turning_radius_m: Option<f64>,
    /// Mean electrical power of the run, W (the power log's quantity).
    pub mean_power_w: f64,
    /// Mean actuator (shaft) power Σ|Mᵢ θ̇ᵢ| (eq. 3.26), W.
    pub mechanical_power_w: f64,
    /// Mean rig thrust, N (of the rig run; `None` without a load cell).
    pub thrust_n: Option<f64>,
    /// Fin-tip lateral amplitude in the head frame (half peak-to-peak), m.
    pub fin_tip_amplitude_m: f64,
    /// CoT from electrical power, P/(m g U) (`None` on the rig).
    pub cot_electrical: Option<f64>,
    /// Stride length U/f, m.
    pub stride_length_m: f64,
    /// Beat frequency, Hz.
    pub frequency_hz: f64,
    /// Robot mass, kg.
    pub mass_kg: f64,
    /// Body length, m.
    pub body_length_m: f64,
    /// Whether the simulator's window met its steady rule.
    pub steady: bool,
    /// The simulator's averaging window (start, end), s.
    pub window_s: (f64, f64),
    /// The rig run's averaging window (start, end), s, when there is a thrust value.
    pub thrust_window_s: Option<(f64, f64)>,
    /// Gait simulated.
    pub gait: RunGait,
    /// Hydrodynamic coefficients of the robot simulated (dotted names; chain robots).
    pub coefficients: Vec<(String, f64)>,
    /// Fin-tip marker's constant axial offset from the head mass centre, m.
    pub fin_tip_axial_m: f64,
    /// Largest relative difference between the power log's noise-free total and the
    /// simulator's electrical power over the run (the rate-differencing error).
    pub power_split_error: f64,
    /// Generator settings (rates, noise, seed).
    pub options: PoolOptions,
}

/// One synthetic run: the recordings and the ground truth.
#[derive(Clone, Debug)]
pub struct PoolRun {
    /// Motion capture: rigid body `"head"`, markers `"head_marker"` and `"fin_tip"`.
    pub take: MotionTake,
    /// Load-cell log (the rig run's), when asked for.
    pub force: Option<ForceLog>,
    /// Power log, one channel per motor.
    pub power: PowerLog,
    /// The simulator's values.
    pub truth: PoolTruth,
    /// The conditions of the run (`robot` empty until [`write_run`] sets it).
    pub conditions: RunConditions,
    /// Warnings from building the model (e.g. a commanded joint rate above the servo's).
    pub warnings: Vec<String>,
}

/// `truth.json` as written: keys in a fixed order, non-finite numbers as `null`.
#[derive(Serialize)]
struct TruthJson<'a> {
    synthetic: bool,
    robot: &'a str,
    thrust_test: bool,
    speed_m_s: f64,
    yaw_rate_deg_s: f64,
    turning_radius_m: Option<f64>,
    mean_power_w: f64,
    mechanical_power_w: f64,
    thrust_n: Option<f64>,
    fin_tip_amplitude_m: f64,
    cot_electrical: Option<f64>,
    stride_length_m: f64,
    frequency_hz: f64,
    mass_kg: f64,
    body_length_m: f64,
    steady: bool,
    window_s: [f64; 2],
    thrust_window_s: Option<[f64; 2]>,
    gait: &'a RunGait,
    #[serde(serialize_with = "ordered_map")]
    coefficients: &'a [(String, f64)],
    fin_tip_axial_m: f64,
    head_marker_offset_m: [f64; 2],
    origin: OriginJson,
    power_split_error: f64,
    tracking_rate_hz: f64,
    power_rate_hz: f64,
    power_start_offset_s: f64,
    loadcell_rate_hz: Option<f64>,
    lever_ratio: f64,
    samples_per_cycle: usize,
    quantized: bool,
    noise: NoiseJson<'a>,
}

#[derive(Serialize)]
struct OriginJson {
    x_m: f64,
    y_m: f64,
    yaw_deg: f64,
}

#[derive(Serialize)]
struct NoiseJson<'a> {
    position_sd_m: f64,
    yaw_sd_deg: f64,
    dropout_fraction: f64,
    gaps: &'a [(f64, f64)],
    force_sd_n: f64,
    current_sd_a: f64,
    voltage_sd_v: f64,
    seed: u64,
}

/// `(key, value)` pairs as a JSON object in their order.
fn ordered_map<S: serde::Serializer>(pairs: &&[(String, f64)], s: S) -> Result<S::Ok, S::Error> {
    use serde::ser::SerializeMap;
    let mut m = s.serialize_map(Some(pairs.len()))?;
    for (k, v) in pairs.iter() {
        m.serialize_entry(k, v)?;
    }
    m.end()
}

impl PoolTruth {
    /// The truth as a JSON object (keys in a fixed order, one per line, nested objects
    /// indented).
    pub fn to_json(&self) -> String {
        let o = &self.options;
        let nz = &o.noise;
        let window = |(a, b): (f64, f64)| [round_clean(a), round_clean(b)];
        let doc = TruthJson {
            synthetic: true,
            robot: &self.robot,
            thrust_test: self.thrust_test,
            speed_m_s: self.speed_m_s,
            yaw_rate_deg_s: self.yaw_rate_deg_s,
            turning_radius_m: self.turning_radius_m,
            mean_power_w: self.mean_power_w,
            mechanical_power_w: self.mechanical_power_w,
            thrust_n: self.thrust_n,
            fin_tip_amplitude_m: self.fin_tip_amplitude_m,
            cot_electrical: self.cot_electrical,
            stride_length_m: self.stride_length_m,
            frequency_hz: self.frequency_hz,
            mass_kg: self.mass_kg,
            body_length_m: self.body_length_m,
            steady: self.steady,
            window_s: window(self.window_s),
            thrust_window_s: self.thrust_window_s.map(window),
            gait: &self.gait,
            coefficients: &self.coefficients,
            fin_tip_axial_m: self.fin_tip_axial_m,
            head_marker_offset_m: o.head_marker_offset_m,
            origin: OriginJson {
                x_m: o.origin[0],
                y_m: o.origin[1],
                yaw_deg: o.origin[2],
            },
            power_split_error: self.power_split_error,
            tracking_rate_hz: o.tracking_rate_hz,
            power_rate_hz: o.power_rate_hz,
            power_start_offset_s: o.power_start_offset_s,
            loadcell_rate_hz: o.loadcell_rate_hz,
            lever_ratio: o.lever_ratio,
            samples_per_cycle: o.samples_per_cycle,
            quantized: o.quantize,
            noise: NoiseJson {
                position_sd_m: nz.position_sd_m,
                yaw_sd_deg: nz.yaw_sd_deg,
                dropout_fraction: nz.dropout_fraction,
                gaps: &nz.gaps,
                force_sd_n: nz.force_sd_n,
                current_sd_a: nz.current_sd_a,
                voltage_sd_v: nz.voltage_sd_v,
                seed: nz.seed,
            },
        };
        // Serialising plain numbers, strings and maps with string keys cannot fail.
        let text = serde_json::to_string_pretty(&doc).unwrap_or_default();
        text + "\n"
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pool::PoolOptions;
    use caudal_robots::GaitKind;

    fn truth() -> PoolTruth {
        PoolTruth {
            robot: "tadpole \"n3\"".into(),
            thrust_test: false,
            speed_m_s: 0.5,
            yaw_rate_deg_s: -13.25,
            turning_radius_m: None,
            mean_power_w: 12.0,
            mechanical_power_w: f64::NAN,
            thrust_n: Some(5.0),
            fin_tip_amplitude_m: 0.29,
            cot_electrical: Some(1.5),
            stride_length_m: 0.33,
            frequency_hz: 1.5,
            mass_kg: 4.8,
            body_length_m: 0.765,
            steady: true,
            window_s: (7.5, 10.000000000000002),
            thrust_window_s: None,
            gait: RunGait {
                kind: GaitKind::Cpg,
                amplitude_deg: 30.0,
                frequency_hz: 1.5,
                phase_lag_deg: 30.0,
                bias_deg: 0.0,
            },
            coefficients: vec![("fin.drag".into(), 2.0), ("a.first".into(), 0.1)],
            fin_tip_axial_m: -0.635,
            power_split_error: 1e-3,
            options: PoolOptions::default(),
        }
    }

    #[test]
    fn truth_json_is_valid_json_with_every_value() {
        let t = truth();
        let text = t.to_json();
        let v: serde_json::Value = serde_json::from_str(&text).expect("valid JSON");
        assert_eq!(v["robot"], "tadpole \"n3\"");
        assert_eq!(v["speed_m_s"], 0.5);
        assert!(v["turning_radius_m"].is_null() && v["mechanical_power_w"].is_null());
        assert_eq!(v["window_s"][1], 10.0, "windows are rounded to 1 ns");
        assert_eq!(v["gait"]["kind"], "cpg");
        assert_eq!(v["noise"]["seed"], t.options.noise.seed);
        // Coefficients keep their order.
        let keys: Vec<&String> = v["coefficients"]
            .as_object()
            .expect("object")
            .keys()
            .collect();
        assert_eq!(keys.len(), 2);
        assert!(text.find("fin.drag") < text.find("a.first"));
        assert!(text.ends_with("}\n"));
    }
}
