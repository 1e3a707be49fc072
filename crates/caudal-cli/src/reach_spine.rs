//! `caudal reach` for the bistable fish (Fig. 5.14): the largest monostable amplitude a of
//! eq. (5.6) for each arc offset γ, and for each precompression ΔL whether the bistable path
//! (the chord swinging 5 % past the buckled spine's snap angle, 1.032 · 2√(ΔL/L_s)) stays inside the
//! five-bar's workspace (θ₁ < 77°, θ₂ > −77°, eq. 5.4).

use anyhow::Result;
use caudal_core::gait::{SpineDrive, SpineMode};
use caudal_io::XySeries;
use caudal_robots::BistableFile;
use serde_json::json;
use std::path::Path;

/// Largest amplitude and the first unreachable angle with its reason.
type Reach = (f64, Option<(f64, String)>);

/// Largest amplitude (deg, on a `step` grid up to `max`) with the whole path about `bias`
/// reachable, and the reason at the first angle beyond it.
fn max_amplitude(f: &BistableFile, mode: SpineMode, bias: f64, step: f64, max: f64) -> Reach {
    let mech = f.five_bar();
    let d = SpineDrive {
        origin: [0.0, 0.0],
        d1: f.mechanism.pivot_offset_m,
        length: f.spine.length_m,
        mode,
        amplitude: 0.0,
        bias: 0.0,
        frequency: 1.0,
        ramp: 0.0,
    };
    let reach = |ang_deg: f64| {
        let dd = SpineDrive {
            bias: ang_deg.to_radians(),
            ..d
        };
        mech.inverse(dd.point(0.0).0)
    };
    let n = (max / step).round() as usize;
    let mut best = 0.0;
    for k in 0..=n {
        let a = k as f64 * step;
        for ang in [bias + a, bias - a] {
            if let Err(e) = reach(ang) {
                return (best, Some((ang, e.to_string())));
            }
        }
        best = a;
    }
    (best, None)
}

