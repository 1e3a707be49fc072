//! Validation of the bistable fish against chapter 5 of the thesis: the speed maxima of both
//! modes (0.65 m/s monostable, 0.80 m/s bistable), the indicators IND_V, IND_C, IND_T of eqs.
//! (5.29)–(5.31) and the mean thrust gain AVG_IND_T of eq. (5.32) (Table 5.2: bistable
//! ΔL = 2 cm against monostable γ = 2 cm, α_c = 60°, A14), and turning (107°/s, 0.31 BL). The
//! thesis values are the reference; nothing computed here is taken from them.

use crate::case::{run_robot, Case, StudyError};
use caudal_core::Summary;
use caudal_robots::{BistableFile, GaitKind, Robot};
use rayon::prelude::*;

/// Frequencies of eq. (5.32), Hz.
pub const FREQUENCIES_HZ: [f64; 7] = [1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0];

/// Both modes at one frequency.
#[derive(Clone, Copy, Debug)]
pub struct ModePair {
    /// Frequency, Hz.
    pub frequency_hz: f64,
    /// Monostable speed, m/s.
    pub v_m: f64,
    /// Bistable speed, m/s.
    pub v_b: f64,
    /// Monostable CoT = P/(m V), J/(m·kg).
    pub cot_m: f64,
    /// Bistable CoT, J/(m·kg).
    pub cot_b: f64,
    /// Monostable mean thrust on the rig, N.
    pub t_m: f64,
    /// Bistable mean thrust, N.
    pub t_b: f64,
}

impl ModePair {
    /// IND_V of eq. (5.29), %.
    pub fn ind_v(&self) -> f64 {
        100.0 * (self.v_b - self.v_m) / self.v_m
    }
    /// IND_C of eq. (5.30), %.
    pub fn ind_c(&self) -> f64 {
        100.0 * (self.cot_m - self.cot_b) / self.cot_m
    }
    /// IND_T of eq. (5.31), %.
    pub fn ind_t(&self) -> f64 {
        100.0 * (self.t_b - self.t_m) / self.t_m
    }
}

/// One turning case.
#[derive(Clone, Copy, Debug)]
pub struct Turn {
    /// Arc offset γ, m.
    pub gamma_m: f64,
    /// Frequency, Hz.
    pub frequency_hz: f64,
    /// Turning rate, °/s.
    pub rate_deg_s: f64,
    /// Turning radius, BL.
    pub radius_bl: f64,
}

/// The comparison.
#[derive(Clone, Debug)]
pub struct BistableValidation {
    /// Both modes per frequency.
    pub pairs: Vec<ModePair>,
    /// Turning cases.
    pub turns: Vec<Turn>,
}

impl BistableValidation {
    /// AVG_IND_T of eq. (5.32), %.
    pub fn avg_ind_t(&self) -> f64 {
        self.pairs.iter().map(ModePair::ind_t).sum::<f64>() / self.pairs.len() as f64
    }
}

fn run(
    fish: &BistableFile,
    kind: GaitKind,
    f: f64,
    gamma: f64,
    amplitude_deg: f64,
    bias_deg: f64,
    thrust: bool,
    duration: f64,
) -> Result<(Summary, f64), StudyError> {
    let mut g = fish.gait.clone();
    g.kind = kind;
    g.frequency_hz = f;
    g.gamma_m = gamma;
    g.delta_l_m = 0.02;
    g.amplitude_deg = amplitude_deg;
    g.bias_deg = bias_deg;
    let mut c = Case::with_gait(g);
    c.thrust_test = thrust;
    c.duration_s = Some(duration);
    let out = run_robot(&Robot::new(fish.clone()), &c)?;
    Ok((out.summary, out.body_length))
}

/// Run both modes (free and on the rig) at every frequency and the turning cases.
pub fn validate(
    fish: &BistableFile,
    duration: f64,
    progress: &(dyn Fn() + Sync),
) -> Result<BistableValidation, StudyError> {
    let mut jobs = Vec::new();
    for f in FREQUENCIES_HZ {
        for kind in [GaitKind::Monostable, GaitKind::Bistable] {
            for thrust in [false, true] {
                jobs.push((f, kind, thrust));
            }
        }
    }
    let res: Vec<Summary> = jobs
        .par_iter()
        .map(|&(f, kind, thrust)| {
            let r = run(fish, kind, f, 0.02, 60.0, 0.0, thrust, duration).map(|x| x.0);
            progress();
            r
        })
        .collect::<Result<_, _>>()?;
    let pairs = FREQUENCIES_HZ
        .iter()
        .enumerate()
        .map(|(i, &f)| {
            let (m, mt, b, bt) = (
                &res[4 * i],
                &res[4 * i + 1],
                &res[4 * i + 2],
                &res[4 * i + 3],
            );
            ModePair {
                frequency_hz: f,
                v_m: m.speed,
                v_b: b.speed,
                cot_m: m.cot_specific.unwrap_or(f64::NAN),
                cot_b: b.cot_specific.unwrap_or(f64::NAN),
                t_m: mt.thrust.unwrap_or(f64::NAN),
                t_b: bt.thrust.unwrap_or(f64::NAN),
            }
        })
        .collect();
    let mut tj = Vec::new();
    for gamma in [0.02, 0.07, 0.12] {
        for f in [1.0, 2.0, 3.0, 4.0] {
            tj.push((gamma, f));
        }
    }
    let turns = tj
        .par_iter()
        .map(|&(gamma, f)| {
            let r = run(
                fish,
                GaitKind::Monostable,
                f,
                gamma,
                25.0,
                25.0,
                false,
                duration + 2.0,
            )
            .map(|(s, bl)| Turn {
                gamma_m: gamma,
                frequency_hz: f,
                rate_deg_s: s.yaw_rate.to_degrees().abs(),
                radius_bl: s.turning_radius.map_or(f64::NAN, |r| r / bl),
            });
            progress();
            r
        })
        .collect::<Result<_, _>>()?;
    Ok(BistableValidation { pairs, turns })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn indicators_follow_eqs_5_29_to_5_31() {
        // Reference check AC15: V_B = 0.80, V_M = 0.65 m/s give IND_V = 23.1 %.
        let p = ModePair {
            frequency_hz: 3.5,
            v_m: 0.65,
            v_b: 0.80,
            cot_m: 10.0,
            cot_b: 8.0,
            t_m: 2.0,
            t_b: 3.0,
        };
        assert!((p.ind_v() - 23.077).abs() < 1e-3);
        assert!((p.ind_c() - 20.0).abs() < 1e-12);
        assert!((p.ind_t() - 50.0).abs() < 1e-12);
    }
}
