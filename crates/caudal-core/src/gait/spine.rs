//! The spine-end paths of chapter 5: the mechanism moves the end E of the elastic spine along
//! the monostable arc of eqs. (5.5)–(5.6) or along the bistable path of eqs. (5.19)–(5.20),
//! where the chord from the spine start to E (length `L_c = L_s − ΔL`) swings about the start.
//! The two output channels are E's coordinates in the head's engine frame (`angle` = the
//! coordinate in m, `rate` and `accel` its derivatives).
//!
//! Mechanism frame `O_h` (origin between the servo axes, `x` aft): `E = (d₁ + γ + r cos α,
//! r sin α)` with `r = L_s − γ` so that E passes the straight-spine point (A07), `α = a sin 2πft
//! + b`; bistable: `E = (d₁ + L_c cos ψ, L_c sin ψ)`, `ψ = A sin 2πft + b`. The precompression
//! and the amplitude ramp up smoothly over `ramp` seconds from the straight spine.
//!
//! [`ServoSpine`] puts the two servos between the path and E: each servo angle follows the
//! inverse kinematics of the path through its position loop, `φ̇ = φ̇_c + (k_p/k_d)(φ_c − φ)`,
//! but never faster than the no-load speed; E is the forward kinematics of the servo angles.
//! This is the unloaded servo (its rotor inertia and the load's slowing along the torque–speed
//! line are left out: docs/assumptions.md).

use super::Gait;
use crate::actuator::Servo;
use crate::linalg::V2;
use crate::mechanism::FiveBar;
use crate::multibody::JointCommand;
use std::f64::consts::TAU;

/// Which path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SpineMode {
    /// Arc of radius `L_s − γ` about a centre `γ` behind the spine start (eq. 5.5).
    Monostable {
        /// γ, m.
        gamma: f64,
    },
    /// Chord of length `L_s − ΔL` swinging about the spine start (eqs. 5.19–5.20).
    Bistable {
        /// ΔL, m.
        delta_l: f64,
    },
}

/// The spine-end gait.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpineDrive {
    /// Mechanism origin `O_h` in the head's engine frame (`x` forward), m.
    pub origin: V2,
    /// d₁: from `O_h` aft to the spine start, m.
    pub d1: f64,
    /// Spine length L_s, m.
    pub length: f64,
    /// Path.
    pub mode: SpineMode,
    /// Amplitude (a of eq. 5.6, or the chord's swing), rad.
    pub amplitude: f64,
    /// Bias b, rad.
    pub bias: f64,
    /// Frequency, Hz.
    pub frequency: f64,
    /// Ramp-up time, s.
    pub ramp: f64,
}

impl SpineDrive {
    fn ramp(&self, t: f64) -> (f64, f64) {
        if self.ramp <= 0.0 || t >= self.ramp {
            return (1.0, 0.0);
        }
        let s = (t / self.ramp).max(0.0);
        (s * s * (3.0 - 2.0 * s), 6.0 * s * (1.0 - s) / self.ramp)
    }

    /// E and its velocity in the mechanism frame at time `t`.
    pub fn point(&self, t: f64) -> (V2, V2) {
        let (rho, rhod) = self.ramp(t);
        let w = TAU * self.frequency;
        let (s, c) = (w * t).sin_cos();
        let u = self.amplitude * s + self.bias;
        let ud = self.amplitude * w * c;
        let ang = rho * u;
        let angd = rhod * u + rho * ud;
        let (sa, ca) = ang.sin_cos();
        match self.mode {
            SpineMode::Monostable { gamma } => {
                let r = self.length - gamma;
                (
                    [self.d1 + gamma + r * ca, r * sa], // eq. (5.5)
                    [-r * sa * angd, r * ca * angd],
                )
            }
            SpineMode::Bistable { delta_l } => {
                let lc = self.length - rho * delta_l;
                let lcd = -rhod * delta_l;
                (
                    [self.d1 + lc * ca, lc * sa],
                    [lcd * ca - lc * sa * angd, lcd * sa + lc * ca * angd],
                )
            }
        }
    }

