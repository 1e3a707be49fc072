//! `caudal validate stiffness-fish`: chapter 4 of the thesis (Figs. 4.10, 4.11, 4.14, 4.18,
//! 4.19, 4.21) beside what caudal computes for `robots/stiffness-fish.toml`.

use crate::{classify, UserError};
use anyhow::Result;
use caudal_robots::FishFile;
use caudal_study::stiffness_fish::{self, Calibration, FishValidation, Settings};
use caudal_study::PowerModel;
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;
use std::path::Path;

/// Extra results (online modulation), filled in by [`online`].
struct Online {
    rows: Vec<(String, f64, f64, f64)>,
    power: PowerModel,
    fastest: String,
    cheapest: String,
    rule: Vec<(f64, f64)>,
}

fn online(s: &caudal_study::modulation::LoadedModulation) -> Result<Online> {
    let r = caudal_study::modulation::run_study(s, &|_, _| {}).map_err(classify)?;
    Ok(Online {
        power: s.spec.rule_power,
        rows: r
            .cases
            .iter()
            .map(|c| {
                (
                    c.name.clone(),
                    c.result.total_time_s,
                    c.result.energy_j,
                    c.result.electrical_energy_j,
                )
            })
            .collect(),
        fastest: r.fastest().map_or(String::new(), |c| c.name.clone()),
        cheapest: r.cheapest().map_or(String::new(), |c| c.name.clone()),
        rule: r
            .rules
            .iter()
            .map(|x| (x.frequency_hz, x.l_ss_m * 1e3))
            .collect(),
    })
}

/// Options of `caudal validate stiffness-fish`.
pub struct FishArgs<'a> {
    /// L_s every 5 mm instead of 1 mm.
    pub quick: bool,
    /// JSON instead of tables.
    pub json: bool,
    /// Markdown file to write the section into.
    pub markdown: Option<&'a Path>,
    /// Beat cycles per case.
    pub cycles: f64,
    /// Compare the calibration readings instead of validating the file as it is.
    pub calibrate: bool,
}

/// Speed tolerance of the calibration's bisection, m/s.
pub const CALIBRATION_TOLERANCE_M_S: f64 = 1e-4;

fn load_fish(p: &Path) -> Result<caudal_robots::FishFile> {
    match caudal_robots::load_robot(p)
        .map_err(|e| UserError(e.to_string()))?
        .into_kind::<caudal_robots::FishFile>()
    {
        Ok(f) => Ok(f),
        Err(other) => Err(UserError(format!(
            "{}: '{}' is not a stiffness-fish robot file (kind = \"stiffness-fish\")",
            p.display(),
            other.name()
        ))
        .into()),
    }
}

fn progress_bar(n: u64) -> ProgressBar {
    let bar = ProgressBar::new(n);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} cases, {elapsed} elapsed, eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar
}

