//! The optional `[sensors]` table of a robot file (any layout): what the digital twin of
//! `caudal run` measures besides the servos' own feedback — an IMU on the head (yaw, yaw
//! rate, body-frame acceleration) sampled at its own rate with Gaussian noise, and the servos'
//! winding temperatures from a first-order thermal model driven by the copper loss `I² R`.
//! Unknown keys are errors; every value is checked against its range.
//!
//! ```toml
//! [sensors]                          # every key optional; the defaults below
//! imu_rate_hz = 100.0                # IMU samples per second (at most the loop's rate)
//! imu_yaw_noise_deg = 0.5            # standard deviation of the yaw
//! imu_rate_noise_deg_s = 1.0         # of the yaw rate
//! imu_accel_noise_m_s2 = 0.05        # of each body-frame acceleration
//! temperature_time_constant_s = 300.0  # thermal time constant of a servo
//! thermal_resistance_k_w = 10.0      # winding to ambient, K/W
//! winding_resistance_ohm = 2.0       # copper resistance R of I² R
//! ambient_c = 25.0                   # water / air temperature, °C
//! seed = 1                           # noise seed (the run is reproducible)
//! ```
//!
//! The defaults are assumed values of a small X-series servo and a MEMS IMU
//! (docs/assumptions.md, "Twin sensors").

use crate::error::{check_positive, check_range, RobotError};
use serde::Deserialize;
use std::path::Path;

/// The `[sensors]` table (see the module docs).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SensorsSpec {
    /// IMU sample rate, Hz.
    pub imu_rate_hz: f64,
    /// Standard deviation of the IMU's yaw, degrees.
    pub imu_yaw_noise_deg: f64,
    /// Standard deviation of the IMU's yaw rate, degrees/s.
    pub imu_rate_noise_deg_s: f64,
    /// Standard deviation of each body-frame acceleration, m/s².
    pub imu_accel_noise_m_s2: f64,
    /// Thermal time constant of a servo, s.
    pub temperature_time_constant_s: f64,
    /// Thermal resistance winding → ambient, K/W.
    pub thermal_resistance_k_w: f64,
    /// Winding resistance of a servo, Ω.
    pub winding_resistance_ohm: f64,
    /// Ambient temperature, °C.
    pub ambient_c: f64,
    /// Seed of the sensor noise.
    pub seed: u64,
}

impl Default for SensorsSpec {
    fn default() -> Self {
        Self {
            imu_rate_hz: 100.0,
            imu_yaw_noise_deg: 0.5,
            imu_rate_noise_deg_s: 1.0,
            imu_accel_noise_m_s2: 0.05,
            temperature_time_constant_s: 300.0,
            thermal_resistance_k_w: 10.0,
            winding_resistance_ohm: 2.0,
            ambient_c: 25.0,
            seed: 1,
        }
    }
}

impl SensorsSpec {
    /// Check every value against its range (errors name the field).
    pub fn validate(&self) -> Result<(), RobotError> {
        check_positive("sensors.imu_rate_hz", self.imu_rate_hz, 10_000.0)?;
        check_range(
            "sensors.imu_yaw_noise_deg",
            self.imu_yaw_noise_deg,
            0.0,
            90.0,
        )?;
        check_range(
            "sensors.imu_rate_noise_deg_s",
            self.imu_rate_noise_deg_s,
            0.0,
            1000.0,
        )?;
        check_range(
            "sensors.imu_accel_noise_m_s2",
            self.imu_accel_noise_m_s2,
            0.0,
            100.0,
        )?;
        check_positive(
            "sensors.temperature_time_constant_s",
            self.temperature_time_constant_s,
            1e6,
        )?;
        check_positive(
            "sensors.thermal_resistance_k_w",
            self.thermal_resistance_k_w,
            1e4,
        )?;
        check_positive(
            "sensors.winding_resistance_ohm",
            self.winding_resistance_ohm,
            1e3,
        )?;
        check_range("sensors.ambient_c", self.ambient_c, -50.0, 100.0)?;
        Ok(())
    }
}

/// Remove the `[sensors]` table from a robot file's table and return it parsed and checked
/// (the defaults when it is absent). `path` only labels errors.
pub fn take_sensors(t: &mut toml::Table, path: &Path) -> Result<SensorsSpec, RobotError> {
    let Some(v) = t.remove("sensors") else {
        return Ok(SensorsSpec::default());
    };
    let s: SensorsSpec = v
        .try_into()
        .map_err(|e: toml::de::Error| RobotError::Parse {
            path: path.to_path_buf(),
            message: format!("[sensors]: {}", e.to_string().trim_end().replace('\n', " ")),
        })?;
    s.validate()?;
    Ok(s)
}

/// The `[sensors]` table of the robot file at `path` (the defaults when it has none).
pub fn load_sensors(path: &Path) -> Result<SensorsSpec, RobotError> {
    let text = std::fs::read_to_string(path).map_err(|source| RobotError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let mut t: toml::Table = toml::from_str(&text).map_err(|e| RobotError::Parse {
        path: path.to_path_buf(),
        message: e.to_string().trim_end().replace('\n', " "),
    })?;
    take_sensors(&mut t, path)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<SensorsSpec, RobotError> {
        let mut t: toml::Table = toml::from_str(text).expect("toml");
        take_sensors(&mut t, Path::new("x.toml"))
    }

    #[test]
    fn absent_is_the_defaults_and_keys_are_checked() {
        assert_eq!(parse("").expect("defaults"), SensorsSpec::default());
        let s = parse("[sensors]\nimu_rate_hz = 50.0\n").expect("parses");
        assert_eq!(s.imu_rate_hz, 50.0);
        assert_eq!(s.ambient_c, 25.0);
        let e = parse("[sensors]\nimu_rate = 50.0\n").expect_err("unknown key");
        assert!(e.to_string().contains("imu_rate"), "{e}");
        let e = parse("[sensors]\nthermal_resistance_k_w = -1.0\n").expect_err("range");
        assert!(
            e.to_string().contains("sensors.thermal_resistance_k_w"),
            "{e}"
        );
    }
}
