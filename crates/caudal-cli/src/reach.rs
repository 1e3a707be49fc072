//! `caudal reach`: the reachable space of the two servos' control angles of the stiffness fish
//! (thesis ch. 4, Fig. 4.8, "Reachable space of control angles of two servos under different
//! values of θ1 and L_s").
//!
//! The slider's free length `L_s` sets the radius `d0 = (d0 + L_s) − L_s` of the arc that the
//! five-bar's end point follows, `C = (δ + d0 cos θ1, d0 sin θ1)` (eq. 4.8, with `θ1` the stroke
//! of eq. 4.9). The inverse kinematics of eqs. (4.10)–(4.13) give the servo angles `φ1`, `φ2`
//! for each `C`, or the reason it is out of reach: beyond `d1 + d2` or within `|d1 − d2|` of a
//! servo axis, couplers folded back, or a servo past its limit (`φ1 ≥ −86°`, `φ2 ≤ 86°`,
//! eq. 4.13). For every `L_s` on a grid the command scans `θ1 = B ± k·Δθ` and reports the
//! largest amplitude `A` whose whole arc `[B − A, B + A]` is reachable on the grid, and what
//! stops it. The kinematics live in `caudal_core::mechanism`; this file only scans, prints and
//! writes.

use crate::UserError;
use anyhow::Result;
use caudal_core::mechanism::FiveBar;
use caudal_io::{Table, XySeries};
use caudal_robots::{BistableFile, FishFile};
use serde_json::json;
use std::path::{Path, PathBuf};

/// Most grid points `(θ1, L_s)` one run may scan (this keeps the CSV and heat maps sane).
const MAX_GRID_POINTS: usize = 1_000_000;