/// Run the command.
pub fn run(robots: &Path, o: &FishArgs<'_>) -> Result<()> {
    let p = robots.join("stiffness-fish.toml");
    let fish = load_fish(&p)?;
    if !(o.cycles.is_finite() && (2.0..=caudal_study::case::MAX_CYCLES).contains(&o.cycles)) {
        return Err(UserError(format!(
            "--cycles {}: 2 to {} beat cycles",
            o.cycles,
            caudal_study::case::MAX_CYCLES
        ))
        .into());
    }
    let step = if o.quick { 5.0 } else { 1.0 };
    let study = robots
        .parent()
        .unwrap_or(Path::new("."))
        .join("studies/stiffness-fish-online.toml");
    // The power of the rule's CoT: the bundled online study's (`rule_power`).
    let loaded = if study.exists() {
        Some(caudal_study::modulation::ModulationStudy::load(&study).map_err(classify)?)
    } else {
        None
    };
    let rule_power = loaded
        .as_ref()
        .map_or(PowerModel::Mechanical, |l| l.spec.rule_power);
    let settings = Settings {
        ls_step_mm: step,
        cycles: o.cycles,
        rule_power,
    };
    let n_ls = stiffness_fish::ls_grid_mm(&fish, step).len() as u64;
    if o.calibrate {
        return calibrate(&fish, settings, n_ls, o);
    }
    let bar = progress_bar(2 * 7 * n_ls);
    let inc = || bar.inc(1);
    let v = stiffness_fish::validate(&fish, settings, &inc).map_err(classify)?;
    bar.finish_and_clear();
    let on = match (&loaded, o.quick) {
        (Some(l), false) => Some(online(l)?),
        _ => None,
    };
    let md = markdown_of(&v, on.as_ref(), step);
    if let Some(path) = o.markdown {
        crate::validate::write_section(path, "stiffness-fish", &md, false)?;
    }
    if o.json {
        let checks: Vec<_> = v
            .checks
            .iter()
            .map(|c| {
                json!({"quantity": c.quantity, "thesis": c.thesis, "caudal": c.caudal,
                       "relative_error": c.relative})
            })
            .collect();
        let rule: Vec<_> = v
            .rule
            .iter()
            .flat_map(|(a, rows)| {
                rows.iter().map(move |(f, l, s, c)| {
                    json!({"amplitude_deg": a, "frequency_hz": f, "l_ss_mm": l,
                           "speed_m_s": s, "cot_j_per_m_kg": c})
                })
            })
            .collect();
        let fig = v
            .fig_4_10
            .iter()
            .map(|(f, s30, s40)| json!({"frequency_hz": f, "speed_a30_m_s": s30, "speed_a40_m_s": s40}))
            .collect::<Vec<_>>();
        let grid = v
            .grid
            .iter()
            .map(|p| {
                json!({"amplitude_deg": p.amplitude_deg, "frequency_hz": p.frequency_hz,
                       "ls_mm": p.ls_mm, "speed_m_s": p.speed, "power_w": p.power,
                       "electrical_power_w": p.power_electrical, "cot_j_per_m_kg": p.cot,
                       "cot_electrical_j_per_m_kg": p.cot_electrical})
            })
            .collect::<Vec<_>>();
        let online = on.as_ref().map(|o| {
            json!({
                "cases": o.rows.iter().map(|(n, t, e, ee)| json!({"case": n, "time_s": t, "energy_j": e, "electrical_energy_j": ee})).collect::<Vec<_>>(),
                "fastest": o.fastest, "cheapest": o.cheapest,
                "thesis": {"fastest": "online", "cheapest": "online", "online_time_s": 10.9, "online_energy_j": 69.1},
            })
        });
        println!(
            "{}",
            serde_json::to_string_pretty(&json!({
                "checks": checks, "l_ss": rule, "fig_4_10": fig, "online_modulation": online,
                "ls_step_mm": step, "cycles": o.cycles, "rule_power": format!("{rule_power:?}"),
                "head_area_x_m2": v.head_area_x_m2, "grid": grid,
            }))?
        );
    } else {
        print!("{md}");
    }
    Ok(())
}

/// `--calibrate`: every reading of [`stiffness_fish::READINGS`] calibrated and scored.
fn calibrate(fish: &FishFile, settings: Settings, n_ls: u64, o: &FishArgs<'_>) -> Result<()> {
    let readings = stiffness_fish::READINGS;
    let bar = progress_bar(readings.len() as u64 * 2 * 7 * n_ls);
    let inc = || bar.inc(1);
    let mut rows = Vec::new();
    for r in &readings {
        let c = stiffness_fish::calibrate_head_area(
            fish,
            r,
            settings.cycles,
            CALIBRATION_TOLERANCE_M_S,
        )
        .map_err(classify)?;
        let mut f = fish.clone();
        f.head.area_x_m2 = c.area_x_m2;
        let v = stiffness_fish::validate(&f, settings, &inc).map_err(classify)?;
        let fixed = (r.frequency_hz == 2.0 && r.ls_mm == 25.0).then_some(r.amplitude_deg);
        rows.push((c, stiffness_fish::score(&v, fixed)));
    }
    bar.finish_and_clear();
    let md = calibration_markdown(&rows, settings);
    if let Some(path) = o.markdown {
        crate::validate::write_section(path, "stiffness-fish-calibration", &md, false)?;
    }
    if o.json {
        let out: Vec<_> = rows
            .iter()
            .map(|(c, s)| {
                json!({"reading": c.reading.name, "area_x_m2": c.area_x_m2,
                       "speed_m_s": c.speed_m_s, "target_m_s": c.reading.speed_m_s,
                       "iterations": c.iterations,
                       "speed_errors": s.speed_errors.iter().map(|(n, e)| json!({"reference": n, "relative_error": e})).collect::<Vec<_>>(),
                       "ls_errors_mm": s.ls_errors_mm, "soft_errors_hz": s.soft_errors_hz,
                       "rms": s.rms})
            })
            .collect();
        println!(
            "{}",
            serde_json::to_string_pretty(
                &json!({"readings": out, "cycles": settings.cycles, "ls_step_mm": settings.ls_step_mm})
            )?
        );
    } else {
        print!("{md}");
    }
    Ok(())
}

