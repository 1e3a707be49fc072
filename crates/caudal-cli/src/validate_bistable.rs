//! `caudal validate bistable-fish`: chapter 5 of the thesis (Table 5.2, Figs. 5.17–5.20, 5.23)
//! beside what caudal's dynamic model gives for `robots/bistable-fish-wide.toml`.

use crate::{classify, UserError};
use anyhow::Result;
use caudal_study::bistable_fish::{self, BistableValidation};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;
use std::path::Path;

/// Table 5.2 of the thesis (experiment): f (Hz), IND_V (%), IND_C (%).
const TABLE_5_2: [(f64, f64, f64); 7] = [
    (1.0, 25.0, -48.3),
    (1.5, 13.5, -23.3),
    (2.0, 17.8, 5.5),
    (2.5, 15.4, 8.3),
    (3.0, 16.7, 5.3),
    (3.5, 23.1, 6.3),
    (4.0, 18.5, 4.1),
];

/// The thesis's IND_V and IND_C at `f`, if Table 5.2 has that frequency.
fn table_5_2(f: f64) -> Option<(f64, f64)> {
    TABLE_5_2
        .iter()
        .find(|r| (r.0 - f).abs() < 1e-9)
        .map(|r| (r.1, r.2))
}

/// Run the command.
pub fn run(
    robots: &Path,
    quick: bool,
    as_json: bool,
    markdown: Option<&Path>,
    fin_fluid: Option<crate::validate::FinFluidArg>,
) -> Result<()> {
    let p = robots.join("bistable-fish-wide.toml");
    let mut fish = match caudal_robots::load_robot(&p)
        .map_err(|e| UserError(e.to_string()))?
        .into_kind::<caudal_robots::BistableFile>()
    {
        Ok(f) => f,
        Err(other) => {
            return Err(UserError(format!(
                "{}: '{}' is not a bistable-fish robot file (kind = \"bistable-fish\")",
                p.display(),
                other.name()
            ))
            .into())
        }
    };
    let vortex = match fin_fluid {
        Some(crate::validate::FinFluidArg::Vortex) => {
            fish.fin.fluid = caudal_robots::builder::FinFluid::Vortex;
            fish.fin.trailing_edge_coefficient = 0.0;
            true
        }
        Some(crate::validate::FinFluidArg::Strip) => {
            fish.fin.fluid = caudal_robots::builder::FinFluid::Strip;
            false
        }
        None => fish.fin.fluid == caudal_robots::builder::FinFluid::Vortex,
    };
    let bar = ProgressBar::new(28 + 12);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} cases, {elapsed} elapsed, eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let inc = || bar.inc(1);
    let v =
        bistable_fish::validate(&fish, if quick { 4.0 } else { 6.0 }, &inc).map_err(classify)?;
    bar.finish_and_clear();
    let md = markdown_of(&v, quick, vortex);
    if let Some(path) = markdown {
        let section = if vortex {
            "bistable-fish-vortex"
        } else {
            "bistable-fish"
        };
        crate::validate::write_section(path, section, &md, false)?;
    }
    if as_json {
        let pairs: Vec<_> = v
            .pairs
            .iter()
            .map(|p| {
                json!({"frequency_hz": p.frequency_hz, "speed_monostable_m_s": p.v_m,
                       "speed_bistable_m_s": p.v_b, "cot_monostable_j_per_m_kg": p.cot_m,
                       "cot_bistable_j_per_m_kg": p.cot_b, "thrust_monostable_n": p.t_m,
                       "thrust_bistable_n": p.t_b, "ind_v_pct": p.ind_v(), "ind_c_pct": p.ind_c(),
                       "ind_t_pct": p.ind_t(),
                       "thesis_ind_v_pct": table_5_2(p.frequency_hz).map(|t| t.0),
                       "thesis_ind_c_pct": table_5_2(p.frequency_hz).map(|t| t.1)})
            })
            .collect();
        let turns: Vec<_> = v
            .turns
            .iter()
            .map(|t| {
                json!({"gamma_m": t.gamma_m, "frequency_hz": t.frequency_hz,
                       "turning_rate_deg_s": t.rate_deg_s, "turning_radius_bl": t.radius_bl})
            })
            .collect();
        println!(
            "{}",
            serde_json::to_string_pretty(&json!({
                "fin_fluid": if vortex { "vortex" } else { "strip" },
                "modes": pairs, "avg_ind_t_pct": v.avg_ind_t(), "turning": turns,
                "thesis": {"max_speed_monostable_m_s": 0.65, "max_speed_bistable_m_s": 0.80,
                           "avg_ind_t_pct": 30.6, "speed_gain_pct": [10, 25],
                           "turning_rate_deg_s": 107, "turning_radius_bl": 0.31},
            }))?
        );
    } else {
        print!("{md}");
    }
    Ok(())
}