    /// Mechanism frame → head engine frame (turned by 180°).
    pub fn to_head(&self, p: V2) -> V2 {
        [self.origin[0] - p[0], self.origin[1] - p[1]]
    }
}

impl Gait for SpineDrive {
    fn channels(&self) -> usize {
        2
    }
    fn states(&self) -> usize {
        0
    }
    fn init(&self, _state: &mut [f64]) {}
    fn derivative(&self, _t: f64, _state: &[f64], _d: &mut [f64]) {}
    fn commands(&self, t: f64, _state: &[f64], out: &mut [JointCommand]) {
        let (p, v) = self.point(t);
        let e = self.to_head(p);
        // Acceleration by a central difference of the exact velocity (rigid tethers need it).
        let h = 1e-6 / self.frequency.max(1e-3);
        let (_, va) = self.point(t - h);
        let (_, vb) = self.point(t + h);
        let a = [(vb[0] - va[0]) / (2.0 * h), (vb[1] - va[1]) / (2.0 * h)];
        out[0] = JointCommand {
            angle: e[0],
            rate: -v[0],
            accel: -a[0],
        };
        out[1] = JointCommand {
            angle: e[1],
            rate: -v[1],
            accel: -a[1],
        };
    }
    fn period(&self) -> f64 {
        1.0 / self.frequency
    }
}

/// The spine-end gait through two speed-limited servos of a five-bar (see the module docs).
/// Its states are the two servo angles, rad.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ServoSpine {
    /// The commanded path.
    pub drive: SpineDrive,
    /// The mechanism in its frame (the path's frame `O_h`).
    pub mechanism: FiveBar,
    /// Highest servo speed (the no-load speed), rad/s.
    pub max_rate: f64,
    /// Position-loop bandwidth `k_p/k_d`, 1/s.
    pub bandwidth: f64,
}

impl ServoSpine {
    /// The servos of `servo` on `mechanism`, following `drive`.
    pub fn new(drive: SpineDrive, mechanism: FiveBar, servo: &Servo) -> Self {
        Self {
            drive,
            mechanism,
            max_rate: servo.no_load_speed,
            bandwidth: servo.kp / servo.kd.max(f64::MIN_POSITIVE),
        }
    }

    /// Commanded servo angles at `t` (`None` off the workspace).
    fn command(&self, t: f64) -> Option<[f64; 2]> {
        let (a, b) = self.mechanism.inverse(self.drive.point(t).0).ok()?;
        Some([a, b])
    }

    /// Servo speeds for the servo angles `phi` at `t`: the command's own rate (exact, from the
    /// five-bar's velocity kinematics) plus the loop's correction, clipped to the no-load speed.
    pub fn rates(&self, t: f64, phi: &[f64]) -> [f64; 2] {
        let (p, v) = self.drive.point(t);
        let (Ok((c0, c1)), Ok((_, feed))) = (
            self.mechanism.inverse(p),
            self.mechanism.statics(p, v, [0.0; 2]),
        ) else {
            return [0.0; 2];
        };
        let c = [c0, c1];
        let mut w = [0.0; 2];
        for i in 0..2 {
            w[i] =
                (feed[i] + self.bandwidth * (c[i] - phi[i])).clamp(-self.max_rate, self.max_rate);
        }
        w
    }

    /// E in the mechanism frame for servo angles (the commanded point where the couplers
    /// cannot meet).
    fn end_point(&self, t: f64, phi: [f64; 2]) -> V2 {
        self.mechanism
            .forward(phi[0], phi[1])
            .unwrap_or_else(|| self.drive.point(t).0)
    }
}

