//! `caudal stiffness`: the leaf-spring tail's stiffness against its free length (Fig. 4.5):
//! K_T of eq. (4.6) at the caudal fin's mass centre and the PRBM spring K_s of eq. (4.16),
//! for the strip of Table 4.1 by default.

use crate::UserError;
use anyhow::Result;
use caudal_core::beam::Strip;
use caudal_io::XySeries;
use serde_json::json;
use std::path::PathBuf;

/// Options of `caudal stiffness`.
#[derive(clap::Args)]
pub struct Args {
    /// Young's modulus of the strip, Pa (Table 4.1: spring steel).
    #[arg(long, default_value_t = 200e9)]
    youngs_modulus_pa: f64,
    /// Strip width, m (Table 4.1).
    #[arg(long, default_value_t = 0.030)]
    width_m: f64,
    /// Strip thickness, m (Table 4.1).
    #[arg(long, default_value_t = 0.3e-3)]
    thickness_m: f64,
    /// Lever d_c from the free end to the caudal fin's mass centre, m (not given in the thesis;
    /// 0.080 m reproduces its 28.1 and 396.6 N/m, see docs/assumptions.md).
    #[arg(long, default_value_t = 0.080)]
    lever_m: f64,
    /// Shortest free length, mm.
    #[arg(long, default_value_t = 5.0)]
    ls_min_mm: f64,
    /// Longest free length, mm.
    #[arg(long, default_value_t = 45.0)]
    ls_max_mm: f64,
    /// Step, mm.
    #[arg(long, default_value_t = 1.0)]
    step_mm: f64,
    /// Write the plot (SVG or PNG) here.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print a JSON list of rows.
    #[arg(long)]
    json: bool,
}

/// Run the command.
pub fn run(a: Args) -> Result<()> {
    for (name, v) in [
        ("--youngs-modulus-pa", a.youngs_modulus_pa),
        ("--width-m", a.width_m),
        ("--thickness-m", a.thickness_m),
        ("--lever-m", a.lever_m),
        ("--ls-min-mm", a.ls_min_mm),
        ("--step-mm", a.step_mm),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(UserError(format!("{name} = {v} is out of range: {name} > 0")).into());
        }
    }
    if !(a.ls_max_mm >= a.ls_min_mm && (a.ls_max_mm - a.ls_min_mm) / a.step_mm <= 1e5) {
        return Err(UserError(format!(
            "--ls-max-mm = {} is out of range: --ls-min-mm ≤ --ls-max-mm, at most 100000 steps",
            a.ls_max_mm
        ))
        .into());
    }
    let s = Strip {
        youngs_modulus: a.youngs_modulus_pa,
        width: a.width_m,
        thickness: a.thickness_m,
    };
    let n = ((a.ls_max_mm - a.ls_min_mm) / a.step_mm + 1e-9).floor() as usize + 1;
    let ls_mm: Vec<f64> = (0..n).map(|k| a.ls_min_mm + k as f64 * a.step_mm).collect();
    let kt: Vec<f64> = ls_mm
        .iter()
        .map(|l| s.tail_stiffness(l * 1e-3, a.lever_m))
        .collect();
    let ks: Vec<f64> = ls_mm.iter().map(|l| s.prbm_spring(l * 1e-3)).collect();
    let kp: Vec<f64> = ls_mm
        .iter()
        .map(|l| s.prbm_tail_stiffness(l * 1e-3, a.lever_m))
        .collect();
    if let Some(p) = &a.out {
        caudal_io::plot_xy(
            p,
            "Tail stiffness against free length (eq. 4.6, Fig. 4.5)",
            "free length L_s (mm)",
            "stiffness at the fin (N/m)",
            &[
                XySeries::new("K_T, cantilever (4.6)", ls_mm.clone(), kt.clone()),
                XySeries::new("PRBM K_s/(L_s/2 + d_c)² (4.16)", ls_mm.clone(), kp.clone()),
            ],
        )?;
    }
    if a.json {
        let rows: Vec<_> = (0..n)
            .map(|i| {
                json!({"ls_mm": ls_mm[i], "k_t_n_per_m": kt[i], "k_s_n_m_per_rad": ks[i],
                       "prbm_k_t_n_per_m": kp[i]})
            })
            .collect();
        println!("{}", serde_json::to_string_pretty(&rows)?);
    } else {
        println!(
            "strip E = {} GPa, {} × {} mm (EI = {:.4e} N·m²), lever d_c = {} m",
            a.youngs_modulus_pa / 1e9,
            a.width_m * 1e3,
            a.thickness_m * 1e3,
            s.rigidity(),
            a.lever_m
        );
        println!("  L_s (mm)   K_T (N/m)   K_s (N·m/rad)   PRBM K_T (N/m)");
        for i in 0..n {
            println!(
                "  {:8.2} {:11.2} {:15.4} {:16.2}",
                ls_mm[i], kt[i], ks[i], kp[i]
            );
        }
        if let Some(p) = &a.out {
            println!("plot: {}", p.display());
        }
    }
    Ok(())
}