/// Options of `caudal reach`.
#[derive(clap::Args)]
pub struct Args {
    /// Robot file (TOML, kind = "stiffness-fish").
    robot: PathBuf,
    /// Step of the free length L_s between the file's spring.min_free_length_m and
    /// spring.max_free_length_m, mm.
    #[arg(long, default_value_t = 1.0)]
    ls_step_mm: f64,
    /// Step of the swing angle θ1, degrees.
    #[arg(long, default_value_t = 0.5)]
    theta_step_deg: f64,
    /// Largest amplitude scanned about the bias, degrees (θ1 spans bias ± this).
    #[arg(long, default_value_t = 90.0)]
    theta_max_deg: f64,
    /// Bias B of the stroke, degrees (θ1 = B ± A; non-zero: turning, Fig. 4.22).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    bias_deg: f64,
    /// Write reach.csv, reach_max_amplitude.svg/.png and the heat maps reach_phi1.svg/.png,
    /// reach_phi2.svg/.png into this folder.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

/// The scan at one free length.
struct Row {
    /// Free length L_s, mm.
    ls_mm: f64,
    /// Arc radius d0, mm.
    d0_mm: f64,
    /// Largest amplitude A with [B − A, B + A] reachable on the grid, degrees (0 also when the
    /// bias itself is out of reach; then `limit_theta_deg` is the bias).
    max_amplitude_deg: f64,
    /// The first unreachable θ1 and why, or `None` if the whole scan up to --theta-max-deg is
    /// reachable.
    limit: Option<(f64, String)>,
    /// Servo angles (φ1, φ2) in degrees at each θ1 of the grid, `None` where unreachable.
    phi_deg: Vec<Option<(f64, f64)>>,
}

/// Round away the last-bit noise of mm values converted from metres (0.045 m · 1000).
fn tidy(x: f64) -> f64 {
    (x * 1e9).round() / 1e9
}

fn out_of_range(flag: &str, v: f64, allowed: &str) -> anyhow::Error {
    UserError(format!("{flag} = {v} is out of range: {allowed}")).into()
}

/// Scan one free length `ls_m` (m) over the swing angles `theta_deg`, laid out as
/// `bias + (j − k_max)·step` for `j = 0..=2·k_max`.
fn scan(
    mech: &FiveBar,
    f: &FishFile,
    ls_m: f64,
    theta_deg: &[f64],
    k_max: usize,
    step_deg: f64,
) -> Row {
    let delta = f.mechanism.pivot_offset_m;
    let d0 = f.slider().d0(ls_m);
    let results: Vec<_> = theta_deg
        .iter()
        .map(|t| {
            let th = t.to_radians();
            mech.inverse([delta + d0 * th.cos(), d0 * th.sin()])
        })
        .collect();
    let mut max_amplitude_deg = 0.0;
    let mut limit = None;
    for k in 0..=k_max {
        // The positive side first, then the negative one, at each amplitude.
        let failing = [k_max + k, k_max - k].into_iter().find_map(|j| {
            results[j]
                .as_ref()
                .err()
                .map(|e| (theta_deg[j], e.to_string()))
        });
        match failing {
            Some(l) => {
                limit = Some(l);
                break;
            }
            None => max_amplitude_deg = k as f64 * step_deg,
        }
    }
    let phi_deg = results
        .iter()
        .map(|r| {
            r.as_ref()
                .ok()
                .map(|(p1, p2)| (p1.to_degrees(), p2.to_degrees()))
        })
        .collect();
    Row {
        ls_mm: tidy(ls_m * 1e3),
        d0_mm: tidy(d0 * 1e3),
        max_amplitude_deg,
        limit,
        phi_deg,
    }
}

/// Run the command.
pub fn run(a: Args) -> Result<()> {
    if !(a.bias_deg.is_finite() && a.bias_deg.abs() <= 180.0) {
        return Err(out_of_range(
            "--bias-deg",
            a.bias_deg,
            "-180 ≤ --bias-deg ≤ 180",
        ));
    }
    if !(a.theta_max_deg > 0.0 && a.theta_max_deg <= 180.0) {
        return Err(out_of_range(
            "--theta-max-deg",
            a.theta_max_deg,
            "0 < --theta-max-deg ≤ 180",
        ));
    }
    if !(a.theta_step_deg > 0.0
        && a.theta_step_deg <= a.theta_max_deg
        && a.theta_max_deg / a.theta_step_deg <= 1e4)
    {
        return Err(out_of_range(
            "--theta-step-deg",
            a.theta_step_deg,
            &format!(
                "0 < --theta-step-deg ≤ --theta-max-deg = {}, at most 10000 steps",
                a.theta_max_deg
            ),
        ));
    }
    let robot = caudal_robots::load_robot(&a.robot).map_err(|e| UserError(e.to_string()))?;
    if let Some(b) = robot.get::<BistableFile>() {
        return crate::reach_spine::run(
            b,
            a.bias_deg,
            a.theta_step_deg,
            a.theta_max_deg,
            a.out.as_deref(),
            a.json,
        );
    }
    let Some(f) = robot.get::<FishFile>() else {
        return Err(UserError(format!(
            "caudal reach needs a stiffness-fish robot file (kind = \"stiffness-fish\", \
             with a five-bar mechanism and a slider); {} is a {} robot ({:?}) without one",
            a.robot.display(),
            robot.kind(),
            robot.name()
        ))
        .into());
    };
    let ls_min_mm = tidy(f.spring.min_free_length_m * 1e3);
    let ls_max_mm = tidy(f.spring.max_free_length_m * 1e3);
    let span_mm = tidy(ls_max_mm - ls_min_mm);
    // A file with a single free length accepts any positive step.
    let step_ok = a.ls_step_mm > 0.0
        && a.ls_step_mm.is_finite()
        && (span_mm == 0.0 || (a.ls_step_mm <= span_mm && span_mm / a.ls_step_mm <= 1e4));
    if !step_ok {
        return Err(out_of_range(
            "--ls-step-mm",
            a.ls_step_mm,
            &format!(
                "0 < --ls-step-mm ≤ {span_mm} (the file's L_s range {ls_min_mm}–{ls_max_mm} mm), \
                 at most 10000 steps"
            ),
        ));
    }

    // L_s grid from min to max; the max is added when the step does not land on it, so that
    // the full-range amplitude covers every free length the slider reaches.
    let n = (span_mm / a.ls_step_mm + 1e-9).floor() as usize + 1;
    let mut ls_mm: Vec<f64> = (0..n)
        .map(|k| tidy(ls_min_mm + k as f64 * a.ls_step_mm))
        .collect();
    if ls_mm.last().is_some_and(|&l| ls_max_mm - l > 1e-6) {
        ls_mm.push(ls_max_mm);
    }
    let k_max = (a.theta_max_deg / a.theta_step_deg + 1e-9).floor() as usize;
    let theta_deg: Vec<f64> = (0..=2 * k_max)
        .map(|j| a.bias_deg + (j as f64 - k_max as f64) * a.theta_step_deg)
        .collect();
    let points = ls_mm.len() * theta_deg.len();
    if points > MAX_GRID_POINTS {
        return Err(UserError(format!(
            "the grid has {points} points (θ1) × (L_s), more than {MAX_GRID_POINTS}: raise \
             --theta-step-deg or --ls-step-mm, or lower --theta-max-deg"
        ))
        .into());
    }

    let mech = f.five_bar();
    let rows: Vec<Row> = ls_mm
        .iter()
        .map(|l| scan(&mech, f, l * 1e-3, &theta_deg, k_max, a.theta_step_deg))
        .collect();
    // The largest amplitude usable over the whole L_s range, and the L_s that sets it.
    let (full_range, full_range_ls) = rows.iter().map(|r| (r.max_amplitude_deg, r.ls_mm)).fold(
        (f64::INFINITY, f64::NAN),
        |acc, x| {
            if x.0 < acc.0 {
                x
            } else {
                acc
            }
        },
    );

    let written = match &a.out {
        Some(dir) => write_outputs(dir, f, &a, &rows, &theta_deg)?,
        None => Vec::new(),
    };

    if a.json {
        let rows_json: Vec<_> = rows
            .iter()
            .map(|r| {
                json!({
                    "ls_mm": r.ls_mm,
                    "d0_mm": r.d0_mm,
                    "max_amplitude_deg": r.max_amplitude_deg,
                    "limit_theta_deg": r.limit.as_ref().map(|l| l.0),
                    "limit": r.limit.as_ref().map(|l| l.1.clone()),
                })
            })
            .collect();
        let v = json!({
            "robot": f.name,
            "robot_file": a.robot.display().to_string(),
            "bias_deg": a.bias_deg,
            "theta_step_deg": a.theta_step_deg,
            "theta_max_deg": a.theta_max_deg,
            "ls_step_mm": a.ls_step_mm,
            "rows": rows_json,
            "full_range_max_amplitude_deg": full_range,
            "full_range_limit_ls_mm": full_range_ls,
            "files": written.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }

    let m = &f.mechanism;
    println!(
        "{}: five-bar d1 = {} mm, d2 = {} mm, servo axes (0, ∓{}) mm, φ1 ≥ {}°, φ2 ≤ {}°; \
         pivot δ = {} mm",
        f.name,
        tidy(m.crank_m * 1e3),
        tidy(m.coupler_m * 1e3),
        tidy(m.servo_half_spacing_m * 1e3),
        m.phi1_min_deg.unwrap_or(f64::NEG_INFINITY),
        m.phi2_max_deg.unwrap_or(f64::INFINITY),
        tidy(m.pivot_offset_m * 1e3)
    );
    println!(
        "arc C = (δ + d0 cos θ1, d0 sin θ1) (eq. 4.8), θ1 = {}° ± k·{}° up to ±{}°, \
         L_s = {}–{} mm every {} mm",
        a.bias_deg, a.theta_step_deg, a.theta_max_deg, ls_min_mm, ls_max_mm, a.ls_step_mm
    );
    println!("  L_s (mm)  d0 (mm)  max A (°)  limit θ1 (°)  first unreachable point");
    for r in &rows {
        let (th, why) = match &r.limit {
            Some((t, w)) => (format!("{t:12.2}"), w.clone()),
            None => (
                format!("{:>12}", "-"),
                format!("none up to ±{}°", a.theta_max_deg),
            ),
        };
        println!(
            "  {:8.2} {:8.2} {:10.2}  {th}  {why}",
            r.ls_mm, r.d0_mm, r.max_amplitude_deg
        );
    }
    println!(
        "whole L_s range {ls_min_mm}–{ls_max_mm} mm: A ≤ {full_range}° about {}° (set by L_s = {full_range_ls} mm)",
        a.bias_deg
    );
    if !written.is_empty() {
        let names: Vec<String> = written.iter().map(|p| p.display().to_string()).collect();
        println!("wrote {}", names.join(", "));
    }
    Ok(())
}

/// Write the grid as CSV, the amplitude plot and the two servo-angle heat maps into `dir`;
/// return the paths written.
fn write_outputs(
    dir: &Path,
    f: &FishFile,
    a: &Args,
    rows: &[Row],
    theta_deg: &[f64],
) -> Result<Vec<PathBuf>> {
    crate::prepare_out(dir)?;
    let mut written = Vec::new();

    let n = rows.len() * theta_deg.len();
    let (mut th_col, mut ls_col) = (Vec::with_capacity(n), Vec::with_capacity(n));
    let (mut p1_col, mut p2_col) = (Vec::with_capacity(n), Vec::with_capacity(n));
    let mut ok_col = Vec::with_capacity(n);
    for r in rows {
        for (t, p) in theta_deg.iter().zip(&r.phi_deg) {
            th_col.push(*t);
            ls_col.push(r.ls_mm);
            let (p1, p2) = p.unwrap_or((f64::NAN, f64::NAN));
            p1_col.push(p1);
            p2_col.push(p2);
            ok_col.push(if p.is_some() { 1.0 } else { 0.0 });
        }
    }
    let table = Table::new()
        .with("theta1_deg", th_col)
        .with("ls_mm", ls_col)
        .with("phi1_deg", p1_col)
        .with("phi2_deg", p2_col)
        .with("reachable", ok_col);
    let csv = dir.join("reach.csv");
    caudal_io::write_csv(&csv, &table)?;
    written.push(csv);

    let ls: Vec<f64> = rows.iter().map(|r| r.ls_mm).collect();
    let amp: Vec<f64> = rows.iter().map(|r| r.max_amplitude_deg).collect();
    for ext in ["svg", "png"] {
        let p = dir.join(format!("reach_max_amplitude.{ext}"));
        caudal_io::plot_xy(
            &p,
            &format!(
                "{}: largest reachable amplitude of theta1 about {}° (Fig. 4.8)",
                f.name, a.bias_deg
            ),
            "free length L_s (mm)",
            "max amplitude A of theta1 (deg)",
            &[XySeries::new("max amplitude", ls.clone(), amp.clone())],
        )?;
        written.push(p);
    }

    // Unreachable cells are NaN: plot_heatmap leaves non-finite cells out of the colour scale
    // and draws them in its light-grey "missing" fill, so no masking is needed. Plot text names
    // θ1, φ1, φ2 in ASCII: the PNG rasteriser's font has Latin-1 but no Greek letters.
    for (servo, pick) in [
        ("phi1", (|p: (f64, f64)| p.0) as fn((f64, f64)) -> f64),
        ("phi2", |p: (f64, f64)| p.1),
    ] {
        let z: Vec<Vec<f64>> = rows
            .iter()
            .map(|r| r.phi_deg.iter().map(|p| p.map_or(f64::NAN, pick)).collect())
            .collect();
        for ext in ["svg", "png"] {
            let p = dir.join(format!("reach_{servo}.{ext}"));
            caudal_io::plot_heatmap(
                &p,
                &format!(
                    "{}: servo angle {servo} over theta1 and L_s (Fig. 4.8; grey: unreachable)",
                    f.name
                ),
                "swing angle theta1 (deg)",
                theta_deg,
                "free length L_s (mm)",
                &ls,
                &z,
                &format!("{servo} (deg)"),
            )?;
            written.push(p);
        }
    }
    Ok(written)
}