impl Gait for ServoSpine {
    fn channels(&self) -> usize {
        2
    }
    fn states(&self) -> usize {
        2
    }
    fn init(&self, state: &mut [f64]) {
        let c = self.command(0.0).unwrap_or([0.0; 2]);
        state[..2].copy_from_slice(&c);
    }
    fn derivative(&self, t: f64, state: &[f64], d: &mut [f64]) {
        let w = self.rates(t, state);
        d[..2].copy_from_slice(&w);
    }
    fn commands(&self, t: f64, state: &[f64], out: &mut [JointCommand]) {
        let w = self.rates(t, state);
        self.commands_at(t, state, w, out);
    }
    fn period(&self) -> f64 {
        self.drive.period()
    }
    fn evaluate(&self, t: f64, state: &[f64], out: &mut [JointCommand], d: &mut [f64]) {
        // One set of servo speeds serves both the commands and the state derivative.
        let w = self.rates(t, state);
        self.commands_at(t, state, w, out);
        d[..2].copy_from_slice(&w);
    }
}

impl ServoSpine {
    /// E (mechanism frame) and its velocity for servo angles `phi` moving at `w`.
    fn motion(&self, t: f64, phi: [f64; 2], w: [f64; 2]) -> (V2, V2) {
        let p = self.end_point(t, phi);
        // E's velocity along the servo motion, by a central difference of the kinematics.
        let h = 1e-7;
        let pa = self.end_point(t, [phi[0] - h * w[0], phi[1] - h * w[1]]);
        let pb = self.end_point(t, [phi[0] + h * w[0], phi[1] + h * w[1]]);
        (
            p,
            [(pb[0] - pa[0]) / (2.0 * h), (pb[1] - pa[1]) / (2.0 * h)],
        )
    }

