//! `caudal gait`: the CPG of eq. (3.1) on its own, as in Fig. 3.3 of the thesis (three joints,
//! 30°, 1.7 Hz, 90° lag, 0° bias by default): joint commands over time, the amplitudes and
//! phase lags it settles to, and with `--out` a CSV and a plot.

use crate::UserError;
use anyhow::Result;
use caudal_core::gait::sample;
use caudal_core::{Cpg, CpgParams};
use caudal_io::{Panel, Series, Table};
use serde_json::json;
use std::path::PathBuf;

/// Options of `caudal gait`.
#[derive(clap::Args)]
pub struct Args {
    /// Number of oscillators (joints).
    #[arg(long, default_value_t = 3)]
    joints: usize,
    /// Amplitude A, degrees.
    #[arg(long, default_value_t = 30.0)]
    amplitude_deg: f64,
    /// Frequency f, Hz.
    #[arg(long, default_value_t = 1.7)]
    frequency_hz: f64,
    /// Phase lag ξ between neighbours, degrees.
    #[arg(long, default_value_t = 90.0)]
    phase_lag_deg: f64,
    /// Bias B, degrees.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    bias_deg: f64,
    /// Coupling weight Cᵢⱼ, 1/s.
    #[arg(long, default_value_t = 10.0)]
    coupling_per_s: f64,
    /// Amplitude and bias filter gains λ₁ = λ₂, 1/s.
    #[arg(long, default_value_t = 10.0)]
    lambda_per_s: f64,
    /// Duration, s.
    #[arg(long, default_value_t = 3.0)]
    duration_s: f64,
    /// Start from these phases (degrees, comma-separated) instead of the locked pattern.
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    initial_phase_deg: Option<Vec<f64>>,
    /// Write cpg.csv and cpg.svg here.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

/// Run the command.
pub fn run(a: Args) -> Result<()> {
    let bad = |f: &str, v: f64, r: &str| -> anyhow::Error {
        UserError(format!("{f} = {v} is out of range: {r}")).into()
    };
    if !(1..=32).contains(&a.joints) {
        return Err(bad("--joints", a.joints as f64, "1 ≤ --joints ≤ 32"));
    }
    if !(a.frequency_hz > 0.0 && a.frequency_hz <= 50.0) {
        return Err(bad(
            "--frequency-hz",
            a.frequency_hz,
            "0 < --frequency-hz ≤ 50",
        ));
    }
    if !(a.duration_s > 0.0 && a.duration_s <= 1e4) {
        return Err(bad(
            "--duration-s",
            a.duration_s,
            "0 < --duration-s ≤ 10000",
        ));
    }
    if !(a.lambda_per_s > 0.0 && a.lambda_per_s.is_finite()) {
        return Err(bad("--lambda-per-s", a.lambda_per_s, "> 0"));
    }
    let mut cpg = Cpg::new(CpgParams {
        frequency: a.frequency_hz,
        amplitude: vec![a.amplitude_deg.to_radians(); a.joints],
        bias: vec![a.bias_deg.to_radians(); a.joints],
        phase_lag: a.phase_lag_deg.to_radians(),
        coupling: a.coupling_per_s,
        lambda_amplitude: a.lambda_per_s,
        lambda_bias: a.lambda_per_s,
    });
    if let Some(p) = &a.initial_phase_deg {
        if p.len() != a.joints {
            return Err(UserError(format!(
                "--initial-phase-deg has {} values; --joints is {}",
                p.len(),
                a.joints
            ))
            .into());
        }
        cpg = cpg.with_initial_phases(p.iter().map(|d| d.to_radians()).collect());
    }
    let dt = 1.0 / a.frequency_hz / 200.0;
    let samples = sample(&cpg, a.duration_s, dt);
    // Settled values over the last period.
    let per = 200usize.min(samples.len() - 1);
    let last = &samples[samples.len() - 1 - per..];
    let amp: Vec<f64> = (0..a.joints)
        .map(|j| {
            let (lo, hi) = last
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), s| {
                    (l.min(s.commands[j].angle), h.max(s.commands[j].angle))
                });
            (0.5 * (hi - lo)).to_degrees()
        })
        .collect();
    let end = &samples[samples.len() - 1].state;
    let lags: Vec<f64> = (0..a.joints.saturating_sub(1))
        .map(|j| {
            let d = (end[5 * j] - end[5 * (j + 1)]).rem_euclid(std::f64::consts::TAU);
            d.to_degrees()
        })
        .collect();
    let summary = json!({
        "joints": a.joints,
        "frequency_hz": a.frequency_hz,
        "amplitude_deg": amp,
        "phase_lag_deg": lags,
        "bias_deg": end.chunks(5).map(|c| c[3].to_degrees()).collect::<Vec<_>>(),
        "commanded": {"amplitude_deg": a.amplitude_deg, "phase_lag_deg": a.phase_lag_deg, "bias_deg": a.bias_deg},
    });
    if let Some(dir) = &a.out {
        crate::prepare_out(dir)?;
        let mut t = Table::new();
        t.push("t_s", samples.iter().map(|s| s.t).collect());
        for j in 0..a.joints {
            t.push(
                format!("theta{}_deg", j + 1),
                samples
                    .iter()
                    .map(|s| s.commands[j].angle.to_degrees())
                    .collect(),
            );
        }
        caudal_io::write_csv(&dir.join("cpg.csv"), &t)?;
        let x: Vec<f64> = samples.iter().map(|s| s.t).collect();
        let series = (0..a.joints)
            .map(|j| Series {
                label: format!("joint {}", j + 1),
                values: samples
                    .iter()
                    .map(|s| s.commands[j].angle.to_degrees())
                    .collect(),
            })
            .collect();
        caudal_io::plot_panels(
            &dir.join("cpg.svg"),
            &format!(
                "CPG output (eq. 3.1): A = {}°, f = {} Hz, ξ = {}°, B = {}°",
                a.amplitude_deg, a.frequency_hz, a.phase_lag_deg, a.bias_deg
            ),
            "time (s)",
            &x,
            &[Panel {
                y_label: "joint command (deg)".into(),
                series,
            }],
        )?;
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        println!("CPG, {} joints, f = {} Hz", a.joints, a.frequency_hz);
        for (j, v) in amp.iter().enumerate() {
            println!(
                "  joint {}: amplitude {:.2}° (commanded {})",
                j + 1,
                v,
                a.amplitude_deg
            );
        }
        for (j, v) in lags.iter().enumerate() {
            println!(
                "  lag joint {} → {}: {:.2}° (commanded {})",
                j + 1,
                j + 2,
                v,
                a.phase_lag_deg
            );
        }
        if let Some(dir) = &a.out {
            println!("outputs in {}/: cpg.csv, cpg.svg", dir.display());
        }
    }
    Ok(())
}