fn markdown_of(v: &BistableValidation, quick: bool, vortex: bool) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# Validation: the fish with tunable bistability (thesis chapter 5){}\n",
        if vortex {
            ", with the unsteady vortex fin"
        } else {
            ""
        }
    );
    if vortex {
        let _ = writeln!(
            s,
            "The caudal fin's loads come from the unsteady lumped-vortex model and its free wake \
             (`fin.fluid = \"vortex\"`, docs/assumptions.md, \"The vortex fin on the \
             multibody\") instead of Morison strips; everything else is as in the section \
             above.\n"
        );
    }
    let _ = writeln!(
        s,
        "Generated by `caudal validate bistable-fish{} --markdown docs/validation.md` from \
         `robots/bistable-fish-wide.toml` (Table 5.1 with the servo axes widened so the thesis's \
         trajectories are reachable; assumptions in docs/assumptions.md, \"Fish with tunable \
         bistability\"). Dynamic model: spine chain pinned at its end to the mechanism's path; \
         snap-through comes out of the dynamics. Bistable ΔL = 2 cm against monostable γ = 2 cm, \
         a = 60° (the pair Table 5.2 implies, A14); {} s per case{}. Nothing was calibrated for \
         this robot; head and hydrodynamic coefficients are chapter 4's. The servo power (and so \
         the CoT) depends on the assumed stiffness of the mechanism at E (docs/assumptions.md).\n",
        if vortex { " --fin-fluid vortex" } else { "" },
        if quick { 4 } else { 6 },
        if quick { " (--quick)" } else { "" }
    );
    let vm = v.pairs.iter().map(|p| p.v_m).fold(0.0, f64::max);
    let vb = v.pairs.iter().map(|p| p.v_b).fold(0.0, f64::max);
    let turn = v
        .turns
        .iter()
        .max_by(|a, b| a.rate_deg_s.total_cmp(&b.rate_deg_s));
    let rmin = v
        .turns
        .iter()
        .filter(|t| t.radius_bl.is_finite())
        .min_by(|a, b| a.radius_bl.total_cmp(&b.radius_bl));
    let _ = writeln!(s, "| quantity | thesis | caudal |");
    let _ = writeln!(s, "|---|---|---|");
    let _ = writeln!(s, "| maximum speed, monostable (m/s) | 0.65 | {vm:.3} |");
    let _ = writeln!(s, "| maximum speed, bistable (m/s) | 0.80 | {vb:.3} |");
    let (lo, hi) = v
        .pairs
        .iter()
        .map(|p| p.ind_v())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
    let _ = writeln!(
        s,
        "| speed gain of the bistable mode IND_V (eq. 5.29) | 10–25 % | {lo:+.0} … {hi:+.0} % |"
    );
    let _ = writeln!(
        s,
        "| mean thrust gain AVG_IND_T (eq. 5.32) | 30.6 % | {:+.1} % |",
        v.avg_ind_t()
    );
    if let (Some(t), Some(r)) = (turn, rmin) {
        let _ = writeln!(
            s,
            "| fastest turn (°/s) | 107 (γ = 12 cm, 4 Hz, A08) | {:.1} (γ = {:.0} cm, {} Hz) |",
            t.rate_deg_s,
            t.gamma_m * 100.0,
            t.frequency_hz
        );
        let _ = writeln!(
            s,
            "| smallest turning radius (BL) | 0.31 | {:.2} (γ = {:.0} cm, {} Hz) |",
            r.radius_bl,
            r.gamma_m * 100.0,
            r.frequency_hz
        );
    }
    let _ = writeln!(
        s,
        "\n## Both modes over frequency (Table 5.2, eqs. 5.29–5.31)\n"
    );
    let _ = writeln!(
        s,
        "| f (Hz) | V_M (m/s) | V_B (m/s) | IND_V | IND_V thesis | CoT_M | CoT_B (J/(m·kg)) | IND_C | IND_C thesis | T_M (N) | T_B (N) | IND_T |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    for p in &v.pairs {
        let (tv, tc) = match table_5_2(p.frequency_hz) {
            Some((a, b)) => (format!("{a:+.1} %"), format!("{b:+.1} %")),
            None => ("–".into(), "–".into()),
        };
        let _ = writeln!(
            s,
            "| {} | {:.3} | {:.3} | {:+.0} % | {tv} | {:.2} | {:.2} | {:+.0} % | {tc} | {:.2} | {:.2} | {:+.0} % |",
            p.frequency_hz,
            p.v_m,
            p.v_b,
            p.ind_v(),
            p.cot_m,
            p.cot_b,
            p.ind_c(),
            p.t_m,
            p.t_b,
            p.ind_t()
        );
    }
    let _ = writeln!(
        s,
        "\nTurning used one-sided monostable arcs (bias 25°, amplitude 25°, γ = 2, 7, 12 cm); Fig. \
         5.22's trajectories are only drawn (assumption in studies/bistable-fish-turning.toml).\n"
    );
    if vortex {
        let _ = writeln!(
            s,
            "Why the modes still rank differently from the thesis (docs/studies.md, \"The \
             unsteady vortex fin\"): in potential flow the snap no longer pulls backwards, but \
             the smooth monostable arc gains more from the fin's circulatory thrust than the \
             snapping stroke does, so the gap widens.\n"
        );
    } else {
        let _ = writeln!(
            s,
            "Why the modes rank differently from the thesis (docs/studies.md, \"Bistable fish\"): \
             the model's thrust is the fin's quasi-steady drag \
             (studies/bistable-fish-thrust-sources.toml), in which the snap pulls backwards, and \
             speed-limited servos hurt the bistable mode first (studies/bistable-fish-servo.toml), \
             so neither the fluid model nor a servo limit turns the snap into the thesis's gain; \
             `--fin-fluid vortex` gives the unsteady fin's figures.\n"
        );
    }
    s
}