fn calibration_markdown(rows: &[(Calibration, stiffness_fish::Score)], st: Settings) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Generated by `caudal validate stiffness-fish --calibrate{} --markdown docs/assumptions.md`: \
         for each reading the head's axial drag area is solved by bisection on the speed at the \
         reading's point (to {CALIBRATION_TOLERANCE_M_S} m/s), then the whole grid runs (L_s every {} mm, \
         {} beat cycles per case, rule L_ss(f) on the {} CoT) and is scored against every \
         speed reference of chapter 4. Speed errors are relative; RMS over the five speed \
         errors. Fig. 4.10 is scored at the reading's amplitude, or at the closer of 30° and 40° \
         when the reading does not fix it.\n",
        if st.ls_step_mm == 1.0 { "" } else { " --quick" },
        st.ls_step_mm,
        st.cycles,
        power_name(st.rule_power)
    );
    let _ = writeln!(
        s,
        "| reading | head area_x (m²) | Fig. 4.10 | 4.11 max 30° | 4.19 max 30° | 4.11 max 40° | 4.19 max 40° | L_s of max (mm, 30°/40°) | softest fastest up to (Hz, 30°/40°) | RMS |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|");
    for (c, sc) in rows {
        let e = |k: usize| {
            sc.speed_errors
                .get(k)
                .map_or("—".into(), |(_, e)| format!("{:+.0} %", 100.0 * e))
        };
        let fig10 = sc.speed_errors.first().map_or("—".into(), |(n, e)| {
            format!("{:+.0} % {}", 100.0 * e, n.trim_start_matches("Fig. 4.10 "))
        });
        let ls = sc
            .ls_errors_mm
            .iter()
            .map(|(_, d)| format!("{d:+.0}"))
            .collect::<Vec<_>>()
            .join(" / ");
        let soft = sc
            .soft_errors_hz
            .iter()
            .map(|(_, d)| format!("{d:+.1}"))
            .collect::<Vec<_>>()
            .join(" / ");
        let _ = writeln!(
            s,
            "| {} ({}: {} m/s) | {:.5} | {fig10} | {} | {} | {} | {} | {ls} | {soft} | {:.0} % |",
            c.reading.name,
            c.reading.source,
            c.reading.speed_m_s,
            c.area_x_m2,
            e(1),
            e(2),
            e(3),
            e(4),
            100.0 * sc.rms
        );
    }
    s
}

fn power_name(p: PowerModel) -> &'static str {
    match p {
        PowerModel::Mechanical => "mechanical (eq. 4.46)",
        PowerModel::Electrical => "electrical (servo DC model)",
    }
}

