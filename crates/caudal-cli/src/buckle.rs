//! `caudal buckle`: the precompressed spine of the bistable mode (thesis Sec. 5.2.3, eqs.
//! 5.21–5.28, Figs. 5.8 and 5.21) — its two mirror-image stable states, the snap angle where the
//! stable branch ends, the energy barrier, and the same from the exact elastica; with `--out`
//! one cycle of the driven pivot as CSV and plots, with `--sweep` the barrier over ΔL ×
//! thickness (Fig. 5.8d). The physics lives in `caudal_core::buckled`.

use crate::UserError;
use anyhow::{Context, Result};
use caudal_core::beam::Strip;
use caudal_core::buckled::{
    BuckledBeam, CyclePoint, ElasticaSnap, ElasticaState, PinnedElastica, Snap, StrokeDirection,
};
use caudal_io::{Table, XySeries};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// Largest precompression accepted, as a fraction of the spine length (the elastica's
/// continuation is verified up to here).
const MAX_SHORTENING_RATIO: f64 = 0.3;
/// Precompressions of `--sweep`, m (Fig. 5.8d: 0.5–3 cm).
const SWEEP_SHORTENING_M: [f64; 6] = [0.005, 0.010, 0.015, 0.020, 0.025, 0.030];
/// Spine thicknesses of `--sweep`, m (Fig. 5.8d).
const SWEEP_THICKNESS_M: [f64; 3] = [0.25e-3, 0.30e-3, 0.35e-3];

/// Options of `caudal buckle`.
#[derive(clap::Args)]
pub struct Args {
    /// Spine length L_s, m (Table 5.1).
    #[arg(long, default_value_t = 0.14, allow_negative_numbers = true)]
    length_m: f64,
    /// Flexural rigidity E I, N·m² (instead of thickness, width and Young's modulus).
    #[arg(
        long,
        allow_negative_numbers = true,
        conflicts_with_all = ["thickness_m", "width_m", "youngs_modulus_pa"]
    )]
    ei_n_m2: Option<f64>,
    /// Spine thickness T_s, m (Table 5.1).
    #[arg(long, default_value_t = 0.35e-3, allow_negative_numbers = true)]
    thickness_m: f64,
    /// Spine width, m (50.1 mm: implied by I_s = 1.79e-13 m⁴ and T_s = 0.35 mm).
    #[arg(long, default_value_t = 0.0501, allow_negative_numbers = true)]
    width_m: f64,
    /// Young's modulus of the spine, Pa (steel).
    #[arg(long, default_value_t = 200e9, allow_negative_numbers = true)]
    youngs_modulus_pa: f64,
    /// Precompression ΔL = L_s − L_c, m (the thesis uses 0.01 and 0.02).
    #[arg(long, required_unless_present = "sweep", allow_negative_numbers = true)]
    delta_l_m: Option<f64>,
    /// Input angles per stroke of the cycle written by --out.
    #[arg(long, default_value_t = 200)]
    points_per_stroke: usize,
    /// Also tabulate the energy barrier and snap angle over ΔL = 0.5–3 cm × T_s = 0.25, 0.30,
    /// 0.35 mm (Fig. 5.8d).
    #[arg(long)]
    sweep: bool,
    /// Write cycle.csv, cycle_elastica.csv and the plots energy, angles, moment,
    /// moment_passive, shapes (SVG and PNG) into this folder; with --sweep also sweep.csv and
    /// barrier.svg/.png.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

fn out_of_range(flag: &str, v: f64, allowed: &str) -> anyhow::Error {
    UserError(format!("{flag} = {v} is out of range: {allowed}")).into()
}

fn positive(flag: &str, v: f64) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(out_of_range(flag, v, &format!("{flag} > 0")))
    }
}

/// Relative departure of the small-slope value from the elastica's.
fn rel(small_slope: f64, elastica: f64) -> f64 {
    small_slope / elastica - 1.0
}

/// Everything computed for one precompression.
struct Case {
    beam: BuckledBeam,
    snap: Snap,
    elastica: PinnedElastica,
    elastica_snap: ElasticaSnap,
}

