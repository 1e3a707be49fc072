//! Servo actuators: the torque–speed limit of a DC servo (no-load speed and stall torque, as in
//! Sec. 3.1.1), an optional position servo that turns a joint into a torque-driven coordinate,
//! and the electrical model that turns joint torque and speed into supply power (the pool
//! experiments measured electrical power, eq. 3.24).

/// A DC servo seen from its output shaft: linear torque–speed line between the stall torque at
/// zero speed and zero torque at the no-load speed, at full supply voltage.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Servo {
    /// Stall torque at the supply voltage, N·m.
    pub stall_torque: f64,
    /// No-load speed at the supply voltage, rad/s.
    pub no_load_speed: f64,
    /// Supply voltage, V.
    pub supply_voltage: f64,
    /// Current drawn with the shaft unloaded and still (electronics, friction), A.
    pub idle_current: f64,
    /// Proportional gain of the position loop, N·m/rad (servo model only).
    pub kp: f64,
    /// Derivative gain of the position loop, N·m·s/rad (servo model only).
    pub kd: f64,
}

impl Servo {
    /// Torque constant seen at the output shaft, N·m/A (equal to the back-EMF constant V·s/rad).
    pub fn torque_constant(&self) -> f64 {
        self.supply_voltage / self.no_load_speed
    }

    /// Winding resistance that makes the stall torque, Ω.
    pub fn resistance(&self) -> f64 {
        self.supply_voltage * self.torque_constant() / self.stall_torque
    }

    /// Torque the position loop applies for a commanded angle and rate, saturated by the
    /// torque–speed line: `τ = τ_s (u − ω/ω₀)` with the duty `u` clipped to ±1.
    pub fn torque(&self, theta_cmd: f64, rate_cmd: f64, theta: f64, rate: f64) -> f64 {
        let demand = self.kp * (theta_cmd - theta) + self.kd * (rate_cmd - rate);
        let speed = rate / self.no_load_speed;
        let u = (demand / self.stall_torque + speed).clamp(-1.0, 1.0);
        self.stall_torque * (u - speed)
    }

    /// Whether a joint torque at a speed lies inside the torque–speed envelope.
    pub fn can_deliver(&self, torque: f64, rate: f64) -> bool {
        let u = torque / self.stall_torque + rate / self.no_load_speed;
        u.abs() <= 1.0 + 1e-9
    }

    /// Electrical power drawn from the supply for a joint torque and speed, W: copper loss plus
    /// shaft power while motoring (`U I` with `U = R I + K ω`, `I = τ/K`), nothing returned while
    /// braking, plus the idle draw.
    pub fn electrical_power(&self, torque: f64, rate: f64) -> f64 {
        let k = self.torque_constant();
        let i = torque / k;
        let u = self.resistance() * i + k * rate;
        (u * i).max(0.0) + self.supply_voltage * self.idle_current
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn servo() -> Servo {
        Servo {
            stall_torque: 5.0,
            no_load_speed: 65.0 * std::f64::consts::TAU / 60.0,
            supply_voltage: 12.0,
            idle_current: 0.0,
            kp: 50.0,
            kd: 1.0,
        }
    }

    #[test]
    fn envelope_end_points() {
        let s = servo();
        // Stall: full torque at zero speed draws V²/R.
        let p = s.electrical_power(s.stall_torque, 0.0);
        assert!((p - s.supply_voltage.powi(2) / s.resistance()).abs() < 1e-9);
        // No load: zero torque at no-load speed draws nothing but idle.
        assert!(s.electrical_power(0.0, s.no_load_speed).abs() < 1e-12);
        assert!(s.can_deliver(s.stall_torque, 0.0));
        assert!(!s.can_deliver(s.stall_torque, 1.0));
    }

    #[test]
    fn saturated_torque_follows_line() {
        let s = servo();
        let w = 0.5 * s.no_load_speed;
        let t = s.torque(10.0, 0.0, 0.0, w);
        assert!((t - 0.5 * s.stall_torque).abs() < 1e-12);
    }
}