/// Run the bistable-fish reach scan.
pub fn run(
    f: &BistableFile,
    bias_deg: f64,
    step_deg: f64,
    max_deg: f64,
    out: Option<&Path>,
    as_json: bool,
) -> Result<()> {
    let ls = f.spine.length_m;
    let gammas: Vec<f64> = (0..=12)
        .map(|k| k as f64 * 0.01)
        .filter(|g| *g < ls)
        .collect();
    let mono: Vec<(f64, Reach)> = gammas
        .iter()
        .map(|&g| {
            let (a, lim) = max_amplitude(
                f,
                SpineMode::Monostable { gamma: g },
                bias_deg,
                step_deg,
                max_deg,
            );
            (g, (a, lim))
        })
        .collect();
    let dls: Vec<f64> = (1..=6).map(|k| k as f64 * 0.005).collect();
    let bi: Vec<(f64, f64, Reach)> = dls
        .iter()
        .map(|&dl| {
            let need = 1.05 * f.snap_angle(dl).unwrap_or(f64::NAN).to_degrees();
            let (a, lim) = max_amplitude(
                f,
                SpineMode::Bistable { delta_l: dl },
                bias_deg,
                step_deg,
                max_deg,
            );
            (dl, need, (a, lim))
        })
        .collect();
    if as_json {
        let v = json!({
            "robot": f.name,
            "bias_deg": bias_deg,
            "monostable": mono.iter().map(|(g, (a, lim))| json!({
                "gamma_m": g, "max_amplitude_deg": a,
                "limit_angle_deg": lim.as_ref().map(|l| l.0), "limit": lim.as_ref().map(|l| l.1.clone()),
            })).collect::<Vec<_>>(),
            "bistable": bi.iter().map(|(dl, need, (a, lim))| json!({
                "delta_l_m": dl, "required_swing_deg": need, "max_swing_deg": a,
                "reachable": a >= need, "limit": lim.as_ref().map(|l| l.1.clone()),
            })).collect::<Vec<_>>(),
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!(
            "{}: crossed five-bar L1 = {} mm, L2 = {} mm, servo axes (0, ∓{}) mm, θ1 < {}°, θ2 > {}°; spine L_s = {} mm from d1 = {} mm",
            f.name,
            f.mechanism.crank_m * 1e3,
            f.mechanism.coupler_m * 1e3,
            f.mechanism.servo_half_spacing_m * 1e3,
            f.mechanism.phi1_max_deg.unwrap_or(f64::INFINITY),
            f.mechanism.phi2_min_deg.unwrap_or(f64::NEG_INFINITY),
            ls * 1e3,
            f.mechanism.pivot_offset_m * 1e3
        );
        println!("monostable arc (eq. 5.5, r = L_s − γ): largest amplitude a about {bias_deg}°");
        println!("  γ (cm)  max a (°)  first unreachable");
        for (g, (a, lim)) in &mono {
            println!(
                "  {:>6.1}  {:>9.1}  {}",
                g * 100.0,
                a,
                lim.as_ref()
                    .map_or("—".into(), |l| format!("{:.1}°: {}", l.0, l.1))
            );
        }
        println!("bistable path (chord ± 1.05 × snap angle): reachable?");
        println!("  ΔL (cm)  needed (°)  max swing (°)  reachable");
        for (dl, need, (a, _)) in &bi {
            println!(
                "  {:>7.1}  {:>10.1}  {:>13.1}  {}",
                dl * 100.0,
                need,
                a,
                if a >= need { "yes" } else { "no" }
            );
        }
    }
    if let Some(dir) = out {
        crate::prepare_out(dir)?;
        // One cycle of each reachable path with the servo angles of eq. (5.4): monostable
        // arcs at the smaller of 60° and their largest amplitude, bistable paths 5 % past the
        // snap angle.
        let mech = f.five_bar();
        let mut cols: [Vec<f64>; 9] = Default::default();
        let mut add_path = |mode: SpineMode, amp: f64| {
            let (bistable, gamma, dl) = match mode {
                SpineMode::Monostable { gamma } => (0.0, gamma, 0.0),
                SpineMode::Bistable { delta_l } => (1.0, 0.0, delta_l),
            };
            let d = SpineDrive {
                origin: [0.0, 0.0],
                d1: f.mechanism.pivot_offset_m,
                length: ls,
                mode,
                amplitude: amp.to_radians(),
                bias: bias_deg.to_radians(),
                frequency: 1.0,
                ramp: 0.0,
            };
            for k in 0..=100 {
                let t = k as f64 / 100.0;
                let (e, _) = d.point(t);
                let (t1, t2) = mech.inverse(e).map_or((f64::NAN, f64::NAN), |(a, b)| {
                    (a.to_degrees(), b.to_degrees())
                });
                for (c, v) in cols
                    .iter_mut()
                    .zip([bistable, gamma, dl, amp, t, e[0], e[1], t1, t2])
                {
                    c.push(v);
                }
            }
        };
        for (g, (a, _)) in &mono {
            add_path(SpineMode::Monostable { gamma: *g }, a.min(60.0));
        }
        for (dl, need, (a, _)) in &bi {
            if a >= need {
                add_path(SpineMode::Bistable { delta_l: *dl }, *need);
            }
        }
        let [bi_col, gamma, dl, amp, t, ex, ey, t1, t2] = cols;
        let table = caudal_io::Table::new()
            .with("bistable", bi_col)
            .with("gamma_m", gamma)
            .with("delta_l_m", dl)
            .with("amplitude_deg", amp)
            .with("t_over_period", t)
            .with("e_x_m", ex)
            .with("e_y_m", ey)
            .with("theta1_deg", t1)
            .with("theta2_deg", t2);
        caudal_io::write_csv(&dir.join("paths.csv"), &table)?;
        for ext in ["svg", "png"] {
            caudal_io::plot_xy(
                &dir.join(format!("reach_monostable.{ext}")),
                &format!("{}: largest monostable amplitude (Fig. 5.14)", f.name),
                "arc offset gamma (cm)",
                "max amplitude a (deg)",
                &[XySeries::new(
                    "max a",
                    mono.iter().map(|m| m.0 * 100.0).collect(),
                    mono.iter().map(|m| m.1 .0).collect(),
                )],
            )?;
            caudal_io::plot_xy(
                &dir.join(format!("reach_bistable.{ext}")),
                &format!(
                    "{}: bistable chord swing, needed and reachable (Fig. 5.14)",
                    f.name
                ),
                "precompression dL (cm)",
                "chord swing (deg)",
                &[
                    XySeries::new(
                        "needed",
                        bi.iter().map(|b| b.0 * 100.0).collect(),
                        bi.iter().map(|b| b.1).collect(),
                    ),
                    XySeries::new(
                        "reachable",
                        bi.iter().map(|b| b.0 * 100.0).collect(),
                        bi.iter().map(|b| b.2 .0).collect(),
                    ),
                ],
            )?;
        }
    }
    Ok(())
}