impl Case {
    fn new(length: f64, rigidity: f64, shortening: f64) -> Result<Self> {
        let beam =
            BuckledBeam::new(length, rigidity, shortening).map_err(|e| UserError(e.to_string()))?;
        let elastica = PinnedElastica::new(length, rigidity, shortening)
            .map_err(|e| UserError(e.to_string()))?;
        let elastica_snap = elastica.snap().context("exact elastica")?;
        Ok(Self {
            snap: beam.snap(),
            beam,
            elastica,
            elastica_snap,
        })
    }

    fn json(&self) -> Value {
        let b = &self.beam;
        let s = &self.snap;
        let e = &self.elastica_snap;
        let ei_dl_l2 = b.rigidity * b.shortening / (b.length * b.length);
        let states: Vec<Value> = b
            .stable_states()
            .iter()
            .map(|st| {
                json!({
                    "pivot_angles_deg": [st.driven_angle.to_degrees(), st.passive_angle.to_degrees()],
                    "energy_j": st.energy,
                    "amplitude_m": st.amplitude,
                    "load_parameter": st.load_parameter,
                    "axial_force_n": st.axial_force,
                })
            })
            .collect();
        let e_states: Vec<Value> = [e.minimum, e.minimum.mirror()]
            .iter()
            .map(|st| {
                json!({
                    "pivot_angles_deg": [st.driven_angle.to_degrees(), st.passive_angle.to_degrees()],
                    "energy_j": st.energy,
                    "load_parameter": st.load_parameter,
                    "axial_force_n": st.force,
                })
            })
            .collect();
        json!({
            "delta_l_m": b.shortening,
            "stable_states": states,
            "energy_barrier_j": s.energy_barrier,
            "energy_barrier_over_ei_dl_per_l2": s.energy_barrier / ei_dl_l2,
            "snap_angle_deg": s.snap_angle().to_degrees(),
            "snap_load_parameter": s.fold.load_parameter,
            "snap_energy_j": s.fold.energy,
            "snap_passive_angle_deg": [s.fold.passive_angle.to_degrees(), s.landing.passive_angle.to_degrees()],
            "snap_moment_n_m": [s.fold.moment, s.landing.moment],
            "released_energy_j": s.released_energy,
            "elastica": {
                "stable_states": e_states,
                "energy_barrier_j": e.energy_barrier,
                "snap_angle_deg": e.fold.driven_angle.to_degrees(),
                "snap_load_parameter": e.fold.load_parameter,
                "snap_energy_j": e.fold.energy,
                "snap_passive_angle_deg": [e.fold.passive_angle.to_degrees(), e.landing.passive_angle.to_degrees()],
                "snap_moment_n_m": [e.fold.moment, e.landing.moment],
                "released_energy_j": e.released_energy,
            },
            "small_slope_vs_elastica": {
                "pivot_angle_rel": rel(s.minimum.passive_angle, e.minimum.passive_angle),
                "energy_rel": rel(s.minimum.energy, e.minimum.energy),
                "energy_barrier_rel": rel(s.energy_barrier, e.energy_barrier),
                "snap_angle_rel": rel(s.snap_angle(), e.fold.driven_angle),
            },
        })
    }
}