    /// E's position, velocity and acceleration in the head frame for servo angles `state`
    /// moving at `w` (the acceleration, which an exact pin needs, by a central difference in
    /// time along the servos' motion).
    fn commands_at(&self, t: f64, state: &[f64], w: [f64; 2], out: &mut [JointCommand]) {
        let phi = [state[0], state[1]];
        let (p, v) = self.motion(t, phi, w);
        let h = 1e-6 / self.drive.frequency.max(1e-3);
        let velocity_at = |dt: f64| {
            let q = [phi[0] + dt * w[0], phi[1] + dt * w[1]];
            self.motion(t + dt, q, self.rates(t + dt, &q)).1
        };
        let (va, vb) = (velocity_at(-h), velocity_at(h));
        let a = [(vb[0] - va[0]) / (2.0 * h), (vb[1] - va[1]) / (2.0 * h)];
        let e = self.drive.to_head(p);
        out[0] = JointCommand {
            angle: e[0],
            rate: -v[0],
            accel: -a[0],
        };
        out[1] = JointCommand {
            angle: e[1],
            rate: -v[1],
            accel: -a[1],
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_keep_their_radii_and_rates_match_positions() {
        for mode in [
            SpineMode::Monostable { gamma: 0.02 },
            SpineMode::Bistable { delta_l: 0.01 },
        ] {
            let g = SpineDrive {
                origin: [-0.1, 0.0],
                d1: 0.026,
                length: 0.14,
                mode,
                amplitude: 0.5,
                bias: 0.1,
                frequency: 2.0,
                ramp: 0.5,
            };
            for k in 0..200 {
                let t = 0.01 * k as f64;
                let (p, v) = g.point(t);
                let h = 1e-6;
                let (pa, _) = g.point(t - h);
                let (pb, _) = g.point(t + h);
                for i in 0..2 {
                    let fd = (pb[i] - pa[i]) / (2.0 * h);
                    assert!((fd - v[i]).abs() < 1e-5, "{mode:?} t={t}: {fd} vs {}", v[i]);
                }
                if t >= 0.5 {
                    match mode {
                        SpineMode::Monostable { gamma } => {
                            let r = (p[0] - 0.026 - gamma).hypot(p[1]);
                            assert!((r - (0.14 - gamma)).abs() < 1e-12);
                        }
                        SpineMode::Bistable { delta_l } => {
                            let r = (p[0] - 0.026).hypot(p[1]);
                            assert!((r - (0.14 - delta_l)).abs() < 1e-12);
                        }
                    }
                }
            }
            // Starts at the straight spine's end.
            let (p0, _) = g.point(0.0);
            assert!((p0[0] - 0.166).abs() < 1e-12 && p0[1].abs() < 1e-12);
        }
    }
}

#[cfg(test)]
mod servo_tests {
    use super::*;

    fn servo_spine(rpm: f64) -> ServoSpine {
        let drive = SpineDrive {
            origin: [-0.13, 0.0],
            d1: 0.026,
            length: 0.14,
            mode: SpineMode::Monostable { gamma: 0.02 },
            amplitude: 60f64.to_radians(),
            bias: 0.0,
            frequency: 4.0,
            ramp: 0.5,
        };
        let mechanism = FiveBar {
            a1: [0.0, -0.07],
            b1: [0.0, 0.07],
            crank: 0.105,
            coupler: 0.10,
            phi1_min: f64::NEG_INFINITY,
            phi1_max: 77f64.to_radians(),
            phi2_min: -77f64.to_radians(),
            phi2_max: f64::INFINITY,
            crossed: true,
            torque_angle: crate::mechanism::TorqueAngle::VirtualWork,
        };
        let servo = Servo {
            stall_torque: 5.0,
            no_load_speed: rpm * TAU / 60.0,
            supply_voltage: 11.1,
            idle_current: 0.0,
            kp: 30.0,
            kd: 0.3,
        };
        ServoSpine::new(drive, mechanism, &servo)
    }

    /// Servo angles over `[0, t_end]` by classical RK4, and the largest speed met.
    fn follow(g: &ServoSpine, t_end: f64) -> Vec<(f64, [f64; 2], [f64; 2])> {
        let dt = 1e-4;
        let mut phi = [0.0; 2];
        g.init(&mut phi);
        let mut out = Vec::new();
        let f = |t: f64, p: [f64; 2]| g.rates(t, &p);
        let steps = (t_end / dt) as usize;
        for k in 0..steps {
            let t = k as f64 * dt;
            out.push((t, phi, g.command(t).unwrap()));
            crate::ode::rk4_step(|t, p| f(t, *p), t, &mut phi, dt);
        }
        out
    }

    #[test]
    fn a_fast_servo_tracks_the_path_exactly() {
        // The loop with feed-forward starts on the command, so it stays on it.
        let g = servo_spine(10_000.0);
        for (t, phi, c) in follow(&g, 1.5) {
            for i in 0..2 {
                assert!((phi[i] - c[i]).abs() < 1e-6, "t = {t}: {phi:?} vs {c:?}");
            }
        }
        // And E is the path's point.
        let mut out = [JointCommand::default(); 2];
        let t = 1.2;
        let phi = g.command(t).unwrap();
        g.commands(t, &phi, &mut out);
        let e = g.drive.to_head(g.drive.point(t).0);
        assert!((out[0].angle - e[0]).abs() < 1e-9 && (out[1].angle - e[1]).abs() < 1e-9);
    }

    #[test]
    fn a_slow_servo_never_exceeds_its_speed_and_stays_inside_the_command() {
        // The path needs about 54 rpm at 4 Hz; a 30 rpm servo lags and falls short.
        let g = servo_spine(30.0);
        let run = follow(&g, 2.0);
        let (mut lo, mut hi, mut clo, mut chi) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for w in run.windows(2) {
            let (t, p, c) = w[0];
            for i in 0..2 {
                let rate = (w[1].1[i] - p[i]) / (w[1].0 - t);
                assert!(rate.abs() <= g.max_rate * (1.0 + 1e-9), "t = {t}: {rate}");
            }
            if t > 1.0 {
                (lo, hi) = (lo.min(p[0]), hi.max(p[0]));
                (clo, chi) = (clo.min(c[0]), chi.max(c[0]));
            }
        }
        assert!(
            lo > clo - 1e-9 && hi < chi + 1e-9,
            "{lo}..{hi} outside {clo}..{chi}"
        );
        assert!(
            hi - lo < 0.9 * (chi - clo),
            "swing {} of {}",
            hi - lo,
            chi - clo
        );
    }
}
