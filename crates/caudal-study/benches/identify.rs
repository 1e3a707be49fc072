//! Benchmark of issue 3, item 6: the thesis's brute-force identification of the fin's C_df and
//! C_mf (300 × 100 grid × 15 test cases = 450,000 rig simulations, Sec. 3.4) end to end, and
//! Nelder–Mead on the same problem: how many evaluations it needs and how close it gets to the
//! grid's optimum RMSE. Prints what it measured; not a criterion benchmark because one run of
//! the grid takes minutes.
//!
//! `cargo bench -p caudal-study --bench identify` (set `CAUDAL_BENCH_QUICK=1` to use
//! `studies/identify-fin-quick.toml` instead, a few seconds).

use caudal_study::identify::{grid_search, nelder_mead, Problem};
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

fn main() {
    let quick = std::env::var_os("CAUDAL_BENCH_QUICK").is_some();
    let file = if quick {
        "identify-fin-quick.toml"
    } else {
        "identify-fin-thesis.toml"
    };
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../studies")
        .join(file);
    let problem = match Problem::load(&path) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("cannot load {}: {e}", path.display());
            std::process::exit(1);
        }
    };
    let threads = rayon::current_num_threads();
    println!(
        "identification benchmark: {file}, {} test cases, {} grid points, {threads} threads",
        problem.id.cases.len(),
        problem.id.grid_points()
    );

    let t0 = Instant::now();
    let nm = match nelder_mead(&problem, None) {
        Ok(f) => f,
        Err(e) => {
            eprintln!("nelder-mead failed: {e}");
            std::process::exit(1);
        }
    };
    let nm_wall = t0.elapsed().as_secs_f64();
    println!(
        "nelder-mead: best {:?}, mean RMSE {:.6e}, {} evaluations ({} simulations), {:.2} s",
        nm.best.values, nm.best.rmse, nm.evaluations, nm.simulations, nm_wall
    );

    let done = AtomicUsize::new(0);
    let total = problem.id.grid_points();
    let progress = |_d: usize, _n: Option<usize>| {
        let d = done.fetch_add(1, Ordering::Relaxed) + 1;
        if d.is_multiple_of((total / 20).max(1)) {
            eprintln!(
                "  grid: {d}/{total} points, {:.0} s",
                t0.elapsed().as_secs_f64()
            );
        }
    };
    let t1 = Instant::now();
    let grid = match grid_search(&problem, Some(&progress)) {
        Ok(f) => f,
        Err(e) => {
            eprintln!("grid failed: {e}");
            std::process::exit(1);
        }
    };
    let grid_wall = t1.elapsed().as_secs_f64();
    println!(
        "grid: best {:?}, mean RMSE {:.6e}, {} evaluations ({} simulations), {:.1} s = {:.2} min \
         ({:.3} ms per simulation per thread)",
        grid.best.values,
        grid.best.rmse,
        grid.evaluations,
        grid.simulations,
        grid_wall,
        grid_wall / 60.0,
        1e3 * grid_wall * threads as f64 / grid.simulations as f64
    );
    println!(
        "nelder-mead vs grid: RMSE {:+.3} % of the grid's optimum with {:.3} % of its evaluations \
         (goal: within 1 % in at most 1 %)",
        100.0 * (nm.best.rmse / grid.best.rmse - 1.0),
        100.0 * nm.evaluations as f64 / grid.evaluations as f64
    );
}