/// Run the command.
pub fn run(a: Args) -> Result<()> {
    positive("--length-m", a.length_m)?;
    let rigidity = match a.ei_n_m2 {
        Some(ei) => {
            positive("--ei-n-m2", ei)?;
            ei
        }
        None => {
            positive("--thickness-m", a.thickness_m)?;
            positive("--width-m", a.width_m)?;
            positive("--youngs-modulus-pa", a.youngs_modulus_pa)?;
            strip(&a, a.thickness_m).rigidity()
        }
    };
    if a.sweep && a.ei_n_m2.is_some() {
        return Err(UserError(
            "--sweep varies the thickness, so it needs --thickness-m/--width-m/\
             --youngs-modulus-pa rather than --ei-n-m2"
                .into(),
        )
        .into());
    }
    let max_dl = MAX_SHORTENING_RATIO * a.length_m;
    if let Some(dl) = a.delta_l_m {
        if !(dl.is_finite() && dl > 0.0 && dl <= max_dl) {
            return Err(out_of_range(
                "--delta-l-m",
                dl,
                &format!("0 < --delta-l-m ≤ {MAX_SHORTENING_RATIO} × --length-m = {max_dl} m"),
            ));
        }
    }
    if a.sweep && SWEEP_SHORTENING_M[SWEEP_SHORTENING_M.len() - 1] > max_dl {
        return Err(out_of_range(
            "--length-m",
            a.length_m,
            "--sweep reaches ΔL = 0.03 m, which needs --length-m ≥ 0.1",
        ));
    }
    if !(10..=20_000).contains(&a.points_per_stroke) {
        return Err(out_of_range(
            "--points-per-stroke",
            a.points_per_stroke as f64,
            "10 ≤ --points-per-stroke ≤ 20000",
        ));
    }

    let case = match a.delta_l_m {
        Some(dl) => Some(Case::new(a.length_m, rigidity, dl)?),
        None => None,
    };
    let sweep = if a.sweep { Some(sweep(&a)?) } else { None };

    let mut written = Vec::new();
    if let Some(dir) = &a.out {
        crate::prepare_out(dir)?;
        if let Some(c) = &case {
            written.extend(write_cycle(dir, c, a.points_per_stroke)?);
        }
        if let Some(rows) = &sweep {
            written.extend(write_sweep(dir, rows)?);
        }
    }

    if a.json {
        let mut v = json!({
            "length_m": a.length_m,
            "rigidity_n_m2": rigidity,
            "thickness_m": a.ei_n_m2.map_or(Some(a.thickness_m), |_| None),
            "width_m": a.ei_n_m2.map_or(Some(a.width_m), |_| None),
            "youngs_modulus_pa": a.ei_n_m2.map_or(Some(a.youngs_modulus_pa), |_| None),
        });
        if let (Some(c), Value::Object(m)) = (&case, &mut v) {
            if let Value::Object(cm) = c.json() {
                m.extend(cm);
            }
        }
        if let Some(rows) = &sweep {
            v["sweep"] = Value::Array(rows.iter().map(SweepRow::json).collect());
        }
        v["files"] = json!(written
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>());
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }

    match a.ei_n_m2 {
        Some(_) => println!(
            "buckled spine (Sec. 5.2.3): L_s = {} m, E I = {:.6} N·m²",
            a.length_m, rigidity
        ),
        None => println!(
            "buckled spine (Sec. 5.2.3): L_s = {} m, E I = {:.6} N·m² (T_s = {} mm, w = {} mm, \
             E = {} GPa)",
            a.length_m,
            rigidity,
            a.thickness_m * 1e3,
            a.width_m * 1e3,
            a.youngs_modulus_pa / 1e9
        ),
    }
    if let Some(c) = &case {
        print_case(c);
    }
    if let Some(rows) = &sweep {
        print_sweep(rows);
    }
    if !written.is_empty() {
        let names: Vec<String> = written.iter().map(|p| p.display().to_string()).collect();
        println!("wrote {}", names.join(", "));
    }
    Ok(())
}

fn strip(a: &Args, thickness: f64) -> Strip {
    Strip {
        youngs_modulus: a.youngs_modulus_pa,
        width: a.width_m,
        thickness,
    }
}