fn markdown_of(v: &FishValidation, on: Option<&Online>, step: f64) -> String {
    use std::fmt::Write;
    let st = v.settings;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# Validation: the fish with online stiffness modulation (thesis chapter 4)\n"
    );
    let _ = writeln!(
        s,
        "Generated by `caudal validate stiffness-fish --markdown docs/validation.md` from \
         `robots/stiffness-fish.toml` (Tables 4.1, 4.2; assumptions in docs/assumptions.md, \
         section \"Fish with online stiffness modulation\"). Grid: f = 1–4 Hz every 0.5 Hz, L_s = 5–45 mm every {step} mm, \
         A = 30° and 40°, {} beat cycles per case from rest, ideal θ₁ = A sin 2πft (eq. 4.9). One value was \
         calibrated: the head's axial drag area ({:.5} m²; the thesis gives the coefficient, not \
         the area), solved by `caudal validate stiffness-fish --calibrate` for the reading that \
         fits chapter 4 best (docs/assumptions.md: Fig. 4.11(b)'s maximum, 0.74 m/s at 4 Hz, \
         L_s = 12 mm, A = 40°); everything else, Fig. 4.10 included, is a prediction. CoT = P/(m V) (eq. 4.35) \
         with P the servo power of eq. (4.46) from the mechanism statics (options in the robot \
         file's `[power]`), or the servos' electrical power where said. The regulation rule \
         L_ss(f) and Fig. 4.19 use the {} CoT, as studies/stiffness-fish-online.toml does \
         (`rule_power`). Target: within 15 %.\n",
        st.cycles,
        v.head_area_x_m2,
        power_name(st.rule_power)
    );
    let _ = writeln!(s, "| quantity | thesis | caudal | difference |");
    let _ = writeln!(s, "|---|---|---|---|");
    for c in &v.checks {
        let d = c
            .relative
            .map_or("—".into(), |r| format!("{:+.0} %", 100.0 * r));
        let _ = writeln!(s, "| {} | {} | {} | {d} |", c.quantity, c.thesis, c.caudal);
    }
    let _ = writeln!(
        s,
        "\n## Fig. 4.10(b): speed at L_s = 25 mm over frequency\n\nThe thesis prints only the 2-Hz value (≈ 0.32 m/s) and that simulation and experiment differ by at most 0.05 m/s.\n"
    );
    let _ = writeln!(s, "| f (Hz) | speed at 30° (m/s) | speed at 40° (m/s) |");
    let _ = writeln!(s, "|---|---|---|");
    for (f, a, b) in &v.fig_4_10 {
        let _ = writeln!(s, "| {f} | {a:.3} | {b:.3} |");
    }
    let _ = writeln!(
        s,
        "\n## Power and CoT at the thesis's CoT-optimal L_s (Fig. 4.14: 38 mm at 30°, 36 mm at 40°)\n\nThe thesis's own power is not printed; at its minima it is P = CoT·m·V (7.5 and 8.49 J/(m·kg) with m = 1.8 kg at the speed of its Fig. 4.11, unknown to better than the figure's colour scale).\n"
    );
    let _ = writeln!(
        s,
        "| A, L_s | f (Hz) | V (m/s) | P mechanical (W) | P electrical (W) | CoT mechanical | CoT electrical (J/(m·kg)) |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|");
    for (a, want) in [(30.0, 38.0), (40.0, 36.0)] {
        // The grid's L_s nearest the thesis's (the quick grid has no 38 or 36 mm).
        let ls = v
            .ls_mm
            .iter()
            .copied()
            .min_by(|x, y| (x - want).abs().total_cmp(&(y - want).abs()))
            .unwrap_or(want);
        for p in v
            .grid
            .iter()
            .filter(|p| p.amplitude_deg == a && p.ls_mm == ls)
        {
            let _ = writeln!(
                s,
                "| {a}°, {ls} mm | {} | {:.3} | {:.2} | {:.2} | {:.2} | {:.2} |",
                p.frequency_hz, p.speed, p.power, p.power_electrical, p.cot, p.cot_electrical
            );
        }
    }
    let other = match st.rule_power {
        PowerModel::Mechanical => PowerModel::Electrical,
        PowerModel::Electrical => PowerModel::Mechanical,
    };
    let hi = v.ls_mm.last().copied().unwrap_or(f64::NAN);
    for (pm, label) in [(st.rule_power, "adopted"), (other, "for comparison")] {
        let _ = writeln!(
            s,
            "\n## Regulation rule L_ss(f) on the {} CoT ({label}; eqs. 4.47–4.48, Fig. 4.18; normalised per A and f)\n",
            power_name(pm)
        );
        let _ = writeln!(
            s,
            "| f (Hz) | L_ss at 30° (mm) | speed, CoT | L_ss at 40° (mm) | speed, CoT |"
        );
        let _ = writeln!(s, "|---|---|---|---|---|");
        let rules: Vec<Vec<stiffness_fish::RuleRow>> = stiffness_fish::AMPLITUDES_DEG
            .iter()
            .map(|&a| {
                stiffness_fish::analyse(&v.grid, a, hi, pm).map_or_else(|_| Vec::new(), |r| r.rule)
            })
            .collect();
        if let [a, b] = rules.as_slice() {
            for (x, y) in a.iter().zip(b) {
                let _ = writeln!(
                    s,
                    "| {} | {} | {:.3} m/s, {:.2} | {} | {:.3} m/s, {:.2} |",
                    x.0, x.1, x.2, x.3, y.1, y.2, y.3
                );
            }
        }
    }
    if let Some(o) = on {
        let _ = writeln!(s, "\n## Online modulation test (Figs. 4.20, 4.21)\n");
        let _ = writeln!(
            s,
            "Protocol of studies/stiffness-fish-online.toml: 1.0 m at 1.5 Hz, 1.2 m at 2.5 Hz, 1.4 m at \
             3.5 Hz; case `online` switches L_s to L_ss(f) of each phase on the {} CoT ({}).\n",
            power_name(o.power),
            o.rule
                .iter()
                .map(|(f, l)| format!("{f} Hz → {l:.0} mm"))
                .collect::<Vec<_>>()
                .join(", ")
        );
        if o.rule.windows(2).all(|w| w[0].1 == w[1].1) {
            let _ = writeln!(
                s,
                "The rule gives the same L_s in every phase, so in this model the online case is a \
                 fixed-L_s case (see docs/studies.md on why L_ss(f) does not fall with f here).\n"
            );
        }
        let _ = writeln!(
            s,
            "| case | time (s) | mechanical energy (J) | electrical energy (J) |"
        );
        let _ = writeln!(s, "|---|---|---|---|");
        for (n, t, e, ee) in &o.rows {
            let _ = writeln!(s, "| {n} | {t:.2} | {e:.1} | {ee:.1} |");
        }
        let _ = writeln!(
            s,
            "\nFastest: **{}**, cheapest: **{}** by mechanical energy, **{}** by electrical energy \
             (thesis, experiment: online modulation both, 10.9 s and 69.1 J; fixed 10 mm the \
             slowest and dearest, 15.7 s and 96.1 J). The thesis's energy is the measured \
             electrical energy.",
            o.fastest,
            o.cheapest,
            o.rows
                .iter()
                .min_by(|a, b| a.3.total_cmp(&b.3))
                .map_or("", |r| r.0.as_str())
        );
    }
    let _ = writeln!(
        s,
        "\nWhere caudal differs by more than 15 % the reasons are discussed in docs/studies.md \
         (section \"Stiffness fish\")."
    );
    s
}
