//! The digital twin's sensors for `caudal run` (issue 15): an IMU on the head and the
//! servos' winding temperatures, set by the robot file's `[sensors]` table
//! (`caudal_robots::sensors`).
//!
//! - IMU: yaw and yaw rate of the head, and its body-frame acceleration (the engine's
//!   acceleration of the head's mass centre, turned into the head's axes), each
//!   with Gaussian noise of the table's standard deviation, drawn from the seeded generator
//!   `caudal_core::rng` (one stream per run, so a run is reproducible). Samples are taken
//!   on the loop's cycles at `imu_rate_hz` (at most the loop's rate).
//! - Temperature: one first-order thermal node per servo, `τ Ṫ = T_amb + R_th I² R_w − T`,
//!   stepped exactly over each cycle for the cycle's current (zero-order hold).

use caudal_core::rng::SeededRng;
use caudal_robots::SensorsSpec;

/// The twin's head, as the sensors see it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Head {
    /// Mass-centre position and yaw `[x, y, ψ]`, m and rad.
    pub pose: [f64; 3],
    /// Yaw rate, rad/s.
    pub yaw_rate: f64,
    /// Mass-centre acceleration in the world frame, m/s².
    pub accel: [f64; 2],
}

impl Head {
    /// The head of an observation of the engine.
    pub fn of(o: &caudal_core::Observation<'_>) -> Self {
        let h = &o.bodies()[0];
        Self {
            pose: o.head_pose(),
            yaw_rate: h.omega,
            accel: h.rdd,
        }
    }
}

/// One IMU sample.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ImuSample {
    /// Time, s.
    pub t: f64,
    /// Yaw, rad.
    pub yaw: f64,
    /// Yaw rate, rad/s.
    pub yaw_rate: f64,
    /// Forward and lateral acceleration in the head's axes, m/s².
    pub accel: [f64; 2],
}

/// The twin's sensors (see the module docs).
pub struct TwinSensors {
    spec: SensorsSpec,
    rng: SeededRng,
    /// Time of the next IMU sample (its grid starts at the first sample).
    next_imu: Option<f64>,
    temperatures: Vec<f64>,
}

impl TwinSensors {
    /// Sensors for `servos` servos, at ambient temperature.
    pub fn new(spec: &SensorsSpec, servos: usize) -> Self {
        Self {
            rng: SeededRng::new(spec.seed),
            next_imu: None,
            temperatures: vec![spec.ambient_c; servos],
            spec: spec.clone(),
        }
    }

    /// Step the thermal model over `dt` with servo currents `currents` (A); the new
    /// temperatures, °C.
    pub fn heat(&mut self, dt: f64, currents: &[f64]) -> &[f64] {
        let s = &self.spec;
        let decay = 1.0 - (-dt / s.temperature_time_constant_s).exp();
        for (temp, &i) in self.temperatures.iter_mut().zip(currents) {
            // Steady state of τ Ṫ = T_amb + R_th I² R_w − T, approached exactly.
            let steady = s.ambient_c + s.thermal_resistance_k_w * i * i * s.winding_resistance_ohm;
            *temp += (steady - *temp) * decay;
        }
        &self.temperatures
    }

    /// An IMU sample at `t` when one is due, from the head's state.
    pub fn imu(&mut self, t: f64, head: &Head) -> Option<ImuSample> {
        let (yaw, yaw_rate, accel_world) = (head.pose[2], head.yaw_rate, head.accel);
        let mut next = self.next_imu.unwrap_or(t);
        if t + 1e-9 < next {
            return None;
        }
        let period = 1.0 / self.spec.imu_rate_hz;
        // The next sample on the IMU's own grid (a slower loop samples at its cycles).
        while next <= t + 1e-9 {
            next += period;
        }
        self.next_imu = Some(next);
        let (s, c) = yaw.sin_cos();
        // World → head axes.
        let accel = [
            c * accel_world[0] + s * accel_world[1],
            -s * accel_world[0] + c * accel_world[1],
        ];
        let sp = &self.spec;
        let mut noisy = |sigma: f64| sigma * self.rng.normal();
        Some(ImuSample {
            t,
            yaw: yaw + noisy(sp.imu_yaw_noise_deg.to_radians()),
            yaw_rate: yaw_rate + noisy(sp.imu_rate_noise_deg_s.to_radians()),
            accel: [
                accel[0] + noisy(sp.imu_accel_noise_m_s2),
                accel[1] + noisy(sp.imu_accel_noise_m_s2),
            ],
        })
    }
}

/// Header of `imu.csv`.
pub const IMU_HEADER: &str = "t_s,yaw_deg,yaw_rate_deg_s,accel_x_m_s2,accel_y_m_s2";

/// One row of `imu.csv`.
pub fn imu_row(s: &ImuSample) -> String {
    format!(
        "{:.4},{:.4},{:.4},{:.5},{:.5}",
        s.t,
        s.yaw.to_degrees(),
        s.yaw_rate.to_degrees(),
        s.accel[0],
        s.accel[1]
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn temperature_rises_towards_the_i2r_steady_state() {
        let spec = SensorsSpec::default();
        let mut s = TwinSensors::new(&spec, 2);
        let steady = spec.ambient_c + spec.thermal_resistance_k_w * spec.winding_resistance_ohm;
        let mut last = spec.ambient_c;
        for _ in 0..10_000 {
            let t = s.heat(1.0, &[1.0, 0.0]);
            assert!(t[0] >= last && t[0] <= steady + 1e-9);
            assert!((t[1] - spec.ambient_c).abs() < 1e-12);
            last = t[0];
        }
        assert!((last - steady).abs() < 1e-6);
    }

    #[test]
    fn the_imu_keeps_its_rate_and_its_noise_is_seeded() {
        let spec = SensorsSpec {
            imu_rate_hz: 50.0,
            ..SensorsSpec::default()
        };
        let run = || {
            let mut s = TwinSensors::new(&spec, 1);
            (0..1000)
                .filter_map(|k| s.imu(k as f64 * 0.01, &Head::default()))
                .map(|x| x.yaw)
                .collect::<Vec<_>>()
        };
        let a = run();
        assert_eq!(a.len(), 500, "50 Hz over 10 s of a 100 Hz loop");
        assert_eq!(a, run());
    }
}