fn print_case(c: &Case) {
    let b = &c.beam;
    let s = &c.snap;
    let e = &c.elastica_snap;
    let [p, n] = b.stable_states();
    println!(
        "precompression ΔL = {} mm (ΔL/L_s = {:.4})",
        b.shortening * 1e3,
        b.shortening / b.length
    );
    println!("small-slope model (eqs. 5.24-5.28; eq. 5.28 with its square):");
    println!(
        "  stable states at aL_s = π: Q = ±{:.2} mm, F_X1 = P_cr = {:.3} N",
        p.amplitude * 1e3,
        p.axial_force
    );
    for (name, st) in [("I     ", p), ("mirror", n)] {
        println!(
            "    {name}  phi1 = {:+8.3}°  phi2 = {:+8.3}°  V = {:.4} J",
            st.driven_angle.to_degrees(),
            st.passive_angle.to_degrees(),
            st.energy
        );
    }
    println!(
        "  snap: the stable branch ends at the fold aL_s = {:.4}: snap angle phi1 = ±{:.3}°",
        s.fold.load_parameter,
        s.snap_angle().to_degrees()
    );
    println!(
        "        passive joint phi2 jumps {:+.3}° → {:+.3}°, driven-pivot moment {:.4} → {:.4} N·m",
        s.fold.passive_angle.to_degrees(),
        s.landing.passive_angle.to_degrees(),
        s.fold.moment,
        s.landing.moment
    );
    println!(
        "  energy barrier ΔE = V_fold − V_min = {:.4} − {:.4} = {:.4} J ({:.2} E I ΔL/L_s²); \
         released by the snap {:.4} J",
        s.fold.energy,
        s.minimum.energy,
        s.energy_barrier,
        s.energy_barrier / (b.rigidity * b.shortening / (b.length * b.length)),
        s.released_energy
    );
    println!("exact elastica (inextensible, pinned-pinned), small slope relative to it:");
    println!(
        "  stable states: |phi1| = |phi2| = {:.3}° ({:+.2} %), V = {:.4} J ({:+.2} %), P = {:.3} N",
        e.minimum.passive_angle.to_degrees(),
        100.0 * rel(s.minimum.passive_angle, e.minimum.passive_angle),
        e.minimum.energy,
        100.0 * rel(s.minimum.energy, e.minimum.energy),
        e.minimum.force
    );
    println!(
        "  snap angle ±{:.3}° ({:+.2} %) at aL_s = {:.4}, energy barrier {:.4} J ({:+.2} %)",
        e.fold.driven_angle.to_degrees(),
        100.0 * rel(s.snap_angle(), e.fold.driven_angle),
        e.fold.load_parameter,
        e.energy_barrier,
        100.0 * rel(s.energy_barrier, e.energy_barrier)
    );
}

/// One cell of `--sweep`.
struct SweepRow {
    shortening: f64,
    thickness: f64,
    rigidity: f64,
    barrier: f64,
    snap_angle: f64,
    elastica_barrier: f64,
    elastica_snap_angle: f64,
}

impl SweepRow {
    fn json(&self) -> Value {
        json!({
            "delta_l_m": self.shortening,
            "thickness_m": self.thickness,
            "rigidity_n_m2": self.rigidity,
            "energy_barrier_j": self.barrier,
            "snap_angle_deg": self.snap_angle.to_degrees(),
            "elastica_energy_barrier_j": self.elastica_barrier,
            "elastica_snap_angle_deg": self.elastica_snap_angle.to_degrees(),
        })
    }
}

fn sweep(a: &Args) -> Result<Vec<SweepRow>> {
    let mut rows = Vec::new();
    for &dl in &SWEEP_SHORTENING_M {
        // Energies scale with E I and angles do not depend on it: one elastica per ΔL.
        let unit = Case::new(a.length_m, 1.0, dl)?;
        for &t in &SWEEP_THICKNESS_M {
            let ei = strip(a, t).rigidity();
            rows.push(SweepRow {
                shortening: dl,
                thickness: t,
                rigidity: ei,
                barrier: ei * unit.snap.energy_barrier,
                snap_angle: unit.snap.snap_angle(),
                elastica_barrier: ei * unit.elastica_snap.energy_barrier,
                elastica_snap_angle: unit.elastica_snap.fold.driven_angle,
            });
        }
    }
    Ok(rows)
}

fn print_sweep(rows: &[SweepRow]) {
    println!("energy barrier over ΔL × T_s (Fig. 5.8d), small slope and elastica:");
    println!(
        "  ΔL (mm)  T_s (mm)  E I (N·m²)  ΔE (J)   ΔE elastica (J)  snap (°)  snap elastica (°)"
    );
    for r in rows {
        println!(
            "  {:7.1} {:9.2} {:11.6} {:8.4} {:16.4} {:9.3} {:18.3}",
            r.shortening * 1e3,
            r.thickness * 1e3,
            r.rigidity,
            r.barrier,
            r.elastica_barrier,
            r.snap_angle.to_degrees(),
            r.elastica_snap_angle.to_degrees()
        );
    }
}

/// One row of cycle.csv.
#[derive(Clone, Copy)]
struct CycleRow {
    stroke: StrokeDirection,
    input_deg: f64,
    passive_deg: f64,
    energy: f64,
    moment: f64,
    load_parameter: f64,
    axial_force: f64,
}

