//! The `caudal` command. Each subcommand is a thin call into the library crates: parsing
//! arguments, printing tables or JSON, writing files. No physics lives here.

mod agent;
mod analyze;
mod beam;
mod buckle;
mod compare;
mod console;
mod foil;
mod gait;
mod identify;
mod modulate;
mod operator;
mod plot;
mod reach;
mod reach_spine;
mod report;
mod run;
mod run_fish;
mod run_sensors;
mod simulate;
mod stiffness;
mod sweep;
mod synthesize;
mod validate;
mod validate_bistable;
mod validate_fish;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Design, simulate and validate fish-like swimming robots.
#[derive(Parser)]
#[command(name = "caudal", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate a robot file with a gait and report speed, power, CoT, turning and thrust.
    Simulate(simulate::Args),
    /// Compare caudal with the thesis's results for one of its robots.
    Validate(validate::Args),
    /// Run the CPG (eq. 3.1) on its own and show its joint signals (Fig. 3.3).
    Gait(gait::Args),
    /// Run a study file's grid in parallel (resumable with --out).
    Sweep(sweep::SweepArgs),
    /// Maximise the index of eq. (3.25) or (4.47) over a study's box; Pareto front.
    Optimize(sweep::OptimizeArgs),
    /// Heat maps and line plots from a results file of `caudal sweep`.
    Plot(plot::Args),
    /// Fit hydrodynamic coefficients to measured time series (eqs. 3.22, 3.23).
    Identify(identify::Args),
    /// Leaf-spring tail stiffness against free length (eqs. 4.6, 4.16; Fig. 4.5).
    Stiffness(stiffness::Args),
    /// The precompressed spine of the bistable mode: stable states, snap, barrier (Fig. 5.8).
    Buckle(buckle::Args),
    /// Online stiffness modulation over swimming phases: time and energy per case (Fig. 4.21).
    Modulate(modulate::Args),
    /// Reachable swing amplitude and servo angles of the five-bar against L_s (Fig. 4.8).
    Reach(reach::Args),
    /// Large-deflection beam by the chained-beam-constraint model (eqs. 5.7-5.18).
    Beam(beam::Args),
    /// Heaving and pitching flat plate by the unsteady vortex model, beside Theodorsen and
    /// Garrick.
    Foil(foil::Args),
    /// Swimming metrics of pool recordings (Motive, pose, load-cell, power files) with
    /// uncertainties.
    Analyze(analyze::Args),
    /// Pool runs beside simulations of the same conditions: errors and overlaid series.
    Compare(compare::Args),
    /// One self-contained HTML report of a robot: parameters, simulation, identification, runs.
    Report(report::Args),
    /// Synthetic pool recordings of a simulated robot (Motive take, load-cell and power logs).
    SynthesizePool(synthesize::Args),
    /// Drive a robot in real time: the file's gait to the digital twin or a servo bus, with
    /// telemetry `caudal analyze` reads.
    Run(run::Args),
    /// Simulated Dynamixel servos on a pseudo-terminal: prints its path, answers until stopped.
    VirtualBus(run::VirtualArgs),
    /// The on-board agent: owns a servo bus and serves `caudal run --robot udp` over UDP,
    /// with a watchdog; prints its address, a summary of its counters on SIGINT/SIGTERM.
    Agent(agent::Args),
}

/// An error the user can fix (bad file, bad option): exit code 2.
#[derive(Debug)]
pub struct UserError(pub String);

impl std::fmt::Display for UserError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}
impl std::error::Error for UserError {}

/// A closed pipe on stdout (`caudal … | head`) ends the program quietly, as other command-line
/// tools do, instead of panicking in `println!`.
fn quiet_on_broken_pipe() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let msg = info
            .payload()
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| info.payload().downcast_ref::<&str>().copied())
            .unwrap_or("");
        if msg.contains("Broken pipe") {
            std::process::exit(141); // 128 + SIGPIPE, what a shell reports for a closed pipe
        }
        default(info);
    }));
}

fn main() -> ExitCode {
    quiet_on_broken_pipe();
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    let result = match cli.command {
        Command::Simulate(a) => simulate::run(a),
        Command::Validate(a) => validate::run(a),
        Command::Gait(a) => gait::run(a),
        Command::Plot(a) => plot::run(a),
        Command::Sweep(a) => sweep::run_sweep(a),
        Command::Optimize(a) => sweep::run_optimize(a),
        Command::Identify(a) => identify::run(a),
        Command::Stiffness(a) => stiffness::run(a),
        Command::Buckle(a) => buckle::run(a),
        Command::Modulate(a) => modulate::run(a),
        Command::Reach(a) => reach::run(a),
        Command::Beam(a) => beam::run(a),
        Command::Foil(a) => foil::run(a),
        Command::Analyze(a) => analyze::run(a),
        Command::Compare(a) => compare::run(a),
        Command::Report(a) => report::run(a),
        Command::SynthesizePool(a) => synthesize::run(a),
        Command::Run(a) => run::run(a),
        Command::VirtualBus(a) => run::virtual_bus(a),
        Command::Agent(a) => agent::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            if e.downcast_ref::<UserError>().is_some() {
                ExitCode::from(2)
            } else {
                ExitCode::from(1)
            }
        }
    }
}

/// Map a study error to a user error (exit code 2) where the user can fix it: a file, a key
/// or an option; a failed simulation stays an error of the program (exit code 1).
pub fn classify(e: caudal_study::StudyError) -> anyhow::Error {
    if e.is_input_error() {
        UserError(e.to_string()).into()
    } else {
        anyhow::Error::new(e)
    }
}

/// Make `--out`'s folder ready before any work: created if missing, and written to once (a
/// probe file, removed again), so that an existing file, a missing permission or a read-only
/// disk is refused at once as a bad input (exit 2) naming the folder, not after a long run.
pub fn prepare_out(dir: &std::path::Path) -> Result<(), UserError> {
    let bad = |why: String| UserError(format!("--out = {} is not usable: {why}", dir.display()));
    if dir.exists() && !dir.is_dir() {
        return Err(bad("it is a file, not a folder".into()));
    }
    std::fs::create_dir_all(dir).map_err(|e| bad(format!("cannot create the folder ({e})")))?;
    tempfile::Builder::new()
        .prefix(".caudal-probe")
        .tempfile_in(dir)
        .map_err(|e| bad(format!("cannot write into the folder ({e})")))?;
    Ok(())
}