fn cycle_table(rows: &[CycleRow]) -> Table {
    let col = |f: fn(&CycleRow) -> f64| -> Vec<f64> { rows.iter().map(f).collect() };
    Table::new()
        .with(
            "stroke",
            col(|r| {
                if r.stroke == StrokeDirection::Forward {
                    1.0
                } else {
                    -1.0
                }
            }),
        )
        .with("input_angle_deg", col(|r| r.input_deg))
        .with("passive_angle_deg", col(|r| r.passive_deg))
        .with("energy_j", col(|r| r.energy))
        .with("moment_n_m", col(|r| r.moment))
        .with("load_parameter", col(|r| r.load_parameter))
        .with("axial_force_n", col(|r| r.axial_force))
}

fn small_slope_rows(cycle: &[CyclePoint]) -> Vec<CycleRow> {
    cycle
        .iter()
        .map(|p| {
            let s = &p.state;
            CycleRow {
                stroke: p.stroke,
                input_deg: s.driven_angle.to_degrees(),
                passive_deg: s.passive_angle.to_degrees(),
                energy: s.energy,
                moment: s.moment,
                load_parameter: s.load_parameter,
                axial_force: s.axial_force,
            }
        })
        .collect()
}

fn elastica_rows(cycle: &[(StrokeDirection, ElasticaState)]) -> Vec<CycleRow> {
    cycle
        .iter()
        .map(|(k, s)| CycleRow {
            stroke: *k,
            input_deg: s.driven_angle.to_degrees(),
            passive_deg: s.passive_angle.to_degrees(),
            energy: s.energy,
            moment: s.moment,
            load_parameter: s.load_parameter,
            axial_force: s.force,
        })
        .collect()
}

/// Write the cycle (both models) and its plots into `dir`; return the paths written.
fn write_cycle(dir: &Path, c: &Case, points: usize) -> Result<Vec<PathBuf>> {
    let mut written = Vec::new();
    let ss = small_slope_rows(&c.beam.cycle(points));
    let el = elastica_rows(&c.elastica.cycle(points).context("exact elastica cycle")?);
    for (name, rows) in [("cycle.csv", &ss), ("cycle_elastica.csv", &el)] {
        let p = dir.join(name);
        caudal_io::write_csv(&p, &cycle_table(rows))?;
        written.push(p);
    }
    let dl_mm = c.beam.shortening * 1e3;
    // The plots close the loop with the second snap (back to the first point).
    let closed = |rows: &[CycleRow]| {
        let mut v = rows.to_vec();
        v.extend(rows.first().copied());
        v
    };
    let (ss_loop, el_loop) = (closed(&ss), closed(&el));
    let series = |pick: fn(&CycleRow) -> f64| {
        vec![
            XySeries::new(
                "small slope (5.24-5.28)",
                ss_loop.iter().map(|r| r.input_deg).collect(),
                ss_loop.iter().map(pick).collect(),
            ),
            XySeries::new(
                "exact elastica",
                el_loop.iter().map(|r| r.input_deg).collect(),
                el_loop.iter().map(pick).collect(),
            ),
        ]
    };
    let plots: [(&str, String, &str, Vec<XySeries>); 3] = [
        (
            "energy",
            format!("Strain energy over one cycle, dL = {dl_mm} mm (Fig. 5.8b)"),
            "strain energy V_s (J)",
            series(|r| r.energy),
        ),
        (
            "angles",
            format!("Passive joint angle against driven pivot angle, dL = {dl_mm} mm (Fig. 5.8c)"),
            "passive joint angle phi2 (deg)",
            series(|r| r.passive_deg),
        ),
        (
            "moment",
            format!("Moment at the driven pivot, dL = {dl_mm} mm (Fig. 5.21)"),
            "moment M = dV/dphi1 (N·m)",
            series(|r| r.moment),
        ),
    ];
    for (stem, title, y_label, s) in &plots {
        for ext in ["svg", "png"] {
            let p = dir.join(format!("{stem}.{ext}"));
            caudal_io::plot_xy(&p, title, "driven pivot angle phi1 (deg)", y_label, s)?;
            written.push(p);
        }
    }
    // Fig. 5.21's caption names the passive joint's angle: the same moment against φ₂.
    let against_passive = |rows: &[CycleRow], label: &str| {
        XySeries::new(
            label,
            rows.iter().map(|r| r.passive_deg).collect(),
            rows.iter().map(|r| r.moment).collect(),
        )
    };
    for ext in ["svg", "png"] {
        let p = dir.join(format!("moment_passive.{ext}"));
        caudal_io::plot_xy(
            &p,
            &format!("Driven-pivot moment against the passive joint angle, dL = {dl_mm} mm"),
            "passive joint angle phi2 (deg)",
            "moment M at the driven pivot (N·m)",
            &[
                against_passive(&ss_loop, "small slope (5.24-5.28)"),
                against_passive(&el_loop, "exact elastica"),
            ],
        )?;
        written.push(p);
    }
    // Shapes I–IV of Fig. 5.8(a): the stable state, the fold, the landing state and the fold of
    // the mirror branch.
    let snap = &c.snap;
    let shapes: Vec<XySeries> = [
        ("I: stable", snap.minimum),
        ("II: fold (snap)", snap.fold),
        ("III: after the snap", snap.landing),
        (
            "IV: mirror fold",
            c.beam
                .state(snap.fold.load_parameter, snap.fold.branch.mirror()),
        ),
    ]
    .iter()
    .map(|(label, st)| {
        let pts = c.beam.shape(st.load_parameter, st.branch, 60);
        XySeries::new(
            *label,
            pts.iter().map(|p| p[0] * 1e3).collect(),
            pts.iter().map(|p| p[1] * 1e3).collect(),
        )
    })
    .collect();
    for ext in ["svg", "png"] {
        let p = dir.join(format!("shapes.{ext}"));
        caudal_io::plot_xy(
            &p,
            &format!("Spine shapes over one cycle, small slope, dL = {dl_mm} mm (Fig. 5.8a)"),
            "X1 from the passive joint (mm)",
            "Y1 (mm)",
            &shapes,
        )?;
        written.push(p);
    }
    Ok(written)
}

/// Write the sweep table and the barrier plot; return the paths written.
fn write_sweep(dir: &Path, rows: &[SweepRow]) -> Result<Vec<PathBuf>> {
    let mut written = Vec::new();
    let col = |f: fn(&SweepRow) -> f64| -> Vec<f64> { rows.iter().map(f).collect() };
    let table = Table::new()
        .with("delta_l_m", col(|r| r.shortening))
        .with("thickness_m", col(|r| r.thickness))
        .with("rigidity_n_m2", col(|r| r.rigidity))
        .with("energy_barrier_j", col(|r| r.barrier))
        .with("snap_angle_deg", col(|r| r.snap_angle.to_degrees()))
        .with("elastica_energy_barrier_j", col(|r| r.elastica_barrier))
        .with(
            "elastica_snap_angle_deg",
            col(|r| r.elastica_snap_angle.to_degrees()),
        );
    let p = dir.join("sweep.csv");
    caudal_io::write_csv(&p, &table)?;
    written.push(p);
    let mut series = Vec::new();
    for (label, pick) in [
        (
            "small slope",
            (|r: &SweepRow| r.barrier) as fn(&SweepRow) -> f64,
        ),
        ("elastica", |r: &SweepRow| r.elastica_barrier),
    ] {
        for &t in &SWEEP_THICKNESS_M {
            let sel: Vec<&SweepRow> = rows.iter().filter(|r| r.thickness == t).collect();
            series.push(XySeries::new(
                format!("{label}, T_s = {:.2} mm", t * 1e3),
                sel.iter().map(|r| r.shortening * 1e2).collect(),
                sel.iter().map(|r| pick(r)).collect(),
            ));
        }
    }
    for ext in ["svg", "png"] {
        let p = dir.join(format!("barrier.{ext}"));
        caudal_io::plot_xy(
            &p,
            "Energy barrier for snapping against precompression and thickness (Fig. 5.8d)",
            "precompression dL (cm)",
            "energy barrier (J)",
            &series,
        )?;
        written.push(p);
    }
    Ok(written)
}
